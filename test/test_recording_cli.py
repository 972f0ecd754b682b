"""The issue's end-to-end path through the real command: simulate --out, then rosbags reads
every topic, resimulate reports zero, replay (a separate process) feeds a subscriber."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO
from recording_helpers import SCENARIO

from crane_dynamics.cli import main

pytestmark = [pytest.mark.ros, pytest.mark.slow]

DEADLINE_S = 30.0


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("cli")
    source = tmp / "lift.yaml"
    source.write_text(
        SCENARIO.format(mode="hoist_speed", crane=REPO / "config" / "polar_crane.yaml", peak=0.1)
    )
    out = tmp / "lift.mcap"
    assert main(["simulate", str(source), "--out", str(out), "--quiet"]) == 0
    return out


def test_simulate_out_opens_in_rosbags_with_every_topic_decoded(simulated: Path) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([simulated], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
        decoded = {topic: 0 for topic in topics}
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            decoded[conn.topic] += 1
    assert decoded == topics
    for name in (
        "/hook_pose",
        "/hook_twist",
        "/static_pose",
        "/joint_states",
        "/rope_tensions",
        "/markers",
        "/crane_node/crane_state",
        "/crane_node/applied_hook_height",
    ):
        assert topics[name] > 0, name


def test_resimulate_command_reports_zero(simulated: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["resimulate", str(simulated), "--quiet"]) == 0
    assert "largest difference from the recorded states: 0 (identical)" in capsys.readouterr().out


def test_analyze_command(simulated: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["analyze", str(simulated), "--out", str(tmp_path), "--quiet"]) == 0
    assert "5 mm requirement" in capsys.readouterr().out
    assert len(list(tmp_path.glob("fig*.png"))) == 8


def test_bad_file_is_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    bogus = tmp_path / "not.mcap"
    bogus.write_bytes(b"hello")
    assert main(["resimulate", str(bogus), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("crane-dynamics: error:") and str(bogus) in err
    assert len(err.splitlines()) == 1


def test_replay_process_feeds_a_subscriber_and_stops_on_sigint(
    simulated: Path, ros_context
) -> None:
    from geometry_msgs.msg import PoseStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    listener = Node("replay_listener", context=ros_context)
    received: list[PoseStamped] = []
    listener.create_subscription(PoseStamped, "/hook_pose", received.append, 100)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(listener)
    env = dict(os.environ)
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "crane_dynamics.cli",
            "replay",
            str(simulated),
            "--loop",
            "--rate",
            "4",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        deadline = time.monotonic() + DEADLINE_S
        while len(received) < 40 and time.monotonic() < deadline and proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        assert len(received) >= 40, (
            proc.stderr.read() if proc.poll() is not None else "no hook poses received"
        )
        zs = [m.pose.position.z for m in received]
        assert min(zs) >= -30.0 - 1e-6 and max(zs) <= -29.0  # the short lift's heights
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=DEADLINE_S)
        assert proc.returncode == 0, err
        assert "published" in out and "stopped" in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        executor.shutdown()
        listener.destroy_node()
