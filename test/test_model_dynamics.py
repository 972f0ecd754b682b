"""Dynamics and statics against physical facts: invariants, analytic limits, symmetry, faults."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from crane_helpers import G, parallel_fall_crane

import crane_dynamics as cd
from crane_dynamics.model.layout import REF_BETA
from crane_dynamics.model.simulator import LENGTH_TOLERANCE

pytestmark = pytest.mark.slow

load_crane = cd.load_crane


@pytest.fixture(scope="module")
def crane(repo_root):
    return load_crane(repo_root / "config" / "polar_crane.yaml")


@pytest.fixture(scope="module")
def four_fall(repo_root):
    return load_crane(repo_root / "config" / "single_drum_4fall.yaml")


def lift(sim: cd.Simulator, seconds: float, drum_speed: float, dt: float = 0.05):
    states = []
    for _ in range(int(round(seconds / dt))):
        states.append(sim.step(drum_speed, dt))
    return states


def block_wrench(state: cd.CraneState, crane, point: np.ndarray) -> np.ndarray:
    """Force and moment about ``point`` of the spans on the block, from the state alone."""
    force, moment = np.zeros(3), np.zeros(3)
    nodes = [crane.reeving.start, *crane.pulley_ids, crane.reeving.end]
    on_block = {p.id for p in crane.pulleys if p.on_block} | {
        a.id for a in crane.anchors if a.on_block
    }
    for k, tension in enumerate(state.span_tensions):
        a, b = state.span_starts[k], state.span_ends[k]
        u = (b - a) / np.linalg.norm(b - a)
        if nodes[k] in on_block:
            force += tension * u
            moment += np.cross(a - point, tension * u)
        if nodes[k + 1] in on_block:
            force -= tension * u
            moment += np.cross(b - point, -tension * u)
    return np.concatenate((force, moment))


def test_rope_length_is_conserved_over_a_25m_lift(crane):
    """The issue's bar: |rope length - initial| <= 1e-6 m at every step of a 25 m lift."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    sim.reset(at_equilibrium=True)
    speed = 1.0
    seconds = 25.0 * 12 / (2 * crane.drum.pitch_radius * speed) + 2.0
    errors = [abs(s.rope_length_error) for s in lift(sim, seconds, speed)]
    assert sim.state.hoist_height >= 25.0
    assert max(errors) < 1e-6


def test_static_equilibrium_balances_force_and_moment(crane):
    """Eq. 5-6 without inertia, with the rope's exact force: each span's tension times its part
    of the rope length's gradient, summed, cancels the weight at the combined centre of mass
    to solver precision. The force taken along the spans at the tangent points (recomputed from
    the state's end points: the paper's Eq. 5-6) differs from it only where a span leaves its
    circle at a fleet angle, by less than 1 - cos of the largest one (docs/model.md)."""
    from crane_dynamics.model.body import matrix

    sim = cd.Simulator(crane, track_equilibrium=False)
    weight = crane.total_mass * crane.gravity
    for drum_speed in (0.0, 0.8, -0.8):
        eq = sim.equilibrium(drum_angle=2.0, drum_speed=drum_speed)
        rotation = matrix(eq.hook_orientation)
        com = eq.hook_position + rotation @ sim.body.centre_of_mass
        reference = sim.compiled.views(sim.model_buffer).end_val[REF_BETA]
        rope = sim.compiled.evaluate(
            rotation,
            eq.hook_position,
            eq.drum_angle,
            sim.compiled.closed_form(rotation, eq.hook_position, reference=reference),
            com,
            model=sim.model_buffer,
        )
        exact = -(eq.span_tensions @ rope.gradient[:, :6])
        exact[2] -= weight
        assert np.abs(exact[:3]).max() < 1e-8 * weight
        assert np.abs(exact[3:]).max() < 1e-8 * weight * 1.0  # 1 m lever
        assert abs(eq.rope_length_error) < 1e-9
        along = block_wrench(eq, crane, com)
        along[2] -= weight
        fleet_bound = 1.0 - rope.fleet_cos.min()
        assert 1e-6 < np.abs(along).max() / weight < fleet_bound


def test_lossless_crane_balances_energy_with_uniform_tension(crane):
    """eta = 1: tension is the same in every span, and the drum's work (its torque times its
    speed) goes into kinetic plus potential energy over a 25 m lift. With the exact rope force
    the scheme is RATTLE for a holonomic constraint: the balance closes to the trapezoidal
    rule's O(dt^2) error on a smooth power, 1e-6 of the work (the issue's bar)."""
    lossless = dataclasses.replace(crane, efficiency=1.0)
    sim = cd.Simulator(lossless, track_equilibrium=False)
    start = sim.reset(at_equilibrium=True)
    speed = 1.0
    seconds = 25.0 * 12 / (2 * crane.drum.pitch_radius * speed) + 2.0
    states = lift(sim, seconds, speed) + lift(sim, 6.0, 0.0)
    end = states[-1]
    for state in states[::50]:
        spread = state.span_tensions.max() / state.span_tensions.min() - 1.0
        assert spread < 1e-12
    gained = (end.kinetic_energy + end.potential_energy) - (
        start.kinetic_energy + start.potential_energy
    )
    assert end.hoist_height > 25.0
    assert abs(end.drum_work - gained) < 1e-6 * end.drum_work
    assert end.friction_loss == pytest.approx(0.0, abs=1e-6)


def test_lossless_free_swing_conserves_energy(crane):
    """Drum held, released off equilibrium: the symplectic scheme keeps total energy within a
    small fraction of the swing's own energy (no secular drift over 40 s, ~4 swing periods)."""
    lossless = dataclasses.replace(crane, efficiency=1.0)
    sim = cd.Simulator(lossless, track_equilibrium=False)
    start = sim.reset()
    eq = sim.equilibrium(drum_speed=0.0)
    swing_energy = start.potential_energy - eq.potential_energy
    assert swing_energy > 10.0
    energies = np.array([s.kinetic_energy + s.potential_energy for s in lift(sim, 40.0, 0.0, 0.02)])
    total0 = start.kinetic_energy + start.potential_energy
    assert np.abs(energies - total0).max() < 0.02 * swing_energy


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_drum_pull_follows_the_multi_fall_formula(crane, four_fall, direction):
    """eta = 0.98, quasi-static hoisting (lowering): each drum end carries its falls' share of
    the weight with W_share / T_drum = sum eta^(+-k), k over the falls from that drum end. The
    falls lean by at most 0.026 rad, so 1 - cos <= 3.4e-4 bounds the error: tolerance 5e-4."""
    eta = crane.efficiency**direction
    sim = cd.Simulator(crane, track_equilibrium=False)
    eq = sim.equilibrium(drum_speed=0.8 * direction)
    t = eq.span_tensions
    u = eq.span_ends - eq.span_starts
    vertical = np.abs(u[:, 2]) / np.linalg.norm(u, axis=1)
    left_share = (t[:6] * vertical[:6]).sum()
    right_share = (t[6:] * vertical[6:]).sum()
    expected = sum(eta**k for k in range(6))
    assert left_share / t[0] == pytest.approx(expected, rel=5e-4)
    assert right_share / t[-1] == pytest.approx(expected, rel=5e-4)
    # Single drum, 4 falls, dead end: W / T_drum = 1 + eta + eta^2 + eta^3.
    sim4 = cd.Simulator(four_fall, track_equilibrium=False)
    eq4 = sim4.equilibrium(drum_speed=0.8 * direction)
    weight = four_fall.total_mass * four_fall.gravity
    assert weight / eq4.span_tensions[0] == pytest.approx(sum(eta**k for k in range(4)), rel=5e-4)


def zero_crossing_period(t: np.ndarray, x: np.ndarray) -> float:
    """Mean period from linearly interpolated upward zero crossings."""
    up = np.nonzero((x[:-1] < 0.0) & (x[1:] >= 0.0))[0]
    crossings = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
    return float(np.mean(np.diff(crossings)))


def test_small_swing_period_is_the_pendulum_period():
    """Parallel falls of length L hold the block like a pendulum of length L: T = 2 pi sqrt(L/g).
    Amplitude 0.01 rad adds theta^2/16 = 6e-6; dt = 0.01 s gives (omega dt)^2/24 ~ 4e-6. Each
    swing is measured to ~1e-5 s: tolerance 1e-3."""
    length = 10.0
    crane = parallel_fall_crane(length)
    sim = cd.Simulator(crane, track_equilibrium=False)
    rest = sim.equilibrium(drum_speed=0.0)
    sim.reset(hook_position=rest.hook_position + np.array([0.1, 0.0, 0.0]))
    # Drum entry and dead end are symmetric in x about the pulley: the swing is centred on the
    # rest x (the reset's slightly longer rope moves the rest point only in z).
    centre = rest.hook_position
    states = lift(sim, 40.0, 0.0, dt=0.01)
    t = np.array([s.t for s in states])
    x = np.array([s.hook_position[0] for s in states]) - centre[0]
    assert zero_crossing_period(t, x) == pytest.approx(
        2 * math.pi * math.sqrt(length / G), rel=1e-3
    )


def mirrored(crane):
    """The crane reflected in the x-z plane (y -> -y): positions and shafts mirror, wrap senses
    swap, and the drum axis (an axial vector) becomes -M a."""
    flip = lambda v: (v[0], -v[1], v[2])  # noqa: E731
    pulleys = tuple(
        dataclasses.replace(p, centre=flip(p.centre), shaft=flip(p.shaft)) for p in crane.pulleys
    )
    axis = crane.drum.axis
    ends = tuple(
        dataclasses.replace(
            e, entry=flip(e.entry), groove_limits=(-e.groove_limits[1], -e.groove_limits[0])
        )
        for e in crane.drum.ends
    )
    drum = dataclasses.replace(
        crane.drum, centre=flip(crane.drum.centre), axis=(-axis[0], axis[1], -axis[2]), ends=ends
    )
    swap = {"ccw": "cw", "cw": "ccw"}
    reeving = dataclasses.replace(
        crane.reeving, via=tuple((pid, swap[w]) for pid, w in crane.reeving.via)
    )
    block = dataclasses.replace(crane.block, start_position=flip(crane.block.start_position))
    load = dataclasses.replace(crane.load, mount_point=flip(crane.load.mount_point))
    return dataclasses.replace(
        crane, pulleys=pulleys, drum=drum, reeving=reeving, block=block, load=load
    )


def test_mirror_symmetry(crane):
    """Reflecting the whole crane reflects the motion: y -> -y, x and z and every tension
    unchanged, pulley speeds about the mirrored shafts change sign. Exact up to rounding: the
    step's, at dt (integrator="rattle"; the default's substeps amplify the rounding of the
    pose into the tension as 1 / h^2, 4e-9 of it at h = 0.025 s)."""
    start = np.array([0.03, 0.02, -25.0])
    original = cd.Simulator(crane, track_equilibrium=False, integrator="rattle")
    original.reset(hook_position=start)
    image = cd.Simulator(mirrored(crane), track_equilibrium=False, integrator="rattle")
    image.reset(hook_position=start * np.array([1, -1, 1]))
    for a, b in zip(lift(original, 15.0, 0.9), lift(image, 15.0, 0.9)):
        assert np.allclose(a.hook_position * [1, -1, 1], b.hook_position, atol=1e-9)
        assert np.allclose(a.span_tensions, b.span_tensions, rtol=1e-9)
        assert np.allclose(a.pulley_speeds, -b.pulley_speeds, atol=1e-8)


def test_dynamic_path_swings_about_the_static_path(crane):
    """The paper's Fig. 12-13 finding: started at (0, 0, -30), off its equilibrium, the block
    swings about the static path with an initial amplitude about the initial offset (the
    paper: peak-to-peak about twice it). Friction and the lift change it slowly: 25 %."""
    sim = cd.Simulator(crane, track_equilibrium=True)
    start = sim.state
    offset = start.static_position[0] - start.hook_position[0]
    assert abs(offset) > 0.02
    states = lift(sim, 12.0, 0.9, dt=0.05)  # about one swing period (11 s at 30 m)
    swing = np.array([s.hook_position[0] - s.static_position[0] for s in states])
    amplitude = 0.5 * (swing.max() - swing.min())
    assert amplitude == pytest.approx(abs(offset), rel=0.25)
    assert abs(swing.mean()) < 0.25 * abs(offset)


def test_hoist_height_drive_follows_the_prescription(crane):
    """The paper's case: the height is met to the solver tolerance and the drum speed that does
    it is the multi-fall kinematics, v * 12 falls / (2 ends * r_drum), for near-vertical falls."""
    from crane_dynamics.scenario import Profile

    sim = cd.Simulator(crane, track_equilibrium=False)
    start = sim.reset(at_equilibrium=True).hook_position[2]
    speed, dt = 0.1, 0.05
    profile = Profile(((0.0, 0.0), (5.0, speed), (100.0, speed)))
    drum_speeds = []
    for k in range(1, 401):
        height = start + profile.distance(k * dt)
        state = sim.step_hoist(height, dt, hoist_speed=profile.speed(k * dt))
        assert abs(state.hook_position[2] - height) <= LENGTH_TOLERANCE
        drum_speeds.append(state.drum_speed)
    expected = speed * 12 / (2 * crane.drum.pitch_radius)
    # Averaged over the last 10 s, which the block's fast swings (0.3 s) average out of.
    assert np.mean(drum_speeds[-200:]) == pytest.approx(expected, rel=2e-3)


def test_same_inputs_give_bit_identical_states(crane):
    runs = []
    for _ in range(2):
        sim = cd.Simulator(crane)
        runs.append(lift(sim, 3.0, 0.7))
    for a, b in zip(*runs):
        for name, value in a.as_dict().items():
            assert np.array_equal(value, b.as_dict()[name], equal_nan=True), name


def _travelling_lift(sim, before_each=None):
    """2 s of hoisting while the trolley moves and the bridge slews (every tracking path:
    solves, shown predictions, the trolley carried), a drum-speed change, then the
    equilibrium at a new height; the states and that equilibrium."""
    states = []
    for k in range(100):
        if before_each is not None:
            before_each(sim)
        states.append(sim.step(0.6 if k < 60 else 0.3, 0.02, 0.2, 0.01))
    if before_each is not None:
        before_each(sim)
    return states, sim.equilibrium(hook_height=-25.0)


def test_the_step_keeps_nothing_in_its_work_buffer(crane):
    """The step's, the tracking's and the solver's scratch is one buffer the simulator reuses
    (docs/model.md, the work buffer): a run whose buffer is filled with NaN before every step
    and solve gives the same bits as one that leaves it alone."""

    def poison(sim):
        sim._work[:] = np.nan

    plain, plain_eq = _travelling_lift(cd.Simulator(crane))
    poisoned, poisoned_eq = _travelling_lift(cd.Simulator(crane), poison)
    for a, b in zip(plain, poisoned):
        for name, value in a.as_dict().items():
            assert np.array_equal(value, b.as_dict()[name], equal_nan=True), name
    assert np.all(np.isfinite(plain[-1].static_position))
    assert np.array_equal(plain_eq.hook_position, poisoned_eq.hook_position)
    assert np.array_equal(plain_eq.span_tensions, poisoned_eq.span_tensions)


@pytest.mark.parametrize("integrator", ["rattle", "auto"])
def test_the_direct_entry_gives_the_dispatchers_states(crane, integrator):
    """After its first step the simulator calls the compiled step (the single step, or the
    sized one's stage loop) without numba's dispatcher (jit_cache.direct_entry); through the
    dispatcher every step, the states are the same."""
    from crane_dynamics.model.composition import sized_step
    from crane_dynamics.model.dynamics import drive_step

    def through_dispatcher(sim):
        sim._step_kernel = drive_step
        if sim._integrator is not None:
            sim._integrator.kernel = sized_step

    direct_sim = cd.Simulator(crane, integrator=integrator)
    direct, _ = _travelling_lift(direct_sim)
    dispatched, _ = _travelling_lift(cd.Simulator(crane, integrator=integrator), through_dispatcher)
    if getattr(drive_step, "overloads", None):  # compiled (not NUMBA_DISABLE_JIT)
        if integrator == "rattle":
            assert direct_sim._step_kernel is not drive_step
        else:
            assert direct_sim._integrator.kernel is not sized_step
    for a, b in zip(direct, dispatched):
        for name, value in a.as_dict().items():
            assert np.array_equal(value, b.as_dict()[name], equal_nan=True), name


def test_a_short_work_buffer_is_refused_not_overrun(crane):
    """The kernels cut their scratch from the caller's buffer without bounds checks, so they
    check its length once, at entry: a buffer one value short is refused before anything is
    written, and the simulator words it."""
    from crane_dynamics.model.dynamics import STEP_WORK_TOO_SMALL, rattle_step, step_work_size
    from crane_dynamics.model.layout import CARRIER_SIZE
    from crane_dynamics.model.statics import (
        STATIC_WORK_TOO_SMALL,
        solve_equilibrium,
        solve_work_size,
    )

    sim = cd.Simulator(crane)
    n, d = sim._n, sim._d
    short = np.zeros(int(step_work_size(n, d)) - 1)
    new = np.full(sim._record_size, 7.0)
    status, _, value = rattle_step(sim._model, n, d, sim._record, new, sim._command.copy(), short)
    assert status == STEP_WORK_TOO_SMALL and value == short.shape[0]
    assert np.all(new == 7.0)
    status, *_ = solve_equilibrium(
        sim._model,
        n,
        d,
        np.zeros(3),
        np.array([0.0, 0.0, 0.0, 1.0]),
        np.zeros(8),
        np.zeros((2, n)),
        False,
        0.0,
        0.0,
        0.0,
        0.0,
        np.zeros(CARRIER_SIZE),
        1e-9,
        1e-9,
        np.zeros((8, 8)),
        False,
        sim.compiled.new_rope(),
        np.empty(n),
        np.empty(7),
        np.zeros(8),
        np.zeros(int(solve_work_size(n, d)) - 1),
    )
    assert status == STATIC_WORK_TOO_SMALL
    # Each view is bounds-checked too: a size function out of step with its cuts raises.
    from crane_dynamics.model.layout import take

    view, after = take(np.zeros(10), 4, (2, 3))
    assert view.shape == (2, 3) and after == 10
    with pytest.raises(IndexError):
        take(np.zeros(10), 5, (2, 3))
    last = sim.state
    sim._work = short
    with pytest.raises(cd.SolverFault, match="work buffer of .* values is too small"):
        sim.step(0.5, 0.02)
    assert sim.state is last


def test_slack_rope_is_a_fault_and_keeps_the_last_state(crane):
    """Unwinding faster than free fall (drum acceleration lifted) slackens the rope."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    sim.set_drum_limits(max_speed=50.0, max_acceleration=1e4)
    with pytest.raises(cd.SlackRopeFault) as caught:
        lift(sim, 1.0, -50.0)
    assert caught.value.last_good_state is sim.state
    assert sim.state.span_tensions.min() > 0.0


def test_two_blocking_is_a_fault(crane):
    sim = cd.Simulator(crane, track_equilibrium=False)
    sim.reset(hook_position=[0.0, 0.0, -2.2], at_equilibrium=True)
    with pytest.raises(cd.TwoBlockFault):
        lift(sim, 20.0, 1.0)
    assert sim.state.hook_position[2] < -1.5


def test_running_out_of_rope_and_grooves_are_faults(crane):
    sim = cd.Simulator(crane, track_equilibrium=False)
    with pytest.raises(cd.DrumLimitFault, match="out of rope"):
        lift(sim, 60.0, -1.2)
    short = dataclasses.replace(
        crane,
        drum=dataclasses.replace(
            crane.drum,
            ends=(
                dataclasses.replace(crane.drum.ends[0], groove_limits=(-1.45, -1.2)),
                crane.drum.ends[1],
            ),
        ),
    )
    sim = cd.Simulator(short, track_equilibrium=False)
    with pytest.raises(cd.DrumLimitFault, match="out of grooves"):
        lift(sim, 60.0, 1.2)


def test_a_solver_failure_is_a_fault(crane):
    """A step far beyond the stable range (20 s against the block's 0.3 s pitch period) makes
    the constraint Newton diverge: a SolverFault that names the stage, and the state kept."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    before = sim.state
    with pytest.raises(cd.SolverFault, match="solver failure at t = 20"):
        sim.step(0.5, 20.0)
    assert sim.state is before


def test_load_change_scales_the_tension(crane):
    sim = cd.Simulator(crane, track_equilibrium=False)
    sim.reset(at_equilibrium=True)
    before = sim.state.span_tensions.sum()
    sim.set_load_mass(50000.0)
    after = sim.state.span_tensions.sum()
    ratio = (crane.block.mass + 50000.0) / crane.total_mass
    assert after / before == pytest.approx(ratio, rel=1e-3)
    with pytest.raises(cd.ConfigError, match="load.mass"):
        sim.set_load_mass(-1.0)
    # A load change keeps drum limits set at run time.
    sim.set_drum_limits(max_speed=0.3)
    sim.set_load_mass(60000.0)
    assert sim.max_drum_speed == 0.3


def test_equaliser_friction_does_not_chatter(crane):
    """The equaliser pulley (6) turns at ~mm/s of rope speed, inside the friction smoothing
    band. In a steady lift its tension step must evolve with the block's swings (seconds), not
    flip from step to step: successive changes may alternate in sign on at most 10 % of steps
    (an explicit friction update alternates on nearly every step)."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    sim.reset(at_equilibrium=True)
    states = lift(sim, 30.0, 0.9)[100:]  # after the 2 s drum ramp and its transient
    step6 = np.array([s.span_tensions[6] / s.span_tensions[5] for s in states])
    changes = np.diff(step6)
    alternations = np.count_nonzero(changes[1:] * changes[:-1] < 0.0)
    assert alternations < 0.1 * len(changes)


def test_holding_gives_uniform_tension(crane):
    """At rest no sheave turns, every friction step is zero, and the spans share one tension."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    state = sim.reset(at_equilibrium=True)
    assert state.span_tensions.max() / state.span_tensions.min() - 1.0 < 1e-12
    held = lift(sim, 2.0, 0.0)[-1]
    assert held.span_tensions.max() / held.span_tensions.min() - 1.0 < 1e-6


def test_orientation_stays_a_unit_quaternion(crane):
    sim = cd.Simulator(crane, track_equilibrium=False)
    for state in lift(sim, 20.0, 0.9):
        assert abs(np.linalg.norm(state.hook_orientation) - 1.0) < 1e-14


def test_swing_amplitude_follows_the_adiabatic_invariant(crane):
    """A pendulum shortened slowly keeps E / omega: its swing amplitude scales as L^(1/4) (the
    paper's Fig. 12: the amplitude shrinks near the fixed pulleys). Lossless crane (friction
    couples the fore-aft swing into the lateral one), released 67 mm off its equilibrium,
    hoisted 24 m at 0.1 m/s: adiabatic, since dL/dt / (omega L) <= 0.015. L is the axles'
    depth below the fixed pulleys plus the 0.97 m from the axles down to the centre of mass;
    that choice, and sampling one swing per window, are worth a few per cent: tolerance 10 %."""
    from crane_dynamics.scenario import Profile

    lossless = dataclasses.replace(crane, efficiency=1.0)
    sim = cd.Simulator(lossless, track_equilibrium=False)
    z0 = sim.reset().hook_position[2]
    profile = Profile(((0.0, 0.0), (5.0, 0.1), (240.0, 0.1)))
    dt = 0.05
    t, x, z = [], [], []
    for k in range(1, int(240.0 / dt) + 1):
        state = sim.step_hoist(z0 + profile.distance(k * dt), dt, hoist_speed=profile.speed(k * dt))
        t.append(state.t), x.append(state.hook_position[0]), z.append(state.hook_position[2])
    t, x, z = np.array(t), np.array(x), np.array(z)
    axle_to_com = 0.55 + 0.419

    def amplitude_and_length(start: float) -> tuple[float, float]:
        depth = -np.interp(start, t, z) - 0.55 + axle_to_com
        period = 2 * math.pi * math.sqrt(depth / G)
        window = (t >= start) & (t < start + period)
        return 0.5 * np.ptp(x[window]), float(-z[window].mean() - 0.55 + axle_to_com)

    first, first_length = amplitude_and_length(6.0)
    last_start = t[-1] - 2 * math.pi * math.sqrt((-z[-1] - 0.55 + axle_to_com) / G)
    last, last_length = amplitude_and_length(last_start)
    assert first > 0.05
    assert last / first == pytest.approx((last_length / first_length) ** 0.25, rel=0.10)


@pytest.mark.parametrize("name", ["polar_crane.yaml", "single_drum_4fall.yaml"])
def test_reset_starts_with_the_exact_rope_length(repo_root, name):
    """The rope's length is defined by the start pose: the first state has no length error."""
    sim = cd.Simulator(load_crane(repo_root / "config" / name), track_equilibrium=False)
    assert abs(sim.state.rope_length_error) < 1e-12
    assert abs(sim.reset(at_equilibrium=True).rope_length_error) < 1e-9
