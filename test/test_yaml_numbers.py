"""Numbers in YAML as users write them (YAML 1.2's float rule), and the README's examples run.

YAML 1.1 (PyYAML's own) reads ``5.9e7`` as a string; the package's one reader
(``crane_dynamics.model.yaml_source``) reads every float YAML 1.2's core schema allows. The
expected values here are Python's own ``float`` of the same text, not the reader's.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

import crane_dynamics as cd
from crane_dynamics.model.yaml_source import parse_yaml

pytestmark: list[pytest.MarkDecorator] = []

REPO = Path(__file__).resolve().parents[1]
CRANE = REPO / "config" / "polar_crane.yaml"


@pytest.mark.parametrize(
    "text",
    ["5.9e7", "1e10", "-2e-3", "5.9e+7", "5.9E7", "+3e2", ".5", "-.5e1", "1.", "2.5", "0.0"],
)
def test_a_float_in_any_spelling_of_yaml_1_2_is_a_float(text):
    value = parse_yaml(f"x: {text}")["x"]
    assert type(value) is float
    assert value == float(text)


@pytest.mark.parametrize(
    ("text", "expected"),
    [(".inf", math.inf), ("-.inf", -math.inf), ("+.inf", math.inf), (".Inf", math.inf)],
)
def test_the_infinities_are_floats(text, expected):
    assert parse_yaml(f"x: {text}")["x"] == expected


@pytest.mark.parametrize("text", ["10", "-3", "0"])
def test_a_whole_number_stays_an_integer(text):
    value = parse_yaml(f"x: {text}")["x"]
    assert type(value) is int and value == int(text)


@pytest.mark.parametrize("text", ['"5.9e7 N"', "5.9e7 N", "e10", "1e", "1e1.5", '"1e10"'])
def test_what_is_not_a_number_stays_a_string(text):
    assert isinstance(parse_yaml(f"x: {text}")["x"], str)


def crane_file(tmp_path: Path, extra: str) -> Path:
    path = tmp_path / "crane.yaml"
    path.write_text(CRANE.read_text(encoding="utf-8") + "\n" + extra + "\n", encoding="utf-8")
    return path


@pytest.mark.parametrize(("text", "value"), [("5.9e7", 5.9e7), ("1e10", 1e10), (".inf", math.inf)])
def test_the_documented_rope_stiffness_loads_as_written(tmp_path, text, value):
    """``rope: {axial_stiffness: 5.9e7}``, as the README and the crane file's comment write it."""
    crane = cd.load_crane(crane_file(tmp_path, f"rope: {{axial_stiffness: {text}}}"))
    assert crane.rope.axial_stiffness == value


def test_an_infinite_tension_limit_is_no_limit(tmp_path):
    path = tmp_path / "crane.yaml"
    text = CRANE.read_text(encoding="utf-8")
    assert "  max_tension: 120000.0" in text
    path.write_text(text.replace("  max_tension: 120000.0", "  max_tension: .inf"), "utf-8")
    assert cd.load_crane(path).limits.max_tension == math.inf


@pytest.mark.parametrize("text", ["-.inf", ".nan"])
def test_a_negative_infinity_or_nan_is_refused_where_inf_means_no_limit(tmp_path, text):
    with pytest.raises(cd.ConfigError, match=r"rope\.axial_stiffness.*must be finite or \.inf"):
        cd.load_crane(crane_file(tmp_path, f"rope: {{axial_stiffness: {text}}}"))


def test_a_number_with_a_unit_is_refused_with_the_field_named(tmp_path):
    with pytest.raises(cd.ConfigError, match=r"rope\.axial_stiffness.*5\.9e7 N"):
        cd.load_crane(crane_file(tmp_path, 'rope: {axial_stiffness: "5.9e7 N"}'))


def test_a_scenario_takes_exponents_where_it_takes_numbers(tmp_path):
    from crane_dynamics.scenario import load_scenario

    path = tmp_path / "lift.yaml"
    path.write_text(
        f"crane: {CRANE}\nstep: 5e-2\noutput_period: 1e-1\n"
        "drive: {mode: drum_speed, profile: trapezoid, peak: 8e-1, ramp: 1e0, distance: 4e0}\n",
        encoding="utf-8",
    )
    scenario = load_scenario(path)
    assert (scenario.step, scenario.output_period) == (0.05, 0.1)
    assert scenario.profile.points[1] == (1.0, 0.8)


def readme_python_blocks() -> list[str]:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_the_readme_python_example_runs(capsys, monkeypatch):
    """The README's Python API block, run as written from the checkout (its paths are the
    checkout's): it must load, step, solve and print without an error."""
    blocks = readme_python_blocks()
    assert blocks, "the README has no Python example"
    monkeypatch.chdir(REPO)
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {"__name__": "readme"})
    printed = capsys.readouterr().out
    assert "swing" in printed  # the modes' lines
