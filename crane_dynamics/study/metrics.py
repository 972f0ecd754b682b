"""One case of a study: build its crane, evaluate it, and return its row of metrics.

Two evaluations (the study file's ``evaluate``):

- ``scenario`` runs the scenario's lift through :func:`crane_dynamics.scenario.run_scenario`,
  keeps each output state's readout (one array) and computes the figures of
  :class:`~crane_dynamics.scenario.SummaryBuilder` from them at the end, bit for bit as
  ``crane-dynamics simulate`` prints them (the builder's per-state numpy calls cost more than
  the step); the swing is the hook's lateral motion about the static path at the output
  steps.
- ``statics`` solves the static equilibrium every ``statics_step`` along the lift (m of hook
  height, or rad of drum) with the sheave friction of a lift in the scenario's direction. It
  gives the static deviation and the static tensions only, for a quick tolerance study.

A case never raises: a model fault is the row's ``status = fault`` with the fault's code, time
and message, the metrics holding what was computed up to the last good state; a value the crane
file would reject (an efficiency above 1, circles that overlap) is ``status = invalid``; any
other exception is ``status = error`` with its message (a bug to report, not a lost case).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from crane_dynamics.drive import DriveKind
from crane_dynamics.errors import ConfigError, CraneFault
from crane_dynamics.model.config import Crane
from crane_dynamics.model.readout import ReadoutLayout
from crane_dynamics.model.simulator import Simulator
from crane_dynamics.model.state import readout
from crane_dynamics.scenario import Scenario, Summary, run_scenario
from crane_dynamics.study.fields import FieldError, check_value, replace_field

if TYPE_CHECKING:
    from crane_dynamics.study.config import Case, Study


@dataclass(frozen=True)
class Metric:
    """A metric: one column (scalar) or one per span / pulley; its unit and meaning."""

    scalar: bool
    unit: str
    description: str
    per: str = ""  # "span" or "pulley" for the per-item metrics


METRICS: dict[str, Metric] = {
    "static_deviation_per_10m": Metric(
        True, "m", "largest horizontal offset of the static path from its start, per 10 m of lift"
    ),
    "dynamic_deviation_per_10m": Metric(
        True, "m", "the same for the hook's dynamic path (it includes the swing; scenario only)"
    ),
    "peak_tension": Metric(True, "N", "largest span tension over the lift"),
    "peak_span_tensions": Metric(False, "N", "largest tension of each span", "span"),
    "peak_pulley_speed": Metric(True, "rad/s", "largest |pulley speed| (scenario only)"),
    "peak_pulley_speeds": Metric(
        False, "rad/s", "largest |speed| of each pulley (scenario only)", "pulley"
    ),
    "swing_period": Metric(
        True,
        "s",
        "period of the hook's swing about the static path, from its zero crossings (scenario only)",
    ),
    "swing_amplitude": Metric(
        True, "m", "largest horizontal distance of the hook from the static path (scenario only)"
    ),
    "lift": Metric(True, "m", "rise of the hook"),
    "rope_length_error": Metric(True, "m", "largest |rope-length error| (scenario only)"),
}

STATUS_COLUMNS = ("status", "fault", "message", "fault_time")


def metric_columns(crane: Crane, metrics: tuple[str, ...]) -> tuple[str, ...]:
    """The results' metric columns, in order: per-item metrics expand to one per item."""
    columns: list[str] = []
    for name in metrics:
        metric = METRICS[name]
        if metric.per == "span":
            columns += [f"peak_tension[{span}]" for span in crane.span_names]
        elif metric.per == "pulley":
            columns += [f"peak_pulley_speed[{pid}]" for pid in crane.pulley_ids]
        else:
            columns.append(name)
    return tuple(columns)


def swing_period(times: np.ndarray, lateral: np.ndarray, shortest_period: float = 0.0) -> float:
    """The swing's period from a trajectory of the hook's lateral offset from its static path.

    The swing is the pendulum mode, the slowest: faster motion (the block rocking on its ropes)
    is averaged out over a quarter of ``shortest_period``, the period of the shortest pendulum
    the lift reaches, which the swing cannot beat (the average keeps 90 % of the swing). The offset is projected on its principal
    direction; the period is twice the median time between its crossings of the mean (linearly
    interpolated), counting a crossing only once the signal has gone a quarter of its amplitude
    beyond (hysteresis against ripple); NaN with fewer than two crossings. When the model
    offers its small-oscillation modes (``crane_dynamics.modes(crane, hook_height)``), this is
    the one function to switch.
    """
    lateral = np.asarray(lateral, dtype=float)
    keep = np.all(np.isfinite(lateral), axis=1)
    times, lateral = np.asarray(times, dtype=float)[keep], lateral[keep]
    if len(times) < 3:
        return math.nan
    dt = float(np.median(np.diff(times)))
    width = int(round(0.25 * shortest_period / dt)) if dt > 0 else 0
    if width > 1:
        # A centred moving average, over the samples there are near the ends.
        kernel = np.ones(min(width, len(times)))
        count = np.convolve(np.ones(len(times)), kernel, mode="same")
        lateral = np.column_stack(
            [
                np.convolve(lateral[:, k], kernel, mode="same") / count
                for k in range(lateral.shape[1])
            ]
        )
    centred = lateral - lateral.mean(axis=0)
    direction = np.linalg.svd(centred, full_matrices=False)[2][0]
    signal = centred @ direction
    threshold = 0.25 * float(np.max(np.abs(signal)))
    if threshold == 0.0:
        return math.nan
    crossings: list[float] = []
    side = 0
    last_zero = math.nan
    for k in range(1, len(signal)):
        if np.signbit(signal[k]) != np.signbit(signal[k - 1]):
            a, b = signal[k - 1], signal[k]
            last_zero = times[k - 1] + (times[k] - times[k - 1]) * a / (a - b)
        new_side = 1 if signal[k] > threshold else -1 if signal[k] < -threshold else side
        if side != 0 and new_side != side and math.isfinite(last_zero):
            crossings.append(last_zero)
        side = new_side
    if len(crossings) < 2:
        return math.nan
    return float(2.0 * np.median(np.diff(crossings)))


def shortest_pendulum_period(crane: Crane, lowest_hook_rise: float) -> float:
    """2 pi sqrt(L / g) for the shortest hang L of the run: from the trolley's sheaves to the
    hook centroid at its highest (``lowest_hook_rise``: that height, world z)."""
    fixed = [p.centre[2] for p in crane.pulleys if not p.on_block]
    hang = (max(fixed) if fixed else 0.0) - lowest_hook_rise
    return 2.0 * math.pi * math.sqrt(max(hang, 0.0) / crane.gravity)


def build_crane(base: Crane, case: Case) -> Crane:
    """The base crane with the case's values (ConfigError naming the field and value)."""
    crane = base
    for field, value in case.values:
        reason = check_value(crane, field, value)
        if reason is not None:
            raise ConfigError(field, value, reason)
        try:
            crane = replace_field(crane, field, value)
        except FieldError as exc:
            raise ConfigError(field, value, exc.args[1]) from None
    return crane


def empty_row(study: Study, case: Case, columns: tuple[str, ...]) -> dict[str, Any]:
    """The case's row before evaluation: its inputs, NaN metrics, status ok."""
    row: dict[str, Any] = {"case": case.index}
    parameters = {p.field: p for p in study.parameters}
    for field, value in case.values:
        for column, v in zip(parameters[field].columns, np.atleast_1d(value)):
            row[column] = float(v)
    row.update({column: math.nan for column in columns})
    row.update(status="ok", fault="", message="", fault_time=math.nan)
    return row


def _put(
    row: dict[str, Any], crane: Crane, metrics: tuple[str, ...], values: dict[str, Any]
) -> None:
    for name in metrics:
        if name not in values:
            continue
        metric, value = METRICS[name], values[name]
        if metric.per == "span":
            row.update({f"peak_tension[{s}]": float(v) for s, v in zip(crane.span_names, value)})
        elif metric.per == "pulley":
            row.update(
                {f"peak_pulley_speed[{p}]": float(v) for p, v in zip(crane.pulley_ids, value)}
            )
        else:
            row[name] = float(value)


def _run_scenario(crane: Crane, scenario: Scenario) -> tuple[dict[str, Any], CraneFault | None]:
    """A dynamic case: the scenario stepped, its output states' readouts kept (one array
    each, the fields' own bits) and the metrics computed from them at the end, in arrays."""
    rows: list[np.ndarray] = []
    length_errors: list[float] = []
    times: list[float] = []
    fault = None
    try:
        for record in run_scenario(scenario, crane):
            if record.is_output:
                state = record.state
                rows.append(readout(state).copy())  # not a view: the step's buffers go
                length_errors.append(state.rope_length_error)
                times.append(state.t)
    except CraneFault as exc:
        fault = exc
    if not times:
        return {}, fault
    at = ReadoutLayout(len(crane.span_names)).slices
    values = np.vstack(rows)
    hook = values[:, at["hook_position"]]
    static = values[:, at["static_position"]]
    summary = _summary(values, at, np.asarray(length_errors), times[-1])
    offsets = hook[:, :2] - static[:, :2]
    finite = np.all(np.isfinite(offsets), axis=1)
    highest = float(np.max(hook[:, 2]))
    result = {
        "static_deviation_per_10m": summary.static_deviation_per_10m,
        "dynamic_deviation_per_10m": summary.dynamic_deviation_per_10m,
        "peak_tension": float(np.max(summary.peak_tensions)),
        "peak_span_tensions": summary.peak_tensions,
        "peak_pulley_speed": float(np.max(summary.peak_pulley_speeds)),
        "peak_pulley_speeds": summary.peak_pulley_speeds,
        "swing_period": swing_period(
            np.asarray(times), offsets, shortest_pendulum_period(crane, highest)
        ),
        "swing_amplitude": float(np.max(np.linalg.norm(offsets[finite], axis=1)))
        if finite.any()
        else math.nan,
        "lift": summary.lift,
        "rope_length_error": summary.max_rope_length_error,
    }
    return result, fault


def _largest_norm_ratio(offsets: np.ndarray, scale: np.ndarray) -> float:
    """max over rows of ``np.linalg.norm(row) / scale``, with the builder's bits: the norms
    are estimated in one vectorised step, and the rows that may hold the largest (within a
    relative 1e-9 of it, far more than rounding) computed exactly as the builder does."""
    estimate = np.sqrt(np.sum(offsets * offsets, axis=1)) / scale
    if not np.isfinite(estimate).all():  # a NaN or an overflow: every row as the builder
        return float(np.max([np.linalg.norm(d) / k for d, k in zip(offsets, scale, strict=True)]))
    top = float(np.max(estimate))
    candidates = np.flatnonzero(estimate >= top * (1.0 - 1e-9))
    return float(max(np.linalg.norm(offsets[i]) / scale[i] for i in candidates))


def _summary(
    values: np.ndarray, at: dict[str, slice], length_errors: np.ndarray, t_end: float
) -> Summary:
    """:class:`crane_dynamics.scenario.SummaryBuilder`'s summary of the readouts ``values``
    (one row per output state), computed over all rows at once with the same floating-point
    operations per row, so that a case with zero tolerances gives ``simulate``'s summary bit
    for bit (``test_zero_tolerances_reproduce_the_nominal_lift_exactly``)."""
    hook = values[:, at["hook_position_trolley"]]
    world = values[:, at["static_position"]]
    bridge = values[:, at["bridge_angle"].start].tolist()
    trolley = values[:, at["trolley_position"].start]
    c = np.fromiter(map(math.cos, bridge), dtype=np.float64, count=len(bridge))
    s = np.fromiter(map(math.sin, bridge), dtype=np.float64, count=len(bridge))
    x, y = world[:, 0], world[:, 1]
    static = np.column_stack((c * x + s * y - trolley, -s * x + c * y))  # to_trolley_frame
    lift = hook[:, 2] - hook[0, 2]
    scale = np.maximum(np.abs(lift) / 10.0, 1.0)  # per 10 m; over shorter lifts, the offset
    usable = np.all(np.isfinite(static), axis=1) & bool(np.all(np.isfinite(static[0])))
    return Summary(
        max(0.0, float(np.max(lift))),
        max(0.0, _largest_norm_ratio(hook[:, :2] - hook[0, :2], scale)),
        max(0.0, _largest_norm_ratio(static[usable] - static[0], scale[usable]))
        if usable.any()
        else 0.0,
        np.max(values[:, at["span_tensions"]], axis=0),
        np.max(np.abs(values[:, at["pulley_speeds"]]), axis=0),
        max(0.0, float(np.max(np.abs(length_errors)))),
        t_end,
    )


def _run_statics(
    crane: Crane, scenario: Scenario, step: float
) -> tuple[dict[str, Any], CraneFault | None]:
    sim = Simulator(crane, track_equilibrium=False)
    start = sim.reset(hook_position=scenario.hook_position, at_equilibrium=scenario.at_equilibrium)
    profile = scenario.profile
    total = profile.distance(profile.duration)  # m of lift, or rad of drum
    count = max(2, int(math.ceil(abs(total) / step - 1e-9)) + 1)
    # Friction of a quasi-static lift in the scenario's direction: any drum speed whose rope
    # speeds exceed the friction smoothing speed gives the full sheave friction.
    drum_speed = math.copysign(crane.drum.max_speed, total)
    positions: list[np.ndarray] = []
    tensions: list[np.ndarray] = []
    fault = None
    try:
        for fraction in np.linspace(0.0, 1.0, count):
            if scenario.mode is DriveKind.HOOK_HEIGHT:
                eq = sim.equilibrium(
                    hook_height=float(start.hook_position[2] + fraction * total),
                    drum_speed=drum_speed,
                )
            else:
                eq = sim.equilibrium(drum_angle=float(fraction * total), drum_speed=drum_speed)
            positions.append(eq.hook_position.copy())
            tensions.append(eq.span_tensions.copy())
    except CraneFault as exc:
        fault = exc
    if not positions:
        return {}, fault
    path = np.asarray(positions)
    rise = path[:, 2] - path[0, 2]
    offsets = np.linalg.norm(path[:, :2] - path[0, :2], axis=1)
    peak = np.max(np.asarray(tensions), axis=0)
    values = {
        "static_deviation_per_10m": float(np.max(offsets / np.maximum(np.abs(rise) / 10.0, 1.0))),
        "peak_tension": float(np.max(peak)),
        "peak_span_tensions": peak,
        "lift": float(np.max(rise)),
    }
    return values, fault


def evaluate_case(study: Study, case: Case) -> dict[str, Any]:
    """The case's row: case number, inputs, metrics and status (never raises)."""
    columns = metric_columns(study.crane, study.metrics)
    row = empty_row(study, case, columns)
    try:
        crane = build_crane(study.crane, case)
        if study.evaluate == "scenario":
            values, fault = _run_scenario(crane, study.scenario)
        else:
            values, fault = _run_statics(crane, study.scenario, study.statics_step)
    except (ConfigError, ValueError) as exc:
        # The model's construction rejects geometry the crane file would (ValueError from the
        # tangent checks, ConfigError from reset).
        row.update(status="invalid", message=str(exc))
        return row
    except Exception as exc:  # noqa: BLE001 - recorded in the row, never lost
        row.update(status="error", message=f"{type(exc).__name__}: {exc}")
        return row
    _put(row, study.crane, study.metrics, values)
    if fault is not None:
        last = fault.last_good_state
        row.update(
            status="fault",
            fault=fault.code,
            message=str(fault),
            fault_time=math.nan if last is None else float(last.t),
        )
    return row
