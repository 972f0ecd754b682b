"""The hook block and its load as one rigid body: mass, centre of mass, inertia, rotations.

The paper's Eq. 5-6 move the load with the centroid's acceleration only; we treat block and load
as one rigid body (the load is rigidly mounted), so the force and moment equations are exact for
that body (docs/model.md). Positions of the body are tracked at its centre of mass; the hook
position reported is the block's centroid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.spatial.transform import Rotation

from crane_dynamics.model.jit_cache import KERNEL_OPTIONS
from crane_dynamics.model.config import Crane


@dataclass(frozen=True)
class RigidBody:
    """Mass (kg), centre of mass in the block frame (m, from the centroid), inertia about it."""

    mass: float
    centre_of_mass: np.ndarray  # (3,) block frame
    inertia: np.ndarray  # (3, 3) about the centre of mass, block axes (kg m^2)
    inertia_inverse: np.ndarray  # (3, 3)

    @classmethod
    def from_crane(cls, crane: Crane) -> "RigidBody":
        block_mass, load_mass = crane.block.mass, crane.load.mass
        mount = np.array(crane.load.mount_point, dtype=float)
        mass = block_mass + load_mass
        com = load_mass * mount / mass
        inertia = np.array(crane.block.inertia, dtype=float)
        inertia = (
            inertia + _point_inertia(block_mass, -com) + _point_inertia(load_mass, mount - com)
        )
        return cls(
            mass=mass, centre_of_mass=com, inertia=inertia, inertia_inverse=np.linalg.inv(inertia)
        )

    def world_inertia(self, rotation: np.ndarray) -> np.ndarray:
        """(3, 3) inertia about the centre of mass in world axes."""
        return rotation @ self.inertia @ rotation.T

    def world_inertia_inverse(self, rotation: np.ndarray) -> np.ndarray:
        return rotation @ self.inertia_inverse @ rotation.T

    def centroid(self, com_position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """The block centroid (m, world) for a centre of mass at ``com_position``."""
        return com_position - rotation @ self.centre_of_mass

    def com(self, centroid: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        return centroid + rotation @ self.centre_of_mass


def _point_inertia(mass: float, offset: np.ndarray) -> np.ndarray:
    return mass * ((offset @ offset) * np.eye(3) - np.outer(offset, offset))


# The quaternion operations run several times per step inside the compiled kernel; they are
# written on scalars so that numba compiles them without temporaries, and they run unchanged as
# plain Python with the JIT disabled. test_body checks them against scipy.


@numba.njit(**KERNEL_OPTIONS)
def rotate(quaternion: np.ndarray, rotation_vector: np.ndarray) -> np.ndarray:
    """The unit quaternion (x, y, z, w) after a world-frame rotation by ``rotation_vector``.

    Exact: the increment is the exponential map, so the result stays a unit quaternion.
    """
    return rotate_into(quaternion, rotation_vector, np.empty(4))


@numba.njit(**KERNEL_OPTIONS)
def rotate_into(quaternion: np.ndarray, rotation_vector: np.ndarray, out: np.ndarray) -> np.ndarray:
    """:func:`rotate` into ``out`` (4,), which it returns (the step's buffers: no
    allocation). ``out`` may be ``quaternion`` itself."""
    rx, ry, rz = rotation_vector[0], rotation_vector[1], rotation_vector[2]
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    half = 0.5 * angle
    # sin(x)/x with its series near 0, so tiny rotations are exact to rounding.
    scale = 0.5 - angle * angle / 48.0 if angle < 1e-4 else math.sin(half) / angle
    dx, dy, dz = scale * rx, scale * ry, scale * rz
    dw = math.cos(half)
    x, y, z, w = quaternion[0], quaternion[1], quaternion[2], quaternion[3]
    q = out
    q[0] = dw * x + dx * w + dy * z - dz * y
    q[1] = dw * y - dx * z + dy * w + dz * x
    q[2] = dw * z + dx * y - dy * x + dz * w
    q[3] = dw * w - dx * x - dy * y - dz * z
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] /= norm
    return q


@numba.njit(**KERNEL_OPTIONS)
def matrix(quaternion: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of a unit quaternion (x, y, z, w)."""
    return matrix_into(quaternion, np.empty((3, 3)))


@numba.njit(**KERNEL_OPTIONS)
def matrix_into(quaternion: np.ndarray, out: np.ndarray) -> np.ndarray:
    """:func:`matrix` into ``out`` (3, 3), which it returns."""
    x, y, z, w = quaternion[0], quaternion[1], quaternion[2], quaternion[3]
    r = out
    r[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    r[0, 1] = 2.0 * (x * y - z * w)
    r[0, 2] = 2.0 * (x * z + y * w)
    r[1, 0] = 2.0 * (x * y + z * w)
    r[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    r[1, 2] = 2.0 * (y * z - x * w)
    r[2, 0] = 2.0 * (x * z - y * w)
    r[2, 1] = 2.0 * (y * z + x * w)
    r[2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return r


@numba.njit(**KERNEL_OPTIONS)
def turn_between(q_new: np.ndarray, q_old: np.ndarray) -> tuple[float, float, float]:
    """The world-frame rotation vector taking orientation q_old to q_new (quaternions x, y,
    z, w): twice the vector part of q_new conj(q_old), exact to third order in the angle, as
    much as a predictor or a last Newton step's nanoradian turn needs."""
    # q_rel = q_new * conj(q_old), quaternions (x, y, z, w).
    x1, y1, z1, w1 = q_new[0], q_new[1], q_new[2], q_new[3]
    x2, y2, z2, w2 = -q_old[0], -q_old[1], -q_old[2], q_old[3]
    x = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
    y = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
    z = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
    w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    sign = 2.0 if w >= 0.0 else -2.0
    return sign * x, sign * y, sign * z


def rotation_vector(quaternion: np.ndarray) -> np.ndarray:
    """The rotation vector (rad) of a unit quaternion (x, y, z, w)."""
    return Rotation.from_quat(quaternion).as_rotvec()
