"""Design studies: grids and tolerance Monte Carlos of a crane and a scenario, on Dask.

``load_study(path)`` reads a study file (:mod:`crane_dynamics.study.config`); ``run(study,
client=None, out=None, resume=False)`` evaluates every case and returns a pandas DataFrame, one
row per case (:mod:`crane_dynamics.study.runner`); ``summarize(study, frame, out=None)`` gives
the exceedance probability, the sensitivity ranking and the plots
(:mod:`crane_dynamics.study.summary`). ``crane-dynamics study`` is the command
(:mod:`crane_dynamics.study.cli`). Dask, pandas, pyarrow and SALib are imported here only.
"""

from crane_dynamics.study.config import Case, Parameter, Study, load_study
from crane_dynamics.study.fields import get_field, replace_field
from crane_dynamics.study.metrics import METRICS, evaluate_case
from crane_dynamics.study.runner import run
from crane_dynamics.study.summary import StudySummary, exceedance, sensitivity, summarize

__all__ = ["Case", "METRICS", "Parameter", "Study", "StudySummary", "evaluate_case",
           "exceedance", "get_field", "load_study", "replace_field", "run", "sensitivity",
           "summarize"]
