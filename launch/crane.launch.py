"""Launch one simulated crane: crane_node, robot_state_publisher and, on request, RViz.

    ros2 launch crane_dynamics crane.launch.py
    ros2 launch crane_dynamics crane.launch.py namespace:=crane1 rviz:=true \\
        params_file:=my_params.yaml record_path:=/tmp/lift.mcap

Arguments (``ros2 launch crane_dynamics crane.launch.py --show-args``):

- ``namespace``: the crane's namespace (empty: the root), under the namespace in force
  (``PushRosNamespace`` of an including launch file); frames get the prefix of the whole
  namespace, ``<pushed>/<namespace>/``, for the node, robot_state_publisher and RViz alike,
  so several cranes share one TF tree.
- ``params_file``: a crane_node parameters YAML (e.g. share/crane_dynamics/config/crane_node.yaml).
- ``crane_config``: the crane file; overrides the params file's ``crane_config``.
- ``record_path``: record the run to this MCAP file (empty: no recording).
- ``use_sim_time``: follow ``/clock`` (for all nodes launched here).
- ``rviz``: also start RViz with share/crane_dynamics/config/crane.rviz (default false; RViz is
  not a dependency of the package).

Two robot_state_publishers turn ``joint_states`` into the pulley and drum frames: one for the
trolley's tree (``robot_state_publisher``) and one for the block's (``block_state_publisher``),
each with its part of the URDF built from the same crane file the node loads
(:func:`crane_dynamics.interface.urdf.robot_description_trees`): no floating joint for
kdl_parser to warn about; the block's pose is the node's ``/tf``. Their own copies of the
description are remapped to ``<name>/robot_description``, as the node already publishes the
whole one on ``robot_description``.

Before anything starts, every executable the launch needs (crane_node, robot_state_publisher,
rviz2 with ``rviz:=true``) is looked up in the ament index: a missing one stops the launch with
one line saying what to install, and no process is left behind. The nodes' parameters and the
RViz view are written to two files of the launch's own, removed when the launch shuts down
(the view also when RViz exits; launch_ros would write a temporary file per node given a
dictionary of parameters, and leave it).
"""

from __future__ import annotations

import contextlib
import functools
import os
import tempfile
from pathlib import Path
from typing import Any

import yaml
from launch.actions import DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit, OnShutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

# In the source tree and in share/crane_dynamics alike, config/ is beside launch/.
SHARE = Path(__file__).resolve().parents[1]
RVIZ_CONFIG = SHARE / "config" / "crane.rviz"
NODE_NAME = "crane_node"
RVIZ_NAME = "rviz2"

ARGUMENTS: dict[str, tuple[str, str]] = {
    "namespace": (
        "",
        "namespace of the crane, under the one in force; frames get the prefix of the whole "
        "namespace (<pushed>/<namespace>/)",
    ),
    "params_file": ("", "crane_node parameters YAML (empty: the node's defaults)"),
    "crane_config": ("", "crane file; overrides the params file's crane_config"),
    "record_path": ("", "record the run to this MCAP file (empty: no recording)"),
    "use_sim_time": ("false", "follow /clock"),
    "rviz": ("false", "also start RViz with the package's crane.rviz"),
}
# Launch arguments that are crane_node parameters of the same name.
NODE_PARAMETER_ARGUMENTS = ("crane_config", "record_path", "use_sim_time")
# The executables the launch starts, and how to install each where it is missing.
INSTALL_HINTS = {
    "crane_dynamics": "colcon build --packages-select crane_dynamics, then source install/setup.bash",
    "robot_state_publisher": "sudo apt install ros-jazzy-robot-state-publisher",
    "rviz2": "sudo apt install ros-jazzy-rviz2, or launch with rviz:=false",
}
# The robot_state_publisher of each tree of the description (urdf.robot_description_trees).
STATE_PUBLISHERS = {"trolley": "robot_state_publisher", "block": "block_state_publisher"}


def find_executable(package: str, executable: str) -> Path | None:
    """``lib/<package>/<executable>`` of the package's ament prefix; None if not installed."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        path = Path(get_package_prefix(package)) / "lib" / package / executable
    except (PackageNotFoundError, ValueError, LookupError, OSError):
        return None
    return path if os.access(path, os.X_OK) else None


def check_installed(executables: list[tuple[str, str]]) -> None:
    """RuntimeError (launch prints its one line and starts nothing) if one is missing."""
    for package, executable in executables:
        if find_executable(package, executable) is None:
            raise RuntimeError(f"{package} {executable} is not installed: {INSTALL_HINTS[package]}")


def full_namespace(pushed: str, namespace: str) -> str:
    """The namespace a node gets from launch_ros: ``namespace`` under the pushed one, unless
    it is absolute. ``/`` for the root."""
    if namespace.startswith("/"):
        joined = namespace
    else:
        joined = "/".join(part for part in (pushed.strip("/"), namespace.strip("/")) if part)
    return "/" + joined.strip("/")


def _true(text: str) -> bool:
    return text.strip().lower() in ("true", "1", "yes", "on")


def params_file_values(path: str, namespace: str) -> dict[str, Any]:
    """The crane_node parameters a params file sets for a node in ``namespace``."""
    if not path:
        return {}
    try:
        raw = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as exc:
        # launch prints this one line ("Caught exception in launch: ...") and stops.
        raise RuntimeError(
            f"params_file = {path!r}: cannot be read ({getattr(exc, 'strerror', None) or exc})"
        ) from None
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    matching = (
        "/**",
        f"/**/{NODE_NAME}",
        NODE_NAME,
        f"/{NODE_NAME}",
        f"{ns}/{NODE_NAME}",
        f"{ns.lstrip('/')}/{NODE_NAME}",
    )
    values: dict[str, Any] = {}
    for key in matching:
        entry = raw.get(key) if isinstance(raw, dict) else None
        if isinstance(entry, dict) and isinstance(entry.get("ros__parameters"), dict):
            values.update(entry["ros__parameters"])
    return values


def rviz_config_for(namespace: str, frame_prefix: str, frame_id: str, block_frame_id: str) -> str:
    """The installed RViz config with topics, frames and the RobotModel prefix for this crane."""
    config = yaml.safe_load(RVIZ_CONFIG.read_text(encoding="utf-8"))
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    manager = config["Visualization Manager"]
    manager["Global Options"]["Fixed Frame"] = frame_prefix + frame_id
    manager["Views"]["Current"]["Target Frame"] = frame_prefix + block_frame_id
    for display in manager["Displays"]:
        for key in ("Topic", "Description Topic"):
            if key in display:
                display[key]["Value"] = ns + display[key]["Value"]
        if display.get("Class") == "rviz_default_plugins/RobotModel":
            display["TF Prefix"] = frame_prefix.rstrip("/")
    return yaml.safe_dump(config, default_flow_style=False, sort_keys=False)


def launch_setup(context: Any) -> list[Any]:
    """The nodes, from the launch arguments' values (an OpaqueFunction: plain Python)."""
    from crane_dynamics.interface.tf import frame_prefix_for_namespace
    from crane_dynamics.interface.urdf import robot_description_trees
    from crane_dynamics.model.config import read_crane
    from crane_dynamics.node.parameters import resolve_crane_config

    arg = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    namespace = arg["namespace"].strip("/")
    # The namespace in force: launch_ros's PushRosNamespace keeps it as ros_namespace.
    pushed = str(context.launch_configurations.get("ros_namespace", "") or "")
    node_namespace = full_namespace(pushed, arg["namespace"])
    rviz = _true(arg["rviz"])
    check_installed(
        [("crane_dynamics", "crane_node"), ("robot_state_publisher", "robot_state_publisher")]
        + ([("rviz2", "rviz2")] if rviz else [])
    )
    use_sim_time = _true(arg["use_sim_time"])
    from_file = params_file_values(arg["params_file"], node_namespace)

    crane_file = resolve_crane_config(str(arg["crane_config"] or from_file.get("crane_config", "")))
    frame_id = str(from_file.get("frame_id", "world"))
    trolley_frame_id = str(from_file.get("trolley_frame_id", "crane_trolley"))
    block_frame_id = str(from_file.get("block_frame_id", "hook_block"))
    frame_prefix = str(from_file.get("frame_prefix", frame_prefix_for_namespace(node_namespace)))
    # The node gets the prefix the others get, whatever namespace it finds itself in.
    overrides: dict[str, Any] = {"use_sim_time": use_sim_time, "frame_prefix": frame_prefix}
    for name in ("crane_config", "record_path"):
        if arg[name]:  # empty: leave the params file's value (or the node's default)
            overrides[name] = arg[name]
    trees = robot_description_trees(read_crane(crane_file), trolley_frame_id, block_frame_id)

    def full_name(name: str) -> str:
        return node_namespace.rstrip("/") + "/" + name

    # Every node's parameters in one file of this launch's own, removed at shutdown: given
    # dictionaries, launch_ros writes a temporary file per node and never removes it.
    parameters: dict[str, Any] = {full_name(NODE_NAME): {"ros__parameters": overrides}}
    for tree, name in STATE_PUBLISHERS.items():
        parameters[full_name(name)] = {
            "ros__parameters": {
                "robot_description": trees[tree],
                "frame_prefix": frame_prefix,
                "use_sim_time": use_sim_time,
            }
        }
    if rviz:
        parameters[full_name(RVIZ_NAME)] = {"ros__parameters": {"use_sim_time": use_sim_time}}
    written = [_temporary("parameters", ".yaml", yaml.safe_dump(parameters, sort_keys=False))]

    actions: list[Any] = [
        Node(
            package="crane_dynamics",
            executable="crane_node",
            name=NODE_NAME,
            namespace=namespace,
            parameters=([arg["params_file"]] if arg["params_file"] else []) + [written[0]],
            output="screen",
        )
    ]
    for name in STATE_PUBLISHERS.values():
        actions.append(
            Node(
                package="robot_state_publisher",
                executable="robot_state_publisher",
                name=name,
                namespace=namespace,
                output="screen",
                parameters=[written[0]],
                remappings=[("robot_description", f"{name}/robot_description")],
            )
        )

    def remove(*_: Any, paths: list[str] = written) -> None:
        for path in paths:
            with contextlib.suppress(OSError):
                os.unlink(path)

    if rviz:
        view = _temporary(
            "view", ".rviz", rviz_config_for(node_namespace, frame_prefix, frame_id, block_frame_id)
        )
        written.append(view)
        viewer = Node(
            package="rviz2",
            executable="rviz2",
            name=RVIZ_NAME,
            namespace=namespace,
            arguments=["-d", view],
            parameters=[written[0]],
            output="screen",
        )
        # The view is read at RViz's start; the parameters go at shutdown, with the view if
        # it is still there.
        remove_view = functools.partial(remove, paths=[view])
        actions += [
            viewer,
            RegisterEventHandler(OnProcessExit(target_action=viewer, on_exit=remove_view)),
        ]
    actions.append(RegisterEventHandler(OnShutdown(on_shutdown=remove)))
    return actions


def _temporary(what: str, suffix: str, text: str) -> str:
    """A file of this launch's (removed at its shutdown) holding ``text``."""
    with tempfile.NamedTemporaryFile(
        "w", prefix=f"crane_launch_{what}_", suffix=suffix, delete=False, encoding="utf-8"
    ) as handle:
        handle.write(text)
    return handle.name


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [
            DeclareLaunchArgument(name, default_value=default, description=description)
            for name, (default, description) in ARGUMENTS.items()
        ]
        + [OpaqueFunction(function=launch_setup)]
    )
