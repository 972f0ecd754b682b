"""The elastic rope: the bounce against the spring the reeving makes, the limit E A -> inf,
and the emergency stop against the single-degree-of-freedom oscillator of the same stiffness
(the static stretch and the rope at rest with friction: test_model_elastic_friction.py).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import crane_dynamics as cd
from crane_dynamics.model.config import Rope
from crane_dynamics.model.layout import PULLEY_RADIUS

pytestmark = []

EA = 5.9e7  # N: a 36 mm steel wire rope (0.58 fill, E = 100 GPa on the metallic area)


@pytest.fixture(scope="module")
def elastic(example_crane):
    return dataclasses.replace(example_crane, efficiency=1.0, rope=Rope(axial_stiffness=EA))


def spring(sim: cd.Simulator) -> tuple[float, float]:
    """The reeving's vertical stiffness at the current equilibrium: the free rope (spans and
    wraps) is in series along the one rope, L of unstretched rope stretching by L / (E A) per
    newton, and the block hangs on n = dL/dz of it in parallel, k = n^2 E A / L. Returns
    (k, m)."""
    rest = sim.equilibrium(drum_speed=0.0)
    rope = sim.rope()
    slope = float(rope.jacobian[2])
    radii = sim.compiled.views(sim.model_buffer).pulley[PULLEY_RADIUS]
    geometric = float(rope.lengths.sum() + radii @ rope.wraps)
    unstretched = geometric / (1.0 + float(rest.span_tensions.mean()) / EA)
    return slope**2 * EA / unstretched, sim.crane.total_mass


def test_the_bounce_period_is_the_reevings_spring(elastic):
    """The bounce (drum held, set off by a short drum move) has the period 2 pi sqrt(m / k)
    of the spring the reeving makes (1 %), simulated and from modes()."""
    sim = cd.Simulator(elastic, track_equilibrium=False)
    sim.reset(at_equilibrium=True)
    k, m = spring(sim)
    expected = 2.0 * math.pi * math.sqrt(m / k)
    modes = sim.modes()
    assert modes.period("z bounce") == pytest.approx(expected, rel=0.01)
    dt = 0.001
    for _ in range(20):
        sim.step(-1.0, dt)
    states = [sim.step(0.0, dt) for _ in range(int(6 * expected / dt))]
    states = states[int(0.5 / dt) :]  # the drum has stopped (its acceleration limit)
    t = np.array([s.t for s in states])
    z = np.array([s.hook_position[2] for s in states])
    z -= z.mean()
    up = np.nonzero((z[:-1] < 0.0) & (z[1:] >= 0.0))[0]
    crossings = t[up] - z[up] * (t[up + 1] - t[up]) / (z[up + 1] - z[up])
    assert len(crossings) >= 3
    assert np.diff(crossings).mean() == pytest.approx(expected, rel=0.01)


def test_a_stiffer_rope_converges_to_the_inextensible_one(elastic, example_crane):
    """The same lift with E A 1e8, 1e9, 1e10 N: the hook's distance from the inextensible
    rope's falls with E A (the stretch is T l / E A)."""
    lossless = dataclasses.replace(example_crane, efficiency=1.0)

    def heights(crane) -> np.ndarray:
        sim = cd.Simulator(crane, track_equilibrium=False)
        sim.reset(at_equilibrium=True)
        return np.array([sim.step(0.8, 0.01).hook_position[2] for _ in range(500)])

    rigid = heights(lossless)
    gaps = [
        np.abs(heights(dataclasses.replace(lossless, rope=Rope(axial_stiffness=ea))) - rigid).max()
        for ea in (1e8, 1e9, 1e10)
    ]
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] < 0.02 * gaps[0]


def test_the_emergency_stop_matches_the_single_degree_of_freedom_result(elastic):
    """Lowering at full speed, the brake stops the drum at its deceleration: the peak span
    tension over the static one (the dynamic factor) is that of a mass on the reeving's
    spring whose support decelerates so (5 %), and the rope stays taut."""
    brake = 2.0
    crane = dataclasses.replace(
        elastic, drum=dataclasses.replace(elastic.drum, brake_deceleration=brake)
    )
    sim = cd.Simulator(crane, track_equilibrium=False)
    static = sim.reset(at_equilibrium=True).span_tensions.max()
    dt = 0.002
    speed = crane.drum.max_speed
    for _ in range(int(4.0 / dt)):
        sim.step(-speed, dt)
    lowering = sim.state
    k, m = spring(sim)  # the spring where the stop happens
    rate = abs(lowering.hook_velocity[2] / lowering.drum_speed)  # hook m per drum rad
    sim.emergency_stop()
    states = [sim.step(-speed, dt) for _ in range(int(2.0 / dt))]
    tensions = [s.span_tensions for s in states]
    # Through the stop the unstretched length holds (the stretch is the tension's).
    assert max(abs(s.rope_length_error) for s in states) < 1e-9
    factor = max(t.max() for t in tensions) / static

    # The oscillator: the support moves down at v, decelerating at a for v / a, then held.
    v, a = rate * speed, rate * brake
    stop = v / a

    def support_acceleration(t: float) -> float:
        return a if t < stop else 0.0  # upward deceleration of a downward motion

    def rhs(t, y):
        stretch, stretch_rate = y  # relative to the static stretch
        return [stretch_rate, support_acceleration(t) - k / m * stretch]

    sdof = solve_ivp(rhs, (0.0, 2.0), [0.0, 0.0], max_step=1e-4, rtol=1e-10, atol=1e-12)
    expected = 1.0 + k * sdof.y[0].max() / (m * crane.gravity)
    assert factor == pytest.approx(expected, rel=0.05)
    assert min(t.min() for t in tensions) > 0.0


def test_a_prescribed_hook_height_needs_the_inextensible_rope(elastic):
    """On an elastic rope the hook's height is the outcome of the drum and the rope's spring,
    so the paper's prescribed-height drive is refused in one line naming the rope."""
    sim = cd.Simulator(elastic, track_equilibrium=False)
    sim.reset(at_equilibrium=True)
    with pytest.raises(cd.ConfigError, match="rope.axial_stiffness"):
        sim.step_hoist(-29.99, 0.02)
