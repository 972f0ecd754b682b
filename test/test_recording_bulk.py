"""Bulk CDR: the fixed layouts give the per-message encoder's bytes; the recorder's bulk-encoded
state topics, applied inputs and TF are the node's messages; TF resolves from a recording."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped
from mcap.reader import make_reader
from nav_msgs.msg import Odometry
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from crane_dynamics.interface import fixed_cdr as fc
from crane_dynamics.interface import messages
from crane_dynamics.interface.cdr import serialize
from crane_dynamics.interface.tf import CraneFrames, axle_frame
from crane_dynamics.recording.bulk import Frames, StateEncoder
from crane_dynamics.recording.state_codec import StateLayout, to_message

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

RNG = np.random.default_rng(7)


def _stamp(ns: int):
    return messages.stamp_from_ns(ns)


def test_pose_twist_float64_layouts_give_the_encoders_bytes() -> None:
    n = 20
    stamps = RNG.integers(0, 2**60, n)
    position, orientation = RNG.normal(size=(n, 3)), RNG.normal(size=(n, 4))
    bulk = fc.pose_stamped("crane1/world").encode(
        {**fc.stamp_columns(stamps), "pose.position": position, "pose.orientation": orientation},
        n,
    )
    twist = fc.twist_stamped("w").encode(
        {**fc.stamp_columns(stamps), "twist.linear": position, "twist.angular": orientation[:, :3]},
        n,
    )
    scalars = fc.float64().encode({"data": position[:, 0]}, n)
    for i in range(n):
        msg = PoseStamped()
        msg.header.stamp = _stamp(int(stamps[i]))
        msg.header.frame_id = "crane1/world"
        p, q = msg.pose.position, msg.pose.orientation
        p.x, p.y, p.z = position[i].tolist()
        q.x, q.y, q.z, q.w = orientation[i].tolist()
        assert bulk[i] == serialize(msg)
        t = TwistStamped()
        t.header.stamp = _stamp(int(stamps[i]))
        t.header.frame_id = "w"
        t.twist.linear.x, t.twist.linear.y, t.twist.linear.z = position[i].tolist()
        t.twist.angular.x, t.twist.angular.y, t.twist.angular.z = orientation[i, :3].tolist()
        assert twist[i] == serialize(t)
        assert scalars[i] == serialize(Float64(data=float(position[i, 0])))


@pytest.mark.parametrize(
    ("names", "positions", "velocities", "efforts", "frame"),
    [
        (["drum"], False, True, False, ""),
        (["hoist"], True, False, False, ""),
        (["hoist"], True, True, False, ""),
        (["trolley", "bridge"], False, True, False, ""),
        (["drum", "pulley_1", "pulley_10"], True, True, False, ""),
        (["a", "bb", "ccc"], True, True, True, "frame"),
        ([], False, False, False, "x"),
    ],
)
def test_joint_state_layouts_give_the_encoders_bytes(
    names: list[str], positions: bool, velocities: bool, efforts: bool, frame: str
) -> None:
    n, k = 5, len(names)
    values = RNG.normal(size=(n, 3, k))
    stamps = RNG.integers(0, 2**40, n)
    layout = fc.joint_state(names, positions, velocities, efforts, frame)
    columns = fc.stamp_columns(stamps)
    for j, (key, on) in enumerate(
        (("position", positions), ("velocity", velocities), ("effort", efforts))
    ):
        if on and k:
            columns[key] = values[:, j]
    bulk = layout.encode(columns, n)
    for i in range(n):
        msg = JointState(name=list(names))
        msg.header.stamp = _stamp(int(stamps[i]))
        msg.header.frame_id = frame
        msg.position = values[i, 0].tolist() if positions else []
        msg.velocity = values[i, 1].tolist() if velocities else []
        msg.effort = values[i, 2].tolist() if efforts else []
        assert bulk[i] == serialize(msg), (names, i)
    decoded = layout.decode(bulk)
    if velocities and k:
        assert np.array_equal(decoded["velocity"], values[:, 1])


def test_multi_array_and_odometry_layouts_give_the_encoders_bytes() -> None:
    n = 4
    data = RNG.normal(size=(n, 7))
    bulk = fc.float64_multi_array([("spans:a-b,b-c", 7, 7), ("x", 1, 7)], 7, 3).encode(
        {"data": data}, n
    )
    odom = fc.odometry("world", "hook_block")
    columns = {
        "pose.pose.position": data[:, :3],
        "pose.pose.orientation": data[:, 3:7],
        "twist.twist.linear": data[:, 4:7],
        "twist.twist.angular": data[:, :3],
        "pose.covariance": RNG.normal(size=(n, 36)),
    }
    odoms = odom.encode(columns, n)
    for i in range(n):
        msg = Float64MultiArray(data=data[i].tolist())
        msg.layout.dim = [
            MultiArrayDimension(label="spans:a-b,b-c", size=7, stride=7),
            MultiArrayDimension(label="x", size=1, stride=7),
        ]
        msg.layout.data_offset = 3
        assert bulk[i] == serialize(msg)
        o = Odometry()
        o.header.frame_id, o.child_frame_id = "world", "hook_block"
        pose, twist = o.pose.pose, o.twist.twist
        pose.position.x, pose.position.y, pose.position.z = data[i, :3].tolist()
        q = pose.orientation
        q.x, q.y, q.z, q.w = data[i, 3:7].tolist()
        twist.linear.x, twist.linear.y, twist.linear.z = data[i, 4:7].tolist()
        twist.angular.x, twist.angular.y, twist.angular.z = data[i, :3].tolist()
        o.pose.covariance = columns["pose.covariance"][i].tolist()
        assert odoms[i] == serialize(o)


def test_decode_checks_every_constant_byte() -> None:
    layout = fc.pose_stamped("world")
    good = layout.encode({"pose.position": RNG.normal(size=(3, 3))}, 3)
    assert np.array_equal(
        layout.decode(good)["pose.position"], layout.decode(good)["pose.position"]
    )
    other_frame = fc.pose_stamped("wxrld").encode({}, 1)[0]
    with pytest.raises(fc.LayoutMismatch, match="message 1"):
        layout.decode([good[0], other_frame, good[2]])
    with pytest.raises(fc.LayoutMismatch, match="message 2: 85 bytes"):
        layout.decode([good[0], good[1], good[2] + b"\0"])


def test_tf_layout_decodes_alike_with_rosbags_and_mcap_ros2() -> None:
    from mcap_ros2._dynamic import generate_dynamic

    from crane_dynamics.interface.msgdefs import full_definition

    frames = [("world", "crane_bridge"), ("crane_bridge", "crane_trolley")]
    translation, rotation = RNG.normal(size=(2, 3)), RNG.normal(size=(2, 4))
    columns = {**fc.stamp_columns(np.array([123_456_789_012]), "transforms.1.header.stamp")}
    for i in range(2):
        columns[f"transforms.{i}.translation"] = translation[i]
        columns[f"transforms.{i}.rotation"] = rotation[i]
    data = fc.tf_message(frames).encode(columns, 1)[0]
    store = get_typestore(Stores.ROS2_JAZZY)
    by_rosbags = store.deserialize_cdr(data, "tf2_msgs/msg/TFMessage")
    assert store.serialize_cdr(by_rosbags, "tf2_msgs/msg/TFMessage") == data
    decode = generate_dynamic("tf2_msgs/msg/TFMessage", full_definition("tf2_msgs/msg/TFMessage"))[
        "tf2_msgs/msg/TFMessage"
    ]
    by_mcap = decode(data)
    for i, (parent, child) in enumerate(frames):
        for msg in (by_rosbags, by_mcap):
            t = msg.transforms[i]
            assert (t.header.frame_id, t.child_frame_id) == (parent, child)
            v, q = t.transform.translation, t.transform.rotation
            assert [v.x, v.y, v.z] == translation[i].tolist()
            assert [q.x, q.y, q.z, q.w] == rotation[i].tolist()
    assert by_mcap.transforms[1].header.stamp.sec == 123
    assert by_mcap.transforms[1].header.stamp.nanosec == 456_789_012


@pytest.fixture(scope="module")
def states(example_crane):
    """States of a lift with the trolley and the bridge moving, the equilibrium on and off."""
    import crane_dynamics as cd

    sim = cd.Simulator(example_crane)
    out = [sim.reset(at_equilibrium=True)]
    for k in range(40):
        sim.track_equilibrium = k % 3 == 0
        out.append(sim.step(0.6, 0.05, trolley_speed=0.3, bridge_speed=0.02))
    return out


def test_state_topics_are_the_node_builders_messages(example_crane, states) -> None:
    frames = Frames("p/world", "p/crane_bridge", "p/crane_trolley", "p/hook_block", "p/")
    layout = StateLayout.from_state(states[0])
    encoder = StateEncoder(example_crane, layout, frames)
    stamps = np.array([1_700_000_000_000_000_000 + 50_000_000 * i for i in range(len(states))])
    matrix = np.vstack([layout.encode(s) for s in states])
    topics = [*encoder.layouts, "state", "tf"]
    bulk = encoder.encode(stamps, matrix, topics)
    builder = messages.StateMessages(example_crane, frames.world, frames.block, frames.trolley)
    crane_frames = CraneFrames(example_crane, "world", "hook_block", "p/")
    store = get_typestore(Stores.ROS2_JAZZY)
    statics = 0
    for i, state in enumerate(states):
        stamp = _stamp(int(stamps[i]))
        built = builder.state_messages(state, stamp, with_markers=False)
        for name in ("hook_pose", "hook_pose_trolley", "hook_twist", "joint_states"):
            assert bulk[name][i] == serialize(built[name]), (name, i)
        assert bulk["rope_tensions"][i] == serialize(built["rope_tensions"])
        if "static_pose" in built:
            statics += 1
            assert bulk["static_pose"][i] == serialize(built["static_pose"])
        assert bulk["hook_odom"][i] == serialize(crane_frames.odometry(state, stamp))
        decoded = store.deserialize_cdr(bulk["state"][i], "std_msgs/msg/Float64MultiArray")
        assert np.array_equal(decoded.data, layout.encode(state), equal_nan=True)
        assert bulk["state"][i] == serialize(to_message(layout.encode(state)))
        tf = store.deserialize_cdr(bulk["tf"][i], "tf2_msgs/msg/TFMessage")
        expected = crane_frames.dynamic_transforms(state, stamp)
        assert len(tf.transforms) == len(expected) == 3
        for got, want in zip(tf.transforms, expected, strict=True):
            assert got.header.frame_id == want.header.frame_id
            assert got.child_frame_id == want.child_frame_id
            assert (got.header.stamp.sec, got.header.stamp.nanosec) == (
                want.header.stamp.sec,
                want.header.stamp.nanosec,
            )
            for axis in "xyz":
                assert getattr(got.transform.translation, axis) == getattr(
                    want.transform.translation, axis
                )
            for axis in "xyzw":
                assert getattr(got.transform.rotation, axis) == getattr(
                    want.transform.rotation, axis
                )
    assert 0 < statics < len(states)  # both kinds were compared
    static = store.deserialize_cdr(encoder.static_tf(int(stamps[0])), "tf2_msgs/msg/TFMessage")
    want = crane_frames.static_transforms(_stamp(int(stamps[0])))
    assert [(t.header.frame_id, t.child_frame_id) for t in static.transforms] == [
        (t.header.frame_id, t.child_frame_id) for t in want
    ]
    assert [t.transform.rotation.w for t in static.transforms] == [
        t.transform.rotation.w for t in want
    ]


def test_a_scenario_recording_resolves_every_frame_to_the_world(tmp_path: Path, tf_tree) -> None:
    """Recorded in this venv (no tf2_msgs): /tf and /tf_static with the standard schema."""
    from crane_dynamics.cli import main

    out = tmp_path / "slew.mcap"
    scenario = Path(__file__).resolve().parents[1] / "config" / "scenarios" / "slew.yaml"
    assert main(["simulate", str(scenario), "--quiet", "--csv", "", "--out", str(out)]) == 0
    with open(out, "rb") as handle:
        summary = make_reader(handle).get_summary()
    assert summary is not None
    schemas = {s.name: s for s in summary.schemas.values()}
    assert (
        schemas["tf2_msgs/msg/TFMessage"]
        .data.decode()
        .startswith("geometry_msgs/TransformStamped[] transforms\n")
    )
    chains = tf_tree(out)
    import crane_dynamics as cd

    crane = cd.load_crane(Path(__file__).resolve().parents[1] / "config" / "polar_crane.yaml")
    expected = {axle_frame("drum")} | {axle_frame(f"pulley_{p}") for p in crane.pulley_ids}
    expected |= {"crane_bridge", "crane_trolley", "hook_block"}
    assert set(chains) == expected
    for child, chain in chains.items():
        assert chain[-1] == "world", (child, chain)


def test_markers_in_bulk_are_the_builders_to_rounding(example_crane, states) -> None:
    from crane_dynamics.recording.bulk import MarkerEncoder

    layout = StateLayout.from_state(states[0])
    builder = messages.StateMessages(example_crane)
    stamps = np.array([50_000_000 * i for i in range(len(states))])
    encoder = MarkerEncoder(builder, builder.markers(states[0], _stamp(0)))
    bulk = encoder.encode(stamps, layout.decode_many(np.vstack([layout.encode(s) for s in states])))
    one_by_one = [
        serialize(builder.markers(s, _stamp(int(t)))) for s, t in zip(states, stamps, strict=True)
    ]
    got, want = encoder.layout.decode(bulk), encoder.layout.decode(one_by_one)
    for name in encoder.layout.slots:
        assert np.allclose(got[name], want[name], rtol=0.0, atol=1e-12), name
    assert sum(a == b for a, b in zip(bulk, one_by_one, strict=True)) >= len(states) // 2
