"""Tension transmission through the sheaves (paper Section 4, Eq. 23-31), compiled.

Across pulley i the tension rises by 1/eta in the direction the rope moves over it (Eq. 30),
blended through ``tanh(v / smoothing_speed)`` near zero rope speed, so that holding gives
uniform tension and the law is smooth for the implicit velocity stage. The paper's Eq. 31 also
scales by the fleet-angle cosines; we do not (docs/model.md): a frictionless sheave cannot
change the tension of a rope in its groove, and with that factor a lossless crane would not
conserve energy.

Ratios are relative to span 0; the span-0 tension is the step's multiplier. The rope's force on
the block per newton of span-0 tension is ``-sum_k ratio_k gradient_k`` (the block's six
columns), the drum's torque ``sum_k ratio_k gradient_k[6]``, and the sheaves dissipate
``sum_i (ratio_{i+1} - ratio_i) v_i`` with ``v_i`` the rope speed over pulley i.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from crane_dynamics.model.jit_cache import KERNEL_OPTIONS
from crane_dynamics.model.layout import (
    BETA,
    GRADIENT,
    LENGTH,
    PULLEY_RADIUS,
    PULLEY_SENSE,
    ROPE_SPEED_RATE,
    SPLIT_BETA,
    XI,
)
from crane_dynamics.model.tangents import TWO_PI

SATURATED = 20.0  # rope speed over smoothing speed beyond which tanh is +-1.0
# exactly (it is from 19.06 on)


def efficiency_from_resistances(bearing_friction: float, rope_stiffness: float) -> float:
    """The sheave efficiency of Eq. 30 from eta_f (bearing) and eta_e (rope stiffness)."""
    return 2.0 / ((2.0 + rope_stiffness) * bearing_friction + 2.0 * (1.0 + rope_stiffness))


@numba.njit(**KERNEL_OPTIONS)
def rope_speeds(rope, xi, speeds):
    """(p,) rope speed over each pulley along the reeving direction (m/s)."""
    for i in range(speeds.shape[0]):
        value = 0.0
        for c in range(XI):
            value += rope.pulley_rows[ROPE_SPEED_RATE, i, c] * xi[c]
        speeds[i] = value


@numba.njit(**KERNEL_OPTIONS)
def tension_ratios(rope, xi, efficiency, smoothing_speed, ratios):
    """Fill ``ratios`` (n,): span tensions relative to span 0 at generalised velocity xi."""
    log_eta = math.log(efficiency)
    # Beyond SATURATED smoothing speeds tanh is exactly +-1 in double precision: the steps
    # are then these two numbers, the same bits as the general expression gives.
    rising, falling = math.exp(-log_eta), math.exp(log_eta)
    ratios[0] = 1.0
    for i in range(ratios.shape[0] - 1):
        speed = 0.0
        for c in range(XI):
            speed += rope.pulley_rows[ROPE_SPEED_RATE, i, c] * xi[c]
        x = speed / smoothing_speed
        if x > SATURATED:
            step = rising
        elif x < -SATURATED:
            step = falling
        else:
            step = math.exp(-log_eta * math.tanh(x))
        ratios[i + 1] = ratios[i] * step


@numba.njit(**KERNEL_OPTIONS)
def force_ratio_derivatives(rope, xi, ratios, efficiency, smoothing_speed, out):
    """Fill ``out`` (6, 7): ``sum_k gradient_k[r] d ratio_k / d xi_c``, the derivative of
    minus :func:`block_force` with respect to xi at fixed geometry (the velocity stage's
    friction columns).

    Pulley i's speed enters every ratio after it, ``d ratio_k / d xi = ratio_k sum_{i < k}
    s_i R_i`` (``s_i`` its tanh's slope, ``R_i`` its rope-speed row), so the sum over spans
    is one over pulleys, ``sum_i s_i R_i[c] sum_{k > i} ratio_k gradient_k[r]``: a suffix sum
    and a rank-one term for each pulley that is not saturated (most are, and add nothing).
    """
    for r in range(6):
        for c in range(XI):
            out[r, c] = 0.0
    if efficiency == 1.0:
        return
    log_eta = math.log(efficiency)
    n = ratios.shape[0]
    after = np.zeros(6)  # sum over spans k > i of ratio_k gradient_k, the block's columns
    for i in range(n - 2, -1, -1):
        for r in range(6):
            after[r] += ratios[i + 1] * rope.span_rows[GRADIENT, i + 1, r]
        speed = 0.0
        for c in range(XI):
            speed += rope.pulley_rows[ROPE_SPEED_RATE, i, c] * xi[c]
        x = speed / smoothing_speed
        if abs(x) > SATURATED:
            continue  # 1 - tanh^2 is exactly 0 here
        motion = math.tanh(x)
        slope = -log_eta * (1.0 - motion * motion) / smoothing_speed
        for c in range(XI):
            weight = slope * rope.pulley_rows[ROPE_SPEED_RATE, i, c]
            for r in range(6):
                out[r, c] += weight * after[r]


@numba.njit(**KERNEL_OPTIONS)
def block_force(rope, ratios, force):
    """Fill ``force`` (6,): force (N) and moment about the reference point (N m) the rope puts
    on the block per newton of span-0 tension: minus each span's tension times its part of the
    rope length's gradient."""
    for c in range(6):
        value = 0.0
        for k in range(ratios.shape[0]):
            value -= ratios[k] * rope.span_rows[GRADIENT, k, c]
        force[c] = value


@numba.njit(**KERNEL_OPTIONS)
def drum_torque(rope, ratios):
    """Drum torque (N m) per newton of span-0 tension: positive resists winding."""
    value = 0.0
    for k in range(ratios.shape[0]):
        value += ratios[k] * rope.span_rows[GRADIENT, k, 6]
    return value


@numba.njit(**KERNEL_OPTIONS)
def friction_power(rope, ratios, xi):
    """Power (W) the sheaves dissipate per newton of span-0 tension (>= 0)."""
    value = 0.0
    for i in range(ratios.shape[0] - 1):
        speed = 0.0
        for c in range(XI):
            speed += rope.pulley_rows[ROPE_SPEED_RATE, i, c] * xi[c]
        value += (ratios[i + 1] - ratios[i]) * speed
    return value


@numba.njit(**KERNEL_OPTIONS)
def segment_lengths(model, rope, out):
    """Fill ``out`` (n,): each rope segment's geometric length (m), the elastic rope's unit of
    stretch: span k and the parts of the wraps on its two pulleys up to the point where the
    segments meet, fixed on each pulley's carrier (``SPLIT_BETA``, the wrap's midpoint at the
    reset). A carrier-fixed meeting point makes each segment's gradient in the block's pose
    exactly its span's part of the rope length's gradient (kinematics: the wrap its tangent
    points sweep), so the rope's force with unequal tensions is the gradient of the segments'
    strain energy. Their sum is the free rope, spans and wraps; the rope wound on the drum is
    not in it (it keeps the stretch it was wound at)."""
    n = out.shape[0]
    for k in range(n):
        out[k] = rope.val[LENGTH, 0, k]
    pulley = model.pulley
    for i in range(n - 1):
        sense = pulley[PULLEY_SENSE, i]
        arriving = rope.val[BETA, 1, i]  # span i's end B leaves the wrap here
        middle = arriving + sense * 0.5 * rope.wraps[i]
        # The meeting point's offset from the wrap's midpoint along the wrap, in (-pi, pi].
        offset = sense * (pulley[SPLIT_BETA, i] - middle)
        offset = offset - TWO_PI * math.floor((offset + math.pi) / TWO_PI)
        radius = pulley[PULLEY_RADIUS, i]
        out[i] += radius * (0.5 * rope.wraps[i] + offset)
        out[i + 1] += radius * (0.5 * rope.wraps[i] - offset)


@numba.njit(**KERNEL_OPTIONS)
def split_angles(model, rope, out):
    """Fill ``out`` (p,) with each pulley's wrap midpoint (rad, the pulley's own angle): where
    the elastic rope's segments meet (``SPLIT_BETA``), set at a reset."""
    pulley = model.pulley
    for i in range(out.shape[0]):
        out[i] = rope.val[BETA, 1, i] + pulley[PULLEY_SENSE, i] * 0.5 * rope.wraps[i]


@numba.njit(**KERNEL_OPTIONS)
def elastic_stretch(model, rope, ratios, tension, compliance):
    """The free rope's stretch (m) at span-0 tension ``tension`` with the tension ``ratios``:
    each segment (:func:`segment_lengths`) of geometric length l at tension T holds
    l / (1 + T / (E A)) of unstretched rope (Hooke's law on the unstretched length), so its
    stretch is l T c / (1 + T c), with c = ``compliance`` = 1 / (E A); 0 for an inextensible
    rope (compliance 0)."""
    if compliance == 0.0:
        return 0.0
    n = ratios.shape[0]
    lengths = np.empty(n)
    segment_lengths(model, rope, lengths)
    value = 0.0
    for k in range(n):
        strain = compliance * ratios[k] * tension
        value += lengths[k] * strain / (1.0 + strain)
    return value
