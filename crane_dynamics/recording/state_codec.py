"""The complete :class:`CraneState` as one flat float64 vector, and back.

The node's topics carry what a controller needs, not every field of the state (no tangent-point
angles, no energies). For analysis and exact re-simulation the recorder also writes the whole
state on ``~/crane_state`` as a ``std_msgs/Float64MultiArray``: one dimension labelled
``crane_state``, and the fields concatenated in :class:`StateLayout` order (C order within a
field). The layout (field names and shapes) is stored once in the file's ``crane_dynamics``
metadata record; a file alone is therefore decodable. Values are the float64 of the state,
bit for bit (``brake_engaged`` as 0.0 or 1.0).

Files recorded before the trolley and the bridge moved and the rope could stretch (formats 1
and 2) lack the fields of :data:`LATER_FIELDS`; their layouts still read, and decoding fills
those fields with what they were then: the trolley and the bridge at rest at 0, the brake
released, the hook relative to the trolley where it is in the world, and no stretch (an
inextensible rope) (:func:`with_later_defaults`).
"""

from __future__ import annotations

import array
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from functools import cached_property
from typing import Any

import numpy as np
import yaml

from crane_dynamics.model.state import CraneState

LABEL = "crane_state"
# CraneState fields a file may lack (added with the trolley's and the bridge's motion, the
# brake and the elastic rope, and its strain energy).
LATER_FIELDS = (
    "trolley_position",
    "trolley_speed",
    "bridge_angle",
    "bridge_speed",
    "travel_work",
    "hook_position_trolley",
    "brake_engaged",
    "rope_stretch",
    "elastic_energy",
)
# Fields that are bool in CraneState, float in the vector.
BOOL_FIELDS = ("brake_engaged",)


def with_later_defaults(values: dict[str, Any]) -> dict[str, Any]:
    """``values`` (a decoded state, one or many) with the missing :data:`LATER_FIELDS` filled
    as a crane with an inextensible rope whose trolley and bridge stood still at 0 had them."""
    hook = np.asarray(values["hook_position"])
    scalar = hook.ndim == 1
    for name in LATER_FIELDS:
        if name in values:
            continue
        if name == "hook_position_trolley":
            values[name] = hook.copy()
        elif scalar:
            values[name] = 0.0
        else:
            values[name] = np.zeros(hook.shape[0])
    return values


@dataclass(frozen=True)
class StateLayout:
    """Field names and shapes, in vector order. ``width`` is the vector length."""

    fields: tuple[tuple[str, tuple[int, ...]], ...]

    @classmethod
    def from_state(cls, state: CraneState) -> StateLayout:
        return cls(
            tuple(
                (f.name, tuple(int(n) for n in np.shape(getattr(state, f.name))))
                for f in fields(state)
            )
        )

    @cached_property
    def width(self) -> int:
        return sum(int(np.prod(shape)) for _, shape in self.fields)

    @cached_property
    def _slices(self) -> tuple[tuple[str, int, int, tuple[int, ...]], ...]:
        out = []
        start = 0
        for name, shape in self.fields:
            size = int(np.prod(shape))
            out.append((name, start, start + size, shape))
            start += size
        return tuple(out)

    def slices(self) -> dict[str, tuple[slice, tuple[int, ...]]]:
        return {name: (slice(a, b), shape) for name, a, b, shape in self._slices}

    @cached_property
    def _scalars(self) -> tuple[tuple[str, int], ...]:
        return tuple((name, a) for name, a, _, shape in self._slices if shape == ())

    @cached_property
    def _arrays(self) -> tuple[tuple[str, int, int], ...]:
        return tuple((name, a, b) for name, a, b, shape in self._slices if shape != ())

    def encode(self, state: CraneState) -> np.ndarray:
        """The state as a (width,) float64 vector."""
        out = np.empty(self.width, dtype=np.float64)
        for name, a in self._scalars:
            out[a] = getattr(state, name)
        for name, a, b in self._arrays:
            out[a:b] = np.asarray(getattr(state, name)).reshape(-1)
        return out

    def decode(self, vector: Sequence[float] | np.ndarray) -> dict[str, Any]:
        """The fields of one vector (floats for scalars, arrays otherwise)."""
        vec = np.asarray(vector, dtype=np.float64)
        if vec.shape != (self.width,):
            raise ValueError(f"state vector has {vec.size} values, layout needs {self.width}")
        out: dict[str, Any] = {}
        for name, a, b, shape in self._slices:
            out[name] = float(vec[a]) if shape == () else vec[a:b].reshape(shape)
        return with_later_defaults(out)

    def decode_many(self, matrix: np.ndarray) -> dict[str, np.ndarray]:
        """Columns of an (n, width) matrix as arrays of shape (n, *field shape)."""
        mat = np.asarray(matrix, dtype=np.float64).reshape(-1, self.width)
        return with_later_defaults(
            {
                name: mat[:, a:b].reshape((mat.shape[0], *shape))
                for name, a, b, shape in self._slices
            }
        )

    def to_state(self, vector: Sequence[float] | np.ndarray) -> CraneState:
        """A CraneState from a vector (fields a legacy layout lacks are filled, see
        :func:`with_later_defaults`)."""
        values = self.decode(vector)
        for name in BOOL_FIELDS:
            values[name] = bool(values[name])
        return CraneState(**values)

    def to_yaml(self) -> str:
        return yaml.safe_dump(
            [[name, list(shape)] for name, shape in self.fields],
            default_flow_style=True,
            width=1 << 16,
        ).strip()

    @classmethod
    def from_yaml(cls, text: str) -> StateLayout:
        """The layout of :meth:`to_yaml`; ValueError if ``text`` is not one of CraneState."""
        from crane_dynamics.model.yaml_source import parse_yaml

        raw = parse_yaml(text, "state_layout")
        known = {f.name for f in fields(CraneState)}
        if not isinstance(raw, list):
            raise ValueError("not a list of [field, shape]")
        out = []
        for item in raw:
            if not (
                isinstance(item, list)
                and len(item) == 2
                and item[0] in known
                and isinstance(item[1], list)
                and all(
                    isinstance(n, int) and not isinstance(n, bool) and 0 <= n <= 4096
                    for n in item[1]
                )
                and len(item[1]) <= 3
            ):
                raise ValueError(f"bad entry {str(item)[:60]}")
            out.append((str(item[0]), tuple(int(n) for n in item[1])))
        names = {name for name, _ in out}
        if len(names) != len(out) or not names <= known or not known - names <= set(LATER_FIELDS):
            raise ValueError("its fields are not CraneState's")
        return cls(tuple(out))


def to_message(vector: np.ndarray) -> Any:
    """A Float64MultiArray holding ``vector``."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

    width = int(vector.size)
    data = array.array("d")
    data.frombytes(np.ascontiguousarray(vector, dtype=np.float64).tobytes())
    return Float64MultiArray(
        layout=MultiArrayLayout(
            dim=[MultiArrayDimension(label=LABEL, size=width, stride=width)], data_offset=0
        ),
        data=data,
    )


def vectors_to_matrix(vectors: Iterable[Sequence[float]], width: int) -> np.ndarray:
    """Stack vectors into an (n, width) float64 matrix."""
    rows = [np.asarray(v, dtype=np.float64) for v in vectors]
    if not rows:
        return np.zeros((0, width))
    return np.vstack(rows)


def max_abs_difference(a: Mapping[str, Any], b: Mapping[str, Any]) -> dict[str, float]:
    """Per field, the largest |a - b| (NaN in both places counts as equal, NaN in one as inf)."""
    out: dict[str, float] = {}
    for name in a:
        x = np.asarray(a[name], dtype=np.float64)
        y = np.asarray(b[name], dtype=np.float64)
        both_nan = np.isnan(x) & np.isnan(y)
        diff = np.where(both_nan, 0.0, np.abs(x - y))
        diff = np.where(np.isnan(diff), np.inf, diff)
        out[name] = float(np.max(diff)) if diff.size else 0.0
    return out
