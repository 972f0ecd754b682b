"""The study on Dask: the same rows serially, on a 2-worker local cluster, and after a kill.

Bounded in time on a loaded 2-core machine: 40 statics cases of 0.1-0.3 s each, deadlines on
every wait, no assertion on speed.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import missing

pytest.importorskip("pandas", reason=missing("pandas"))
pytest.importorskip("pyarrow", reason=missing("pyarrow"))
pytest.importorskip("dask", reason=missing("dask"))
pytest.importorskip("distributed", reason=missing("distributed"))

import pandas as pd
import pyarrow.parquet as pq

from crane_dynamics.study import load_study, run
from crane_dynamics.study.runner import CASES_FILE, PARTS, run_batch

pytestmark = pytest.mark.slow

DATA = Path(__file__).resolve().parent / "data" / "studies"
CASES = 40


@pytest.fixture(scope="module")
def study_file(tmp_path_factory) -> Path:
    text = (DATA / "statics_tolerances.yaml").read_text(encoding="utf-8")
    path = tmp_path_factory.mktemp("dask") / "study.yaml"
    path.write_text(
        text.replace("scenario: short_lift.yaml", f"scenario: {DATA / 'short_lift.yaml'}").replace(
            "samples: 12", f"samples: {CASES}"
        ),
        encoding="utf-8",
    )
    return path


@pytest.fixture(scope="module")
def serial_rows(study_file) -> pd.DataFrame:
    return run(load_study(study_file))


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def read_rows(out: Path) -> pd.DataFrame:
    return pq.read_table(out / CASES_FILE).to_pandas()


def test_two_workers_give_the_serial_rows(study_file, serial_rows, client, tmp_path):
    assert len(serial_rows) == CASES and (serial_rows["status"] == "ok").all()
    out = tmp_path / "out"
    frame = run(load_study(study_file), client=client, out=out)
    assert frame.equals(serial_rows)
    assert read_rows(out).equals(serial_rows)
    parts = sorted(p.name for p in (out / PARTS).iterdir())
    assert len(parts) == CASES // 2  # one file per batch of 2


def test_resumed_after_a_kill_gives_the_serial_rows(study_file, serial_rows, client, tmp_path):
    """Kill the command (and its local cluster) with SIGKILL once some batches are written;
    --resume computes the rest only, and the rows are those of the serial run."""
    out = tmp_path / "out"
    command = [
        sys.executable,
        "-m",
        "crane_dynamics.cli",
        "study",
        str(study_file),
        "--out",
        str(out),
        "--workers",
        "1",
        "--quiet",
    ]
    process = subprocess.Popen(
        command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    parts = out / PARTS
    deadline = time.monotonic() + 240.0
    try:
        while time.monotonic() < deadline and process.poll() is None:
            if parts.exists() and any(parts.glob("part-*.parquet")):
                break
            time.sleep(0.01)
    finally:
        os.killpg(process.pid, signal.SIGKILL)  # the command and its worker processes
        _, stderr = process.communicate(timeout=60)
    written = sorted(parts.glob("part-*.parquet"))
    assert written, f"no batch written before the deadline: {stderr.decode()[-500:]}"
    assert len(written) < CASES // 2 and not (out / CASES_FILE).exists(), "finished before kill"
    done_before = {p.name: p.stat().st_mtime_ns for p in written}

    frame = run(load_study(study_file), client=client, out=out, resume=True)
    assert frame.equals(serial_rows)
    assert read_rows(out).equals(serial_rows)
    # The batches written before the kill were not computed again.
    for name, mtime in done_before.items():
        assert (parts / name).stat().st_mtime_ns == mtime


def test_command_refuses_to_overwrite_results(study_file, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "study.json").write_text("{}", encoding="utf-8")
    result = subprocess.run(
        [sys.executable, "-m", "crane_dynamics.cli", "study", str(study_file), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"crane-dynamics: error: --out = {str(out)!r}: already holds a study's results: "
        "--resume to complete them, or choose another directory"
    ]
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "crane_dynamics.cli",
            "study",
            str(study_file),
            "--out",
            str(out),
            "--resume",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2 and "holds the results of another study" in result.stderr


FAILED_CALLS: list[int] = []


def failing_batch(study, cases):
    """The batch function, failing for the batch that starts at case 2 (module level, so that
    Dask can pickle it by reference; the test's in-process workers share FAILED_CALLS)."""
    if cases[0].index == 2:
        FAILED_CALLS.append(cases[0].index)
        raise RuntimeError("worker lost its disk")
    return run_batch(study, cases)


def test_a_batch_that_keeps_failing_is_recorded_lost_then_resumed(
    study_file, serial_rows, tmp_path, monkeypatch
):
    """Dask retries a failing batch `retries` times, no more; its cases are then written with
    status 'lost' and the error, the others are kept, and --resume computes the lost ones."""
    from distributed import Client, LocalCluster

    import crane_dynamics.study.runner as runner

    study = dataclasses.replace(load_study(study_file), samples=6)
    out = tmp_path / "out"
    FAILED_CALLS.clear()
    # Threads in this process, so that the patched batch function is the one that runs.
    with (
        LocalCluster(
            n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"
        ) as cluster,
        Client(cluster) as client,
    ):
        monkeypatch.setattr(runner, "run_batch", failing_batch)
        frame = run(study, client=client, out=out)
        assert len(FAILED_CALLS) == 1 + study.retries
        lost = frame[frame["status"] == "lost"]
        assert list(lost["case"]) == [2, 3]
        assert all("worker lost its disk" in message for message in lost["message"])
        kept = frame[frame["status"] != "lost"].reset_index(drop=True)
        expected = serial_rows[serial_rows["case"].isin([0, 1, 4, 5])].reset_index(drop=True)
        assert kept.equals(expected)

        monkeypatch.setattr(runner, "run_batch", run_batch)
        resumed = run(study, client=client, out=out, resume=True)
    assert resumed.equals(serial_rows.iloc[:6])


def test_command_on_an_existing_cluster(study_file, serial_rows, client, tmp_path):
    """--scheduler ADDRESS: the command runs on that cluster (and leaves it running), prints
    its dashboard, and writes the serial rows."""
    out = tmp_path / "out"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "crane_dynamics.cli",
            "study",
            str(study_file),
            "--out",
            str(out),
            "--scheduler",
            client.scheduler.address,
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-1000:]
    assert f"dask: scheduler {client.scheduler.address}, 2 worker(s); dashboard" in result.stderr
    assert "P(static_deviation_per_10m > 5 mm) = 0.0000 (0 of 40 cases)" in result.stdout
    assert read_rows(out).equals(serial_rows)
    assert len(client.scheduler_info()["workers"]) == 2
