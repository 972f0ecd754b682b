"""The trolley and the bridge in the node's messages and TF: frames that compose to the world.

States come from the real model with the trolley moved out and the bridge turned, so that the
trolley frame and the world frame differ by a translation and a rotation; every check is an
identity of rigid-body placements (exact to rounding).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from crane_dynamics.interface import messages, tf
from crane_dynamics.model.simulator import Simulator

pytestmark = []

DT = 0.05


@pytest.fixture(scope="module")
def moved_state(example_crane):
    """The example crane after 12 s of trolley travel at 0.2 m/s and slewing at 0.01 rad/s."""
    sim = Simulator(example_crane, track_equilibrium=False)
    sim.reset(at_equilibrium=True)
    state = sim.state
    for _ in range(int(round(12.0 / DT))):
        state = sim.step(0.0, DT, trolley_speed=0.2, bridge_speed=0.01)
    assert state.trolley_position > 1.0 and state.bridge_angle > 0.05
    return state


def _placement(transform) -> tuple[np.ndarray, Rotation]:
    t, q = transform.transform.translation, transform.transform.rotation
    return np.array([t.x, t.y, t.z]), Rotation.from_quat([q.x, q.y, q.z, q.w])


def test_tf_chain_world_bridge_trolley_block_composes_to_hook_pose(example_crane, moved_state):
    frames = tf.CraneFrames(example_crane, "world", "hook_block", "c1/")
    stamp = messages.stamp_from_ns(123)
    bridge, trolley, block = frames.dynamic_transforms(moved_state, stamp)
    assert [(t.header.frame_id, t.child_frame_id) for t in (bridge, trolley, block)] == [
        ("c1/world", "c1/crane_bridge"),
        ("c1/crane_bridge", "c1/crane_trolley"),
        ("c1/crane_trolley", "c1/hook_block"),
    ]
    position, rotation = np.zeros(3), Rotation.identity()
    for transform in (bridge, trolley, block):
        p, r = _placement(transform)
        position, rotation = position + rotation.apply(p), rotation * r
    np.testing.assert_allclose(position, moved_state.hook_position, atol=1e-9)
    expected = Rotation.from_quat(moved_state.hook_orientation)
    assert (rotation.inv() * expected).magnitude() < 1e-9
    # The block's transform is hook_pose_trolley, which is the model's own trolley-frame
    # position of the block.
    builder = messages.StateMessages(example_crane, "c1/world", "c1/hook_block", "c1/crane_trolley")
    relative = builder.hook_pose_trolley(moved_state, stamp)
    assert relative.header.frame_id == "c1/crane_trolley"
    p = relative.pose.position
    np.testing.assert_array_equal([p.x, p.y, p.z], moved_state.hook_position_trolley)
    np.testing.assert_array_equal(_placement(block)[0], moved_state.hook_position_trolley)
    # The axles hang under the trolley (fixed pulleys, drum) and the block (movable pulleys).
    parents = {t.header.frame_id for t in frames.static_transforms(stamp)}
    assert parents == {"c1/crane_trolley", "c1/hook_block"}


def test_markers_put_the_fixed_sheaves_where_the_rope_leaves_them(example_crane, moved_state):
    """Each span's start on a fixed pulley lies on that pulley's rim as the markers place it:
    |point - centre| = radius, and the point is in the sheave's plane (normal: its shaft)."""
    builder = messages.StateMessages(example_crane)
    markers = builder.markers(moved_state, messages.stamp_from_ns(0)).markers
    assert all(m.header.frame_id == "world" for m in markers)
    sheaves = {m.id: m for m in markers if m.ns == "pulleys"}
    checked = 0
    for k, name in enumerate(example_crane.span_names):
        start_node = name.split("-")[0]
        if start_node not in example_crane.pulley_ids:
            continue
        index = example_crane.pulley_ids.index(start_node)
        pulley = example_crane.pulley(start_node)
        if pulley.on_block:
            continue
        marker = sheaves[index]
        centre = np.array([marker.pose.position.x, marker.pose.position.y, marker.pose.position.z])
        q = marker.pose.orientation
        shaft = Rotation.from_quat([q.x, q.y, q.z, q.w]).apply([0.0, 0.0, 1.0])
        offset = moved_state.span_starts[k] - centre
        assert np.linalg.norm(offset) == pytest.approx(pulley.radius, abs=1e-9)
        assert abs(offset @ shaft) < 1e-9
        checked += 1
    assert checked >= 3
    (drum,) = [m for m in markers if m.ns == "drum"]
    origin, yaw = messages.trolley_pose(moved_state)
    expected = np.asarray(origin) + Rotation.from_quat(yaw).apply(example_crane.drum.centre)
    np.testing.assert_allclose(
        [drum.pose.position.x, drum.pose.position.y, drum.pose.position.z], expected, atol=1e-12
    )


def test_applied_travel_speed_message_names_its_joints(example_crane):
    builder = messages.StateMessages(example_crane)
    msg = builder.applied_travel_speed(0.2, -0.01, messages.stamp_from_ns(5_000_000))
    assert list(msg.name) == ["trolley", "bridge"]
    assert list(msg.velocity) == [0.2, -0.01] and list(msg.position) == []
    assert messages.stamp_to_ns(msg.header.stamp) == 5_000_000


def test_at_rest_the_three_upper_frames_coincide(example_crane):
    sim = Simulator(example_crane, track_equilibrium=False)
    state = sim.reset()
    bridge, trolley, _ = tf.CraneFrames(example_crane, "world", "hook_block").dynamic_transforms(
        state, messages.stamp_from_ns(0)
    )
    for transform in (bridge, trolley):
        position, rotation = _placement(transform)
        assert np.all(position == 0.0) and rotation.magnitude() == 0.0
    np.testing.assert_array_equal(state.hook_position_trolley, state.hook_position)
