"""Replay: republish a run file's topics with their recorded timing, like ``ros2 bag play``.

The CDR bytes are published as recorded (rclpy ``Publisher.publish(bytes)``), with the QoS the
file says the topic was offered with, in log-time order. Options: a rate factor, looping, a
topic filter and a start offset (seconds from the first message). Works without rosbag2; a file
cut short is replayed up to its last complete chunk (one reading path, write order, which is
log-time order for the files the package writes). With ``clock_rate`` it also publishes
``/clock`` (the recorded log time, at most that often), like ``ros2 bag play --clock``, so that
nodes with ``use_sim_time`` follow the replay.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from crane_dynamics.recording.errors import RecordingError
from crane_dynamics.recording.reader import RawMessage, iter_messages, scan_file


@dataclass
class ReplayStats:
    """What a replay did: messages per topic, loops, and the wall time it took."""

    published: dict[str, int] = field(default_factory=dict)
    loops: int = 0
    wall_s: float = 0.0
    log_span_s: float = 0.0
    stopped: bool = False
    clock_ticks: int = 0
    skipped: dict[str, str] = field(default_factory=dict)  # topic -> type not installed

    @property
    def total(self) -> int:
        return sum(self.published.values())


def _ordered(path: Path, topics: set[str] | None, start_ns: int | None) -> Iterator[RawMessage]:
    """The messages from ``start_ns`` on, in write order: the package writes in log-time
    order, so this is the timing to replay (one reading path for finished and cut files)."""
    for msg in iter_messages(path, topics):
        if start_ns is None or msg.log_time_ns >= start_ns:
            yield msg


def replay(
    path: str | Path,
    node: Any,
    *,
    rate: float = 1.0,
    loop: bool = False,
    topics: Iterable[str] | None = None,
    start_offset: float = 0.0,
    delay: float = 0.0,
    clock_rate: float = 0.0,
    should_stop: Callable[[], bool] | None = None,
    sleep: Callable[[float], Any] | None = None,
) -> ReplayStats:
    """Republish ``path`` on ``node`` (an rclpy Node); returns when done or stopped.

    ``rate`` scales time (2.0 = twice as fast); ``start_offset`` skips that many seconds from
    the first message; ``delay`` waits after creating the publishers (for discovery);
    ``clock_rate`` (Hz of log time, 0: off) publishes ``/clock`` with the playback's log time
    (unless ``/clock`` itself is replayed); ``should_stop()`` is polled between messages;
    ``sleep(seconds)`` waits (interruptibly, e.g. ``stop.wait``; default ``time.sleep``).
    """
    from crane_dynamics.interface.qos import Qos
    from crane_dynamics.interface.rclpy_qos import to_rclpy
    from crane_dynamics.interface.topics import message_class

    if not rate > 0.0:
        raise ValueError(f"rate = {rate!r}: must be > 0")
    if start_offset < 0.0:
        raise ValueError(f"start_offset = {start_offset!r}: must be >= 0")
    path = Path(path)
    stop = should_stop or (lambda: False)
    wait = sleep or time.sleep
    scan = scan_file(path)
    wanted = None if topics is None else set(topics)
    if wanted is not None:
        unknown = wanted - set(scan.topics)
        if unknown:
            raise RecordingError(
                path,
                f"has no topic {', '.join(sorted(unknown))} (it has "
                f"{', '.join(sorted(scan.topics))})",
            )
    selected = {
        name: info
        for name, info in scan.topics.items()
        if (wanted is None or name in wanted) and info.count > 0
    }
    first = scan.start_ns
    if not selected or first is None:
        raise RecordingError(path, "has no messages to replay")
    start_ns = first + int(round(start_offset * 1e9))
    publishers = {}
    skipped: dict[str, str] = {}
    for name, info in selected.items():
        try:
            cls = message_class(info.type_name)
        except LookupError as exc:
            if wanted is not None:  # asked for by name: say why it cannot be
                raise RecordingError(path, str(exc)) from None
            # e.g. /tf where tf2_msgs is not installed: the rest is replayed
            skipped[name] = info.type_name
            continue
        qos = to_rclpy(info.qos[0] if info.qos else Qos())
        publishers[name] = node.create_publisher(cls, name, qos)
    if not publishers:
        raise RecordingError(
            path, f"has no topic whose message type is installed ({', '.join(sorted(skipped))})"
        )
    clock_pub = None
    clock_every_ns = 0
    if clock_rate > 0.0 and "/clock" not in publishers:
        from rosgraph_msgs.msg import Clock

        from crane_dynamics.interface.messages import stamp_from_ns
        from crane_dynamics.interface.qos import CLOCK

        clock_pub = node.create_publisher(Clock, "/clock", to_rclpy(CLOCK))
        clock_every_ns = int(1e9 / clock_rate)
    if delay > 0.0:
        wait(delay)
    stats = ReplayStats(published={name: 0 for name in publishers}, skipped=skipped)
    if skipped:
        node.get_logger().warning(
            "not replayed (message type not installed): "
            + ", ".join(f"{name} ({kind})" for name, kind in sorted(skipped.items()))
        )
    last_clock: int | None = None
    begin = time.monotonic()
    while not stop():
        first_log: int | None = None
        loop_start = time.monotonic()
        last_log = start_ns
        for msg in _ordered(path, set(publishers), start_ns):
            if first_log is None:
                first_log = msg.log_time_ns
            target = loop_start + (msg.log_time_ns - first_log) * 1e-9 / rate
            while True:
                if stop():
                    stats.stopped = True
                    break
                remaining = target - time.monotonic()
                if remaining <= 0.0:
                    break
                wait(min(remaining, 0.1))
            if stats.stopped:
                break
            if clock_pub is not None and (
                last_clock is None
                or msg.log_time_ns < last_clock
                or msg.log_time_ns - last_clock >= clock_every_ns
            ):
                clock_pub.publish(Clock(clock=stamp_from_ns(msg.log_time_ns)))
                last_clock = msg.log_time_ns
                stats.clock_ticks += 1
            publishers[msg.topic].publish(msg.data)
            stats.published[msg.topic] += 1
            last_log = msg.log_time_ns
        stats.loops += 1
        stats.log_span_s = max(
            stats.log_span_s, (last_log - (first_log if first_log is not None else last_log)) * 1e-9
        )
        if stats.stopped or not loop:
            break
    stats.stopped = stats.stopped or stop()
    stats.wall_s = time.monotonic() - begin
    return stats
