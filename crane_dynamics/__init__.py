"""crane_dynamics: the hook block of a polar crane, rope by rope and pulley by pulley.

The public API: :func:`load_crane` reads a crane YAML into a frozen :class:`Crane`;
:class:`Simulator` steps it and returns :class:`CraneState` records; :func:`linearize` gives
its linear model and :func:`control_system` the python-control system of one step. Errors derive from
:class:`CraneError`; model faults from :class:`CraneFault`.
"""

from crane_dynamics.control.systems import control_system, linearize
from crane_dynamics.errors import (
    ConfigError,
    CraneError,
    CraneFault,
    DrumLimitFault,
    SlackRopeFault,
    SolverFault,
    TwoBlockFault,
)
from crane_dynamics.model.compiled import load_crane
from crane_dynamics.model.config import Crane
from crane_dynamics.model.modes import Modes, modes
from crane_dynamics.model.simulator import Simulator
from crane_dynamics.model.state import CraneState

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "Crane",
    "CraneError",
    "CraneFault",
    "CraneState",
    "DrumLimitFault",
    "Modes",
    "Simulator",
    "SlackRopeFault",
    "SolverFault",
    "TwoBlockFault",
    "control_system",
    "linearize",
    "load_crane",
    "modes",
    "__version__",
]
