"""The suite's markers: every test module declares its own ``pytestmark`` (pyproject.toml runs
pytest with ``--strict-markers``), and every module that starts rclpy or a node carries ``ros``,
so that ``-m "not ros"`` never starts a node.

Read from each module's source (nothing is imported): a module starts rclpy or a node when it
imports rclpy (its serialization alone needs no context) or node_helpers, names CraneNode, takes
a fixture that starts rclpy, or runs colcon. What the source does not show (a tool's ``main``
that would start rclpy) conftest's rclpy_only_when_marked_ros catches when the test runs.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

pytestmark = []

TEST_DIR = Path(__file__).resolve().parent
MODULES = sorted(TEST_DIR.glob("test_*.py"))
# This module names what it looks for ("colcon", the fixtures) in its own examples.
OTHERS = [p for p in MODULES if p.name != Path(__file__).name]

# conftest's fixtures that start or need rclpy: a context, the world of nodes, the node's tick
# clock, an executor's spin.
ROS_FIXTURES = {"ros_context", "tick_clock", "world", "spin"}
# rclpy's serialization converts messages to CDR bytes without a context or a DDS.
RCLPY_WITHOUT_CONTEXT = "rclpy.serialization"
HELPERS = "node_helpers"  # node processes, probes and the world of nodes
NODE_CLASS = "CraneNode"
PROCESS_TOOLS = {"colcon"}


def declared_markers(tree: ast.Module) -> set[str] | None:
    """The marker names of the module's ``pytestmark``; None if it declares none."""
    for statement in tree.body:
        if isinstance(statement, ast.Assign):
            targets, value = statement.targets, statement.value
        elif isinstance(statement, ast.AnnAssign) and statement.value is not None:
            targets, value = [statement.target], statement.value
        else:
            continue
        if not any(isinstance(t, ast.Name) and t.id == "pytestmark" for t in targets):
            continue
        marks = value.elts if isinstance(value, ast.List | ast.Tuple) else [value]
        names = set()
        for mark in marks:
            if isinstance(mark, ast.Call):
                mark = mark.func
            if not (isinstance(mark, ast.Attribute) and ast.unparse(mark.value) == "pytest.mark"):
                raise AssertionError(f"pytestmark holds {ast.unparse(mark)}, not a pytest.mark")
            names.add(mark.attr)
        return names
    return None


def _imported(node: ast.Import | ast.ImportFrom) -> list[str]:
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    return [f"{node.module}.{alias.name}" for alias in node.names]


def _names_the_node(node: ast.AST) -> bool:
    return (isinstance(node, ast.Name) and node.id == NODE_CLASS) or (
        isinstance(node, ast.Attribute) and node.attr == NODE_CLASS
    )


def starts_ros(tree: ast.Module) -> list[str]:
    """Why the module starts rclpy or a node (line: reason); empty if it does not."""
    reasons = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom):
            for name in _imported(node):
                rclpy = name == "rclpy" or name.startswith("rclpy.")
                if rclpy and not name.startswith(RCLPY_WITHOUT_CONTEXT):
                    reasons.append(f"line {node.lineno}: imports {name}")
                if name.split(".")[0] == HELPERS or name.endswith(f".{NODE_CLASS}"):
                    reasons.append(f"line {node.lineno}: imports {name}")
        elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            for arg in node.args.args + node.args.kwonlyargs:
                if arg.arg in ROS_FIXTURES:
                    reasons.append(f"line {node.lineno}: {node.name} takes the {arg.arg} fixture")
        elif _names_the_node(node):
            reasons.append(f"line {node.lineno}: names {NODE_CLASS}")
        elif isinstance(node, ast.Constant) and node.value in PROCESS_TOOLS:
            reasons.append(f"line {node.lineno}: runs {node.value}")
    return reasons


def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


@pytest.mark.parametrize("path", MODULES, ids=[p.name for p in MODULES])
def test_every_module_declares_its_markers(path: Path) -> None:
    assert declared_markers(_tree(path)) is not None, f"{path.name} declares no pytestmark"


@pytest.mark.parametrize("path", OTHERS, ids=[p.name for p in OTHERS])
def test_a_module_that_starts_rclpy_or_a_node_is_marked_ros(path: Path) -> None:
    tree = _tree(path)
    reasons = starts_ros(tree)
    if reasons:
        assert "ros" in (declared_markers(tree) or set()), (
            f"{path.name} starts rclpy or a node without pytest.mark.ros: " + "; ".join(reasons)
        )


@pytest.mark.parametrize(
    "source",
    [
        "import rclpy",
        "from rclpy.executors import SingleThreadedExecutor",
        "from crane_dynamics.node.crane_node import CraneNode",
        "from crane_dynamics.node import crane_node\nnode = crane_node.CraneNode()",
        "from node_helpers import node_command",
        "def test_x(ros_context):\n    pass",
        "def test_x(tmp_path, *, world):\n    pass",
        "import subprocess\nsubprocess.run(['python', '-m', 'colcon', 'build'])",
    ],
)
def test_the_check_sees_what_starts_rclpy_or_a_node(source: str) -> None:
    assert starts_ros(ast.parse(source))


@pytest.mark.parametrize(
    "source",
    [
        "from rclpy.serialization import serialize_message",
        "from rclpy import serialization",
        "from geometry_msgs.msg import PoseStamped",
        "from crane_dynamics.interface import messages",
        "from crane_dynamics.node import crane_node\ncrane_node.main(['crane_node', '--bad'])",
        "def test_x(tmp_path, example_crane):\n    world = 1",
        "TOPIC = '/crane_node/crane_state'",
    ],
)
def test_the_check_passes_what_starts_neither(source: str) -> None:
    assert starts_ros(ast.parse(source)) == []


@pytest.mark.parametrize(
    ("source", "markers"),
    [
        ("x = 1", None),
        ("pytestmark = []", set()),
        ("pytestmark = pytest.mark.ros", {"ros"}),
        ("pytestmark = [pytest.mark.ros, pytest.mark.slow]", {"ros", "slow"}),
        ("pytestmark: list = [pytest.mark.usefixtures('x')]", {"usefixtures"}),
    ],
)
def test_declared_markers_are_read_from_pytestmark(source: str, markers: set[str] | None) -> None:
    assert declared_markers(ast.parse(source)) == markers
