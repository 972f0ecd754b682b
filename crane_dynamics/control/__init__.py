"""Controller design against the crane model: the linear model as python-control systems, the
nonlinear model as a python-control system, and input shapers on the model's swing periods.

See docs/control.md.
"""

from crane_dynamics.control.shaping import Shaper, SwingPeriods, ei, shaper, zv, zvd
from crane_dynamics.control.systems import control_system, linearize, state_space

__all__ = [
    "Shaper",
    "SwingPeriods",
    "control_system",
    "ei",
    "linearize",
    "shaper",
    "state_space",
    "zv",
    "zvd",
]
