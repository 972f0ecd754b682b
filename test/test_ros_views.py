"""The saved views: config/crane.rviz and config/foxglove_layout.json read as their formats, name
only topics and frames the node has, and label the plots with the crane's span and joint names
in the order the node publishes them."""

from __future__ import annotations

import json
import re

import yaml
from conftest import REPO

from crane_dynamics.interface import messages, tf, topics, urdf

pytestmark = []

NODE_TOPICS = {"/" + t.name for t in topics.OUTPUT_TOPICS if not t.name.startswith(("/", "~"))} | {
    "/" + tf.ODOM_TOPIC,
    "/" + urdf.DESCRIPTION_TOPIC,
}


def test_rviz_config_shows_model_tf_markers_from_the_node() -> None:
    config = yaml.safe_load((REPO / "config" / "crane.rviz").read_text())
    manager = config["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == messages.DEFAULT_FRAME_ID
    assert manager["Views"]["Current"]["Target Frame"] == messages.DEFAULT_BLOCK_FRAME_ID
    displays = {d["Class"]: d for d in manager["Displays"]}
    assert {
        "rviz_default_plugins/RobotModel",
        "rviz_default_plugins/TF",
        "rviz_default_plugins/MarkerArray",
    } <= set(displays)
    model = displays["rviz_default_plugins/RobotModel"]
    assert model["Description Source"] == "Topic"
    # The node's description is latched: RViz must ask for transient local to get it.
    assert model["Description Topic"]["Durability Policy"] == "Transient Local"
    for display in manager["Displays"]:
        for key in ("Topic", "Description Topic"):
            if key in display:
                assert display[key]["Value"] in NODE_TOPICS, display[key]["Value"]


def _panels(tree) -> list[str]:
    if isinstance(tree, str):
        return [tree]
    return _panels(tree["first"]) + _panels(tree["second"])


def test_foxglove_layout_plots_every_span_and_joint_by_name(example_crane) -> None:
    layout = json.loads((REPO / "config" / "foxglove_layout.json").read_text())
    panels = layout["configById"]
    assert sorted(_panels(layout["layout"])) == sorted(panels)
    scene = panels["3D!crane"]
    assert scene["followTf"] == messages.DEFAULT_BLOCK_FRAME_ID
    assert set(scene["topics"]) <= NODE_TOPICS
    builder = messages.StateMessages(example_crane)

    def series(panel: str) -> list[tuple[str, int, str]]:
        out = []
        for entry in panels[panel]["paths"]:
            match = re.fullmatch(r"(/\w+)\.(\w+)\[(\d+)\]", entry["value"])
            assert match is not None, entry["value"]
            assert match.group(1) in NODE_TOPICS
            out.append((match.group(2), int(match.group(3)), entry["label"]))
        return out

    # span_tensions is stamped: its plot uses the header's stamp (simulation time).
    assert {e["timestampMethod"] for e in panels["Plot!tensions"]["paths"]} == {"headerStamp"}
    tensions = series("Plot!tensions")
    assert [(field, index) for field, index, _ in tensions] == [
        ("effort", i) for i in range(len(example_crane.span_names))
    ]
    stamp = messages.stamp_from_ns(0)
    assert (
        [label for _, _, label in tensions]
        == list(example_crane.span_names)
        == list(builder.span_tensions(_any_state(example_crane), stamp).name)
    )
    speeds = series("Plot!pulleys")
    assert [label for _, _, label in speeds] == builder.joint_names
    assert [(field, index) for field, index, _ in speeds] == [
        ("velocity", i) for i in range(len(builder.joint_names))
    ]
    lateral = {entry["value"] for entry in panels["Plot!lateral"]["paths"]}
    assert {"/hook_pose.pose.position.x", "/hook_pose.pose.position.y"} <= lateral


def _any_state(crane):
    from crane_dynamics.model.simulator import Simulator

    return Simulator(crane, track_equilibrium=False).reset()
