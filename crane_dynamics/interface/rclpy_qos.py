"""QoS profiles between the plain :class:`~crane_dynamics.interface.qos.Qos` data and rclpy.

The one module of the interface layer that imports rclpy: the node and ``replay`` use it; the
recording format and the analysis do not.
"""

from __future__ import annotations

from typing import Any

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from crane_dynamics.interface.qos import INFINITE_DURATION_NS, Qos


def _duration_ns(duration: Any) -> int:
    value = int(duration.nanoseconds)
    return INFINITE_DURATION_NS if value >= INFINITE_DURATION_NS else value


def from_rclpy(profile: QoSProfile) -> Qos:
    """The recorded form of an rclpy QoS profile."""
    return Qos(
        history=profile.history.short_key,
        depth=int(profile.depth),
        reliability=profile.reliability.short_key,
        durability=profile.durability.short_key,
        deadline_ns=_duration_ns(profile.deadline),
        lifespan_ns=_duration_ns(profile.lifespan),
        liveliness=profile.liveliness.short_key,
        liveliness_lease_duration_ns=_duration_ns(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def to_rclpy(qos: Qos) -> QoSProfile:
    """An rclpy profile that offers ``qos`` (unknown policies -> system default)."""

    def policy(enum: Any, name: str) -> Any:
        return enum.get_from_short_key(name) if name in enum.short_keys() else enum.SYSTEM_DEFAULT

    def duration(ns: int) -> Duration:
        return Duration(nanoseconds=ns if ns < INFINITE_DURATION_NS else 0)

    return QoSProfile(
        history=policy(HistoryPolicy, qos.history),
        depth=max(int(qos.depth), 1),
        reliability=policy(ReliabilityPolicy, qos.reliability),
        durability=policy(DurabilityPolicy, qos.durability),
        deadline=duration(qos.deadline_ns),
        lifespan=duration(qos.lifespan_ns),
        liveliness=policy(LivelinessPolicy, qos.liveliness),
        liveliness_lease_duration=duration(qos.liveliness_lease_duration_ns),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions,
    )
