"""The node's topics: names (as passed to rclpy: relative, ``~/`` private or absolute), ROS
types, QoS and what each carries. docs/node.md documents the same table for users.

Types are ``pkg/msg/Type`` names; :func:`message_class` imports the generated class (message
packages, not rclpy). QoS profiles are :class:`~crane_dynamics.interface.qos.Qos` data; the node
converts them with :func:`~crane_dynamics.interface.rclpy_qos.to_rclpy`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import cache

from crane_dynamics.interface import qos as _qos
from crane_dynamics.interface.format import APPLIED_TRAVEL_TOPIC
from crane_dynamics.interface.msgdefs import split_type_name
from crane_dynamics.interface.qos import Qos


def type_name_of(msg: object) -> str:
    """``pkg/msg/Type`` of a generated message instance or class."""
    cls = msg if isinstance(msg, type) else type(msg)
    package = cls.__module__.split(".")[0]
    return f"{package}/msg/{cls.__name__}"


@cache
def message_class(type_name: str) -> type:
    """The generated message class of ``pkg/msg/Type``; LookupError if it is not installed."""
    package, namespace, name = split_type_name(type_name)
    try:
        module = importlib.import_module(f"{package}.{namespace}")
        cls = getattr(module, name)
    except (ImportError, AttributeError):
        raise LookupError(f"message type {type_name} is not installed") from None
    if not isinstance(cls, type):
        raise LookupError(f"{type_name} is not a message type")
    return cls


@dataclass(frozen=True)
class Topic:
    """One topic of the node's interface."""

    name: str
    type_name: str
    qos: Qos
    description: str

    @property
    def msg_type(self) -> type:
        return message_class(self.type_name)


COMMAND_TOPIC = Topic(
    "drum_speed_cmd",
    "std_msgs/msg/Float64",
    _qos.COMMAND,
    "drum speed command (rad/s, positive hoists)",
)
TROLLEY_COMMAND_TOPIC = Topic(
    "trolley_speed_cmd",
    "std_msgs/msg/Float64",
    _qos.COMMAND,
    "trolley speed command (m/s along the bridge's +x)",
)
BRIDGE_COMMAND_TOPIC = Topic(
    "bridge_speed_cmd",
    "std_msgs/msg/Float64",
    _qos.COMMAND,
    "bridge slewing speed command (rad/s about the world's +z)",
)
# Every speed command, in the order of the drives: drum, trolley, bridge.
COMMAND_TOPICS: tuple[Topic, ...] = (COMMAND_TOPIC, TROLLEY_COMMAND_TOPIC, BRIDGE_COMMAND_TOPIC)
APPLIED_DRUM_SPEED = "~/applied_drum_speed"
APPLIED_TRAVEL_SPEED = APPLIED_TRAVEL_TOPIC
HOOK_POSE_TROLLEY = "hook_pose_trolley"
SPAN_TENSIONS = "span_tensions"
ROPE_TENSIONS = "rope_tensions"  # deprecated: the unstamped form of SPAN_TENSIONS
RESET_SERVICE = "~/reset"
EMERGENCY_STOP_SERVICE = "~/emergency_stop"
RELEASE_BRAKE_SERVICE = "~/release_brake"
DIAGNOSTICS = "/diagnostics"
CLOCK = "/clock"

OUTPUT_TOPICS: tuple[Topic, ...] = (
    Topic(
        "hook_pose",
        "geometry_msgs/msg/PoseStamped",
        _qos.STATE,
        "hook block centroid and orientation in the world frame",
    ),
    Topic(
        HOOK_POSE_TROLLEY,
        "geometry_msgs/msg/PoseStamped",
        _qos.STATE,
        "hook block centroid and orientation relative to the trolley (its frame)",
    ),
    Topic(
        "hook_twist",
        "geometry_msgs/msg/TwistStamped",
        _qos.STATE,
        "centroid velocity and angular velocity",
    ),
    Topic(
        "static_pose",
        "geometry_msgs/msg/PoseStamped",
        _qos.STATE,
        "static equilibrium at the current drum angle",
    ),
    Topic(
        "joint_states",
        "sensor_msgs/msg/JointState",
        _qos.STATE,
        "drum and pulley angles and speeds",
    ),
    Topic(
        SPAN_TENSIONS,
        "sensor_msgs/msg/JointState",
        _qos.STATE,
        "span tensions (N) as effort, named by span, stamped",
    ),
    Topic(
        ROPE_TENSIONS,
        "std_msgs/msg/Float64MultiArray",
        _qos.STATE,
        "deprecated, unstamped: span tensions in reeving order (N); use span_tensions",
    ),
    Topic(
        "markers",
        "visualization_msgs/msg/MarkerArray",
        _qos.STATE,
        "pulleys, drum and rope spans for RViz/Foxglove",
    ),
    Topic(
        APPLIED_DRUM_SPEED,
        "sensor_msgs/msg/JointState",
        _qos.STATE,
        "the drum speed command the model was stepped with, per internal step",
    ),
    Topic(
        APPLIED_TRAVEL_SPEED,
        "sensor_msgs/msg/JointState",
        _qos.STATE,
        "the trolley (m/s) and bridge (rad/s) speed commands the model was stepped with",
    ),
    Topic(
        DIAGNOSTICS,
        "diagnostic_msgs/msg/DiagnosticArray",
        _qos.STATE,
        "OK/WARN/ERROR and the node's figures",
    ),
    Topic(
        CLOCK, "rosgraph_msgs/msg/Clock", _qos.CLOCK, "simulation time (only with publish_clock)"
    ),
)


def topic(name: str) -> Topic:
    """The :class:`Topic` named ``name`` (a command or one of :data:`OUTPUT_TOPICS`)."""
    for item in (*COMMAND_TOPICS, *OUTPUT_TOPICS):
        if item.name == name:
            return item
    raise KeyError(name)
