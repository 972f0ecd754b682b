"""The elastic rope with sheave friction (docs/model.md, "The elastic rope"): a rope at rest
stays at rest at every step size, the whole free rope (spans and wraps) stretches as the
reeving's spring n^2 E A / L predicts, and with lossless sheaves the energy balance closes.

The references are analytic: Newton's law on the block (its acceleration is the rope's force
plus its weight, so a block at rest is held by exactly its weight), the spring k = n^2 E A / L
of n = |dL/dz| falls in parallel sharing an unstretched free rope L, and the energy balance
(kinetic + potential + strain = drum work - sheave loss).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import crane_dynamics as cd
from crane_dynamics.model.config import Rope
from crane_dynamics.model.layout import PULLEY_RADIUS

pytestmark = pytest.mark.slow


def elastic_crane(crane, stiffness: float, efficiency: float):
    return dataclasses.replace(crane, efficiency=efficiency, rope=Rope(axial_stiffness=stiffness))


def two_cycles(speeds: np.ndarray) -> bool:
    """Whether any pulley's speed (steps, pulleys) goes up and down on four consecutive steps
    running, each time by more than a hundredth of the largest speed: the flip-flop of a
    friction law lagging its rope. (An oscillation sampled four times a period or more turns
    once a half period, never twice in a row.)"""
    change = np.diff(speeds, axis=0)
    large = np.abs(change) > 0.01 * np.abs(speeds).max()
    turns = (change[1:] * change[:-1] < 0) & large[1:] & large[:-1]
    runs = turns[:-2] & turns[1:-1] & turns[2:]
    return bool(runs.any())


def held_still(sim: cd.Simulator, dt: float, seconds: float) -> tuple[float, float]:
    """Steps with the drum held; returns the largest pulley speed (rad/s) and the largest
    unbalanced force on the block over its weight, |dv / dt| / g, over the run."""
    g = sim.crane.gravity
    state = sim.state
    worst_pulley = 0.0
    worst_force = 0.0
    for _ in range(int(round(seconds / dt))):
        new = sim.step(0.0, dt)
        worst_pulley = max(worst_pulley, float(np.abs(new.pulley_speeds).max()))
        change = np.asarray(new.hook_velocity) - np.asarray(state.hook_velocity)
        worst_force = max(worst_force, float(np.abs(change).max()) / (g * dt))
        state = new
    return worst_pulley, worst_force


@pytest.mark.parametrize("stiffness", [5.9e7, 5.9e9, 1e10])
@pytest.mark.parametrize("dt", [0.005, 0.02, 0.05])
def test_an_elastic_rope_with_friction_at_rest_stays_at_rest(example_crane, stiffness, dt):
    """eta 0.98, nothing commanded, 120 s: every pulley below 1e-9 rad/s and the rope's force
    on the block equal to its weight within 1e-9 of it (Newton's law on the block), no fault."""
    crane = elastic_crane(example_crane, stiffness, 0.98)
    sim = cd.Simulator(crane, track_equilibrium=False)
    sim.reset(at_equilibrium=True)
    pulley, force = held_still(sim, dt, 120.0)
    assert pulley < 1e-9
    assert force < 1e-9


@pytest.mark.parametrize("integrator", ["auto", "rattle"])
@pytest.mark.parametrize("stiffness", [5.9e7, 1e10])
def test_after_a_hoist_and_an_emergency_stop_no_pulley_flip_flops(
    example_crane, stiffness, integrator
):
    """A 5 s hoist at 0.9 rad/s, the brake, then 40 s at the node's step (dt 0.02 s), eta 0.98,
    with the default integrator and with one RATTLE step a dt: no pulley's speed jumps from
    step to step (a stuck rope is a state, not a flip-flop). The model has no damping in the rope itself: the sheaves dissipate only where the rope
    moves over them, so the bounce rings on under the accurate default integrator (its
    amplitude is what the stop left); one RATTLE step at 50 Hz damps it by (w h)^2 / 2 a
    step, and there the bounce has decayed (vertical speed below 1e-6 m/s, the weight held
    within 1e-6 of it). The hoist also
    sets the block swinging and yawing slowly (periods of seconds): those keep the pulleys
    turning, as they would on the inextensible rope."""
    crane = elastic_crane(example_crane, stiffness, 0.98)
    sim = cd.Simulator(crane, track_equilibrium=False, integrator=integrator)
    sim.reset(at_equilibrium=True)
    dt = 0.02
    for _ in range(int(5.0 / dt)):
        sim.step(0.9, dt)
    sim.emergency_stop()
    for _ in range(int(40.0 / dt)):
        sim.step(0.9, dt)
    states = [sim.step(0.9, dt) for _ in range(200)]
    vertical = np.array([s.hook_velocity[2] for s in states])
    if integrator == "rattle":
        assert np.abs(vertical).max() < 1e-6
        assert np.abs(np.diff(vertical)).max() / (sim.crane.gravity * dt) < 1e-6
    assert not two_cycles(np.array([s.pulley_speeds for s in states]))


def reeving_spring(sim: cd.Simulator, stiffness: float) -> float:
    """The reeving's vertical spring n^2 E A / L at rest with lossless sheaves: n = |dL/dz|
    falls in parallel sharing one unstretched free rope L, the geometric spans and wraps at
    the uniform tension T shortened by 1 + T / (E A) (Hooke's law on the unstretched length)."""
    rope = sim.rope()
    falls = abs(float(rope.jacobian[2]))
    radii = sim.compiled.views(sim.model_buffer).pulley[PULLEY_RADIUS]
    geometric = float(rope.lengths.sum() + radii @ rope.wraps)
    tension = float(sim.state.span_tensions.mean())
    unstretched = geometric / (1.0 + tension / stiffness)
    return falls**2 * stiffness / unstretched


@pytest.mark.parametrize("height", [-30.0, -10.0, -2.5])
def test_the_static_stretch_and_the_bounce_are_the_whole_free_ropes_spring(example_crane, height):
    """At z = -30, -10 and -2.5 (E A 5.9e7, eta 1): the hook's drop under a 10 % load
    increase at a fixed drum angle is dW / k, and modes' bounce period 2 pi sqrt(m / k), with
    k = n^2 E A / L, n = |dL/dz|, L the unstretched free rope (spans and wraps), to 1e-3."""
    stiffness = 5.9e7
    crane = elastic_crane(example_crane, stiffness, 1.0)
    start = dataclasses.replace(
        crane,
        block=dataclasses.replace(
            crane.block, start_position=(*crane.block.start_position[:2], height)
        ),
    )
    sim = cd.Simulator(start, track_equilibrium=False)
    sim.reset(at_equilibrium=True)
    k = reeving_spring(sim, stiffness)
    mass = sim.crane.total_mass
    period = sim.modes().period("z bounce")
    assert period == pytest.approx(2.0 * math.pi * math.sqrt(mass / k), rel=1e-3)
    before = sim.equilibrium(drum_speed=0.0).hook_position[2]
    added = 0.1 * start.load.mass
    sim.set_load_mass(start.load.mass + added)
    after = sim.equilibrium(drum_speed=0.0).hook_position[2]
    drop = before - after
    assert drop == pytest.approx(added * sim.crane.gravity / k, rel=1e-3)


def lossless_run(crane, dt: float) -> tuple[float, float]:
    """A hoist, an emergency stop, a trolley move and a slew (3 s each) with lossless sheaves:
    (the change of kinetic + potential + strain energy less the drives' work, the work)."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    start = sim.reset(at_equilibrium=True)

    def balance(state: cd.CraneState) -> float:
        stored = state.kinetic_energy + state.potential_energy + state.elastic_energy
        return stored - state.drum_work - state.travel_work + state.friction_loss

    for _ in range(int(3.0 / dt)):
        sim.step(0.9, dt)
    sim.emergency_stop()
    for _ in range(int(3.0 / dt)):
        sim.step(0.9, dt)
    for _ in range(int(3.0 / dt)):
        sim.step(0.0, dt, trolley_speed=0.2)
    for _ in range(int(3.0 / dt)):
        end = sim.step(0.0, dt, bridge_speed=0.01)
    assert end.friction_loss == 0.0
    assert abs(end.travel_work) > 1e3
    return balance(end) - balance(start), abs(end.drum_work) + abs(end.travel_work)


def test_with_lossless_sheaves_the_energy_balance_closes(example_crane):
    """eta 1, E A 5.9e7: over a hoist, an emergency stop, a trolley move and a slew, kinetic +
    potential + strain energy (the free rope's and the wound rope's) changes by the drum's
    and the travel drives' work. The step's implicit tension damps the bounce by about
    (w h)^2 / 2 a step, a loss of first order in h over the run: it halves with the step
    (dt 0.5 and 0.25 ms, where it is within 1e-6 of the work), and its extrapolation to
    h = 0 (Richardson) closes to 1e-7 of the work, so the bookkeeping itself loses nothing."""
    crane = elastic_crane(example_crane, 5.9e7, 1.0)
    coarse, work = lossless_run(crane, 0.0005)
    fine, _ = lossless_run(crane, 0.00025)
    assert coarse < 0.0 and fine < 0.0  # a loss, the scheme's damping
    assert abs(fine) < 1e-6 * work
    assert fine / coarse == pytest.approx(0.5, abs=0.05)
    assert abs(2.0 * fine - coarse) < 1e-7 * work


@pytest.mark.parametrize("efficiency", [0.9, 0.98])
@pytest.mark.parametrize("stiffness", [1e6, 5.9e9, 1e10])
@pytest.mark.parametrize("dt", [0.02, 0.05])
def test_a_hoist_and_a_stop_run_clean_over_the_stated_range(
    example_crane, efficiency, stiffness, dt
):
    """eta 0.9 and 0.98, E A 1e6 to 1e10, dt 0.02 and 0.05 s: a 5 s ramp to 0.9 rad/s, 5 s
    at speed and an emergency stop run without a fault (no false slack rope on a gentle
    ramp), the tensions stay between 0.5 and 1.5 of the static span tension, and at speed
    no pulley flip-flops."""
    crane = elastic_crane(example_crane, stiffness, efficiency)
    sim = cd.Simulator(crane, track_equilibrium=False)
    start = sim.reset(at_equilibrium=True)
    static = float(start.span_tensions.mean())
    states = []
    for i in range(int(round(5.0 / dt))):
        states.append(sim.step(0.9 * min(1.0, (i + 1) * dt / 5.0), dt))
    steady = [sim.step(0.9, dt) for _ in range(int(round(5.0 / dt)))]
    sim.emergency_stop()
    states += steady + [sim.step(0.9, dt) for _ in range(int(round(10.0 / dt)))]
    tensions = np.array([s.span_tensions for s in states])
    assert tensions.min() > 0.5 * static
    assert tensions.max() < 1.5 * static
    # At speed no pulley flip-flops. (On the softest rope the pulleys next to the equaliser
    # stick, and start to turn one by one as the tension grading builds up towards them.)
    assert not two_cycles(np.array([s.pulley_speeds for s in steady]))


def test_the_two_cycle_detector_finds_a_flip_flop_and_passes_a_swing():
    """The detector the tests above rely on: a speed alternating every step is found; a slow
    oscillation, the bounce sampled 20 times a period and a breakaway (a pulley that starts to
    turn) are not."""
    t = np.arange(500) * 0.02
    swing = np.sin(2.0 * np.pi * t / 11.0)[:, None]
    assert not two_cycles(swing)
    breakaway = np.where(t < 3.0, 0.0, -(1.0 - np.exp(-(t - 3.0) / 0.2)))[:, None]
    assert not two_cycles(breakaway)
    bounce = np.sin(2.0 * np.pi * t / 0.4 + 0.3)[:, None]  # 20 samples a period
    assert not two_cycles(bounce)
    flip = swing + 0.05 * (-1.0) ** np.arange(t.size)[:, None]
    assert two_cycles(flip)
