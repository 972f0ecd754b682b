"""``crane-dynamics analyze``: plots, CSV export and the lift summary of a run file.

The summary is the scenario runner's (:class:`crane_dynamics.scenario.SummaryBuilder`), fed
with the recorded states, so a recording and ``crane-dynamics simulate`` report the same
figures: the largest lateral deviation per 10 m of lift (dynamic and static paths) against the
5 mm requirement, peak tensions and pulley speeds, and the rope-length error.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from crane_dynamics.errors import RecordingError
from crane_dynamics.recording.plots import StaticCurves, equaliser_pulley, write_plots
from crane_dynamics.recording.reader import Run, load_run

STATIC_SAMPLES = 100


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


def static_tangent_angles(run: Run, pulley: str, samples: int = STATIC_SAMPLES
                          ) -> StaticCurves:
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
            state = sim.equilibrium(drum_angle=float(run.drum_angle[i]),
                                    drum_speed=float(run.drum_speed[i]))
        except CraneFault:
            continue
        heights.append(run.hoist_height[i])
        slack.append(state.pulley_slack_angles[column])
        tight.append(state.pulley_tight_angles[column])
    return StaticCurves(np.asarray(heights), np.asarray(slack), np.asarray(tight))


def analyze(path: str | Path, out_dir: str | Path, *, pulley: str | None = None,
            equaliser: str | None = None, csv: bool = True, progress: bool = False,
            on_file: Callable[[Path], None] | None = None) -> AnalysisReport:
    """Load ``path``, write the plots (and CSV, and ``summary.txt``) into ``out_dir``."""
    run = load_run(path, progress=progress, inputs=False)
    if len(run) == 0:
        raise RecordingError(path, "has no recorded states" + (
            f"; to make a finished copy: crane-dynamics repair {path}" if not run.complete
            else ""))
    out = Path(out_dir)
    report = AnalysisReport()
    eq = equaliser or equaliser_pulley(run)
    chosen = str(pulley) if pulley is not None else eq
    for pid in (eq, chosen):
        if pid not in run.pulley_ids:
            raise RecordingError(run.path, f"has no pulley {pid!r} (pulleys: "
                                 f"{', '.join(run.pulley_ids)})")
    static = static_tangent_angles(run, chosen)
    report.files.extend(write_plots(run, out, pulley=pulley, equaliser=eq, on_figure=on_file,
                                    static=static))
    if csv:
        report.files.append(run.to_csv(out / "states.csv"))
        if on_file is not None:
            on_file(report.files[-1])
    head = [f"{run.path}: {len(run)} states over {run.time[-1]:.1f} s"
            + ("" if run.complete else " (file not finished: read up to its last chunk)"),
            f"equaliser pulley: {eq}"]
    report.lines = head + summary_lines(run)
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
