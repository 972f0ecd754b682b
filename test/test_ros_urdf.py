"""The robot description: parsed by the ROS URDF parser (urdfdom-py), its joints are the
node's joint_states names, its fixed frames are the TF static frames, its visuals have the
crane's sizes; `crane-dynamics urdf` prints it and the node publishes it latched."""

from __future__ import annotations

import numpy as np
import pytest
import rclpy
from conftest import REPO, missing, spin_until
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState
from std_msgs.msg import String

pytest.importorskip("urdf_parser_py", reason=missing("urdf_parser_py"))

from urdf_parser_py.urdf import URDF

from crane_dynamics.cli import main
from crane_dynamics.interface import messages, tf, urdf
from crane_dynamics.node.crane_node import CraneNode

pytestmark = pytest.mark.ros

EXACT = 1e-12


@pytest.fixture(scope="module")
def robot(example_crane) -> URDF:
    return URDF.from_xml_string(urdf.robot_description(example_crane))


def test_joints_are_the_joint_states_names(example_crane, robot: URDF) -> None:
    names = messages.StateMessages(example_crane).joint_names
    continuous = [j for j in robot.joints if j.type == "continuous"]
    assert [j.name for j in continuous] == names
    for joint in continuous:
        assert joint.parent == tf.axle_frame(joint.name) and joint.child == joint.name
        assert list(joint.axis) == [0.0, 0.0, 1.0]
    (floating,) = [j for j in robot.joints if j.type == "floating"]
    assert (floating.parent, floating.child) == ("crane_trolley", "hook_block")
    assert robot.get_root() == "crane_trolley"
    # Every link is reachable from the root: one tree.
    assert len(robot.links) == len(robot.joints) + 1


def test_fixed_frames_are_the_static_transforms(example_crane, robot: URDF) -> None:
    frames = tf.CraneFrames(example_crane, "world", "hook_block")  # axles under the trolley
    static = {t.child_frame_id: t for t in frames.static_transforms(messages.stamp_from_ns(0))}
    fixed = {j.child: j for j in robot.joints if j.type == "fixed"}
    assert set(fixed) == set(static)
    for child, joint in fixed.items():
        transform = static[child].transform
        assert joint.parent == static[child].header.frame_id
        np.testing.assert_allclose(
            joint.origin.xyz,
            [transform.translation.x, transform.translation.y, transform.translation.z],
            rtol=0,
            atol=EXACT,
        )
        from_urdf = Rotation.from_euler("xyz", joint.origin.rpy).as_matrix()
        from_tf = Rotation.from_quat(
            [transform.rotation.x, transform.rotation.y, transform.rotation.z, transform.rotation.w]
        ).as_matrix()
        np.testing.assert_allclose(from_urdf, from_tf, rtol=0, atol=EXACT)


def test_visuals_have_the_crane_sizes(example_crane, robot: URDF) -> None:
    links = {link.name: link for link in robot.links}
    for pulley_id in example_crane.pulley_ids:
        (visual,) = links[f"pulley_{pulley_id}"].visuals
        assert visual.geometry.radius == example_crane.pulley(pulley_id).radius
        assert visual.geometry.length == urdf.SHEAVE_WIDTH
    (drum,) = links["drum"].visuals
    assert drum.geometry.radius == example_crane.drum.pitch_radius
    ends = [abs(v) for end in example_crane.drum.ends for v in end.groove_limits]
    assert drum.geometry.length == pytest.approx(2.0 * max(ends), abs=1e-12)
    inertial = links["hook_block"].inertial
    assert inertial.mass == example_crane.block.mass
    assert inertial.inertia.ixx == example_crane.block.inertia[0][0]


def test_urdf_command_prints_a_description_naming_every_pulley(capsys, example_crane) -> None:
    assert main(["urdf", str(REPO / "config" / "polar_crane.yaml")]) == 0
    robot = URDF.from_xml_string(capsys.readouterr().out)
    joints = {j.name for j in robot.joints if j.type == "continuous"}
    assert joints == {"drum", *(f"pulley_{p}" for p in example_crane.pulley_ids)}


def test_urdf_command_with_frames_and_output(tmp_path, capsys) -> None:
    out = tmp_path / "crane.urdf"
    assert (
        main(
            [
                "urdf",
                str(REPO / "config" / "single_drum_4fall.yaml"),
                "--frame-id",
                "world",
                "--block-frame-id",
                "block",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    robot = URDF.from_xml_string(out.read_text())
    assert robot.get_root() == "world"
    assert any(j.type == "floating" and j.child == "block" for j in robot.joints)


def test_urdf_command_bad_config_is_one_line(tmp_path, capsys) -> None:
    assert main(["urdf", str(tmp_path / "missing.yaml")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "missing.yaml" in err


def test_node_publishes_the_description_latched(ros_context, example_crane) -> None:
    node = CraneNode(context=ros_context, namespace="/crane3")
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    received: list[String] = []
    joints: list[JointState] = []
    try:
        # Let the node run first: a subscriber that comes later still gets the description.
        assert spin_until(executor, lambda: node._steps >= 10, 30.0)
        probe = rclpy.create_node("description_probe", namespace="/crane3", context=ros_context)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        probe.create_subscription(String, "robot_description", received.append, latched)
        probe.create_subscription(JointState, "joint_states", joints.append, 10)
        executor.add_node(probe)
        assert spin_until(executor, lambda: bool(received) and bool(joints), 30.0)
    finally:
        executor.shutdown()
        node.destroy_node()
    assert len(received) == 1
    robot = URDF.from_xml_string(received[0].data)
    assert [j.name for j in robot.joints if j.type == "continuous"] == joints[-1].name
    # Link names are unprefixed (robot_state_publisher's frame_prefix adds crane3/).
    assert robot.get_root() == "crane_trolley"
