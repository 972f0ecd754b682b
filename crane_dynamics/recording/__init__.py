"""Recording, replay and analysis of crane runs as MCAP files in the ROS 2 (``ros2``) profile.

Layers:

- format (no rclpy): :mod:`.msgdefs` (``ros2msg`` schemas), :mod:`.qos` (``offered_qos_profiles``),
  :mod:`.writer` (:class:`McapRos2Writer`), :mod:`.reader` (raw messages, robust to files cut
  short; the analysis API :func:`load_run`);
- ROS: :mod:`.ros` (rclpy serialisation, QoS), :mod:`.recorder` (:class:`RunRecorder`, used by
  the node and ``crane-dynamics simulate --out``), :mod:`.replay`, :mod:`.resimulate`;
- tools: :mod:`.plots`, :mod:`.cli` (``replay``, ``resimulate``, ``analyze`` subcommands).

See docs/recording.md.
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
