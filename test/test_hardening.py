"""Every bad input refused in one line, nothing lost: one test per kind of bad input.

The command runs in-process (``crane_dynamics.cli.main``): an exception escaping it would be a
traceback for the user, and fails the test.
"""

from __future__ import annotations

import errno
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import REPO

import crane_dynamics as cd
from crane_dynamics.cli import main
from crane_dynamics.errors import ConfigError, RecordingError
from crane_dynamics.recording.reader import load_run, scan_file

pytestmark = pytest.mark.slow

CRANE = REPO / "config" / "polar_crane.yaml"
SHORT = {
    "name": "short",
    "crane": str(CRANE),
    "start": {"at_equilibrium": True},
    "step": 0.05,
    "output_period": 0.1,
    "drive": {
        "mode": "drum_speed",
        "profile": "trapezoid",
        "peak": 0.9,
        "ramp": 1.0,
        "distance": 2.7,
        "settle": 0.5,
    },
}


def _scenario(tmp_path: Path, **changes: object) -> Path:
    data = yaml.safe_load(yaml.safe_dump(SHORT))
    for key, value in changes.items():
        target = data
        *parents, last = key.split(".")
        for parent in parents:
            target = target[parent]
        target[last] = value
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _one_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.startswith("crane-dynamics:")]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture
def crane_copy(tmp_path: Path) -> Path:
    path = tmp_path / "crane.yaml"
    shutil.copy(CRANE, path)
    return path


@pytest.mark.parametrize(
    "edit, expected",
    [
        (lambda text: text + "\n# caf\xe9\n", "not UTF-8"),
        (lambda text: text.replace("gravity: 9.80665", "gravity: " + "9" * 400), "too large"),
        (lambda text: text + "\nx: " + "[" * 200 + "]" * 200 + "\n", "deeper than"),
        (lambda text: "a: &a [1, 2]\nb: [*a, *a]\n" + text, "aliases"),
        (lambda text: text + "\nefficiency: 0.5\n", "duplicate key 'efficiency'"),
    ],
)
def test_crane_file_mistakes_are_one_line(
    tmp_path: Path, crane_copy: Path, capsys, edit, expected: str
) -> None:
    text = crane_copy.read_text(encoding="utf-8")
    data = edit(text)
    crane_copy.write_bytes(data.encode("latin-1") if "\xe9" in data else data.encode())
    code, _, err = _run(
        capsys, "simulate", _scenario(tmp_path), "--config", crane_copy, "--csv", "", "--quiet"
    )
    assert code == 2
    line = _one_line(err)
    assert expected in line and str(crane_copy) in line


def test_an_alias_bomb_is_refused_at_once(tmp_path: Path) -> None:
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, "
        f"*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}]\n"
        for i in range(9)
    )
    path = tmp_path / "bomb.yaml"
    path.write_text(bomb)
    started = time.monotonic()
    with pytest.raises(ConfigError, match="aliases"):
        cd.load_crane(path)
    assert time.monotonic() - started < 5.0  # a bound on a hang, not a speed figure


def test_derived_efficiency_is_checked_like_a_given_one(tmp_path: Path) -> None:
    raw = yaml.safe_load(CRANE.read_text())
    raw["efficiency"] = {"bearing_friction": 1e300, "rope_stiffness": 1e300}
    path = tmp_path / "eff.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match="bearing_friction"):
        cd.load_crane(path)


@pytest.mark.parametrize(
    "change, field",
    [
        ({"drive.settle": -5.0}, "drive.settle"),
        ({"step": 10.0}, "step"),
        ({"step": 1e-9}, "step"),
        ({"drive.ramp": 1e12}, "drive.ramp"),
        ({"drive.distance": 1e9}, "drive.distance"),
        ({"name": "../../escape"}, "name"),
        ({"drive.mode": "warp"}, "drive.mode"),
        ({"start.hook_position": [0, 0, 1e300]}, "start.hook_position[2]"),
    ],
)
def test_scenario_mistakes_are_one_line(tmp_path: Path, capsys, change, field: str) -> None:
    code, _, err = _run(capsys, "simulate", _scenario(tmp_path, **change), "--csv", "", "--quiet")
    assert code == 2
    assert f"{field} = " in _one_line(err)


def test_an_unreachable_start_exits_3_with_the_fault(tmp_path: Path, capsys) -> None:
    scenario = _scenario(tmp_path, **{"start": {"hook_position": [0, 0, 5]}})
    code, out, err = _run(capsys, "simulate", scenario, "--csv", tmp_path / "t.csv", "--quiet")
    assert code == 3
    assert "at the start" in _one_line(err)


@pytest.mark.parametrize("option", ["--csv", "--out"])
def test_outputs_never_overwrite_an_input(
    tmp_path: Path, crane_copy: Path, capsys, option: str
) -> None:
    scenario = _scenario(tmp_path, crane=str(crane_copy))
    before = {p: p.read_bytes() for p in (scenario, crane_copy)}
    for target in (scenario, crane_copy):
        args = ["simulate", scenario, "--quiet", "--csv", "", option, target]
        if option == "--csv":
            args = ["simulate", scenario, "--quiet", option, target]
        code, _, err = _run(capsys, *args)
        assert code == 2 and "input of this run" in _one_line(err)
    assert {p: p.read_bytes() for p in before} == before


def test_output_paths_that_cannot_be_files_are_one_line(tmp_path: Path, capsys) -> None:
    scenario = _scenario(tmp_path)
    (tmp_path / "plain").write_text("x")
    for target, reason in (
        (tmp_path, "is a directory"),
        (tmp_path / "plain" / "t.csv", "which is a file"),
    ):
        code, _, err = _run(capsys, "simulate", scenario, "--quiet", "--csv", target)
        assert code == 2 and reason in _one_line(err)


def test_full_disk_ends_the_recording_but_not_the_run(tmp_path: Path, capsys, monkeypatch) -> None:
    """The MCAP's disk fills after some writes: the recording stops with a line, the CSV is
    complete, the exit code is 4, and no half-written file is left under the target name."""
    from mcap.writer import Writer

    original = Writer.add_message
    calls = {"n": 0}

    def filling(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 40:
            raise OSError(errno.ENOSPC, "No space left on device")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Writer, "add_message", filling)
    csv_path, out = tmp_path / "t.csv", tmp_path / "run.mcap"
    code, outtext, err = _run(
        capsys, "simulate", _scenario(tmp_path), "--quiet", "--csv", csv_path, "--out", out
    )
    assert code == 4
    assert "No space left" in err and "recording failed" in _one_line(err)
    assert "lift:" in outtext  # the summary of the whole run
    rows = csv_path.read_text().splitlines()
    assert len(rows) == 1 + 1 + int(round((2 * 1.0 + 2.0 + 0.5) / 0.1))
    assert not out.exists() and not list(tmp_path.glob(".run.mcap.*"))


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("rec")
    scenario = base / "s.yaml"
    data = dict(SHORT, drive=dict(SHORT["drive"], settle=3.0))
    scenario.write_text(yaml.safe_dump(data))
    assert (
        main(["simulate", str(scenario), "--quiet", "--csv", "", "--out", str(base / "run.mcap")])
        == 0
    )
    return base / "run.mcap"


def test_simulate_out_names_its_final_file_in_the_bag_metadata(recording: Path) -> None:
    """Written under a temporary name, renamed when finished: the rosbag2 metadata names the
    final file, and no temporary file is left."""
    scan = scan_file(recording)
    bag = yaml.safe_load(scan.last_metadata("rosbag2")["serialized_metadata"])
    assert bag["relative_file_paths"] == [recording.name]
    assert not list(recording.parent.glob(f".{recording.name}.*"))


def test_simulate_out_closes_chunks_by_simulated_time(recording: Path, tmp_path: Path) -> None:
    """6.5 s simulated in well under a second of wall time: still about one chunk per
    simulated second, so a file cut at a third of its length keeps states."""
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    with open(recording, "rb") as handle:
        chunks = sum(isinstance(r, Chunk) for r in StreamReader(handle, emit_chunks=True).records)
    assert chunks >= 6
    cut = tmp_path / "cut.mcap"
    data = recording.read_bytes()
    cut.write_bytes(data[: len(data) // 3])
    run = load_run(cut)
    assert not run.complete and len(run) >= 10


def _edit_metadata(source: Path, target: Path, key: str, value: str) -> None:
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(source, "rb") as handle, open(target, "wb") as out:
        reader = make_reader(handle)
        summary = reader.get_summary()
        writer = Writer(out)
        writer.start(profile="ros2", library="edit")
        schemas = {}
        for sid, schema in summary.schemas.items():
            schemas[sid] = writer.register_schema(schema.name, schema.encoding, schema.data)
        channels = {}
        for cid, channel in summary.channels.items():
            channels[cid] = writer.register_channel(
                channel.topic,
                channel.message_encoding,
                schemas[channel.schema_id],
                channel.metadata,
            )
        for record in reader.iter_metadata():
            metadata = dict(record.metadata)
            if record.name == "crane_dynamics" and key in metadata:
                metadata[key] = value
            writer.add_metadata(record.name, metadata)
        for _, channel, message in reader.iter_messages(log_time_order=False):
            writer.add_message(
                channels[channel.id], message.log_time, message.data, message.publish_time
            )
        writer.finish()


@pytest.mark.parametrize(
    "key, value",
    [
        ("crane_config", "name: x\ngravity: [oops\n"),
        ("crane_config", "name: x\n"),
        ("topics", "- not a mapping\n"),
        ("state_layout", "[[t, [1000000]]]"),
        ("dt", "fast"),
        ("simulator", "{drum_max_speed: -3}"),
    ],
)
def test_edited_metadata_gives_one_line_in_every_tool(
    recording: Path, tmp_path: Path, capsys, key: str, value: str
) -> None:
    edited = tmp_path / "edited.mcap"
    _edit_metadata(recording, edited, key, value)
    tools = [["resimulate", edited, "--quiet"]]
    if key != "simulator":  # only re-simulation sets a simulator up
        tools.append(["analyze", edited, "--out", tmp_path / "out", "--quiet"])
    for argv in tools:
        code, _, err = _run(capsys, *argv)
        assert code == 2, err
        assert str(edited) in _one_line(err)


@pytest.mark.parametrize("damage", ["short", "garbage", "foreign", "empty"])
def test_damaged_or_foreign_files_are_one_line(
    recording: Path, tmp_path: Path, capsys, damage: str
) -> None:
    path = tmp_path / "bad.mcap"
    data = recording.read_bytes()
    if damage == "short":
        path.write_bytes(data[:200])
    elif damage == "garbage":
        path.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 8)
    elif damage == "foreign":
        from mcap.writer import Writer

        with open(path, "wb") as handle:
            writer = Writer(handle)
            writer.start(profile="", library="other")
            writer.finish()
    else:
        path.write_bytes(b"")
    with pytest.raises(RecordingError):
        load_run(path)
    for argv in (
        ["resimulate", path, "--quiet"],
        ["analyze", path, "--out", tmp_path / "o"],
        ["replay", path],
    ):
        code, _, err = _run(capsys, *argv)
        assert code == 2, err
        assert str(path) in _one_line(err)


def test_replay_rate_zero_is_refused_by_the_parser(recording: Path, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["replay", str(recording), "--rate", "0"])
    assert exit_info.value.code == 2
    assert "must be a finite number > 0" in capsys.readouterr().err


def test_a_cut_file_points_to_repair(recording: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(recording.read_bytes()[:900])
    scan = scan_file(cut)
    assert not scan.complete
    with pytest.raises(RecordingError, match=f"crane-dynamics repair {cut}"):
        load_run(cut)


def test_run_crane_has_the_runs_load_mass(recording: Path, tmp_path: Path) -> None:
    edited = tmp_path / "heavier.mcap"
    _edit_metadata(recording, edited, "load_mass", "55000.0")
    run = load_run(edited)
    assert run.crane().load.mass == 55000.0
    assert np.isfinite(run.hook_position).all()
