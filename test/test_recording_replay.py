"""Replay republishes a recorded run with its timing; a subscriber receives the hook poses."""

from __future__ import annotations

import importlib.util
import threading
import time
from pathlib import Path

import pytest
from recording_helpers import CONFIG, record_drum_run

import crane_dynamics as cd
from crane_dynamics.recording.reader import load_run, scan_file
from crane_dynamics.recording.replay import replay

pytestmark = pytest.mark.ros


@pytest.fixture(scope="module")
def run_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("replay") / "run.mcap"
    record_drum_run(path, cd.load_crane(CONFIG))
    return path


def _replay_into_subscriber(ros_context, path: Path, **options):
    from geometry_msgs.msg import PoseStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    listener = Node("listener", context=ros_context)
    player = Node("player", context=ros_context)
    received: list[tuple[float, PoseStamped]] = []
    listener.create_subscription(
        PoseStamped, "/hook_pose", lambda m: received.append((time.monotonic(), m)), 100
    )
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(listener)
    done = threading.Event()

    def spin() -> None:
        while not done.is_set() and ros_context.ok():
            executor.spin_once(timeout_sec=0.01)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    try:
        stats = replay(path, player, delay=0.5, sleep=done.wait, **options)
        deadline = time.monotonic() + 5.0
        expected = stats.published.get("/hook_pose", 0)
        while len(received) < expected and time.monotonic() < deadline:
            done.wait(0.01)
    finally:
        done.set()
        spinner.join(timeout=5.0)
        executor.shutdown()
        listener.destroy_node()
        player.destroy_node()
    return stats, received


def test_replay_republishes_hook_poses_with_timing(ros_context, run_file: Path) -> None:
    run = load_run(run_file)
    stats, received = _replay_into_subscriber(ros_context, run_file, rate=2.0)
    counts = {k: v.count for k, v in scan_file(run_file).topics.items() if v.count}
    # Topics of a type this environment lacks (/tf without tf2_msgs) are skipped and said so.
    assert set(stats.skipped) == {t for t in counts if t not in stats.published}
    if importlib.util.find_spec("tf2_msgs") is None:
        assert set(stats.skipped) == {"/tf", "/tf_static"}
    assert stats.published == {t: n for t, n in counts.items() if t not in stats.skipped}
    assert stats.loops == 1 and not stats.stopped
    assert len(received) == len(run)
    # The poses are the recorded ones, in order.
    assert [m.pose.position.z for _, m in received] == list(run.hook_position[:, 2])
    # At rate 2 the 1.2 s run takes 0.6 s of wall time: never less (the replay waits for each
    # message's time); a loaded machine can only make it longer, so that is not asserted.
    assert stats.log_span_s == pytest.approx(run.t[-1] - run.t[0], abs=1e-9)
    assert stats.wall_s >= stats.log_span_s / 2.0 - 0.02


def test_replay_filter_and_start_offset(ros_context, run_file: Path) -> None:
    run = load_run(run_file)
    stats, received = _replay_into_subscriber(
        ros_context, run_file, rate=8.0, topics=["/hook_pose"], start_offset=0.6
    )
    assert set(stats.published) == {"/hook_pose"}
    later = int((run.t >= 0.6 - 1e-9).sum())
    assert 0 < later < len(run)
    assert stats.published["/hook_pose"] == later == len(received)
    assert received[0][1].pose.position.z == run.hook_position[len(run) - later, 2]


def test_replay_loops_until_stopped(run_file: Path) -> None:
    """Looping replays the file again and again until asked to stop (counted in messages
    published, not wall time: a stop after 3 loops and 5 messages gives 4 loops)."""
    run = load_run(run_file)
    per_loop = len(run)
    published: list[object] = []

    class Publisher:
        def publish(self, data: bytes) -> None:
            published.append(data)

    class CountingNode:
        def create_publisher(self, *args: object) -> Publisher:
            return Publisher()

    stats = replay(
        run_file,
        CountingNode(),
        rate=1000.0,
        loop=True,
        topics=["/hook_pose"],
        should_stop=lambda: len(published) >= 3 * per_loop + 5,
    )
    assert stats.stopped and stats.loops == 4
    assert stats.published["/hook_pose"] == len(published) == 3 * per_loop + 5


def test_replay_rejects_unknown_topic(ros_context, run_file: Path) -> None:
    from rclpy.node import Node

    from crane_dynamics.recording.errors import RecordingError

    player = Node("bad", context=ros_context)
    try:
        with pytest.raises(RecordingError, match="/no_such_topic"):
            replay(run_file, player, topics=["/no_such_topic"])
    finally:
        player.destroy_node()


def test_replay_publishes_clock(ros_context, run_file: Path) -> None:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from crane_dynamics.interface.messages import stamp_to_ns
    from crane_dynamics.interface.qos import CLOCK
    from crane_dynamics.interface.rclpy_qos import to_rclpy

    listener = Node("clock_listener", context=ros_context)
    player = Node("clock_player", context=ros_context)
    ticks: list[int] = []
    listener.create_subscription(
        Clock, "/clock", lambda m: ticks.append(stamp_to_ns(m.clock)), to_rclpy(CLOCK)
    )
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(listener)

    def sleep(seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=min(0.01, max(0.0, deadline - time.monotonic())))

    try:
        stats = replay(
            run_file,
            player,
            rate=2.0,
            topics=["/hook_pose"],
            clock_rate=10.0,
            delay=0.5,
            sleep=sleep,
        )
        last = max(load_run(run_file).stamp_ns)
        deadline = time.monotonic() + 10.0  # a bound, not a rate: the last tick arrives
        while not (ticks and ticks[-1] == last) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
    finally:
        executor.shutdown()
        listener.destroy_node()
        player.destroy_node()
    run = load_run(run_file)
    # 1.2 s of log time at 10 Hz: ticks at 0, 0.1, ..., 1.2 s (13), in order, on the log times.
    # The clock's QoS keeps only the newest, so a busy listener may miss some in between: the
    # count published is exact, the received ones are in order and end with the last.
    assert stats.clock_ticks == 13
    assert ticks == sorted(ticks) and ticks[-1] == last
    assert set(ticks) <= set(run.stamp_ns.tolist())
