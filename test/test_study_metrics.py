"""Per-case metrics: nominal reproduction, the swing period, faults and invalid cases as rows."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import missing

from crane_dynamics.scenario import SummaryBuilder, load_scenario, run_scenario

pytest.importorskip("pandas", reason=missing("pandas"))
pytest.importorskip("pyarrow", reason=missing("pyarrow"))
pytest.importorskip("dask", reason=missing("dask"))
pytest.importorskip("distributed", reason=missing("distributed"))

from crane_dynamics.study import evaluate_case, load_study, run
from crane_dynamics.study.config import Case
from crane_dynamics.study.metrics import swing_period

pytestmark = []

DATA = Path(__file__).resolve().parent / "data" / "studies"


def test_zero_tolerances_reproduce_the_nominal_lift_exactly():
    """Every case of a study whose tolerances are all zero is the nominal lift, bit for bit,
    as `crane-dynamics simulate` computes it (run_scenario and SummaryBuilder directly)."""
    study = load_study(DATA / "zero_tolerance.yaml")
    frame = run(study)
    assert list(frame["status"]) == ["ok"] * 3

    scenario = load_scenario(DATA / "short_lift.yaml")
    builder = SummaryBuilder()
    for record in run_scenario(scenario):
        if record.is_output:
            builder.add(record.state)
    nominal = builder.build()
    assert (frame["static_deviation_per_10m"] == nominal.static_deviation_per_10m).all()
    assert (frame["dynamic_deviation_per_10m"] == nominal.dynamic_deviation_per_10m).all()
    assert (frame["lift"] == nominal.lift).all()
    assert (frame["rope_length_error"] == nominal.max_rope_length_error).all()
    for span, peak in zip(study.crane.span_names, nominal.peak_tensions):
        assert (frame[f"peak_tension[{span}]"] == peak).all()
    for pulley, peak in zip(study.crane.pulley_ids, nominal.peak_pulley_speeds):
        assert (frame[f"peak_pulley_speed[{pulley}]"] == peak).all()
    assert (frame["peak_tension"] == nominal.peak_tensions.max()).all()
    # The nominal row (every field at its file value) is the same again.
    nominal_row = evaluate_case(study, study.nominal_case())
    for column in ("static_deviation_per_10m", "swing_period", "swing_amplitude"):
        assert (frame[column] == nominal_row[column]).all()


def test_swing_period_of_a_damped_sinusoid():
    times = np.arange(0.0, 30.0, 0.2)
    swing = 0.05 * np.exp(-times / 40.0) * np.cos(2 * np.pi * times / 7.3 + 0.4)
    lateral = np.column_stack((0.01 + 0.8 * swing, 0.6 * swing))  # an oblique swing
    assert swing_period(times, lateral) == pytest.approx(7.3, rel=0.01)
    assert math.isnan(swing_period(times[:10], lateral[:10]))  # less than a half period


def test_swing_period_ignores_the_faster_rocking_of_the_block():
    """A 0.6 s rocking as large as the 8 s swing: averaged out over a quarter of the shortest
    pendulum period (4 s here), the swing's period remains."""
    times = np.arange(0.0, 40.0, 0.1)
    swing = 0.002 * np.sin(2 * np.pi * times / 8.0)
    rocking = 0.002 * np.sin(2 * np.pi * times / 0.6 + 1.0)
    lateral = np.column_stack((swing + rocking, 0.1 * swing))
    assert swing_period(times, lateral) < 1.0  # unfiltered: the rocking
    assert swing_period(times, lateral, shortest_period=4.0) == pytest.approx(8.0, rel=0.03)


def test_swing_period_of_the_lift_is_the_pendulums():
    """The block released off its equilibrium swings like a pendulum of the rope's length
    (from the trolley's sheaves, z = 0, to the centre of mass of block and load)."""
    study = load_study(DATA / "zero_tolerance.yaml")
    row = evaluate_case(study, study.nominal_case())
    crane = study.crane
    centre_z = -30.0 + crane.load.mass * crane.load.mount_point[2] / crane.total_mass
    pendulum = 2 * np.pi * math.sqrt(-centre_z / crane.gravity)
    assert row["swing_period"] == pytest.approx(pendulum, rel=0.05)
    assert 0.03 < row["swing_amplitude"] < 0.1  # the start is 67 mm off the equilibrium


def test_a_faulting_case_is_a_row_with_its_fault(tmp_path):
    """A two-block clearance the lift reaches half-way: the row says so, with the time and the
    metrics of the part of the lift that ran."""
    path = tmp_path / "fault.yaml"
    path.write_text(
        f"""
scenario: {DATA / "short_lift.yaml"}
grid:
  parameters:
    - {{field: limits.two_block_clearance, values: [0.3, 28.5]}}
""",
        encoding="utf-8",
    )
    study = load_study(path)
    frame = run(study)
    good, bad = frame.iloc[0], frame.iloc[1]
    assert good["status"] == "ok" and good["fault"] == ""
    assert bad["status"] == "fault" and bad["fault"] == "two_block"
    assert "two-blocking" in bad["message"]
    assert 0.0 < bad["fault_time"] < 11.0
    assert 0.0 < bad["lift"] < good["lift"]
    assert np.isfinite(bad["peak_tension"])


def test_a_value_the_crane_file_rejects_is_an_invalid_row():
    study = load_study(DATA / "zero_tolerance.yaml")
    values = dict(study.nominal_case().values)
    values["efficiency"] = 1.02
    row = evaluate_case(study, Case(0, tuple(values.items())))
    assert row["status"] == "invalid"
    assert "efficiency = 1.02" in row["message"] and "<= 1" in row["message"]
    assert math.isnan(row["static_deviation_per_10m"])
