"""The crane on TF and as odometry: transforms agree with hook_pose, the odometry twist is in the
block frame (REP 105), the static frames match the crane file, frame prefixes keep namespaced
cranes apart, and without tf2_msgs the node runs on and says once that TF is off.

Where tf2_msgs is missing (the PyPI ROS set used here) no ``TFMessage`` can go over DDS, so the
node's /tf path is driven with a stand-in message class and a stand-in publisher that keeps what
the node publishes; everything else is the real node on real topics.
"""

from __future__ import annotations

import math
import sys
import types

import numpy as np
import pytest
import rclpy
from conftest import spin_until
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from scipy.spatial.transform import Rotation

from crane_dynamics.interface import messages, tf
from crane_dynamics.model.simulator import Simulator
from crane_dynamics.node.crane_node import CraneNode

pytestmark = pytest.mark.ros

EXACT = 1e-12
DEEP = QoSProfile(depth=200)


def _vec(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def _quat(q) -> np.ndarray:
    return np.array([q.x, q.y, q.z, q.w])


@pytest.fixture
def moving_state(example_crane):
    """A state with the block swinging and turning (non-trivial velocity and orientation)."""
    sim = Simulator(example_crane)
    sim.reset(hook_position=(0.4, 0.3, -28.0))
    state = sim.state
    for _ in range(25):
        state = sim.step(0.8, 0.02)
    assert np.linalg.norm(state.hook_angular_velocity) > 1e-4
    assert abs(Rotation.from_quat(state.hook_orientation).magnitude()) > 1e-5
    return state


def test_frame_prefix_from_namespace() -> None:
    assert tf.frame_prefix_for_namespace("/") == ""
    assert tf.frame_prefix_for_namespace("") == ""
    assert tf.frame_prefix_for_namespace("/crane1") == "crane1/"
    assert tf.frame_prefix_for_namespace("/site/crane2/") == "site/crane2/"


def test_block_transform_is_hook_pose_trolley_and_odometry_twist_is_in_block_axes(
    example_crane, moving_state
):
    stamp = messages.stamp_from_ns(1_234_567_890)
    frames = tf.CraneFrames(example_crane, "world", "hook_block", "crane1/")
    builder = messages.StateMessages(
        example_crane, "crane1/world", "crane1/hook_block", "crane1/crane_trolley"
    )
    pose = builder.hook_pose(moving_state, stamp)
    relative = builder.hook_pose_trolley(moving_state, stamp)
    twist = builder.hook_twist(moving_state, stamp)
    transform = frames.block_transform(moving_state, stamp)
    assert transform.header.frame_id == relative.header.frame_id == "crane1/crane_trolley"
    assert pose.header.frame_id == "crane1/world"
    assert transform.child_frame_id == "crane1/hook_block"
    assert transform.header.stamp == relative.header.stamp
    np.testing.assert_allclose(
        _vec(transform.transform.translation), _vec(relative.pose.position), rtol=0, atol=EXACT
    )
    np.testing.assert_allclose(
        _quat(transform.transform.rotation), _quat(relative.pose.orientation), rtol=0, atol=EXACT
    )
    # The trolley and the bridge stand at 0 here: the trolley frame is the world's.
    np.testing.assert_allclose(
        _vec(relative.pose.position), _vec(pose.pose.position), rtol=0, atol=EXACT
    )

    odom = frames.odometry(moving_state, stamp)
    assert odom.header.frame_id == "crane1/world"
    assert odom.child_frame_id == "crane1/hook_block"
    np.testing.assert_allclose(
        _vec(odom.pose.pose.position), _vec(pose.pose.position), rtol=0, atol=EXACT
    )
    np.testing.assert_allclose(
        _quat(odom.pose.pose.orientation), _quat(pose.pose.orientation), rtol=0, atol=EXACT
    )
    # REP 105: the twist is in the child frame. Rotated back to the world it is hook_twist.
    to_world = Rotation.from_quat(moving_state.hook_orientation)
    np.testing.assert_allclose(
        to_world.apply(_vec(odom.twist.twist.linear)), _vec(twist.twist.linear), rtol=0, atol=EXACT
    )
    np.testing.assert_allclose(
        to_world.apply(_vec(odom.twist.twist.angular)),
        _vec(twist.twist.angular),
        rtol=0,
        atol=EXACT,
    )
    # ... and it differs from the world-axes twist (the block is turned), so the test can fail.
    assert np.linalg.norm(_vec(odom.twist.twist.linear) - _vec(twist.twist.linear)) > 1e-9


def test_static_frames_place_every_shaft(example_crane):
    frames = tf.CraneFrames(example_crane, "world", "hook_block", "p/")
    static = {t.child_frame_id: t for t in frames.static_transforms(messages.stamp_from_ns(0))}
    assert set(static) == {
        f"p/{tf.axle_frame(j)}"
        for j in ["drum", *(f"pulley_{p}" for p in example_crane.pulley_ids)]
    }
    for pulley_id in example_crane.pulley_ids:
        pulley = example_crane.pulley(pulley_id)
        transform = static[f"p/pulley_{pulley_id}_axle"]
        assert transform.header.frame_id == (
            "p/hook_block" if pulley.on_block else "p/crane_trolley"
        )
        np.testing.assert_allclose(
            _vec(transform.transform.translation), pulley.centre, rtol=0, atol=EXACT
        )
        z_axis = Rotation.from_quat(_quat(transform.transform.rotation)).apply([0.0, 0.0, 1.0])
        np.testing.assert_allclose(z_axis, pulley.shaft, rtol=0, atol=EXACT)
    drum = static["p/drum_axle"]
    assert drum.header.frame_id == "p/crane_trolley"
    np.testing.assert_allclose(
        _vec(drum.transform.translation), example_crane.drum.centre, rtol=0, atol=EXACT
    )
    np.testing.assert_allclose(
        Rotation.from_quat(_quat(drum.transform.rotation)).apply([0.0, 0.0, 1.0]),
        example_crane.drum.axis,
        rtol=0,
        atol=EXACT,
    )


def test_tf_message_type_absent_here_and_found_when_installed(monkeypatch):
    assert tf.tf_message_type() is None  # the PyPI ROS set has no tf2_msgs

    class TFMessage:  # the shape of tf2_msgs/msg/TFMessage
        def __init__(self, transforms=()):
            self.transforms = list(transforms)

    package = types.ModuleType("tf2_msgs")
    module = types.ModuleType("tf2_msgs.msg")
    module.TFMessage = TFMessage  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "tf2_msgs", package)
    monkeypatch.setitem(sys.modules, "tf2_msgs.msg", module)
    assert tf.tf_message_type() is TFMessage
    msg = tf.tf_message(TFMessage, ["a", "b"])
    assert msg.transforms == ["a", "b"]


class _Probe:
    def __init__(self, context, namespace: str):
        self.node = rclpy.create_node("tf_probe", namespace=namespace, context=context)
        self.poses: list[PoseStamped] = []
        self.twists: list[TwistStamped] = []
        self.odoms: list[Odometry] = []
        self.node.create_subscription(PoseStamped, "hook_pose", self.poses.append, DEEP)
        self.node.create_subscription(TwistStamped, "hook_twist", self.twists.append, DEEP)
        self.node.create_subscription(Odometry, "hook_odom", self.odoms.append, DEEP)


def _by_stamp(msgs) -> dict[int, object]:
    return {messages.stamp_to_ns(m.header.stamp): m for m in msgs}


def test_node_without_tf2_msgs_publishes_odometry_and_says_tf_is_off(ros_context, capfd):
    node = CraneNode(
        context=ros_context,
        namespace="/crane7",
        parameter_overrides=[Parameter("start_position", value=[0.3, -0.2, -28.0])],
    )
    # No /tf publisher; hook_odom and the description are there.
    topics = {
        name
        for name, _ in node.get_publisher_names_and_types_by_node(
            node.get_name(), node.get_namespace()
        )
    }
    assert "/tf" not in topics and "/tf_static" not in topics
    assert "/crane7/hook_odom" in topics and "/crane7/robot_description" in topics
    probe = _Probe(ros_context, "/crane7")
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(probe.node)
    try:
        assert spin_until(
            executor,
            lambda: len(probe.odoms) >= 20 and len(probe.poses) >= 20 and len(probe.twists) >= 20,
            30.0,
        )
    finally:
        executor.shutdown()
        probe.node.destroy_node()
        node.destroy_node()
    # Said once (rclpy's logger writes to the process's stderr).
    assert capfd.readouterr().err.count("tf2_msgs is not installed") == 1
    poses, twists = _by_stamp(probe.poses), _by_stamp(probe.twists)
    compared = 0
    for odom in probe.odoms:
        stamp = messages.stamp_to_ns(odom.header.stamp)
        if stamp not in poses or stamp not in twists:
            continue
        pose, twist = poses[stamp], twists[stamp]
        # Namespaced node: every frame carries the namespace as prefix.
        assert pose.header.frame_id == odom.header.frame_id == "crane7/world"
        assert odom.child_frame_id == "crane7/hook_block"
        np.testing.assert_allclose(
            _vec(odom.pose.pose.position), _vec(pose.pose.position), rtol=0, atol=EXACT
        )
        orientation = _quat(pose.pose.orientation)
        np.testing.assert_allclose(
            _quat(odom.pose.pose.orientation), orientation, rtol=0, atol=EXACT
        )
        to_world = Rotation.from_quat(orientation)
        np.testing.assert_allclose(
            to_world.apply(_vec(odom.twist.twist.linear)),
            _vec(twist.twist.linear),
            rtol=0,
            atol=1e-12,
        )
        compared += 1
    assert compared >= 10


class _KeptPublisher:
    """Stands in for a /tf or /tf_static publisher where tf2_msgs cannot go over DDS."""

    def __init__(self) -> None:
        self.published: list = []

    def publish(self, msg) -> None:
        self.published.append(msg)

    def get_subscription_count(self) -> int:
        return 1  # a TF listener (the node publishes only on topics someone listens to)


def test_node_with_tf2_msgs_puts_the_block_on_tf(ros_context, monkeypatch):
    class TFMessage:
        def __init__(self, transforms=()):
            self.transforms = list(transforms)

    kept: dict[str, _KeptPublisher] = {}

    class Node(CraneNode):
        def create_publisher(self, msg_type, topic, qos, **kwargs):  # type: ignore[override]
            if msg_type is TFMessage:
                kept[topic] = _KeptPublisher()
                kept[topic].qos = qos  # type: ignore[attr-defined]
                return kept[topic]
            return super().create_publisher(msg_type, topic, qos, **kwargs)

    monkeypatch.setattr(tf, "tf_message_type", lambda: TFMessage)
    node = Node(
        context=ros_context,
        parameter_overrides=[Parameter("start_position", value=[0.3, -0.2, -28.0])],
    )
    assert set(kept) == {"/tf", "/tf_static"}
    assert kept["/tf_static"].qos.durability.short_key == "transient_local"
    # The static frames went out once, at start.
    (static,) = kept["/tf_static"].published
    assert len(static.transforms) == 1 + len(node.crane.pulley_ids)
    probe = _Probe(ros_context, "/")
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(probe.node)
    try:
        assert spin_until(
            executor, lambda: len(kept["/tf"].published) >= 20 and len(probe.poses) >= 20, 30.0
        )
    finally:
        executor.shutdown()
        probe.node.destroy_node()
        node.destroy_node()
    poses = _by_stamp(probe.poses)
    compared = 0
    for msg in kept["/tf"].published:
        bridge, trolley, transform = msg.transforms
        assert [(t.header.frame_id, t.child_frame_id) for t in msg.transforms] == [
            ("world", "crane_bridge"),
            ("crane_bridge", "crane_trolley"),
            ("crane_trolley", "hook_block"),
        ]
        # The trolley and the bridge stand at 0: the block's transform is its world pose.
        pose = poses.get(messages.stamp_to_ns(transform.header.stamp))
        if pose is None:
            continue
        np.testing.assert_allclose(
            _vec(transform.transform.translation), _vec(pose.pose.position), rtol=0, atol=EXACT
        )
        np.testing.assert_allclose(
            _quat(transform.transform.rotation), _quat(pose.pose.orientation), rtol=0, atol=EXACT
        )
        compared += 1
    assert compared >= 10
    # One transform per published state: as many /tf messages as hook_pose stamps so far.
    stamps = [messages.stamp_to_ns(m.transforms[0].header.stamp) for m in kept["/tf"].published]
    assert stamps == sorted(set(stamps))


def test_into_body_axes_is_the_inverse_rotation() -> None:
    rng = np.random.default_rng(9)
    for _ in range(200):
        rotation = Rotation.random(random_state=rng)
        vector = rng.normal(size=3) * 10.0
        np.testing.assert_allclose(
            tf.into_body_axes(rotation.as_quat(), vector),
            rotation.inv().apply(vector),
            rtol=0,
            atol=1e-12,
        )


def test_frame_prefix_parameter_overrides_the_namespace(ros_context) -> None:
    from crane_dynamics.errors import ConfigError

    node = CraneNode(
        context=ros_context,
        namespace="/crane8",
        parameter_overrides=[Parameter("frame_prefix", value="site_a/")],
    )
    try:
        assert node.get_parameter("frame_prefix").value == "site_a/"
        assert node._builder.frame_id == "site_a/world"
        assert node._builder.trolley_frame_id == "site_a/crane_trolley"
        assert node._frames.block_frame_id == "site_a/hook_block"
    finally:
        node.destroy_node()
    bare = CraneNode(
        context=ros_context,
        namespace="/crane8",
        parameter_overrides=[Parameter("frame_prefix", value="")],
    )
    try:
        assert bare._builder.frame_id == "world"
    finally:
        bare.destroy_node()
    with pytest.raises(ConfigError, match="frame_prefix"):
        CraneNode(
            context=ros_context, parameter_overrides=[Parameter("frame_prefix", value="/absolute/")]
        )


def test_refilled_odometry_equals_a_fresh_one_for_each_state(example_crane, moving_state):
    from dataclasses import replace

    frames = tf.CraneFrames(example_crane, "world", "hook_block", "c1/")
    stamp = messages.stamp_from_ns(7)
    reused = frames.odometry_message(stamp)
    for step in range(3):
        turn = 0.4 * step
        state = replace(
            moving_state,
            hook_position=moving_state.hook_position + step,
            hook_orientation=np.array([0.0, math.sin(turn / 2), 0.0, math.cos(turn / 2)]),
            hook_velocity=moving_state.hook_velocity * (1 + step),
        )
        assert frames.fill_odometry(reused, state) is reused
        assert reused == frames.odometry(state, stamp)


def test_odometry_alone_is_stamped_like_the_states(ros_context):
    # A subscriber of hook_odom alone (ros2 topic echo /hook_odom): no other state message is
    # filled, and the odometry's stamp, shared with them, must still be the state's.
    node = CraneNode(
        context=ros_context, parameter_overrides=[Parameter("publish_clock", value=True)]
    )
    listener = rclpy.create_node("odom_only", context=ros_context)
    odoms: list = []
    listener.create_subscription(Odometry, "hook_odom", odoms.append, DEEP)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    executor.add_node(listener)
    try:
        assert spin_until(executor, lambda: len(odoms) >= 5, 30.0)
    finally:
        executor.shutdown()
        listener.destroy_node()
        node.destroy_node()
    stamps = [messages.stamp_to_ns(o.header.stamp) for o in odoms]
    # With publish_clock the simulation starts at 0: every state is stamped a whole number of
    # 20 ms periods after it, one period apart, and none at 0 (the first publish is at 20 ms).
    assert all(s > 0 and s % 20_000_000 == 0 for s in stamps), stamps
    assert len(set(stamps)) == len(stamps)
