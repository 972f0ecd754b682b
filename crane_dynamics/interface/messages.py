"""Every conversion from a :class:`~crane_dynamics.model.state.CraneState` to ROS 2 messages.

This module owns the content of the node's messages: frame ids, joint names, the span names
of ``span_tensions`` and the layout of ``rope_tensions`` (the topics themselves are in :mod:`crane_dynamics.interface.topics`). The
node publishes what :class:`StateMessages` builds, and the recording tools use the same
builder, so a recorded file and a live run hold identical messages. No rclpy: the message
packages alone.

No physics here: the only computation is placing the pulley, drum and rope markers, which are
rigid-body placements of the crane description at the state's pose (visualisation only).

Conventions (documented in docs/node.md):

- All poses, twists and markers are in the world frame ``frame_id`` (REP 103, SI units; the
  containment's frame: origin on its vertical axis, z up), except ``hook_pose_trolley``.
  ``hook_pose`` is the pose of the block frame (``block_frame_id``, origin at the block's
  centroid) in ``frame_id``; ``hook_twist`` is the centroid velocity and the block's angular
  velocity, both in world axes. ``hook_pose_trolley`` is the block's pose in the trolley
  frame ``trolley_frame_id`` (the crane file's frame, carried by the trolley: the bridge turned
  by ``bridge_angle`` about the world's z, then the trolley ``trolley_position`` along the
  bridge's x; see :func:`trolley_pose`).
- ``joint_states`` names are ``drum`` then ``pulley_<id>`` in reeving order; position is the
  angle (rad), velocity the angular speed (rad/s). Pulley angles are relative to their carrier.
- ``span_tensions`` is a ``sensor_msgs/JointState`` stamped with the state's time: ``name``
  the span names in reeving order (``left-1``, ``1-2``, ..., ``11-right``), ``effort`` their
  tensions (N), ``position`` and ``velocity`` empty (docs/ros.md says why this type).
- ``rope_tensions`` (deprecated: unstamped, ``std_msgs/Float64MultiArray``) holds the same
  values. Its layout has one dimension whose label is ``spans:`` followed by the
  comma-separated span names (e.g. ``spans:left-1,1-2,...,11-right``);
  :func:`span_names_from_layout` parses it.
- ``~/applied_drum_speed`` is a ``sensor_msgs/JointState`` with the single joint ``drum`` whose
  velocity is the command the model was actually stepped with over the step that starts at
  the header stamp (after timeout, clamping and NaN rejection). It exists for exact
  re-simulation; its stamp makes every step's input self-describing.
  ``~/applied_travel_speed`` is the same for the trolley and the bridge: joints ``trolley``
  (velocity in m/s) and ``bridge`` (rad/s).
"""

from __future__ import annotations

import array
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, TwistStamped, Vector3
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout
from visualization_msgs.msg import Marker, MarkerArray

from crane_dynamics.interface.format import BRIDGE_JOINT, TROLLEY_JOINT
from crane_dynamics.model.config import Crane
from crane_dynamics.model.readout import STATIC_POSE_READOUTS, ReadoutLayout
from crane_dynamics.model.state import CraneState, readout

DRUM_JOINT = "drum"
SPANS_LABEL_PREFIX = "spans:"
DEFAULT_FRAME_ID = "world"
DEFAULT_BRIDGE_FRAME_ID = "crane_bridge"
DEFAULT_TROLLEY_FRAME_ID = "crane_trolley"
DEFAULT_BLOCK_FRAME_ID = "hook_block"


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of a rotation by ``yaw`` (rad) about z."""
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def yawed(yaw: float, xyzw: Sequence[float] | np.ndarray) -> tuple[float, float, float, float]:
    """The orientation ``xyzw`` turned by ``yaw`` (rad) about z: q_z(yaw) * q, in plain floats
    (scipy's Rotation costs some 100 us per call, too much for every publish period)."""
    sz, cz = math.sin(0.5 * yaw), math.cos(0.5 * yaw)
    x, y, z, w = (float(v) for v in xyzw)
    return (cz * x - sz * y, cz * y + sz * x, cz * z + sz * w, cz * w - sz * z)


def trolley_pose(
    state: CraneState,
) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """The trolley frame's origin and orientation (x, y, z, w) in the world frame.

    The bridge turns by ``bridge_angle`` about the world's z axis through the origin; the
    trolley sits ``trolley_position`` along the bridge's x. At 0 and 0 the frames coincide.
    """
    angle = float(state.bridge_angle)
    along = float(state.trolley_position)
    return ((along * math.cos(angle), along * math.sin(angle), 0.0), yaw_quaternion(angle))


def pulley_joint_name(pulley_id: str) -> str:
    """The joint name of a pulley in ``joint_states``."""
    return f"pulley_{pulley_id}"


def tensions_label(span_names: Sequence[str]) -> str:
    """The layout label of ``rope_tensions``: ``spans:`` and the span names, comma-separated."""
    return SPANS_LABEL_PREFIX + ",".join(span_names)


def span_names_from_layout(msg: Float64MultiArray) -> tuple[str, ...]:
    """The span names from a ``rope_tensions`` message's layout (inverse of the label)."""
    if len(msg.layout.dim) != 1 or not msg.layout.dim[0].label.startswith(SPANS_LABEL_PREFIX):
        raise ValueError(f"not a rope_tensions layout: {msg.layout}")
    return tuple(msg.layout.dim[0].label[len(SPANS_LABEL_PREFIX) :].split(","))


def stamp_from_ns(nanoseconds: int) -> Time:
    """A ``builtin_interfaces/Time`` from integer nanoseconds (exact, no float rounding)."""
    sec, nanosec = divmod(int(nanoseconds), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def stamp_to_ns(stamp: Time) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _point(vec: Any) -> Point:
    return Point(x=float(vec[0]), y=float(vec[1]), z=float(vec[2]))


def _vector(vec: Any) -> Vector3:
    return Vector3(x=float(vec[0]), y=float(vec[1]), z=float(vec[2]))


def _quaternion(xyzw: Any) -> Quaternion:
    return Quaternion(x=float(xyzw[0]), y=float(xyzw[1]), z=float(xyzw[2]), w=float(xyzw[3]))


def _z_to(direction: Any) -> Rotation:
    """The rotation taking +z (a cylinder marker's axis) onto ``direction``."""
    rotation, _ = Rotation.align_vectors([direction], [[0.0, 0.0, 1.0]])
    return rotation


def tension_colour(tension: float, max_tension: float) -> ColorRGBA:
    """Green at zero tension, red at ``max_tension`` and above (a finite limit); grey if none."""
    if not math.isfinite(max_tension) or max_tension <= 0.0:
        return ColorRGBA(r=0.6, g=0.6, b=0.6, a=1.0)
    ratio = min(max(tension / max_tension, 0.0), 1.0)
    return ColorRGBA(r=float(ratio), g=float(1.0 - ratio), b=0.0, a=1.0)


class StateMessages:
    """Builds the node's messages from crane states, for one crane and one pair of frames.

    Everything that depends only on the crane (joint names, tension layout, marker shapes,
    fixed-pulley placements) is computed once here.
    """

    ROPE_WIDTH = 0.03  # m, drawn width of a rope span (visual only)
    SHEAVE_WIDTH = 0.08  # m, drawn thickness of a sheave (visual only)

    def __init__(
        self,
        crane: Crane,
        frame_id: str = DEFAULT_FRAME_ID,
        block_frame_id: str = DEFAULT_BLOCK_FRAME_ID,
        trolley_frame_id: str = DEFAULT_TROLLEY_FRAME_ID,
    ):
        self.crane = crane
        self.frame_id = frame_id
        self.block_frame_id = block_frame_id
        self.trolley_frame_id = trolley_frame_id
        self.span_names = crane.span_names
        self.joint_names = [DRUM_JOINT] + [pulley_joint_name(p) for p in crane.pulley_ids]
        self.tension_layout = MultiArrayLayout(
            dim=[
                MultiArrayDimension(
                    label=tensions_label(self.span_names),
                    size=len(self.span_names),
                    stride=len(self.span_names),
                )
            ],
            data_offset=0,
        )
        # Marker placement: a sheave's cylinder axis is its shaft; the shaft's orientation is
        # fixed in its carrier (trolley or block), so it is precomputed per carrier.
        self._pulleys = [crane.pulley(pid) for pid in crane.pulley_ids]
        self._on_block = np.array([p.on_block for p in self._pulleys])
        self._local_centres = np.array([p.centre for p in self._pulleys], dtype=float)
        # One stacked rotation for all sheaves: the block's pose is applied in one call.
        self._local_rotations = Rotation.concatenate([_z_to(p.shaft) for p in self._pulleys])
        drum = crane.drum
        half_length = max(
            max(abs(lo), abs(hi)) for lo, hi in (end.groove_limits for end in drum.ends)
        )
        self._drum_pose = (drum.centre, _z_to(drum.axis).as_quat())
        self._drum_scale = (2.0 * drum.pitch_radius, 2.0 * drum.pitch_radius, 2.0 * half_length)

    def header(self, stamp: Time) -> Header:
        return Header(stamp=stamp, frame_id=self.frame_id)

    def hook_pose(self, state: CraneState, stamp: Time) -> PoseStamped:
        return PoseStamped(
            header=self.header(stamp),
            pose=Pose(
                position=_point(state.hook_position),
                orientation=_quaternion(state.hook_orientation),
            ),
        )

    def hook_pose_trolley(self, state: CraneState, stamp: Time) -> PoseStamped:
        """The block's pose relative to the trolley, in ``trolley_frame_id``."""
        return PoseStamped(
            header=Header(stamp=stamp, frame_id=self.trolley_frame_id),
            pose=Pose(
                position=_point(state.hook_position_trolley),
                orientation=_quaternion(yawed(-float(state.bridge_angle), state.hook_orientation)),
            ),
        )

    def hook_twist(self, state: CraneState, stamp: Time) -> TwistStamped:
        msg = TwistStamped(header=self.header(stamp))
        msg.twist.linear = _vector(state.hook_velocity)
        msg.twist.angular = _vector(state.hook_angular_velocity)
        return msg

    def static_pose(self, state: CraneState, stamp: Time) -> PoseStamped | None:
        """The static equilibrium pose, or None when the model did not compute it (NaN)."""
        if not (
            np.all(np.isfinite(state.static_position))
            and np.all(np.isfinite(state.static_orientation))
        ):
            return None
        return PoseStamped(
            header=self.header(stamp),
            pose=Pose(
                position=_point(state.static_position),
                orientation=_quaternion(state.static_orientation),
            ),
        )

    def joint_states(self, state: CraneState, stamp: Time) -> JointState:
        return JointState(
            header=Header(stamp=stamp, frame_id=""),
            name=list(self.joint_names),
            position=[float(state.drum_angle), *map(float, state.pulley_angles)],
            velocity=[float(state.drum_speed), *map(float, state.pulley_speeds)],
            effort=[],
        )

    def span_tensions(self, state: CraneState, stamp: Time) -> JointState:
        """The span tensions (N) as ``effort``, named by span, stamped with the state's time."""
        return JointState(
            header=Header(stamp=stamp, frame_id=""),
            name=list(self.span_names),
            position=[],
            velocity=[],
            effort=[float(t) for t in state.span_tensions],
        )

    def rope_tensions(self, state: CraneState) -> Float64MultiArray:
        """The deprecated unstamped form of :meth:`span_tensions`."""
        return Float64MultiArray(
            layout=self.tension_layout, data=[float(t) for t in state.span_tensions]
        )

    def applied_drum_speed(self, command: float, stamp: Time) -> JointState:
        """The command a model step used, stamped with the simulation time the step starts."""
        return JointState(
            header=Header(stamp=stamp, frame_id=""),
            name=[DRUM_JOINT],
            position=[],
            velocity=[float(command)],
            effort=[],
        )

    def applied_travel_speed(
        self, trolley_speed: float, bridge_speed: float, stamp: Time
    ) -> JointState:
        """The trolley (m/s) and bridge (rad/s) speed commands a model step used, stamped with
        the simulation time the step starts."""
        return JointState(
            header=Header(stamp=stamp, frame_id=""),
            name=[TROLLEY_JOINT, BRIDGE_JOINT],
            position=[],
            velocity=[float(trolley_speed), float(bridge_speed)],
            effort=[],
        )

    def markers(self, state: CraneState, stamp: Time) -> MarkerArray:
        """Pulleys as cylinders (ns ``pulleys``), the drum (``drum``), spans (``rope``), all in
        the world frame (the fixed ones placed on the trolley where it is)."""
        header = self.header(stamp)
        block_rotation = Rotation.from_quat(state.hook_orientation)
        block_origin = np.asarray(state.hook_position, dtype=float)
        trolley_origin, trolley_quat = trolley_pose(state)
        trolley_rotation = Rotation.from_quat(trolley_quat)
        centres = np.where(
            self._on_block[:, None],
            block_origin + block_rotation.apply(self._local_centres),
            np.asarray(trolley_origin) + trolley_rotation.apply(self._local_centres),
        )
        quats = np.where(
            self._on_block[:, None],
            (block_rotation * self._local_rotations).as_quat(),
            (trolley_rotation * self._local_rotations).as_quat(),
        )
        markers = []
        for index, pulley in enumerate(self._pulleys):
            markers.append(
                Marker(
                    header=header,
                    ns="pulleys",
                    id=index,
                    type=Marker.CYLINDER,
                    action=Marker.ADD,
                    pose=Pose(
                        position=_point(centres[index]), orientation=_quaternion(quats[index])
                    ),
                    scale=_vector((2.0 * pulley.radius, 2.0 * pulley.radius, self.SHEAVE_WIDTH)),
                    color=(
                        ColorRGBA(r=0.9, g=0.6, b=0.1, a=1.0)
                        if pulley.on_block
                        else ColorRGBA(r=0.5, g=0.5, b=0.5, a=1.0)
                    ),
                )
            )
        drum_centre = np.asarray(trolley_origin) + trolley_rotation.apply(self._drum_pose[0])
        drum_quat = (trolley_rotation * Rotation.from_quat(self._drum_pose[1])).as_quat()
        markers.append(
            Marker(
                header=header,
                ns="drum",
                id=0,
                type=Marker.CYLINDER,
                action=Marker.ADD,
                pose=Pose(position=_point(drum_centre), orientation=_quaternion(drum_quat)),
                scale=_vector(self._drum_scale),
                color=ColorRGBA(r=0.3, g=0.3, b=0.8, a=0.8),
            )
        )
        rope = Marker(
            header=header,
            ns="rope",
            id=0,
            type=Marker.LINE_LIST,
            action=Marker.ADD,
            pose=Pose(orientation=Quaternion(w=1.0)),
            scale=Vector3(x=self.ROPE_WIDTH),
        )
        limit = self.crane.limits.max_tension
        for start, end, tension in zip(state.span_starts, state.span_ends, state.span_tensions):
            colour = tension_colour(float(tension), limit)
            rope.points.extend((_point(start), _point(end)))
            rope.colors.extend((colour, colour))
        markers.append(rope)
        return MarkerArray(markers=markers)

    def state_messages(
        self, state: CraneState, stamp: Time, with_markers: bool = True
    ) -> dict[str, Any]:
        """Every state topic's message for ``state``, keyed by topic name.

        ``static_pose`` is left out when the equilibrium was not computed.
        """
        out: dict[str, Any] = {
            "hook_pose": self.hook_pose(state, stamp),
            "hook_pose_trolley": self.hook_pose_trolley(state, stamp),
            "hook_twist": self.hook_twist(state, stamp),
            "joint_states": self.joint_states(state, stamp),
            "span_tensions": self.span_tensions(state, stamp),
            "rope_tensions": self.rope_tensions(state),
        }
        static = self.static_pose(state, stamp)
        if static is not None:
            out["static_pose"] = static
        if with_markers:
            out["markers"] = self.markers(state, stamp)
        return out


def _set_xyz(msg: Any, values: Sequence[float]) -> None:
    msg.x, msg.y, msg.z = values


def _set_xyzw(msg: Any, values: Sequence[float]) -> None:
    msg.x, msg.y, msg.z, msg.w = values


class PublishedStateMessages:
    """The per-period messages of :class:`StateMessages`, built once and refilled in place.

    For a publisher that sends a state's messages every period and keeps none of them: rclpy
    serialises a message inside ``publish``, so the same objects can be refilled for the next
    period as soon as it returns. Compared with building fresh messages this saves every
    allocation but the dictionary it returns: the values are written into existing fields,
    the float sequences are ``array.array('d')`` buffers (which rclpy copies in one block
    instead of checking element by element), and one shared ``Time`` is every header's stamp.

    Whoever keeps messages after the call (a recorder's queue) must build fresh ones with
    :class:`StateMessages`: the content is the same (tests compare the two field by field).
    """

    def __init__(self, builder: StateMessages):
        self.builder = builder
        self.stamp = Time()
        stamp = self.stamp
        self._hook_pose = PoseStamped(header=Header(stamp=stamp, frame_id=builder.frame_id))
        self._hook_pose_trolley = PoseStamped(
            header=Header(stamp=stamp, frame_id=builder.trolley_frame_id)
        )
        self._hook_twist = TwistStamped(header=Header(stamp=stamp, frame_id=builder.frame_id))
        self._static_pose = PoseStamped(header=Header(stamp=stamp, frame_id=builder.frame_id))
        joints = len(builder.joint_names)
        self._joint_states = JointState(
            header=Header(stamp=stamp, frame_id=""),
            name=list(builder.joint_names),
            position=array.array("d", bytes(8 * joints)),
            velocity=array.array("d", bytes(8 * joints)),
            effort=[],
        )
        self._positions: array.array[float] = self._joint_states.position
        self._velocities: array.array[float] = self._joint_states.velocity
        self._rope_tensions = Float64MultiArray(
            layout=builder.tension_layout, data=array.array("d", bytes(8 * len(builder.span_names)))
        )
        self._tensions: array.array[float] = self._rope_tensions.data
        self._span_tensions = JointState(
            header=Header(stamp=stamp, frame_id=""),
            name=list(builder.span_names),
            position=[],
            velocity=[],
            effort=array.array("d", bytes(8 * len(builder.span_names))),
        )
        self._efforts: array.array[float] = self._span_tensions.effort
        self._slices = ReadoutLayout(len(builder.span_names)).slices
        # The messages with a static pose and without one (not computed: NaN), so that the
        # dictionary handed out never holds a message of an earlier period.
        self._with_static = {
            "hook_pose": self._hook_pose,
            "hook_pose_trolley": self._hook_pose_trolley,
            "hook_twist": self._hook_twist,
            "joint_states": self._joint_states,
            "span_tensions": self._span_tensions,
            "rope_tensions": self._rope_tensions,
            "static_pose": self._static_pose,
        }
        self._without_static = {k: v for k, v in self._with_static.items() if k != "static_pose"}
        self.topics: tuple[str, ...] = tuple(self._with_static)  # what state_messages fills
        self._applied_stamp = Time()
        self._applied_drum = JointState(
            header=Header(stamp=self._applied_stamp, frame_id=""),
            name=[DRUM_JOINT],
            position=[],
            velocity=array.array("d", bytes(8)),
            effort=[],
        )
        self._applied_travel = JointState(
            header=Header(stamp=self._applied_stamp, frame_id=""),
            name=[TROLLEY_JOINT, BRIDGE_JOINT],
            position=[],
            velocity=array.array("d", bytes(16)),
            effort=[],
        )

    def set_stamp(self, stamp_ns: int) -> None:
        """Set :attr:`stamp`, every reused state message's stamp (and that of any message
        built on it, as the node's odometry is), to ``stamp_ns``."""
        self.stamp.sec, self.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)

    def state_messages(self, state: CraneState, stamp_ns: int) -> dict[str, Any]:
        """:meth:`StateMessages.state_messages` without markers, in the reused messages.

        The dictionary is new on every call; the messages in it are this object's and are
        overwritten by the next call. The values come from the state's readout, one array
        (the fields the messages carry, each cut from it, are the same values).
        """
        self.set_stamp(stamp_ns)
        at = self._slices
        values = readout(state).tolist()
        orientation = values[at["hook_orientation"]]
        pose = self._hook_pose.pose
        _set_xyz(pose.position, values[at["hook_position"]])
        _set_xyzw(pose.orientation, orientation)
        pose = self._hook_pose_trolley.pose
        _set_xyz(pose.position, values[at["hook_position_trolley"]])
        _set_xyzw(pose.orientation, yawed(-values[at["bridge_angle"].start], orientation))
        twist = self._hook_twist.twist
        _set_xyz(twist.linear, values[at["hook_velocity"]])
        _set_xyz(twist.angular, values[at["hook_angular_velocity"]])
        positions, velocities = self._positions, self._velocities
        positions[0] = values[at["drum_angle"].start]
        velocities[0] = values[at["drum_speed"].start]
        positions[1:] = array.array("d", values[at["pulley_angles"]])
        velocities[1:] = array.array("d", values[at["pulley_speeds"]])
        tensions = array.array("d", values[at["span_tensions"]])
        self._efforts[:] = tensions
        self._tensions[:] = tensions
        static_position = values[at["static_position"]]
        static_orientation = values[at["static_orientation"]]
        if not math.isfinite(sum(static_position) + sum(static_orientation)):
            return dict(self._without_static)
        pose = self._static_pose.pose
        _set_xyz(pose.position, static_position)
        _set_xyzw(pose.orientation, static_orientation)
        return dict(self._with_static)

    def applied_drum_speed(self, command: float, stamp_ns: int) -> JointState:
        """:meth:`StateMessages.applied_drum_speed` in a reused message (shares its stamp with
        :meth:`applied_travel_speed`: publish one before refilling the other for a new step)."""
        self._applied_stamp.sec, self._applied_stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        self._applied_drum.velocity[0] = float(command)
        return self._applied_drum

    def applied_travel_speed(
        self, trolley_speed: float, bridge_speed: float, stamp_ns: int
    ) -> JointState:
        """:meth:`StateMessages.applied_travel_speed` in a reused message."""
        self._applied_stamp.sec, self._applied_stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        velocity = self._applied_travel.velocity
        velocity[0] = float(trolley_speed)
        velocity[1] = float(bridge_speed)
        return self._applied_travel


def published_values_finite(state: CraneState) -> bool:
    """True if every value the node's state topics carry for ``state`` is finite (the static
    pose excepted: not computed, it is NaN and left out).

    Cheaper than :meth:`CraneState.is_finite` on a lazily built state, which computes every
    field: the topics' values are the state's readout before its static pose, and a sum of
    finite doubles is finite (a NaN or an infinity anywhere makes it not, and so would an
    overflow, at values no crane reaches). A field added to a state topic (here or in
    :meth:`crane_dynamics.interface.tf.CraneFrames.fill_odometry`) is added to the readout.
    """
    return math.isfinite(sum(readout(state)[:-STATIC_POSE_READOUTS].tolist()))


def diagnostic_array(stamp: Time, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    return DiagnosticArray(header=Header(stamp=stamp), status=list(statuses))


def diagnostic_status(
    level: bytes, name: str, message: str, hardware_id: str, values: dict[str, Any]
) -> DiagnosticStatus:
    """A DiagnosticStatus (``level`` is ``DiagnosticStatus.OK``, ``WARN`` or ``ERROR``).

    Values become strings, floats with 6 significant digits.
    """

    def fmt(value: Any) -> str:
        if isinstance(value, float):
            return f"{value:.6g}"
        return str(value)

    return DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[KeyValue(key=k, value=fmt(v)) for k, v in values.items()],
    )
