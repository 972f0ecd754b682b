"""``analyze`` segment by segment, on a recorded node run (test/data/segments_run.mcap, made by
test/data/make_segments_mcap.py): hoisting under 100 t, a ``load_mass`` change to 50 t while
hoisting, an emergency stop, a ``~/reset``, hoisting again.

References the analysis does not compute: each segment's lift against the rope the duplex
drum wound over the 12 falls (2 r dtheta / 12, from the recorded drum angle), its duration
against the log times, the stop's dynamic factor against the rigid-body 1 - a/g of the load
in force, the static span tensions against that load's weight shared by 12 falls.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from crane_dynamics.errors import RecordingError
from crane_dynamics.recording import plots
from crane_dynamics.recording.analysis import (
    analyze,
    report_lines,
    segments,
    stop_summaries,
    summary_lines,
    written_files,
)
from crane_dynamics.recording.reader import load_run

pytestmark: list[pytest.MarkDecorator] = []

RUN = Path(__file__).resolve().parent / "data" / "segments_run.mcap"
DRUM_RADIUS = 0.65  # m, config/polar_crane.yaml
FALLS = 12


@pytest.fixture(scope="module")
def run():
    return load_run(RUN)


def test_the_run_is_cut_at_the_load_change_and_the_reset(run):
    parts = segments(run)
    assert [p.begins for p in parts] == ["start", "load change", "reset"]
    assert [p.crane.load.mass for p in parts] == [100000.0, 50000.0, 50000.0]
    assert parts[0].start == 0 and parts[-1].stop == len(run)
    assert all(a.stop == b.start for a, b in zip(parts[:-1], parts[1:], strict=True))
    # The load change: its event lies between the segments' states.
    (load_stamp,) = [s for s, e in run.events if e.get("event") == "load_mass"]
    assert run.stamp_ns[parts[1].start - 1] <= load_stamp < run.stamp_ns[parts[1].start]
    # The reset: the model's time starts again.
    assert run.t[parts[2].start] < run.t[parts[2].start - 1]
    assert all(p.halted_for == 0.0 for p in parts)


def _figure(lines: list[str], prefix: str) -> str:
    (line,) = [line for line in lines if line.startswith(prefix)]
    return line


def test_each_segment_lifts_what_its_drum_wound(run):
    for part in segments(run):
        lines = summary_lines(run, part)
        words = _figure(lines, "lift:").split()
        lift, seconds = float(words[1]), float(words[4])
        angle = run.drum_angle[part.indices]
        wound = 2 * DRUM_RADIUS * (angle.max() - angle[0]) / FALLS
        assert lift == pytest.approx(wound, rel=0.01, abs=2e-3)  # the printed mm
        stamps = run.stamp_ns[part.indices]
        assert seconds == pytest.approx((stamps[-1] - stamps[0]) * 1e-9, abs=0.05)


def test_the_stop_is_measured_against_the_load_in_force(run):
    parts = segments(run)
    assert stop_summaries(run, parts[0]) == [] and stop_summaries(run, parts[2]) == []
    (stop,) = stop_summaries(run, parts[1])
    crane = parts[1].crane
    assert stop.load_mass == 50000.0
    assert stop.weight == pytest.approx(crane.total_mass * crane.gravity)
    # At rest the 12 falls share the load's weight (within their angles, 0.2 %).
    np.testing.assert_allclose(stop.static_tensions, stop.weight / FALLS, rtol=2e-3)
    # The hook's rise per drum radian while hoisting steadily before the stop.
    part = parts[1].indices
    moving = (run.time[part] < stop.stop_time - 0.2) & (run.drum_speed[part] > 0.79)
    rise = np.gradient(run.hook_position[part, 2], run.time[part])
    rate = rise[moving] / run.drum_speed[part][moving]
    a = crane.drum.brake_deceleration * float(np.mean(rate))
    assert stop.dynamic_factor == pytest.approx(1.0 - a / crane.gravity, abs=1e-3)
    assert stop.dynamic_factor < 1.0
    # Against the 100 t at the start the lowest tension would read about half of static.
    assert 0.9 < stop.lowest_ratio < 1.0


def test_the_summary_lists_every_segment(run):
    lines = report_lines(run, segments(run))
    assert lines[0].startswith("3 segments")
    heads = [line for line in lines if line.startswith("segment ")]
    assert len(heads) == 3
    assert "from load change" in heads[1] and "load 50000 kg" in heads[1]
    assert "from reset" in heads[2]
    assert sum(line.startswith("  lift:") for line in lines) == 3
    assert sum("dynamic factor phi" in line for line in lines) == 1
    assert not any("trolley:" in line for line in lines)  # the trolley never moved


def test_lines_break_between_segments(run):
    bounds = [(p.start, p.stop) for p in segments(run)]
    x, y = plots._curve(run.time, run.hook_position[:, 2], bounds)
    gaps = np.flatnonzero(np.isnan(y))
    assert gaps.size == len(bounds) - 1
    assert np.all(np.isnan(x[gaps]))
    assert y.size == len(run) + gaps.size  # short curves are drawn in full
    # Thinned, a long curve keeps its breaks and each segment's extremes.
    n = 3 * plots.MAX_POINTS
    t = np.arange(n, dtype=float)
    wave = np.sin(t / 50.0)
    tx, ty = plots._curve(t, wave, [(0, n // 3), (n // 3, n)])
    assert tx.size <= plots.MAX_POINTS + 1 and np.isnan(ty).sum() == 1
    first = ty[: int(np.flatnonzero(np.isnan(ty))[0])]
    assert first.max() == wave[: n // 3].max() and first.min() == wave[: n // 3].min()


@pytest.mark.slow  # the figures twice: 10-25 s on two busy cores
def test_analyze_writes_the_files_it_counts(run, tmp_path):
    for csv in (True, False):
        seen: list[Path] = []
        report = analyze(RUN, tmp_path / str(csv), csv=csv, on_file=seen.append)
        assert len(seen) == written_files(csv) == len(report.files)
        text = (tmp_path / str(csv) / "summary.txt").read_text()
        assert "3 segments" in text and text.count("\n  lift:") == 3
    # The CSV, written by a child process while the figures are drawn, is Run.to_csv's.
    written = (tmp_path / "True" / "states.csv").read_bytes()
    assert written == run.to_csv(tmp_path / "expected.csv").read_bytes()
    # A CSV that cannot be written is one error naming it, and leaves no temporary file.
    blocked = tmp_path / "blocked"
    (blocked / "states.csv").mkdir(parents=True)
    with pytest.raises(RecordingError, match="states.csv.*cannot write CSV"):
        analyze(RUN, blocked)
    assert not list(blocked.glob(".states.csv.*"))


def test_the_array_summary_is_the_builders(run):
    """summarize (arrays, what analyze uses) against SummaryBuilder (state by state, what
    simulate uses) on every segment's states."""
    from crane_dynamics.scenario import SummaryBuilder, summarize

    for part in segments(run):
        builder = SummaryBuilder()
        for i in range(part.start, part.stop):
            builder.add(run.state(i))
        expected = builder.build()
        got = summarize({name: values[part.indices] for name, values in run.fields.items()})
        for name in ("lift", "dynamic_deviation_per_10m", "static_deviation_per_10m"):
            assert getattr(got, name) == pytest.approx(getattr(expected, name), rel=1e-12)
        np.testing.assert_array_equal(got.peak_tensions, expected.peak_tensions)
        np.testing.assert_array_equal(got.peak_pulley_speeds, expected.peak_pulley_speeds)
        assert got.max_rope_length_error == expected.max_rope_length_error
        assert (got.start_time, got.final_time) == (expected.start_time, expected.final_time)
        assert got.lines(part.crane) == expected.lines(part.crane)


def test_the_csv_is_the_simulate_format_byte_for_byte(run, tmp_path):
    """analysis.write_csv (blocks of rows) against numpy's savetxt of the same table
    (Run.to_csv: "%.9g", the format of simulate --csv)."""
    from crane_dynamics.recording.analysis import write_csv

    names, matrix = run.table()
    ours = write_csv(tmp_path / "ours.csv", names, matrix).read_bytes()
    assert ours == run.to_csv(tmp_path / "savetxt.csv").read_bytes()
    assert ours.count(b"\n") == len(run) + 1


class _Timeline:
    """What segments() reads of a run: stamps, model times, events and the crane."""

    def __init__(self, crane, stamps_s, t, events=()):
        self.path = RUN
        self.stamp_ns = (np.asarray(stamps_s) * 1e9).astype(np.int64)
        self.t = np.asarray(t, dtype=float)
        self.events = list(events)
        self._crane = crane

    def __len__(self) -> int:
        return int(self.stamp_ns.size)

    def crane(self):
        return self._crane


def test_a_halt_before_a_reset_is_measured(example_crane):
    """A model fault halts the node: no states until ~/reset, where the model's time starts
    again. The segment before says for how long its states stopped."""
    stamps = [0.0, 0.1, 0.2, 0.3, 3.3, 3.4, 3.5]
    t = [0.0, 0.1, 0.2, 0.3, 0.0, 0.1, 0.2]  # the reset at 3.3 s
    load = (int(0.15e9), {"event": "load_mass", "value": 20000.0})
    parts = segments(_Timeline(example_crane, stamps, t, [load]))  # type: ignore[arg-type]
    assert [(p.start, p.stop, p.begins) for p in parts] == [
        (0, 2, "start"),
        (2, 4, "load change"),
        (4, 7, "reset"),
    ]
    assert [p.crane.load.mass for p in parts] == [example_crane.load.mass, 20000.0, 20000.0]
    assert parts[0].halted_for == 0.0 and parts[2].halted_for == 0.0
    assert parts[1].halted_for == pytest.approx(3.0)
