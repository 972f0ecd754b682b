"""The compile step: a :class:`~crane_dynamics.model.config.Crane` turned into arrays, checked.

:func:`compile_crane` lays the reeving out as a chain of nodes (start end, pulleys in reeving
order, end end) joined by free spans; span ``k`` runs from node ``k`` (end A) to node ``k + 1``
(end B). Per-end arrays have a leading axis of 2 (A, B). It also checks the geometry that the
YAML reader cannot (tangents that cannot exist, a drum entry that is not where the rope leaves
the drum), so that a crane built by ``dataclasses.replace`` gets the same checks and the same
:class:`~crane_dynamics.errors.ConfigError` as one read from a file.

:class:`CompiledCrane` also evaluates the rope at a pose from Python (:meth:`evaluate`), for
the statics' guesses, the modes and the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from crane_dynamics.errors import ConfigError
from crane_dynamics.model.body import RigidBody
from crane_dynamics.model.config import Crane
from crane_dynamics.model.drum import wind
from crane_dynamics.model.jit_cache import KERNEL_OPTIONS
from crane_dynamics.model.kinematics import add_rates
from crane_dynamics.model.layout import (
    AXIAL,
    AXIAL_PER_RADIAN,
    AXIAL_START,
    BETA,
    BETA_RATE_A,
    BETA_RATE_B,
    BLOCK_PAIR,
    BRAKE_DECELERATION,
    CENTRE,
    CENTRE_NOW,
    CLEARANCE,
    COM_OFFSET,
    COMPLIANCE,
    DEAD_WRAPS,
    DIRECTION,
    DRUM_END,
    DRUM_SPAN,
    DRUM_STEP,
    E1,
    E2,
    EFFICIENCY,
    END_VECTORS,
    FLEET_COS,
    GRADIENT,
    GRAVITY,
    GROOVE_HIGH,
    GROOVE_LOW,
    HELIX,
    INERTIA,
    INERTIA_INVERSE,
    IS_POINT,
    LENGTH,
    LENGTH_RATE,
    LEVER,
    MASS,
    MAX_BRIDGE_ACCELERATION,
    MAX_BRIDGE_SPEED,
    MAX_DRUM_ACCELERATION,
    MAX_DRUM_SPEED,
    MAX_TROLLEY_ACCELERATION,
    MAX_TROLLEY_SPEED,
    NORMAL,
    ON_BLOCK,
    PITCH,
    POINT,
    PULLEY_RADIUS,
    PULLEY_SENSE,
    PULLEY_SPEED_RATE,
    RADIAL,
    RADIUS,
    ROPE_SPEED_RATE,
    SENSE,
    SMOOTHING,
    TANGENT,
    TRAVEL,
    TROLLEY_HIGH,
    TROLLEY_LOW,
    WOUND,
    WRAP_RATE,
    model_size,
    model_views,
    rope_size,
    rope_views,
    rope_work_size,
    take,
)
from crane_dynamics.model.tangents import (
    TANGENT_NONE,
    TANGENT_NOT_CONVERGED,
    TANGENT_NOT_FINITE,
    TANGENT_OK,
    TANGENT_WRONG_TYPE,
    TWO_PI,
    circle_frame,
    closed_form_angles,
    solve_tangents,
    world_frames,
)


class TangentError(RuntimeError):
    """The tangent Newton did not converge or converged to a tangent of the wrong type."""


@numba.njit(**KERNEL_OPTIONS)
def evaluate_rope(
    fm,
    n,
    d,
    rotation,
    centroid,
    drum_angle,
    bridge_angle,
    trolley_position,
    beta_guess,
    reference,
    with_rates,
    buffer,
):
    """The rope at a block pose (and the trolley's) into ``buffer``: tangents, winding,
    residual and (optionally) the velocity maps about ``reference``. Returns (status, span)
    of the tangent solve."""
    model = model_views(fm, n, d, borrow=True)
    work = np.empty(rope_work_size(n))
    return evaluate_rope_views(
        model,
        rotation,
        centroid,
        drum_angle,
        bridge_angle,
        trolley_position,
        beta_guess,
        reference,
        with_rates,
        rope_views(buffer, n, d, borrow=True),
        work,
    )


@numba.njit(**KERNEL_OPTIONS)
def evaluate_rope_views(
    model,
    rotation,
    centroid,
    drum_angle,
    bridge_angle,
    trolley_position,
    beta_guess,
    reference,
    with_rates,
    rope,
    work,
):
    """:func:`evaluate_rope` on views already cut (inside other kernels); ``work`` is its
    scratch (:func:`~crane_dynamics.model.layout.rope_work_size`)."""
    n = model.end_val.shape[2]
    frames, rows_at = take(work, 0, (END_VECTORS, 2, n, 3))
    world_frames(model, rotation, centroid, bridge_angle, trolley_position, frames)
    status, span = solve_tangents(model, frames, drum_angle, beta_guess, rope)
    if status != TANGENT_OK:
        return status, span
    wind(model, drum_angle, rope)
    if with_rates:
        add_rates(model, rope, reference, work[rows_at:])
    return status, span


@numba.njit(**KERNEL_OPTIONS)
def closed_form_at(fm, n, d, rotation, centroid, bridge_angle, trolley_position, beta):
    """Closed-form tangent angles at a block pose into ``beta``; returns (status, span)."""
    model = model_views(fm, n, d)
    frames = np.empty((END_VECTORS, 2, n, 3))
    world_frames(model, rotation, centroid, bridge_angle, trolley_position, frames)
    return closed_form_angles(model, frames, beta)


class RopeArrays:
    """Named numpy views of a rope buffer, for Python (tests, modes, guesses, messages)."""

    def __init__(self, buffer: np.ndarray, spans: int, drum_ends: int):
        self.buffer = buffer
        views = rope_views(buffer, spans, drum_ends)
        self.beta = views.val[BETA]
        self.fleet_cos = views.val[FLEET_COS]
        self.lengths = views.val[LENGTH, 0]
        self.radial = views.vec[RADIAL]
        self.tangent = views.vec[TANGENT]
        self.points = views.vec[POINT]
        self.centres = views.vec[CENTRE_NOW]
        self.direction = views.vec[DIRECTION, 0]
        self.beta_rate = views.span_rows[BETA_RATE_A : BETA_RATE_B + 1]
        self.length_rate = views.span_rows[LENGTH_RATE]
        self.gradient = views.span_rows[GRADIENT]
        self.wrap_rate = views.pulley_rows[WRAP_RATE]
        self.pulley_speed_rate = views.pulley_rows[PULLEY_SPEED_RATE]
        self.rope_speed_rate = views.pulley_rows[ROPE_SPEED_RATE]
        self.wound_rate = views.drum_rows
        self.wraps = views.wraps
        self.wound = views.drum[WOUND]
        self.axial = views.drum[AXIAL]
        self.jacobian = views.totals[:7]

    @property
    def residual(self) -> float:
        return float(self.buffer[-1])


TANGENT_MESSAGES = {
    TANGENT_NOT_CONVERGED: "tangent Newton did not converge",
    TANGENT_NOT_FINITE: "tangent Newton produced a non-finite step",
    TANGENT_WRONG_TYPE: "converged to a tangent of the wrong type (the rope would run backwards)",
    TANGENT_NONE: "no common tangent: the circles overlap",
}


@dataclass(frozen=True)
class CompiledCrane:
    """A crane as the kernel's arrays, plus the names that Python needs for messages.

    ``model`` is the flat float buffer (see :mod:`crane_dynamics.model.layout`). The
    simulator owns a copy of it because a reset sets the rope's reference in it.
    """

    crane: Crane
    body: RigidBody
    model: np.ndarray
    spans: int
    drum_ends: int
    node_ids: tuple[str, ...]
    node_labels: tuple[str, ...]
    drum_end_ids: tuple[str, ...]

    @property
    def pulleys(self) -> int:
        return self.spans - 1

    def views(self, model: np.ndarray | None = None):
        """Field-major views of a model buffer (default: this crane's)."""
        return model_views(self.model if model is None else model, self.spans, self.drum_ends)

    def new_rope(self) -> np.ndarray:
        return np.zeros(rope_size(self.spans, self.drum_ends))

    def rope_arrays(self, buffer: np.ndarray) -> RopeArrays:
        return RopeArrays(buffer, self.spans, self.drum_ends)

    def span_label(self, k: int) -> str:
        return f"{self.node_ids[k]}-{self.node_ids[k + 1]}"

    def evaluate(
        self,
        rotation: np.ndarray,
        centroid: np.ndarray,
        drum_angle: float,
        beta_guess: np.ndarray,
        reference: np.ndarray | None = None,
        model: np.ndarray | None = None,
        carrier: tuple[float, float] = (0.0, 0.0),
    ):
        """The rope (named views of a fresh buffer) at a pose; raises TangentError.

        With a ``reference`` point (the centre of mass) the velocity maps are filled in too.
        ``model`` is a model buffer with the run's rope reference (default: this crane's);
        ``carrier`` the bridge angle (rad) and the trolley position (m).
        """
        return RopeArrays(
            self.evaluate_buffer(
                rotation, centroid, drum_angle, beta_guess, reference, model, carrier
            ),
            self.spans,
            self.drum_ends,
        )

    def evaluate_buffer(
        self,
        rotation: np.ndarray,
        centroid: np.ndarray,
        drum_angle: float,
        beta_guess: np.ndarray,
        reference: np.ndarray | None = None,
        model: np.ndarray | None = None,
        carrier: tuple[float, float] = (0.0, 0.0),
    ) -> np.ndarray:
        """As :meth:`evaluate`, returning the flat rope buffer."""
        buffer = self.new_rope()
        status, span = evaluate_rope(
            self.model if model is None else model,
            self.spans,
            self.drum_ends,
            np.ascontiguousarray(rotation, dtype=float),
            np.asarray(centroid, dtype=float),
            float(drum_angle),
            float(carrier[0]),
            float(carrier[1]),
            np.ascontiguousarray(beta_guess, dtype=float),
            np.zeros(3) if reference is None else np.asarray(reference, dtype=float),
            reference is not None,
            buffer,
        )
        if status != TANGENT_OK:
            raise TangentError(f"span {self.span_label(span)}: {TANGENT_MESSAGES[status]}")
        return buffer

    def closed_form(
        self,
        rotation: np.ndarray,
        centroid: np.ndarray,
        carrier: tuple[float, float] = (0.0, 0.0),
        reference: np.ndarray | None = None,
    ) -> np.ndarray:
        """(2, n) closed-form tangent angles at a pose; raises TangentError if none exist.

        The closed form gives angles in [0, 2 pi). A drum entry's angle also counts the rope
        wound on (Eq. 37-38: a turn more of angle is a turn less on the drum), so with the
        run's ``reference`` angles (the model's REF_BETA) each drum entry is put on the turn
        nearest its reference: the rope leaves the drum within a fraction of a turn of where
        it left at the reset, never a whole groove away.
        """
        beta = np.zeros((2, self.spans))
        status, span = closed_form_at(
            self.model,
            self.spans,
            self.drum_ends,
            np.ascontiguousarray(rotation, dtype=float),
            np.asarray(centroid, dtype=float),
            float(carrier[0]),
            float(carrier[1]),
            beta,
        )
        if status != TANGENT_OK:
            raise TangentError(f"span {self.span_label(span)}: {TANGENT_MESSAGES[status]}")
        if reference is not None:
            drum = self.views().drum
            for j in range(self.drum_ends):
                e, k = int(drum[DRUM_END, j]), int(drum[DRUM_SPAN, j])
                beta[e, k] = (
                    reference[e, k] + (beta[e, k] - reference[e, k] + np.pi) % (2.0 * np.pi) - np.pi
                )
        return beta


def compile_crane(crane: Crane) -> CompiledCrane:
    """The crane as arrays; raises ConfigError where its geometry admits no rope (see module)."""
    drum = crane.drum
    axis = np.array(drum.axis, dtype=float)
    drum_centre = np.array(drum.centre, dtype=float)
    ends_by_id = {e.id: e for e in drum.ends}
    anchors_by_id = {a.id: a for a in crane.anchors}
    node_ids = [crane.reeving.start, *crane.pulley_ids, crane.reeving.end]
    count = len(node_ids)
    n, d = count - 1, len(drum.ends)
    centre = np.zeros((count, 3))
    normal = np.zeros((count, 3))
    e1 = np.zeros((count, 3))
    e2 = np.zeros((count, 3))
    radius = np.zeros(count)
    sense = np.ones(count)
    on_block = np.zeros(count)
    is_point = np.zeros(count)
    drum_step = np.zeros((count, 3))
    labels: list[str] = []
    drum_nodes: list[int] = []
    drum_ids: list[str] = []
    axial_start, axial_travel, groove_low, groove_high, dead_wraps = [], [], [], [], []
    senses = dict(crane.reeving.via)
    for k, node_id in enumerate(node_ids):
        if node_id in ends_by_id:
            end = ends_by_id[node_id]
            index = drum.ends.index(end)
            entry = np.array(end.entry, dtype=float)
            axial = float((entry - drum_centre) @ axis)
            travel = -np.sign(axial) if end.travel == "toward_centre" else np.sign(axial)
            if travel == 0.0:
                raise ConfigError(
                    f"drum.ends[{index}].travel",
                    end.travel,
                    "an entry at the drum centre has no centre to travel from",
                    crane.source,
                )
            centre[k] = drum_centre + axial * axis
            normal[k] = axis
            e1[k], e2[k] = circle_frame(axis)
            radius[k] = drum.pitch_radius
            # Walking the rope in reeving order it leaves the drum against the surface's
            # winding motion at the start, and runs with it at the end (docs/model.md).
            sense[k] = -1.0 if k == 0 else 1.0
            drum_step[k] = axis * travel * drum.groove_pitch / TWO_PI
            drum_nodes.append(k)
            drum_ids.append(end.id)
            axial_start.append(axial)
            axial_travel.append(float(travel))
            groove_low.append(end.groove_limits[0])
            groove_high.append(end.groove_limits[1])
            dead_wraps.append(end.dead_wraps)
            labels.append(f"drum end {end.id}")
        elif node_id in anchors_by_id:
            anchor = anchors_by_id[node_id]
            centre[k] = anchor.point
            normal[k] = (0.0, 0.0, 1.0)
            e1[k], e2[k] = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
            on_block[k] = float(anchor.on_block)
            is_point[k] = 1.0
            labels.append(f"anchor {anchor.id}")
        else:
            pulley = crane.pulley(node_id)
            centre[k] = pulley.centre
            normal[k] = pulley.shaft
            e1[k], e2[k] = circle_frame(np.array(pulley.shaft))
            radius[k] = pulley.radius
            sense[k] = 1.0 if senses[node_id] == "ccw" else -1.0
            on_block[k] = float(pulley.on_block)
            labels.append(f"pulley {pulley.id}")
    if len(drum_ids) != d:
        raise ConfigError(
            "drum.ends",
            [e.id for e in drum.ends],
            "every drum rope end must be an end of the reeving",
            crane.source,
        )
    ends = np.stack([np.arange(n), np.arange(1, count)])
    body = RigidBody.from_crane(crane)

    buffer = np.zeros(model_size(n, d))
    model = model_views(buffer, n, d)
    model.end_vec[CENTRE] = centre[ends]
    model.end_vec[E1] = e1[ends]
    model.end_vec[E2] = e2[ends]
    model.end_vec[NORMAL] = normal[ends]
    model.end_vec[DRUM_STEP] = drum_step[ends]
    model.end_val[ON_BLOCK] = on_block[ends]
    model.end_val[IS_POINT] = is_point[ends]
    model.end_val[RADIUS] = radius[ends]
    model.end_val[SENSE] = sense[ends]
    model.end_val[BLOCK_PAIR, 0] = on_block[ends[0]] != on_block[ends[1]]
    model.pulley[PULLEY_RADIUS] = radius[1:-1]
    model.pulley[PULLEY_SENSE] = sense[1:-1]
    model.pulley[LEVER] = sense[1:-1] * radius[1:-1]
    model.drum[AXIAL_START] = axial_start
    model.drum[AXIAL_PER_RADIAN] = np.array(axial_travel) * drum.groove_pitch / TWO_PI
    model.drum[GROOVE_LOW] = groove_low
    model.drum[GROOVE_HIGH] = groove_high
    model.drum[TRAVEL] = axial_travel
    model.drum[DEAD_WRAPS] = dead_wraps
    model.drum[DRUM_END] = [0.0 if k == 0 else 1.0 for k in drum_nodes]
    model.drum[DRUM_SPAN] = [0.0 if k == 0 else n - 1.0 for k in drum_nodes]
    body_values = model.body
    body_values[HELIX] = float(np.hypot(drum.pitch_radius, drum.groove_pitch / TWO_PI))
    body_values[MASS] = body.mass
    body_values[GRAVITY] = crane.gravity
    body_values[EFFICIENCY] = crane.efficiency
    body_values[SMOOTHING] = crane.friction_smoothing_speed
    body_values[CLEARANCE] = crane.limits.two_block_clearance
    body_values[PITCH] = drum.groove_pitch
    body_values[MAX_DRUM_SPEED] = drum.max_speed
    body_values[MAX_DRUM_ACCELERATION] = drum.max_acceleration
    body_values[BRAKE_DECELERATION] = drum.brake_deceleration or drum.max_acceleration
    body_values[COMPLIANCE] = 1.0 / crane.rope.axial_stiffness  # 0 for an inextensible rope
    travel = crane.travel
    body_values[TROLLEY_LOW], body_values[TROLLEY_HIGH] = travel.trolley_range
    body_values[MAX_TROLLEY_SPEED] = travel.trolley_max_speed
    body_values[MAX_TROLLEY_ACCELERATION] = travel.trolley_max_acceleration
    body_values[MAX_BRIDGE_SPEED] = travel.bridge_max_speed
    body_values[MAX_BRIDGE_ACCELERATION] = travel.bridge_max_acceleration
    body_values[COM_OFFSET : COM_OFFSET + 3] = body.centre_of_mass
    body_values[INERTIA : INERTIA + 9] = body.inertia.ravel()
    body_values[INERTIA_INVERSE : INERTIA_INVERSE + 9] = body.inertia_inverse.ravel()
    compiled = CompiledCrane(
        crane=crane,
        body=body,
        model=buffer,
        spans=n,
        drum_ends=d,
        node_ids=tuple(node_ids),
        node_labels=tuple(labels),
        drum_end_ids=tuple(drum_ids),
    )
    _check_start_geometry(compiled)
    return compiled


def _span_field(compiled: CompiledCrane, k: int) -> str:
    """The config field that names span k's second node (for error messages)."""
    return f"reeving.via[{k}].pulley" if 0 <= k < compiled.pulleys else "reeving.to"


def _check_start_geometry(compiled: CompiledCrane) -> None:
    """Reject reevings whose tangents cannot exist at the start pose (block axes parallel to
    world), and drum entries that are not where the rope leaves the drum."""
    crane = compiled.crane
    rotation = np.eye(3)
    position = np.array(crane.block.start_position, dtype=float)
    beta = np.zeros((2, compiled.spans))
    status, k = closed_form_at(
        compiled.model, compiled.spans, compiled.drum_ends, rotation, position, 0.0, 0.0, beta
    )
    if status != TANGENT_OK:
        raise ConfigError(
            _span_field(compiled, k),
            compiled.span_label(k),
            f"{TANGENT_MESSAGES[status]} (span {compiled.node_labels[k]} to "
            f"{compiled.node_labels[k + 1]})",
            crane.source,
        )
    try:
        rope = compiled.evaluate(rotation, position, 0.0, beta)
    except TangentError as exc:
        raise ConfigError("reeving", crane.reeving.start, str(exc), crane.source) from None
    ids = [e.id for e in crane.drum.ends]
    for j, end_id in enumerate(compiled.drum_end_ids):
        drum_values = compiled.views().drum
        e, span = int(drum_values[DRUM_END, j]), int(drum_values[DRUM_SPAN, j])
        index = ids.index(end_id)
        given = np.array(crane.drum.ends[index].entry)
        solved = rope.points[e, span]
        if np.linalg.norm(given - solved) > 0.05:
            raise ConfigError(
                f"drum.ends[{index}].entry",
                list(given),
                "is not where the rope leaves the drum for this reeving (the tangent leaves at "
                f"{np.round(solved, 3).tolist()})",
                crane.source,
            )


def load_crane(path) -> Crane:
    """Read a crane YAML file, validate its fields and its geometry (ConfigError, one line)."""
    from crane_dynamics.model.config import read_crane

    crane = read_crane(path)
    compile_crane(crane)
    return crane
