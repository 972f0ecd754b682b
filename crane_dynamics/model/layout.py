"""The compiled model's memory: flat float64 buffers, and the field-major arrays onto them.

The compiled step (numba, ``nopython``) is called with a few flat arrays rather than many
objects: numba's dispatcher types every argument on every call (a named tuple of 20 arrays
costs ~5 us a call, a flat array ~0.2 us), and inside the kernel every array view costs
~50-150 ns of reference counting (measured). So each buffer is cut, once per call, into a few
*field-major* arrays whose first index names the field, and the physics indexes scalars:
``rope.vec[POINT, e, k, i]`` is coordinate i of the tangent point at end e of span k. From
Python the same functions give the same arrays (views, no copies).

Sizes: ``n`` spans, ``p = n - 1`` pulleys (every node between the two rope ends), ``d`` drum
ends (1 or 2). Three buffers exist:

- the *model* (:func:`model_views`): the crane compiled into arrays, constant during a run
  except the rope's reference (``REF_BETA`` and ``LENGTH_REF``), set at reset, and the drum
  limits;
- the *rope* (:func:`rope_views`): the rope's geometry and velocity maps at one pose;
- the *state* (:func:`state_views`): the integrator's state, its last outputs, and the
  tracked equilibrium.

A step writes one *record* (:func:`record_size`): its state buffer followed by its rope
buffer, one allocation and one argument (each array argument costs the dispatcher ~0.2 us).
"""

from __future__ import annotations

from collections import namedtuple

import numba
import numpy as np
from numba import types
from numba.extending import intrinsic, overload
from numba.np.numpy_support import carray

from crane_dynamics.model.jit_cache import KERNEL_OPTIONS

# Generalised velocity xi = (v of the centre of mass (3), omega (3), drum speed): 7 columns.
XI = 7

# ---- model.body: scalars, then the rigid body (fixed offsets)
LENGTH_REF = 0  # m, rope length (free + wound) at the reference
HELIX = 1  # m of rope per radian wound on the drum
MASS = 2  # kg, block plus load
GRAVITY = 3  # m/s^2
EFFICIENCY = 4  # per-sheave eta
SMOOTHING = 5  # m/s, friction smoothing speed
CLEARANCE = 6  # m, two-block clearance
PITCH = 7  # m, groove pitch
MAX_DRUM_SPEED = 8  # rad/s, the run's drum limits (set_drum_limits)
MAX_DRUM_ACCELERATION = 9  # rad/s^2
COM_OFFSET = 10  # (3,) centre of mass in the block frame, from the centroid (m)
INERTIA = 13  # (3, 3) about the centre of mass, block axes, row-major (kg m^2)
INERTIA_INVERSE = 22  # (3, 3)
TROLLEY_LOW = 31  # m, the trolley's range along the bridge
TROLLEY_HIGH = 32
MAX_TROLLEY_SPEED = 33  # m/s
MAX_TROLLEY_ACCELERATION = 34  # m/s^2
MAX_BRIDGE_SPEED = 35  # rad/s
MAX_BRIDGE_ACCELERATION = 36  # rad/s^2
BRAKE_DECELERATION = 37  # rad/s^2, the hoist brake's
COMPLIANCE = 38  # 1 / (E A) (1/N): a span stretches by T l times it; 0: rigid
BODY_SIZE = 39

# ---- a statics carrier (5,): where the trolley stands and the field the block hangs in
CARRIER_BRIDGE = 0  # rad, the bridge angle
CARRIER_TROLLEY = 1  # m, the trolley position
CARRIER_FIELD = 2  # (3,) m/s^2: gravity minus the trolley's acceleration
CARRIER_MATERIAL = 5  # m, an elastic rope's unstretched free length (spans and wraps) in the
# state the equilibrium is sought from (the sum of its UNSTRETCHED); 0: hold LENGTH_REF instead
CARRIER_WOUND = 6  # m, that state's geometric wound length (WOUND_NOW)
CARRIER_SIZE = 7

# ---- the drive of one step (DRIVE_SIZE,): what the step's first stage works out from the
# command and the limits, for the stages after it
DRIVE_DT = 0  # s
DRIVE_DRUM_ANGLE = 1  # rad, at the step's end
DRIVE_DRUM_SPEED = 2  # rad/s, at the step's end
DRIVE_BRIDGE = 3  # rad, at the step's end
DRIVE_TROLLEY = 4  # m, at the step's end
DRIVE_TROLLEY_SPEED = 5  # m/s, at the step's end
DRIVE_BRIDGE_SPEED = 6  # rad/s, at the step's end
DRIVE_FRAME_OLD = 7  # (6,) the trolley's motion as a block velocity at the step's start
DRIVE_BRAKE = 13  # 1.0 while the hoist brake holds the drum
DRIVE_HOIST = 14  # 1.0: the hook height is prescribed (the drum angle is then solved)
DRIVE_HEIGHT = 15  # m, the prescribed centroid height at the step's end
DRIVE_HOIST_SPEED = 16  # m/s, its rate there
DRIVE_SIZE = 17

# ---- model.end_vec (5, 2, n, 3): vectors of each span end's circle (trolley frame, or block
# frame); the step's world copies (``frames``, the same rows) follow the block and the trolley
CENTRE = 0
E1 = 1
E2 = 2
NORMAL = 3
DRUM_STEP = 4  # axial slide of a drum entry per radian of turn (m/rad)
END_VECTORS = 5

# ---- model.end_val (6, 2, n): values of each span end
ON_BLOCK = 0  # 1.0 if the circle moves with the block
IS_POINT = 1  # 1.0 for a dead end (radius 0)
RADIUS = 2
SENSE = 3  # wrap sense, +1 counter-clockwise about the normal
REF_BETA = 4  # the drum entries' reference angles (rad)
BLOCK_PAIR = 5  # (at end A) 1.0 if the span joins the block to the trolley
END_VALUES = 6

# ---- model.pulley (3, p)
PULLEY_RADIUS = 0
PULLEY_SENSE = 1
LEVER = 2  # sense * radius
SPLIT_BETA = 3  # rad, where the elastic rope's segments meet on the pulley: the wrap's
# midpoint at the reset, fixed on the pulley's carrier (tension.segment_lengths)
PULLEY_VALUES = 4

# ---- model.drum (8, d)
AXIAL_START = 0
AXIAL_PER_RADIAN = 1
GROOVE_LOW = 2
GROOVE_HIGH = 3
TRAVEL = 4  # +1 or -1: where the entry moves along the axis while hoisting
DEAD_WRAPS = 5
DRUM_END = 6  # 0.0: end A of span 0; 1.0: end B of the last span
DRUM_SPAN = 7
DRUM_VALUES = 8

Model = namedtuple("Model", ["body", "end_vec", "end_val", "pulley", "drum"])

# ---- rope.vec (6, 2, n, 3)
RADIAL = 0  # unit radius vector m at the tangent point
TANGENT = 1  # t = n x m
POINT = 2  # tangent point (m)
CENTRE_NOW = 3  # circle centre, drum entries slid along the axis (m)
DIRECTION = 4  # (at end A) unit span direction, A to B
STEP_NOW = 5  # the end's drum step (m/rad), world
ROPE_VECTORS = 6

# ---- rope.val (6, 2, n)
BETA = 0  # tangent orientation angle (rad)
FLEET_COS = 1  # |u . t|
J_DIAG = 2  # d f_A / d beta_A at end A, d f_B / d beta_B at end B
J_CROSS = 3  # d f_A / d beta_B at end A, d f_B / d beta_A at end B
LENGTH = 4  # (at end A) span length (m)
ROPE_VALUES = 5

# ---- rope.span_rows (4, n, 7)
BETA_RATE_A = 0
BETA_RATE_B = 1
LENGTH_RATE = 2
GRADIENT = 3  # the span's part of the rope length's gradient
SPAN_ROWS = 4

# ---- rope.pulley_rows (3, p, 7)
WRAP_RATE = 0
PULLEY_SPEED_RATE = 1  # pulley speed relative to its carrier
ROPE_SPEED_RATE = 2  # rope speed over the pulley along the reeving
PULLEY_ROWS = 3

# ---- rope.drum (2, d)
WOUND = 0  # rope wound on since the reference (m)
AXIAL = 1  # axial coordinate of the entry (m)
ROPE_DRUM_VALUES = 2

# ---- rope.totals (8,)
RESIDUAL = 7  # rope length minus the reference (m); [0:7] is the jacobian

Rope = namedtuple(
    "Rope", ["vec", "val", "span_rows", "pulley_rows", "drum_rows", "wraps", "drum", "totals"]
)

# ---- state.fixed
T = 0
DRUM_ANGLE = 1
DRUM_SPEED_NOW = 2
DRUM_WORK = 3
FRICTION_LOSS = 4
TENSION = 5  # span-0 tension (N)
CURVATURE = 6  # last step's rope-length residual beyond its linearisation (m)
DRUM_POWER = 7
FRICTION_POWER = 8
STATIC_VALID = 9  # 1.0 when the tracked equilibrium below is current
STATIC_TENSION = 10
STATIC_DRUM_ANGLE = 11
STATIC_INVERSE_VALID = 12
COM = 13  # (3,) centre of mass (m)
ORIENTATION = 16  # (4,) x, y, z, w
VELOCITY = 20  # (3,) of the centre of mass
MOMENTUM = 23  # (3,) angular momentum about the centre of mass, world (N m s)
XI_NOW = 26  # (7,)
WRENCH = 33  # (6,) force and moment on the block per newton of span-0 tension
STATIC_COM = 39  # (3,)
STATIC_ORIENTATION = 42  # (4,)
STATIC_INVERSE = 46  # (8, 8) row-major: pseudo-inverse of the scaled static Jacobian
PREVIOUS_COM = 110  # (3,) the equilibrium tracked the step before STATIC_COM's
PREVIOUS_ORIENTATION = 113  # (4,)
PREVIOUS_TENSION = 117
PREVIOUS_DRUM_ANGLE = 118
PREVIOUS_VALID = 119
DRUM_TORQUE = 120  # drum torque per newton of span-0 tension (N m / N)
TROLLEY_POSITION = 121  # m along the bridge, from the containment's axis
TROLLEY_SPEED = 122  # m/s
BRIDGE_ANGLE = 123  # rad about world z
BRIDGE_SPEED = 124  # rad/s
TRAVEL_WORK = 125  # J, done by the trolley's and the bridge's drives on the rope
TRAVEL_POWER = 126  # W
BRAKE = 127  # 1.0 once the hoist brake is engaged (emergency stop)
STATIC_BRIDGE = 128  # the trolley's pose at the tracked equilibrium
STATIC_TROLLEY = 129
STATIC_DRUM_SPEED = 130  # the drum speed whose friction steps it has
STRETCH = 131  # m, the elastic rope's stretch the position stage held
SHOWN_COM = 132  # (3,) the static pose the state shows: the tracked equilibrium
SHOWN_ORIENTATION = 135  # (4,)  (STATIC_*) or its verified extrapolation (statics.py)
STATIC_CURVATURE = 139  # half the second derivative of the tracked equilibrium in its
# clock (STATIC_CLOCK: scaled unknowns per rad^2 or per s^2), as the
# last solve measured it; inf: not measured
OLDER_COM = 140  # (3,) the equilibrium tracked before PREVIOUS_COM's
OLDER_ORIENTATION = 143  # (4,)
OLDER_DRUM_ANGLE = 147
STATIC_RUN = 148  # how many of STATIC_*, PREVIOUS_*, OLDER_*, OLDEST_* were solved at
# the same drum speed and trolley pose (1 to 4)
STATIC_THIRD = 149  # a sixth of the third derivative (per rad^3 or s^3), as
# STATIC_CURVATURE
STATIC_TIME = 150  # s, the state's time at STATIC_*, PREVIOUS_*, OLDER_*, OLDEST_*
PREVIOUS_TIME = 151
OLDER_TIME = 152
PREVIOUS_DRUM_SPEED = 153  # the inputs PREVIOUS_* and OLDER_* were solved at (STATIC_*'s
OLDER_DRUM_SPEED = 154  # are STATIC_DRUM_SPEED, STATIC_BRIDGE and STATIC_TROLLEY)
PREVIOUS_BRIDGE = 155
OLDER_BRIDGE = 156
PREVIOUS_TROLLEY = 157
OLDER_TROLLEY = 158
OLDER_VALID = 159
STATIC_CLOCK = 160  # the parameter the remainders' coefficients were measured in:
# CLOCK_DRUM_ANGLE (per rad^k) or CLOCK_TIME (per s^k)
OLDEST_COM = 161  # (3,) the equilibrium tracked before OLDER_COM's
OLDEST_ORIENTATION = 164  # (4,)
OLDEST_DRUM_ANGLE = 168
OLDEST_TIME = 169
OLDEST_DRUM_SPEED = 170
OLDEST_BRIDGE = 171
OLDEST_TROLLEY = 172
OLDEST_VALID = 173
STATIC_FOURTH = 174  # a 24th of the fourth derivative (per rad^4 or s^4), as
# STATIC_CURVATURE: the cubic's remainder
WOUND_NOW = 175  # m, the geometric wound length (both drum ends) at this state's pose
WOUND_MATERIAL = 176  # m, the unstretched rope wound on since the reset (at the tension it came)
WOUND_ENERGY = 177  # J, the elastic energy the wound rope took onto the drum
FIXED_SIZE = 178

CLOCK_DRUM_ANGLE = 0.0  # the inputs but the drum angle held: the curve in the drum angle
CLOCK_TIME = 1.0  # the inputs on a polynomial in time (a ramp): the curve in time

# ---- state.spans (3, 2, n)
BETA_SPEED = 0  # tangent-angle rates at this instant (rad/s)
STATIC_BETA = 1
RATIOS = 2  # (at end A) span tensions over span 0
PREVIOUS_BETA = 3  # STATIC_BETA of the equilibrium tracked before (PREVIOUS_*)
UNSTRETCHED = 4  # (at end A) the elastic rope's unstretched length of each segment (m): the
# span and half of the wrap on each of its pulleys (tension.segment_lengths)
STATE_SPAN_VALUES = 5

# ---- state.pulleys (2, p)
PULLEY_ANGLE = 0
PULLEY_SPEED = 1
PULLEY_FLOW = 2  # the elastic rope's unstretched rope passing over each pulley along the
# reeving, over the last step (m/s)
STATE_PULLEY_VALUES = 3

State = namedtuple("State", ["fixed", "spans", "pulleys"])


@numba.njit(**KERNEL_OPTIONS)
def model_size(n, d):
    return (
        BODY_SIZE
        + END_VECTORS * 2 * n * 3
        + END_VALUES * 2 * n
        + PULLEY_VALUES * (n - 1)
        + DRUM_VALUES * d
    )


@numba.njit(**KERNEL_OPTIONS)
def model_views(buffer, n, d, borrow=False):
    """The model buffer's field-major arrays; ``borrow`` (a kernel's argument buffer only):
    bare pointer views without reference counting (:func:`_cut`)."""
    p = n - 1
    o = BODY_SIZE
    body = _cut(buffer, 0, (o,), borrow)
    end_vec = _cut(buffer, o, (END_VECTORS, 2, n, 3), borrow)
    o += END_VECTORS * 6 * n
    end_val = _cut(buffer, o, (END_VALUES, 2, n), borrow)
    o += END_VALUES * 2 * n
    pulley = _cut(buffer, o, (PULLEY_VALUES, p), borrow)
    o += PULLEY_VALUES * p
    drum = _cut(buffer, o, (DRUM_VALUES, d), borrow)
    return Model(body, end_vec, end_val, pulley, drum)


@numba.njit(**KERNEL_OPTIONS)
def rope_size(n, d):
    p = n - 1
    return (
        ROPE_VECTORS * 6 * n
        + ROPE_VALUES * 2 * n
        + SPAN_ROWS * n * XI
        + PULLEY_ROWS * p * XI
        + d * XI
        + p
        + ROPE_DRUM_VALUES * d
        + 8
    )


@numba.njit(**KERNEL_OPTIONS)
def rope_values_offset(n):
    """Where ``rope.val`` starts in a rope buffer (``rope.vec`` starts at 0)."""
    return ROPE_VECTORS * 6 * n


@numba.njit(**KERNEL_OPTIONS)
def rope_drum_offset(n, d):
    """Where ``rope.drum`` starts in a rope buffer."""
    p = n - 1
    return (
        rope_values_offset(n)
        + ROPE_VALUES * 2 * n
        + SPAN_ROWS * n * XI
        + PULLEY_ROWS * p * XI
        + d * XI
        + p
    )


@numba.njit(**KERNEL_OPTIONS)
def rope_views(buffer, n, d, borrow=False):
    p = n - 1
    vec = _cut(buffer, 0, (ROPE_VECTORS, 2, n, 3), borrow)
    o = rope_values_offset(n)
    val = _cut(buffer, o, (ROPE_VALUES, 2, n), borrow)
    o += ROPE_VALUES * 2 * n
    span_rows = _cut(buffer, o, (SPAN_ROWS, n, XI), borrow)
    o += SPAN_ROWS * n * XI
    pulley_rows = _cut(buffer, o, (PULLEY_ROWS, p, XI), borrow)
    o += PULLEY_ROWS * p * XI
    drum_rows = _cut(buffer, o, (d, XI), borrow)
    o += d * XI
    wraps = _cut(buffer, o, (p,), borrow)
    o = rope_drum_offset(n, d)  # = o + p; the state's fields read the drum values there
    drum = _cut(buffer, o, (ROPE_DRUM_VALUES, d), borrow)
    o += ROPE_DRUM_VALUES * d
    totals = _cut(buffer, o, (8,), borrow)
    return Rope(vec, val, span_rows, pulley_rows, drum_rows, wraps, drum, totals)


@numba.njit(**KERNEL_OPTIONS)
def state_size(n, d):
    return FIXED_SIZE + STATE_SPAN_VALUES * 2 * n + STATE_PULLEY_VALUES * (n - 1)


@numba.njit(**KERNEL_OPTIONS)
def record_size(n, d):
    """A step record's size: the state buffer, then the rope buffer."""
    return state_size(n, d) + rope_size(n, d)


@numba.njit(**KERNEL_OPTIONS)
def state_views(buffer, n, d, borrow=False):
    p = n - 1
    o = FIXED_SIZE
    fixed = _cut(buffer, 0, (o,), borrow)
    spans = _cut(buffer, o, (STATE_SPAN_VALUES, 2, n), borrow)
    o += STATE_SPAN_VALUES * 2 * n
    pulleys = _cut(buffer, o, (STATE_PULLEY_VALUES, p), borrow)
    return State(fixed, spans, pulleys)


@numba.njit(**KERNEL_OPTIONS)
def rope_work_size(n):
    """The scratch of one rope evaluation (:func:`~crane_dynamics.model.compiled.
    evaluate_rope_views`): the ends' world frames, then the velocity maps' four work rows."""
    return END_VECTORS * 2 * n * 3 + 4 * XI


@numba.njit(**KERNEL_OPTIONS)
def take(work, offset, shape):
    """The view of ``shape`` at ``offset`` of a work buffer, and the offset after it.

    A kernel's scratch is cut from a buffer its caller owns and holds for the whole call
    (the simulator keeps one): a borrowed view (:func:`_cut`), so the step neither allocates
    nor counts references (an allocation and its atomic reference counts cost some 0.1 us
    each, and the step made about twenty and two hundred). A view that would run past the
    buffer raises IndexError (a size function out of step with the cuts is a programming
    error, never a silent overrun); the kernels also check their buffer's size at entry,
    and report a short one as a status."""
    size = 1
    for extent in shape:
        size *= extent
    if offset < 0 or offset + size > work.shape[0]:
        raise IndexError("a view past the end of a kernel's buffer")
    return _cut(work, offset, shape, True), offset + size


def _cut(buffer, offset, shape, borrow):
    """The array of ``shape`` at ``offset`` of a flat buffer, a view that keeps the buffer.
    Compiled with ``borrow``, a bare pointer view (numba.carray): it counts no references and
    calls no reshape helper, so it is valid only while the buffer is held elsewhere."""
    size = 1
    for extent in shape:
        size *= extent
    return buffer[offset : offset + size].reshape(shape)


@overload(_cut)
def _cut_compiled(buffer, offset, shape, borrow):
    def implementation(buffer, offset, shape, borrow):
        if borrow:
            return carray(_element_pointer(buffer, offset), shape)  # type: ignore[call-arg]
        size = 1
        for extent in shape:
            size *= extent
        return buffer[offset : offset + size].reshape(shape)

    return implementation


@intrinsic
def _element_pointer(typingctx, buffer, offset):
    """A pointer to element ``offset`` of a flat float64 array."""
    signature = types.CPointer(types.float64)(buffer, offset)

    def codegen(context, builder, signature, arguments):
        array = context.make_array(signature.args[0])(context, builder, arguments[0])
        return builder.gep(array.data, [arguments[1]])

    return signature, codegen


class StateArrays:
    """Named numpy views of a state buffer, for Python (the simulator's bookkeeping)."""

    def __init__(self, buffer: np.ndarray, n: int, d: int):
        p = n - 1
        self.buffer = buffer
        self.fixed = buffer[:FIXED_SIZE]
        self.com = buffer[COM : COM + 3]
        self.orientation = buffer[ORIENTATION : ORIENTATION + 4]
        self.velocity = buffer[VELOCITY : VELOCITY + 3]
        self.momentum = buffer[MOMENTUM : MOMENTUM + 3]
        self.xi = buffer[XI_NOW : XI_NOW + XI]
        self.wrench = buffer[WRENCH : WRENCH + 6]
        self.static_com = buffer[STATIC_COM : STATIC_COM + 3]
        self.static_orientation = buffer[STATIC_ORIENTATION : STATIC_ORIENTATION + 4]
        self.static_inverse = buffer[STATIC_INVERSE : STATIC_INVERSE + 64].reshape((8, 8))
        spans = buffer[FIXED_SIZE : FIXED_SIZE + STATE_SPAN_VALUES * 2 * n].reshape(
            (STATE_SPAN_VALUES, 2, n)
        )
        self.beta_speed = spans[BETA_SPEED]
        self.static_beta = spans[STATIC_BETA]
        self.ratios = spans[RATIOS, 0]
        self.unstretched = spans[UNSTRETCHED, 0]
        pulleys = buffer[FIXED_SIZE + STATE_SPAN_VALUES * 2 * n :].reshape((STATE_PULLEY_VALUES, p))
        self.pulley_angles = pulleys[PULLEY_ANGLE]
        self.pulley_speeds = pulleys[PULLEY_SPEED]
        self.pulley_flows = pulleys[PULLEY_FLOW]
