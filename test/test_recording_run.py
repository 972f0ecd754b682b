"""RunRecorder with the real model: load_run arrays, embedded config, exact re-simulation."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from recording_helpers import CONFIG, DT, EVERY, STEPS, record_drum_run

import crane_dynamics as cd
from crane_dynamics.recording.reader import load_run, scan_file
from crane_dynamics.recording.recorder import RunRecorder
from crane_dynamics.recording.resimulate import resimulate

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[cd.CraneState]]:
    crane = cd.load_crane(CONFIG)
    path = tmp_path_factory.mktemp("run") / "run.mcap"
    return path, record_drum_run(path, crane)


def test_load_run_arrays_equal_the_states(recorded: tuple[Path, list[cd.CraneState]]) -> None:
    path, states = recorded
    run = load_run(path)
    assert run.complete and len(run) == len(states) == STEPS // EVERY + 1
    np.testing.assert_array_equal(run.t, [s.t for s in states])
    np.testing.assert_array_equal(run.hook_position, np.array([s.hook_position for s in states]))
    np.testing.assert_array_equal(
        run.static_position, np.array([s.static_position for s in states])
    )
    np.testing.assert_array_equal(run.span_tensions, np.array([s.span_tensions for s in states]))
    np.testing.assert_array_equal(run.pulley_speeds, np.array([s.pulley_speeds for s in states]))
    np.testing.assert_array_equal(run.drum_angle, [s.drum_angle for s in states])
    assert run.span_names == cd.load_crane(CONFIG).span_names
    np.testing.assert_array_equal(run.tension("left-1"), run.span_tensions[:, 0])
    np.testing.assert_array_equal(run.pulley("6"), run.pulley_speeds[:, 5])
    rebuilt = run.state(3)
    for name, value in states[3].as_dict().items():
        np.testing.assert_array_equal(getattr(rebuilt, name), value)
    # stamps: integer nanoseconds of the simulation time
    assert run.stamp_ns.dtype == np.int64
    np.testing.assert_array_equal(run.stamp_ns, [round(s.t * 1e9) for s in states])
    stamps, values = run.inputs["applied"]
    assert len(values) == STEPS and values[0] == 0.6 and values[-1] == -0.3
    assert len(run.inputs["command"][1]) == STEPS // 10
    assert run.events[0][1] == {"event": "reset", "hook_position": None, "at_equilibrium": True}


def test_embedded_config_parameters_and_version(recorded: tuple[Path, list]) -> None:
    path, _ = recorded
    run = load_run(path)
    assert run.crane_config == CONFIG.read_text()
    assert run.scan.attachments["crane.yaml"].data.decode() == CONFIG.read_text()
    assert yaml.safe_load(run.scan.attachments["run_info.yaml"].data) == {
        "source": "test",
        "steps": STEPS,
    }
    assert run.run_info == {"source": "test", "steps": STEPS}
    assert run.package_version == cd.__version__
    assert run.crane() == cd.load_crane(CONFIG)
    assert run.dt == DT and run.drive == "drum_speed"


def test_every_node_topic_is_recorded_and_decodes_with_rosbags(recorded: tuple[Path, list]) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    path, states = recorded
    counts = {k: v.count for k, v in scan_file(path).topics.items()}
    n = len(states)
    assert counts["/hook_pose"] == counts["/hook_twist"] == counts["/joint_states"] == n
    assert counts["/rope_tensions"] == counts["/static_pose"] == n
    assert counts["/crane_node/applied_drum_speed"] == STEPS
    assert counts["/crane_node/crane_state"] == n
    assert 1 <= counts["/markers"] < n  # markers at 10 Hz
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([path], default_typestore=store) as reader:
        decoded = {c.topic: 0 for c in reader.connections}
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            decoded[conn.topic] += 1
            if conn.topic == "/joint_states" and decoded[conn.topic] == n:
                assert msg.name[0] == "drum"
                assert msg.position[0] == states[-1].drum_angle
            if conn.topic == "/hook_pose" and decoded[conn.topic] == n:
                assert msg.pose.position.z == states[-1].hook_position[2]
    assert {k: v for k, v in decoded.items() if v} == {k: v for k, v in counts.items() if v}


def test_resimulate_reproduces_exactly(recorded: tuple[Path, list]) -> None:
    path, states = recorded
    result = resimulate(path)
    assert result.steps == STEPS and result.states_compared == len(states)
    assert result.max_difference == 0.0 and result.identical, result.report()
    assert result.same_model_code is True


def test_resimulate_detects_a_different_model(recorded: tuple[Path, list]) -> None:
    """The comparison can fail: a model with a lossless rope does not reproduce the run."""
    import dataclasses

    path, _ = recorded

    def lossless(crane: cd.Crane, **kwargs: object) -> cd.Simulator:
        return cd.Simulator(dataclasses.replace(crane, efficiency=1.0), **kwargs)

    result = resimulate(path, simulator_factory=lossless)
    assert result.max_difference > 1.0  # tensions differ by ~1 % of ~85 kN
    assert not result.identical


def test_full_disk_raises_once_then_recorder_is_inert(tmp_path: Path) -> None:
    from crane_dynamics.recording.errors import RecordingError

    crane = cd.load_crane(CONFIG)
    with pytest.raises(RecordingError) as info:
        RunRecorder(tmp_path / "missing" / "run.mcap", crane, CONFIG.read_text(), {})
    assert "missing" in str(info.value)
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    with pytest.raises(RecordingError) as info:
        RunRecorder("/dev/full", crane, CONFIG.read_text(), {})
    assert "/dev/full" in str(info.value)


def test_background_recorder_writes_the_same_run(tmp_path: Path) -> None:
    """The node's mode: record_* only queue; the file equals a synchronous recording."""
    crane = cd.load_crane(CONFIG)
    sim = cd.Simulator(crane)
    path = tmp_path / "bg.mcap"
    states = []
    with RunRecorder(path, crane, CONFIG.read_text(), {}, dt=DT, background=True) as rec:
        state = sim.reset()
        rec.record_reset(0)
        rec.record_state(state)
        states.append(state)
        for k in range(40):
            rec.record_applied(rec.stamp_ns(k * DT), 0.5)
            state = sim.step(0.5, DT)
            rec.record_state(state)
            states.append(state)
    assert rec.dropped == 0 and rec.error is None
    run = load_run(path)
    np.testing.assert_array_equal(run.hook_position, [s.hook_position for s in states])
    assert resimulate(path).max_difference == 0.0


def test_background_queue_is_bounded_and_counts_what_it_drops(tmp_path: Path, monkeypatch) -> None:
    """A writer that cannot keep up (held here on its first action): the queue takes
    ``max_queue`` actions and drops and counts the rest; what it took is written."""
    import threading

    crane = cd.load_crane(CONFIG)
    sim = cd.Simulator(crane)
    held, running = threading.Event(), threading.Event()
    path = tmp_path / "bounded.mcap"
    rec = RunRecorder(path, crane, CONFIG.read_text(), {}, dt=DT, background=True, max_queue=3)
    run_action = rec._run_action

    def slow(action):
        running.set()
        held.wait(10.0)
        run_action(action)

    monkeypatch.setattr(rec, "_run_action", slow)
    states = [sim.reset()]
    rec.record_state(states[0])
    assert running.wait(10.0), "the writer did not start"
    for _ in range(5):
        states.append(sim.step(0.5, DT))
        rec.record_state(states[-1])
    assert rec.dropped == 2
    held.set()
    rec.finish()
    assert rec.error is None
    run = load_run(path)
    np.testing.assert_array_equal(run.hook_position, [s.hook_position for s in states[:4]])


def test_background_failure_is_reported_once(tmp_path: Path, monkeypatch) -> None:
    from crane_dynamics.recording.errors import RecordingError
    from crane_dynamics.recording.writer import McapRos2Writer

    crane = cd.load_crane(CONFIG)
    rec = RunRecorder(tmp_path / "fail.mcap", crane, CONFIG.read_text(), {}, dt=DT, background=True)

    def full_disk(self, *args, **kwargs):
        raise RecordingError(self.path, "write failed (No space left on device)")

    monkeypatch.setattr(McapRos2Writer, "write", full_disk)
    monkeypatch.setattr(McapRos2Writer, "write_many", full_disk)
    state = cd.Simulator(crane).reset()
    rec.record_state(state)  # queued; the writer thread hits the error
    deadline = time.monotonic() + 10.0
    while rec.error is None and time.monotonic() < deadline:
        rec._thread.join(0.01)
    assert isinstance(rec.error, RecordingError) and "No space left" in str(rec.error)
    with pytest.raises(RecordingError, match="fail.mcap"):
        rec.record_state(state)  # the owner learns it once...
    rec.record_state(state)  # ...and then recording is a no-op
    rec.finish()
    rec.finish()
    assert rec.finished  # the file was released


@pytest.mark.parametrize("fraction", [0.1, 0.5, 0.9])
def test_a_file_cut_short_still_loads_and_resimulates(tmp_path: Path, fraction: float) -> None:
    """A file cut at an arbitrary byte (as by a crash or a full disk) has no summary: its
    complete chunks still load, in order, and re-simulate exactly."""
    crane = cd.load_crane(CONFIG)
    sim = cd.Simulator(crane)
    path = tmp_path / "many_chunks.mcap"
    states = []
    # A tiny chunk interval closes a chunk at almost every write: many chunks to cut between.
    with RunRecorder(path, crane, CONFIG.read_text(), {}, dt=DT, max_chunk_interval=1e-6) as rec:
        state = sim.reset()
        rec.record_reset(0)
        rec.record_state(state)
        states.append(state)
        for k in range(30):
            rec.record_applied(rec.stamp_ns(k * DT), 0.5)
            state = sim.step(0.5, DT)
            rec.record_state(state)
            states.append(state)
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        first_chunk = min(c.chunk_start_offset for c in reader.get_summary().chunk_indexes)
        data_end = max(
            c.chunk_start_offset + c.chunk_length for c in reader.get_summary().chunk_indexes
        )
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    # Cut inside the chunks: at a fraction of the way from the first to the end of the last.
    cut.write_bytes(data[: first_chunk + int((data_end - first_chunk) * fraction)])
    scan = scan_file(cut)
    assert not scan.complete and scan.truncated
    run = load_run(cut)
    assert 0 < len(run) < len(states)
    np.testing.assert_array_equal(run.hook_position, [s.hook_position for s in states[: len(run)]])
    result = resimulate(cut)
    assert not result.complete_file and result.states_compared == len(run)
    assert result.max_difference == 0.0, result.report()
