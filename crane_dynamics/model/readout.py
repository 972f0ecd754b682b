"""The state's readout: the fields read every period (a node's topics), packed from a step
record by one compiled call.

A node reads some fifteen fields of each published state. Field by field, on the lazily built
state, that is a dozen numpy calls; in a node, whose caches the executor's work between ticks
has emptied, they cost 0.3-0.4 ms a tick, more than the step. :func:`pack_readout` computes
them all in one call into one array, and the lazy state's fields among them are cut from that
array (:mod:`crane_dynamics.model.state`), so a field read either way has the same bits.

Layout (:class:`ReadoutLayout`): the fields of :data:`READOUT_FIELDS` in that order, a scalar
taking one slot. The static pose comes last: it is NaN when not computed, and a check of the
published values stops :data:`STATIC_POSE_READOUTS` before the end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np

from crane_dynamics.model.body import matrix
from crane_dynamics.model.jit_cache import KERNEL_OPTIONS
from crane_dynamics.model.layout import (
    BRIDGE_ANGLE,
    COM,
    DRUM_ANGLE,
    DRUM_SPEED_NOW,
    FIXED_SIZE,
    ORIENTATION,
    PULLEY_ANGLE,
    PULLEY_SPEED,
    RATIOS,
    SHOWN_COM,
    SHOWN_ORIENTATION,
    STATE_SPAN_VALUES,
    STATIC_VALID,
    TENSION,
    TROLLEY_POSITION,
    VELOCITY,
    XI_NOW,
)

# (field, size) in packing order; "n" is the span count, "n-1" the pulley count.
READOUT_FIELDS: tuple[tuple[str, str | int], ...] = (
    ("hook_position", 3),
    ("hook_orientation", 4),
    ("hook_velocity", 3),
    ("hook_angular_velocity", 3),
    ("hook_position_trolley", 3),
    ("drum_angle", 1),
    ("drum_speed", 1),
    ("trolley_position", 1),
    ("bridge_angle", 1),
    ("span_tensions", "n"),
    ("pulley_angles", "n-1"),
    ("pulley_speeds", "n-1"),
    ("static_position", 3),
    ("static_orientation", 4),
)
STATIC_POSE_READOUTS = 7  # the static pose's values, the readout's last
# Fixed offsets of the kernel (the first fields' sizes above do not depend on the crane).
_POSITION, _ORIENTATION, _VELOCITY, _OMEGA, _POSITION_TROLLEY = 0, 3, 7, 10, 13
_DRUM_ANGLE, _DRUM_SPEED, _TROLLEY_POSITION, _BRIDGE_ANGLE, _TENSIONS = 16, 17, 18, 19, 20


@dataclass(frozen=True)
class ReadoutLayout:
    """Where :func:`pack_readout` puts each field, for a crane of ``spans`` spans."""

    spans: int

    @cached_property
    def slices(self) -> dict[str, slice]:
        """Each field's slice of the readout (a scalar's is one slot long)."""
        sizes = {"n": self.spans, "n-1": self.spans - 1}
        out, start = {}, 0
        for name, size in READOUT_FIELDS:
            length = sizes[size] if isinstance(size, str) else size
            out[name] = slice(start, start + length)
            start += length
        return out

    @cached_property
    def size(self) -> int:
        return int(self.slices["static_orientation"].stop)


@numba.njit(**KERNEL_OPTIONS)
def _rotated(q, v):
    """R(q) v, in a loop (numba's matrix product calls BLAS, slower for a 3-vector)."""
    r = matrix(q)
    out = np.empty(3)
    for i in range(3):
        out[i] = r[i, 0] * v[0] + r[i, 1] * v[1] + r[i, 2] * v[2]
    return out


@numba.njit(**KERNEL_OPTIONS)
def pack_readout(record, spans, centre_of_mass, show_static, out):
    """Fill ``out`` (:class:`ReadoutLayout`) from a step record (its state buffer first).

    The centroid is the centre of mass less its offset R c; the centroid's velocity is the
    centre of mass's less omega x (R c); the tensions are span 0's times the ratios.
    """
    q = record[ORIENTATION : ORIENTATION + 4]
    offset = _rotated(q, centre_of_mass)
    for i in range(3):
        out[_POSITION + i] = record[COM + i] - offset[i]
    for i in range(4):
        out[_ORIENTATION + i] = q[i]
    wx, wy, wz = record[XI_NOW + 3], record[XI_NOW + 4], record[XI_NOW + 5]
    out[_VELOCITY] = record[VELOCITY] - (wy * offset[2] - wz * offset[1])
    out[_VELOCITY + 1] = record[VELOCITY + 1] - (wz * offset[0] - wx * offset[2])
    out[_VELOCITY + 2] = record[VELOCITY + 2] - (wx * offset[1] - wy * offset[0])
    out[_OMEGA], out[_OMEGA + 1], out[_OMEGA + 2] = wx, wy, wz
    # The trolley's frame: the bridge turned back, then the trolley moved back along it.
    bridge, trolley = record[BRIDGE_ANGLE], record[TROLLEY_POSITION]
    c, s = math.cos(bridge), math.sin(bridge)
    x, y = out[_POSITION], out[_POSITION + 1]
    out[_POSITION_TROLLEY] = c * x + s * y - trolley
    out[_POSITION_TROLLEY + 1] = -s * x + c * y
    out[_POSITION_TROLLEY + 2] = out[_POSITION + 2]
    out[_DRUM_ANGLE] = record[DRUM_ANGLE]
    out[_DRUM_SPEED] = record[DRUM_SPEED_NOW]
    out[_TROLLEY_POSITION] = trolley
    out[_BRIDGE_ANGLE] = bridge
    n = spans
    ratios = FIXED_SIZE + RATIOS * 2 * n
    for k in range(n):
        out[_TENSIONS + k] = record[TENSION] * record[ratios + k]
    pulleys = FIXED_SIZE + STATE_SPAN_VALUES * 2 * n
    angles, speeds = _TENSIONS + n, _TENSIONS + 2 * n - 1
    for k in range(n - 1):
        out[angles + k] = record[pulleys + PULLEY_ANGLE * (n - 1) + k]
        out[speeds + k] = record[pulleys + PULLEY_SPEED * (n - 1) + k]
    static = _TENSIONS + 3 * n - 2
    if show_static and record[STATIC_VALID] > 0.5:
        shown = record[SHOWN_ORIENTATION : SHOWN_ORIENTATION + 4]
        shown_offset = _rotated(shown, centre_of_mass)
        for i in range(3):
            out[static + i] = record[SHOWN_COM + i] - shown_offset[i]
        for i in range(4):
            out[static + 3 + i] = shown[i]
    else:
        for i in range(7):
            out[static + i] = np.nan


assert ReadoutLayout(2).slices["span_tensions"].start == _TENSIONS
assert ReadoutLayout(2).slices["hook_position_trolley"].start == _POSITION_TROLLEY
assert (
    ReadoutLayout(2).size - STATIC_POSE_READOUTS == ReadoutLayout(2).slices["static_position"].start
)
