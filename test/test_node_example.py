"""examples/lift_controller.py works against crane_node: both run as processes, on /clock.

The lift is 1 m (not the example's 10 m) at real time (a controller starved of CPU at 4x would
miss its sim-time ticks and overshoot: machine-speed dependence); the
controller's logic does not depend on the height.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys

import pytest
from node_helpers import node_command, run_until_publishing, stop, unique_namespace

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_lift_controller_lifts_the_hook_to_the_target(repo_root):
    namespace = unique_namespace()
    node, _ = run_until_publishing(
        [
            *node_command(),
            "--ros-args",
            "-p",
            "publish_clock:=true",
            "-p",
            "real_time_factor:=1.0",
            "-p",
            "track_equilibrium:=false",
        ],
        namespace=namespace,
    )
    try:
        controller = subprocess.run(
            [
                sys.executable,
                str(repo_root / "examples" / "lift_controller.py"),
                "--ros-args",
                "-r",
                f"__ns:={namespace}",
                "-p",
                "use_sim_time:=true",
                "-p",
                "lift_height:=1.0",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        code, err = stop(node, signal.SIGINT)
    assert controller.returncode == 0, controller.stdout + controller.stderr
    assert code == 0, err
    out = controller.stdout
    assert "largest tension" in out
    # The final line states the lift; braking on the measured height lands within 2 cm.
    lifted = float(re.search(r"^lifted ([0-9.]+) m in", out, re.M).group(1))
    assert abs(lifted - 1.0) < 0.02, out
    # The largest tension is about the weight share of one of the 12 falls (85.6 kN) plus
    # sheave friction (< 7 %) and the start-up swing.
    kilo_newtons = float(re.search(r"largest tension ([0-9.]+) kN on span", out).group(1))
    assert 85.0 < kilo_newtons < 100.0, out
