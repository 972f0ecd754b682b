"""Re-simulation: rebuild the model from a run file and replay its recorded inputs.

The model is rebuilt from the embedded crane config (``crane_from_dict`` on the YAML text),
with the recorded load mass and simulator settings. The file is then walked in write order:
``reset`` / ``load_mass`` / ``drum_limits`` events are applied as they come, every recorded
applied input is one model step (``Simulator.step(drum_speed, dt)`` or
``Simulator.step_hoist(height, dt, hoist_speed)``, whichever the run's drive was), and every
recorded state is compared, field by field, with the model's state at that point. The model
is deterministic, so for the same package version the largest difference is exactly zero.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

from crane_dynamics.errors import CraneFault
from crane_dynamics.recording.errors import RecordingError
from crane_dynamics.recording.reader import (decoder, iter_messages, message_progress,
                                            run_topics, scan_file)
from crane_dynamics.recording.recorder import METADATA_NAME
from crane_dynamics.recording.state_codec import StateLayout, max_abs_difference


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
    same_model_code: bool | None = None   # None: the file does not say
    complete_file: bool = True

    @property
    def identical(self) -> bool:
        return self.states_compared > 0 and self.max_difference == 0.0

    def report(self) -> str:
        lines = [f"{self.path}: {self.steps} model steps, {self.states_compared} recorded states "
                 f"compared (recorded with crane_dynamics {self.recorded_version or '?'})"]
        if self.same_model_code is False:
            lines.append("  the model's source differs from the one that recorded the file: "
                         "differences are expected")
        elif self.same_model_code:
            lines.append("  the model's source is the one that recorded the file")
        if not self.complete_file:
            lines.append("  the file was not finished (cut short); compared what it holds")
        if self.faults:
            lines.append(f"  {self.faults} model fault(s) during re-simulation")
        lines.append(f"  largest difference from the recorded states: {self.max_difference:.3g}"
                     + (f" ({self.worst_field} at t = {self.worst_time:.3f} s)"
                        if self.max_difference > 0 else " (identical)"))
        nonzero = {k: v for k, v in self.per_field.items() if v > 0}
        for name, value in sorted(nonzero.items(), key=lambda kv: -kv[1])[:8]:
            lines.append(f"    {name:24s} {value:.3g}")
        return "\n".join(lines)


def resimulate(path: str | Path, *, progress: bool = False,
               simulator_factory: Callable[..., Any] | None = None) -> ResimResult:
    """Re-run the recorded inputs of ``path`` through a fresh model; see the module docstring."""
    from crane_dynamics.model.config import crane_from_dict, with_load_mass
    from crane_dynamics.model.simulator import Simulator

    path = Path(path)
    scan = scan_file(path)
    result = ResimResult(path)
    roles = {topic: role for role, topic in run_topics(scan).items()
             if role in ("state", "applied", "events")}
    decode = decoder()
    bar = message_progress(scan, roles, f"resimulating {path.name}") if progress else None
    sim: Any = None
    meta: dict[str, str] = {}
    layout: StateLayout | None = None
    drive = "drum_speed"
    dt = 0.0
    state: Any = None
    worst = -1.0

    def setup() -> None:
        nonlocal sim, meta, drive, dt, per_output
        meta = scan.last_metadata(METADATA_NAME)
        if not meta.get("crane_config"):
            raise RecordingError(path, "has no embedded crane config: not a crane_dynamics run")
        drive = meta.get("drive", "drum_speed")
        if not meta.get("dt"):
            raise RecordingError(path, "does not record the model step (dt)")
        dt = float(meta["dt"])
        result.recorded_version = meta.get("package_version", "")
        if meta.get("model_source_sha256"):
            from crane_dynamics.recording.recorder import model_source_hash

            result.same_model_code = meta["model_source_sha256"] == model_source_hash()
        crane = crane_from_dict(yaml.safe_load(meta["crane_config"]),
                                source=f"{path}:crane.yaml")
        if meta.get("load_mass") and float(meta["load_mass"]) != crane.load.mass:
            crane = with_load_mass(crane, float(meta["load_mass"]))
        options = yaml.safe_load(meta.get("simulator", "")) or {}
        factory = simulator_factory or Simulator
        kwargs = {}
        if options.get("track_equilibrium") == "recorded_states":
            per_output = True
            kwargs["track_equilibrium"] = True
        elif "track_equilibrium" in options:
            kwargs["track_equilibrium"] = bool(options["track_equilibrium"])
        sim = factory(crane, **kwargs)
        limits = {k: options[k] for k in ("drum_max_speed", "drum_max_acceleration")
                  if options.get(k) is not None}
        if limits:
            sim.set_drum_limits(max_speed=limits.get("drum_max_speed"),
                                max_acceleration=limits.get("drum_max_acceleration"))

    pending: list[Any] = []      # an applied input waiting to know if its state was recorded
    per_output = False           # track the equilibrium only at recorded states (scenarios)

    def run_step(decoded: Any, is_output: bool) -> None:
        nonlocal state
        if state is None:
            state = sim.reset()
        if per_output:
            sim.track_equilibrium = is_output
        try:
            if drive == "hoist_height":
                speed = float(decoded.velocity[0]) if len(decoded.velocity) else None
                state = sim.step_hoist(float(decoded.position[0]), dt, hoist_speed=speed)
            else:
                state = sim.step(float(decoded.velocity[0]), dt)
        except CraneFault:
            result.faults += 1
        result.steps += 1

    try:
        setup()
        for msg in iter_messages(path, roles, None, bar.update if bar is not None else None):
            role = roles[msg.topic]
            decoded = decode(msg.data, msg.type_name)
            if pending:
                run_step(pending.pop(), role == "state")
            if role == "events":
                event = yaml.safe_load(decoded.data) or {}
                kind = event.get("event")
                if kind == "reset":
                    state = sim.reset(hook_position=event.get("hook_position"),
                                      at_equilibrium=bool(event.get("at_equilibrium", False)))
                elif kind == "load_mass":
                    sim.set_load_mass(float(event["value"]))
                elif kind == "drum_limits":
                    sim.set_drum_limits(max_speed=event.get("max_speed"),
                                        max_acceleration=event.get("max_acceleration"))
            elif role == "applied":
                pending.append(decoded)
            else:  # a recorded state
                if layout is None:
                    layout = StateLayout.from_yaml(
                        scan.last_metadata(METADATA_NAME).get("state_layout", ""))
                if state is None:
                    state = sim.reset()
                recorded = layout.decode(np.asarray(decoded.data, dtype=np.float64))
                model = {f.name: getattr(state, f.name) for f in dataclasses.fields(state)}
                diffs = max_abs_difference(recorded, model)
                for name, value in diffs.items():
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
