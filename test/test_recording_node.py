"""crane_node with ``record_path``: the recording holds the node's run and re-simulates exactly,
through a run-time load change and a reset; an unwritable path leaves the node running."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rclpy
from conftest import spin_until
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from crane_dynamics.node.crane_node import CraneNode
from crane_dynamics.recording.reader import load_run, scan_file
from crane_dynamics.recording.recorder import open_recorder
from crane_dynamics.recording.resimulate import resimulate

pytestmark = pytest.mark.ros


def _run_node(context, out: Path, steps_before: int, steps_after: int) -> CraneNode:
    node = CraneNode(
        recorder_factory=open_recorder,
        context=context,
        namespace="/crane1",
        parameter_overrides=[
            Parameter("record_path", value=str(out)),
            Parameter("start_at_equilibrium", value=True),
        ],
    )
    probe = rclpy.create_node("recording_probe", namespace="/crane1", context=context)
    command = probe.create_publisher(Float64, "drum_speed_cmd", 10)
    reset = probe.create_client(Trigger, "crane_node/reset")
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    try:
        assert spin_until(
            executor,
            lambda: node._steps >= steps_before,
            30.0,
            every=lambda: command.publish(Float64(data=0.8)),
        )
        # A load picked up at run time, then a reset: both must be in the file.
        node.set_parameters([Parameter("load_mass", value=60000.0)])
        target = node._steps + steps_after
        assert spin_until(
            executor,
            lambda: node._steps >= target,
            30.0,
            every=lambda: command.publish(Float64(data=0.8)),
        )
        assert reset.wait_for_service(timeout_sec=10.0)
        future = reset.call_async(Trigger.Request())
        assert spin_until(executor, future.done, 10.0)
        assert future.result().success
        target = node._steps + steps_after
        assert spin_until(
            executor,
            lambda: node._steps >= target,
            30.0,
            every=lambda: command.publish(Float64(data=-0.5)),
        )
    finally:
        executor.shutdown()
        probe.destroy_node()
        node.destroy_node()  # finishes the recording
    return node


def test_node_recording_resimulates_exactly(ros_context, tick_clock, tmp_path: Path) -> None:
    out = tmp_path / "node.mcap"
    _run_node(ros_context, out, 40, 25)
    scan = scan_file(out)
    assert scan.complete
    counts = {k: v.count for k, v in scan.topics.items()}
    for topic in (
        "/crane1/drum_speed_cmd",
        "/crane1/hook_pose",
        "/crane1/joint_states",
        "/crane1/rope_tensions",
        "/crane1/crane_node/applied_drum_speed",
        "/crane1/crane_node/crane_state",
    ):
        assert counts[topic] > 0, topic
    run = load_run(out)
    kinds = [event["event"] for _, event in run.events]
    assert kinds[0] == "reset" and "load_mass" in kinds and kinds.count("reset") == 2
    assert run.run_info["node"] == "/crane1/crane_node"
    # The first state after the second reset is back near the start height (one step from
    # rest: the drum moves < 0.5 rad/s^2 * (0.02 s)^2 / 2 * 0.65 m / 6 falls, far below 1 mm).
    resets = [stamp for stamp, event in run.events if event["event"] == "reset"]
    after = int(np.searchsorted(run.stamp_ns, resets[1], side="right"))
    assert 0 < after < len(run)
    assert run.hoist_height[after - 1] > 0.01  # it had lifted before the reset
    assert abs(run.hoist_height[after] - run.hoist_height[0]) < 1e-3
    result = resimulate(out)
    assert result.steps == counts["/crane1/crane_node/applied_drum_speed"]
    assert result.states_compared == len(run) > 60
    assert result.max_difference == 0.0, result.report()


def test_unwritable_record_path_leaves_the_node_running(ros_context, tmp_path: Path) -> None:
    bad = tmp_path / "missing" / "run.mcap"
    node = CraneNode(
        recorder_factory=open_recorder,
        context=ros_context,
        parameter_overrides=[Parameter("record_path", value=str(bad))],
    )
    try:
        status = node.diagnostic_status()
        assert status.level == status.ERROR
        assert str(bad) in status.message or any(str(bad) in kv.value for kv in status.values)
    finally:
        node.destroy_node()
