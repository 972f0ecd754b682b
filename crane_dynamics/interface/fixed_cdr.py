"""Bulk CDR of fixed-layout messages: many messages of one shape encoded or decoded at once.

The CDR of a message whose strings and sequence lengths are fixed (a ``PoseStamped`` of one
frame, a ``JointState`` of fixed joint names, a ``Float64MultiArray`` of one layout, a
``TFMessage`` of fixed frames) is one byte pattern with its numbers at fixed offsets. A
:class:`FixedLayout` is that pattern: the constant bytes, and named slots (a stamp's seconds,
a position's three doubles) at their offsets, as a numpy structured dtype. Encoding fills an
``(n,)`` record array from columns and cuts it into ``n`` messages; decoding joins ``n``
messages, checks in one comparison that every constant byte (encapsulation header, strings,
lengths, padding) is the pattern's, and returns the columns.

The bytes are exactly those of the per-message encoder (:mod:`crane_dynamics.interface.cdr`,
mcap_ros2's): little-endian CDR with the 4-byte encapsulation header, each primitive aligned
to its size from the end of the header, strings as a length (with the terminating NUL) then
the bytes and the NUL, a sequence as its count then its elements (no alignment for an empty
one), no trailing padding. Tests compare both encoders byte for byte and decode the bulk bytes
with rosbags and mcap_ros2.

The builders below (:func:`pose_stamped`, :func:`joint_state`, ...) give the layouts of the
types the package records; their slot names are the message's dotted field paths.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from functools import cached_property
from typing import Any

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian, no options


class LayoutMismatch(ValueError):
    """Messages that are not of a layout (another length, string or sequence length)."""

    def __init__(self, index: int, reason: str):
        super().__init__(f"message {index}: {reason}")
        self.index = index


class FixedLayout:
    """The CDR pattern of one message shape (see the module docstring).

    Build it field by field in the message's order (:meth:`int32`, :meth:`float64`,
    :meth:`string`, ...), then :meth:`encode` / :meth:`decode`.
    """

    def __init__(self, type_name: str):
        self.type_name = type_name
        self._payload = bytearray()
        # name -> (numpy format, offset in the message, element count; None: a scalar)
        self._slots: dict[str, tuple[str, int, int | None]] = {}

    # -- building --------------------------------------------------------------------------
    def _align(self, size: int) -> None:
        self._payload += bytes(-len(self._payload) % size)

    def _slot(self, name: str, fmt: str, size: int, count: int | None) -> FixedLayout:
        if name in self._slots:
            raise ValueError(f"slot {name!r} twice in {self.type_name}")
        if count == 0:
            return self  # an empty array: nothing is written, not even alignment
        self._align(size)
        self._slots[name] = (fmt, len(ENCAPSULATION) + len(self._payload), count)
        self._payload += bytes(size * (count or 1))
        return self

    def int32(self, name: str) -> FixedLayout:
        return self._slot(name, "<i4", 4, None)

    def uint32(self, name: str) -> FixedLayout:
        return self._slot(name, "<u4", 4, None)

    def float64(self, name: str, count: int | None = None) -> FixedLayout:
        """A double (``count`` None), or an array of ``count`` consecutive doubles."""
        return self._slot(name, "<f8", 8, count)

    def constant_uint32(self, value: int) -> FixedLayout:
        self._align(4)
        self._payload += struct.pack("<I", int(value))
        return self

    def constant_bytes(self, data: bytes) -> FixedLayout:
        """Unaligned constant bytes (a bool, an octet)."""
        self._payload += bytes(data)
        return self

    def string(self, text: str) -> FixedLayout:
        data = text.encode("utf-8")
        self.constant_uint32(len(data) + 1)
        self._payload += data + b"\0"
        return self

    def strings(self, texts: Sequence[str]) -> FixedLayout:
        """A ``string[]``: its count, then each string."""
        self.constant_uint32(len(texts))
        for text in texts:
            self.string(text)
        return self

    def float64_sequence(self, name: str, count: int) -> FixedLayout:
        """A ``float64[]`` of ``count`` values."""
        self.constant_uint32(count)
        return self.float64(name, count)

    def stamp(self, name: str = "header.stamp") -> FixedLayout:
        """A ``builtin_interfaces/Time``: slots ``<name>.sec`` and ``<name>.nanosec``."""
        return self.int32(f"{name}.sec").uint32(f"{name}.nanosec")

    def header(self, frame_id: str, name: str = "header") -> FixedLayout:
        """A ``std_msgs/Header`` of a fixed ``frame_id``."""
        return self.stamp(f"{name}.stamp").string(frame_id)

    # -- the pattern -----------------------------------------------------------------------
    @cached_property
    def size(self) -> int:
        """Bytes per message, the encapsulation header included."""
        return len(ENCAPSULATION) + len(self._payload)

    @cached_property
    def template(self) -> np.ndarray:
        """The message's bytes with every slot zero, as ``(size,)`` uint8."""
        return np.frombuffer(ENCAPSULATION + bytes(self._payload), dtype=np.uint8)

    @cached_property
    def dtype(self) -> np.dtype:
        names = list(self._slots)
        formats = [
            fmt if count is None else (fmt, (count,)) for fmt, _, count in self._slots.values()
        ]
        offsets = [offset for _, offset, _ in self._slots.values()]
        return np.dtype(
            {"names": names, "formats": formats, "offsets": offsets, "itemsize": self.size}
        )

    @cached_property
    def _constant(self) -> np.ndarray:
        """True at the bytes no slot covers."""
        mask = np.ones(self.size, dtype=bool)
        for fmt, offset, count in self._slots.values():
            mask[offset : offset + int(fmt[-1]) * (count or 1)] = False
        return mask

    @property
    def slots(self) -> tuple[str, ...]:
        return tuple(self._slots)

    # -- encoding and decoding -------------------------------------------------------------
    def records(self, n: int) -> np.ndarray:
        """``n`` messages of the pattern with zero slots, as an ``(n,)`` record array to fill."""
        out = np.empty(n, dtype=self.dtype)
        out.view(np.uint8).reshape(n, self.size)[:] = self.template
        return out

    def encode(self, columns: Mapping[str, Any], n: int) -> list[bytes]:
        """``n`` messages: each slot from ``columns`` (an array of ``n`` values, or of shape
        ``(n, count)``, or one value for all); a slot not given stays zero."""
        records = self.records(n)
        for name, values in columns.items():
            records[name] = values
        return self.split(records)

    def split(self, records: np.ndarray) -> list[bytes]:
        """The messages of a filled record array, one ``bytes`` each."""
        blob = records.tobytes()
        size = self.size
        return [blob[i : i + size] for i in range(0, len(blob), size)]

    def decode(self, messages: Sequence[bytes]) -> np.ndarray:
        """The ``(n,)`` record array of ``messages``; :class:`LayoutMismatch` (naming the first
        message that differs) if one is not of this pattern."""
        size = self.size
        lengths = np.fromiter(map(len, messages), dtype=np.int64, count=len(messages))
        wrong = np.flatnonzero(lengths != size)
        if wrong.size:
            i = int(wrong[0])
            raise LayoutMismatch(i, f"{lengths[i]} bytes, the layout has {size}")
        if not len(messages):
            return np.zeros(0, dtype=self.dtype)
        raw = np.frombuffer(b"".join(messages), dtype=np.uint8).reshape(len(messages), size)
        return self.decode_matrix(raw)

    def decode_matrix(self, raw: np.ndarray) -> np.ndarray:
        """:meth:`decode` of messages given as the rows of an ``(n, size)`` uint8 matrix."""
        if raw.ndim != 2 or raw.shape[1] != self.size:
            raise LayoutMismatch(0, f"{raw.shape[-1]} bytes, the layout has {self.size}")
        mask = self._constant
        differs = np.flatnonzero((raw[:, mask] != self.template[mask]).any(axis=1))
        if differs.size:
            raise LayoutMismatch(int(differs[0]), f"not a {self.type_name} of this layout")
        raw = np.ascontiguousarray(raw)
        if not raw.flags.writeable:  # a view of a read-only buffer: the caller keeps a copy
            raw = raw.copy()
        return raw.reshape(-1).view(self.dtype)


def stamp_columns(stamp_ns: np.ndarray, name: str = "header.stamp") -> dict[str, np.ndarray]:
    """A stamp's slots from integer nanoseconds (exact, as ``messages.stamp_from_ns``)."""
    sec, nanosec = np.divmod(np.asarray(stamp_ns, dtype=np.int64), 1_000_000_000)
    return {f"{name}.sec": sec, f"{name}.nanosec": nanosec}


def stamp_ns_of(records: np.ndarray, name: str = "header.stamp") -> np.ndarray:
    """Integer nanoseconds of a decoded stamp."""
    sec = records[f"{name}.sec"].astype(np.int64)
    return sec * 1_000_000_000 + records[f"{name}.nanosec"].astype(np.int64)


# -- the layouts of the recorded types -----------------------------------------------------


def float64() -> FixedLayout:
    """``std_msgs/msg/Float64``: slot ``data``."""
    return FixedLayout("std_msgs/msg/Float64").float64("data")


def pose_stamped(frame_id: str) -> FixedLayout:
    """``geometry_msgs/msg/PoseStamped``: ``pose.position`` (3), ``pose.orientation`` (4)."""
    return (
        FixedLayout("geometry_msgs/msg/PoseStamped")
        .header(frame_id)
        .float64("pose.position", 3)
        .float64("pose.orientation", 4)
    )


def twist_stamped(frame_id: str) -> FixedLayout:
    """``geometry_msgs/msg/TwistStamped``: ``twist.linear`` (3), ``twist.angular`` (3)."""
    return (
        FixedLayout("geometry_msgs/msg/TwistStamped")
        .header(frame_id)
        .float64("twist.linear", 3)
        .float64("twist.angular", 3)
    )


def joint_state(
    names: Sequence[str],
    positions: bool = True,
    velocities: bool = True,
    efforts: bool = False,
    frame_id: str = "",
) -> FixedLayout:
    """``sensor_msgs/msg/JointState`` of fixed joint names; each of ``position``,
    ``velocity``, ``effort`` holds one value per joint or none."""
    n = len(names)
    return (
        FixedLayout("sensor_msgs/msg/JointState")
        .header(frame_id)
        .strings(names)
        .float64_sequence("position", n if positions else 0)
        .float64_sequence("velocity", n if velocities else 0)
        .float64_sequence("effort", n if efforts else 0)
    )


def float64_multi_array(
    dims: Sequence[tuple[str, int, int]], count: int, data_offset: int = 0
) -> FixedLayout:
    """``std_msgs/msg/Float64MultiArray`` of one layout (``(label, size, stride)`` per
    dimension) and ``count`` values: slot ``data``."""
    layout = FixedLayout("std_msgs/msg/Float64MultiArray").constant_uint32(len(dims))
    for label, size, stride in dims:
        layout.string(label).constant_uint32(size).constant_uint32(stride)
    return layout.constant_uint32(data_offset).float64_sequence("data", count)


def odometry(frame_id: str, child_frame_id: str) -> FixedLayout:
    """``nav_msgs/msg/Odometry``: ``pose.pose.position`` (3), ``pose.pose.orientation`` (4),
    ``pose.covariance`` (36), ``twist.twist.linear``, ``twist.twist.angular`` (3 each),
    ``twist.covariance`` (36)."""
    return (
        FixedLayout("nav_msgs/msg/Odometry")
        .header(frame_id)
        .string(child_frame_id)
        .float64("pose.pose.position", 3)
        .float64("pose.pose.orientation", 4)
        .float64("pose.covariance", 36)
        .float64("twist.twist.linear", 3)
        .float64("twist.twist.angular", 3)
        .float64("twist.covariance", 36)
    )


def tf_message(frames: Sequence[tuple[str, str]]) -> FixedLayout:
    """``tf2_msgs/msg/TFMessage`` of one transform per ``(parent, child)`` frame pair: slots
    ``transforms.<i>.header.stamp.sec``/``.nanosec``, ``transforms.<i>.translation`` (3) and
    ``transforms.<i>.rotation`` (4, x y z w)."""
    layout = FixedLayout("tf2_msgs/msg/TFMessage").constant_uint32(len(frames))
    for i, (parent, child) in enumerate(frames):
        name = f"transforms.{i}"
        layout.header(parent, f"{name}.header").string(child)
        layout.float64(f"{name}.translation", 3).float64(f"{name}.rotation", 4)
    return layout


# -- any message of fixed strings and lengths, from a prototype -------------------------------

_PRIMITIVE_SLOTS = {
    "double": ("<f8", 8),
    "float": ("<f4", 4),
    "int32": ("<i4", 4),
    "uint32": ("<u4", 4),
    "int64": ("<i8", 8),
    "uint64": ("<u8", 8),
    "int16": ("<i2", 2),
    "uint16": ("<u2", 2),
}
_ONE_BYTE = frozenset({"boolean", "octet", "uint8", "int8", "char"})


def _element_type(kind: str) -> tuple[str, bool]:
    """``sequence<T>``/``sequence<T, N>`` -> (T, True); ``T[N]`` -> (T, False)."""
    if kind.startswith("sequence<"):
        return kind[len("sequence<") :].rsplit(">", 1)[0].split(",")[0].strip(), True
    return kind.split("[", 1)[0], False


def _uniform_float(msg: Any) -> tuple[str, int] | None:
    """(format, count) if every field of ``msg`` (recursively) is a double, or every one a
    float: such a struct lies in the CDR as one array (a Point, a Pose, a ColorRGBA)."""
    kinds: list[str] = []

    def walk(value: Any) -> bool:
        for name, kind in value.get_fields_and_field_types().items():
            if "/" in kind and "<" not in kind and "[" not in kind:
                if not walk(getattr(value, name)):
                    return False
            elif kind in ("double", "float"):
                kinds.append(kind)
            else:
                return False
        return True

    if not walk(msg) or not kinds or len(set(kinds)) != 1:
        return None
    fmt, _ = _PRIMITIVE_SLOTS[kinds[0]]
    return fmt, len(kinds)


def layout_of(msg: Any, type_name: str | None = None) -> FixedLayout:
    """The layout of messages shaped like ``msg`` (a generated rclpy message): its strings,
    one-byte fields and sequence lengths fixed as they are in ``msg``; every other number a
    slot named by its dotted path (``markers.3.pose.position``; a struct of doubles only, or
    of floats only, is one array slot, and so is a sequence of them:
    ``markers.14.points`` of shape ``(3 * len,)``).

    The template is ``msg``'s own encoding, so a slot not filled keeps ``msg``'s value.
    """
    from crane_dynamics.interface.cdr import serialize
    from crane_dynamics.interface.topics import type_name_of

    layout = FixedLayout(type_name or type_name_of(msg))

    def nested(value: Any, path: str) -> None:
        uniform = _uniform_float(value)
        if uniform is not None:
            fmt, count = uniform
            layout._slot(path, fmt, int(fmt[-1]), count)
            return
        for name, kind in value.get_fields_and_field_types().items():
            field(getattr(value, name), kind, f"{path}.{name}" if path else name)

    def primitive(value: Any, kind: str, path: str) -> None:
        if kind == "string":
            layout.string(value)
        elif kind in _ONE_BYTE:
            if isinstance(value, bytes):
                layout.constant_bytes(value[:1])
            elif isinstance(value, str):
                layout.constant_bytes(value.encode("latin-1")[:1])
            else:
                layout.constant_bytes(struct.pack("<B" if kind != "int8" else "<b", int(value)))
        elif kind in _PRIMITIVE_SLOTS:
            fmt, size = _PRIMITIVE_SLOTS[kind]
            layout._slot(path, fmt, size, None)
        else:
            raise ValueError(f"{path}: no fixed layout for a field of type {kind}")

    def field(value: Any, kind: str, path: str) -> None:
        if "<" not in kind and "[" not in kind:
            if "/" in kind:
                nested(value, path)
            else:
                primitive(value, kind, path)
            return
        element, counted = _element_type(kind)
        items = list(value)
        if counted:
            layout.constant_uint32(len(items))
        if not items:
            return
        if element in _ONE_BYTE:
            for item in items:
                primitive(item, element, path)
        elif element in _PRIMITIVE_SLOTS:
            fmt, size = _PRIMITIVE_SLOTS[element]
            layout._slot(path, fmt, size, len(items))
        elif "/" in element:
            uniform = _uniform_float(items[0])
            if uniform is not None:
                fmt, count = uniform
                layout._slot(path, fmt, int(fmt[-1]), count * len(items))
            else:
                for i, item in enumerate(items):
                    nested(item, f"{path}.{i}")
        else:
            for item in items:
                primitive(item, element, path)

    nested(msg, "")
    encoded = serialize(msg)
    if len(encoded) != layout.size:
        raise ValueError(
            f"layout of {layout.type_name}: {layout.size} bytes, encoded {len(encoded)}"
        )
    layout.__dict__["template"] = np.frombuffer(encoded, dtype=np.uint8)
    return layout
