"""A run as pandas DataFrames, by state field and by topic, with named columns and units; and
as Parquet.

Columns are named ``<field>`` for a scalar, ``<field>.<part>`` for an array's element: ``x``,
``y``, ``z`` (and ``w`` for a quaternion) for a vector, the span name for a per-span field
(``span_tensions.left-1``), the pulley id for a per-pulley one (``pulley_speeds.6``), the drum
end for a per-end one (``wound_length.left``), both for an array of vectors
(``span_starts.left-1.x``). Each DataFrame's ``attrs["units"]`` maps every column to its SI
unit (``""`` for a dimensionless one: a quaternion's components, the brake's 0/1). The first
columns are ``stamp_ns`` (the log time, int64 ns) and ``time`` (s since the first state).

Parquet files keep the units in each column's field metadata (key ``unit``) and the run's
names in the file's (``crane_dynamics``); :func:`read_parquet` gives the DataFrame back with
its ``attrs``.

pandas and pyarrow are imported when a table is asked for, not with the reader.
"""

from __future__ import annotations

import contextlib
import json
import os
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from crane_dynamics.errors import RecordingError
from crane_dynamics.model.state import CraneState

if TYPE_CHECKING:
    import pandas as pd

    from crane_dynamics.recording.reader import Run

# The SI unit of every CraneState field (model/state.py's docstring); "" dimensionless.
FIELD_UNITS: dict[str, str] = {
    "t": "s",
    "hook_position": "m",
    "hook_orientation": "",
    "hook_velocity": "m/s",
    "hook_angular_velocity": "rad/s",
    "static_position": "m",
    "static_orientation": "",
    "drum_angle": "rad",
    "drum_speed": "rad/s",
    "drum_entry_points": "m",
    "drum_entry_angles": "rad",
    "wound_length": "m",
    "span_tensions": "N",
    "span_starts": "m",
    "span_ends": "m",
    "span_lengths": "m",
    "pulley_angles": "rad",
    "pulley_speeds": "rad/s",
    "pulley_tight_angles": "rad",
    "pulley_slack_angles": "rad",
    "kinetic_energy": "J",
    "potential_energy": "J",
    "drum_work": "J",
    "friction_loss": "J",
    "rope_length_error": "m",
    "hoist_height": "m",
    "trolley_position": "m",
    "trolley_speed": "m/s",
    "bridge_angle": "rad",
    "bridge_speed": "rad/s",
    "travel_work": "J",
    "hook_position_trolley": "m",
    "brake_engaged": "",
    "rope_stretch": "m",
    "elastic_energy": "J",
}
assert set(FIELD_UNITS) == {f.name for f in fields(CraneState)}, "a CraneState field has no unit"

TIME_COLUMNS = {"stamp_ns": "ns", "time": "s"}
_XYZ = ("x", "y", "z")
_XYZW = ("x", "y", "z", "w")


def _parts(name: str, run: Run, length: int) -> tuple[str, ...]:
    """The labels of a field's first axis of ``length`` elements."""
    if name.startswith("span_") and len(run.span_names) == length:
        return run.span_names
    if name.startswith("pulley_") and len(run.pulley_ids) == length:
        return run.pulley_ids
    if (name.startswith("drum_entry") or name == "wound_length") and len(run.drum_ends) == length:
        return run.drum_ends
    if length == 3:
        return _XYZ
    if length == 4:
        return _XYZW
    return tuple(str(i) for i in range(length))


def field_columns(run: Run, name: str) -> tuple[list[str], np.ndarray]:
    """One state field's column names and its ``(n, columns)`` values."""
    values = np.asarray(run.fields[name], dtype=np.float64)
    n = values.shape[0]
    if values.ndim == 1:
        return [name], values.reshape(n, 1)
    first = _parts(name, run, values.shape[1])
    if values.ndim == 2:
        return [f"{name}.{p}" for p in first], values
    inner = _XYZ if values.shape[2] == 3 else tuple(str(i) for i in range(values.shape[2]))
    return [f"{name}.{a}.{b}" for a in first for b in inner], values.reshape(n, -1)


def _frame(columns: dict[str, np.ndarray], units: dict[str, str]) -> pd.DataFrame:
    import pandas as pd

    frame = pd.DataFrame(columns, copy=False)
    frame.attrs["units"] = units
    return frame


def state_frame(run: Run, names: tuple[str, ...] | None = None) -> pd.DataFrame:
    """Every recorded state, one row each: ``stamp_ns``, ``time`` and the fields' columns
    (all CraneState fields, or ``names``)."""
    columns: dict[str, np.ndarray] = {"stamp_ns": run.stamp_ns, "time": run.time}
    units = dict(TIME_COLUMNS)
    for name in names or tuple(run.fields):
        if name not in FIELD_UNITS:
            raise KeyError(f"{name!r} is not a CraneState field")
        labels, values = field_columns(run, name)
        for i, label in enumerate(labels):
            columns[label] = values[:, i]
            units[label] = FIELD_UNITS[name]
    return _frame(columns, units)


# Units of the node's topics' values, by topic role and slot.
_TOPIC_UNITS = {
    "pose.position": "m",
    "pose.orientation": "",
    "twist.linear": "m/s",
    "twist.angular": "rad/s",
    "pose.pose.position": "m",
    "pose.pose.orientation": "",
    "twist.twist.linear": "m/s",
    "twist.twist.angular": "rad/s",
}
_JOINT_UNITS = {"position": "rad", "velocity": "rad/s", "effort": "N m"}
_LINEAR_JOINTS = {"trolley": ("m", "m/s", "N"), "hoist": ("m", "m/s", "N")}


def topic_frame(run: Run, topic: str) -> pd.DataFrame:
    """The messages of one recorded topic (``hook_pose``, ``joint_states``, ``rope_tensions``,
    ``hook_twist``, ``static_pose``, ``hook_odom``, ``/tf``, the applied inputs, ...; the
    node's name or the recorded one), one row each, decoded in bulk: ``stamp_ns`` (log time),
    ``time`` (s since the first state) and every number of the message by its field path
    (``pose.position.x``; a JointState's ``position.<joint>``; rope_tensions' ``data.<span>``;
    NaN where a message of another shape lacks the value) and ``header_stamp_ns``.
    RecordingError for a topic the file does not have, or of a type without a fixed layout."""
    from crane_dynamics.interface.fixed_cdr import LayoutMismatch
    from crane_dynamics.interface.format import resolve_topic
    from crane_dynamics.recording.channels import decode_channel, read_channels
    from crane_dynamics.recording.reader import decoder

    meta = run.meta
    name = topic
    if topic not in run.scan.topics:
        name = resolve_topic(topic, meta.get("namespace", ""), meta.get("node_name", "crane_node"))
    if name not in run.scan.topics:
        raise RecordingError(run.path, f"has no topic {topic!r}")
    channel = read_channels(run.path, [name])[name]
    decode = decoder()
    try:
        times, groups = decode_channel(channel, decode)
    except LayoutMismatch as exc:
        raise RecordingError(run.path, f"topic {name}: {exc}") from None
    n = len(channel)
    start = int(run.stamp_ns[0]) if len(run) else (int(times[0]) if times.size else 0)
    columns: dict[str, np.ndarray] = {
        "stamp_ns": times,
        "time": (times - start).astype(np.float64) * 1e-9,
    }
    units = dict(TIME_COLUMNS)

    def put(column: str, unit: str, positions: np.ndarray, values: np.ndarray) -> None:
        if column not in columns:  # NaN where a message of another shape has no such value
            columns[column] = np.full(n, np.nan)
            units[column] = unit
        columns[column][positions] = values

    stamps = np.zeros(n, dtype=np.int64)
    stamped = False
    for size, (positions, records) in groups.items():
        first = decode(channel.groups[size][1][0].tobytes(), channel.type_name)
        joints = list(getattr(first, "name", ()) or ())
        slots = records.dtype.names or ()
        for slot in slots:
            values = records[slot]
            if slot.endswith(".sec") or slot.endswith(".nanosec"):
                continue
            if values.ndim == 1:
                put(slot, "", positions, values)
                continue
            k = values.shape[1]
            if joints and len(joints) == k:
                labels: tuple[str, ...] = tuple(joints)
            elif slot == "data" and len(run.span_names) == k:
                labels = run.span_names
            else:
                labels = _XYZ if k == 3 else _XYZW if k == 4 else tuple(map(str, range(k)))
            for i, label in enumerate(labels):
                put(
                    f"{slot}.{label}",
                    _unit(slot, label, bool(joints), labels is run.span_names),
                    positions,
                    values[:, i],
                )
        stamp = next((x[: -len(".sec")] for x in slots if x.endswith(".sec")), None)
        if stamp is not None:
            sec = records[f"{stamp}.sec"].astype(np.int64)
            stamps[positions] = sec * 1_000_000_000 + records[f"{stamp}.nanosec"]
            stamped = True
    if stamped:
        columns["header_stamp_ns"] = stamps
        units["header_stamp_ns"] = "ns"
    return _frame(columns, units)


def _unit(slot: str, label: str, joint: bool, span: bool) -> str:
    """The unit of a topic's column: a joint's position, velocity or effort (linear for the
    trolley and the hoist), a span's tension, or a geometry field's."""
    if joint:
        kinds = ("position", "velocity", "effort")
        linear = _LINEAR_JOINTS.get(label)
        if linear is not None and slot in kinds:
            return linear[kinds.index(slot)]
        return _JOINT_UNITS.get(slot, "")
    if span:
        return "N"
    return _unit_of_slot(slot)


def _unit_of_slot(slot: str) -> str:
    for suffix, unit in _TOPIC_UNITS.items():
        if slot.endswith(suffix):
            return unit
    if slot.endswith(".translation"):
        return "m"
    return ""


def write_parquet(frame: pd.DataFrame, path: str | Path, run: Run | None = None) -> Path:
    """``frame`` as Parquet (to a temporary name, renamed when complete), its units in each
    column's field metadata and the run's span names, pulley ids and source file in the
    file's; RecordingError naming the path if it cannot be written."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from crane_dynamics.outputs import temporary_sibling

    path = Path(path)
    units = frame.attrs.get("units", {})
    table = pa.Table.from_pandas(frame, preserve_index=False)
    schema = pa.schema(
        [f.with_metadata({"unit": units.get(f.name, "")}) for f in table.schema],
        metadata={
            **(table.schema.metadata or {}),
            b"crane_dynamics": json.dumps(
                {}
                if run is None
                else {
                    "source": str(run.path),
                    "span_names": list(run.span_names),
                    "pulley_ids": list(run.pulley_ids),
                    "drum_ends": list(run.drum_ends),
                }
            ).encode(),
        },
    )
    temp = None
    try:
        temp = temporary_sibling(path)
        pq.write_table(table.cast(schema), temp)
        os.replace(temp, path)
    except OSError as exc:
        if temp is not None:
            with contextlib.suppress(OSError):
                os.unlink(temp)
        raise RecordingError(path, f"cannot write Parquet ({exc.strerror or exc})") from None
    return path


def read_parquet(path: str | Path) -> pd.DataFrame:
    """A DataFrame of :func:`write_parquet`, with ``attrs["units"]`` (and ``attrs["run"]``)."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    frame = table.to_pandas()
    frame.attrs["units"] = {
        f.name: (f.metadata or {}).get(b"unit", b"").decode() for f in table.schema
    }
    raw = (table.schema.metadata or {}).get(b"crane_dynamics")
    frame.attrs["run"] = json.loads(raw) if raw else {}
    return frame
