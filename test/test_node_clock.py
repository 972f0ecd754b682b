"""The node's time without rclpy (crane_dynamics.node.clock): steps due, catch-up, a stopped
external clock."""

from __future__ import annotations

import pytest

from crane_dynamics.node.clock import CLOCK_STALL_S, ClockWatch, Due, SimTime, StepClock

pytestmark = []

MS = 1_000_000
S = 1_000 * MS


def test_every_whole_step_up_to_now_is_due_and_no_more():
    clock = StepClock(20 * MS)
    assert clock.due(0, 0) == Due(0)
    assert clock.due(19 * MS, 0) == Due(0)
    assert clock.due(20 * MS, 0) == Due(1)
    assert clock.due(59 * MS, 1) == Due(1)  # 2 whole steps by 59 ms, 1 taken
    assert clock.due(60 * MS, 1) == Due(2)


def test_due_steps_never_drift_from_the_time_however_the_ticks_fall():
    # Ticks at irregular times: the steps taken always equal the whole steps elapsed.
    clock = StepClock(7 * MS)
    taken = 0
    for now in (3, 15, 16, 40, 41, 99, 100, 350, 351, 352):
        taken += clock.due(now * MS, taken).steps
        assert taken == now // 7


@pytest.mark.parametrize("step_ms", [0.5, 20.0, 100.0])
def test_a_tick_catches_up_at_most_a_second_and_drops_the_rest(step_ms):
    step_ns = int(step_ms * MS)
    clock = StepClock(step_ns)
    per_second = int(S / step_ns)
    assert clock.limit == per_second
    due = clock.due(5 * S, 0)  # suspended for 5 s
    assert due == Due(per_second, 5 * per_second - per_second)
    assert due.steps * step_ns == S


def test_a_clock_more_than_a_step_back_has_jumped():
    clock = StepClock(20 * MS)
    assert not clock.jumped_back(100 * MS, 5)
    assert not clock.jumped_back(80 * MS, 5)  # one step behind: the tick's own rounding
    assert clock.jumped_back(50 * MS, 5)


def test_a_clock_that_moves_is_never_stalled():
    watch = ClockWatch()
    for k in range(100):
        assert watch.stalled_for_s(k * 10 * MS, k * S) is None


def test_a_clock_that_stands_still_is_stalled_after_the_stall_time():
    watch = ClockWatch()
    assert watch.stalled_for_s(5 * S, 0) is None
    assert watch.stalled_for_s(5 * S, int(CLOCK_STALL_S * S)) is None
    assert watch.stalled_for_s(5 * S, int(CLOCK_STALL_S * S) + S // 2) == pytest.approx(
        CLOCK_STALL_S + 0.5
    )
    assert watch.stalled_for_s(5 * S + 1, 10 * S) is None  # moves again


def test_no_clock_yet_is_not_a_stopped_clock():
    watch = ClockWatch()
    assert watch.stalled_for_s(0, 0) is None
    assert watch.stalled_for_s(0, 60 * S) is None


# ----------------------------------------------------------------------- simulation time


def wall(publish_clock=False, rtf=1.0) -> SimTime:
    return SimTime(
        follow_ros_clock=False,
        publish_clock=publish_clock,
        real_time_factor=rtf,
        system_now_ns=1_700 * S,
    )


def test_on_the_wall_clock_stamps_are_the_system_time_at_start_plus_the_simulation():
    time = wall()
    time.start(50 * S)
    assert time.now_ns(50 * S) == 0
    assert time.now_ns(53 * S + 5) == 3 * S + 5
    assert time.stamp_ns(3 * S) == 1_703 * S
    assert not time.waiting


def test_publishing_clock_the_simulation_starts_at_zero_at_the_real_time_factor():
    time = wall(publish_clock=True, rtf=4.0)
    time.start(50 * S)
    assert time.now_ns(52 * S) == 8 * S
    assert time.stamp_ns(8 * S) == 8 * S


def test_dropped_time_is_skipped_not_stepped():
    time = wall(rtf=2.0)
    time.start(0)
    assert time.now_ns(10 * S) == 20 * S
    time.drop(4 * S)  # 4 s of simulation = 2 s of wall time at 2x
    assert time.now_ns(10 * S) == 16 * S


def test_an_external_clock_is_followed_from_its_first_reading():
    time = SimTime(
        follow_ros_clock=True, publish_clock=False, real_time_factor=1.0, system_now_ns=7 * S
    )
    time.start(0)
    assert time.waiting and time.now_ns(0, 0) is None  # no /clock yet
    assert time.now_ns(99 * S, 500 * S) == 0
    assert not time.waiting
    assert time.now_ns(0, 502 * S) == 2 * S  # the monotonic clock plays no part
    assert time.stamp_ns(2 * S) == 502 * S
    time.restart_at(100 * S, 2 * S)  # a looping bag jumped back to 100 s
    assert time.now_ns(0, 101 * S) == 3 * S
    time.drop(S)
    assert time.now_ns(0, 101 * S) == 2 * S
