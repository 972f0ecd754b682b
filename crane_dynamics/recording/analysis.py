"""``crane-dynamics analyze``: plots, CSV export and the lift summary of a run file.

The summary is the scenario runner's (:class:`crane_dynamics.scenario.SummaryBuilder`), fed
with the recorded states, so a recording and ``crane-dynamics simulate`` report the same
figures: the largest lateral deviation per 10 m of lift (dynamic and static paths) against the
5 mm requirement, peak tensions and pulley speeds, and the rope-length error.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from crane_dynamics.recording.errors import RecordingError
from crane_dynamics.recording.plots import equaliser_pulley, write_plots
from crane_dynamics.recording.reader import Run, load_run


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


def analyze(path: str | Path, out_dir: str | Path, *, pulley: str | None = None,
            equaliser: str | None = None, csv: bool = True, progress: bool = False,
            on_file: Callable[[Path], None] | None = None) -> AnalysisReport:
    """Load ``path``, write the plots (and CSV, and ``summary.txt``) into ``out_dir``."""
    run = load_run(path, progress=progress, inputs=False)
    if len(run) == 0:
        raise RecordingError(path, "has no recorded states")
    out = Path(out_dir)
    report = AnalysisReport()
    eq = equaliser or equaliser_pulley(run)
    report.files.extend(write_plots(run, out, pulley=pulley, equaliser=eq, on_figure=on_file))
    if csv:
        report.files.append(run.to_csv(out / "states.csv"))
        if on_file is not None:
            on_file(report.files[-1])
    head = [f"{run.path}: {len(run)} states over {run.time[-1]:.1f} s"
            + ("" if run.complete else " (file not finished: read up to its last chunk)"),
            f"equaliser pulley: {eq}"]
    report.lines = head + summary_lines(run)
    summary_path = out / "summary.txt"
    try:
        summary_path.write_text("\n".join(report.lines) + "\n", encoding="utf-8")
    except OSError as exc:
        raise RecordingError(summary_path, f"cannot write ({exc.strerror})") from None
    report.files.append(summary_path)
    if on_file is not None:
        on_file(summary_path)
    return report
