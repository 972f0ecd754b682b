"""Scenarios: a crane, a start and a drive profile in YAML, run through the simulator.

A scenario file (``config/scenarios/paper_lift.yaml`` is the paper's run)::

    crane: ../polar_crane.yaml     # relative to the scenario file
    start: {hook_position: [0, 0, -30], at_equilibrium: false}
    step: 0.05                      # s, the model's fixed step
    output_period: 0.1              # s, one output row per period
    drive:
      mode: hook_height             # a DriveKind: hook_height, a prescribed hook height (the
                                    #   paper's case; the profile is the hoist speed; the
                                    #   paper's name "hoist_speed" also works), or drum_speed,
                                    #   the drum-speed command (the node's case)
      profile: trapezoid            # or: points, with [[t, value], ...] piecewise linear
      peak: 0.1                     # m/s (hook_height) or rad/s (drum_speed)
      ramp: 5.0                     # s from rest to peak, and back
      distance: 25.0                # m (hook_height) or rad (drum_speed) covered
      settle: 10.0                  # s at rest after the move
    trolley:                        # optional: the trolley's speed along the bridge (m/s);
      profile: trapezoid            #   the same profile fields, distance in m
      peak: 0.25
      ramp: 2.0
      distance: 5.0
    bridge:                         # optional: the bridge's slewing speed (rad/s), distance
      profile: points               #   in rad
      points: [[0, 0], [5, 0.02], [20, 0.02], [25, 0]]
    emergency_stop: 12.0            # optional: s; the hoist brake engages at this time

The run lasts as long as the longest profile; a profile is zero after its end (a hook height
stays where it got to).
Limits, each refused with one ConfigError line naming the field: ``step`` in
[1e-4, 1] s and no longer than the profile; ``output_period`` in [step, duration]; every
duration (``ramp``, ``settle``, profile times) finite, ``ramp`` > 0, ``settle`` >= 0, the whole
profile at most :data:`MAX_DURATION`; a ``name`` that is a plain file name (it names the
default CSV under ``out/``); ``emergency_stop`` within the run. A start the model cannot reach raises the model's fault from
:func:`run_scenario` before the first record, like any later fault.

This module owns the scenario file, the run loop and the summaries that ``simulate`` prints
and ``analyze`` gives per segment: the lift's (:class:`SummaryBuilder` state by state,
:func:`summarize` on arrays) and the emergency stop's (:func:`stop_summary`: the dynamic
factor, docs/model.md). The drive and its profiles are :mod:`crane_dynamics.drive`; the
physics is the model's (the stop's static references are its equilibrium and ``modes()``; the
rope's force on the block is the sum of the state's span tensions along its spans).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from crane_dynamics.drive import (
    EMERGENCY_STOP,
    Drive,
    DriveInput,
    DriveKind,
    Profile,
)
from crane_dynamics.drive import step as drive_step
from crane_dynamics.errors import ConfigError
from crane_dynamics.model.compiled import load_crane
from crane_dynamics.model.config import Crane
from crane_dynamics.model.simulator import MIN_STEP, Simulator
from crane_dynamics.model.state import CraneState, to_trolley_frame
from crane_dynamics.model.yaml_source import YamlSourceError, read_yaml

LATERAL_LIMIT = 0.005  # m of sideways motion allowed per 10 m of lift (the paper's crane)
MAX_DURATION = 86_400.0  # s: a day of simulated time; longer is a typo, not a lift
MAX_STEP = 1.0  # s: above, the step is unstable (the block pitches in 0.3 s)
MAX_STEPS = 20_000_000
MAX_SPEED = 1e3  # |peak| in m/s or rad/s: far beyond any hoist or drum
MAX_DISTANCE = 1e5  # |distance| in m or rad
TRAVEL_SECTIONS = ("trolley", "bridge")  # optional profiles: m/s along the bridge, rad/s
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,127}$")

__all__ = [
    "DriveKind",
    "Profile",
    "Scenario",
    "StepRecord",
    "Summary",
    "SummaryBuilder",
    "load_scenario",
    "run_scenario",
]


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module docstring for the YAML)."""

    name: str
    crane_path: Path
    hook_position: tuple[float, float, float] | None
    at_equilibrium: bool
    step: float
    output_period: float
    drive: Drive
    source_text: str
    path: Path | None = None
    emergency_stop: float | None = None  # s: when the hoist brake engages (None: never)

    @property
    def mode(self) -> DriveKind:
        """The drive kind (the file's ``drive.mode``)."""
        return self.drive.kind

    @property
    def profile(self) -> Profile:
        return self.drive.profile

    @property
    def steps(self) -> int:
        """Model steps in the run."""
        return int(round(self.duration / self.step))

    @property
    def duration(self) -> float:
        """The run's length (s): the end of its longest profile."""
        return self.drive.duration


def _number(
    value: Any,
    field: str,
    source: str,
    *,
    positive: bool = False,
    low: float | None = None,
    high: float | None = None,
) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(field, value, "must be a finite number", source)
    if positive and value <= 0:
        raise ConfigError(field, value, "must be > 0", source)
    if low is not None and value < low:
        raise ConfigError(field, value, f"must be >= {low:g}", source)
    if high is not None and value > high:
        raise ConfigError(field, value, f"must be <= {high:g}", source)
    return float(value)


def _profile(raw: Mapping[str, Any], source: str, section: str = "drive") -> Profile:
    """The speed profile of the ``section`` mapping (``drive``, ``trolley`` or ``bridge``)."""
    kind = raw.get("profile", "trapezoid")
    if kind == "trapezoid":
        peak = _number(raw.get("peak"), f"{section}.peak", source, low=-MAX_SPEED, high=MAX_SPEED)
        ramp = _number(raw.get("ramp"), f"{section}.ramp", source, positive=True, high=MAX_DURATION)
        distance = _number(
            raw.get("distance"), f"{section}.distance", source, low=-MAX_DISTANCE, high=MAX_DISTANCE
        )
        settle = _number(
            raw.get("settle", 0.0), f"{section}.settle", source, low=0.0, high=MAX_DURATION
        )
        if peak == 0.0 or distance * peak <= 0.0:
            raise ConfigError(
                f"{section}.peak", peak, "must be non-zero, with the sign of distance", source
            )
        cruise = distance / peak - ramp
        if cruise < 0.0:
            raise ConfigError(
                f"{section}.distance",
                distance,
                f"is too short to reach the peak with a {ramp:g} s ramp",
                source,
            )
        if 2 * ramp + cruise + settle > MAX_DURATION:
            raise ConfigError(
                f"{section}.distance",
                distance,
                f"makes the run longer than {MAX_DURATION:g} s at a peak of {peak:g}",
                source,
            )
        return Profile(
            (
                (0.0, 0.0),
                (ramp, peak),
                (ramp + cruise, peak),
                (2 * ramp + cruise, 0.0),
                (2 * ramp + cruise + settle, 0.0),
            )
        )
    if kind == "points":
        raw_points = raw.get("points")
        if (
            isinstance(raw_points, (str, bytes))
            or not isinstance(raw_points, Sequence)
            or not 2 <= len(raw_points) <= 100_000
        ):
            raise ConfigError(
                f"{section}.points", raw_points, "must list 2 to 100000 [t, value] pairs", source
            )
        points: list[tuple[float, float]] = []
        for i, pair in enumerate(raw_points):
            if isinstance(pair, (str, bytes)) or not isinstance(pair, Sequence) or len(pair) != 2:
                raise ConfigError(f"{section}.points[{i}]", pair, "must be [t, value]", source)
            t = _number(pair[0], f"{section}.points[{i}][0]", source, low=0.0, high=MAX_DURATION)
            if points and t <= points[-1][0]:
                raise ConfigError(f"{section}.points[{i}][0]", t, "times must increase", source)
            points.append(
                (
                    t,
                    _number(
                        pair[1], f"{section}.points[{i}][1]", source, low=-MAX_SPEED, high=MAX_SPEED
                    ),
                )
            )
        if points[0][0] != 0.0:
            raise ConfigError(f"{section}.points[0][0]", points[0][0], "must be 0", source)
        return Profile(tuple(points))
    raise ConfigError(f"{section}.profile", kind, "must be trapezoid or points", source)


def _read(path: Path) -> tuple[Any, str]:
    source = str(path)
    try:
        return read_yaml(path)
    except IsADirectoryError:
        raise ConfigError("scenario", source, "is a directory, not a file") from None
    except OSError as exc:
        raise ConfigError("scenario", source, f"cannot be read ({exc.strerror})") from None
    except YamlSourceError as exc:
        where = f"line {exc.line}" if exc.line is not None else "scenario"
        raise ConfigError(where, source, exc.reason, source) from None


def load_scenario(path: str | Path, crane_override: str | Path | None = None) -> Scenario:
    """Read and validate a scenario file; ``crane_override`` replaces its ``crane`` field.

    Raises ConfigError (one line: file, field, value, reason)."""
    path = Path(path)
    source = str(path)
    raw, text = _read(path)
    if not isinstance(raw, Mapping):
        raise ConfigError("<root>", raw, "must be a mapping", source)
    if crane_override is not None:
        crane_path = Path(crane_override)
    else:
        if "crane" not in raw:
            raise ConfigError("crane", None, "missing field", source)
        if not isinstance(raw["crane"], str) or not raw["crane"]:
            raise ConfigError("crane", raw["crane"], "must be a file path", source)
        crane_path = (path.parent / raw["crane"]).resolve()
    name = raw.get("name", path.stem)
    if "name" in raw and (not isinstance(name, str) or not _NAME.match(name)):
        raise ConfigError(
            "name",
            name,
            "must be a plain file name (letters, digits, '.', '_', '-'; no '/')",
            source,
        )
    start = raw.get("start", {}) or {}
    if not isinstance(start, Mapping):
        raise ConfigError("start", start, "must be a mapping", source)
    hook = start.get("hook_position")
    if hook is not None:
        if isinstance(hook, (str, bytes)) or not isinstance(hook, Sequence) or len(hook) != 3:
            raise ConfigError("start.hook_position", hook, "must be [x, y, z]", source)
        hook = tuple(
            _number(v, f"start.hook_position[{i}]", source, low=-1e4, high=1e4)
            for i, v in enumerate(hook)
        )
    at_equilibrium = start.get("at_equilibrium", False)
    if not isinstance(at_equilibrium, bool):
        raise ConfigError("start.at_equilibrium", at_equilibrium, "must be true or false", source)
    drive = raw.get("drive")
    if not isinstance(drive, Mapping):
        raise ConfigError("drive", drive, "must be a mapping", source)
    kind = DriveKind.parse(drive.get("mode"), "drive.mode", source)
    profile = _profile(drive, source)
    travel: dict[str, Profile | None] = {}
    for section in TRAVEL_SECTIONS:
        section_raw = raw.get(section)
        if section_raw is not None and not isinstance(section_raw, Mapping):
            raise ConfigError(section, section_raw, "must be a mapping (a speed profile)", source)
        travel[section] = None if section_raw is None else _profile(section_raw, source, section)
    run_drive = Drive(kind, profile, **travel)
    duration = run_drive.duration
    step = _number(raw.get("step", 0.05), "step", source, low=MIN_STEP, high=MAX_STEP)
    if step > duration:
        raise ConfigError("step", step, f"is longer than the run ({duration:g} s)", source)
    if duration / step > MAX_STEPS:
        raise ConfigError(
            "step", step, f"gives more than {MAX_STEPS} steps over {duration:g} s", source
        )
    stop_at = raw.get("emergency_stop")
    if stop_at is not None:
        stop_at = _number(stop_at, "emergency_stop", source, low=0.0)
        if stop_at >= duration:
            raise ConfigError(
                "emergency_stop",
                stop_at,
                f"must be before the end of the run ({duration:g} s)",
                source,
            )
    output_period = _number(raw.get("output_period", 0.1), "output_period", source, positive=True)
    if output_period < step:
        raise ConfigError("output_period", output_period, f"must be >= step ({step:g} s)", source)
    return Scenario(
        name=name,
        crane_path=crane_path,
        hook_position=hook,
        at_equilibrium=at_equilibrium,
        step=step,
        output_period=output_period,
        drive=run_drive,
        source_text=text,
        path=path,
        emergency_stop=stop_at,
    )


@dataclass(frozen=True)
class StepRecord:
    """One model step of a scenario run: the state, the drive input, and if it is an output."""

    state: CraneState
    input: DriveInput | None  # None for the start state
    is_output: bool
    events: tuple[str, ...] = ()  # what happened before this step (EMERGENCY_STOP)

    @property
    def mode(self) -> DriveKind | None:
        """The step's drive kind (None for the start state)."""
        return self.input.kind if self.input is not None else None

    @property
    def command(self) -> float:
        """The drum speed (rad/s) or prescribed hook height (m) of the step."""
        return self.input.value if self.input is not None else 0.0


def run_scenario(scenario: Scenario, crane: Crane | None = None) -> Iterator[StepRecord]:
    """Run the scenario step by step; the static equilibrium is computed at output steps.

    Yields the start state first (as an output, ``input`` None), then one record per model
    step. With ``emergency_stop``, the brake engages before the first step starting at or after
    that time (that record's ``events`` say so). Raises CraneFault subclasses from the model, with the last good state attached; a
    start the model cannot take raises before the first record.
    """
    crane = load_crane(scenario.crane_path) if crane is None else crane
    sim = Simulator(crane, track_equilibrium=True)
    state = sim.reset(hook_position=scenario.hook_position, at_equilibrium=scenario.at_equilibrium)
    start_height = float(state.hook_position[2])
    yield StepRecord(state, None, True)
    steps = scenario.steps
    every = max(1, int(round(scenario.output_period / scenario.step)))
    # The first step that starts at or after the stop time (a step starts at (k - 1) * step).
    stop_step = (
        None
        if scenario.emergency_stop is None
        else 1 + math.ceil(scenario.emergency_stop / scenario.step - 1e-9)
    )
    for k in range(1, steps + 1):
        is_output = k % every == 0 or k == steps
        sim.track_equilibrium = is_output
        events: tuple[str, ...] = ()
        if k == stop_step:
            sim.emergency_stop()
            events = (EMERGENCY_STOP,)
        drive_input = scenario.drive.input_at(k * scenario.step, start_height)
        state = drive_step(sim, drive_input, scenario.step)
        yield StepRecord(state, drive_input, is_output, events)


@dataclass(frozen=True)
class Summary:
    """The figures a crane designer checks after a lift."""

    lift: float  # m
    dynamic_deviation_per_10m: float  # m, largest horizontal offset from the start plumb line
    #   (in the trolley frame: it travels with the trolley)
    static_deviation_per_10m: float  # m, the same for the equilibrium path
    peak_tensions: np.ndarray  # (n_spans,) N
    peak_pulley_speeds: np.ndarray  # (n_pulleys,) rad/s, largest |speed|
    max_rope_length_error: float  # m
    final_time: float  # s, model time of the last state
    start_time: float = 0.0  # s, model time of the first state

    def lines(self, crane: Crane) -> list[str]:
        limit_mm = LATERAL_LIMIT * 1e3

        def verdict(value: float) -> str:
            return "meets" if value <= LATERAL_LIMIT else "EXCEEDS"

        top = int(np.argmax(self.peak_tensions))
        fastest = int(np.argmax(self.peak_pulley_speeds))
        return [
            f"lift: {self.lift:.3f} m in {self.final_time - self.start_time:.1f} s",
            f"lateral deviation per 10 m of lift, dynamic path: "
            f"{self.dynamic_deviation_per_10m * 1e3:.2f} mm ({verdict(self.dynamic_deviation_per_10m)}"
            f" the {limit_mm:g} mm requirement; includes the swing about the static path)",
            f"lateral deviation per 10 m of lift, static path:  "
            f"{self.static_deviation_per_10m * 1e3:.2f} mm ({verdict(self.static_deviation_per_10m)}"
            f" the {limit_mm:g} mm requirement)",
            "peak tensions (kN): "
            + ", ".join(
                f"{name} {value / 1e3:.2f}"
                for name, value in zip(crane.span_names, self.peak_tensions)
            ),
            f"largest tension: {self.peak_tensions[top] / 1e3:.2f} kN in span "
            f"{crane.span_names[top]}",
            "peak pulley speeds (rad/s): "
            + ", ".join(
                f"{pid} {value:.3f}"
                for pid, value in zip(crane.pulley_ids, self.peak_pulley_speeds)
            ),
            f"fastest pulley: {crane.pulley_ids[fastest]} at "
            f"{self.peak_pulley_speeds[fastest]:.3f} rad/s",
            f"rope-length error: {self.max_rope_length_error:.2e} m (largest |error| over the run)",
        ]


class SummaryBuilder:
    """Accumulates a :class:`Summary` from output states.

    The lateral deviation is measured in the trolley frame: the hoist's plumb line travels with
    the trolley and turns with the bridge, so their motion is no deviation (with both at rest
    the trolley frame is the world's, bit for bit)."""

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
        self._t0 = 0.0

    def add(self, state: CraneState) -> None:
        hook = np.asarray(state.hook_position_trolley, dtype=float)
        static = to_trolley_frame(state.static_position, state.bridge_angle, state.trolley_position)
        if self._start is None:
            self._start = hook.copy()
            self._static_start = static
            self._tensions = state.span_tensions.copy()
            self._speeds = np.abs(state.pulley_speeds)
            self._t0 = state.t
        start, static_start = self._start, self._static_start
        assert (
            static_start is not None and self._tensions is not None and self._speeds is not None
        )  # set together with _start
        lift = float(hook[2] - start[2])
        scale = max(abs(lift) / 10.0, 1.0)  # per 10 m; over shorter lifts, the offset itself
        offset = float(np.linalg.norm(hook[:2] - start[:2]))
        self._dynamic = max(self._dynamic, offset / scale)
        if np.all(np.isfinite(static)) and np.all(np.isfinite(static_start)):
            static_offset = float(np.linalg.norm(static[:2] - static_start[:2]))
            self._static = max(self._static, static_offset / scale)
        self._tensions = np.maximum(self._tensions, state.span_tensions)
        self._speeds = np.maximum(self._speeds, np.abs(state.pulley_speeds))
        self._length_error = max(self._length_error, abs(state.rope_length_error))
        self._lift = max(self._lift, lift)
        self._t = state.t

    @property
    def empty(self) -> bool:
        return self._start is None

    def build(self) -> Summary:
        """The summary; ValueError if no state was added (check :attr:`empty`)."""
        if self._start is None or self._tensions is None or self._speeds is None:
            raise ValueError("no states were added")
        return Summary(
            self._lift,
            self._dynamic,
            self._static,
            self._tensions,
            self._speeds,
            self._length_error,
            self._t,
            self._t0,
        )


def trolley_frame_points(
    points: np.ndarray, bridge_angles: np.ndarray, trolley_positions: np.ndarray
) -> np.ndarray:
    """(n, 3) world points of n states in each state's trolley frame: the arithmetic of
    :func:`crane_dynamics.model.state.to_trolley_frame`, for arrays."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    c, s = np.cos(bridge_angles), np.sin(bridge_angles)
    x, y = points[:, 0], points[:, 1]
    return np.column_stack([c * x + s * y - trolley_positions, -s * x + c * y, points[:, 2]])


def summarize(fields: Mapping[str, np.ndarray]) -> Summary:
    """The :class:`Summary` of n states given as per-field arrays of shape (n, *field shape)
    (:attr:`crane_dynamics.recording.reader.Run.fields`): what :class:`SummaryBuilder` gives
    for the same states added in order, without building a state per row. ValueError if
    there are none."""
    hook = np.asarray(fields["hook_position_trolley"], dtype=np.float64).reshape(-1, 3)
    if hook.shape[0] == 0:
        raise ValueError("no states were given")
    static = trolley_frame_points(
        fields["static_position"], fields["bridge_angle"], fields["trolley_position"]
    )
    lift = hook[:, 2] - hook[0, 2]
    scale = np.maximum(np.abs(lift) / 10.0, 1.0)
    dynamic = np.linalg.norm(hook[:, :2] - hook[0, :2], axis=1) / scale
    static_deviation = 0.0
    if np.all(np.isfinite(static[0])):
        finite = np.all(np.isfinite(static), axis=1)
        offsets = np.linalg.norm(static[finite, :2] - static[0, :2], axis=1) / scale[finite]
        static_deviation = float(np.max(offsets, initial=0.0))
    times = np.asarray(fields["t"], dtype=np.float64).reshape(-1)
    return Summary(
        lift=float(max(np.max(lift), 0.0)),
        dynamic_deviation_per_10m=float(np.max(dynamic)),
        static_deviation_per_10m=static_deviation,
        peak_tensions=np.max(np.asarray(fields["span_tensions"], dtype=np.float64), axis=0),
        peak_pulley_speeds=np.max(
            np.abs(np.asarray(fields["pulley_speeds"], dtype=np.float64)), axis=0
        ),
        max_rope_length_error=float(np.max(np.abs(fields["rope_length_error"]))),
        final_time=float(times[-1]),
        start_time=float(times[0]),
    )


# --------------------------------------------------------------------------------------------
# The emergency stop: the dynamic factor as crane standards define it.

# A swing of the rope's force about its static value smaller than this (relative) is no
# excursion of the stop's: the swing and pitch a stop excites modulate a rigid rope's force by
# about 2e-4 (the paper's crane, braking a hoist at 2 rad/s^2).
STATIC_MARGIN = 1e-3
# Steps (and recorded states) per bounce period that resolve the bounce's peak: 20 put the
# sampled peak within 1.2 % of the true one (1 - cos(pi / 20)).
RESOLVING_SAMPLES = 20


def block_nodes(crane: Crane) -> np.ndarray:
    """(n_spans + 1,) bool: whether each rope node in reeving order (the start end, the
    pulleys, the end) is on the hook block."""
    anchors = {anchor.id: anchor.on_block for anchor in crane.anchors}

    def on_block(node: str, pulley: bool) -> bool:
        return crane.pulley(node).on_block if pulley else anchors.get(node, False)

    ends = (crane.reeving.start, crane.reeving.end)
    return np.array(
        [on_block(ends[0], False)]
        + [on_block(pid, True) for pid in crane.pulley_ids]
        + [on_block(ends[1], False)]
    )


def rope_force_on_block(
    crane: Crane, span_tensions: np.ndarray, span_starts: np.ndarray, span_ends: np.ndarray
) -> np.ndarray:
    """(n, 3) N: the rope's total force on the hook block in n states, the sum over the spans
    with an end on the block of the tension along the span, away from the block.

    ``span_tensions`` (n, n_spans), ``span_starts``/``span_ends`` (n, n_spans, 3) as the state
    holds them (a span runs from its reeving node to the next). A span from block to block
    pulls both ways and adds nothing. At rest this is the weight of block and load."""
    on = block_nodes(crane).astype(np.float64)
    starts = np.asarray(span_starts, dtype=np.float64)
    along = np.asarray(span_ends, dtype=np.float64) - starts
    unit = along / np.linalg.norm(along, axis=-1, keepdims=True)
    # A span pulls its start node toward its end, its end node toward its start.
    pull = np.asarray(span_tensions, dtype=np.float64) * (on[:-1] - on[1:])
    return np.asarray(np.einsum("ns,nsk->nk", pull, unit))


@dataclass(frozen=True)
class Excursion:
    """One swing of the rope's force away from its static value: its extreme (ratio to
    static) and when (s)."""

    time: float
    ratio: float


@dataclass(frozen=True)
class StopSummary:
    """The rope's loads through an emergency stop, against the static values of the load in
    force (docs/model.md, "The dynamic factor"). Times in the caller's seconds.

    The dynamic factor phi is the peak of the rope's total force on the block after the stop
    begins over its static value (the weight of block and load); where that force never
    rises above static (a rigid rope braking a hoist only unloads), phi is the brake's first
    drop, below 1. The first excursion (the brake's drop while hoisting, a rise while
    lowering) and the rebound after it are given apart, and so is each span's factor (peak
    tension over its static tension) and, before the stop, the sheave friction's grading of
    the span tensions (tension over static: the friction, not the stop)."""

    stop_time: float
    hook_height: float  # m, world z of the centroid at the stop
    load_mass: float  # kg, the load in force
    weight: float  # N, (block + load) g: the rope's static force on the block
    times: np.ndarray  # (k,) s, the states at and after the stop
    force_ratios: np.ndarray  # (k,) |rope force on the block| / weight at those states
    static_tensions: np.ndarray  # (n_spans,) N, at rest at the stop's height
    peak_tensions: np.ndarray  # (n_spans,) N, after the stop
    lowest_tensions: np.ndarray  # (n_spans,) N, after the stop
    span_names: tuple[str, ...]
    grading: np.ndarray | None = None  # (n_spans,) tension / static in the state before the stop
    bounce_period: float = 0.0  # s, the block's bounce on the rope (0: inextensible, none)
    step: float | None = None  # s, the model's step
    sample_period: float | None = None  # s, the spacing of the states after the stop

    @property
    def peak(self) -> float:
        return float(np.max(self.force_ratios))

    def excursions(self) -> tuple[Excursion | None, Excursion | None]:
        """The first excursion of the force from static after the stop, and the rebound (the
        opposite excursion after it); None where there is none beyond STATIC_MARGIN."""
        deviation = self.force_ratios - 1.0
        away = np.flatnonzero(np.abs(deviation) > STATIC_MARGIN)
        if away.size == 0:
            return None, None
        found: list[Excursion | None] = []
        begin = int(away[0])
        for _ in range(2):
            sign = np.sign(deviation[begin])
            crossed = np.flatnonzero(sign * deviation[begin:] < -STATIC_MARGIN)
            end = begin + int(crossed[0]) if crossed.size else deviation.size
            extreme = begin + int(np.argmax(sign * deviation[begin:end]))
            found.append(Excursion(float(self.times[extreme]), float(self.force_ratios[extreme])))
            if not crossed.size:
                break
            begin = end
        return found[0], (found[1] if len(found) > 1 else None)

    @property
    def dynamic_factor(self) -> float:
        """phi: the peak of the rope's force over static; the first drop where it never
        rises above static."""
        if self.peak > 1.0 + STATIC_MARGIN:
            return self.peak
        first, _ = self.excursions()
        return self.peak if first is None else first.ratio

    @property
    def span_factors(self) -> np.ndarray:
        return np.asarray(self.peak_tensions / self.static_tensions)

    @property
    def lowest_ratio(self) -> float:
        return float(np.min(self.lowest_tensions / self.static_tensions))

    @property
    def slack(self) -> bool:
        return bool(np.min(self.lowest_tensions) <= 0.0)

    def resolution_warnings(self) -> list[str]:
        """What cannot resolve the bounce: a step or a state spacing above period / 20."""
        if not self.bounce_period > 0.0:
            return []
        limit = self.bounce_period / RESOLVING_SAMPLES
        out = []
        for what, value in (("model step", self.step), ("state spacing", self.sample_period)):
            if value is not None and value > limit * (1.0 + 1e-9):
                out.append(
                    f"WARNING: the {what} {value:g} s cannot resolve the bounce (period "
                    f"{self.bounce_period:.3f} s; needs <= {limit:.4g} s): the factors "
                    "misstate the peak"
                )
        return out

    def lines(self) -> list[str]:
        first, rebound = self.excursions()
        factors = self.span_factors
        top = int(np.argmax(factors))
        low = int(np.argmin(self.lowest_tensions))

        def excursion(name: str, value: Excursion | None) -> str:
            if value is None:
                return f"{name} none"
            kind = "drop" if value.ratio < 1.0 else "rise"
            return f"{name} {kind} to {value.ratio:.4f} at {value.time:.3f} s"

        source = (
            "peak"
            if self.peak > 1.0 + STATIC_MARGIN
            else "the brake's first drop: the force never rises above static"
        )
        out = [
            f"emergency stop at {self.stop_time:.3f} s, hook at z = {self.hook_height:.3f} m, "
            f"load {self.load_mass:.0f} kg (static rope force {self.weight / 1e3:.2f} kN)",
            f"dynamic factor phi (rope force on the block / static, EN 13001-2): "
            f"{self.dynamic_factor:.4f} ({source})",
            f"  {excursion('first', first)}; {excursion('rebound', rebound)}",
            f"span factor (peak span tension / its static tension): {factors[top]:.4f} "
            f"(span {self.span_names[top]}: {self.peak_tensions[top] / 1e3:.2f} kN over "
            f"{self.static_tensions[top] / 1e3:.2f} kN)",
            f"lowest tension after the stop: {self.lowest_tensions[low] / 1e3:.2f} kN in span "
            f"{self.span_names[low]} ({self.lowest_ratio:.4f} of static)"
            + (": SLACK ROPE (the tension reached zero)" if self.slack else ""),
        ]
        if self.grading is not None:
            worst = int(np.argmax(self.grading))
            out.append(
                f"before the stop, sheave friction grades the spans to {self.grading[worst]:.4f}"
                f" of static (span {self.span_names[worst]}): friction, not the stop"
            )
        return out + self.resolution_warnings()


def stop_summary(
    crane: Crane,
    stop_time: float,
    times: np.ndarray,
    fields: Mapping[str, np.ndarray],
    *,
    step: float | None = None,
) -> StopSummary | None:
    """The :class:`StopSummary` of the states ``fields`` (per-field arrays, n states: at least
    ``hook_position``, ``span_tensions``, ``span_starts``, ``span_ends``) at ``times`` (n,) s,
    for a stop at ``stop_time`` on ``crane`` (its load the one in force); None if no state
    is at or after the stop. ``step``: the model's step (s), checked against the bounce.

    The static values: the weight of block and load for the rope's total force (at rest the
    rope holds exactly that), and each span's tension in the model's equilibrium at rest at
    the stop's hook height; ValueError if the model has none there."""
    from crane_dynamics.errors import CraneFault
    from crane_dynamics.model.modes import modes

    times = np.asarray(times, dtype=np.float64)
    after = times >= stop_time - 1e-9
    if not np.any(after):
        return None
    first = int(np.argmax(after))
    heights = np.asarray(fields["hook_position"], dtype=np.float64)[:, 2]
    height = float(heights[first])
    sim = Simulator(crane, track_equilibrium=False)
    sim.reset()
    try:
        static = np.asarray(
            sim.equilibrium(hook_height=height, drum_speed=0.0).span_tensions, dtype=np.float64
        ).copy()
    except CraneFault as fault:
        raise ValueError(
            f"no static equilibrium at the stop's hook height {height:.3f} m "
            f"({fault.code}: {fault})"
        ) from None
    bounce = 0.0
    if math.isfinite(crane.rope.axial_stiffness):
        try:
            bounce = float(modes(crane, height).period("z bounce"))
        except (CraneFault, ValueError, np.linalg.LinAlgError):
            bounce = 0.0  # no modes there: no resolution check
    tensions = np.asarray(fields["span_tensions"], dtype=np.float64)
    force = rope_force_on_block(
        crane, tensions[after], fields["span_starts"][after], fields["span_ends"][after]
    )
    weight = crane.total_mass * crane.gravity
    spacing = np.diff(times[after])
    # The friction's grading in the last state before the brake acts (the one at the stop's
    # time, when there is one: the brake engages before the step after it).
    last_before = int(np.searchsorted(times, stop_time + 1e-9, side="right")) - 1
    return StopSummary(
        stop_time=float(stop_time),
        hook_height=height,
        load_mass=float(crane.load.mass),
        weight=weight,
        times=times[after],
        force_ratios=np.linalg.norm(force, axis=1) / weight,
        static_tensions=static,
        peak_tensions=tensions[after].max(axis=0),
        lowest_tensions=tensions[after].min(axis=0),
        span_names=tuple(crane.span_names),
        grading=tensions[last_before] / static if last_before >= 0 else None,
        bounce_period=bounce,
        step=step,
        sample_period=float(np.max(spacing)) if spacing.size else None,
    )
