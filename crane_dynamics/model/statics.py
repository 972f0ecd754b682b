"""Static equilibrium of the hook block (paper Section 2, Eq. 5-6 without the inertia terms).

Unknowns: the block's centre of mass (3), a rotation vector applied to a base orientation (3)
and the span-0 tension; with a prescribed hook height, the drum angle too. Equations: force and
moment balance about the centre of mass (6, relative to the weight), the rope length (1), and
the hook height (1).

Which side of each sheave is tight depends on where the rope moves, so an equilibrium is
quasi-static: the friction ratios are those of a vertical hoist at ``drum_speed`` (or
``hoist_speed``); zero speed means holding, where every friction step is zero.

The kernel is a damped Newton: a forward-difference Jacobian of the exact residual, kept as
the pseudo-inverse of its weight-scaled form (a neutral direction, e.g. pitch with the centre
of mass on the axles, gets no step rather than an amplified one) and reused as a chord while it
contracts, a cap on the pose step and a backtracking line search. It never divides by a step;
a solve that stalls returns its residual. Tracking after each step
(:func:`track_equilibrium`) predicts the next equilibrium from the last ones solved (a
quadratic through three, or a cubic through four, in the drum angle; a quadratic in time
while every input lies on one, as in a ramp or a steady travel; a secant through two), so
that one evaluation of the residual usually confirms it; a prediction whose error bound
(Lagrange's remainder with the derivative the last solve measured) is below a quarter of the
tolerance is shown without any evaluation. Guesses from anywhere (the plumb pose under the
reeving) and continuation are the simulator's (:mod:`crane_dynamics.model.simulator`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from crane_dynamics.model.jit_cache import KERNEL_OPTIONS
from crane_dynamics.model.body import matrix_into, rotate_into, turn_between
from crane_dynamics.model.compiled import evaluate_rope_views
from crane_dynamics.model.layout import (
    BETA,
    CARRIER_BRIDGE,
    CARRIER_FIELD,
    CARRIER_MATERIAL,
    CARRIER_SIZE,
    CARRIER_WOUND,
    UNSTRETCHED,
    LENGTH_REF,
    WOUND,
    WOUND_NOW,
    CARRIER_TROLLEY,
    COM_OFFSET,
    COMPLIANCE,
    EFFICIENCY,
    FIXED_SIZE,
    GRAVITY,
    STATIC_BRIDGE,
    STATIC_DRUM_SPEED,
    STATIC_TROLLEY,
    MASS,
    OLDER_COM,
    OLDER_DRUM_ANGLE,
    OLDER_ORIENTATION,
    PREVIOUS_COM,
    PREVIOUS_DRUM_ANGLE,
    STATIC_RUN,
    STATIC_THIRD,
    PREVIOUS_BETA,
    PREVIOUS_ORIENTATION,
    PREVIOUS_TENSION,
    PREVIOUS_VALID,
    SHOWN_COM,
    SHOWN_ORIENTATION,
    STATIC_CURVATURE,
    RESIDUAL,
    SMOOTHING,
    STATE_SPAN_VALUES,
    STATIC_BETA,
    STATIC_COM,
    STATIC_DRUM_ANGLE,
    STATIC_INVERSE,
    STATIC_INVERSE_VALID,
    STATIC_ORIENTATION,
    STATIC_TENSION,
    STATIC_VALID,
    XI,
    model_views,
    CLOCK_DRUM_ANGLE,
    CLOCK_TIME,
    OLDER_BRIDGE,
    OLDER_DRUM_SPEED,
    OLDER_TIME,
    OLDER_TROLLEY,
    OLDER_VALID,
    PREVIOUS_BRIDGE,
    PREVIOUS_DRUM_SPEED,
    PREVIOUS_TIME,
    PREVIOUS_TROLLEY,
    STATIC_CLOCK,
    STATIC_TIME,
    T,
    OLDEST_BRIDGE,
    OLDEST_COM,
    OLDEST_DRUM_ANGLE,
    OLDEST_DRUM_SPEED,
    OLDEST_ORIENTATION,
    OLDEST_TIME,
    OLDEST_TROLLEY,
    OLDEST_VALID,
    STATIC_FOURTH,
    rope_size,
    rope_views,
    rope_work_size,
    take,
)
from crane_dynamics.model.tangents import TANGENT_OK
from crane_dynamics.model.tension import block_force, elastic_stretch, tension_ratios

FORCE_TOLERANCE = 1e-9  # relative to the weight
STALLED_FORCE_TOLERANCE = 1e-6  # accepted when Newton can no longer reduce it (neutral modes)
POSITION_TOLERANCE = 1e-9  # m and rad, on the Newton step
MAX_ITERATIONS = 60
MAX_POSE_STEP = 0.05  # m and rad: larger Newton steps are shortened to this
DIFFERENCE_STEP = 1e-7  # m and rad (and of the weight, for the tension)
MAX_BETA_EXTRAPOLATION = 0.5  # rad between two tracked equilibria: beyond, a tangent angle is
# not extrapolated (a jump of a turn is not a motion)
EXTRAPOLATED_SHARE = 0.25  # of the position tolerance: the largest predicted error shown
MAX_REACH = 4.0  # a prediction reaches at most 4 times the spacing of its points
POINT_ACCURACY = 0.1  # the tracked points are solved to a tenth of the tolerance: a
# prediction multiplies their errors by its weights
MAX_QUADRATIC_REACH = 2.0  # the quadratic's at most twice (there its weights, which multiply
# the solved points' own errors, sum to 17 for equal spacings)
MAX_CUBIC_REACH = 1.5  # the cubic's at most 1.5 times (its weights sum to 29 there)
INPUT_CURVE_TOLERANCE = 1e-12  # relative: an input this close to its line or quadratic in
# time is on it. The drum angle is a sum of steps and carries
# their rounding (~1e-14 of it); 1e-12 of it moves the hook by
# some 1e-11 m, a hundredth of the tolerance.
PINV_RCOND = 1e-5  # singular values below this fraction of the largest are
# neutral directions (no step), not noise to amplify

STATIC_OK = 0
STATIC_NOT_CONVERGED = 1
STATIC_TANGENT_FAILED = 2
STATIC_NOT_FINITE = 3
STATIC_WORK_TOO_SMALL = 4  # the caller's work buffer is shorter than solve_work_size


# The solver's scratch is cut from a work buffer its caller owns (the simulator's, which the
# step shares), as the step's is (:func:`crane_dynamics.model.layout.take`): tracking runs
# every step, and its allocations cost as much as a tenth of an evaluation. Each function's
# own vectors come first, then its callee's work.


@numba.njit(**KERNEL_OPTIONS)
def residual_work_size(n):
    """:func:`static_residual`'s scratch: the pose, the block force, one rope evaluation's."""
    return 3 + 4 + 9 + 3 + 6 + rope_work_size(n)


@numba.njit(**KERNEL_OPTIONS)
def solve_work_size(n, d):
    """:func:`solve_equilibrium`'s scratch: its vectors, the trial rope, the residual's."""
    return 6 * 8 + n + XI + 2 * n + rope_size(n, d) + residual_work_size(n)


@numba.njit(**KERNEL_OPTIONS)
def track_work_size(n, d):
    """:func:`track_equilibrium`'s scratch: its vectors, the rope it solves, the solve's."""
    return (
        6
        + 3
        + 3
        + 4
        + 4
        + 8
        + 2 * n
        + 6
        + rope_size(n, d)
        + n
        + XI
        + 8
        + CARRIER_SIZE
        + 3
        + 4
        + 3
        + 3
        + 4
        + 3
        + 4
        + 6
        + solve_work_size(n, d)
    )


@numba.njit(**KERNEL_OPTIONS)
def static_residual(
    model,
    base_com,
    base_orientation,
    y,
    height_mode,
    drum_angle,
    hook_height,
    drum_speed,
    hoist_speed,
    carrier,
    beta_guess,
    rope,
    ratios,
    xi,
    residual,
    work,
):
    """The equilibrium residual at unknowns ``y`` into ``residual``; returns the tangent status.

    ``carrier`` (CARRIER_SIZE,) is the trolley's pose and the field the block hangs in (gravity
    minus the trolley's acceleration: a uniform field acting at the centre of mass). Leaves the
    rope at that pose (with rates about the centre of mass) in ``rope``, its quasi-static
    friction ratios in ``ratios`` and generalised velocity (relative to the trolley) in ``xi``.
    ``work`` is its scratch (:func:`residual_work_size`).
    """
    body = model.body
    n = model.end_val.shape[2]
    com, at = take(work, 0, (3,))
    orientation, at = take(work, at, (4,))
    rotation, at = take(work, at, (3, 3))
    centroid, at = take(work, at, (3,))
    force, at = take(work, at, (6,))
    rope_work, _ = take(work, at, (rope_work_size(n),))
    for i in range(3):
        com[i] = base_com[i] + y[i]
    rotate_into(base_orientation, y[3:6], orientation)
    matrix_into(orientation, rotation)
    angle = y[7] if height_mode else drum_angle
    for i in range(3):
        centroid[i] = com[i] - (
            rotation[i, 0] * body[COM_OFFSET]
            + rotation[i, 1] * body[COM_OFFSET + 1]
            + rotation[i, 2] * body[COM_OFFSET + 2]
        )
    status, _ = evaluate_rope_views(
        model,
        rotation,
        centroid,
        angle,
        carrier[CARRIER_BRIDGE],
        carrier[CARRIER_TROLLEY],
        beta_guess,
        com,
        True,
        rope,
        rope_work,
    )
    if status != TANGENT_OK:
        return status
    jac = rope.totals
    for c in range(XI):
        xi[c] = 0.0
    if height_mode:
        xi[2] = hoist_speed
        xi[6] = -jac[2] * hoist_speed / jac[6]
    else:
        xi[6] = drum_speed
        xi[2] = -jac[6] * drum_speed / jac[2]
    tension_ratios(rope, xi, body[EFFICIENCY], body[SMOOTHING], ratios)
    block_force(rope, ratios, force)
    weight = body[MASS] * body[GRAVITY]
    for c in range(6):
        residual[c] = y[6] * force[c] / weight
    for c in range(3):
        residual[c] += carrier[CARRIER_FIELD + c] / body[GRAVITY]
    # An elastic rope holds its unstretched length: the free rope's stretch off the geometry's.
    stretch = elastic_stretch(model, rope, ratios, y[6], body[COMPLIANCE])
    residual[6] = rope.totals[RESIDUAL] - stretch
    if stretch != 0.0 and carrier[CARRIER_MATERIAL] > 0.0:
        # From a state of the elastic rope: the free rope is the state's unstretched length
        # less what the drum winds on from its pose at this tension (docs/model.md).
        wound = 0.0
        for j in range(rope.drum.shape[1]):
            wound += rope.drum[WOUND, j]
        free = rope.totals[RESIDUAL] + body[LENGTH_REF] - wound
        wound_on = (wound - carrier[CARRIER_WOUND]) / (1.0 + body[COMPLIANCE] * y[6])
        residual[6] = free - stretch + wound_on - carrier[CARRIER_MATERIAL]
    if height_mode:
        residual[7] = centroid[2] - hook_height
    return TANGENT_OK


@numba.njit(**KERNEL_OPTIONS)
def _difference_jacobian(
    model,
    base_com,
    base_orientation,
    y,
    height_mode,
    drum_angle,
    hook_height,
    drum_speed,
    hoist_speed,
    carrier,
    beta,
    residual,
    weight,
    scratch,
    jacobian,
    work,
):
    size = y.shape[0]
    n = model.end_val.shape[2]
    ratios = np.empty(n)
    xi = np.empty(XI)
    shifted_residual = np.empty(size)
    for i in range(size):
        step = DIFFERENCE_STEP * (max(abs(y[6]), weight) if i == 6 else 1.0)
        shifted = y.copy()
        shifted[i] += step
        status = static_residual(
            model,
            base_com,
            base_orientation,
            shifted,
            height_mode,
            drum_angle,
            hook_height,
            drum_speed,
            hoist_speed,
            carrier,
            beta,
            scratch,
            ratios,
            xi,
            shifted_residual,
            work,
        )
        if status != TANGENT_OK:
            return False
        for r in range(size):
            jacobian[r, i] = (shifted_residual[r] - residual[r]) / step
    return True


@numba.njit(**KERNEL_OPTIONS)
def _max_abs(values):
    worst = 0.0
    for v in values:
        if abs(v) > worst or not math.isfinite(v):
            worst = abs(v) if math.isfinite(v) else math.inf
    return worst


@numba.njit(**KERNEL_OPTIONS)
def _refresh_inverse(
    model,
    base_com,
    base_orientation,
    y,
    height_mode,
    drum_angle,
    hook_height,
    drum_speed,
    hoist_speed,
    carrier,
    beta,
    residual,
    weight,
    scale,
    inverse,
    work,
):
    """A fresh forward-difference Jacobian at y, stored as the pseudo-inverse of its
    column-scaled form (a neutral direction gets no step rather than an amplified one); its
    own arrays are allocated (it runs when the chord stops contracting), ``work`` is the
    residual's."""
    size = y.shape[0]
    jacobian = np.empty((size, size))
    n = model.end_val.shape[2]
    scratch = rope_views(np.empty(rope_size(n, model.drum.shape[1])), n, model.drum.shape[1])
    if not _difference_jacobian(
        model,
        base_com,
        base_orientation,
        y,
        height_mode,
        drum_angle,
        hook_height,
        drum_speed,
        hoist_speed,
        carrier,
        beta,
        residual,
        weight,
        scratch,
        jacobian,
        work,
    ):
        return False
    for r in range(size):
        for c in range(size):
            jacobian[r, c] *= scale[c]
    if not np.all(np.isfinite(jacobian)):
        return False
    inverse[:size, :size] = np.linalg.pinv(jacobian, PINV_RCOND)
    return True


@numba.njit(**KERNEL_OPTIONS)
def solve_equilibrium(
    fm,
    n,
    d,
    base_com,
    base_orientation,
    y0,
    beta,
    height_mode,
    drum_angle,
    hook_height,
    drum_speed,
    hoist_speed,
    carrier,
    position_tolerance,
    force_tolerance,
    inverse,
    inverse_valid,
    rope_buffer,
    ratios,
    xi,
    solution,
    work,
):
    """Newton from ``y0`` about the base pose; see the module docstring.

    ``y0`` (8,) is the start: offset of the centre of mass from ``base_com``, rotation vector
    applied to ``base_orientation``, span-0 tension and (with a hook height) the drum angle.
    ``inverse`` (8, 8) is the pseudo-inverse of the scaled Jacobian: used if
    ``inverse_valid`` (a chord from a nearby equilibrium), rebuilt when it stops contracting.
    Converged when the Newton step at the last evaluated point is below the position
    tolerance and its residual below the force tolerance; that point plus that step is
    returned in ``solution``, with the rope, ratios and xi at the point. ``work`` is its
    scratch (:func:`solve_work_size`). Returns (status, iterations, worst residual, inverse
    valid).
    """
    if work.shape[0] < solve_work_size(n, d):
        return STATIC_WORK_TOO_SMALL, 0, math.inf, inverse_valid
    model = model_views(fm, n, d, borrow=True)
    weight = model.body[MASS] * model.body[GRAVITY]
    size = 8 if height_mode else 7
    y, at = take(work, 0, (size,))
    residual, at = take(work, at, (size,))
    trial, at = take(work, at, (size,))
    trial_residual, at = take(work, at, (size,))
    scale, at = take(work, at, (size,))
    scaled, at = take(work, at, (size,))
    at += 6 * (8 - size)  # the six are sized for eight unknowns (a hook height too)
    trial_ratios, at = take(work, at, (n,))
    trial_xi, at = take(work, at, (XI,))
    beta_now, at = take(work, at, (2, n))
    trial_buffer, at = take(work, at, (rope_size(n, d),))
    residual_work, _ = take(work, at, (residual_work_size(n),))
    for c in range(size):
        y[c] = y0[c]
    beta_now[:] = beta
    rope = rope_views(rope_buffer, n, d, borrow=True)  # the caller's buffers
    trial_rope = rope_views(trial_buffer, n, d, borrow=True)
    status = static_residual(
        model,
        base_com,
        base_orientation,
        y,
        height_mode,
        drum_angle,
        hook_height,
        drum_speed,
        hoist_speed,
        carrier,
        beta_now,
        rope,
        ratios,
        xi,
        residual,
        residual_work,
    )
    if status != TANGENT_OK:
        return STATIC_TANGENT_FAILED, 0, math.inf, inverse_valid
    beta_now[:] = rope.val[BETA]
    for c in range(size):
        scale[c] = 1.0
    scale[6] = weight
    fresh = False
    if not inverse_valid:
        if not _refresh_inverse(
            model,
            base_com,
            base_orientation,
            y,
            height_mode,
            drum_angle,
            hook_height,
            drum_speed,
            hoist_speed,
            carrier,
            beta_now,
            residual,
            weight,
            scale,
            inverse,
            residual_work,
        ):
            return STATIC_NOT_FINITE, 0, _max_abs(residual), False
        fresh = True
    worst = _max_abs(residual)
    previous_step = math.inf
    for iteration in range(1, MAX_ITERATIONS + 1):
        for r in range(size):
            value = 0.0
            for c in range(size):
                value -= inverse[r, c] * residual[c]
            scaled[r] = value
        step_size = _max_abs(scaled)
        if step_size < position_tolerance and (
            worst < force_tolerance
            or (worst < STALLED_FORCE_TOLERANCE and step_size < 1e-3 * position_tolerance)
        ):
            # Converged: the root is within one (negligible) Newton step of y; take that step
            # too, which leaves the chord's error on it (the rope is the one at y).
            for c in range(size):
                solution[c] = y[c] + scaled[c] * scale[c]
            return STATIC_OK, iteration, worst, True
        if step_size > 0.5 * previous_step and not fresh:
            # The chord has stopped contracting: rebuild it here.
            if not _refresh_inverse(
                model,
                base_com,
                base_orientation,
                y,
                height_mode,
                drum_angle,
                hook_height,
                drum_speed,
                hoist_speed,
                carrier,
                beta_now,
                residual,
                weight,
                scale,
                inverse,
                residual_work,
            ):
                return STATIC_NOT_FINITE, iteration, worst, False
            fresh = True
            previous_step = math.inf
            continue
        largest = _max_abs(scaled[:6])
        if largest > MAX_POSE_STEP:
            for c in range(size):
                scaled[c] *= MAX_POSE_STEP / largest
        # Backtrack until the residual falls (or the step is negligible).
        accepted = False
        factor = 1.0
        for _ in range(12):
            for c in range(size):
                trial[c] = y[c] + factor * scaled[c] * scale[c]
            status = static_residual(
                model,
                base_com,
                base_orientation,
                trial,
                height_mode,
                drum_angle,
                hook_height,
                drum_speed,
                hoist_speed,
                carrier,
                beta_now,
                trial_rope,
                trial_ratios,
                trial_xi,
                trial_residual,
                residual_work,
            )
            if status == TANGENT_OK:
                trial_worst = _max_abs(trial_residual)
                if trial_worst < worst or trial_worst < force_tolerance:
                    accepted = True
                    break
            factor *= 0.5
        if not accepted:
            if not fresh:
                # A chord taken elsewhere may point the wrong way: rebuild it here.
                if not _refresh_inverse(
                    model,
                    base_com,
                    base_orientation,
                    y,
                    height_mode,
                    drum_angle,
                    hook_height,
                    drum_speed,
                    hoist_speed,
                    carrier,
                    beta_now,
                    residual,
                    weight,
                    scale,
                    inverse,
                    residual_work,
                ):
                    return STATIC_NOT_FINITE, iteration, worst, False
                fresh = True
                previous_step = math.inf
                continue
            return STATIC_NOT_CONVERGED, iteration, worst, True
        y[:] = trial
        residual[:] = trial_residual
        rope_buffer[:] = trial_buffer
        ratios[:] = trial_ratios
        xi[:] = trial_xi
        beta_now[:] = rope.val[BETA]
        worst = _max_abs(residual)
        previous_step = factor * step_size
        fresh = False  # the Jacobian was taken at another point now
    return STATIC_NOT_CONVERGED, MAX_ITERATIONS, worst, True


@numba.njit(**KERNEL_OPTIONS)
def carry(point, bridge_from, trolley_from, bridge_to, trolley_to, out):
    """``point`` (world) carried with the trolley from one pose of it to another, into out."""
    c, s = math.cos(bridge_from), math.sin(bridge_from)
    x = c * point[0] + s * point[1] - trolley_from
    y = -s * point[0] + c * point[1]
    c, s = math.cos(bridge_to), math.sin(bridge_to)
    out[0] = c * (x + trolley_to) - s * y
    out[1] = s * (x + trolley_to) + c * y
    out[2] = point[2]


@numba.njit(**KERNEL_OPTIONS)
def turn_about_z(orientation, angle, turn):
    """The orientation turned by ``angle`` about the world z axis, in place (``turn`` (3,) is
    scratch for the rotation vector)."""
    turn[0] = 0.0
    turn[1] = 0.0
    turn[2] = angle
    rotate_into(orientation, turn, orientation)


@numba.njit(**KERNEL_OPTIONS)
def track_equilibrium(
    fm,
    n,
    d,
    state_buffer,
    drum_angle,
    drum_speed,
    bridge_angle,
    trolley_position,
    position_tolerance,
    force_tolerance,
    work,
):
    """The equilibrium at ``drum_angle`` (the trolley where it is now, gravity the only field)
    from the ones tracked before it, carried with the trolley: a cubic predictor through the
    last four solved (in the drum angle), a quadratic through three or a secant through two,
    along the curve the equilibrium follows (:func:`_clock`: in the drum angle while the other
    inputs hold, in time while every input lies on a polynomial in time, as in a ramp);
    chord Jacobian. Usually one evaluation, or none where a prediction's remainder is bounded
    below a quarter of ``position_tolerance``. A solved point is converged to POINT_ACCURACY of
    it, since the predictions made from it multiply its error. Updates the state's tracked
    equilibrium; returns (status, iterations). STATIC_NOT_CONVERGED leaves it invalid, and the
    simulator then solves from the plumb guess. ``work`` is its scratch
    (:func:`track_work_size`: the caller checks its size)."""
    fixed = state_buffer
    step, at = take(work, 0, (6,))
    base_com, at = take(work, at, (3,))
    previous_com, at = take(work, at, (3,))
    base_orientation, at = take(work, at, (4,))
    previous_orientation, at = take(work, at, (4,))
    y0, at = take(work, at, (8,))
    beta, at = take(work, at, (2, n))
    secant, at = take(work, at, (6,))
    rope_buffer, at = take(work, at, (rope_size(n, d),))
    ratios, at = take(work, at, (n,))
    xi, at = take(work, at, (XI,))
    solution, at = take(work, at, (8,))
    carrier, at = take(work, at, (CARRIER_SIZE,))
    shown_com, at = take(work, at, (3,))
    orientation, at = take(work, at, (4,))
    turn_vector, at = take(work, at, (3,))
    older_com, at = take(work, at, (3,))
    older_orientation, at = take(work, at, (4,))
    oldest_com, at = take(work, at, (3,))
    oldest_orientation, at = take(work, at, (4,))
    quadratic_start, at = take(work, at, (6,))
    solve_work, _ = take(work, at, (solve_work_size(n, d),))
    if fixed[STATIC_VALID] < 0.5:
        return STATIC_NOT_CONVERGED, 0
    if (
        drum_angle == fixed[STATIC_DRUM_ANGLE]
        and drum_speed == fixed[STATIC_DRUM_SPEED]
        and bridge_angle == fixed[STATIC_BRIDGE]
        and trolley_position == fixed[STATIC_TROLLEY]
    ):
        _show(
            fixed,
            fixed[STATIC_COM : STATIC_COM + 3],
            fixed[STATIC_ORIENTATION : STATIC_ORIENTATION + 4],
        )
        return STATIC_OK, 0  # the same inputs: the same (converged) equilibrium
    # Along its clock the equilibrium is a smooth curve, and a polynomial predictor's error
    # through k points is the k-th derivative over k! times the product of (s - s_i) over its
    # points (Lagrange's remainder): the secant's, the quadratic's, the cubic's. With the
    # derivatives the last solve measured in the same clock, a prediction whose error is a
    # quarter of the tolerance is shown as it is, without evaluating the rope (docs/model.md,
    # "Tracking").
    clock, points = _clock(fixed, drum_angle, drum_speed, bridge_angle, trolley_position)
    if clock == CLOCK_TIME:
        s, s_last = fixed[T], fixed[STATIC_TIME]
        s_previous, s_older = fixed[PREVIOUS_TIME], fixed[OLDER_TIME]
        s_oldest = fixed[OLDEST_TIME]
    else:
        s, s_last = drum_angle, fixed[STATIC_DRUM_ANGLE]
        s_previous, s_older = fixed[PREVIOUS_DRUM_ANGLE], fixed[OLDER_DRUM_ANGLE]
        s_oldest = fixed[OLDEST_DRUM_ANGLE]
    measured = fixed[STATIC_CLOCK] == clock  # the remainders' coefficients are in s
    reach = abs(s - s_last) * abs(s - s_previous)
    reach3 = reach * abs(s - s_older)
    reach4 = reach3 * abs(s - s_oldest)
    near = abs(s - s_last)
    spacing = abs(s_last - s_previous)
    budget = EXTRAPOLATED_SHARE * position_tolerance
    last_com = fixed[STATIC_COM : STATIC_COM + 3]
    last_orientation = fixed[STATIC_ORIENTATION : STATIC_ORIENTATION + 4]
    shown = 0  # the points of the prediction shown (0: solve)
    if (
        measured
        and points >= 4
        and near <= MAX_CUBIC_REACH * spacing
        and fixed[STATIC_FOURTH] * reach4 <= budget
    ):
        shown = 4
    elif (
        measured
        and points >= 3
        and near <= MAX_QUADRATIC_REACH * spacing
        and fixed[STATIC_THIRD] * reach3 <= budget
    ):
        shown = 3
    elif (
        measured
        and points >= 2
        and near <= MAX_REACH * spacing
        and fixed[STATIC_CURVATURE] * reach <= budget
    ):
        shown = 2
    turn = bridge_angle - fixed[STATIC_BRIDGE]
    moved = turn != 0.0 or trolley_position != fixed[STATIC_TROLLEY]
    if shown > 0:
        # The tracked points are kept in the trolley's frame at the last solve: the prediction
        # is made there, then carried to where the trolley is now.
        _polynomial(
            shown,
            s,
            s_last,
            s_previous,
            s_older,
            s_oldest,
            last_com,
            fixed[PREVIOUS_COM : PREVIOUS_COM + 3],
            fixed[OLDER_COM : OLDER_COM + 3],
            fixed[OLDEST_COM : OLDEST_COM + 3],
            last_orientation,
            fixed[PREVIOUS_ORIENTATION : PREVIOUS_ORIENTATION + 4],
            fixed[OLDER_ORIENTATION : OLDER_ORIENTATION + 4],
            fixed[OLDEST_ORIENTATION : OLDEST_ORIENTATION + 4],
            step,
        )
        for i in range(3):
            base_com[i] = last_com[i] + step[i]
        rotate_into(last_orientation, step[3:], orientation)
        if moved:
            carry(
                base_com,
                fixed[STATIC_BRIDGE],
                fixed[STATIC_TROLLEY],
                bridge_angle,
                trolley_position,
                shown_com,
            )
            turn_about_z(orientation, turn, turn_vector)
            _show(fixed, shown_com, orientation)
        else:
            _show(fixed, base_com, orientation)
        return STATIC_OK, 0
    spans = state_buffer[FIXED_SIZE : FIXED_SIZE + STATE_SPAN_VALUES * 2 * n].reshape(
        (STATE_SPAN_VALUES, 2, n)
    )
    _carried(
        fixed,
        STATIC_COM,
        STATIC_ORIENTATION,
        bridge_angle,
        trolley_position,
        base_com,
        base_orientation,
        turn_vector,
    )
    if fixed[PREVIOUS_VALID] > 0.5:  # (an invalid point's orientation may be zeros)
        _carried(
            fixed,
            PREVIOUS_COM,
            PREVIOUS_ORIENTATION,
            bridge_angle,
            trolley_position,
            previous_com,
            previous_orientation,
            turn_vector,
        )
    if fixed[OLDER_VALID] > 0.5:
        _carried(
            fixed,
            OLDER_COM,
            OLDER_ORIENTATION,
            bridge_angle,
            trolley_position,
            older_com,
            older_orientation,
            turn_vector,
        )
    if fixed[OLDEST_VALID] > 0.5:
        _carried(
            fixed,
            OLDEST_COM,
            OLDEST_ORIENTATION,
            bridge_angle,
            trolley_position,
            oldest_com,
            oldest_orientation,
            turn_vector,
        )
    for i in range(8):
        y0[i] = 0.0
    y0[6] = fixed[STATIC_TENSION]
    beta[:] = spans[STATIC_BETA]
    for i in range(6):
        secant[i] = 0.0
        quadratic_start[i] = 0.0
    two = fixed[PREVIOUS_VALID] > 0.5 and s_previous != s_last
    if two:
        # Without a clock (an input jumped) the secant in the drum angle is the start.
        ratio = (s - s_last) / (s_last - s_previous)
        _secant(ratio, base_com, previous_com, base_orientation, previous_orientation, secant)
        y0[:6] = secant
        if points >= 3:
            _polynomial(
                3,
                s,
                s_last,
                s_previous,
                s_older,
                s_oldest,
                base_com,
                previous_com,
                older_com,
                oldest_com,
                base_orientation,
                previous_orientation,
                older_orientation,
                oldest_orientation,
                quadratic_start,
            )
            y0[:6] = quadratic_start
        if points >= 4:
            _polynomial(
                4,
                s,
                s_last,
                s_previous,
                s_older,
                s_oldest,
                base_com,
                previous_com,
                older_com,
                oldest_com,
                base_orientation,
                previous_orientation,
                older_orientation,
                oldest_orientation,
                y0,
            )
        y0[6] += ratio * (fixed[STATIC_TENSION] - fixed[PREVIOUS_TENSION])
        # The tangent angles too (they move with the trolley, so carrying leaves them), so
        # that each span's tangent Newton starts within its tolerance: one iteration.
        for e in range(2):
            for k in range(n):
                change = spans[STATIC_BETA, e, k] - spans[PREVIOUS_BETA, e, k]
                if abs(change) < MAX_BETA_EXTRAPOLATION:
                    beta[e, k] += ratio * change
    inverse = fixed[STATIC_INVERSE : STATIC_INVERSE + 64].reshape((8, 8))
    for i in range(8):
        solution[i] = 0.0
    for i in range(CARRIER_SIZE):
        carrier[i] = 0.0
    carrier[CARRIER_BRIDGE] = bridge_angle
    carrier[CARRIER_TROLLEY] = trolley_position
    carrier[CARRIER_FIELD + 2] = -fm[GRAVITY]  # the model buffer starts with its body
    material = 0.0  # the elastic rope's unstretched free length (0 for the inextensible)
    for k in range(n):
        material += spans[UNSTRETCHED, 0, k]
    carrier[CARRIER_MATERIAL] = material
    carrier[CARRIER_WOUND] = fixed[WOUND_NOW]
    status, iterations, worst, inverse_valid = solve_equilibrium(
        fm,
        n,
        d,
        base_com,
        base_orientation,
        y0,
        beta,
        False,
        drum_angle,
        0.0,
        drum_speed,
        0.0,
        carrier,
        POINT_ACCURACY * position_tolerance,
        force_tolerance,
        inverse,
        fixed[STATIC_INVERSE_VALID] > 0.5,
        rope_buffer,
        ratios,
        xi,
        solution,
        solve_work,
    )
    fixed[STATIC_INVERSE_VALID] = 1.0 if inverse_valid else 0.0
    if status != STATIC_OK:
        fixed[STATIC_VALID] = 0.0
        return status, iterations
    # How far the predictions were from the solution: their remainders' coefficients in this
    # clock for the next steps (the secant's with the tension's error too, as a start it
    # predicts that).
    curvature = math.inf
    third = math.inf
    fourth = math.inf
    if points >= 2 and reach > 0.0:
        error = abs(solution[6] - y0[6]) / (fm[MASS] * fm[GRAVITY])
        error3 = 0.0
        error4 = 0.0
        for i in range(6):
            error = max(error, abs(solution[i] - secant[i]))
            error3 = max(error3, abs(solution[i] - quadratic_start[i]))
            error4 = max(error4, abs(solution[i] - y0[i]))
        curvature = error / reach
        if points >= 3 and reach3 > 0.0:
            third = error3 / reach3
        if points >= 4 and reach4 > 0.0:
            fourth = error4 / reach4
    fixed[STATIC_CURVATURE] = curvature
    fixed[STATIC_THIRD] = third
    fixed[STATIC_FOURTH] = fourth
    fixed[STATIC_CLOCK] = clock
    same_inputs = (
        drum_speed == fixed[STATIC_DRUM_SPEED]
        and bridge_angle == fixed[STATIC_BRIDGE]
        and trolley_position == fixed[STATIC_TROLLEY]
    )
    fixed[STATIC_RUN] = min(fixed[STATIC_RUN] + 1.0, 4.0) if same_inputs else 1.0
    # The points shift back, each carried to the trolley's pose now; their inputs as solved.
    for i in range(3):
        fixed[OLDEST_COM + i] = older_com[i]
        fixed[OLDER_COM + i] = previous_com[i]
        fixed[PREVIOUS_COM + i] = base_com[i]
    for i in range(4):
        fixed[OLDEST_ORIENTATION + i] = older_orientation[i]
        fixed[OLDER_ORIENTATION + i] = previous_orientation[i]
        fixed[PREVIOUS_ORIENTATION + i] = base_orientation[i]
    fixed[OLDEST_DRUM_ANGLE] = fixed[OLDER_DRUM_ANGLE]
    fixed[OLDEST_TIME] = fixed[OLDER_TIME]
    fixed[OLDEST_DRUM_SPEED] = fixed[OLDER_DRUM_SPEED]
    fixed[OLDEST_BRIDGE] = fixed[OLDER_BRIDGE]
    fixed[OLDEST_TROLLEY] = fixed[OLDER_TROLLEY]
    fixed[OLDEST_VALID] = fixed[OLDER_VALID]
    fixed[OLDER_DRUM_ANGLE] = fixed[PREVIOUS_DRUM_ANGLE]
    fixed[OLDER_TIME] = fixed[PREVIOUS_TIME]
    fixed[OLDER_DRUM_SPEED] = fixed[PREVIOUS_DRUM_SPEED]
    fixed[OLDER_BRIDGE] = fixed[PREVIOUS_BRIDGE]
    fixed[OLDER_TROLLEY] = fixed[PREVIOUS_TROLLEY]
    fixed[OLDER_VALID] = fixed[PREVIOUS_VALID]
    fixed[PREVIOUS_TENSION] = fixed[STATIC_TENSION]
    fixed[PREVIOUS_DRUM_ANGLE] = fixed[STATIC_DRUM_ANGLE]
    fixed[PREVIOUS_TIME] = fixed[STATIC_TIME]
    fixed[PREVIOUS_DRUM_SPEED] = fixed[STATIC_DRUM_SPEED]
    fixed[PREVIOUS_BRIDGE] = fixed[STATIC_BRIDGE]
    fixed[PREVIOUS_TROLLEY] = fixed[STATIC_TROLLEY]
    fixed[PREVIOUS_VALID] = 1.0
    rotate_into(base_orientation, solution[3:6], orientation)
    for i in range(3):
        fixed[STATIC_COM + i] = base_com[i] + solution[i]
    for i in range(4):
        fixed[STATIC_ORIENTATION + i] = orientation[i]
    fixed[STATIC_TENSION] = solution[6]
    fixed[STATIC_DRUM_ANGLE] = drum_angle
    fixed[STATIC_TIME] = fixed[T]
    fixed[STATIC_BRIDGE] = bridge_angle
    fixed[STATIC_TROLLEY] = trolley_position
    fixed[STATIC_DRUM_SPEED] = drum_speed
    spans[PREVIOUS_BETA] = spans[STATIC_BETA]
    spans[STATIC_BETA] = rope_views(rope_buffer, n, d, borrow=True).val[BETA]
    _show(fixed, fixed[STATIC_COM : STATIC_COM + 3], orientation)
    return STATIC_OK, iterations


@numba.njit(**KERNEL_OPTIONS)
def _clock(fixed, drum_angle, drum_speed, bridge_angle, trolley_position):
    """The parameter along which the tracked points and this step's inputs lie on one smooth
    curve of equilibria, and how many of the points (last first) a predictor may use:
    (clock, points), points 0 to 4.

    - CLOCK_DRUM_ANGLE while the drum speed and the trolley's pose hold (the equilibrium then
      depends on the drum angle alone): the points solved at those same inputs
      (``STATIC_RUN``), at distinct drum angles;
    - CLOCK_TIME while every input (drum angle and speed, bridge angle, trolley position) lies,
      to INPUT_CURVE_TOLERANCE, on the polynomial in time through its values at the points:
      the most of them (3 or 2) for which all do (a ramp of the drum speed at a constant
      rate, a steady travel);
    - otherwise none (-1.0, 0 points): an input jumped or curves otherwise, and the step
      solves.
    """
    last_angle = fixed[STATIC_DRUM_ANGLE]
    previous_angle = fixed[PREVIOUS_DRUM_ANGLE]
    older_angle = fixed[OLDER_DRUM_ANGLE]
    oldest_angle = fixed[OLDEST_DRUM_ANGLE]
    if fixed[PREVIOUS_VALID] < 0.5:
        return -1.0, 0
    if (
        drum_speed == fixed[STATIC_DRUM_SPEED]
        and bridge_angle == fixed[STATIC_BRIDGE]
        and trolley_position == fixed[STATIC_TROLLEY]
    ):
        if previous_angle == last_angle:
            return CLOCK_DRUM_ANGLE, 0
        points = 2
        if fixed[STATIC_RUN] > 2.5 and older_angle != last_angle and older_angle != previous_angle:
            points = 3
            if (
                fixed[STATIC_RUN] > 3.5
                and oldest_angle != last_angle
                and oldest_angle != previous_angle
                and oldest_angle != older_angle
            ):
                points = 4
        return CLOCK_DRUM_ANGLE, points
    time, last, previous = fixed[T], fixed[STATIC_TIME], fixed[PREVIOUS_TIME]
    older, oldest = fixed[OLDER_TIME], fixed[OLDEST_TIME]
    if previous == last or time == last:
        return -1.0, 0
    # At most the quadratic in time: in a ramp the equilibrium's derivatives in time change
    # fast where the drum slows toward a stop (the friction steps leave their saturation,
    # exponentially in time), and a remainder measured a few steps back underestimates the
    # cubic's, which reaches further: in a random drive the cubic showed poses 7.7e-10 m from a
    # fresh solve against a budget of 2.5e-10 (the quadratic: 2.5e-10).
    points = 2
    if fixed[OLDER_VALID] > 0.5 and older != last and older != previous:
        points = 3
    while points >= 2:
        on = True
        for k in range(4):
            if k == 0:
                now, a, b, c, e = (
                    drum_angle,
                    last_angle,
                    previous_angle,
                    older_angle,
                    oldest_angle,
                )
            elif k == 1:
                now, a, b, c, e = (
                    drum_speed,
                    fixed[STATIC_DRUM_SPEED],
                    fixed[PREVIOUS_DRUM_SPEED],
                    fixed[OLDER_DRUM_SPEED],
                    fixed[OLDEST_DRUM_SPEED],
                )
            elif k == 2:
                now, a, b, c, e = (
                    bridge_angle,
                    fixed[STATIC_BRIDGE],
                    fixed[PREVIOUS_BRIDGE],
                    fixed[OLDER_BRIDGE],
                    fixed[OLDEST_BRIDGE],
                )
            else:
                now, a, b, c, e = (
                    trolley_position,
                    fixed[STATIC_TROLLEY],
                    fixed[PREVIOUS_TROLLEY],
                    fixed[OLDER_TROLLEY],
                    fixed[OLDEST_TROLLEY],
                )
            predicted = _newton(points, time, last, previous, older, oldest, a, b, c, e)
            size = max(abs(now), abs(a), abs(b))
            if points >= 3:
                size = max(size, abs(c))
            if points >= 4:
                size = max(size, abs(e))
            if not abs(predicted - now) <= INPUT_CURVE_TOLERANCE * size:
                on = False
                break
        if on:
            return CLOCK_TIME, points
        points -= 1
    return -1.0, 0


@numba.njit(**KERNEL_OPTIONS)
def _newton(points, s, s0, s1, s2, s3, v0, v1, v2, v3):
    """The polynomial through the first ``points`` (2 to 4) of (s0, v0) ... (s3, v3), at s
    (Newton's divided differences)."""
    d01 = (v0 - v1) / (s0 - s1)
    value = v0 + (s - s0) * d01
    if points >= 3:
        d12 = (v1 - v2) / (s1 - s2)
        d012 = (d01 - d12) / (s0 - s2)
        value += (s - s0) * (s - s1) * d012
        if points >= 4:
            d23 = (v2 - v3) / (s2 - s3)
            d123 = (d12 - d23) / (s1 - s3)
            value += (s - s0) * (s - s1) * (s - s2) * (d012 - d123) / (s0 - s3)
    return value


@numba.njit(**KERNEL_OPTIONS)
def _carried(
    fixed, com_at, orientation_at, bridge_angle, trolley_position, com, orientation, turn_vector
):
    """A tracked point (its centre of mass at ``com_at``, orientation at ``orientation_at``,
    kept in the trolley's frame at the last solve) carried to the trolley's pose now."""
    carry(
        fixed[com_at : com_at + 3],
        fixed[STATIC_BRIDGE],
        fixed[STATIC_TROLLEY],
        bridge_angle,
        trolley_position,
        com,
    )
    for i in range(4):
        orientation[i] = fixed[orientation_at + i]
    turn = bridge_angle - fixed[STATIC_BRIDGE]
    if turn != 0.0:
        turn_about_z(orientation, turn, turn_vector)


@numba.njit(**KERNEL_OPTIONS)
def _secant(ratio, com, previous_com, orientation, previous_orientation, step):
    """The secant's step from the last equilibrium (``ratio`` of the last spacing in the
    drum angle): the centre of mass's into step[:3], the rotation vector's into step[3:6]."""
    spin = turn_between(orientation, previous_orientation)
    for i in range(3):
        step[i] = ratio * (com[i] - previous_com[i])
        step[3 + i] = ratio * spin[i]


@numba.njit(**KERNEL_OPTIONS)
def _polynomial(
    points,
    s,
    s_last,
    s_previous,
    s_older,
    s_oldest,
    com,
    previous_com,
    older_com,
    oldest_com,
    orientation,
    previous_orientation,
    older_orientation,
    oldest_orientation,
    step,
):
    """The step from the last equilibrium to ``s`` of the polynomial through the last
    ``points`` (2 to 4) solved: the centre of mass's into step[:3], the rotation vector's
    (from the last orientation, each point's as a rotation vector from it) into step[3:6].
    The points beyond ``points`` are not read."""
    previous_spin = turn_between(previous_orientation, orientation)
    older_spin = previous_spin
    oldest_spin = previous_spin
    if points >= 3:
        older_spin = turn_between(older_orientation, orientation)
    if points >= 4:
        oldest_spin = turn_between(oldest_orientation, orientation)
    for i in range(6):
        if i < 3:
            last, previous, older, oldest = com[i], previous_com[i], older_com[i], oldest_com[i]
        else:
            last, previous = 0.0, previous_spin[i - 3]
            older, oldest = older_spin[i - 3], oldest_spin[i - 3]
        step[i] = (
            _newton(points, s, s_last, s_previous, s_older, s_oldest, last, previous, older, oldest)
            - last
        )


@numba.njit(**KERNEL_OPTIONS)
def _show(fixed, com, orientation):
    """The static pose the state shows (SHOWN_*)."""
    for i in range(3):
        fixed[SHOWN_COM + i] = com[i]
    for i in range(4):
        fixed[SHOWN_ORIENTATION + i] = orientation[i]
