"""Fault tolerance: SIGKILL loses at most the last second; SIGTERM and SIGINT finish the file."""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

from crane_dynamics.recording.reader import load_run, scan_file

pytestmark = pytest.mark.slow

CHILD = Path(__file__).resolve().parent / "data" / "recording_child.py"
DEADLINE_S = 60.0


class Child:
    """The recording child process and a reader thread for its progress lines."""

    def __init__(self, out: Path, background: bool = False):
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
        self.proc = subprocess.Popen(
            [sys.executable, str(CHILD), str(out), "30", "background" if background else "sync"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        self.lines: queue.Queue[str | None] = queue.Queue()
        self.written = 0
        self.history: list[tuple[float, int, int]] = []  # (monotonic time, messages, states)
        self.finished: int | None = None
        self.first_line_at: float | None = None
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line)
        self.lines.put(None)

    def _take(self, line: str) -> None:
        word, *values = line.split()
        if word == "wrote":
            self.written = int(values[0])
            self.history.append((float(values[2]), self.written, int(values[1])))
            if self.first_line_at is None:
                self.first_line_at = time.monotonic()
        elif word == "finished":
            self.finished = int(values[0])

    def run_for(self, seconds: float) -> float:
        """Consume progress until ``seconds`` after the first state; returns that duration."""
        deadline = time.monotonic() + DEADLINE_S
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                break
            if line is None:
                break
            self._take(line)
            if self.first_line_at is not None and time.monotonic() - self.first_line_at >= seconds:
                return time.monotonic() - self.first_line_at
        pytest.fail(
            f"child did not record for {seconds} s: "
            f"{self.proc.stderr.read() if self.proc.poll() is not None else ''}"
        )

    def drain(self) -> None:
        """After the child exited: read every remaining progress line."""
        while True:
            try:
                line = self.lines.get(timeout=DEADLINE_S)
            except queue.Empty:
                pytest.fail("child output did not end")
            if line is None:
                return
            self._take(line)


@pytest.mark.parametrize("background", [False, True], ids=["sync", "background"])
def test_sigkill_loses_at_most_the_last_second(tmp_path: Path, background: bool) -> None:
    out = tmp_path / "killed.mcap"
    child = Child(out, background)
    child.run_for(3.5)
    killed_at = time.monotonic()
    child.proc.send_signal(signal.SIGKILL)
    assert child.proc.wait(timeout=DEADLINE_S) == -signal.SIGKILL
    child.drain()
    written = child.written
    scan = scan_file(out)
    assert not scan.complete  # no footer: the process died
    in_file = sum(t.count for t in scan.topics.values())
    assert 0 < in_file <= written
    # Chunks close every second of wall time: everything written more than ~1 s before the
    # kill is in the file (1.1 s: one more 20 ms period, and the kill's own latency).
    safe = max((n for t, n, _ in child.history if t <= killed_at - 1.1), default=0)
    assert safe > 0 and in_file >= safe, (safe, in_file, written)
    # The same for the states submitted (in background mode they were queued, not yet
    # written, when the count was printed): all but the last ~second are in the file.
    states_safe = max((k for t, _, k in child.history if t <= killed_at - 1.1), default=0)
    run = load_run(out)
    assert len(run) >= states_safe + 1 > 1  # + the start state
    recent = written - safe  # (what the last 1.1 s may lose; reported with -s)
    print(
        f"written {written}, in file {in_file}, lost {written - in_file}; "
        f"{recent} written in the last 1.1 s"
    )
    # The complete chunks decode into a contiguous run from t = 0.
    assert run.t[0] == 0.0
    steps = (run.t[1:] - run.t[:-1]).round(9)
    assert set(steps.tolist()) == {0.02}


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_finishes_with_summary(tmp_path: Path, sig: int) -> None:
    out = tmp_path / "stopped.mcap"
    child = Child(out)
    child.run_for(1.5)
    child.proc.send_signal(sig)
    assert child.proc.wait(timeout=DEADLINE_S) == 0
    child.drain()
    assert child.finished is not None and child.finished >= child.written > 0
    scan = scan_file(out)
    assert scan.complete and scan.truncated is None
    with open(out, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == child.finished
    assert len(summary.chunk_indexes) == summary.statistics.chunk_count >= 2
    assert summary.metadata_indexes and summary.attachment_indexes
