"""RunRecorder: what the node and ``crane-dynamics simulate --out`` call to record a run.

One file per run, holding (topic names resolved under ``namespace``; ``~`` is ``node_name``):

- ``drum_speed_cmd`` (std_msgs/Float64): commands as received (:meth:`record_command`; the
  node's ``trolley_speed_cmd`` and ``bridge_speed_cmd`` through :meth:`record_message`);
- ``hook_pose``, ``hook_pose_trolley``, ``hook_twist``, ``static_pose``, ``joint_states``,
  ``rope_tensions``, ``markers``: as the node publishes them (built by
  :class:`crane_dynamics.interface.messages.StateMessages`);
- ``~/applied_drum_speed`` (sensor_msgs/JointState): the command each model step used; or
  ``~/applied_hook_height`` (JointState ``hoist``: position = height, velocity = hoist speed)
  for height-driven scenarios; and before it ``~/applied_travel_speed`` (JointState
  ``trolley``, ``bridge``: the speed requests of the same step);
- ``~/crane_state`` (std_msgs/Float64MultiArray): the complete state (:mod:`.state_codec`);
- ``~/events`` (std_msgs/String, YAML): resets, load-mass and drum-limit changes, the
  emergency stop (the hoist brake engaged) and the brake's release;
- anything else the owner passes to :meth:`record_message`, e.g. ``/diagnostics``.

Embedded, so that the file alone reproduces the run: the crane config YAML text (attachment
``crane.yaml`` and metadata), the run parameters (attachment ``run_info.yaml``), the package
version, the drive kind, the step, the frames and the state layout (metadata record
``crane_dynamics``).

Messages are serialised with :func:`crane_dynamics.interface.cdr.serialize` (exact CDR from the
recorded schema; neither rclpy nor rosbags is needed to write). The node reaches this class
only through :func:`open_recorder` and the protocol :class:`crane_dynamics.interface.recorder
.Recorder`.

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
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, TypeVar

import numpy as np
import yaml

from crane_dynamics.drive import DRIVE_KINDS, HOOK_HEIGHT, DriveInput, DriveKind
from crane_dynamics.errors import RecordingError
from crane_dynamics.interface import messages, topics
from crane_dynamics.interface.cdr import serialize
from crane_dynamics.interface.format import (
    APPLIED_TOPICS,
    APPLIED_TRAVEL_TOPIC,
    CRANE_ATTACHMENT,
    EVENTS_TOPIC,
    FORMAT_VERSION,
    METADATA_NAME,
    RUN_INFO_ATTACHMENT,
    STATE_TOPIC,
    model_source_hash,
    resolve_topic,
)
from crane_dynamics.interface.qos import Qos
from crane_dynamics.interface.recorder import RecordingRequest, SimulatorSetup
from crane_dynamics.interface.tf import TF_QOS, TF_STATIC_QOS, TF_STATIC_TOPIC, TF_TOPIC
from crane_dynamics.interface.topics import type_name_of
from crane_dynamics.model.config import Crane
from crane_dynamics.model.state import CraneState
from crane_dynamics.recording.bulk import (
    BULK_TOPICS,
    STATE_TOPICS,
    STATIC_POSE,
    AppliedEncoder,
    Frames,
    MarkerEncoder,
    StateEncoder,
)
from crane_dynamics.recording.state_codec import StateLayout
from crane_dynamics.recording.writer import McapRos2Writer

_T = TypeVar("_T")
_STOP = object()
TF_TYPE = "tf2_msgs/msg/TFMessage"
# Kinds of pending work (see RunRecorder._flush_pending).
_STATE, _APPLIED, _COMMAND, _MESSAGE = range(4)
# Pending entries written in one bulk-encoded batch at most (and at least every poll).
BATCH_ENTRIES = 512
BATCH_AGE = 0.1  # s of wall time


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
        frame_id, block_frame: the world and hook-block frame ids; ``trolley_frame`` the
            trolley's (of ``hook_pose_trolley``), ``bridge_frame`` the bridge's (TF), all
            with their prefix; ``frame_prefix`` prefixes the axle frames of ``/tf_static``.
        namespace, node_name: to resolve relative and ``~/`` topic names like the node's.
        drive: ``"drum_speed"`` (node runs) or ``"hook_height"`` (prescribed-height scenarios).
        dt: the fixed model step (s) each :meth:`record_applied` call stands for.
        simulator: how the Simulator was set up, for re-simulation (:class:`SimulatorSetup`).
        time_offset_ns: log time of ``t = 0``; a state's stamp is this plus round(t * 1e9) ns.
        marker_period_ns: when :meth:`record_state` builds the messages itself, markers are
            recorded at most this often (None: with every state).
        compression, max_chunk_interval, max_chunk_log_span_ns: passed to
            :class:`McapRos2Writer` (a faster-than-real-time owner bounds chunks by log time);
            ``file_name`` too (the final name of a file written under a temporary one).
        background: write from a thread (see the module docstring); ``max_queue`` bounds its
            queue; the thread starts on queued work once none has come for ``batch_quiet`` s
            (default 6 ms, shorter than the node's idle time between 50 Hz ticks).
        ordered: messages are held until :meth:`release` and written in log-time order (for
            owners whose calls come slightly out of log-time order, like the node's).
    """

    def __init__(
        self,
        path: str | Path,
        crane: Crane,
        config_text: str,
        run_info: Mapping[str, Any],
        *,
        frame_id: str | None = None,
        block_frame: str | None = None,
        trolley_frame: str | None = None,
        bridge_frame: str | None = None,
        frame_prefix: str = "",
        namespace: str = "",
        node_name: str = "crane_node",
        drive: str = "drum_speed",
        dt: float | None = None,
        simulator: SimulatorSetup | Mapping[str, Any] | None = None,
        time_offset_ns: int = 0,
        marker_period_ns: int | None = 100_000_000,
        compression: str = "zstd",
        max_chunk_interval: float = 1.0,
        max_chunk_log_span_ns: int | None = None,
        background: bool = False,
        max_queue: int = 100_000,
        batch_quiet: float = 0.006,
        file_name: str | None = None,
        ordered: bool = False,
    ):
        if drive not in DRIVE_KINDS:
            raise ValueError(f"drive = {drive!r}: must be one of {', '.join(DRIVE_KINDS)}")
        self.crane = crane
        self.drive = DriveKind(drive)
        self.dt = dt
        setup = _setup_of(simulator)
        self.simulator = {
            "equilibrium": setup.equilibrium,
            "drum_max_speed": setup.drum_max_speed,
            "drum_max_acceleration": setup.drum_max_acceleration,
        }
        self.namespace = namespace
        self.node_name = node_name
        self.time_offset_ns = int(time_offset_ns)
        self.marker_period_ns = marker_period_ns
        self.frame_id = frame_id or messages.DEFAULT_FRAME_ID
        self.block_frame = block_frame or messages.DEFAULT_BLOCK_FRAME_ID
        self.trolley_frame = trolley_frame or messages.DEFAULT_TROLLEY_FRAME_ID
        self.bridge_frame = bridge_frame or frame_prefix + messages.DEFAULT_BRIDGE_FRAME_ID
        self.frames = Frames(
            self.frame_id, self.bridge_frame, self.trolley_frame, self.block_frame, frame_prefix
        )
        self.builder = messages.StateMessages(
            crane, self.frame_id, self.block_frame, self.trolley_frame
        )
        self._layout: StateLayout | None = None
        self._states: StateEncoder | None = None
        self._markers: MarkerEncoder | None = None
        self._applied = AppliedEncoder(drive)
        # Work in call order, bulk-encoded and written by _flush_pending.
        self._pending: list[tuple[Any, ...]] = []
        self._pending_since = 0.0  # time.monotonic() of the first pending entry
        self._batch_age = min(BATCH_AGE, max_chunk_interval / 4.0)
        self._static_written = False
        self._last_marker_ns: int | None = None
        self._error: RecordingError | None = None
        self._reported = False
        self._run_info = plain(dict(run_info))
        self._config_text = config_text

        from crane_dynamics import __version__

        self.version = str(__version__)
        self._model_hash = model_source_hash()
        self._writer = McapRos2Writer(
            path,
            compression=compression,
            max_chunk_interval=max_chunk_interval,
            max_chunk_log_span_ns=max_chunk_log_span_ns,
            file_name=file_name,
            custom_data={"crane_dynamics_version": self.version},
            ordered=ordered,
        )
        self.path = self._writer.path
        try:
            self._register_topics()
            self._writer.add_attachment(
                CRANE_ATTACHMENT,
                config_text.encode("utf-8"),
                "application/yaml",
                self.time_offset_ns,
            )
            self._writer.add_attachment(
                RUN_INFO_ATTACHMENT,
                self._dump(self._run_info).encode("utf-8"),
                "application/yaml",
                self.time_offset_ns,
            )
            self._write_metadata()
        except RecordingError:
            self._writer.finish()
            raise
        self.dropped = 0
        self._worker_error: RecordingError | None = None
        # A SimpleQueue, bounded here (``max_queue``): its put, in C, costs the owner's tick a
        # third of a Queue's (whose lock and condition cost ~40 us a call from cold caches).
        self._queue: queue.SimpleQueue[Any] | None = None
        self._max_queue = int(max_queue)
        self._thread: threading.Thread | None = None
        self._poll_period = min(0.25, max_chunk_interval / 4.0)
        self._batch_quiet = float(batch_quiet)
        self._max_batch_delay = self._poll_period
        if background:
            self._queue = queue.SimpleQueue()
            self._thread = threading.Thread(
                target=self._work, name="crane-run-recorder", daemon=True
            )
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
        entry = (_COMMAND, int(stamp_ns), float(drum_speed))
        self._submit(lambda: self._pend(entry))

    def record_applied(self, stamp_ns: int, drive_input: DriveInput | float) -> None:
        """The input one model step used, stamped with the time the step starts.

        Its kind must be the recorder's ``drive``: a drum speed (rad/s), or a prescribed hook
        height (m) with the hoist speed passed to ``step_hoist``, if any. A bare number is an
        input of the recorder's drive kind (trolley and bridge at rest). The trolley's and the
        bridge's speed requests go on ``~/applied_travel_speed``, just before the drive's.
        """
        if not isinstance(drive_input, DriveInput):
            drive_input = DriveInput(self.drive, float(drive_input))
        if drive_input.kind != self.drive:
            raise ValueError(f"a {drive_input.kind} input recorded in a {self.drive} run")
        rate = float("nan") if drive_input.rate is None else float(drive_input.rate)
        entry = (
            _APPLIED,
            int(stamp_ns),
            (
                float(drive_input.value),
                rate,
                float(drive_input.trolley_speed),
                float(drive_input.bridge_speed),
            ),
        )
        self._submit(lambda: self._pend(entry))

    def record_state(
        self,
        state: CraneState,
        stamp_ns: int | None = None,
        published: Mapping[str, Any] | None = None,
    ) -> None:
        """A state: its complete vector, and the node's state topics.

        ``published`` are the messages the owner just published for this state, keyed by the
        node's topic names (as :meth:`StateMessages.state_messages` returns them); without it
        they are built here with :class:`~crane_dynamics.interface.messages.StateMessages`.
        """

        # Everything but queueing is done in write(): in background mode, in the writer thread.
        def write() -> None:
            stamp = self.stamp_ns(state.t) if stamp_ns is None else int(stamp_ns)
            # The state topics are encoded from the state (the same values the owner's
            # messages hold): only the names of ``published`` matter for them. Other entries
            # are written as given.
            names = (
                tuple(name for name in BULK_TOPICS if name in published)
                if published is not None
                else STATE_TOPICS
            )
            extra = (
                [(name, msg) for name, msg in published.items() if name not in BULK_TOPICS]
                if published is not None
                else None
            )
            if self._layout is None:
                self._layout = StateLayout.from_state(state)
                self._write_metadata()
            vector = self._layout.encode(state)
            with_markers = extra is None and (  # built here at most every marker period
                self.marker_period_ns is None
                or self._last_marker_ns is None
                or stamp - self._last_marker_ns >= self.marker_period_ns
            )
            if with_markers:
                self._last_marker_ns = stamp
                if self._markers is None:
                    prototype = self.builder.markers(state, messages.stamp_from_ns(stamp))
                    self._markers = MarkerEncoder(self.builder, prototype)
            self._pend((_STATE, stamp, vector, names, extra or (), with_markers))

        self._submit(write)

    def record_message(self, topic: str, msg: Any, stamp_ns: int, qos: Qos | None = None) -> None:
        """Any other message (e.g. ``/diagnostics``), on a node-relative or absolute topic;
        ``qos``: the profile it is offered with (default: the node's for a known topic)."""

        def write() -> None:
            name = self.topic(topic)
            if name in (TF_TOPIC, TF_STATIC_TOPIC):
                return  # the recorder writes TF itself, from the states (see record_state)
            if name not in self._writer.topics:
                self._writer.add_topic(
                    name, type_name_of(msg), (qos or self._known_qos(topic) or Qos(),)
                )
            self._pend((_MESSAGE, name, msg, int(stamp_ns)))

        self._submit(write)

    def record_event(self, stamp_ns: int, event: str, **data: Any) -> None:
        """A discrete event, e.g. ``reset`` or ``load_mass`` (value=kg), as a YAML string."""
        from std_msgs.msg import String

        text = self._dump({"event": event, **plain(data)})
        msg = String(data=text)
        entry = (_MESSAGE, self.topic(EVENTS_TOPIC), msg, int(stamp_ns))
        self._submit(lambda: self._pend(entry))

    def record_reset(
        self,
        stamp_ns: int,
        hook_position: Sequence[float] | None = None,
        at_equilibrium: bool = False,
    ) -> None:
        """The simulator was reset (``Simulator.reset`` arguments)."""
        self.record_event(
            stamp_ns,
            "reset",
            hook_position=None if hook_position is None else [float(v) for v in hook_position],
            at_equilibrium=bool(at_equilibrium),
        )

    def release(self, stamp_ns: int) -> None:
        """With ``ordered``: nothing logged before ``stamp_ns`` will follow; write up to it."""

        def write() -> None:
            self._flush_pending()
            self._writer.release(int(stamp_ns))

        self._submit(write)

    def poll(self) -> None:
        """Close an open chunk older than a second; call from a timer if writes may pause.

        (In background mode the writer thread does this by itself.)"""
        if self._queue is None:
            self._guard(self._flush_and_poll)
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
        self._guard(self._flush_pending)
        self._guard(self._writer.finish)

    close = finish

    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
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
        if self._queue.qsize() >= self._max_queue:
            self.dropped += 1
            return
        self._queue.put(action)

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
                self._run_action(self._flush_and_poll)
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
                    self._run_action(self._flush_pending)
                    return
                self._run_action(action)
            self._run_action(self._flush_and_poll)

    def _run_action(self, action: Callable[[], Any]) -> None:
        if self._worker_error is not None:
            return  # failed: drain and drop
        try:
            action()
        except RecordingError as exc:
            self._worker_error = exc
        except Exception as exc:  # noqa: BLE001 - reported to the owner, not raised here
            self._worker_error = RecordingError(
                self.path, f"recording failed ({type(exc).__name__}: {exc})"
            )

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

    def _pend(self, entry: tuple[Any, ...]) -> None:
        """Queue one entry for the next bulk write: written once the batch is full or its
        first entry is ``batch_age`` s old (a chunk's age counts from that first entry, so
        SIGKILL still loses at most ``max_chunk_interval``)."""
        now = time.monotonic()
        if not self._pending:
            self._pending_since = now
        self._pending.append(entry)
        if len(self._pending) >= BATCH_ENTRIES or now - self._pending_since >= self._batch_age:
            self._flush_pending()

    def _flush_and_poll(self) -> None:
        self._flush_pending()
        self._writer.poll()

    def _flush_pending(self) -> None:
        """Encode the pending entries in bulk and write their messages in call order.

        A state writes its state topics (those named), the messages given with it, the
        complete state and ``/tf`` (``/tf_static`` before the first); an applied input the
        travel speeds then the drive's input; a command its ``drum_speed_cmd``.
        """
        pending, self._pending = self._pending, []
        if not pending:
            return
        states = [e for e in pending if e[0] == _STATE]
        applied = [e for e in pending if e[0] == _APPLIED]
        commands = [e for e in pending if e[0] == _COMMAND]
        state_data: dict[str, Any] = {}
        if states:
            if self._states is None:
                assert self._layout is not None
                self._states = StateEncoder(self.crane, self._layout, self.frames)
            stamps = np.fromiter((e[1] for e in states), dtype=np.int64, count=len(states))
            matrix = np.vstack([e[2] for e in states])
            wanted = sorted({name for e in states for name in e[3]}) + ["state", "tf"]
            for name in wanted:
                layout = self._states.layouts.get(name)
                if layout is not None and self.topic(name) not in self._writer.topics:
                    qos = self._known_qos(name) or Qos()
                    self._writer.add_topic(self.topic(name), layout.type_name, (qos,))
            encoded: dict[str, Sequence[bytes | None]] = dict(
                self._states.encode(stamps, matrix, wanted)
            )
            if STATIC_POSE in encoded:  # only where the equilibrium was computed
                finite = np.isfinite(matrix[:, self._states.static_columns]).all(axis=1)
                encoded[STATIC_POSE] = [
                    data if ok else None
                    for data, ok in zip(encoded[STATIC_POSE], finite.tolist(), strict=True)
                ]
            marked = np.flatnonzero([e[5] for e in states])
            if marked.size:
                assert self._markers is not None
                if self.topic("markers") not in self._writer.topics:
                    qos = self._known_qos("markers") or Qos()
                    self._writer.add_topic(
                        self.topic("markers"), self._markers.layout.type_name, (qos,)
                    )
                encoded["markers"] = self._markers.encode(
                    stamps[marked], self._states.layout.decode_many(matrix[marked])
                )
            state_data = {name: iter(values) for name, values in encoded.items()}
        drive_data: Any = iter(())
        travel_data: Any = iter(())
        if applied:
            stamps = np.fromiter((e[1] for e in applied), dtype=np.int64, count=len(applied))
            rows = np.array([e[2] for e in applied], dtype=np.float64).reshape(-1, 4)
            drive, travel = self._applied.encode(stamps, rows, self.drive == HOOK_HEIGHT)
            drive_data, travel_data = iter(drive), iter(travel)
        command_data: Any = iter(())
        if commands:
            command_data = iter(
                self._applied.commands(np.array([e[2] for e in commands], dtype=np.float64))
            )
        out: list[tuple[str, bytes, int]] = []
        add = out.append
        topic = self.topic
        command_topic = topic(topics.COMMAND_TOPIC.name)
        drive_topic = topic(APPLIED_TOPICS[self.drive])
        travel_topic = topic(APPLIED_TRAVEL_TOPIC)
        state_topic = topic(STATE_TOPIC)
        resolved = {name: topic(name) for name in BULK_TOPICS}
        resolved_markers = topic("markers")
        for entry in pending:
            kind = entry[0]
            if kind == _STATE:
                _, stamp, _, names, given, with_markers = entry
                if not self._static_written:
                    assert self._states is not None
                    add((TF_STATIC_TOPIC, self._states.static_tf(stamp), stamp))
                    self._static_written = True
                for name in BULK_TOPICS:  # every row has one of each encoded topic
                    if name in state_data:
                        data = next(state_data[name])
                        if data is not None and name in names:
                            add((resolved[name], data, stamp))
                if with_markers:
                    add((resolved_markers, next(state_data["markers"]), stamp))
                for name, msg in given:
                    add(self._serialised(topic(name), msg, stamp))
                add((state_topic, next(state_data["state"]), stamp))
                add((TF_TOPIC, next(state_data["tf"]), stamp))
            elif kind == _APPLIED:
                add((travel_topic, next(travel_data), entry[1]))
                add((drive_topic, next(drive_data), entry[1]))
            elif kind == _COMMAND:
                add((command_topic, next(command_data), entry[1]))
            else:
                _, name, msg, stamp = entry
                add(self._serialised(name, msg, stamp))
        self._writer.write_many(out, since=self._pending_since)

    def _serialised(self, topic: str, msg: Any, log_time_ns: int) -> tuple[str, bytes, int]:
        """``msg`` CDR-encoded for ``topic`` (registered on first use)."""
        if topic not in self._writer.topics:
            self._writer.add_topic(topic, type_name_of(msg), (Qos(),))
        return (topic, serialize(msg), log_time_ns)

    @staticmethod
    def _known_qos(name: str) -> Qos | None:
        try:
            return topics.topic(name).qos
        except KeyError:
            return None

    def _register_topics(self) -> None:
        """Register the channels up front, so the file lists them even before data."""
        add = self._writer.add_topic
        command = topics.COMMAND_TOPIC
        add(self.topic(command.name), command.type_name, (command.qos,))
        for item in topics.OUTPUT_TOPICS:
            if item.name in (
                topics.DIAGNOSTICS,
                topics.CLOCK,
                topics.APPLIED_DRUM_SPEED,
                topics.APPLIED_TRAVEL_SPEED,
            ):
                continue
            if item.name == "markers" and self.marker_period_ns == 0:
                continue
            add(self.topic(item.name), item.type_name, (item.qos,))
        applied = topics.topic(topics.APPLIED_DRUM_SPEED)
        add(self.topic(APPLIED_TRAVEL_TOPIC), applied.type_name, (applied.qos,))
        add(self.topic(APPLIED_TOPICS[self.drive]), applied.type_name, (applied.qos,))
        add(self.topic(STATE_TOPIC), "std_msgs/msg/Float64MultiArray", (applied.qos,))
        add(self.topic(EVENTS_TOPIC), "std_msgs/msg/String", (applied.qos,))
        add(TF_TOPIC, TF_TYPE, (TF_QOS,))
        add(TF_STATIC_TOPIC, TF_TYPE, (TF_STATIC_QOS,))

    def _write_metadata(self) -> None:
        crane = self.crane
        data = {
            "format_version": FORMAT_VERSION,
            "package_version": self.version,
            "model_source_sha256": self._model_hash,
            "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "crane_name": crane.name,
            "crane_config": self._config_text,
            "run_info": self._dump(self._run_info),
            "drive": self.drive.value,
            "dt": "" if self.dt is None else repr(float(self.dt)),
            "load_mass": repr(float(crane.load.mass)),
            "simulator": self._dump(self.simulator),
            "time_offset_ns": str(self.time_offset_ns),
            "frame_id": self.frame_id,
            "block_frame": self.block_frame,
            "trolley_frame": self.trolley_frame,
            "namespace": self.namespace,
            "node_name": self.node_name,
            "span_names": ",".join(crane.span_names),
            "pulley_ids": ",".join(crane.pulley_ids),
            "drum_ends": ",".join(e.id for e in crane.drum.ends),
            "topics": self._dump(
                {
                    "command": self.topic(topics.COMMAND_TOPIC.name),
                    "applied": self.topic(APPLIED_TOPICS[self.drive]),
                    "applied_travel": self.topic(APPLIED_TRAVEL_TOPIC),
                    "state": self.topic(STATE_TOPIC),
                    "events": self.topic(EVENTS_TOPIC),
                    "hook_pose": self.topic("hook_pose"),
                    "hook_pose_trolley": self.topic(topics.HOOK_POSE_TROLLEY),
                    "static_pose": self.topic("static_pose"),
                    "joint_states": self.topic("joint_states"),
                    "rope_tensions": self.topic("rope_tensions"),
                }
            ),
            "state_layout": "" if self._layout is None else self._layout.to_yaml(),
        }
        self._writer.add_metadata(METADATA_NAME, data)


def _setup_of(simulator: SimulatorSetup | Mapping[str, Any] | None) -> SimulatorSetup:
    """A SimulatorSetup from one, or from a mapping of its fields (``track_equilibrium``
    true/false is read as every step/off)."""
    if simulator is None:
        return SimulatorSetup()
    if isinstance(simulator, SimulatorSetup):
        return simulator
    raw = dict(simulator)
    if "track_equilibrium" in raw:
        raw["equilibrium"] = "every_step" if raw.pop("track_equilibrium") else "off"
    return SimulatorSetup(**raw)


def open_recorder(request: RecordingRequest) -> RunRecorder:
    """The :data:`~crane_dynamics.interface.recorder.RecorderFactory` of the node: a
    RunRecorder for ``request``. Raises RecordingError (unwritable path, full disk)."""
    return RunRecorder(
        request.path,
        request.crane,
        request.config_text,
        request.run_info,
        frame_id=request.frame_id,
        block_frame=request.block_frame,
        trolley_frame=request.trolley_frame,
        bridge_frame=request.bridge_frame,
        frame_prefix=request.frame_prefix,
        namespace=request.namespace,
        node_name=request.node_name,
        drive=request.drive,
        dt=request.dt,
        simulator=request.simulator,
        time_offset_ns=request.time_offset_ns,
        background=request.background,
        ordered=request.ordered,
    )
