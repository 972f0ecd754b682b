"""Trolley travel, bridge slewing and the emergency stop in the tools: scenarios (strictly
checked), recordings that re-simulate exactly, old recordings that still load, and analyze.

Runs the real model; no rclpy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import needs

from crane_dynamics import load_crane
from crane_dynamics.drive import DRUM_SPEED, DriveInput, step
from crane_dynamics.errors import ConfigError
from crane_dynamics.model.simulator import Simulator
from crane_dynamics.recording import open_scenario_recorder
from crane_dynamics.recording.analysis import analyze, emergency_stop_summary, swing_angles
from crane_dynamics.recording.reader import load_run
from crane_dynamics.recording.resimulate import resimulate
from crane_dynamics.scenario import EMERGENCY_STOP, load_scenario, run_scenario

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[1]
CRANE = REPO / "config" / "polar_crane.yaml"
SCENARIOS = REPO / "config" / "scenarios"
REFERENCE = REPO / "test" / "data" / "reference_run.mcap"

# 6 s: hoisting at 0.05 m/s, the trolley out and back (points), the bridge turning, and the
# brake engaged at 4 s.
MOVING = f"""\
name: moving
crane: {CRANE}
start: {{hook_position: [0.0, 0.0, -30.0], at_equilibrium: true}}
step: 0.05
output_period: 0.1
drive:
  mode: hoist_speed
  profile: points
  points: [[0, 0], [1.0, 0.05], [6.0, 0.05]]
trolley:
  profile: points
  points: [[0, 0], [2.0, 0.2], [4.0, 0.2], [6.0, 0.0]]
bridge:
  profile: trapezoid
  peak: 0.01
  ramp: 2.0
  distance: 0.03
emergency_stop: 4.0
"""


def write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def record(tmp_path: Path, text: str) -> tuple[Path, list]:
    scenario = load_scenario(write(tmp_path, text))
    crane = load_crane(scenario.crane_path)
    out = tmp_path / "run.mcap"
    records = []
    with open_scenario_recorder(out, scenario, crane) as recorder:
        for item in run_scenario(scenario, crane):
            recorder.record_step(item)
            records.append(item)
    return out, records


# ---------------------------------------------------------------------------- scenarios


def test_the_shipped_travel_scenarios_load_as_described() -> None:
    move = load_scenario(SCENARIOS / "trolley_move.yaml")
    assert move.drive.trolley is not None and move.drive.bridge is None
    assert move.drive.trolley.distance(move.duration) == pytest.approx(5.0, rel=1e-12)
    slew = load_scenario(SCENARIOS / "slew.yaml")
    assert slew.drive.bridge is not None
    assert np.degrees(slew.drive.bridge.distance(slew.duration)) == pytest.approx(30.0, abs=1e-3)
    stop = load_scenario(SCENARIOS / "emergency_stop.yaml")
    assert stop.emergency_stop == 30.0 and stop.drive.trolley is None
    # The run lasts as long as its longest profile.
    assert move.duration == max(move.drive.profile.duration, move.drive.trolley.duration)


@pytest.mark.parametrize(
    ("extra", "field", "reason"),
    [
        ("trolley: fast\n", "trolley", "must be a mapping"),
        (
            "trolley: {profile: trapezoid, ramp: 1.0, distance: 1.0}\n",
            "trolley.peak",
            "must be a finite number",
        ),
        (
            "bridge: {profile: points, points: [[1, 0], [2, 0.01]]}\n",
            "bridge.points[0][0]",
            "must be 0",
        ),
        ("bridge: {profile: spline}\n", "bridge.profile", "must be trapezoid or points"),
        ("emergency_stop: 99.0\n", "emergency_stop", "must be before the end of the run"),
        ("emergency_stop: -1.0\n", "emergency_stop", "must be >= 0"),
        ("emergency_stop: .nan\n", "emergency_stop", "must be a finite number"),
    ],
)
def test_bad_travel_sections_are_one_line_naming_the_field(
    tmp_path: Path, extra: str, field: str, reason: str
) -> None:
    base = MOVING.split("trolley:")[0]
    with pytest.raises(ConfigError) as caught:
        load_scenario(write(tmp_path, base + extra))
    assert caught.value.field == field and reason in str(caught.value)
    assert "\n" not in str(caught.value) and str(tmp_path) in str(caught.value)


def test_scenario_steps_the_trolley_and_bridge_and_engages_the_brake(tmp_path: Path) -> None:
    scenario = load_scenario(write(tmp_path, MOVING))
    records = list(run_scenario(scenario))
    inputs = [r.input for r in records[1:]]
    assert len(inputs) == 120
    # The input of the step ending at t carries the profiles' speeds at t (here t = 2 s).
    assert inputs[39].trolley_speed == pytest.approx(0.2) and inputs[-1].trolley_speed == 0.0
    assert inputs[39].bridge_speed == pytest.approx(0.01)
    # The brake engages before the first step starting at 4.0 s (step 81 ends at 4.05 s).
    stopped = [k for k, r in enumerate(records) if r.events]
    assert stopped == [81] and records[81].events == (EMERGENCY_STOP,)
    assert not records[80].state.brake_engaged and records[81].state.brake_engaged
    final = records[-1].state
    # The trolley went out under a profile whose integral is 0.6 m; it follows its request
    # (at its acceleration limit) lagging by at most a step's travel (0.2 m/s * 0.05 s).
    assert final.trolley_position == pytest.approx(scenario.drive.trolley.distance(6.0), abs=0.01)
    assert final.bridge_angle == pytest.approx(0.03, abs=0.01 * 0.05)
    # Held by the brake: the drum is at rest at the end whatever the hoist drive asks.
    assert final.drum_speed == 0.0


def test_drive_step_passes_the_travel_speeds_like_the_simulator_call(example_crane) -> None:
    a, b = Simulator(example_crane), Simulator(example_crane)
    a.reset(at_equilibrium=True)
    b.reset(at_equilibrium=True)
    for _ in range(20):
        via_drive = step(
            a, DriveInput(DRUM_SPEED, 0.3, trolley_speed=0.1, bridge_speed=-0.004), 0.05
        )
        direct = b.step(0.3, 0.05, trolley_speed=0.1, bridge_speed=-0.004)
    assert via_drive.trolley_position > 0.0 and via_drive.bridge_angle < 0.0
    np.testing.assert_array_equal(via_drive.hook_position, direct.hook_position)


# ------------------------------------------------------------------ recording round trips


def test_travel_and_the_stop_are_recorded_and_resimulate_exactly(tmp_path: Path) -> None:
    out, records = record(tmp_path, MOVING)
    run = load_run(out)
    outputs = [r.state for r in records if r.is_output]
    assert len(run) == len(outputs) == 61
    for name in (
        "trolley_position",
        "trolley_speed",
        "bridge_angle",
        "bridge_speed",
        "travel_work",
        "hook_position_trolley",
    ):
        np.testing.assert_array_equal(
            getattr(run, name), np.array([getattr(s, name) for s in outputs])
        )
    np.testing.assert_array_equal(run.brake_engaged, [float(s.brake_engaged) for s in outputs])
    assert run.state(len(run) - 1).brake_engaged is True
    # The applied travel speeds: one per step, as the scenario's inputs.
    times, trolley = run.inputs["applied_trolley"]
    assert trolley.tolist() == [r.input.trolley_speed for r in records[1:]]
    assert run.inputs["applied_bridge"][1].tolist() == [r.input.bridge_speed for r in records[1:]]
    stops = [(t, e) for t, e in run.events if e.get("event") == EMERGENCY_STOP]
    assert len(stops) == 1 and stops[0][0] == 4_000_000_000
    result = resimulate(out)
    assert result.steps == 120 and result.states_compared == 61
    # Exact, trolley_position and bridge_angle included: they are non-zero (checked above by
    # the scenario test) only if the replay applied the recorded travel speeds and the stop.
    assert run.trolley_position[-1] > 0.5 and run.bridge_angle[-1] > 0.02
    assert result.max_difference == 0.0, result.report()


@needs("zstandard")  # the reference file is zstd-compressed
def test_old_recordings_load_with_the_trolley_and_bridge_at_rest() -> None:
    run = load_run(REFERENCE)  # written before the trolley moved (format 2)
    assert len(run) == 21
    assert np.all(run.trolley_position == 0.0) and np.all(run.bridge_angle == 0.0)
    assert np.all(run.brake_engaged == 0.0) and np.all(run.travel_work == 0.0)
    assert np.all(run.rope_stretch == 0.0)
    np.testing.assert_array_equal(run.hook_position_trolley, run.hook_position)
    state = run.state(3)
    assert state.brake_engaged is False and state.trolley_speed == 0.0
    assert "applied_trolley" not in run.inputs
    result = resimulate(REFERENCE)  # its inputs replay with the trolley and bridge at rest
    assert result.steps == 20 and result.states_compared == 21


# ------------------------------------------------------------------------------- analyze


def test_swing_in_the_trolley_frame_follows_the_trolley_acceleration(tmp_path: Path) -> None:
    """The trolley accelerates at its limit a from rest for 2 s: the block, a pendulum of
    angular frequency w (the x swing of ``modes()``) under the base acceleration a, lags by
    x(t) = -(a / w^2) (1 - cos w t) relative to the trolley; the analysis's swing angle in the
    trolley frame changes by atan(x / drop) (drop: the block below the fixed pulleys)."""
    import crane_dynamics as cd
    from crane_dynamics.recording.analysis import suspension_point

    text = f"""\
name: ramp
crane: {CRANE}
start: {{hook_position: [0.0, 0.0, -30.0], at_equilibrium: true}}
step: 0.05
output_period: 0.05
drive: {{mode: drum_speed, profile: points, points: [[0, 0], [3.0, 0]]}}
trolley: {{profile: points, points: [[0, 0], [2.0, 0.2], [3.0, 0.2]]}}
"""
    out, _ = record(tmp_path, text)
    run = load_run(out)
    crane = run.crane()
    a = 0.2 / 2.0
    assert a == pytest.approx(crane.travel.trolley_max_acceleration)  # the ramp is at the limit
    w = 2.0 * np.pi / cd.modes(crane, float(run.hook_position[0, 2])).period("x swing")
    swing = swing_angles(run)
    ramp = (run.time > 0.5) & (run.time <= 2.0)
    t = run.time[ramp]
    drop = suspension_point(run)[2] - run.hook_position_trolley[ramp, 2]
    expected = np.arctan(-(a / w**2) * (1.0 - np.cos(w * t)) / drop)
    # 5 %: the block is a rigid body on twelve falls, not a point pendulum (its pitch couples
    # in), and the offset from the rest pose is small but not infinitesimal.
    np.testing.assert_allclose(swing[ramp, 0] - swing[0, 0], expected, rtol=0.05)
    # Across the bridge nothing drives it.
    assert np.max(np.abs(swing[:, 1] - swing[0, 1])) < 0.01 * np.max(np.abs(expected))


def test_emergency_stop_summary_reports_the_braking_load(tmp_path: Path) -> None:
    """Braking the drum at alpha decelerates the hoisting block at a = alpha * k (k: hook
    rise per drum radian, measured from the run); with an inextensible rope the falls then
    carry m (g - a): the rope's force on the block drops to 1 - a / g of the weight (the
    rigid-body value), and that drop is the stop's dynamic factor, below 1: the force never
    rises above static. The sheave friction's grading of the spans before the stop is
    reported apart."""
    text = (
        MOVING.split("trolley:")[0].replace("output_period: 0.1", "output_period: 0.05")
        + "emergency_stop: 4.0\n"
    )
    out, _ = record(tmp_path, text)
    run = load_run(out)
    summary = emergency_stop_summary(run)
    assert summary is not None and summary.stop_time == pytest.approx(4.0)
    crane = run.crane()
    before = (run.time > 3.0) & (run.time < 4.0)  # hoisting steadily at 0.05 m/s
    k = float(
        np.mean(
            np.gradient(run.hook_position[before, 2], run.time[before]) / run.drum_speed[before]
        )
    )
    a = crane.drum.brake_deceleration * k
    assert summary.weight == pytest.approx(crane.total_mass * crane.gravity)
    first, rebound = summary.excursions()
    # 0.001: 3 % of the drop (0.033); the block's pitch and swing modulate the falls' angles.
    assert first is not None and first.ratio == pytest.approx(1.0 - a / crane.gravity, abs=0.001)
    assert summary.dynamic_factor == first.ratio < 1.0
    # At rest afterwards the rope holds the weight again, with no overshoot above it.
    assert summary.force_ratios[-1] == pytest.approx(1.0, abs=1e-4)
    assert summary.peak <= 1.0 + 1e-3 and rebound is None
    # The span factors carry the friction of the rope still running at the stop.
    assert summary.grading is not None and summary.grading.max() > 1.0
    assert summary.lowest_ratio < 1.0 - a / crane.gravity
    assert not summary.slack
    assert run.drum_speed[-1] == 0.0


def test_analyze_reports_travel_and_the_stop(tmp_path: Path) -> None:
    out, _ = record(tmp_path, MOVING)
    report = analyze(out, tmp_path / "out")
    text = (tmp_path / "out" / "summary.txt").read_text()
    for expected in (
        "dynamic factor",
        "lowest tension after the stop",
        "trolley: 0.000 m ->",
        "bridge: 0.00 deg ->",
        "swing in the trolley frame",
    ):
        assert expected in text
    assert {p.name for p in report.files} >= {
        "travel_motion.png",
        "swing_trolley_frame.png",
        "tension_peaks.png",
    }
    # A run without travel or stop has neither section.
    still = MOVING.split("trolley:")[0]
    (tmp_path / "still").mkdir()
    plain, _ = record(tmp_path / "still", still)
    analyze(plain, tmp_path / "still_out")
    text = (tmp_path / "still_out" / "summary.txt").read_text()
    assert "dynamic factor" not in text and "trolley:" not in text


def test_simulate_prints_the_stop_summary_that_analyze_gives(tmp_path: Path, capsys) -> None:
    from crane_dynamics.cli import main

    text = MOVING.split("trolley:")[0] + "emergency_stop: 4.0\n"
    source = write(tmp_path, text)
    out = tmp_path / "cli.mcap"
    assert main(["simulate", str(source), "--csv", "", "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out.splitlines()
    stop_lines = printed[
        [i for i, line in enumerate(printed) if line.startswith("emergency stop at")][0] :
    ]
    summary = emergency_stop_summary(load_run(out))
    assert summary is not None
    expected = summary.lines()
    assert "dynamic factor" in expected[1]
    assert stop_lines[: len(expected)] == expected


def test_lateral_deviation_is_measured_on_the_trolley(tmp_path: Path) -> None:
    """The hoist's plumb line travels with the trolley: its 0.6 m are no lateral deviation of
    the static path (the paper's sub-millimetre one remains), while in the world the static
    pose moved with the trolley."""
    from crane_dynamics.scenario import SummaryBuilder

    text = MOVING.replace("emergency_stop: 4.0\n", "").split("bridge:")[0]
    scenario = load_scenario(write(tmp_path, text))
    builder = SummaryBuilder()
    outputs = [r.state for r in run_scenario(scenario) if r.is_output]
    for state in outputs:
        builder.add(state)
    summary = builder.build()
    world_shift = np.linalg.norm(outputs[-1].static_position[:2] - outputs[0].static_position[:2])
    assert outputs[-1].trolley_position > 0.5 and world_shift > 0.5
    assert summary.static_deviation_per_10m < 0.005
