"""Recording ``crane-dynamics simulate --out run.mcap``: scenario steps into a RunRecorder.

``open_scenario_recorder(path, scenario, crane)`` returns a context manager whose
``record_step(record)`` takes each :class:`crane_dynamics.scenario.StepRecord` of
``run_scenario``: the first (the start state) is recorded as a ``reset`` event and a state;
every later one as the applied input of that model step (drum speed, or prescribed height and
hoist speed) and, if it is an output step, its state. The equilibrium is tracked only at output
steps (as ``run_scenario`` does), which the file records, so re-simulation does the same.

Markers (for Foxglove/RViz) are recorded every ``marker_period`` s of simulation time (default
0.5 s): they are the costliest message to build and add nothing to the analysis.
"""

from __future__ import annotations

from pathlib import Path
from types import TracebackType
from typing import Any

from crane_dynamics.recording.recorder import RunRecorder

_DRIVES = {"drum_speed": "drum_speed", "hoist_speed": "hoist_height"}


class ScenarioRecorder:
    """A RunRecorder fed with scenario step records (see the module docstring)."""

    def __init__(self, path: str | Path, scenario: Any, crane: Any,
                 marker_period: float = 0.5):
        self.scenario = scenario
        self.step = float(scenario.step)
        run_info = {
            "source": "crane-dynamics simulate",
            "scenario": scenario.name,
            "mode": scenario.mode,
            "step": self.step,
            "output_period": float(scenario.output_period),
            "start": {"hook_position": None if scenario.hook_position is None
                      else [float(v) for v in scenario.hook_position],
                      "at_equilibrium": bool(scenario.at_equilibrium)},
            "crane_path": str(scenario.crane_path),
            "scenario_yaml": scenario.source_text,
        }
        config_text = Path(scenario.crane_path).read_text(encoding="utf-8")
        self.recorder = RunRecorder(path, crane, config_text, run_info,
                                    drive=_DRIVES[scenario.mode], dt=self.step,
                                    simulator={"track_equilibrium": "recorded_states"},
                                    marker_period_ns=int(round(marker_period * 1e9)))
        self._steps = -1

    @property
    def path(self) -> Path:
        return self.recorder.path

    def record_step(self, record: Any) -> None:
        """Record one StepRecord of ``run_scenario`` (the first is the start state)."""
        rec = self.recorder
        if self._steps < 0:
            rec.record_reset(0, self.scenario.hook_position, self.scenario.at_equilibrium)
            rec.record_state(record.state)
            self._steps = 0
            return
        start_ns = rec.stamp_ns(self._steps * self.step)
        if rec.drive == "hoist_height":
            rec.record_applied(start_ns, record.command, hoist_speed=record.command_rate)
        else:
            rec.record_applied(start_ns, record.command)
        self._steps += 1
        if record.is_output:
            rec.record_state(record.state)

    def finish(self) -> None:
        self.recorder.finish()

    def __enter__(self) -> "ScenarioRecorder":
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.finish()


def open_scenario_recorder(path: str | Path, scenario: Any, crane: Any,
                           marker_period: float = 0.5) -> ScenarioRecorder:
    """The recorder ``crane-dynamics simulate --out`` uses (a context manager)."""
    return ScenarioRecorder(path, scenario, crane, marker_period)
