"""Reading run files: raw messages (robust to files cut short) and the analysis API.

:func:`iter_messages` yields every message of the requested topics with its channel's type.
A finished file (summary and footer present) is read through its index with rosbags' MCAP
reader, which skips the other topics' messages cheaply, in log-time order (ties in write
order). A file that was never finished (the process was killed) has no summary or footer: it
is scanned record by record with the mcap library in write order, every complete chunk is read,
and the partial tail is reported in :attr:`ScanResult.truncated` instead of raising.

Messages are decoded with rosbags' CDR deserializer (numpy arrays for numeric sequences), so
the analysis API needs neither rclpy nor a ROS installation.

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
    run.crane()             # the Crane rebuilt from the embedded config

Every CraneState field is available under its own name (see
:class:`crane_dynamics.model.state.CraneState`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import numpy as np
import yaml
from mcap.records import Attachment, Channel, Footer, Message, Metadata, Schema, Statistics
from mcap.stream_reader import StreamReader

from crane_dynamics.recording.errors import RecordingError
from crane_dynamics.recording.qos import Qos, load_profiles
from crane_dynamics.recording.recorder import METADATA_NAME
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
    complete: bool = False          # the footer was reached
    truncated: str | None = None    # why the scan stopped early, for a file cut short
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


class _CountingFile:
    """A read-only file wrapper that counts the bytes read (how far a scan got)."""

    def __init__(self, raw: Any):
        self._raw = raw
        self.count = 0

    def read(self, size: int = -1) -> bytes:
        data = self._raw.read(size)
        self.count += len(data)
        return data  # type: ignore[no-any-return]

    def readable(self) -> bool:
        return True


def _qos_of(metadata: dict[str, str]) -> list[Qos]:
    try:
        return load_profiles(metadata.get("offered_qos_profiles", ""))
    except (ValueError, yaml.YAMLError):
        return []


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
        scan = ScanResult(path, profile=header.profile, library=header.library,
                          statistics=summary.statistics, complete=True)
        scan.schemas = dict(summary.schemas)
        counts = summary.statistics.channel_message_counts
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            scan.topics.setdefault(channel.topic, TopicStats(
                channel.topic, schema.name if schema else "", _qos_of(channel.metadata),
                dict(channel.metadata), int(counts.get(channel.id, 0))))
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


def iter_messages(path: str | Path, topics: Iterable[str] | None = None,
                  result: ScanResult | None = None,
                  on_message: Callable[[], None] | None = None) -> Iterator[RawMessage]:
    """Yield the messages of ``topics`` (all if None); see the module docstring for the order.

    ``result`` (if given) is filled with what :func:`scan_file` reports. ``on_message()`` is
    called per message yielded (for progress). Raises :class:`RecordingError` if the file
    cannot be read or is not MCAP.
    """
    path = Path(path)
    summary = read_summary(path)
    if summary is None:
        yield from scan_messages(path, topics, result, on_message)
        return
    if result is not None:
        result.__dict__.update(summary.__dict__)
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    wanted = None if topics is None else set(topics)
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
            connections = [c for c in reader.connections
                           if wanted is None or c.topic in wanted]
            if not connections:
                return
            for conn, stamp, data in reader.messages(connections=connections):
                if on_message is not None:
                    on_message()
                yield RawMessage(conn.topic, conn.msgtype, int(stamp), int(stamp), bytes(data))
    except RecordingError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags' own errors, named with the file
        raise RecordingError(path, f"cannot be read ({type(exc).__name__}: {exc})") from None


def scan_messages(path: str | Path, topics: Iterable[str] | None = None,
                  result: ScanResult | None = None,
                  on_message: Callable[[], None] | None = None) -> Iterator[RawMessage]:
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
        stream = _CountingFile(raw)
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
                scan.truncated = f"{type(exc).__name__}: {exc}" if str(exc) else \
                    type(exc).__name__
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
                    yield RawMessage(info.name, info.type_name, t, record.publish_time,
                                     record.data)
            elif isinstance(record, Schema):
                scan.schemas[record.id] = record
            elif isinstance(record, Channel):
                if record.id not in by_channel:
                    schema = scan.schemas.get(record.schema_id)
                    stats = TopicStats(record.topic, schema.name if schema else "",
                                       _qos_of(record.metadata), dict(record.metadata))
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

    def __init__(self, scan: ScanResult, layout: StateLayout, stamp_ns: np.ndarray,
                 matrix: np.ndarray, inputs: dict[str, tuple[np.ndarray, np.ndarray]],
                 events: list[tuple[int, dict[str, Any]]]):
        self.scan = scan
        self.path = scan.path
        self.layout = layout
        self.stamp_ns = stamp_ns
        self.matrix = matrix
        self.fields: dict[str, np.ndarray] = layout.decode_many(matrix)
        self.meta = scan.last_metadata(METADATA_NAME)
        self.span_names = tuple(filter(None, self.meta.get("span_names", "").split(",")))
        self.pulley_ids = tuple(filter(None, self.meta.get("pulley_ids", "").split(",")))
        self.drum_ends = tuple(filter(None, self.meta.get("drum_ends", "").split(",")))
        self.drive = self.meta.get("drive", "drum_speed")
        dt = self.meta.get("dt", "")
        self.dt: float | None = float(dt) if dt else None
        self.crane_config: str = self.meta.get("crane_config", "")
        self.run_info: dict[str, Any] = yaml.safe_load(self.meta.get("run_info", "")) or {}
        self.package_version = self.meta.get("package_version", "")
        self.topic_names: dict[str, str] = yaml.safe_load(self.meta.get("topics", "")) or {}
        self.inputs = inputs
        self.events = events

    def __len__(self) -> int:
        return int(self.stamp_ns.size)

    def __getattr__(self, name: str) -> np.ndarray:
        fields = self.__dict__.get("fields", {})
        if name in fields:
            return fields[name]  # type: ignore[no-any-return]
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
        return (self.stamp_ns - self.stamp_ns[0]) * 1e-9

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
        """The Crane rebuilt from the embedded config text."""
        from crane_dynamics.model.config import crane_from_dict

        return crane_from_dict(yaml.safe_load(self.crane_config), source=f"{self.path}:crane.yaml")

    def state(self, index: int) -> Any:
        """The CraneState of one recorded state."""
        return self.layout.to_state(self.matrix[index])

    def table(self) -> tuple[list[str], np.ndarray]:
        """The state table of ``crane-dynamics simulate --csv`` (:mod:`crane_dynamics.table`):
        its column names and an (n, n_columns) matrix, one row per recorded state."""
        from types import SimpleNamespace

        from crane_dynamics import table

        names = table.columns(self.crane())
        # table.row concatenates per-state fields; fed with whole columns (scalars as (n,),
        # vectors transposed to (k, n)) it builds the transposed table in one call.
        proxy = SimpleNamespace(**{name: (values if values.ndim == 1 else
                                          values.reshape(values.shape[0], -1).T)
                                   for name, values in self.fields.items()})
        try:
            matrix = np.asarray(table.row(proxy), dtype=np.float64).T  # type: ignore[arg-type]
        except (ValueError, TypeError):
            matrix = np.empty((0, len(names)))
        if matrix.shape != (len(self), len(names)):
            matrix = np.array([table.row(self.state(i)) for i in range(len(self))],
                              dtype=np.float64).reshape(len(self), len(names))
        return names, matrix

    def to_csv(self, path: str | Path, fmt: str = "%.9g") -> Path:
        """Write the state table as CSV: the columns and format of ``simulate --csv``."""
        path = Path(path)
        names, matrix = self.table()
        try:
            np.savetxt(path, matrix, delimiter=",", fmt=fmt, header=",".join(names),
                       comments="")
        except OSError as exc:
            raise RecordingError(path, f"cannot write CSV ({exc.strerror or exc})") from None
        return path


def decoder() -> Callable[[bytes, str], Any]:
    """``decode(data, type_name)``: rosbags' CDR deserializer for the ROS 2 Jazzy types."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    return store.deserialize_cdr  # type: ignore[no-any-return]


def run_topics(scan: ScanResult) -> dict[str, str]:
    """The file's topic roles (``state``, ``command``, ``applied``, ``events``, ...)."""
    meta = scan.last_metadata(METADATA_NAME)
    topics = yaml.safe_load(meta.get("topics", "")) if meta else None
    if not topics:
        raise RecordingError(scan.path, f"is not a crane_dynamics run (no '{METADATA_NAME}' "
                             "metadata record)")
    return dict(topics)



def message_progress(scan: Any, topics: Any, description: str) -> Any:
    """A tqdm bar over the messages a scan counted on ``topics`` (for long files)."""
    from tqdm import tqdm

    total = sum(scan.topics[t].count for t in topics if t in scan.topics)
    return tqdm(total=total or None, unit="msg", unit_scale=True, desc=description,
                leave=False, mininterval=0.5)

def load_run(path: str | Path, progress: bool = False, inputs: bool = True) -> Run:
    """Load a recorded run: every state as arrays by field, the inputs and the events.

    ``progress`` shows a tqdm bar (messages read); ``inputs=False`` skips the commands and
    applied inputs (faster). Raises :class:`RecordingError` if the file cannot be read or is
    not a crane run.
    """
    path = Path(path)
    scan = scan_file(path)
    topics = run_topics(scan)
    wanted = ("state", "command", "applied", "events") if inputs else ("state", "events")
    roles = {topics[r]: r for r in wanted if r in topics}
    layout_text = scan.last_metadata(METADATA_NAME).get("state_layout", "")
    if not layout_text:
        raise RecordingError(path, "has no recorded states (no state layout in its metadata)")
    layout = StateLayout.from_yaml(layout_text)
    decode = decoder()
    bar = message_progress(scan, roles, f"reading {path.name}") if progress else None
    vectors: list[np.ndarray] = []
    stamps: list[int] = []
    inputs_raw: dict[str, tuple[list[int], list[float]]] = {}
    events: list[tuple[int, dict[str, Any]]] = []
    try:
        for msg in iter_messages(path, roles, None, bar.update if bar is not None else None):
            role = roles[msg.topic]
            decoded = decode(msg.data, msg.type_name)
            if role == "state":
                vectors.append(np.asarray(decoded.data, dtype=np.float64))
                stamps.append(msg.log_time_ns)
            elif role == "command":
                ts, vs = inputs_raw.setdefault("command", ([], []))
                ts.append(msg.log_time_ns)
                vs.append(float(decoded.data))
            elif role == "applied":
                ts, vs = inputs_raw.setdefault("applied", ([], []))
                ts.append(msg.log_time_ns)
                values = decoded.velocity if len(decoded.position) == 0 else decoded.position
                vs.append(float(values[0]) if len(values) else float("nan"))
            else:
                events.append((msg.log_time_ns, yaml.safe_load(decoded.data) or {}))
    finally:
        if bar is not None:
            bar.close()
    matrix = np.vstack(vectors) if vectors else np.zeros((0, layout.width))
    if matrix.shape[1] != layout.width:
        raise RecordingError(path, f"state vectors have {matrix.shape[1]} values, the layout "
                             f"{layout.width}")
    order = np.argsort(np.asarray(stamps, dtype=np.int64), kind="stable")
    loaded = {}
    for key, (ts, vs) in inputs_raw.items():
        t_arr = np.asarray(ts, dtype=np.int64)
        keep = np.argsort(t_arr, kind="stable")
        loaded[key] = (t_arr[keep], np.asarray(vs, dtype=np.float64)[keep])
    events.sort(key=lambda item: item[0])
    return Run(scan, layout, np.asarray(stamps, dtype=np.int64)[order], matrix[order], loaded,
               events)


def _role(topics: dict[str, str], topic: str) -> str | None:
    for role in ("state", "command", "applied", "events"):
        if topics.get(role) == topic:
            return role
    return None
