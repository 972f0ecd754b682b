"""The simulator: a template step over the compiled kernel, as a chain of named stages.

:class:`Simulator` owns the run's buffers (:mod:`crane_dynamics.model.layout`) and does only
what Python must: it checks the arguments (:meth:`Simulator._checked_drum`,
:meth:`Simulator._command_hoist`), calls the RATTLE step with them
(:func:`crane_dynamics.model.dynamics.drive_step` over
:func:`~crane_dynamics.model.dynamics.rattle_step`), words a fault
(:meth:`Simulator._raise_fault`), tracks the static pose (:meth:`Simulator._track`) and
commits. States are built from the buffers lazily (:class:`~crane_dynamics.model.state.CraneState`).

The static equilibrium is solved from a guess that does not depend on where the block happens
to be (the plumb pose under the reeving at the requested height or drum angle), with
continuation from the start height as a fallback, so that it converges from any state.
Tracking after each step warm-starts from the last tracked equilibrium and its Jacobian, and
converges to the same tolerance, so its result does not depend on the path.

Faults (slack rope, two-blocking, drum limits, solver failure) raise a
:class:`~crane_dynamics.errors.CraneFault` subclass; the simulator keeps the last good state.
The same inputs give bit-identical states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from crane_dynamics.errors import (
    ConfigError,
    DrumLimitFault,
    SlackRopeFault,
    SolverFault,
    TwoBlockFault,
)
from crane_dynamics.model.body import matrix, rotate
from crane_dynamics.model.compiled import (
    TANGENT_MESSAGES,
    CompiledCrane,
    RopeArrays,
    TangentError,
    compile_crane,
)
from crane_dynamics.model.config import Crane, with_load_mass
from crane_dynamics.model.jit_cache import direct_entry
from crane_dynamics.model.dynamics import (
    CMD_BRAKE,
    CMD_HEIGHT,
    CMD_HOIST_SPEED,
    CMD_TRACK,
    CMD_TRACK_RESIDUAL,
    CMD_TRACK_TOLERANCE,
    COMMAND_SIZE,
    LENGTH_TOLERANCE,
    STEP_CONSTRAINT_NOT_CONVERGED,
    STEP_OK,
    STEP_OUT_OF_GROOVES,
    STEP_OUT_OF_ROPE,
    STEP_SINGULAR,
    STEP_SLACK_ROPE,
    STEP_TANGENT_FAILED,
    STEP_TWO_BLOCK,
    STEP_VELOCITY_NOT_CONVERGED,
    STEP_WORK_TOO_SMALL,
    check_faults,
    drive_step,
    step_work_size,
)
from crane_dynamics.model.layout import (
    AXIAL_PER_RADIAN,
    AXIAL_START,
    BLOCK_PAIR,
    CENTRE,
    COM,
    DEAD_WRAPS,
    DRUM_TORQUE,
    GROOVE_HIGH,
    GROOVE_LOW,
    RADIUS,
    TRAVEL,
    ON_BLOCK,
    ORIENTATION,
    DRUM_ANGLE,
    DRUM_SPEED_NOW,
    EFFICIENCY,
    LENGTH_REF,
    MAX_DRUM_ACCELERATION,
    MAX_DRUM_SPEED,
    REF_BETA,
    SMOOTHING,
    STATIC_DRUM_ANGLE,
    STATIC_INVERSE_VALID,
    PREVIOUS_VALID,
    STATIC_TENSION,
    STATIC_VALID,
    TENSION,
    T,
    model_views,
    record_size,
    rope_views,
    state_size,
    state_views,
)
from crane_dynamics.model.layout import (
    BRAKE,
    BRIDGE_ANGLE,
    CARRIER_BRIDGE,
    CARRIER_FIELD,
    CARRIER_MATERIAL,
    CARRIER_SIZE,
    CARRIER_WOUND,
    WOUND_MATERIAL,
    WOUND_NOW,
    CARRIER_TROLLEY,
    MAX_BRIDGE_SPEED,
    COMPLIANCE,
    MAX_TROLLEY_SPEED,
    PULLEY_RADIUS,
    SPLIT_BETA,
    STATIC_BRIDGE,
    STATIC_DRUM_SPEED,
    STRETCH,
    SHOWN_COM,
    SHOWN_ORIENTATION,
    STATIC_CURVATURE,
    STATIC_RUN,
    STATIC_THIRD,
    STATIC_TIME,
    OLDER_VALID,
    OLDEST_VALID,
    STATIC_FOURTH,
    STATIC_TROLLEY,
    TROLLEY_POSITION,
    TROLLEY_SPEED,
    BRIDGE_SPEED,
    StateArrays,
)
from crane_dynamics.model.integrator import (
    DEFAULT_ACCURACY,
    DEFAULT_HORIZON,
    DEFAULT_INTEGRATOR,
    RATTLE,
    Integrator,
    check_integrator,
)
from crane_dynamics.model.modes import Modes, simulator_modes
from crane_dynamics.model.state import CraneState, StateConstants, from_trolley_frame, lazy_state
from crane_dynamics.model.statics import (
    FORCE_TOLERANCE,
    POSITION_TOLERANCE,
    STATIC_OK,
    solve_equilibrium,
)
from crane_dynamics.model.tension import (
    block_force,
    drum_torque,
    segment_lengths,
    split_angles,
    tension_ratios,
)

__all__ = ["Simulator", "LENGTH_TOLERANCE", "MIN_STEP"]

# The equilibrium tracked after every step (CraneState.static_position) converges to the same
# tolerance as an explicit equilibrium() call, so its result does not depend on the warm start.
# The tracking converges on the Newton step, to the statics' position tolerance; its residual
# may be ten times the statics' (1e-8 of the weight, 1e-8 m of rope length: what a pose off by a
# quarter of the tolerance gives over 12 falls), so that a prediction shown from the last two
# equilibria is confirmed by one evaluation (statics.py, track_equilibrium).
TRACKING_TOLERANCES = (POSITION_TOLERANCE, 10.0 * FORCE_TOLERANCE)
CONTINUATION_STEP = 0.5  # m of hook height per continuation step
MIN_STEP = 1e-4  # s: below, the rope-length tolerance over the step squared
# (1e-10 m / h^2 times the mass) swamps the tension


@dataclass(frozen=True)
class Equilibrium:
    """A solved equilibrium: pose, tension, drum angle and the rope there."""

    com_position: np.ndarray
    orientation: np.ndarray  # (4,) x, y, z, w
    tension: float  # span-0 tension (N)
    drum_angle: float
    rope: np.ndarray  # rope buffer (compiled.RopeArrays names it)
    ratios: np.ndarray
    xi: np.ndarray  # the quasi-static generalised velocity used for friction
    iterations: int


def _finite_number(value: Any, name: str) -> float:
    """A real number (numpy scalars included, booleans refused), finite; else ConfigError."""
    # The step's hot path: a Python float is checked without the isinstance chain.
    if type(value) is float and value - value == 0.0:
        return value
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise ConfigError(name, value, "must be a finite number")
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the float range
        raise ConfigError(name, value, "must be a finite number") from None
    if not math.isfinite(number):
        raise ConfigError(name, value, "must be a finite number")
    return number


def _vector3(value: Any, name: str) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(name, value, "must be 3 finite numbers (m)") from None
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise ConfigError(name, value, "must be 3 finite numbers (m)")
    return array


def _unit_quaternion(value: Any, name: str) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(name, value, "must be a unit quaternion [x, y, z, w]") from None
    norm = float(np.linalg.norm(array)) if array.shape == (4,) else 0.0
    if array.shape != (4,) or not np.all(np.isfinite(array)) or abs(norm - 1.0) > 1e-6:
        raise ConfigError(name, value, "must be a unit quaternion [x, y, z, w]")
    return array / norm


class Simulator:
    """Steps a crane from drum-speed commands or a prescribed hoist height.

    Args:
        crane: the crane description (see :func:`crane_dynamics.load_crane`); its geometry is
            checked here (ConfigError), so a crane made with ``dataclasses.replace`` is too.
        track_equilibrium: compute the static equilibrium at the current drum angle after every
            step (``CraneState.static_position``); switch off for speed and call
            :meth:`equilibrium` when needed.
        integrator: how each step's ``dt`` is integrated (:mod:`crane_dynamics.model.integrator`):
            ``auto`` (default), ``suzuki``, ``substeps`` (sized for ``accuracy``), or ``rattle``,
            one second-order RATTLE step per ``dt`` (what a recording made with it replays bit
            for bit).
        accuracy: the hook position error (m) the sized integrators keep their estimate within
            (``CraneState.error_estimate``) over ``horizon`` seconds of simulated time.
        horizon: that time (s); past it, ``accuracy`` per ``horizon``.
    """

    def __init__(
        self,
        crane: Crane,
        track_equilibrium: bool = True,
        *,
        integrator: str = DEFAULT_INTEGRATOR,
        accuracy: float = DEFAULT_ACCURACY,
        horizon: float = DEFAULT_HORIZON,
    ):
        if not isinstance(crane, Crane):
            raise ConfigError("crane", type(crane).__name__, "must be a Crane (load_crane)")
        self.integrator, self.accuracy, self.horizon = check_integrator(
            integrator, accuracy, horizon
        )
        self._integrator: Integrator | None = None
        self._command = np.zeros(COMMAND_SIZE)
        self._brake_pending = False
        self._command[CMD_TRACK_TOLERANCE] = TRACKING_TOLERANCES[0]
        self._command[CMD_TRACK_RESIDUAL] = TRACKING_TOLERANCES[1]
        self.track_equilibrium = bool(track_equilibrium)
        self._set_crane(crane, keep_reference=False)
        if self.integrator != RATTLE:
            self._integrator = Integrator(self, self.integrator, self.accuracy, self.horizon)
        self._start_height = float(crane.block.start_position[2])
        self.reset()

    # ---------------------------------------------------------------- configuration

    def _set_crane(self, crane: Crane, keep_reference: bool) -> None:
        compiled = compile_crane(crane)
        model = compiled.model.copy()
        if keep_reference:
            # Same reeving (a load change): keep the rope's reference and any drum limits.
            old = self._model_views
            new = compiled.views(model)
            new.end_val[REF_BETA] = old.end_val[REF_BETA]
            new.pulley[SPLIT_BETA] = old.pulley[SPLIT_BETA]
            for slot in (LENGTH_REF, MAX_DRUM_SPEED, MAX_DRUM_ACCELERATION):
                new.body[slot] = old.body[slot]
        self.crane = crane
        self.compiled: CompiledCrane = compiled
        self.body = compiled.body
        self._model = model
        self._n, self._d = compiled.spans, compiled.drum_ends
        self._state_size = int(state_size(self._n, self._d))
        self._record_size = int(record_size(self._n, self._d))
        # The step's scratch, reused by every step (it holds nothing between them).
        self._work = np.empty(int(step_work_size(self._n, self._d)))
        # The step's compiled entry once it is loaded (the first step): its arguments are the
        # simulator's own float64 arrays, int counts and floats, always of the same types.
        self._step_kernel: Any = drive_step
        # Views into self._model (kept: cutting them costs microseconds per call).
        self._model_views: Any = model_views(model, self._n, self._d)
        self._constants = StateConstants.from_compiled(compiled)
        if self._integrator is not None:
            self._integrator.refresh()

    @property
    def accuracy_met(self) -> bool | None:
        """Whether the error estimate since the reset is within ``accuracy`` (per
        ``horizon`` once past it); None for ``integrator="rattle"``, which estimates none."""
        return None if self._integrator is None else self._integrator.accuracy_met()

    @property
    def integrator_settings(self) -> dict[str, Any]:
        """What a recording needs to make the same steps again: the integrator's name, the
        accuracy (m) and the horizon (s)."""
        return {"integrator": self.integrator, "accuracy": self.accuracy, "horizon": self.horizon}

    @property
    def track_equilibrium(self) -> bool:
        """Whether each step also tracks the static equilibrium (may be switched any time)."""
        return self._tracking

    @track_equilibrium.setter
    def track_equilibrium(self, value: bool) -> None:
        self._tracking = bool(value)  # read by every step, without numpy
        self._command[CMD_TRACK] = 1.0 if value else 0.0

    @property
    def span_names(self) -> tuple[str, ...]:
        return self.crane.span_names

    @property
    def pulley_ids(self) -> tuple[str, ...]:
        return self.crane.pulley_ids

    @property
    def state(self) -> CraneState:
        """The last good state."""
        return self._state

    @property
    def max_drum_speed(self) -> float:
        return float(self._model_views.body[MAX_DRUM_SPEED])

    @property
    def max_drum_acceleration(self) -> float:
        return float(self._model_views.body[MAX_DRUM_ACCELERATION])

    def set_load_mass(self, mass: float) -> None:
        """Change the load (kg) now, e.g. when a load is picked up; the pose is kept.

        Raises ConfigError for a negative or non-finite mass.
        """
        mass = _finite_number(mass, "load.mass")
        crane = with_load_mass(self.crane, mass)
        state = self._views()
        old_offset = matrix(state.orientation) @ self.body.centre_of_mass
        omega = state.xi[3:6].copy()
        centroid = state.com - old_offset
        centroid_velocity = state.velocity - np.cross(omega, old_offset)
        self._set_crane(crane, keep_reference=True)
        rotation = matrix(state.orientation)
        offset = rotation @ self.body.centre_of_mass
        buffer = self._buffer.copy()
        views = StateArrays(buffer, self._n, self._d)
        views.com[:] = centroid + offset
        views.velocity[:] = centroid_velocity + np.cross(omega, offset)
        views.xi[:3] = views.velocity
        views.momentum[:] = rotation @ self.body.inertia @ rotation.T @ omega
        views.fixed[STATIC_VALID] = 0.0
        views.fixed[STATIC_INVERSE_VALID] = 0.0
        rope = self._refresh(buffer, self.compiled.rope_arrays(self._rope).beta)
        self._commit(buffer, rope, track=self.track_equilibrium)

    def set_drum_limits(
        self, max_speed: float | None = None, max_acceleration: float | None = None
    ) -> None:
        """Override the drum's speed (rad/s) and acceleration (rad/s^2) limits."""
        values = {}
        for name, value in (
            ("drum.max_speed", max_speed),
            ("drum.max_acceleration", max_acceleration),
        ):
            if value is not None:
                number = _finite_number(value, name)
                if number <= 0.0:
                    raise ConfigError(name, value, "must be a positive number")
                values[name] = number
        scalars = self._model_views.body
        if "drum.max_speed" in values:
            scalars[MAX_DRUM_SPEED] = values["drum.max_speed"]
        if "drum.max_acceleration" in values:
            scalars[MAX_DRUM_ACCELERATION] = values["drum.max_acceleration"]

    # ---------------------------------------------------------------- reset

    def reset(
        self, hook_position: Any = None, at_equilibrium: bool = False, hook_orientation: Any = None
    ) -> CraneState:
        """Start at rest, the drum at angle 0.

        The rope's length is fixed by the block at ``hook_position`` (centroid, m; default the
        config's start) and ``hook_orientation`` (unit quaternion x, y, z, w; default the block
        axes along the world's). With ``at_equilibrium`` the block starts instead at the
        equilibrium reached with that rope (holding), which is what a settled crane looks like.
        Raises ConfigError if no rope can be reeved there, SolverFault if no equilibrium.
        """
        if self._integrator is not None:
            self._integrator.reset()
        travel = self.crane.travel
        carrier = (travel.bridge_start, travel.trolley_start)
        if hook_position is None:
            centroid = from_trolley_frame(
                np.array(self.crane.block.start_position, dtype=float), *carrier
            )
        else:
            centroid = _vector3(hook_position, "hook_position")
        # Block axes along the trolley's unless given.
        orientation = rotate(np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, 0.0, carrier[0]]))
        if hook_orientation is not None:
            orientation = _unit_quaternion(hook_orientation, "hook_orientation")
        compiled = self.compiled
        model = self._model_views
        rotation = matrix(orientation)
        com = centroid + rotation @ self.body.centre_of_mass
        try:
            # Each drum entry on the turn nearest angle 0 (in [-pi, pi)): an entry at 0 is
            # not a rounding away from 2 pi, a turn of rope off the closed form's [0, 2 pi).
            beta = compiled.closed_form(rotation, centroid, carrier, np.zeros((2, self._n)))
            model.end_val[REF_BETA][:] = 0.0
            model.body[LENGTH_REF] = 0.0
            # The drum entries' axial positions depend on their angles relative to the
            # reference: solve from the closed form's angles, then once more from the solution,
            # so that the reference is the solved entry itself.
            for _ in range(2):
                model.end_val[REF_BETA][:] = beta
                rope = compiled.evaluate(
                    rotation, centroid, 0.0, beta, com, model=self._model, carrier=carrier
                )
                beta = rope.beta.copy()
            model.end_val[REF_BETA][:] = beta
            rope = compiled.evaluate(
                rotation, centroid, 0.0, beta, com, model=self._model, carrier=carrier
            )
        except TangentError as exc:
            raise ConfigError("hook_position", centroid.tolist(), str(exc)) from None
        model.body[LENGTH_REF] = float(
            rope.lengths.sum() + model.pulley[PULLEY_RADIUS] @ rope.wraps
        )
        split_angles(model, rope_views(rope.buffer, self._n, self._d), model.pulley[SPLIT_BETA])
        self._start_height = float(centroid[2])
        buffer = np.zeros(state_size(self._n, self._d))
        views = StateArrays(buffer, self._n, self._d)
        views.com[:] = com
        views.orientation[:] = orientation
        views.ratios[:] = 1.0
        views.fixed[BRIDGE_ANGLE], views.fixed[TROLLEY_POSITION] = carrier
        self._command[CMD_BRAKE] = 0.0
        self._brake_pending = False
        guess = rope.beta.copy()
        if model.body[COMPLIANCE] > 0.0:
            # An elastic rope is as long, unstretched, as it is here less the stretch of the
            # tension that holds the block at rest here (so a start at rest is one).
            rest = self.compiled.rope_arrays(self._refresh(buffer, guess, elastic=False))
            strain = model.body[COMPLIANCE] * views.fixed[TENSION] * views.ratios
            model.body[LENGTH_REF] -= float(self._segments(rest) @ (strain / (1.0 + strain)))
        if at_equilibrium:
            eq = self._solve(
                buffer,
                drum_angle=0.0,
                hook_height=None,
                drum_speed=0.0,
                tolerances=(POSITION_TOLERANCE, FORCE_TOLERANCE),
            )
            views.com[:] = eq.com_position
            views.orientation[:] = eq.orientation
            guess = self.compiled.rope_arrays(eq.rope).beta.copy()
        rope_buffer = self._refresh(buffer, guess)
        if model.body[COMPLIANCE] > 0.0:
            # Each segment holds the unstretched rope its tension stretches to its length.
            rest = self.compiled.rope_arrays(rope_buffer)
            strain = model.body[COMPLIANCE] * views.fixed[TENSION] * views.ratios
            views.unstretched[:] = self._segments(rest) / (1.0 + strain)
            views.fixed[WOUND_NOW] = float(rest.wound.sum())
            # The rope on the drum at the start (the reset's reference turn and this pose's
            # entry angles) is counted as wound unstretched: its stretch starts at 0.
            views.fixed[WOUND_MATERIAL] = views.fixed[WOUND_NOW]
        # A start the rope cannot hold (above the trolley: the at-rest tension is negative; the
        # block in the fixed pulleys; the drum out of rope) is a fault of the start itself.
        status, where, value = check_faults(
            self._model_views,
            state_views(buffer, self._n, self._d),
            rope_views(rope_buffer, self._n, self._d),
        )
        if status != STEP_OK:
            self._raise_fault(status, where, value, 0.0, None)
        self._commit(buffer, rope_buffer, track=self.track_equilibrium)
        return self._state

    def _refresh(
        self, buffer: np.ndarray, beta_guess: np.ndarray, elastic: bool = True
    ) -> np.ndarray:
        """The rope, friction ratios, block force and tension at the buffer's pose: the one
        that holds the block at rest, or (``elastic``, an elastic rope) the one its stretch
        gives. Returns the rope buffer."""
        views = StateArrays(buffer, self._n, self._d)
        rotation = matrix(views.orientation)
        centroid = views.com - rotation @ self.body.centre_of_mass
        rope_buffer = self.compiled.evaluate_buffer(
            rotation,
            centroid,
            views.fixed[DRUM_ANGLE],
            beta_guess,
            views.com,
            model=self._model,
            carrier=(views.fixed[BRIDGE_ANGLE], views.fixed[TROLLEY_POSITION]),
        )
        rope = self.compiled.rope_arrays(rope_buffer)
        inverse = rotation @ self.body.inertia_inverse @ rotation.T
        views.xi[:3] = views.velocity
        views.xi[3:6] = inverse @ views.momentum
        views.xi[6] = views.fixed[DRUM_SPEED_NOW]
        kernel_rope = rope_views(rope_buffer, self._n, self._d)
        body = self._model_views.body
        tension_ratios(kernel_rope, views.xi, body[EFFICIENCY], body[SMOOTHING], views.ratios)
        block_force(kernel_rope, views.ratios, views.wrench)
        views.fixed[DRUM_TORQUE] = drum_torque(kernel_rope, views.ratios)
        views.pulley_speeds[:] = rope.pulley_speed_rate @ views.xi
        views.beta_speed[:] = rope.beta_rate @ views.xi
        # The tension that keeps the rope-length acceleration zero (velocity terms neglected:
        # exact at rest, which is where this is used).
        jac = rope.jacobian[:6]
        mobility = np.concatenate((views.wrench[:3] / self.body.mass, inverse @ views.wrench[3:]))
        gravity = np.array([0.0, 0.0, -self.crane.gravity])
        views.fixed[TENSION] = float(-(jac[:3] @ gravity) / (jac @ mobility))
        views.fixed[STRETCH] = 0.0
        if body[COMPLIANCE] > 0.0 and elastic:
            self._elastic_tension(views, rope)
            block_force(kernel_rope, views.ratios, views.wrench)
            views.fixed[DRUM_TORQUE] = drum_torque(kernel_rope, views.ratios)
        return rope_buffer

    def _segments(self, rope: RopeArrays) -> np.ndarray:
        """(n,) the rope segments' geometric lengths (m), the elastic rope's unit of stretch
        (tension.segment_lengths)."""
        lengths = np.empty(self._n)
        segment_lengths(self._model_views, rope_views(rope.buffer, self._n, self._d), lengths)
        return lengths

    def _elastic_tension(self, views: StateArrays, rope: RopeArrays) -> None:
        """The elastic rope's tensions at the buffer's pose: each segment's stretch over its
        unstretched rope (a state that has it), or, at a reset, the uniform tension whose
        stretch takes up the rope-length residual (Hooke's law, solved by Newton)."""
        compliance = float(self._model_views.body[COMPLIANCE])
        lengths = self._segments(rope)
        if views.unstretched.sum() > 0.0:  # a state of segments (after its reset)
            tensions = (lengths / views.unstretched - 1.0) / compliance
            views.fixed[TENSION] = float(tensions[0])
            views.ratios[:] = tensions / tensions[0]
            views.fixed[STRETCH] = float(
                (lengths - views.unstretched).sum()
                + views.fixed[WOUND_NOW]
                - views.fixed[WOUND_MATERIAL]
            )
            return
        weights = lengths * views.ratios
        tension = rope.residual / (compliance * float(weights.sum()))
        for _ in range(4):
            strain = compliance * tension * views.ratios
            value = float(lengths @ (strain / (1.0 + strain))) - rope.residual
            slope = float(compliance * (weights @ (1.0 / (1.0 + strain) ** 2)))
            tension -= value / slope
        views.fixed[TENSION] = tension
        strain = compliance * tension * views.ratios
        views.fixed[STRETCH] = float(lengths @ (strain / (1.0 + strain)))

    # ---------------------------------------------------------------- stepping

    def step(
        self, drum_speed: float, dt: float, trolley_speed: float = 0.0, bridge_speed: float = 0.0
    ) -> CraneState:
        """Advance ``dt`` seconds with the drum following ``drum_speed`` (rad/s, + hoists), the
        trolley ``trolley_speed`` (m/s along the bridge) and the bridge ``bridge_speed``
        (rad/s about the world z axis).

        Each request is clamped to its speed limit and followed within its acceleration limit
        (the trolley also stops before the ends of its range); a braked drum ignores its
        request. Returns the new state; raises a CraneFault subclass on a fault, keeping the
        last good state.
        """
        # The node's and the studies' hot path: Python floats, finite (x - x is 0.0 only for
        # a finite x), checked in one expression; anything else gets the full checks below.
        if not (
            type(drum_speed) is float
            and type(dt) is float
            and type(trolley_speed) is float
            and type(bridge_speed) is float
            and drum_speed - drum_speed == 0.0
            and trolley_speed - trolley_speed == 0.0
            and bridge_speed - bridge_speed == 0.0
            and MIN_STEP <= dt < math.inf
        ):
            drum_speed, dt = self._checked_drum(drum_speed, dt)
            trolley_speed, bridge_speed = self._checked_travel(trolley_speed, bridge_speed)
        return self._advance(0.0, drum_speed, dt, trolley_speed, bridge_speed)

    def step_hoist(
        self,
        height: float,
        dt: float,
        hoist_speed: float | None = None,
        trolley_speed: float = 0.0,
        bridge_speed: float = 0.0,
    ) -> CraneState:
        """Advance ``dt`` seconds with the hook centroid prescribed at ``height`` (m, world z).

        The drum angle and speed become outcomes (the paper's Section 7 case). ``hoist_speed``
        (m/s) is the height's rate at the end of the step; by default the mean rate over it.
        A drive that would need the drum beyond its speed limit is a DrumLimitFault.
        """
        dt = self._command_hoist(height, dt, hoist_speed)
        trolley_speed, bridge_speed = self._checked_travel(trolley_speed, bridge_speed)
        return self._advance(1.0, 0.0, dt, trolley_speed, bridge_speed)

    @staticmethod
    def _checked_travel(trolley_speed: Any, bridge_speed: Any) -> tuple[float, float]:
        return (
            _finite_number(trolley_speed, "trolley_speed"),
            _finite_number(bridge_speed, "bridge_speed"),
        )

    def emergency_stop(self) -> None:
        """Engage the hoist brake: from the next step the drum decelerates at the brake's
        ``drum.brake_deceleration`` to rest and is held there, whatever it is asked, until
        :meth:`release_brake` or :meth:`reset`. The trolley and the bridge are not braked."""
        self._command[CMD_BRAKE] = 1.0
        self._brake_pending = True

    def release_brake(self) -> None:
        """Release the hoist brake from the next step (the drum follows its requests again)."""
        self._command[CMD_BRAKE] = -1.0
        self._brake_pending = True

    @property
    def brake_engaged(self) -> bool:
        """The brake holds the drum, or will from the next step."""
        pending = self._command[CMD_BRAKE]
        return pending > 0.5 or (pending > -0.5 and self._buffer[BRAKE] > 0.5)

    @property
    def max_trolley_speed(self) -> float:
        return float(self._model_views.body[MAX_TROLLEY_SPEED])

    @property
    def max_bridge_speed(self) -> float:
        return float(self._model_views.body[MAX_BRIDGE_SPEED])

    def _carrier(
        self, buffer: np.ndarray | None = None, acceleration: np.ndarray | None = None
    ) -> np.ndarray:
        """The statics' carrier: the trolley's pose in ``buffer`` (default: now) and the field
        the block hangs in (gravity minus the trolley's ``acceleration``, m/s^2)."""
        buffer = self._buffer if buffer is None else buffer
        carrier = np.zeros(CARRIER_SIZE)
        carrier[CARRIER_BRIDGE] = buffer[BRIDGE_ANGLE]
        carrier[CARRIER_TROLLEY] = buffer[TROLLEY_POSITION]
        carrier[CARRIER_FIELD + 2] = -self.crane.gravity
        carrier[CARRIER_MATERIAL] = float(StateArrays(buffer, self._n, self._d).unstretched.sum())
        carrier[CARRIER_WOUND] = buffer[WOUND_NOW]
        if acceleration is not None:
            carrier[CARRIER_FIELD : CARRIER_FIELD + 3] -= acceleration
        return carrier

    def _check_dt(self, dt: Any) -> float:
        dt = _finite_number(dt, "dt")
        if not dt >= MIN_STEP:
            raise ConfigError("dt", dt, f"must be at least {MIN_STEP:g} s")
        return dt

    def _checked_drum(self, drum_speed: Any, dt: Any) -> tuple[float, float]:
        # The step applies the drum's limits; here only what the kernel could not word.
        return _finite_number(drum_speed, "drum_speed"), self._check_dt(dt)

    def _command_hoist(self, height: Any, dt: Any, hoist_speed: Any) -> float:
        """Writes the prescribed height and its rate into the command; returns the checked
        ``dt``. (One command array serves every step: the kernel keeps none of it.)"""
        if self._model_views.body[COMPLIANCE] > 0.0:
            # The paper's prescribed height holds the hook with an inextensible rope; on an
            # elastic one the hook's height is the drum's and the rope's spring's outcome.
            raise ConfigError(
                "rope.axial_stiffness",
                self.crane.rope.axial_stiffness,
                "a prescribed hook height needs the inextensible rope: drive "
                "the drum (step) instead",
            )
        height = _finite_number(height, "height")
        dt = self._check_dt(dt)
        if hoist_speed is None:
            hoist_speed = (height - self._centroid_height()) / dt
        else:
            hoist_speed = _finite_number(hoist_speed, "hoist_speed")
        command = self._command
        command[CMD_HEIGHT] = height
        command[CMD_HOIST_SPEED] = hoist_speed
        return dt

    def _centroid_height(self) -> float:
        """The block centroid's z now (cheaper than building the state's hook position)."""
        x, y, z, w = self._buffer[ORIENTATION : ORIENTATION + 4]
        c = self.body.centre_of_mass
        offset_z = (
            2.0 * (x * z - y * w) * c[0]
            + 2.0 * (y * z + x * w) * c[1]
            + (1.0 - 2.0 * (x * x + y * y)) * c[2]
        )
        return float(self._buffer[COM + 2] - offset_z)

    def _advance(
        self,
        hoist_mode: float,
        drum_speed: float,
        dt: float,
        trolley_speed: float,
        bridge_speed: float,
    ) -> CraneState:
        if self._integrator is not None:
            record = self._integrator.advance(
                hoist_mode, drum_speed, dt, trolley_speed, bridge_speed
            )
            if self._brake_pending:
                self._command[CMD_BRAKE] = 0.0  # engaged or released: the state holds it now
                self._brake_pending = False
            self._commit_record(record, self._tracking)
            return self._state
        old = self._record
        # Zeroed, so that a record is reproducible to the bit in every slot, unused included.
        record = np.zeros(self._record_size)
        command = self._command
        kernel = self._step_kernel
        # The arguments are written out, not packed once into a tuple: packing costs 85 ns a
        # step (1 % of it); the first call's copy below only loads the compiled entry.
        status, where, value = kernel(
            self._model,
            self._n,
            self._d,
            old,
            record,
            command,
            self._work,
            hoist_mode,
            drum_speed,
            dt,
            trolley_speed,
            bridge_speed,
        )
        if kernel is drive_step:
            self._step_kernel = direct_entry(
                drive_step,
                self._model,
                self._n,
                self._d,
                old,
                record,
                command,
                self._work,
                hoist_mode,
                drum_speed,
                dt,
                trolley_speed,
                bridge_speed,
            )
        if status:  # STEP_OK is 0
            self._raise_fault(status, where, value, float(old[T] + dt), self._state)
        if hoist_mode:
            speed = record[DRUM_SPEED_NOW]
            if abs(speed) > self.max_drum_speed * (1.0 + 1e-9):
                raise DrumLimitFault(
                    f"hoist-height drive needs the drum at {speed:.3f} rad/s at t = "
                    f"{old[T] + dt:.4f} s, beyond its limit "
                    f"{self.max_drum_speed:.3f} rad/s",
                    self._state,
                )
        if self._brake_pending:
            command[CMD_BRAKE] = 0.0  # engaged or released: the state holds it now
            self._brake_pending = False
        self._commit_record(record, self._tracking)
        return self._state

    def _raise_fault(
        self, status: int, where: int, value: float, t: float, last: CraneState | None
    ) -> None:
        names = self.span_names
        if status == STEP_SLACK_ROPE:
            raise SlackRopeFault(
                f"slack rope at t = {t:.4f} s: span {names[where]} tension {value:.1f} N", last
            )
        if status == STEP_TWO_BLOCK:
            clearance = self.crane.limits.two_block_clearance
            raise TwoBlockFault(
                f"two-blocking at t = {t:.4f} s: span {names[where]} rims "
                f"{value:.3f} m apart (clearance {clearance:.3f} m)",
                last,
            )
        if status in (STEP_OUT_OF_ROPE, STEP_OUT_OF_GROOVES):
            end_id = self.compiled.drum_end_ids[where]
            if status == STEP_OUT_OF_ROPE:
                dead = self._model_views.drum[DEAD_WRAPS, where]
                raise DrumLimitFault(
                    f"drum end {end_id} out of rope at t = {t:.4f} s: "
                    f"{value:.2f} turns left, {dead:g} dead wraps required",
                    last,
                )
            raise DrumLimitFault(
                f"drum end {end_id} out of grooves at t = {t:.4f} s: entry at axial {value:.3f} m",
                last,
            )
        reason = {
            STEP_TANGENT_FAILED: lambda: (
                f"span {names[where] if where >= 0 else '?'}: "
                f"{TANGENT_MESSAGES.get(int(value), 'tangent failure')}"
            ),
            STEP_CONSTRAINT_NOT_CONVERGED: lambda: (
                f"rope-length constraint did not converge (residual {value:.3g} m)"
            ),
            STEP_VELOCITY_NOT_CONVERGED: lambda: (
                f"velocity stage did not converge (residual {value:.3g})"
            ),
            STEP_SINGULAR: lambda: "velocity stage: singular system",
            STEP_WORK_TOO_SMALL: lambda: f"work buffer of {value:.0f} values is too small",
        }.get(status, lambda: "non-finite state")()
        raise SolverFault(f"solver failure at t = {t:.4f} s: {reason}", last)

    def _commit(self, buffer: np.ndarray, rope: np.ndarray, track: bool) -> None:
        """Make a state buffer and its rope buffer (copied into one record) the current
        state."""
        self._commit_record(np.concatenate((buffer, rope)), track)

    def _commit_record(self, record: np.ndarray, track: bool) -> None:
        # The state buffer comes first in a record: its slots index the record itself.
        if track and record[STATIC_VALID] < 0.5:
            self._track(record[: self._state_size])
        self._record = record
        self._state: CraneState = lazy_state(self._constants, record, track, self._start_height)
        integrator = self._integrator
        if integrator is not None:
            # What the step took and how far off it may be (CraneState.internal_steps, ...).
            self._state.__dict__["_integration"] = (
                integrator.steps,
                integrator.position_bound,
                integrator.orientation_bound,
                integrator.step_peaks,
            )

    @property
    def _buffer(self) -> np.ndarray:
        """The current state buffer (a view of the current record)."""
        return self._record[: self._state_size]

    @property
    def _rope(self) -> np.ndarray:
        """The current rope buffer (a view of the current record)."""
        return self._record[self._state_size :]

    def _views(self) -> StateArrays:
        return StateArrays(self._buffer, self._n, self._d)

    # ---------------------------------------------------------------- statics

    def _track(self, buffer: np.ndarray) -> None:
        """The static pose at the buffer's drum angle and speed, where the kernel's tracking
        (a prediction from the last two, usually confirmed by one evaluation) did not find it:
        solved from the plumb guess. Both converge to the same tolerance, so the result does
        not depend on the path. If none is found the state shows NaN; the dynamics go on."""
        try:
            self._solve(
                buffer,
                drum_angle=float(buffer[DRUM_ANGLE]),
                hook_height=None,
                drum_speed=float(buffer[DRUM_SPEED_NOW]),
                tolerances=TRACKING_TOLERANCES,
            )
        except SolverFault:
            buffer[STATIC_VALID] = 0.0

    def _centroid_pose(self, eq: Equilibrium) -> tuple[np.ndarray, np.ndarray]:
        return eq.com_position - matrix(eq.orientation) @ self.body.centre_of_mass, eq.orientation

    def _solve(
        self,
        buffer: np.ndarray,
        *,
        drum_angle: float | None,
        hook_height: float | None,
        drum_speed: float,
        tolerances: tuple[float, float],
        hoist_speed: float = 0.0,
        acceleration: np.ndarray | None = None,
    ) -> Equilibrium:
        """Equilibrium at a drum angle or hook height from the plumb guess, with continuation
        from the start height as the last resort; it becomes the buffer's tracked equilibrium.
        The trolley stands where the buffer has it, accelerating at ``acceleration`` (m/s^2,
        world; default at rest). Raises SolverFault."""
        views = StateArrays(buffer, self._n, self._d)
        height_mode = hook_height is not None
        carrier = self._carrier(buffer, acceleration)
        guess = self._plumb_guess(views, drum_angle, hook_height, carrier)
        eq = None
        if guess is not None:
            eq = self._solve_from(
                *guess, hook_height, drum_speed, hoist_speed, tolerances, views, carrier
            )
        if eq is None:
            eq = self._continuation(
                views, drum_angle, hook_height, drum_speed, hoist_speed, tolerances, carrier
            )
        if eq is None:
            target = (
                f"hook height {hook_height:.4f} m"
                if height_mode
                else f"drum angle {drum_angle:.4f} rad"
            )
            raise SolverFault(
                f"static equilibrium not found at {target} (residual "
                f"{self._last_static_residual:.3g} of the weight)",
                getattr(self, "_state", None),
            )
        views.fixed[PREVIOUS_VALID] = 0.0
        views.fixed[OLDER_VALID] = 0.0
        views.fixed[OLDEST_VALID] = 0.0
        return eq

    def _solve_from(
        self,
        com: np.ndarray,
        orientation: np.ndarray,
        tension: float,
        drum_angle: float,
        beta: np.ndarray,
        hook_height: float | None,
        drum_speed: float,
        hoist_speed: float,
        tolerances: tuple[float, float],
        views: StateArrays,
        carrier: np.ndarray,
    ) -> Equilibrium | None:
        """Newton from one guess (a fresh Jacobian); None if it does not converge. On success
        the result is written to the buffer's tracked equilibrium."""
        rope = self.compiled.new_rope()
        ratios = np.empty(self._n)
        xi = np.empty(7)
        solution = np.zeros(8)
        start = np.zeros(8)
        start[6] = tension
        start[7] = drum_angle
        status, iterations, worst, inverse_valid = solve_equilibrium(
            self._model,
            self._n,
            self._d,
            np.asarray(com, dtype=float),
            np.asarray(orientation, dtype=float),
            start,
            np.ascontiguousarray(beta, dtype=float),
            hook_height is not None,
            float(drum_angle),
            0.0 if hook_height is None else float(hook_height),
            float(drum_speed),
            float(hoist_speed),
            carrier,
            tolerances[0],
            tolerances[1],
            views.static_inverse,
            False,
            rope,
            ratios,
            xi,
            solution,
            self._work,
        )
        views.fixed[STATIC_INVERSE_VALID] = 1.0 if inverse_valid and hook_height is None else 0.0
        self._last_static_residual = worst
        if status != STATIC_OK:
            return None
        com_out = np.asarray(com, dtype=float) + solution[:3]
        orientation_out = rotate(np.asarray(orientation, dtype=float), solution[3:6])
        angle = solution[7] if hook_height is not None else drum_angle
        eq = Equilibrium(
            com_out,
            orientation_out,
            float(solution[6]),
            float(angle),
            rope,
            ratios,
            xi,
            int(iterations),
        )
        views.static_com[:] = com_out
        views.static_orientation[:] = orientation_out
        views.static_beta[:] = self.compiled.rope_arrays(rope).beta
        views.fixed[STATIC_TENSION] = eq.tension
        views.fixed[STATIC_DRUM_ANGLE] = eq.drum_angle
        views.fixed[STATIC_BRIDGE] = carrier[CARRIER_BRIDGE]
        views.fixed[STATIC_TROLLEY] = carrier[CARRIER_TROLLEY]
        views.fixed[STATIC_DRUM_SPEED] = drum_speed
        views.fixed[STATIC_VALID] = 1.0
        views.fixed[SHOWN_COM : SHOWN_COM + 3] = com_out
        views.fixed[SHOWN_ORIENTATION : SHOWN_ORIENTATION + 4] = orientation_out
        views.fixed[STATIC_CURVATURE] = math.inf  # not measured: the next step solves
        views.fixed[STATIC_THIRD] = math.inf
        views.fixed[STATIC_FOURTH] = math.inf
        views.fixed[STATIC_RUN] = 1.0  # the point alone: no predictor yet
        views.fixed[STATIC_TIME] = views.fixed[T]
        return eq

    def _plumb_guess(
        self,
        views: StateArrays,
        drum_angle: float | None,
        hook_height: float | None,
        carrier: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, float, float, np.ndarray] | None:
        """A pose that does not depend on the current one: block level, its pulleys under the
        fixed ones (block and trolley axes alike), at the hook height (the drum angle found
        from the rope length) or at the height the rope length gives at the drum angle. None
        if no rope fits there."""
        compiled = self.compiled
        model = self._model_views
        # Every node's circle centre once: end A of each span, plus end B of the last one.
        centres = np.vstack((model.end_vec[CENTRE, 0], model.end_vec[CENTRE, 1, -1:]))
        moving = np.append(model.end_val[ON_BLOCK, 0], model.end_val[ON_BLOCK, 1, -1]) > 0.5
        pulleys = np.zeros(len(moving), dtype=bool)
        pulleys[1:-1] = True
        fixed_x = centres[pulleys & ~moving, :2]
        moving_x = centres[pulleys & moving, :2]
        centroid = np.zeros(3)
        if len(fixed_x) and len(moving_x):
            centroid[:2] = fixed_x.mean(axis=0) - moving_x.mean(axis=0)
        pose = (float(carrier[CARRIER_BRIDGE]), float(carrier[CARRIER_TROLLEY]))
        centroid = from_trolley_frame(centroid, *pose)
        orientation = rotate(np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.0, 0.0, pose[0]]))
        rotation = matrix(orientation)
        offset = rotation @ self.body.centre_of_mass
        if hook_height is not None:
            centroid[2] = hook_height
            angle = float(views.fixed[DRUM_ANGLE])
        else:
            # The height only starts a 1-D root find of the rope length, which is monotonic.
            centroid[2] = float(views.com[2] - offset[2])
            assert drum_angle is not None
            angle = float(drum_angle)
        try:
            beta = compiled.closed_form(rotation, centroid, pose, model.end_val[REF_BETA])
            for _ in range(30):
                rope = compiled.evaluate(
                    rotation,
                    centroid,
                    angle,
                    beta,
                    centroid + offset,
                    model=self._model,
                    carrier=pose,
                )
                beta = rope.beta.copy()
                residual = rope.residual
                if abs(residual) < 1e-9:
                    break
                if hook_height is not None:
                    angle -= residual / float(rope.jacobian[6])
                else:
                    centroid[2] -= residual / float(rope.jacobian[2])
                    if abs(residual) > 1e-3:
                        beta = compiled.closed_form(
                            rotation, centroid, pose, model.end_val[REF_BETA]
                        )
        except TangentError:
            return None
        # At rest every span carries the same tension, whose force is -T times the gradient.
        lift = -float(rope.jacobian[2])
        weight = self.body.mass * self.crane.gravity
        tension = weight / lift if lift > 0.0 else weight / self._n
        return centroid + offset, orientation, tension, angle, beta

    def _continuation(
        self,
        views: StateArrays,
        drum_angle: float | None,
        hook_height: float | None,
        drum_speed: float,
        hoist_speed: float,
        tolerances: tuple[float, float],
        carrier: np.ndarray,
    ) -> Equilibrium | None:
        """Walk the hook height from the start in CONTINUATION_STEP steps to the target."""
        start = self._plumb_guess(views, None, self._start_height, carrier)
        if start is None:
            return None
        eq = self._solve_from(*start, self._start_height, 0.0, 0.0, tolerances, views, carrier)
        if eq is None:
            return None
        target = hook_height
        if target is None:
            assert drum_angle is not None
            # The height that the drum angle gives, to first order from the start.
            rope = self.compiled.rope_arrays(eq.rope)
            target = self._start_height - float(rope.jacobian[6]) * (
                drum_angle - eq.drum_angle
            ) / float(rope.jacobian[2])
        heights = np.linspace(
            self._start_height,
            target,
            max(2, int(abs(target - self._start_height) / CONTINUATION_STEP) + 2),
        )[1:]
        for z in heights:
            beta = self.compiled.rope_arrays(eq.rope).beta.copy()
            eq = self._solve_from(
                eq.com_position
                + np.array([0.0, 0.0, z - (eq.com_position[2] - self.body.centre_of_mass[2])]),
                eq.orientation,
                eq.tension,
                eq.drum_angle,
                beta,
                z,
                0.0,
                0.0,
                tolerances,
                views,
                carrier,
            )
            if eq is None:
                return None
        if hook_height is None or drum_speed != 0.0 or hoist_speed != 0.0:
            beta = self.compiled.rope_arrays(eq.rope).beta.copy()
            eq = self._solve_from(
                eq.com_position,
                eq.orientation,
                eq.tension,
                eq.drum_angle if drum_angle is None else drum_angle,
                beta,
                hook_height,
                drum_speed,
                hoist_speed,
                tolerances,
                views,
                carrier,
            )
        return eq

    def modes(self, hook_height: float | None = None) -> Modes:
        """Small-oscillation modes of this rope about its equilibrium at ``hook_height`` (m), or
        at the current drum angle (:mod:`crane_dynamics.model.modes`)."""
        return simulator_modes(self, hook_height)

    def drum_angle_range(self) -> tuple[float, float]:
        """The drum angles (rad) between running out of rope (the dead wraps) and out of
        grooves, for every drum end, from the entries' axial travel of one pitch per turn."""
        drum = self._model_views.drum
        low, high = -math.inf, math.inf
        for j in range(self._d):
            travel = drum[TRAVEL, j]
            anchor = drum[GROOVE_LOW, j] if travel > 0 else drum[GROOVE_HIGH, j]
            free_end = drum[GROOVE_HIGH, j] if travel > 0 else drum[GROOVE_LOW, j]
            per_radian = abs(drum[AXIAL_PER_RADIAN, j])
            start = drum[AXIAL_START, j]
            pitch = self.crane.drum.groove_pitch
            low = max(low, -(abs(start - anchor) - drum[DEAD_WRAPS, j] * pitch) / per_radian)
            high = min(high, abs(free_end - start) / per_radian)
        return low, high

    def reachable_heights(self, margin: float = 0.01) -> tuple[float, float]:
        """The lowest and highest hook heights (m) at which the block can hang in equilibrium:
        between the drum's limits (:meth:`drum_angle_range`, ``margin`` rad inside) and, at the
        top, the two-block clearance (found by bisection to 1 mm)."""
        low_angle, high_angle = self.drum_angle_range()
        lowest = float(
            self.equilibrium(drum_angle=low_angle + margin, drum_speed=0.0).hook_position[2]
        )
        highest = float(
            self.equilibrium(drum_angle=high_angle - margin, drum_speed=0.0).hook_position[2]
        )
        if self._two_block_gap(highest) >= self.crane.limits.two_block_clearance:
            return lowest, highest
        below, above = self._start_height, highest
        while above - below > 1e-3:
            middle = 0.5 * (below + above)
            if self._two_block_gap(middle) >= self.crane.limits.two_block_clearance:
                below = middle
            else:
                above = middle
        return lowest, below

    def _two_block_gap(self, hook_height: float) -> float:
        """The smallest rim gap (m) between a block circle and the trolley circle it is reeved
        to, at the equilibrium at that hook height."""
        rest = self.equilibrium(hook_height=hook_height, drum_speed=0.0)
        rotation = matrix(rest.hook_orientation)
        com = rest.hook_position + rotation @ self.body.centre_of_mass
        carrier = (rest.bridge_angle, rest.trolley_position)
        rope = self.compiled.evaluate(
            rotation,
            rest.hook_position,
            rest.drum_angle,
            self.compiled.closed_form(
                rotation, rest.hook_position, carrier, self._model_views.end_val[REF_BETA]
            ),
            com,
            model=self._model,
            carrier=carrier,
        )
        pairs = self._model_views.end_val[BLOCK_PAIR, 0] > 0.5
        radii = self._model_views.end_val[RADIUS]
        gaps = np.linalg.norm(rope.centres[0] - rope.centres[1], axis=-1) - radii.sum(0)
        return float(gaps[pairs].min()) if pairs.any() else math.inf

    def equilibrium(
        self,
        drum_angle: float | None = None,
        hook_height: float | None = None,
        drum_speed: float | None = None,
        *,
        tolerances: tuple[float, float] = (POSITION_TOLERANCE, FORCE_TOLERANCE),
        acceleration: Any = None,
    ) -> CraneState:
        """The static equilibrium at ``drum_angle`` (default: the current one) or at the hook
        centroid height ``hook_height``, as a CraneState at rest.

        The friction steps are those of a quasi-static lift at ``drum_speed`` (default: the
        current drum speed); with a hook height, of a lift at the drum speed that gives the
        current hoist speed. ``tolerances`` are the Newton step (m, rad) and the force
        residual (relative to the weight) at which it stops. It converges from any state for
        every height the drum allows. The trolley stands where it is now; with an
        ``acceleration`` (3,) (m/s^2, world) it is the equilibrium relative to a trolley
        accelerating so: under gravity minus that acceleration, a uniform field at the centre
        of mass (a centrifugal field is uniform to the block's size over the trolley's radius).
        Raises SolverFault if no equilibrium is found, ConfigError for bad arguments.
        """
        if drum_angle is not None and hook_height is not None:
            raise ConfigError(
                "hook_height", hook_height, "give a drum angle or a hook height, not both"
            )
        angle = None if drum_angle is None else _finite_number(drum_angle, "drum_angle")
        height = None if hook_height is None else _finite_number(hook_height, "hook_height")
        state = self._views()
        speed = (
            float(state.fixed[DRUM_SPEED_NOW])
            if drum_speed is None
            else _finite_number(drum_speed, "drum_speed")
        )
        if not isinstance(tolerances, (tuple, list)) or len(tolerances) != 2:
            raise ConfigError("tolerances", tolerances, "must be (position m, force relative)")
        tol = tuple(_finite_number(v, f"tolerances[{i}]") for i, v in enumerate(tolerances))
        if min(tol) <= 0.0:
            raise ConfigError("tolerances", tolerances, "must be positive")
        hoist_speed = 0.0
        rope = self.compiled.rope_arrays(self._rope)
        if height is not None:
            hoist_speed = -speed * float(rope.jacobian[6]) / float(rope.jacobian[2])
        elif angle is None:
            angle = float(state.fixed[DRUM_ANGLE])
        field = None if acceleration is None else _vector3(acceleration, "acceleration")
        scratch = self._buffer.copy()
        eq = self._solve(
            scratch,
            drum_angle=angle,
            hook_height=height,
            drum_speed=speed,
            tolerances=(tol[0], tol[1]),
            hoist_speed=hoist_speed,
            acceleration=field,
        )
        return self._static_state(eq, scratch)

    def _static_state(self, eq: Equilibrium, buffer: np.ndarray) -> CraneState:
        """The equilibrium as a state at rest (time, pulley angles and work from now), from
        the scratch buffer that solved it (its tracked equilibrium is this one)."""
        views = StateArrays(buffer, self._n, self._d)
        views.com[:] = eq.com_position
        views.orientation[:] = eq.orientation
        views.velocity[:] = 0.0
        views.momentum[:] = 0.0
        views.xi[:] = 0.0
        views.ratios[:] = eq.ratios
        views.fixed[TENSION] = eq.tension
        views.fixed[DRUM_ANGLE] = eq.drum_angle
        views.fixed[DRUM_SPEED_NOW] = 0.0
        views.fixed[TROLLEY_SPEED] = 0.0
        views.fixed[BRIDGE_SPEED] = 0.0
        views.fixed[STRETCH] = self.compiled.rope_arrays(eq.rope).residual
        rope = eq.rope.copy()
        self.compiled.rope_arrays(rope).pulley_speed_rate[:] = 0.0
        views.pulley_speeds[:] = 0.0
        return lazy_state(self._constants, np.concatenate((buffer, rope)), True, self._start_height)

    # ---------------------------------------------------------------- introspection

    def rope(self) -> RopeArrays:
        """The current rope's named views (tangents, lengths, gradient rows; read only)."""
        return self.compiled.rope_arrays(self._rope.copy())

    @property
    def record(self) -> np.ndarray:
        """A copy of the current step record (the state buffer, then the rope buffer:
        layout.record_size), the input of the compiled step and of its stages."""
        return self._record.copy()

    def restore(self, record: np.ndarray) -> CraneState:
        """Make a record (from :attr:`record`, of this simulator's crane and reset) the
        current state, as a step's commit does; returns that state. Raises ConfigError for a
        record of another size."""
        record = np.array(record, dtype=float)
        if record.shape != (self._record_size,):
            raise ConfigError("record", list(record.shape), f"must be ({self._record_size},)")
        self._commit_record(record, self.track_equilibrium)
        return self._state

    @property
    def model_buffer(self) -> np.ndarray:
        """The run's compiled model (with its rope reference); do not modify."""
        return self._model

    @property
    def t(self) -> float:
        return float(self._buffer[T])
