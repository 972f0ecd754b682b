"""The crane on TF and as odometry: frame names, transforms and ``nav_msgs/Odometry``.

This module owns the node's TF tree and the ``hook_odom`` message. It builds messages only
(no publishers, no rclpy node); the node publishes them.

The tree (every name carries the node's ``frame_prefix``, e.g. ``crane1/``)::

    world                             frame_id: the world frame of every pose (REP 103)
    └── crane_bridge                  /tf: the bridge, turned by bridge_angle about z
        └── crane_trolley             /tf: the trolley, trolley_position along the bridge's x
            ├── hook_block            /tf at the publish rate: the pose on hook_pose_trolley
            │   └── pulley_<id>_axle  /tf_static: a movable pulley's shaft, fixed in the block
            ├── pulley_<id>_axle      /tf_static: a fixed pulley's shaft
            └── drum_axle             /tf_static: the drum's axis

The crane file's geometry is in the trolley frame; with the trolley and the bridge at 0 the
three upper frames coincide (:func:`crane_dynamics.interface.messages.trolley_pose`).

An ``_axle`` frame has its origin at the pulley's (drum's) centre and its z axis along the shaft,
so a joint angle on ``joint_states`` is a right-handed rotation about that z axis. The rotating
sheaves themselves (links ``pulley_<id>``, ``drum``) are frames of the robot description
(:mod:`crane_dynamics.interface.urdf`); ``robot_state_publisher`` turns ``joint_states`` into
them.

``hook_odom`` (REP 105): ``header.frame_id`` is ``frame_id``, ``child_frame_id`` the block frame;
the pose is the block's pose in ``frame_id``; the twist is in the *child* frame (block axes):
the centroid velocity and the angular velocity rotated into the block's axes. The covariances
are zero: the simulation knows its state exactly.

``tf2_msgs`` is not in every Python environment (the ROS 2 packages on PyPI lack it), so it is
imported only by :func:`tf_message_type`, which returns None where it is missing.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion, Transform, TransformStamped, Vector3
from nav_msgs.msg import Odometry
from scipy.spatial.transform import Rotation
from std_msgs.msg import Header

from crane_dynamics.interface.messages import (
    DEFAULT_BRIDGE_FRAME_ID,
    DEFAULT_TROLLEY_FRAME_ID,
    DRUM_JOINT,
    pulley_joint_name,
    yaw_quaternion,
    yawed,
)
from crane_dynamics.interface.qos import Qos
from crane_dynamics.model.config import Crane
from crane_dynamics.model.state import CraneState

TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"
ODOM_TOPIC = "hook_odom"
AXLE_SUFFIX = "_axle"

# tf2_ros's own profiles: /tf reliable keep-last 100; /tf_static latched (transient local,
# depth 1) so that a listener started later still gets the fixed frames.
TF_QOS = Qos(history="keep_last", depth=100, reliability="reliable", durability="volatile")
TF_STATIC_QOS = Qos(
    history="keep_last", depth=1, reliability="reliable", durability="transient_local"
)


def frame_prefix_for_namespace(namespace: str) -> str:
    """The default ``frame_prefix`` of a node in ``namespace``: ``/crane1`` -> ``crane1/``.

    The root namespace gives no prefix. TF frame ids never start with ``/``.
    """
    stripped = namespace.strip("/")
    return f"{stripped}/" if stripped else ""


def axle_frame(joint_name: str) -> str:
    """The fixed frame of a rotating part's shaft: ``pulley_6`` -> ``pulley_6_axle``."""
    return joint_name + AXLE_SUFFIX


def z_onto(direction: Sequence[float]) -> Rotation:
    """The rotation taking +z onto ``direction`` (the smallest such rotation)."""
    axis = np.asarray(direction, dtype=float)
    rotation, _ = Rotation.align_vectors([axis / np.linalg.norm(axis)], [[0.0, 0.0, 1.0]])
    return rotation


@dataclass(frozen=True)
class Mount:
    """Where a rotating part sits in its carrier: the axle frame's parent and placement.

    ``joint`` is its name on ``joint_states``; ``carrier`` is ``"trolley"`` or ``"block"``;
    ``rotation`` takes the axle frame's axes to the carrier's (z onto the shaft).
    """

    joint: str
    carrier: str
    centre: tuple[float, float, float]
    rotation: Rotation
    radius: float
    width: float


def mounts(crane: Crane, sheave_width: float) -> list[Mount]:
    """The drum and every pulley (reeving order) with their axle placements.

    ``sheave_width`` is the drawn thickness of a pulley; the drum's is its grooved length.
    """
    drum = crane.drum
    half_length = max(max(abs(lo), abs(hi)) for lo, hi in (end.groove_limits for end in drum.ends))
    out = [
        Mount(
            DRUM_JOINT,
            "trolley",
            _triple(drum.centre),
            z_onto(drum.axis),
            float(drum.pitch_radius),
            2.0 * half_length,
        )
    ]
    for pulley_id in crane.pulley_ids:
        pulley = crane.pulley(pulley_id)
        out.append(
            Mount(
                pulley_joint_name(pulley_id),
                "block" if pulley.on_block else "trolley",
                _triple(pulley.centre),
                z_onto(pulley.shaft),
                float(pulley.radius),
                sheave_width,
            )
        )
    return out


def into_body_axes(
    xyzw: Sequence[float] | np.ndarray, vector: Sequence[float] | np.ndarray
) -> tuple[float, float, float]:
    """``vector`` (world axes) in the axes of a body with orientation ``xyzw`` (body to world).

    That is R^T v for the rotation R of the unit quaternion, as the conjugate quaternion
    applied to v: t = 2 u x v, v' = v + w t + u x t with u = -(x, y, z). In plain floats:
    scipy's Rotation and numpy's cross cost some 100 us per call on 3-vectors, too much for
    every publish period.
    """
    ux, uy, uz = -float(xyzw[0]), -float(xyzw[1]), -float(xyzw[2])
    w = float(xyzw[3])
    vx, vy, vz = float(vector[0]), float(vector[1]), float(vector[2])
    tx, ty, tz = 2.0 * (uy * vz - uz * vy), 2.0 * (uz * vx - ux * vz), 2.0 * (ux * vy - uy * vx)
    return (
        vx + w * tx + (uy * tz - uz * ty),
        vy + w * ty + (uz * tx - ux * tz),
        vz + w * tz + (ux * ty - uy * tx),
    )


def static_frames(
    crane_or_mounts: Crane | Sequence[Mount],
    trolley_frame_id: str,
    block_frame_id: str,
    frame_prefix: str = "",
) -> list[tuple[str, str, tuple[float, float, float], tuple[float, float, float, float]]]:
    """The ``/tf_static`` transforms as (parent, child, translation, rotation x y z w): each
    axle frame (prefixed) in its carrier's frame (the trolley's or the block's, given with
    their prefix). The same values whether or not ``tf2_msgs`` is installed (a recorder
    encodes them itself where it is not)."""
    mount_list = (
        mounts(crane_or_mounts, 0.0) if isinstance(crane_or_mounts, Crane) else crane_or_mounts
    )
    out = []
    for mount in mount_list:
        parent = trolley_frame_id if mount.carrier == "trolley" else block_frame_id
        x, y, z, w = (float(v) for v in mount.rotation.as_quat())
        out.append(
            (parent, frame_prefix + axle_frame(mount.joint), _triple(mount.centre), (x, y, z, w))
        )
    return out


def _triple(values: Sequence[float]) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))


def _quaternion(xyzw: Sequence[float] | np.ndarray) -> Quaternion:
    return Quaternion(x=float(xyzw[0]), y=float(xyzw[1]), z=float(xyzw[2]), w=float(xyzw[3]))


def _vector(vec: Sequence[float] | np.ndarray) -> Vector3:
    return Vector3(x=float(vec[0]), y=float(vec[1]), z=float(vec[2]))


class CraneFrames:
    """Builds the crane's transforms and odometry for one crane and one set of frame names.

    Args:
        crane: the crane (its pulleys and drum give the static frames).
        frame_id, block_frame_id: the world and block frame names, without the prefix.
        frame_prefix: prepended to every frame name (see :func:`frame_prefix_for_namespace`).
        sheave_width: passed to :func:`mounts` (the static frames do not depend on it).
        trolley_frame_id, bridge_frame_id: the trolley's and the bridge's frame names.
    """

    def __init__(
        self,
        crane: Crane,
        frame_id: str,
        block_frame_id: str,
        frame_prefix: str = "",
        sheave_width: float = 0.08,
        *,
        trolley_frame_id: str = DEFAULT_TROLLEY_FRAME_ID,
        bridge_frame_id: str = DEFAULT_BRIDGE_FRAME_ID,
    ):
        self.prefix = frame_prefix
        self.frame_id = frame_prefix + frame_id
        self.block_frame_id = frame_prefix + block_frame_id
        self.trolley_frame_id = frame_prefix + trolley_frame_id
        self.bridge_frame_id = frame_prefix + bridge_frame_id
        self.mounts = mounts(crane, sheave_width)

    def frame(self, name: str) -> str:
        """A frame name with this node's prefix."""
        return self.prefix + name

    def travel_transforms(self, state: CraneState, stamp: Time) -> list[TransformStamped]:
        """``frame_id -> bridge`` (the slewing angle about z) and ``bridge -> trolley`` (the
        trolley's position along the bridge's x)."""
        header = Header(stamp=stamp, frame_id=self.frame_id)
        bridge = TransformStamped(
            header=header,
            child_frame_id=self.bridge_frame_id,
            transform=Transform(
                translation=Vector3(),
                rotation=_quaternion(yaw_quaternion(float(state.bridge_angle))),
            ),
        )
        trolley = TransformStamped(
            header=Header(stamp=stamp, frame_id=self.bridge_frame_id),
            child_frame_id=self.trolley_frame_id,
            transform=Transform(
                translation=Vector3(x=float(state.trolley_position)), rotation=Quaternion(w=1.0)
            ),
        )
        return [bridge, trolley]

    def block_transform(self, state: CraneState, stamp: Time) -> TransformStamped:
        """``trolley -> block_frame_id``: the block's pose relative to the trolley, exactly as
        on ``hook_pose_trolley``."""
        return TransformStamped(
            header=Header(stamp=stamp, frame_id=self.trolley_frame_id),
            child_frame_id=self.block_frame_id,
            transform=Transform(
                translation=_vector(state.hook_position_trolley),
                rotation=_quaternion(yawed(-float(state.bridge_angle), state.hook_orientation)),
            ),
        )

    def dynamic_transforms(self, state: CraneState, stamp: Time) -> list[TransformStamped]:
        """Everything the node puts on ``/tf`` with a state: bridge, trolley and block."""
        return [*self.travel_transforms(state, stamp), self.block_transform(state, stamp)]

    def static_transforms(self, stamp: Time) -> list[TransformStamped]:
        """Every ``_axle`` frame: the drum's and the fixed pulleys' in the trolley frame, the
        movable pulleys' in the block frame (:func:`static_frames`)."""
        return [
            TransformStamped(
                header=Header(stamp=stamp, frame_id=parent),
                child_frame_id=child,
                transform=Transform(translation=_vector(translation), rotation=_quaternion(xyzw)),
            )
            for parent, child, translation, xyzw in static_frames(
                self.mounts, self.trolley_frame_id, self.block_frame_id, self.prefix
            )
        ]

    def odometry(self, state: CraneState, stamp: Time) -> Odometry:
        """``hook_odom``: pose in ``frame_id``, twist in the block frame (REP 105)."""
        return self.fill_odometry(self.odometry_message(stamp), state)

    def odometry_message(self, stamp: Time) -> Odometry:
        """A ``hook_odom`` with this crane's frames and ``stamp`` (the object, not a copy),
        to be filled by :meth:`fill_odometry`: a publisher reuses it from period to period."""
        return Odometry(
            header=Header(stamp=stamp, frame_id=self.frame_id), child_frame_id=self.block_frame_id
        )

    def fill_odometry(self, msg: Odometry, state: CraneState) -> Odometry:
        """Write ``state``'s pose and twist into ``msg`` (see :meth:`odometry`); returns it."""
        orientation = state.hook_orientation.tolist()
        pose = msg.pose.pose
        pose.position.x, pose.position.y, pose.position.z = state.hook_position.tolist()
        quaternion = pose.orientation
        quaternion.x, quaternion.y, quaternion.z, quaternion.w = orientation
        twist = msg.twist.twist
        linear, angular = twist.linear, twist.angular
        linear.x, linear.y, linear.z = into_body_axes(orientation, state.hook_velocity.tolist())
        angular.x, angular.y, angular.z = into_body_axes(
            orientation, state.hook_angular_velocity.tolist()
        )
        return msg


def tf_message_type() -> type | None:
    """``tf2_msgs/msg/TFMessage``, or None where ``tf2_msgs`` is not installed."""
    try:
        module = importlib.import_module("tf2_msgs.msg")
    except ImportError:
        return None
    message_type: type | None = getattr(module, "TFMessage", None)
    return message_type


def tf_message(message_type: type, transforms: Sequence[TransformStamped]) -> Any:
    """A ``TFMessage`` (of the class :func:`tf_message_type` returned) holding ``transforms``."""
    return message_type(transforms=list(transforms))
