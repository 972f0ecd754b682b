"""The node's time, apart from rclpy: how many steps are due, and whether an external clock
still runs.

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
