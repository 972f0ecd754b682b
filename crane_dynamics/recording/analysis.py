"""``crane-dynamics analyze``: plots, CSV export and the lift summary of a run file.

The summary is the scenario runner's (:class:`crane_dynamics.scenario.SummaryBuilder`), fed
with the recorded states, so a recording and ``crane-dynamics simulate`` report the same
figures: the largest lateral deviation per 10 m of lift (dynamic and static paths) against the
5 mm requirement, peak tensions and pulley speeds, and the rope-length error.

With the trolley and the bridge it adds (:func:`travel_lines`) the trolley's travel, the
bridge's slew and the swing in the trolley frame (:func:`swing_angles`); after an emergency
stop (:func:`emergency_stop_summary`) the dynamic factor (the peak span tension after the stop
over that span's static tension at the height where the block stopped) and the lowest tension
after the stop, with a slack-rope verdict if it reached zero.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from crane_dynamics.errors import RecordingError
from crane_dynamics.interface.format import EMERGENCY_STOP_EVENT
from crane_dynamics.model.config import Crane
from crane_dynamics.recording.plots import (
    StaticCurves,
    equaliser_pulley,
    write_plots,
    write_travel_plots,
)
from crane_dynamics.recording.reader import Run, load_run

STATIC_SAMPLES = 100
# Below this the trolley (m) and the bridge (rad) count as not having moved.
TRAVEL_EPSILON = 1e-9


@dataclass
class AnalysisReport:
    lines: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)


def summary_lines(run: Run) -> list[str]:
    """The lift summary of the recorded states (one line each)."""
    from crane_dynamics.scenario import SummaryBuilder

    builder = SummaryBuilder()
    for i in range(len(run)):
        builder.add(run.state(i))
    return builder.build().lines(run.crane())


def suspension_point(run: Run) -> np.ndarray:
    """The swing's pivot in the trolley frame: the centroid of the fixed pulleys' centres (for
    a symmetric reeving, the point plumb above the block at rest)."""
    crane = run.crane()
    centres = [
        crane.pulley(pid).centre for pid in crane.pulley_ids if not crane.pulley(pid).on_block
    ]
    if not centres:
        raise RecordingError(run.path, "its crane has no fixed pulley to swing from")
    return np.mean(np.asarray(centres, dtype=float), axis=0)


def swing_angles(run: Run) -> np.ndarray:
    """(n, 2) the swing in the trolley frame (rad): the angle from the vertical of the line from
    :func:`suspension_point` to the block centroid, in the trolley's x-z plane (along the
    bridge) and y-z plane (across it)."""
    offset = run.hook_position_trolley - suspension_point(run)
    drop = -offset[:, 2]
    return np.column_stack([np.arctan2(offset[:, 0], drop), np.arctan2(offset[:, 1], drop)])


def moved(run: Run) -> bool:
    """Whether the trolley or the bridge moved during the run."""
    return bool(
        np.ptp(run.trolley_position) > TRAVEL_EPSILON or np.ptp(run.bridge_angle) > TRAVEL_EPSILON
    )


def travel_lines(run: Run) -> list[str]:
    """The trolley's and the bridge's motion and the swing they caused (empty if neither
    moved)."""
    if not moved(run):
        return []
    swing = np.degrees(swing_angles(run))
    swing_from_start = swing - swing[0]
    peak = np.max(np.abs(swing_from_start), axis=0)
    tail = run.time >= run.time[-1] - min(10.0, 0.2 * run.time[-1])
    residual = np.ptp(swing[tail], axis=0) / 2.0
    return [
        f"trolley: {run.trolley_position[0]:.3f} m -> {run.trolley_position[-1]:.3f} m, "
        f"peak speed {np.max(np.abs(run.trolley_speed)):.3f} m/s",
        f"bridge: {np.degrees(run.bridge_angle[0]):.2f} deg -> "
        f"{np.degrees(run.bridge_angle[-1]):.2f} deg, peak speed "
        f"{np.degrees(np.max(np.abs(run.bridge_speed))):.3f} deg/s",
        f"swing in the trolley frame, largest change from the start: along the bridge "
        f"{peak[0]:.3f} deg, across {peak[1]:.3f} deg",
        f"residual swing amplitude over the last {run.time[-1] - run.time[tail][0]:.1f} s: "
        f"along {residual[0]:.3f} deg, across {residual[1]:.3f} deg",
        f"work of the trolley and bridge drives: {run.travel_work[-1] / 1e3:.3f} kJ",
    ]


@dataclass(frozen=True)
class EmergencyStopSummary:
    """The tensions after an emergency stop (times in :attr:`Run.time` seconds)."""

    stop_time: float
    hook_height: float  # m, world z of the centroid where the block stopped
    static_tensions: np.ndarray  # (n_spans,) N, at rest at that height
    peak_tensions: np.ndarray  # (n_spans,) N, after the stop
    lowest_tensions: np.ndarray  # (n_spans,) N, after the stop
    span_names: tuple[str, ...]
    # The load's share: the sum of the span tensions over its static value, lowest and highest
    # after the stop (friction redistributes tension between spans, not their sum).
    load_ratio_range: tuple[float, float] = (1.0, 1.0)

    @property
    def dynamic_factor(self) -> float:
        """The largest peak over static tension of any span."""
        return float(np.max(self.peak_tensions / self.static_tensions))

    @property
    def lowest_ratio(self) -> float:
        return float(np.min(self.lowest_tensions / self.static_tensions))

    @property
    def slack(self) -> bool:
        return bool(np.min(self.lowest_tensions) <= 0.0)

    def lines(self) -> list[str]:
        top = int(np.argmax(self.peak_tensions / self.static_tensions))
        low = int(np.argmin(self.lowest_tensions))
        return [
            f"emergency stop at {self.stop_time:.3f} s, hook at z = {self.hook_height:.3f} m",
            f"dynamic factor (peak span tension / static tension): {self.dynamic_factor:.3f} "
            f"(span {self.span_names[top]}: {self.peak_tensions[top] / 1e3:.2f} kN over "
            f"{self.static_tensions[top] / 1e3:.2f} kN)",
            f"lowest tension after the stop: {self.lowest_tensions[low] / 1e3:.2f} kN in span "
            f"{self.span_names[low]} ({self.lowest_ratio:.3f} of static)"
            + (": SLACK ROPE (the tension reached zero)" if self.slack else ""),
            f"sum of the span tensions after the stop: {self.load_ratio_range[0]:.4f} to "
            f"{self.load_ratio_range[1]:.4f} of static (the span factors include the sheave "
            "friction of a still-turning rope)",
        ]


def emergency_stop_summary(run: Run) -> EmergencyStopSummary | None:
    """The tensions after the run's first emergency stop, or None if it had none (see
    :func:`braking_summary`)."""
    stops = [stamp for stamp, event in run.events if event.get("event") == EMERGENCY_STOP_EVENT]
    if not stops or len(run) == 0:
        return None
    try:
        return braking_summary(
            run.crane(),
            (stops[0] - run.stamp_ns[0]) * 1e-9,
            run.time,
            run.hook_position[:, 2],
            run.span_tensions,
        )
    except ValueError as exc:
        raise RecordingError(run.path, str(exc)) from None


def braking_summary(
    crane: Crane,
    stop_time: float,
    times: np.ndarray,
    hook_heights: np.ndarray,
    span_tensions: np.ndarray,
) -> EmergencyStopSummary | None:
    """The tensions of the states at or after ``stop_time`` (s, on the ``times`` axis), or
    None if there are none; ``hook_heights`` (n,) and ``span_tensions`` (n, n_spans) are the
    states' (``crane-dynamics simulate`` passes its output states, ``analyze`` a recording's).

    The static tension of each span is the model's equilibrium at rest (no sheave friction
    acting) at the hook height of the first state after the stop; ValueError if the model has
    none there."""
    from crane_dynamics.errors import CraneFault
    from crane_dynamics.model.simulator import Simulator

    after = np.asarray(times) >= stop_time - 1e-9
    if not np.any(after):
        return None
    height = float(np.asarray(hook_heights)[int(np.argmax(after))])
    sim = Simulator(crane, track_equilibrium=False)
    sim.reset()
    try:
        static = sim.equilibrium(hook_height=height, drum_speed=0.0).span_tensions
    except CraneFault as fault:
        raise ValueError(
            f"no static equilibrium at the stop's hook height {height:.3f} m "
            f"({fault.code}: {fault})"
        ) from None
    tensions = np.asarray(span_tensions)[after]
    load = tensions.sum(axis=1) / float(np.sum(static))
    return EmergencyStopSummary(
        stop_time=float(stop_time),
        hook_height=height,
        static_tensions=np.asarray(static, dtype=float).copy(),
        peak_tensions=tensions.max(axis=0),
        lowest_tensions=tensions.min(axis=0),
        span_names=tuple(crane.span_names),
        load_ratio_range=(float(load.min()), float(load.max())),
    )


def static_tangent_angles(run: Run, pulley: str, samples: int = STATIC_SAMPLES) -> StaticCurves:
    """Hoisting height, slack- and tight-side angles of ``pulley`` at static equilibrium, at
    ``samples`` recorded states spread over the run (states where it fails are left out).

    The state records the static pose but not its tangent points, so the equilibrium
    (``Simulator.equilibrium`` at the recorded drum angle and speed, about 2 ms each) is
    solved on the crane the run had (:meth:`Run.crane`)."""
    from crane_dynamics.errors import CraneFault
    from crane_dynamics.model.simulator import Simulator

    sim = Simulator(run.crane())
    sim.reset()
    column = run.pulley_ids.index(pulley)
    heights, slack, tight = [], [], []
    for i in np.unique(np.linspace(0, len(run) - 1, samples).astype(int)):
        try:
            state = sim.equilibrium(
                drum_angle=float(run.drum_angle[i]), drum_speed=float(run.drum_speed[i])
            )
        except CraneFault:
            continue
        heights.append(run.hoist_height[i])
        slack.append(state.pulley_slack_angles[column])
        tight.append(state.pulley_tight_angles[column])
    return StaticCurves(np.asarray(heights), np.asarray(slack), np.asarray(tight))


def analyze(
    path: str | Path,
    out_dir: str | Path,
    *,
    pulley: str | None = None,
    equaliser: str | None = None,
    csv: bool = True,
    progress: bool = False,
    on_file: Callable[[Path], None] | None = None,
) -> AnalysisReport:
    """Load ``path``, write the plots (and CSV, and ``summary.txt``) into ``out_dir``."""
    run = load_run(path, progress=progress, inputs=False)
    if len(run) == 0:
        raise RecordingError(
            path,
            "has no recorded states"
            + (
                f"; to make a finished copy: crane-dynamics repair {path}"
                if not run.complete
                else ""
            ),
        )
    out = Path(out_dir)
    report = AnalysisReport()
    eq = equaliser or equaliser_pulley(run)
    chosen = str(pulley) if pulley is not None else eq
    for pid in (eq, chosen):
        if pid not in run.pulley_ids:
            raise RecordingError(
                run.path, f"has no pulley {pid!r} (pulleys: {', '.join(run.pulley_ids)})"
            )
    static = static_tangent_angles(run, chosen)
    report.files.extend(
        write_plots(run, out, pulley=pulley, equaliser=eq, on_figure=on_file, static=static)
    )
    stop = emergency_stop_summary(run)
    report.files.extend(
        write_travel_plots(
            run,
            out,
            np.degrees(swing_angles(run)),
            stop_time=None if stop is None else stop.stop_time,
            on_figure=on_file,
        )
    )
    if csv:
        report.files.append(run.to_csv(out / "states.csv"))
        if on_file is not None:
            on_file(report.files[-1])
    head = [
        f"{run.path}: {len(run)} states over {run.time[-1]:.1f} s"
        + ("" if run.complete else " (file not finished: read up to its last chunk)"),
        f"equaliser pulley: {eq}",
    ]
    report.lines = (
        head + summary_lines(run) + travel_lines(run) + ([] if stop is None else stop.lines())
    )
    summary_path = out / "summary.txt"
    from crane_dynamics.outputs import replace_atomically

    try:
        with replace_atomically(summary_path) as handle:
            handle.write("\n".join(report.lines) + "\n")
    except OSError as exc:
        raise RecordingError(summary_path, f"cannot write ({exc.strerror})") from None
    report.files.append(summary_path)
    if on_file is not None:
        on_file(summary_path)
    return report
