"""The drum and the rope's length (paper Section 4, Eq. 32-38), compiled.

Each rope end on the drum leaves it at a cross-section circle whose axial position follows the
helix, ``z = (d / 2 pi)(phi + beta0 - beta)`` (Eq. 37), where ``phi`` is the drum angle
(positive winds rope on), ``beta`` the entry's orientation angle and ``beta0`` its value at the
reference. The wound length is ``L = sqrt(r^2 + (d / 2 pi)^2) (phi + beta0 - beta)``
(Eq. 32 in angles). The rope length is spans plus wraps plus wound, and the residual is that
minus the reference length: the inextensible rope keeps it zero.

The rope is anchored at the groove end its entry moves away from while hoisting; fewer than
``dead_wraps`` turns left is *out of rope*, an entry past the other end *out of grooves*.
"""

from __future__ import annotations

import numba

from crane_dynamics.model.jit_cache import KERNEL_OPTIONS
from crane_dynamics.model.layout import (
    AXIAL,
    AXIAL_PER_RADIAN,
    AXIAL_START,
    BETA,
    DEAD_WRAPS,
    DRUM_END,
    DRUM_SPAN,
    GROOVE_HIGH,
    GROOVE_LOW,
    HELIX,
    LENGTH,
    LENGTH_REF,
    PITCH,
    PULLEY_RADIUS,
    PULLEY_SENSE,
    REF_BETA,
    RESIDUAL,
    TRAVEL,
    WOUND,
)
from crane_dynamics.model.tangents import TWO_PI

DRUM_OK = 0
DRUM_OUT_OF_ROPE = 1
DRUM_OUT_OF_GROOVES = 2


@numba.njit(**KERNEL_OPTIONS)
def wind(model, drum_angle, rope):
    """Wrap angles, wound lengths, entry axial positions and the length residual of ``rope``."""
    n = rope.val.shape[2]
    free = 0.0
    for k in range(n):
        free += rope.val[LENGTH, 0, k]
    pulley = model.pulley
    for i in range(n - 1):
        wrap = (
            pulley[PULLEY_SENSE, i] * (rope.val[BETA, 0, i + 1] - rope.val[BETA, 1, i])
        ) % TWO_PI
        rope.wraps[i] = wrap
        free += pulley[PULLEY_RADIUS, i] * wrap
    helix = model.body[HELIX]
    drum = model.drum
    for j in range(drum.shape[1]):
        e, k = int(drum[DRUM_END, j]), int(drum[DRUM_SPAN, j])
        turn = drum_angle + model.end_val[REF_BETA, e, k] - rope.val[BETA, e, k]
        rope.drum[WOUND, j] = helix * turn
        rope.drum[AXIAL, j] = drum[AXIAL_START, j] + drum[AXIAL_PER_RADIAN, j] * turn
        free += helix * turn
    rope.totals[RESIDUAL] = free - model.body[LENGTH_REF]


@numba.njit(**KERNEL_OPTIONS)
def check_drum(model, rope):
    """(status, drum end, turns or axial position) of the first drum end out of its limits."""
    pitch = model.body[PITCH]
    drum = model.drum
    for j in range(drum.shape[1]):
        axial = rope.drum[AXIAL, j]
        travel = drum[TRAVEL, j]
        anchor = drum[GROOVE_LOW, j] if travel > 0 else drum[GROOVE_HIGH, j]
        free_end = drum[GROOVE_HIGH, j] if travel > 0 else drum[GROOVE_LOW, j]
        wound_turns = abs(axial - anchor) / pitch
        if wound_turns < drum[DEAD_WRAPS, j]:
            return DRUM_OUT_OF_ROPE, j, wound_turns
        if (axial - free_end) * travel > 0.0:
            return DRUM_OUT_OF_GROOVES, j, axial
    return DRUM_OK, -1, 0.0
