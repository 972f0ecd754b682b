"""The block's drifted pose as the step's stages pass it (:data:`Pose`), and the rope there,
compiled: what the rigid and the elastic rope's position stages share."""

from __future__ import annotations

from collections import namedtuple

import numba

from crane_dynamics.model.compiled import evaluate_rope_views
from crane_dynamics.model.jit_cache import KERNEL_OPTIONS
from crane_dynamics.model.layout import DRIVE_BRIDGE, DRIVE_DRUM_ANGLE, DRIVE_TROLLEY, take

# A drifted pose: the half-kicked velocity (3,, m/s, of the centre of mass) and angular momentum
# (3,, N m s, world), and where they take the block in the step: its centre of mass (3,, m),
# the spin (3,, rad: the rotation vector of the step), the centroid's offset from the centre of
# mass (3,, m, world), the centroid (3,, m), the orientation (4,, x y z w) and its rotation
# matrix (3, 3).
Pose = namedtuple(
    "Pose",
    ["velocity", "momentum", "com", "spin", "offset", "centroid", "orientation", "rotation"],
)


@numba.njit(inline="always", **KERNEL_OPTIONS)
def pose_views(work, at):
    """A :data:`Pose` cut from ``work`` at ``at``, and the offset after it."""
    velocity, at = take(work, at, (3,))
    momentum, at = take(work, at, (3,))
    com, at = take(work, at, (3,))
    spin, at = take(work, at, (3,))
    offset, at = take(work, at, (3,))
    centroid, at = take(work, at, (3,))
    orientation, at = take(work, at, (4,))
    rotation, at = take(work, at, (3, 3))
    return Pose(velocity, momentum, com, spin, offset, centroid, orientation, rotation), at


POSE_SIZE = 6 * 3 + 4 + 9  # the floats pose_views takes


@numba.njit(inline="always", **KERNEL_OPTIONS)
def rope_at(model, pose, drive, beta, rope, rope_work):
    """The rope at ``pose`` with the drive's drum angle and trolley pose (``drive``,
    layout.DRIVE_*), its tangents solved from ``beta`` (2, n) into ``rope``; returns the
    tangent status and the span it failed on."""
    return evaluate_rope_views(
        model,
        pose.rotation,
        pose.centroid,
        drive[DRIVE_DRUM_ANGLE],
        drive[DRIVE_BRIDGE],
        drive[DRIVE_TROLLEY],
        beta,
        pose.com,
        False,
        rope,
        rope_work,
    )
