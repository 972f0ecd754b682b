"""The rope: the crane compiled into arrays, and its geometry, kinematics and tensions.

The rope is a chain of nodes (start end, pulleys in reeving order, end end) joined by free
spans; span ``k`` runs from node ``k`` (end A) to node ``k + 1`` (end B). Per-end arrays have a
leading axis of 2 (A, B) and one entry per span, so every quantity is computed for all spans at
once. Generalised velocities are ``xi = (v, omega, drum_speed)`` (7,): the velocity of a
reference point moving with the block (m/s, world), the block's angular velocity (rad/s, world)
and the drum speed (rad/s). Every rate below is a (..., 7) row of coefficients on ``xi``.

Sign conventions (docs/model.md): a drum angle is positive when it winds rope on; a pulley's
angle and speed are right-handed about its shaft, relative to its carrier; a span's direction
``u`` points from A to B; the rope-length residual is free length plus wound length minus the
initial rope length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crane_dynamics.model import geometry
from crane_dynamics.model.config import Crane

TWO_PI = 2.0 * np.pi
_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis; np.cross costs ~40 us on these tiny arrays (profiled)."""
    return a[..., _NEXT] * b[..., _PREV] - a[..., _PREV] * b[..., _NEXT]
NEWTON_CONVERGED_STEP = 1e-9  # rad: a remaining Newton step this small is accepted
NEWTON_MAX_ITERATIONS = 30


class TangentError(RuntimeError):
    """The tangent Newton did not converge or converged to a tangent of the wrong type."""


@dataclass
class RopeGeometry:
    """The rope at one block pose and drum angle (see module doc). Shapes: n spans, p pulleys,
    d drum ends. The rate fields are None until :meth:`RopeSystem.add_rates` fills them."""

    beta: np.ndarray            # (2, n) tangent orientation angles at ends A, B (rad)
    radial: np.ndarray          # (2, n, 3) unit radius vectors m at the tangent points
    tangent: np.ndarray         # (2, n, 3) in-plane tangents t = n x m
    points: np.ndarray          # (2, n, 3) tangent points (m)
    centres: np.ndarray         # (2, n, 3) circle centres at each end (m)
    direction: np.ndarray       # (n, 3) unit span direction, A to B
    lengths: np.ndarray         # (n,) span lengths (m)
    wraps: np.ndarray           # (p,) wrap angles on the pulleys (rad)
    wound: np.ndarray           # (d,) rope wound on per drum end since the reference (m)
    axial: np.ndarray           # (d,) axial coordinate of each drum entry (m)
    residual: float             # rope length minus the reference length (m)
    fleet_cos: np.ndarray       # (2, n) |u . t| at each tangent point
    tangent_jacobian: np.ndarray    # (4, n) d(f_A, f_B)/d(beta_A, beta_B): aa, ab, ba, bb
    beta_rate: np.ndarray | None = None         # (2, n, 7) d(beta)/dt
    length_rate: np.ndarray | None = None       # (n, 7)
    wrap_rate: np.ndarray | None = None         # (p, 7)
    wound_rate: np.ndarray | None = None        # (d, 7)
    jacobian: np.ndarray | None = None          # (7,) d(residual)/dt
    pulley_speed_rate: np.ndarray | None = None     # (p, 7) pulley speed relative to carrier
    rope_speed_rate: np.ndarray | None = None       # (p, 7) rope speed over each pulley
    reference_point: np.ndarray | None = None       # (3,) the point whose velocity is xi[:3]

    def rope_speeds(self, xi: np.ndarray) -> np.ndarray:
        """(p,) rope speed over each pulley along the reeving direction (m/s)."""
        return self.rope_speed_rate @ xi


class RopeSystem:
    """The crane's reeving compiled into arrays; evaluates the rope at a pose and drum angle."""

    def __init__(self, crane: Crane):
        self.crane = crane
        drum = crane.drum
        axis = np.array(drum.axis, dtype=float)
        drum_centre = np.array(drum.centre, dtype=float)
        self.helix_length_per_radian = float(np.hypot(drum.pitch_radius,
                                                      drum.groove_pitch / TWO_PI))
        ends_by_id = {e.id: e for e in drum.ends}
        anchors_by_id = {a.id: a for a in crane.anchors}
        node_ids = [crane.reeving.start, *crane.pulley_ids, crane.reeving.end]
        count = len(node_ids)
        centre = np.zeros((count, 3))
        normal = np.zeros((count, 3))
        e1 = np.zeros((count, 3))
        e2 = np.zeros((count, 3))
        radius = np.zeros(count)
        sense = np.ones(count)
        on_block = np.zeros(count, dtype=bool)
        is_point = np.zeros(count, dtype=bool)
        drum_step = np.zeros((count, 3))
        self.node_labels: list[str] = []
        self.drum_nodes: list[int] = []
        self.drum_end_ids: list[str] = []
        self.axial_start: list[float] = []
        self.axial_travel: list[float] = []
        self.groove_limits: list[tuple[float, float]] = []
        self.dead_wraps: list[float] = []
        senses = dict(crane.reeving.via)
        for k, node_id in enumerate(node_ids):
            if node_id in ends_by_id:
                end = ends_by_id[node_id]
                entry = np.array(end.entry, dtype=float)
                axial = float((entry - drum_centre) @ axis)
                if end.travel == "toward_centre":
                    travel = -np.sign(axial)
                else:
                    travel = np.sign(axial)
                if travel == 0.0:
                    raise ValueError(f"drum.ends[{drum.ends.index(end)}].travel", end.travel,
                                     "an entry at the drum centre has no centre to travel from")
                centre[k] = drum_centre + axial * axis
                normal[k] = axis
                e1[k], e2[k] = geometry.circle_frame(axis)
                radius[k] = drum.pitch_radius
                # Walking the rope in reeving order it leaves the drum against the surface's
                # winding motion at the start, and runs with it at the end (docs/model.md).
                sense[k] = -1.0 if k == 0 else 1.0
                drum_step[k] = axis * travel * drum.groove_pitch / TWO_PI
                self.drum_nodes.append(k)
                self.drum_end_ids.append(end.id)
                self.axial_start.append(axial)
                self.axial_travel.append(float(travel))
                self.groove_limits.append(end.groove_limits)
                self.dead_wraps.append(end.dead_wraps)
                self.node_labels.append(f"drum end {end.id}")
            elif node_id in anchors_by_id:
                anchor = anchors_by_id[node_id]
                centre[k] = anchor.point
                normal[k] = (0.0, 0.0, 1.0)
                e1[k], e2[k] = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
                on_block[k] = anchor.on_block
                is_point[k] = True
                self.node_labels.append(f"anchor {anchor.id}")
            else:
                pulley = crane.pulley(node_id)
                centre[k] = pulley.centre
                normal[k] = pulley.shaft
                e1[k], e2[k] = geometry.circle_frame(np.array(pulley.shaft))
                radius[k] = pulley.radius
                sense[k] = 1.0 if senses[node_id] == "ccw" else -1.0
                on_block[k] = pulley.on_block
                self.node_labels.append(f"pulley {pulley.id}")
        self.node_ids = node_ids
        self.node_count = count
        self.span_count = count - 1
        self.pulley_count = count - 2
        ends = np.stack([np.arange(count - 1), np.arange(1, count)])  # (2, n) node per end
        self.end_nodes = ends
        # Local frames: world for fixed ends, block frame (origin at the centroid) for movable.
        self.local_frames = np.stack([centre[ends], e1[ends], e2[ends], normal[ends]], axis=2)
        self.end_on_block = on_block[ends]
        self._block_frames = self.local_frames[self.end_on_block]
        self._block_weight = self.end_on_block.astype(float)[..., None]    # (2, n, 1)
        self._span_weight = np.array([1.0, -1.0])[:, None, None] * self._block_weight
        self.end_is_point = is_point[ends]
        self.end_radius = radius[ends]
        self.end_sense = sense[ends]
        self.end_drum_step = drum_step[ends]
        self.end_is_drum = np.any(drum_step[ends] != 0.0, axis=-1)
        self.pulley_radius = radius[1:-1]
        self.pulley_sense = sense[1:-1]
        self.pulley_on_block = on_block[1:-1]
        self.start_is_drum = 0 in self.drum_nodes
        # Which end (A or B) and span each drum node is.
        self.drum_end_index = [(0, 0) if k == 0 else (1, count - 2) for k in self.drum_nodes]
        self.block_pairs = self.end_on_block[0] != self.end_on_block[1]
        self.drum_ends = np.array([e for e, _ in self.drum_end_index], dtype=int)
        self.drum_end_spans = np.array([s for _, s in self.drum_end_index], dtype=int)
        self.axial_start_array = np.array(self.axial_start)
        self.axial_per_radian = np.array(self.axial_travel) * drum.groove_pitch / TWO_PI
        self.pulley_lever = self.pulley_sense * self.pulley_radius
        self.drum_unit_rate = np.zeros(7)
        self.drum_unit_rate[6] = 1.0
        self.beta_reference = np.zeros((2, self.span_count))
        self.length_reference = 0.0

    # ----------------------------------------------------------------------------------------

    def world_frames(self, rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
        """(2, n, 4, 3) centre, e1, e2, normal of every end in the world at this block pose."""
        frames = self.local_frames.copy()
        moved = self._block_frames @ rotation.T
        moved[:, 0, :] += position
        frames[self.end_on_block] = moved
        return frames

    def initial_angles(self, frames: np.ndarray) -> np.ndarray:
        """(2, n) closed-form tangent angles (exact for parallel circles). Raises ValueError."""
        beta = np.zeros((2, self.span_count))
        for k in range(self.span_count):
            beta[:, k] = self.closed_form_span(frames, k)
        return beta

    def closed_form_span(self, frames: np.ndarray, k: int) -> tuple[float, float]:
        """Closed-form (beta_A, beta_B) of span k; raises ValueError if no tangent exists."""
        (o_a, e1_a, e2_a, n_a), (o_b, e1_b, e2_b, n_b) = frames[0, k], frames[1, k]
        r_a, r_b = self.end_radius[:, k]
        s_a, s_b = self.end_sense[:, k]
        if self.end_is_point[0, k]:
            m_b = geometry.point_tangent(o_a, o_b, n_b, r_b, s_b)
            return 0.0, geometry.angle_of(m_b, e1_b, e2_b)
        m_a, m_b = geometry.parallel_tangent(o_a, n_a, r_a, s_a, o_b, n_b, r_b, s_b,
                                             b_is_point=bool(self.end_is_point[1, k]))
        beta_b = 0.0 if self.end_is_point[1, k] else geometry.angle_of(m_b, e1_b, e2_b)
        return geometry.angle_of(m_a, e1_a, e2_a), beta_b

    def set_reference(self, beta: np.ndarray, length: float) -> None:
        """Fix the rope: the drum entry angles at drum angle 0 and the total rope length."""
        self.beta_reference = np.where(self.end_is_drum, beta, 0.0)
        self.length_reference = float(length)

    def evaluate(self, rotation: np.ndarray, position: np.ndarray, drum_angle: float,
                 beta_guess: np.ndarray, reference_point: np.ndarray | None = None
                 ) -> RopeGeometry:
        """Solve every tangent (Eq. 12 by Newton) and return the rope's geometry.

        Args:
            rotation: (3, 3) block frame to world.
            position: (3,) block centroid (m, world).
            drum_angle: drum rotation (rad), positive winding.
            beta_guess: (2, n) starting tangent angles (rad).
            reference_point: (3,) world point whose velocity is ``xi[:3]``; if given, the
                velocity maps are filled in too (:meth:`add_rates`).
        Raises:
            TangentError: no convergence, or convergence to a tangent of the wrong type.
        """
        frames = self.world_frames(rotation, position)
        centre0, e1, e2 = frames[:, :, 0], frames[:, :, 1], frames[:, :, 2]
        radius = self.end_radius[..., None]
        step = self.end_drum_step
        turn = drum_angle + self.beta_reference
        point_a, point_b = self.end_is_point
        any_point = point_a | point_b
        beta = np.array(beta_guess, dtype=float)
        last_step = np.inf
        for _ in range(NEWTON_MAX_ITERATIONS):
            cos_b, sin_b = np.cos(beta), np.sin(beta)
            m = cos_b[..., None] * e1 + sin_b[..., None] * e2
            t = cos_b[..., None] * e2 - sin_b[..., None] * e1
            centre = centre0 + step * (turn - beta)[..., None]
            points = centre + radius * m
            d = points[0] - points[1]
            dp_dbeta = radius * t - step
            j_aa = np.where(point_a, 1.0, (t[0] * d).sum(-1))
            j_bb = np.where(point_b, 1.0, (t[1] * d).sum(-1))
            j_ab = np.where(any_point, 0.0, -(m[0] * dp_dbeta[1]).sum(-1))
            j_ba = np.where(any_point, 0.0, (m[1] * dp_dbeta[0]).sum(-1))
            f = (m * d).sum(-1)
            f_a = np.where(point_a, 0.0, f[0])
            f_b = np.where(point_b, 0.0, f[1])
            det = j_aa * j_bb - j_ab * j_ba
            delta_a = (j_bb * f_a - j_ab * f_b) / det
            delta_b = (j_aa * f_b - j_ba * f_a) / det
            last_step = max(np.abs(delta_a).max(), np.abs(delta_b).max())
            if not np.isfinite(last_step):
                raise TangentError("tangent Newton produced a non-finite step")
            if last_step < NEWTON_CONVERGED_STEP:
                # The angles are within this step of the root: the tangent points are within
                # 1e-9 rad * r of it, and span plus wrap length is stationary in beta.
                break
            beta = beta - np.stack((delta_a, delta_b))
        else:
            raise TangentError(f"tangent Newton did not converge (last step {last_step:.3g} rad)")

        lengths = np.sqrt((d * d).sum(-1))
        u = -d / lengths[:, None]
        t_dot_u = (t * u).sum(-1)
        wrong = (self.end_sense * t_dot_u <= 0.0) & ~self.end_is_point
        if wrong.any():
            k = int(np.argwhere(wrong)[0, 1])
            raise TangentError(f"span {self.node_ids[k]}-{self.node_ids[k + 1]} converged to a "
                               "tangent of the wrong type (the rope would run backwards)")
        beta_in, beta_out = beta[1, :-1], beta[0, 1:]
        wraps = (self.pulley_sense * (beta_out - beta_in)) % TWO_PI
        drum_turn = turn[self.drum_ends, self.drum_end_spans] - beta[self.drum_ends,
                                                                     self.drum_end_spans]
        wound = self.helix_length_per_radian * drum_turn
        axial = self.axial_start_array + self.axial_per_radian * drum_turn
        free = lengths.sum() + self.pulley_radius @ wraps
        rope = RopeGeometry(
            beta=beta, radial=m, tangent=t, points=points, centres=centre, direction=u,
            lengths=lengths, wraps=wraps, wound=wound, axial=axial,
            residual=float(free + wound.sum() - self.length_reference),
            fleet_cos=np.abs(t_dot_u), tangent_jacobian=np.stack((j_aa, j_ab, j_ba, j_bb)))
        if reference_point is not None:
            self.add_rates(rope, reference_point)
        return rope

    def add_rates(self, rope: RopeGeometry, reference_point: np.ndarray) -> None:
        """Fill in the velocity maps (Eq. 20-22 and 39-46) of ``rope`` for the reference point.

        The paper's Eq. 22 drops the terms that appear when the two circles of a span turn with
        different bodies (r_B m_A . (omega_B x m_B) and its mirror); they are kept here.
        """
        m, t, points, u = rope.radial, rope.tangent, rope.points, rope.direction
        d = points[0] - points[1]
        step = self.end_drum_step
        dp_dbeta = self.end_radius[..., None] * t - step
        j_aa, j_ab, j_ba, j_bb = rope.tangent_jacobian
        det = j_aa * j_bb - j_ab * j_ba
        rel = points - reference_point
        vectors = np.stack((m[0], m[1], u))     # (3, n, 3): the directions we project on

        def point_rows(end: int) -> np.ndarray:
            """(3, n, 7) coefficients of w . (velocity of the tangent point of ``end`` at fixed
            beta) for w in ``vectors``: w . v + (rel x w) . omega + (w . step) drum_speed."""
            on_block = self._block_weight[end]
            return np.concatenate((vectors * on_block, cross(rel[end] * on_block, vectors),
                                   (vectors * step[end]).sum(-1)[..., None]), axis=-1)

        rows_a, rows_b = point_rows(0), point_rows(1)
        df = rows_a[:2] - rows_b[:2]
        df[..., 3:6] += cross(m * self._block_weight, d)
        df *= ~self.end_is_point[..., None]
        beta_rate = -np.stack((
            (j_bb[:, None] * df[0] - j_ab[:, None] * df[1]) / det[:, None],
            (j_aa[:, None] * df[1] - j_ba[:, None] * df[0]) / det[:, None]))
        along = (u * dp_dbeta[1]).sum(-1)[:, None] * beta_rate[1] - (
            u * dp_dbeta[0]).sum(-1)[:, None] * beta_rate[0]
        length_rate = rows_b[2] - rows_a[2] + along
        wrap_rate = self.pulley_lever[:, None] * (beta_rate[0, 1:] - beta_rate[1, :-1])
        wound_rate = self.helix_length_per_radian * (
            self.drum_unit_rate - beta_rate[self.drum_ends, self.drum_end_spans])
        # Rope length from the start end to each pulley's arrival point, and its rate: the
        # rope's material there moves back along the rope at that rate (Eq. 44 in our terms).
        arrival_rate = np.cumsum(length_rate, axis=0)[:-1]
        if self.start_is_drum:
            arrival_rate += wound_rate[0]
        arrival_rate[1:] += np.cumsum(wrap_rate, axis=0)[:-1]
        pulley_speed_rate = beta_rate[1, :-1] - (self.pulley_sense / self.pulley_radius)[
            :, None] * arrival_rate
        rope.beta_rate = beta_rate
        rope.length_rate = length_rate
        rope.wrap_rate = wrap_rate
        rope.wound_rate = wound_rate
        rope.jacobian = length_rate.sum(0) + wrap_rate.sum(0) + wound_rate.sum(0)
        rope.pulley_speed_rate = pulley_speed_rate
        rope.rope_speed_rate = self.pulley_lever[:, None] * pulley_speed_rate
        rope.reference_point = np.asarray(reference_point, dtype=float)

    # ----------------------------------------------------------------------------------------

    def tension_ratios(self, rope: RopeGeometry, xi: np.ndarray, efficiency: float,
                       smoothing_speed: float) -> np.ndarray:
        """(n,) span tensions relative to span 0, for generalised velocity ``xi`` (7,).

        Across pulley i the tension rises by 1/eta in the direction the rope moves over it
        (Eq. 30), blended through tanh(v / smoothing_speed) near zero rope speed. The paper's
        Eq. 31 also scales by the fleet-angle cosines; we do not (docs/model.md): a frictionless
        sheave cannot change the tension of a rope in its groove, and with that factor a
        lossless crane would not conserve energy.
        """
        motion = np.tanh(rope.rope_speeds(xi) / smoothing_speed)
        return np.concatenate(([1.0], np.cumprod(efficiency ** (-motion))))

    def span_wrenches(self, rope: RopeGeometry) -> np.ndarray:
        """(n, 6) force and moment about the reference point that each span, at unit tension,
        puts on the block: a span pulls both its tangent points towards each other."""
        weight = self._span_weight           # +1 at a block end A, -1 at a block end B, else 0
        u = rope.direction
        force = weight * u
        moment = cross(rope.points - rope.reference_point, force)
        return np.concatenate((force.sum(0), moment.sum(0)), axis=1)

    def wrench_per_tension(self, rope: RopeGeometry, ratios: np.ndarray) -> np.ndarray:
        """(6,) force (N) and moment about the reference point (N m) on the block per newton
        of span-0 tension."""
        return ratios @ self.span_wrenches(rope)

    def ratio_derivatives(self, rope: RopeGeometry, xi: np.ndarray, ratios: np.ndarray,
                          efficiency: float, smoothing_speed: float) -> np.ndarray:
        """(n, 7) derivative of :meth:`tension_ratios` with respect to ``xi``."""
        motion = np.tanh(rope.rope_speeds(xi) / smoothing_speed)
        d_log_step = (-np.log(efficiency) * (1.0 - motion * motion) / smoothing_speed)[
            :, None] * rope.rope_speed_rate
        d_log_ratio = np.vstack((np.zeros((1, 7)), np.cumsum(d_log_step, axis=0)))
        return ratios[:, None] * d_log_ratio

    def drum_power_per_tension(self, rope: RopeGeometry, ratios: np.ndarray,
                               xi: np.ndarray) -> float:
        """Power (W) the drum puts into the rope per newton of span-0 tension."""
        return float(ratios[self.drum_end_spans] @ (rope.wound_rate @ xi))

    def friction_power_per_tension(self, rope: RopeGeometry, ratios: np.ndarray,
                                   xi: np.ndarray) -> float:
        """Power (W) dissipated by the sheaves per newton of span-0 tension (>= 0)."""
        return float((ratios[1:] - ratios[:-1]) @ rope.rope_speeds(xi))

    def two_block_margin(self, rope: RopeGeometry) -> tuple[float, int]:
        """Smallest rim-to-rim gap (m) between a block circle and a trolley circle, and its span."""
        if not self.block_pairs.any():
            return np.inf, -1
        gaps = np.linalg.norm(rope.centres[0] - rope.centres[1], axis=-1) - self.end_radius.sum(0)
        gaps = np.where(self.block_pairs, gaps, np.inf)
        k = int(np.argmin(gaps))
        return float(gaps[k]), k

    def check_start_geometry(self) -> None:
        """Validate the reeving at the start pose; raises ValueError(field, value, reason)."""
        crane = self.crane
        rotation = np.eye(3)
        position = np.array(crane.block.start_position, dtype=float)
        frames = self.world_frames(rotation, position)
        for k in range(self.span_count):
            try:
                self.closed_form_span(frames, k)
            except ValueError as exc:
                raise ValueError(self.span_field(k), f"{self.node_ids[k]}-{self.node_ids[k + 1]}",
                                 f"{exc} (span {self.node_labels[k]} to "
                                 f"{self.node_labels[k + 1]})") from None
        beta = self.initial_angles(frames)
        try:
            rope = self.evaluate(rotation, position, 0.0, beta)
        except TangentError as exc:
            raise ValueError("reeving", crane.reeving.start, str(exc)) from None
        for index, node in enumerate(self.drum_nodes):
            end, span = self.drum_end_index[index]
            given = np.array(crane.drum.ends[self._drum_config_index(node)].entry)
            solved = rope.points[end, span]
            if np.linalg.norm(given - solved) > 0.05:
                raise ValueError(
                    f"drum.ends[{self._drum_config_index(node)}].entry", list(given),
                    "is not where the rope leaves the drum for this reeving (the tangent "
                    f"leaves at {np.round(solved, 3).tolist()})")

    def span_field(self, k: int) -> str:
        """The config field that names span k's second node (for error messages)."""
        if 0 <= k < self.pulley_count:
            return f"reeving.via[{k}].pulley"
        return "reeving.to"

    def _drum_config_index(self, node: int) -> int:
        ids = [e.id for e in self.crane.drum.ends]
        return ids.index(self.node_ids[node])
