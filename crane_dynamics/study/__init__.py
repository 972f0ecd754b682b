"""Design studies: grids and tolerance Monte Carlos of a crane and a scenario, on Dask.

``load_study(path)`` reads a study file (:mod:`crane_dynamics.study.config`); ``run(study,
client=None, out=None, resume=False)`` evaluates every case and returns a pandas DataFrame, one
row per case (:mod:`crane_dynamics.study.runner`); ``summarize(study, frame, out=None)`` gives
the exceedance probability, the sensitivity ranking and the plots
(:mod:`crane_dynamics.study.summary`). ``crane-dynamics study`` is the command
(:mod:`crane_dynamics.study.cli`).

The names are imported on first use, so that the main command registers ``study`` without
importing pandas, pyarrow or Dask (the package's ``study`` extra).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "Case": "config",
    "Parameter": "config",
    "Study": "config",
    "load_study": "config",
    "get_field": "fields",
    "replace_field": "fields",
    "METRICS": "metrics",
    "evaluate_case": "metrics",
    "run": "runner",
    "StudySummary": "summary",
    "exceedance": "summary",
    "sensitivity": "summary",
    "summarize": "summary",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    globals()[name] = value
    return value
