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
from conftest import REPO
from urdf_parser_py.urdf import URDF

from crane_dynamics import load_crane
from crane_dynamics.interface.urdf import robot_description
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
def launch_module(monkeypatch):
    stand_ins = {
        "launch": {"LaunchDescription": type("LaunchDescription", (_Kept,), {})},
        "launch.actions": {
            "DeclareLaunchArgument": type("DeclareLaunchArgument", (_Kept,), {}),
            "OpaqueFunction": type("OpaqueFunction", (_Kept,), {}),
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


def _run(module, **values: str) -> list:
    arguments = {name: default for name, (default, _) in module.ARGUMENTS.items()}
    arguments.update(values)
    context = types.SimpleNamespace(launch_configurations=arguments)
    return _setup(module.generate_launch_description())(context)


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


def test_default_launch_runs_the_node_and_robot_state_publisher(
    launch_module, example_crane
) -> None:
    actions = _run(launch_module)
    assert [a.kwargs["executable"] for a in actions] == ["crane_node", "robot_state_publisher"]
    node, rsp = actions
    assert node.kwargs["package"] == "crane_dynamics" and node.kwargs["namespace"] == ""
    assert node.kwargs["parameters"] == [{"use_sim_time": False}]
    (rsp_parameters,) = rsp.kwargs["parameters"]
    assert rsp_parameters["frame_prefix"] == ""
    assert rsp_parameters["robot_description"] == robot_description(example_crane)
    assert ("robot_description", "robot_state_publisher/robot_description") in rsp.kwargs[
        "remappings"
    ]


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
    node, rsp, rviz = actions
    assert node.kwargs["namespace"] == rsp.kwargs["namespace"] == "crane1"
    assert node.kwargs["parameters"] == [
        str(params),
        {"use_sim_time": True, "record_path": str(tmp_path / "run.mcap")},
    ]
    for entry in node.kwargs["parameters"][1:]:
        assert set(entry) <= {spec.name for spec in parameters.specs()} | {"use_sim_time"}
    (rsp_parameters,) = rsp.kwargs["parameters"]
    # The node's default frame_prefix for /crane1, and the URDF of the params file's crane
    # with its block frame.
    assert rsp_parameters["frame_prefix"] == "crane1/" and rsp_parameters["use_sim_time"]
    robot = URDF.from_xml_string(rsp_parameters["robot_description"])
    assert any(j.type == "floating" and j.child == "block" for j in robot.joints)
    four_fall = load_crane(REPO / "config" / "single_drum_4fall.yaml")
    assert {j.name for j in robot.joints if j.type == "continuous"} == {
        "drum",
        *(f"pulley_{p}" for p in four_fall.pulley_ids),
    }
    assert rviz.kwargs["executable"] == "rviz2"
    flag, path = rviz.kwargs["arguments"]
    assert flag == "-d"
    view = yaml.safe_load(Path(path).read_text())
    Path(path).unlink()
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
    node, rsp = _run(
        launch_module,
        params_file=str(params),
        crane_config=str(REPO / "config" / "polar_crane.yaml"),
    )
    assert node.kwargs["parameters"][-1]["crane_config"] == str(
        REPO / "config" / "polar_crane.yaml"
    )
    assert rsp.kwargs["parameters"][0]["robot_description"] == robot_description(example_crane)


def test_unreadable_params_file_is_one_line(launch_module, tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match=r"params_file = .*missing.yaml.*cannot be read"):
        _run(launch_module, params_file=str(tmp_path / "missing.yaml"))
