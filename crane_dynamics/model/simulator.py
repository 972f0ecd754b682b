"""The simulator: fixed-step, deterministic dynamics of the hook block on an inextensible rope.

Integration is RATTLE-type (a constrained velocity Verlet). Per step of length ``h``:

1. half kick with the rope tension ``lambda`` still unknown: ``v+ = v + h/2 (g + lambda G / M)``,
   angular momentum ``L+ = L + h/2 lambda G_moment``;
2. drift: centre of mass ``p += h v+``; orientation ``q = exp(h omega+) q``, exactly, on the
   unit quaternions;
3. ``lambda`` is the root of the rope-length residual at the new pose (Newton, the tangent
   geometry re-solved at each iterate), so the rope length holds to ``LENGTH_TOLERANCE`` at every
   step and cannot drift;
4. second half kick with the multiplier ``mu`` that makes the rope-length *rate* zero at the new
   velocity; the friction ratios depend on that velocity, so ``mu`` and the ratios are iterated
   together (this part is implicit, hence no chattering at zero rope speed).

``G`` is the wrench of the spans on the block per newton of span-0 tension (Eq. 5-6, with the
tension stepping across each pulley by Eq. 30-31). ``mu`` is the span-0 tension reported at the
end of the step. The same inputs give bit-identical states.

Faults (slack rope, two-blocking, drum limits, solver failure) raise a
:class:`~crane_dynamics.errors.CraneFault` subclass; the simulator keeps the last good state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crane_dynamics.errors import (ConfigError, CraneFault, DrumLimitFault, SlackRopeFault,
                                   SolverFault, TwoBlockFault)
from crane_dynamics.model.body import RigidBody, matrix, rotate
from crane_dynamics.model.config import Crane, with_load_mass
from crane_dynamics.model.rope import RopeGeometry, RopeSystem, TangentError, cross
from crane_dynamics.model.state import CraneState
from crane_dynamics.model.statics import (FORCE_TOLERANCE, POSITION_TOLERANCE, Equilibrium,
                                          EquilibriumError, EquilibriumSolver)

LENGTH_TOLERANCE = 5e-7         # m, on the rope-length residual after each step: absolute and
                                # re-targeted every step, so it cannot accumulate (the issue asks
                                # for 1e-6 m over a lift)
MAX_CONSTRAINT_ITERATIONS = 12
MAX_VELOCITY_ITERATIONS = 30
VELOCITY_TOLERANCE = 1e-10      # m/s: velocity-stage residual, rows scaled to velocities
TWO_PI = 2.0 * math.pi
# The equilibrium tracked after every step (CraneState.static_position) is for display and
# control: 1e-7 m and 1e-8 of the weight, where an explicit equilibrium() call defaults to 1e-9.
TRACKING_TOLERANCES = (1e-7, 1e-8)


@dataclass
class _Dynamics:
    """The integrator's full state (mutable; copied into a frozen CraneState after each step)."""

    t: float
    com: np.ndarray
    orientation: np.ndarray
    velocity: np.ndarray
    momentum: np.ndarray            # angular momentum about the centre of mass, world (N m s)
    drum_angle: float
    drum_speed: float
    pulley_angles: np.ndarray
    drum_work: float
    friction_loss: float
    tension: float                  # span-0 tension (N)
    rope: RopeGeometry
    ratios: np.ndarray
    xi: np.ndarray                  # (v_com, omega, drum_speed)
    beta_speed: np.ndarray          # (2, n) tangent-angle rates at this instant (rad/s)
    curvature: float                # last step's rope-length residual beyond its linearisation
    wrench: np.ndarray              # (6,) per newton of span-0 tension
    drum_power: float               # W, at this instant
    friction_power: float


class Simulator:
    """Steps a crane from drum-speed commands or a prescribed hoist height.

    Args:
        crane: the crane description (see :func:`crane_dynamics.load_crane`).
        track_equilibrium: compute the static equilibrium at the current drum angle after every
            step (``CraneState.static_position``); switch off for speed and call
            :meth:`equilibrium` when needed.
    """

    def __init__(self, crane: Crane, track_equilibrium: bool = True):
        self.track_equilibrium = track_equilibrium
        self._set_crane(crane)
        self._start_height = float(crane.block.start_position[2])
        self._dyn: _Dynamics | None = None
        self._state: CraneState | None = None
        self._static: Equilibrium | None = None
        self.reset()

    # ---------------------------------------------------------------- configuration

    def _set_crane(self, crane: Crane) -> None:
        previous = getattr(self, "system", None)
        self.crane = crane
        self.body = RigidBody.from_crane(crane)
        self.system = RopeSystem(crane)
        if previous is None:
            self.max_drum_speed = crane.drum.max_speed
            self.max_drum_acceleration = crane.drum.max_acceleration
        else:
            # Same reeving (a load change): keep the rope's reference, its length and drum
            # entry angles, and any drum limits set since.
            self.system.set_reference(previous.beta_reference, previous.length_reference)
        self.gravity = np.array([0.0, 0.0, -crane.gravity])
        self.statics = EquilibriumSolver(self.system, self.body, crane.gravity, crane.efficiency,
                                         crane.friction_smoothing_speed)

    @property
    def span_names(self) -> tuple[str, ...]:
        return self.crane.span_names

    @property
    def pulley_ids(self) -> tuple[str, ...]:
        return self.crane.pulley_ids

    @property
    def state(self) -> CraneState:
        """The last good state."""
        assert self._state is not None
        return self._state

    def set_load_mass(self, mass: float) -> None:
        """Change the load (kg) now, e.g. when a load is picked up; the pose is kept.

        Raises ConfigError for a negative or non-finite mass.
        """
        if isinstance(mass, bool) or not isinstance(mass, (int, float)):
            raise ConfigError("load.mass", mass, "must be a number")
        crane = with_load_mass(self.crane, float(mass))
        dyn = self._dyn
        centroid = self.body.centroid(dyn.com, matrix(dyn.orientation))
        omega = dyn.xi[3:6]
        centroid_velocity = dyn.velocity - cross(omega, matrix(dyn.orientation)
                                                    @ self.body.centre_of_mass)
        self._set_crane(crane)
        rotation = matrix(dyn.orientation)
        dyn.com = self.body.com(centroid, rotation)
        dyn.velocity = centroid_velocity + cross(omega, rotation @ self.body.centre_of_mass)
        dyn.momentum = self.body.world_inertia(rotation) @ omega
        self._static = None
        self._refresh(dyn)
        self._state = self._make_state(dyn)

    def set_drum_limits(self, max_speed: float | None = None,
                        max_acceleration: float | None = None) -> None:
        """Override the drum's speed (rad/s) and acceleration (rad/s^2) limits."""
        for name, value in (("drum.max_speed", max_speed),
                            ("drum.max_acceleration", max_acceleration)):
            if value is not None and not (isinstance(value, (int, float)) and value > 0
                                          and math.isfinite(value)):
                raise ConfigError(name, value, "must be a positive number")
        if max_speed is not None:
            self.max_drum_speed = float(max_speed)
        if max_acceleration is not None:
            self.max_drum_acceleration = float(max_acceleration)

    # ---------------------------------------------------------------- reset

    def reset(self, hook_position=None, at_equilibrium: bool = False) -> CraneState:
        """Start at rest with the block axes along the world's, the drum at angle 0.

        The rope's length is fixed by the block at ``hook_position`` (centroid, m; default the
        config's start). With ``at_equilibrium`` the block starts instead at the equilibrium
        reached with that rope (holding), which is what a settled crane looks like.
        """
        if hook_position is None:
            centroid = np.array(self.crane.block.start_position, dtype=float)
        else:
            centroid = np.asarray(hook_position, dtype=float).reshape(3)
            if not np.all(np.isfinite(centroid)):
                raise ConfigError("hook_position", list(centroid), "must be finite")
        self._start_height = float(centroid[2])
        rotation = np.eye(3)
        frames = self.system.world_frames(rotation, centroid)
        try:
            beta = self.system.initial_angles(frames)
        except ValueError as exc:
            raise ConfigError("hook_position", centroid.tolist(), str(exc)) from None
        com = self.body.com(centroid, rotation)
        try:
            # The drum entries' axial positions depend on their angles relative to the
            # reference: solve from the closed form's angles, then once more from the solution,
            # so that the reference is the solved entry itself.
            for _ in range(2):
                self.system.set_reference(beta, 0.0)
                rope = self.system.evaluate(rotation, centroid, 0.0, beta, com)
                beta = rope.beta
        except TangentError as exc:
            raise ConfigError("hook_position", centroid.tolist(), str(exc)) from None
        free_length = rope.lengths.sum() + (self.system.pulley_radius * rope.wraps).sum()
        self.system.set_reference(rope.beta, free_length)
        orientation = np.array([0.0, 0.0, 0.0, 1.0])
        self._static = None
        self.statics.forget()
        if at_equilibrium:
            eq = self._solve_static(com, orientation, 0.0, rope.beta, drum_speed=0.0)
            com, orientation = eq.com_position, eq.orientation
            rope = eq.rope
        dyn = _Dynamics(
            t=0.0, com=com, orientation=orientation, velocity=np.zeros(3),
            momentum=np.zeros(3), drum_angle=0.0, drum_speed=0.0,
            pulley_angles=np.zeros(self.system.pulley_count), drum_work=0.0, friction_loss=0.0,
            tension=0.0, rope=rope,
            ratios=np.ones(self.system.span_count), xi=np.zeros(7),
            beta_speed=np.zeros_like(rope.beta), curvature=0.0,
            wrench=np.zeros(6), drum_power=0.0, friction_power=0.0)
        self._refresh(dyn)
        self._dyn = dyn
        self._state = self._make_state(dyn)
        return self._state

    def _refresh(self, dyn: _Dynamics) -> None:
        """Recompute the rope, ratios, wrench and the at-rest-consistent tension at dyn's pose."""
        rotation = matrix(dyn.orientation)
        centroid = self.body.centroid(dyn.com, rotation)
        dyn.rope = self.system.evaluate(rotation, centroid, dyn.drum_angle, dyn.rope.beta,
                                        dyn.com)
        dyn.xi = np.concatenate((dyn.velocity, self.body.world_inertia_inverse(rotation)
                                 @ dyn.momentum, [dyn.drum_speed]))
        dyn.ratios = self.system.tension_ratios(dyn.rope, dyn.xi, self.crane.efficiency,
                                                self.crane.friction_smoothing_speed)
        dyn.wrench = self.system.wrench_per_tension(dyn.rope, dyn.ratios)
        # The tension that keeps the rope-length acceleration zero (velocity terms neglected:
        # exact at rest, which is where this is used).
        inverse = self._mobility(rotation)
        jac = dyn.rope.jacobian[:6]
        dyn.tension = float(-(jac[:3] @ self.gravity) / (jac @ (inverse @ dyn.wrench)))
        dyn.drum_power = dyn.tension * self.system.drum_power_per_tension(dyn.rope, dyn.ratios,
                                                                          dyn.xi)
        dyn.friction_power = dyn.tension * self.system.friction_power_per_tension(
            dyn.rope, dyn.ratios, dyn.xi)

    def _mobility(self, rotation: np.ndarray) -> np.ndarray:
        """(6, 6) block-diagonal inverse mass matrix: 1/M and the world inverse inertia."""
        inverse = np.zeros((6, 6))
        inverse[:3, :3] = np.eye(3) / self.body.mass
        inverse[3:, 3:] = self.body.world_inertia_inverse(rotation)
        return inverse

    # ---------------------------------------------------------------- stepping

    def step(self, drum_speed: float, dt: float) -> CraneState:
        """Advance ``dt`` seconds with the drum following ``drum_speed`` (rad/s, + hoists).

        The command is clamped to the drum's speed limit and followed within its acceleration
        limit. Returns the new state; raises a CraneFault subclass on a fault, keeping the last
        good state.
        """
        self._check_step_inputs(drum_speed, dt, "drum_speed")
        dyn = self._dyn
        command = min(max(float(drum_speed), -self.max_drum_speed), self.max_drum_speed)
        change = command - dyn.drum_speed
        limit = self.max_drum_acceleration * dt
        new_speed = dyn.drum_speed + min(max(change, -limit), limit)
        new_angle = dyn.drum_angle + 0.5 * dt * (dyn.drum_speed + new_speed)
        return self._advance(dt, drum=(new_angle, new_speed))

    def step_hoist(self, height: float, dt: float, hoist_speed: float | None = None
                   ) -> CraneState:
        """Advance ``dt`` seconds with the hook centroid prescribed at ``height`` (m, world z).

        The drum angle and speed become outcomes (the paper's Section 7 case). ``hoist_speed``
        (m/s) is the height's rate at the end of the step; by default the mean rate over it.
        """
        self._check_step_inputs(height, dt, "height")
        if hoist_speed is None:
            hoist_speed = (float(height) - self.state.hook_position[2]) / dt
        elif not math.isfinite(hoist_speed):
            raise ConfigError("hoist_speed", hoist_speed, "must be finite")
        return self._advance(dt, hoist=(float(height), float(hoist_speed)))

    def _check_step_inputs(self, value: float, dt: float, name: str) -> None:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
                value):
            raise ConfigError(name, value, "must be a finite number")
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not (
                math.isfinite(dt) and dt > 0.0):
            raise ConfigError("dt", dt, "must be a positive number of seconds")

    def _advance(self, h: float, drum=None, hoist=None) -> CraneState:
        last = self._state
        try:
            dyn = self._integrate(self._dyn, h, drum, hoist)
            self._check_faults(dyn)
            state = self._make_state(dyn)
        except CraneFault as fault:
            fault.last_good_state = last
            raise
        except (TangentError, EquilibriumError, np.linalg.LinAlgError, FloatingPointError) as exc:
            raise SolverFault(f"solver failure at t = {last.t + h:.4f} s: {exc}", last) from None
        if not state.is_finite():
            raise SolverFault(f"non-finite state at t = {last.t + h:.4f} s", last)
        self._dyn = dyn
        self._state = state
        return state

    def _integrate(self, old: _Dynamics, h: float, drum, hoist) -> _Dynamics:
        body, system, crane = self.body, self.system, self.crane
        rotation = matrix(old.orientation)
        inverse_old = body.world_inertia_inverse(rotation)
        half = 0.5 * h
        force_dir = old.wrench[:3] / body.mass
        moment_dir = old.wrench[3:]
        base_velocity = old.velocity + half * self.gravity
        # Predict the tangent angles forward (second order, from the last two rates) to start
        # each Newton close to its root.
        beta_speed = old.rope.beta_rate @ old.xi
        beta_guess = old.rope.beta + h * (1.5 * beta_speed - 0.5 * old.beta_speed)
        mobility = np.concatenate((force_dir, inverse_old @ moment_dir))
        # Slope of the residual in the multiplier, from the old geometry (a Newton slope only).
        slope = half * h * (old.rope.jacobian[:6] @ mobility)
        d_height = half * h * force_dir[2]
        # Predict the multiplier from the rope length linearised about the old pose, plus last
        # step's remainder (the length's curvature, which changes slowly): this follows the
        # block's fast swings, which plain extrapolation of the tension chases.
        jac_old = old.rope.jacobian
        free_drift = jac_old[:6] @ np.concatenate((h * base_velocity,
                                                   h * (inverse_old @ old.momentum)))

        def linear_residual(multiplier_: float, drum_angle_: float) -> float:
            return (old.rope.residual + free_drift + slope * multiplier_
                    + jac_old[6] * (drum_angle_ - old.drum_angle))

        if hoist is None:
            drum_angle = drum[0]
            multiplier = -(linear_residual(0.0, drum_angle) + old.curvature) / slope
        else:
            spin = rotate(old.orientation, h * (inverse_old @ old.momentum))
            free_height = old.com[2] + h * base_velocity[2] - (matrix(spin)
                                                                @ body.centre_of_mass)[2]
            multiplier = (hoist[0] - free_height) / d_height
            drum_angle = old.drum_angle - (linear_residual(multiplier, old.drum_angle)
                                           + old.curvature) / jac_old[6]

        # Position stage: the multiplier (and, prescribing the height, the drum angle) that
        # puts the rope length back to its reference at the new pose.
        for _ in range(MAX_CONSTRAINT_ITERATIONS):
            velocity = base_velocity + half * multiplier * force_dir
            momentum = old.momentum + half * multiplier * moment_dir
            com = old.com + h * velocity
            orientation = rotate(old.orientation, h * (inverse_old @ momentum))
            new_rotation = matrix(orientation)
            centroid = body.centroid(com, new_rotation)
            rope = system.evaluate(new_rotation, centroid, drum_angle, beta_guess)
            beta_guess = rope.beta
            if hoist is None:
                if abs(rope.residual) < LENGTH_TOLERANCE:
                    break
                multiplier -= rope.residual / slope
            else:
                height_error = centroid[2] - hoist[0]
                if abs(rope.residual) < LENGTH_TOLERANCE and abs(height_error) < LENGTH_TOLERANCE:
                    break
                d_multiplier = -height_error / d_height
                multiplier += d_multiplier
                drum_angle -= (rope.residual + slope * d_multiplier) / old.rope.jacobian[6]
        else:
            raise SolverFault(f"rope-length constraint did not converge (residual "
                              f"{rope.residual:.3g} m)")
        curvature = rope.residual - linear_residual(multiplier, drum_angle)
        system.add_rates(rope, com)

        # Velocity stage, implicit: xi = (v, omega, drum speed) and the tension mu at the new
        # velocity, with the friction ratios evaluated there (Newton on 8 unknowns).
        inertia = body.world_inertia(new_rotation)
        momentum_free = np.concatenate((body.mass * (velocity + half * self.gravity), momentum))
        mass_matrix = np.zeros((6, 6))
        mass_matrix[:3, :3] = body.mass * np.eye(3)
        mass_matrix[3:, 3:] = inertia
        jac = rope.jacobian
        last_row = np.zeros(8)
        if hoist is None:
            last_row[6] = 1.0
            last_target = drum[1]
        else:
            rc = new_rotation @ body.centre_of_mass
            last_row[[2, 3, 4]] = (1.0, -rc[1], rc[0])   # centroid height rate
            last_target = hoist[1]
        span_wrenches = system.span_wrenches(rope)
        mu = multiplier
        guess = momentum_free + half * mu * old.wrench
        xi = np.concatenate((guess[:3] / body.mass, np.linalg.solve(inertia, guess[3:]),
                             [drum[1] if hoist is None else old.drum_speed]))
        # Rows scaled to velocities, so that one norm weighs them fairly in the line search.
        row_scale = np.concatenate((np.full(3, 1.0 / body.mass), 1.0 / np.diag(inertia),
                                    [1.0, 1.0]))

        def velocity_residual(xi_, mu_):
            ratios_ = system.tension_ratios(rope, xi_, crane.efficiency,
                                            crane.friction_smoothing_speed)
            wrench_ = ratios_ @ span_wrenches
            return np.concatenate((mass_matrix @ xi_[:6] - momentum_free - half * mu_ * wrench_,
                                   [jac @ xi_, last_row[:7] @ xi_ - last_target])), ratios_, wrench_

        matrix_a = np.zeros((8, 8))
        matrix_a[6, :7] = jac
        matrix_a[7] = last_row
        residual, ratios, wrench = velocity_residual(xi, mu)
        norm = np.abs(residual * row_scale).max()
        for _ in range(MAX_VELOCITY_ITERATIONS):
            d_ratios = system.ratio_derivatives(rope, xi, ratios, crane.efficiency,
                                                crane.friction_smoothing_speed)
            matrix_a[:6, :7] = -half * mu * (span_wrenches.T @ d_ratios)
            matrix_a[:6, :6] += mass_matrix
            matrix_a[:6, 7] = -half * wrench
            update = np.linalg.solve(matrix_a, -residual)
            # Backtrack: the friction law is a steep tanh, on which a full Newton step can
            # overshoot into a two-cycle.
            for _ in range(30):
                trial_residual, trial_ratios, trial_wrench = velocity_residual(
                    xi + update[:7], mu + update[7])
                trial_norm = np.abs(trial_residual * row_scale).max()
                # Near the root rounding, not overshoot, decides which norm is smaller.
                if trial_norm <= norm or trial_norm < 1e3 * VELOCITY_TOLERANCE:
                    break
                update = 0.5 * update
            xi = xi + update[:7]
            mu = mu + update[7]
            residual, ratios, wrench, norm = trial_residual, trial_ratios, trial_wrench, trial_norm
            if norm < VELOCITY_TOLERANCE:
                break
        else:
            raise SolverFault("velocity stage did not converge")
        new_momentum = momentum + half * mu * wrench[3:]
        if hoist is None:
            # Driven by the drum, its speed is the command exactly, not Newton's rounding of it.
            xi[6] = drum[1]
        drum_speed = xi[6]

        pulley_speeds = rope.pulley_speed_rate @ xi
        old_speeds = old.rope.pulley_speed_rate @ old.xi
        drum_power = mu * system.drum_power_per_tension(rope, ratios, xi)
        friction_power = mu * system.friction_power_per_tension(rope, ratios, xi)
        return _Dynamics(
            t=old.t + h, com=com, orientation=orientation, velocity=xi[:3].copy(),
            momentum=new_momentum, drum_angle=float(drum_angle), drum_speed=float(drum_speed),
            pulley_angles=old.pulley_angles + half * (old_speeds + pulley_speeds),
            drum_work=old.drum_work + half * (old.drum_power + drum_power),
            friction_loss=old.friction_loss + half * (old.friction_power + friction_power),
            tension=float(mu), rope=rope, ratios=ratios, xi=xi, beta_speed=beta_speed,
            curvature=float(curvature), wrench=wrench, drum_power=float(drum_power),
            friction_power=float(friction_power))

    def _check_faults(self, dyn: _Dynamics) -> None:
        tensions = dyn.tension * dyn.ratios
        if not np.all(np.isfinite(tensions)):
            raise SolverFault(f"non-finite tension at t = {dyn.t:.4f} s")
        if tensions.min() <= 0.0:
            k = int(np.argmin(tensions))
            raise SlackRopeFault(f"slack rope at t = {dyn.t:.4f} s: span "
                                 f"{self.span_names[k]} tension {tensions[k]:.1f} N")
        gap, span = self.system.two_block_margin(dyn.rope)
        if gap < self.crane.limits.two_block_clearance:
            raise TwoBlockFault(f"two-blocking at t = {dyn.t:.4f} s: span {self.span_names[span]}"
                                f" rims {gap:.3f} m apart (clearance "
                                f"{self.crane.limits.two_block_clearance:.3f} m)")
        pitch = self.crane.drum.groove_pitch
        for i, axial in enumerate(dyn.rope.axial):
            low, high = self.system.groove_limits[i]
            travel = self.system.axial_travel[i]
            anchor, free_end = (low, high) if travel > 0 else (high, low)
            wound_turns = abs(axial - anchor) / pitch
            end_id = self.system.drum_end_ids[i]
            if wound_turns < self.system.dead_wraps[i]:
                raise DrumLimitFault(f"drum end {end_id} out of rope at t = {dyn.t:.4f} s: "
                                     f"{wound_turns:.2f} turns left, "
                                     f"{self.system.dead_wraps[i]:g} dead wraps required")
            if (axial - free_end) * travel > 0.0:
                raise DrumLimitFault(f"drum end {end_id} out of grooves at t = {dyn.t:.4f} s: "
                                     f"entry at axial {axial:.3f} m, grooves end at "
                                     f"{free_end:.3f} m")

    # ---------------------------------------------------------------- statics

    def _solve_static(self, com, orientation, drum_angle, beta, *, hook_height=None,
                      drum_speed=0.0, hoist_speed=0.0, tension=None,
                      tolerances=(POSITION_TOLERANCE, FORCE_TOLERANCE)) -> Equilibrium:
        if tension is None:
            tension = self.body.mass * self.crane.gravity / max(self.system.span_count, 1)
        try:
            return self.statics.solve(com, orientation, tension, drum_angle, beta,
                                      hook_height=hook_height, drum_speed=drum_speed,
                                      hoist_speed=hoist_speed, position_tolerance=tolerances[0],
                                      force_tolerance=tolerances[1])
        except (EquilibriumError, TangentError, np.linalg.LinAlgError) as exc:
            raise SolverFault(f"static equilibrium failed: {exc}", self._state) from None

    def equilibrium(self, drum_angle: float | None = None, hook_height: float | None = None,
                    drum_speed: float | None = None, *,
                    tolerances: tuple[float, float] = (POSITION_TOLERANCE, FORCE_TOLERANCE)
                    ) -> CraneState:
        """The static equilibrium at ``drum_angle`` (default: the current one) or at the hook
        centroid height ``hook_height``, as a CraneState at rest.

        The friction steps are those of a quasi-static lift at ``drum_speed`` (default: the
        current drum speed); with a hook height, of a lift at the drum speed that gives the
        current hoist speed. ``tolerances`` are the Newton step (m, rad) and the force
        residual (relative to the weight) at which it stops. Raises SolverFault if no
        equilibrium is found.
        """
        dyn = self._dyn
        eq = self._solve_equilibrium(dyn, drum_angle, hook_height, drum_speed, tolerances)
        static = _Dynamics(
            t=dyn.t, com=eq.com_position, orientation=eq.orientation, velocity=np.zeros(3),
            momentum=np.zeros(3), drum_angle=eq.drum_angle, drum_speed=0.0,
            pulley_angles=dyn.pulley_angles.copy(), drum_work=dyn.drum_work,
            friction_loss=dyn.friction_loss, tension=eq.tension,
            rope=eq.rope, ratios=eq.ratios,
            xi=eq.xi, beta_speed=np.zeros_like(eq.rope.beta), curvature=0.0,
            wrench=self.system.wrench_per_tension(eq.rope, eq.ratios), drum_power=0.0,
            friction_power=0.0)
        return self._make_state(static, static_pose=self._centroid_pose(eq))

    def _centroid_pose(self, eq: Equilibrium) -> tuple[np.ndarray, np.ndarray]:
        return self.body.centroid(eq.com_position, matrix(eq.orientation)), eq.orientation

    def _solve_equilibrium(self, dyn: _Dynamics, drum_angle, hook_height, drum_speed,
                           tolerances) -> Equilibrium:
        """The equilibrium near dyn (warm-started from the last one); see :meth:`equilibrium`."""
        speed = dyn.drum_speed if drum_speed is None else float(drum_speed)
        guess = self._static
        com, orientation, tension, beta = (dyn.com, dyn.orientation, None, dyn.rope.beta) \
            if guess is None else (guess.com_position, guess.orientation, guess.tension,
                                   guess.rope.beta)
        if hook_height is not None:
            hoist_speed = -speed * dyn.rope.jacobian[6] / dyn.rope.jacobian[2]
            eq = self._solve_static(com, orientation, dyn.drum_angle if guess is None
                                    else guess.drum_angle, beta, hook_height=float(hook_height),
                                    hoist_speed=hoist_speed, tension=tension,
                                    tolerances=tolerances)
        else:
            angle = dyn.drum_angle if drum_angle is None else float(drum_angle)
            if guess is not None:
                # Shift the guess along z by the rise the drum angle change implies.
                jac = guess.rope.jacobian
                com = com + np.array([0.0, 0.0, -jac[6] * (angle - guess.drum_angle) / jac[2]])
            eq = self._solve_static(com, orientation, angle, beta, drum_speed=speed,
                                    tension=tension, tolerances=tolerances)
        self._static = eq
        return eq

    # ---------------------------------------------------------------- output

    def _make_state(self, dyn: _Dynamics, static_pose=None) -> CraneState:
        rotation = matrix(dyn.orientation)
        centroid = self.body.centroid(dyn.com, rotation)
        omega = dyn.xi[3:6]
        centroid_velocity = dyn.velocity - cross(omega, rotation @ self.body.centre_of_mass)
        if static_pose is None:
            static_pose = (np.full(3, np.nan), np.full(4, np.nan))
            if self.track_equilibrium and self._dyn is not None:
                static_pose = self._static_pose_at(dyn)
        rope = dyn.rope
        tensions = dyn.tension * dyn.ratios
        beta_in, beta_out = rope.beta[1, :-1] % TWO_PI, rope.beta[0, 1:] % TWO_PI
        out_is_tight = tensions[1:] >= tensions[:-1]
        drum_index = (self.system.drum_ends, self.system.drum_end_spans)
        drum_points = rope.points[drum_index]
        drum_angles = rope.beta[drum_index] % TWO_PI
        kinetic = 0.5 * self.body.mass * float(dyn.velocity @ dyn.velocity) + 0.5 * float(
            omega @ dyn.momentum)
        return CraneState(
            t=dyn.t, hook_position=centroid, hook_orientation=dyn.orientation.copy(),
            hook_velocity=centroid_velocity, hook_angular_velocity=omega.copy(),
            static_position=static_pose[0], static_orientation=static_pose[1],
            drum_angle=dyn.drum_angle, drum_speed=dyn.drum_speed,
            drum_entry_points=drum_points, drum_entry_angles=drum_angles,
            wound_length=rope.wound.copy(), span_tensions=tensions,
            span_starts=rope.points[0].copy(), span_ends=rope.points[1].copy(),
            span_lengths=rope.lengths.copy(), pulley_angles=dyn.pulley_angles.copy(),
            pulley_speeds=rope.pulley_speed_rate @ dyn.xi,
            pulley_tight_angles=np.where(out_is_tight, beta_out, beta_in),
            pulley_slack_angles=np.where(out_is_tight, beta_in, beta_out),
            kinetic_energy=kinetic,
            potential_energy=self.body.mass * self.crane.gravity * float(dyn.com[2]),
            drum_work=dyn.drum_work, friction_loss=dyn.friction_loss,
            rope_length_error=rope.residual, hoist_height=float(centroid[2] - self._start_height))

    def _static_pose_at(self, dyn: _Dynamics):
        return self._centroid_pose(self._solve_equilibrium(dyn, None, None, None,
                                                           TRACKING_TOLERANCES))


__all__ = ["Simulator"]
