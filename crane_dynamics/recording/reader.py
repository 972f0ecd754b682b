"""Reading run files: raw messages (robust to files cut short) and the analysis API.

:func:`iter_messages` walks an MCAP file in file order and yields every message of the
requested topics with its channel's type. A file that was never finished (the process was
killed) has no summary or footer: every complete chunk is still read, and the partial tail is
reported in :attr:`ScanResult.truncated` instead of raising.

:func:`load_run` reads a run recorded by :class:`~crane_dynamics.recording.recorder.RunRecorder`
into numpy arrays by field, e.g.::

    run = load_run("run.mcap")
    run.t                   # (n,) simulation time, s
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
    """A channel of the file: type, QoS, message count and log-time span (ns)."""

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
    """A read-only file wrapper that counts bytes (for progress)."""

    def __init__(self, raw: Any, on_read: Callable[[int], None] | None):
        self._raw = raw
        self._on_read = on_read
        self.count = 0

    def read(self, size: int = -1) -> bytes:
        data = self._raw.read(size)
        self.count += len(data)
        if self._on_read is not None and data:
            self._on_read(len(data))
        return data  # type: ignore[no-any-return]

    def readable(self) -> bool:
        return True


def iter_messages(path: str | Path, topics: Iterable[str] | None = None,
                  result: ScanResult | None = None,
                  on_bytes: Callable[[int], None] | None = None) -> Iterator[RawMessage]:
    """Yield the messages of ``topics`` (all if None) in file order.

    ``result`` (if given) is filled with the schemas, channels, metadata, attachments and
    statistics seen, and whether the file was complete. ``on_bytes(n)`` reports progress.
    Raises :class:`RecordingError` if the file cannot be opened or is not MCAP.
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
        stream = _CountingFile(raw, on_bytes)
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
                    yield RawMessage(info.name, info.type_name, t, record.publish_time,
                                     record.data)
            elif isinstance(record, Schema):
                scan.schemas[record.id] = record
            elif isinstance(record, Channel):
                if record.id not in by_channel:
                    schema = scan.schemas.get(record.schema_id)
                    try:
                        qos = load_profiles(record.metadata.get("offered_qos_profiles", ""))
                    except (ValueError, yaml.YAMLError):
                        qos = []
                    stats = TopicStats(record.topic, schema.name if schema else "", qos,
                                       dict(record.metadata))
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


def scan_file(path: str | Path) -> ScanResult:
    """One pass over the file without keeping messages: topics, counts, metadata, status."""
    result = ScanResult(Path(path))
    for _ in iter_messages(path, topics=(), result=result):
        pass
    return result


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

    def columns(self) -> list[tuple[str, np.ndarray]]:
        """Flat named columns (``hook_position.x``, ``span_tensions[left-1]``, ...)."""
        out: list[tuple[str, np.ndarray]] = []
        axes3, axes4 = ("x", "y", "z"), ("x", "y", "z", "w")
        for name, shape in self.layout.fields:
            values = self.fields[name]
            if shape == ():
                out.append((name, values))
            elif len(shape) == 1:
                n = shape[0]
                labels = self._labels(n, axes3 if n == 3 and name.startswith("hook")
                                      or name.startswith("static_position") else
                                      axes4 if n == 4 and "orientation" in name else None)
                for i, label in enumerate(labels):
                    sep = "." if label in axes4 else ""
                    out.append((f"{name}{sep}{label}" if sep else f"{name}[{label}]",
                                values[:, i]))
            else:
                labels = self._labels(shape[0], None)
                for i, label in enumerate(labels):
                    for j in range(shape[1]):
                        out.append((f"{name}[{label}].{axes3[j] if shape[1] == 3 else j}",
                                    values[:, i, j]))
        return out

    def _labels(self, n: int, axes: tuple[str, ...] | None) -> list[str]:
        if axes is not None:
            return list(axes)
        for names in (self.span_names, self.pulley_ids, self.drum_ends):
            if len(names) == n:
                return list(names)
        return [str(i) for i in range(n)]

    def to_csv(self, path: str | Path, fmt: str = "%.10g") -> Path:
        """Write every field as CSV (one row per state, header = :meth:`columns` names)."""
        path = Path(path)
        cols = self.columns()
        table = np.column_stack([c for _, c in cols]) if cols else np.zeros((0, 0))
        try:
            np.savetxt(path, table, delimiter=",", fmt=fmt,
                       header=",".join(name for name, _ in cols), comments="")
        except OSError as exc:
            raise RecordingError(path, f"cannot write CSV ({exc.strerror or exc})") from None
        return path


def load_run(path: str | Path, progress: bool = False) -> Run:
    """Load a recorded run: every state as arrays by field, the inputs and the events.

    ``progress`` shows a tqdm bar over the file's bytes. Raises :class:`RecordingError` if the
    file is not a crane run (no ``~/crane_state`` topic and layout).
    """
    from rclpy.serialization import deserialize_message

    from crane_dynamics.recording import ros

    path = Path(path)
    scan = ScanResult(path)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=path.stat().st_size, unit="B", unit_scale=True,
                   desc=f"reading {path.name}", leave=False)
    state_type = "std_msgs/msg/Float64MultiArray"
    vectors: list[np.ndarray] = []
    stamps: list[int] = []
    inputs_raw: dict[str, tuple[list[int], list[float]]] = {}
    events: list[tuple[int, dict[str, Any]]] = []
    topics: dict[str, str] = {}
    classes: dict[str, Any] = {}
    try:
        for msg in iter_messages(path, None, scan, bar.update if bar is not None else None):
            if not topics:
                topics = yaml.safe_load(scan.last_metadata(METADATA_NAME).get("topics", "")) \
                    or {}
                if not topics:
                    raise RecordingError(path, "is not a crane_dynamics run (no "
                                         f"'{METADATA_NAME}' metadata before the messages)")
            role = _role(topics, msg.topic)
            if role is None:
                continue
            cls = classes.get(msg.type_name)
            if cls is None:
                cls = classes[msg.type_name] = ros.message_class(msg.type_name)
            decoded = deserialize_message(msg.data, cls)
            if role == "state":
                if msg.type_name != state_type:
                    continue
                vectors.append(np.frombuffer(decoded.data, dtype=np.float64))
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
            elif role == "events":
                events.append((msg.log_time_ns, yaml.safe_load(decoded.data) or {}))
    finally:
        if bar is not None:
            bar.close()
    layout_text = scan.last_metadata(METADATA_NAME).get("state_layout", "")
    if not layout_text:
        raise RecordingError(path, "has no recorded states (no state layout in its metadata)")
    layout = StateLayout.from_yaml(layout_text)
    matrix = np.vstack(vectors) if vectors else np.zeros((0, layout.width))
    if matrix.shape[1] != layout.width:
        raise RecordingError(path, f"state vectors have {matrix.shape[1]} values, the layout "
                             f"{layout.width}")
    inputs = {k: (np.asarray(ts, dtype=np.int64), np.asarray(vs, dtype=np.float64))
              for k, (ts, vs) in inputs_raw.items()}
    return Run(scan, layout, np.asarray(stamps, dtype=np.int64), matrix, inputs, events)


def _role(topics: dict[str, str], topic: str) -> str | None:
    for role in ("state", "command", "applied", "events"):
        if topics.get(role) == topic:
            return role
    return None
