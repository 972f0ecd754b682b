"""The package's exceptions: one base class, configuration errors, and model faults.

Every error the package raises on purpose derives from :class:`CraneError`, so a caller can catch
the package's errors without catching programming errors. Model faults (:class:`CraneFault`
subclasses) carry the last good state, so that a caller can stop the drum and report.
"""

from __future__ import annotations

from typing import Any


class CraneError(Exception):
    """Base class of every error raised on purpose by crane_dynamics."""


class ConfigError(CraneError):
    """A crane, scenario or node configuration is wrong.

    The message is one line naming the field (as a dotted path) and the offending value.
    """

    def __init__(self, field: str, value: Any, reason: str, source: str | None = None):
        self.field = field
        self.value = value
        self.reason = reason
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{field} = {value!r}: {reason}")


class CraneFault(CraneError):
    """The model reached a state it cannot continue from (a fault, not a crash).

    ``last_good_state`` is the :class:`~crane_dynamics.model.state.CraneState` before the step
    that failed; the simulator keeps it as its current state.
    """

    code = "fault"

    def __init__(self, message: str, last_good_state: Any = None):
        self.last_good_state = last_good_state
        super().__init__(message)


class SlackRopeFault(CraneFault):
    """A span's tension fell to zero or below: the rope would go slack."""

    code = "slack_rope"


class TwoBlockFault(CraneFault):
    """A movable pulley came closer to a fixed pulley or the drum than the two-block clearance."""

    code = "two_block"


class DrumLimitFault(CraneFault):
    """A rope entry on the drum left its grooves, or fewer than the dead wraps remain wound."""

    code = "drum_limit"


class SolverFault(CraneFault):
    """A nonlinear solve (tangent, constraint or equilibrium) did not converge."""

    code = "solver"


class RecordingError(CraneError):
    """Writing or reading a run file failed. ``path`` is the file, ``reason`` the cause.

    Raised by the recording tools (an unwritable path, a full disk, a damaged or foreign
    file); defined here so that the node, which only sees a recorder through
    :mod:`crane_dynamics.interface.recorder`, can catch it too. The message names the file.
    """

    def __init__(self, path: Any, reason: str):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")
