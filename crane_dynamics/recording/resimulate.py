"""Re-simulation: rebuild the model from a run file and replay its recorded inputs.

The model is the crane the run had (:meth:`Run.crane() <crane_dynamics.recording.reader.Run
.crane>`: the embedded config with the recorded load mass), set up as the file's simulator
record says. The file is then walked in write order: ``reset`` / ``load_mass`` /
``drum_limits`` / ``emergency_stop`` / ``release_brake`` events are applied as they come, the
trolley's and bridge's applied speeds (``~/applied_travel_speed``, written just before each
step's drive input; absent in files of before the trolley moved: both zero) go with the next
applied input, every recorded applied input is one model step through :func:`crane_dynamics.drive.step` (the function the scenario runner and the node
step with), and every recorded state is compared, field by field, with the model's state at
that point. The model is deterministic, so for the same package version the largest
difference is exactly zero. Needs no rclpy.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from crane_dynamics import drive
from crane_dynamics.errors import ConfigError, CraneError, CraneFault, RecordingError
from crane_dynamics.interface.format import (
    BRIDGE_JOINT,
    EMERGENCY_STOP_EVENT,
    EQUILIBRIUM_AT_RECORDED_STATES,
    EQUILIBRIUM_OFF,
    METADATA_NAME,
    RELEASE_BRAKE_EVENT,
    TROLLEY_JOINT,
    drive_name,
    model_source_hash,
)
from crane_dynamics.recording.reader import (
    applied_values,
    decode_message,
    decoder,
    embedded_crane,
    event_of,
    iter_messages,
    message_progress,
    parse_metadata_yaml,
    run_topics,
    scan_file,
    state_layout,
)
from crane_dynamics.recording.state_codec import max_abs_difference


@dataclass
class ResimResult:
    """How a re-simulation compared with the recording."""

    path: Path
    steps: int = 0
    states_compared: int = 0
    faults: int = 0
    max_difference: float = 0.0
    per_field: dict[str, float] = field(default_factory=dict)
    worst_field: str = ""
    worst_time: float = float("nan")
    recorded_version: str = ""
    same_model_code: bool | None = None  # None: the file does not say
    complete_file: bool = True

    @property
    def identical(self) -> bool:
        return self.states_compared > 0 and self.max_difference == 0.0

    def report(self) -> str:
        lines = [
            f"{self.path}: {self.steps} model steps, {self.states_compared} recorded states "
            f"compared (recorded with crane_dynamics {self.recorded_version or '?'})"
        ]
        if self.same_model_code is False:
            lines.append(
                "  the model's source differs from the one that recorded the file: "
                "differences are expected"
            )
        elif self.same_model_code:
            lines.append("  the model's source is the one that recorded the file")
        if not self.complete_file:
            lines.append("  the file was not finished (cut short); compared what it holds")
        if self.faults:
            lines.append(f"  {self.faults} model fault(s) during re-simulation")
        lines.append(
            f"  largest difference from the recorded states: {self.max_difference:.3g}"
            + (
                f" ({self.worst_field} at t = {self.worst_time:.3f} s)"
                if self.max_difference > 0
                else " (identical)"
            )
        )
        nonzero = {k: v for k, v in self.per_field.items() if v > 0}
        for name, value in sorted(nonzero.items(), key=lambda kv: -kv[1])[:8]:
            lines.append(f"    {name:24s} {value:.3g}")
        return "\n".join(lines)


def _options(path: Path, meta: dict[str, str]) -> tuple[str, float | None, float | None]:
    """(equilibrium option, drum max speed, drum max acceleration) of the recorded setup."""
    raw = parse_metadata_yaml(path, "simulator", meta.get("simulator", "")) or {}
    if not isinstance(raw, dict):
        raise RecordingError(path, "metadata 'simulator' is not a mapping")
    if "equilibrium" in raw:
        equilibrium = str(raw["equilibrium"])
    else:  # format 1: track_equilibrium true/false, or the string "recorded_states"
        old = raw.get("track_equilibrium", True)
        equilibrium = (
            EQUILIBRIUM_AT_RECORDED_STATES
            if old == "recorded_states"
            else "every_step"
            if old
            else EQUILIBRIUM_OFF
        )

    def limit(key: str) -> float | None:
        value = raw.get(key)
        if value is None:
            return None
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not np.isfinite(value)
            or value <= 0
        ):
            raise RecordingError(
                path, f"metadata 'simulator' {key} = {value!r} is not a positive number"
            )
        return float(value)

    return equilibrium, limit("drum_max_speed"), limit("drum_max_acceleration")


def resimulate(
    path: str | Path, *, progress: bool = False, simulator_factory: Callable[..., Any] | None = None
) -> ResimResult:
    """Re-run the recorded inputs of ``path`` through a fresh model; see the module docstring.

    Raises RecordingError (one line) for a file that is not a crane run or was damaged."""
    from crane_dynamics.model.simulator import Simulator

    path = Path(path)
    scan = scan_file(path)
    result = ResimResult(path)
    roles = {
        topic: role
        for role, topic in run_topics(scan).items()
        if role in ("state", "applied", "applied_travel", "events")
    }
    meta = scan.last_metadata(METADATA_NAME)
    run_crane = embedded_crane(scan)
    kind = drive_name(meta.get("drive", drive.DRUM_SPEED))
    if kind not in drive.DRIVE_KINDS:
        raise RecordingError(
            path, f"metadata 'drive' = {kind!r} is not one of {', '.join(drive.DRIVE_KINDS)}"
        )
    kind = drive.DriveKind(kind)
    layout = state_layout(scan)
    dt = _step_of(path, meta)
    result.recorded_version = meta.get("package_version", "")
    if meta.get("model_source_sha256"):
        result.same_model_code = meta["model_source_sha256"] == model_source_hash()
    equilibrium, max_speed, max_acceleration = _options(path, meta)
    per_output = equilibrium == EQUILIBRIUM_AT_RECORDED_STATES
    factory = simulator_factory or Simulator
    sim = factory(run_crane, track_equilibrium=equilibrium != EQUILIBRIUM_OFF)
    if max_speed is not None or max_acceleration is not None:
        sim.set_drum_limits(max_speed=max_speed, max_acceleration=max_acceleration)
    decode = decoder()
    bar = message_progress(scan, roles, f"resimulating {path.name}") if progress else None
    state: Any = None
    worst = -1.0
    pending: list[drive.DriveInput] = []  # an input waiting to know if its state was recorded
    travel = {TROLLEY_JOINT: 0.0, BRIDGE_JOINT: 0.0}  # the next step's travel speeds

    def run_step(drive_input: drive.DriveInput, is_output: bool) -> None:
        nonlocal state
        if state is None:
            state = sim.reset()
        if per_output:
            sim.track_equilibrium = is_output
        try:
            state = drive.step(sim, drive_input, dt)
        except CraneFault:
            result.faults += 1
        result.steps += 1

    def applied_input(decoded: Any, log_time_ns: int) -> drive.DriveInput:
        values = applied_values(decoded)
        if not values or not all(np.isfinite(values)):
            raise RecordingError(
                path,
                f"an applied input at log time {log_time_ns} ns holds "
                f"{values!r}, not finite values",
            )
        speeds = {"trolley_speed": travel[TROLLEY_JOINT], "bridge_speed": travel[BRIDGE_JOINT]}
        if kind == drive.DRUM_SPEED:
            return drive.DriveInput(kind, values[0], **speeds)
        return drive.DriveInput(kind, values[0], values[1] if len(values) > 1 else None, **speeds)

    def travel_speeds(decoded: Any, log_time_ns: int) -> dict[str, float]:
        names = list(getattr(decoded, "name", ()))
        values = [float(v) for v in getattr(decoded, "velocity", ())]
        speeds = dict(zip(names, values, strict=False))
        if set(speeds) != set(travel) or len(values) != len(names) or not all(np.isfinite(values)):
            raise RecordingError(
                path,
                f"an applied travel speed at log time {log_time_ns} ns "
                f"holds {names!r} = {values!r}, not finite trolley and bridge "
                "speeds",
            )
        return speeds

    try:
        for msg in iter_messages(path, roles, None, bar.update if bar is not None else None):
            role = roles[msg.topic]
            decoded = decode_message(path, decode, msg)
            if pending:
                run_step(pending.pop(), role == "state")
            if role == "events":
                new_state = _apply_event(path, sim, event_of(path, getattr(decoded, "data", "")))
                if new_state is not None:
                    state = new_state
            elif role == "applied_travel":
                travel.update(travel_speeds(decoded, msg.log_time_ns))
            elif role == "applied":
                pending.append(applied_input(decoded, msg.log_time_ns))
            else:  # a recorded state
                if state is None:
                    state = sim.reset()
                try:
                    recorded = layout.decode(np.asarray(decoded.data, dtype=np.float64))
                except ValueError as exc:
                    raise RecordingError(
                        path, f"a state at log time {msg.log_time_ns} ns: {exc}"
                    ) from None
                model = {f.name: getattr(state, f.name) for f in dataclasses.fields(state)}
                for name, value in max_abs_difference(recorded, model).items():
                    if value > result.per_field.get(name, -1.0):
                        result.per_field[name] = value
                    if value > worst:
                        worst = value
                        result.worst_field = name
                        result.worst_time = float(recorded["t"])
                result.states_compared += 1
        if pending:
            run_step(pending.pop(), False)
    finally:
        if bar is not None:
            bar.close()
    if result.steps == 0 and result.states_compared == 0:
        raise RecordingError(path, "holds no recorded inputs or states")
    result.max_difference = max(result.per_field.values(), default=0.0)
    result.complete_file = scan.complete
    return result


def _step_of(path: Path, meta: dict[str, str]) -> float:
    text = meta.get("dt", "")
    try:
        dt = float(text)
    except ValueError:
        raise RecordingError(path, f"metadata 'dt' = {text[:40]!r} is not the model step") from None
    if not (np.isfinite(dt) and 0.0 < dt <= 10.0):
        raise RecordingError(
            path, f"metadata 'dt' = {text[:40]!r} is not a model step in (0, 10] s"
        )
    return dt


def _apply_event(path: Path, sim: Any, event: dict[str, Any]) -> Any:
    """Apply a recorded event to ``sim``; returns the new state after a reset, else None."""
    kind = event.get("event")
    try:
        if kind == "reset":
            position = event.get("hook_position")
            return sim.reset(
                hook_position=position, at_equilibrium=bool(event.get("at_equilibrium", False))
            )
        if kind == "load_mass":
            sim.set_load_mass(float(event["value"]))
        elif kind == "drum_limits":
            sim.set_drum_limits(
                max_speed=event.get("max_speed"), max_acceleration=event.get("max_acceleration")
            )
        elif kind == EMERGENCY_STOP_EVENT:
            sim.emergency_stop()
        elif kind == RELEASE_BRAKE_EVENT:
            sim.release_brake()
    except (CraneError, KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, CraneFault):
            raise RecordingError(
                path, f"recorded {kind} event cannot be replayed ({exc.code}: {exc})"
            ) from None
        reason = str(exc) if isinstance(exc, ConfigError) else f"{type(exc).__name__}: {exc}"
        raise RecordingError(
            path, f"recorded {kind} event {str(event)[:80]} is damaged ({reason})"
        ) from None
    return None
