"""The command subscription's QoS is the user's choice (rclpy QoS overrides): by default it is
reliable, so a best-effort controller is not matched; overridden to best effort, the same
controller drives the drum."""

from __future__ import annotations

import pytest
import rclpy
from conftest import spin_until
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

from crane_dynamics.node.crane_node import CraneNode

pytestmark = pytest.mark.ros

BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
COMMAND = 0.8  # rad/s


def _drive(
    context, overrides: list[Parameter], steps: int, wait_for_commands: bool
) -> tuple[CraneNode, float, int]:
    """Run the node with a best-effort controller for ``steps`` steps (counted from the first
    command received, if ``wait_for_commands``); return the drum speed and the steps run."""
    node = CraneNode(context=context, namespace="/crane5", parameter_overrides=overrides)
    controller = rclpy.create_node("controller", namespace="/crane5", context=context)
    publisher = controller.create_publisher(Float64, "drum_speed_cmd", BEST_EFFORT)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(controller)

    def send() -> None:
        publisher.publish(Float64(data=COMMAND))

    try:
        start = node._steps
        if wait_for_commands:
            assert spin_until(executor, lambda: node.stats.commands > 0, 60.0, every=send)
            start = node._steps
        assert spin_until(executor, lambda: node._steps >= start + steps, 60.0, every=send)
        return node, float(node._sim.state.drum_speed), node._steps - start
    finally:
        executor.shutdown()
        controller.destroy_node()
        node.destroy_node()


def test_default_is_reliable_and_ignores_a_best_effort_controller(ros_context) -> None:
    node, speed, _ = _drive(ros_context, [], 60, wait_for_commands=False)
    assert (
        node.get_parameter("qos_overrides./crane5/drum_speed_cmd.subscription.reliability").value
        == "reliable"
    )
    assert node.get_parameter("qos_overrides./crane5/drum_speed_cmd.subscription.depth").value == 10
    assert node.stats.commands == 0 and speed == 0.0


def test_best_effort_override_takes_a_best_effort_controller(ros_context) -> None:
    node, speed, steps = _drive(
        ros_context,
        [
            Parameter(
                "qos_overrides./crane5/drum_speed_cmd.subscription.reliability", value="best_effort"
            )
        ],
        30,
        wait_for_commands=True,
    )
    assert node.stats.commands > 0
    # The drum follows the command at the crane's acceleration limit (0.5 rad/s^2) from the
    # step after the first command: limit * (steps - 1) * 0.02 s, far below the 0.8 rad/s
    # commanded. (On an overloaded machine a tick may catch up past the command timeout and
    # ramp down for a while: the lower bound is then less, never the upper.)
    limit = node.crane.drum.max_acceleration
    assert 0.0 < speed <= limit * 0.02 * steps + 1e-9
    if node.stats.dropped_s == 0.0 and node.stats.missed_periods == 0:
        assert speed >= limit * 0.02 * (steps - 1) - 1e-9
