"""Recording, replay and analysis of crane runs as MCAP files in the ROS 2 (``ros2``) profile.

The run file's vocabulary (schemas, QoS, topics, metadata names, CDR) is the interface layer's
(:mod:`crane_dynamics.interface`); this package writes, reads and uses the files:

- writing: :mod:`.writer` (:class:`~.writer.McapRos2Writer`, bytes in, no rclpy),
  :mod:`.state_codec` (the complete state as one vector), :mod:`.recorder`
  (:class:`RunRecorder`, what the node and ``crane-dynamics simulate --out`` record through),
  :mod:`.scenario_recorder` (a scenario's steps into a recorder), :mod:`.signals` (finishing
  a file on SIGINT and SIGTERM in a plain loop);
- reading: :mod:`.reader` (one scanning path for finished and cut files; the analysis API
  :func:`load_run`), :mod:`.repair` (a cut file rewritten complete);
- using: :mod:`.replay` (republish with the recorded timing; rclpy, on call),
  :mod:`.resimulate` (the model re-run on the recorded inputs), :mod:`.analysis` and
  :mod:`.plots` (``analyze``: figures, CSV, summary);
- :mod:`.cli` (the ``replay``, ``resimulate``, ``analyze`` and ``repair`` subcommands) and
  :mod:`.errors` (:class:`RecordingError`).

Importing the package imports no rclpy: its exports below load on first use. See
docs/recording.md.
"""

from typing import Any

from crane_dynamics.recording.errors import RecordingError

__all__ = ["RecordingError", "RunRecorder", "load_run", "open_scenario_recorder", "resimulate"]


def __getattr__(name: str) -> Any:
    """Lazy exports, so that importing the package does not import rclpy."""
    if name == "RunRecorder":
        from crane_dynamics.recording.recorder import RunRecorder

        return RunRecorder
    if name == "load_run":
        from crane_dynamics.recording.reader import load_run

        return load_run
    if name == "open_scenario_recorder":
        from crane_dynamics.recording.scenario_recorder import open_scenario_recorder

        return open_scenario_recorder
    if name == "resimulate":
        from crane_dynamics.recording.resimulate import resimulate

        return resimulate
    raise AttributeError(name)
