"""The committed reference file (test/data/reference_run.mcap) reads with exact counts.

It was written by test/data/make_reference_mcap.py: 0.4 s of the example crane at 50 Hz, drum
command 0.5 rad/s, one reset, diagnostics every 10 steps. The counts below are that script's
arithmetic: 1 + 20 states, 20 commands and applied steps, markers at 10 Hz (t = 0, 0.1, ...,
0.4: 5), 2 diagnostics, 1 event.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import missing
from mcap.reader import make_reader

from crane_dynamics.recording.reader import load_run, scan_file

pytestmark = pytest.mark.slow
# The reference file's chunks are zstd-compressed.
pytest.importorskip("zstandard", reason=missing("zstandard"))

REFERENCE = Path(__file__).resolve().parent / "data" / "reference_run.mcap"
COUNTS = {
    "/drum_speed_cmd": ("std_msgs/msg/Float64", 20),
    "/hook_pose": ("geometry_msgs/msg/PoseStamped", 21),
    "/hook_twist": ("geometry_msgs/msg/TwistStamped", 21),
    "/static_pose": ("geometry_msgs/msg/PoseStamped", 21),
    "/joint_states": ("sensor_msgs/msg/JointState", 21),
    "/rope_tensions": ("std_msgs/msg/Float64MultiArray", 21),
    "/markers": ("visualization_msgs/msg/MarkerArray", 5),
    "/crane_node/applied_drum_speed": ("sensor_msgs/msg/JointState", 20),
    "/crane_node/crane_state": ("std_msgs/msg/Float64MultiArray", 21),
    "/crane_node/events": ("std_msgs/msg/String", 1),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", 2),
}


def test_reference_counts_with_project_reader() -> None:
    scan = scan_file(REFERENCE)
    assert scan.complete and scan.truncated is None and scan.profile == "ros2"
    assert {k: (v.type_name, v.count) for k, v in scan.topics.items()} == COUNTS
    stats = scan.statistics
    assert stats is not None
    assert (
        stats.message_count,
        stats.schema_count,
        stats.channel_count,
        stats.attachment_count,
    ) == (174, 8, 11, 2)
    assert sorted(scan.attachments) == ["crane.yaml", "run_info.yaml"]
    assert yaml.safe_load(scan.attachments["run_info.yaml"].data) == {
        "purpose": "reference file",
        "steps": 20,
        "command": 0.5,
    }


def test_reference_counts_with_mcap_and_rosbags() -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with open(REFERENCE, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    by_id = {c.id: c.topic for c in summary.channels.values()}
    assert {by_id[i]: n for i, n in summary.statistics.channel_message_counts.items()} == {
        k: n for k, (_, n) in COUNTS.items()
    }
    with AnyReader([REFERENCE], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert reader.message_count == 174
        decoded = 0
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            decoded += 1
    assert decoded == 174


def test_reference_states() -> None:
    run = load_run(REFERENCE)
    assert len(run) == 21
    np.testing.assert_allclose(run.t, np.arange(21) * 0.02, atol=1e-12)
    # Reset at the config's start pose, at rest; the drum then follows 0.5 rad/s within its
    # 0.5 rad/s^2 acceleration limit: 0.2 rad/s after 0.4 s.
    np.testing.assert_array_equal(run.hook_position[0], [0.0, 0.0, -30.0])
    assert run.drum_speed[0] == 0.0
    assert run.drum_speed[-1] == np.float64(run.drum_speed[-1])
    np.testing.assert_allclose(run.drum_speed[-1], 0.2, rtol=1e-6)
    assert run.inputs["applied"][1].tolist() == [0.5] * 20
    assert run.span_names[0] == "left-1" and run.pulley_ids[5] == "6"
