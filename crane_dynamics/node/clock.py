"""The node's time, apart from rclpy: the simulation time, how many steps are due, and whether
an external clock still runs.

:class:`SimTime` is the node's simulation time and the stamps made from it (a helper object, as
rclpy's ``TimeSource`` is for a node's time): a monotonic clock scaled by the real-time
factor, or an external ROS clock (``/clock``) followed from its first reading.
:class:`StepClock` is the catch-up arithmetic of the tick (a helper object, as rclpy's
``TimeSource`` is for a node's time): given the node's simulation time now, the steps it has
taken and the step, how many steps are due, with at most :data:`MAX_CATCH_UP_S` of simulated
time a tick (beyond it the node is overloaded, or was suspended, and drops the time instead of
freezing its executor while catching up). :class:`ClockWatch` tells a stopped ``/clock``
(a paused bag, a simulator that died) from one that runs. Both take plain integers
(nanoseconds), so they are tested without rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass

MAX_CATCH_UP_S = 1.0
# An external /clock that has not moved for this long (wall time) is reported as stopped.
# With diagnostics at 1 Hz it is flagged within CLOCK_STALL_S + 1 s.
CLOCK_STALL_S = 2.0


@dataclass(frozen=True)
class Due:
    """What a tick has to do: ``steps`` to take, ``dropped`` steps that are not taken."""

    steps: int
    dropped: int = 0


class SimTime:
    """Node simulation time (ns since the epoch) and stamps (epoch + simulation time).

    Three sources, chosen at start: the wall clock (the epoch is the system time at start, so
    stamps match it), the node's own ``/clock`` (``publish_clock``: the epoch is 0, the
    simulation starts at 0), or an external ROS clock (``use_sim_time`` without
    ``publish_clock``: the epoch is its first non-zero reading; until then there is no time).
    Readings are passed in, so the arithmetic is tested without a clock.
    """

    def __init__(
        self,
        *,
        follow_ros_clock: bool,
        publish_clock: bool,
        real_time_factor: float,
        system_now_ns: int,
    ):
        self.follows_ros_clock = follow_ros_clock
        self.real_time_factor = real_time_factor
        self.epoch_ns: int | None
        if publish_clock:
            self.epoch_ns = 0
        elif follow_ros_clock:
            self.epoch_ns = None
        else:
            self.epoch_ns = system_now_ns
        self.start_mono_ns = 0

    def start(self, mono_ns: int) -> None:
        """Simulation time 0 is now (monotonic ``mono_ns``): the node starts stepping."""
        self.start_mono_ns = mono_ns

    @property
    def waiting(self) -> bool:
        """Following an external clock that has not given a time yet."""
        return self.follows_ros_clock and self.epoch_ns is None

    def now_ns(self, mono_ns: int, ros_clock_ns: int = 0) -> int | None:
        """Simulation time at monotonic ``mono_ns`` (or, following one, the ROS clock's
        ``ros_clock_ns``); None while waiting for the external clock's first reading."""
        if self.follows_ros_clock:
            if self.epoch_ns is None:
                if ros_clock_ns == 0:
                    return None
                self.epoch_ns = ros_clock_ns
            return ros_clock_ns - self.epoch_ns
        return int((mono_ns - self.start_mono_ns) * self.real_time_factor)

    def stamp_ns(self, sim_ns: int) -> int:
        """The stamp of simulation time ``sim_ns``."""
        return (self.epoch_ns or 0) + sim_ns

    def drop(self, dropped_ns: int) -> None:
        """Skip ``dropped_ns`` of simulation time (an overloaded tick): the time goes on from
        the clock's now without stepping through it."""
        if self.follows_ros_clock:
            self.epoch_ns = (self.epoch_ns or 0) + dropped_ns
        else:
            self.start_mono_ns += int(dropped_ns / self.real_time_factor)

    def restart_at(self, ros_clock_ns: int, sim_ns: int) -> None:
        """The external clock jumped back (a looping bag): ``ros_clock_ns`` is now ``sim_ns``."""
        self.epoch_ns = ros_clock_ns - sim_ns


class StepClock:
    """Steps due from the simulation time, never from counting timer periods (no drift)."""

    def __init__(self, step_ns: int, max_catch_up_s: float = MAX_CATCH_UP_S):
        self.step_ns = int(step_ns)
        self.limit = max(1, int(max_catch_up_s * 1e9 / self.step_ns))

    def due(self, now_ns: int, steps_taken: int) -> Due:
        """The steps due at node simulation time ``now_ns`` after ``steps_taken`` steps: every
        whole step up to ``now_ns``, at most :attr:`limit` (the rest dropped)."""
        due = now_ns // self.step_ns - steps_taken
        if due <= 0:
            return Due(0)
        if due > self.limit:
            return Due(self.limit, due - self.limit)
        return Due(due)

    def jumped_back(self, now_ns: int, steps_taken: int) -> bool:
        """Whether ``now_ns`` lies more than a step before the steps taken: an external clock
        that jumped back (a looping bag), from which the node continues."""
        return now_ns // self.step_ns - steps_taken < -1


class ClockWatch:
    """Whether an external clock moves: fed its reading and the wall (monotonic) time."""

    def __init__(self, stall_s: float = CLOCK_STALL_S):
        self.stall_ns = int(stall_s * 1e9)
        self._reading: int | None = None
        self._changed_mono_ns = 0

    def stalled_for_s(self, reading_ns: int, mono_ns: int) -> float | None:
        """Seconds the clock has stood still at ``reading_ns``, once that is longer than the
        stall time; None while it moves (or has not started: 0 is no clock yet)."""
        if reading_ns != self._reading:
            self._reading = reading_ns
            self._changed_mono_ns = mono_ns
            return None
        if reading_ns == 0:
            return None
        still_ns = mono_ns - self._changed_mono_ns
        return still_ns * 1e-9 if still_ns > self.stall_ns else None
