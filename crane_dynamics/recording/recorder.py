"""RunRecorder: what the node and ``crane-dynamics simulate --out`` call to record a run.

One file per run, holding (topic names resolved under ``namespace``; ``~`` is ``node_name``):

- ``drum_speed_cmd`` (std_msgs/Float64): commands as received (:meth:`record_command`);
- ``hook_pose``, ``hook_twist``, ``static_pose``, ``joint_states``, ``rope_tensions``,
  ``markers``: as the node publishes them (built by
  :class:`crane_dynamics.node.messages.StateMessages`);
- ``~/applied_drum_speed`` (sensor_msgs/JointState): the command each model step used; or
  ``~/applied_hoist_height`` (JointState ``hoist``) for hoist-driven scenarios;
- ``~/crane_state`` (std_msgs/Float64MultiArray): the complete state (:mod:`.state_codec`);
- ``~/events`` (std_msgs/String, YAML): resets, load-mass and drum-limit changes;
- anything else the owner passes to :meth:`record_message`, e.g. ``/diagnostics``.

Embedded, so that the file alone reproduces the run: the crane config YAML text (attachment
``crane.yaml`` and metadata), the run parameters (attachment ``run_info.yaml``), the package
version, the drive kind, the step, the frames and the state layout (metadata record
``crane_dynamics``).

Errors: the constructor raises :class:`RecordingError` (unwritable path, full disk). A later
failure raises :class:`RecordingError` once, from the call that hit it (in background mode:
from the next call after the writer thread hit it); after that every call is a no-op and
:attr:`error` keeps the error for diagnostics, so the owner keeps running.

Background mode (``background=True``, for the node): the ``record_*`` calls only queue the
work (a few microseconds); a writer thread serialises, writes and closes chunks (also when no
messages come), in the calls' order, starting once the owner has been quiet for a few
milliseconds (between the node's ticks), so that it does not compete with the step for the
interpreter lock. Messages passed in must not be modified afterwards (the
node builds fresh ones every period). If the queue is full (the disk cannot keep up), new work
is dropped and counted in :attr:`dropped`. :meth:`finish` drains the queue first.
"""

from __future__ import annotations

import datetime as _dt
import queue
import threading
import time
from pathlib import Path
from types import TracebackType
from typing import Any, Callable, Mapping, Sequence, TypeVar

import numpy as np
import yaml

from crane_dynamics.model.config import Crane
from crane_dynamics.model.state import CraneState
from crane_dynamics.recording.errors import RecordingError
from crane_dynamics.recording.qos import Qos
from crane_dynamics.recording.ros import RosWriter, qos_from_rclpy
from crane_dynamics.recording.state_codec import StateLayout, to_message
from crane_dynamics.recording.writer import McapRos2Writer

FORMAT_VERSION = "1"
METADATA_NAME = "crane_dynamics"
DRIVES = ("drum_speed", "hoist_height")
STATE_TOPIC = "~/crane_state"
EVENTS_TOPIC = "~/events"
APPLIED_TOPICS = {"drum_speed": "~/applied_drum_speed", "hoist_height": "~/applied_hoist_height"}
HOIST_JOINT = "hoist"

_T = TypeVar("_T")
_STOP = object()


def resolve_topic(name: str, namespace: str = "", node_name: str = "crane_node") -> str:
    """The fully qualified name of a relative, private (``~/``) or absolute topic name."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    if name.startswith("/"):
        return name
    if name.startswith("~/"):
        return f"{ns}/{node_name}/{name[2:]}"
    return f"{ns}/{name}"


def model_source_hash() -> str:
    """SHA-256 over the model's source files (``crane_dynamics/model/*.py``), so that a
    re-simulation can tell whether it runs the code that made the recording."""
    import hashlib

    root = Path(__file__).resolve().parents[1] / "model"
    digest = hashlib.sha256()
    try:
        sources = sorted(root.glob("*.py"))
        for path in sources:
            digest.update(path.name.encode())
            digest.update(b"\0")
            digest.update(path.read_bytes())
            digest.update(b"\0")
    except OSError:
        return ""  # sources not readable (e.g. a zipped install): unknown
    return digest.hexdigest() if sources else ""


def plain(value: Any) -> Any:
    """A YAML-safe copy of ``value`` (numpy scalars and arrays, tuples, paths -> plain types)."""
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return str(value)


class RunRecorder:
    """Record one crane run into an MCAP file (see the module docstring for the contents).

    Args:
        path: the ``.mcap`` file to create.
        crane: the crane being simulated (as built from ``config_text``).
        config_text: the crane config YAML text, embedded verbatim.
        run_info: the scenario or node parameters (any YAML-able mapping), embedded.
        frame_id, block_frame: the world and hook-block frame ids.
        namespace, node_name: to resolve relative and ``~/`` topic names like the node's.
        drive: ``"drum_speed"`` (node runs) or ``"hoist_height"`` (prescribed-height scenarios).
        dt: the fixed model step (s) each :meth:`record_applied` call stands for.
        simulator: how the Simulator was set up, for re-simulation: ``track_equilibrium``
            (bool), ``drum_max_speed``, ``drum_max_acceleration`` (for ``set_drum_limits``).
        time_offset_ns: log time of ``t = 0``; a state's stamp is this plus round(t * 1e9) ns.
        marker_period_ns: when :meth:`record_state` builds the messages itself, markers are
            recorded at most this often (None: with every state).
        compression, max_chunk_interval: passed to :class:`McapRos2Writer`.
        background: write from a thread (see the module docstring); ``max_queue`` bounds its
            queue; the thread starts on queued work once none has come for ``batch_quiet`` s
            (default 6 ms, shorter than the node's idle time between 50 Hz ticks).
        ordered: messages are held until :meth:`release` and written in log-time order (for
            owners whose calls come slightly out of log-time order, like the node's).
    """

    def __init__(self, path: str | Path, crane: Crane, config_text: str,
                 run_info: Mapping[str, Any], *, frame_id: str | None = None,
                 block_frame: str | None = None, namespace: str = "",
                 node_name: str = "crane_node", drive: str = "drum_speed",
                 dt: float | None = None, simulator: Mapping[str, Any] | None = None,
                 time_offset_ns: int = 0,
                 marker_period_ns: int | None = 100_000_000, compression: str = "zstd",
                 max_chunk_interval: float = 1.0, background: bool = False,
                 max_queue: int = 100_000, batch_quiet: float = 0.006, ordered: bool = False):
        from crane_dynamics.node import messages

        if drive not in DRIVES:
            raise ValueError(f"drive = {drive!r}: must be one of {', '.join(DRIVES)}")
        self._m = messages
        self.crane = crane
        self.drive = drive
        self.dt = dt
        self.simulator = plain(dict(simulator or {}))
        self.namespace = namespace
        self.node_name = node_name
        self.time_offset_ns = int(time_offset_ns)
        self.marker_period_ns = marker_period_ns
        self.frame_id = frame_id or messages.DEFAULT_FRAME_ID
        self.block_frame = block_frame or messages.DEFAULT_BLOCK_FRAME_ID
        self.builder = messages.StateMessages(crane, self.frame_id, self.block_frame)
        self._layout: StateLayout | None = None
        self._last_marker_ns: int | None = None
        self._error: RecordingError | None = None
        self._reported = False
        self._run_info = plain(dict(run_info))
        self._config_text = config_text

        from crane_dynamics import __version__

        self.version = str(__version__)
        self._model_hash = model_source_hash()
        self._writer = McapRos2Writer(path, compression=compression,
                                      max_chunk_interval=max_chunk_interval,
                                      custom_data={"crane_dynamics_version": self.version},
                                      ordered=ordered)
        self.path = self._writer.path
        self._ros = RosWriter(self._writer)
        try:
            self._register_topics()
            self._writer.add_attachment("crane.yaml", config_text.encode("utf-8"),
                                        "application/yaml", self.time_offset_ns)
            self._writer.add_attachment("run_info.yaml", self._dump(self._run_info).encode(),
                                        "application/yaml", self.time_offset_ns)
            self._write_metadata()
        except RecordingError:
            self._writer.finish()
            raise
        self.dropped = 0
        self._worker_error: RecordingError | None = None
        self._queue: "queue.Queue[Any] | None" = None
        self._thread: threading.Thread | None = None
        self._poll_period = min(0.25, max_chunk_interval / 4.0)
        self._batch_quiet = float(batch_quiet)
        self._max_batch_delay = self._poll_period
        if background:
            self._queue = queue.Queue(maxsize=max_queue)
            self._thread = threading.Thread(target=self._work, name="crane-run-recorder",
                                            daemon=True)
            self._thread.start()

    # -- public API -------------------------------------------------------------------------
    @property
    def error(self) -> RecordingError | None:
        """The failure that stopped the recording, or None while it records."""
        return self._error or self._worker_error or self._writer.error

    @property
    def finished(self) -> bool:
        return self._writer.finished

    @property
    def message_count(self) -> int:
        return self._writer.message_count

    def topic(self, name: str) -> str:
        """The recorded (fully qualified) name of one of the node's topic names."""
        return resolve_topic(name, self.namespace, self.node_name)

    def stamp_ns(self, t: float) -> int:
        """The log time (ns) of simulation time ``t`` (s)."""
        return self.time_offset_ns + int(round(t * 1e9))

    def record_command(self, stamp_ns: int, drum_speed: float) -> None:
        """A drum-speed command as received (NaN and out-of-range values included)."""
        from std_msgs.msg import Float64

        self._submit(lambda: self._ros.write(self.topic(self._m.COMMAND_TOPIC.name),
                                            Float64(data=float(drum_speed)), int(stamp_ns)))

    def record_applied(self, stamp_ns: int, value: float, hoist_speed: float | None = None
                       ) -> None:
        """The input one model step used, stamped with the time the step starts.

        ``value`` is the drum speed command (rad/s) for ``drive="drum_speed"``, or the
        prescribed hoist height (m) for ``drive="hoist_height"`` (with the ``hoist_speed``
        passed to ``step_hoist``, if any).
        """
        stamp = self._m.stamp_from_ns(int(stamp_ns))
        if self.drive == "drum_speed":
            msg = self.builder.applied_drum_speed(float(value), stamp)
        else:
            from sensor_msgs.msg import JointState
            from std_msgs.msg import Header

            msg = JointState(header=Header(stamp=stamp, frame_id=""), name=[HOIST_JOINT],
                             position=[float(value)],
                             velocity=[] if hoist_speed is None else [float(hoist_speed)],
                             effort=[])
        self._submit(lambda: self._ros.write(self.topic(APPLIED_TOPICS[self.drive]), msg,
                                            int(stamp_ns)))

    def record_state(self, state: CraneState, stamp_ns: int | None = None,
                     published: Mapping[str, Any] | None = None) -> None:
        """A state: its complete vector, and the node's state topics.

        ``published`` are the messages the owner just published for this state, keyed by the
        node's topic names (as :meth:`StateMessages.state_messages` returns them); without it
        they are built here with :class:`~crane_dynamics.node.messages.StateMessages`.
        """
        stamp = self.stamp_ns(state.t) if stamp_ns is None else int(stamp_ns)

        def write() -> None:
            if self._layout is None:
                self._layout = StateLayout.from_state(state)
                self._write_metadata()
            messages = published
            if messages is None:
                with_markers = (self.marker_period_ns is None or self._last_marker_ns is None
                                or stamp - self._last_marker_ns >= self.marker_period_ns)
                if with_markers:
                    self._last_marker_ns = stamp
                messages = self.builder.state_messages(state, self._m.stamp_from_ns(stamp),
                                                       with_markers=with_markers)
            for name, msg in messages.items():
                self._ros.write(self.topic(name), msg, stamp)
            self._ros.write(self.topic(STATE_TOPIC), to_message(self._layout.encode(state)),
                            stamp)

        self._submit(write)

    def record_message(self, topic: str, msg: Any, stamp_ns: int, qos: Any = None) -> None:
        """Any other message (e.g. ``/diagnostics``), on a node-relative or absolute topic."""
        name = self.topic(topic)

        def write() -> None:
            if name not in self._writer.topics:
                self._ros.add_topic(name, type(msg), qos if qos is not None
                                    else self._known_qos(topic))
            self._ros.write(name, msg, int(stamp_ns))

        self._submit(write)

    def record_event(self, stamp_ns: int, event: str, **data: Any) -> None:
        """A discrete event, e.g. ``reset`` or ``load_mass`` (value=kg), as a YAML string."""
        from std_msgs.msg import String

        text = self._dump({"event": event, **plain(data)})
        self._submit(lambda: self._ros.write(self.topic(EVENTS_TOPIC), String(data=text),
                                            int(stamp_ns)))

    def record_reset(self, stamp_ns: int, hook_position: Sequence[float] | None = None,
                     at_equilibrium: bool = False) -> None:
        """The simulator was reset (``Simulator.reset`` arguments)."""
        self.record_event(stamp_ns, "reset",
                          hook_position=None if hook_position is None else
                          [float(v) for v in hook_position],
                          at_equilibrium=bool(at_equilibrium))

    def release(self, stamp_ns: int) -> None:
        """With ``ordered``: nothing logged before ``stamp_ns`` will follow; write up to it."""
        self._submit(lambda: self._writer.release(int(stamp_ns)))

    def poll(self) -> None:
        """Close an open chunk older than a second; call from a timer if writes may pause.

        (In background mode the writer thread does this by itself.)"""
        if self._queue is None:
            self._guard(self._writer.poll)
        else:
            self._submit(lambda: None)

    def finish(self) -> None:
        """Write the queued work, the summary and the index, and close the file.

        Safe to call twice. Raises RecordingError (once) if writing failed."""
        thread = self._thread
        if thread is not None and thread.is_alive():
            assert self._queue is not None
            self._queue.put(_STOP)
            thread.join()
        if self._worker_error is not None and self._error is None:
            self._error = self._worker_error
        if self._error is not None:
            self._writer.finish()  # after a failure: only releases the file
            if not self._reported:
                self._reported = True
                raise self._error
            return
        self._guard(self._writer.finish)

    close = finish

    def __enter__(self) -> "RunRecorder":
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.finish()

    # -- internals --------------------------------------------------------------------------
    def _submit(self, action: Callable[[], Any]) -> None:
        """Run ``action`` now (raising once on failure), or queue it for the writer thread."""
        if self._queue is None:
            self._guard(action)
            return
        if self._error is not None:
            return
        if self._worker_error is not None:
            self._error = self._worker_error
            if not self._reported:
                self._reported = True
                raise self._worker_error
            return
        try:
            self._queue.put_nowait(action)
        except queue.Full:
            self.dropped += 1

    def _work(self) -> None:
        """The writer thread: run queued actions in order, in batches.

        A batch starts when work arrives and is run once no more has come for
        ``batch_quiet`` seconds (or ``max_batch_delay`` has passed): the owner's tick (queue a
        command, step the model, queue the state) finishes before the writer takes the
        interpreter lock, so the recording does not lengthen the step. Idle, it closes old
        chunks every ``poll_period``.
        """
        assert self._queue is not None
        q = self._queue
        while True:
            try:
                first = q.get(timeout=self._poll_period)
            except queue.Empty:
                self._run_action(self._writer.poll)
                continue
            batch = [first]
            deadline = time.monotonic() + self._max_batch_delay
            while batch[-1] is not _STOP and time.monotonic() < deadline:
                try:
                    batch.append(q.get(timeout=self._batch_quiet))
                except queue.Empty:
                    break
            for action in batch:
                if action is _STOP:
                    return
                self._run_action(action)
            self._run_action(self._writer.poll)

    def _run_action(self, action: Callable[[], Any]) -> None:
        if self._worker_error is not None:
            return  # failed: drain and drop
        try:
            action()
        except RecordingError as exc:
            self._worker_error = exc
        except Exception as exc:  # noqa: BLE001 - reported to the owner, not raised here
            self._worker_error = RecordingError(self.path, f"recording failed "
                                                f"({type(exc).__name__}: {exc})")

    def _guard(self, action: Callable[[], _T]) -> _T | None:
        if self._error is not None:
            return None
        try:
            return action()
        except RecordingError as exc:
            self._error = exc
            self._writer.finish()  # releases the file; a no-op if the writer already closed
            if self._reported:
                return None
            self._reported = True
            raise

    @staticmethod
    def _dump(value: Any) -> str:
        return yaml.safe_dump(value, default_flow_style=False, sort_keys=False)

    def _known_qos(self, name: str) -> Qos | None:
        try:
            return qos_from_rclpy(self._m.topic(name).qos)
        except KeyError:
            return None

    def _register_topics(self) -> None:
        """Register the channels up front, so the file lists them even before data."""
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray, String

        m = self._m
        self._ros.add_topic(self.topic(m.COMMAND_TOPIC.name), m.COMMAND_TOPIC.msg_type,
                            m.COMMAND_TOPIC.qos)
        for item in m.OUTPUT_TOPICS:
            if item.name in ("/diagnostics", "/clock", "~/applied_drum_speed"):
                continue
            if item.name == "markers" and self.marker_period_ns == 0:
                continue
            self._ros.add_topic(self.topic(item.name), item.msg_type, item.qos)
        applied_qos = m.topic("~/applied_drum_speed").qos
        self._ros.add_topic(self.topic(APPLIED_TOPICS[self.drive]), JointState, applied_qos)
        self._ros.add_topic(self.topic(STATE_TOPIC), Float64MultiArray, m.STATE_QOS)
        self._ros.add_topic(self.topic(EVENTS_TOPIC), String, m.STATE_QOS)

    def _write_metadata(self) -> None:
        crane = self.crane
        data = {
            "format_version": FORMAT_VERSION,
            "package_version": self.version,
            "model_source_sha256": self._model_hash,
            "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "crane_name": crane.name,
            "crane_config": self._config_text,
            "run_info": self._dump(self._run_info),
            "drive": self.drive,
            "dt": "" if self.dt is None else repr(float(self.dt)),
            "load_mass": repr(float(crane.load.mass)),
            "simulator": self._dump(self.simulator),
            "time_offset_ns": str(self.time_offset_ns),
            "frame_id": self.frame_id,
            "block_frame": self.block_frame,
            "namespace": self.namespace,
            "node_name": self.node_name,
            "span_names": ",".join(crane.span_names),
            "pulley_ids": ",".join(crane.pulley_ids),
            "drum_ends": ",".join(e.id for e in crane.drum.ends),
            "topics": self._dump({
                "command": self.topic(self._m.COMMAND_TOPIC.name),
                "applied": self.topic(APPLIED_TOPICS[self.drive]),
                "state": self.topic(STATE_TOPIC),
                "events": self.topic(EVENTS_TOPIC),
                "hook_pose": self.topic("hook_pose"),
                "static_pose": self.topic("static_pose"),
                "joint_states": self.topic("joint_states"),
                "rope_tensions": self.topic("rope_tensions"),
            }),
            "state_layout": "" if self._layout is None else self._layout.to_yaml(),
        }
        self._writer.add_metadata(METADATA_NAME, data)
