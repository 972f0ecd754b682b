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

import numba

from crane_dynamics.model.body import matrix_into, rotate_into, turn_between
from crane_dynamics.model.compiled import evaluate_rope_views
from crane_dynamics.model.dense import solve_dense, world_tensor
from crane_dynamics.model.drum import DRUM_OK, DRUM_OUT_OF_ROPE, check_drum
from crane_dynamics.model.elastic import (
    DRIVE_BRAKE,
    DRIVE_BRIDGE,
    DRIVE_BRIDGE_SPEED,
    DRIVE_DRUM_ANGLE,
    DRIVE_DRUM_SPEED,
    DRIVE_DT,
    DRIVE_FRAME_OLD,
    DRIVE_SIZE,
    DRIVE_TROLLEY,
    DRIVE_TROLLEY_SPEED,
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
    ``n`` spans and ``d`` drum ends: one rope evaluation's, the step's own vectors and
    matrices, the tracking's (:func:`~crane_dynamics.model.statics.track_work_size`), the
    drive's and the elastic rope's stages' (:func:`~crane_dynamics.model.elastic.
    elastic_work_size`)."""
    return (
        rope_work_size(n)
        + 2 * 6
        + 10 * 3
        + XI
        + 2 * n
        + 6 * 9
        + 3 * 4
        + 3
        + 4 * 6
        + 3 * XI
        + 2 * 3
        + 5 * 8
        + n
        + XI
        + 6 * XI
        + 8 * 8
        + track_work_size(n, d)
        + DRIVE_SIZE
        + elastic_work_size(n)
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


@numba.njit(**KERNEL_OPTIONS)
def _pose(
    of,
    multiplier,
    h,
    base_velocity,
    force_dir,
    inverse_old,
    com_offset,
    velocity,
    momentum,
    com,
    spin,
    offset,
    centroid,
    orientation,
    rotation,
):
    """The drift at a trial multiplier: fills the half-kicked velocity and angular momentum,
    the new centre of mass, spin, centroid offset and centroid, and the new orientation and
    its rotation matrix."""
    half = 0.5 * h
    for i in range(3):
        velocity[i] = base_velocity[i] + half * multiplier * force_dir[i]
        momentum[i] = of[MOMENTUM + i] + half * multiplier * of[WRENCH + 3 + i]
        com[i] = of[COM + i] + h * velocity[i]
    _apply(inverse_old, momentum, 0, spin)
    for i in range(3):
        spin[i] *= h
    rotate_into(of[ORIENTATION : ORIENTATION + 4], spin, orientation)
    matrix_into(orientation, rotation)
    _apply(rotation, com_offset, 0, offset)
    for i in range(3):
        centroid[i] = com[i] - offset[i]


@numba.njit(**KERNEL_OPTIONS)
def rattle_step(fm, n, d, old_record, new_record, command, work):
    """One step from ``old_record`` into ``new_record`` (each a state buffer followed by a
    rope buffer, :func:`~crane_dynamics.model.layout.record_size`; see the module docstring),
    with ``work`` (:func:`step_work_size`) as its scratch. Returns (status, span or drum end,
    value)."""
    p = n - 1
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
    scratch, at = take(work, at, (2 * 6 + 10 * 3 + XI,))
    beta_guess, at = take(work, at, (2, n))
    rotation, at = take(work, at, (3, 3))
    inverse_old, at = take(work, at, (3, 3))
    new_rotation, at = take(work, at, (3, 3))
    inertia, at = take(work, at, (3, 3))
    inverse_new, at = take(work, at, (3, 3))
    turned, at = take(work, at, (3, 3))
    orientation, at = take(work, at, (4,))
    previous_orientation, at = take(work, at, (4,))
    spin_orientation, at = take(work, at, (4,))
    previous_com, at = take(work, at, (3,))
    stage, at = take(work, at, (4 * 6 + 3 * XI + 2 * 3 + 5 * 8 + n,))
    last_row, at = take(work, at, (XI,))
    d_force, at = take(work, at, (6, XI))
    system, at = take(work, at, (8, 8))
    track_work, at = take(work, at, (track_work_size(n, d),))
    model = model_views(fm, n, d, borrow=True)
    body = model.body
    old = state_views(old_buffer, n, d, borrow=True)
    old_rope = rope_views(old_rope_buffer, n, d, borrow=True)
    new_buffer[:] = old_buffer
    new = state_views(new_buffer, n, d, borrow=True)
    rope = rope_views(new_rope_buffer, n, d, borrow=True)
    of, nf = old.fixed, new.fixed
    mass = body[MASS]
    gravity_z = -body[GRAVITY]
    efficiency = body[EFFICIENCY]
    smoothing = body[SMOOTHING]
    h = command[CMD_DT]
    braking = command[CMD_BRAKE] > 0.5 or (of[BRAKE] > 0.5 and command[CMD_BRAKE] > -0.5)
    # The brake holds the drum whatever the drive asks (the hook height is then an outcome).
    hoist = command[CMD_HOIST_MODE] > 0.5 and not braking
    half = 0.5 * h

    # The trolley and the bridge follow their requests within their limits (kinematically, as
    # the drum does); the trolley can still stop before each end of its range.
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
    bridge = of[BRIDGE_ANGLE] + half * (bridge_speed_old + bridge_speed)
    frame_old, scratch = scratch[:6], scratch[6:]
    frame_motion(
        of[COM : COM + 3], trolley_speed_old, of[BRIDGE_ANGLE], bridge_speed_old, frame_old
    )

    matrix_into(of[ORIENTATION : ORIENTATION + 4], rotation)
    world_tensor(rotation, body, INERTIA_INVERSE, inverse_old)
    force_dir, scratch = scratch[:3], scratch[3:]
    base_velocity, scratch = scratch[:3], scratch[3:]
    for i in range(3):
        force_dir[i] = of[WRENCH + i] / mass
        base_velocity[i] = of[VELOCITY + i]
    base_velocity[2] += half * gravity_z
    # Predict the tangent angles forward (second order, from the last two rates) to start
    # each Newton close to its root.
    old_xi, scratch = scratch[:XI], scratch[XI:]
    _relative_motion(of[XI_NOW : XI_NOW + XI], frame_old, old_xi)
    old_rows = old_rope.span_rows
    for e in range(2):
        for k in range(n):
            speed = 0.0
            for c in range(XI):
                speed += old_rows[BETA_RATE_A + e, k, c] * old_xi[c]
            beta_guess[e, k] = old_rope.val[BETA, e, k] + h * (
                1.5 * speed - 0.5 * old.spans[BETA_SPEED, e, k]
            )
            new.spans[BETA_SPEED, e, k] = speed
    moment_mobility, scratch = scratch[:3], scratch[3:]
    _apply(inverse_old, of, WRENCH + 3, moment_mobility)
    spin_old, scratch = scratch[:3], scratch[3:]
    _apply(inverse_old, of, MOMENTUM, spin_old)
    jac_old = old_rope.totals
    # Slope of the residual in the multiplier, from the old geometry (a Newton slope only).
    slope = 0.0
    free_drift = 0.0
    frame_mid, scratch = scratch[:6], scratch[6:]
    frame_motion(
        of[COM : COM + 3],
        0.5 * (trolley_speed_old + trolley_speed),
        of[BRIDGE_ANGLE],
        0.5 * (bridge_speed_old + bridge_speed),
        frame_mid,
    )
    for i in range(3):
        slope += jac_old[i] * force_dir[i] + jac_old[3 + i] * moment_mobility[i]
        # The trolley's motion shortens the rope as the block's opposite motion would.
        free_drift += jac_old[i] * (base_velocity[i] - frame_mid[i]) + jac_old[3 + i] * (
            spin_old[i] - frame_mid[3 + i]
        )
    slope *= half * h
    # The rope length linearised about the old pose, plus last step's remainder (the length's
    # curvature, which changes slowly): this follows the block's fast swings.
    free_drift *= h
    d_height = half * h * force_dir[2]
    old_residual = jac_old[RESIDUAL]
    old_angle = of[DRUM_ANGLE]
    offset, scratch = scratch[:3], scratch[3:]
    com_offset = body[COM_OFFSET : COM_OFFSET + 3]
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
    drum_angle = old_angle + half * (of[DRUM_SPEED_NOW] + drum_speed)  # the hoist: solved below
    drive, at = take(work, at, (DRIVE_SIZE,))
    drive[DRIVE_DT] = h
    drive[DRIVE_DRUM_ANGLE] = drum_angle
    drive[DRIVE_DRUM_SPEED] = drum_speed
    drive[DRIVE_BRIDGE] = bridge
    drive[DRIVE_TROLLEY] = trolley
    drive[DRIVE_TROLLEY_SPEED] = trolley_speed
    drive[DRIVE_BRIDGE_SPEED] = bridge_speed
    drive[DRIVE_BRAKE] = 1.0 if braking else 0.0
    for c in range(6):
        drive[DRIVE_FRAME_OLD + c] = frame_old[c]
    if body[COMPLIANCE] > 0.0:
        # The elastic rope's stages (elastic.py); the prescribed height is refused for it.
        elastic_work, at = take(work, at, (elastic_work_size(n),))
        status, _, value = elastic_stages(
            model, old, old_rope, new, rope, rope_work, drive, beta_guess, elastic_work
        )
        if status == ELASTIC_TANGENT_FAILED:
            return STEP_TANGENT_FAILED, -1, value
        if status == ELASTIC_SINGULAR:
            return STEP_SINGULAR, -1, value
        if status != ELASTIC_OK:
            return STEP_CONSTRAINT_NOT_CONVERGED, -1, value
        return _finish(fm, n, d, model, new_buffer, new, rope, drive, command, track_work)
    if not hoist:
        linear = old_residual + free_drift + jac_old[6] * (drum_angle - old_angle)
        multiplier = -(linear + of[CURVATURE]) / slope
    else:
        for i in range(3):
            offset[i] = h * spin_old[i]
        rotate_into(of[ORIENTATION : ORIENTATION + 4], offset, spin_orientation)
        _apply(matrix_into(spin_orientation, turned), com_offset, 0, offset)
        free_height = of[COM + 2] + h * base_velocity[2] - offset[2]
        multiplier = (command[CMD_HEIGHT] - free_height) / d_height
        linear = old_residual + free_drift + slope * multiplier
        drum_angle = old_angle - (linear + of[CURVATURE]) / jac_old[6]

    # Position stage.
    velocity, scratch = scratch[:3], scratch[3:]
    momentum, scratch = scratch[:3], scratch[3:]
    com, scratch = scratch[:3], scratch[3:]
    spin_new, scratch = scratch[:3], scratch[3:]
    centroid, scratch = scratch[:3], scratch[3:]
    converged = False
    rates_done = False
    residual = math.inf
    for _ in range(MAX_CONSTRAINT_ITERATIONS):
        _pose(
            of,
            multiplier,
            h,
            base_velocity,
            force_dir,
            inverse_old,
            com_offset,
            velocity,
            momentum,
            com,
            spin_new,
            offset,
            centroid,
            orientation,
            new_rotation,
        )
        status, span = evaluate_rope_views(
            model,
            new_rotation,
            centroid,
            drum_angle,
            bridge,
            trolley,
            beta_guess,
            com,
            False,
            rope,
            rope_work,
        )
        if status != TANGENT_OK:
            return STEP_TANGENT_FAILED, span, float(status)
        beta_guess[:] = rope.val[BETA]
        residual = rope.totals[RESIDUAL]
        if not hoist:
            if abs(residual) < LENGTH_TOLERANCE:
                converged = True
                break
            if abs(residual) < LINEAR_RANGE:
                # The last Newton step on the length's exact gradient at this pose, without
                # solving the tangents again: the step moves the block by nanometres, and
                # the length after it is this one plus the gradient times the motion, to
                # a second-order remainder far below the tolerance (docs/model.md).
                add_rates(model, rope, com, rope_work)
                rates_done = True
                exact_slope = 0.0
                for i in range(3):
                    exact_slope += (
                        half
                        * h
                        * (rope.totals[i] * force_dir[i] + rope.totals[3 + i] * moment_mobility[i])
                    )
                multiplier -= residual / exact_slope
                for i in range(3):
                    previous_com[i] = com[i]
                for i in range(4):
                    previous_orientation[i] = orientation[i]
                _pose(
                    of,
                    multiplier,
                    h,
                    base_velocity,
                    force_dir,
                    inverse_old,
                    com_offset,
                    velocity,
                    momentum,
                    com,
                    spin_new,
                    offset,
                    centroid,
                    orientation,
                    new_rotation,
                )
                turn = turn_between(orientation, previous_orientation)
                change = 0.0
                for i in range(3):
                    change += (
                        rope.totals[i] * (com[i] - previous_com[i]) + rope.totals[3 + i] * turn[i]
                    )
                rope.totals[RESIDUAL] += change
                residual = rope.totals[RESIDUAL]
                if abs(residual) < LENGTH_TOLERANCE:
                    converged = True
                    break
                rates_done = False  # not reached in practice: solve at the new pose
                continue
            multiplier -= residual / slope
        else:
            height_error = centroid[2] - command[CMD_HEIGHT]
            if abs(residual) < LENGTH_TOLERANCE and abs(height_error) < LENGTH_TOLERANCE:
                converged = True
                break
            d_multiplier = -height_error / d_height
            multiplier += d_multiplier
            drum_angle -= (residual + slope * d_multiplier) / jac_old[6]
    if not converged:
        return STEP_CONSTRAINT_NOT_CONVERGED, -1, residual
    linear = old_residual + free_drift + slope * multiplier + jac_old[6] * (drum_angle - old_angle)
    nf[CURVATURE] = rope.totals[RESIDUAL] - linear
    if not rates_done:
        add_rates(model, rope, com, rope_work)

    # Velocity stage, implicit: xi = (v, omega, drum speed) and the tension mu at the new
    # velocity, with the friction ratios evaluated there (Newton on 8 unknowns).
    world_tensor(new_rotation, body, INERTIA, inertia)
    world_tensor(new_rotation, body, INERTIA_INVERSE, inverse_new)
    work = stage
    momentum_free, work = work[:6], work[6:]
    for i in range(3):
        momentum_free[i] = mass * velocity[i]
        momentum_free[3 + i] = momentum[i]
    momentum_free[2] += mass * half * gravity_z
    for c in range(XI):
        last_row[c] = 0.0
    if not hoist:
        last_row[6] = 1.0
        last_target = drum_speed
    else:
        last_row[2] = 1.0
        last_row[3] = -offset[1]
        last_row[4] = offset[0]
        last_target = command[CMD_HOIST_SPEED]
    mu = multiplier
    xi, work = work[:XI], work[XI:]
    guess, work = work[:3], work[3:]
    for i in range(3):
        xi[i] = (momentum_free[i] + half * mu * of[WRENCH + i]) / mass
        guess[i] = momentum_free[3 + i] + half * mu * of[WRENCH + 3 + i]
    spin_guess, work = work[:3], work[3:]
    _apply(inverse_new, guess, 0, spin_guess)
    for i in range(3):
        xi[3 + i] = spin_guess[i]
    xi[6] = drum_speed
    row_scale, work = work[:8], work[8:]
    for i in range(3):
        row_scale[i] = 1.0 / mass
        row_scale[3 + i] = 1.0 / inertia[i, i]
    row_scale[6] = 1.0
    row_scale[7] = 1.0
    ratios = new.spans[RATIOS, 0]
    force, work = work[:6], work[6:]
    residual_v, work = work[:8], work[8:]
    frame_new, work = work[:6], work[6:]
    frame_motion(com, trolley_speed, bridge, bridge_speed, frame_new)
    relative, work = work[:XI], work[XI:]
    # The rope's length rate is zero at the new velocity.
    _velocity_residual(
        rope,
        xi,
        frame_new,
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
        residual_v,
    )
    norm = _scaled_norm(residual_v, row_scale)
    update, work = work[:8], work[8:]
    rhs, work = work[:8], work[8:]
    trial_xi, work = work[:XI], work[XI:]
    trial_ratios, work = work[:n], work[n:]
    trial_force, work = work[:6], work[6:]
    trial_residual, work = work[:8], work[8:]
    converged = norm < VELOCITY_TOLERANCE
    for _ in range(MAX_VELOCITY_ITERATIONS):
        if converged:
            break
        _relative_motion(xi, frame_new, relative)
        force_ratio_derivatives(rope, relative, ratios, efficiency, smoothing, d_force)
        # The whole system, every iteration: the solve eliminates in place.
        for c in range(XI):
            system[6, c] = rope.totals[c]
            system[7, c] = last_row[c]
        system[6, 7] = 0.0
        system[7, 7] = 0.0
        for r in range(6):
            for c in range(XI):
                system[r, c] = half * mu * d_force[r, c]
            system[r, 7] = -half * force[r]
        for r in range(3):
            system[r, r] += mass
            for c in range(3):
                system[3 + r, 3 + c] += inertia[r, c]
        for r in range(8):
            rhs[r] = -residual_v[r]
        if not solve_dense(system, rhs, update):
            return STEP_SINGULAR, -1, 0.0
        # Backtrack: the friction law is a steep tanh, on which a full Newton step can
        # overshoot into a two-cycle.
        trial_norm = math.inf
        for _ in range(30):
            for c in range(XI):
                trial_xi[c] = xi[c] + update[c]
            _velocity_residual(
                rope,
                trial_xi,
                frame_new,
                relative,
                mu + update[7],
                half,
                mass,
                inertia,
                momentum_free,
                last_row,
                last_target,
                efficiency,
                smoothing,
                trial_ratios,
                trial_force,
                trial_residual,
            )
            trial_norm = _scaled_norm(trial_residual, row_scale)
            # Near the root rounding, not overshoot, decides which norm is smaller.
            if trial_norm <= norm or trial_norm < 1e3 * VELOCITY_TOLERANCE:
                break
            for c in range(8):
                update[c] *= 0.5
        for c in range(XI):
            xi[c] = trial_xi[c]
        mu += update[7]
        for k in range(n):
            ratios[k] = trial_ratios[k]
        for c in range(6):
            force[c] = trial_force[c]
        for c in range(8):
            residual_v[c] = trial_residual[c]
        norm = trial_norm
        converged = norm < VELOCITY_TOLERANCE
    if not converged:
        return STEP_VELOCITY_NOT_CONVERGED, -1, norm
    if not hoist:
        # Driven by the drum, its speed is the command exactly, not Newton's rounding of it.
        xi[6] = drum_speed

    # Commit.
    for i in range(3):
        nf[COM + i] = com[i]
        nf[VELOCITY + i] = xi[i]
        nf[MOMENTUM + i] = momentum[i] + half * mu * force[3 + i]
    for i in range(4):
        nf[ORIENTATION + i] = orientation[i]
    for c in range(XI):
        nf[XI_NOW + c] = xi[c]
    for c in range(6):
        nf[WRENCH + c] = force[c]
    _relative_motion(xi, frame_new, relative)
    pulley_rows = rope.pulley_rows
    for i in range(p):
        speed = 0.0
        for c in range(XI):
            speed += pulley_rows[PULLEY_SPEED_RATE, i, c] * relative[c]
        new.pulleys[PULLEY_ANGLE, i] = old.pulleys[PULLEY_ANGLE, i] + half * (
            old.pulleys[PULLEY_SPEED, i] + speed
        )
        new.pulleys[PULLEY_SPEED, i] = speed
    torque = drum_torque(rope, ratios)
    drum_power = mu * torque * xi[6]
    loss_power = mu * friction_power(rope, ratios, relative)
    travel_power = 0.0
    old_travel_rate = 0.0
    for c in range(6):
        travel_power += mu * force[c] * frame_new[c]
        old_travel_rate += of[WRENCH + c] * frame_old[c]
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
    drive[DRIVE_DRUM_ANGLE] = drum_angle
    return _finish(fm, n, d, model, new_buffer, new, rope, drive, command, track_work)


@numba.njit(**KERNEL_OPTIONS)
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
