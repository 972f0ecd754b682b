"""The crane's linear model about an operating point: continuous and discrete state space.

The operating point is an equilibrium of the block relative to the trolley: the drum held, the
trolley standing, running at a constant speed or accelerating at a constant rate along the
bridge, or the bridge slewing at a constant rate (the block then hangs in gravity minus the
trolley's acceleration, the centrifugal field included; :meth:`Simulator.equilibrium`).

Coordinates (``x``, 15): the centre of mass's offset from its equilibrium relative to the
trolley and the block's rotation vector (6, in the world's axes at the operating point); the
block's velocity and angular velocity less the operating motion, less the part the
inextensible rope dictates (6, see below); the drum angle, the trolley position and the bridge
angle (3). Inputs (``u``, 3): the drum, trolley and bridge speeds. The equations are the
model's own, linearised::

    M xi' = -T0 (H q + h_phi phi) - dT g + (inertial terms of the slewing frame)
    q' = xi - (the trolley's motion at the block),    g . q' + L_phi phi' = 0

with ``M`` the block's mass and inertia, ``g`` the gradient of the rope length the model
conserves (the compiled kernel's exact row, the same the dynamic step applies), ``H`` and
``h_phi`` its derivatives in the pose and the drum angle (central differences of the exact
gradient, as :mod:`crane_dynamics.model.modes` takes them), ``T0`` the equilibrium tension.
The inextensible rope makes one velocity direction an outcome of the inputs: a drum speed
moves the block along ``M^-1 g`` at once. The velocity state is the rest (``g . nu = 0``),
so a speed command enters without derivatives and the model is proper; the block's full
velocity is ``nu + b kappa(x, u)``.

The discrete model (at ``dt``) is what the simulator's step does to these equations: each
drive's speed ramps linearly over a step from its last value to the command (positions by the
trapezoidal rule), so its speeds are states (18 in all) and the transition is the exact
matrix exponential of that ramp. The RATTLE step differs from it by O(dt^2) of the swing's
phase.

Not in this linearisation: sheave friction (its steps are zero at rest; its damping of the
swing is not in the matrices, as in :mod:`~crane_dynamics.model.modes`), the drives' speed and
acceleration limits, the rope's elasticity, and the slewing block's gyroscopic torque at the
operating point (of order w^2 J, below 1 N m for the crane's slewing speeds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.linalg import expm

from crane_dynamics.errors import ConfigError
from crane_dynamics.model.body import matrix, rotate
from crane_dynamics.model.config import Crane
from crane_dynamics.model.layout import REF_BETA
from crane_dynamics.model.simulator import Simulator
from crane_dynamics.model.state import CraneState, to_trolley_frame

# Central-difference steps of the exact gradient: truncation ~ h^2 x third derivative, rounding
# ~ 1e-16 |grad| / h (as modes.HESSIAN_STEP).
POSE_STEP = 1e-5  # m and rad
DRUM_STEP = 1e-5  # rad

STATES = (
    ("x", "m", "centre of mass relative to the trolley, offset from the operating point"),
    ("y", "m", "centre of mass relative to the trolley, offset from the operating point"),
    ("z", "m", "centre of mass relative to the trolley, offset from the operating point"),
    ("rx", "rad", "block rotation vector relative to the trolley"),
    ("ry", "rad", "block rotation vector relative to the trolley"),
    ("rz", "rad", "block rotation vector relative to the trolley"),
    ("vx", "m/s", "centre-of-mass velocity less the operating motion and the rope's part"),
    ("vy", "m/s", "centre-of-mass velocity less the operating motion and the rope's part"),
    ("vz", "m/s", "centre-of-mass velocity less the operating motion and the rope's part"),
    ("wx", "rad/s", "angular velocity less the operating motion and the rope's part"),
    ("wy", "rad/s", "angular velocity less the operating motion and the rope's part"),
    ("wz", "rad/s", "angular velocity less the operating motion and the rope's part"),
    ("drum_angle", "rad", "drum angle, + hoists"),
    ("trolley_position", "m", "trolley along the bridge"),
    ("bridge_angle", "rad", "bridge about the world z axis"),
)
INPUTS = (
    ("drum_speed", "rad/s", "drum speed, + hoists"),
    ("trolley_speed", "m/s", "trolley speed along the bridge"),
    ("bridge_speed", "rad/s", "slewing speed about the world z axis"),
)
Q, NU, PHI, TROLLEY, BRIDGE = slice(0, 6), slice(6, 12), 12, 13, 14
N_STATES, N_INPUTS = 15, 3
U_DRUM, U_TROLLEY, U_BRIDGE = 0, 1, 2


@dataclass(frozen=True)
class LinearSystem:
    """``x' = A x + B u, y = C x + D u`` (continuous, ``dt`` 0) or ``x[k+1] = A x[k] + B u[k]``
    (discrete, ``dt`` s), in deviations from the operating point; names and units per signal.

    Attributes:
        A, B, C, D: the matrices.
        dt: 0.0 for continuous time, else the step (s).
        states, inputs, outputs: signal names; ``*_units`` their units (SI).
        state_descriptions: what each state is.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float
    states: tuple[str, ...]
    state_units: tuple[str, ...]
    state_descriptions: tuple[str, ...]
    inputs: tuple[str, ...]
    input_units: tuple[str, ...]
    outputs: tuple[str, ...]
    output_units: tuple[str, ...]

    def output_index(self, name: str) -> int:
        return self.outputs.index(name)

    def state_index(self, name: str) -> int:
        return self.states.index(name)

    def response(self, inputs: np.ndarray, x0: np.ndarray | None = None) -> np.ndarray:
        """The outputs (k, outputs) of a discrete system for inputs (k, inputs), from ``x0``
        (default the operating point)."""
        if not self.dt:
            raise ConfigError("dt", self.dt, "a response is computed for a discrete system")
        x = np.zeros(self.A.shape[0]) if x0 is None else np.array(x0, dtype=float)
        out = np.empty((len(inputs), self.C.shape[0]))
        for k, u in enumerate(np.asarray(inputs, dtype=float)):
            out[k] = self.C @ x + self.D @ u
            x = self.A @ x + self.B @ u
        return out


@dataclass(frozen=True)
class OperatingPoint:
    """Where the model is linearised (SI, world frame unless named otherwise)."""

    state: CraneState  # the equilibrium as a state at rest relative to the trolley
    hook_position: np.ndarray  # (3,) centroid, world
    hook_position_trolley: np.ndarray  # (3,) centroid, trolley frame
    centre_of_mass: np.ndarray  # (3,) world
    tension: float  # N, every span (friction steps are zero at rest)
    drum_angle: float
    trolley_position: float
    trolley_speed: float
    trolley_acceleration: float
    bridge_angle: float
    bridge_speed: float
    field: np.ndarray  # (3,) the field the block hangs in relative to the trolley (m/s^2)


@dataclass(frozen=True)
class Linearization:
    """The continuous model, the discrete one (``dt`` given) and what maps states to them.

    ``continuous_ss`` and ``discrete_ss`` are python-control ``StateSpace`` objects with the
    same named signals when it is installed (:func:`crane_dynamics.linearize`), else None.
    """

    continuous: LinearSystem
    discrete: LinearSystem | None
    operating_point: OperatingPoint
    rope_gradient: np.ndarray  # (6,) g at the operating point (com, rotation)
    rope_direction: np.ndarray  # (6,) b = M^-1 g / (g M^-1 g)
    constraint_state: np.ndarray  # (15,) kappa's row in x
    constraint_input: np.ndarray  # (3,) kappa's row in u
    mass_matrix: np.ndarray  # (6, 6)
    continuous_ss: Any = None
    discrete_ss: Any = None
    extra: dict[str, Any] = field(default_factory=dict)

    def deviation(self, state: CraneState) -> np.ndarray:
        """A simulator state as the continuous model's state (15,), the operating motion
        (trolley and bridge at their operating speeds and acceleration from the operating
        point's time) taken off; append :meth:`speed_deviation` for the discrete model's."""
        op = self.operating_point
        elapsed = state.t - op.state.t
        trolley = op.trolley_position + op.trolley_speed * elapsed
        trolley += 0.5 * op.trolley_acceleration * elapsed**2
        bridge = op.bridge_angle + op.bridge_speed * elapsed
        turn = _rz(op.bridge_angle)
        rotation = matrix(state.hook_orientation)
        body_com = rotation @ _com_offset(self)
        com = np.asarray(state.hook_position) + body_com
        x = np.zeros(N_STATES)
        x[0:3] = turn @ (
            to_trolley_frame(com, state.bridge_angle, state.trolley_position)
            - to_trolley_frame(op.centre_of_mass, op.bridge_angle, op.trolley_position)
        )
        # Relative rotation, in the operating point's axes.
        relative = _rz(state.bridge_angle).T @ rotation
        relative_op = _rz(op.bridge_angle).T @ matrix(op.state.hook_orientation)
        x[3:6] = turn @ _rotation_vector_of(relative @ relative_op.T)
        # Velocities in the operating point's axes, less the operating motion.
        back = turn @ _rz(state.bridge_angle).T
        w0 = np.array([0.0, 0.0, op.bridge_speed])
        axis = np.array([math.cos(op.bridge_angle), math.sin(op.bridge_angle), 0.0])
        v0 = (
            np.cross(w0, op.centre_of_mass)
            + (op.trolley_speed + op.trolley_acceleration * elapsed) * axis
        )
        xi = np.concatenate(
            (
                back
                @ (
                    np.asarray(state.hook_velocity)
                    + np.cross(state.hook_angular_velocity, body_com)
                )
                - v0,
                back @ np.asarray(state.hook_angular_velocity) - w0,
            )
        )
        x[PHI] = state.drum_angle - op.drum_angle
        x[TROLLEY] = state.trolley_position - trolley
        x[BRIDGE] = state.bridge_angle - bridge
        u = self.speed_deviation(state)
        kappa = self.constraint_state @ x + self.constraint_input @ u
        x[NU] = xi - self.rope_direction * kappa
        return x

    def speed_deviation(self, state: CraneState) -> np.ndarray:
        """The drives' speeds in ``state`` less the operating point's (3,)."""
        op = self.operating_point
        elapsed = state.t - op.state.t
        return np.array(
            [
                state.drum_speed,
                state.trolley_speed - op.trolley_speed - op.trolley_acceleration * elapsed,
                state.bridge_speed - op.bridge_speed,
            ]
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """Both models and the operating point as named arrays (``.npz``, ``.mat``)."""
        op = self.operating_point
        out: dict[str, np.ndarray] = {}
        for prefix, system in (("continuous", self.continuous), ("discrete", self.discrete)):
            if system is None:
                continue
            for name in ("A", "B", "C", "D"):
                out[f"{prefix}_{name}"] = getattr(system, name)
            out[f"{prefix}_dt"] = np.array(system.dt)
            for kind in ("states", "inputs", "outputs"):
                out[f"{prefix}_{kind}"] = np.array(getattr(system, kind))
                units = getattr(system, kind[:-1] + "_units")
                out[f"{prefix}_{kind[:-1]}_units"] = np.array(units)
        out["hook_position"] = op.hook_position
        out["hook_position_trolley"] = op.hook_position_trolley
        out["tension"] = np.array(op.tension)
        for name in (
            "drum_angle",
            "trolley_position",
            "trolley_speed",
            "trolley_acceleration",
            "bridge_angle",
            "bridge_speed",
        ):
            out[name] = np.array(getattr(op, name))
        return out


def _rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _cross(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _rotation_vector_of(rotation: np.ndarray) -> np.ndarray:
    """The rotation vector of a rotation matrix (small rotations: exact to rounding)."""
    from scipy.spatial.transform import Rotation

    return np.asarray(Rotation.from_matrix(rotation).as_rotvec())


def _com_offset(lin: Linearization) -> np.ndarray:
    return np.asarray(lin.extra["centre_of_mass_offset"])


def _finite(value: Any, name: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigError(name, value, "must be a number") from None
    if not math.isfinite(number):
        raise ConfigError(name, value, "must be finite")
    return number


def operating_point(
    sim: Simulator,
    hook_height: float,
    trolley_speed: float = 0.0,
    trolley_acceleration: float = 0.0,
    bridge_speed: float = 0.0,
) -> OperatingPoint:
    """The equilibrium at ``hook_height`` (m) relative to the trolley where ``sim`` stands,
    moving as the arguments say (m/s, m/s^2 along the bridge; rad/s)."""
    height = _finite(hook_height, "hook_height")
    v0 = _finite(trolley_speed, "trolley_speed")
    a0 = _finite(trolley_acceleration, "trolley_acceleration")
    w0 = _finite(bridge_speed, "bridge_speed")
    if w0 != 0.0 and (v0 != 0.0 or a0 != 0.0):
        raise ConfigError(
            "bridge_speed",
            w0,
            "a slewing bridge with a moving trolley has no equilibrium (the centrifugal field "
            "changes as the trolley runs): give one or the other",
        )
    state = sim.state
    angle = state.bridge_angle
    axis = np.array([math.cos(angle), math.sin(angle), 0.0])
    com_offset = sim.compiled.body.centre_of_mass
    acceleration = a0 * axis
    rest = sim.equilibrium(hook_height=height, drum_speed=0.0, acceleration=acceleration)
    if w0 != 0.0:
        # The centrifugal field depends on where the block hangs: a few fixed-point passes
        # (its change over the swing of the block is its size over the radius).
        for _ in range(4):
            com = rest.hook_position + matrix(rest.hook_orientation) @ com_offset
            acceleration = -(w0**2) * np.array([com[0], com[1], 0.0])
            rest = sim.equilibrium(hook_height=height, drum_speed=0.0, acceleration=acceleration)
    com = rest.hook_position + matrix(rest.hook_orientation) @ com_offset
    field_vector = np.array([0.0, 0.0, -sim.crane.gravity]) - acceleration
    return OperatingPoint(
        state=rest,
        hook_position=np.asarray(rest.hook_position).copy(),
        hook_position_trolley=np.asarray(rest.hook_position_trolley).copy(),
        centre_of_mass=com,
        tension=float(np.mean(rest.span_tensions)),
        drum_angle=float(rest.drum_angle),
        trolley_position=float(rest.trolley_position),
        trolley_speed=v0,
        trolley_acceleration=a0,
        bridge_angle=float(angle),
        bridge_speed=w0,
        field=field_vector,
    )


def linearize(
    crane: Crane | Simulator,
    hook_height: float,
    dt: float | None = None,
    *,
    trolley_speed: float = 0.0,
    trolley_acceleration: float = 0.0,
    bridge_speed: float = 0.0,
) -> Linearization:
    """The linear model about the equilibrium at ``hook_height`` (m, the centroid's world z),
    continuous, and discrete at ``dt`` (s) when given.

    ``crane`` is a :class:`Crane` (its rope as reeved at the configured start, the trolley
    and the bridge at their configured start) or a :class:`Simulator` (its own rope, where
    its trolley and bridge stand). The operating motion: the trolley at a constant
    ``trolley_speed`` (m/s) or ``trolley_acceleration`` (m/s^2) along the bridge, or the
    bridge slewing at ``bridge_speed`` (rad/s). Raises ConfigError for bad arguments,
    SolverFault if there is no equilibrium there.
    """
    sim = crane if isinstance(crane, Simulator) else Simulator(crane, track_equilibrium=False)
    step = None if dt is None else _finite(dt, "dt")
    if step is not None and not step > 0.0:
        raise ConfigError("dt", dt, "must be a positive step (s)")
    if sim.crane.rope.axial_stiffness != math.inf:
        raise ConfigError(
            "rope.axial_stiffness",
            sim.crane.rope.axial_stiffness,
            "the linear model is the inextensible rope's",
        )
    op = operating_point(sim, hook_height, trolley_speed, trolley_acceleration, bridge_speed)
    rest = op.state
    compiled = sim.compiled
    body = compiled.body
    rotation0 = matrix(rest.hook_orientation)
    com0 = op.centre_of_mass
    carrier = (rest.bridge_angle, rest.trolley_position)
    beta = compiled.closed_form(
        rotation0, rest.hook_position, carrier, compiled.views(sim.model_buffer).end_val[REF_BETA]
    )

    def rope_at(delta: np.ndarray, drum: float) -> Any:
        orientation = rotate(rest.hook_orientation, delta[3:])
        turned = matrix(orientation)
        centre = com0 + delta[:3]
        return compiled.evaluate(
            turned,
            centre - turned @ body.centre_of_mass,
            rest.drum_angle + drum,
            beta,
            centre,
            model=sim.model_buffer,
            carrier=carrier,
        )

    rope0 = rope_at(np.zeros(6), 0.0)
    g0 = rope0.jacobian[:6].copy()
    l_phi = float(rope0.jacobian[6])
    hessian = np.empty((6, 6))
    for j in range(6):
        delta = np.zeros(6)
        delta[j] = POSE_STEP
        hessian[:, j] = (rope_at(delta, 0.0).jacobian[:6] - rope_at(-delta, 0.0).jacobian[:6]) / (
            2.0 * POSE_STEP
        )
    h_phi = (
        rope_at(np.zeros(6), DRUM_STEP).jacobian[:6] - rope_at(np.zeros(6), -DRUM_STEP).jacobian[:6]
    ) / (2.0 * DRUM_STEP)
    pulley_rate = rope0.pulley_speed_rate.copy()  # (pulleys, 7) on (relative xi, drum speed)

    m = body.mass
    inertia = rotation0 @ body.inertia @ rotation0.T
    mass = np.zeros((6, 6))
    mass[:3, :3] = m * np.eye(3)
    mass[3:, 3:] = inertia
    mass_inv = np.linalg.inv(mass)
    tension = op.tension
    e_z = np.array([0.0, 0.0, 1.0])
    e_b = np.array([math.cos(op.bridge_angle), math.sin(op.bridge_angle), 0.0])
    w0 = op.bridge_speed
    omega0 = w0 * e_z
    v0 = np.cross(omega0, com0) + op.trolley_speed * e_b

    # The trolley's motion at the block (the rope acts on the motion relative to it):
    # K_x x + K_u u, the slewing frame's velocity at the offset block and trolley.
    k_x = np.zeros((6, N_STATES))
    k_x[:3, 0:3] = w0 * _cross(e_z)
    k_x[:3, TROLLEY] = np.cross(omega0, e_b)
    k_u = np.zeros((6, N_INPUTS))
    k_u[:3, U_TROLLEY] = e_b
    k_u[:3, U_BRIDGE] = np.cross(e_z, com0)
    k_u[3:, U_BRIDGE] = e_z
    # The rope's constraint g . (xi - K_x x - K_u u) + L_phi u_drum = 0 fixes g . xi = kappa.
    kappa_x = g0 @ k_x
    kappa_u = g0 @ k_u
    kappa_u[U_DRUM] -= l_phi
    mobility = mass_inv @ g0
    g_m_g = float(g0 @ mobility)
    b = mobility / g_m_g
    s_x = np.zeros((6, N_STATES))
    s_x[:, NU] = np.eye(6)
    s_x += np.outer(b, kappa_x)
    s_u = np.outer(b, kappa_u)
    # Forces: the rope's stiffness (its tension times the gradient's derivatives) and the
    # inertial terms of the rotating frame (Coriolis on the velocity; the block's gyroscopic
    # torque about its operating spin w0 e_z, including its inertia turning with it).
    q_x = np.zeros((6, N_STATES))
    q_x[:, Q] = -tension * hessian
    q_x[:, PHI] = -tension * h_phi
    spin = inertia @ omega0
    q_x[3:, 3:6] += -_cross(omega0) @ (inertia @ _cross(omega0) - _cross(spin))
    q_xi = np.zeros((6, 6))
    q_xi[:3, :3] = -m * w0 * _cross(e_z)
    q_xi[3:, 3:] = _cross(spin) - _cross(omega0) @ inertia - w0 * inertia @ _cross(e_z)
    q_u = np.zeros((6, N_INPUTS))
    q_u[:3, U_BRIDGE] = -m * np.cross(e_z, v0)
    projector = np.eye(6) - np.outer(b, g0)
    force_x = q_x + q_xi @ s_x
    force_u = q_u + q_xi @ s_u

    a = np.zeros((N_STATES, N_STATES))
    bu = np.zeros((N_STATES, N_INPUTS))
    a[Q] = s_x - k_x
    bu[Q] = s_u - k_u
    a[NU] = projector @ mass_inv @ force_x
    bu[NU] = projector @ mass_inv @ force_u
    bu[PHI, U_DRUM] = bu[TROLLEY, U_TROLLEY] = bu[BRIDGE, U_BRIDGE] = 1.0

    # Outputs.
    names: list[tuple[str, str]] = []
    rows_c: list[np.ndarray] = []
    rows_d: list[np.ndarray] = []
    r_c = rotation0 @ body.centre_of_mass
    centroid_x = np.zeros((3, N_STATES))
    centroid_x[:, 0:3] = np.eye(3)
    centroid_x[:, 3:6] = _cross(r_c)  # -delta x r_c
    world_x = centroid_x.copy()
    world_x[:, TROLLEY] += e_b
    world_x[:, BRIDGE] += np.cross(e_z, op.hook_position)
    trolley_x = _rz(op.bridge_angle).T @ centroid_x
    for axis_index, axis_name in enumerate("xyz"):
        names.append((f"hook_{axis_name}", "m"))
        rows_c.append(world_x[axis_index])
        rows_d.append(np.zeros(N_INPUTS))
    for axis_index, axis_name in enumerate("xyz"):
        names.append((f"hook_{axis_name}_trolley", "m"))
        rows_c.append(trolley_x[axis_index])
        rows_d.append(np.zeros(N_INPUTS))
    # The tension: from g . xi' = kappa' (its part in the state's rate; the impulse of a
    # stepped speed command is not in a proper model).
    tension_c = (g0 @ mass_inv @ force_x - kappa_x @ a) / g_m_g
    tension_d = (g0 @ mass_inv @ force_u - kappa_x @ bu) / g_m_g
    for span in sim.span_names:
        names.append((f"tension_{span}", "N"))
        rows_c.append(tension_c)
        rows_d.append(tension_d)
    relative_x, relative_u = s_x - k_x, s_u - k_u
    for k, pulley in enumerate(sim.pulley_ids):
        names.append((f"pulley_{pulley}_speed", "rad/s"))
        rows_c.append(pulley_rate[k, :6] @ relative_x)
        d_row = pulley_rate[k, :6] @ relative_u
        d_row[U_DRUM] += pulley_rate[k, 6]
        rows_d.append(d_row)
    c_matrix = np.array(rows_c)
    d_matrix = np.array(rows_d)
    continuous = LinearSystem(
        A=a,
        B=bu,
        C=c_matrix,
        D=d_matrix,
        dt=0.0,
        states=tuple(s[0] for s in STATES),
        state_units=tuple(s[1] for s in STATES),
        state_descriptions=tuple(s[2] for s in STATES),
        inputs=tuple(s[0] for s in INPUTS),
        input_units=tuple(s[1] for s in INPUTS),
        outputs=tuple(n for n, _ in names),
        output_units=tuple(u for _, u in names),
    )
    discrete = None if step is None else discretize(continuous, step)
    return Linearization(
        continuous=continuous,
        discrete=discrete,
        operating_point=op,
        rope_gradient=g0,
        rope_direction=b,
        constraint_state=kappa_x,
        constraint_input=kappa_u,
        mass_matrix=mass,
        extra={"centre_of_mass_offset": body.centre_of_mass.copy(), "hessian": hessian},
    )


def discretize(system: LinearSystem, dt: float) -> LinearSystem:
    """The simulator's step of a continuous system: each input (a drive's speed) ramps
    linearly over the step from its value at the step's start (a state) to the command, as
    the drives do (:func:`~crane_dynamics.model.dynamics.follow`, trapezoidal positions).

    ``x[k+1] = Phi x + Gamma1 v + Gamma2 (u - v)``, ``v[k+1] = u``, with ``Phi``, ``Gamma1``,
    ``Gamma2`` one matrix exponential of the ramp-augmented system."""
    n, m = system.B.shape
    block = np.zeros((n + 2 * m, n + 2 * m))
    block[:n, :n] = system.A * dt
    block[:n, n : n + m] = system.B * dt
    block[n : n + m, n + m :] = np.eye(m)
    exp = expm(block)
    phi, gamma1, gamma2 = exp[:n, :n], exp[:n, n : n + m], exp[:n, n + m :]
    a = np.zeros((n + m, n + m))
    a[:n, :n] = phi
    a[:n, n:] = gamma1 - gamma2
    b = np.zeros((n + m, m))
    b[:n] = gamma2
    b[n:] = np.eye(m)
    c = np.hstack((system.C, system.D))
    speed_names = tuple(f"{name}_state" for name in system.inputs)
    return LinearSystem(
        A=a,
        B=b,
        C=c,
        D=np.zeros_like(system.D),
        dt=float(dt),
        states=system.states + speed_names,
        state_units=system.state_units + system.input_units,
        state_descriptions=system.state_descriptions
        + tuple(f"{name} the drive has reached (the step's start)" for name in system.inputs),
        inputs=system.inputs,
        input_units=system.input_units,
        outputs=system.outputs,
        output_units=system.output_units,
    )


__all__ = ["Linearization", "LinearSystem", "OperatingPoint", "discretize", "linearize"]
