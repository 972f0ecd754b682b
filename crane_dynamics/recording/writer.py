"""The MCAP writer in the ``ros2`` profile: the format layer, bytes in, no rclpy.

:class:`McapRos2Writer` writes what ``ros2 bag play``, Foxglove and rosbags expect of a rosbag2
MCAP file:

* the header's profile ``ros2``; messages CDR-encoded (the caller serialises them);
* one schema per type, named ``pkg/msg/Type``, encoding ``ros2msg``, holding the complete
  concatenated definition (:mod:`crane_dynamics.interface.msgdefs`);
* one channel per topic, encoding ``cdr``, with metadata ``offered_qos_profiles`` (YAML, as
  rosbag2 on Jazzy writes it) and ``topic_type_hash``;
* a ``rosbag2`` metadata record with ``serialized_metadata`` (bag metadata version 9), written
  when the file is opened, so that even a file cut short is read with the right QoS format, and
  again by :meth:`McapRos2Writer.finish` with the final counts.

Crash safety. Messages go into zstd (or lz4) chunks. A chunk is closed and the file flushed to
the operating system when it holds ``max_chunk_interval`` seconds of wall time (default 1 s) or
``chunk_size`` bytes, on the next write or :meth:`~McapRos2Writer.poll`, whichever comes first:
a process killed with SIGKILL loses at most the last second. :meth:`~McapRos2Writer.finish`
writes the summary (schemas, channels, statistics, chunk, attachment and metadata indexes) and
the footer; it may be called any number of times.

Order. MCAP readers expect log times that never go backwards in the file (``mcap doctor``
warns otherwise). A producer whose messages reach the writer slightly out of log-time order
(the node: a command is stamped when it arrives, ahead of the steps still to be taken) opens the
writer with ``ordered=True`` and calls :meth:`~McapRos2Writer.release` with a time before
which nothing more will come: messages are held until then and written sorted by log time
(ties in write order). :meth:`~McapRos2Writer.flush` and :meth:`~McapRos2Writer.finish` write
everything held. What is held is not yet in the file: SIGKILL also loses it (for the node, one
tick).

Signals. Do not finish from inside a signal handler: let the handler request a stop (rclpy does
this for nodes, :class:`crane_dynamics.recording.signals.StopRequest` for plain loops) and call
``finish()`` on the way out (``with`` does). If ``finish()`` is nevertheless re-entered from a
handler that interrupted a write, it is deferred to the end of that write.

Every failure (unwritable path, full disk) raises :class:`RecordingError` naming the path; after
a failure the writer is closed and later calls raise the same error.
"""

from __future__ import annotations

import contextlib
import heapq
import importlib.util
import os
import threading
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

import yaml
from mcap.writer import CompressionType
from mcap.writer import Writer as _McapWriter

from crane_dynamics.errors import RecordingError
from crane_dynamics.interface.format import (
    MESSAGE_ENCODING,
    PROFILE,
    ROS_DISTRO,
    ROSBAG2_METADATA_VERSION,
    SCHEMA_ENCODING,
)
from crane_dynamics.interface.msgdefs import DefinitionNotFound, full_definition, type_hash
from crane_dynamics.interface.qos import RELIABLE, Qos, dump_profiles

_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


def available_compression(compression: str) -> str:
    """``compression`` if its library is installed, else ``"none"`` with one warning.

    zstandard and lz4 have no rosdep key, so a ROS install may lack them (setup.py's
    ``compression`` extra); a recording is then written uncompressed rather than not at all.
    """
    module = {"zstd": "zstandard", "lz4": "lz4.frame"}.get(compression)
    if module is None or importlib.util.find_spec(module.split(".")[0]) is not None:
        return compression
    warnings.warn(
        f"recording uncompressed: {compression} needs `pip install {module.split('.')[0]}`",
        stacklevel=3,
    )
    return "none"


def _package_version() -> str:
    from crane_dynamics import __version__

    return str(__version__)


@dataclass
class TopicInfo:
    """A registered topic: its type, offered QoS profiles, channel id and message count."""

    name: str
    type_name: str
    qos: tuple[Qos, ...]
    channel_id: int
    message_count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None


@dataclass
class _Span:
    first_ns: int | None = None
    last_ns: int | None = None
    count: int = 0

    def add(self, ns: int) -> None:
        self.first_ns = ns if self.first_ns is None else min(self.first_ns, ns)
        self.last_ns = ns if self.last_ns is None else max(self.last_ns, ns)
        self.count += 1


@dataclass
class _ChunkClock:
    opened_wall: float | None = None
    first_log_ns: int | None = None
    extra: dict[str, int] = field(default_factory=dict)


class McapRos2Writer:
    """Write a rosbag2-compatible MCAP file. Use as a context manager, or call :meth:`finish`.

    Args:
        path: the file to create (its parent directory must exist).
        compression: ``"zstd"`` (default), ``"lz4"`` or ``"none"``.
        chunk_size: close a chunk when it exceeds this many bytes.
        max_chunk_interval: close a chunk (and flush the file) once it is this many seconds of
            wall time old; must be > 0. This bounds what SIGKILL can lose.
        max_chunk_log_span_ns: optionally also close a chunk when its messages span this much log
            time (for real-time producers; leave None for faster-than-real-time runs).
        fsync: also ``os.fsync`` at every chunk close (survives power loss, costs latency).
        custom_data: strings stored in the rosbag2 metadata's ``custom_data``.
        clock: the wall clock used for chunk ageing (seconds; injectable for tests).
        ordered: hold messages until :meth:`release` (see the module docstring, "Order").
        file_name: the name the rosbag2 metadata gives the file (default: ``path``'s), for a
            file written under a temporary name and renamed when finished.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        compression: str = "zstd",
        chunk_size: int = 1 << 20,
        max_chunk_interval: float = 1.0,
        max_chunk_log_span_ns: int | None = None,
        fsync: bool = False,
        custom_data: Mapping[str, str] | None = None,
        clock: Callable[[], float] = time.monotonic,
        file_name: str | None = None,
        ordered: bool = False,
    ):
        self.path = Path(path)
        self._file_name = file_name or self.path.name
        if compression not in _COMPRESSION:
            raise ValueError(
                f"compression = {compression!r}: must be one of {', '.join(_COMPRESSION)}"
            )
        if not max_chunk_interval > 0.0:
            raise ValueError(f"max_chunk_interval = {max_chunk_interval!r}: must be > 0")
        compression = available_compression(compression)
        self._compression = compression
        self._max_interval = float(max_chunk_interval)
        self._max_log_span = max_chunk_log_span_ns
        self._fsync = fsync
        self._clock = clock
        self._custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._lock = threading.RLock()
        self._depth = 0
        self._finish_deferred = False
        self._finished = False
        self._error: RecordingError | None = None
        self._topics: dict[str, TopicInfo] = {}
        self._schemas: dict[str, int] = {}
        self._span = _Span()
        self._chunk = _ChunkClock()
        self._chunks_closed = 0
        self._ordered = ordered
        # (log time, arrival index, topic, data, publish time, sequence): a min-heap by log time
        # whose arrival index keeps equal log times in write order.
        self._held: list[tuple[int, int, str, bytes, int, int]] = []
        self._arrivals = 0
        self._released_ns: int | None = None
        try:
            self._file = open(self.path, "wb")  # noqa: SIM115 - closed by finish()
        except OSError as exc:
            raise RecordingError(
                self.path, f"cannot open for writing ({exc.strerror or exc})"
            ) from None
        self._mcap = _McapWriter(
            self._file, chunk_size=int(chunk_size), compression=_COMPRESSION[compression]
        )
        with self._guard("open"):
            self._mcap.start(profile=PROFILE, library=f"crane_dynamics {_package_version()}")
            self._write_rosbag2_metadata()
            self._flush_now()

    # -- context manager -------------------------------------------------------------------
    def __enter__(self) -> McapRos2Writer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.finish()

    # -- state ------------------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        """True once :meth:`finish` ran (or a failure closed the file)."""
        return self._finished

    @property
    def error(self) -> RecordingError | None:
        """The failure that closed the writer, if any."""
        return self._error

    @property
    def message_count(self) -> int:
        return self._span.count

    @property
    def chunks_closed(self) -> int:
        """Chunks closed by time or by :meth:`flush` (size-triggered closes are not counted)."""
        return self._chunks_closed

    @property
    def topics(self) -> Mapping[str, TopicInfo]:
        return dict(self._topics)

    # -- writing ----------------------------------------------------------------------------
    def add_topic(
        self,
        topic: str,
        type_name: str,
        qos: Sequence[Qos] = (RELIABLE,),
        definition: str | None = None,
    ) -> int:
        """Register ``topic`` with ROS type ``pkg/msg/Type``; returns its channel id.

        The schema is the installed complete definition unless ``definition`` is given.
        Registering the same topic again with the same type is a no-op.
        """
        with self._guard("add topic"):
            if topic in self._topics:
                known = self._topics[topic]
                if known.type_name != type_name:
                    raise ValueError(f"topic {topic} already registered as {known.type_name}")
                return known.channel_id
            if type_name not in self._schemas:
                if definition is None:
                    try:
                        definition = full_definition(type_name)
                    except (DefinitionNotFound, ValueError) as exc:
                        raise RecordingError(
                            self.path, f"no definition for {type_name}: {exc}"
                        ) from None
                self._schemas[type_name] = self._mcap.register_schema(
                    name=type_name, encoding=SCHEMA_ENCODING, data=definition.encode("utf-8")
                )
            metadata = {
                "offered_qos_profiles": dump_profiles(list(qos)),
                "topic_type_hash": type_hash(type_name),
            }
            channel_id = self._mcap.register_channel(
                topic=topic,
                message_encoding=MESSAGE_ENCODING,
                schema_id=self._schemas[type_name],
                metadata=metadata,
            )
            self._topics[topic] = TopicInfo(topic, type_name, tuple(qos), channel_id)
            return channel_id

    def write(
        self,
        topic: str,
        data: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        sequence: int = 0,
    ) -> None:
        """Append one CDR-serialised message on a registered topic (times: integer ns)."""
        if not isinstance(log_time_ns, int) or log_time_ns < 0:
            raise ValueError(f"log_time_ns = {log_time_ns!r}: must be a non-negative int")
        publish_ns = log_time_ns if publish_time_ns is None else publish_time_ns
        with self._guard("write"):
            if topic not in self._topics:
                raise KeyError(f"topic {topic} is not registered")
            if self._ordered:
                heapq.heappush(
                    self._held, (log_time_ns, self._arrivals, topic, data, publish_ns, sequence)
                )
                self._arrivals += 1
            else:
                self._emit(topic, data, log_time_ns, publish_ns, sequence)

    def write_many(
        self, messages: Sequence[tuple[str, bytes, int]], since: float | None = None
    ) -> None:
        """Append CDR-serialised messages, each ``(topic, data, log time ns)``, in order (as
        :meth:`write` one by one, under one lock). ``since``: the wall clock (``clock``) when
        the first of them was produced, from which a chunk they open counts its age."""
        with self._guard("write"):
            known = self._topics
            for topic, _, log_time_ns in messages:
                if topic not in known:
                    raise KeyError(f"topic {topic} is not registered")
                if not isinstance(log_time_ns, int) or log_time_ns < 0:
                    raise ValueError(f"log_time_ns = {log_time_ns!r}: must be a non-negative int")
            if self._ordered:
                held = self._held
                for topic, data, log_time_ns in messages:
                    heapq.heappush(held, (log_time_ns, self._arrivals, topic, data, log_time_ns, 0))
                    self._arrivals += 1
            else:
                self._emit_many(messages, since)

    def release(self, until_ns: int) -> None:
        """Write the held messages logged before ``until_ns``, in log-time order.

        The caller promises that no message logged before ``until_ns`` will follow. A time
        earlier than the previous release (a clock that jumped back) writes everything held.
        """
        with self._guard("release"):
            if self._released_ns is not None and until_ns < self._released_ns:
                self._write_held(None)
            else:
                self._write_held(until_ns)
            self._released_ns = until_ns

    @property
    def held(self) -> int:
        """Messages waiting for :meth:`release` (with ``ordered=True``)."""
        return len(self._held)

    def _write_held(self, until_ns: int | None) -> None:
        held = self._held
        while held and (until_ns is None or held[0][0] < until_ns):
            log_time_ns, _, topic, data, publish_ns, sequence = heapq.heappop(held)
            self._emit(topic, data, log_time_ns, publish_ns, sequence)

    def _emit(
        self, topic: str, data: bytes, log_time_ns: int, publish_ns: int, sequence: int
    ) -> None:
        info = self._topics[topic]
        now = self._clock()
        if self._chunk.opened_wall is None:
            self._chunk.opened_wall = now
            self._chunk.first_log_ns = log_time_ns
        self._mcap.add_message(
            channel_id=info.channel_id,
            log_time=log_time_ns,
            data=data,
            publish_time=publish_ns,
            sequence=sequence,
        )
        info.message_count += 1
        info.first_ns = log_time_ns if info.first_ns is None else min(info.first_ns, log_time_ns)
        info.last_ns = log_time_ns if info.last_ns is None else max(info.last_ns, log_time_ns)
        self._span.add(log_time_ns)
        self._maybe_close_chunk(now, log_time_ns)

    def _emit_many(self, messages: Sequence[tuple[str, bytes, int]], since: float | None) -> None:
        """:meth:`_emit` for many messages: the wall clock read once, the log-time span of
        the chunk checked per message, the counts and spans kept per topic."""
        now = self._clock() if since is None else min(since, self._clock())
        add = self._mcap.add_message
        topics = self._topics
        span_limit = self._max_log_span
        chunk = self._chunk
        spans: dict[str, list[int]] = {}
        ids = {name: info.channel_id for name, info in topics.items()}
        for topic, data, log_time_ns in messages:
            if chunk.opened_wall is None:
                chunk.opened_wall = now
                chunk.first_log_ns = log_time_ns
            add(ids[topic], log_time_ns, data, log_time_ns, 0)  # channel, log, data, publish, seq
            span = spans.get(topic)
            if span is None:
                spans[topic] = [1, log_time_ns, log_time_ns]
            else:
                span[0] += 1
                if log_time_ns < span[1]:
                    span[1] = log_time_ns
                if log_time_ns > span[2]:
                    span[2] = log_time_ns
            if (
                span_limit is not None
                and chunk.first_log_ns is not None
                and log_time_ns - chunk.first_log_ns >= span_limit
            ):
                self._flush_now()
                chunk = self._chunk
        for topic, (count, first, last) in spans.items():
            info = topics[topic]
            info.message_count += count
            info.first_ns = first if info.first_ns is None else min(info.first_ns, first)
            info.last_ns = last if info.last_ns is None else max(info.last_ns, last)
            self._span.count += count
            self._span.first_ns = (
                first if self._span.first_ns is None else min(self._span.first_ns, first)
            )
            self._span.last_ns = (
                last if self._span.last_ns is None else max(self._span.last_ns, last)
            )
        self._maybe_close_chunk(self._clock(), None)

    def add_attachment(self, name: str, data: bytes, media_type: str, log_time_ns: int = 0) -> None:
        """Embed a file (e.g. the crane config) as an MCAP attachment."""
        with self._guard("add attachment"):
            self._mcap.add_attachment(
                create_time=time.time_ns(),
                log_time=int(log_time_ns),
                name=name,
                media_type=media_type,
                data=bytes(data),
            )
            self._flush_stream()

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP metadata record (string keys and values)."""
        with self._guard("add metadata"):
            self._mcap.add_metadata(name, {str(k): str(v) for k, v in data.items()})
            self._flush_stream()

    def poll(self) -> None:
        """Close the open chunk if it is older than ``max_chunk_interval`` (call from a timer)."""
        with self._guard("poll"):
            self._maybe_close_chunk(self._clock(), None)

    def flush(self) -> None:
        """Close the open chunk now and flush the file to the operating system."""
        with self._guard("flush"):
            self._write_held(None)
            self._flush_now()

    def finish(self) -> None:
        """Close the last chunk, write the summary, index and footer, and close the file.

        Safe to call more than once; after a failure it only releases the file.
        """
        with self._lock:
            if self._finished:
                return
            if self._depth > 0:  # re-entered from a signal handler during a write
                self._finish_deferred = True
                return
            self._finish_locked()

    # -- internals --------------------------------------------------------------------------
    def _finish_locked(self) -> None:
        try:
            self._depth += 1
            self._write_held(None)
            self._write_rosbag2_metadata()
            self._mcap.finish()
            self._file.flush()
            if self._fsync:
                os.fsync(self._file.fileno())
            self._file.close()
        except OSError as exc:
            self._fail(exc, "finish")
        finally:
            self._depth -= 1
            self._finished = True

    def _maybe_close_chunk(self, now: float, log_time_ns: int | None) -> None:
        if self._chunk.opened_wall is None:
            return
        old = now - self._chunk.opened_wall >= self._max_interval
        if (
            not old
            and self._max_log_span is not None
            and log_time_ns is not None
            and self._chunk.first_log_ns is not None
        ):
            old = log_time_ns - self._chunk.first_log_ns >= self._max_log_span
        if old:
            self._flush_now()

    def _flush_now(self) -> None:
        had_messages = self._chunk.opened_wall is not None
        self._mcap.flush()  # finalises the open chunk (if it has messages), flushes the stream
        if self._fsync:
            os.fsync(self._file.fileno())
        if had_messages:
            self._chunks_closed += 1
        self._chunk = _ChunkClock()

    def _flush_stream(self) -> None:
        self._file.flush()

    def _write_rosbag2_metadata(self) -> None:
        topics = []
        for info in self._topics.values():
            topics.append(
                {
                    "topic_metadata": {
                        "name": info.name,
                        "type": info.type_name,
                        "serialization_format": MESSAGE_ENCODING,
                        "offered_qos_profiles": [q.as_dict() for q in info.qos],
                        "type_description_hash": type_hash(info.type_name),
                    },
                    "message_count": info.message_count,
                }
            )
        start = self._span.first_ns or 0
        duration = (self._span.last_ns - start) if self._span.last_ns is not None else 0
        bag = {
            "version": ROSBAG2_METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self._span.count,
            "topics_with_message_count": topics,
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self._file_name],
            "files": [
                {
                    "path": self._file_name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": self._span.count,
                }
            ],
            "custom_data": dict(self._custom_data),
            "ros_distro": ROS_DISTRO,
        }
        text = yaml.safe_dump(bag, default_flow_style=False, sort_keys=False)
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": text})

    def _fail(self, exc: OSError, what: str) -> None:
        error = RecordingError(self.path, f"{what} failed ({exc.strerror or exc})")
        self._error = error
        self._finished = True
        with contextlib.suppress(OSError):
            self._file.close()
        raise error from None

    class _Guard:
        def __init__(self, owner: McapRos2Writer, what: str):
            self.owner = owner
            self.what = what

        def __enter__(self) -> None:
            owner = self.owner
            owner._lock.acquire()
            if owner._error is not None:
                owner._lock.release()
                raise owner._error
            if owner._finished:
                owner._lock.release()
                raise RecordingError(owner.path, f"cannot {self.what}: the recording is finished")
            owner._depth += 1

        def __exit__(
            self,
            exc_type: type[BaseException] | None,
            exc: BaseException | None,
            tb: TracebackType | None,
        ) -> None:
            owner = self.owner
            owner._depth -= 1
            try:
                if isinstance(exc, OSError):
                    owner._fail(exc, self.what)
                if owner._depth == 0 and owner._finish_deferred and not owner._finished:
                    owner._finish_deferred = False
                    owner._finish_locked()
            finally:
                owner._lock.release()

    def _guard(self, what: str) -> McapRos2Writer._Guard:
        return McapRos2Writer._Guard(self, what)
