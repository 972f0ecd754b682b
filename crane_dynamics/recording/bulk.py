"""The recorded messages of many steps at once: the node's state topics, the complete state,
TF, the applied inputs and the commands, CDR-encoded in bulk from arrays.

Each of these messages has a fixed layout for one recording (its frame ids, joint names and
tension label are the crane's and the recorder's), so
:mod:`crane_dynamics.interface.fixed_cdr` encodes a whole batch of them from columns. The
values are those the node's message builders put in the same messages
(:class:`crane_dynamics.interface.messages.StateMessages`,
:class:`crane_dynamics.interface.tf.CraneFrames`): the same fields of the same state, the
same float operations in the same order (the yaw's sine and cosine from ``math``, as there),
so the bytes are those of the per-message path (tests compare them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from crane_dynamics.interface import fixed_cdr as fc
from crane_dynamics.interface.format import BRIDGE_JOINT, HOOK_JOINT, TROLLEY_JOINT
from crane_dynamics.interface.messages import (
    DRUM_JOINT,
    StateMessages,
    pulley_joint_name,
    tensions_label,
    yaw_quaternion,
)
from crane_dynamics.interface.tf import static_frames
from crane_dynamics.model.config import Crane
from crane_dynamics.recording.state_codec import LABEL, StateLayout

# The node's state topics in the order the recorder writes a state's messages; the complete
# state and /tf follow them.
HOOK_POSE, HOOK_POSE_TROLLEY, HOOK_TWIST = "hook_pose", "hook_pose_trolley", "hook_twist"
JOINT_STATES, ROPE_TENSIONS, STATIC_POSE, HOOK_ODOM = (
    "joint_states",
    "rope_tensions",
    "static_pose",
    "hook_odom",
)
STATE_TOPICS = (HOOK_POSE, HOOK_POSE_TROLLEY, HOOK_TWIST, JOINT_STATES, ROPE_TENSIONS, STATIC_POSE)
BULK_TOPICS = (*STATE_TOPICS, HOOK_ODOM)


@dataclass(frozen=True)
class Frames:
    """The frame ids a recording's messages carry (prefixed as the node's)."""

    world: str
    bridge: str
    trolley: str
    block: str
    prefix: str = ""


def _yaw_sin_cos(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sin and cos of half of each angle, with ``math`` as the per-message builders."""
    half = [0.5 * a for a in angles.tolist()]
    return (
        np.fromiter(map(math.sin, half), dtype=np.float64, count=len(half)),
        np.fromiter(map(math.cos, half), dtype=np.float64, count=len(half)),
    )


def yawed(yaw: np.ndarray, xyzw: np.ndarray) -> np.ndarray:
    """Row by row :func:`crane_dynamics.interface.messages.yawed`: each orientation turned by
    its ``yaw`` about z."""
    sz, cz = _yaw_sin_cos(yaw)
    x, y, z, w = xyzw[:, 0], xyzw[:, 1], xyzw[:, 2], xyzw[:, 3]
    return np.stack((cz * x - sz * y, cz * y + sz * x, cz * z + sz * w, cz * w - sz * z), axis=1)


def into_body_axes(xyzw: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """Row by row :func:`crane_dynamics.interface.tf.into_body_axes`."""
    ux, uy, uz, w = -xyzw[:, 0], -xyzw[:, 1], -xyzw[:, 2], xyzw[:, 3]
    vx, vy, vz = vector[:, 0], vector[:, 1], vector[:, 2]
    tx, ty, tz = 2.0 * (uy * vz - uz * vy), 2.0 * (uz * vx - ux * vz), 2.0 * (ux * vy - uy * vx)
    return np.stack(
        (
            vx + w * tx + (uy * tz - uz * ty),
            vy + w * ty + (uz * tx - ux * tz),
            vz + w * tz + (ux * ty - uy * tx),
        ),
        axis=1,
    )


class StateEncoder:
    """Encodes batches of states (complete state vectors) into their recorded messages."""

    def __init__(self, crane: Crane, layout: StateLayout, frames: Frames):
        self.layout = layout
        self.frames = frames
        spans = list(crane.span_names)
        joints = [DRUM_JOINT] + [pulley_joint_name(p) for p in crane.pulley_ids]
        self.layouts: dict[str, fc.FixedLayout] = {
            HOOK_POSE: fc.pose_stamped(frames.world),
            HOOK_POSE_TROLLEY: fc.pose_stamped(frames.trolley),
            HOOK_TWIST: fc.twist_stamped(frames.world),
            JOINT_STATES: fc.joint_state(joints),
            ROPE_TENSIONS: fc.float64_multi_array(
                [(tensions_label(spans), len(spans), len(spans))], len(spans)
            ),
            STATIC_POSE: fc.pose_stamped(frames.world),
            HOOK_ODOM: fc.odometry(frames.world, frames.block),
        }
        self.state_layout = fc.float64_multi_array(
            [(LABEL, layout.width, layout.width)], layout.width
        )
        self.tf_layout = fc.tf_message(
            [
                (frames.world, frames.bridge),
                (frames.bridge, frames.trolley),
                (frames.trolley, frames.block),
            ]
        )
        self.static = static_frames(crane, frames.trolley, frames.block, frames.prefix)
        self.static_layout = fc.tf_message([(parent, child) for parent, child, _, _ in self.static])

    @property
    def static_columns(self) -> np.ndarray:
        """The complete vector's columns of the static pose (NaN where not computed)."""
        slices = self.layout.slices()
        position, orientation = slices["static_position"][0], slices["static_orientation"][0]
        return np.r_[position, orientation]

    def static_tf(self, stamp_ns: int) -> bytes:
        """The ``/tf_static`` message: every axle frame, stamped ``stamp_ns``."""
        columns: dict[str, object] = {}
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        for i, (_, _, translation, rotation) in enumerate(self.static):
            name = f"transforms.{i}"
            columns[f"{name}.header.stamp.sec"] = sec
            columns[f"{name}.header.stamp.nanosec"] = nanosec
            columns[f"{name}.translation"] = translation
            columns[f"{name}.rotation"] = rotation
        return self.static_layout.encode(columns, 1)[0]

    def encode(
        self, stamps_ns: np.ndarray, matrix: np.ndarray, topics: Sequence[str]
    ) -> dict[str, list[bytes]]:
        """Every message of ``topics`` (of :data:`BULK_TOPICS`, and ``"state"`` and ``"tf"``)
        for states ``matrix`` (one complete vector a row) logged at ``stamps_ns``; one message
        per row."""
        n = len(stamps_ns)
        f = self.layout.decode_many(matrix)
        stamp = fc.stamp_columns(stamps_ns)
        position, orientation = f["hook_position"], f["hook_orientation"]
        out: dict[str, list[bytes]] = {}
        trolley_orientation = None
        if HOOK_POSE_TROLLEY in topics or "tf" in topics:
            trolley_orientation = yawed(-f["bridge_angle"], orientation)
        for name in topics:
            columns: dict[str, object]
            if name in (HOOK_POSE, STATIC_POSE):
                if name == HOOK_POSE:
                    columns = {"pose.position": position, "pose.orientation": orientation}
                else:
                    columns = {
                        "pose.position": f["static_position"],
                        "pose.orientation": f["static_orientation"],
                    }
            elif name == HOOK_POSE_TROLLEY:
                columns = {
                    "pose.position": f["hook_position_trolley"],
                    "pose.orientation": trolley_orientation,
                }
            elif name == HOOK_TWIST:
                columns = {
                    "twist.linear": f["hook_velocity"],
                    "twist.angular": f["hook_angular_velocity"],
                }
            elif name == JOINT_STATES:
                columns = {
                    "position": np.column_stack((f["drum_angle"], f["pulley_angles"])),
                    "velocity": np.column_stack((f["drum_speed"], f["pulley_speeds"])),
                }
            elif name == ROPE_TENSIONS:
                out[name] = self.layouts[name].encode({"data": f["span_tensions"]}, n)
                continue
            elif name == HOOK_ODOM:
                columns = {
                    "pose.pose.position": position,
                    "pose.pose.orientation": orientation,
                    "twist.twist.linear": into_body_axes(orientation, f["hook_velocity"]),
                    "twist.twist.angular": into_body_axes(orientation, f["hook_angular_velocity"]),
                }
            elif name == "state":
                out[name] = self.state_layout.encode({"data": matrix}, n)
                continue
            elif name == "tf":
                out[name] = self._tf(stamps_ns, f, trolley_orientation)
                continue
            else:
                raise KeyError(f"{name} is not a bulk-encoded topic")
            out[name] = self.layouts[name].encode({**stamp, **columns}, n)
        return out

    def _tf(
        self, stamps_ns: np.ndarray, f: dict[str, np.ndarray], block_rotation: object
    ) -> list[bytes]:
        """``/tf``: world -> bridge -> trolley -> block, as ``CraneFrames.dynamic_transforms``."""
        n = len(stamps_ns)
        sz, cz = _yaw_sin_cos(f["bridge_angle"])
        zeros = np.zeros(n)
        columns: dict[str, object] = {}
        for i in range(3):
            columns.update(fc.stamp_columns(stamps_ns, f"transforms.{i}.header.stamp"))
        columns["transforms.0.rotation"] = np.stack((zeros, zeros, sz, cz), axis=1)
        columns["transforms.1.translation"] = np.stack(
            (f["trolley_position"], zeros, zeros), axis=1
        )
        columns["transforms.1.rotation"] = (0.0, 0.0, 0.0, 1.0)
        columns["transforms.2.translation"] = f["hook_position_trolley"]
        columns["transforms.2.rotation"] = block_rotation
        return self.tf_layout.encode(columns, n)


class AppliedEncoder:
    """Encodes batches of applied inputs and commands into their recorded messages."""

    def __init__(self, drive: str):
        self.drive = drive
        self.drum = fc.joint_state([DRUM_JOINT], positions=False)
        self.travel = fc.joint_state([TROLLEY_JOINT, BRIDGE_JOINT], positions=False)
        self.height = fc.joint_state([HOOK_JOINT], velocities=False)
        self.height_rate = fc.joint_state([HOOK_JOINT])
        self.command = fc.float64()

    def encode(
        self, stamps_ns: np.ndarray, rows: np.ndarray, hook_height: bool
    ) -> tuple[list[bytes], list[bytes]]:
        """The drive's and the travel's messages of applied inputs logged at ``stamps_ns``,
        one row each: value, rate (NaN: none), trolley speed, bridge speed."""
        n = len(rows)
        stamp = fc.stamp_columns(stamps_ns)
        travel = self.travel.encode({**stamp, "velocity": rows[:, 2:4]}, n)
        if not hook_height:
            drive = self.drum.encode({**stamp, "velocity": rows[:, 0:1]}, n)
            return drive, travel
        with_rate = ~np.isnan(rows[:, 1])
        drive = [b""] * n
        for layout, keep in ((self.height_rate, with_rate), (self.height, ~with_rate)):
            index = np.flatnonzero(keep)
            if not index.size:
                continue
            columns: dict[str, object] = {
                "header.stamp.sec": stamp["header.stamp.sec"][index],
                "header.stamp.nanosec": stamp["header.stamp.nanosec"][index],
                "position": rows[index, 0:1],
            }
            if layout is self.height_rate:
                columns["velocity"] = rows[index, 1:2]
            for i, data in zip(index.tolist(), layout.encode(columns, index.size), strict=True):
                drive[i] = data
        return drive, travel

    def commands(self, values: np.ndarray) -> list[bytes]:
        """``drum_speed_cmd`` messages of drum-speed commands (rad/s)."""
        return self.command.encode({"data": values}, len(values))


class MarkerEncoder:
    """Encodes batches of states into ``markers`` messages, placed as
    :meth:`crane_dynamics.interface.messages.StateMessages.markers` places them (the same
    rotations, applied to all the batch's states at once)."""

    def __init__(self, builder: StateMessages, prototype: Any):
        self.builder = builder
        self.layout = fc.layout_of(prototype)
        self.count = len(prototype.markers)

    def encode(self, stamps_ns: np.ndarray, f: dict[str, np.ndarray]) -> list[bytes]:
        from scipy.spatial.transform import Rotation

        b = self.builder
        n = len(stamps_ns)
        columns: dict[str, Any] = {}
        stamp = fc.stamp_columns(stamps_ns)
        for i in range(self.count):
            columns[f"markers.{i}.header.stamp.sec"] = stamp["header.stamp.sec"]
            columns[f"markers.{i}.header.stamp.nanosec"] = stamp["header.stamp.nanosec"]
        block = Rotation.from_quat(f["hook_orientation"])
        origin = f["hook_position"]
        angle, along = f["bridge_angle"].tolist(), f["trolley_position"].tolist()
        trolley_origin = np.array(
            [(a * math.cos(t), a * math.sin(t), 0.0) for a, t in zip(along, angle, strict=True)]
        ).reshape(n, 3)
        trolley = Rotation.from_quat(
            np.array([yaw_quaternion(t) for t in angle], dtype=np.float64).reshape(n, 4)
        )
        for index, pulley in enumerate(b._pulleys):
            local = b._local_rotations[index]
            if pulley.on_block:
                centre = origin + block.apply(b._local_centres[index])
                quat = (block * local).as_quat()
            else:
                centre = trolley_origin + trolley.apply(b._local_centres[index])
                quat = (trolley * local).as_quat()
            columns[f"markers.{index}.pose"] = np.column_stack((centre, quat))
        drum = len(b._pulleys)
        drum_centre = trolley_origin + trolley.apply(b._drum_pose[0])
        drum_quat = (trolley * Rotation.from_quat(b._drum_pose[1])).as_quat()
        columns[f"markers.{drum}.pose"] = np.column_stack((drum_centre, drum_quat))
        rope = drum + 1
        starts, ends = f["span_starts"], f["span_ends"]
        columns[f"markers.{rope}.points"] = np.stack((starts, ends), axis=2).reshape(n, -1)
        limit = b.crane.limits.max_tension
        if math.isfinite(limit) and limit > 0.0:
            ratio = np.minimum(np.maximum(f["span_tensions"] / limit, 0.0), 1.0)
            colour = np.stack(
                (ratio, 1.0 - ratio, np.zeros_like(ratio), np.ones_like(ratio)), axis=2
            )
            columns[f"markers.{rope}.colors"] = np.repeat(colour, 2, axis=1).reshape(n, -1)
        return self.layout.encode(columns, n)
