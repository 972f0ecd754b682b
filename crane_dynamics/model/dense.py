"""Small dense linear algebra for the compiled step (8 x 8 at most).

LAPACK through numba costs about a microsecond a call in set-up for systems this small; a
partial-pivoting elimination on scalars is faster and deterministic. Singular systems return
False, never raise, so that the step can report a solver fault.
"""

from __future__ import annotations

import numba
import numpy as np

from crane_dynamics.model.jit_cache import KERNEL_OPTIONS


@numba.njit(**KERNEL_OPTIONS)
def solve_dense(matrix, rhs, out):
    """Solve ``matrix @ out = rhs`` by Gaussian elimination with partial pivoting, in place:
    ``matrix`` and ``rhs`` are overwritten (the step builds both afresh for every solve, in
    its own buffers). Returns False if a pivot is zero or not finite.
    """
    size = rhs.shape[0]
    a = matrix
    b = rhs
    for col in range(size):
        pivot = col
        best = abs(a[col, col])
        for row in range(col + 1, size):
            if abs(a[row, col]) > best:
                best = abs(a[row, col])
                pivot = row
        if not (best > 0.0 and np.isfinite(best)):
            return False
        if pivot != col:
            for j in range(size):
                a[col, j], a[pivot, j] = a[pivot, j], a[col, j]
            b[col], b[pivot] = b[pivot], b[col]
        for row in range(col + 1, size):
            factor = a[row, col] / a[col, col]
            if factor != 0.0:
                for j in range(col, size):
                    a[row, j] -= factor * a[col, j]
                b[row] -= factor * b[col]
    for row in range(size - 1, -1, -1):
        value = b[row]
        for j in range(row + 1, size):
            value -= a[row, j] * out[j]
        out[row] = value / a[row, row]
    return True


@numba.njit(**KERNEL_OPTIONS)
def world_tensor(rotation, body_tensor, offset, out):
    """rotation @ T @ rotation.T into ``out`` (3, 3), for the 3 x 3 body tensor T stored
    row-major at ``offset`` of the flat ``body_tensor``; returns ``out``."""
    for i in range(3):
        t0 = (
            rotation[i, 0] * body_tensor[offset]
            + rotation[i, 1] * body_tensor[offset + 3]
            + rotation[i, 2] * body_tensor[offset + 6]
        )
        t1 = (
            rotation[i, 0] * body_tensor[offset + 1]
            + rotation[i, 1] * body_tensor[offset + 4]
            + rotation[i, 2] * body_tensor[offset + 7]
        )
        t2 = (
            rotation[i, 0] * body_tensor[offset + 2]
            + rotation[i, 1] * body_tensor[offset + 5]
            + rotation[i, 2] * body_tensor[offset + 8]
        )
        for j in range(3):
            out[i, j] = t0 * rotation[j, 0] + t1 * rotation[j, 1] + t2 * rotation[j, 2]
    return out
