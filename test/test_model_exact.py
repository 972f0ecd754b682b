"""The compiled step's exactness: rope forces as the length's gradient, energy, modes, statics.

Each test asserts a physical fact: a finite-difference check of the gradient, the energy
balance of a lossless crane, the O(dt^2) error of a symplectic scheme, small-oscillation
periods against the linearisation, equilibria from anywhere against a walked solution.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import crane_dynamics as cd
from crane_dynamics.model.body import matrix
from crane_dynamics.model.layout import REF_BETA, rope_views
from crane_dynamics.model.tension import (
    SATURATED,
    block_force,
    force_ratio_derivatives,
    tension_ratios,
)

pytestmark = []


def run_reference(sim) -> np.ndarray:
    """The run's tangent-angle reference (a drum entry's angle counts the rope wound on: the
    closed form's angles are put on the turns nearest it)."""
    return sim.compiled.views(sim.model_buffer).end_val[REF_BETA]


@pytest.fixture(scope="module")
def crane(example_crane):
    return example_crane


@pytest.fixture(scope="module")
def lossless(crane):
    return dataclasses.replace(crane, efficiency=1.0)


def test_rope_force_is_the_gradient_of_the_length(crane):
    """The length the position stage conserves, spans + wraps + wound, differentiated by
    central differences along each of the block's six coordinates and the drum angle, equals
    the gradient row the step uses (its sum of per-span parts). Step 1e-6: truncation ~1e-12,
    rounding ~1e-16 x 400 m / 1e-6 ~ 4e-8: tolerance 1e-6. The force along the spans at the
    tangent points (the paper's Eq. 5-6) misses the tangent points' motion at a fleet angle:
    here it is off by more than the tolerance."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    compiled = sim.compiled
    base = Rotation.from_rotvec([0.02, -0.03, 0.05]).as_quat()
    centroid = np.array([0.05, 0.02, -28.0])
    com = centroid + matrix(base) @ compiled.body.centre_of_mass
    rope = compiled.evaluate(
        matrix(base),
        centroid,
        3.0,
        compiled.closed_form(matrix(base), centroid, reference=run_reference(sim)),
        com,
        model=sim.model_buffer,
    )
    assert np.abs(rope.gradient.sum(axis=0) - rope.jacobian).max() < 1e-12
    h = 1e-6

    def length(delta: np.ndarray) -> float:
        rotation = Rotation.from_rotvec(delta[3:6]).as_matrix() @ matrix(base)
        centre = com + delta[:3]
        moved = compiled.evaluate(
            rotation,
            centre - rotation @ compiled.body.centre_of_mass,
            3.0 + delta[6],
            rope.beta,
            model=sim.model_buffer,
        )
        return moved.residual

    numeric = np.array([(length(h * e) - length(-h * e)) / (2 * h) for e in np.eye(7)])
    assert np.abs(numeric - rope.jacobian).max() < 1e-6
    along = np.zeros(6)
    for k in range(compiled.spans):
        u = rope.direction[k]
        for end, sign in ((0, -1.0), (1, 1.0)):
            if compiled.views(sim.model_buffer).end_val[0, end, k] > 0.5:  # on the block
                along[:3] += sign * -u
                along[3:] += np.cross(rope.points[end, k] - com, sign * -u)
    # Same force to first order (the fleet angles are ~1 degree), different beyond it.
    assert 1e-5 < np.abs(along + rope.jacobian[:6]).max() < 1e-2 * np.abs(rope.jacobian).max()


def test_velocity_maps_match_finite_differences(crane):
    """Eq. 20-22 (with the terms the paper drops), span, wrap and wound rates and the pulley
    speeds' inputs against central differences along a random generalised velocity."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    compiled = sim.compiled
    rotation0 = Rotation.from_rotvec([0.01, -0.02, 0.03]).as_matrix()
    centroid = np.array([0.1, -0.05, -20.0])
    com = centroid + rotation0 @ compiled.body.centre_of_mass
    rope = compiled.evaluate(
        rotation0,
        centroid,
        3.0,
        compiled.closed_form(rotation0, centroid, reference=run_reference(sim)),
        com,
        model=sim.model_buffer,
    )
    xi = np.random.default_rng(7).normal(size=7)
    h = 1e-6

    def moved(s: float):
        rotation = Rotation.from_rotvec(s * xi[3:6]).as_matrix() @ rotation0
        centre = com + s * xi[:3]
        return compiled.evaluate(
            rotation,
            centre - rotation @ compiled.body.centre_of_mass,
            3.0 + s * xi[6],
            rope.beta,
            model=sim.model_buffer,
        )

    plus, minus = moved(h), moved(-h)

    def rate(name: str) -> np.ndarray:
        return (getattr(plus, name) - getattr(minus, name)) / (2 * h)

    assert np.abs(rate("beta") - rope.beta_rate @ xi).max() < 1e-7
    assert np.abs(rate("lengths") - rope.length_rate @ xi).max() < 1e-7
    assert np.abs(rate("wound") - rope.wound_rate @ xi).max() < 1e-7
    radius = compiled.views(sim.model_buffer).pulley[0]
    assert np.abs(radius * rate("wraps") - rope.wrap_rate @ xi).max() < 1e-7


def test_friction_columns_match_finite_differences(crane):
    """The velocity stage's friction columns (the derivative of the rope's force on the block
    in xi through the tension ratios, summed pulley by pulley) against central differences of
    block_force(tension_ratios(xi)), at rope speeds where some pulleys are on their tanh's
    slope and the others saturated (both branches). Step 1e-6 m/s on a smoothing speed of
    0.01 m/s: the truncation (h^2/6 times the third derivative) and the rounding (1e-16 of
    forces of order one over 2e-6) leave ~5e-8 of the largest column entry (measured 5e-8
    here; 7e-7 at 1e-5, 3e-7 at 1e-7): tolerance 1e-6 of it."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    compiled = sim.compiled
    rotation = Rotation.from_rotvec([0.01, -0.02, 0.03]).as_matrix()
    centroid = np.array([0.1, -0.05, -20.0])
    com = centroid + rotation @ compiled.body.centre_of_mass
    buffer = compiled.evaluate_buffer(
        rotation,
        centroid,
        3.0,
        compiled.closed_form(rotation, centroid, reference=run_reference(sim)),
        com,
        model=sim.model_buffer,
    )
    rope = rope_views(buffer, compiled.spans, compiled.drum_ends)
    smoothing = crane.friction_smoothing_speed
    # The hook rising at 4 cm/s: pulley i (from the drum) sees ~0.04 i m/s, the first four on
    # the slope (below 20 smoothing speeds), the rest saturated.
    xi = np.array([0.02, -0.01, 0.04, 0.0, 0.0, 0.0, 0.004])
    speeds = compiled.rope_arrays(buffer).rope_speed_rate @ xi
    on_slope = np.abs(speeds) < SATURATED * smoothing
    assert on_slope.any() and not on_slope.all()

    def force(x: np.ndarray) -> np.ndarray:
        ratios, out = np.empty(compiled.spans), np.empty(6)
        tension_ratios(rope, x, crane.efficiency, smoothing, ratios)
        block_force(rope, ratios, out)
        return out

    ratios = np.empty(compiled.spans)
    tension_ratios(rope, xi, crane.efficiency, smoothing, ratios)
    columns = np.empty((6, 7))
    force_ratio_derivatives(rope, xi, ratios, crane.efficiency, smoothing, columns)
    h = 1e-6
    numeric = np.array([(force(xi + h * e) - force(xi - h * e)) / (2 * h) for e in np.eye(7)]).T
    assert np.abs(columns).max() > 1e-2  # N of force per N of tension per m/s: not noise
    assert np.abs(columns + numeric).max() < 1e-6 * np.abs(columns).max()


def test_lossless_lift_at_the_node_step_balances_energy(lossless):
    """The issue's bar at the node's 50 Hz: over a 25 m lift the drum's work equals the gained
    kinetic plus potential energy to 1e-6 of the work (the scheme closes it to ~1e-10)."""
    sim = cd.Simulator(lossless, track_equilibrium=False)
    start = sim.reset(at_equilibrium=True)
    dt = 0.02
    state = start
    while state.hoist_height < 25.0:
        state = sim.step(1.0, dt)
    gained = (
        state.kinetic_energy
        + state.potential_energy
        - (start.kinetic_energy + start.potential_energy)
    )
    assert abs(state.drum_work - gained) < 1e-6 * state.drum_work


def test_friction_loss_closes_the_energy_balance(crane):
    """eta = 0.98: drum work = gained energy + sheave loss (tension steps times the rope speeds
    over the sheaves), over a hoist and a stop, to 1e-8 of the work."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    start = sim.reset(at_equilibrium=True)
    for k in range(2000):
        state = sim.step(1.0 if k < 1500 else 0.0, 0.05)
    gained = (
        state.kinetic_energy
        + state.potential_energy
        - (start.kinetic_energy + start.potential_energy)
    )
    assert state.friction_loss > 0.03 * state.drum_work
    assert abs(state.drum_work - state.friction_loss - gained) < 1e-8 * state.drum_work


def test_a_held_drum_does_no_work(crane):
    """The drum's work is its torque times its speed: held, exactly zero, although the tangent
    points move round it as the block swings (they changed the wound length by millimetres)."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    first = sim.reset()
    wound = []
    for _ in range(1500):
        state = sim.step(0.0, 0.02)
        assert state.drum_work == 0.0
        wound.append(state.wound_length.sum())
    assert np.ptp(wound) > 1e-4
    assert first.drum_work == 0.0


def free_swing_energy_error(lossless, dt: float, seconds: float) -> np.ndarray:
    # The RATTLE step's own properties: one step per dt (the default sizes dt's steps).
    sim = cd.Simulator(lossless, track_equilibrium=False, integrator="rattle")
    start = sim.reset(hook_position=(0.0771118, -0.0000603, -30.0000782))
    total = start.kinetic_energy + start.potential_energy
    errors = []
    for _ in range(int(round(seconds / dt))):
        state = sim.step(0.0, dt)
        errors.append(state.kinetic_energy + state.potential_energy - total)
    return np.array(errors)


def test_free_swing_energy_error_is_bounded_and_second_order(lossless):
    """Drum held, lossless, released 10 mm off its equilibrium, 120 s (11 swings): RATTLE's
    energy error oscillates without drift (the last third no larger than the first), and
    halving dt divides it by about 4 (3 to 5.5: the error is O(dt^2))."""
    coarse = free_swing_energy_error(lossless, 0.04, 120.0)
    fine = free_swing_energy_error(lossless, 0.02, 120.0)
    third = len(coarse) // 3
    assert np.abs(coarse[-third:]).max() < 1.2 * np.abs(coarse[:third]).max()
    ratio = np.abs(coarse).max() / np.abs(fine).max()
    assert 3.0 < ratio < 5.5


def modal_coordinate(states, rest, shape, mass) -> np.ndarray:
    """The M-weighted projection of the block's displacement from rest on one mode shape."""
    com_rest = rest.hook_position + matrix(rest.hook_orientation) @ mass["offset"]
    out = []
    inverse = Rotation.from_quat(rest.hook_orientation).inv()
    for state in states:
        rotation = matrix(state.hook_orientation)
        com = state.hook_position + rotation @ mass["offset"]
        spin = (Rotation.from_quat(state.hook_orientation) * inverse).as_rotvec()
        delta = np.concatenate((com - com_rest, spin))
        out.append(shape @ (mass["matrix"] @ delta))
    return np.array(out)


def crossing_period(t: np.ndarray, q: np.ndarray) -> float:
    """Mean period between linearly interpolated upward zero crossings."""
    up = np.nonzero((q[:-1] < 0.0) & (q[1:] >= 0.0))[0]
    crossings = t[up] - q[up] * (t[up + 1] - t[up]) / (q[up + 1] - q[up])
    return float((crossings[-1] - crossings[0]) / (len(crossings) - 1))


def simulated_period(lossless, height: float, label: str, dt: float, periods: int) -> tuple:
    modes = cd.modes(lossless, height)
    shape = modes.shapes[modes.labels.index(label)]
    sim = cd.Simulator(lossless, track_equilibrium=False, integrator="rattle")  # one step per dt
    rest0 = sim.equilibrium(hook_height=height, drum_speed=0.0)
    # Start displaced along the mode (the rope's length is fixed by the start pose), then
    # measure about the equilibrium that rope length has.
    delta = (
        0.02 * shape / np.abs(shape[:3]).max() if label != "yaw" else 0.01 * shape / abs(shape[5])
    )
    start_rotation = Rotation.from_rotvec(delta[3:]) * Rotation.from_quat(rest0.hook_orientation)
    offset = sim.body.centre_of_mass
    com0 = rest0.hook_position + matrix(rest0.hook_orientation) @ offset + delta[:3]
    centroid = com0 - start_rotation.as_matrix() @ offset
    sim.reset(hook_position=centroid, hook_orientation=start_rotation.as_quat())
    rest = sim.equilibrium(drum_speed=0.0)
    # The modes of this rope (its drum entries are where the reset put them). The swings in x
    # and y are nearly degenerate: their shapes turn with any small change of the equilibrium,
    # so project on the modes of the one the motion is about.
    modes = sim.modes()
    shape = modes.shapes[modes.labels.index(label)]
    rotation = matrix(rest.hook_orientation)
    mass = {
        "offset": offset,
        "matrix": np.block(
            [
                [sim.body.mass * np.eye(3), np.zeros((3, 3))],
                [np.zeros((3, 3)), rotation @ sim.body.inertia @ rotation.T],
            ]
        ),
    }
    states = [sim.step(0.0, dt) for _ in range(int(round(periods * modes.period(label) / dt)))]
    t = np.array([s.t for s in states])
    q = modal_coordinate(states, rest, shape, mass)
    return crossing_period(t, q), modes.period(label)


@pytest.mark.parametrize("height", [-30.0, -20.0])
@pytest.mark.parametrize("label, dt", [("x swing", 0.02), ("y swing", 0.02), ("yaw", 0.01)])
def test_simulated_periods_match_the_modes_and_converge_as_dt_squared(lossless, height, label, dt):
    """Lossless, drum held, started along one mode shape: the period between zero crossings of
    its modal coordinate matches modes() to 1e-4, and its error shrinks by about 4 when dt
    halves (Stormer-Verlet's (omega dt)^2 / 24; amplitudes of 2 cm and 0.01 rad add < 1e-6)."""
    coarse, expected = simulated_period(lossless, height, label, 2 * dt, 6)
    fine, _ = simulated_period(lossless, height, label, dt, 6)
    assert fine == pytest.approx(expected, rel=1e-4)
    assert 3.0 < (coarse - expected) / (fine - expected) < 5.0


def test_equilibrium_converges_from_a_fresh_simulator_at_every_height(crane, lossless):
    """Every reachable hook height in 0.5 m steps, eta = 1 and 0.98, holding, hoisting and
    lowering, each from a fresh simulator (the block at z = -30): the solution agrees with one
    walked there in 0.5 m steps from the start, to 1e-6 m."""
    for model in (lossless, crane):
        low, high = cd.Simulator(model, track_equilibrium=False).reachable_heights()
        heights = np.arange(np.ceil(low * 2) / 2, high, 0.5)
        assert heights[0] < -33.5 and heights[-1] > -2.5
        for drum_speed in (0.0, 0.5, -0.5):
            walker = cd.Simulator(model, track_equilibrium=False)
            walked = {}
            for z in np.concatenate(
                (
                    np.arange(-30.0, heights[0] - 0.25, -0.5),
                    np.arange(-29.5, heights[-1] + 0.25, 0.5),
                )
            ):
                walked[round(float(z), 3)] = walker.equilibrium(
                    hook_height=float(z), drum_speed=drum_speed
                ).hook_position
            for z in heights:
                fresh = cd.Simulator(model, track_equilibrium=False)
                state = fresh.equilibrium(hook_height=float(z), drum_speed=drum_speed)
                assert state.hook_position[2] == pytest.approx(z, abs=1e-9)
                assert np.abs(state.hook_position - walked[round(float(z), 3)]).max() < 1e-6


def test_equilibrium_at_a_drum_angle_from_anywhere(crane):
    """By drum angle too: a fresh simulator finds the equilibrium at the drum's limits, and a
    swinging one finds the same pose as a resting one, to 1e-8 m."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    low, high = sim.drum_angle_range()
    for angle in (low + 0.05, 0.0, 100.0, high - 0.05):
        rest = cd.Simulator(crane, track_equilibrium=False).equilibrium(
            drum_angle=angle, drum_speed=0.0
        )
        swinging = cd.Simulator(crane, track_equilibrium=False)
        for _ in range(137):
            swinging.step(0.0, 0.02)
        other = swinging.equilibrium(drum_angle=angle, drum_speed=0.0)
        assert np.abs(rest.hook_position - other.hook_position).max() < 1e-8


def test_drum_held_swing_runs_600_s_without_a_fault(crane):
    """The issue's false fault: released 10 mm forward of its equilibrium with the drum held,
    tracking on, 600 s at 50 Hz. Friction damps the swing; the tracked static pose stays the
    equilibrium at the held drum angle."""
    sim = cd.Simulator(crane)
    sim.reset(hook_position=(0.0771118, -0.0000603, -30.0000782))
    rest = sim.equilibrium(drum_speed=0.0).hook_position
    for _ in range(30000):
        state = sim.step(0.0, 0.02)
    assert state.t == pytest.approx(600.0)
    assert np.abs(state.static_position - rest).max() < 1e-8
    assert abs(state.hook_position[0] - rest[0]) < 0.01


def test_tracked_equilibrium_does_not_depend_on_the_path(crane):
    """During a lift the tracked static pose (warm-started from the last two) is the one a
    fresh solve finds at the same drum angle and speed, to 1e-8 m: no rule about when it was
    tracked is needed."""
    sim = cd.Simulator(crane)
    for k in range(1, 1201):
        state = sim.step(0.9 if k < 900 else -0.4, 0.02)
        if k % 200 == 0:
            fresh = cd.Simulator(crane, track_equilibrium=False).equilibrium(
                drum_angle=state.drum_angle, drum_speed=state.drum_speed
            )
            assert np.abs(state.static_position - fresh.hook_position).max() < 1e-8


def test_the_committed_rope_length_is_the_evaluated_one(crane):
    """The position stage's last Newton step is not followed by a rope evaluation: the length
    it reports is the evaluated one plus the gradient times the nanometre move. Solving the
    tangents again at the committed pose gives that length to the rounding of a sum of lengths
    some 500 m long (1e-12 m, a few units in its last place; the remainder is second order,
    ~1e-17 m), and within the constraint's 1e-10 m, while the block swings."""
    from scipy.spatial.transform import Rotation

    sim = cd.Simulator(crane, track_equilibrium=False)
    for k in range(1, 301):
        state = sim.step(1.0 if k < 150 else -0.6, 0.02)
        if k % 30 == 0:
            rotation = Rotation.from_quat(state.hook_orientation).as_matrix()
            beta = sim.rope().beta
            rope = sim.compiled.evaluate(
                rotation, state.hook_position, state.drum_angle, beta, model=sim.model_buffer
            )
            assert abs(rope.residual - state.rope_length_error) < 1e-12
            assert abs(rope.residual) < 1e-10


def test_tracking_shows_verified_extrapolations_within_the_tolerance(crane):
    """At a steady drum speed the tracking solves only where the prediction from the last
    solved equilibria (the quadratic through three, the secant through two) could be off by
    more than a quarter of the tolerance (Lagrange's remainder with the derivative the last
    solve measured): at 0.9 rad/s nearly every step is shown from the prediction (the secant
    alone showed about one step in two). In the drum's acceleration to it (a ramp of the drum
    speed: the curve is followed in time) some steps are shown too, where the friction steps
    have saturated. Every shown pose, each step compared, is a fresh solve's to 1e-9 m (the
    tolerance), skipped steps and solved ones alike, in the ramp and after it."""
    from crane_dynamics.model.layout import STATIC_DRUM_ANGLE

    sim = cd.Simulator(crane)
    check = cd.Simulator(crane, track_equilibrium=False)
    shown = solved = shown_in_ramp = 0
    for _ in range(600):
        state = sim.step(0.9, 0.02)
        new = sim._buffer[STATIC_DRUM_ANGLE] == state.drum_angle
        if state.drum_speed < 0.9:
            shown_in_ramp += not new
        elif new:
            solved += 1
        else:
            shown += 1
        fresh = check.equilibrium(drum_angle=state.drum_angle, drum_speed=state.drum_speed)
        assert np.abs(state.static_position - fresh.hook_position).max() < 1e-9
    assert shown > 10 * solved
    assert shown_in_ramp > 5


def test_tracking_near_the_top_of_the_lift_shows_cubic_predictions(crane, repo_root):
    """In the paper's lift, over the last 45 s of the steady hoist below the top, where the
    equilibrium path bends fastest, the tracking at dt 0.05 s solves fewer than one step in
    six: the cubic through the last four solved equilibria reaches where the quadratic's
    remainder forbids (88 solves here; 267 with the quadratic alone). Every shown
    pose is a fresh solve's to 1e-9 m, the tolerance."""
    from crane_dynamics.model.layout import STATIC_TIME, T
    from crane_dynamics.scenario import load_scenario

    scenario = load_scenario(repo_root / "config" / "scenarios" / "paper_lift.yaml")
    drum_rate = 12 / (2 * crane.drum.pitch_radius)
    sim = cd.Simulator(crane)
    sim.reset(hook_position=scenario.hook_position)
    check = cd.Simulator(crane, track_equilibrium=False)
    solved = compared = 0
    for k in range(1, int(250.0 / 0.05) + 1):
        state = sim.step(drum_rate * scenario.profile.speed(k * 0.05), 0.05)
        if k * 0.05 <= 205.0 + 1e-9:
            continue
        compared += 1
        solved += sim._buffer[STATIC_TIME] == sim._buffer[T]
        fresh = check.equilibrium(drum_angle=state.drum_angle, drum_speed=state.drum_speed)
        assert np.abs(state.static_position - fresh.hook_position).max() < 1e-9
    assert compared == 900
    assert solved < compared / 6


def test_tracking_in_time_holds_its_budget_where_drum_and_trolley_stop_together(crane):
    """A drive of hoisting, lowering, travelling and slewing, ending with the drum and the
    trolley braked to a standstill together (dt 0.05 s; it came from a random drive). As the
    drum slows, the friction steps leave their saturation exponentially in time, so the
    remainder a solve measured underestimates later ones: each shown pose stays within twice
    the quarter-tolerance budget of a fresh solve (5e-10 m; 2.4e-10 here). A cubic in time,
    tried, showed 7.7e-10 m; it is not used in time."""
    drive = [
        (0.953, 0.11, 0.0, 99),
        (-1.187, 0.0, -0.0013, 248),
        (0.0, -0.098, 0.0, 183),
        (1.189, 0.117, 0.0, 150),
        (0.0, 0.0, 0.0, 59),
    ]
    sim = cd.Simulator(crane)
    twin = cd.Simulator(crane, track_equilibrium=False)
    for drum_speed, trolley_speed, bridge_speed, steps in drive:
        for _ in range(steps):
            state = sim.step(drum_speed, 0.05, trolley_speed, bridge_speed)
            twin.step(drum_speed, 0.05, trolley_speed, bridge_speed)
            fresh = twin.equilibrium(drum_angle=state.drum_angle, drum_speed=state.drum_speed)
            assert np.abs(state.static_position - fresh.hook_position).max() < 5e-10


def test_tracking_follows_a_travelling_trolley_by_prediction(crane):
    """With the trolley travelling and the bridge slewing while the drum hoists, every input
    lies on a line (or, accelerating, a quadratic) in time, and so does the equilibrium: most
    steps are shown from the prediction, carried with the trolley (before, each one solved),
    and each is a fresh solve's at the same drum angle, speed and trolley pose to 1e-9 m. The
    untracked twin takes the same steps: the tracking does not touch the dynamics."""
    from crane_dynamics.model.layout import STATIC_DRUM_ANGLE

    sim = cd.Simulator(crane)
    twin = cd.Simulator(crane, track_equilibrium=False)
    shown = solved = 0
    for _ in range(400):
        state = sim.step(0.9, 0.02, trolley_speed=0.1, bridge_speed=0.01)
        same = twin.step(0.9, 0.02, trolley_speed=0.1, bridge_speed=0.01)
        assert same.trolley_position == state.trolley_position
        if sim._buffer[STATIC_DRUM_ANGLE] == state.drum_angle:
            solved += 1
        else:
            shown += 1
        fresh = twin.equilibrium(drum_angle=state.drum_angle, drum_speed=state.drum_speed)
        assert np.abs(state.static_position - fresh.hook_position).max() < 1e-9
    assert state.trolley_speed == pytest.approx(0.1) and state.bridge_speed == pytest.approx(0.01)
    assert shown > 3 * solved


def test_modes_of_parallel_falls_are_the_pendulum(repo_root):
    """Two parallel vertical falls of length L to a pulley at the centre of mass: the swing in
    the pulley's plane is the simple pendulum 2 pi sqrt(L / g), to the circles' rolling (the
    tangent points move by r theta): 1e-3."""
    from crane_helpers import G, parallel_fall_crane

    crane = parallel_fall_crane(10.0)
    modes = cd.modes(crane, -10.0)
    assert modes.period("x swing") == pytest.approx(2 * np.pi * np.sqrt(10.0 / G), rel=1e-3)
    assert modes.periods[-1] == 0.0 and modes.labels[-1] == "z bounce"


def test_a_drum_angle_and_its_hook_height_are_one_equilibrium(lossless):
    """equilibrium(drum_angle) and equilibrium(hook_height) at its height agree on the drum
    angle (1e-6 rad) over the whole drum: a drum entry's closed-form angle is put on the turn
    its rope is wound to, never a groove (2 pi of drum angle, 0.68 m of hook) away."""
    sim = cd.Simulator(lossless, track_equilibrium=False)
    sim.reset(at_equilibrium=True)
    low, high = sim.drum_angle_range()
    for angle in np.linspace(low + 0.5, high - 0.5, 9):
        rest = sim.equilibrium(drum_angle=angle, drum_speed=0.0)
        back = sim.equilibrium(hook_height=rest.hook_position[2], drum_speed=0.0)
        assert back.drum_angle == pytest.approx(angle, abs=1e-6)
