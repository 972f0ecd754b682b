"""The crane's state after a step: a frozen, documented record of numpy arrays and floats.

All quantities are SI and in the world frame (REP 103: x forward, y left, z up), except where a
field says otherwise. Orders: spans in reeving order (``Crane.span_names``), pulleys in reeving
order (``Crane.pulley_ids``), drum ends in ``Crane.drum.ends`` order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from crane_dynamics.model.readout import READOUT_FIELDS, ReadoutLayout, pack_readout
from crane_dynamics.model.layout import (
    BETA,
    BRAKE,
    BRIDGE_ANGLE,
    BRIDGE_SPEED,
    COM,
    DRUM_ANGLE,
    DRUM_END,
    DRUM_SPAN,
    DRUM_SPEED_NOW,
    DRUM_WORK,
    FRICTION_LOSS,
    LENGTH,
    MOMENTUM,
    POINT,
    ROPE_DRUM_VALUES,
    ROPE_VALUES,
    ROPE_VECTORS,
    STRETCH,
    TRAVEL_WORK,
    TROLLEY_POSITION,
    TROLLEY_SPEED,
    VELOCITY,
    FIXED_SIZE,
    UNSTRETCHED,
    WOUND,
    WOUND_ENERGY,
    XI_NOW,
    T,
    rope_drum_offset,
    rope_values_offset,
    state_size,
)

if TYPE_CHECKING:
    from crane_dynamics.model.compiled import CompiledCrane

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class CraneState:
    """The hook block, the drum, every span and every pulley at time ``t``.

    Attributes:
        t: simulation time (s).
        hook_position: (3,) block centroid (m).
        hook_orientation: (4,) unit quaternion (x, y, z, w), block frame to world.
        hook_velocity: (3,) centroid velocity (m/s).
        hook_angular_velocity: (3,) block angular velocity, world axes (rad/s).
        static_position: (3,) centroid at static equilibrium at the same drum angle (m), NaN if
            the equilibrium was not computed.
        static_orientation: (4,) orientation at that equilibrium (x, y, z, w).
        drum_angle: drum rotation from the start, positive hoisting (rad).
        drum_speed: drum angular speed (rad/s).
        drum_entry_points: (n_drum_ends, 3) where the rope leaves the drum (m).
        drum_entry_angles: (n_drum_ends,) orientation angle of each entry on the drum (rad).
        wound_length: (n_drum_ends,) rope wound on since the start, per drum end (m).
        span_tensions: (n_spans,) tension of each free span (N).
        span_starts, span_ends: (n_spans, 3) the span's end points, in reeving order (m).
        span_lengths: (n_spans,) (m).
        pulley_angles: (n_pulleys,) rotation of each pulley relative to its carrier, right-handed
            about its shaft (rad).
        pulley_speeds: (n_pulleys,) angular speed of each pulley relative to its carrier (rad/s).
        pulley_tight_angles, pulley_slack_angles: (n_pulleys,) orientation angles (rad, in
            [0, 2 pi)) of the tangent points on the tight and slack side of each pulley.
        kinetic_energy, potential_energy: of block and load (J), potential from z = 0.
        drum_work: work done on the rope by the drum since the start (J).
        friction_loss: energy dissipated by sheave friction since the start (J).
        rope_length_error: total rope length minus its initial length (m).
        hoist_height: the centroid's rise since the start (m).
        trolley_position: the trolley along the bridge, from the containment's axis (m).
        trolley_speed: (m/s).
        bridge_angle: the bridge's turn about the world z axis (rad).
        bridge_speed: (rad/s).
        travel_work: work done on the rope by the trolley's and the bridge's drives (J).
        hook_position_trolley: (3,) block centroid in the trolley's frame (m).
        brake_engaged: the hoist brake holds (or is bringing to rest) the drum.
        rope_stretch: the elastic rope's stretch (m; 0 for the inextensible rope): its
            geometric length less its unstretched length, the free segments' (spans and wraps)
            and the wound rope's. ``rope_length_error`` is then the error of the rope's
            unstretched length (free plus wound) against the reset's.
        elastic_energy: the elastic rope's strain energy (J): the free segments'
            ``T^2 u / (2 E A)`` and what the wound rope took onto the drum; 0 for the
            inextensible rope.

    Positions, velocities and orientations are in the world (the containment's) frame unless
    the name says otherwise; the crane file's geometry is in the trolley's.
    """

    t: float
    hook_position: np.ndarray
    hook_orientation: np.ndarray
    hook_velocity: np.ndarray
    hook_angular_velocity: np.ndarray
    static_position: np.ndarray
    static_orientation: np.ndarray
    drum_angle: float
    drum_speed: float
    drum_entry_points: np.ndarray
    drum_entry_angles: np.ndarray
    wound_length: np.ndarray
    span_tensions: np.ndarray
    span_starts: np.ndarray
    span_ends: np.ndarray
    span_lengths: np.ndarray
    pulley_angles: np.ndarray
    pulley_speeds: np.ndarray
    pulley_tight_angles: np.ndarray
    pulley_slack_angles: np.ndarray
    kinetic_energy: float
    potential_energy: float
    drum_work: float
    friction_loss: float
    rope_length_error: float
    hoist_height: float
    # The travel's fields default to a crane standing still (states written before it moved).
    trolley_position: float = 0.0
    trolley_speed: float = 0.0
    bridge_angle: float = 0.0
    bridge_speed: float = 0.0
    travel_work: float = 0.0
    hook_position_trolley: np.ndarray = None  # type: ignore[assignment]  # from hook_position
    brake_engaged: bool = False
    rope_stretch: float = 0.0
    elastic_energy: float = 0.0

    def __post_init__(self) -> None:
        if self.hook_position_trolley is None:
            object.__setattr__(
                self,
                "hook_position_trolley",
                to_trolley_frame(self.hook_position, self.bridge_angle, self.trolley_position),
            )

    # How the step that made the state was integrated (the simulator's integrator: not
    # fields, so a recording's layout and a state's equality are the physics' alone).
    @property
    def internal_steps(self) -> int:
        """RATTLE steps (substeps or composition stages) the step took, its companion for the
        estimate not counted: 1 for ``integrator="rattle"``, 0 for a reset's state."""
        report = self.__dict__.get("_integration")
        return 1 if report is None else int(report[0])

    @property
    def error_estimate(self) -> float:
        """The integrator's bound on the hook position's error (m) since the reset, against
        the converged motion of the same model; NaN where not estimated (``rattle``)."""
        report = self.__dict__.get("_integration")
        return math.nan if report is None else float(report[1])

    @property
    def orientation_error_estimate(self) -> float:
        """The same bound for the block's orientation (rad)."""
        report = self.__dict__.get("_integration")
        return math.nan if report is None else float(report[2])

    @property
    def peak_span_tensions(self) -> np.ndarray:
        """(n_spans,) each span's largest tension (N) over the step's internal steps (a peak
        between two states, such as an emergency stop's, is in it); ``span_tensions`` where
        the step was one (``rattle``) or the state a reset's."""
        report = self.__dict__.get("_integration")
        if report is None or report[3] is None:
            return np.asarray(self.span_tensions)
        return np.asarray(report[3])

    def as_dict(self) -> dict[str, float | np.ndarray]:
        """The fields by name (arrays are not copied)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def is_finite(self) -> bool:
        """True if no field holds NaN or inf (the static pose may be NaN if not computed)."""
        values = [np.ravel(getattr(self, name)) for name in _CHECKED_FIELDS]
        return bool(np.isfinite(np.concatenate(values)).all())


_CHECKED_FIELDS = tuple(
    f.name for f in fields(CraneState) if f.name not in ("static_position", "static_orientation")
)
FIELD_NAMES = tuple(f.name for f in fields(CraneState))


@dataclass(frozen=True)
class StateConstants:
    """What turning the kernel's buffers into a CraneState needs of the crane (immutable: a
    load change makes new constants, so states made before it keep theirs)."""

    spans: int
    drum_ends: int
    mass: float
    gravity: float
    centre_of_mass: np.ndarray  # (3,) block frame
    drum_end: np.ndarray  # (d,) end (0 = A, 1 = B) of each drum rope end
    drum_span: np.ndarray  # (d,) span of each drum rope end
    compliance: float = 0.0  # 1 / (E A) (1/N), 0 for an inextensible rope

    @cached_property
    def state_size(self) -> int:
        """Where a step record's rope buffer starts (its state buffer is first); computed
        once, not at each state's first read."""
        return int(state_size(self.spans, self.drum_ends))

    @cached_property
    def readout_layout(self) -> ReadoutLayout:
        return ReadoutLayout(self.spans)

    @classmethod
    def from_compiled(cls, compiled: "CompiledCrane") -> "StateConstants":
        drum = compiled.views().drum
        return cls(
            spans=compiled.spans,
            drum_ends=compiled.drum_ends,
            mass=compiled.body.mass,
            gravity=compiled.crane.gravity,
            centre_of_mass=compiled.body.centre_of_mass.copy(),
            drum_end=drum[DRUM_END].astype(np.int64),
            drum_span=drum[DRUM_SPAN].astype(np.int64),
            compliance=1.0 / compiled.crane.rope.axial_stiffness,
        )


def to_trolley_frame(point: np.ndarray, bridge_angle: float, trolley_position: float) -> np.ndarray:
    """A world point in the trolley's frame (the bridge turned back, the trolley moved back)."""
    c, s = math.cos(bridge_angle), math.sin(bridge_angle)
    x, y = float(point[0]), float(point[1])
    return np.array([c * x + s * y - trolley_position, -s * x + c * y, float(point[2])])


def from_trolley_frame(
    point: np.ndarray, bridge_angle: float, trolley_position: float
) -> np.ndarray:
    """A point of the trolley's frame in the world (the inverse of :func:`to_trolley_frame`)."""
    c, s = math.cos(bridge_angle), math.sin(bridge_angle)
    x, y = float(point[0]) + trolley_position, float(point[1])
    return np.array([c * x - s * y, s * x + c * y, float(point[2])])


class _Source:
    """The buffers behind one state, and the few quantities several fields share."""

    __slots__ = ("constants", "state", "rope", "show_static", "start_height", "_readout")

    def __init__(
        self, constants: StateConstants, record: np.ndarray, show_static: bool, start_height: float
    ):
        self.constants = constants
        size = constants.state_size
        self.state = record[:size]
        self.rope = record[size:]
        self.show_static = show_static
        self.start_height = start_height
        self._readout: np.ndarray | None = None

    def readout(self) -> np.ndarray:
        """The packed readout (read-only; the fields it holds are cut from it)."""
        if self._readout is None:
            constants = self.constants
            packed = np.empty(constants.readout_layout.size)
            pack_readout(
                self.state, constants.spans, constants.centre_of_mass, self.show_static, packed
            )
            packed.flags.writeable = False
            self._readout = packed
        return self._readout

    def cut(self, name: str) -> np.ndarray:
        """A readout field, as an array of its own."""
        return self.readout()[self.constants.readout_layout.slices[name]].copy()

    def omega(self) -> np.ndarray:
        return self.state[XI_NOW + 3 : XI_NOW + 6].copy()

    # One array of the rope buffer each, where the layout puts it (the node reads a few
    # fields a tick: cutting all eight of rope_views costs some 14 us here, one 1-2 us).
    def vec(self) -> np.ndarray:
        n = self.constants.spans
        return self.rope[: rope_values_offset(n)].reshape((ROPE_VECTORS, 2, n, 3))

    def val(self) -> np.ndarray:
        n = self.constants.spans
        start = rope_values_offset(n)
        return self.rope[start : start + ROPE_VALUES * 2 * n].reshape((ROPE_VALUES, 2, n))

    def drum_values(self) -> np.ndarray:
        d = self.constants.drum_ends
        start = rope_drum_offset(self.constants.spans, d)
        return self.rope[start : start + ROPE_DRUM_VALUES * d].reshape((ROPE_DRUM_VALUES, d))

    def stretch(self) -> float:
        """The elastic rope's stretch (m) the step held (CraneState.rope_stretch)."""
        return float(self.state[STRETCH])

    def elastic_energy(self) -> float:
        """The elastic rope's strain energy (J, CraneState.elastic_energy)."""
        compliance = self.constants.compliance
        if compliance == 0.0:
            return 0.0
        n = self.constants.spans
        start = FIXED_SIZE + UNSTRETCHED * 2 * n
        material = self.state[start : start + n]
        tensions = self.tensions()
        return float(0.5 * compliance * (tensions**2 @ material) + self.state[WOUND_ENERGY])

    def tensions(self) -> np.ndarray:
        return self.readout()[self.constants.readout_layout.slices["span_tensions"]]

    def sides(self, tight: bool) -> np.ndarray:
        beta = self.val()[BETA]
        beta_in, beta_out = beta[1, :-1] % TWO_PI, beta[0, 1:] % TWO_PI
        tensions = self.tensions()
        out_is_tight = tensions[1:] >= tensions[:-1]
        return (
            np.where(out_is_tight, beta_out, beta_in)
            if tight
            else np.where(out_is_tight, beta_in, beta_out)
        )

    def drum_index(self) -> tuple[np.ndarray, np.ndarray]:
        return self.constants.drum_end, self.constants.drum_span

    def kinetic(self) -> float:
        velocity = self.state[VELOCITY : VELOCITY + 3]
        return 0.5 * self.constants.mass * float(velocity @ velocity) + 0.5 * float(
            self.omega() @ self.state[MOMENTUM : MOMENTUM + 3]
        )


# One function per field, so that reading a few fields of a state costs only those.
_FIELDS: dict[str, Any] = {
    "t": lambda s: float(s.state[T]),
    "hook_position": lambda s: s.cut("hook_position"),
    "hook_orientation": lambda s: s.cut("hook_orientation"),
    "hook_velocity": lambda s: s.cut("hook_velocity"),
    "hook_angular_velocity": lambda s: s.cut("hook_angular_velocity"),
    "static_position": lambda s: s.cut("static_position"),
    "static_orientation": lambda s: s.cut("static_orientation"),
    "drum_angle": lambda s: float(s.state[DRUM_ANGLE]),
    "drum_speed": lambda s: float(s.state[DRUM_SPEED_NOW]),
    "drum_entry_points": lambda s: s.vec()[POINT][s.drum_index()].copy(),
    "drum_entry_angles": lambda s: s.val()[BETA][s.drum_index()] % TWO_PI,
    "wound_length": lambda s: s.drum_values()[WOUND].copy(),
    "span_tensions": lambda s: s.cut("span_tensions"),
    "span_starts": lambda s: s.vec()[POINT, 0].copy(),
    "span_ends": lambda s: s.vec()[POINT, 1].copy(),
    "span_lengths": lambda s: s.val()[LENGTH, 0].copy(),
    "pulley_angles": lambda s: s.cut("pulley_angles"),
    "pulley_speeds": lambda s: s.cut("pulley_speeds"),
    "pulley_tight_angles": lambda s: s.sides(True),
    "pulley_slack_angles": lambda s: s.sides(False),
    "kinetic_energy": lambda s: s.kinetic(),
    "potential_energy": lambda s: s.constants.mass * s.constants.gravity * float(s.state[COM + 2]),
    "drum_work": lambda s: float(s.state[DRUM_WORK]),
    "friction_loss": lambda s: float(s.state[FRICTION_LOSS]),
    "rope_length_error": lambda s: float(s.rope[-1]) - s.stretch(),
    "hoist_height": lambda s: float(s.cut("hook_position")[2] - s.start_height),
    "trolley_position": lambda s: float(s.state[TROLLEY_POSITION]),
    "trolley_speed": lambda s: float(s.state[TROLLEY_SPEED]),
    "bridge_angle": lambda s: float(s.state[BRIDGE_ANGLE]),
    "bridge_speed": lambda s: float(s.state[BRIDGE_SPEED]),
    "travel_work": lambda s: float(s.state[TRAVEL_WORK]),
    "hook_position_trolley": lambda s: s.cut("hook_position_trolley"),
    "brake_engaged": lambda s: bool(s.state[BRAKE] > 0.5),
    "rope_stretch": lambda s: s.stretch(),
    "elastic_energy": lambda s: s.elastic_energy(),
}
assert set(_FIELDS) == set(FIELD_NAMES)


class _LazyCraneState(CraneState):
    """A CraneState whose fields are computed from the kernel's buffers on first access.

    A step returns one of these at the cost of one small object: a node that publishes at a
    lower rate than it steps, or a study that keeps a few metrics, pays only for the fields it
    reads. It behaves as a CraneState in every way (fields, equality, ``as_dict``,
    ``fields()``, ``dataclasses.replace``), and pickles as a plain one.
    """

    def __init__(self, **kwargs: Any) -> None:
        # Only dataclasses.replace() calls the class (an eager state); a step's state is made
        # by lazy_state, with its record's views cut on the first read.
        for name, value in kwargs.items():
            object.__setattr__(self, name, value)

    def __getattr__(self, name: str) -> Any:
        # Only called for a field not yet computed.
        getter = _FIELDS.get(name)
        if getter is None:
            raise AttributeError(name)
        value = getter(_source_of(self))
        object.__setattr__(self, name, value)
        return value

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CraneState):
            return NotImplemented
        return all(_same(getattr(self, f), getattr(other, f)) for f in FIELD_NAMES)

    __hash__ = None  # type: ignore[assignment]

    def __reduce__(self) -> tuple[Any, ...]:
        return (_eager_state, (self.as_dict(),))


class _LazyDefaulted:
    """A field with a dataclass default (a class attribute, which would hide the field from
    ``__getattr__``): computed on first access like the others."""

    def __init__(self, name: str):
        self.name = name

    def __get__(self, instance: Any, owner: type) -> Any:
        if instance is None:
            return getattr(CraneState, self.name)
        value = _FIELDS[self.name](_source_of(instance))
        instance.__dict__[self.name] = value
        return value


for _field in fields(CraneState):
    if hasattr(CraneState, _field.name):
        setattr(_LazyCraneState, _field.name, _LazyDefaulted(_field.name))


def _source_of(state: Any) -> _Source:
    values = state.__dict__
    source = values.get("_source")
    if source is None:
        source = values["_source"] = _Source(*values["_buffers"])
    return source


def _same(a: Any, b: Any) -> bool:
    return bool(np.array_equal(a, b, equal_nan=True)) if isinstance(a, np.ndarray) else a == b


def _eager_state(values: dict[str, Any]) -> CraneState:
    return CraneState(**values)


def lazy_state(
    constants: StateConstants, record: np.ndarray, show_static: bool, start_height: float
) -> CraneState:
    """A CraneState over a step record (state buffer, then rope buffer) that nobody writes
    again (the simulator allocates a new one for every step). ``show_static``: the state's
    tracked equilibrium is its static pose."""
    # Made without calling the class: its __init__ through type.__call__ costs 0.4 us more,
    # a fifth of the Python around a step.
    state = _new_object(_LazyCraneState)
    state.__dict__["_buffers"] = (constants, record, show_static, start_height)
    return state


_new_object = object.__new__


def readout(state: CraneState) -> np.ndarray:
    """``state``'s fields of :data:`~crane_dynamics.model.readout.READOUT_FIELDS`, packed as
    :class:`~crane_dynamics.model.readout.ReadoutLayout` says (for its span count).

    For a step's state this is the array those fields are cut from, computed once by one
    compiled call (read-only); for any other state it is packed from the fields.
    """
    values = state.__dict__
    if "_buffers" in values:
        return _source_of(state).readout()
    return np.concatenate(
        [np.atleast_1d(np.asarray(getattr(state, name), dtype=float)) for name, _ in READOUT_FIELDS]
    )
