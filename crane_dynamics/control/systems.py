"""The crane as python-control systems: the linear model as named ``StateSpace`` objects, and
the nonlinear model as a discrete-time ``NonlinearIOSystem`` whose update is one simulator step.

python-control is a dependency of the package (rosdep key ``python-control-pip``); where it
is missing, :func:`linearize` still returns the plain arrays and the functions that need it
say which package to install.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from crane_dynamics.errors import ConfigError
from crane_dynamics.model import linear
from crane_dynamics.model.config import Crane
from crane_dynamics.model.simulator import Simulator
from crane_dynamics.model.state import CraneState, StateConstants, lazy_state

MISSING = "python-control is not installed: pip install control"

# The nonlinear system's signals.
INPUTS = ("drum_speed", "trolley_speed", "bridge_speed")
POSE_OUTPUTS = (
    "hook_x",
    "hook_y",
    "hook_z",
    "hook_x_trolley",
    "hook_y_trolley",
    "hook_z_trolley",
    "drum_angle",
    "trolley_position",
    "bridge_angle",
)


def _control() -> Any:
    try:
        import control
    except ImportError:  # pragma: no cover - the package declares it
        raise ConfigError("python-control", "missing", MISSING) from None
    return control


def have_control() -> bool:
    """Whether python-control can be imported."""
    try:
        import control  # noqa: F401
    except ImportError:  # pragma: no cover
        return False
    return True


def state_space(system: linear.LinearSystem, name: str = "crane") -> Any:
    """``system`` as a ``control.StateSpace`` with its named states, inputs and outputs."""
    control = _control()
    return control.ss(
        system.A,
        system.B,
        system.C,
        system.D,
        system.dt,
        states=list(system.states),
        inputs=list(system.inputs),
        outputs=list(system.outputs),
        name=name,
    )


def linearize(
    crane: Crane | Simulator,
    hook_height: float,
    dt: float | None = None,
    *,
    trolley_speed: float = 0.0,
    trolley_acceleration: float = 0.0,
    bridge_speed: float = 0.0,
) -> linear.Linearization:
    """:func:`crane_dynamics.model.linear.linearize`, with ``continuous_ss`` (and
    ``discrete_ss`` at ``dt``) as python-control ``StateSpace`` objects where it is installed.
    """
    result = linear.linearize(
        crane,
        hook_height,
        dt,
        trolley_speed=trolley_speed,
        trolley_acceleration=trolley_acceleration,
        bridge_speed=bridge_speed,
    )
    if not have_control():  # pragma: no cover
        return result
    import dataclasses

    return dataclasses.replace(
        result,
        continuous_ss=state_space(result.continuous, "crane_continuous"),
        discrete_ss=None
        if result.discrete is None
        else state_space(result.discrete, "crane_discrete"),
    )


class SimulatorStepper:
    """One simulator behind a state vector: :meth:`update` is ``Simulator.step`` from the
    state the vector holds (the simulator's step record, state buffer then rope buffer).

    A vector that is the simulator's own last record steps it on directly, bit for bit as
    stepping it by hand; any other is restored into it first (python-control may start from
    any state it was given, or step the same state twice).
    """

    def __init__(self, sim: Simulator, dt: float):
        self.sim = sim
        self.dt = float(dt)
        self.constants = StateConstants.from_compiled(sim.compiled)

    @property
    def record(self) -> np.ndarray:
        """The simulator's current step record (a copy)."""
        return np.array(_record_of(self.sim))

    def update(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        current = _record_of(self.sim)
        if x.shape != current.shape or not np.array_equal(x, current):
            _restore(self.sim, np.array(x, dtype=float))
        self.sim.step(float(u[0]), self.dt, trolley_speed=float(u[1]), bridge_speed=float(u[2]))
        return np.array(_record_of(self.sim))

    def state_of(self, x: np.ndarray) -> CraneState:
        """The CraneState a state vector holds."""
        return lazy_state(self.constants, np.array(x, dtype=float), False, 0.0)

    def outputs(self, x: np.ndarray) -> np.ndarray:
        state = self.state_of(x)
        return np.concatenate(
            (
                state.hook_position,
                state.hook_position_trolley,
                [state.drum_angle, state.trolley_position, state.bridge_angle],
                state.span_tensions,
                state.pulley_speeds,
            )
        )


def _record_of(sim: Simulator) -> np.ndarray:
    # The simulator's step record (what its next step starts from).
    return sim.record


def _restore(sim: Simulator, record: np.ndarray) -> None:
    # Makes a record the simulator's current state, as its own commit does after a step.
    sim.restore(record)


def control_system(
    crane: Crane | Simulator, dt: float, name: str = "crane", track_equilibrium: bool = False
) -> Any:
    """The nonlinear model as a discrete-time ``control.NonlinearIOSystem`` at step ``dt`` (s).

    Its state is the simulator's step record (``sys.x0``: the start, at rest at the crane's
    configured start, or ``crane``'s own state when a Simulator is given); its update is one
    :meth:`Simulator.step` with the inputs ``drum_speed`` (rad/s), ``trolley_speed`` (m/s),
    ``bridge_speed`` (rad/s), bit for bit. Outputs: the hook centroid in the world and the
    trolley frames (m), the drum angle, trolley position and bridge angle, every span's
    tension (``tension_<span>``, N) and every pulley's speed (``pulley_<id>_speed``, rad/s).
    ``sys.stepper`` (a :class:`SimulatorStepper`) turns a state vector back into a CraneState.
    A model fault raises its CraneFault from the update.
    """
    control = _control()
    step = linear._finite(dt, "dt")
    if not step >= 1e-4:
        raise ConfigError("dt", dt, "must be at least 0.0001 s")
    sim = (
        crane
        if isinstance(crane, Simulator)
        else Simulator(crane, track_equilibrium=track_equilibrium)
    )
    stepper = SimulatorStepper(sim, step)
    outputs = (
        list(POSE_OUTPUTS)
        + [f"tension_{span}" for span in sim.span_names]
        + [f"pulley_{pulley}_speed" for pulley in sim.pulley_ids]
    )
    x0 = stepper.record

    def update(t: float, x: np.ndarray, u: np.ndarray, params: Any) -> np.ndarray:
        return stepper.update(x, u)

    def output(t: float, x: np.ndarray, u: np.ndarray, params: Any) -> np.ndarray:
        return stepper.outputs(x)

    system = control.nlsys(
        update,
        output,
        inputs=list(INPUTS),
        outputs=outputs,
        states=len(x0),
        dt=step,
        name=name,
    )
    system.x0 = x0
    system.stepper = stepper
    return system
