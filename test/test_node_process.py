"""The ``crane_node`` executable as a process: it publishes, it stops cleanly (exit 0) on SIGINT
and SIGTERM, and bad input stops it at start with one line and exit code 2.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import threading
import time

import pytest
from node_helpers import node_command, run_until_publishing, stop, unique_namespace

pytestmark = [pytest.mark.ros, pytest.mark.slow]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_executable_publishes_and_exits_0_on_signal(sig, tmp_path):
    record = tmp_path / "run.mcap"
    process, pose = run_until_publishing(
        [*node_command(), "--ros-args", "-p", f"record_path:={record}"]
    )
    # The node runs in a test namespace of its own, which prefixes its frames (frame_prefix).
    assert pose.header.frame_id.endswith("/world")
    code, err = stop(process, sig)
    assert code == 0, err
    assert "Traceback" not in err
    # Shutting down finalised the run file: it has its summary.
    from crane_dynamics.recording.reader import scan_file

    assert scan_file(record).complete


def test_a_second_sigint_while_stopping_still_exits_0(tmp_path):
    record = tmp_path / "run.mcap"
    process, _ = run_until_publishing(
        [*node_command(), "--ros-args", "-p", f"record_path:={record}"]
    )
    process.send_signal(signal.SIGINT)
    time.sleep(0.05)  # the user's second Ctrl-C, 50 ms later
    code, err = stop(process, signal.SIGINT)
    assert code == 0, err
    assert "Traceback" not in err
    from crane_dynamics.recording.reader import scan_file

    assert scan_file(record).complete


def _fifo_permitted() -> bool:
    """Whether this machine lets this user make a process SCHED_FIFO (tried on a sleeper)."""
    sleeper = subprocess.Popen(["sleep", "5"])
    try:
        os.sched_setscheduler(sleeper.pid, os.SCHED_FIFO, os.sched_param(1))
        return True
    except PermissionError:
        return False
    finally:
        sleeper.kill()
        sleeper.wait()


def _run_with_priority(prefix: list[str]) -> tuple[int, int, set[int], str]:
    """Run ``crane_node`` (after ``prefix``) with ``thread_priority:=7`` until it publishes,
    stop it with SIGINT (exit 0 asserted); return its main thread's scheduling policy and
    priority, the policies of its other threads, and what it wrote to stderr."""
    process, _ = run_until_publishing(
        [*prefix, *node_command(), "--ros-args", "-p", "thread_priority:=7"]
    )
    try:
        pid = process.pid
        others = {
            os.sched_getscheduler(int(tid))
            for tid in os.listdir(f"/proc/{pid}/task")
            if int(tid) != pid
        }
        policy, priority = os.sched_getscheduler(pid), os.sched_getparam(pid).sched_priority
    finally:
        code, err = stop(process, signal.SIGINT)
    assert code == 0, err
    assert "Traceback" not in err
    return policy, priority, others, err


def test_thread_priority_makes_the_spinning_thread_fifo():
    """``thread_priority`` gives the thread that spins the node (the process's main thread,
    whose id is the process id) SCHED_FIFO at that priority. The middleware's threads,
    started before, keep normal scheduling."""
    if not _fifo_permitted():
        pytest.skip("this user may not use SCHED_FIFO here (the refusal is tested below)")
    policy, priority, others, err = _run_with_priority([])
    assert (policy, priority) == (os.SCHED_FIFO, 7)
    assert others == {os.SCHED_OTHER}
    assert "thread_priority 7: the node's thread runs SCHED_FIFO" in err


def test_the_node_tears_down_at_normal_priority():
    """Before the node and its middleware are destroyed, the spinning thread is put back to
    normal scheduling: torn down at real-time priority beside two CPU-bound processes, the
    middleware's participant was destroyed under its own (preempted) threads, a SIGSEGV in
    2 of 8 SIGINTs (the test above, exit 0, is the one that saw it). Checked on a thread of
    this process."""
    if not _fifo_permitted():
        pytest.skip("this user may not use SCHED_FIFO here")
    from crane_dynamics.node.crane_node import CraneNode

    seen: list[int] = []

    def thread() -> None:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(3))
        seen.append(os.sched_getscheduler(0))
        CraneNode.drop_thread_priority()
        seen.append(os.sched_getscheduler(0))
        CraneNode.drop_thread_priority()  # at normal priority already: nothing changes
        seen.append(os.sched_getscheduler(0))

    worker = threading.Thread(target=thread)
    worker.start()
    worker.join()
    assert seen == [os.SCHED_FIFO, os.SCHED_OTHER, os.SCHED_OTHER]


def test_a_refused_thread_priority_is_one_warning_and_the_node_runs():
    """Where the system refuses real-time scheduling (here: root without CAP_SYS_NICE, or
    a user without an rtprio limit), the node says so in one line and runs on, publishing,
    at normal priority."""
    prefix: list[str] = []
    if os.geteuid() == 0:
        if shutil.which("setpriv") is None:
            pytest.skip("root without setpriv: cannot make the refusal happen")
        prefix = ["setpriv", "--inh-caps=-sys_nice", "--bounding-set=-sys_nice"]
    elif _fifo_permitted():
        pytest.skip("this user may use SCHED_FIFO (an rtprio limit): nothing is refused")
    policy, _, _, err = _run_with_priority(prefix)
    assert policy == os.SCHED_OTHER
    warning = [line for line in err.splitlines() if "real-time scheduling refused" in line]
    assert len(warning) == 1 and "thread_priority 7" in warning[0], err


def test_the_node_says_it_is_compiling_before_minutes_without_a_topic(tmp_path):
    """With no compiled kernels (a fresh install: here an empty cache), the node's log says
    why nothing is published yet, before it compiles (the test stops it there)."""
    environment = dict(os.environ, XDG_CACHE_HOME=str(tmp_path))
    process = subprocess.Popen(
        [*node_command(), "--ros-args", "-r", f"__ns:={unique_namespace()}"],
        env=environment,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines = []
    try:
        assert process.stderr is not None
        for line in process.stderr:
            lines.append(line)
            if "compiling the model's kernels" in line or len(lines) > 20:
                break
    finally:
        process.kill()
        process.wait()
    assert "compiling the model's kernels" in lines[-1] and str(tmp_path) in lines[-1], lines
    assert "[INFO]" in lines[-1]


def run_to_exit(args: list[str], timeout: float = 30.0) -> subprocess.CompletedProcess:
    return subprocess.run([*node_command(), *args], capture_output=True, text=True, timeout=timeout)


def test_bad_parameter_stops_the_node_with_one_line_and_exit_2(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    publish_rate: 5000.0\n")
    result = run_to_exit(["--ros-args", "--params-file", str(params)])
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.startswith("crane_node:")]
    assert lines == ["crane_node: publish_rate = 5000.0: must be in [1, 1000]"], result.stderr
    assert "Traceback" not in result.stderr


def test_bad_crane_config_stops_the_node_naming_the_field(tmp_path, repo_root):
    crane = tmp_path / "crane.yaml"
    crane.write_text(
        (repo_root / "config" / "polar_crane.yaml")
        .read_text()
        .replace("max_speed: 1.2", "max_speed: fast")
    )
    result = run_to_exit(["--ros-args", "-p", f"crane_config:={crane}"])
    assert result.returncode == 2
    assert "drum.max_speed = 'fast': must be a number" in result.stderr
    assert "Traceback" not in result.stderr


def test_unparsable_params_file_is_one_line(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text('/**:\n  ros__parameters:\n    a: [1, "x"\n')
    result = run_to_exit(["--ros-args", "--params-file", str(params)])
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert f"crane_node: Couldn't parse params file: '--params-file {params}'" in result.stderr
