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

from crane_dynamics.recording.errors import RecordingError

__all__ = ["RecordingError"]
