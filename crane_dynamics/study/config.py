"""The study file: frozen dataclasses built from YAML and validated once, at load, and its cases.

A study varies fields of the crane (dotted paths, see :mod:`crane_dynamics.study.fields`) over
a grid or by Monte Carlo, and evaluates every case with the same scenario. Layout (complete,
commented examples: ``config/studies/tolerances.yaml``, ``config/studies/load_sweep.yaml``)::

    name: tolerances
    scenario: ../scenarios/paper_lift.yaml   # relative to the study file
    crane: ../polar_crane.yaml               # optional: instead of the scenario's crane
    evaluate: scenario                       # scenario: run the lift (dynamics, every metric)
                                             # statics: equilibria along the lift only
    statics_step: 1.0                        # m (or rad of drum) between equilibria (statics)
    batch_size: 10                           # cases per Dask task and per Parquet part file
    retries: 2                               # Dask retries of a batch whose worker died
    metrics: [static_deviation_per_10m, ...] # optional; default: all (see metrics.py)
    requirement: {metric: static_deviation_per_10m, limit: 0.005}
    monte_carlo:                             # or grid:, exactly one of them
      samples: 1000
      seed: 20261216
      parameters:
        - field: pulleys[id=2].centre[0]     # quoted in a flow mapping: {field: "..."}
          distribution: normal
          sd: 0.0005
        - {field: efficiency, distribution: truncated_normal, sd: 0.004, low: -0.01, high: 0.01}
        - {field: load.mount_point, distribution: uniform, low: [-0.05, -0.05, 0],
           high: [0.05, 0.05, 0]}
    grid:
      parameters:
        - {field: load.mass, values: [50000, 100000]}
        - {field: "block.start_position[2]", range: {start: -30, stop: -10, num: 5}}

A Monte Carlo draw is by default an offset from the nominal value (``apply: offset``); ``apply:
value`` sets the value itself and ``apply: scale`` multiplies. A grid's values are by default
the values themselves (``apply: value``). Vector fields take a scalar (each component drawn
independently with it) or one number per component.

Case ``i`` of a Monte Carlo draws from its own generator, ``numpy.random.default_rng([seed,
i])``: a case's values depend on the seed and its number only, never on the number of workers,
the batch it ran in, or how many cases the study has (a study of 2,000 samples extends the one
of 1,000 with the same seed).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from crane_dynamics.errors import ConfigError
from crane_dynamics.model.compiled import load_crane
from crane_dynamics.model.config import Crane
from crane_dynamics.scenario import LATERAL_LIMIT, Scenario, load_scenario
from crane_dynamics.study.fields import FieldError, get_field
from crane_dynamics.study.metrics import METRICS

EVALUATIONS = ("scenario", "statics")
DISTRIBUTIONS = ("normal", "uniform", "truncated_normal")
APPLY_MODES = ("offset", "value", "scale")

Value = float | tuple[float, ...]


@dataclass(frozen=True)
class Parameter:
    """One varied field: a Monte Carlo distribution or a grid's values.

    ``nominal`` is the base crane's value; ``columns`` name its number(s) in the results.
    For a distribution, ``spec`` holds numpy arrays of the field's shape (mean, sd, low, high).
    """

    field: str
    apply: str
    nominal: Value
    distribution: str | None = None
    spec: tuple[tuple[str, tuple[float, ...]], ...] = ()
    values: tuple[Value, ...] = ()

    @property
    def size(self) -> int:
        return len(self.nominal) if isinstance(self.nominal, tuple) else 1

    @property
    def columns(self) -> tuple[str, ...]:
        if isinstance(self.nominal, tuple):
            return tuple(f"{self.field}[{k}]" for k in range(len(self.nominal)))
        return (self.field,)

    def applied(self, draw: np.ndarray) -> Value:
        """The field's value from a draw (offset, value or scale of the nominal)."""
        nominal = np.atleast_1d(np.asarray(self.nominal, dtype=float))
        draw = np.atleast_1d(np.asarray(draw, dtype=float))
        if self.apply == "offset":
            value = nominal + draw
        elif self.apply == "scale":
            value = nominal * draw
        else:
            value = draw
        return (
            tuple(float(v) for v in value) if isinstance(self.nominal, tuple) else float(value[0])
        )

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One draw of the distribution (shape: the field's number of components)."""
        spec = {key: np.asarray(value) for key, value in self.spec}
        if self.distribution == "normal":
            return rng.normal(spec["mean"], spec["sd"])
        if self.distribution == "uniform":
            return rng.uniform(spec["low"], spec["high"])
        # Truncated normal by inversion of the CDF: one uniform per component, so the stream of
        # draws does not depend on acceptance (as rejection sampling's would).
        from scipy.special import ndtr, ndtri

        mean, sd = spec["mean"], spec["sd"]
        lo, hi = ndtr((spec["low"] - mean) / sd), ndtr((spec["high"] - mean) / sd)
        u = rng.uniform(0.0, 1.0, size=mean.shape)
        return np.clip(mean + sd * ndtri(lo + u * (hi - lo)), spec["low"], spec["high"])


@dataclass(frozen=True)
class Case:
    """One case: its number and the value of every varied field."""

    index: int
    values: tuple[tuple[str, Value], ...]


@dataclass(frozen=True)
class Study:
    """A validated study file (see the module docstring)."""

    name: str
    source: Path
    kind: str  # "monte_carlo" or "grid"
    scenario: Scenario
    crane: Crane
    evaluate: str
    statics_step: float
    batch_size: int
    retries: int
    metrics: tuple[str, ...]
    requirement_metric: str
    requirement_limit: float
    parameters: tuple[Parameter, ...]
    samples: int
    seed: int
    fingerprint: str  # of the study, scenario and crane texts (resume checks it)

    @property
    def case_count(self) -> int:
        if self.kind == "monte_carlo":
            return self.samples
        return math.prod(len(p.values) for p in self.parameters)

    @property
    def input_columns(self) -> tuple[str, ...]:
        return tuple(column for p in self.parameters for column in p.columns)

    def cases(self) -> list[Case]:
        """Every case, in case order (deterministic; see the module docstring)."""
        if self.kind == "grid":
            combos = itertools.product(*(p.values for p in self.parameters))
            return [
                Case(i, tuple((p.field, v) for p, v in zip(self.parameters, combo)))
                for i, combo in enumerate(combos)
            ]
        cases = []
        for i in range(self.samples):
            rng = np.random.default_rng([self.seed, i])
            cases.append(
                Case(i, tuple((p.field, p.applied(p.sample(rng))) for p in self.parameters))
            )
        return cases

    def evaluated_by(self, evaluate: str) -> Study:
        """The same study evaluated by ``scenario`` or ``statics`` (its own fingerprint)."""
        if evaluate not in EVALUATIONS:
            raise ConfigError("evaluate", evaluate, f"must be one of {', '.join(EVALUATIONS)}")
        if evaluate == self.evaluate:
            return self
        fingerprint = hashlib.sha256(f"{self.fingerprint}:{evaluate}".encode()).hexdigest()
        return dataclasses.replace(self, evaluate=evaluate, fingerprint=fingerprint)

    def nominal_case(self) -> Case:
        """The base crane as a case (every field at its nominal value), numbered -1."""
        return Case(-1, tuple((p.field, p.nominal) for p in self.parameters))


# --------------------------------------------------------------------------------------------
# Parsing.


class _Reader:
    def __init__(self, source: str):
        self.source = source

    def fail(self, path: str, value: Any, reason: str) -> ConfigError:
        return ConfigError(path, value, reason, self.source)

    def number(self, value: Any, path: str, *, positive: bool = False) -> float:
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            raise self.fail(path, value, "must be a finite number")
        if positive and value <= 0:
            raise self.fail(path, value, "must be > 0")
        return float(value)

    def integer(self, value: Any, path: str, low: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise self.fail(path, value, f"must be an integer >= {low}")
        return int(value)

    def choice(self, value: Any, path: str, choices: Sequence[str]) -> str:
        if value not in choices:
            raise self.fail(path, value, f"must be one of {', '.join(choices)}")
        return str(value)

    def mapping(self, value: Any, path: str) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(path, value, "must be a mapping")
        return value

    def shaped(self, value: Any, path: str, size: int, vector: bool) -> tuple[float, ...]:
        """A scalar (broadcast) or, for a vector field, one number per component."""
        if isinstance(value, Sequence) and not isinstance(value, str):
            if not vector or len(value) != size:
                expected = f"a number or a list of {size}" if vector else "a number"
                raise self.fail(path, value, f"must be {expected}")
            return tuple(self.number(v, f"{path}[{k}]") for k, v in enumerate(value))
        return (self.number(value, path),) * size

    def keys(self, raw: Mapping[str, Any], path: str, allowed: Sequence[str]) -> None:
        for key in raw:
            if key not in allowed:
                where = f"{path}.{key}" if path else str(key)
                raise self.fail(where, raw[key], f"unknown field (known: {', '.join(allowed)})")


_TOP_KEYS = (
    "name",
    "scenario",
    "crane",
    "evaluate",
    "statics_step",
    "batch_size",
    "retries",
    "metrics",
    "requirement",
    "monte_carlo",
    "grid",
)
_SPEC_KEYS = {
    "normal": ("mean", "sd"),
    "uniform": ("low", "high"),
    "truncated_normal": ("mean", "sd", "low", "high"),
}


def _distribution(
    reader: _Reader, raw: Mapping[str, Any], path: str, nominal: Value, apply: str
) -> tuple[str, tuple[tuple[str, tuple[float, ...]], ...]]:
    kind = reader.choice(raw.get("distribution"), f"{path}.distribution", DISTRIBUTIONS)
    vector = isinstance(nominal, tuple)
    size = len(nominal) if vector else 1
    reader.keys(raw, path, ("field", "apply", "distribution", *_SPEC_KEYS[kind]))
    default_mean = 1.0 if apply == "scale" else 0.0
    spec: dict[str, tuple[float, ...]] = {}
    for key in _SPEC_KEYS[kind]:
        if key not in raw:
            if key == "mean" and apply != "value":
                spec[key] = (default_mean,) * size
                continue
            raise reader.fail(
                f"{path}.{key}",
                None,
                f"missing field (a {kind} needs {', '.join(_SPEC_KEYS[kind])})",
            )
        spec[key] = reader.shaped(raw[key], f"{path}.{key}", size, vector)
    if "sd" in spec and any(v < 0 for v in spec["sd"]):
        raise reader.fail(f"{path}.sd", raw["sd"], "must be >= 0")
    if "low" in spec and any(lo > hi for lo, hi in zip(spec["low"], spec["high"])):
        raise reader.fail(f"{path}.low", raw["low"], "must be <= high")
    if kind == "truncated_normal":
        if any(s <= 0 for s in spec["sd"]):
            raise reader.fail(f"{path}.sd", raw["sd"], "must be > 0 for a truncated normal")
        if any(not lo <= m <= hi for lo, m, hi in zip(spec["low"], spec["mean"], spec["high"])):
            raise reader.fail(
                f"{path}.mean", raw.get("mean", default_mean), "must lie within [low, high]"
            )
    return kind, tuple(spec.items())


def _grid_values(
    reader: _Reader, raw: Mapping[str, Any], path: str, nominal: Value
) -> tuple[Value, ...]:
    reader.keys(raw, path, ("field", "apply", "values", "range"))
    vector = isinstance(nominal, tuple)
    size = len(nominal) if vector else 1
    if ("values" in raw) == ("range" in raw):
        raise reader.fail(path, dict(raw), "needs exactly one of values or range")
    if "range" in raw:
        spec = reader.mapping(raw["range"], f"{path}.range")
        reader.keys(spec, f"{path}.range", ("start", "stop", "num"))
        if vector:
            raise reader.fail(f"{path}.range", dict(spec), "a vector field needs values")
        start = reader.number(spec.get("start"), f"{path}.range.start")
        stop = reader.number(spec.get("stop"), f"{path}.range.stop")
        num = reader.integer(spec.get("num"), f"{path}.range.num", 1)
        return tuple(float(v) for v in np.linspace(start, stop, num))
    raw_values = raw["values"]
    if not isinstance(raw_values, Sequence) or isinstance(raw_values, str) or not raw_values:
        raise reader.fail(f"{path}.values", raw_values, "must be a non-empty list")
    values: list[Value] = []
    for k, value in enumerate(raw_values):
        if vector:
            values.append(
                reader.shaped(value, f"{path}.values[{k}]", size, True)
                if isinstance(value, Sequence)
                else None
            )  # type: ignore[arg-type]
            if values[-1] is None:
                raise reader.fail(f"{path}.values[{k}]", value, f"must be a list of {size}")
        else:
            values.append(reader.number(value, f"{path}.values[{k}]"))
    return tuple(values)


def _parameters(
    reader: _Reader, raw: Any, path: str, crane: Crane, kind: str
) -> tuple[Parameter, ...]:
    if not isinstance(raw, Sequence) or isinstance(raw, str) or not raw:
        raise reader.fail(path, raw, "must be a non-empty list")
    parameters: list[Parameter] = []
    for i, raw_p in enumerate(raw):
        p_path = f"{path}[{i}]"
        raw_p = reader.mapping(raw_p, p_path)
        field = raw_p.get("field")
        try:
            nominal = get_field(crane, field)
        except FieldError as exc:
            raise reader.fail(f"{p_path}.field", field, exc.args[1]) from None
        if any(p.field == field for p in parameters):
            raise reader.fail(f"{p_path}.field", field, "is varied twice")
        apply = reader.choice(
            raw_p.get("apply", "offset" if kind == "monte_carlo" else "value"),
            f"{p_path}.apply",
            APPLY_MODES,
        )
        if kind == "monte_carlo":
            distribution, spec = _distribution(reader, raw_p, p_path, nominal, apply)
            parameters.append(Parameter(field, apply, nominal, distribution, spec))
        else:
            values = _grid_values(reader, raw_p, p_path, nominal)
            parameters.append(
                Parameter(
                    field,
                    "value",
                    nominal,
                    values=tuple(parameter_value(apply, nominal, v) for v in values),
                )
            )
    return tuple(parameters)


def parameter_value(apply: str, nominal: Value, value: Value) -> Value:
    """A grid value as the field's value (offset from / scale of the nominal, or itself)."""
    return Parameter("", apply, nominal).applied(np.asarray(value, dtype=float))


def _read(path: Path) -> tuple[str, Any]:
    """The study file's text and value, through the project's one YAML reader (its numbers as
    YAML 1.2 reads them, special files refused unread, the size and depth bounded)."""
    from crane_dynamics.model.yaml_source import YamlSourceError, read_yaml

    try:
        raw, text = read_yaml(path)
    except OSError as exc:
        raise ConfigError("study", str(path), f"cannot be read ({exc.strerror})") from None
    except YamlSourceError as exc:
        where = f"line {exc.line}" if exc.line is not None else "file"
        raise ConfigError(where, str(path), exc.reason, str(path)) from None
    return text, raw


def load_study(path: str | Path) -> Study:
    """Read and validate a study file; ConfigError (field and value) on anything wrong."""
    path = Path(path)
    source = str(path)
    text, raw = _read(path)
    reader = _Reader(source)
    raw = reader.mapping(raw, "<root>")
    reader.keys(raw, "", _TOP_KEYS)

    if "scenario" not in raw:
        raise reader.fail("scenario", None, "missing field")
    scenario_path = (path.parent / str(raw["scenario"])).resolve()
    crane_override = (
        None if raw.get("crane") is None else (path.parent / str(raw["crane"])).resolve()
    )
    scenario = load_scenario(scenario_path, crane_override=crane_override)
    crane = load_crane(scenario.crane_path)

    evaluate = reader.choice(raw.get("evaluate", "scenario"), "evaluate", EVALUATIONS)
    statics_step = reader.number(raw.get("statics_step", 1.0), "statics_step", positive=True)
    batch_size = reader.integer(raw.get("batch_size", 10), "batch_size", 1)
    retries = reader.integer(raw.get("retries", 2), "retries", 0)

    raw_metrics = raw.get("metrics", list(METRICS))
    if not isinstance(raw_metrics, Sequence) or isinstance(raw_metrics, str) or not raw_metrics:
        raise reader.fail("metrics", raw_metrics, "must be a non-empty list")
    for k, name in enumerate(raw_metrics):
        reader.choice(name, f"metrics[{k}]", tuple(METRICS))
    metrics = tuple(dict.fromkeys(raw_metrics))

    requirement = reader.mapping(raw.get("requirement", {}) or {}, "requirement")
    reader.keys(requirement, "requirement", ("metric", "limit"))
    scalar_metrics = tuple(name for name in metrics if METRICS[name].scalar)
    requirement_metric = reader.choice(
        requirement.get("metric", "static_deviation_per_10m"), "requirement.metric", scalar_metrics
    )
    requirement_limit = reader.number(
        requirement.get("limit", LATERAL_LIMIT), "requirement.limit", positive=True
    )

    if ("monte_carlo" in raw) == ("grid" in raw):
        raise reader.fail(
            "<root>",
            sorted(k for k in raw if k in ("monte_carlo", "grid")),
            "needs exactly one of monte_carlo or grid",
        )
    kind = "monte_carlo" if "monte_carlo" in raw else "grid"
    block = reader.mapping(raw[kind], kind)
    samples, seed = 0, 0
    if kind == "monte_carlo":
        reader.keys(block, kind, ("samples", "seed", "parameters"))
        samples = reader.integer(block.get("samples"), "monte_carlo.samples", 1)
        seed = reader.integer(block.get("seed"), "monte_carlo.seed", 0)
    else:
        reader.keys(block, kind, ("parameters",))
    parameters = _parameters(reader, block.get("parameters"), f"{kind}.parameters", crane, kind)

    digest = hashlib.sha256()
    for part in (text, scenario.source_text, Path(scenario.crane_path).read_text("utf-8")):
        digest.update(part.encode("utf-8"))
        digest.update(b"\0")
    return Study(
        name=str(raw.get("name", path.stem)),
        source=path,
        kind=kind,
        scenario=scenario,
        crane=crane,
        evaluate=evaluate,
        statics_step=statics_step,
        batch_size=batch_size,
        retries=retries,
        metrics=metrics,
        requirement_metric=requirement_metric,
        requirement_limit=requirement_limit,
        parameters=parameters,
        samples=samples,
        seed=seed,
        fingerprint=digest.hexdigest(),
    )
