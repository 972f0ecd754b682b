"""The ROS layer over :mod:`crane_dynamics.recording.writer`: rclpy messages in, CDR out.

Messages are serialised and deserialised with ``rclpy.serialization`` (the same CDR the rmw
puts on the wire); type names are ``pkg/msg/Type``; QoS profiles convert to and from rclpy's.
"""

from __future__ import annotations

import importlib
from functools import lru_cache
from typing import Any

from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)
from rclpy.serialization import deserialize_message, serialize_message

from crane_dynamics.recording.msgdefs import split_type_name
from crane_dynamics.recording.qos import INFINITE_DURATION_NS, Qos
from crane_dynamics.recording.writer import McapRos2Writer

__all__ = ["RosWriter", "deserialize", "message_class", "qos_from_rclpy", "qos_to_rclpy",
           "serialize", "type_name_of"]


def type_name_of(msg: Any) -> str:
    """``pkg/msg/Type`` of a message instance or class."""
    cls = msg if isinstance(msg, type) else type(msg)
    package = cls.__module__.split(".")[0]
    return f"{package}/msg/{cls.__name__}"


@lru_cache(maxsize=None)
def message_class(type_name: str) -> type:
    """The rclpy message class for ``pkg/msg/Type`` (or ``pkg/Type``)."""
    package, namespace, name = split_type_name(type_name)
    try:
        module = importlib.import_module(f"{package}.{namespace}")
        return getattr(module, name)  # type: ignore[no-any-return]
    except (ImportError, AttributeError):
        raise LookupError(f"message type {type_name} is not installed") from None


@lru_cache(maxsize=None)
def _trimmer(type_name: str) -> Any:
    """A function giving the true CDR length of ``type_name`` messages, or None if not needed.

    rmw_fastrtps (Jazzy) ``rmw_serialize`` reports the *estimated* serialized size as the
    buffer length, which for types holding a sequence of strings (``sensor_msgs/JointState``
    ``name``) is larger than the data: the bytes after the message are uninitialised. Strict
    readers (rosbags) then refuse the message. For such types the end of the message is found
    with rosbags' CDR deserializer (the reference reader we test against) and the tail dropped.
    """
    from crane_dynamics.recording.msgdefs import full_definition

    try:
        definition = full_definition(type_name)
    except (LookupError, ValueError):
        return None
    if not any(line.split()[:1] in (["string[]"], ["wstring[]"])
               for line in definition.splitlines()):
        return None
    try:
        from rosbags.typesys import Stores, get_typestore

        store = get_typestore(Stores.ROS2_JAZZY)
        msgdef = store.get_msgdef(type_name)
    except Exception:  # noqa: BLE001 - type unknown to rosbags: keep rclpy's bytes
        return None

    def true_length(data: bytes) -> int:
        func = msgdef.deserialize_cdr_le if data[1] else msgdef.deserialize_cdr_be
        _, pos = func(memoryview(data)[4:], 0, msgdef.cls, store)
        return 4 + int(pos)

    return true_length


_JOINT_STATE_ENDS: dict[tuple[Any, ...], int] = {}


def _joint_state_key(msg: Any) -> tuple[Any, ...] | None:
    """What a JointState's CDR length depends on: its strings and the array lengths."""
    if type(msg).__name__ != "JointState" or type(msg).__module__.split(".")[0] != "sensor_msgs":
        return None
    return (msg.header.frame_id, tuple(msg.name), len(msg.position), len(msg.velocity),
            len(msg.effort))


def serialize(msg: Any) -> bytes:
    """CDR bytes of an rclpy message (``rclpy.serialization``), without a garbage tail."""
    data: bytes = serialize_message(msg)
    trim = _trimmer(type_name_of(msg))
    if trim is not None:
        # The true length depends only on the strings and sequence lengths; for JointState
        # (the node's type with a string sequence) it is cached per shape.
        key = _joint_state_key(msg)
        end = _JOINT_STATE_ENDS.get(key) if key is not None else None
        if end is None:
            end = trim(data)
            if key is not None and len(_JOINT_STATE_ENDS) < 1024:
                _JOINT_STATE_ENDS[key] = end
        if end < len(data):
            data = data[:end]
    return data


def deserialize(data: bytes, type_name: str) -> Any:
    """An rclpy message from CDR bytes."""
    return deserialize_message(data, message_class(type_name))


def _ns(duration: Duration) -> int:
    value = int(duration.nanoseconds)
    return INFINITE_DURATION_NS if value >= INFINITE_DURATION_NS else value


def qos_from_rclpy(profile: QoSProfile) -> Qos:
    """The recorded form of an rclpy QoS profile."""
    return Qos(history=profile.history.short_key, depth=int(profile.depth),
               reliability=profile.reliability.short_key,
               durability=profile.durability.short_key,
               deadline_ns=_ns(profile.deadline), lifespan_ns=_ns(profile.lifespan),
               liveliness=profile.liveliness.short_key,
               liveliness_lease_duration_ns=_ns(profile.liveliness_lease_duration),
               avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def qos_to_rclpy(qos: Qos) -> QoSProfile:
    """An rclpy profile that offers what was recorded (unknown policies -> system default)."""
    def policy(enum: Any, name: str) -> Any:
        return enum.get_from_short_key(name) if name in enum.short_keys() else \
            enum.SYSTEM_DEFAULT

    history = policy(HistoryPolicy, qos.history)
    return QoSProfile(
        history=history, depth=max(int(qos.depth), 1),
        reliability=policy(ReliabilityPolicy, qos.reliability),
        durability=policy(DurabilityPolicy, qos.durability),
        deadline=Duration(nanoseconds=qos.deadline_ns if qos.deadline_ns < INFINITE_DURATION_NS
                          else 0),
        lifespan=Duration(nanoseconds=qos.lifespan_ns if qos.lifespan_ns < INFINITE_DURATION_NS
                          else 0),
        liveliness=policy(LivelinessPolicy, qos.liveliness),
        liveliness_lease_duration=Duration(
            nanoseconds=qos.liveliness_lease_duration_ns
            if qos.liveliness_lease_duration_ns < INFINITE_DURATION_NS else 0),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


class RosWriter:
    """Record rclpy messages into a :class:`McapRos2Writer`; topics register on first use."""

    def __init__(self, writer: McapRos2Writer):
        self.writer = writer

    def add_topic(self, topic: str, msg_type: type | str, qos: QoSProfile | Qos | None = None
                  ) -> None:
        type_name = msg_type if isinstance(msg_type, str) else type_name_of(msg_type)
        if qos is None:
            profiles: tuple[Qos, ...] = (Qos(),)
        elif isinstance(qos, Qos):
            profiles = (qos,)
        else:
            profiles = (qos_from_rclpy(qos),)
        self.writer.add_topic(topic, type_name, profiles)

    def write(self, topic: str, msg: Any, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        if topic not in self.writer.topics:
            self.add_topic(topic, type(msg))
        self.writer.write(topic, serialize(msg), log_time_ns, publish_time_ns)
