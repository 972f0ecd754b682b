"""CDR serialisation of the package's messages: exact bytes, from the schema the file records.

Messages are encoded with mcap_ros2's encoder (``mcap_ros2._dynamic.serialize_dynamic``, what
``mcap_ros2.writer`` uses), built from the same complete ``ros2msg`` definition that the
recorder writes as the channel's schema, so that every reader decoding with that schema
(rosbags, Foxglove, ``ros2 bag``) consumes every byte. Why not ``rclpy.serialization``:
rmw_fastrtps (Jazzy) returns its *estimated* buffer size, leaving uninitialised bytes after the
message (every ``JointState``, whose string sequence it over-estimates) and in the alignment
padding; strict readers refuse such messages.

mcap_ros2 reads fields by name from mappings or attributes. Generated rclpy message classes
hold some fields in other Python types than it expects (``byte`` as a 1-byte ``bytes``,
``char`` as a 1-character ``str``, fixed-size arrays as numpy arrays); :class:`_Fields` hands
them over as ints and lists. No encoding is done here.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import Any

import numpy as np

from crane_dynamics.interface.msgdefs import full_definition
from crane_dynamics.interface.topics import type_name_of


class _Fields:
    """A generated message as mcap_ros2's encoder reads it: ``fields[name]``."""

    __slots__ = ("_msg", "_types")

    def __init__(self, msg: Any):
        self._msg = msg
        self._types: dict[str, str] = msg.get_fields_and_field_types()

    def __getitem__(self, name: str) -> Any:
        kind = self._types.get(name)
        if kind is None:
            raise KeyError(name)
        return _plain(getattr(self._msg, name), kind)


def _plain(value: Any, kind: str) -> Any:
    """``value`` of a field of IDL type ``kind`` in the Python type mcap_ros2 writes."""
    if hasattr(value, "get_fields_and_field_types"):
        return _Fields(value)
    if kind == "octet":
        return value[0]  # rclpy: bytes of length 1
    if kind == "char":
        return ord(value) if isinstance(value, str) else value
    if isinstance(value, np.ndarray):
        value = value.tolist()  # fixed-size arrays
    if isinstance(value, list):
        item_kind = (
            kind.split("<", 1)[1].rsplit(">", 1)[0].split(",")[0]
            if "<" in kind
            else kind.split("[", 1)[0]
        )
        return [_plain(item, item_kind) for item in value]
    return value


@cache
def encoder(type_name: str) -> Callable[[Any], bytes]:
    """The encoder of ``pkg/msg/Type`` messages, from its installed complete definition."""
    from mcap_ros2._dynamic import serialize_dynamic

    encoders = serialize_dynamic(type_name, full_definition(type_name))
    encode = encoders[type_name]

    def serialize(msg: Any) -> bytes:
        return bytes(encode(_Fields(msg)))

    return serialize


def serialize(msg: Any) -> bytes:
    """The CDR bytes (little-endian, with the 4-byte encapsulation header) of ``msg``."""
    return encoder(type_name_of(msg))(msg)
