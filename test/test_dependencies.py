"""package.xml (rosdep keys) and setup.py (pip) name the same dependencies.

Every ``install_requires`` entry is the pip side of a package.xml key, and every non-ROS key
of package.xml is the rosdep side of a setup.py requirement (``install_requires`` or an
extra); what has no rosdep key is an extra, never ``install_requires``. With
``CRANE_ROSDISTRO`` naming a checkout of github.com/ros/rosdistro, every key is also resolved
for Jazzy on Ubuntu Noble and Debian Bookworm (``scripts/check_rosdep_keys.py``).
"""

from __future__ import annotations

import ast
import importlib.metadata
import os
import re
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytestmark = []

ROOT = Path(__file__).resolve().parent.parent

# rosdep key -> the pip distribution it installs (rosdistro's rosdep/python.yaml: apt
# packages python3-<name>, or a pip rule's package).
KEY_TO_PIP = {
    "python3-numpy": "numpy",
    "python3-scipy": "scipy",
    "python3-numba": "numba",
    "python3-yaml": "pyyaml",
    "python3-tqdm": "tqdm",
    "python3-matplotlib": "matplotlib",
    "python3-rosbags-pip": "rosbags",
    "mcap-ros2-support": "mcap-ros2-support",
    "python3-pandas": "pandas",
    "python-control-pip": "control",
    "python3-bokeh-pip": "bokeh",
    "python3-pytest": "pytest",
    "python3-hypothesis": "hypothesis",
    "urdfdom_py": "urdfdom-py",
}
# pip requirements with no key of their own, installed by the dependency of another key.
BROUGHT_BY = {"mcap": "mcap-ros2-support", "setuptools": None}  # setuptools: every install
# Without a rosdep key (checked against rosdistro): optional, in an extra.
NO_KEY = {"zstandard", "lz4", "dask", "distributed", "pyarrow", "salib"}
# ROS packages: from the ROS install (or the venv's ros-jazzy-* wheels), never from pip.
ROS_PACKAGES = {
    "rclpy",
    "builtin_interfaces",
    "rcl_interfaces",
    "std_msgs",
    "std_srvs",
    "geometry_msgs",
    "sensor_msgs",
    "visualization_msgs",
    "nav_msgs",
    "tf2_msgs",
    "launch",
    "launch_ros",
    "robot_state_publisher",
    "diagnostic_msgs",
    "rosgraph_msgs",
    "ament_index_python",
}


def _name(requirement: str) -> str:
    return re.split(r"[<>=!~\[; ]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def _setup_call() -> dict[str, object]:
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "setup":
            return {
                kw.arg: ast.literal_eval(kw.value)
                for kw in node.keywords
                if kw.arg
                in (
                    "install_requires",
                    "extras_require",
                )
            }
    raise AssertionError("setup.py has no setup() call")


def _keys() -> dict[str, str]:
    root = ET.parse(ROOT / "package.xml").getroot()
    return {(e.text or "").strip(): e.tag for e in root if e.tag.endswith("depend")}


def test_every_key_is_known_to_the_test():
    unknown = set(_keys()) - set(KEY_TO_PIP) - ROS_PACKAGES
    assert not unknown, f"package.xml keys without a pip name here: {sorted(unknown)}"


def test_install_requires_is_exactly_the_keyed_runtime_dependencies():
    setup = _setup_call()
    required = {_name(r) for r in setup["install_requires"]}  # type: ignore[union-attr]
    keys = _keys()
    runtime = {KEY_TO_PIP[k] for k, tag in keys.items() if k in KEY_TO_PIP and tag != "test_depend"}
    assert required - set(BROUGHT_BY) == runtime
    for name, key in BROUGHT_BY.items():
        if key is not None:
            assert name in required and key in keys
            # The key's pip package really brings it.
            needs = importlib.metadata.requires(key) or []
            assert name in {_name(r) for r in needs}
    assert not required & NO_KEY, "a dependency without a rosdep key must be optional"


def test_extras_hold_the_dependencies_without_keys_and_the_test_keys():
    extras = _setup_call()["extras_require"]
    optional = {_name(r) for group in ("compression", "study") for r in extras[group]}  # type: ignore[index]
    assert optional == NO_KEY
    keys = _keys()
    tests = {KEY_TO_PIP[k] for k, tag in keys.items() if tag == "test_depend"}
    assert {_name(r) for r in extras["test"]} == tests  # type: ignore[index]


def test_requirements_pin_every_pip_dependency():
    pinned = {
        _name(line)
        for line in (ROOT / "requirements.txt").read_text().splitlines()
        if line.strip() and not line.startswith("#")
    }
    setup = _setup_call()
    named = {_name(r) for r in setup["install_requires"]} | {  # type: ignore[union-attr]
        _name(r)
        for group in ("compression", "study", "test")
        for r in setup["extras_require"][group]  # type: ignore[index]
    }
    assert named - {"setuptools"} <= pinned


def test_a_recording_without_zstandard_is_uncompressed_with_one_line(monkeypatch):
    from crane_dynamics.recording import writer

    real = writer.importlib.util.find_spec
    monkeypatch.setattr(
        writer.importlib.util,
        "find_spec",
        lambda name, *a: None if name == "zstandard" else real(name, *a),
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert writer.available_compression("zstd") == "none"
    assert [str(w.message) for w in caught] == [
        "recording uncompressed: zstd needs `pip install zstandard`"
    ]
    assert writer.available_compression("none") == "none"


@pytest.mark.skipif(
    not os.environ.get("CRANE_ROSDISTRO"), reason="CRANE_ROSDISTRO names no rosdistro checkout"
)
def test_every_key_resolves_for_jazzy_against_rosdistro():
    result = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "check_rosdep_keys.py"),
            os.environ["CRANE_ROSDISTRO"],
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stdout
    assert "ubuntu noble" in result.stdout and "debian bookworm" in result.stdout
