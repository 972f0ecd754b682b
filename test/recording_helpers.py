"""Helpers for the recording tests: a short scenario recorded through open_scenario_recorder,
and a drum-speed run recorded with RunRecorder as the node records it. No rclpy."""

from __future__ import annotations

from pathlib import Path

from conftest import REPO

import crane_dynamics as cd
from crane_dynamics.recording import open_scenario_recorder
from crane_dynamics.recording.recorder import RunRecorder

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


CONFIG = REPO / "config" / "polar_crane.yaml"
DT = 0.01
STEPS = 120  # 1.2 s, states published every 2 steps (50 Hz)
EVERY = 2


def record_drum_run(path: Path, crane: cd.Crane, steps: int = STEPS) -> list[cd.CraneState]:
    """Drive the model like the node does and record it; return the recorded states."""
    sim = cd.Simulator(crane)
    states = []
    with RunRecorder(
        path,
        crane,
        CONFIG.read_text(),
        {"source": "test", "steps": steps},
        dt=DT,
        simulator={"track_equilibrium": True},
    ) as rec:
        state = sim.reset(at_equilibrium=True)
        rec.record_reset(0, None, True)
        rec.record_state(state)
        states.append(state)
        for k in range(steps):
            stamp = rec.stamp_ns(k * DT)
            command = 0.6 if k < steps // 2 else -0.3
            if k % 10 == 0:
                rec.record_command(stamp, command)
            rec.record_applied(stamp, command)
            state = sim.step(command, DT)
            if (k + 1) % EVERY == 0:
                rec.record_state(state, rec.stamp_ns((k + 1) * DT))
                states.append(state)
    return states
