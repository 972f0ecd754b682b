"""Common tangents of spatial circles (paper Section 3): closed forms and vectorised Newton.

A circle is a centre ``o``, an in-plane orthonormal frame ``(e1, e2)`` with normal
``n = e1 x e2`` (right-handed), and a radius ``r``. A point on it has orientation angle ``beta``
from ``e1`` towards ``e2``: ``m = cos(beta) e1 + sin(beta) e2``, ``p = o + r m``, and its
tangent direction is ``t = n x m``.

A span leaves circle A and arrives at circle B. Instead of the paper's four labelled types
(whose left/right names depend on the paper's left-handed frame), a span is fixed by the *wrap
sense* ``s`` of the rope on each circle: walking the rope in reeving order it runs round the
circle in the direction ``s t`` (``s = +1``: counter-clockwise about ``n``). The span must leave
A along ``+s_A t_A`` and arrive at B along ``+s_B t_B``; equal effective senses give an external
tangent, opposite ones the internal (crossing) tangent.

The tangent conditions are Eq. 12: the span is perpendicular to both radius vectors,
``f_A = m_A . (p_A - p_B) = 0`` and ``f_B = m_B . (p_A - p_B) = 0``, solved for
``(beta_A, beta_B)``. A point (radius 0) end has no unknown.
"""

from __future__ import annotations

import numpy as np


def circle_frame(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An in-plane frame (e1, e2) for a unit ``normal``, with e1 the projection of world +x.

    If the normal is (nearly) along x, e1 is the projection of world -z instead. ``e2 = n x e1``.
    """
    normal = np.asarray(normal, dtype=float)
    reference = np.array([1.0, 0.0, 0.0])
    if abs(normal @ reference) > 0.9:
        reference = np.array([0.0, 0.0, -1.0])
    e1 = reference - (reference @ normal) * normal
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(normal, e1)


def parallel_tangent(o_a: np.ndarray, n_a: np.ndarray, r_a: float, sense_a: float,
                     o_b: np.ndarray, n_b: np.ndarray, r_b: float, sense_b: float,
                     b_is_point: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form tangent for parallel (or coplanar) circles; returns unit radii (m_A, m_B).

    Exact when ``n_b = +-n_a`` (the paper's Eq. 15-18, but with the in-plane centre distance:
    the paper's ``p`` also sums the out-of-plane offset ``p13``, which is wrong for parallel
    planes). For other circles it is the starting guess of :func:`solve_tangents`: circle B is
    treated as if it lay parallel to A. Raises ValueError if the tangent cannot exist (the
    circles overlap in projection).
    """
    q = o_b - o_a
    q_plane = q - (q @ n_a) * n_a
    distance = float(np.linalg.norm(q_plane))
    if b_is_point:
        sense_b_eff, rho = sense_a, r_a
    else:
        sense_b_eff = sense_b * (1.0 if n_b @ n_a >= 0.0 else -1.0)
        rho = r_a - r_b if sense_b_eff == sense_a else r_a + r_b
    if distance <= abs(rho) + 1e-12:
        raise ValueError("no common tangent: the circles overlap")
    e_hat = q_plane / distance
    e_perp = np.cross(n_a, e_hat)
    cos_psi = rho / distance
    sin_psi = -sense_a * np.sqrt(1.0 - cos_psi * cos_psi)
    m_a = cos_psi * e_hat + sin_psi * e_perp
    if b_is_point:
        return m_a, m_a
    m_b = m_a if sense_b_eff == sense_a else -m_a
    # Onto B's own plane: a no-op if the circles are parallel, a starting guess otherwise.
    m_b = m_b - (m_b @ n_b) * n_b
    return m_a, m_b / np.linalg.norm(m_b)


def point_tangent(point: np.ndarray, o_b: np.ndarray, n_b: np.ndarray, r_b: float,
                  sense_b: float) -> np.ndarray:
    """Unit radius m_B where a span from a fixed ``point`` arrives tangent at circle B (exact).

    The span must arrive along ``+sense_b t_B``. Raises ValueError if the point is inside.
    """
    q = point - o_b
    q_plane = q - (q @ n_b) * n_b
    distance = float(np.linalg.norm(q_plane))
    if distance <= r_b + 1e-12:
        raise ValueError("no tangent: the anchor is inside the circle")
    e_hat = q_plane / distance
    e_perp = np.cross(n_b, e_hat)
    cos_psi = r_b / distance
    return cos_psi * e_hat + sense_b * np.sqrt(1.0 - cos_psi * cos_psi) * e_perp


def angle_of(m: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> float:
    """Orientation angle of the unit in-plane vector m in the frame (e1, e2), in [0, 2 pi)."""
    return float(np.arctan2(m @ e2, m @ e1) % (2.0 * np.pi))

