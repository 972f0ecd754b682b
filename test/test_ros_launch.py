"""launch/crane.launch.py: it parses, declares the issue's arguments, those that name node
parameters are the node's parameters, and for given argument values it builds the nodes with
the right namespace, parameters, URDF, frame prefix and RViz view.

The launch system (``launch``, ``launch_ros``) is not installable here. The file's logic runs
in a plain-Python OpaqueFunction, so it is exercised with stand-in ``launch`` modules whose
classes only keep their constructor arguments; what is checked is what the file passes them.
"""

from __future__ import annotations

import ast
import importlib.util
import sys
import types
from pathlib import Path
from typing import Any

import pytest
import yaml
from conftest import REPO, missing

pytest.importorskip("urdf_parser_py", reason=missing("urdf_parser_py"))

from urdf_parser_py.urdf import URDF

from crane_dynamics import load_crane
from crane_dynamics.interface.urdf import robot_description, robot_description_trees
from crane_dynamics.node import parameters

pytestmark = []

LAUNCH_FILE = REPO / "launch" / "crane.launch.py"


class _Kept:
    """A stand-in launch entity: keeps its arguments."""

    def __init__(self, *args: Any, **kwargs: Any):
        self.args = args
        self.kwargs = kwargs


class _LaunchConfiguration:
    def __init__(self, name: str):
        self.name = name

    def perform(self, context: Any) -> str:
        return str(context.launch_configurations[self.name])


@pytest.fixture
def launch_module(monkeypatch, tmp_path):
    stand_ins = {
        "launch": {"LaunchDescription": type("LaunchDescription", (_Kept,), {})},
        "launch.actions": {
            "DeclareLaunchArgument": type("DeclareLaunchArgument", (_Kept,), {}),
            "OpaqueFunction": type("OpaqueFunction", (_Kept,), {}),
            "RegisterEventHandler": type("RegisterEventHandler", (_Kept,), {}),
        },
        "launch.event_handlers": {
            "OnProcessExit": type("OnProcessExit", (_Kept,), {}),
            "OnShutdown": type("OnShutdown", (_Kept,), {}),
        },
        "launch.substitutions": {"LaunchConfiguration": _LaunchConfiguration},
        "launch_ros": {},
        "launch_ros.actions": {"Node": type("Node", (_Kept,), {})},
    }
    for name, members in stand_ins.items():
        module = types.ModuleType(name)
        for key, value in members.items():
            setattr(module, key, value)
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location("crane_launch", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    # The files the launch writes go to the test's folder.
    monkeypatch.setattr(module.tempfile, "tempdir", str(tmp_path / "launch_files"))
    (tmp_path / "launch_files").mkdir()
    # Every executable installed (a ROS install), unless a test takes one away.
    module.find_executable = lambda package, executable: Path("/opt/ros/jazzy/lib") / executable
    return module


def _declared(description) -> dict[str, dict[str, Any]]:
    (entities,) = description.args
    return {
        e.kwargs.get("name", e.args[0] if e.args else None): e.kwargs
        for e in entities
        if type(e).__name__ == "DeclareLaunchArgument"
    }


def _setup(description):
    (entities,) = description.args
    (opaque,) = [e for e in entities if type(e).__name__ == "OpaqueFunction"]
    return opaque.kwargs["function"]


def _run(module, ros_namespace: str | None = None, **values: str) -> list:
    arguments: dict[str, str] = {name: default for name, (default, _) in module.ARGUMENTS.items()}
    arguments.update(values)
    if ros_namespace is not None:  # what launch_ros's PushRosNamespace sets
        arguments["ros_namespace"] = ros_namespace
    context = types.SimpleNamespace(launch_configurations=arguments)
    return _setup(module.generate_launch_description())(context)


def _nodes(actions: list) -> list:
    return [a for a in actions if type(a).__name__ == "Node"]


def _launch_file(node) -> Path:
    """The parameters file the launch wrote for its nodes (the last entry of each)."""
    path = Path(node.kwargs["parameters"][-1])
    assert path.name.startswith("crane_launch_parameters_"), path
    return path


def _parameters(node) -> dict[str, Any]:
    """The parameters the launch gives ``node`` in its own file (the node's full name)."""
    entries = yaml.safe_load(_launch_file(node).read_text())
    (key,) = [k for k in entries if k.endswith("/" + node.kwargs["name"])]
    return entries[key]["ros__parameters"]


def test_launch_file_parses() -> None:
    tree = ast.parse(LAUNCH_FILE.read_text())
    names = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in names


def test_arguments_are_the_issues_and_name_node_parameters(launch_module) -> None:
    declared = _declared(launch_module.generate_launch_description())
    assert {"namespace", "params_file", "record_path", "use_sim_time", "rviz"} <= set(declared)
    assert declared["rviz"]["default_value"] == "false"
    assert declared["use_sim_time"]["default_value"] == "false"
    node_parameters = {spec.name for spec in parameters.specs()} | {"use_sim_time"}
    assert set(launch_module.NODE_PARAMETER_ARGUMENTS) <= node_parameters
    assert set(launch_module.NODE_PARAMETER_ARGUMENTS) <= set(declared)
    assert all(kwargs["description"] for kwargs in declared.values())


def test_default_launch_runs_the_node_and_a_state_publisher_per_tree(
    launch_module, example_crane
) -> None:
    actions = _run(launch_module)
    assert [(a.kwargs["executable"], a.kwargs["name"]) for a in _nodes(actions)] == [
        ("crane_node", "crane_node"),
        ("robot_state_publisher", "robot_state_publisher"),
        ("robot_state_publisher", "block_state_publisher"),
    ]
    node, trolley, block = _nodes(actions)
    assert node.kwargs["package"] == "crane_dynamics" and node.kwargs["namespace"] == ""
    assert len(node.kwargs["parameters"]) == 1
    assert _parameters(node) == {"use_sim_time": False, "frame_prefix": ""}
    entries = yaml.safe_load(_launch_file(node).read_text())
    assert list(entries) == ["/crane_node", "/robot_state_publisher", "/block_state_publisher"]
    trees = robot_description_trees(example_crane)
    for publisher, tree in ((trolley, "trolley"), (block, "block")):
        rsp_parameters = _parameters(publisher)
        assert rsp_parameters["frame_prefix"] == ""
        assert rsp_parameters["robot_description"] == trees[tree]
        name = publisher.kwargs["name"]
        assert publisher.kwargs["remappings"] == [
            ("robot_description", f"{name}/robot_description")
        ]


def test_the_state_publishers_get_trees_without_a_floating_joint(example_crane) -> None:
    # kdl_parser (robot_state_publisher) converts a floating joint to a fixed one, with a
    # warning: each tree has none, and together they hold every joint but the floating one.
    whole = URDF.from_xml_string(robot_description(example_crane))
    trees = {k: URDF.from_xml_string(v) for k, v in robot_description_trees(example_crane).items()}
    assert trees["trolley"].get_root() == "crane_trolley"
    assert trees["block"].get_root() == "hook_block"
    for tree in trees.values():
        assert {j.type for j in tree.joints} == {"fixed", "continuous"}
    split = {j.name for tree in trees.values() for j in tree.joints}
    assert split == {j.name for j in whole.joints if j.type != "floating"}
    assert {link.name for tree in trees.values() for link in tree.links} == {
        link.name for link in whole.links
    }


@pytest.mark.parametrize(
    "pushed, namespace, full",
    [
        ("", "", "/"),
        ("craneA", "", "/craneA"),
        ("/site/craneA", "", "/site/craneA"),
        ("craneA", "hoist", "/craneA/hoist"),
        ("craneA", "/other", "/other"),
    ],
)
def test_the_frame_prefix_is_the_namespace_in_force(
    launch_module, pushed: str, namespace: str, full: str
) -> None:
    # Two cranes are launched by including this file under PushRosNamespace: the node, both
    # state publishers and RViz get the prefix of the namespace launch_ros gives the nodes.
    actions = _run(launch_module, ros_namespace=pushed, namespace=namespace, rviz="true")
    prefix = full.strip("/") + "/" if full != "/" else ""
    node, trolley, block, rviz = _nodes(actions)
    assert _parameters(node)["frame_prefix"] == prefix
    assert _parameters(trolley)["frame_prefix"] == prefix
    assert _parameters(block)["frame_prefix"] == prefix
    # Each node's entry is under the full name launch_ros gives it.
    names = set(yaml.safe_load(_launch_file(node).read_text()))
    assert full.rstrip("/") + "/crane_node" in names
    assert launch_module.full_namespace(pushed, namespace) == full
    _, path = rviz.kwargs["arguments"]
    view = yaml.safe_load(Path(path).read_text())
    _remove_view(actions)
    manager = view["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == prefix + "world"
    displays = {d["Name"]: d for d in manager["Displays"]}
    assert displays["Markers"]["Topic"]["Value"] == full.rstrip("/") + "/markers"


def _remove_view(actions: list) -> None:
    """Run the launch's shutdown handler, as ros2 launch does on the way out: it removes the
    files the launch wrote."""
    (handler,) = [
        a.args[0]
        for a in actions
        if type(a).__name__ == "RegisterEventHandler" and type(a.args[0]).__name__ == "OnShutdown"
    ]
    handler.kwargs["on_shutdown"](None, None)


@pytest.mark.parametrize(
    "missing, rviz, line",
    [
        (
            "robot_state_publisher",
            "false",
            "robot_state_publisher robot_state_publisher is not installed: "
            "sudo apt install ros-jazzy-robot-state-publisher",
        ),
        (
            "rviz2",
            "true",
            "rviz2 rviz2 is not installed: sudo apt install ros-jazzy-rviz2, or launch with "
            "rviz:=false",
        ),
    ],
)
def test_a_missing_optional_part_stops_the_launch_before_anything_starts(
    launch_module, tmp_path: Path, missing: str, rviz: str, line: str, monkeypatch
) -> None:
    monkeypatch.setattr(
        launch_module,
        "find_executable",
        lambda package, executable: None if package == missing else Path("/opt") / executable,
    )
    # The OpaqueFunction raises before it returns a single action: launch prints the line and
    # starts no process.
    with pytest.raises(RuntimeError) as error:
        _run(launch_module, rviz=rviz)
    assert str(error.value) == line
    assert not list((tmp_path / "launch_files").iterdir())  # and writes no file


def test_namespaced_launch_with_params_file_record_and_rviz(
    launch_module, tmp_path: Path, example_crane
) -> None:
    params = tmp_path / "params.yaml"
    params.write_text(
        yaml.safe_dump(
            {
                "/**": {
                    "ros__parameters": {
                        "crane_config": str(REPO / "config" / "single_drum_4fall.yaml"),
                        "block_frame_id": "block",
                        "publish_rate": 50.0,
                    }
                }
            }
        )
    )
    actions = _run(
        launch_module,
        namespace="/crane1",
        params_file=str(params),
        record_path=str(tmp_path / "run.mcap"),
        use_sim_time="true",
        rviz="true",
    )
    node, rsp, block_rsp, rviz = _nodes(actions)
    assert node.kwargs["namespace"] == rsp.kwargs["namespace"] == "crane1"
    assert node.kwargs["parameters"][0] == str(params)
    assert _parameters(node) == {
        "use_sim_time": True,
        "frame_prefix": "crane1/",
        "record_path": str(tmp_path / "run.mcap"),
    }
    assert set(_parameters(node)) <= {spec.name for spec in parameters.specs()} | {"use_sim_time"}
    rsp_parameters = _parameters(rsp)
    # The node's default frame_prefix for /crane1, and the URDF of the params file's crane
    # with its block frame.
    assert rsp_parameters["frame_prefix"] == "crane1/" and rsp_parameters["use_sim_time"]
    robot = URDF.from_xml_string(rsp_parameters["robot_description"])
    block_robot = URDF.from_xml_string(_parameters(block_rsp)["robot_description"])
    assert block_robot.get_root() == "block"
    four_fall = load_crane(REPO / "config" / "single_drum_4fall.yaml")
    joints = {j.name for tree in (robot, block_robot) for j in tree.joints}
    assert {j for j in joints if not j.endswith("_mount")} == {
        "drum",
        *(f"pulley_{p}" for p in four_fall.pulley_ids),
    }
    assert rviz.kwargs["executable"] == "rviz2"
    flag, path = rviz.kwargs["arguments"]
    assert flag == "-d"
    view = yaml.safe_load(Path(path).read_text())
    written = _launch_file(node)
    _remove_view(actions)
    assert not Path(path).exists() and not written.exists()  # the launch leaves no file
    manager = view["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == "crane1/world"
    assert manager["Views"]["Current"]["Target Frame"] == "crane1/block"
    displays = {d["Name"]: d for d in manager["Displays"]}
    assert displays["Markers"]["Topic"]["Value"] == "/crane1/markers"
    assert displays["RobotModel"]["Description Topic"]["Value"] == "/crane1/robot_description"
    assert displays["RobotModel"]["TF Prefix"] == "crane1"


def test_crane_config_argument_wins_over_the_params_file(
    launch_module, tmp_path: Path, example_crane
) -> None:
    params = tmp_path / "params.yaml"
    params.write_text(
        yaml.safe_dump(
            {
                "crane_node": {
                    "ros__parameters": {
                        "crane_config": str(REPO / "config" / "single_drum_4fall.yaml")
                    }
                }
            }
        )
    )
    node, rsp, _ = _nodes(
        _run(
            launch_module,
            params_file=str(params),
            crane_config=str(REPO / "config" / "polar_crane.yaml"),
        )
    )
    assert _parameters(node)["crane_config"] == str(REPO / "config" / "polar_crane.yaml")
    assert (
        _parameters(rsp)["robot_description"] == robot_description_trees(example_crane)["trolley"]
    )


def test_unreadable_params_file_is_one_line(launch_module, tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match=r"params_file = .*missing.yaml.*cannot be read"):
        _run(launch_module, params_file=str(tmp_path / "missing.yaml"))
