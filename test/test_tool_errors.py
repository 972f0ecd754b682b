"""Bad input to the tools where a traceback or a hang could come: each is one line and an
exit code.

The commands run in-process (``crane_dynamics.cli.main``): an exception escaping would be a
traceback for the user and fails the test; a hang would time out.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import pytest
import yaml
from conftest import REPO, needs

from crane_dynamics.cli import main
from crane_dynamics.model import jit_cache

pytestmark = []

REFERENCE = REPO / "test" / "data" / "reference_run.mcap"
SCENARIO = {
    "name": "short",
    "crane": str(REPO / "config" / "polar_crane.yaml"),
    "start": {"at_equilibrium": True},
    "step": 0.05,
    "output_period": 0.1,
    "drive": {
        "mode": "drum_speed",
        "profile": "trapezoid",
        "peak": 0.9,
        "ramp": 0.2,
        "distance": 0.3,
        "settle": 0.1,
    },
}


def _run(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str]:
    """Exit code and the one ``crane-dynamics`` line of stderr (argparse's included)."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exit_info:  # argparse refuses an option with exit code 2
        code = int(exit_info.code or 0)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith("crane-dynamics")]
    assert len(lines) <= 1, err
    return code, lines[0] if lines else ""


def _swap_crane(source: Path, target: Path, crane_text: str) -> None:
    """A copy of the recording ``source`` whose embedded crane config is ``crane_text``."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with source.open("rb") as inp, target.open("wb") as out:
        reader = make_reader(inp)
        header = reader.get_header()
        writer = Writer(out)
        writer.start(profile=header.profile, library=header.library)
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(
                    schema.name, schema.encoding, schema.data
                )
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id], channel.metadata
                )
            writer.add_message(
                channels[channel.id],
                message.log_time,
                message.data,
                message.publish_time,
                message.sequence,
            )
        for metadata in reader.iter_metadata():
            data = dict(metadata.metadata)
            if "crane_config" in data:
                data["crane_config"] = crane_text
            writer.add_metadata(metadata.name, data)
        for attachment in reader.iter_attachments():
            writer.add_attachment(
                attachment.create_time,
                attachment.log_time,
                attachment.name,
                attachment.media_type,
                attachment.data,
            )
        writer.finish()


def test_simulate_out_makes_its_folder_as_csv_does(tmp_path: Path, capsys) -> None:
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(yaml.safe_dump(SCENARIO))
    out = tmp_path / "not" / "there" / "run.mcap"
    code, line = _run(capsys, "simulate", scenario, "--quiet", "--csv", "", "--out", out)
    assert (code, line) == (0, "")
    assert out.is_file() and not list(out.parent.glob("*.part"))


def test_simulate_out_under_a_file_names_the_option(tmp_path: Path, capsys) -> None:
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(yaml.safe_dump(SCENARIO))
    (tmp_path / "plain").write_text("x")
    out = tmp_path / "plain" / "sub" / "run.mcap"
    code, line = _run(capsys, "simulate", scenario, "--quiet", "--csv", "", "--out", out)
    assert code == 2
    assert (
        line
        == f"crane-dynamics: error: --out = '{out}': lies under {out.parent.parent}, which is a file"
    )


@needs("zstandard")  # the reference file is zstd-compressed
@pytest.mark.parametrize("command", ["analyze", "resimulate"])
def test_a_recording_whose_crane_does_not_match_its_messages(
    tmp_path: Path, capsys, command: str
) -> None:
    swapped = tmp_path / "swapped.mcap"
    _swap_crane(REFERENCE, swapped, (REPO / "config" / "single_drum_4fall.yaml").read_text())
    extra = ["--out", tmp_path / "analysis"] if command == "analyze" else []
    code, line = _run(capsys, command, swapped, "--quiet", *extra)
    assert code == 2
    assert line.startswith(
        f"crane-dynamics: error: {swapped}: embedded crane config does not match its "
        "messages: span_names = 'left-1,1-2,"
    )
    assert line.endswith("the crane has 'drum-1,1-2,2-3,3-dead_end'")


@pytest.mark.parametrize("name", ["bad-name", "1abc", "a b", ""])
def test_replay_node_name_is_checked_before_rclpy(capsys, name: str) -> None:
    code, line = _run(capsys, "replay", REFERENCE, "--node-name", name)
    assert code == 2
    assert line == (
        f"crane-dynamics replay: error: argument --node-name: {name!r}: a node name has only "
        "letters, digits and underscores, and does not start with a digit"
    )


def test_replay_rate_has_a_lower_bound(capsys) -> None:
    code, line = _run(capsys, "replay", REFERENCE, "--rate", "1e-9")
    assert code == 2
    assert line == "crane-dynamics replay: error: argument --rate: '1e-9': must be at least 0.001"


@pytest.fixture
def fifo(tmp_path: Path) -> Path:
    path = tmp_path / "pipe"
    os.mkfifo(path)
    return path


@pytest.mark.parametrize("option", ["scenario", "--config"])
def test_a_fifo_as_crane_or_scenario_is_refused_unread(
    tmp_path: Path, capsys, fifo: Path, option: str
) -> None:
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(yaml.safe_dump(SCENARIO))
    argv = [fifo] if option == "scenario" else [scenario, "--config", fifo]
    code, line = _run(capsys, "simulate", *argv, "--quiet", "--csv", "")
    assert code == 2
    assert line.startswith(f"crane-dynamics: error: {fifo}: ")
    assert line.endswith(f"'{fifo}': is a FIFO, not a regular file")


@pytest.mark.parametrize(
    "argv",
    [
        ["analyze", "{f}", "--out", "{t}/out"],
        ["resimulate", "{f}"],
        ["repair", "{f}"],
        ["replay", "{f}"],
    ],
)
def test_a_fifo_as_recording_is_refused_unread(tmp_path: Path, capsys, fifo: Path, argv) -> None:
    args = [a.format(f=fifo, t=tmp_path) for a in argv]
    code, line = _run(capsys, *args)
    assert (code, line) == (2, f"crane-dynamics: error: {fifo}: is a FIFO, not a run file")


# ------------------------------------------------------------------- the kernel cache


@pytest.fixture
def fresh_cache_config(monkeypatch):
    """configure() on the real module, its settings restored afterwards."""
    monkeypatch.setitem(jit_cache.KERNEL_OPTIONS, "cache", True)
    monkeypatch.setattr(jit_cache.PackageCacheLocator, "root", jit_cache.PackageCacheLocator.root)
    monkeypatch.setattr(jit_cache.numba.config, "CACHE_LOCATOR_CLASSES", "", raising=False)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.delenv("NUMBA_CACHE_LOCATOR_CLASSES", raising=False)
    return monkeypatch


def _warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]


def test_an_unwritable_cache_falls_back_to_the_temporary_folder(
    tmp_path: Path, fresh_cache_config, caplog
) -> None:
    (tmp_path / "file").write_text("")
    unwritable = tmp_path / "file" / "cache"  # under a file: no one can make it, root neither
    fresh_cache_config.setattr(jit_cache.PackageCacheLocator, "root", unwritable)
    fresh_cache_config.setattr(jit_cache, "fallback_root", lambda: tmp_path / "tmp")
    with caplog.at_level(logging.WARNING, logger="crane_dynamics"):
        jit_cache.configure()
    fallback = tmp_path / "tmp" / jit_cache.SOURCE_HASH
    assert _warnings(caplog) == [
        f"the kernel cache {unwritable} cannot be written: caching the model's kernels "
        f"in {fallback} instead"
    ]
    assert jit_cache.PackageCacheLocator.root == fallback
    assert jit_cache.KERNEL_OPTIONS["cache"] is True


def test_no_writable_cache_compiles_in_memory(tmp_path: Path, fresh_cache_config, caplog) -> None:
    (tmp_path / "file").write_text("")
    unwritable = tmp_path / "file" / "cache"
    fresh_cache_config.setattr(jit_cache.PackageCacheLocator, "root", unwritable)
    fresh_cache_config.setattr(jit_cache, "fallback_root", lambda: tmp_path / "file" / "tmp")
    with caplog.at_level(logging.WARNING, logger="crane_dynamics"):
        jit_cache.configure()
    assert _warnings(caplog) == [
        f"the kernel cache {unwritable} cannot be written (nor "
        f"{tmp_path / 'file' / 'tmp' / jit_cache.SOURCE_HASH}): the model's kernels are "
        "compiled in memory, every run (1-3 min)"
    ]
    assert jit_cache.KERNEL_OPTIONS["cache"] is False


def test_an_unwritable_numba_cache_dir_compiles_in_memory(
    tmp_path: Path, fresh_cache_config, caplog
) -> None:
    (tmp_path / "file").write_text("")
    fresh_cache_config.setenv("NUMBA_CACHE_DIR", str(tmp_path / "file" / "numba"))
    with caplog.at_level(logging.WARNING, logger="crane_dynamics"):
        jit_cache.configure()
    assert len(_warnings(caplog)) == 1
    assert _warnings(caplog)[0].startswith(f"NUMBA_CACHE_DIR={tmp_path / 'file' / 'numba'}")
    assert jit_cache.KERNEL_OPTIONS["cache"] is False


def test_numba_decorates_a_kernel_without_a_cache(fresh_cache_config) -> None:
    # What failed for a user without a writable cache: numba's "cannot cache function ...
    # no locator available" when a kernel is defined. In memory, it is defined and runs.
    import numba

    fresh_cache_config.setitem(jit_cache.KERNEL_OPTIONS, "cache", False)
    namespace: dict[str, object] = {"__name__": "crane_dynamics.model.probe"}
    exec("def twice(x):\n    return 2.0 * x\n", namespace)
    kernel = numba.njit(**jit_cache.KERNEL_OPTIONS)(namespace["twice"])
    assert kernel(1.5) == 3.0


# ------------------------------------------------------------------------ item 8's outputs


def test_outputs_get_the_mode_open_gives_not_mkstemps(tmp_path: Path) -> None:
    from crane_dynamics.outputs import replace_atomically, temporary_sibling

    old = os.umask(0o022)
    try:
        with replace_atomically(tmp_path / "summary.txt") as handle:
            handle.write("x")
        temp = temporary_sibling(tmp_path / "run.mcap")
        plain = tmp_path / "plain.txt"
        plain.write_text("x")
    finally:
        os.umask(old)
    expected = plain.stat().st_mode & 0o777
    assert expected == 0o644
    assert (tmp_path / "summary.txt").stat().st_mode & 0o777 == expected
    assert temp.stat().st_mode & 0o777 == expected


def test_crane_node_refuses_a_fifo_params_file_before_rclpy(fifo: Path, capsys) -> None:
    from crane_dynamics.node import crane_node

    code = crane_node.main(["crane_node", "--ros-args", "--params-file", str(fifo)])
    assert code == 2
    assert (
        capsys.readouterr().err
        == f"crane_node: --params-file {fifo}: is a FIFO, not a regular file\n"
    )


def test_a_fifo_crane_file_is_a_config_error(fifo: Path) -> None:
    # What the node's crane_config and every tool's crane path go through.
    import crane_dynamics as cd
    from crane_dynamics.errors import ConfigError

    with pytest.raises(ConfigError, match="is a FIFO, not a regular file"):
        cd.load_crane(fifo)


def test_a_fifo_as_study_file_is_refused_unread(tmp_path: Path, capsys, fifo: Path) -> None:
    """`crane-dynamics study FIFO` answers in one line (exit 2) instead of blocking on it."""
    code, line = _run(capsys, "study", fifo, "--out", tmp_path / "out")
    assert code == 2
    assert str(fifo) in line and "FIFO" in line
