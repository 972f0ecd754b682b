"""``simulate --out``: scenario runs recorded through open_scenario_recorder, re-simulated."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from crane_dynamics.recording import open_scenario_recorder
from crane_dynamics.recording.reader import load_run
from crane_dynamics.recording.resimulate import resimulate

REPO = Path(__file__).resolve().parents[1]

SCENARIO = """\
name: short_{mode}
crane: {crane}
start: {{hook_position: [0.0, 0.0, -30.0], at_equilibrium: false}}
step: 0.05
output_period: 0.1
drive:
  mode: {mode}
  profile: points
  points: [[0, 0], [1.0, {peak}], [2.0, {peak}], [3.0, 0]]
"""


def record_scenario(tmp_path: Path, mode: str) -> tuple[Path, list]:
    from crane_dynamics import load_crane
    from crane_dynamics.scenario import load_scenario, run_scenario

    source = tmp_path / f"{mode}.yaml"
    source.write_text(
        SCENARIO.format(
            mode=mode,
            crane=REPO / "config" / "polar_crane.yaml",
            peak=0.1 if mode == "hoist_speed" else 0.8,
        )
    )
    scenario = load_scenario(source)
    crane = load_crane(scenario.crane_path)
    out = tmp_path / f"{mode}.mcap"
    outputs = []
    with open_scenario_recorder(out, scenario, crane) as recorder:
        for record in run_scenario(scenario, crane):
            recorder.record_step(record)
            if record.is_output:
                outputs.append(record.state)
    return out, outputs


@pytest.mark.parametrize("mode", ["hoist_speed", "drum_speed"])
def test_scenario_recording_resimulates_exactly(tmp_path: Path, mode: str) -> None:
    out, outputs = record_scenario(tmp_path, mode)
    run = load_run(out)
    assert len(run) == len(outputs) == 31  # t = 0, 0.1, ..., 3.0
    np.testing.assert_array_equal(run.hook_position, [s.hook_position for s in outputs])
    assert run.drive == ("hook_height" if mode == "hoist_speed" else "drum_speed")
    assert run.run_info["scenario"] == f"short_{mode}"
    assert "drive:" in run.run_info["scenario_yaml"]
    result = resimulate(out)
    assert result.steps == 60 and result.states_compared == 31
    assert result.max_difference == 0.0, result.report()
