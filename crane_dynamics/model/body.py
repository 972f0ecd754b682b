"""The hook block and its load as one rigid body: mass, centre of mass, inertia, rotations.

The paper's Eq. 5-6 move the load with the centroid's acceleration only; we treat block and load
as one rigid body (the load is rigidly mounted), so the force and moment equations are exact for
that body (docs/model.md). Positions of the body are tracked at its centre of mass; the hook
position reported is the block's centroid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from crane_dynamics.model.config import Crane


@dataclass(frozen=True)
class RigidBody:
    """Mass (kg), centre of mass in the block frame (m, from the centroid), inertia about it."""

    mass: float
    centre_of_mass: np.ndarray      # (3,) block frame
    inertia: np.ndarray             # (3, 3) about the centre of mass, block axes (kg m^2)
    inertia_inverse: np.ndarray     # (3, 3)

    @classmethod
    def from_crane(cls, crane: Crane) -> "RigidBody":
        block_mass, load_mass = crane.block.mass, crane.load.mass
        mount = np.array(crane.load.mount_point, dtype=float)
        mass = block_mass + load_mass
        com = load_mass * mount / mass
        inertia = np.array(crane.block.inertia, dtype=float)
        inertia = inertia + _point_inertia(block_mass, -com) + _point_inertia(load_mass,
                                                                               mount - com)
        return cls(mass=mass, centre_of_mass=com, inertia=inertia,
                   inertia_inverse=np.linalg.inv(inertia))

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


# The two quaternion operations below run several times per step; scipy's Rotation objects cost
# ~10 us each to build (profiled), so the hot path uses these closed forms. test_body checks them
# against scipy.


def rotate(quaternion: np.ndarray, rotation_vector: np.ndarray) -> np.ndarray:
    """The unit quaternion (x, y, z, w) after a world-frame rotation by ``rotation_vector``.

    Exact: the increment is the exponential map, so the result stays a unit quaternion.
    """
    angle = float(np.sqrt(rotation_vector @ rotation_vector))
    half = 0.5 * angle
    # sin(x)/x with its series near 0, so tiny rotations are exact to rounding.
    scale = 0.5 - angle * angle / 48.0 if angle < 1e-4 else np.sin(half) / angle
    dx, dy, dz = scale * rotation_vector
    dw = np.cos(half)
    x, y, z, w = quaternion
    q = np.array([dw * x + dx * w + dy * z - dz * y,
                  dw * y - dx * z + dy * w + dz * x,
                  dw * z + dx * y - dy * x + dz * w,
                  dw * w - dx * x - dy * y - dz * z])
    return q / np.sqrt(q @ q)


def matrix(quaternion: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = quaternion
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
        [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
        [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)]])


def rotation_vector(quaternion: np.ndarray) -> np.ndarray:
    """The rotation vector (rad) of a unit quaternion (x, y, z, w)."""
    return Rotation.from_quat(quaternion).as_rotvec()
