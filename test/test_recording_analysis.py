"""analyze: plots exist and are not empty, CSV columns, summary; the CLI subcommands."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from recording_helpers import record_scenario

from crane_dynamics.recording.analysis import analyze
from crane_dynamics.recording.plots import drum_spans, equaliser_pulley
from crane_dynamics.recording.reader import load_run

pytestmark = pytest.mark.slow

FIGURES = [
    "fig12_fore_aft.png",
    "fig13_lateral.png",
    "fig14_pulley_speeds.png",
    "fig15_equaliser_pulley.png",
    "fig16_drum_tensions.png",
    "fig17_drum_entry_angles.png",
    "fig18_slack_angle.png",
    "fig19_tight_angle.png",
    "travel_motion.png",
    "swing_trolley_frame.png",
    "tension_peaks.png",
]


@pytest.fixture(scope="module")
def lift(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out, _ = record_scenario(tmp_path_factory.mktemp("lift"), "hoist_speed")
    return out


def _not_blank_png(path: Path) -> None:
    import matplotlib.image as mpimg

    assert path.stat().st_size > 5_000
    image = mpimg.imread(path)
    assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 300
    # Something was drawn: the image is not one flat colour (lines, labels, legend).
    assert np.std(image[..., :3]) > 0.05


def test_min_max_thinning_keeps_the_extremes() -> None:
    from crane_dynamics.recording.plots import MAX_POINTS, _thin

    x = np.arange(100_000, dtype=float)
    y = np.sin(x / 50.0) * (1 + x / 1e5)
    y[12_345] = 7.0
    y[54_321] = -9.0
    tx, ty = _thin(x, y)
    assert tx.size <= MAX_POINTS and np.all(np.diff(tx) > 0)
    assert ty.max() == 7.0 and ty.min() == -9.0
    small = np.arange(10.0)
    assert _thin(small, small)[0] is small


def test_equaliser_and_drum_spans_of_the_example_crane(lift: Path) -> None:
    run = load_run(lift)
    assert equaliser_pulley(run) == "6"
    assert drum_spans(run) == ["left-1", "11-right"]


def test_static_tangent_angles_match_the_recorded_static_pose(lift: Path) -> None:
    """The static curves of Figs. 18-19 come from equilibria at the recorded drum angles; the
    same equilibria reproduce the recorded static pose (so they are the static model's)."""
    from crane_dynamics.recording.analysis import static_tangent_angles

    run = load_run(lift)
    curves = static_tangent_angles(run, "6", samples=5)
    heights, slack, tight = curves.heights, curves.slack, curves.tight
    assert heights.size == 5
    for angles in (slack, tight):
        assert np.all((angles >= 0) & (angles < 2 * np.pi))
    import crane_dynamics as cd

    sim = cd.Simulator(run.crane())
    sim.reset()
    i = len(run) - 1
    state = sim.equilibrium(
        drum_angle=float(run.drum_angle[i]), drum_speed=float(run.drum_speed[i])
    )
    np.testing.assert_allclose(state.hook_position, run.static_position[i], atol=1e-6)


def test_analyze_writes_plots_csv_and_summary(lift: Path, tmp_path: Path) -> None:
    run = load_run(lift)
    report = analyze(lift, tmp_path / "out", pulley="5")
    names = sorted(p.name for p in report.files)
    assert names == sorted(FIGURES + ["states.csv", "summary.txt"])
    for figure in FIGURES:
        _not_blank_png(tmp_path / "out" / figure)
    with open(tmp_path / "out" / "states.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    # The columns of `crane-dynamics simulate --csv` (crane_dynamics/table.py).
    from crane_dynamics import table

    assert header == table.columns(run.crane())
    assert len(body) == len(run)
    z = [float(r[header.index("hook_z")]) for r in body]
    np.testing.assert_allclose(z, run.hook_position[:, 2], rtol=1e-8)
    tension = [float(r[header.index("tension_left-1")]) for r in body]
    np.testing.assert_allclose(tension, run.tension("left-1"), rtol=1e-8)
    text = (tmp_path / "out" / "summary.txt").read_text()
    assert "lateral deviation per 10 m of lift" in text and "5 mm requirement" in text
    assert "equaliser pulley: 6" in text


def test_analyze_rejects_unknown_pulley(lift: Path, tmp_path: Path) -> None:
    from crane_dynamics.recording.errors import RecordingError

    with pytest.raises(RecordingError, match="no pulley '99'"):
        analyze(lift, tmp_path / "bad", pulley="99")


def test_cli_subcommands(lift: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    import argparse

    from crane_dynamics.recording.cli import add_commands

    parser = argparse.ArgumentParser(prog="crane-dynamics")
    add_commands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["resimulate", str(lift), "--quiet"])
    assert args.func(args) == 0
    assert "largest difference from the recorded states: 0 (identical)" in capsys.readouterr().out
    args = parser.parse_args(["analyze", str(lift), "--out", str(tmp_path / "cli"), "--quiet"])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "lateral deviation per 10 m of lift" in out
    assert (tmp_path / "cli" / "fig13_lateral.png").exists()
