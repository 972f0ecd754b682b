"""The elastic rope with sheave friction: the RATTLE step's two stages when the rope stretches
(docs/model.md, "The elastic rope"), compiled.

The rope is cut at the midpoint of each pulley's wrap into n *segments*
(:func:`~crane_dynamics.model.tension.segment_lengths`): segment k holds ``u_k`` of unstretched
rope at the tension ``T_k = T_0 r_k`` and is ``l_k = u_k (1 + T_k / (E A))`` long. Rope passes
over pulley i along the reeving, ``s_i`` of unstretched rope in a step, so ``u_k`` changes by
``s_{k-1} - s_k``; a drum winds rope on at its span's tension (``dW / (1 + T / (E A))`` of
unstretched rope for ``dW`` of wound length). The sheave law (Eq. 30, the direction smoothed as
the inextensible rope's) ties the tensions to the rope's own motion over each pulley:
``T_{i+1} = T_i exp(-ln(eta) tanh(s_i / (h v_s)))``. A rope that does not move over a pulley
(``s_i = 0``) keeps the tensions on its two sides equal to within the smoothing; a bouncing
block stretches the segments without moving rope over the sheaves, so it meets no friction
flip-flop (the kinematic rope speed an inextensible rope would have is not the rope's here).

- **Position stage.** The unknowns are the span-0 tension at the step's end and the ``n - 1``
  flows. The first half kick applies the step-end tensions on the old geometry (implicit in the
  tension, as the inextensible step's multiplier is), the block drifts, and the ``n`` segment
  equations ``l_k(q') = u_k' (1 + T_k' / (E A))`` are solved by Newton (its matrix from the old
  geometry's mobility, the segments' material and the sheave law's slopes) with a line search.
- **Velocity stage.** The tensions are the stretch's: the second half kick is explicit, with
  the new geometry's gradients.

Energy: the free rope stores ``T_k^2 u_k / (2 E A)`` in each segment; rope wound on carries
``T^2 / (2 E A)`` per metre of unstretched rope onto the drum (``WOUND_ENERGY``); the sheaves
dissipate ``(T_{i+1} - T_i)(1 + (T_i + T_{i+1}) / (2 E A)) s_i`` (the segments' energy balance).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba

from crane_dynamics.model.body import matrix_into, rotate_into
from crane_dynamics.model.dense import solve_dense, world_tensor
from crane_dynamics.model.jit_cache import KERNEL_OPTIONS
from crane_dynamics.model.kinematics import add_rates
from crane_dynamics.model.layout import (
    BETA,
    COM,
    COM_OFFSET,
    COMPLIANCE,
    DRIVE_BRIDGE,
    DRIVE_BRIDGE_SPEED,
    DRIVE_DRUM_SPEED,
    DRIVE_DT,
    DRIVE_FRAME_OLD,
    DRIVE_TROLLEY_SPEED,
    DRUM_POWER,
    DRUM_SPAN,
    DRUM_TORQUE,
    DRUM_WORK,
    EFFICIENCY,
    FRICTION_LOSS,
    FRICTION_POWER,
    GRADIENT,
    GRAVITY,
    INERTIA_INVERSE,
    MASS,
    MOMENTUM,
    ORIENTATION,
    PULLEY_ANGLE,
    PULLEY_FLOW,
    PULLEY_RADIUS,
    PULLEY_SENSE,
    PULLEY_SPEED,
    RATIOS,
    SMOOTHING,
    STRETCH,
    TENSION,
    TRAVEL_POWER,
    TRAVEL_WORK,
    UNSTRETCHED,
    VELOCITY,
    WOUND,
    WOUND_ENERGY,
    WOUND_MATERIAL,
    WOUND_NOW,
    WRENCH,
    XI,
    XI_NOW,
    take,
)
from crane_dynamics.model.pose import POSE_SIZE, pose_views, rope_at
from crane_dynamics.model.tangents import TANGENT_OK
from crane_dynamics.model.tension import SATURATED, block_force, drum_torque, segment_lengths

ELASTIC_TOLERANCE = 1e-12  # m, on every segment's length residual (a hundredth of the
# inextensible rope's LENGTH_TOLERANCE), then one Newton step more
MAX_ELASTIC_ITERATIONS = 40  # Newton iterations; a tanh near zero flow needs a few halvings
MAX_HALVINGS = 30

ELASTIC_OK = 0
ELASTIC_TANGENT_FAILED = 1
ELASTIC_NOT_CONVERGED = 2
ELASTIC_SINGULAR = 3


# The position stage's unknowns and what they give, at a trial.
Trial = namedtuple("Trial", ["x", "ratios", "slopes", "lengths", "material", "residual", "kick"])


@numba.njit(**KERNEL_OPTIONS)
def elastic_work_size(n):
    """The length of :func:`elastic_stages`' scratch for ``n`` spans."""
    return 2 * n * n + 6 * n + 2 * (6 * n + 6) + 3 * n + POSE_SIZE + 3 * 9 + 6 + XI


@numba.njit(**KERNEL_OPTIONS)
def _trial(work, at, n):
    x, at = take(work, at, (n,))
    ratios, at = take(work, at, (n,))
    slopes, at = take(work, at, (n,))
    lengths, at = take(work, at, (n,))
    material, at = take(work, at, (n,))
    residual, at = take(work, at, (n,))
    kick, at = take(work, at, (6,))
    return Trial(x, ratios, slopes, lengths, material, residual, kick), at


@numba.njit(**KERNEL_OPTIONS)
def sheave_ratios(flows, h, efficiency, smoothing, ratios, slopes):
    """Fill ``ratios`` (n,), the span tensions over span 0's, from the rope's ``flows`` (p,)
    over the pulleys in a step of ``h`` (m of unstretched rope, along the reeving), and
    ``slopes`` (p,), d ln(T_{i+1} / T_i) / d flow_i (1/m; 0 where the tanh is saturated)."""
    ratios[0] = 1.0
    if efficiency == 1.0:
        for i in range(flows.shape[0]):
            ratios[i + 1] = 1.0
            slopes[i] = 0.0
        return
    log_eta = math.log(efficiency)
    scale = h * smoothing
    for i in range(flows.shape[0]):
        x = flows[i] / scale
        if x > SATURATED:
            step, slope = math.exp(-log_eta), 0.0
        elif x < -SATURATED:
            step, slope = math.exp(log_eta), 0.0
        else:
            motion = math.tanh(x)
            step = math.exp(-log_eta * motion)
            slope = -log_eta * (1.0 - motion * motion) / scale
        ratios[i + 1] = ratios[i] * step
        slopes[i] = slope


@numba.njit(**KERNEL_OPTIONS)
def _drift(of, kick, h, body, inverse_old, pose):
    """The half-kicked velocity and angular momentum under gravity and ``kick`` (6,: the rope's
    force, N, and moment, N m, on the old geometry), and the drifted pose, into ``pose``
    (:data:`~crane_dynamics.model.pose.Pose`)."""
    half = 0.5 * h
    mass = body[MASS]
    for i in range(3):
        pose.velocity[i] = of[VELOCITY + i] + half * kick[i] / mass
    pose.velocity[2] -= half * body[GRAVITY]
    for i in range(3):
        pose.momentum[i] = of[MOMENTUM + i] + half * kick[3 + i]
        pose.com[i] = of[COM + i] + h * pose.velocity[i]
    for i in range(3):
        pose.spin[i] = h * (
            inverse_old[i, 0] * pose.momentum[0]
            + inverse_old[i, 1] * pose.momentum[1]
            + inverse_old[i, 2] * pose.momentum[2]
        )
    rotate_into(of[ORIENTATION : ORIENTATION + 4], pose.spin, pose.orientation)
    matrix_into(pose.orientation, pose.rotation)
    for i in range(3):
        pose.offset[i] = (
            pose.rotation[i, 0] * body[COM_OFFSET]
            + pose.rotation[i, 1] * body[COM_OFFSET + 1]
            + pose.rotation[i, 2] * body[COM_OFFSET + 2]
        )
        pose.centroid[i] = pose.com[i] - pose.offset[i]


@numba.njit(**KERNEL_OPTIONS)
def _segment_residual(model, old, old_rope, rope, rope_work, drive, beta, inverse_old, trial, pose):
    """The segment equations at ``trial.x`` = (span-0 tension, flows): fills the trial's ratios,
    slopes, kick, the drifted ``pose``, the rope at it, the segments' lengths and material and
    the residual ``l_k - u_k (1 + T_k / (E A))`` (m). Returns a tangent status."""
    body = model.body
    n = trial.ratios.shape[0]
    h = drive[DRIVE_DT]
    compliance = body[COMPLIANCE]
    of = old.fixed
    tension = trial.x[0]
    sheave_ratios(trial.x[1:], h, body[EFFICIENCY], body[SMOOTHING], trial.ratios, trial.slopes)
    for c in range(6):
        value = 0.0
        for k in range(n):
            value -= trial.ratios[k] * old_rope.span_rows[GRADIENT, k, c]
        trial.kick[c] = tension * value
    _drift(of, trial.kick, h, body, inverse_old, pose)
    status, _ = rope_at(model, pose, drive, beta, rope, rope_work)
    if status != TANGENT_OK:
        return status
    beta[:] = rope.val[BETA]
    segment_lengths(model, rope, trial.lengths)
    for k in range(n):
        material = old.spans[UNSTRETCHED, 0, k]
        if k > 0:
            material += trial.x[k]  # the flow over pulley k - 1, into this segment
        if k < n - 1:
            material -= trial.x[k + 1]  # the flow over pulley k, out of it
        trial.material[k] = material
    drum = model.drum
    for j in range(drum.shape[1]):
        k = int(drum[DRUM_SPAN, j])
        wound = rope.drum[WOUND, j] - old_rope.drum[WOUND, j]
        mean = 0.5 * (of[TENSION] * old.spans[RATIOS, 0, k] + tension * trial.ratios[k])
        trial.material[k] -= wound / (1.0 + compliance * mean)
    for k in range(n):
        trial.residual[k] = trial.lengths[k] - trial.material[k] * (
            1.0 + compliance * tension * trial.ratios[k]
        )
    return TANGENT_OK


@numba.njit(**KERNEL_OPTIONS)
def _newton_matrix(model, old, old_rope, rope, coupling, trial, diag, matrix):
    """The position stage's Newton matrix (n, n) at ``trial``: d residual_k / d x_j, the block's
    motion taken on the old geometry (``coupling`` (n, n) = (h^2 / 2) G_k M^-1 G_m) and the
    drum's part of each segment's material at the mean tension; ``diag`` (n,) is scratch."""
    body = model.body
    n = trial.ratios.shape[0]
    compliance = body[COMPLIANCE]
    of = old.fixed
    tension = trial.x[0]
    ratios = trial.ratios
    # diag_k: d residual_k / d T_k through its own segment (its material's stretch, and the
    # wound rope's mean tension); the block's motion couples every segment to every tension:
    # d residual_k / d T_m = -coupling_km + [k = m] diag_k.
    for k in range(n):
        diag[k] = -compliance * trial.material[k]
    drum = model.drum
    for j in range(drum.shape[1]):
        k = int(drum[DRUM_SPAN, j])
        wound = rope.drum[WOUND, j] - old_rope.drum[WOUND, j]
        mean = 0.5 * (of[TENSION] * old.spans[RATIOS, 0, k] + tension * ratios[k])
        grow = 1.0 + compliance * mean
        # material -= wound / grow, and d grow / d T_k = compliance / 2.
        diag[k] -= (
            (1.0 + compliance * tension * ratios[k]) * wound * 0.5 * compliance / (grow * grow)
        )
    for k in range(n):
        # The tension column: d T_m / d T_0 = r_m.
        total = diag[k] * ratios[k]
        for m in range(n):
            total -= coupling[k, m] * ratios[m]
        matrix[k, 0] = total
        # The flow columns: d T_m / d flow_i = T_0 r_m slope_i for m > i (a suffix sum); the
        # flow also moves material out of segment i and into segment i + 1.
        after = 0.0
        for i in range(n - 2, -1, -1):
            m = i + 1
            after += (diag[k] if m == k else 0.0) * ratios[m] - coupling[k, m] * ratios[m]
            column = tension * trial.slopes[i] * after
            if k == i:
                column += 1.0 + compliance * tension * ratios[k]
            elif k == i + 1:
                column -= 1.0 + compliance * tension * ratios[k]
            matrix[k, 1 + i] = column


@numba.njit(**KERNEL_OPTIONS)
def _worst(values):
    worst = 0.0
    for i in range(values.shape[0]):
        value = abs(values[i])
        if not value <= worst:  # NaN propagates as the worst
            worst = value
    return worst


@numba.njit(**KERNEL_OPTIONS)
def _copy_trial(source, target):
    for k in range(source.x.shape[0]):
        target.x[k] = source.x[k]
        target.ratios[k] = source.ratios[k]
        target.slopes[k] = source.slopes[k]
        target.lengths[k] = source.lengths[k]
        target.material[k] = source.material[k]
        target.residual[k] = source.residual[k]
    for c in range(6):
        target.kick[c] = source.kick[c]


@numba.njit(**KERNEL_OPTIONS)
def elastic_stages(model, old, old_rope, new, rope, rope_work, drive, beta, work):
    """The position and velocity stages of an elastic rope's step (module docstring), from the
    ``old`` state and rope views into the ``new`` ones; ``drive`` (DRIVE_SIZE,) is the step's
    drive, ``beta`` (2, n) the tangent angles' prediction (overwritten), ``work``
    (:func:`elastic_work_size`) the scratch. Writes the pose, velocities, tensions, flows,
    pulley motion, stretch and energies of ``new``; returns (ELASTIC_* status, iterations or
    -1, the worst residual)."""
    body = model.body
    of, nf = old.fixed, new.fixed
    n = rope.val.shape[2]
    p = n - 1
    h = drive[DRIVE_DT]
    half = 0.5 * h
    mass = body[MASS]
    compliance = body[COMPLIANCE]
    coupling, at = take(work, 0, (n, n))
    matrix, at = take(work, at, (n, n))
    mobility, at = take(work, at, (n, 6))
    trial, at = _trial(work, at, n)
    best, at = _trial(work, at, n)
    step, at = take(work, at, (n,))
    rhs, at = take(work, at, (n,))
    diag, at = take(work, at, (n,))
    pose, at = pose_views(work, at)
    rotation_old, at = take(work, at, (3, 3))
    inverse_old, at = take(work, at, (3, 3))
    inverse_new, at = take(work, at, (3, 3))
    force, at = take(work, at, (6,))
    xi, at = take(work, at, (XI,))

    matrix_into(of[ORIENTATION : ORIENTATION + 4], rotation_old)
    world_tensor(rotation_old, body, INERTIA_INVERSE, inverse_old)
    # The block's mobility under each span's tension on the old geometry, and the coupling of
    # the segments it makes: (h^2 / 2) G_k . M^-1 G_m.
    for m in range(n):
        for c in range(3):
            mobility[m, c] = old_rope.span_rows[GRADIENT, m, c] / mass
        for r in range(3):
            value = 0.0
            for c in range(3):
                value += inverse_old[r, c] * old_rope.span_rows[GRADIENT, m, 3 + c]
            mobility[m, 3 + r] = value
    for k in range(n):
        for m in range(n):
            value = 0.0
            for c in range(6):
                value += old_rope.span_rows[GRADIENT, k, c] * mobility[m, c]
            coupling[k, m] = half * h * value

    # Position stage: from last step's tension and flows.
    best.x[0] = of[TENSION]
    for i in range(p):
        best.x[1 + i] = old.pulleys[PULLEY_FLOW, i] * h
    status = _segment_residual(
        model, old, old_rope, rope, rope_work, drive, beta, inverse_old, best, pose
    )
    if status != TANGENT_OK:
        return ELASTIC_TANGENT_FAILED, -1, float(status)
    norm = _worst(best.residual)
    iterations = 0
    polished = False
    while not (polished and norm < ELASTIC_TOLERANCE):
        if iterations == MAX_ELASTIC_ITERATIONS:
            return ELASTIC_NOT_CONVERGED, iterations, norm
        # One Newton step past the tolerance takes the residual to rounding (quadratic
        # convergence): a picometre of a stiff rope's segment is still 3e-4 N (E A 1e10).
        polished = norm < ELASTIC_TOLERANCE
        iterations += 1
        _newton_matrix(model, old, old_rope, rope, coupling, best, diag, matrix)
        for k in range(n):
            rhs[k] = -best.residual[k]
        if not solve_dense(matrix, rhs, step):
            return ELASTIC_SINGULAR, iterations, norm
        scale = 1.0
        trial_norm = math.inf
        for _ in range(MAX_HALVINGS):
            for k in range(n):
                trial.x[k] = best.x[k] + scale * step[k]
            status = _segment_residual(
                model, old, old_rope, rope, rope_work, drive, beta, inverse_old, trial, pose
            )
            if status != TANGENT_OK:
                return ELASTIC_TANGENT_FAILED, iterations, float(status)
            trial_norm = _worst(trial.residual)
            # Near the root rounding, not overshoot, decides which norm is smaller.
            if trial_norm <= norm or trial_norm < ELASTIC_TOLERANCE:
                break
            scale *= 0.5
        _copy_trial(trial, best)
        norm = trial_norm
    # The rope and ``pose`` hold the last trial evaluated: the one accepted (or the start).
    add_rates(model, rope, pose.com, rope_work)

    # Velocity stage: the tensions are the stretch's; the second half kick on the new geometry.
    tension = best.x[0]
    ratios = new.spans[RATIOS, 0]
    for k in range(n):
        ratios[k] = best.ratios[k]
    block_force(rope, ratios, force)
    world_tensor(pose.rotation, body, INERTIA_INVERSE, inverse_new)
    for i in range(3):
        xi[i] = pose.velocity[i] + half * tension * force[i] / mass
    xi[2] -= half * body[GRAVITY]
    momentum = rhs[:3]
    for i in range(3):
        momentum[i] = pose.momentum[i] + half * tension * force[3 + i]
    for i in range(3):
        xi[3 + i] = (
            inverse_new[i, 0] * momentum[0]
            + inverse_new[i, 1] * momentum[1]
            + inverse_new[i, 2] * momentum[2]
        )
    xi[6] = drive[DRIVE_DRUM_SPEED]

    # Commit the block, the rope's material and the pulleys.
    for i in range(3):
        nf[COM + i] = pose.com[i]
        nf[VELOCITY + i] = xi[i]
        nf[MOMENTUM + i] = momentum[i]
    for i in range(4):
        nf[ORIENTATION + i] = pose.orientation[i]
    for c in range(XI):
        nf[XI_NOW + c] = xi[c]
    for c in range(6):
        nf[WRENCH + c] = force[c]
    stretch = 0.0
    for k in range(n):
        new.spans[UNSTRETCHED, 0, k] = best.material[k]
        stretch += best.lengths[k] - best.material[k]
    loss = 0.0
    pulley = model.pulley
    for i in range(p):
        flow = best.x[1 + i]
        low, high = tension * ratios[i], tension * ratios[i + 1]
        stretched = 1.0 + 0.5 * compliance * (low + high)
        loss += (high - low) * stretched * flow
        new.pulleys[PULLEY_FLOW, i] = flow / h
        # The pulley turns with the rope on it (no slip): the stretched rope's speed.
        speed = pulley[PULLEY_SENSE, i] * flow / h * stretched / pulley[PULLEY_RADIUS, i]
        new.pulleys[PULLEY_ANGLE, i] = old.pulleys[PULLEY_ANGLE, i] + half * (
            old.pulleys[PULLEY_SPEED, i] + speed
        )
        new.pulleys[PULLEY_SPEED, i] = speed
    wound_now = 0.0
    wound_material = 0.0
    wound_energy = 0.0
    drum = model.drum
    for j in range(drum.shape[1]):
        k = int(drum[DRUM_SPAN, j])
        wound = rope.drum[WOUND, j] - old_rope.drum[WOUND, j]
        mean = 0.5 * (of[TENSION] * old.spans[RATIOS, 0, k] + tension * ratios[k])
        material = wound / (1.0 + compliance * mean)
        wound_material += material
        wound_energy += 0.5 * compliance * mean * mean * material
        wound_now += rope.drum[WOUND, j]
    nf[WOUND_NOW] = wound_now
    nf[WOUND_MATERIAL] = of[WOUND_MATERIAL] + wound_material
    nf[WOUND_ENERGY] = of[WOUND_ENERGY] + wound_energy
    # The whole rope's stretch: the free segments' and the wound rope's (its geometric length
    # less its unstretched one since the reset).
    nf[STRETCH] = stretch + wound_now - nf[WOUND_MATERIAL]
    nf[TENSION] = tension

    # Energies: the drum's and the travel's work by the rule the inextensible step uses (both
    # half kicks carry the step-end tension), the sheaves' loss from the segments' balance.
    torque = drum_torque(rope, ratios)
    drum_power = tension * torque * xi[6]
    nf[DRUM_TORQUE] = torque
    nf[DRUM_WORK] = of[DRUM_WORK] + half * (tension * of[DRUM_TORQUE] * of[XI_NOW + 6] + drum_power)
    nf[DRUM_POWER] = drum_power
    nf[FRICTION_LOSS] = of[FRICTION_LOSS] + loss
    nf[FRICTION_POWER] = loss / h
    # The trolley's motion now as a block velocity (dynamics.frame_motion): its x, y and yaw.
    cos, sin = math.cos(drive[DRIVE_BRIDGE]), math.sin(drive[DRIVE_BRIDGE])
    trolley_speed, bridge_speed = drive[DRIVE_TROLLEY_SPEED], drive[DRIVE_BRIDGE_SPEED]
    frame_x = trolley_speed * cos - bridge_speed * pose.com[1]
    frame_y = trolley_speed * sin + bridge_speed * pose.com[0]
    travel_power = tension * (force[0] * frame_x + force[1] * frame_y + force[5] * bridge_speed)
    old_travel_rate = 0.0
    for c in range(6):
        old_travel_rate += of[WRENCH + c] * drive[DRIVE_FRAME_OLD + c]
    nf[TRAVEL_WORK] = of[TRAVEL_WORK] + half * (tension * old_travel_rate + travel_power)
    nf[TRAVEL_POWER] = travel_power
    return ELASTIC_OK, iterations, norm
