"""examples/anti_sway_controller.py against crane_node, both processes, on the node's /clock:
a 5 m trolley move shaped (ZVD on the model's period) leaves less than 10 % of the swing the
same move leaves unshaped.

Real time (as test_node_example: a controller starved of CPU faster than real time would miss
its ticks); the hook hangs at -12 m (a 7.1 s swing) to keep the runs short. The shaped move
runs first, so the unshaped one starts from the shaped one's small residual.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import uuid
from pathlib import Path

import pytest
from conftest import DEADLINE_SCALE, REPO

pytestmark = [pytest.mark.ros, pytest.mark.slow]

NODE = Path(sys.prefix) / "bin" / "crane_node"
EXAMPLE = REPO / "examples" / "anti_sway_controller.py"


def _controller(namespace: str, *parameters: str) -> str:
    args = [sys.executable, str(EXAMPLE), "--ros-args", "-r", f"__ns:={namespace}"]
    for parameter in (
        "use_sim_time:=true",
        f"wait_for_crane:={15.0 * DEADLINE_SCALE}",
        *parameters,
    ):
        args += ["-p", parameter]
    result = subprocess.run(args, capture_output=True, text=True, timeout=120 * DEADLINE_SCALE)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


def _residual(out: str) -> float:
    return float(re.search(r"^residual swing ([0-9.]+) mm", out, re.M).group(1))


def test_the_shaped_move_leaves_a_tenth_of_the_unshaped_swing(tmp_path):
    assert NODE.is_file(), f"{NODE} missing: run scripts/setup.sh"
    namespace = f"/t{uuid.uuid4().hex[:10]}"
    log = open(tmp_path / "node.log", "w")  # noqa: SIM115
    node = subprocess.Popen(
        [
            str(NODE),
            "--ros-args",
            "-r",
            f"__ns:={namespace}",
            "-p",
            "publish_clock:=true",
            "-p",
            "track_equilibrium:=false",
            "-p",
            "start_at_equilibrium:=true",
            "-p",
            "start_position:=[0.0, 0.0, -12.0]",
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        shaped = _controller(namespace, "shaper:=zvd")
        unshaped = _controller(namespace, "shaper:=none")
    finally:
        node.send_signal(signal.SIGINT)
        try:
            node.wait(timeout=15 * DEADLINE_SCALE)
        except subprocess.TimeoutExpired:
            node.kill()
            node.wait()
        log.close()
    print(shaped + unshaped)
    moved = [float(m) for m in re.findall(r"trolley moved ([-0-9.]+) m\)", shaped + unshaped)]
    assert moved == [pytest.approx(5.0, abs=0.006), pytest.approx(5.0, abs=0.05)]
    ratio = _residual(shaped) / _residual(unshaped)
    print(
        f"residual swing: shaped {_residual(shaped):.2f} mm, unshaped {_residual(unshaped):.1f} mm"
        f" ({100 * ratio:.2f} %)"
    )
    assert _residual(unshaped) > 100.0
    assert ratio < 0.10
