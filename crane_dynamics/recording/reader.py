"""Reading run files: record by record for any file, through the chunk index for finished
ones, and the analysis API.

:func:`iter_messages` reads any file, finished or not, the same way: record by record with the
mcap library's ``StreamReader`` (CRCs checked), in write order, which is log-time order for the
files this package writes. A file that was never finished (the process was killed) has no
summary or footer: every complete chunk is read and the partial tail is reported in
:attr:`ScanResult.truncated` instead of raising. Damage in the middle of a file ends the scan
there too. A file that is not MCAP at all, or not a crane run, raises :class:`RecordingError`
with one line; where ``crane-dynamics repair`` can help, the line says so. A message's
``publish_time_ns`` is the one recorded, ``log_time_ns`` the log time.

:func:`load_run` reads a finished file through its chunk index instead, each channel cut out
of the decompressed chunks and decoded in bulk (:mod:`crane_dynamics.recording.channels`), and
falls back to the record-by-record path for a cut file, a damaged chunk or a channel not of
the package's layouts; both give the same arrays. Messages are decoded with numpy and
rosbags' CDR deserializer, so the analysis API needs neither rclpy nor a ROS installation.

:func:`load_run` reads a run recorded by :class:`~crane_dynamics.recording.recorder.RunRecorder`
into numpy arrays by field, e.g.::

    run = load_run("run.mcap")
    run.t                   # (n,) the model's time, s (restarts at a reset)
    run.time                # (n,) s since the first state, from the log times (monotonic)
    run.hook_position       # (n, 3)
    run.static_position     # (n, 3)
    run.span_tensions       # (n, n_spans), columns in run.span_names order
    run.pulley_speeds       # (n, n_pulleys), columns in run.pulley_ids order
    run.drum_angle          # (n,)
    run.tension("left-1"), run.pulley("6", "pulley_speeds")
    run.crane()             # the Crane the run had: the embedded config, the run's load mass

Every CraneState field is available under its own name (see
:class:`crane_dynamics.model.state.CraneState`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.records import Attachment, Channel, Footer, Message, Metadata, Schema, Statistics
from mcap.stream_reader import StreamReader

from crane_dynamics.errors import ConfigError, RecordingError
from crane_dynamics.interface.format import (
    BRIDGE_JOINT,
    METADATA_NAME,
    REPAIR_HINT,
    TROLLEY_JOINT,
    drive_name,
)
from crane_dynamics.interface.qos import Qos, load_profiles
from crane_dynamics.model.yaml_source import YamlSourceError, parse_yaml
from crane_dynamics.recording.state_codec import StateLayout


@dataclass
class TopicStats:
    """A channel of the file: type, QoS, message count; for a scanned (unfinished) file also
    its log-time span (ns), which a finished file's summary does not give per channel."""

    name: str
    type_name: str
    qos: list[Qos]
    metadata: dict[str, str]
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None


@dataclass
class ScanResult:
    """What a pass over the file found besides the messages."""

    path: Path
    profile: str = ""
    library: str = ""
    schemas: dict[int, Schema] = field(default_factory=dict)
    topics: dict[str, TopicStats] = field(default_factory=dict)
    metadata: dict[str, list[dict[str, str]]] = field(default_factory=dict)
    attachments: dict[str, Attachment] = field(default_factory=dict)
    statistics: Statistics | None = None
    complete: bool = False  # the footer was reached
    truncated: str | None = None  # why the scan stopped early, for a file cut short
    bytes_read: int = 0

    @property
    def start_ns(self) -> int | None:
        """Log time of the first message (None if there is none)."""
        if self.statistics is not None and self.statistics.message_count:
            return int(self.statistics.message_start_time)
        firsts = [t.first_ns for t in self.topics.values() if t.first_ns is not None]
        return min(firsts) if firsts else None

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def last_metadata(self, name: str) -> dict[str, str]:
        """The last metadata record named ``name`` (later records supersede earlier ones)."""
        records = self.metadata.get(name, [])
        return records[-1] if records else {}


@dataclass(frozen=True)
class RawMessage:
    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


class CountingFile:
    """A read-only file wrapper that counts the bytes read (how far a scan or a repair got)."""

    def __init__(self, raw: Any):
        self._raw = raw
        self.count = 0

    def read(self, size: int = -1) -> bytes:
        data = self._raw.read(size)
        self.count += len(data)
        return data

    def readable(self) -> bool:
        return True


def _qos_of(metadata: dict[str, str]) -> list[Qos]:
    try:
        return load_profiles(metadata.get("offered_qos_profiles", ""))
    except ValueError:
        return []


def parse_metadata_yaml(path: Path, key: str, text: str) -> Any:
    """A YAML value embedded in the file's metadata, parsed like every YAML of the package;
    an edited or damaged value is a RecordingError naming the key."""
    try:
        return parse_yaml(text, key) if text else None
    except YamlSourceError as exc:
        raise RecordingError(path, f"metadata {key!r} {exc}") from None


def cut_short_hint(path: Path) -> str:
    """The line's tail that points to the repair tool."""
    return f"; to make a finished copy: {REPAIR_HINT.format(path=path)}"


def read_summary(path: str | Path) -> ScanResult | None:
    """The file's summary section as a ScanResult, or None if the file was not finished."""
    from mcap.reader import make_reader

    path = Path(path)
    try:
        raw = open(path, "rb")  # noqa: SIM115 - closed below
    except OSError as exc:
        raise RecordingError(path, f"cannot be read ({exc.strerror or exc})") from None
    try:
        reader = make_reader(raw)
        header = reader.get_header()
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            return None
        scan = ScanResult(
            path,
            profile=header.profile,
            library=header.library,
            statistics=summary.statistics,
            complete=True,
        )
        scan.schemas = dict(summary.schemas)
        counts = summary.statistics.channel_message_counts
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            scan.topics.setdefault(
                channel.topic,
                TopicStats(
                    channel.topic,
                    schema.name if schema else "",
                    _qos_of(channel.metadata),
                    dict(channel.metadata),
                    int(counts.get(channel.id, 0)),
                ),
            )
        for record in reader.iter_metadata():
            scan.metadata.setdefault(record.name, []).append(dict(record.metadata))
        for attachment in reader.iter_attachments():
            scan.attachments[attachment.name] = attachment
        scan.bytes_read = path.stat().st_size
        return scan
    except Exception:  # noqa: BLE001 - no valid footer/summary: not finished
        return None
    finally:
        raw.close()


def scan_file(path: str | Path) -> ScanResult:
    """Topics, counts, metadata, attachments and status: from the summary of a finished file,
    else by scanning it (without keeping messages)."""
    summary = read_summary(path)
    if summary is not None:
        return summary
    result = ScanResult(Path(path))
    for _ in scan_messages(path, topics=(), result=result):
        pass
    return result


def iter_messages(
    path: str | Path,
    topics: Iterable[str] | None = None,
    result: ScanResult | None = None,
    on_message: Callable[[], None] | None = None,
) -> Iterator[RawMessage]:
    """Yield the messages of ``topics`` (all if None) in write order (see the module
    docstring), record by record: finished and cut files alike.

    ``result`` (if given) is filled with what :func:`scan_file` reports. ``on_message()`` is
    called per message yielded (for progress). Raises :class:`RecordingError` if the file
    cannot be read or is not MCAP.
    """
    yield from scan_messages(path, topics, result, on_message)


def scan_messages(
    path: str | Path,
    topics: Iterable[str] | None = None,
    result: ScanResult | None = None,
    on_message: Callable[[], None] | None = None,
) -> Iterator[RawMessage]:
    """Yield the messages of ``topics`` (all if None) in write order, scanning every record.

    Works on files that were never finished; fills ``result`` like :func:`scan_file`.
    """
    path = Path(path)
    wanted = None if topics is None else set(topics)
    scan = result if result is not None else ScanResult(path)
    scan.path = path
    try:
        raw = open(path, "rb")  # noqa: SIM115 - closed below
    except OSError as exc:
        raise RecordingError(path, f"cannot be read ({exc.strerror or exc})") from None
    by_channel: dict[int, TopicStats] = {}
    try:
        stream = CountingFile(raw)
        reader = StreamReader(stream, validate_crcs=True)  # type: ignore[arg-type]
        records = reader.records
        first = True
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except Exception as exc:  # noqa: BLE001 - the tail of a file cut short
                if first:
                    raise RecordingError(path, f"is not an MCAP file ({exc})") from None
                scan.truncated = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
                break
            if first:
                first = False
                scan.profile = getattr(record, "profile", "")
                scan.library = getattr(record, "library", "")
                continue
            if isinstance(record, Message):
                info = by_channel.get(record.channel_id)
                if info is None:
                    continue
                info.count += 1
                t = record.log_time
                info.first_ns = t if info.first_ns is None else min(info.first_ns, t)
                info.last_ns = t if info.last_ns is None else max(info.last_ns, t)
                if wanted is None or info.name in wanted:
                    if on_message is not None:
                        on_message()
                    yield RawMessage(info.name, info.type_name, t, record.publish_time, record.data)
            elif isinstance(record, Schema):
                scan.schemas[record.id] = record
            elif isinstance(record, Channel):
                if record.id not in by_channel:
                    schema = scan.schemas.get(record.schema_id)
                    stats = TopicStats(
                        record.topic,
                        schema.name if schema else "",
                        _qos_of(record.metadata),
                        dict(record.metadata),
                    )
                    by_channel[record.id] = stats
                    scan.topics.setdefault(record.topic, stats)
            elif isinstance(record, Metadata):
                scan.metadata.setdefault(record.name, []).append(dict(record.metadata))
            elif isinstance(record, Attachment):
                scan.attachments[record.name] = record
            elif isinstance(record, Statistics):
                scan.statistics = record
            elif isinstance(record, Footer):
                scan.complete = True
        scan.bytes_read = stream.count
    finally:
        raw.close()


# --------------------------------------------------------------------------------------------
# The analysis API


class Run:
    """A recorded run as numpy arrays (see the module docstring). Built by :func:`load_run`."""

    def __init__(
        self,
        scan: ScanResult,
        layout: StateLayout,
        stamp_ns: np.ndarray,
        matrix: np.ndarray,
        inputs: dict[str, tuple[np.ndarray, np.ndarray]],
        events: list[tuple[int, dict[str, Any]]],
    ):
        self.scan = scan
        self.path = scan.path
        self.layout = layout
        self.stamp_ns = stamp_ns
        self.matrix = matrix
        self.fields: dict[str, np.ndarray] = layout.decode_many(matrix)
        self.meta = scan.last_metadata(METADATA_NAME)
        meta = self.meta
        self.span_names = tuple(filter(None, meta.get("span_names", "").split(",")))
        self.pulley_ids = tuple(filter(None, meta.get("pulley_ids", "").split(",")))
        self.drum_ends = tuple(filter(None, meta.get("drum_ends", "").split(",")))
        self.drive = drive_name(meta.get("drive", "drum_speed"))
        self.dt: float | None = _float_field(self.path, meta, "dt", positive=True)
        self.load_mass: float | None = _float_field(self.path, meta, "load_mass")
        self.crane_config: str = meta.get("crane_config", "")
        self.run_info: dict[str, Any] = _mapping(
            parse_metadata_yaml(self.path, "run_info", meta.get("run_info", ""))
        )
        self.package_version = meta.get("package_version", "")
        self.topic_names: dict[str, str] = run_topics(scan)
        self.inputs = inputs
        self.events = events
        self._crane: Any = None

    def __len__(self) -> int:
        return int(self.stamp_ns.size)

    def __getattr__(self, name: str) -> np.ndarray:
        fields = self.__dict__.get("fields", {})
        if name in fields:
            return fields[name]
        raise AttributeError(name)

    @property
    def complete(self) -> bool:
        return self.scan.complete

    @property
    def time(self) -> np.ndarray:
        """Seconds since the first recorded state, from the log times: monotonic even when the
        node was reset (``t``, the model's time, starts again at 0 on a reset)."""
        if self.stamp_ns.size == 0:
            return np.zeros(0)
        return np.asarray(self.stamp_ns - self.stamp_ns[0], dtype=np.float64) * 1e-9

    def column(self, name: str, key: str) -> np.ndarray:
        """One span's, pulley's or drum end's column of a per-span/pulley/end field."""
        values = self.fields[name]
        n = values.shape[1] if values.ndim > 1 else 0
        for names in (self.span_names, self.pulley_ids, self.drum_ends):
            if len(names) == n and key in names:
                return values[:, names.index(key)]
        raise KeyError(f"{key!r} is not a column of {name}")

    def tension(self, span: str) -> np.ndarray:
        return self.column("span_tensions", span)

    def pulley(self, pulley_id: str, name: str = "pulley_speeds") -> np.ndarray:
        return self.column(name, str(pulley_id))

    def crane(self) -> Any:
        """The Crane the run had at its start: the embedded config with the run's load mass
        (the node's ``load_mass`` parameter may override the file's). Later load changes are
        in :attr:`events`. Raises RecordingError if the embedded config was damaged."""
        if self._crane is None:
            self._crane = embedded_crane(self.scan)
        return self._crane

    def state(self, index: int) -> Any:
        """The CraneState of one recorded state."""
        return self.layout.to_state(self.matrix[index])

    def table(self) -> tuple[list[str], np.ndarray]:
        """The state table of ``crane-dynamics simulate --csv`` (:mod:`crane_dynamics.table`):
        its column names and an (n, n_columns) matrix, one row per recorded state."""
        from crane_dynamics import table

        names = table.columns(self.crane())
        if len(self) == 0:
            return names, np.empty((0, len(names)))
        values = table.matrix(self.fields)
        if values.shape[1] != len(names):
            raise RecordingError(
                self.path,
                f"its states have {values.shape[1]} table columns, "
                f"its crane {len(names)}: the embedded config does not match",
            )
        return names, values

    def dataframe(self, names: tuple[str, ...] | None = None) -> Any:
        """The states as a pandas DataFrame: ``stamp_ns``, ``time`` and a named column per
        element of every field (or of ``names``), units in ``attrs["units"]``
        (:mod:`crane_dynamics.recording.tables`)."""
        from crane_dynamics.recording.tables import state_frame

        return state_frame(self, names)

    def topic_dataframe(self, topic: str) -> Any:
        """One recorded topic's messages as a DataFrame (``hook_pose``, ``joint_states``,
        ``rope_tensions``, ...; :func:`crane_dynamics.recording.tables.topic_frame`)."""
        from crane_dynamics.recording.tables import topic_frame

        return topic_frame(self, topic)

    def to_parquet(self, path: str | Path, topic: str | None = None) -> Path:
        """:meth:`dataframe` (or :meth:`topic_dataframe` of ``topic``) as a Parquet file,
        units kept in the columns' metadata (read back with
        :func:`crane_dynamics.recording.tables.read_parquet`)."""
        from crane_dynamics.recording.tables import write_parquet

        frame = self.dataframe() if topic is None else self.topic_dataframe(topic)
        return write_parquet(frame, path, self)

    def to_csv(self, path: str | Path, fmt: str = "%.9g") -> Path:
        """Write the state table as CSV (the columns and format of ``simulate --csv``), to a
        temporary name first, renamed when complete."""
        from crane_dynamics.outputs import replace_atomically

        path = Path(path)
        names, matrix = self.table()
        try:
            with replace_atomically(path) as handle:
                np.savetxt(
                    handle, matrix, delimiter=",", fmt=fmt, header=",".join(names), comments=""
                )
        except OSError as exc:
            raise RecordingError(path, f"cannot write CSV ({exc.strerror or exc})") from None
        return path


def embedded_crane(scan: ScanResult) -> Any:
    """The crane a run had at its start: the embedded config with the recorded load mass.
    RecordingError (one line) if the file has none or it was edited into an invalid one."""
    from crane_dynamics.model.config import crane_from_dict, with_load_mass

    meta = scan.last_metadata(METADATA_NAME)
    text = meta.get("crane_config", "")
    if not text:
        raise RecordingError(scan.path, "has no embedded crane config: not a crane_dynamics run")
    raw = parse_metadata_yaml(scan.path, "crane_config", text)
    load_mass = _float_field(scan.path, meta, "load_mass")
    try:
        crane = crane_from_dict(raw, source=f"{scan.path}:crane.yaml")
        if load_mass is not None and load_mass != crane.load.mass:
            crane = with_load_mass(crane, load_mass)
    except ConfigError as exc:
        raise RecordingError(scan.path, f"embedded crane config: {exc}") from None
    # The messages were recorded for the metadata's spans and pulleys: a crane edited into
    # another reeving cannot read them (its states have other shapes).
    for key, names in (("span_names", crane.span_names), ("pulley_ids", crane.pulley_ids)):
        recorded = meta.get(key)
        if recorded is not None and recorded != ",".join(names):
            raise RecordingError(
                scan.path,
                f"embedded crane config does not match its messages: {key} = {recorded!r} "
                f"recorded, the crane has {','.join(names)!r}",
            )
    return crane


def _float_field(
    path: Path, meta: dict[str, str], key: str, positive: bool = False
) -> float | None:
    text = meta.get(key, "")
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        raise RecordingError(path, f"metadata {key!r} = {text[:40]!r} is not a number") from None
    if not np.isfinite(value) or value < 0.0 or (positive and value == 0.0):
        raise RecordingError(path, f"metadata {key!r} = {text[:40]!r} is out of range")
    return value


def _mapping(value: Any) -> dict[str, Any]:
    return dict(value) if isinstance(value, dict) else {}


def decoder() -> Callable[[bytes, str], Any]:
    """``decode(data, type_name)``: rosbags' CDR deserializer for the ROS 2 Jazzy types."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    return store.deserialize_cdr


def run_topics(scan: ScanResult) -> dict[str, str]:
    """The file's topic roles (``state``, ``command``, ``applied``, ``events``, ...)."""
    meta = scan.last_metadata(METADATA_NAME)
    if not meta:
        hint = cut_short_hint(scan.path) if scan.truncated else ""
        raise RecordingError(
            scan.path, f"is not a crane_dynamics run (no '{METADATA_NAME}' metadata record){hint}"
        )
    topics = parse_metadata_yaml(scan.path, "topics", meta.get("topics", ""))
    if not isinstance(topics, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in topics.items()
    ):
        raise RecordingError(scan.path, "metadata 'topics' is not a mapping of role to topic")
    return dict(topics)


def message_progress(scan: ScanResult, topics: Iterable[str], description: str) -> Any:
    """A tqdm bar over the messages a scan counted on ``topics`` (for long files)."""
    from tqdm import tqdm

    total = sum(scan.topics[t].count for t in topics if t in scan.topics)
    return tqdm(
        total=total or None,
        unit="msg",
        unit_scale=True,
        desc=description,
        leave=False,
        mininterval=0.5,
    )


def decode_message(path: Path, decode: Callable[[bytes, str], Any], msg: RawMessage) -> Any:
    """A message decoded, or a RecordingError naming the topic and log time."""
    try:
        return decode(msg.data, msg.type_name)
    except Exception as exc:  # noqa: BLE001 - any decoder error is a damaged message
        raise RecordingError(
            path,
            f"message on {msg.topic} at log time {msg.log_time_ns} ns "
            f"cannot be decoded as {msg.type_name} ({type(exc).__name__})",
        ) from None


def event_of(path: Path, text: str) -> dict[str, Any]:
    """An ``~/events`` message's YAML as a mapping (empty if it is not one)."""
    return _mapping(parse_metadata_yaml(path, "events", text))


def load_run(
    path: str | Path, progress: bool = False, inputs: bool = True, indexed: bool = True
) -> Run:
    """Load a recorded run: every state as arrays by field, the inputs and the events.

    ``progress`` shows a tqdm bar; ``inputs=False`` skips the commands and applied inputs.
    A finished file is read through its chunk index, each channel decoded in bulk
    (:mod:`crane_dynamics.recording.channels`); a file cut short, or one whose messages are
    not of one shape per channel, record by record (``indexed=False`` forces that path; both
    give the same arrays). Raises :class:`RecordingError` (one line) if the file cannot be
    read, is not a crane run, or was edited or damaged so that it cannot be understood.
    """
    path = Path(path)
    scan = scan_file(path)
    topics = run_topics(scan)
    wanted = (
        ("state", "command", "applied", "applied_travel", "events")
        if inputs
        else ("state", "events")
    )
    roles = {topics[r]: r for r in wanted if r in topics}
    layout = state_layout(scan)
    decode = decoder()
    if indexed and scan.complete:
        from crane_dynamics.interface.fixed_cdr import LayoutMismatch
        from crane_dynamics.recording.channels import ChunkIndexError

        try:
            return _load_indexed(path, scan, roles, layout, decode, progress)
        except (LayoutMismatch, ChunkIndexError):
            pass  # read record by record, which names what is wrong if anything is
    return _load_streamed(path, scan, roles, layout, decode, progress)


def _load_indexed(
    path: Path,
    scan: ScanResult,
    roles: dict[str, str],
    layout: StateLayout,
    decode: Callable[[bytes, str], Any],
    progress: bool,
) -> Run:
    """:func:`load_run` through the chunk index, each channel decoded in bulk."""
    from crane_dynamics.recording.channels import column, decode_channel, read_channels

    bar = None
    if progress:
        from tqdm import tqdm

        chunks = scan.statistics.chunk_count if scan.statistics is not None else None
        bar = tqdm(total=chunks, unit="chunk", desc=f"reading {path.name}", leave=False)
    try:
        channels = read_channels(path, roles, (lambda: bar.update()) if bar is not None else None)
    except Exception as exc:  # noqa: BLE001 - a damaged chunk: the record-by-record path names it
        from crane_dynamics.recording.channels import ChunkIndexError

        raise ChunkIndexError(str(exc)) from None
    finally:
        if bar is not None:
            bar.close()
    by_role = {roles[topic]: data for topic, data in channels.items()}
    stamps = np.zeros(0, dtype=np.int64)
    matrix = np.zeros((0, layout.width))
    loaded: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    events: list[tuple[int, dict[str, Any]]] = []
    for role, channel in by_role.items():
        n = len(channel)
        if role == "events":
            for t, data in zip(channel.log_time_ns.tolist(), channel.messages(), strict=True):
                msg = RawMessage(channel.topic, channel.type_name, t, t, data)
                events.append(
                    (t, event_of(path, getattr(decode_message(path, decode, msg), "data", "")))
                )
            continue
        if not n:
            continue
        times, groups = decode_channel(channel, decode)
        if role == "state":
            if len(groups) != 1:
                raise _mismatch()
            ((positions, records),) = groups.values()
            values = records["data"]
            if values.ndim != 2 or values.shape[1] != layout.width:
                raise _mismatch()
            if positions.size == n and (positions == np.arange(n)).all():
                matrix = np.ascontiguousarray(values)
            else:
                matrix = np.empty((n, layout.width))
                matrix[positions] = values
            stamps = times
        elif role == "command":
            loaded["command"] = (times, column(n, groups, lambda r: r["data"]))
        elif role == "applied":
            loaded["applied"] = (times, column(n, groups, _first_applied))
        else:
            for joint in (TROLLEY_JOINT, BRIDGE_JOINT):
                loaded[f"applied_{joint}"] = (
                    times,
                    _joint_velocities(channel, groups, decode, joint),
                )
    for key, (t_arr, v_arr) in loaded.items():
        loaded[key] = _in_time_order(t_arr, v_arr)
    events.sort(key=lambda item: item[0])
    stamps, matrix = _in_time_order(stamps, matrix)
    return Run(scan, layout, stamps, matrix, loaded, events)


def _in_time_order(stamps: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows sorted by log time, ties in file order (no copy if they are already)."""
    if stamps.size < 2 or (stamps[1:] >= stamps[:-1]).all():
        return stamps, values
    order = np.argsort(stamps, kind="stable")
    return stamps[order], values[order]


def _mismatch() -> Exception:
    from crane_dynamics.interface.fixed_cdr import LayoutMismatch

    return LayoutMismatch(0, "not one state layout")


def _first_applied(records: np.ndarray) -> np.ndarray:
    """:func:`applied_values`' first value of JointState records: the position if there is
    one, else the velocity."""
    names = records.dtype.names or ()
    key = "position" if "position" in names else "velocity"
    if key not in names:
        return np.full(records.size, np.nan)
    return records[key][:, 0]


def _joint_velocities(
    channel: Any,
    groups: dict[int, tuple[np.ndarray, np.ndarray]],
    decode: Callable[[bytes, str], Any],
    joint: str,
) -> np.ndarray:
    """The velocity of ``joint`` in each JointState of a channel (NaN where it is missing);
    a group's joint names are its first message's (all of a group's are equal)."""
    out = np.full(len(channel), np.nan)
    for size, (positions, records) in groups.items():
        names = list(decode(channel.groups[size][1][0].tobytes(), channel.type_name).name)
        if joint in names and "velocity" in (records.dtype.names or ()):
            out[positions] = records["velocity"][:, names.index(joint)]
    return out


def _load_streamed(
    path: Path,
    scan: ScanResult,
    roles: dict[str, str],
    layout: StateLayout,
    decode: Callable[[bytes, str], Any],
    progress: bool,
) -> Run:
    """:func:`load_run` record by record (any file, finished or cut short)."""
    bar = message_progress(scan, roles, f"reading {path.name}") if progress else None
    vectors: list[np.ndarray] = []
    stamps: list[int] = []
    inputs_raw: dict[str, tuple[list[int], list[float]]] = {}
    events: list[tuple[int, dict[str, Any]]] = []
    try:
        for msg in iter_messages(path, roles, None, bar.update if bar is not None else None):
            role = roles[msg.topic]
            decoded = decode_message(path, decode, msg)
            if role == "state":
                vector = np.asarray(getattr(decoded, "data", ()), dtype=np.float64)
                if vector.shape != (layout.width,):
                    raise RecordingError(
                        path,
                        f"a state at log time {msg.log_time_ns} ns has "
                        f"{vector.size} values, the layout {layout.width}",
                    )
                vectors.append(vector)
                stamps.append(msg.log_time_ns)
            elif role == "command":
                ts, vs = inputs_raw.setdefault("command", ([], []))
                ts.append(msg.log_time_ns)
                vs.append(float(getattr(decoded, "data", float("nan"))))
            elif role == "applied":
                ts, vs = inputs_raw.setdefault("applied", ([], []))
                ts.append(msg.log_time_ns)
                values = applied_values(decoded)
                vs.append(values[0] if values else float("nan"))
            elif role == "applied_travel":
                # Series "applied_trolley" (m/s) and "applied_bridge" (rad/s) by joint name.
                speeds = dict(
                    zip(
                        getattr(decoded, "name", ()), getattr(decoded, "velocity", ()), strict=False
                    )
                )
                for joint in (TROLLEY_JOINT, BRIDGE_JOINT):
                    ts, vs = inputs_raw.setdefault(f"applied_{joint}", ([], []))
                    ts.append(msg.log_time_ns)
                    vs.append(float(speeds.get(joint, float("nan"))))
            else:
                events.append((msg.log_time_ns, event_of(path, getattr(decoded, "data", ""))))
    finally:
        if bar is not None:
            bar.close()
    matrix = np.vstack(vectors) if vectors else np.zeros((0, layout.width))
    order = np.argsort(np.asarray(stamps, dtype=np.int64), kind="stable")
    loaded = {}
    for key, (ts, vs) in inputs_raw.items():
        t_arr = np.asarray(ts, dtype=np.int64)
        keep = np.argsort(t_arr, kind="stable")
        loaded[key] = (t_arr[keep], np.asarray(vs, dtype=np.float64)[keep])
    events.sort(key=lambda item: item[0])
    return Run(
        scan, layout, np.asarray(stamps, dtype=np.int64)[order], matrix[order], loaded, events
    )


def applied_values(decoded: Any) -> list[float]:
    """An applied-input JointState's values: the drum speed (velocity) or the hook height
    (position, then the hoist speed)."""
    position = list(getattr(decoded, "position", ()))
    velocity = list(getattr(decoded, "velocity", ()))
    return [float(v) for v in (position + velocity if position else velocity)]


def state_layout(scan: ScanResult) -> StateLayout:
    """The file's state layout; RecordingError if it has none or it was damaged."""
    text = scan.last_metadata(METADATA_NAME).get("state_layout", "")
    if not text:
        raise RecordingError(
            scan.path,
            "has no recorded states (no state layout in its "
            "metadata)" + (cut_short_hint(scan.path) if scan.truncated else ""),
        )
    try:
        return StateLayout.from_yaml(text)
    except (ValueError, TypeError) as exc:
        raise RecordingError(scan.path, f"metadata 'state_layout' is damaged ({exc})") from None
