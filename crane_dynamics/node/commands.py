"""The node's speed commands (drum, trolley, bridge): what a step uses, and how they arrive.

One :class:`SpeedInput` per command topic. It keeps the last command and when it came (node
simulation time, ns), and gives a step its value: the command clamped to the limit, or zero
once the command is older than ``command_timeout`` (the model then ramps the drive to a stop
within its acceleration limit). A non-finite command is rejected and the last good one stays.
It also measures how often commands come: a controller whose commands are further apart than
the timeout (``ros2 topic pub`` publishes at 1 Hz unless given ``-r``) stops the drive between
them, which the node warns about. No rclpy: the node logs and publishes what this returns.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

from crane_dynamics.interface import topics

# Commands kept for the rate; the rate is measured over at most this much simulated time.
RATE_WINDOW_S = 5.0
RATE_SAMPLES = 2000


@dataclass(frozen=True)
class Command:
    value: float
    received_ns: int  # node simulation time at receipt


@dataclass(frozen=True)
class Receipt:
    """What :meth:`SpeedInput.receive` made of a command."""

    rejected: bool = False  # not finite: ignored, the last good command stays
    clamped: bool = False  # beyond the limit: a step uses the limit
    # The time since the previous (moving) command when it exceeded the timeout: the drive
    # stopped between the two. None otherwise.
    late_by_s: float | None = None


@dataclass
class SpeedInput:
    """One speed command channel: its topic, limit, last command and counters."""

    name: str
    topic: topics.Topic
    unit: str
    limit: float
    command: Command | None = None
    applied: float = 0.0
    clamped: int = 0
    rejected: int = 0
    late: int = 0  # commands that came after the previous one had timed out
    _arrivals: collections.deque[int] = field(
        default_factory=lambda: collections.deque(maxlen=RATE_SAMPLES)
    )

    def receive(self, value: float, received_ns: int, timeout_s: float) -> Receipt:
        """Take a command that arrived at node simulation time ``received_ns``."""
        self._arrivals.append(received_ns)
        if not math.isfinite(value):
            self.rejected += 1
            return Receipt(rejected=True)
        previous = self.command
        late_by_s = None
        if previous is not None and previous.value != 0.0:
            gap_s = (received_ns - previous.received_ns) * 1e-9
            if gap_s > timeout_s:
                self.late += 1
                late_by_s = gap_s
        clamped = abs(value) > self.limit
        if clamped:
            self.clamped += 1
        self.command = Command(value, received_ns)
        return Receipt(clamped=clamped, late_by_s=late_by_s)

    def for_step(self, step_start_ns: int, timeout_s: float) -> float:
        """The value a step starting at ``step_start_ns`` uses: the last command clamped to the
        limit, or zero without one or once it is older than ``timeout_s``."""
        command = self.command
        if command is None or step_start_ns - command.received_ns > timeout_s * 1e9:
            return 0.0
        return max(-self.limit, min(self.limit, command.value))

    def rate_hz(self, now_ns: int) -> float:
        """Commands a second over the last :data:`RATE_WINDOW_S` of simulated time (or since
        the first command, if that is more recent); 0 without any in the window."""
        window_ns = int(RATE_WINDOW_S * 1e9)
        recent = [t for t in self._arrivals if now_ns - t <= window_ns]
        if not recent:
            return 0.0
        span_ns = min(window_ns, now_ns - self._arrivals[0])
        if span_ns <= 0:
            return 0.0
        return len(recent) / (span_ns * 1e-9)

    def clear(self) -> None:
        """Forget the command (a reset: nothing from before it may move the drive)."""
        self.command = None
        self.applied = 0.0


def late_warning(channel: SpeedInput, gap_s: float, timeout_s: float) -> str:
    """The throttled warning for a command that came ``gap_s`` after the previous one."""
    return (
        f"{channel.topic.name} commands {gap_s:.2f} s apart ({1.0 / gap_s:.2g} Hz) but "
        f"command_timeout is {timeout_s:g} s: the {channel.name} stops between them; publish "
        f"at {math.ceil(2.0 / timeout_s):d} Hz or more (ros2 topic pub -r 20 ...) or raise "
        "command_timeout"
    )
