"""Rope kinematics (paper Section 5, Eq. 20-22 and 39-47), compiled: every rate as a row on xi.

Generalised velocities are ``xi = (v, omega, drum_speed)`` (7,): the velocity of a reference
point moving with the block (the centre of mass, m/s, world), the block's angular velocity
(rad/s, world) and the drum speed (rad/s). Every rate is a (..., 7) row of coefficients on xi.

- Tangent angles (Eq. 20-22): differentiating the tangent conditions. The paper's Eq. 22 drops
  the terms that appear when the two circles of a span turn with different bodies
  (``r_B m_A . (omega_B x m_B)`` and its mirror); they are kept here.
- Span, wrap and wound lengths; their sum is the rope length's gradient ``jacobian``, the row
  the inextensible rope holds at zero. Where a span leaves its circle at a fleet angle its
  direction is not the circle's tangent, so the tangent points' motion matters: the gradient
  includes it exactly (docs/model.md, "Rope forces").
- Each span's part of that gradient, ``gradient[k]``: its own length, the parts of the wraps on
  its two pulleys that its tangent points sweep, and for a drum span the wound length. The
  tension of span k works on exactly that part; the parts sum to ``jacobian``.
- Pulley speeds (Eq. 44 in these terms): the rope length from the start end to each pulley's
  arrival point has a rate; the rope's material there moves back along the rope at that rate,
  so a pulley turns at ``beta_in' - s sigma' / r`` relative to its carrier.
"""

from __future__ import annotations

import numba

from crane_dynamics.model.jit_cache import KERNEL_OPTIONS
from crane_dynamics.model.layout import (
    BETA_RATE_A,
    BETA_RATE_B,
    DIRECTION,
    DRUM_END,
    DRUM_SPAN,
    GRADIENT,
    HELIX,
    IS_POINT,
    J_CROSS,
    J_DIAG,
    LENGTH_RATE,
    LEVER,
    ON_BLOCK,
    POINT,
    PULLEY_RADIUS,
    PULLEY_SENSE,
    PULLEY_SPEED_RATE,
    RADIAL,
    RADIUS,
    ROPE_SPEED_RATE,
    STEP_NOW,
    TANGENT,
    WRAP_RATE,
    XI,
)


@numba.njit(**KERNEL_OPTIONS)
def _point_rows(vec, end_val, e, k, reference, w_kind, w_end, row):
    """Coefficients on xi of ``w . (velocity of the tangent point of end e, span k, at fixed
    beta)``, w = vec[w_kind, w_end, k] (the rope's vectors): ``w . v + (rel x w) . omega`` on
    the block, ``(w . step) drum_speed`` on a drum end."""
    on_block = end_val[ON_BLOCK, e, k]
    w0, w1, w2 = vec[w_kind, w_end, k, 0], vec[w_kind, w_end, k, 1], vec[w_kind, w_end, k, 2]
    r0 = vec[POINT, e, k, 0] - reference[0]
    r1 = vec[POINT, e, k, 1] - reference[1]
    r2 = vec[POINT, e, k, 2] - reference[2]
    row[0] = w0 * on_block
    row[1] = w1 * on_block
    row[2] = w2 * on_block
    row[3] = (r1 * w2 - r2 * w1) * on_block
    row[4] = (r2 * w0 - r0 * w2) * on_block
    row[5] = (r0 * w1 - r1 * w0) * on_block
    row[6] = w0 * vec[STEP_NOW, e, k, 0] + w1 * vec[STEP_NOW, e, k, 1] + w2 * vec[STEP_NOW, e, k, 2]


@numba.njit(**KERNEL_OPTIONS)
def add_rates(model, rope, reference, work):
    """Fill the velocity maps of ``rope`` for the reference point ``reference`` (3,);
    ``work`` (4 XI at least) is the caller's scratch for four rows."""
    n = rope.val.shape[2]
    p = n - 1
    vec, val, rows = rope.vec, rope.val, rope.span_rows
    end_val = model.end_val
    row_a, row_b = work[:XI], work[XI : 2 * XI]
    df_a, df_b = work[2 * XI : 3 * XI], work[3 * XI : 4 * XI]
    for k in range(n):
        d0 = vec[POINT, 0, k, 0] - vec[POINT, 1, k, 0]
        d1 = vec[POINT, 0, k, 1] - vec[POINT, 1, k, 1]
        d2 = vec[POINT, 0, k, 2] - vec[POINT, 1, k, 2]
        # f_A = m_A . d and f_B = m_B . d at fixed beta.
        for which in range(2):
            _point_rows(vec, end_val, 0, k, reference, RADIAL, which, row_a)
            _point_rows(vec, end_val, 1, k, reference, RADIAL, which, row_b)
            df = df_a if which == 0 else df_b
            if end_val[IS_POINT, which, k] > 0.5:
                for c in range(XI):
                    df[c] = 0.0
                continue
            for c in range(XI):
                df[c] = row_a[c] - row_b[c]
            # The radius vector turns with its own circle's body.
            weight = end_val[ON_BLOCK, which, k]
            m0, m1, m2 = (
                vec[RADIAL, which, k, 0],
                vec[RADIAL, which, k, 1],
                vec[RADIAL, which, k, 2],
            )
            df[3] += (m1 * d2 - m2 * d1) * weight
            df[4] += (m2 * d0 - m0 * d2) * weight
            df[5] += (m0 * d1 - m1 * d0) * weight
        j_aa, j_bb = val[J_DIAG, 0, k], val[J_DIAG, 1, k]
        j_ab, j_ba = val[J_CROSS, 0, k], val[J_CROSS, 1, k]
        det = j_aa * j_bb - j_ab * j_ba
        # u . dp/dbeta at each end (dp/dbeta = r t - step).
        along_a = 0.0
        along_b = 0.0
        for i in range(3):
            u = vec[DIRECTION, 0, k, i]
            along_a += u * (end_val[RADIUS, 0, k] * vec[TANGENT, 0, k, i] - vec[STEP_NOW, 0, k, i])
            along_b += u * (end_val[RADIUS, 1, k] * vec[TANGENT, 1, k, i] - vec[STEP_NOW, 1, k, i])
        _point_rows(vec, end_val, 0, k, reference, DIRECTION, 0, row_a)
        _point_rows(vec, end_val, 1, k, reference, DIRECTION, 0, row_b)
        for c in range(XI):
            rate_a = -(j_bb * df_a[c] - j_ab * df_b[c]) / det
            rate_b = -(j_aa * df_b[c] - j_ba * df_a[c]) / det
            rows[BETA_RATE_A, k, c] = rate_a
            rows[BETA_RATE_B, k, c] = rate_b
            rows[LENGTH_RATE, k, c] = row_b[c] - row_a[c] + along_b * rate_b - along_a * rate_a
    helix = model.body[HELIX]
    pulley, prows, drum = model.pulley, rope.pulley_rows, model.drum
    for c in range(XI):
        for k in range(n):
            rows[GRADIENT, k, c] = rows[LENGTH_RATE, k, c]
        for i in range(p):
            # Pulley i sits between span i (arriving, end B) and span i + 1 (leaving, end A).
            arrive = pulley[LEVER, i] * rows[BETA_RATE_B, i, c]
            leave = pulley[LEVER, i] * rows[BETA_RATE_A, i + 1, c]
            prows[WRAP_RATE, i, c] = leave - arrive
            rows[GRADIENT, i, c] -= arrive
            rows[GRADIENT, i + 1, c] += leave
        arrival = 0.0
        for j in range(drum.shape[1]):
            e, k = int(drum[DRUM_END, j]), int(drum[DRUM_SPAN, j])
            rate = helix * ((1.0 if c == 6 else 0.0) - rows[BETA_RATE_A + e, k, c])
            rope.drum_rows[j, c] = rate
            rows[GRADIENT, k, c] += rate
            if e == 0:
                arrival += rate
        total = 0.0
        for k in range(n):
            total += rows[GRADIENT, k, c]
        rope.totals[c] = total
        # Rope length from the start end to each pulley's arrival point.
        for i in range(p):
            arrival += rows[LENGTH_RATE, i, c]
            if i > 0:
                arrival += prows[WRAP_RATE, i - 1, c]
            speed = (
                rows[BETA_RATE_B, i, c]
                - pulley[PULLEY_SENSE, i] / pulley[PULLEY_RADIUS, i] * arrival
            )
            prows[PULLEY_SPEED_RATE, i, c] = speed
            prows[ROPE_SPEED_RATE, i, c] = pulley[LEVER, i] * speed
