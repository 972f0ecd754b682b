"""crane-dynamics simulate: a short drum-driven lift through the command line."""

from __future__ import annotations

import csv
import subprocess
import sys

import numpy as np
import pytest
import yaml

import crane_dynamics as cd
from crane_dynamics import table

pytestmark = pytest.mark.slow


def test_simulate_writes_the_table_and_the_summary(tmp_path, repo_root):
    scenario = tmp_path / "short.yaml"
    scenario.write_text(
        yaml.safe_dump(
            {
                "name": "short",
                "crane": str(repo_root / "config" / "polar_crane.yaml"),
                "start": {"at_equilibrium": True},
                "step": 0.05,
                "output_period": 0.1,
                "drive": {
                    "mode": "drum_speed",
                    "profile": "trapezoid",
                    "peak": 0.9,
                    "ramp": 2.0,
                    "distance": 9.0,
                    "settle": 1.0,
                },
            }
        )
    )
    out = tmp_path / "run.csv"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "crane_dynamics.cli",
            "simulate",
            str(scenario),
            "--csv",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert "lateral deviation per 10 m of lift" in result.stdout
    assert "rope-length error" in result.stdout
    crane = cd.load_crane(repo_root / "config" / "polar_crane.yaml")
    with open(out, newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == table.columns(crane)
    data = np.array(rows[1:], dtype=float)
    # 13 s of profile at 10 Hz plus the start row.
    assert len(data) == 131
    t, drum_angle = data[:, 0], data[:, rows[0].index("drum_angle")]
    assert drum_angle[-1] == pytest.approx(9.0, rel=1e-3)
    # The hook rises by the wound rope over the 12 falls: 2 ends * r * angle / 12.
    rise = data[-1, rows[0].index("hoist_height")]
    assert rise == pytest.approx(2 * crane.drum.pitch_radius * 9.0 / 12, rel=3e-3)
    assert np.all(np.diff(t) > 0)


def test_simulate_help():
    result = subprocess.run(
        [sys.executable, "-m", "crane_dynamics.cli", "simulate", "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0 and "--config" in result.stdout
