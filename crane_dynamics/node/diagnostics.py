"""The node's ``/diagnostics`` status as a pure function of a snapshot of the node.

:func:`status` takes a :class:`Snapshot` (plain values the node copies out at the diagnostics
rate) and the counters of the status before, and returns the ``DiagnosticStatus`` and the
counters to pass next time: a counter's growth since then (commands rejected, clamped or late,
publish periods missed, time dropped) is a warning for one status. No rclpy and no side
effects: the node does the logging and reads the graph and the recorder. The keys and the
messages are documented in docs/node.md ("Diagnostics").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus

from crane_dynamics.interface import messages

COUNTERS = ("rejected", "clamped", "late", "missed", "dropped")
Counters = dict[str, float]
NO_COUNTS: Counters = dict.fromkeys(COUNTERS, 0)


@dataclass(frozen=True)
class Channel:
    """One speed command channel (drum, trolley, bridge) at the snapshot."""

    name: str  # drum, trolley, bridge
    topic: str  # drum_speed_cmd, ...
    unit: str
    limit: float
    command: float | None  # the last command, None before the first
    command_age_s: float  # simulated time since it came (0 without one)
    rate_hz: float
    applied: float
    clamped: int
    rejected: int
    late: int

    @property
    def key(self) -> str:
        # The drum's keys keep their names of before the trolley and bridge had commands.
        return "command" if self.name == "drum" else f"{self.name}_command"


@dataclass(frozen=True)
class Snapshot:
    """What the status is made of, copied out of the node."""

    name: str  # the status name: "<node full name>: simulation"
    hardware_id: str  # the crane's name
    sim_time_s: float
    model_time_s: float
    fault: tuple[str, str, float] | None  # code, message, simulation time (s)
    channels: tuple[Channel, ...]
    command_timeout_s: float
    drum_speed: float
    trolley_position: float
    trolley_speed: float
    bridge_angle: float
    bridge_speed: float
    brake_engaged: bool
    span_names: tuple[str, ...]
    span_tensions: tuple[float, ...]
    max_tension_limit: float
    load_mass: float
    step_time_last_ms: float
    step_time_p99_ms: float
    tick_time_p99_ms: float
    latency_p99_ms: float
    publish_time_p99_ms: float
    commands_received: int
    unheard: tuple[str, ...]  # command publishers whose messages cannot reach the node
    missed_periods: int
    dropped_s: float
    real_time_factor: float
    version: str
    clock_problem: str | None  # "waiting for /clock", a stopped /clock, or None
    record_path: str
    recording_problem: str | None
    recording_dropped: int


def status(snapshot: Snapshot, reported: Counters) -> tuple[DiagnosticStatus, Counters]:
    """The status of ``snapshot``, and its counters; ``reported`` are the last status's."""
    s = snapshot
    errors: list[str] = []
    warnings: list[str] = []
    values: dict[str, Any] = {"sim_time": s.sim_time_s, "model_time": s.model_time_s}
    if s.fault is not None:
        code, message, fault_time = s.fault
        errors.append(f"fault {code}: {message}")
    values["fault"] = s.fault[0] if s.fault else "none"
    if s.fault is not None:
        values["fault_sim_time"] = s.fault[2]
    for channel in s.channels:
        if channel.command is not None or channel.name == "drum":
            values[f"{channel.key}_rate"] = channel.rate_hz
        if channel.command is None:
            if channel.name == "drum":
                values["command_age"] = "none received"
            continue
        values[f"{channel.key}_age"] = channel.command_age_s
        values[channel.key] = channel.command
        if channel.command_age_s > s.command_timeout_s:
            what = "command" if channel.name == "drum" else channel.topic
            warnings.append(
                f"{what} timed out ({channel.command_age_s:.2f} s > {s.command_timeout_s:g} s)"
                f": {channel.name} stopping"
            )
    for channel in s.channels:
        values[f"applied_{channel.name}_speed"] = channel.applied
    values["drum_speed"] = s.drum_speed
    values["trolley_position"] = s.trolley_position
    values["trolley_speed"] = s.trolley_speed
    values["bridge_angle"] = s.bridge_angle
    values["bridge_speed"] = s.bridge_speed
    values["brake_engaged"] = s.brake_engaged
    if s.brake_engaged:
        warnings.append(
            "hoist brake engaged (emergency stop): the drum is held; "
            "~/release_brake or ~/reset to go on"
        )
    tensions = s.span_tensions
    index = max(range(len(tensions)), key=tensions.__getitem__) if tensions else 0
    values["max_tension"] = tensions[index] if tensions else 0.0
    values["max_tension_span"] = s.span_names[index] if tensions else ""
    values["max_tension_limit"] = s.max_tension_limit
    if tensions and tensions[index] > s.max_tension_limit:
        warnings.append(
            f"span {s.span_names[index]} tension "
            f"{tensions[index]:.0f} N above the limit {s.max_tension_limit:.0f} N"
        )
    values["load_mass"] = s.load_mass
    values["step_time_last_ms"] = s.step_time_last_ms
    values["step_time_p99_ms"] = s.step_time_p99_ms
    values["tick_time_p99_ms"] = s.tick_time_p99_ms
    values["latency_p99_ms"] = s.latency_p99_ms
    values["publish_time_p99_ms"] = s.publish_time_p99_ms
    values["commands_received"] = s.commands_received
    values["unheard_command_publishers"] = len(s.unheard)
    warnings.extend(f"{problem}: not received" for problem in s.unheard)
    counters: Counters = {
        "rejected": sum(channel.rejected for channel in s.channels),
        "clamped": sum(channel.clamped for channel in s.channels),
        "late": sum(channel.late for channel in s.channels),
        "missed": s.missed_periods,
        "dropped": s.dropped_s,
    }
    values["rejected_nonfinite"] = counters["rejected"]
    values["clamped_commands"] = counters["clamped"]
    values["late_commands"] = counters["late"]
    values["missed_periods"] = counters["missed"]
    values["dropped_time"] = counters["dropped"]
    news = {k: counters[k] - reported.get(k, 0) for k in COUNTERS}
    if news["rejected"]:
        warnings.append(f"{news['rejected']:g} non-finite command(s) rejected")
    if news["clamped"]:
        limits = ", ".join(
            f"±{channel.limit:g} {channel.unit}" for channel in s.channels if channel.clamped
        )
        warnings.append(f"{news['clamped']:g} command(s) clamped to {limits}")
    if news["late"]:
        warnings.append(
            f"{news['late']:g} command(s) came after command_timeout "
            f"({s.command_timeout_s:g} s): the drive stopped between commands"
        )
    if news["missed"]:
        warnings.append(f"{news['missed']:g} publish period(s) missed")
    if news["dropped"] > 0.0:
        warnings.append(f"overloaded: {news['dropped']:.2f} s of simulation time dropped")
    values["real_time_factor"] = s.real_time_factor
    values["version"] = s.version
    if s.clock_problem:
        warnings.append(s.clock_problem)
    values["record_path"] = s.record_path or "off"
    if s.recording_problem:
        errors.append(s.recording_problem)
    if s.recording_dropped:
        warnings.append(f"recording dropped {s.recording_dropped} message(s): the disk is slow")
    if errors:
        level, text = DiagnosticStatus.ERROR, "; ".join(errors + warnings)
    elif warnings:
        level, text = DiagnosticStatus.WARN, "; ".join(warnings)
    else:
        level, text = DiagnosticStatus.OK, "running"
    message = messages.diagnostic_status(level, s.name, text, s.hardware_id, values)
    return message, counters
