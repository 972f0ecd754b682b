"""`crane-dynamics repair`: a node recording cut by SIGKILL becomes a complete MCAP file (summary,
chunk and message indexes, statistics, footer, rosbag2 metadata) that the mcap library's
indexed reader, rosbags and mcap_ros2 read in full, holding every message of the cut file."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Footer
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from node_helpers import node_command, unique_namespace

from crane_dynamics.cli import main
from crane_dynamics.errors import RecordingError
from crane_dynamics.recording.reader import load_run, scan_file, scan_messages
from crane_dynamics.recording.repair import default_output, repair

pytestmark = [pytest.mark.ros, pytest.mark.slow]

DEADLINE_S = 60.0
STATES_BEFORE_KILL = 150  # 3 s of simulated time at 50 Hz: at least two closed chunks


@pytest.fixture(scope="module")
def killed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A crane_node recording, the node killed with SIGKILL while recording."""
    out = tmp_path_factory.mktemp("repair") / "killed.mcap"
    env = dict(os.environ)
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    namespace = unique_namespace()
    process = subprocess.Popen(
        [*node_command(), "--ros-args", "-p", f"record_path:={out}", "-r", f"__ns:={namespace}"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    state_topic = f"{namespace}/crane_node/crane_state"
    deadline = time.monotonic() + DEADLINE_S
    states = 0
    try:
        while time.monotonic() < deadline and process.poll() is None:
            if out.exists():
                try:
                    scan = scan_file(out)
                except RecordingError:
                    # Just created: the header is not written yet.
                    time.sleep(0.2)
                    continue
                stats = scan.topics.get(state_topic)
                states = stats.count if stats is not None else 0
                if states >= STATES_BEFORE_KILL:
                    break
            time.sleep(0.2)
        assert states >= STATES_BEFORE_KILL, (states, process.poll())
    finally:
        process.send_signal(signal.SIGKILL)
        _, err = process.communicate(timeout=DEADLINE_S)
    assert process.returncode == -signal.SIGKILL, err
    assert not scan_file(out).complete
    return out


def _cut_file_messages(path: Path) -> list[tuple[str, int, bytes]]:
    return [(m.topic, m.log_time_ns, m.data) for m in scan_messages(path)]


def _check_complete(
    repaired: Path, expected: list[tuple[str, int, bytes]], channels: set[str]
) -> None:
    # The specification's parts: footer last, summary with statistics, chunk indexes with
    # message indexes, schemas and channels repeated, attachment and metadata indexes.
    records = list(StreamReader(str(repaired), validate_crcs=True).records)
    assert isinstance(records[-1], Footer) and records[-1].summary_start > 0
    with open(repaired, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == len(expected)
        assert summary.statistics.chunk_count == len(summary.chunk_indexes) >= 1
        assert all(index.message_index_offsets for index in summary.chunk_indexes)
        assert summary.attachment_indexes and summary.metadata_indexes
        # Every channel, also those without messages (no command was sent).
        assert {c.topic for c in summary.channels.values()} == set(channels)
        # The indexed reader gives every message, in log-time order.
        indexed = [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages()]
    assert sorted(indexed, key=lambda m: m[1]) == indexed
    assert sorted(indexed) == sorted(expected)
    # mcap_ros2 decodes every message.
    with open(repaired, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = sum(1 for _ in reader.iter_decoded_messages())
    assert decoded == len(expected)
    # rosbags opens it (it needs the summary) and deserialises every message.
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([repaired], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as bag:
        count = 0
        for connection, _, raw in bag.messages():
            bag.deserialize(raw, connection.msgtype)
            count += 1
    assert count == len(expected)
    # The rosbag2 metadata is there once and counts what the file holds.
    with open(repaired, "rb") as f:
        rosbag2 = [m for m in make_reader(f).iter_metadata() if m.name == "rosbag2"]
    assert len(rosbag2) == 1
    bag_info = yaml.safe_load(rosbag2[0].metadata["serialized_metadata"])
    assert bag_info["version"] == 9 and bag_info["message_count"] == len(expected)
    per_topic = {
        e["topic_metadata"]["name"]: e["message_count"]
        for e in bag_info["topics_with_message_count"]
    }
    expected_counts: dict[str, int] = {}
    for topic, _, _ in expected:
        expected_counts[topic] = expected_counts.get(topic, 0) + 1
    assert {k: v for k, v in per_topic.items() if v} == expected_counts
    assert bag_info["files"][0]["path"] == repaired.name


def test_killed_node_recording_repairs_into_a_complete_file(
    killed: Path, tmp_path: Path, capsys
) -> None:
    expected = _cut_file_messages(killed)
    assert len(expected) > 500
    before = killed.read_bytes()
    out = tmp_path / "repaired.mcap"
    assert main(["repair", str(killed), str(out)]) == 0
    assert f"repaired {killed} -> {out}" in capsys.readouterr().out
    assert killed.read_bytes() == before  # the input is untouched
    _check_complete(out, expected, set(scan_file(killed).topics))
    # The package's own reader gets the same run from both.
    assert len(load_run(out)) == len(load_run(killed)) >= STATES_BEFORE_KILL


def test_a_partial_last_record_is_dropped(killed: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.mcap"
    data = killed.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])  # into a chunk (they are most of it)
    expected = _cut_file_messages(cut)
    assert 0 < len(expected) < len(_cut_file_messages(killed))
    report = repair(cut)
    assert report.output == default_output(cut) == tmp_path / "cut.repaired.mcap"
    assert report.lost_tail is not None and report.messages == len(expected)
    _check_complete(report.output, expected, set(scan_file(cut).topics))


def test_complete_file_is_left_alone_and_outputs_are_not_overwritten(
    killed: Path, tmp_path: Path, capsys
) -> None:
    source = tmp_path / "run.mcap"
    shutil.copyfile(killed, source)
    first = repair(source)
    assert first.output is not None and first.output.is_file()
    again = repair(first.output)
    assert again.already_complete and again.output is None
    # An existing output is refused with one line, exit 2; so is repairing onto the input.
    assert main(["repair", str(source)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "exists" in err
    assert main(["repair", str(source), str(source)]) == 2
    assert "is the file to repair" in capsys.readouterr().err
    assert main(["repair", str(source), str(tmp_path / "no" / "such" / "dir.mcap")]) == 2
    assert "dir.mcap: cannot be written" in capsys.readouterr().err
    assert main(["repair", str(tmp_path)]) == 2
    assert "is not a file" in capsys.readouterr().err
    not_mcap = tmp_path / "notes.mcap"
    not_mcap.write_text("hello")
    assert main(["repair", str(not_mcap)]) == 2
    assert "is not an MCAP file" in capsys.readouterr().err


def test_messages_out_of_order_come_out_sorted(tmp_path: Path) -> None:
    from crane_dynamics.recording.writer import McapRos2Writer

    source = tmp_path / "unordered.mcap"
    writer = McapRos2Writer(source)
    writer.add_topic("/a", "std_msgs/msg/String", definition="string data\n")
    times = [0, 30, 10, 20, 50, 40, 45, 60]  # ns, as an unordered recorder wrote them
    for t in times:
        writer.write("/a", bytes([t]), t)
    writer.flush()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(source.read_bytes())  # no summary yet: a cut file
    writer.finish()
    report = repair(cut)
    assert report.messages == len(times)
    with open(report.output, "rb") as f:
        stored = [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    assert stored == sorted(times)
