"""The step's stages (model/dynamics.py, model/elastic.py), each called alone on a record of
the example crane and checked against what it promises: the drive within its limits, the
tangents' second-order prediction, the rope length held by the position stage (evaluated
again, apart), the velocity stage's momentum balance and zero length rate, and the elastic
segments' Hooke's law. The stages are the compiled functions; their inputs are built here
from a simulator's record, as the step builds them."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import crane_dynamics as cd
from crane_dynamics.model import dynamics, elastic, layout, tension
from crane_dynamics.model.body import matrix
from crane_dynamics.model.config import Rope
from crane_dynamics.model.pose import pose_views

pytestmark = pytest.mark.slow


class Stage:
    """A record of ``sim`` cut as the step cuts it, and the scratch its stages take."""

    def __init__(self, sim: cd.Simulator):
        self.sim = sim
        self.n, self.d = sim.compiled.spans, sim.compiled.drum_ends
        record = sim.record
        size = int(layout.state_size(self.n, self.d))
        self.model = layout.model_views(sim.model_buffer, self.n, self.d)
        self.old = layout.state_views(record[:size].copy(), self.n, self.d)
        self.old_rope = layout.rope_views(record[size:].copy(), self.n, self.d)
        self.new = layout.state_views(record[:size].copy(), self.n, self.d)
        self.rope = layout.rope_views(
            np.zeros(int(layout.rope_size(self.n, self.d))), self.n, self.d
        )
        self.rope_work = np.zeros(int(layout.rope_work_size(self.n)))
        self.drive = np.zeros(layout.DRIVE_SIZE)
        self.beta = np.zeros((2, self.n))
        self.work = np.zeros(0)
        self.scratch = np.zeros(0)

    def command(self, dt: float, drum: float = 0.0, trolley: float = 0.0) -> np.ndarray:
        command = np.zeros(dynamics.COMMAND_SIZE)
        command[dynamics.CMD_DT] = dt
        command[dynamics.CMD_DRUM_SPEED] = drum
        command[dynamics.CMD_TROLLEY_SPEED] = trolley
        return command

    def drive_and_predict(self, command: np.ndarray) -> None:
        dynamics.drive_stage(self.model.body, self.old.fixed, command, self.drive)
        dynamics.predict_stage(
            self.old, self.old_rope, self.drive, self.new, self.beta, np.zeros(layout.XI)
        )


def swinging(crane, seconds: float = 3.0) -> cd.Simulator:
    """A simulator whose block swings and hoists (every term of the stages is alive)."""
    sim = cd.Simulator(crane, track_equilibrium=False)
    state = sim.reset(at_equilibrium=True)
    sim.reset(hook_position=state.hook_position + np.array([0.3, 0.1, 0.0]))
    for _ in range(int(seconds / 0.02)):
        sim.step(0.6, 0.02, trolley_speed=0.1)
    return sim


def test_the_drive_stage_follows_its_requests_within_the_limits(example_crane):
    """A drum request far above the limit moves the drum speed by the acceleration limit in
    one step, the drum angle by the trapezoidal rule; the brake decelerates at its rate."""
    sim = swinging(example_crane)
    stage = Stage(sim)
    dt = 0.02
    of = stage.old.fixed
    stage.drive_and_predict(stage.command(dt, drum=100.0))
    expected = min(of[layout.DRUM_SPEED_NOW] + sim.max_drum_acceleration * dt, sim.max_drum_speed)
    assert stage.drive[layout.DRIVE_DRUM_SPEED] == pytest.approx(expected, rel=1e-15)
    assert stage.drive[layout.DRIVE_DRUM_ANGLE] == pytest.approx(
        of[layout.DRUM_ANGLE] + 0.5 * dt * (of[layout.DRUM_SPEED_NOW] + expected), rel=1e-15
    )
    braking = stage.command(dt, drum=100.0)
    braking[dynamics.CMD_BRAKE] = 1.0
    dynamics.drive_stage(stage.model.body, of, braking, stage.drive)
    deceleration = stage.model.body[layout.BRAKE_DECELERATION]
    assert stage.drive[layout.DRIVE_DRUM_SPEED] == pytest.approx(
        max(of[layout.DRUM_SPEED_NOW] - deceleration * dt, 0.0), rel=1e-15
    )
    assert stage.drive[layout.DRIVE_BRAKE] == 1.0


def test_the_predict_stage_extrapolates_the_tangent_angles_to_second_order(example_crane):
    """beta + h (3/2 beta' - 1/2 beta'_before), with beta' the old rope's rates on the motion
    relative to the trolley, computed here with numpy."""
    sim = swinging(example_crane)
    stage = Stage(sim)
    dt = 0.02
    stage.drive_and_predict(stage.command(dt, drum=0.6, trolley=0.1))
    of = stage.old.fixed
    relative = of[layout.XI_NOW : layout.XI_NOW + layout.XI].copy()
    relative[:6] -= stage.drive[layout.DRIVE_FRAME_OLD : layout.DRIVE_FRAME_OLD + 6]
    rows = stage.old_rope.span_rows
    rates = np.stack([rows[layout.BETA_RATE_A] @ relative, rows[layout.BETA_RATE_B] @ relative])
    before = stage.old.spans[layout.BETA_SPEED]
    expected = stage.old_rope.val[layout.BETA] + dt * (1.5 * rates - 0.5 * before)
    assert np.allclose(stage.beta, expected, rtol=0.0, atol=1e-13)
    assert np.allclose(stage.new.spans[layout.BETA_SPEED], rates, rtol=0.0, atol=1e-13)


def rigid_stages(stage: Stage, dt: float):
    command = stage.command(dt, drum=0.6, trolley=0.1)
    stage.drive_and_predict(command)
    # The views borrow the scratch (no reference counts, as in the step): the stage keeps it.
    stage.work = work = np.zeros(int(dynamics.rigid_work_size(stage.n)))
    kick, at = dynamics.kick_views(work, 0)
    pose, at = pose_views(work, at)
    vel, at = dynamics.velocity_views(work, at, stage.n)
    stage.scratch = scratch = np.zeros(7 + 9 + 9 + 13)
    dynamics.kick_stage(
        stage.model.body,
        stage.old.fixed,
        stage.old_rope,
        stage.drive,
        kick,
        scratch[7:16].reshape(3, 3),
        scratch[16:25].reshape(3, 3),
        scratch[25:],
    )
    status, _, _ = dynamics.position_stage(
        stage.model,
        stage.old,
        stage.old_rope,
        stage.rope,
        stage.rope_work,
        stage.drive,
        kick,
        pose,
        stage.beta,
        scratch[:7],
    )
    return status, kick, pose, vel


def test_the_position_stage_holds_the_rope_length(example_crane):
    """At the pose the position stage returns, the rope evaluated again (tangents solved from
    the closed form, not from the stage's iterates) is the reference length to 1e-10 m, and
    the pose is the drift of the first half kick at the stage's multiplier."""
    sim = swinging(example_crane)
    stage = Stage(sim)
    dt = 0.02
    status, kick, pose, _ = rigid_stages(stage, dt)
    assert status == dynamics.STEP_OK
    rotation = matrix(np.asarray(pose.orientation))
    centroid = np.asarray(pose.centroid)
    carrier = (stage.drive[layout.DRIVE_BRIDGE], stage.drive[layout.DRIVE_TROLLEY])
    beta = sim.compiled.closed_form(
        rotation, centroid, carrier, stage.model.end_val[layout.REF_BETA]
    )
    again = sim.compiled.evaluate(
        rotation,
        centroid,
        stage.drive[layout.DRIVE_DRUM_ANGLE],
        beta,
        np.asarray(pose.com),
        model=sim.model_buffer,
        carrier=carrier,
    )
    assert abs(again.residual) < 1e-10
    of = stage.old.fixed
    multiplier = kick.linear[dynamics.KICK_MULTIPLIER]
    mass = sim.crane.total_mass
    gravity = np.array([0.0, 0.0, -sim.crane.gravity])
    velocity = of[layout.VELOCITY : layout.VELOCITY + 3] + 0.5 * dt * (
        gravity + multiplier * of[layout.WRENCH : layout.WRENCH + 3] / mass
    )
    assert np.allclose(pose.com, of[layout.COM : layout.COM + 3] + dt * velocity, atol=1e-14)


def test_the_velocity_stage_balances_momentum_and_holds_the_length_rate(example_crane):
    """After the velocity stage: M v' = M v+ + h/2 (M g + mu F(q')) to rounding, and the rope
    length's rate on the motion relative to the trolley is zero (1e-10 m/s)."""
    sim = swinging(example_crane)
    stage = Stage(sim)
    dt = 0.02
    status, kick, pose, vel = rigid_stages(stage, dt)
    assert status == dynamics.STEP_OK
    dynamics.add_rates(stage.model, stage.rope, pose.com, stage.rope_work)
    status, _ = dynamics.velocity_stage(
        stage.model, stage.old, stage.new, stage.rope, stage.drive, kick, pose, vel
    )
    assert status == dynamics.STEP_OK
    mass = sim.crane.total_mass
    mu = kick.linear[dynamics.KICK_MU]
    expected = np.asarray(pose.velocity) + 0.5 * dt * (
        np.array([0.0, 0.0, -sim.crane.gravity]) + mu * np.asarray(vel.force[:3]) / mass
    )
    assert np.allclose(vel.xi[:3], expected, rtol=0.0, atol=1e-12)
    relative = np.asarray(vel.xi).copy()
    relative[:6] -= np.asarray(vel.frame)
    assert abs(float(stage.rope.totals[: layout.XI] @ relative)) < 1e-10


def test_the_elastic_stages_hold_every_segment_to_hookes_law(example_crane):
    """An elastic rope with friction, mid-hoist: after its stages every segment is as long as
    its unstretched rope stretched by its own tension, l_k = u_k (1 + T_k / (E A)) (1e-12 m),
    and the unstretched rope, free and wound, is what it was (rounding)."""
    stiffness = 5.9e8
    crane = dataclasses.replace(example_crane, rope=Rope(axial_stiffness=stiffness))
    sim = swinging(crane)
    stage = Stage(sim)
    dt = 0.02
    stage.drive_and_predict(stage.command(dt, drum=0.6, trolley=0.1))
    work = np.zeros(int(elastic.elastic_work_size(stage.n)))
    status, _, _ = elastic.elastic_stages(
        stage.model,
        stage.old,
        stage.old_rope,
        stage.new,
        stage.rope,
        stage.rope_work,
        stage.drive,
        stage.beta,
        work,
    )
    assert status == elastic.ELASTIC_OK
    lengths = np.zeros(stage.n)
    tension.segment_lengths(stage.model, stage.rope, lengths)
    nf = stage.new.fixed
    tensions = nf[layout.TENSION] * stage.new.spans[layout.RATIOS, 0]
    material = stage.new.spans[layout.UNSTRETCHED, 0]
    assert np.allclose(lengths, material * (1.0 + tensions / stiffness), rtol=0.0, atol=1e-12)
    of = stage.old.fixed
    before = stage.old.spans[layout.UNSTRETCHED, 0].sum() + of[layout.WOUND_MATERIAL]
    after = material.sum() + nf[layout.WOUND_MATERIAL]
    assert after == pytest.approx(before, abs=1e-12)
    assert math.isfinite(nf[layout.WOUND_ENERGY])
