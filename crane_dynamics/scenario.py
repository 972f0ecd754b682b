"""Scenarios: a crane, a start and a drive profile in YAML, run through the simulator.

A scenario file (``config/scenarios/paper_lift.yaml`` is the paper's run)::

    crane: ../polar_crane.yaml     # relative to the scenario file
    start: {hook_position: [0, 0, -30], at_equilibrium: false}
    step: 0.05                      # s, the model's fixed step
    output_period: 0.1              # s, one output row per period
    drive:
      mode: hoist_speed             # hoist_speed: prescribed hook height (the paper's case)
                                    # drum_speed: drum-speed command (the node's case)
      profile: trapezoid            # or: points, with [[t, value], ...] piecewise linear
      peak: 0.1                     # m/s (hoist_speed) or rad/s (drum_speed)
      ramp: 5.0                     # s from rest to peak, and back
      distance: 25.0                # m (hoist_speed) or rad (drum_speed) covered
      settle: 10.0                  # s at rest after the move

This module owns the profiles, the run loop and the summary; it does no physics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import numpy as np
import yaml

from crane_dynamics.errors import ConfigError
from crane_dynamics.model.config import Crane, load_crane
from crane_dynamics.model.simulator import Simulator
from crane_dynamics.model.state import CraneState

DRIVE_MODES = ("hoist_speed", "drum_speed")
LATERAL_LIMIT = 0.005       # m of sideways motion allowed per 10 m of lift (the paper's crane)


@dataclass(frozen=True)
class Profile:
    """A speed profile v(t), piecewise linear through ``points`` (t, v), zero outside."""

    points: tuple[tuple[float, float], ...]

    @property
    def duration(self) -> float:
        return self.points[-1][0]

    def speed(self, t: float) -> float:
        times, values = zip(*self.points)
        return float(np.interp(t, times, values, left=0.0, right=0.0))

    def distance(self, t: float) -> float:
        """The integral of v from 0 to t (exact for the piecewise-linear profile)."""
        total = 0.0
        for (t0, v0), (t1, v1) in zip(self.points[:-1], self.points[1:]):
            if t <= t0:
                break
            end = min(t, t1)
            v_end = v0 + (v1 - v0) * (end - t0) / (t1 - t0) if t1 > t0 else v1
            total += 0.5 * (v0 + v_end) * (end - t0)
        return total


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module docstring for the YAML)."""

    name: str
    crane_path: Path
    hook_position: tuple[float, float, float] | None
    at_equilibrium: bool
    step: float
    output_period: float
    mode: str
    profile: Profile
    source_text: str


def _number(value: Any, field: str, source: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(field, value, "must be a finite number", source)
    if positive and value <= 0:
        raise ConfigError(field, value, "must be > 0", source)
    return float(value)


def _profile(raw: Mapping[str, Any], source: str) -> Profile:
    kind = raw.get("profile", "trapezoid")
    if kind == "trapezoid":
        peak = _number(raw.get("peak"), "drive.peak", source)
        ramp = _number(raw.get("ramp"), "drive.ramp", source, positive=True)
        distance = _number(raw.get("distance"), "drive.distance", source)
        settle = _number(raw.get("settle", 0.0), "drive.settle", source)
        if peak == 0.0 or distance * peak < 0.0:
            raise ConfigError("drive.peak", peak, "must be non-zero, with the sign of distance",
                              source)
        cruise = distance / peak - ramp
        if cruise < 0.0:
            raise ConfigError("drive.distance", distance,
                              f"is too short to reach the peak with a {ramp:g} s ramp", source)
        points = ((0.0, 0.0), (ramp, peak), (ramp + cruise, peak), (2 * ramp + cruise, 0.0),
                  (2 * ramp + cruise + settle, 0.0))
        return Profile(points)
    if kind == "points":
        raw_points = raw.get("points")
        if not isinstance(raw_points, Sequence) or len(raw_points) < 2:
            raise ConfigError("drive.points", raw_points, "must list at least 2 [t, value] pairs",
                              source)
        points = []
        for i, pair in enumerate(raw_points):
            if not isinstance(pair, Sequence) or len(pair) != 2:
                raise ConfigError(f"drive.points[{i}]", pair, "must be [t, value]", source)
            t = _number(pair[0], f"drive.points[{i}][0]", source)
            if points and t <= points[-1][0]:
                raise ConfigError(f"drive.points[{i}][0]", t, "times must increase", source)
            points.append((t, _number(pair[1], f"drive.points[{i}][1]", source)))
        if points[0][0] != 0.0:
            raise ConfigError("drive.points[0][0]", points[0][0], "must be 0", source)
        return Profile(tuple(points))
    raise ConfigError("drive.profile", kind, "must be trapezoid or points", source)


def load_scenario(path: str | Path, crane_override: str | Path | None = None) -> Scenario:
    """Read and validate a scenario file; ``crane_override`` replaces its ``crane`` field."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
        raw = yaml.safe_load(text)
    except OSError as exc:
        raise ConfigError("scenario", source, f"cannot be read ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise ConfigError("scenario", source, f"is not valid YAML ({exc})") from None
    if not isinstance(raw, Mapping):
        raise ConfigError("<root>", raw, "must be a mapping", source)
    if crane_override is not None:
        crane_path = Path(crane_override)
    else:
        if "crane" not in raw:
            raise ConfigError("crane", None, "missing field", source)
        crane_path = (path.parent / str(raw["crane"])).resolve()
    start = raw.get("start", {}) or {}
    if not isinstance(start, Mapping):
        raise ConfigError("start", start, "must be a mapping", source)
    hook = start.get("hook_position")
    if hook is not None:
        if not isinstance(hook, Sequence) or len(hook) != 3:
            raise ConfigError("start.hook_position", hook, "must be [x, y, z]", source)
        hook = tuple(_number(v, f"start.hook_position[{i}]", source) for i, v in enumerate(hook))
    at_equilibrium = start.get("at_equilibrium", False)
    if not isinstance(at_equilibrium, bool):
        raise ConfigError("start.at_equilibrium", at_equilibrium, "must be true or false", source)
    drive = raw.get("drive")
    if not isinstance(drive, Mapping):
        raise ConfigError("drive", drive, "must be a mapping", source)
    mode = drive.get("mode")
    if mode not in DRIVE_MODES:
        raise ConfigError("drive.mode", mode, f"must be one of {', '.join(DRIVE_MODES)}", source)
    step = _number(raw.get("step", 0.05), "step", source, positive=True)
    output_period = _number(raw.get("output_period", 0.1), "output_period", source,
                            positive=True)
    if output_period < step:
        raise ConfigError("output_period", output_period, f"must be >= step ({step:g} s)",
                          source)
    return Scenario(name=str(raw.get("name", path.stem)), crane_path=crane_path,
                    hook_position=hook, at_equilibrium=at_equilibrium, step=step,
                    output_period=output_period, mode=mode, profile=_profile(drive, source),
                    source_text=text)


@dataclass(frozen=True)
class StepRecord:
    """One model step of a scenario run: the state, the drive input, and if it is an output."""

    state: CraneState
    mode: str
    command: float          # drum speed (rad/s) or prescribed hook height (m)
    command_rate: float     # hoist speed (m/s) in hoist_speed mode; the command in drum mode
    is_output: bool


def run_scenario(scenario: Scenario, crane: Crane | None = None) -> Iterator[StepRecord]:
    """Run the scenario step by step; the static equilibrium is computed at output steps.

    Yields the start state first (as an output), then one record per model step. Raises
    CraneFault subclasses from the model, with the last good state attached.
    """
    crane = load_crane(scenario.crane_path) if crane is None else crane
    sim = Simulator(crane, track_equilibrium=True)
    state = sim.reset(hook_position=scenario.hook_position,
                      at_equilibrium=scenario.at_equilibrium)
    start_height = float(state.hook_position[2])
    yield StepRecord(state, scenario.mode, 0.0 if scenario.mode == "drum_speed"
                     else start_height, 0.0, True)
    steps = int(round(scenario.profile.duration / scenario.step))
    every = max(1, int(round(scenario.output_period / scenario.step)))
    for k in range(1, steps + 1):
        t = k * scenario.step
        is_output = k % every == 0 or k == steps
        sim.track_equilibrium = is_output
        speed = scenario.profile.speed(t)
        if scenario.mode == "drum_speed":
            state = sim.step(speed, scenario.step)
            yield StepRecord(state, scenario.mode, speed, speed, is_output)
        else:
            height = start_height + scenario.profile.distance(t)
            state = sim.step_hoist(height, scenario.step, hoist_speed=speed)
            yield StepRecord(state, scenario.mode, height, speed, is_output)


@dataclass(frozen=True)
class Summary:
    """The figures a crane designer checks after a lift."""

    lift: float                         # m
    dynamic_deviation_per_10m: float    # m, largest horizontal offset from the start plumb line
    static_deviation_per_10m: float     # m, the same for the equilibrium path
    peak_tensions: np.ndarray           # (n_spans,) N
    peak_pulley_speeds: np.ndarray      # (n_pulleys,) rad/s, largest |speed|
    max_rope_length_error: float        # m
    final_time: float

    def lines(self, crane: Crane) -> list[str]:
        limit_mm = LATERAL_LIMIT * 1e3

        def verdict(value: float) -> str:
            return "meets" if value <= LATERAL_LIMIT else "EXCEEDS"

        top = int(np.argmax(self.peak_tensions))
        fastest = int(np.argmax(self.peak_pulley_speeds))
        return [
            f"lift: {self.lift:.3f} m in {self.final_time:.1f} s",
            f"lateral deviation per 10 m of lift, dynamic path: "
            f"{self.dynamic_deviation_per_10m * 1e3:.2f} mm ({verdict(self.dynamic_deviation_per_10m)}"
            f" the {limit_mm:g} mm requirement; includes the swing about the static path)",
            f"lateral deviation per 10 m of lift, static path:  "
            f"{self.static_deviation_per_10m * 1e3:.2f} mm ({verdict(self.static_deviation_per_10m)}"
            f" the {limit_mm:g} mm requirement)",
            "peak tensions (kN): " + ", ".join(
                f"{name} {value / 1e3:.2f}" for name, value in zip(crane.span_names,
                                                                  self.peak_tensions)),
            f"largest tension: {self.peak_tensions[top] / 1e3:.2f} kN in span "
            f"{crane.span_names[top]}",
            "peak pulley speeds (rad/s): " + ", ".join(
                f"{pid} {value:.3f}" for pid, value in zip(crane.pulley_ids,
                                                           self.peak_pulley_speeds)),
            f"fastest pulley: {crane.pulley_ids[fastest]} at "
            f"{self.peak_pulley_speeds[fastest]:.3f} rad/s",
            f"rope-length error: {self.max_rope_length_error:.2e} m (largest |error| over the run)",
        ]


class SummaryBuilder:
    """Accumulates a :class:`Summary` from output states."""

    def __init__(self) -> None:
        self._start: np.ndarray | None = None
        self._static_start: np.ndarray | None = None
        self._dynamic = 0.0
        self._static = 0.0
        self._tensions: np.ndarray | None = None
        self._speeds: np.ndarray | None = None
        self._length_error = 0.0
        self._lift = 0.0
        self._t = 0.0

    def add(self, state: CraneState) -> None:
        if self._start is None:
            self._start = state.hook_position.copy()
            self._static_start = state.static_position.copy()
            self._tensions = state.span_tensions.copy()
            self._speeds = np.abs(state.pulley_speeds)
        lift = float(state.hook_position[2] - self._start[2])
        scale = max(abs(lift) / 10.0, 1.0)   # per 10 m; over shorter lifts, the offset itself
        offset = np.linalg.norm(state.hook_position[:2] - self._start[:2])
        self._dynamic = max(self._dynamic, offset / scale)
        if np.all(np.isfinite(state.static_position)) and np.all(np.isfinite(self._static_start)):
            static_offset = np.linalg.norm(state.static_position[:2] - self._static_start[:2])
            self._static = max(self._static, static_offset / scale)
        self._tensions = np.maximum(self._tensions, state.span_tensions)
        self._speeds = np.maximum(self._speeds, np.abs(state.pulley_speeds))
        self._length_error = max(self._length_error, abs(state.rope_length_error))
        self._lift = max(self._lift, lift)
        self._t = state.t

    def build(self) -> Summary:
        if self._start is None:
            raise ValueError("no states were added")
        return Summary(self._lift, self._dynamic, self._static, self._tensions, self._speeds,
                       self._length_error, self._t)
