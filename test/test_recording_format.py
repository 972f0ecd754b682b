"""The MCAP layer: ros2 profile, schema text, QoS metadata, round trip through three readers.

Messages here are built by hand (no model), so these tests pin the file format alone.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from crane_dynamics.errors import CraneError
from crane_dynamics.interface.cdr import serialize
from crane_dynamics.interface.msgdefs import DELIMITER, full_definition, parse_full_definition
from crane_dynamics.interface.qos import LATCHED, RELIABLE, Qos, dump_profiles, load_profiles
from crane_dynamics.interface.topics import message_class, type_name_of
from crane_dynamics.recording.errors import RecordingError
from crane_dynamics.recording.reader import iter_messages, scan_file
from crane_dynamics.recording.writer import McapRos2Writer

pytestmark = []

SHARE = Path(sys.prefix) / "share"  # where the venv installs the message packages


def _pose(i: int) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp.sec = i // 50
    msg.header.stamp.nanosec = (i % 50) * 20_000_000
    msg.header.frame_id = "crane_trolley"
    msg.pose.position.x = 0.001 * i
    msg.pose.position.y = -0.5 * i
    msg.pose.position.z = -30.0 + 0.01 * i
    msg.pose.orientation.w = 1.0
    return msg


def _joints(i: int) -> JointState:
    return JointState(
        name=["drum", "pulley_6"], position=[0.1 * i, -0.2 * i], velocity=[1.0, math.pi], effort=[]
    )


def _tensions(i: int) -> Float64MultiArray:
    msg = Float64MultiArray(data=[1000.0 + i, 2000.5 - i, 1e-300])
    msg.layout.dim = [MultiArrayDimension(label="spans:a,b,c", size=3, stride=3)]
    return msg


N = 120  # messages per topic


@pytest.fixture(scope="module")
def sample(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("fmt") / "sample.mcap"
    with McapRos2Writer(path) as writer:
        writer.add_topic("/hook_pose", type_name_of(PoseStamped))
        writer.add_topic("/joint_states", type_name_of(JointState))
        writer.add_topic("/rope_tensions", type_name_of(Float64MultiArray), (LATCHED,))
        writer.add_topic("/drum_speed_cmd", type_name_of(Float64))
        for i in range(N):
            t = 1_000_000_000 + i * 20_000_000
            writer.write("/hook_pose", serialize(_pose(i)), t)
            writer.write("/joint_states", serialize(_joints(i)), t)
            writer.write("/rope_tensions", serialize(_tensions(i)), t)
            writer.write("/drum_speed_cmd", serialize(Float64(data=0.01 * i)), t + 1)
        writer.add_attachment("crane.yaml", b"name: test\n", "application/yaml")
        writer.add_metadata("crane_dynamics", {"package_version": "0.1.0"})
    return path


def test_header_profile_and_summary(sample: Path) -> None:
    with open(sample, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == 4 * N
        assert summary.statistics.chunk_count >= 1
        # zstd where zstandard is installed; uncompressed ("") without it.
        expected = "zstd" if importlib.util.find_spec("zstandard") else ""
        assert all(c.compression == expected for c in summary.chunk_indexes)
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}


def test_schema_names_and_concatenated_definition(sample: Path) -> None:
    with open(sample, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) == {
        "geometry_msgs/msg/PoseStamped",
        "sensor_msgs/msg/JointState",
        "std_msgs/msg/Float64MultiArray",
        "std_msgs/msg/Float64",
    }
    pose = schemas["geometry_msgs/msg/PoseStamped"]
    assert pose.encoding == "ros2msg"
    text = pose.data.decode()
    # The top-level .msg verbatim first, then one delimited block per dependency.
    top_file = (SHARE / "geometry_msgs" / "msg" / "PoseStamped.msg").read_text()
    assert text.startswith(top_file)
    top, deps = parse_full_definition(text)
    assert top.rstrip("\n") == top_file.rstrip("\n")
    assert set(deps) == {
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
        "std_msgs/Header",
        "builtin_interfaces/Time",
    }
    for dep, body in deps.items():
        pkg, name = dep.split("/")
        assert body.rstrip("\n") == (SHARE / pkg / "msg" / f"{name}.msg").read_text().rstrip("\n")
    lines = text.split("\n")
    for i, line in enumerate(lines):
        if line.startswith("MSG: "):
            assert lines[i - 1] == "=" * 80
    assert text.count(DELIMITER + "\nMSG: ") == 5
    # Float64 has no dependencies: the definition is the file alone.
    assert (
        schemas["std_msgs/msg/Float64"].data.decode()
        == (SHARE / "std_msgs" / "msg" / "Float64.msg").read_text()
    )


def test_qos_metadata_is_rosbag2_yaml(sample: Path) -> None:
    with open(sample, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    channels = {c.topic: c for c in summary.channels.values()}
    for topic, expected in (("/hook_pose", RELIABLE), ("/rope_tensions", LATCHED)):
        text = channels[topic].metadata["offered_qos_profiles"]
        raw = yaml.safe_load(text)
        assert isinstance(raw, list) and len(raw) == 1
        assert list(raw[0]) == [
            "history",
            "depth",
            "reliability",
            "durability",
            "deadline",
            "lifespan",
            "liveliness",
            "liveliness_lease_duration",
            "avoid_ros_namespace_conventions",
        ]
        assert raw[0]["reliability"] == "reliable"
        assert raw[0]["durability"] == expected.durability
        assert raw[0]["deadline"] == {"sec": 0, "nsec": 0}
        assert load_profiles(text) == [expected]
        assert channels[topic].metadata["topic_type_hash"].startswith("RIHS01_")
    # The rosbag2 metadata record announces version 9, so Jazzy parses the policy names.
    with open(sample, "rb") as f:
        records = [m for m in make_reader(f).iter_metadata() if m.name == "rosbag2"]
    bag = yaml.safe_load(records[-1].metadata["serialized_metadata"])
    assert bag["version"] == 9 and bag["storage_identifier"] == "mcap"
    assert bag["message_count"] == 4 * N
    assert {
        t["topic_metadata"]["name"]: t["message_count"] for t in bag["topics_with_message_count"]
    }["/hook_pose"] == N


def test_qos_integer_form_of_older_bags_parses() -> None:
    old = (
        "- history: 1\n  depth: 10\n  reliability: 2\n  durability: 1\n"
        "  deadline: {sec: 0, nsec: 0}\n  lifespan: {sec: 0, nsec: 0}\n  liveliness: 1\n"
        "  liveliness_lease_duration: {sec: 0, nsec: 0}\n"
        "  avoid_ros_namespace_conventions: false"
    )
    (qos,) = load_profiles(old)
    assert (qos.history, qos.reliability, qos.durability, qos.liveliness) == (
        "keep_last",
        "best_effort",
        "transient_local",
        "automatic",
    )
    assert dump_profiles([]) == ""
    with pytest.raises(ValueError):
        Qos(reliability="sometimes")


def test_round_trip_project_reader(sample: Path) -> None:
    from rclpy.serialization import deserialize_message

    def deserialize(data: bytes, type_name: str) -> object:
        return deserialize_message(data, message_class(type_name))

    poses = [m for m in iter_messages(sample, ["/hook_pose"])]
    assert len(poses) == N
    for i, raw in enumerate(poses):
        assert raw.log_time_ns == 1_000_000_000 + i * 20_000_000
        assert deserialize(raw.data, raw.type_name) == _pose(i)
    tensions = [deserialize(m.data, m.type_name) for m in iter_messages(sample, ["/rope_tensions"])]
    assert [list(m.data) for m in tensions] == [list(_tensions(i).data) for i in range(N)]
    scan = scan_file(sample)
    assert scan.complete and scan.truncated is None
    assert {k: v.count for k, v in scan.topics.items()} == {
        "/hook_pose": N,
        "/joint_states": N,
        "/rope_tensions": N,
        "/drum_speed_cmd": N,
    }
    assert scan.attachments["crane.yaml"].data == b"name: test\n"


def test_round_trip_mcap_ros2_decoder(sample: Path) -> None:
    with open(sample, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        got: dict[str, list] = {}
        for _, channel, _, decoded in reader.iter_decoded_messages():
            got.setdefault(channel.topic, []).append(decoded)
    assert len(got["/hook_pose"]) == N
    for i, msg in enumerate(got["/hook_pose"]):
        ref = _pose(i)
        assert msg.header.frame_id == ref.header.frame_id
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (
            ref.header.stamp.sec,
            ref.header.stamp.nanosec,
        )
        assert (msg.pose.position.x, msg.pose.position.y, msg.pose.position.z) == (
            ref.pose.position.x,
            ref.pose.position.y,
            ref.pose.position.z,
        )
    for i, msg in enumerate(got["/joint_states"]):
        assert list(msg.name) == ["drum", "pulley_6"]
        assert list(msg.position) == list(_joints(i).position)
    for i, msg in enumerate(got["/rope_tensions"]):
        assert list(msg.data) == list(_tensions(i).data)
        assert msg.layout.dim[0].label == "spans:a,b,c"
    assert [m.data for m in got["/drum_speed_cmd"]] == [0.01 * i for i in range(N)]


def test_round_trip_rosbags(sample: Path) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([sample], default_typestore=store) as reader:
        by_topic = {c.topic: c for c in reader.connections}
        assert set(by_topic) == {"/hook_pose", "/joint_states", "/rope_tensions", "/drum_speed_cmd"}
        assert by_topic["/hook_pose"].msgtype == "geometry_msgs/msg/PoseStamped"
        assert (
            by_topic["/rope_tensions"].ext.offered_qos_profiles[0].durability.name
            == "TRANSIENT_LOCAL"
        )
        assert reader.message_count == 4 * N
        poses = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages(connections=[by_topic["/hook_pose"]])
        ]
        joints = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages(connections=[by_topic["/joint_states"]])
        ]
    assert len(poses) == N
    for i, msg in enumerate(poses):
        ref = _pose(i)
        assert msg.header.frame_id == "crane_trolley"
        assert msg.pose.position.y == ref.pose.position.y
        assert msg.pose.position.z == ref.pose.position.z
    assert [list(j.velocity) for j in joints] == [[1.0, math.pi]] * N


def test_finish_twice_and_write_after_finish(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    writer = McapRos2Writer(path)
    writer.add_topic("/x", "std_msgs/msg/Float64")
    writer.write("/x", serialize_message(Float64(data=1.0)), 5)
    writer.finish()
    size = path.stat().st_size
    writer.finish()
    assert path.stat().st_size == size
    with pytest.raises(RecordingError):
        writer.write("/x", serialize_message(Float64(data=2.0)), 6)
    assert scan_file(path).complete


def test_chunks_close_every_interval(tmp_path: Path) -> None:
    now = [0.0]
    path = tmp_path / "c.mcap"
    with McapRos2Writer(path, clock=lambda: now[0], max_chunk_interval=1.0) as writer:
        writer.add_topic("/x", "std_msgs/msg/Float64")
        for i in range(80):  # 10 s of wall time at 8 Hz (exact binary times)
            now[0] = 0.125 * i
            writer.write("/x", serialize_message(Float64(data=float(i))), i)
        # A chunk opens with a message and closes with the first one >= 1 s later:
        # [0, 1.0], [1.125, 2.125], ..., [7.875, 8.875]; the last one, from 9.0, is open.
        assert writer.chunks_closed == 8
        now[0] += 0.0625
        writer.poll()
        assert writer.chunks_closed == 8  # 9.9375 - 9.0 < 1 s: still open
        # A chunk that stops receiving messages is still closed by poll().
        now[0] += 1.0
        writer.poll()
        assert writer.chunks_closed == 9
    with open(path, "rb") as f:
        assert make_reader(f).get_summary().statistics.chunk_count == 9


def test_unwritable_path_and_full_disk_raise_naming_the_path(tmp_path: Path) -> None:
    missing = tmp_path / "no" / "such" / "dir" / "run.mcap"
    with pytest.raises(RecordingError) as info:
        McapRos2Writer(missing)
    assert str(missing) in str(info.value) and isinstance(info.value, CraneError)
    with pytest.raises(RecordingError):
        McapRos2Writer(tmp_path)  # a directory
    if Path("/dev/full").exists():
        with pytest.raises(RecordingError) as info:
            McapRos2Writer("/dev/full")
        assert "/dev/full" in str(info.value)


def test_definitions_of_every_node_type_resolve() -> None:
    for name in (
        "geometry_msgs/msg/TwistStamped",
        "sensor_msgs/msg/JointState",
        "visualization_msgs/msg/MarkerArray",
        "diagnostic_msgs/msg/DiagnosticArray",
        "std_msgs/msg/String",
        "rosgraph_msgs/msg/Clock",
    ):
        text = full_definition(name)
        top, deps = parse_full_definition(text)
        assert top and all(body for body in deps.values())


def test_joint_state_bytes_are_exact_for_every_shape() -> None:
    """rmw's serialize leaves uninitialised bytes after a JointState; the package's serialiser
    (mcap_ros2's encoder) gives exactly the message, which rosbags' strict reader consumes
    byte for byte, for every shape, and the values survive."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    msgdef = store.get_msgdef("sensor_msgs/msg/JointState")
    shapes = [
        (["drum"], 0, 1),
        (["drum"], 1, 1),
        (["drum", "pulley_6"], 2, 2),
        ([f"pulley_{i}" for i in range(12)], 12, 12),
        (["a", "bb", "ccc"], 3, 0),
    ]
    for extra in range(2):
        for names, n_pos, n_vel in shapes:
            msg = JointState(
                name=names, position=[0.5 + extra] * n_pos, velocity=[-1.5] * n_vel, effort=[]
            )
            msg.header.frame_id = "f" * (len(names) + extra * 3)
            data = serialize(msg)
            _, end = msgdef.deserialize_cdr_le(memoryview(data)[4:], 0, msgdef.cls, store)
            assert end + 4 == len(data)
            decoded = store.deserialize_cdr(data, "sensor_msgs/msg/JointState")
            assert list(decoded.name) == names
            assert decoded.header.frame_id == msg.header.frame_id
            assert list(decoded.position) == list(msg.position)
            assert list(decoded.velocity) == list(msg.velocity)
