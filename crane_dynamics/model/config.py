"""The crane description: frozen dataclasses built from YAML and validated once, at load.

A :class:`Crane` is plain data (tuples and floats, SI units, REP 103 world frame: x forward, y
left, z up). The physics compiles it into arrays and checks its geometry there
(:mod:`crane_dynamics.model.compiled`), so that a crane made with ``dataclasses.replace`` is
checked like one read from a file (``crane_dynamics.load_crane`` reads and compiles). Every validation error is a :class:`~crane_dynamics.errors.ConfigError` whose one-line message names
the field as a dotted path and its value.

YAML layout (see ``config/polar_crane.yaml`` for a complete, commented example)::

    name, gravity, efficiency (number, or {bearing_friction, rope_stiffness}),
    friction_smoothing_speed, block, load, pulleys[], drum, anchors[], reeving, limits, travel, rope

The geometry is given in the trolley's frame (:class:`Travel`: the bridge turns about the world
z axis, the trolley runs along the bridge); with the trolley and bridge at 0 that is the world.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from crane_dynamics.errors import ConfigError
from crane_dynamics.model.tension import efficiency_from_resistances

Vector = tuple[float, float, float]
Matrix = tuple[Vector, Vector, Vector]

WRAP_SENSES = ("ccw", "cw")
DRUM_TYPES = ("duplex", "single")
TRAVEL_CHOICES = ("toward_centre", "away_from_centre")
BODIES = ("trolley", "block")
# Physical ranges of the numbers: far beyond any real crane, so that a typo (or a 1e300)
# is refused with its field instead of overflowing the physics.
MAX_COORDINATE = 1e4  # m
MAX_MASS = 1e7  # kg
MAX_LENGTH = 100.0  # m: pulley diameter, drum radius
MAX_RATE = 100.0  # rad/s, rad/s^2
MAX_RESISTANCE = 1.0  # eta_f, eta_e: real sheaves are at 0.01-0.05


@dataclass(frozen=True)
class Pulley:
    """A sheave: a circle of ``radius`` about ``centre`` in the plane normal to ``shaft``.

    ``centre`` is in world coordinates for a fixed pulley (``on_block`` false) and in the
    hook-block frame (origin at the block's centroid) for a movable one. ``shaft`` is a unit
    vector in the same frame; the wrap sense in the reeving is taken about it.
    """

    id: str
    radius: float
    centre: Vector
    shaft: Vector
    on_block: bool


@dataclass(frozen=True)
class DrumEnd:
    """One rope end wound on the drum.

    ``entry`` is the initial point where the rope leaves the drum (world). ``groove_limits`` are
    the axial coordinates (along the drum axis, from the drum centre) of the groove's two ends
    for this rope end; the rope is anchored at the end it travels away from while winding.
    ``dead_wraps`` turns must stay wound.
    """

    id: str
    entry: Vector
    travel: str
    groove_limits: tuple[float, float]
    dead_wraps: float


@dataclass(frozen=True)
class Drum:
    """The hoist drum: helical grooves of ``groove_pitch`` on a cylinder of ``pitch_radius``.

    A positive drum angle is a right-handed rotation about ``axis`` and winds rope on (hoists).
    """

    kind: str
    pitch_radius: float
    groove_pitch: float
    centre: Vector
    axis: Vector
    max_speed: float
    max_acceleration: float
    ends: tuple[DrumEnd, ...]
    brake_deceleration: float = 0.0  # rad/s^2, the hoist brake's (emergency stop); 0: the
    # drive's own max_acceleration


@dataclass(frozen=True)
class Travel:
    """The crane's travel: the bridge turns about the containment's vertical axis (the world z
    axis, angle ``bridge``, + counter-clockwise seen from above) and the trolley runs along the
    bridge (position ``trolley`` along the bridge's x axis, from that axis).

    The crane file's geometry (pulleys, drum, the block's start) is given in the trolley's
    frame; the world frame is the containment's. With the trolley at 0 and the bridge at 0 the
    two coincide, which is the default: a crane file without ``travel`` stands still there.
    """

    runway_radius: float = 0.0  # m, the bridge's rail (0: not given)
    trolley_range: tuple[float, float] = (0.0, 0.0)  # m along the bridge
    trolley_start: float = 0.0  # m
    bridge_start: float = 0.0  # rad
    trolley_max_speed: float = 0.0  # m/s (0: the trolley does not move)
    trolley_max_acceleration: float = 0.0  # m/s^2
    bridge_max_speed: float = 0.0  # rad/s (0: the bridge does not turn)
    bridge_max_acceleration: float = 0.0  # rad/s^2


@dataclass(frozen=True)
class Anchor:
    """A dead end: the rope is fixed at ``point`` (world, or block frame if ``on_block``)."""

    id: str
    point: Vector
    on_block: bool


@dataclass(frozen=True)
class Reeving:
    """The rope path: from a rope end, via pulleys (each with its wrap sense), to a rope end."""

    start: str
    via: tuple[tuple[str, str], ...]
    end: str


@dataclass(frozen=True)
class Block:
    """The hook block: mass (kg), inertia about its centroid in block axes (kg m^2), start."""

    mass: float
    inertia: Matrix
    start_position: Vector


@dataclass(frozen=True)
class Load:
    """The load: a point mass (kg) rigidly mounted at ``mount_point`` (block frame, m)."""

    mass: float
    mount_point: Vector


@dataclass(frozen=True)
class Limits:
    """Operating limits: two-block clearance (m, between circle rims) and rope tension (N)."""

    two_block_clearance: float
    max_tension: float


@dataclass(frozen=True)
class Rope:
    """The wire rope. ``axial_stiffness`` E A (N): each span stretches by T l / (E A); inf (the
    default) is the inextensible rope of the paper."""

    axial_stiffness: float = math.inf


@dataclass(frozen=True)
class Crane:
    """A complete crane description. ``efficiency`` is the per-sheave efficiency eta (Eq. 30).

    ``dataclasses.replace(crane, efficiency=1.0)`` is the same crane with lossless pulleys.
    """

    name: str
    gravity: float
    efficiency: float
    friction_smoothing_speed: float
    block: Block
    load: Load
    pulleys: tuple[Pulley, ...]
    drum: Drum
    anchors: tuple[Anchor, ...]
    reeving: Reeving
    limits: Limits
    travel: Travel = field(default_factory=Travel)
    rope: Rope = field(default_factory=Rope)
    source: str = field(default="", compare=False)

    def pulley(self, pulley_id: str) -> Pulley:
        """The pulley with this id (ids are strings)."""
        for pulley in self.pulleys:
            if pulley.id == pulley_id:
                return pulley
        raise KeyError(pulley_id)

    @property
    def pulley_ids(self) -> tuple[str, ...]:
        """Pulley ids in reeving order (the order of pulley speeds and angles)."""
        return tuple(pulley_id for pulley_id, _ in self.reeving.via)

    @property
    def span_names(self) -> tuple[str, ...]:
        """One name per free span, in reeving order, e.g. ``left-1``, ``1-2``, ``11-right``."""
        nodes = (self.reeving.start, *self.pulley_ids, self.reeving.end)
        return tuple(f"{a}-{b}" for a, b in zip(nodes[:-1], nodes[1:]))

    @property
    def total_mass(self) -> float:
        """Block plus load (kg)."""
        return self.block.mass + self.load.mass


# --------------------------------------------------------------------------------------------
# Parsing. Each helper takes the raw value and its dotted path, and raises ConfigError.


class _Reader:
    """Reads typed fields from the raw YAML mapping, naming the dotted path on error."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, path: str, value: Any, reason: str) -> ConfigError:
        return ConfigError(path, value, reason, self.source)

    def mapping(self, raw: Any, path: str) -> Mapping[str, Any]:
        if not isinstance(raw, Mapping):
            raise self.fail(path, raw, "must be a mapping")
        return raw

    def get(self, raw: Mapping[str, Any], key: str, path: str, default: Any = ...) -> Any:
        if key not in raw:
            if default is ...:
                raise self.fail(f"{path}.{key}" if path else key, None, "missing field")
            return default
        return raw[key]

    def number(
        self,
        value: Any,
        path: str,
        *,
        low: float | None = None,
        high: float | None = None,
        low_open: bool = False,
        high_open: bool = False,
        unbounded: bool = False,
    ) -> float:
        """``value`` as a float within the bounds; ``unbounded``: +inf (YAML's ``.inf``) is
        also taken, for a field whose infinity means "no limit"."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(path, value, "must be a number")
        number = float(value)
        if unbounded and number == math.inf:
            return number
        if not math.isfinite(number):
            raise self.fail(path, value, "must be finite" + (" or .inf" if unbounded else ""))
        if low is not None and (number < low or (low_open and number == low)):
            raise self.fail(path, value, f"must be {'>' if low_open else '>='} {low:g}")
        if high is not None and (number > high or (high_open and number == high)):
            raise self.fail(path, value, f"must be {'<' if high_open else '<='} {high:g}")
        return number

    def vector(self, value: Any, path: str, *, unit: bool = False) -> Vector:
        if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 3:
            raise self.fail(path, value, "must be a list of 3 numbers")
        vec = tuple(
            self.number(v, f"{path}[{i}]", low=-MAX_COORDINATE, high=MAX_COORDINATE)
            for i, v in enumerate(value)
        )
        if unit:
            norm = math.sqrt(sum(v * v for v in vec))
            if norm < 1e-9:
                raise self.fail(path, value, "must not be a zero vector")
            vec = tuple(v / norm for v in vec)
        return vec  # type: ignore[return-value]

    def choice(self, value: Any, path: str, choices: Sequence[str]) -> str:
        if value not in choices:
            raise self.fail(path, value, f"must be one of {', '.join(choices)}")
        return str(value)

    def ident(self, value: Any, path: str) -> str:
        if isinstance(value, bool) or not isinstance(value, (int, str)) or str(value) == "":
            raise self.fail(path, value, "must be a non-empty id (number or name)")
        return str(value)


def _inertia(reader: _Reader, value: Any, path: str) -> Matrix:
    if (
        isinstance(value, Sequence)
        and len(value) == 3
        and not any(isinstance(v, Sequence) for v in value)
    ):
        diag = reader.vector(value, path)
        matrix = tuple(tuple(diag[i] if i == j else 0.0 for j in range(3)) for i in range(3))
    elif isinstance(value, Sequence) and len(value) == 3:
        matrix = tuple(reader.vector(row, f"{path}[{i}]") for i, row in enumerate(value))
    else:
        raise reader.fail(path, value, "must be [Jxx, Jyy, Jzz] or a 3x3 matrix")
    for i in range(3):
        for j in range(3):
            if abs(matrix[i][j] - matrix[j][i]) > 1e-9 * (1.0 + abs(matrix[i][j])):
                raise reader.fail(path, value, "must be symmetric")
    eig = _symmetric_eigenvalues(matrix)
    if min(eig) <= 0.0:
        raise reader.fail(path, value, "must be positive definite")
    a, b, c = sorted(eig)
    if c > a + b + 1e-9 * c:
        raise reader.fail(path, value, "violates the triangle inequality of a rigid body")
    return matrix  # type: ignore[return-value]


def _symmetric_eigenvalues(matrix: Sequence[Sequence[float]]) -> list[float]:
    import numpy as np

    return list(np.linalg.eigvalsh(np.array(matrix, dtype=float)))


def _efficiency(reader: _Reader, value: Any) -> float:
    if isinstance(value, Mapping):
        eta_f = reader.number(
            reader.get(value, "bearing_friction", "efficiency"),
            "efficiency.bearing_friction",
            low=0.0,
            high=MAX_RESISTANCE,
        )
        eta_e = reader.number(
            reader.get(value, "rope_stiffness", "efficiency"),
            "efficiency.rope_stiffness",
            low=0.0,
            high=MAX_RESISTANCE,
        )
        # The derived efficiency is checked like a given one.
        derived = efficiency_from_resistances(eta_f, eta_e)
        return reader.number(
            derived,
            "efficiency (from bearing_friction and rope_stiffness)",
            low=0.0,
            high=1.0,
            low_open=True,
        )
    return reader.number(value, "efficiency", low=0.0, high=1.0, low_open=True)


def crane_from_dict(raw: Any, source: str = "") -> Crane:
    """Build and validate a :class:`Crane` from a parsed YAML mapping."""
    reader = _Reader(source)
    raw = reader.mapping(raw, "<root>")
    get = reader.get

    name = str(get(raw, "name", "", "crane"))
    gravity = reader.number(
        get(raw, "gravity", "", 9.80665), "gravity", low=0.0, low_open=True, high=100.0
    )
    efficiency = _efficiency(reader, get(raw, "efficiency", ""))
    smoothing = reader.number(
        get(raw, "friction_smoothing_speed", "", 0.01),
        "friction_smoothing_speed",
        low=0.0,
        low_open=True,
    )

    raw_block = reader.mapping(get(raw, "block", ""), "block")
    block = Block(
        mass=reader.number(
            get(raw_block, "mass", "block"), "block.mass", low=0.0, low_open=True, high=MAX_MASS
        ),
        inertia=_inertia(reader, get(raw_block, "inertia", "block"), "block.inertia"),
        start_position=reader.vector(
            get(raw_block, "start_position", "block"), "block.start_position"
        ),
    )
    raw_load = reader.mapping(get(raw, "load", ""), "load")
    load = Load(
        mass=reader.number(get(raw_load, "mass", "load"), "load.mass", low=0.0, high=MAX_MASS),
        mount_point=reader.vector(get(raw_load, "mount_point", "load"), "load.mount_point"),
    )

    raw_pulleys = get(raw, "pulleys", "")
    if not isinstance(raw_pulleys, Sequence) or isinstance(raw_pulleys, str) or not raw_pulleys:
        raise reader.fail("pulleys", raw_pulleys, "must be a non-empty list")
    pulleys: list[Pulley] = []
    for i, raw_p in enumerate(raw_pulleys):
        path = f"pulleys[{i}]"
        raw_p = reader.mapping(raw_p, path)
        pid = reader.ident(get(raw_p, "id", path), f"{path}.id")
        if any(p.id == pid for p in pulleys):
            raise reader.fail(f"{path}.id", raw_p["id"], "duplicate pulley id")
        diameter = reader.number(
            get(raw_p, "diameter", path),
            f"{path}.diameter",
            low=0.0,
            low_open=True,
            high=MAX_LENGTH,
        )
        pulleys.append(
            Pulley(
                id=pid,
                radius=0.5 * diameter,
                centre=reader.vector(get(raw_p, "centre", path), f"{path}.centre"),
                shaft=reader.vector(get(raw_p, "shaft", path), f"{path}.shaft", unit=True),
                on_block=reader.choice(get(raw_p, "body", path), f"{path}.body", BODIES) == "block",
            )
        )

    drum = _drum(reader, reader.mapping(get(raw, "drum", ""), "drum"))

    anchors: list[Anchor] = []
    raw_anchors = get(raw, "anchors", "", [])
    if not isinstance(raw_anchors, Sequence) or isinstance(raw_anchors, str):
        raise reader.fail("anchors", raw_anchors, "must be a list")
    for i, raw_a in enumerate(raw_anchors):
        path = f"anchors[{i}]"
        raw_a = reader.mapping(raw_a, path)
        anchors.append(
            Anchor(
                id=reader.ident(get(raw_a, "id", path), f"{path}.id"),
                point=reader.vector(get(raw_a, "point", path), f"{path}.point"),
                on_block=reader.choice(get(raw_a, "body", path), f"{path}.body", BODIES) == "block",
            )
        )

    end_ids = [e.id for e in drum.ends] + [a.id for a in anchors]
    for i, eid in enumerate(end_ids):
        if eid in end_ids[:i] or any(p.id == eid for p in pulleys):
            raise reader.fail("anchors", eid, "rope-end ids must be unique and not pulley ids")

    raw_reeving = reader.mapping(get(raw, "reeving", ""), "reeving")
    start = reader.ident(get(raw_reeving, "from", "reeving"), "reeving.from")
    end = reader.ident(get(raw_reeving, "to", "reeving"), "reeving.to")
    for key, value in (("from", start), ("to", end)):
        if value not in end_ids:
            raise reader.fail(
                f"reeving.{key}", value, f"unknown rope end (known: {', '.join(end_ids)})"
            )
    if start == end:
        raise reader.fail("reeving.to", end, "must differ from reeving.from")
    raw_via = get(raw_reeving, "via", "reeving")
    if not isinstance(raw_via, Sequence) or isinstance(raw_via, str) or not raw_via:
        raise reader.fail("reeving.via", raw_via, "must be a non-empty list")
    known = {p.id for p in pulleys}
    via: list[tuple[str, str]] = []
    for i, raw_v in enumerate(raw_via):
        path = f"reeving.via[{i}]"
        raw_v = reader.mapping(raw_v, path)
        pid = reader.ident(get(raw_v, "pulley", path), f"{path}.pulley")
        if pid not in known:
            raise reader.fail(f"{path}.pulley", raw_v["pulley"], "unknown pulley id")
        if any(pid == v[0] for v in via):
            raise reader.fail(f"{path}.pulley", raw_v["pulley"], "pulley reeved twice")
        via.append((pid, reader.choice(get(raw_v, "wrap", path), f"{path}.wrap", WRAP_SENSES)))
    used_ends = {start, end}
    for d_end in drum.ends:
        if d_end.id not in used_ends:
            raise reader.fail("drum.ends", d_end.id, "drum rope end is not used by the reeving")
    if not any(e.id in used_ends for e in drum.ends):
        raise reader.fail("reeving", f"{start}..{end}", "the rope must end on the drum")

    raw_limits = reader.mapping(get(raw, "limits", "", {}), "limits")
    raw_max_tension = get(raw_limits, "max_tension", "limits", None)
    limits = Limits(
        two_block_clearance=reader.number(
            get(raw_limits, "two_block_clearance", "limits", 0.3),
            "limits.two_block_clearance",
            low=0.0,
        ),
        max_tension=math.inf
        if raw_max_tension is None
        else reader.number(
            raw_max_tension, "limits.max_tension", low=0.0, low_open=True, unbounded=True
        ),
    )

    travel = _travel(reader, reader.mapping(get(raw, "travel", "", {}), "travel"))
    raw_rope = reader.mapping(get(raw, "rope", "", {}), "rope")
    raw_stiffness = get(raw_rope, "axial_stiffness", "rope", None)
    # ``.inf`` (YAML's infinity) is the inextensible rope, as is no value.
    rope = Rope(
        axial_stiffness=math.inf
        if raw_stiffness is None
        else reader.number(
            raw_stiffness, "rope.axial_stiffness", low=1e3, high=1e12, unbounded=True
        )
    )
    crane = Crane(
        name=name,
        gravity=gravity,
        efficiency=efficiency,
        friction_smoothing_speed=smoothing,
        block=block,
        load=load,
        pulleys=tuple(pulleys),
        drum=drum,
        anchors=tuple(anchors),
        reeving=Reeving(start=start, via=tuple(via), end=end),
        limits=limits,
        travel=travel,
        rope=rope,
        source=source,
    )
    return crane


def _drum(reader: _Reader, raw: Mapping[str, Any]) -> Drum:
    get = reader.get
    kind = reader.choice(get(raw, "type", "drum"), "drum.type", DRUM_TYPES)
    centre = reader.vector(get(raw, "centre", "drum"), "drum.centre")
    axis = reader.vector(get(raw, "axis", "drum"), "drum.axis", unit=True)
    radius = reader.number(
        get(raw, "pitch_radius", "drum"),
        "drum.pitch_radius",
        low=0.0,
        low_open=True,
        high=MAX_LENGTH,
    )
    pitch = reader.number(
        get(raw, "groove_pitch", "drum"),
        "drum.groove_pitch",
        low=0.0,
        low_open=True,
        high=MAX_LENGTH,
    )
    raw_ends = get(raw, "ends", "drum")
    expected = 2 if kind == "duplex" else 1
    if not isinstance(raw_ends, Sequence) or isinstance(raw_ends, str) or len(raw_ends) != expected:
        raise reader.fail("drum.ends", raw_ends, f"a {kind} drum has {expected} rope end(s)")
    ends = []
    for i, raw_e in enumerate(raw_ends):
        path = f"drum.ends[{i}]"
        raw_e = reader.mapping(raw_e, path)
        entry = reader.vector(get(raw_e, "entry", path), f"{path}.entry")
        rel = [entry[k] - centre[k] for k in range(3)]
        axial = sum(rel[k] * axis[k] for k in range(3))
        radial = math.sqrt(max(sum(r * r for r in rel) - axial * axial, 0.0))
        if abs(radial - radius) > 1e-3 * radius:
            raise reader.fail(
                f"{path}.entry",
                list(entry),
                f"is {radial:.4f} m from the drum axis, not the pitch radius {radius:.4f} m",
            )
        limits_raw = get(raw_e, "groove_limits", path)
        if (
            not isinstance(limits_raw, Sequence)
            or isinstance(limits_raw, str)
            or len(limits_raw) != 2
        ):
            raise reader.fail(f"{path}.groove_limits", limits_raw, "must be [min, max] (m)")
        lo, hi = (reader.number(v, f"{path}.groove_limits[{k}]") for k, v in enumerate(limits_raw))
        if not lo < axial < hi:
            raise reader.fail(
                f"{path}.groove_limits",
                list(limits_raw),
                f"must contain the entry's axial coordinate {axial:.4f} m",
            )
        ends.append(
            DrumEnd(
                id=reader.ident(get(raw_e, "id", path), f"{path}.id"),
                entry=entry,
                travel=reader.choice(
                    get(raw_e, "travel", path, "toward_centre"), f"{path}.travel", TRAVEL_CHOICES
                ),
                groove_limits=(lo, hi),
                dead_wraps=reader.number(
                    get(raw_e, "dead_wraps", path, 2.0), f"{path}.dead_wraps", low=0.0
                ),
            )
        )
    return Drum(
        kind=kind,
        pitch_radius=radius,
        groove_pitch=pitch,
        centre=centre,
        axis=axis,
        max_speed=reader.number(
            get(raw, "max_speed", "drum"), "drum.max_speed", low=0.0, low_open=True, high=MAX_RATE
        ),
        max_acceleration=reader.number(
            get(raw, "max_acceleration", "drum"),
            "drum.max_acceleration",
            low=0.0,
            low_open=True,
            high=MAX_RATE,
        ),
        ends=tuple(ends),
        brake_deceleration=reader.number(
            get(raw, "brake_deceleration", "drum", 0.0),
            "drum.brake_deceleration",
            low=0.0,
            high=MAX_RATE,
        ),
    )


def _travel(reader: _Reader, raw: Mapping[str, Any]) -> Travel:
    get = reader.get

    def number(
        key: str, default: float, low: float | None = 0.0, high: float = MAX_COORDINATE
    ) -> float:
        return reader.number(get(raw, key, "travel", default), f"travel.{key}", low=low, high=high)

    raw_range = get(raw, "trolley_range", "travel", [0.0, 0.0])
    if not isinstance(raw_range, Sequence) or isinstance(raw_range, str) or len(raw_range) != 2:
        raise reader.fail("travel.trolley_range", raw_range, "must be [min, max] (m)")
    low, high = (
        reader.number(v, f"travel.trolley_range[{k}]", low=-MAX_COORDINATE, high=MAX_COORDINATE)
        for k, v in enumerate(raw_range)
    )
    if low > high:
        raise reader.fail("travel.trolley_range", list(raw_range), "min must not exceed max")
    runway = number("runway_radius", 0.0)
    if runway > 0.0 and max(abs(low), abs(high)) > runway:
        raise reader.fail(
            "travel.trolley_range",
            list(raw_range),
            f"must lie within the runway radius {runway:g} m",
        )
    start = number("trolley_start", 0.0, low=-MAX_COORDINATE)
    if not low <= start <= high:
        raise reader.fail(
            "travel.trolley_start", start, f"must lie in the trolley range [{low:g}, {high:g}] m"
        )
    return Travel(
        runway_radius=runway,
        trolley_range=(low, high),
        trolley_start=start,
        bridge_start=number("bridge_start", 0.0, low=-2.0 * math.pi, high=2.0 * math.pi),
        trolley_max_speed=number("trolley_max_speed", 0.0, high=MAX_RATE),
        trolley_max_acceleration=number("trolley_max_acceleration", 0.0, high=MAX_RATE),
        bridge_max_speed=number("bridge_max_speed", 0.0, high=MAX_RATE),
        bridge_max_acceleration=number("bridge_max_acceleration", 0.0, high=MAX_RATE),
    )


def read_crane(path: str | Path) -> Crane:
    """Read a crane YAML file and validate its fields (ConfigError, one line); its geometry is
    checked when it is compiled: :func:`crane_dynamics.load_crane` does both."""
    from crane_dynamics.model.yaml_source import YamlSourceError, read_yaml

    path = Path(path)
    try:
        raw, _ = read_yaml(path)
    except OSError as exc:
        raise ConfigError("config", str(path), f"cannot be read ({exc.strerror})") from None
    except YamlSourceError as exc:
        where = f"line {exc.line}" if exc.line is not None else "file"
        raise ConfigError(where, str(path), exc.reason, str(path)) from None
    return crane_from_dict(raw, source=str(path))


def with_load_mass(crane: Crane, mass: float) -> Crane:
    """The same crane carrying a load of ``mass`` kg (validated like the file's field)."""
    _Reader(crane.source).number(mass, "load.mass", low=0.0, high=MAX_MASS)
    return dataclasses.replace(crane, load=dataclasses.replace(crane.load, mass=float(mass)))
