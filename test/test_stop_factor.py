"""The emergency stop's dynamic factor (crane_dynamics.scenario.stop_summary) against
references the model does not compute.

- The rope's total force on the block at rest is the weight of block and load (force
  balance), at any height.
- Inextensible rope, braking a hoist: the block decelerates with the drum, the rope carries
  m (g - a): phi = 1 - a / g (rigid body), a from the drum's deceleration and the hook's rise
  per drum radian, measured from the run.
- Elastic rope, lossless sheaves, a fine step: the block on the reeving's spring (k = m w^2,
  w the bounce of ``modes()``) whose support follows the drum (the hook's rise per drum radian
  times the drum's speed, as the run applied it), integrated exactly step by step (the drum's
  acceleration is constant over each step): phi = the oscillator's peak force over its
  static force, within 1 % of phi - 1.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import crane_dynamics as cd
from crane_dynamics.model.config import Rope
from crane_dynamics.scenario import (
    RESOLVING_SAMPLES,
    StopSummary,
    rope_force_on_block,
    stop_summary,
)

pytestmark = pytest.mark.slow  # the elastic stop takes 40,000 steps of 0.1 ms

EA = 5.9e7  # N, the 36 mm rope of config/polar_crane.yaml's comment
STOP_FIELDS = ("hook_position", "span_tensions", "span_starts", "span_ends")


def fields_of(states: list[cd.CraneState]) -> dict[str, np.ndarray]:
    return {name: np.array([getattr(s, name) for s in states]) for name in STOP_FIELDS}


@pytest.mark.parametrize(("height", "tolerance"), [(-30.0, 1e-6), (-10.0, 1e-6), (-2.5, 1e-4)])
def test_the_rope_force_at_rest_is_the_weight(example_crane, height, tolerance):
    """Force balance of the state's spans (tensions along their end points) against the
    weight. Near the top the equilibrium's spans leave a fore-aft residual of 6e-5 W at
    z = -2.5 m (4.5e-6 at -5, 1e-7 at -30): the static factors' reference is the weight."""
    sim = cd.Simulator(example_crane, track_equilibrium=False)
    sim.reset()
    eq = sim.equilibrium(hook_height=height, drum_speed=0.0)
    force = rope_force_on_block(
        example_crane, eq.span_tensions[None], eq.span_starts[None], eq.span_ends[None]
    )[0]
    weight = example_crane.total_mass * example_crane.gravity
    np.testing.assert_allclose(force, [0.0, 0.0, weight], atol=tolerance * weight)


def hoist_and_stop(
    crane: cd.Crane, dt: float, hoist_s: float, after_s: float, hoist_dt: float | None = None
) -> tuple[cd.Simulator, list[cd.CraneState], list[float], float, float]:
    """Hoist from rest at equilibrium at full drum speed for ``hoist_s`` (in steps of
    ``hoist_dt``, default ``dt``), brake, and run ``after_s`` more in steps of ``dt``. Returns
    the simulator, the states from the stop on (the one at the stop first), the drum's speed
    after every step from the stop on (the stop's first), the stop time and the hook's rise
    per drum radian (a finite difference of the model's equilibria at the stop)."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    sim.reset(at_equilibrium=True)
    speed = crane.drum.max_speed
    hoist_dt = dt if hoist_dt is None else hoist_dt
    for _ in range(int(round(hoist_s / hoist_dt))):
        sim.step(speed, hoist_dt)
    drum = [sim.state.drum_speed]
    before = sim.state
    stop_time = before.t
    angle = before.drum_angle
    probe = cd.Simulator(crane, track_equilibrium=False)
    probe.reset(at_equilibrium=True)
    delta = 1e-3
    up = probe.equilibrium(drum_angle=angle + delta, drum_speed=0.0).hook_position[2]
    down = probe.equilibrium(drum_angle=angle - delta, drum_speed=0.0).hook_position[2]
    rate = (up - down) / (2 * delta)
    sim.emergency_stop()
    states = [before]
    for _ in range(int(round(after_s / dt))):
        states.append(sim.step(speed, dt))
        drum.append(states[-1].drum_speed)
    return sim, states, drum, stop_time, rate


def test_braking_a_hoist_on_the_rigid_rope_unloads_it_by_a_over_g(example_crane):
    crane = example_crane
    dt = 0.01
    _, states, _, stop_time, rate = hoist_and_stop(crane, dt, 4.0, 2.0)
    summary = stop_summary(crane, stop_time, np.array([s.t for s in states]), fields_of(states))
    assert summary is not None
    a = rate * crane.drum.brake_deceleration
    first, rebound = summary.excursions()
    assert first is not None and first.ratio < 1.0 and rebound is None
    assert summary.dynamic_factor == first.ratio
    # 3e-4: the pitch the jerk of the brake excites modulates the falls' angles.
    assert summary.dynamic_factor == pytest.approx(1.0 - a / crane.gravity, abs=3e-4)
    assert summary.grading is not None and summary.grading.max() > 1.04  # eta 0.98, 12 falls
    assert summary.resolution_warnings() == []  # no bounce on the rigid rope
    assert "below" not in summary.lines()[1] and "never rises above static" in summary.lines()[1]


def oscillator_peak(drum_speeds: np.ndarray, dt: float, rate: float, omega: float, g: float):
    """The force over static of a mass on a spring (w = ``omega``) whose support moves at
    ``rate`` x the drum's speed: exact for a drum accelerating uniformly over each step.
    Returns the force ratio after each step."""
    accel = rate * np.diff(drum_speeds) / dt  # the support's acceleration in each step
    c, s = math.cos(omega * dt), math.sin(omega * dt)
    e, de = 0.0, 0.0  # the spring's extension beyond static, and its rate
    out = np.empty(accel.size)
    for k, f in enumerate(accel):
        rest = f / omega**2  # e'' + w^2 e = f: the particular solution
        e, de = rest + (e - rest) * c + de / omega * s, -(e - rest) * omega * s + de * c
        out[k] = 1.0 + omega**2 * e / g
    return out


def test_the_elastic_stop_matches_the_spring_mass_oscillator(example_crane):
    """The hoist starts with a drum ramp of six bounce periods, which leaves the block
    hoisting steadily without a bounce (the oscillator's residual after a ramp of duration
    tau is 2 |sin(w tau / 2)| a / w^2), so the coarser hoisting steps' damping of it does not
    matter; the stop is stepped at 0.1 ms, the model's shortest step ((w h)^2 / 2 = 1.2e-6 of the
    bounce's energy a step: 0.4 % of its amplitude over the brake and the rebound)."""
    rope = Rope(axial_stiffness=EA)
    elastic = dataclasses.replace(example_crane, efficiency=1.0, rope=rope)
    period = cd.modes(elastic, -30.0).period("z bounce")
    ramp = 6 * period
    crane = dataclasses.replace(
        elastic,
        drum=dataclasses.replace(elastic.drum, max_acceleration=elastic.drum.max_speed / ramp),
    )
    dt = 1e-4  # the model's shortest step
    _, states, drum, stop_time, rate = hoist_and_stop(crane, dt, ramp + 0.5, 1.0, 1e-3)
    summary = stop_summary(
        crane, stop_time, np.array([s.t for s in states]), fields_of(states), step=dt
    )
    assert summary is not None
    omega = 2 * math.pi / cd.modes(crane, summary.hook_height).period("z bounce")
    after = oscillator_peak(np.asarray(drum), dt, rate, omega, crane.gravity)
    expected = float(after.max())
    assert expected > 1.01  # the stop overshoots: a real peak to compare
    assert summary.dynamic_factor == summary.peak
    assert summary.dynamic_factor - 1.0 == pytest.approx(expected - 1.0, rel=0.01)
    first, rebound = summary.excursions()
    assert first is not None and rebound is not None
    assert first.ratio == pytest.approx(float(after.min()), abs=0.01 * (1.0 - after.min()))
    assert rebound.ratio == summary.peak
    assert summary.resolution_warnings() == []


def test_a_step_too_long_for_the_bounce_is_said(example_crane):
    crane = dataclasses.replace(example_crane, rope=Rope(axial_stiffness=EA))
    period = cd.modes(crane, -30.0).period("z bounce")
    base = StopSummary(
        stop_time=0.0,
        hook_height=-30.0,
        load_mass=crane.load.mass,
        weight=crane.total_mass * crane.gravity,
        times=np.array([0.0, 1.0]),
        force_ratios=np.array([0.99, 1.01]),
        static_tensions=np.ones(12),
        peak_tensions=np.ones(12),
        lowest_tensions=np.ones(12),
        span_names=crane.span_names,
        bounce_period=period,
    )
    fine = period / RESOLVING_SAMPLES
    assert dataclasses.replace(base, step=fine, sample_period=fine).resolution_warnings() == []
    coarse = dataclasses.replace(base, step=0.05, sample_period=fine).resolution_warnings()
    assert len(coarse) == 1 and "model step 0.05 s cannot resolve the bounce" in coarse[0]
    assert f"{period:.3f} s" in coarse[0]
    sparse = dataclasses.replace(base, step=fine, sample_period=0.1).resolution_warnings()
    assert len(sparse) == 1 and "state spacing 0.1 s" in sparse[0]
    assert sparse[0] in dataclasses.replace(base, step=fine, sample_period=0.1).lines()
