"""QoS profiles as rosbag2 records them in the MCAP channel metadata ``offered_qos_profiles``.

rosbag2 on Jazzy (bag metadata version 9) writes a YAML list with one mapping per publisher::

    - history: keep_last
      depth: 10
      reliability: reliable
      durability: volatile
      deadline: {sec: 0, nsec: 0}
      lifespan: {sec: 0, nsec: 0}
      liveliness: system_default
      liveliness_lease_duration: {sec: 0, nsec: 0}
      avoid_ros_namespace_conventions: false

The policy names are the rmw short names (``rmw_qos_*_policy_to_str``). Version 9 readers parse
the names only when the file also carries the ``rosbag2`` metadata record saying ``version: 9``
(without it they assume version 8, integers); the writer writes that record. The YAML is produced
by PyYAML from plain dicts, never by hand.

The node's profiles (:data:`STATE`, :data:`COMMAND`, :data:`CLOCK`) are defined here as plain
data; :mod:`crane_dynamics.interface.rclpy_qos` converts them (the one module of the layer
that imports rclpy).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import yaml

HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
# Index = the rmw enum value (liveliness 2 is the removed manual_by_node).
LIVELINESS = (
    "system_default",
    "automatic",
    "manual_by_node",
    "manual_by_topic",
    "unknown",
    "best_available",
)

INFINITE_DURATION_NS = 9223372036854775807  # RMW_DURATION_INFINITE, {9223372036, 854775807}


def _duration(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


@dataclass(frozen=True)
class Qos:
    """One offered QoS profile. Durations in integer nanoseconds; 0 means unspecified."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: str = "system_default"
    liveliness_lease_duration_ns: int = 0
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        for name, allowed in (
            ("history", HISTORY),
            ("reliability", RELIABILITY),
            ("durability", DURABILITY),
            ("liveliness", LIVELINESS),
        ):
            if getattr(self, name) not in allowed:
                raise ValueError(
                    f"QoS {name} = {getattr(self, name)!r}: must be one of {', '.join(allowed)}"
                )
        if self.depth < 0:
            raise ValueError(f"QoS depth = {self.depth}: must be >= 0")

    def as_dict(self) -> dict[str, Any]:
        """The mapping rosbag2 writes for this profile (key order as rosbag2's)."""
        return {
            "history": self.history,
            "depth": int(self.depth),
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration(self.deadline_ns),
            "lifespan": _duration(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_dict(cls, raw: dict[str, Any]) -> Qos:
        """Parse one profile as written by rosbag2 (names, or the integers of version <= 8)."""

        def policy(key: str, names: Sequence[str]) -> str:
            value = raw.get(key, "system_default")
            if isinstance(value, int) and not isinstance(value, bool):
                return names[value] if 0 <= value < len(names) else "unknown"
            return str(value)

        def ns(key: str) -> int:
            value = raw.get(key) or {}
            return int(value.get("sec", 0)) * 1_000_000_000 + int(value.get("nsec", 0))

        return cls(
            history=policy("history", HISTORY),
            depth=int(raw.get("depth", 0)),
            reliability=policy("reliability", RELIABILITY),
            durability=policy("durability", DURABILITY),
            deadline_ns=ns("deadline"),
            lifespan_ns=ns("lifespan"),
            liveliness=policy("liveliness", LIVELINESS),
            liveliness_lease_duration_ns=ns("liveliness_lease_duration"),
            avoid_ros_namespace_conventions=bool(raw.get("avoid_ros_namespace_conventions", False)),
        )


RELIABLE = Qos()
SENSOR_DATA = Qos(depth=5, reliability="best_effort")
LATCHED = Qos(depth=1, durability="transient_local")

# The node's profiles. Reliable, keep-last: a reliable publisher matches both reliable and
# best-effort subscribers, so controllers with default QoS and sensor-data QoS both connect.
STATE = Qos(history="keep_last", depth=10, reliability="reliable", durability="volatile")
COMMAND = Qos(history="keep_last", depth=10, reliability="reliable", durability="volatile")
# Only the newest clock matters; rclpy's own /clock subscription is best effort, depth 1.
CLOCK = Qos(history="keep_last", depth=1, reliability="reliable", durability="volatile")


def dump_profiles(profiles: Sequence[Qos]) -> str:
    """The ``offered_qos_profiles`` string: a YAML block sequence of profile mappings."""
    if not profiles:
        return ""
    return yaml.safe_dump(
        [p.as_dict() for p in profiles], default_flow_style=False, sort_keys=False
    ).rstrip("\n")


def load_profiles(text: str) -> list[Qos]:
    """Parse an ``offered_qos_profiles`` string (empty string -> no profiles).

    Raises ValueError for anything that is not a list of profile mappings."""
    if not text.strip():
        return []
    from crane_dynamics.model.yaml_source import YamlSourceError, parse_yaml

    try:
        raw = parse_yaml(text, "offered_qos_profiles")
    except YamlSourceError as exc:
        raise ValueError(str(exc)) from None
    if not isinstance(raw, list) or not all(isinstance(item, dict) for item in raw):
        raise ValueError("offered_qos_profiles is not a YAML list of mappings")
    try:
        return [Qos.from_dict(item) for item in raw]
    except (TypeError, AttributeError) as exc:
        raise ValueError(f"offered_qos_profiles: {exc}") from None
