"""The state as a flat table: documented column names and one row per CraneState.

Columns (SI units; spans and pulleys in reeving order, named as in the crane config):

- ``t`` (s), ``hoist_height`` (m, centroid rise since the start)
- ``hook_x, hook_y, hook_z`` (m), ``hook_qx, hook_qy, hook_qz, hook_qw`` (orientation)
- ``hook_vx, hook_vy, hook_vz`` (m/s), ``hook_wx, hook_wy, hook_wz`` (rad/s)
- ``static_x, static_y, static_z`` (m): equilibrium at the same drum angle
- ``drum_angle`` (rad), ``drum_speed`` (rad/s)
- ``entry_angle_<end>`` (rad): orientation angle of each rope entry on the drum
- ``tension_<span>`` (N), one per span, e.g. ``tension_left-1``
- ``speed_pulley_<id>`` (rad/s), ``angle_pulley_<id>`` (rad), one per pulley
- ``tight_angle_pulley_<id>``, ``slack_angle_pulley_<id>`` (rad)
- ``kinetic_energy, potential_energy, drum_work, friction_loss`` (J)
- ``rope_length_error`` (m)
- ``trolley_position`` (m), ``trolley_speed`` (m/s), ``bridge_angle`` (rad), ``bridge_speed``
  (rad/s), ``hook_x_trolley, hook_y_trolley, hook_z_trolley`` (m: the centroid in the trolley
  frame), ``travel_work`` (J), ``brake_engaged`` (0 or 1), ``rope_stretch`` (m: the elastic
  rope's, 0 for an inextensible one)
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from crane_dynamics.model.config import Crane
from crane_dynamics.model.state import CraneState


def columns(crane: Crane) -> list[str]:
    """The column names for this crane, in row order."""
    names = [
        "t",
        "hoist_height",
        "hook_x",
        "hook_y",
        "hook_z",
        "hook_qx",
        "hook_qy",
        "hook_qz",
        "hook_qw",
        "hook_vx",
        "hook_vy",
        "hook_vz",
        "hook_wx",
        "hook_wy",
        "hook_wz",
        "static_x",
        "static_y",
        "static_z",
        "drum_angle",
        "drum_speed",
    ]
    names += [f"entry_angle_{end.id}" for end in crane.drum.ends]
    names += [f"tension_{span}" for span in crane.span_names]
    for prefix in ("speed", "angle", "tight_angle", "slack_angle"):
        names += [f"{prefix}_pulley_{pid}" for pid in crane.pulley_ids]
    names += [
        "kinetic_energy",
        "potential_energy",
        "drum_work",
        "friction_loss",
        "rope_length_error",
    ]
    names += [
        "trolley_position",
        "trolley_speed",
        "bridge_angle",
        "bridge_speed",
        "hook_x_trolley",
        "hook_y_trolley",
        "hook_z_trolley",
        "travel_work",
        "brake_engaged",
        "rope_stretch",
    ]
    return names


# The CraneState fields of a row, in column order (scalars and arrays, flattened).
ROW_FIELDS = (
    "t",
    "hoist_height",
    "hook_position",
    "hook_orientation",
    "hook_velocity",
    "hook_angular_velocity",
    "static_position",
    "drum_angle",
    "drum_speed",
    "drum_entry_angles",
    "span_tensions",
    "pulley_speeds",
    "pulley_angles",
    "pulley_tight_angles",
    "pulley_slack_angles",
    "kinetic_energy",
    "potential_energy",
    "drum_work",
    "friction_loss",
    "rope_length_error",
    "trolley_position",
    "trolley_speed",
    "bridge_angle",
    "bridge_speed",
    "hook_position_trolley",
    "travel_work",
    "brake_engaged",
    "rope_stretch",
)


def row(state: CraneState) -> np.ndarray:
    """One row of floats in :func:`columns` order."""
    return np.concatenate(
        [np.ravel(np.asarray(getattr(state, name), dtype=np.float64)) for name in ROW_FIELDS]
    )


def matrix(fields: Mapping[str, np.ndarray]) -> np.ndarray:
    """The rows of many states at once, from per-field arrays of shape (n, *field shape)
    (as :meth:`crane_dynamics.recording.reader.Run.fields` holds them)."""
    n = len(fields["t"])
    return np.hstack(
        [np.asarray(fields[name], dtype=np.float64).reshape(n, -1) for name in ROW_FIELDS]
    )
