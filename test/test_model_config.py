"""A wrong crane file fails at load with one line naming the field and its value."""

from __future__ import annotations

import copy
import subprocess
import sys

import pytest
import yaml

import crane_dynamics as cd
from crane_dynamics.model.compiled import compile_crane
from crane_dynamics.model.config import crane_from_dict, efficiency_from_resistances

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def raw(repo_root):
    return yaml.safe_load((repo_root / "config" / "polar_crane.yaml").read_text())


def broken(raw, change):
    data = copy.deepcopy(raw)
    change(data)
    return data


CASES = [
    (
        "unknown pulley id",
        lambda d: d["reeving"]["via"][3].update(pulley=99),
        "reeving.via[3].pulley = 99",
        "unknown pulley id",
    ),
    (
        "overlapping circles",
        lambda d: d["pulleys"][2].update(centre=[0.0, 0.1, -29.0]),
        "reeving.via[5].pulley",
        "overlap",
    ),
    (
        "zero shaft",
        lambda d: d["pulleys"][0].update(shaft=[0, 0, 0]),
        "pulleys[0].shaft = [0, 0, 0]",
        "zero vector",
    ),
    ("negative mass", lambda d: d["block"].update(mass=-4800.0), "block.mass = -4800.0", ">"),
    ("efficiency above 1", lambda d: d.update(efficiency=1.2), "efficiency = 1.2", "<= 1"),
    ("efficiency zero", lambda d: d.update(efficiency=0.0), "efficiency = 0.0", "> 0"),
    ("missing field", lambda d: d["load"].pop("mass"), "load.mass = None", "missing field"),
    (
        "wrong wrap sense",
        lambda d: d["reeving"]["via"][0].update(wrap="left"),
        "reeving.via[0].wrap = 'left'",
        "ccw, cw",
    ),
    (
        "entry off the drum",
        lambda d: d["drum"]["ends"][0].update(entry=[0.5, 1.3, 1.2]),
        "drum.ends[0].entry",
        "pitch radius",
    ),
]


@pytest.mark.parametrize("name, change, field, reason", CASES, ids=[c[0] for c in CASES])
def test_bad_config_names_field_and_value(raw, name, change, field, reason):
    """Fields are checked as the YAML is read, the geometry (tangents that cannot exist) as
    the crane is compiled into arrays: both give one line naming the field."""
    with pytest.raises(cd.ConfigError) as caught:
        compile_crane(crane_from_dict(broken(raw, change), source="crane.yaml"))
    message = str(caught.value)
    assert "\n" not in message
    assert field in message and reason in message


def test_efficiency_from_resistances_is_eq30():
    """The paper's example: eta_f = 0.01455 and eta_e = 0.005816 give eta = 0.98 (Eq. 30)."""
    assert efficiency_from_resistances(0.01455, 0.005816) == pytest.approx(0.98, abs=2e-6)


def test_lossless_crane_by_replace(repo_root):
    import dataclasses

    crane = cd.load_crane(repo_root / "config" / "polar_crane.yaml")
    assert dataclasses.replace(crane, efficiency=1.0).efficiency == 1.0


def test_cli_reports_a_bad_config_in_one_line(tmp_path, raw, repo_root):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(broken(raw, lambda d: d["block"].update(mass=-1))))
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "crane_dynamics.cli",
            "simulate",
            str(repo_root / "config" / "scenarios" / "paper_lift.yaml"),
            "--config",
            str(bad),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0
    assert "block.mass = -1" in result.stderr and "Traceback" not in result.stderr


def test_a_crane_made_by_replace_gets_the_geometry_checks(example_crane):
    """The geometry is checked where the crane becomes arrays, so dataclasses.replace cannot
    smuggle in a reeving without tangents: the Simulator refuses it with the same line."""
    import dataclasses

    pulleys = list(example_crane.pulleys)
    pulleys[2] = dataclasses.replace(pulleys[2], centre=(0.0, 0.1, -29.0))
    bad = dataclasses.replace(example_crane, pulleys=tuple(pulleys))
    with pytest.raises(cd.ConfigError, match=r"reeving.via\[5\].pulley.*overlap"):
        cd.Simulator(bad)
