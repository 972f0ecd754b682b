"""The node's diagnostics without rclpy (crane_dynamics.node.diagnostics): a snapshot in, a
DiagnosticStatus out, each reason in its one line."""

from __future__ import annotations

import dataclasses

import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from crane_dynamics.node import diagnostics

pytestmark = []


def channel(name: str = "drum", **changes) -> diagnostics.Channel:
    base = diagnostics.Channel(
        name=name,
        topic=f"{name}_speed_cmd",
        unit="rad/s",
        limit=1.2,
        command=None,
        command_age_s=0.0,
        rate_hz=0.0,
        applied=0.0,
        clamped=0,
        rejected=0,
        late=0,
    )
    return dataclasses.replace(base, **changes)


def snapshot(**changes) -> diagnostics.Snapshot:
    base = diagnostics.Snapshot(
        name="/crane1/crane_node: simulation",
        hardware_id="paper_polar_crane",
        sim_time_s=12.5,
        model_time_s=12.5,
        fault=None,
        channels=(channel(), channel("trolley", unit="m/s", limit=0.5)),
        command_timeout_s=0.5,
        drum_speed=0.0,
        trolley_position=0.0,
        trolley_speed=0.0,
        bridge_angle=0.0,
        bridge_speed=0.0,
        brake_engaged=False,
        span_names=("left-1", "1-2", "2-right"),
        span_tensions=(85e3, 86e3, 85.5e3),
        max_tension_limit=150e3,
        load_mass=1e5,
        step_time_last_ms=0.2,
        step_time_p99_ms=0.3,
        tick_time_p99_ms=1.0,
        latency_p99_ms=1.5,
        publish_time_p99_ms=0.4,
        commands_received=0,
        unheard=(),
        missed_periods=0,
        dropped_s=0.0,
        real_time_factor=1.0,
        version="0.1.0",
        clock_problem=None,
        record_path="",
        recording_problem=None,
        recording_dropped=0,
    )
    return dataclasses.replace(base, **changes)


def run(snap, reported=None):
    status, counters = diagnostics.status(snap, dict(reported or diagnostics.NO_COUNTS))
    values = {kv.key: kv.value for kv in status.values}
    return status, values, counters


def test_a_quiet_node_is_ok_and_running():
    status, values, _ = run(snapshot())
    assert (status.level, status.message) == (DiagnosticStatus.OK, "running")
    assert status.name == "/crane1/crane_node: simulation"
    assert status.hardware_id == "paper_polar_crane"
    assert values["command_age"] == "none received"
    assert values["command_rate"] == "0"
    assert "trolley_command_rate" not in values  # only once a trolley command came
    assert values["max_tension_span"] == "1-2" and values["fault"] == "none"
    assert values["record_path"] == "off"


def test_a_fault_is_an_error_before_every_warning():
    snap = snapshot(fault=("slack_rope", "span 1-2 went slack", 3.0), brake_engaged=True)
    status, values, _ = run(snap)
    assert status.level == DiagnosticStatus.ERROR
    assert status.message.startswith("fault slack_rope: span 1-2 went slack; hoist brake engaged")
    assert values["fault"] == "slack_rope" and values["fault_sim_time"] == "3"


def test_a_command_older_than_the_timeout_says_which_drive_stops():
    snap = snapshot(
        channels=(
            channel(command=0.8, command_age_s=0.75, rate_hz=1.0),
            channel("trolley", command=0.1, command_age_s=0.9),
        )
    )
    status, values, _ = run(snap)
    assert status.level == DiagnosticStatus.WARN
    assert status.message == (
        "command timed out (0.75 s > 0.5 s): drum stopping; "
        "trolley_speed_cmd timed out (0.90 s > 0.5 s): trolley stopping"
    )
    assert values["command"] == "0.8" and values["trolley_command_age"] == "0.9"
    assert values["command_rate"] == "1"


@pytest.mark.parametrize(
    "counter, key, line",
    [
        ("rejected", "rejected_nonfinite", "2 non-finite command(s) rejected"),
        ("clamped", "clamped_commands", "2 command(s) clamped to ±1.2 rad/s"),
        (
            "late",
            "late_commands",
            "2 command(s) came after command_timeout (0.5 s): the drive stopped between commands",
        ),
    ],
)
def test_a_counter_warns_once_for_what_is_new(counter, key, line):
    snap = snapshot(channels=(channel(**{counter: 2}),))
    status, values, counters = run(snap)
    assert (status.level, status.message) == (DiagnosticStatus.WARN, line)
    assert values[key] == "2"
    # Passed back, the same counts are no news: OK again, the count still shown.
    status, values, _ = run(snap, counters)
    assert status.level == DiagnosticStatus.OK
    assert values[key] == "2"


def test_missed_periods_and_dropped_time_warn_for_their_growth():
    status, _, counters = run(snapshot(missed_periods=4, dropped_s=0.5))
    assert status.message == (
        "4 publish period(s) missed; overloaded: 0.50 s of simulation time dropped"
    )
    status, _, _ = run(snapshot(missed_periods=5, dropped_s=0.5), counters)
    assert status.message == "1 publish period(s) missed"


def test_a_tension_above_the_limit_names_the_span():
    status, _, _ = run(snapshot(span_tensions=(85e3, 151e3, 85e3)))
    assert status.message == "span 1-2 tension 151000 N above the limit 150000 N"


def test_the_clock_unheard_publishers_and_the_recording():
    snap = snapshot(
        clock_problem="/clock stopped at 5.000 s: no new time for 2.5 s (the simulation waits for it)",
        unheard=("/ctl publishes /drum_speed_cmd with an incompatible QoS (reliability)",),
        recording_problem="recording stopped: /tmp/run.mcap: no space left on device",
        recording_dropped=7,
        record_path="/tmp/run.mcap",
    )
    status, values, _ = run(snap)
    assert status.level == DiagnosticStatus.ERROR
    assert status.message.split("; ") == [
        "recording stopped: /tmp/run.mcap: no space left on device",
        "/ctl publishes /drum_speed_cmd with an incompatible QoS (reliability): not received",
        "/clock stopped at 5.000 s: no new time for 2.5 s (the simulation waits for it)",
        "recording dropped 7 message(s): the disk is slow",
    ]
    assert values["unheard_command_publishers"] == "1"
    assert values["record_path"] == "/tmp/run.mcap"
