"""Dynamics of the hook block (paper Section 2, Eq. 5-6): one RATTLE step, compiled.

RATTLE is a constrained velocity Verlet. Per step of length ``h``, with ``G(q)`` the rope's
force on the block per newton of span-0 tension (minus each span's tension ratio times its part
of the rope length's gradient, :mod:`crane_dynamics.model.tension`):

1. half kick with the span-0 tension ``lambda`` still unknown: ``v+ = v + h/2 (g + lambda
   G(q_n) / M)``, angular momentum ``L+ = L + h/2 lambda G_moment(q_n)``;
2. drift: centre of mass ``p += h v+``; orientation ``q = exp(h omega+) q``, exactly, on the
   unit quaternions;
3. ``lambda`` is the root of the rope-length residual at the new pose (Newton, the tangents
   re-solved at each iterate), so the rope length holds to ``LENGTH_TOLERANCE`` at every step;
   the last Newton step, usually the only one, is taken on the exact gradient at the evaluated
   pose without solving the tangents again (``LINEAR_RANGE``: it moves the block by
   nanometres, and its remainder is second order);
4. second half kick with the multiplier ``mu`` that makes the rope-length rate zero at the new
   velocity, ``G(q_n+1)`` taken at the new velocity's friction ratios: ``mu`` and the velocity
   are solved together (Newton on 8 unknowns with a line search), so friction cannot chatter.

With lossless sheaves ``G`` is exactly minus the gradient of the constrained length, so the
scheme is the symplectic RATTLE of a holonomic constraint: energy is conserved to O(h^2)
without drift. The drum's work is its torque times its speed, the sheaves' loss the tension
steps times the rope speeds, both integrated by the trapezoidal rule.

Everything is written into the ``new`` record; the old one is read only, so a fault leaves
the last good state untouched. Status codes (``STEP_*``) say what went wrong.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba

from crane_dynamics.model.body import matrix_into, rotate_into, turn_between
from crane_dynamics.model.dense import solve_dense, world_tensor
from crane_dynamics.model.drum import DRUM_OK, DRUM_OUT_OF_ROPE, check_drum
from crane_dynamics.model.elastic import (
    ELASTIC_OK,
    ELASTIC_SINGULAR,
    ELASTIC_TANGENT_FAILED,
    elastic_stages,
    elastic_work_size,
)
from crane_dynamics.model.jit_cache import KERNEL_OPTIONS
from crane_dynamics.model.kinematics import add_rates
from crane_dynamics.model.layout import (
    BETA,
    BETA_RATE_A,
    BETA_SPEED,
    BLOCK_PAIR,
    BRAKE,
    BRAKE_DECELERATION,
    BRIDGE_ANGLE,
    BRIDGE_SPEED,
    CENTRE_NOW,
    CLEARANCE,
    COM,
    COM_OFFSET,
    COMPLIANCE,
    CURVATURE,
    DRIVE_BRAKE,
    DRIVE_BRIDGE,
    DRIVE_BRIDGE_SPEED,
    DRIVE_DRUM_ANGLE,
    DRIVE_DRUM_SPEED,
    DRIVE_DT,
    DRIVE_FRAME_OLD,
    DRIVE_HEIGHT,
    DRIVE_HOIST,
    DRIVE_HOIST_SPEED,
    DRIVE_SIZE,
    DRIVE_TROLLEY,
    DRIVE_TROLLEY_SPEED,
    DRUM_ANGLE,
    DRUM_POWER,
    DRUM_SPEED_NOW,
    DRUM_TORQUE,
    DRUM_WORK,
    EFFICIENCY,
    FRICTION_LOSS,
    FRICTION_POWER,
    GRAVITY,
    INERTIA,
    INERTIA_INVERSE,
    MASS,
    MAX_BRIDGE_ACCELERATION,
    MAX_BRIDGE_SPEED,
    MAX_DRUM_ACCELERATION,
    MAX_DRUM_SPEED,
    MAX_TROLLEY_ACCELERATION,
    MAX_TROLLEY_SPEED,
    MOMENTUM,
    ORIENTATION,
    PULLEY_ANGLE,
    PULLEY_SPEED,
    PULLEY_SPEED_RATE,
    RADIUS,
    RATIOS,
    RESIDUAL,
    SMOOTHING,
    STRETCH,
    TENSION,
    TRAVEL_POWER,
    TRAVEL_WORK,
    TROLLEY_HIGH,
    TROLLEY_LOW,
    TROLLEY_POSITION,
    TROLLEY_SPEED,
    VELOCITY,
    WRENCH,
    XI,
    XI_NOW,
    T,
    model_views,
    rope_size,
    rope_views,
    rope_work_size,
    state_size,
    state_views,
    take,
)
from crane_dynamics.model.pose import POSE_SIZE, pose_views, rope_at
from crane_dynamics.model.statics import track_equilibrium, track_work_size
from crane_dynamics.model.tangents import TANGENT_OK
from crane_dynamics.model.tension import (
    block_force,
    drum_torque,
    force_ratio_derivatives,
    friction_power,
    tension_ratios,
)

LENGTH_TOLERANCE = 1e-10  # m, on the rope-length residual after each step: absolute and
# re-targeted every step, so it cannot accumulate
MAX_CONSTRAINT_ITERATIONS = 12
LINEAR_RANGE = 1e-6  # m: a length residual below this is removed by one Newton step
# on the exact gradient, not re-evaluated (its remainder, the
# length's curvature times the nanometre motion squared, is
# below 1e-15 m)
MAX_VELOCITY_ITERATIONS = 30
VELOCITY_TOLERANCE = 1e-10  # m/s: velocity-stage residual, rows scaled to velocities

# Command vector.
CMD_DT = 0
CMD_HOIST_MODE = 1  # 0: the drum follows a speed request; 1: the hook height is given
CMD_DRUM_SPEED = 2  # requested drum speed (rad/s): clamped to the drum's speed
# limit and followed within its acceleration limit (the step
# is the drive's rate limiter, so every caller gets the same)
CMD_HEIGHT = 3
CMD_HOIST_SPEED = 4
CMD_TRACK = 5  # 1: also track the static equilibrium at the new drum angle
CMD_TRACK_TOLERANCE = 6  # its position tolerance (m, rad: on the Newton step)
CMD_TROLLEY_SPEED = 7  # requested trolley speed (m/s), limited like the drum's
CMD_BRIDGE_SPEED = 8  # requested bridge speed (rad/s)
CMD_BRAKE = 9  # 1: engage the hoist brake (it stays engaged: state BRAKE)
CMD_TRACK_RESIDUAL = 10  # and the residual it accepts (of the weight; m of rope)
COMMAND_SIZE = 11

STEP_OK = 0
STEP_TANGENT_FAILED = 1
STEP_CONSTRAINT_NOT_CONVERGED = 2
STEP_VELOCITY_NOT_CONVERGED = 3
STEP_SINGULAR = 4
STEP_NOT_FINITE = 5
STEP_SLACK_ROPE = 6
STEP_TWO_BLOCK = 7
STEP_OUT_OF_ROPE = 8
STEP_OUT_OF_GROOVES = 9
STEP_WORK_TOO_SMALL = 10  # the caller's work buffer is shorter than step_work_size


@numba.njit(**KERNEL_OPTIONS)
def step_work_size(n, d):
    """The length of :func:`rattle_step`'s work buffer (its scratch, owned by the caller) for
    ``n`` spans and ``d`` drum ends: one rope evaluation's, the drive's, the tangents'
    prediction, the tracking's (:func:`~crane_dynamics.model.statics.track_work_size`), then
    the larger of the rope's stages' (rigid or elastic), each stage cutting its own."""
    return (
        rope_work_size(n)
        + DRIVE_SIZE
        + 2 * n
        + XI
        + track_work_size(n, d)
        + max(rigid_work_size(n), elastic_work_size(n))
    )


@numba.njit(**KERNEL_OPTIONS)
def _velocity_residual(
    rope,
    xi,
    frame,
    relative,
    mu,
    half,
    mass,
    inertia,
    momentum_free,
    last_row,
    last_target,
    efficiency,
    smoothing,
    ratios,
    force,
    residual,
):
    """The velocity stage's residual at ``xi``; ``frame`` (6,) is the trolley's motion as a
    block velocity, and the rope's rates act on the motion relative to it (``relative``)."""
    _relative_motion(xi, frame, relative)
    tension_ratios(rope, relative, efficiency, smoothing, ratios)
    block_force(rope, ratios, force)
    for c in range(3):
        residual[c] = mass * xi[c] - momentum_free[c] - half * mu * force[c]
    for r in range(3):
        value = 0.0
        for c in range(3):
            value += inertia[r, c] * xi[3 + c]
        residual[3 + r] = value - momentum_free[3 + r] - half * mu * force[3 + r]
    jacobian = 0.0
    last = 0.0
    for c in range(XI):
        jacobian += rope.totals[c] * relative[c]
        last += last_row[c] * xi[c]
    residual[6] = jacobian
    residual[7] = last - last_target


@numba.njit(**KERNEL_OPTIONS)
def _relative_motion(xi, frame, relative):
    """relative = xi minus the trolley's motion (frame, 6 columns); the drum's speed kept."""
    for c in range(6):
        relative[c] = xi[c] - frame[c]
    relative[6] = xi[6]


@numba.njit(**KERNEL_OPTIONS)
def frame_motion(com, trolley_speed, bridge_angle, bridge_speed, out):
    """The trolley's motion as a block velocity (6,): the velocity of the trolley-fixed point at
    ``com`` and the trolley's angular velocity (about world z)."""
    c, s = math.cos(bridge_angle), math.sin(bridge_angle)
    out[0] = trolley_speed * c - bridge_speed * com[1]
    out[1] = trolley_speed * s + bridge_speed * com[0]
    out[2] = 0.0
    out[3] = 0.0
    out[4] = 0.0
    out[5] = bridge_speed


@numba.njit(**KERNEL_OPTIONS)
def follow(request, speed, max_speed, max_change):
    """The speed after one step following ``request`` within the limits."""
    request = min(max(request, -max_speed), max_speed)
    return speed + min(max(request - speed, -max_change), max_change)


@numba.njit(**KERNEL_OPTIONS)
def _stoppable(room, speed, deceleration, h):
    """The highest speed towards an end ``room`` metres away that the drive can reach this
    step and still stop at the end by braking at ``deceleration`` from the next (the
    trapezoidal positions of a linear ramp are exact, so it stops there exactly)."""
    left = room - 0.5 * h * speed
    if left <= 0.0 or deceleration <= 0.0:
        return 0.0
    half_change = 0.5 * deceleration * h
    return -half_change + math.sqrt(half_change * half_change + 2.0 * deceleration * left)


@numba.njit(**KERNEL_OPTIONS)
def _scaled_norm(residual, row_scale):
    worst = 0.0
    for i in range(residual.shape[0]):
        value = abs(residual[i] * row_scale[i])
        if not value <= worst:  # NaN propagates as the worst
            worst = value
    return worst


@numba.njit(**KERNEL_OPTIONS)
def _apply(matrix3, vector, offset, out):
    """out = matrix3 @ vector[offset:offset + 3]."""
    for i in range(3):
        out[i] = (
            matrix3[i, 0] * vector[offset]
            + matrix3[i, 1] * vector[offset + 1]
            + matrix3[i, 2] * vector[offset + 2]
        )


# Named bundles the stages pass (numba builds them from the step's scratch, at no cost).
# The rigid rope's kick: the old geometry's mobilities and the position stage's linearisation.
Kick = namedtuple(
    "Kick",
    ["force_dir", "base_velocity", "inverse_old", "moment_mobility", "spin_old", "linear"],
)
# Kick.linear (KICK_SIZE,): the rope-length residual linearised in the multiplier.
KICK_SLOPE = 0  # d residual / d multiplier (m/N), old geometry
KICK_FREE_DRIFT = 1  # the residual's change from the free drift (m)
KICK_D_HEIGHT = 2  # d centroid height / d multiplier (m/N)
KICK_MULTIPLIER = 3  # the first half kick's span-0 tension (N)
KICK_MU = 4  # the second half kick's (N)
KICK_RATES_DONE = 5  # 1.0 once the new pose's velocity maps are evaluated
KICK_SIZE = 6
# The velocity stage's unknowns, residual and Newton scratch.
Velocity = namedtuple(
    "Velocity",
    [
        "xi",
        "momentum_free",
        "last_row",
        "row_scale",
        "force",
        "residual",
        "frame",
        "relative",
        "inertia",
        "inverse",
        "d_force",
        "system",
        "update",
        "rhs",
        "trial_xi",
        "trial_ratios",
        "trial_force",
        "trial_residual",
    ],
)


@numba.njit(inline="always", **KERNEL_OPTIONS)
def _pose(of, multiplier, h, kick, com_offset, pose):
    """The drift at a trial multiplier into ``pose``: the half-kicked velocity and angular
    momentum, the new centre of mass, spin, centroid offset and centroid, and the new
    orientation and its rotation matrix."""
    half = 0.5 * h
    for i in range(3):
        pose.velocity[i] = kick.base_velocity[i] + half * multiplier * kick.force_dir[i]
        pose.momentum[i] = of[MOMENTUM + i] + half * multiplier * of[WRENCH + 3 + i]
        pose.com[i] = of[COM + i] + h * pose.velocity[i]
    _apply(kick.inverse_old, pose.momentum, 0, pose.spin)
    for i in range(3):
        pose.spin[i] *= h
    rotate_into(of[ORIENTATION : ORIENTATION + 4], pose.spin, pose.orientation)
    matrix_into(pose.orientation, pose.rotation)
    _apply(pose.rotation, com_offset, 0, pose.offset)
    for i in range(3):
        pose.centroid[i] = pose.com[i] - pose.offset[i]


@numba.njit(inline="always", **KERNEL_OPTIONS)
def drive_stage(body, of, command, drive):
    """The step's drive (DRIVE_*) from ``command`` and the limits in ``body``: the trolley and
    the bridge follow their requests within their limits (kinematically, as the drum does;
    the trolley can still stop before each end of its range), the drum its request or the
    brake, and the drum angle by the trapezoidal rule (a prescribed height solves it later)."""
    h = command[CMD_DT]
    half = 0.5 * h
    braking = command[CMD_BRAKE] > 0.5 or (of[BRAKE] > 0.5 and command[CMD_BRAKE] > -0.5)
    # The brake holds the drum whatever the drive asks (the hook height is then an outcome).
    hoist = command[CMD_HOIST_MODE] > 0.5 and not braking
    trolley_speed_old, bridge_speed_old = of[TROLLEY_SPEED], of[BRIDGE_SPEED]
    deceleration = body[MAX_TROLLEY_ACCELERATION]
    request = min(
        max(
            command[CMD_TROLLEY_SPEED],
            -_stoppable(
                of[TROLLEY_POSITION] - body[TROLLEY_LOW], -trolley_speed_old, deceleration, h
            ),
        ),
        _stoppable(body[TROLLEY_HIGH] - of[TROLLEY_POSITION], trolley_speed_old, deceleration, h),
    )
    trolley_speed = follow(request, trolley_speed_old, body[MAX_TROLLEY_SPEED], deceleration * h)
    trolley = of[TROLLEY_POSITION] + half * (trolley_speed_old + trolley_speed)
    if trolley > body[TROLLEY_HIGH] or trolley < body[TROLLEY_LOW]:
        trolley = min(max(trolley, body[TROLLEY_LOW]), body[TROLLEY_HIGH])
        trolley_speed = 0.0
    bridge_speed = follow(
        command[CMD_BRIDGE_SPEED],
        bridge_speed_old,
        body[MAX_BRIDGE_SPEED],
        body[MAX_BRIDGE_ACCELERATION] * h,
    )
    drive[DRIVE_DT] = h
    drive[DRIVE_TROLLEY] = trolley
    drive[DRIVE_TROLLEY_SPEED] = trolley_speed
    drive[DRIVE_BRIDGE] = of[BRIDGE_ANGLE] + half * (bridge_speed_old + bridge_speed)
    drive[DRIVE_BRIDGE_SPEED] = bridge_speed
    frame_motion(
        of[COM : COM + 3],
        trolley_speed_old,
        of[BRIDGE_ANGLE],
        bridge_speed_old,
        drive[DRIVE_FRAME_OLD : DRIVE_FRAME_OLD + 6],
    )
    drum_speed = of[DRUM_SPEED_NOW]
    if braking:
        drum_speed = follow(0.0, drum_speed, math.inf, body[BRAKE_DECELERATION] * h)
    elif not hoist:
        drum_speed = follow(
            command[CMD_DRUM_SPEED],
            drum_speed,
            body[MAX_DRUM_SPEED],
            body[MAX_DRUM_ACCELERATION] * h,
        )
    drive[DRIVE_DRUM_SPEED] = drum_speed
    drive[DRIVE_DRUM_ANGLE] = of[DRUM_ANGLE] + half * (of[DRUM_SPEED_NOW] + drum_speed)
    drive[DRIVE_BRAKE] = 1.0 if braking else 0.0
    drive[DRIVE_HOIST] = 1.0 if hoist else 0.0
    drive[DRIVE_HEIGHT] = command[CMD_HEIGHT]
    drive[DRIVE_HOIST_SPEED] = command[CMD_HOIST_SPEED]


@numba.njit(inline="always", **KERNEL_OPTIONS)
def predict_stage(old, old_rope, drive, new, beta, old_xi):
    """Predicts the tangent angles ``beta`` (2, n) forward (second order, from the last two
    rates) to start each Newton close to its root, and records the rates at the step's start
    in ``new``; ``old_xi`` (XI,) is scratch for the motion relative to the trolley."""
    of = old.fixed
    h = drive[DRIVE_DT]
    n = beta.shape[1]
    _relative_motion(of[XI_NOW : XI_NOW + XI], drive[DRIVE_FRAME_OLD : DRIVE_FRAME_OLD + 6], old_xi)
    old_rows = old_rope.span_rows
    for e in range(2):
        for k in range(n):
            speed = 0.0
            for c in range(XI):
                speed += old_rows[BETA_RATE_A + e, k, c] * old_xi[c]
            beta[e, k] = old_rope.val[BETA, e, k] + h * (
                1.5 * speed - 0.5 * old.spans[BETA_SPEED, e, k]
            )
            new.spans[BETA_SPEED, e, k] = speed


@numba.njit(inline="always", **KERNEL_OPTIONS)
def kick_stage(body, of, old_rope, drive, kick, rotation, turned, scratch):
    """The rigid rope's first half kick, linearised (``kick``): the old geometry's mobilities,
    the slope of the rope-length residual in the multiplier (a Newton slope only), the free
    drift's change of it, and the first guess at the multiplier (or, with a prescribed height,
    at the drum angle). ``rotation``, ``turned`` (3, 3) and ``scratch`` (4 + 6 + 3,) are
    scratch."""
    h = drive[DRIVE_DT]
    half = 0.5 * h
    mass = body[MASS]
    matrix_into(of[ORIENTATION : ORIENTATION + 4], rotation)
    world_tensor(rotation, body, INERTIA_INVERSE, kick.inverse_old)
    for i in range(3):
        kick.force_dir[i] = of[WRENCH + i] / mass
        kick.base_velocity[i] = of[VELOCITY + i]
    kick.base_velocity[2] += half * -body[GRAVITY]
    _apply(kick.inverse_old, of, WRENCH + 3, kick.moment_mobility)
    _apply(kick.inverse_old, of, MOMENTUM, kick.spin_old)
    jac_old = old_rope.totals
    slope = 0.0
    free_drift = 0.0
    frame_mid = scratch[4:10]
    frame_motion(
        of[COM : COM + 3],
        0.5 * (of[TROLLEY_SPEED] + drive[DRIVE_TROLLEY_SPEED]),
        of[BRIDGE_ANGLE],
        0.5 * (of[BRIDGE_SPEED] + drive[DRIVE_BRIDGE_SPEED]),
        frame_mid,
    )
    for i in range(3):
        slope += jac_old[i] * kick.force_dir[i] + jac_old[3 + i] * kick.moment_mobility[i]
        # The trolley's motion shortens the rope as the block's opposite motion would.
        free_drift += jac_old[i] * (kick.base_velocity[i] - frame_mid[i]) + jac_old[3 + i] * (
            kick.spin_old[i] - frame_mid[3 + i]
        )
    slope *= half * h
    # The rope length linearised about the old pose, plus last step's remainder (the length's
    # curvature, which changes slowly): this follows the block's fast swings.
    free_drift *= h
    kick.linear[KICK_SLOPE] = slope
    kick.linear[KICK_FREE_DRIFT] = free_drift
    kick.linear[KICK_D_HEIGHT] = half * h * kick.force_dir[2]
    kick.linear[KICK_RATES_DONE] = 0.0
    old_residual = jac_old[RESIDUAL]
    old_angle = of[DRUM_ANGLE]
    if drive[DRIVE_HOIST] < 0.5:
        linear = old_residual + free_drift + jac_old[6] * (drive[DRIVE_DRUM_ANGLE] - old_angle)
        kick.linear[KICK_MULTIPLIER] = -(linear + of[CURVATURE]) / slope
        return
    offset = scratch[10:13]
    for i in range(3):
        offset[i] = h * kick.spin_old[i]
    spin_orientation = scratch[:4]
    rotate_into(of[ORIENTATION : ORIENTATION + 4], offset, spin_orientation)
    _apply(matrix_into(spin_orientation, turned), body[COM_OFFSET : COM_OFFSET + 3], 0, offset)
    free_height = of[COM + 2] + h * kick.base_velocity[2] - offset[2]
    multiplier = (drive[DRIVE_HEIGHT] - free_height) / kick.linear[KICK_D_HEIGHT]
    linear = old_residual + free_drift + slope * multiplier
    kick.linear[KICK_MULTIPLIER] = multiplier
    drive[DRIVE_DRUM_ANGLE] = old_angle - (linear + of[CURVATURE]) / jac_old[6]


@numba.njit(inline="always", **KERNEL_OPTIONS)
def _exact_last_step(model, of, rope, rope_work, h, kick, pose, previous):
    """The last Newton step on the rope length's exact gradient at ``pose``, without solving
    the tangents again: the step moves the block by nanometres, and the length after it is
    this one plus the gradient times the motion, to a second-order remainder far below the
    tolerance (docs/model.md). Moves ``pose`` and the rope's residual; ``previous`` (7,) is
    scratch. Returns the new residual."""
    add_rates(model, rope, pose.com, rope_work)
    kick.linear[KICK_RATES_DONE] = 1.0
    half = 0.5 * h
    exact_slope = 0.0
    for i in range(3):
        exact_slope += (
            half
            * h
            * (rope.totals[i] * kick.force_dir[i] + rope.totals[3 + i] * kick.moment_mobility[i])
        )
    kick.linear[KICK_MULTIPLIER] -= rope.totals[RESIDUAL] / exact_slope
    for i in range(3):
        previous[i] = pose.com[i]
    for i in range(4):
        previous[3 + i] = pose.orientation[i]
    _pose(of, kick.linear[KICK_MULTIPLIER], h, kick, model.body[COM_OFFSET : COM_OFFSET + 3], pose)
    turn = turn_between(pose.orientation, previous[3:7])
    change = 0.0
    for i in range(3):
        change += rope.totals[i] * (pose.com[i] - previous[i]) + rope.totals[3 + i] * turn[i]
    rope.totals[RESIDUAL] += change
    return rope.totals[RESIDUAL]


@numba.njit(inline="always", **KERNEL_OPTIONS)
def position_stage(model, old, old_rope, rope, rope_work, drive, kick, pose, beta, previous):
    """The rigid rope's position stage: the first half kick's multiplier (and, with a
    prescribed height, the drum angle) that hold the rope length at the drifted pose, by
    Newton with the tangents re-solved at each iterate (``beta`` (2, n) their guess), into
    ``kick``, ``pose``, ``drive`` and the ``rope`` there. Returns (status, span, value)."""
    of = old.fixed
    h = drive[DRIVE_DT]
    hoist = drive[DRIVE_HOIST] > 0.5
    com_offset = model.body[COM_OFFSET : COM_OFFSET + 3]
    slope = kick.linear[KICK_SLOPE]
    jac_old = old_rope.totals
    residual = math.inf
    for _ in range(MAX_CONSTRAINT_ITERATIONS):
        _pose(of, kick.linear[KICK_MULTIPLIER], h, kick, com_offset, pose)
        status, span = rope_at(model, pose, drive, beta, rope, rope_work)
        if status != TANGENT_OK:
            return STEP_TANGENT_FAILED, span, float(status)
        beta[:] = rope.val[BETA]
        residual = rope.totals[RESIDUAL]
        if not hoist:
            if abs(residual) < LENGTH_TOLERANCE:
                return STEP_OK, -1, residual
            if abs(residual) < LINEAR_RANGE:
                residual = _exact_last_step(model, of, rope, rope_work, h, kick, pose, previous)
                if abs(residual) < LENGTH_TOLERANCE:
                    return STEP_OK, -1, residual
                kick.linear[KICK_RATES_DONE] = 0.0  # not reached in practice: solve again
                continue
            kick.linear[KICK_MULTIPLIER] -= residual / slope
        else:
            height_error = pose.centroid[2] - drive[DRIVE_HEIGHT]
            if abs(residual) < LENGTH_TOLERANCE and abs(height_error) < LENGTH_TOLERANCE:
                return STEP_OK, -1, residual
            d_multiplier = -height_error / kick.linear[KICK_D_HEIGHT]
            kick.linear[KICK_MULTIPLIER] += d_multiplier
            drive[DRIVE_DRUM_ANGLE] -= (residual + slope * d_multiplier) / jac_old[6]
    return STEP_CONSTRAINT_NOT_CONVERGED, -1, residual


@numba.njit(inline="always", **KERNEL_OPTIONS)
def _velocity_start(model, of, drive, kick, pose, vel):
    """The velocity stage's unknowns at their first guess (the half kick with the position
    stage's multiplier), its constant terms and its row scales."""
    body = model.body
    h = drive[DRIVE_DT]
    half = 0.5 * h
    mass = body[MASS]
    world_tensor(pose.rotation, body, INERTIA, vel.inertia)
    world_tensor(pose.rotation, body, INERTIA_INVERSE, vel.inverse)
    for i in range(3):
        vel.momentum_free[i] = mass * pose.velocity[i]
        vel.momentum_free[3 + i] = pose.momentum[i]
    vel.momentum_free[2] += mass * half * -body[GRAVITY]
    for c in range(XI):
        vel.last_row[c] = 0.0
    if drive[DRIVE_HOIST] < 0.5:
        vel.last_row[6] = 1.0
    else:
        vel.last_row[2] = 1.0
        vel.last_row[3] = -pose.offset[1]
        vel.last_row[4] = pose.offset[0]
    mu = kick.linear[KICK_MULTIPLIER]
    kick.linear[KICK_MU] = mu
    guess = vel.trial_force  # scratch until the Newton uses it
    for i in range(3):
        vel.xi[i] = (vel.momentum_free[i] + half * mu * of[WRENCH + i]) / mass
        guess[i] = vel.momentum_free[3 + i] + half * mu * of[WRENCH + 3 + i]
    _apply(vel.inverse, guess, 0, vel.xi[3:6])
    vel.xi[6] = drive[DRIVE_DRUM_SPEED]
    for i in range(3):
        vel.row_scale[i] = 1.0 / mass
        vel.row_scale[3 + i] = 1.0 / vel.inertia[i, i]
    vel.row_scale[6] = 1.0
    vel.row_scale[7] = 1.0
    frame_motion(
        pose.com,
        drive[DRIVE_TROLLEY_SPEED],
        drive[DRIVE_BRIDGE],
        drive[DRIVE_BRIDGE_SPEED],
        vel.frame,
    )


@numba.njit(inline="always", **KERNEL_OPTIONS)
def _residual_at(model, rope, drive, vel, xi, mu, ratios, force, residual):
    """:func:`_velocity_residual` at ``xi`` and ``mu`` with the stage's constants."""
    body = model.body
    last_target = drive[DRIVE_DRUM_SPEED] if drive[DRIVE_HOIST] < 0.5 else drive[DRIVE_HOIST_SPEED]
    _velocity_residual(
        rope,
        xi,
        vel.frame,
        vel.relative,
        mu,
        0.5 * drive[DRIVE_DT],
        body[MASS],
        vel.inertia,
        vel.momentum_free,
        vel.last_row,
        last_target,
        body[EFFICIENCY],
        body[SMOOTHING],
        ratios,
        force,
        residual,
    )


@numba.njit(inline="always", **KERNEL_OPTIONS)
def _newton_system(model, rope, drive, vel, ratios, mu):
    """The velocity stage's Newton matrix at the current iterate, into ``vel.system``, and its
    right-hand side, into ``vel.rhs`` (the solve eliminates in place, so both are built
    afresh every iteration)."""
    body = model.body
    half = 0.5 * drive[DRIVE_DT]
    _relative_motion(vel.xi, vel.frame, vel.relative)
    force_ratio_derivatives(
        rope, vel.relative, ratios, body[EFFICIENCY], body[SMOOTHING], vel.d_force
    )
    system = vel.system
    for c in range(XI):
        system[6, c] = rope.totals[c]
        system[7, c] = vel.last_row[c]
    system[6, 7] = 0.0
    system[7, 7] = 0.0
    for r in range(6):
        for c in range(XI):
            system[r, c] = half * mu * vel.d_force[r, c]
        system[r, 7] = -half * vel.force[r]
    for r in range(3):
        system[r, r] += body[MASS]
        for c in range(3):
            system[3 + r, 3 + c] += vel.inertia[r, c]
    for r in range(8):
        vel.rhs[r] = -vel.residual[r]


@numba.njit(inline="always", **KERNEL_OPTIONS)
def velocity_stage(model, old, new, rope, drive, kick, pose, vel):
    """The rigid rope's velocity stage, implicit: xi = (v, omega, drum speed) and the tension
    mu (``kick.linear[KICK_MU]``) at the new velocity, with the friction ratios evaluated
    there (Newton on 8 unknowns with a line search), into ``vel`` and ``new``'s ratios.
    Returns (status, value)."""
    n = rope.val.shape[2]
    _velocity_start(model, old.fixed, drive, kick, pose, vel)
    ratios = new.spans[RATIOS, 0]
    mu = kick.linear[KICK_MU]
    _residual_at(model, rope, drive, vel, vel.xi, mu, ratios, vel.force, vel.residual)
    norm = _scaled_norm(vel.residual, vel.row_scale)
    converged = norm < VELOCITY_TOLERANCE
    for _ in range(MAX_VELOCITY_ITERATIONS):
        if converged:
            break
        _newton_system(model, rope, drive, vel, ratios, mu)
        if not solve_dense(vel.system, vel.rhs, vel.update):
            return STEP_SINGULAR, 0.0
        # Backtrack: the friction law is a steep tanh, on which a full Newton step can
        # overshoot into a two-cycle.
        trial_norm = math.inf
        for _ in range(30):
            for c in range(XI):
                vel.trial_xi[c] = vel.xi[c] + vel.update[c]
            _residual_at(
                model,
                rope,
                drive,
                vel,
                vel.trial_xi,
                mu + vel.update[7],
                vel.trial_ratios,
                vel.trial_force,
                vel.trial_residual,
            )
            trial_norm = _scaled_norm(vel.trial_residual, vel.row_scale)
            # Near the root rounding, not overshoot, decides which norm is smaller.
            if trial_norm <= norm or trial_norm < 1e3 * VELOCITY_TOLERANCE:
                break
            for c in range(8):
                vel.update[c] *= 0.5
        for c in range(XI):
            vel.xi[c] = vel.trial_xi[c]
        mu += vel.update[7]
        for k in range(n):
            ratios[k] = vel.trial_ratios[k]
        for c in range(6):
            vel.force[c] = vel.trial_force[c]
        for c in range(8):
            vel.residual[c] = vel.trial_residual[c]
        norm = trial_norm
        converged = norm < VELOCITY_TOLERANCE
    kick.linear[KICK_MU] = mu
    if not converged:
        return STEP_VELOCITY_NOT_CONVERGED, norm
    if drive[DRIVE_HOIST] < 0.5:
        # Driven by the drum, its speed is the command exactly, not Newton's rounding of it.
        vel.xi[6] = drive[DRIVE_DRUM_SPEED]
    return STEP_OK, 0.0


@numba.njit(inline="always", **KERNEL_OPTIONS)
def commit_stage(model, old, new, rope, drive, kick, pose, vel):
    """The rigid rope's step into ``new``: the block's pose and velocities, the pulleys, and
    the work and power of the drum, the sheaves and the travel drives."""
    of, nf = old.fixed, new.fixed
    n = rope.val.shape[2]
    h = drive[DRIVE_DT]
    half = 0.5 * h
    mu = kick.linear[KICK_MU]
    multiplier = kick.linear[KICK_MULTIPLIER]
    xi, force = vel.xi, vel.force
    ratios = new.spans[RATIOS, 0]
    for i in range(3):
        nf[COM + i] = pose.com[i]
        nf[VELOCITY + i] = xi[i]
        nf[MOMENTUM + i] = pose.momentum[i] + half * mu * force[3 + i]
    for i in range(4):
        nf[ORIENTATION + i] = pose.orientation[i]
    for c in range(XI):
        nf[XI_NOW + c] = xi[c]
    for c in range(6):
        nf[WRENCH + c] = force[c]
    _relative_motion(xi, vel.frame, vel.relative)
    pulley_rows = rope.pulley_rows
    for i in range(n - 1):
        speed = 0.0
        for c in range(XI):
            speed += pulley_rows[PULLEY_SPEED_RATE, i, c] * vel.relative[c]
        new.pulleys[PULLEY_ANGLE, i] = old.pulleys[PULLEY_ANGLE, i] + half * (
            old.pulleys[PULLEY_SPEED, i] + speed
        )
        new.pulleys[PULLEY_SPEED, i] = speed
    torque = drum_torque(rope, ratios)
    drum_power = mu * torque * xi[6]
    loss_power = mu * friction_power(rope, ratios, vel.relative)
    travel_power = 0.0
    old_travel_rate = 0.0
    for c in range(6):
        travel_power += mu * force[c] * vel.frame[c]
        old_travel_rate += of[WRENCH + c] * drive[DRIVE_FRAME_OLD + c]
    nf[TENSION] = mu
    nf[STRETCH] = 0.0
    nf[DRUM_TORQUE] = torque
    # The drum's work over the step with the multipliers the two half kicks used: the position
    # stage's on the old geometry, the velocity stage's on the new (the trapezoidal rule with
    # the old step's velocity multiplier would leave an O(h) error in the energy balance).
    nf[DRUM_WORK] = of[DRUM_WORK] + half * (
        multiplier * of[DRUM_TORQUE] * of[DRUM_SPEED_NOW] + drum_power
    )
    old_loss_rate = of[FRICTION_POWER] / of[TENSION] if of[TENSION] != 0.0 else 0.0
    nf[FRICTION_LOSS] = of[FRICTION_LOSS] + half * (multiplier * old_loss_rate + loss_power)
    nf[DRUM_POWER] = drum_power
    nf[FRICTION_POWER] = loss_power
    # The trolley's and the bridge's drives: the rope's force on the block times the trolley's
    # motion there (their work on the rope goes to the block), by the same rule as the drum.
    nf[TRAVEL_WORK] = of[TRAVEL_WORK] + half * (multiplier * old_travel_rate + travel_power)
    nf[TRAVEL_POWER] = travel_power


@numba.njit(inline="always", **KERNEL_OPTIONS)
def kick_views(work, at):
    force_dir, at = take(work, at, (3,))
    base_velocity, at = take(work, at, (3,))
    inverse_old, at = take(work, at, (3, 3))
    moment_mobility, at = take(work, at, (3,))
    spin_old, at = take(work, at, (3,))
    linear, at = take(work, at, (KICK_SIZE,))
    return Kick(force_dir, base_velocity, inverse_old, moment_mobility, spin_old, linear), at


@numba.njit(inline="always", **KERNEL_OPTIONS)
def velocity_views(work, at, n):
    xi, at = take(work, at, (XI,))
    momentum_free, at = take(work, at, (6,))
    last_row, at = take(work, at, (XI,))
    row_scale, at = take(work, at, (8,))
    force, at = take(work, at, (6,))
    residual, at = take(work, at, (8,))
    frame, at = take(work, at, (6,))
    relative, at = take(work, at, (XI,))
    inertia, at = take(work, at, (3, 3))
    inverse, at = take(work, at, (3, 3))
    d_force, at = take(work, at, (6, XI))
    system, at = take(work, at, (8, 8))
    update, at = take(work, at, (8,))
    rhs, at = take(work, at, (8,))
    trial_xi, at = take(work, at, (XI,))
    trial_ratios, at = take(work, at, (n,))
    trial_force, at = take(work, at, (6,))
    trial_residual, at = take(work, at, (8,))
    views = Velocity(
        xi,
        momentum_free,
        last_row,
        row_scale,
        force,
        residual,
        frame,
        relative,
        inertia,
        inverse,
        d_force,
        system,
        update,
        rhs,
        trial_xi,
        trial_ratios,
        trial_force,
        trial_residual,
    )
    return views, at


@numba.njit(**KERNEL_OPTIONS)
def rigid_work_size(n):
    """The scratch of the rigid rope's stages: the kick, the pose, the velocity stage's, and
    the small pieces (the previous pose, two rotations, the kick's scratch)."""
    kick = 3 + 3 + 9 + 3 + 3 + KICK_SIZE
    pose = POSE_SIZE
    velocity = 4 * XI + 6 + 8 + 6 + 8 + 6 + 9 + 9 + 6 * XI + 64 + 8 + 8 + n + 6 + 8
    return kick + pose + velocity + 7 + 9 + 9 + 13


@numba.njit(inline="always", **KERNEL_OPTIONS)
def rigid_stages(model, old, old_rope, new, rope, rope_work, drive, beta, work):
    """The inextensible rope's stages (the module docstring's 1-4): kick, position, velocity,
    commit, with ``work`` (:func:`rigid_work_size`) as their scratch. Returns (status, span,
    value)."""
    n = beta.shape[1]
    kick, at = kick_views(work, 0)
    pose, at = pose_views(work, at)
    vel, at = velocity_views(work, at, n)
    previous, at = take(work, at, (7,))
    rotation, at = take(work, at, (3, 3))
    turned, at = take(work, at, (3, 3))
    scratch, at = take(work, at, (13,))
    of, nf = old.fixed, new.fixed
    kick_stage(model.body, of, old_rope, drive, kick, rotation, turned, scratch)
    status, span, value = position_stage(
        model, old, old_rope, rope, rope_work, drive, kick, pose, beta, previous
    )
    if status != STEP_OK:
        return status, span, value
    jac_old = old_rope.totals
    linear = (
        jac_old[RESIDUAL]
        + kick.linear[KICK_FREE_DRIFT]
        + kick.linear[KICK_SLOPE] * kick.linear[KICK_MULTIPLIER]
        + jac_old[6] * (drive[DRIVE_DRUM_ANGLE] - of[DRUM_ANGLE])
    )
    nf[CURVATURE] = rope.totals[RESIDUAL] - linear
    if kick.linear[KICK_RATES_DONE] < 0.5:
        add_rates(model, rope, pose.com, rope_work)
    status, value = velocity_stage(model, old, new, rope, drive, kick, pose, vel)
    if status != STEP_OK:
        return status, -1, value
    commit_stage(model, old, new, rope, drive, kick, pose, vel)
    return STEP_OK, -1, 0.0


@numba.njit(**KERNEL_OPTIONS)
def rattle_step(fm, n, d, old_record, new_record, command, work):
    """One step from ``old_record`` into ``new_record`` (each a state buffer followed by a
    rope buffer, :func:`~crane_dynamics.model.layout.record_size`; see the module docstring),
    with ``work`` (:func:`step_work_size`) as its scratch: the drive, the tangents' prediction,
    the rope's stages (rigid or elastic), then the clock, the faults and the tracking. Returns
    (status, span or drum end, value)."""
    size = state_size(n, d)
    # The buffers are the caller's, held for the whole call: borrowed views, and every
    # vector and matrix of the step is cut from ``work`` (no allocation in the step).
    if work.shape[0] < step_work_size(n, d):
        return STEP_WORK_TOO_SMALL, -1, float(work.shape[0])
    old_buffer, _ = take(old_record, 0, (size,))
    old_rope_buffer, _ = take(old_record, size, (rope_size(n, d),))
    new_buffer, _ = take(new_record, 0, (size,))
    new_rope_buffer, _ = take(new_record, size, (rope_size(n, d),))
    rope_work, at = take(work, 0, (rope_work_size(n),))
    drive, at = take(work, at, (DRIVE_SIZE,))
    beta, at = take(work, at, (2, n))
    old_xi, at = take(work, at, (XI,))
    track_work, at = take(work, at, (track_work_size(n, d),))
    model = model_views(fm, n, d, borrow=True)
    old = state_views(old_buffer, n, d, borrow=True)
    old_rope = rope_views(old_rope_buffer, n, d, borrow=True)
    new_buffer[:] = old_buffer
    new = state_views(new_buffer, n, d, borrow=True)
    rope = rope_views(new_rope_buffer, n, d, borrow=True)
    drive_stage(model.body, old.fixed, command, drive)
    predict_stage(old, old_rope, drive, new, beta, old_xi)
    if model.body[COMPLIANCE] > 0.0:
        # The elastic rope's stages (elastic.py); the prescribed height is refused for it.
        elastic_work, at = take(work, at, (elastic_work_size(n),))
        status, _, value = elastic_stages(
            model, old, old_rope, new, rope, rope_work, drive, beta, elastic_work
        )
        if status == ELASTIC_TANGENT_FAILED:
            return STEP_TANGENT_FAILED, -1, value
        if status == ELASTIC_SINGULAR:
            return STEP_SINGULAR, -1, value
        if status != ELASTIC_OK:
            return STEP_CONSTRAINT_NOT_CONVERGED, -1, value
    else:
        rigid_work, at = take(work, at, (rigid_work_size(n),))
        status, span, value = rigid_stages(
            model, old, old_rope, new, rope, rope_work, drive, beta, rigid_work
        )
        if status != STEP_OK:
            return status, span, value
    return _finish(fm, n, d, model, new_buffer, new, rope, drive, command, track_work)


@numba.njit(inline="always", **KERNEL_OPTIONS)
def _finish(fm, n, d, model, new_buffer, new, rope, drive, command, track_work):
    """The step's last stage, for either rope: the clock, the drum, the trolley and the bridge
    (``drive``, DRIVE_SIZE), the brake, the fault checks, and the tracked equilibrium at the
    new state (``command``'s CMD_TRACK). Returns (status, span or drum end, value)."""
    nf = new.fixed
    nf[T] += drive[DRIVE_DT]  # the new state started as a copy of the old
    nf[DRUM_ANGLE] = drive[DRIVE_DRUM_ANGLE]
    nf[DRUM_SPEED_NOW] = nf[XI_NOW + 6]
    nf[TROLLEY_POSITION] = drive[DRIVE_TROLLEY]
    nf[TROLLEY_SPEED] = drive[DRIVE_TROLLEY_SPEED]
    nf[BRIDGE_ANGLE] = drive[DRIVE_BRIDGE]
    nf[BRIDGE_SPEED] = drive[DRIVE_BRIDGE_SPEED]
    nf[BRAKE] = drive[DRIVE_BRAKE]
    status, where, value = check_faults(model, new, rope)
    if status == STEP_OK and command[CMD_TRACK] > 0.5:
        # A failure leaves STATIC_VALID at 0; the simulator then solves from scratch.
        track_equilibrium(
            fm,
            n,
            d,
            new_buffer,
            nf[DRUM_ANGLE],
            nf[DRUM_SPEED_NOW],
            nf[BRIDGE_ANGLE],
            nf[TROLLEY_POSITION],
            command[CMD_TRACK_TOLERANCE],
            command[CMD_TRACK_RESIDUAL],
            track_work,
        )
    return status, where, value


@numba.njit(**KERNEL_OPTIONS)
def drive_step(
    fm,
    n,
    d,
    old_record,
    new_record,
    command,
    work,
    hoist_mode,
    drum_speed,
    dt,
    trolley_speed,
    bridge_speed,
):
    """:func:`rattle_step` with the drive's requests given as numbers: they are written into
    ``command`` here (``hoist_mode`` 1.0 for a prescribed height, whose height and rate the
    command already holds; ``drum_speed`` is then unused). One compiled call instead of five
    numpy item writes from Python, some 0.4 us a step."""
    command[CMD_HOIST_MODE] = hoist_mode
    command[CMD_DRUM_SPEED] = drum_speed
    command[CMD_DT] = dt
    command[CMD_TROLLEY_SPEED] = trolley_speed
    command[CMD_BRIDGE_SPEED] = bridge_speed
    return rattle_step(fm, n, d, old_record, new_record, command, work)


@numba.njit(**KERNEL_OPTIONS)
def check_faults(model, state, rope):
    """(status, span or drum end, value) of the first fault of a state, STEP_OK if none."""
    n = state.spans.shape[2]
    for value in state.fixed[: COM + 13]:
        if not math.isfinite(value):
            return STEP_NOT_FINITE, -1, 0.0
    ratios = state.spans[RATIOS, 0]
    lowest = 0
    for k in range(n):
        if not math.isfinite(ratios[k]):
            return STEP_NOT_FINITE, k, 0.0
        if ratios[k] < ratios[lowest]:
            lowest = k
    tension = state.fixed[TENSION] * ratios[lowest]
    if tension <= 0.0:
        return STEP_SLACK_ROPE, lowest, tension
    gap_span = -1
    gap = math.inf
    for k in range(n):
        if model.end_val[BLOCK_PAIR, 0, k] > 0.5:
            distance = 0.0
            for i in range(3):
                delta = rope.vec[CENTRE_NOW, 0, k, i] - rope.vec[CENTRE_NOW, 1, k, i]
                distance += delta * delta
            value = math.sqrt(distance) - model.end_val[RADIUS, 0, k] - model.end_val[RADIUS, 1, k]
            if value < gap:
                gap = value
                gap_span = k
    if gap < model.body[CLEARANCE]:
        return STEP_TWO_BLOCK, gap_span, gap
    status, end, value = check_drum(model, rope)
    if status != DRUM_OK:
        return STEP_OUT_OF_ROPE if status == DRUM_OUT_OF_ROPE else STEP_OUT_OF_GROOVES, end, value
    return STEP_OK, -1, 0.0
