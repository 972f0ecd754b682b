"""Dotted field paths into a :class:`~crane_dynamics.Crane`: parse, read, and replace.

A path names one number or one vector of the frozen crane description, the way the crane file's
error messages do: ``efficiency``, ``load.mass``, ``load.mount_point``, ``pulleys[3].centre[0]``.
Two conveniences a crane maker's drawing needs:

- ``pulleys[id=7]`` selects a pulley (or drum end, or anchor) by its id instead of its index;
- ``pulleys[..].diameter`` reads and sets the sheave's diameter (the model stores the radius).

:func:`replace_field` rebuilds the crane with ``dataclasses.replace`` level by level, so the
result is again a plain frozen :class:`Crane`; :func:`check_value` applies the crane file's
range rules to the replaced number (a sampled efficiency above 1 is not a crane).
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from typing import Any

from crane_dynamics.model.config import Block, Crane, Load, Pulley

_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[[^\]]*\])*)")
_INDEX = re.compile(r"\[([^\]]*)\]")

# (owner type, attribute) -> (stored attribute, factor): value = stored * factor.
_ALIASES = {(Pulley, "diameter"): ("radius", 2.0)}

# Range rules of the crane file for the numbers a study is likely to vary:
# (owner type, attribute) -> (low, low_open, high).
_RANGES = {
    (Crane, "efficiency"): (0.0, True, 1.0),
    (Crane, "gravity"): (0.0, True, math.inf),
    (Crane, "friction_smoothing_speed"): (0.0, True, math.inf),
    (Load, "mass"): (0.0, False, math.inf),
    (Block, "mass"): (0.0, True, math.inf),
    (Pulley, "radius"): (0.0, True, math.inf),
    (Pulley, "diameter"): (0.0, True, math.inf),
}


class FieldError(ValueError):
    """A path that does not name a number or vector of the crane; args: (path, reason)."""


@dataclass(frozen=True)
class _Step:
    kind: str  # "attr", "index" or "id"
    key: Any  # attribute name, integer index, or id string


def parse_path(path: str) -> tuple[_Step, ...]:
    """``pulleys[id=7].centre[0]`` -> attr pulleys, id 7, attr centre, index 0."""
    if not isinstance(path, str) or not path:
        raise FieldError(path, "must be a dotted field path such as pulleys[3].centre[0]")
    steps: list[_Step] = []
    for part in path.split("."):
        match = _SEGMENT.fullmatch(part)
        if match is None:
            raise FieldError(path, f"cannot read the segment {part!r}")
        steps.append(_Step("attr", match.group(1)))
        for raw in _INDEX.findall(match.group(2)):
            raw = raw.strip()
            if raw.startswith("id="):
                steps.append(_Step("id", raw[3:].strip()))
            elif re.fullmatch(r"-?\d+", raw):
                steps.append(_Step("index", int(raw)))
            else:
                raise FieldError(path, f"[{raw}] must be an index [3] or an id [id=7]")
    return tuple(steps)


def _child(node: Any, step: _Step, path: str) -> Any:
    if step.kind == "attr":
        alias = _ALIASES.get((type(node), step.key))
        if alias is not None:
            return getattr(node, alias[0]) * alias[1]
        if not dataclasses.is_dataclass(node) or step.key not in {
            f.name for f in dataclasses.fields(node)
        }:
            raise FieldError(path, f"{type(node).__name__} has no field {step.key!r}")
        return getattr(node, step.key)
    if not isinstance(node, tuple):
        raise FieldError(path, f"cannot index a {type(node).__name__}")
    if step.kind == "index":
        if not -len(node) <= step.key < len(node):
            raise FieldError(path, f"index {step.key} is out of range (length {len(node)})")
        return node[step.key]
    for item in node:
        if str(getattr(item, "id", None)) == step.key:
            return item
    ids = ", ".join(str(getattr(item, "id", "?")) for item in node)
    raise FieldError(path, f"no item with id {step.key} (ids: {ids})")


def get_field(crane: Crane, path: str) -> float | tuple[float, ...]:
    """The number or vector at ``path``; FieldError if it names anything else."""
    node: Any = crane
    for step in parse_path(path):
        node = _child(node, step, path)
    if isinstance(node, bool) or not (
        isinstance(node, (int, float))
        or (
            isinstance(node, tuple)
            and node
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in node)
        )
    ):
        raise FieldError(path, "does not name a number or a vector of numbers")
    return float(node) if not isinstance(node, tuple) else tuple(float(v) for v in node)


def _rebuilt(node: Any, steps: tuple[_Step, ...], value: Any, path: str) -> Any:
    step, rest = steps[0], steps[1:]
    if step.kind == "attr":
        alias = _ALIASES.get((type(node), step.key))
        if alias is not None:
            if rest:
                raise FieldError(path, f"{step.key} is a number")
            return dataclasses.replace(node, **{alias[0]: value / alias[1]})
        child = _child(node, step, path)
        new = value if not rest else _rebuilt(child, rest, value, path)
        return dataclasses.replace(node, **{step.key: new})
    child = _child(node, step, path)
    index = node.index(child) if step.kind == "id" else step.key % len(node)
    new = value if not rest else _rebuilt(child, rest, value, path)
    return node[:index] + (new,) + node[index + 1 :]


def replace_field(crane: Crane, path: str, value: float | tuple[float, ...]) -> Crane:
    """The crane with the number or vector at ``path`` replaced by ``value``."""
    current = get_field(crane, path)
    if isinstance(current, tuple):
        value = tuple(float(v) for v in value)
        if len(value) != len(current):
            raise FieldError(path, f"needs {len(current)} numbers")
    else:
        value = float(value)
    return _rebuilt(crane, parse_path(path), value, path)


def check_value(crane: Crane, path: str, value: float | tuple[float, ...]) -> str | None:
    """Why ``value`` cannot stand at ``path`` (the crane file's rules), or None if it can."""
    values = value if isinstance(value, tuple) else (value,)
    if not all(math.isfinite(v) for v in values):
        return "must be finite"
    steps = parse_path(path)
    owner: Any = crane
    for step in steps[:-1]:
        owner = _child(owner, step, path)
    last = steps[-1]
    if last.kind != "attr":
        return None
    rule = _RANGES.get((type(owner), last.key))
    if rule is None:
        return None
    low, low_open, high = rule
    for v in values:
        if v < low or (low_open and v == low):
            return f"must be {'>' if low_open else '>='} {low:g}"
        if v > high:
            return f"must be <= {high:g}"
    return None
