"""``crane-dynamics repair``: rewrite a recording that was cut short into a complete MCAP file.

A process killed while recording (SIGKILL, power loss) leaves an MCAP file without its summary
and footer, and possibly with a partial last record. Readers that rely on the summary (rosbag2,
rosbags, ``mcap_ros2``, Foxglove's indexed loading) refuse it. :func:`repair` reads every
complete record of such a file in order with the ``mcap`` library's stream reader and writes
them anew with the ``mcap`` library's writer, which produces the complete file: chunks with
their message indexes, the summary (schemas, channels, statistics, chunk, attachment and
metadata indexes, summary offsets) and the footer.

Kept: the header's profile, every schema and channel (ids renumbered, metadata such as
``offered_qos_profiles`` as they were), every message of the complete chunks, attachments and
metadata records. Messages are written in log-time order (ties in the order written) when they
were out of order by less than :data:`REORDER_WINDOW_NS`, as older recordings of the node were;
farther out of order, they keep their place. The ``rosbag2`` metadata record is written once,
updated to what the repaired file holds (message counts per topic, start, duration, file name),
with topics that were registered after the recording began added from their channels. What
was lost is the partial tail: the chunk being written at the kill.

The input is never modified; the output is written next to it under a temporary name and
renamed when complete. Errors raise :class:`~crane_dynamics.recording.errors.RecordingError`
naming the file.
"""

from __future__ import annotations

import heapq
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from crane_dynamics.recording.errors import RecordingError
from crane_dynamics.recording.reader import CountingFile

ROSBAG2_METADATA = "rosbag2"
# Messages less than this much log time out of order are written sorted (older recordings of
# the node had commands and markers a tick out of order).
REORDER_WINDOW_NS = 2_000_000_000
REPAIRED_SUFFIX = ".repaired.mcap"


@dataclass
class RepairReport:
    """What :func:`repair` did."""

    source: Path
    output: Path | None
    already_complete: bool = False
    messages: int = 0
    channels: int = 0
    attachments: int = 0
    metadata: int = 0
    start_ns: int | None = None
    end_ns: int | None = None
    lost_tail: str | None = None
    bytes_read: int = 0
    skipped_messages: int = 0
    counts: dict[str, int] = field(default_factory=dict)

    def lines(self) -> list[str]:
        """The report for the command line."""
        if self.already_complete:
            return [f"{self.source}: complete (summary and footer present); nothing to repair"]
        span = ((self.end_ns or 0) - (self.start_ns or 0)) * 1e-9
        out = [
            (
                f"repaired {self.source} -> {self.output}: {self.messages} messages on "
                f"{self.channels} topics over {span:.2f} s, {self.attachments} attachment(s), "
                f"{self.metadata} metadata record(s)"
            )
        ]
        size = self.source.stat().st_size if self.source.exists() else 0
        lost = size - self.bytes_read
        if self.lost_tail is not None and lost > 0:
            out.append(f"lost: the last {lost} bytes, an unfinished record ({self.lost_tail})")
        elif self.lost_tail is not None:
            out.append("nothing lost: the file ended after a complete record")
        if self.skipped_messages:
            out.append(f"skipped {self.skipped_messages} message(s) of unknown channels")
        return out


def default_output(source: str | Path) -> Path:
    """``RUN.mcap`` -> ``RUN.repaired.mcap`` beside it."""
    path = Path(source)
    return path.with_name(path.name.removesuffix(".mcap") + REPAIRED_SUFFIX)


def is_complete(path: Path) -> bool:
    """True if the file has a readable summary and footer."""
    try:
        with open(path, "rb") as raw:
            return make_reader(raw).get_summary() is not None
    except (McapError, OSError, ValueError, EOFError):
        return False
    except Exception:  # noqa: BLE001 - the mcap reader's other errors on a cut file
        return False


def repair(source: str | Path, output: str | Path | None = None) -> RepairReport:
    """Rewrite ``source`` (a cut MCAP file) into ``output`` (default :func:`default_output`).

    A file that is already complete is left alone (the report says so; nothing is written).
    Raises RecordingError if ``source`` cannot be read or is not MCAP, or if ``output`` exists
    or is ``source``.
    """
    source = Path(source)
    target = Path(output) if output is not None else default_output(source)
    if not source.exists():
        raise RecordingError(source, "no such file")
    if not source.is_file():
        raise RecordingError(source, "is not a file")
    if target.exists() and target.resolve() == source.resolve():
        raise RecordingError(target, "is the file to repair: give another output")
    if is_complete(source):
        return RepairReport(source, None, already_complete=True)
    if target.exists():
        raise RecordingError(target, "exists: remove it or give another output")
    partial = target.with_name(target.name + ".part")
    try:
        raw = open(source, "rb")  # noqa: SIM115 - closed below
    except OSError as exc:
        raise RecordingError(source, f"cannot be read ({exc.strerror or exc})") from None
    try:
        with raw, open(partial, "wb") as out:
            report = _rewrite(source, CountingFile(raw), out)
            out.flush()
            os.fsync(out.fileno())
        report.output = target
        os.replace(partial, target)
    except OSError as exc:
        partial.unlink(missing_ok=True)
        raise RecordingError(target, f"cannot be written ({exc.strerror or exc})") from None
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    return report


def _rewrite(source: Path, stream: CountingFile, out: BinaryIO) -> RepairReport:
    report = RepairReport(source, None)
    reader = StreamReader(stream, validate_crcs=True)  # type: ignore[arg-type]
    records = reader.records
    try:
        header = next(records)
    except Exception as exc:  # noqa: BLE001 - anything the reader raises on the first bytes
        raise RecordingError(source, f"is not an MCAP file ({exc})") from None
    if not isinstance(header, Header):
        raise RecordingError(source, "is not an MCAP file (no header record)")
    writer = McapWriter(out, compression=CompressionType.ZSTD)
    writer.start(profile=header.profile, library=header.library)
    schemas: dict[int, int] = {}  # old schema id -> new
    schema_names: dict[int, str] = {}  # new schema id -> type name
    channels: dict[int, Channel] = {}  # old channel id -> the old record
    new_channel: dict[int, int] = {}  # old channel id -> new
    rosbag2: dict[str, str] | None = None
    # Messages wait here until one REORDER_WINDOW_NS later has been read, then go out sorted.
    held: list[tuple[int, int, int, Message]] = []
    arrivals = 0
    newest: int | None = None
    while True:
        try:
            record = next(records)
        except StopIteration:
            break
        except Exception as exc:  # noqa: BLE001 - the cut: a partial or corrupt record
            report.lost_tail = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
            break
        if isinstance(record, Message):
            channel_id = new_channel.get(record.channel_id)
            if channel_id is None:
                report.skipped_messages += 1
                continue
            heapq.heappush(held, (record.log_time, arrivals, channel_id, record))
            arrivals += 1
            newest = record.log_time if newest is None else max(newest, record.log_time)
            while held[0][0] <= newest - REORDER_WINDOW_NS:
                _write_message(writer, report, channels, *heapq.heappop(held))
        elif isinstance(record, Schema):
            if record.id not in schemas:
                schemas[record.id] = writer.register_schema(
                    record.name, record.encoding, record.data
                )
                schema_names[schemas[record.id]] = record.name
        elif isinstance(record, Channel):
            if record.id not in new_channel:
                new_channel[record.id] = writer.register_channel(
                    topic=record.topic,
                    message_encoding=record.message_encoding,
                    schema_id=schemas.get(record.schema_id, 0),
                    metadata=dict(record.metadata),
                )
                channels[record.id] = record
        elif isinstance(record, Attachment):
            writer.add_attachment(
                create_time=record.create_time,
                log_time=record.log_time,
                name=record.name,
                media_type=record.media_type,
                data=record.data,
            )
            report.attachments += 1
        elif isinstance(record, Metadata):
            if record.name == ROSBAG2_METADATA:
                rosbag2 = dict(record.metadata)  # the last one holds the most
            else:
                writer.add_metadata(record.name, dict(record.metadata))
                report.metadata += 1
        elif isinstance(record, Footer):
            break  # a footer without a readable summary: everything before it is kept
    while held:
        _write_message(writer, report, channels, *heapq.heappop(held))
    report.bytes_read = stream.count
    report.channels = len({c.topic for c in channels.values()})
    if rosbag2 is not None:
        old_schema_names = {old: schema_names.get(new, "") for old, new in schemas.items()}
        writer.add_metadata(
            ROSBAG2_METADATA,
            _updated_rosbag2(rosbag2, report, channels, old_schema_names, Path(out.name).name),
        )
        report.metadata += 1
    writer.finish()
    return report


def _write_message(
    writer: McapWriter,
    report: RepairReport,
    channels: dict[int, Channel],
    log_time: int,
    _arrival: int,
    channel_id: int,
    record: Message,
) -> None:
    writer.add_message(
        channel_id=channel_id,
        log_time=log_time,
        data=record.data,
        publish_time=record.publish_time,
        sequence=record.sequence,
    )
    report.messages += 1
    topic = channels[record.channel_id].topic
    report.counts[topic] = report.counts.get(topic, 0) + 1
    report.start_ns = log_time if report.start_ns is None else min(report.start_ns, log_time)
    report.end_ns = log_time if report.end_ns is None else max(report.end_ns, log_time)


def _updated_rosbag2(
    metadata: dict[str, str],
    report: RepairReport,
    channels: dict[int, Channel],
    schema_names: dict[int, str],
    file_name: str,
) -> dict[str, str]:
    """The ``rosbag2`` record's ``serialized_metadata`` updated to the repaired contents."""
    try:
        bag: Any = yaml.safe_load(metadata.get("serialized_metadata", "")) or {}
    except yaml.YAMLError:
        bag = {}
    if not isinstance(bag, dict):
        bag = {}
    known = {
        entry.get("topic_metadata", {}).get("name"): entry
        for entry in bag.get("topics_with_message_count", []) or []
        if isinstance(entry, dict)
    }
    topics = []
    for channel in channels.values():
        entry = known.get(channel.topic)
        if entry is None:
            try:
                qos = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "")) or []
            except yaml.YAMLError:
                qos = []
            entry = {
                "topic_metadata": {
                    "name": channel.topic,
                    "type": schema_names.get(channel.schema_id, ""),
                    "serialization_format": channel.message_encoding,
                    "offered_qos_profiles": qos,
                    "type_description_hash": channel.metadata.get("topic_type_hash", ""),
                }
            }
        topics.append({**entry, "message_count": report.counts.get(channel.topic, 0)})
    start = report.start_ns or 0
    duration = (report.end_ns - start) if report.end_ns is not None else 0
    output_name = file_name.removesuffix(".part")
    bag.update(
        {
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": report.messages,
            "topics_with_message_count": topics,
            "relative_file_paths": [output_name],
            "files": [
                {
                    "path": output_name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": report.messages,
                }
            ],
        }
    )
    custom = dict(bag.get("custom_data") or {})
    custom["repaired_from"] = report.source.name
    bag["custom_data"] = custom
    return {"serialized_metadata": yaml.safe_dump(bag, default_flow_style=False, sort_keys=False)}
