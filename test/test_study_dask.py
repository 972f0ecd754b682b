"""The study on Dask: the same rows serially, on a 2-worker local cluster, and after a kill.

Bounded in time on a loaded 2-core machine: 40 statics cases of 0.1-0.3 s each, deadlines on
every wait, no assertion on speed.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from crane_dynamics.study import load_study, run
from crane_dynamics.study.runner import CASES_FILE, PARTS

DATA = Path(__file__).resolve().parent / "data" / "studies"
CASES = 40


@pytest.fixture(scope="module")
def study_file(tmp_path_factory) -> Path:
    text = (DATA / "statics_tolerances.yaml").read_text(encoding="utf-8")
    path = tmp_path_factory.mktemp("dask") / "study.yaml"
    path.write_text(text.replace("scenario: short_lift.yaml",
                                 f"scenario: {DATA / 'short_lift.yaml'}").replace(
        "samples: 12", f"samples: {CASES}"), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def serial_rows(study_file) -> pd.DataFrame:
    return run(load_study(study_file))


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                           dashboard_address=None)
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
    assert len(parts) == CASES // 2            # one file per batch of 2


def test_resumed_after_a_kill_gives_the_serial_rows(study_file, serial_rows, client, tmp_path):
    """Kill the command (and its local cluster) with SIGKILL once some batches are written;
    --resume computes the rest only, and the rows are those of the serial run."""
    out = tmp_path / "out"
    command = [sys.executable, "-m", "crane_dynamics.cli", "study", str(study_file), "--out",
               str(out), "--workers", "1", "--quiet"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               start_new_session=True)
    parts = out / PARTS
    deadline = time.monotonic() + 240.0
    try:
        while time.monotonic() < deadline and process.poll() is None:
            if parts.exists() and any(parts.glob("part-*.parquet")):
                break
            time.sleep(0.01)
    finally:
        os.killpg(process.pid, signal.SIGKILL)      # the command and its worker processes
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
    result = subprocess.run([sys.executable, "-m", "crane_dynamics.cli", "study",
                             str(study_file), "--out", str(out)], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"crane-dynamics: error: --out = {str(out)!r}: already holds a study's results: "
        "--resume to complete them, or choose another directory"]
    result = subprocess.run([sys.executable, "-m", "crane_dynamics.cli", "study",
                             str(study_file), "--out", str(out), "--resume"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "holds the results of another study" in result.stderr
