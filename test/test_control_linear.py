"""crane_dynamics.linearize against what it did not compute: the modes' periods, the nonlinear
simulation's response to small drive steps, and a rotating frame's analytic swing split."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import REPO

import crane_dynamics as cd
from crane_dynamics.errors import ConfigError

pytestmark = pytest.mark.slow

DT = 0.05
HEIGHTS = (-20.0, -8.0)


@pytest.fixture(scope="module")
def lossless() -> cd.Crane:
    crane = cd.load_crane(REPO / "config" / "polar_crane.yaml")
    return dataclasses.replace(crane, efficiency=1.0)


def _swing_periods(a: np.ndarray) -> np.ndarray:
    """The oscillation periods of a continuous A (one per conjugate pair), descending."""
    values = np.linalg.eigvals(a)
    periods = sorted((2.0 * math.pi / abs(v.imag) for v in values if v.imag > 1e-9), reverse=True)
    return np.array(periods)


@pytest.mark.parametrize("height", HEIGHTS)
def test_eigenvalues_give_the_periods_of_modes(lossless, height):
    lin = cd.linearize(lossless, height, DT)
    periods = _swing_periods(lin.continuous.A)
    expected = np.sort(cd.modes(lossless, height).periods[:5])[::-1]
    assert periods.shape == (5,)
    np.testing.assert_allclose(periods, expected, rtol=1e-6)
    # Undamped: every eigenvalue on the imaginary axis (the rest are the integrators).
    assert np.abs(np.linalg.eigvals(lin.continuous.A).real).max() < 1e-9
    print(f"z {height}: periods {periods} vs modes {expected}")


def _compare(sim, lin, command, outputs, steps):
    """The nonlinear simulation and the discrete linear model under a constant command."""
    u = np.tile(np.asarray(command, dtype=float), (steps, 1))
    linear = lin.discrete.response(u)
    nonlinear = {name: [] for name in outputs}
    for k in range(steps):
        for name, read in outputs.items():
            nonlinear[name].append(read(sim.state))
        sim.step(float(u[k, 0]), DT, trolley_speed=float(u[k, 1]), bridge_speed=float(u[k, 2]))
    errors = {}
    for name in outputs:
        ref = np.array(nonlinear[name]) - nonlinear[name][0]
        model = linear[:, lin.discrete.output_index(name)]
        errors[name] = (np.abs(ref - model).max() / np.abs(ref).max(), np.abs(ref).max())
    return errors


@pytest.mark.parametrize("height", HEIGHTS)
def test_small_steps_match_the_nonlinear_simulation_over_two_swing_periods(lossless, height):
    sim = cd.Simulator(lossless, track_equilibrium=False)
    start = sim.equilibrium(hook_height=height, drum_speed=0.0)
    sim.reset(hook_position=start.hook_position, at_equilibrium=True)
    lin = cd.linearize(sim, float(sim.state.hook_position[2]), DT)
    assert np.abs(lin.deviation(sim.state)).max() < 1e-9  # the start is the operating point
    steps = int(2.0 * cd.modes(lossless, height).period("x swing") / DT)
    cases = {
        "trolley": ((0.0, 0.004, 0.0), "hook_x_trolley", lambda s: s.hook_position_trolley[0]),
        "drum": ((0.01, 0.0, 0.0), "hook_z", lambda s: s.hook_position[2]),
        "bridge": ((0.0, 0.0, 0.0005), "hook_y", lambda s: s.hook_position[1]),
    }
    for label, (command, name, read) in cases.items():
        sim.reset(hook_position=start.hook_position, at_equilibrium=True)
        error, amplitude = _compare(sim, lin, command, {name: read}, steps)[name]
        print(f"z {height}: {label} step, {name} amplitude {amplitude:.3g} m, error {error:.2e}")
        assert amplitude > 1e-4
        assert error < 0.01, (label, error)


def test_the_operating_tension_carries_the_weight(lossless):
    lin = cd.linearize(lossless, -20.0)
    op = lin.operating_point
    weight = (lossless.block.mass + lossless.load.mass) * lossless.gravity
    # 12 falls, nearly plumb: the vertical force is the tension times -dL/dz.
    assert op.tension * -lin.rope_gradient[2] == pytest.approx(weight, rel=1e-9)
    assert -lin.rope_gradient[2] == pytest.approx(12.0, rel=1e-3)


def test_accelerating_trolley_tilts_the_field_and_shortens_the_swing(lossless):
    """A trolley accelerating at a: the block hangs in |g - a| = sqrt(g^2 + a^2), so the
    pendulum's period shrinks by (g / |g - a|)^(1/2) and the tension grows by |g - a| / g."""
    g, a = lossless.gravity, 0.1
    still = _swing_periods(cd.linearize(lossless, -20.0).continuous.A)
    moving = cd.linearize(lossless, -20.0, trolley_acceleration=a)
    tilted = _swing_periods(moving.continuous.A)
    ratio = (g / math.hypot(g, a)) ** 0.5
    assert tilted[0] == pytest.approx(still[0] * ratio, rel=2e-4)
    # The ropes carry the block in that field.
    rest_tension = cd.linearize(lossless, -20.0).operating_point.tension
    assert moving.operating_point.tension == pytest.approx(
        rest_tension * math.hypot(g, a) / g, rel=1e-4
    )


def test_slewing_bridge_splits_the_swing_by_its_rate(lossless):
    """In a frame turning at W the two (degenerate) pendulum swings are seen at w - W and
    w + W (Coriolis and centrifugal terms, exact for the linear spherical pendulum)."""
    w_bridge = 0.0175
    still = _swing_periods(cd.linearize(lossless, -20.0).continuous.A)[:2]
    slewing = _swing_periods(cd.linearize(lossless, -20.0, bridge_speed=w_bridge).continuous.A)
    omega = 2 * math.pi / still.mean()
    seen = np.sort(2 * math.pi / slewing[:2])
    np.testing.assert_allclose(seen, [omega - w_bridge, omega + w_bridge], rtol=2e-4)


def test_a_constant_trolley_speed_changes_only_the_operating_motion(lossless):
    rest = cd.linearize(lossless, -20.0, DT)
    moving = cd.linearize(lossless, -20.0, DT, trolley_speed=0.2)
    np.testing.assert_allclose(moving.continuous.A, rest.continuous.A, atol=1e-12)
    # The drum's and the trolley's inputs act alike; a bridge speed acts on the moving block
    # with a Coriolis force too.
    np.testing.assert_allclose(moving.discrete.B[:, :2], rest.discrete.B[:, :2], atol=1e-12)
    coriolis = moving.continuous.B[7, 2] - rest.continuous.B[7, 2]  # vy per bridge speed
    assert coriolis == pytest.approx(-0.2, rel=1e-6)


def test_signals_are_named_with_units(lossless):
    lin = cd.linearize(lossless, -20.0, DT)
    c, d = lin.continuous, lin.discrete
    assert c.inputs == ("drum_speed", "trolley_speed", "bridge_speed")
    assert c.input_units == ("rad/s", "m/s", "rad/s")
    assert len(c.states) == 15 and len(d.states) == 18
    assert "tension_left-1" in c.outputs and "pulley_6_speed" in c.outputs
    assert dict(zip(c.outputs, c.output_units))["hook_x_trolley"] == "m"
    ss = lin.discrete_ss
    assert ss.dt == DT and list(ss.state_labels) == list(d.states)
    assert list(lin.continuous_ss.output_labels) == list(c.outputs)


def test_bad_arguments_name_the_argument(lossless):
    with pytest.raises(ConfigError, match="dt"):
        cd.linearize(lossless, -20.0, -1.0)
    with pytest.raises(ConfigError, match="hook_height"):
        cd.linearize(lossless, float("nan"))
    with pytest.raises(ConfigError, match="bridge_speed"):
        cd.linearize(lossless, -20.0, trolley_speed=0.1, bridge_speed=0.01)
    elastic = dataclasses.replace(
        lossless, rope=dataclasses.replace(lossless.rope, axial_stiffness=5.9e7)
    )
    with pytest.raises(ConfigError, match="axial_stiffness"):
        cd.linearize(elastic, -20.0)


def test_the_stiffness_is_the_second_derivative_of_the_rope_length(lossless):
    """The linear model's rope stiffness (central differences of the kernel's analytic
    gradient) against second differences of the rope length itself."""
    from crane_dynamics.model.body import matrix, rotate
    from crane_dynamics.model.layout import REF_BETA

    sim = cd.Simulator(lossless, track_equilibrium=False)
    lin = cd.linearize(sim, -20.0)
    rest = lin.operating_point.state
    compiled = sim.compiled
    offset = compiled.body.centre_of_mass
    com = lin.operating_point.centre_of_mass
    carrier = (rest.bridge_angle, rest.trolley_position)
    beta = compiled.closed_form(
        matrix(rest.hook_orientation),
        rest.hook_position,
        carrier,
        compiled.views(sim.model_buffer).end_val[REF_BETA],
    )

    def length(delta: np.ndarray) -> float:
        turned = matrix(rotate(rest.hook_orientation, delta[3:]))
        centre = com + delta[:3]
        rope = compiled.evaluate(
            turned,
            centre - turned @ offset,
            rest.drum_angle,
            beta,
            centre,
            model=sim.model_buffer,
            carrier=carrier,
        )
        return rope.residual

    h = 2e-4
    second = np.empty((6, 6))
    for i in range(6):
        for j in range(6):
            e_i, e_j = np.eye(6)[i] * h, np.eye(6)[j] * h
            second[i, j] = (
                length(e_i + e_j) - length(e_i - e_j) - length(-e_i + e_j) + length(-e_i - e_j)
            ) / (4 * h * h)
    hessian = lin.extra["hessian"]
    scale = np.abs(hessian).max()
    # The exponential-map coordinates make the second differences the symmetric part.
    np.testing.assert_allclose(0.5 * (hessian + hessian.T), second, atol=1e-4 * scale)
    np.testing.assert_allclose(hessian, hessian.T, atol=1e-6 * scale)
