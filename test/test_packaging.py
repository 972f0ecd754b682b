"""The package as users install it: dependencies declared both ways, layers that hold, a
recording that needs neither rosbags nor rclpy to write, and analysis without rclpy."""

from __future__ import annotations

import ast
import importlib.metadata
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from conftest import REPO

pytestmark = pytest.mark.slow

PACKAGE = REPO / "crane_dynamics"
SHORT_SCENARIO = """\
name: short
crane: {crane}
start: {{at_equilibrium: true}}
step: 0.05
output_period: 0.1
drive: {{mode: drum_speed, profile: trapezoid, peak: 0.9, ramp: 1.0, distance: 2.7,
         settle: 0.5}}
"""


def _imports() -> set[str]:
    """Top-level module names the package imports (at module level or in functions)."""
    found: set[str] = set()
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                found.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return found - set(sys.stdlib_module_names) - {"crane_dynamics"}


def _setup_requires() -> set[str]:
    text = (REPO / "setup.py").read_text(encoding="utf-8")
    block = text[
        text.index("install_requires=[") : text.index("],", text.index("install_requires=["))
    ]
    return {
        re.split(r"[<>=!\[ ]", name)[0].lower().replace("_", "-")
        for name in re.findall(r'"([^"]+)"', block)
    }


def _setup_extras(*groups: str) -> set[str]:
    """The requirements of setup.py's extras ``groups`` (what has no rosdep key is there)."""
    text = (REPO / "setup.py").read_text(encoding="utf-8")
    names: set[str] = set()
    for group in groups:
        start = text.index(f'"{group}": [')
        block = text[start + len(group) + 4 : text.index("]", start)]
        names |= {
            re.split(r"[<>=!\[ ]", name)[0].lower().replace("_", "-")
            for name in re.findall(r'"([^"]+)"', block)
        }
    return names


def _package_xml(tag: str) -> set[str]:
    root = ET.parse(REPO / "package.xml").getroot()
    return {element.text.strip() for element in root.iter(tag) if element.text}


def test_every_third_party_import_is_declared() -> None:
    """Python libraries in setup.py's install_requires or, without a rosdep key, its
    optional extras (and so pip), ROS packages in package.xml's exec_depend (and so rosdep);
    every import is one or the other."""
    distributions = importlib.metadata.packages_distributions()
    pip_names = _setup_requires() | _setup_extras("compression", "study")
    ros_names = _package_xml("exec_depend")
    missing = []
    for module in sorted(_imports()):
        if module in ros_names:
            continue
        names = {d.lower().replace("_", "-") for d in distributions.get(module, [])}
        if not names & pip_names:
            missing.append(f"{module} (distribution {sorted(names) or '?'})")
    assert not missing, f"imported but not declared: {missing}"


def test_python_dependencies_have_rosdep_keys_or_a_documented_pip_step() -> None:
    keys = _package_xml("exec_depend")
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    pip_lines = [
        line.split("pip install", 1)[1] for line in readme.splitlines() if "pip install" in line
    ]
    for name in _setup_requires() - {"setuptools"}:
        key = {
            "pyyaml": "python3-yaml",
            "rosbags": "python3-rosbags-pip",
            "bokeh": "python3-bokeh-pip",
            # rosdep's pip key; it brings mcap along (test_dependencies checks that)
            "mcap-ros2-support": "mcap-ros2-support",
            "mcap": "mcap-ros2-support",
            "control": "python-control-pip",
        }.get(name, f"python3-{name}")
        assert key in keys or any(f" {name}" in f" {line.lower()} " for line in pip_lines), name


def test_colcon_test_runs_pytest() -> None:
    """colcon's ament_python test step uses pytest when the test extra names it (else it
    falls back to unittest, which finds no test here and reports success)."""
    text = (REPO / "setup.py").read_text(encoding="utf-8")
    assert re.search(r'"test": \[\s*"pytest', text)
    assert "python3-pytest" in _package_xml("test_depend")


@pytest.mark.slow
def test_import_contract_holds() -> None:
    """import-linter's contracts (pyproject.toml): the layers, and no rclpy below the node."""
    result = subprocess.run(
        [str(Path(sys.executable).parent / "lint-imports"), "--no-cache"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert " 0 broken" in result.stdout


HIDE = "import sys; sys.modules['rosbags'] = None; sys.modules['rclpy'] = None; "


def _python(code: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=300
    )


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``simulate --out`` run where neither rosbags nor rclpy can be imported."""
    base = tmp_path_factory.mktemp("norosbags")
    scenario = base / "short.yaml"
    scenario.write_text(SHORT_SCENARIO.format(crane=REPO / "config" / "polar_crane.yaml"))
    out = base / "run.mcap"
    result = _python(
        HIDE + "from crane_dynamics.cli import main; sys.exit(main(['simulate', "
        f"{str(scenario)!r}, '--csv', '', '--out', {str(out)!r}, '--quiet']))",
        base,
    )
    assert result.returncode == 0, result.stderr
    return out


def test_recording_written_without_rosbags_is_exact_for_strict_readers(recorded: Path) -> None:
    """Every message of every type is consumed to its last byte by rosbags' deserializer
    (which refuses a size mismatch) and decodes with mcap_ros2 (Foxglove's decoder)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, int] = {}
    with AnyReader([recorded], default_typestore=store) as reader:
        for connection, _, data in reader.messages():
            reader.deserialize(data, connection.msgtype)
            msgdef = store.get_msgdef(connection.msgtype)
            _, end = msgdef.deserialize_cdr_le(memoryview(data)[4:], 0, msgdef.cls, store)
            assert end + 4 == len(data), connection.topic
            types[connection.msgtype] = types.get(connection.msgtype, 0) + 1
    assert {
        "sensor_msgs/msg/JointState",
        "visualization_msgs/msg/MarkerArray",
        "std_msgs/msg/Float64MultiArray",
        "std_msgs/msg/String",
    } <= set(types)
    with open(recorded, "rb") as handle:
        decoded = sum(
            1
            for _ in make_reader(
                handle, decoder_factories=[DecoderFactory()]
            ).iter_decoded_messages()
        )
    assert decoded == sum(types.values())


def test_analysis_runs_without_rclpy(recorded: Path, tmp_path: Path) -> None:
    """load_run, analyze and resimulate with rclpy blocked (a laptop with the file only)."""
    code = (
        "import sys; sys.modules['rclpy'] = None\n"
        "from crane_dynamics.recording import load_run\n"
        "from crane_dynamics.recording.analysis import analyze\n"
        "from crane_dynamics.recording.resimulate import resimulate\n"
        f"run = load_run({str(recorded)!r}); assert len(run) > 10\n"
        f"report = analyze({str(recorded)!r}, {str(tmp_path / 'out')!r})\n"
        f"result = resimulate({str(recorded)!r}); assert result.identical, result.report()\n"
        "print(len(report.files), result.states_compared)\n"
    )
    result = _python(code, tmp_path)
    assert result.returncode == 0, result.stderr
    files, compared = map(int, result.stdout.split())
    assert files == 13 and compared > 10  # 11 figures, the CSV, the summary
