"""Loading through the chunk index (the same arrays as record by record), the DataFrames by
state field and by topic with their units, and the Parquet round trip."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from crane_dynamics.recording.reader import iter_messages, load_run
from crane_dynamics.recording.tables import FIELD_UNITS, read_parquet

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def slew(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from crane_dynamics.cli import main

    out = tmp_path_factory.mktemp("tables") / "slew.mcap"
    scenario = REPO / "config" / "scenarios" / "slew.yaml"
    assert main(["simulate", str(scenario), "--quiet", "--csv", "", "--out", str(out)]) == 0
    return out


def assert_same_run(a, b) -> None:
    assert np.array_equal(a.stamp_ns, b.stamp_ns)
    assert np.array_equal(a.matrix, b.matrix, equal_nan=True)
    assert a.inputs.keys() == b.inputs.keys()
    for key in a.inputs:
        assert np.array_equal(a.inputs[key][0], b.inputs[key][0]), key
        assert np.array_equal(a.inputs[key][1], b.inputs[key][1], equal_nan=True), key
    assert a.events == b.events


@pytest.mark.parametrize("which", ["slew", "reference"])
def test_indexed_loading_gives_the_record_by_record_arrays(slew: Path, which: str) -> None:
    path = slew if which == "slew" else REPO / "test" / "data" / "reference_run.mcap"
    indexed, streamed = load_run(path), load_run(path, indexed=False)
    assert len(indexed) > 10
    assert_same_run(indexed, streamed)
    assert_same_run(load_run(path, inputs=False), load_run(path, inputs=False, indexed=False))


def test_a_channel_of_two_shapes_is_decoded_group_by_group(tmp_path: Path, example_crane) -> None:
    """Applied hook heights with and without a hoist speed: two message lengths."""
    import crane_dynamics as cd
    from crane_dynamics.drive import DriveInput
    from crane_dynamics.recording.recorder import RunRecorder

    sim = cd.Simulator(example_crane)
    path = tmp_path / "two.mcap"
    with RunRecorder(path, example_crane, "{}", {}, drive="hook_height", dt=0.05) as rec:
        state = sim.reset(at_equilibrium=True)
        rec.record_reset(0)
        rec.record_state(state)
        z = float(state.hook_position[2])
        for k in range(20):
            rate = None if k % 3 else 0.1
            stamp = rec.stamp_ns(k * 0.05)
            rec.record_applied(stamp, DriveInput("hook_height", z + 0.005 * (k + 1), rate))
            state = sim.step_hoist(z + 0.005 * (k + 1), 0.05)
            rec.record_state(state)
    indexed, streamed = load_run(path), load_run(path, indexed=False)
    assert_same_run(indexed, streamed)
    frame = indexed.topic_dataframe("~/applied_hook_height")
    assert len(frame) == 20
    speeds = frame["velocity.hoist"].to_numpy()
    assert np.isnan(speeds[1::3]).all() and (speeds[::3] == 0.1).all()
    assert frame.attrs["units"]["position.hoist"] == "m"


def test_state_dataframe_round_trips_every_field_with_units(slew: Path, tmp_path: Path) -> None:
    run = load_run(slew)
    frame = run.dataframe()
    units = frame.attrs["units"]
    assert set(units) == set(frame.columns)
    assert units["span_tensions.left-1"] == "N" and units["hook_velocity.z"] == "m/s"
    assert units["pulley_speeds.6"] == "rad/s" and units["span_starts.5-6.x"] == "m"
    assert units["time"] == "s" and units["stamp_ns"] == "ns"
    assert list(frame["time"]) == list(run.time)
    for name, values in run.fields.items():
        columns = [c for c in frame.columns if c == name or c.startswith(name + ".")]
        assert all(units[c] == FIELD_UNITS[name] for c in columns), name
        back = frame[columns].to_numpy().reshape(values.shape)
        assert np.array_equal(back, np.asarray(values, dtype=float), equal_nan=True), name
    parquet = run.to_parquet(tmp_path / "states.parquet")
    again = read_parquet(parquet)
    assert again.equals(frame)
    assert again.attrs["units"] == units
    assert again.attrs["run"]["span_names"] == list(run.span_names)


def test_topic_dataframes_are_the_messages(slew: Path, tmp_path: Path) -> None:
    run = load_run(slew)
    store = get_typestore(Stores.ROS2_JAZZY)
    for topic, check in (
        ("hook_pose", lambda m: [m.pose.position.x, m.pose.orientation.w]),
        ("joint_states", lambda m: [m.position[0], m.velocity[-1]]),
        ("rope_tensions", lambda m: [m.data[0], m.data[-1]]),
        ("/tf", lambda m: [m.transforms[2].transform.translation.z]),
    ):
        frame = run.topic_dataframe(topic)
        name = topic if topic.startswith("/") else "/" + topic
        decoded = [
            (msg.log_time_ns, check(store.deserialize_cdr(msg.data, msg.type_name)))
            for msg in iter_messages(slew, [name])
        ]
        assert [t for t, _ in decoded] == frame["stamp_ns"].tolist()
        picked = {
            "hook_pose": ["pose.position.x", "pose.orientation.w"],
            "joint_states": ["position.drum", f"velocity.pulley_{run.pulley_ids[-1]}"],
            "rope_tensions": [f"data.{run.span_names[0]}", f"data.{run.span_names[-1]}"],
            "/tf": ["transforms.2.translation.z"],
        }[topic]
        assert frame[picked].to_numpy().tolist() == [v for _, v in decoded], topic
    pose = run.topic_dataframe("hook_pose")
    assert pose.attrs["units"]["pose.position.x"] == "m"
    assert np.array_equal(
        pose[["pose.position.x", "pose.position.y", "pose.position.z"]].to_numpy(),
        run.hook_position,
    )
    tensions = run.topic_dataframe("rope_tensions")
    assert tensions.attrs["units"][f"data.{run.span_names[0]}"] == "N"
    again = read_parquet(run.to_parquet(tmp_path / "pose.parquet", "hook_pose"))
    assert again.equals(pose)


def test_the_docs_notebook_example_runs(slew: Path, tmp_path: Path, monkeypatch) -> None:
    """docs/recording.md's notebook example, as written, on a fresh recording."""
    import matplotlib

    matplotlib.use("Agg")
    text = (REPO / "docs" / "recording.md").read_text()
    block = text.split("In a notebook, the swing of a recorded lift:", 1)[1]
    code = block.split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "run.mcap").symlink_to(slew)
    exec(compile(code, "docs/recording.md", "exec"), {})  # the docs' own code
    assert (tmp_path / "lift.parquet").stat().st_size > 0
