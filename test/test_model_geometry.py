"""Tangent geometry: closed forms against hand-derived results, residuals, finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crane_dynamics.model import geometry
from crane_dynamics.model.body import matrix, rotate
from crane_dynamics.model.rope import RopeSystem
from scipy.spatial.transform import Rotation

Z = np.array([0.0, 0.0, 1.0])


def residuals(o_a, n_a, r_a, m_a, o_b, n_b, r_b, m_b):
    """Eq. 12 for unit radii m: both radii perpendicular to the span."""
    d = (o_a + r_a * m_a) - (o_b + r_b * m_b)
    return m_a @ d, m_b @ d


@pytest.mark.parametrize("sense_b, offset", [(1.0, 0.0), (-1.0, 0.0), (1.0, 0.7), (-1.0, -0.4)])
def test_parallel_closed_form_is_exact(sense_b, offset):
    """External (equal senses) and internal (opposite) tangents of parallel circles, coplanar
    and offset along the normal: residuals vanish to rounding, and the tangent length is the
    textbook sqrt(D^2 - (r_a -+ r_b)^2) with D the in-plane centre distance."""
    o_a, r_a = np.zeros(3), 0.4
    o_b, r_b = np.array([3.0, 1.0, offset]), 0.25
    m_a, m_b = geometry.parallel_tangent(o_a, Z, r_a, 1.0, o_b, Z, r_b, sense_b)
    f_a, f_b = residuals(o_a, Z, r_a, m_a, o_b, Z, r_b, m_b)
    assert abs(f_a) < 1e-14 and abs(f_b) < 1e-14
    in_plane = math.hypot(3.0, 1.0)
    rho = r_a - r_b if sense_b > 0 else r_a + r_b
    span = (o_b + r_b * m_b) - (o_a + r_a * m_a)
    in_plane_length = np.linalg.norm(span[:2])
    assert in_plane_length == pytest.approx(math.sqrt(in_plane ** 2 - rho ** 2), rel=1e-14)
    # The rope leaves A running counter-clockwise (sense +1) and arrives at B in its sense.
    u = span / np.linalg.norm(span)
    assert np.cross(Z, m_a) @ u > 0.0
    assert sense_b * (np.cross(Z, m_b) @ u) > 0.0


def test_paper_closed_form_misses_the_offset():
    """The paper's Eq. 15 divides by p = p11^2 + p12^2 + p13^2; for parallel circles offset by
    p13 its (x, y) is not a unit vector, so it is only a starting guess (docs/model.md)."""
    p11, p12, p13, rho_r = -3.0, -1.0, 0.7, 0.25 - 0.4
    p = p11 ** 2 + p12 ** 2 + p13 ** 2
    rho_p = math.sqrt(p - rho_r ** 2)
    x = (p11 * rho_r + p12 * rho_p) / p
    y = (p12 * rho_r - p11 * rho_p) / p
    assert abs(x * x + y * y - 1.0) > 1e-2


def test_point_tangent_length():
    """From a point at distance D (in plane) the tangent to a circle is sqrt(D^2 - r^2) long."""
    point, o_b, r_b = np.array([2.0, 0.5, 0.3]), np.zeros(3), 0.5
    m_b = geometry.point_tangent(point, o_b, Z, r_b, 1.0)
    tangent_point = o_b + r_b * m_b
    assert m_b @ (point - tangent_point) == pytest.approx(0.0, abs=1e-14)
    in_plane = np.linalg.norm((point - tangent_point)[:2])
    assert in_plane == pytest.approx(math.sqrt(2.0 ** 2 + 0.5 ** 2 - r_b ** 2), rel=1e-14)


def test_overlapping_circles_have_no_tangent():
    with pytest.raises(ValueError):
        geometry.parallel_tangent(np.zeros(3), Z, 0.4, 1.0, np.array([0.5, 0, 0]), Z, 0.3, -1.0)


def test_newton_tangents_of_a_rotated_block(example_crane):
    """The block rotated off-parallel: Newton from the closed form meets Eq. 12 for every span
    to 1e-9 m (lever ~30 m times the 1e-7 rad convergence step squared is far below it), and
    the tangent points keep the x sides of the example's reeving."""
    system = RopeSystem(example_crane)
    rotation = Rotation.from_rotvec([0.02, -0.015, 0.03]).as_matrix()
    position = np.array([0.05, -0.03, -20.0])
    frames = system.world_frames(rotation, position)
    rope = system.evaluate(rotation, position, 0.0, system.initial_angles(frames))
    d = rope.points[0] - rope.points[1]
    f = (rope.radial * d).sum(-1)
    assert np.abs(f).max() < 1e-9
    # x sides (example_crane.md): drum->1 on +x, 1->2 on -x, ..., 5->6 crossing -x to +x.
    sides = np.sign(rope.points[..., 0])
    assert sides[:, 0].tolist() == [1, 1] and sides[:, 1].tolist() == [-1, -1]
    assert sides[:, 5].tolist() == [-1, 1] and sides[:, 11].tolist() == [1, 1]


def test_velocity_maps_match_finite_differences(example_crane):
    """Eq. 20-22 (with the terms the paper drops) and the rope-length Jacobian against central
    differences of the geometry along a random generalised velocity. Step 1e-6: truncation
    O(h^2 * third derivative) ~ 1e-12, rounding ~ 1e-16 * 30 m / 1e-6 ~ 3e-9: tolerance 1e-7."""
    system = RopeSystem(example_crane)
    base_rotation = Rotation.from_rotvec([0.01, -0.02, 0.03]).as_matrix()
    centroid = np.array([0.1, -0.05, -20.0])
    frames = system.world_frames(np.eye(3), centroid)
    system.set_reference(system.initial_angles(frames), 400.0)
    reference = centroid + np.array([0.0, 0.0, -0.4])
    beta = system.initial_angles(frames)
    rope = system.evaluate(base_rotation, centroid, 3.0, beta, reference)
    xi = np.random.default_rng(7).normal(size=7)
    h = 1e-6

    def moved(s):
        spin = xi[3:6] * s
        rotation = Rotation.from_rotvec(spin).as_matrix() @ base_rotation
        new_centroid = centroid + s * xi[:3] + np.cross(spin, centroid - reference)
        return system.evaluate(rotation, new_centroid, 3.0 + s * xi[6], rope.beta)

    plus, minus = moved(h), moved(-h)
    rate = lambda a, b: (a - b) / (2 * h)  # noqa: E731
    assert np.abs(rate(plus.beta, minus.beta) - rope.beta_rate @ xi).max() < 1e-7
    assert np.abs(rate(plus.lengths, minus.lengths) - rope.length_rate @ xi).max() < 1e-7
    assert np.abs(rate(plus.wound, minus.wound) - rope.wound_rate @ xi).max() < 1e-7
    assert rate(plus.residual, minus.residual) == pytest.approx(rope.jacobian @ xi, abs=1e-6)
    # Tangent-point velocities (Eq. 20): rigid motion of the circle plus beta_dot * r t.
    point_rate = rate(plus.points, minus.points)
    on_block = system.end_on_block
    rigid = np.where(on_block[..., None], xi[:3] + np.cross(xi[3:6], rope.points - reference),
                     0.0) - system.end_drum_step * (rope.beta_rate @ xi - xi[6])[..., None]
    along = (system.end_radius[..., None] * rope.tangent) * (rope.beta_rate @ xi)[..., None]
    assert np.abs(point_rate - rigid - along).max() < 1e-7


def test_quaternion_helpers_match_scipy():
    q = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_quat()
    step = np.array([1e-3, 2e-3, -4e-3])
    expected = (Rotation.from_rotvec(step) * Rotation.from_quat(q)).as_quat()
    assert np.allclose(rotate(q, step), expected, atol=1e-15)
    assert np.allclose(matrix(q), Rotation.from_quat(q).as_matrix(), atol=1e-15)
