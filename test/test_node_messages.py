"""CraneState -> ROS messages (crane_dynamics.interface.messages), from hand-built states.

No simulation here: each test builds a state whose values are known and checks that the
messages carry them in the documented frames, orders and layouts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from crane_helpers import make_state

from crane_dynamics.interface import messages, topics

pytestmark = []


@pytest.fixture
def builder(example_crane):
    return messages.StateMessages(example_crane, frame_id="world_test", block_frame_id="blk")


def test_stamp_round_trip_is_exact():
    # Simulation time is counted in integer nanoseconds; one hour of 0.02 s steps.
    ns = 1_797_000_000_123_456_789 + 180_000 * 20_000_000
    stamp = messages.stamp_from_ns(ns)
    assert stamp.nanosec < 1_000_000_000
    assert messages.stamp_to_ns(stamp) == ns


def test_pose_and_twist_carry_the_state_in_the_world_frame(builder, example_crane):
    state = make_state(example_crane)
    stamp = messages.stamp_from_ns(5_000_000_000)
    pose = builder.hook_pose(state, stamp)
    assert pose.header.frame_id == "world_test" and pose.header.stamp == stamp
    assert [pose.pose.position.x, pose.pose.position.y, pose.pose.position.z] == [0.1, -0.2, -29.5]
    assert pose.pose.orientation.w == 1.0
    twist = builder.hook_twist(state, stamp)
    assert twist.header.frame_id == "world_test"
    assert twist.twist.linear.z == 0.108 and twist.twist.angular.z == 0.003


def test_static_pose_is_left_out_when_not_computed(builder, example_crane):
    stamp = messages.stamp_from_ns(0)
    assert builder.static_pose(make_state(example_crane, static=False), stamp) is None
    out = builder.state_messages(make_state(example_crane, static=False), stamp)
    assert "static_pose" not in out
    assert builder.static_pose(make_state(example_crane), stamp).pose.position.z == -29.4


def test_joint_states_name_drum_then_pulleys_in_reeving_order(builder, example_crane):
    state = make_state(example_crane)
    msg = builder.joint_states(state, messages.stamp_from_ns(0))
    assert msg.name == ["drum"] + [f"pulley_{p}" for p in example_crane.pulley_ids]
    assert list(msg.position) == [2.5, *state.pulley_angles]
    assert list(msg.velocity) == [1.0, *state.pulley_speeds]


def test_tension_layout_names_every_span(builder, example_crane):
    state = make_state(example_crane)
    msg = builder.rope_tensions(state)
    assert messages.span_names_from_layout(msg) == example_crane.span_names
    dim = msg.layout.dim[0]
    assert dim.size == dim.stride == len(msg.data) == 12
    assert dim.label.startswith("spans:left-1,1-2,") and dim.label.endswith(",11-right")
    assert list(msg.data) == list(state.span_tensions)


def test_span_tensions_are_stamped_and_named_by_span(builder, example_crane):
    state = make_state(example_crane)
    stamp = messages.stamp_from_ns(1_250_000_000)
    msg = builder.span_tensions(state, stamp)
    assert msg.header.stamp == stamp
    assert msg.name == ["left-1", *(f"{i}-{i + 1}" for i in range(1, 11)), "11-right"]
    assert dict(zip(msg.name, msg.effort)) == dict(
        zip(example_crane.span_names, state.span_tensions.tolist())
    )
    assert list(msg.position) == list(msg.velocity) == []
    # The deprecated topic carries the same values, in the same order.
    assert list(builder.rope_tensions(state).data) == list(msg.effort)
    assert topics.topic(topics.SPAN_TENSIONS).type_name == "sensor_msgs/msg/JointState"
    assert "deprecated" in topics.topic(topics.ROPE_TENSIONS).description


def test_rope_markers_join_span_ends_and_pulley_markers_ride_the_block(builder, example_crane):
    # A quarter turn of the block about z: a block-frame point (x, y, z) is at (-y, x, z).
    quarter = (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))
    state = make_state(example_crane, orientation=quarter)
    array = builder.markers(state, messages.stamp_from_ns(0))
    by_ns = {}
    for marker in array.markers:
        by_ns.setdefault(marker.ns, []).append(marker)
        assert marker.header.frame_id == "world_test"
    assert len(by_ns["pulleys"]) == len(example_crane.pulleys)
    assert len(by_ns["drum"]) == 1
    (rope,) = by_ns["rope"]
    assert rope.type == rope.LINE_LIST and len(rope.points) == 2 * len(example_crane.span_names)
    np.testing.assert_array_equal([[p.x, p.y, p.z] for p in rope.points[0::2]], state.span_starts)
    np.testing.assert_array_equal([[p.x, p.y, p.z] for p in rope.points[1::2]], state.span_ends)

    ids = example_crane.pulley_ids
    one = by_ns["pulleys"][ids.index("1")]  # movable, centre (0, 0.515, 0.55) on the block
    np.testing.assert_allclose(
        [one.pose.position.x, one.pose.position.y, one.pose.position.z],
        [0.1 - 0.515, -0.2 + 0.0, -29.5 + 0.55],
        atol=1e-12,
    )
    assert one.scale.x == pytest.approx(0.8)
    two = by_ns["pulleys"][ids.index("2")]  # fixed at (0, 0.415, 0) on the trolley
    assert [two.pose.position.x, two.pose.position.y, two.pose.position.z] == [0.0, 0.415, 0.0]
    # The cylinder's axis (marker z) is the shaft +y for the fixed pulley; on the block it is
    # turned with the block, to world -x.
    from scipy.spatial.transform import Rotation

    def axis(marker):
        o = marker.pose.orientation
        return Rotation.from_quat([o.x, o.y, o.z, o.w]).apply([0.0, 0.0, 1.0])

    np.testing.assert_allclose(axis(two), [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(axis(one), [-1.0, 0.0, 0.0], atol=1e-12)
    (drum,) = by_ns["drum"]
    np.testing.assert_allclose(axis(drum), example_crane.drum.axis, atol=1e-12)
    assert drum.scale.x == pytest.approx(2 * example_crane.drum.pitch_radius)


def test_rope_colour_runs_from_green_to_red_at_the_limit():
    assert messages.tension_colour(0.0, 100.0).g == 1.0
    assert messages.tension_colour(150.0, 100.0).r == 1.0
    assert messages.tension_colour(50.0, math.inf).r == messages.tension_colour(50.0, math.inf).g


def test_applied_command_is_stamped_with_the_step_start(builder):
    msg = builder.applied_drum_speed(-0.75, messages.stamp_from_ns(42))
    assert msg.name == ["drum"] and list(msg.velocity) == [-0.75]
    assert messages.stamp_to_ns(msg.header.stamp) == 42


def test_every_output_topic_is_relative_or_a_global_ros_topic():
    # Relative names (and ~/ private ones) follow -r __ns:=...; only ROS-wide topics are absolute.
    for item in topics.OUTPUT_TOPICS:
        assert not item.name.startswith("/") or item.name in ("/diagnostics", "/clock")
    assert not topics.COMMAND_TOPIC.name.startswith("/")


def _moved(state, step):
    """``state`` with every published value changed (a different value per ``step``)."""
    from dataclasses import replace

    turn = 0.3 * step
    return replace(
        state,
        hook_position=state.hook_position + step,
        hook_orientation=np.array([0.0, 0.0, math.sin(turn / 2), math.cos(turn / 2)]),
        hook_velocity=state.hook_velocity * (step + 2),
        hook_angular_velocity=-state.hook_angular_velocity * step,
        static_position=state.static_position - step,
        drum_angle=state.drum_angle + step,
        drum_speed=-state.drum_speed * step,
        span_tensions=state.span_tensions + 1e3 * step,
        pulley_angles=state.pulley_angles * (step + 1),
        pulley_speeds=state.pulley_speeds + step,
        trolley_position=1.5 * step,
        bridge_angle=0.1 * step,
        hook_position_trolley=state.hook_position_trolley - 2.0 * step,
    )


def test_reused_messages_equal_fresh_ones_and_carry_the_latest_state(builder, example_crane):
    # The node refills the same messages every period: each fill must hold exactly what the
    # fresh builder (the recorder's) makes of that state, nothing of the period before.
    reused = messages.PublishedStateMessages(builder)
    first_ids = None
    for step, static in ((0, True), (1, True), (2, False), (3, True)):
        state = _moved(make_state(example_crane, static=static), step)
        stamp_ns = 1_000_000_000 * step + 20_000_000
        out = reused.state_messages(state, stamp_ns)
        fresh = builder.state_messages(state, messages.stamp_from_ns(stamp_ns), with_markers=False)
        assert out == fresh
        assert ("static_pose" in out) is static
        if first_ids is None:
            first_ids = {k: id(v) for k, v in out.items()}
        assert all(id(v) == first_ids[k] for k, v in out.items())  # refilled, not rebuilt


def test_reused_applied_speeds_carry_each_steps_command_and_stamp(builder):
    reused = messages.PublishedStateMessages(builder)
    for step, (drum, trolley, bridge) in enumerate(((0.5, 0.0, 0.0), (-0.25, 0.2, -0.01))):
        stamp_ns = 20_000_000 * step
        assert reused.applied_drum_speed(drum, stamp_ns) == builder.applied_drum_speed(
            drum, messages.stamp_from_ns(stamp_ns)
        )
        assert reused.applied_travel_speed(
            trolley, bridge, stamp_ns
        ) == builder.applied_travel_speed(trolley, bridge, messages.stamp_from_ns(stamp_ns))


@pytest.mark.parametrize(
    "field, index",
    [
        ("hook_position", 2),
        ("hook_orientation", 3),
        ("hook_velocity", 0),
        ("hook_angular_velocity", 1),
        ("hook_position_trolley", 0),
        ("span_tensions", 5),
        ("pulley_angles", 0),
        ("pulley_speeds", 3),
        ("drum_angle", None),
        ("drum_speed", None),
        ("trolley_position", None),
        ("bridge_angle", None),
    ],
)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_published_value_is_caught(example_crane, field, index, bad):
    from dataclasses import replace

    state = make_state(example_crane, static=False)  # a NaN static pose is no fault
    assert messages.published_values_finite(state)
    if index is None:
        broken = replace(state, **{field: bad})
    else:
        values = np.array(getattr(state, field), dtype=float)
        values[index] = bad
        broken = replace(state, **{field: values})
    assert not messages.published_values_finite(broken)
