"""Common tangents of spatial circles (paper Section 3, Eq. 10-22), compiled.

A circle is a centre ``o``, an in-plane orthonormal frame ``(e1, e2)`` with normal
``n = e1 x e2`` (right-handed), and a radius ``r``. A point on it has orientation angle ``beta``
from ``e1`` towards ``e2``: ``m = cos(beta) e1 + sin(beta) e2``, ``p = o + r m``, and its
tangent direction is ``t = n x m``.

A span leaves circle A and arrives at circle B. Instead of the paper's four labelled types
(whose left/right names depend on the paper's left-handed frame), a span is fixed by the *wrap
sense* ``s`` of the rope on each circle: walking the rope in reeving order it runs round the
circle in the direction ``s t`` (``s = +1``: counter-clockwise about ``n``). The span must leave
A along ``+s_A t_A`` and arrive at B along ``+s_B t_B``; equal effective senses give an external
tangent, opposite ones the internal (crossing) tangent.

The tangent conditions are Eq. 12: the span is perpendicular to both radius vectors,
``f_A = m_A . (p_A - p_B) = 0`` and ``f_B = m_B . (p_A - p_B) = 0``, solved for
``(beta_A, beta_B)`` by a 2 x 2 Newton per span (spans are independent). A point (radius 0)
end has no unknown. A drum end's circle slides along the drum axis as its angle changes (the
helix, Eq. 37-38): its centre is ``o + step (phi + beta_ref - beta)``.

Everything here is numba ``nopython`` code that also runs as plain Python (NUMBA_DISABLE_JIT=1).
Failures are returned as status codes (``TANGENT_*``), never raised, so that the compiled step
can hand them to Python, which words them.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from crane_dynamics.model.jit_cache import KERNEL_OPTIONS
from crane_dynamics.model.layout import (
    BETA,
    CENTRE,
    CENTRE_NOW,
    DIRECTION,
    DRUM_STEP,
    E1,
    E2,
    FLEET_COS,
    IS_POINT,
    J_CROSS,
    J_DIAG,
    LENGTH,
    NORMAL,
    ON_BLOCK,
    POINT,
    RADIAL,
    RADIUS,
    REF_BETA,
    SENSE,
    STEP_NOW,
    TANGENT,
)

TWO_PI = 2.0 * math.pi
NEWTON_CONVERGED_STEP = 1e-9  # rad: a remaining Newton step this small is accepted (the
# next would move the point by < 1e-18 m: quadratic convergence)
NEWTON_MAX_ITERATIONS = 30
ROTATED_STEP = 1e-3  # rad: a Newton step this small turns the point's (cos, sin) by
# the angle-addition formulas with the sine and cosine series
# (remainders below 1e-19), instead of calling sin and cos again

TANGENT_OK = 0
TANGENT_NOT_CONVERGED = 1
TANGENT_NOT_FINITE = 2
TANGENT_WRONG_TYPE = 3  # converged to a tangent the rope would run backwards on
TANGENT_NONE = 4  # no common tangent exists (the circles overlap)


def circle_frame(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An in-plane frame (e1, e2) for a unit ``normal``, with e1 the projection of world +x.

    If the normal is (nearly) along x, e1 is the projection of world -z instead. ``e2 = n x e1``.
    """
    normal = np.asarray(normal, dtype=float)
    reference = np.array([1.0, 0.0, 0.0])
    if abs(normal @ reference) > 0.9:
        reference = np.array([0.0, 0.0, -1.0])
    e1 = reference - (reference @ normal) * normal
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(normal, e1)


@numba.njit(**KERNEL_OPTIONS)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@numba.njit(**KERNEL_OPTIONS)
def _cross(a, b):
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@numba.njit(**KERNEL_OPTIONS)
def world_frames(model, rotation, centroid, bridge_angle, trolley_position, frames):
    """Fill ``frames`` (5, 2, n, 3): centre, e1, e2, normal and drum step of every end, world.

    Ends on the block are rotated and moved with it; ends on the trolley with the trolley,
    which stands at ``trolley_position`` (m) along the bridge, turned by ``bridge_angle`` (rad)
    about the world z axis.
    """
    local = model.end_vec
    n = local.shape[2]
    c, s = math.cos(bridge_angle), math.sin(bridge_angle)
    for e in range(2):
        for k in range(n):
            moving = model.end_val[ON_BLOCK, e, k] > 0.5
            for row in range(5):
                if moving:
                    for i in range(3):
                        value = (
                            rotation[i, 0] * local[row, e, k, 0]
                            + rotation[i, 1] * local[row, e, k, 1]
                            + rotation[i, 2] * local[row, e, k, 2]
                        )
                        if row == CENTRE:
                            value += centroid[i]
                        frames[row, e, k, i] = value
                else:
                    x = local[row, e, k, 0]
                    if row == CENTRE:
                        x += trolley_position
                    frames[row, e, k, 0] = c * x - s * local[row, e, k, 1]
                    frames[row, e, k, 1] = s * x + c * local[row, e, k, 1]
                    frames[row, e, k, 2] = local[row, e, k, 2]


@numba.njit(**KERNEL_OPTIONS)
def angle_of(m, e1, e2):
    """Orientation angle of the unit in-plane vector m in the frame (e1, e2), in [0, 2 pi)."""
    return math.atan2(_dot(m, e2), _dot(m, e1)) % TWO_PI


@numba.njit(**KERNEL_OPTIONS)
def parallel_tangent(o_a, n_a, r_a, sense_a, o_b, n_b, r_b, sense_b, b_is_point):
    """Closed-form tangent for parallel (or coplanar) circles: (status, m_A, m_B).

    Exact when ``n_b = +-n_a`` (the paper's Eq. 15-18, but with the in-plane centre distance:
    the paper's ``p`` also sums the out-of-plane offset ``p13``, which is wrong for parallel
    planes). For other circles it is the starting guess of the Newton: circle B is treated as
    if it lay parallel to A. Status TANGENT_NONE if the circles overlap in projection.
    """
    q = o_b - o_a
    q_plane = q - _dot(q, n_a) * n_a
    distance = math.sqrt(_dot(q_plane, q_plane))
    if b_is_point:
        sense_b_eff, rho = sense_a, r_a
    else:
        sense_b_eff = sense_b * (1.0 if _dot(n_b, n_a) >= 0.0 else -1.0)
        rho = r_a - r_b if sense_b_eff == sense_a else r_a + r_b
    if not distance > abs(rho) + 1e-12:
        return TANGENT_NONE, np.zeros(3), np.zeros(3)
    e_hat = q_plane / distance
    e_perp = _cross(n_a, e_hat)
    cos_psi = rho / distance
    sin_psi = -sense_a * math.sqrt(1.0 - cos_psi * cos_psi)
    m_a = cos_psi * e_hat + sin_psi * e_perp
    if b_is_point:
        return TANGENT_OK, m_a, m_a.copy()
    m_b = m_a.copy() if sense_b_eff == sense_a else -m_a
    # Onto B's own plane: a no-op if the circles are parallel, a starting guess otherwise.
    m_b = m_b - _dot(m_b, n_b) * n_b
    return TANGENT_OK, m_a, m_b / math.sqrt(_dot(m_b, m_b))


@numba.njit(**KERNEL_OPTIONS)
def point_tangent(point, o_b, n_b, r_b, sense_b):
    """(status, m_B): where a span from a fixed ``point`` arrives tangent at circle B (exact).

    The span must arrive along ``+sense_b t_B``. TANGENT_NONE if the point is inside.
    """
    q = point - o_b
    q_plane = q - _dot(q, n_b) * n_b
    distance = math.sqrt(_dot(q_plane, q_plane))
    if not distance > r_b + 1e-12:
        return TANGENT_NONE, np.zeros(3)
    e_hat = q_plane / distance
    e_perp = _cross(n_b, e_hat)
    cos_psi = r_b / distance
    return TANGENT_OK, cos_psi * e_hat + sense_b * math.sqrt(1.0 - cos_psi * cos_psi) * e_perp


@numba.njit(**KERNEL_OPTIONS)
def closed_form_angles(model, frames, beta):
    """Fill ``beta`` (2, n) with the closed-form angles of every span; returns (status, span)."""
    n = frames.shape[2]
    val = model.end_val
    for k in range(n):
        o_a, e1_a, e2_a, n_a = (
            frames[CENTRE, 0, k],
            frames[E1, 0, k],
            frames[E2, 0, k],
            frames[NORMAL, 0, k],
        )
        o_b, e1_b, e2_b, n_b = (
            frames[CENTRE, 1, k],
            frames[E1, 1, k],
            frames[E2, 1, k],
            frames[NORMAL, 1, k],
        )
        if val[IS_POINT, 0, k] > 0.5:
            status, m_b = point_tangent(o_a, o_b, n_b, val[RADIUS, 1, k], val[SENSE, 1, k])
            if status != TANGENT_OK:
                return status, k
            beta[0, k] = 0.0
            beta[1, k] = angle_of(m_b, e1_b, e2_b)
        else:
            status, m_a, m_b = parallel_tangent(
                o_a,
                n_a,
                val[RADIUS, 0, k],
                val[SENSE, 0, k],
                o_b,
                n_b,
                val[RADIUS, 1, k],
                val[SENSE, 1, k],
                val[IS_POINT, 1, k] > 0.5,
            )
            if status != TANGENT_OK:
                return status, k
            beta[0, k] = angle_of(m_a, e1_a, e2_a)
            beta[1, k] = 0.0 if val[IS_POINT, 1, k] > 0.5 else angle_of(m_b, e1_b, e2_b)
    return TANGENT_OK, -1


@numba.njit(**KERNEL_OPTIONS)
def _turned(c, s, step):
    """(cos, sin) of ``beta - step`` from those of ``beta``, for ``|step| <= ROTATED_STEP``:
    the series of cos and sin to the fourth and fifth powers leave remainders below 2e-21."""
    s2 = step * step
    cos_step = 1.0 - s2 * (0.5 - s2 * (1.0 / 24.0))
    sin_step = step * (1.0 - s2 * ((1.0 / 6.0) - s2 * (1.0 / 120.0)))
    return c * cos_step + s * sin_step, s * cos_step - c * sin_step


@numba.njit(**KERNEL_OPTIONS)
def _place(frames, vec, radius, e, k, beta, turn, c, s):
    """Radial, tangent, centre and point of end e of span k at angle ``beta`` (its cosine
    ``c`` and sine ``s``) into ``vec`` (the rope's vectors; ``radius`` the end's radius)."""
    slide = turn - beta
    for i in range(3):
        m = c * frames[E1, e, k, i] + s * frames[E2, e, k, i]
        vec[RADIAL, e, k, i] = m
        vec[TANGENT, e, k, i] = c * frames[E2, e, k, i] - s * frames[E1, e, k, i]
        centre = frames[CENTRE, e, k, i] + frames[DRUM_STEP, e, k, i] * slide
        vec[CENTRE_NOW, e, k, i] = centre
        vec[POINT, e, k, i] = centre + radius * m


@numba.njit(**KERNEL_OPTIONS)
def solve_tangents(model, frames, drum_angle, beta_guess, rope):
    """Solve every span's tangent from ``beta_guess`` into ``rope``; returns (status, span).

    Fills the rope's angles, radii, tangents, points, centres, directions, lengths, the
    tangent Jacobian and the fleet cosines |u . t|. Wraps, winding and the length residual are
    the drum's (:func:`crane_dynamics.model.drum.wind`).
    """
    n = frames.shape[2]
    val = model.end_val
    step = frames
    vec = rope.vec
    for k in range(n):
        point_a = val[IS_POINT, 0, k] > 0.5
        point_b = val[IS_POINT, 1, k] > 0.5
        any_point = point_a or point_b
        r_a, r_b = val[RADIUS, 0, k], val[RADIUS, 1, k]
        beta_a = beta_guess[0, k]
        beta_b = beta_guess[1, k]
        turn_a = drum_angle + val[REF_BETA, 0, k]
        turn_b = drum_angle + val[REF_BETA, 1, k]
        converged = False
        j_aa = j_ab = j_ba = j_bb = 1.0
        d0 = d1 = d2 = 0.0
        cos_a, sin_a = math.cos(beta_a), math.sin(beta_a)
        cos_b, sin_b = math.cos(beta_b), math.sin(beta_b)
        for _ in range(NEWTON_MAX_ITERATIONS):
            _place(frames, vec, r_a, 0, k, beta_a, turn_a, cos_a, sin_a)
            _place(frames, vec, r_b, 1, k, beta_b, turn_b, cos_b, sin_b)
            d0 = vec[POINT, 0, k, 0] - vec[POINT, 1, k, 0]
            d1 = vec[POINT, 0, k, 1] - vec[POINT, 1, k, 1]
            d2 = vec[POINT, 0, k, 2] - vec[POINT, 1, k, 2]
            t_a_d = (
                vec[TANGENT, 0, k, 0] * d0 + vec[TANGENT, 0, k, 1] * d1 + vec[TANGENT, 0, k, 2] * d2
            )
            t_b_d = (
                vec[TANGENT, 1, k, 0] * d0 + vec[TANGENT, 1, k, 1] * d1 + vec[TANGENT, 1, k, 2] * d2
            )
            f_a = (
                0.0
                if point_a
                else (
                    vec[RADIAL, 0, k, 0] * d0
                    + vec[RADIAL, 0, k, 1] * d1
                    + vec[RADIAL, 0, k, 2] * d2
                )
            )
            f_b = (
                0.0
                if point_b
                else (
                    vec[RADIAL, 1, k, 0] * d0
                    + vec[RADIAL, 1, k, 1] * d1
                    + vec[RADIAL, 1, k, 2] * d2
                )
            )
            j_aa = 1.0 if point_a else t_a_d
            j_bb = 1.0 if point_b else t_b_d
            if any_point:
                j_ab = 0.0
                j_ba = 0.0
            else:
                # m_A . dp_B/dbeta_B and m_B . dp_A/dbeta_A, with dp/dbeta = r t - step.
                j_ab = 0.0
                j_ba = 0.0
                for i in range(3):
                    j_ab -= vec[RADIAL, 0, k, i] * (
                        r_b * vec[TANGENT, 1, k, i] - step[DRUM_STEP, 1, k, i]
                    )
                    j_ba += vec[RADIAL, 1, k, i] * (
                        r_a * vec[TANGENT, 0, k, i] - step[DRUM_STEP, 0, k, i]
                    )
            det = j_aa * j_bb - j_ab * j_ba
            delta_a = (j_bb * f_a - j_ab * f_b) / det
            delta_b = (j_aa * f_b - j_ba * f_a) / det
            last_step = max(abs(delta_a), abs(delta_b))
            if not math.isfinite(last_step):
                return TANGENT_NOT_FINITE, k
            if last_step < NEWTON_CONVERGED_STEP:
                converged = True
                break
            beta_a -= delta_a
            beta_b -= delta_b
            # The warm-started Newton's last steps are small: turn the points' (cos, sin)
            # instead of calling the trigonometric functions again (the same values to
            # rounding; a step's acceptance is unchanged).
            if abs(delta_a) <= ROTATED_STEP:
                cos_a, sin_a = _turned(cos_a, sin_a, delta_a)
            else:
                cos_a, sin_a = math.cos(beta_a), math.sin(beta_a)
            if abs(delta_b) <= ROTATED_STEP:
                cos_b, sin_b = _turned(cos_b, sin_b, delta_b)
            else:
                cos_b, sin_b = math.cos(beta_b), math.sin(beta_b)
        if not converged:
            return TANGENT_NOT_CONVERGED, k
        rope.val[BETA, 0, k] = beta_a
        rope.val[BETA, 1, k] = beta_b
        for e in range(2):
            for i in range(3):
                vec[STEP_NOW, e, k, i] = frames[DRUM_STEP, e, k, i]
        length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        rope.val[LENGTH, 0, k] = length
        vec[DIRECTION, 0, k, 0] = -d0 / length
        vec[DIRECTION, 0, k, 1] = -d1 / length
        vec[DIRECTION, 0, k, 2] = -d2 / length
        rope.val[J_DIAG, 0, k] = j_aa
        rope.val[J_CROSS, 0, k] = j_ab
        rope.val[J_CROSS, 1, k] = j_ba
        rope.val[J_DIAG, 1, k] = j_bb
        for e in range(2):
            t_dot_u = (
                vec[TANGENT, e, k, 0] * vec[DIRECTION, 0, k, 0]
                + vec[TANGENT, e, k, 1] * vec[DIRECTION, 0, k, 1]
                + vec[TANGENT, e, k, 2] * vec[DIRECTION, 0, k, 2]
            )
            rope.val[FLEET_COS, e, k] = abs(t_dot_u)
            if val[IS_POINT, e, k] < 0.5 and val[SENSE, e, k] * t_dot_u <= 0.0:
                return TANGENT_WRONG_TYPE, k
    return TANGENT_OK, -1
