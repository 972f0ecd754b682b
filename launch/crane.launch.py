"""Launch one simulated crane: crane_node, robot_state_publisher and, on request, RViz.

    ros2 launch crane_dynamics crane.launch.py
    ros2 launch crane_dynamics crane.launch.py namespace:=crane1 rviz:=true \\
        params_file:=my_params.yaml record_path:=/tmp/lift.mcap

Arguments (``ros2 launch crane_dynamics crane.launch.py --show-args``):

- ``namespace``: the crane's namespace (empty: the root); frames get the prefix ``<namespace>/``
  (the node's ``frame_prefix`` default), so several cranes share one TF tree.
- ``params_file``: a crane_node parameters YAML (e.g. share/crane_dynamics/config/crane_node.yaml).
- ``crane_config``: the crane file; overrides the params file's ``crane_config``.
- ``record_path``: record the run to this MCAP file (empty: no recording).
- ``use_sim_time``: follow ``/clock`` (for all nodes launched here).
- ``rviz``: also start RViz with share/crane_dynamics/config/crane.rviz (default false; RViz is
  not a dependency of the package).

robot_state_publisher gets the URDF built from the same crane file the node loads
(:func:`crane_dynamics.interface.urdf.robot_description`) and turns ``joint_states`` into the
pulley and drum frames; its own copy of the description is remapped to
``robot_state_publisher/robot_description``, as the node already publishes ``robot_description``.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import yaml
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

# In the source tree and in share/crane_dynamics alike, config/ is beside launch/.
SHARE = Path(__file__).resolve().parents[1]
RVIZ_CONFIG = SHARE / "config" / "crane.rviz"
NODE_NAME = "crane_node"

ARGUMENTS: dict[str, tuple[str, str]] = {
    "namespace": ("", "namespace of the crane; frames get the prefix <namespace>/"),
    "params_file": ("", "crane_node parameters YAML (empty: the node's defaults)"),
    "crane_config": ("", "crane file; overrides the params file's crane_config"),
    "record_path": ("", "record the run to this MCAP file (empty: no recording)"),
    "use_sim_time": ("false", "follow /clock"),
    "rviz": ("false", "also start RViz with the package's crane.rviz"),
}
# Launch arguments that are crane_node parameters of the same name.
NODE_PARAMETER_ARGUMENTS = ("crane_config", "record_path", "use_sim_time")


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
    from crane_dynamics.interface.urdf import robot_description
    from crane_dynamics.model.config import load_crane
    from crane_dynamics.node.parameters import resolve_crane_config

    arg = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    namespace = arg["namespace"].strip("/")
    use_sim_time = _true(arg["use_sim_time"])
    from_file = params_file_values(arg["params_file"], namespace)

    overrides: dict[str, Any] = {"use_sim_time": use_sim_time}
    for name in ("crane_config", "record_path"):
        if arg[name]:  # empty: leave the params file's value (or the node's default)
            overrides[name] = arg[name]
    node_parameters: list[Any] = ([arg["params_file"]] if arg["params_file"] else []) + [overrides]

    crane_file = resolve_crane_config(
        str(overrides.get("crane_config", from_file.get("crane_config", "")))
    )
    frame_id = str(from_file.get("frame_id", "world"))
    trolley_frame_id = str(from_file.get("trolley_frame_id", "crane_trolley"))
    block_frame_id = str(from_file.get("block_frame_id", "hook_block"))
    frame_prefix = str(from_file.get("frame_prefix", frame_prefix_for_namespace(namespace)))
    # The description's root is the trolley; the node's /tf places it under the world frame,
    # which RViz uses as its fixed frame.
    description = robot_description(load_crane(crane_file), trolley_frame_id, block_frame_id)

    actions: list[Any] = [
        Node(
            package="crane_dynamics",
            executable="crane_node",
            name=NODE_NAME,
            namespace=namespace,
            parameters=node_parameters,
            output="screen",
        ),
        Node(
            package="robot_state_publisher",
            executable="robot_state_publisher",
            namespace=namespace,
            output="screen",
            parameters=[
                {
                    "robot_description": description,
                    "frame_prefix": frame_prefix,
                    "use_sim_time": use_sim_time,
                }
            ],
            remappings=[("robot_description", "robot_state_publisher/robot_description")],
        ),
    ]
    if _true(arg["rviz"]):
        with tempfile.NamedTemporaryFile(
            "w", prefix="crane_", suffix=".rviz", delete=False
        ) as view:
            view.write(rviz_config_for(namespace, frame_prefix, frame_id, block_frame_id))
        actions.append(
            Node(
                package="rviz2",
                executable="rviz2",
                namespace=namespace,
                arguments=["-d", view.name],
                parameters=[{"use_sim_time": use_sim_time}],
                output="screen",
            )
        )
    return actions


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [
            DeclareLaunchArgument(name, default_value=default, description=description)
            for name, (default, description) in ARGUMENTS.items()
        ]
        + [OpaqueFunction(function=launch_setup)]
    )
