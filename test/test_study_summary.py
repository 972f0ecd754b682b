"""The study summary: the exceedance estimate, its uncertainty, the sensitivity and the plots."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import missing

pytest.importorskip("pandas", reason=missing("pandas"))
pytest.importorskip("pyarrow", reason=missing("pyarrow"))
pytest.importorskip("dask", reason=missing("dask"))
pytest.importorskip("distributed", reason=missing("distributed"))
pytest.importorskip("SALib", reason=missing("SALib"))

import pandas as pd

from crane_dynamics.study import exceedance, load_study, run, sensitivity, summarize

pytestmark = []

DATA = Path(__file__).resolve().parent / "data" / "studies"


@pytest.fixture(scope="module")
def statics_rows(tmp_path_factory):
    """80 cases of the statics tolerance study (about 10 s on today's model)."""
    text = (DATA / "statics_tolerances.yaml").read_text(encoding="utf-8")
    path = tmp_path_factory.mktemp("se") / "study.yaml"
    path.write_text(
        text.replace("scenario: short_lift.yaml", f"scenario: {DATA / 'short_lift.yaml'}").replace(
            "samples: 12", "samples: 80"
        ),
        encoding="utf-8",
    )
    study = load_study(path)
    return study, run(study)


def test_standard_error_of_the_exceedance_shrinks_as_one_over_root_n(statics_rows):
    """Over the study's first 20 and all 80 cases (the first 20 are the 20-case study), with
    the limit at the median deviation so that about half the cases exceed it."""
    study, frame = statics_rows
    assert (frame["status"] == "ok").all()
    values = frame["static_deviation_per_10m"].to_numpy()
    limit = float(np.median(values))
    small = exceedance(values[:20], limit)
    large = exceedance(values, limit)
    assert 0.2 < small.probability < 0.8 and large.probability == pytest.approx(0.5, abs=0.02)
    assert large.standard_error / small.standard_error == pytest.approx(0.5, rel=0.15)
    width_small = small.ci_high - small.ci_low
    width_large = large.ci_high - large.ci_low
    assert width_large / width_small == pytest.approx(0.5, rel=0.2)
    assert small.ci_low < large.probability < small.ci_high


def test_wilson_interval_without_any_exceedance():
    """No case over the limit: the estimate is 0 and its 95 % interval still has an upper bound
    (about 3.8 / n, the 'rule of three' with Wilson's correction)."""
    result = exceedance(np.full(1000, 0.001), 0.005)
    assert result.k == 0 and result.probability == 0.0 and result.standard_error == 0.0
    assert result.ci_low == 0.0
    assert 3.0 / 1000 < result.ci_high < 4.5 / 1000


def test_sensitivity_ranks_the_parameter_that_drives_the_output():
    rng = np.random.default_rng(5)
    inputs = pd.DataFrame(
        {"weak": rng.normal(size=200), "strong": rng.normal(size=200), "fixed": np.zeros(200)}
    )
    output = np.exp(2.0 * inputs["strong"]) + 0.3 * inputs["weak"] + 0.05 * rng.normal(size=200)
    ranked = sensitivity(inputs, output.to_numpy())
    assert [s.column for s in ranked] == ["strong", "weak"]  # constant inputs left out
    assert ranked[0].spearman > 0.9 and ranked[0].p_value < 1e-10
    assert ranked[0].rbd_fast_s1 > ranked[1].rbd_fast_s1


def test_summary_files_and_plots(statics_rows, tmp_path):
    study, frame = statics_rows
    summary = summarize(study, frame, out=tmp_path)
    lines = summary.lines()
    assert lines[0].startswith("study statics_tolerances: monte carlo, 80 cases (80 ok)")
    assert any(
        line.startswith("P(static_deviation_per_10m > 5 mm) = 0.0000 (0 of 80 cases)")
        for line in lines
    )
    stored = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    assert stored["exceedance"]["n"] == 80
    # The lateral offset of the load's centre of gravity moves the static path most.
    assert stored["sensitivity"][0]["column"] == "load.mount_point[1]"
    for name in ("distributions.png", "sensitivity.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    assert math.isfinite(stored["statistics"]["peak_tension"]["max"])
