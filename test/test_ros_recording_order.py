"""Log times never go backwards in a recording: the writer's ordered mode sorts what it holds,
and a node recording (commands stamped on arrival, late ticks catching up, markers after the
tick) is written in log-time order, as ``mcap doctor`` requires."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
import rclpy
from conftest import spin_until
from mcap.reader import make_reader
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

from crane_dynamics.node.crane_node import CraneNode
from crane_dynamics.recording.recorder import open_recorder
from crane_dynamics.recording.writer import McapRos2Writer

pytestmark = pytest.mark.ros

STRING_DEF = "string data\n"


def _steps_reached(node: CraneNode, target: int) -> Callable[[], bool]:
    return lambda: node._steps >= target


def _file_order(path: Path) -> list[tuple[str, int, bytes]]:
    """(topic, log time, data) in the order the messages are stored in the file."""
    with open(path, "rb") as f:
        return [
            (channel.topic, message.log_time, message.data)
            for _, channel, message in make_reader(f).iter_messages(log_time_order=False)
        ]


def test_ordered_writer_sorts_what_it_holds(tmp_path: Path) -> None:
    out = tmp_path / "ordered.mcap"
    with McapRos2Writer(out, ordered=True) as writer:
        writer.add_topic("/a", "std_msgs/msg/String", definition=STRING_DEF)
        writer.add_topic("/b", "std_msgs/msg/String", definition=STRING_DEF)
        writer.write("/a", b"a30", 30)
        writer.write("/b", b"b10", 10)
        writer.write("/a", b"a20", 20)
        writer.write("/b", b"b20", 20)  # same log time as a20: after it (write order)
        writer.release(25)
        assert writer.held == 1  # a30 waits
        writer.write("/b", b"b25", 25)
        writer.release(40)
        writer.write("/a", b"a50", 50)
        writer.write("/a", b"a45", 45)
    # finish wrote what was still held
    order = _file_order(out)
    assert [data for _, _, data in order] == [
        b"b10",
        b"a20",
        b"b20",
        b"b25",
        b"a30",
        b"a45",
        b"a50",
    ]


def test_release_backwards_writes_everything_held(tmp_path: Path) -> None:
    out = tmp_path / "jump.mcap"
    with McapRos2Writer(out, ordered=True) as writer:
        writer.add_topic("/a", "std_msgs/msg/String", definition=STRING_DEF)
        writer.write("/a", b"x", 100)
        writer.release(90)
        assert writer.held == 1
        writer.release(10)  # the clock jumped back (a looping bag)
        assert writer.held == 0
    assert [data for _, _, data in _file_order(out)] == [b"x"]


def test_node_recording_is_in_log_time_order(ros_context, tmp_path: Path) -> None:
    out = tmp_path / "node.mcap"
    node = CraneNode(
        recorder_factory=open_recorder,
        context=ros_context,
        parameter_overrides=[
            Parameter("record_path", value=str(out)),
            Parameter("marker_rate", value=50.0),
        ],
    )
    controller = rclpy.create_node("controller", context=ros_context)
    command = controller.create_publisher(Float64, "drum_speed_cmd", 10)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(controller)

    def send() -> None:
        command.publish(Float64(data=0.6))

    try:
        assert spin_until(executor, lambda: node._steps >= 40, 30.0, every=send)
        for late_steps in (5, 12):
            # Make the node late by whole steps, as after a stall: the next tick catches up,
            # publishing several states (and their markers after it) in one go.
            node.time.start_mono_ns -= late_steps * node._step_ns
            target = node._steps + late_steps + 20
            assert spin_until(executor, _steps_reached(node, target), 30.0, every=send)
        assert node.stats.missed_periods >= 5 + 12 - 2
    finally:
        executor.shutdown()
        controller.destroy_node()
        node.destroy_node()
    order = _file_order(out)
    topics = {topic for topic, _, _ in order}
    for name in (
        "/drum_speed_cmd",
        "/crane_node/applied_drum_speed",
        "/hook_pose",
        "/markers",
        "/hook_odom",
        "/robot_description",
    ):
        assert name in topics, name
    backwards = [
        (i, order[i - 1][:2], order[i][:2])
        for i in range(1, len(order))
        if order[i][1] < order[i - 1][1]
    ]
    assert not backwards, backwards[:5]
    assert len(order) > 500
