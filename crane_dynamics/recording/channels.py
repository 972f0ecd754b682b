"""Whole channels of a finished run file, read through its chunk index into arrays.

A finished MCAP file ends with a summary: the chunk index (where each chunk is, which channels
it holds and where their message indexes are). :func:`read_channels` reads only the chunks
holding the wanted channels; each chunk is decompressed and its CRC checked once (by the mcap
library), and the messages of a channel are located by the chunk's message index and cut out of
the decompressed records with numpy, all at once: no per-message Python. The opcode, channel
id and log time of every located record are checked against the index, vectorised.

:func:`decode_channel` then turns a channel of fixed-layout messages
(:mod:`crane_dynamics.interface.fixed_cdr`) into a record array in one step, validating every
constant byte of every message; its layout is taken from the channel's first message as
rosbags decodes it. A channel whose messages differ in shape (or of a type without a fixed
layout) raises :class:`~crane_dynamics.interface.fixed_cdr.LayoutMismatch`: the caller decodes
it message by message instead.

MCAP's own records are read by the mcap library (summary, chunk, decompression, CRC). Only the
message index and the message records' fixed headers (the MCAP specification's layouts:
opcode, length, channel id, sequence, log and publish time) are read here as arrays, which is
what makes a million messages a second possible in Python.
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.opcode import Opcode

from crane_dynamics.interface import fixed_cdr as fc

_MESSAGE_OPCODE = int(Opcode.MESSAGE)
_MESSAGE_INDEX_OPCODE = int(Opcode.MESSAGE_INDEX)
_RECORD_HEAD = 1 + 8  # opcode, length
_MESSAGE_HEAD = _RECORD_HEAD + 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time


class ChunkIndexError(ValueError):
    """The chunk index or a message index does not describe the file."""


@dataclass
class ChannelData:
    """One channel's messages in file order: log times and the CDR bytes, grouped by length."""

    topic: str
    type_name: str
    log_time_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    # length -> (positions in the channel's order, (k, length) uint8 matrix)
    groups: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.log_time_ns.size)

    def messages(self) -> list[bytes]:
        """Every message's bytes, in order (for the message-by-message decoders)."""
        out: list[bytes] = [b""] * len(self)
        for positions, matrix in self.groups.values():
            for position, row in zip(positions.tolist(), matrix, strict=True):
                out[position] = row.tobytes()
        return out


def _gather(buffer: np.ndarray, starts: np.ndarray, width: int) -> np.ndarray:
    """``(len(starts), width)`` bytes of ``buffer`` from each start (a copy)."""
    if width <= 16:  # a few bytes a row (record headers): fancy indexing
        return buffer[starts[:, None] + np.arange(width)]
    steps = np.diff(starts)
    if starts.size > 1 and (steps == steps[0]).all() and steps[0] >= width:
        # evenly spaced (a channel written alike every period): one strided copy
        view = np.lib.stride_tricks.as_strided(
            buffer[starts[0] :], shape=(starts.size, width), strides=(int(steps[0]), 1)
        )
        return view.copy()
    data = buffer.data
    return np.frombuffer(
        b"".join([data[a : a + width] for a in starts.tolist()]), dtype=np.uint8
    ).reshape(starts.size, width)


def _unsigned(buffer: np.ndarray, starts: np.ndarray, width: int) -> np.ndarray:
    """Little-endian unsigned integers of ``width`` bytes at each start."""
    raw = np.ascontiguousarray(_gather(buffer, starts, width))
    return raw.view(f"<u{width}").reshape(-1).astype(np.int64)


def read_channels(
    path: str | Path,
    topics: Iterable[str],
    on_chunk: Callable[[], object] | None = None,
) -> dict[str, ChannelData]:
    """The messages of ``topics`` of a finished file, channel by channel (see the module
    docstring). Raises :class:`ChunkIndexError` for a file without a usable chunk index, and the
    mcap library's errors for a damaged chunk."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    wanted = set(topics)
    with open(path, "rb") as handle:
        try:
            summary = make_reader(handle).get_summary()
        except McapError as exc:
            raise ChunkIndexError(f"no summary ({exc})") from None
        if summary is None or not summary.chunk_indexes:
            raise ChunkIndexError("no chunk index")
        channels = {
            cid: channel for cid, channel in summary.channels.items() if channel.topic in wanted
        }
        times: dict[int, list[np.ndarray]] = {cid: [] for cid in channels}
        # per chunk: (message count, {length: (positions in the chunk, (k, length) bytes)})
        pieces: dict[int, list[tuple[int, dict[int, tuple[np.ndarray, np.ndarray]]]]] = {
            cid: [] for cid in channels
        }
        jobs = []
        for chunk_index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            ids = [cid for cid in chunk_index.message_index_offsets if cid in channels]
            if not ids:
                continue
            handle.seek(chunk_index.chunk_start_offset + _RECORD_HEAD)
            # One read of the chunk record and one of its message indexes.
            raw = handle.read(chunk_index.chunk_length - _RECORD_HEAD)
            start = chunk_index.chunk_start_offset + chunk_index.chunk_length
            indexes = handle.read(chunk_index.message_index_length)
            offsets = {cid: chunk_index.message_index_offsets[cid] - start for cid in ids}
            jobs.append((raw, indexes, offsets))
        # Decompression and the CRC release the interpreter lock: two chunks at a time.
        with ThreadPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as pool:
            for cut_chunk in pool.map(_cut_chunk, jobs):
                for cid, (stamps, count, cut) in cut_chunk.items():
                    times[cid].append(stamps)
                    pieces[cid].append((count, cut))
                if on_chunk is not None:
                    on_chunk()
        out: dict[str, ChannelData] = {}
        schemas = summary.schemas
        for cid, channel in channels.items():
            schema = schemas.get(channel.schema_id)
            data = ChannelData(channel.topic, schema.name if schema else "")
            if times[cid]:
                data.log_time_ns = np.concatenate(times[cid])
                data.groups = _grouped(pieces[cid])
            out[channel.topic] = data
        return out


def _cut_chunk(
    job: tuple[bytes, bytes, dict[int, int]],
) -> dict[int, tuple[np.ndarray, int, dict[int, tuple[np.ndarray, np.ndarray]]]]:
    """One chunk's messages of the wanted channels: per channel its log times, its message
    count and ``{length: (positions, (k, length) bytes)}`` (see :func:`read_channels`)."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk
    from mcap.stream_reader import get_chunk_data_stream

    raw, indexes, where = job
    chunk = Chunk.read(ReadDataStream(io.BytesIO(raw)))  # parsed by the library, from memory
    stream, length = get_chunk_data_stream(chunk, validate_crc=True)
    records = np.frombuffer(stream.read(length), dtype=np.uint8)
    out = {}
    for cid, at in where.items():
        stamps, offsets = _message_index(indexes, at, cid)
        if not offsets.size:
            continue
        if offsets.max() + _MESSAGE_HEAD > records.size or offsets.min() < 0:
            raise ChunkIndexError(f"message index of channel {cid} points outside its chunk")
        head = _gather(records, offsets, 1)[:, 0]
        channel_ids = _unsigned(records, offsets + _RECORD_HEAD, 2)
        log_times = _unsigned(records, offsets + _RECORD_HEAD + 6, 8)
        if (
            (head != _MESSAGE_OPCODE).any()
            or (channel_ids != cid).any()
            or (log_times != stamps).any()
        ):
            raise ChunkIndexError(f"message index of channel {cid} does not match its chunk")
        lengths = _unsigned(records, offsets + 1, 8) - (_MESSAGE_HEAD - _RECORD_HEAD)
        if (lengths < 0).any() or (offsets + _MESSAGE_HEAD + lengths > records.size).any():
            raise ChunkIndexError(f"a message of channel {cid} runs past its chunk")
        starts = offsets + _MESSAGE_HEAD
        cut: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        for size in np.unique(lengths).tolist():
            keep = np.flatnonzero(lengths == size)
            cut[int(size)] = (keep, _gather(records, starts[keep], int(size)))
        out[cid] = (stamps, int(starts.size), cut)
    return out


def _message_index(indexes: bytes, at: int, cid: int) -> tuple[np.ndarray, np.ndarray]:
    """(log times, offsets) of a MessageIndex record at ``at`` in ``indexes``."""
    if at < 0 or at + _RECORD_HEAD + 6 > len(indexes) or indexes[at] != _MESSAGE_INDEX_OPCODE:
        raise ChunkIndexError(f"no message index of channel {cid} where the chunk index says")
    head = np.frombuffer(indexes, dtype=np.uint8, count=6, offset=at + _RECORD_HEAD)
    channel = int(head[:2].view("<u2")[0])
    size = int(head[2:6].view("<u4")[0])
    if channel != cid or size % 16 or at + _RECORD_HEAD + 6 + size > len(indexes):
        raise ChunkIndexError(f"message index of channel {cid} is damaged")
    pairs = np.frombuffer(
        indexes, dtype="<u8", count=size // 8, offset=at + _RECORD_HEAD + 6
    ).reshape(-1, 2)
    return pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)


def _grouped(
    pieces: list[tuple[int, dict[int, tuple[np.ndarray, np.ndarray]]]],
) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """The chunks' length groups joined into the channel's, positions in channel order."""
    positions: dict[int, list[np.ndarray]] = {}
    matrices: dict[int, list[np.ndarray]] = {}
    base = 0
    for count, cut in pieces:
        for size, (keep, matrix) in cut.items():
            positions.setdefault(size, []).append(keep + base)
            matrices.setdefault(size, []).append(matrix)
        base += count
    return {
        size: (np.concatenate(positions[size]), np.concatenate(matrices[size]))
        for size in positions
    }


def layout_like(type_name: str, msg: Any) -> fc.FixedLayout:
    """The fixed layout of messages shaped like ``msg`` (a decoded message: rosbags' or
    rclpy's), for the types the package records; LayoutMismatch for any other."""
    if type_name == "std_msgs/msg/Float64":
        return fc.float64()
    if type_name == "std_msgs/msg/Float64MultiArray":
        dims = [(d.label, int(d.size), int(d.stride)) for d in msg.layout.dim]
        return fc.float64_multi_array(dims, len(msg.data), int(msg.layout.data_offset))
    if type_name == "sensor_msgs/msg/JointState":
        names = list(msg.name)
        counts = [len(msg.position), len(msg.velocity), len(msg.effort)]
        if any(c not in (0, len(names)) for c in counts):
            raise fc.LayoutMismatch(0, "a JointState whose arrays are not one value per joint")
        positions, velocities, efforts = (c > 0 for c in counts)
        return fc.joint_state(names, positions, velocities, efforts, msg.header.frame_id)
    if type_name == "geometry_msgs/msg/PoseStamped":
        return fc.pose_stamped(msg.header.frame_id)
    if type_name == "geometry_msgs/msg/TwistStamped":
        return fc.twist_stamped(msg.header.frame_id)
    if type_name == "nav_msgs/msg/Odometry":
        return fc.odometry(msg.header.frame_id, msg.child_frame_id)
    if type_name == "tf2_msgs/msg/TFMessage":
        return fc.tf_message([(t.header.frame_id, t.child_frame_id) for t in msg.transforms])
    raise fc.LayoutMismatch(0, f"{type_name} has no fixed layout")


def decode_channel(
    channel: ChannelData, decode: Callable[[bytes, str], Any]
) -> tuple[np.ndarray, dict[int, tuple[np.ndarray, np.ndarray]]]:
    """Each length group of ``channel`` as a record array of its layout:
    ``{length: (positions, records)}``; ``decode(data, type_name)`` decodes the first message
    of a group (rosbags), whose shape gives the layout. LayoutMismatch if a group's messages
    are not all of one shape."""
    out: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for size, (positions, matrix) in channel.groups.items():
        first = decode(matrix[0].tobytes(), channel.type_name)
        layout = layout_like(channel.type_name, first)
        if layout.size != size:
            raise fc.LayoutMismatch(int(positions[0]), f"{size} bytes, its layout {layout.size}")
        out[size] = (positions, layout.decode_matrix(matrix))
    return channel.log_time_ns, out


def column(
    n: int, groups: dict[int, tuple[np.ndarray, np.ndarray]], pick: Callable[[np.ndarray], Any]
) -> np.ndarray:
    """One value per message, ``pick(records)`` of each group put back in channel order."""
    out = np.full(n, np.nan)
    for positions, records in groups.values():
        out[positions] = pick(records)
    return out
