"""The whole polar crane in motion: trolley travel, bridge slewing, the hoist brake.

The trolley and the bridge are prescribed kinematically; the block stays a free body in the
inertial frame, so the swing that follows is the model's own. The tests compare it with the
statics of the same rope under the field the moving trolley feels (gravity minus its
acceleration), the classic one-period input-shaping result, the centrifugal field of a slewing
bridge, the energy the drives put in, and, for the brake, the tension of a load decelerated by
an inextensible rope.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import crane_dynamics as cd
from crane_dynamics.model.config import Travel
from crane_dynamics.model.readout import ReadoutLayout
from crane_dynamics.model.state import from_trolley_frame, readout

pytestmark = []

LIMITS = dict(
    trolley_range=(-20.0, 20.0),
    trolley_start=-15.0,
    trolley_max_speed=5.0,
    trolley_max_acceleration=0.05,
    bridge_max_speed=0.2,
    bridge_max_acceleration=0.002,
)


@pytest.fixture(scope="module")
def moving(example_crane):
    """The example crane, lossless (the swing undamped), on a trolley and bridge that move."""
    return dataclasses.replace(example_crane, efficiency=1.0, travel=Travel(**LIMITS))


def settled(crane) -> cd.Simulator:
    sim = cd.Simulator(crane, track_equilibrium=False)
    sim.reset(at_equilibrium=True)
    return sim


def upward_crossings(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Linearly interpolated times at which q crosses zero upwards."""
    k = np.nonzero((q[:-1] < 0.0) & (q[1:] >= 0.0))[0]
    return t[k] - q[k] * (t[k + 1] - t[k]) / (q[k + 1] - q[k])


def test_the_tilted_field_statics_is_the_pendulum_tilt(moving):
    """Relative to a trolley accelerating at a the block hangs as under gravity tilted by
    atan(a/g): its centre of mass moves back by (a/g) times its height below the point it
    swings about, and the tension rises by sqrt(1 + (a/g)^2)."""
    sim = settled(moving)
    rest = sim.equilibrium(drum_speed=0.0)
    a = 0.2
    tilted = sim.equilibrium(drum_speed=0.0, acceleration=(a, 0.0, 0.0))
    back = tilted.hook_position_trolley[0] - rest.hook_position_trolley[0]
    assert back < 0.0  # the load lags behind an accelerating trolley
    # The total tension scales with the field's magnitude (the block's weight tilted).
    ratio = tilted.span_tensions.sum() / rest.span_tensions.sum()
    assert ratio == pytest.approx(math.hypot(1.0, a / moving.gravity), rel=1e-6)
    # The tilt: the offset over the swing length is a/g; the swing length from the modes'
    # x-swing period (L = g (T / 2 pi)^2, the block nearly a point pendulum at 30 m).
    period = sim.modes().period("x swing")
    length = moving.gravity * (period / (2.0 * math.pi)) ** 2
    assert -back / length == pytest.approx(a / moving.gravity, rel=0.03)


def test_a_constant_trolley_acceleration_swings_from_rest_to_twice_the_offset(moving):
    """Started at rest under a trolley that accelerates at a: relative to the trolley the block
    swings between its start and twice the tilted equilibrium's offset, about that offset, at
    the period of the x swing that modes() gives (2 %)."""
    sim = settled(moving)
    x0 = sim.state.hook_position_trolley[0]
    a = LIMITS["trolley_max_acceleration"]
    offset = (
        sim.equilibrium(drum_speed=0.0, acceleration=(a, 0.0, 0.0)).hook_position_trolley[0] - x0
    )
    period = sim.modes().period("x swing")
    dt = 0.02
    states = [
        sim.step(0.0, dt, trolley_speed=LIMITS["trolley_max_speed"])
        for _ in range(int(round(2.0 * period / dt)))
    ]
    t = np.array([s.t for s in states])
    speed = np.array([s.trolley_speed for s in states])
    assert np.allclose(speed, a * t, rtol=1e-12)  # the drive accelerates at exactly a
    relative = np.array([s.hook_position_trolley[0] for s in states]) - x0
    assert relative.mean() == pytest.approx(offset, rel=0.02)
    assert relative.min() == pytest.approx(2.0 * offset, rel=0.02)
    crossings = upward_crossings(t, relative - offset)
    assert len(crossings) >= 2
    assert np.diff(crossings).mean() == pytest.approx(period, rel=0.02)


def test_an_acceleration_lasting_one_period_leaves_no_swing(moving):
    """Accelerating for exactly one swing period and then running at constant speed leaves a
    residual swing below 5 % of the offset (the one-period input shaper); stopping the
    acceleration at half a period instead leaves twice the offset (the worst case)."""
    sim = settled(moving)
    x0 = sim.state.hook_position_trolley[0]
    a = LIMITS["trolley_max_acceleration"]
    offset = abs(
        sim.equilibrium(drum_speed=0.0, acceleration=(a, 0.0, 0.0)).hook_position_trolley[0] - x0
    )
    period = sim.modes().period("x swing")
    steps = int(round(period / 0.02))
    dt = period / steps

    def residual_swing(accelerating_steps: int) -> float:
        sim = settled(moving)
        for _ in range(accelerating_steps):
            sim.step(0.0, dt, trolley_speed=LIMITS["trolley_max_speed"])
        cruise = sim.state.trolley_speed
        states = [sim.step(0.0, dt, trolley_speed=cruise) for _ in range(steps)]
        assert all(s.trolley_speed == cruise for s in states)
        relative = np.array([s.hook_position_trolley[0] for s in states]) - x0
        return float(np.abs(relative).max())

    assert residual_swing(steps) < 0.05 * offset
    assert residual_swing(steps // 2) == pytest.approx(2.0 * offset, rel=0.05)


def test_a_slewing_bridge_throws_the_block_out_to_the_centrifugal_equilibrium(moving):
    """The bridge turned up slowly (over 11 swing periods) to a constant rate w with the
    trolley at R = 10 m: relative to the trolley the block settles outward, about the static
    equilibrium under gravity plus the centrifugal field w^2 rho (rho the block's radius,
    iterated to the equilibrium's own), to 2 %; for small w about w^2 R L / g."""
    crane = dataclasses.replace(
        moving,
        travel=dataclasses.replace(
            moving.travel, trolley_start=10.0, bridge_max_acceleration=0.0005
        ),
    )
    sim = settled(crane)
    x0, y0 = sim.state.hook_position_trolley[:2]
    omega = 0.06
    dt = 0.05
    while sim.state.bridge_speed < omega:
        sim.step(0.0, dt, bridge_speed=omega)
    period = sim.modes().period("x swing")
    states = [sim.step(0.0, dt, bridge_speed=omega) for _ in range(int(round(3 * period / dt)))]
    assert all(s.bridge_speed == pytest.approx(omega, rel=1e-12) for s in states)
    radial = np.array([s.hook_position_trolley[0] for s in states]) - x0
    tangential = np.array([s.hook_position_trolley[1] for s in states]) - y0
    relative = sim.state.hook_position_trolley.copy()
    relative[:2] = (x0, y0)
    for _ in range(2):  # the field where the block hangs, which the field moves
        world = from_trolley_frame(relative, sim.state.bridge_angle, sim.state.trolley_position)
        field = -(omega**2) * np.array([world[0], world[1], 0.0])
        relative = sim.equilibrium(drum_speed=0.0, acceleration=field).hook_position_trolley
    expected = relative[0] - x0
    length = crane.gravity * (period / (2.0 * math.pi)) ** 2
    assert expected == pytest.approx(omega**2 * 10.0 * length / crane.gravity, rel=0.05)
    assert radial.mean() == pytest.approx(expected, rel=0.02)
    # At a constant rate there is no Euler force: no mean offset along the bridge's motion.
    assert abs(tangential.mean()) < 0.02 * expected


def test_the_drives_work_is_the_blocks_energy(moving):
    """Lossless: the drum's work plus the trolley's and the bridge's equals the block's
    kinetic plus potential energy change, to 1e-6 of the work, while all three move."""
    crane = dataclasses.replace(
        moving, travel=dataclasses.replace(moving.travel, trolley_start=5.0)
    )
    sim = settled(crane)
    first = sim.state
    dt = 0.02
    for k in range(1000):
        t = (k + 1) * dt
        sim.step(
            0.8 if t < 12.0 else 0.0,
            dt,
            trolley_speed=1.0 if t < 8.0 else -0.5,
            bridge_speed=0.05 if t < 15.0 else 0.0,
        )
    last = sim.state
    assert last.trolley_position != first.trolley_position and last.bridge_angle > 0.0
    work = last.drum_work + last.travel_work
    energy = (
        last.kinetic_energy + last.potential_energy - first.kinetic_energy - first.potential_energy
    )
    assert abs(last.travel_work) > 100.0 and abs(last.drum_work) > 1e4
    assert abs(work - energy) < 1e-6 * (abs(last.drum_work) + abs(last.travel_work))
    assert abs(last.rope_length_error) < 1e-9


def test_the_trolley_stops_within_its_range_at_its_deceleration(moving):
    crane = dataclasses.replace(
        moving,
        travel=dataclasses.replace(moving.travel, trolley_range=(-15.0, 15.0), trolley_start=12.0),
    )
    sim = settled(crane)
    dt = 0.02
    states = [sim.step(0.0, dt, trolley_speed=5.0) for _ in range(1500)]
    speeds = [s.trolley_speed for s in states]
    assert max(s.trolley_position for s in states) <= 15.0
    assert sim.state.trolley_position == pytest.approx(15.0, abs=0.02)
    assert speeds[-1] == 0.0
    change = np.abs(np.diff([0.0, *speeds]))
    assert change.max() <= LIMITS["trolley_max_acceleration"] * dt * (1.0 + 1e-9)


def test_the_hoist_brake_decelerates_the_load_at_the_rope_s_rate(moving):
    """Lowering at speed, the emergency stop: the drum decelerates at the brake's rate to rest
    and stays held whatever it is asked; during the stop the inextensible rope decelerates the
    load with it, so the ropes carry m (g + a) (a the hook's deceleration, from the reeving's
    ratio): a dynamic factor of 1 + a / g (1 %)."""
    brake = 1.5
    crane = dataclasses.replace(
        moving, drum=dataclasses.replace(moving.drum, brake_deceleration=brake)
    )
    sim = settled(crane)
    static = sim.state.span_tensions.sum()
    dt = 0.01
    for _ in range(400):
        sim.step(-crane.drum.max_speed, dt)
    lowering = sim.state
    assert sim.state.drum_speed == pytest.approx(-crane.drum.max_speed)
    sim.emergency_stop()
    assert sim.brake_engaged
    states = [sim.step(-crane.drum.max_speed, dt) for _ in range(300)]
    speeds = np.array([s.drum_speed for s in states])
    stopping = int(math.ceil(crane.drum.max_speed / (brake * dt)))
    assert np.allclose(np.diff(speeds[: stopping - 1]), brake * dt, rtol=1e-9)
    assert np.all(speeds[stopping:] == 0.0) and all(s.brake_engaged for s in states)
    # Hook metres per drum radian, from the hook's own motion while lowering steadily.
    rate = abs(lowering.hook_velocity[2] / lowering.drum_speed)
    a = rate * brake
    during = np.array([s.span_tensions.sum() for s in states[5 : stopping - 5]])
    assert during.mean() / static == pytest.approx(1.0 + a / crane.gravity, rel=0.01)
    sim.release_brake()
    assert not sim.brake_engaged
    assert sim.step(0.5, dt).drum_speed > 0.0


def test_the_readout_fields_mean_what_they_name(example_crane):
    """The fields a node reads every period, packed by one compiled call (model/readout.py),
    checked against what they mean, on a crane hoisting while its trolley and bridge move
    (every field non-zero): the trolley-frame position is the world position carried back;
    the centroid's velocity and the pulley speeds are the rates of the centroid's positions
    and the pulley angles (central differences, error O(dt^2): below 1e-3 of the largest
    rate at dt = 0.01 s for a swing period of 11 s); the tensions step by no more than the
    efficiency's factor across a pulley; the orientation is a unit quaternion. An eager copy
    packs to the same readout (the fields' order and the kernel's offsets agree)."""
    crane = dataclasses.replace(example_crane, travel=Travel(**LIMITS))
    sim = cd.Simulator(crane)
    sim.reset(at_equilibrium=True)
    dt = 0.01
    states = [sim.step(0.8, dt, trolley_speed=1.0, bridge_speed=0.05) for _ in range(300)]
    before, state, after = states[-3], states[-2], states[-1]
    layout = ReadoutLayout(len(crane.span_names))
    packed = readout(state)
    assert packed.shape == (layout.size,)
    assert not packed.flags.writeable
    np.testing.assert_array_equal(readout(dataclasses.replace(state)), packed)
    for name, cut in layout.slices.items():
        np.testing.assert_array_equal(np.atleast_1d(getattr(state, name)), packed[cut], name)
    assert abs(state.trolley_position) > 1.0 and abs(state.bridge_angle) > 1e-3
    assert np.isfinite(state.static_position).all()
    back = from_trolley_frame(
        state.hook_position_trolley, state.bridge_angle, state.trolley_position
    )
    np.testing.assert_allclose(back, state.hook_position, rtol=0.0, atol=1e-12)
    rate = (after.hook_position - before.hook_position) / (2.0 * dt)
    assert np.abs(rate - state.hook_velocity).max() < 1e-3 * np.abs(state.hook_velocity).max()
    turn = (after.pulley_angles - before.pulley_angles) / (2.0 * dt)
    assert np.abs(turn - state.pulley_speeds).max() < 1e-3 * np.abs(state.pulley_speeds).max()
    steps = state.span_tensions[1:] / state.span_tensions[:-1]
    eta = crane.efficiency
    assert (steps >= eta * (1.0 - 1e-12)).all() and (steps <= (1.0 + 1e-12) / eta).all()
    assert np.linalg.norm(state.hook_orientation) == pytest.approx(1.0, abs=1e-12)
