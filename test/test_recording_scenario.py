"""``simulate --out``: scenario runs recorded through open_scenario_recorder, re-simulated."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from recording_helpers import record_scenario

from crane_dynamics.recording.reader import load_run
from crane_dynamics.recording.resimulate import resimulate

pytestmark = pytest.mark.slow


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
