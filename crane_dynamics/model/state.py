"""The crane's state after a step: a frozen, documented record of numpy arrays and floats.

All quantities are SI and in the world frame (REP 103: x forward, y left, z up), except where a
field says otherwise. Orders: spans in reeving order (``Crane.span_names``), pulleys in reeving
order (``Crane.pulley_ids``), drum ends in ``Crane.drum.ends`` order.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class CraneState:
    """The hook block, the drum, every span and every pulley at time ``t``.

    Attributes:
        t: simulation time (s).
        hook_position: (3,) block centroid (m).
        hook_orientation: (4,) unit quaternion (x, y, z, w), block frame to world.
        hook_velocity: (3,) centroid velocity (m/s).
        hook_angular_velocity: (3,) block angular velocity, world axes (rad/s).
        static_position: (3,) centroid at static equilibrium at the same drum angle (m), NaN if
            the equilibrium was not computed.
        static_orientation: (4,) orientation at that equilibrium (x, y, z, w).
        drum_angle: drum rotation from the start, positive hoisting (rad).
        drum_speed: drum angular speed (rad/s).
        drum_entry_points: (n_drum_ends, 3) where the rope leaves the drum (m).
        drum_entry_angles: (n_drum_ends,) orientation angle of each entry on the drum (rad).
        wound_length: (n_drum_ends,) rope wound on since the start, per drum end (m).
        span_tensions: (n_spans,) tension of each free span (N).
        span_starts, span_ends: (n_spans, 3) the span's end points, in reeving order (m).
        span_lengths: (n_spans,) (m).
        pulley_angles: (n_pulleys,) rotation of each pulley relative to its carrier, right-handed
            about its shaft (rad).
        pulley_speeds: (n_pulleys,) angular speed of each pulley relative to its carrier (rad/s).
        pulley_tight_angles, pulley_slack_angles: (n_pulleys,) orientation angles (rad, in
            [0, 2 pi)) of the tangent points on the tight and slack side of each pulley.
        kinetic_energy, potential_energy: of block and load (J), potential from z = 0.
        drum_work: work done on the rope by the drum since the start (J).
        friction_loss: energy dissipated by sheave friction since the start (J).
        rope_length_error: total rope length minus its initial length (m).
        hoist_height: the centroid's rise since the start (m).
    """

    t: float
    hook_position: np.ndarray
    hook_orientation: np.ndarray
    hook_velocity: np.ndarray
    hook_angular_velocity: np.ndarray
    static_position: np.ndarray
    static_orientation: np.ndarray
    drum_angle: float
    drum_speed: float
    drum_entry_points: np.ndarray
    drum_entry_angles: np.ndarray
    wound_length: np.ndarray
    span_tensions: np.ndarray
    span_starts: np.ndarray
    span_ends: np.ndarray
    span_lengths: np.ndarray
    pulley_angles: np.ndarray
    pulley_speeds: np.ndarray
    pulley_tight_angles: np.ndarray
    pulley_slack_angles: np.ndarray
    kinetic_energy: float
    potential_energy: float
    drum_work: float
    friction_loss: float
    rope_length_error: float
    hoist_height: float

    def as_dict(self) -> dict[str, float | np.ndarray]:
        """The fields by name (arrays are not copied)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def is_finite(self) -> bool:
        """True if no field holds NaN or inf (the static pose may be NaN if not computed)."""
        values = [np.ravel(getattr(self, name)) for name in _CHECKED_FIELDS]
        return bool(np.isfinite(np.concatenate(values)).all())


_CHECKED_FIELDS = tuple(f.name for f in fields(CraneState)
                        if f.name not in ("static_position", "static_orientation"))
