"""Study files: validation with one-line errors, dotted crane fields, and deterministic cases."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import missing

pytest.importorskip("pandas", reason=missing("pandas"))
pytest.importorskip("pyarrow", reason=missing("pyarrow"))

from crane_dynamics.errors import ConfigError
from crane_dynamics.study import get_field, load_study, replace_field
from crane_dynamics.study.fields import FieldError

pytestmark = []

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "test" / "data" / "studies"
SCENARIO = DATA / "short_lift.yaml"


def write_study(tmp_path: Path, body: str, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(f"scenario: {SCENARIO}\n" + body, encoding="utf-8")
    return path


MC = """
monte_carlo:
  samples: 4
  seed: 3
  parameters:
    - {field: efficiency, distribution: normal, sd: 0.001}
"""


# ------------------------------------------------------------------ shipped files


@pytest.mark.parametrize("name", ["tolerances.yaml", "load_height_grid.yaml"])
def test_shipped_studies_load(name):
    study = load_study(REPO / "config" / "studies" / name)
    assert study.case_count == len(study.cases()) > 1
    for case in study.cases()[:5]:
        assert [field for field, _ in case.values] == [p.field for p in study.parameters]


def test_shipped_tolerances_stay_within_the_crane_files_rules():
    """Every drawn case of the shipped tolerance study is a valid crane (no 'invalid' rows)."""
    from crane_dynamics.study.fields import check_value

    study = load_study(REPO / "config" / "studies" / "tolerances.yaml")
    for case in study.cases():
        for field, value in case.values:
            assert check_value(study.crane, field, value) is None, (case.index, field, value)


# ------------------------------------------------------------------ fields


def test_fields_read_the_crane_like_its_file(example_crane):
    crane = example_crane
    assert get_field(crane, "efficiency") == crane.efficiency
    assert get_field(crane, "load.mass") == crane.load.mass
    assert get_field(crane, "load.mount_point") == crane.load.mount_point
    assert get_field(crane, "pulleys[3].centre[0]") == crane.pulleys[3].centre[0]
    assert get_field(crane, "pulleys[id=7].centre") == crane.pulley("7").centre
    assert get_field(crane, "pulleys[id=1].diameter") == pytest.approx(0.8, abs=1e-12)


def test_replace_field_changes_only_that_field(example_crane):
    crane = example_crane
    moved = replace_field(crane, "pulleys[id=7].centre[0]", 0.002)
    index = crane.pulleys.index(crane.pulley("7"))
    expected = dataclasses.replace(
        crane,
        pulleys=crane.pulleys[:index]
        + (
            dataclasses.replace(
                crane.pulleys[index], centre=(0.002, *crane.pulleys[index].centre[1:])
            ),
        )
        + crane.pulleys[index + 1 :],
    )
    assert moved == expected and moved != crane
    assert replace_field(crane, "pulleys[id=1].diameter", 0.81).pulley("1").radius == 0.405
    assert replace_field(crane, "load.mount_point", (0.01, 0.0, -0.4)).load.mount_point == (
        0.01,
        0.0,
        -0.4,
    )
    assert replace_field(crane, "efficiency", crane.efficiency) == crane


@pytest.mark.parametrize(
    "path, reason",
    [
        ("pulleys[id=99].centre", "no item with id 99"),
        ("pulleys[40].centre", "out of range"),
        ("load.weight", "no field 'weight'"),
        ("name", "number"),
        ("pulleys[x].centre", "index"),
    ],
)
def test_bad_field_paths_say_why(example_crane, path, reason):
    with pytest.raises(FieldError) as info:
        get_field(example_crane, path)
    assert reason in info.value.args[1]


# ------------------------------------------------------------------ validation


@pytest.mark.parametrize(
    "body, field, value",
    [
        (
            MC.replace("efficiency,", '"pulleys[id=42].centre[0]",'),
            "monte_carlo.parameters[0].field",
            "pulleys[id=42].centre[0]",
        ),
        (
            MC.replace("normal, sd: 0.001", "gamma, sd: 0.001"),
            "monte_carlo.parameters[0].distribution",
            "gamma",
        ),
        (MC.replace("sd: 0.001", "sd: -0.001"), "monte_carlo.parameters[0].sd", -0.001),
        (MC.replace("sd: 0.001", "mu: 0.001"), "monte_carlo.parameters[0].mu", 0.001),
        (MC.replace("samples: 4", "samples: 0"), "monte_carlo.samples", 0),
        ("evaluate: quickly\n" + MC, "evaluate", "quickly"),
        ("metrics: [swing]\n" + MC, "metrics[0]", "swing"),
        (
            "requirement: {metric: peak_span_tensions}\n" + MC,
            "requirement.metric",
            "peak_span_tensions",
        ),
        (
            "grid:\n  parameters:\n    - {field: load.mass, range: {start: 1, stop: 2, num: 0}}\n",
            "grid.parameters[0].range.num",
            0,
        ),
        (
            "grid:\n  parameters:\n    - {field: load.mount_point, values: [[0, 0]]}\n",
            "grid.parameters[0].values[0]",
            [0, 0],
        ),
    ],
)
def test_bad_study_files_name_the_field_and_value(tmp_path, body, field, value):
    with pytest.raises(ConfigError) as info:
        load_study(write_study(tmp_path, body))
    assert info.value.field == field
    assert info.value.value == value
    assert str(tmp_path / "study.yaml") in str(info.value)


def test_both_or_neither_design_is_an_error(tmp_path):
    with pytest.raises(ConfigError, match="exactly one of monte_carlo or grid"):
        load_study(write_study(tmp_path, "name: nothing\n"))


def test_command_reports_a_bad_study_in_one_line(tmp_path):
    path = write_study(tmp_path, MC.replace("efficiency,", "load.weight,"))
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "crane_dynamics.cli",
            "study",
            str(path),
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "monte_carlo.parameters[0].field = 'load.weight'" in lines[0]
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ cases


def test_case_values_depend_on_seed_and_number_only(tmp_path):
    small = load_study(write_study(tmp_path, MC, "small.yaml")).cases()
    large = load_study(
        write_study(tmp_path, MC.replace("samples: 4", "samples: 9"), "large.yaml")
    ).cases()
    assert small == large[:4]
    other = load_study(write_study(tmp_path, MC.replace("seed: 3", "seed: 4"), "o.yaml")).cases()
    assert [c.values for c in other] != [c.values for c in small]


def test_distributions_have_their_stated_moments_and_bounds(tmp_path):
    body = """
monte_carlo:
  samples: 4000
  seed: 11
  parameters:
    - {field: "pulleys[id=2].centre[0]", distribution: normal, sd: 0.001}
    - {field: "pulleys[id=4].centre[0]", distribution: uniform, low: -0.002, high: 0.001}
    - {field: "pulleys[id=6].centre[0]", distribution: truncated_normal, sd: 0.001,
       low: -0.001, high: 0.001}
    - {field: load.mass, distribution: normal, mean: 1.0, sd: 0.01, apply: scale}
"""
    study = load_study(write_study(tmp_path, body))
    values = np.array([[v for _, v in case.values] for case in study.cases()])
    n = len(values)
    normal, uniform, truncated, mass = values.T
    assert abs(normal.mean()) < 4 * 0.001 / np.sqrt(n)
    assert normal.std() == pytest.approx(0.001, rel=0.05)
    assert uniform.min() >= -0.002 and uniform.max() <= 0.001
    assert uniform.mean() == pytest.approx(-0.0005, abs=4 * 0.003 / np.sqrt(12 * n))
    assert np.abs(truncated).max() <= 0.001
    # A normal truncated at +-1 sd has a standard deviation of 0.538 sd.
    assert truncated.std() == pytest.approx(0.000538, rel=0.05)
    assert mass.mean() == pytest.approx(study.crane.load.mass, rel=4 * 0.01 / np.sqrt(n))


def test_grid_is_the_product_of_its_values(tmp_path):
    body = """
grid:
  parameters:
    - {field: load.mass, values: [50000, 100000]}
    - {field: efficiency, range: {start: 0.96, stop: 1.0, num: 3}}
    - {field: "pulleys[id=1].centre[2]", values: [0.0, 0.001], apply: offset}
"""
    study = load_study(write_study(tmp_path, body))
    cases = study.cases()
    assert study.case_count == len(cases) == 12
    combos = {tuple(v for _, v in case.values) for case in cases}
    assert len(combos) == 12
    assert cases[1].values[2][1] == pytest.approx(0.551, abs=1e-12)
    assert cases[2].values[1][1] == pytest.approx(0.98, abs=1e-12)


def test_evaluation_override_is_another_study_for_resume(tmp_path):
    study = load_study(write_study(tmp_path, MC))
    statics = study.evaluated_by("statics")
    assert statics.evaluate == "statics" and study.evaluate == "scenario"
    assert statics.fingerprint != study.fingerprint and statics.cases() == study.cases()
    assert study.evaluated_by("scenario") is study
    with pytest.raises(ConfigError, match="evaluate = 'fast'"):
        study.evaluated_by("fast")
