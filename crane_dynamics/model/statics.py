"""Static equilibrium of the hook block (paper Section 2, Eq. 5-6 without the inertia terms).

Unknowns: the block's centre of mass (3), a rotation vector applied to the guess (3) and the
span-0 tension; with a prescribed hook height, the drum angle too. Equations: force and moment
balance about the centre of mass (6), the rope length (1), and the hook height (1).

Which side of each sheave is tight depends on where the rope moves, so an equilibrium is
quasi-static: the friction ratios are those of a vertical hoist at ``drum_speed`` (or
``hoist_speed``); zero speed means holding, where every friction step is zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from crane_dynamics.model.body import RigidBody, matrix, rotate
from crane_dynamics.model.rope import RopeGeometry, RopeSystem, TangentError

FORCE_TOLERANCE = 1e-9          # relative to the weight
STALLED_FORCE_TOLERANCE = 1e-6  # accepted when Newton can no longer reduce it (neutral modes)
POSITION_TOLERANCE = 1e-9       # m and rad, on the Newton step
MAX_ITERATIONS = 40
MAX_POSE_STEP = 0.05            # m and rad: larger Newton steps are shortened to this


class EquilibriumError(RuntimeError):
    """The equilibrium Newton did not converge."""


@dataclass
class Equilibrium:
    """A solved equilibrium: pose, tension and the rope there."""

    com_position: np.ndarray
    orientation: np.ndarray     # (4,) x, y, z, w
    tension: float              # span-0 tension (N)
    drum_angle: float
    rope: RopeGeometry
    ratios: np.ndarray
    xi: np.ndarray              # the quasi-static generalised velocity used for friction
    iterations: int


class EquilibriumSolver:
    """Newton on the equilibrium equations, with a cached (chord) Jacobian between calls."""

    def __init__(self, system: RopeSystem, body: RigidBody, gravity: float, efficiency: float,
                 smoothing_speed: float):
        self.system = system
        self.body = body
        self.weight = body.mass * gravity
        self.gravity_force = np.array([0.0, 0.0, -self.weight])
        self.efficiency = efficiency
        self.smoothing_speed = smoothing_speed
        self._jacobian: np.ndarray | None = None
        self._jacobian_mode: bool | None = None

    def _residual(self, y: np.ndarray, base_position: np.ndarray, base_orientation: np.ndarray,
                  drum_angle: float | None, hook_height: float | None, drum_speed: float,
                  hoist_speed: float, beta: np.ndarray):
        position = base_position + y[:3]
        orientation = rotate(base_orientation, y[3:6])
        rotation = matrix(orientation)
        tension = y[6]
        angle = drum_angle if hook_height is None else y[7]
        centroid = self.body.centroid(position, rotation)
        rope = self.system.evaluate(rotation, centroid, angle, beta, position)
        jac = rope.jacobian
        xi = np.zeros(7)
        if hook_height is None:
            xi[6] = drum_speed
            xi[2] = -jac[6] * drum_speed / jac[2]
        else:
            xi[2] = hoist_speed
            xi[6] = -jac[2] * hoist_speed / jac[6]
        ratios = self.system.tension_ratios(rope, xi, self.efficiency, self.smoothing_speed)
        wrench = tension * self.system.wrench_per_tension(rope, ratios)
        wrench[:3] += self.gravity_force
        residual = [wrench[:3] / self.weight, wrench[3:] / self.weight, [rope.residual]]
        if hook_height is not None:
            residual.append([centroid[2] - hook_height])
        state = (position, orientation, tension, angle, rope, ratios, xi)
        return np.concatenate(residual), state

    def forget(self) -> None:
        """Drop the cached Jacobian (after a reset or any jump of the pose)."""
        self._jacobian = None

    def solve(self, com_position: np.ndarray, orientation: np.ndarray, tension: float,
              drum_angle: float, beta: np.ndarray, *, hook_height: float | None = None,
              drum_speed: float = 0.0, hoist_speed: float = 0.0,
              position_tolerance: float = POSITION_TOLERANCE,
              force_tolerance: float = FORCE_TOLERANCE) -> Equilibrium:
        """Equilibrium near the guess, at ``drum_angle`` or, if given, at ``hook_height``.

        Converged when a Newton step is below ``position_tolerance`` (m, rad) and the force and
        moment residuals below ``force_tolerance`` (relative to the weight). Raises
        EquilibriumError (or TangentError from the geometry) if it does not converge.
        """
        height_mode = hook_height is not None
        size = 8 if height_mode else 7
        y = np.zeros(size)
        y[6] = tension
        if height_mode:
            y[7] = drum_angle
        args = (com_position, orientation, None if height_mode else drum_angle, hook_height,
                drum_speed, hoist_speed)
        residual, state = self._residual(y, *args, beta)
        if self._jacobian is None or self._jacobian_mode != height_mode:
            self._jacobian = self._finite_difference(y, args, state[4].beta, residual)
            self._jacobian_mode = height_mode
        fresh = False
        previous_step = np.inf
        column_scale = np.ones(size)
        column_scale[6] = self.weight
        for iteration in range(1, MAX_ITERATIONS + 1):
            # Least squares on weight-scaled unknowns: a neutral direction (e.g. pitch when the
            # centre of mass is on the pulley axles) gets no step rather than one that inverts
            # numerical noise.
            scaled = np.linalg.lstsq(self._jacobian * column_scale, -residual, rcond=1e-5)[0]
            largest = float(np.max(np.abs(scaled[:6])))
            if largest > MAX_POSE_STEP:
                if not fresh:
                    # A big step from a chord Jacobian taken elsewhere: rebuild it here first.
                    self._jacobian = self._finite_difference(y, args, state[4].beta, residual)
                    fresh = True
                    continue
                scaled *= MAX_POSE_STEP / largest
            step = scaled * column_scale
            step_size = float(np.max(np.abs(scaled)))
            y = y + step
            previous_residual = residual
            residual, state = self._residual(y, *args, state[4].beta)
            # Broyden's update keeps the reused Jacobian current along the path.
            change = residual - previous_residual - self._jacobian @ step
            self._jacobian += np.outer(change, scaled / column_scale) / (scaled @ scaled)
            worst = np.max(np.abs(residual))
            # Converged; or stalled at a least-squares point whose small remainder lies along a
            # (near-)neutral direction that no step can remove.
            if step_size < position_tolerance and (worst < force_tolerance or (
                    worst < STALLED_FORCE_TOLERANCE and step_size < 1e-3 * position_tolerance)):
                position, orientation_q, tension_out, angle, rope, ratios, xi = state
                return Equilibrium(position, orientation_q, float(tension_out), float(angle),
                                   rope, ratios, xi, iteration)
            if step_size > 0.5 * previous_step and not fresh:
                # The chord Jacobian is stale: rebuild it at the current point.
                self._jacobian = self._finite_difference(y, args, state[4].beta, residual)
                fresh = True
            previous_step = step_size
        raise EquilibriumError(f"static equilibrium did not converge in {MAX_ITERATIONS} "
                               f"iterations (last step {step_size:.3g})")

    def _finite_difference(self, y: np.ndarray, args: tuple, beta: np.ndarray,
                           residual: np.ndarray) -> np.ndarray:
        size = y.size
        jacobian = np.zeros((residual.size, size))
        steps = np.full(size, 1e-6)
        steps[6] = 1e-6 * max(abs(y[6]), self.weight)
        for i in range(size):
            shifted = y.copy()
            shifted[i] += steps[i]
            jacobian[:, i] = (self._residual(shifted, *args, beta)[0] - residual) / steps[i]
        return jacobian


__all__ = ["Equilibrium", "EquilibriumError", "EquilibriumSolver", "TangentError"]
