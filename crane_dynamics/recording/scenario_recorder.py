"""Recording ``crane-dynamics simulate --out run.mcap``: scenario steps into a RunRecorder.

``open_scenario_recorder(path, scenario, crane)`` returns a context manager whose
``record_step(record)`` takes each :class:`crane_dynamics.scenario.StepRecord` of
``run_scenario``: the first (the start state) is recorded as a ``reset`` event and a state;
every later one as the applied input of that model step (after the events that preceded it,
e.g. the emergency stop) and, if it is an output step, its state. The equilibrium is tracked only at output steps (as ``run_scenario`` does), which the
file records, so re-simulation does the same.

Chunks close every second of *simulated* time (as well as every second of wall time), so a
file cut at any byte loses at most the last simulated second, however fast the run.

Markers (for Foxglove/RViz) are recorded every ``marker_period`` s of simulation time (default
0.5 s): they are the costliest message to build and add nothing to the analysis.
"""

from __future__ import annotations

from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

from crane_dynamics.interface.format import EQUILIBRIUM_AT_RECORDED_STATES
from crane_dynamics.interface.recorder import SimulatorSetup
from crane_dynamics.recording.recorder import RunRecorder

if TYPE_CHECKING:
    from crane_dynamics.model.config import Crane
    from crane_dynamics.scenario import Scenario, StepRecord

CHUNK_SPAN_NS = 1_000_000_000  # at most 1 s of simulated time per chunk


class ScenarioRecorder:
    """A RunRecorder fed with scenario step records (see the module docstring)."""

    def __init__(
        self,
        path: str | Path,
        scenario: Scenario,
        crane: Crane,
        marker_period: float = 0.5,
        config_text: str | None = None,
        file_name: str | None = None,
    ):
        self.scenario = scenario
        self.step = float(scenario.step)
        run_info = {
            "source": "crane-dynamics simulate",
            "scenario": scenario.name,
            "mode": scenario.mode.value,
            "emergency_stop": scenario.emergency_stop,
            "step": self.step,
            "output_period": float(scenario.output_period),
            "start": {
                "hook_position": None
                if scenario.hook_position is None
                else [float(v) for v in scenario.hook_position],
                "at_equilibrium": bool(scenario.at_equilibrium),
            },
            "crane_path": str(scenario.crane_path),
            "scenario_yaml": scenario.source_text,
        }
        if config_text is None:
            from crane_dynamics.model.yaml_source import read_text

            config_text = read_text(scenario.crane_path)
        self.recorder = RunRecorder(
            path,
            crane,
            config_text,
            run_info,
            drive=scenario.mode,
            dt=self.step,
            simulator=SimulatorSetup(EQUILIBRIUM_AT_RECORDED_STATES),
            marker_period_ns=int(round(marker_period * 1e9)),
            max_chunk_log_span_ns=CHUNK_SPAN_NS,
            file_name=file_name,
        )
        self._steps = -1

    @property
    def path(self) -> Path:
        return self.recorder.path

    @property
    def error(self) -> Exception | None:
        return self.recorder.error

    def record_step(self, record: StepRecord) -> None:
        """Record one StepRecord of ``run_scenario`` (the first is the start state)."""
        rec = self.recorder
        if self._steps < 0 or record.input is None:
            rec.record_reset(0, self.scenario.hook_position, self.scenario.at_equilibrium)
            rec.record_state(record.state)
            self._steps = 0
            return
        stamp_ns = rec.stamp_ns(self._steps * self.step)
        for event in record.events:  # before the step they act on
            rec.record_event(stamp_ns, event)
        rec.record_applied(stamp_ns, record.input)
        self._steps += 1
        if record.is_output:
            rec.record_state(record.state)

    def finish(self) -> None:
        self.recorder.finish()

    def __enter__(self) -> ScenarioRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.finish()


def open_scenario_recorder(
    path: str | Path,
    scenario: Scenario,
    crane: Crane,
    marker_period: float = 0.5,
    config_text: str | None = None,
    file_name: str | None = None,
) -> ScenarioRecorder:
    """The recorder ``crane-dynamics simulate --out`` uses (a context manager); ``file_name``
    is the final name when ``path`` is a temporary one."""
    return ScenarioRecorder(path, scenario, crane, marker_period, config_text, file_name)
