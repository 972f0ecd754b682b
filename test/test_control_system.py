"""control_system(): python-control's nonlinear system of the crane is the simulator's step,
bit for bit, and input_output_response runs the paper's lift through it."""

from __future__ import annotations

import control
import numpy as np
import pytest
from conftest import REPO

import crane_dynamics as cd
from crane_dynamics.scenario import load_scenario

pytestmark = pytest.mark.slow


def test_input_output_response_runs_the_paper_lift_bit_for_bit():
    scenario = load_scenario(REPO / "config" / "scenarios" / "paper_lift.yaml")
    crane = cd.load_crane(scenario.crane_path)
    dt = scenario.step
    # The paper's hoist-speed profile as drum speeds: 12 falls, two drum ends of radius r.
    drum_per_metre = 12 / (2 * crane.drum.pitch_radius)
    steps = scenario.steps
    times = dt * np.arange(steps + 1)
    drum = np.array([drum_per_metre * scenario.profile.speed(t + dt) for t in times])
    inputs = np.vstack((drum, np.zeros_like(drum), np.zeros_like(drum)))
    system = cd.control_system(crane, dt)
    assert isinstance(system, control.NonlinearIOSystem) and system.dt == dt
    response = control.input_output_response(system, times, inputs, X0=system.x0)
    reference = cd.Simulator(crane, track_equilibrium=False)
    records = response.states
    mismatched = 0
    for k in range(steps):
        reference.step(float(drum[k]), dt)
        state = system.stepper.state_of(records[:, k + 1])
        if not (
            np.array_equal(state.hook_position, reference.state.hook_position)
            and np.array_equal(state.span_tensions, reference.state.span_tensions)
            and np.array_equal(state.pulley_speeds, reference.state.pulley_speeds)
            and state.drum_angle == reference.state.drum_angle
        ):
            mismatched += 1
    assert mismatched == 0
    lifted = response.outputs[system.output_labels.index("hook_z"), -1] - (-30.0)
    assert lifted == pytest.approx(25.0, abs=0.1)
    index = system.output_labels.index("tension_left-1")
    assert response.outputs[index].max() > 85e3
    print(f"paper lift through python-control: {steps} steps, lifted {lifted:.3f} m")


def test_a_state_given_twice_steps_the_same():
    """python-control may evaluate any state: the update restores it first."""
    crane = cd.load_crane(REPO / "config" / "polar_crane.yaml")
    system = cd.control_system(crane, 0.05)
    x0 = system.x0
    u = np.array([0.5, 0.1, 0.0])
    first = system.stepper.state_of(system._rhs(0.0, x0, u))
    second = system.stepper.state_of(system._rhs(0.0, x0, u))
    stepped = cd.Simulator(crane, track_equilibrium=False).step(0.5, 0.05, trolley_speed=0.1)
    for state in (first, second):
        for name in ("hook_position", "hook_orientation", "hook_velocity", "span_tensions"):
            assert np.array_equal(getattr(state, name), getattr(stepped, name)), name
        assert state.trolley_position == stepped.trolley_position
