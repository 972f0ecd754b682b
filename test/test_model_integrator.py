"""The integrator options (issue 23): the outer step sized for an accuracy, and its estimate.

The converged motion is the same model's at dt 1e-4 s (``integrator="rattle"``: one RATTLE
step per dt), whose own error at these cases is below a hundredth of the accuracies tested
(bench/bench_accuracy.py shows it against 2e-4 s). The frequency errors of the compositions
are checked against the closed form of the velocity Verlet step on a harmonic oscillator.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import crane_dynamics as cd
from crane_dynamics.model.config import Rope
from crane_dynamics.model.integrator import SUZUKI_STAGES, phase_error
from crane_dynamics.scenario import load_scenario, stop_summary

# The reference runs (60 s at dt 1e-4 s) take tens of seconds each: those tests are slow, the
# rest fast.
pytestmark: list[pytest.MarkDecorator] = []

REFERENCE_DT = 1e-4
OUTER = 0.02  # s: the node's 50 Hz
SWING_START = {"hook_position": [0.05, 0.02, -30.0]}
HOIST_START = {"hook_position": [0.0, 0.0, -30.0], "at_equilibrium": True}


def hoist_speed(t: float) -> float:
    """The issue's trapezoid: 0 -> 0.46 rad/s over 5 s, held to 25 s, 0 again at 30 s."""
    return 0.46 * min(t / 5.0, 1.0, max((30.0 - t) / 5.0, 0.0))


def run(crane, start, speed, duration, dt, sample=OUTER, **options):
    """The states every ``sample`` seconds (the start's first)."""
    sim = cd.Simulator(crane, track_equilibrium=False, **options)
    states = [sim.reset(**start)]
    every = round(sample / dt)
    for k in range(1, round(duration / dt) + 1):
        state = sim.step(speed(k * dt), dt)
        if k % every == 0:
            states.append(state)
    return states


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    w = abs(float(a @ b))
    vector = a[3] * b[:3] - b[3] * a[:3] - np.cross(a[:3], b[:3])
    return 2.0 * math.atan2(float(np.linalg.norm(vector)), w)


def check_against_reference(crane, start, speed, position_limit, angle_limit):
    reference = run(crane, start, speed, 60.0, REFERENCE_DT, integrator="rattle")
    states = run(crane, start, speed, 60.0, OUTER)
    assert len(states) == len(reference)
    worst_position = worst_angle = 0.0
    for state, exact in zip(states, reference, strict=True):
        position = float(np.linalg.norm(state.hook_position - exact.hook_position))
        angle = angle_between(state.hook_orientation, exact.hook_orientation)
        if state.t > 0.0:
            # The estimate bounds the error at every state, not only at the end.
            assert position <= state.error_estimate, state.t
            assert angle <= state.orientation_error_estimate, state.t
        worst_position = max(worst_position, position)
        worst_angle = max(worst_angle, angle)
        assert abs(state.rope_length_error) <= 1e-6
    assert worst_position <= position_limit
    assert worst_angle <= angle_limit
    return worst_position, worst_angle


@pytest.fixture(scope="module")
def lossless(example_crane):
    return dataclasses.replace(example_crane, efficiency=1.0)


@pytest.mark.slow
def test_default_free_swing_lossless_is_within_0_1_mm_at_50_hz(lossless) -> None:
    check_against_reference(lossless, SWING_START, lambda t: 0.0, 1e-4, 1e-4)


@pytest.mark.slow
def test_default_free_swing_with_friction_is_within_0_3_mm_at_50_hz(example_crane) -> None:
    assert example_crane.efficiency == 0.98
    check_against_reference(example_crane, SWING_START, lambda t: 0.0, 3e-4, 3e-4)


@pytest.mark.slow
@pytest.mark.parametrize("efficiency", [1.0, 0.98])
def test_default_trapezoidal_hoist_is_within_0_1_mm_at_50_hz(example_crane, efficiency) -> None:
    crane = dataclasses.replace(example_crane, efficiency=efficiency)
    check_against_reference(crane, HOIST_START, hoist_speed, 1e-4, 1e-4)


@pytest.mark.slow
def test_the_single_step_is_not_within_the_accuracy(lossless) -> None:
    """What the default buys: the single RATTLE step at 50 Hz is off by more than 0.5 mm."""
    reference = run(lossless, SWING_START, lambda t: 0.0, 60.0, REFERENCE_DT, integrator="rattle")
    single = run(lossless, SWING_START, lambda t: 0.0, 60.0, OUTER, integrator="rattle")
    worst = max(
        float(np.linalg.norm(a.hook_position - b.hook_position))
        for a, b in zip(single, reference, strict=True)
    )
    assert worst > 5e-4
    assert all(math.isnan(s.error_estimate) and s.internal_steps == 1 for s in single[1:])


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="issue 23, open: with the segment-wise elastic rope the sized step's factor from "
    "the internal steps' span peaks reads 1.01813 against the converged 1.01742 (4 % of phi - 1; "
    "the sum of per-span peaks overstates the peak of the rope's total force)",
)
def test_elastic_emergency_stop_dynamic_factor_within_1_percent(repo_root) -> None:
    """At the scenario's 0.05 s, from the peaks over the internal steps, against the
    converged run's peak over every 1e-4 s step; the estimate bounds the position error
    (the converged run's own is some 4e-5 m: the elastic step is first order)."""
    scenario = load_scenario(repo_root / "config" / "scenarios" / "emergency_stop.yaml")
    crane = dataclasses.replace(
        cd.load_crane(scenario.crane_path), rope=Rope(axial_stiffness=5.9e7)
    )
    start = {"hook_position": scenario.hook_position, "at_equilibrium": True}
    every = scenario.step

    def stop(dt, **options):
        sim = cd.Simulator(crane, track_equilibrium=False, **options)
        sim.reset(**start)
        times, sampled = [], []
        fields: dict[str, list] = {
            "hook_position": [],
            "span_tensions": [],
            "span_starts": [],
            "span_ends": [],
        }
        for k in range(1, round(32.0 / dt) + 1):
            if k == round(30.0 / dt) + 1:
                sim.emergency_stop()
            state = sim.step(scenario.drive.profile.speed(k * dt), dt)
            times.append(state.t)
            fields["hook_position"].append(state.hook_position)
            # The peaks over the internal steps, along the spans at the outer step's end.
            fields["span_tensions"].append(state.peak_span_tensions)
            fields["span_starts"].append(state.span_starts)
            fields["span_ends"].append(state.span_ends)
            assert abs(state.rope_length_error) <= 1e-6
            if k % round(every / dt) == 0:
                sampled.append(state)
        arrays = {name: np.array(values) for name, values in fields.items()}
        summary = stop_summary(crane, 30.0, np.array(times), arrays, step=dt)
        assert summary is not None
        return summary.dynamic_factor, sampled

    converged, exact = stop(REFERENCE_DT, integrator="rattle")
    assert converged > 1.01  # the rope's spring overshoots the weight
    sized, states = stop(scenario.step)
    assert abs(sized - converged) <= 0.01 * (converged - 1.0)
    for state, reference in zip(states, exact, strict=True):
        error = float(np.linalg.norm(state.hook_position - reference.hook_position))
        assert error <= state.error_estimate, state.t


def test_prescribed_height_drive_is_met_and_closer_to_the_converged_motion(example_crane):
    """The paper's drive (the hook height prescribed, 0.1 m/s trapezoid) at 0.05 s: the sized
    step meets each height as the single step does, and is nearer the motion at 1 ms (its
    stages follow the cubic through the heights and rates), its estimate bounding that."""
    from crane_dynamics.scenario import Profile

    profile = Profile(((0.0, 0.0), (5.0, 0.1), (20.0, 0.1), (25.0, 0.0), (30.0, 0.0)))

    def run_hoist(dt, **options):
        sim = cd.Simulator(example_crane, track_equilibrium=False, **options)
        z0 = sim.reset(hook_position=[0.05, 0.0, -30.0]).hook_position[2]
        states = []
        for k in range(1, round(30.0 / dt) + 1):
            t = k * dt
            state = sim.step_hoist(z0 + profile.distance(t), dt, hoist_speed=profile.speed(t))
            if k % round(0.05 / dt) == 0:
                assert abs(state.hook_position[2] - (z0 + profile.distance(t))) < 1e-9
                states.append(state)
        return states

    fine = run_hoist(1e-3, integrator="rattle")
    single = run_hoist(0.05, integrator="rattle")
    sized = run_hoist(0.05)

    def worst(states):
        return max(
            float(np.linalg.norm(a.hook_position - b.hook_position))
            for a, b in zip(states, fine, strict=True)
        )

    assert worst(sized) < 0.2 * worst(single)
    assert worst(sized) <= sized[-1].error_estimate


def test_each_integrator_is_deterministic(lossless) -> None:
    def states(integrator):
        return run(lossless, SWING_START, lambda t: 0.3, 4.0, OUTER, integrator=integrator)

    for integrator in ("rattle", "substeps", "suzuki", "auto"):
        a, b = states(integrator), states(integrator)
        for x, y in zip(a, b, strict=True):
            assert x == y
            assert x.error_estimate == y.error_estimate or integrator == "rattle"
            assert x.internal_steps == y.internal_steps


def test_substeps_are_the_single_step_at_the_substep_size(lossless) -> None:
    """Two substeps of dt are two RATTLE steps of dt / 2 (``integrator="rattle"``), the drive
    ramping alike (the drum's acceleration limit spread over the outer step)."""
    single = run(lossless, SWING_START, lambda t: 0.2, 2.0, OUTER / 2, integrator="rattle")
    halves = cd.Simulator(lossless, track_equilibrium=False, integrator="substeps")
    halves._integrator.fixed = 2
    states = [halves.reset(**SWING_START)]
    states += [halves.step(0.2, OUTER) for _ in range(100)]
    for a, b in zip(single, states, strict=True):
        np.testing.assert_allclose(a.hook_position, b.hook_position, rtol=0, atol=1e-12)
        assert abs(a.drum_speed - b.drum_speed) < 1e-12
    assert states[-1].internal_steps == 2


def test_composition_keeps_the_drive_limits_and_the_brake(lossless) -> None:
    """The backward stage neither breaks the drum's acceleration limit nor moves the trolley,
    and the brake's ramp is the brake's deceleration."""
    sim = cd.Simulator(lossless, track_equilibrium=False, integrator="suzuki")
    sim.reset(**HOIST_START)
    acceleration = sim.max_drum_acceleration
    for k in range(1, 11):
        state = sim.step(1.0, OUTER)
        assert state.internal_steps % 5 == 0
        assert state.drum_speed == pytest.approx(acceleration * OUTER * k, abs=1e-12)
        assert state.trolley_speed == 0.0 and state.trolley_position == 0.0
    speed = state.drum_speed
    sim.emergency_stop()
    deceleration = sim.crane.drum.brake_deceleration
    state = sim.step(1.0, OUTER)
    assert state.brake_engaged
    assert state.drum_speed == pytest.approx(max(speed - deceleration * OUTER, 0.0), abs=1e-12)


def test_sized_step_count_follows_the_fastest_mode(lossless) -> None:
    """At dt 0.2 s the pitch mode (0.3 s) needs at least omega dt / 1.0 compositions."""
    sim = cd.Simulator(lossless, track_equilibrium=False)
    sim.reset(**HOIST_START)
    omega = float(np.max(sim.modes().frequencies[np.isfinite(sim.modes().frequencies)]))
    state = sim.step(0.0, 0.2)
    assert state.internal_steps >= 5 * math.ceil(omega * 0.2)


def test_harmonic_oscillator_frequency_errors() -> None:
    """Velocity Verlet's phase per step is 2 asin(x / 2) (closed form); Suzuki's composition
    is fourth order (its error falls 16 times as x halves)."""
    for x in (0.1, 0.42, 1.0):
        assert phase_error((1.0,), x) == pytest.approx(2.0 * math.asin(x / 2.0) / x - 1.0)
    ratio = phase_error(SUZUKI_STAGES, 0.2) / phase_error(SUZUKI_STAGES, 0.1)
    assert ratio == pytest.approx(16.0, rel=0.02)
    assert abs(phase_error(SUZUKI_STAGES, 0.42)) < 3e-5  # the figure: 2.9e-5


def test_bad_options_name_the_option(example_crane) -> None:
    with pytest.raises(cd.ConfigError, match="integrator"):
        cd.Simulator(example_crane, integrator="rk4")
    with pytest.raises(cd.ConfigError, match="accuracy"):
        cd.Simulator(example_crane, accuracy=-1.0)
    with pytest.raises(cd.ConfigError, match="horizon"):
        cd.Simulator(example_crane, horizon=math.nan)
    elastic = dataclasses.replace(example_crane, rope=Rope(axial_stiffness=5.9e7))
    with pytest.raises(cd.ConfigError, match="integrator"):
        cd.Simulator(elastic, integrator="suzuki")
