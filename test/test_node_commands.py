"""The node's speed commands without rclpy (crane_dynamics.node.commands): timeout, clamp,
NaN, and the rate at which they come."""

from __future__ import annotations

import math

import pytest

from crane_dynamics.interface import topics
from crane_dynamics.node.commands import RATE_WINDOW_S, SpeedInput, late_warning

pytestmark = []

S = 1_000_000_000  # ns in a second
TIMEOUT = 0.5


def drum() -> SpeedInput:
    return SpeedInput("drum", topics.COMMAND_TOPIC, "rad/s", limit=1.2)


def test_a_step_uses_the_command_until_it_times_out():
    channel = drum()
    assert channel.for_step(0, TIMEOUT) == 0.0  # nothing received: stopped
    channel.receive(0.8, 1 * S, TIMEOUT)
    assert channel.for_step(1 * S, TIMEOUT) == 0.8
    assert channel.for_step(1 * S + S // 2, TIMEOUT) == 0.8  # exactly the timeout: still on
    assert channel.for_step(1 * S + S // 2 + 1, TIMEOUT) == 0.0


@pytest.mark.parametrize("value, applied", [(5.0, 1.2), (-5.0, -1.2), (1.2, 1.2), (-0.3, -0.3)])
def test_commands_beyond_the_limit_are_clamped_and_counted(value, applied):
    channel = drum()
    receipt = channel.receive(value, 0, TIMEOUT)
    assert receipt.clamped is (abs(value) > 1.2)
    assert channel.clamped == int(abs(value) > 1.2)
    assert channel.for_step(0, TIMEOUT) == applied


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_command_is_rejected_and_the_last_good_one_stays(bad):
    channel = drum()
    channel.receive(0.4, 0, TIMEOUT)
    receipt = channel.receive(bad, S // 10, TIMEOUT)
    assert receipt.rejected and channel.rejected == 1
    assert channel.for_step(S // 10, TIMEOUT) == 0.4
    # Its age is still the good command's: the timeout is not renewed by a NaN.
    assert channel.for_step(S // 2 + 1, TIMEOUT) == 0.0


def test_clear_forgets_the_command():
    channel = drum()
    channel.receive(0.4, 0, TIMEOUT)
    channel.applied = 0.4
    channel.clear()
    assert channel.for_step(0, TIMEOUT) == 0.0 and channel.applied == 0.0


def test_commands_further_apart_than_the_timeout_are_late():
    # ros2 topic pub without -r: one message a second against a 0.5 s timeout.
    channel = drum()
    receipts = [channel.receive(0.8, k * S, TIMEOUT) for k in range(4)]
    assert [r.late_by_s for r in receipts] == [None, 1.0, 1.0, 1.0]
    assert channel.late == 3
    # 20 Hz: never late.
    fast = drum()
    assert all(fast.receive(0.8, k * S // 20, TIMEOUT).late_by_s is None for k in range(40))
    assert fast.late == 0


def test_a_late_command_after_a_stop_command_is_not_late():
    # A zero command that times out stops nothing: the drive was to stop anyway.
    channel = drum()
    channel.receive(0.0, 0, TIMEOUT)
    assert channel.receive(0.8, 3 * S, TIMEOUT).late_by_s is None


def test_the_late_warning_names_the_rate_and_the_parameter():
    text = late_warning(drum(), 1.0, TIMEOUT)
    assert text == (
        "drum_speed_cmd commands 1.00 s apart (1 Hz) but command_timeout is 0.5 s: the drum "
        "stops between them; publish at 4 Hz or more (ros2 topic pub -r 20 ...) or raise "
        "command_timeout"
    )


@pytest.mark.parametrize("hz", [1.0, 20.0, 1000.0])
def test_the_rate_is_the_commands_a_second_over_the_window(hz):
    channel = drum()
    period_ns = round(S / hz)
    count = int(3 * RATE_WINDOW_S * hz)  # longer than the window
    for k in range(count):
        channel.receive(0.1, k * period_ns, TIMEOUT)
    now = (count - 1) * period_ns
    # Over the window there are window * hz periods, and one command more at its start: at
    # 1 Hz that is 6 commands in 5 s.
    assert channel.rate_hz(now) == pytest.approx(hz, rel=0.21 if hz == 1.0 else 0.01)


def test_the_rate_falls_to_zero_when_commands_stop():
    channel = drum()
    for k in range(10):
        channel.receive(0.1, k * S // 10, TIMEOUT)
    assert channel.rate_hz(S) == pytest.approx(10.0)  # 10 commands in the first second
    assert channel.rate_hz(int((1 + RATE_WINDOW_S) * S)) == 0.0
    assert drum().rate_hz(S) == 0.0
