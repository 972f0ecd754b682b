"""What drives a run, and the one function that steps the model with it.

A run is driven in one of two ways, the members of :class:`DriveKind` (the one vocabulary of
the scenario, the study, the recording, re-simulation and the analysis):

- ``drum_speed``: the drum's speed command (rad/s, positive hoists), the node's case;
- ``hook_height``: a prescribed height of the hook block's centroid (m, world z) with the hoist
  speed (m/s) it changes at, the paper's case. A scenario may call it ``hoist_speed`` (the
  paper's name for its profile) and a format 1 run file ``hoist_height``
  (:data:`DRIVE_ALIASES`); :meth:`DriveKind.parse` reads all three.

Either way the trolley and the bridge follow speed requests of their own (m/s along the
bridge, rad/s about the world's vertical axis; zero: they stand still), which the model clamps
and follows within their limits as it does the drum's.

:class:`DriveInput` is what one model step is driven with; :func:`step` applies it to a
:class:`~crane_dynamics.model.simulator.Simulator`. :class:`Drive` is a kind with a speed
profile over time (a scenario's drive); :meth:`Drive.input_at` gives the input of the step
ending at time t. The scenario runner, the node and re-simulation all step through
:func:`step`, so a recorded input replays exactly. No ROS here.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

import numpy as np

from crane_dynamics.errors import ConfigError
from crane_dynamics.model.state import CraneState


class DriveKind(enum.StrEnum):
    """What drives a run's hoist. A ``str``: its value is the name files and messages carry."""

    DRUM_SPEED = "drum_speed"
    HOOK_HEIGHT = "hook_height"

    @classmethod
    def parse(cls, raw: object, field: str = "drive", source: str | None = None) -> DriveKind:
        """The kind named ``raw`` (a member's value or one of :data:`DRIVE_ALIASES`); else a
        ConfigError naming ``field``."""
        if isinstance(raw, str):
            name = DRIVE_ALIASES.get(raw, raw)
            for kind in cls:
                if kind.value == name:
                    return kind
        raise ConfigError(field, raw, f"must be one of {', '.join(k.value for k in cls)}", source)


# Other spellings of a kind that files carry: a scenario's ``hoist_speed`` (the paper's name
# for the profile of a prescribed height) and format 1 run files' ``hoist_height``.
DRIVE_ALIASES = {"hoist_speed": "hook_height", "hoist_height": "hook_height"}
# The members under the names the node, the recorder and re-simulation import.
DRUM_SPEED = DriveKind.DRUM_SPEED
HOOK_HEIGHT = DriveKind.HOOK_HEIGHT
DRIVE_KINDS = tuple(DriveKind)
# A run's events between steps that change how the model is driven: the hoist brake engages
# (``Simulator.emergency_stop``) or is released (``Simulator.release_brake``).
EMERGENCY_STOP = "emergency_stop"
RELEASE_BRAKE = "release_brake"


@dataclass(frozen=True)
class DriveInput:
    """The input of one model step: a drum speed (rad/s) or a hook height (m) with the hoist
    speed (m/s, or None: the model derives it) it is reached at; and the trolley's (m/s) and
    the bridge's (rad/s) speed requests."""

    kind: DriveKind
    value: float
    rate: float | None = None
    trolley_speed: float = 0.0
    bridge_speed: float = 0.0


def step(sim: Any, drive_input: DriveInput, dt: float) -> CraneState:
    """Step ``sim`` by ``dt`` seconds with ``drive_input``; model faults propagate."""
    state: CraneState
    travel = {"trolley_speed": drive_input.trolley_speed, "bridge_speed": drive_input.bridge_speed}
    if drive_input.kind == DriveKind.DRUM_SPEED:  # == : a plain "drum_speed" is the kind too
        state = sim.step(drive_input.value, dt, **travel)
    else:
        state = sim.step_hoist(drive_input.value, dt, hoist_speed=drive_input.rate, **travel)
    return state


@dataclass(frozen=True)
class Profile:
    """A speed profile v(t), piecewise linear through ``points`` (t, v), zero outside."""

    points: tuple[tuple[float, float], ...]

    @property
    def duration(self) -> float:
        return self.points[-1][0]

    def speed(self, t: float) -> float:
        times, values = zip(*self.points, strict=True)
        return float(np.interp(t, times, values, left=0.0, right=0.0))

    def distance(self, t: float) -> float:
        """The integral of v from 0 to t (exact for the piecewise-linear profile)."""
        total = 0.0
        for (t0, v0), (t1, v1) in zip(self.points[:-1], self.points[1:], strict=True):
            if t <= t0:
                break
            end = min(t, t1)
            v_end = v0 + (v1 - v0) * (end - t0) / (t1 - t0) if t1 > t0 else v1
            total += 0.5 * (v0 + v_end) * (end - t0)
        return total


@dataclass(frozen=True)
class Drive:
    """A drive kind and its speed profile: drum speed (rad/s) or hoist speed (m/s) over time;
    optionally the trolley's (m/s) and the bridge's (rad/s) speed profiles (None: at rest)."""

    kind: DriveKind
    profile: Profile
    trolley: Profile | None = None
    bridge: Profile | None = None

    @property
    def duration(self) -> float:
        """The end of the longest profile (s)."""
        return max(p.duration for p in (self.profile, self.trolley, self.bridge) if p is not None)

    def input_at(self, t: float, start_height: float) -> DriveInput:
        """The input of the model step that ends at time ``t`` (s) of a run whose hook started
        at height ``start_height`` (m)."""
        speed = self.profile.speed(t)
        trolley = self.trolley.speed(t) if self.trolley is not None else 0.0
        bridge = self.bridge.speed(t) if self.bridge is not None else 0.0
        if self.kind == DriveKind.DRUM_SPEED:
            return DriveInput(
                DriveKind.DRUM_SPEED, speed, trolley_speed=trolley, bridge_speed=bridge
            )
        return DriveInput(
            DriveKind.HOOK_HEIGHT,
            start_height + self.profile.distance(t),
            speed,
            trolley_speed=trolley,
            bridge_speed=bridge,
        )
