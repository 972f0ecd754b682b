"""``crane-dynamics analyze``: plots, CSV export and the lift summary of a run file, segment by
segment.

A node's run is cut into **segments** (:func:`segments`) where the model starts again or its
load changes: at a ``~/reset`` (the model's time restarts; a model fault halts the node until
one, so a fault ends its segment) and at a run-time ``load_mass`` change. Every figure of the
summary is computed within a segment against the load in force there: the lift and its time,
the lateral deviation per 10 m, peak tensions and pulley speeds, the rope-length error
(:func:`crane_dynamics.scenario.summarize`, the arithmetic of ``crane-dynamics simulate``'s
:class:`~crane_dynamics.scenario.SummaryBuilder` on arrays), the trolley's and the bridge's
travel and the swing (:func:`travel_lines`), and after an emergency stop the dynamic factor
and the lowest tension (:func:`crane_dynamics.scenario.stop_summary`, the lines ``simulate``
prints). The plots break their lines between segments. A run of one segment (every
``simulate`` run) reads as ``simulate`` prints it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from crane_dynamics.errors import RecordingError
from crane_dynamics.interface.format import EMERGENCY_STOP_EVENT, RELEASE_BRAKE_EVENT
from crane_dynamics.model.config import Crane, with_load_mass
from crane_dynamics.recording.plots import (
    StaticCurves,
    equaliser_pulley,
    write_plots,
    write_travel_plots,
)
from crane_dynamics.recording.reader import Run, load_run
from crane_dynamics.scenario import StopSummary, stop_summary, summarize

STATIC_SAMPLES = 100
# Below this the trolley (m) and the bridge (rad) count as not having moved.
TRAVEL_EPSILON = 1e-9
# A gap between a segment's last state and the next segment's first longer than this many
# state periods means the node stopped stepping: a model fault halts it until ~/reset.
HALT_PERIODS = 2.5
RESET_EVENT = "reset"
LOAD_EVENT = "load_mass"


@dataclass
class AnalysisReport:
    lines: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)


@dataclass(frozen=True)
class Segment:
    """States ``start`` to ``stop`` (exclusive) of a run: one stretch of the model under one
    load, from the run's start, a reset or a load change (``begins``) to the next."""

    index: int
    start: int
    stop: int
    begins: str  # "start", "reset" or "load change"
    crane: Crane  # the run's crane with the load in force
    halted_for: float = 0.0  # s without states before the next segment (a fault), else 0

    @property
    def indices(self) -> slice:
        return slice(self.start, self.stop)

    def __len__(self) -> int:
        return self.stop - self.start


def segments(run: Run) -> list[Segment]:
    """The run cut at resets (where the model's time ``t`` restarts) and at ``load_mass``
    events (the states logged after the event carry the new load); each with its crane."""
    n = len(run)
    base = run.crane()
    if n == 0:
        return []
    stamps = run.stamp_ns
    t = np.asarray(run.t, dtype=np.float64)
    cuts: dict[int, str] = {int(i) + 1: "reset" for i in np.flatnonzero(np.diff(t) < 0.0)}
    loads: list[tuple[int, float]] = []  # (first state under it, kg)
    for stamp, event in run.events:
        if event.get("event") != LOAD_EVENT:
            continue
        try:
            mass = float(event["value"])
        except (KeyError, TypeError, ValueError):
            raise RecordingError(
                run.path, f"a load_mass event at {stamp} ns has no number 'value': {event}"
            ) from None
        first = int(np.searchsorted(stamps, stamp, side="right"))
        loads.append((first, mass))
        if 0 < first < n:
            cuts.setdefault(first, "load change")
    bounds = [0, *sorted(cuts), n]
    spacing = float(np.median(np.diff(stamps))) if n > 1 else 0.0
    out = []
    for k, (start, stop) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        mass = float(base.load.mass)
        for first, value in loads:
            if first <= start:
                mass = value
        crane = base if mass == base.load.mass else with_load_mass(base, mass)
        gap = float(stamps[stop] - stamps[stop - 1]) if stop < n else 0.0
        halted = gap * 1e-9 if spacing > 0 and gap > HALT_PERIODS * spacing else 0.0
        out.append(Segment(k, start, stop, cuts.get(start, "start"), crane, halted))
    return out


def _fields(run: Run, part: slice) -> dict[str, np.ndarray]:
    return {name: values[part] for name, values in run.fields.items()}


def summary_lines(run: Run, segment: Segment | None = None) -> list[str]:
    """The lift summary of the recorded states (of one segment; default: all), as ``simulate``
    prints it."""
    part = segment.indices if segment is not None else slice(0, len(run))
    crane = segment.crane if segment is not None else run.crane()
    return summarize(_fields(run, part)).lines(crane)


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


def moved(run: Run, part: slice | None = None) -> bool:
    """Whether the trolley or the bridge moved during the run (or its states ``part``)."""
    part = part if part is not None else slice(None)
    return bool(
        np.ptp(run.trolley_position[part]) > TRAVEL_EPSILON
        or np.ptp(run.bridge_angle[part]) > TRAVEL_EPSILON
    )


def travel_lines(run: Run, segment: Segment | None = None) -> list[str]:
    """The trolley's and the bridge's motion and the swing they caused within a segment
    (default: the whole run); empty if neither moved."""
    part = segment.indices if segment is not None else slice(0, len(run))
    if not moved(run, part):
        return []
    time_s = run.time[part]
    trolley, bridge = run.trolley_position[part], run.bridge_angle[part]
    swing = np.degrees(swing_angles(run)[part])
    peak = np.max(np.abs(swing - swing[0]), axis=0)
    span = time_s[-1] - time_s[0]
    tail = time_s >= time_s[-1] - min(10.0, 0.2 * span)
    residual = np.ptp(swing[tail], axis=0) / 2.0
    work = run.travel_work[part]
    return [
        f"trolley: {trolley[0]:.3f} m -> {trolley[-1]:.3f} m, "
        f"peak speed {np.max(np.abs(run.trolley_speed[part])):.3f} m/s",
        f"bridge: {np.degrees(bridge[0]):.2f} deg -> {np.degrees(bridge[-1]):.2f} deg, peak "
        f"speed {np.degrees(np.max(np.abs(run.bridge_speed[part]))):.3f} deg/s",
        f"swing in the trolley frame, largest change from the start: along the bridge "
        f"{peak[0]:.3f} deg, across {peak[1]:.3f} deg",
        f"residual swing amplitude over the last {time_s[-1] - time_s[tail][0]:.1f} s: "
        f"along {residual[0]:.3f} deg, across {residual[1]:.3f} deg",
        f"work of the trolley and bridge drives: {(work[-1] - work[0]) / 1e3:.3f} kJ",
    ]


def stop_summaries(run: Run, segment: Segment) -> list[StopSummary]:
    """One :class:`StopSummary` per emergency stop in the segment, each over the states from
    the stop to the brake's release, the next stop or the segment's end, against the
    segment's load."""
    stamps = run.stamp_ns
    seg_from = int(stamps[segment.start])
    seg_to = int(stamps[segment.stop]) if segment.stop < len(run) else None
    brake = [
        (stamp, event.get("event"))
        for stamp, event in run.events
        if event.get("event") in (EMERGENCY_STOP_EVENT, RELEASE_BRAKE_EVENT)
    ]
    out = []
    for k, (stamp, kind) in enumerate(brake):
        if kind != EMERGENCY_STOP_EVENT or stamp < seg_from or (seg_to and stamp >= seg_to):
            continue
        later = [s for s, _ in brake[k + 1 :] if s > stamp]
        end = segment.stop
        if later:
            end = min(end, int(np.searchsorted(stamps, later[0], side="left")))
        part = slice(segment.start, max(end, segment.start))
        try:
            summary = stop_summary(
                segment.crane,
                (stamp - int(stamps[0])) * 1e-9,
                run.time[part],
                _fields(run, part),
                step=run.dt,
            )
        except ValueError as exc:
            raise RecordingError(run.path, str(exc)) from None
        if summary is not None:
            out.append(summary)
    return out


def emergency_stop_summary(run: Run) -> StopSummary | None:
    """The run's first emergency stop, within its segment (None if it had none)."""
    for segment in segments(run):
        found = stop_summaries(run, segment)
        if found:
            return found[0]
    return None


def static_tangent_angles(
    run: Run,
    pulley: str,
    samples: int = STATIC_SAMPLES,
    parts: list[Segment] | None = None,
) -> StaticCurves:
    """Hoisting height, slack- and tight-side angles of ``pulley`` at static equilibrium, at
    ``samples`` recorded states spread over the run (states where it fails are left out),
    each solved with its segment's load.

    The state records the static pose but not its tangent points, so the equilibrium
    (``Simulator.equilibrium`` at the recorded drum angle and speed, about 2 ms each) is
    solved on the crane the run had (:meth:`Run.crane`), at most ``samples`` times whatever
    the run's length."""
    from crane_dynamics.errors import CraneFault
    from crane_dynamics.model.simulator import Simulator

    parts = parts if parts is not None else segments(run)
    column = run.pulley_ids.index(pulley)
    picked = np.unique(np.linspace(0, len(run) - 1, samples).astype(int))
    heights, slack, tight = [], [], []
    for segment in parts:
        inside = picked[(picked >= segment.start) & (picked < segment.stop)]
        if inside.size == 0:
            continue
        sim = Simulator(segment.crane)
        sim.reset()
        for i in inside:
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


def report_lines(run: Run, parts: list[Segment]) -> list[str]:
    """The summary of every segment (one segment: as ``simulate`` prints it)."""

    def of(segment: Segment) -> list[str]:
        lines = summary_lines(run, segment) + travel_lines(run, segment)
        for stop in stop_summaries(run, segment):
            lines += stop.lines()
        return lines

    if len(parts) == 1:
        return of(parts[0])
    out = [
        f"{len(parts)} segments (cut at resets and load changes; each summarised against "
        "its own load):"
    ]
    for segment in parts:
        time_s = run.time[segment.indices]
        out.append(
            f"segment {segment.index + 1} of {len(parts)}, from {segment.begins}: "
            f"{time_s[0]:.1f} s to {time_s[-1]:.1f} s, {len(segment)} states, load "
            f"{segment.crane.load.mass:.0f} kg"
            + (
                f"; no states for {segment.halted_for:.1f} s before the next (the node halts "
                "on a model fault until ~/reset)"
                if segment.halted_for
                else ""
            )
        )
        out += [f"  {line}" for line in of(segment)]
    return out


def analyze(
    path: str | Path,
    out_dir: str | Path,
    *,
    pulley: str | None = None,
    equaliser: str | None = None,
    csv: bool = True,
    progress: bool = False,
    on_file: Callable[[Path], None] | None = None,
    timings: dict[str, float] | None = None,
) -> AnalysisReport:
    """Load ``path``, write the plots (and CSV, and ``summary.txt``) into ``out_dir``.

    ``timings``, if given, receives the seconds each stage took (for bench/bench_analysis.py)."""
    clock = _Stages(timings)
    run = load_run(path, progress=progress, inputs=False)
    clock.done("load")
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
    parts = segments(run)
    bounds = [(segment.start, segment.stop) for segment in parts]
    head = [
        f"{run.path}: {len(run)} states over {run.time[-1]:.1f} s"
        + ("" if run.complete else " (file not finished: read up to its last chunk)"),
        f"equaliser pulley: {eq}",
    ]
    report.lines = head + report_lines(run, parts)
    clock.done("summary")
    # The CSV is formatted in a child process while the figures are drawn (both are CPU-bound
    # and neither needs the other).
    table = _CsvJob(run, out / "states.csv") if csv else None
    try:
        static = static_tangent_angles(run, chosen, parts=parts)
        clock.done("static path (Figs. 18-19)")
        report.files.extend(_figures(run, out, parts, bounds, pulley, eq, static, on_file))
    except BaseException:
        if table is not None:
            table.abandon()
        raise
    clock.done("figures")
    if table is not None:
        report.files.append(table.result())
        if on_file is not None:
            on_file(report.files[-1])
        clock.done("CSV (after the figures)")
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


CSV_ROWS_PER_WRITE = 256


def _figures(
    run: Run,
    out: Path,
    parts: list[Segment],
    bounds: list[tuple[int, int]],
    pulley: str | None,
    eq: str,
    static: StaticCurves,
    on_file: Callable[[Path], None] | None,
) -> list[Path]:
    """Every figure; their paths."""
    files = write_plots(
        run, out, pulley=pulley, equaliser=eq, on_figure=on_file, static=static, segments=bounds
    )
    stops = [stop.stop_time for segment in parts for stop in stop_summaries(run, segment)]
    return files + write_travel_plots(
        run,
        out,
        np.degrees(swing_angles(run)),
        stop_times=stops,
        on_figure=on_file,
        segments=bounds,
    )


def write_csv(path: Path, names: list[str], matrix: np.ndarray) -> Path:
    """The state table as CSV, byte for byte as ``np.savetxt(fmt="%.9g", delimiter=",")``
    with a header writes it (the format of ``simulate --csv``): a block of rows formatted at a
    time, to a temporary name renamed when complete. Raises RecordingError."""
    from crane_dynamics.outputs import replace_atomically

    row = ",".join(["%.9g"] * matrix.shape[1]) + "\n"
    try:
        with replace_atomically(path) as handle:
            handle.write(",".join(names) + "\n")
            for start in range(0, matrix.shape[0], CSV_ROWS_PER_WRITE):
                block = matrix[start : start + CSV_ROWS_PER_WRITE]
                handle.write((row * block.shape[0]) % tuple(block.ravel().tolist()))
    except OSError as exc:
        raise RecordingError(path, f"cannot write CSV ({exc.strerror or exc})") from None
    return path


def _csv_child(path: Path, names: list[str], matrix: np.ndarray, pipe: Any) -> None:
    try:
        write_csv(path, names, matrix)
        pipe.send(None)
    except RecordingError as exc:
        pipe.send(str(exc.args[-1]) if exc.args else str(exc))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, never lost
        pipe.send(f"{type(exc).__name__}: {exc}")
    finally:
        pipe.close()


class _CsvJob:
    """:func:`write_csv` in a forked child process (where the platform forks), else at
    :meth:`result`. The table is built first, so a mismatched file fails here."""

    def __init__(self, run: Run, path: Path):
        import multiprocessing

        self.path = path
        self.names, self.matrix = run.table()
        self._process: Any = None
        if "fork" in multiprocessing.get_all_start_methods():
            context = multiprocessing.get_context("fork")
            self._pipe, child = context.Pipe(duplex=False)
            path.parent.mkdir(parents=True, exist_ok=True)
            self._process = context.Process(
                target=_csv_child, args=(path, self.names, self.matrix, child), daemon=True
            )
            self._process.start()
            child.close()

    def abandon(self) -> None:
        """Stop the child (the analysis failed): no CSV, and no temporary file left."""
        if self._process is None:
            return
        self._process.terminate()
        self._process.join()
        self._pipe.close()
        for temp in self.path.parent.glob(f".{self.path.name}.*.part"):
            temp.unlink(missing_ok=True)

    def result(self) -> Path:
        """The written path; RecordingError if it could not be written."""
        if self._process is None:
            return write_csv(self.path, self.names, self.matrix)
        try:
            message = self._pipe.recv()
        except EOFError:
            message = f"the CSV writer ended with exit code {self._process.exitcode}"
        finally:
            self._process.join()
            self._pipe.close()
        if message is not None:
            raise RecordingError(self.path, message)
        return self.path


def written_files(csv: bool) -> int:
    """How many files :func:`analyze` writes (the progress bar's total): the 8 figures of the
    paper, the 3 travel figures, the CSV and the summary."""
    return 8 + 3 + (1 if csv else 0) + 1


class _Stages:
    """Wall and CPU time per stage into a dict, if one is given (``stage`` and
    ``stage (CPU)``)."""

    def __init__(self, into: Mapping[str, float] | None):
        self._into: Any = into
        self._last = (time.perf_counter(), time.process_time())

    def done(self, stage: str) -> None:
        now = (time.perf_counter(), time.process_time())
        if self._into is not None:
            self._into[stage] = now[0] - self._last[0]
            self._into[f"{stage} (CPU)"] = now[1] - self._last[1]
        self._last = now
