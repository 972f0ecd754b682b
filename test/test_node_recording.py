"""crane_node with ``record_path``: the run file it writes re-simulates exactly; a bad path is
an ERROR in diagnostics, not a crash. (The file format itself is tested with the recorder.)
"""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from crane_dynamics.recording.reader import load_run, scan_file
from crane_dynamics.recording.resimulate import resimulate

pytestmark = pytest.mark.ros


def test_recorded_run_resimulates_exactly(world, tmp_path, tf_tree):
    path = tmp_path / "run.mcap"
    node = world.crane(
        record_path=str(path),
        start_at_equilibrium=True,
        load_mass=60000.0,
        drum_max_acceleration=2.0,
        diagnostics_rate=5.0,
    )
    probe = world.probe()
    world.connect(node)
    assert world.spin(lambda: len(probe.poses) >= 30, 5.0, every=lambda: probe.send(0.8))
    node.set_parameters([Parameter("load_mass", value=90000.0)])
    assert world.spin(lambda: len(probe.poses) >= 50, 5.0, every=lambda: probe.send(0.8))
    world.spin(lambda: False, 0.1)
    assert world.call(probe.reset, Trigger.Request()).success
    assert world.spin(lambda: len(probe.poses) >= 70, 5.0, every=lambda: probe.send(-0.5))
    node.destroy_node()  # finalises the file, as SIGINT/SIGTERM do through main()

    scan = scan_file(path)
    assert scan.complete
    result = resimulate(path)
    assert result.steps >= 69 and result.states_compared >= 69, result.report()
    # Same model, same inputs (commands, load change, reset) in the same order: identical.
    assert result.max_difference == 0.0, result.report()
    run = load_run(path)
    assert run.span_tensions.shape[1] == 12
    assert np.all(np.isfinite(run.hook_position))
    # TF is recorded whether or not tf2_msgs is installed: every frame resolves to the world.
    chains = tf_tree(path)
    world_frame = run.meta["frame_id"]
    assert {run.meta["block_frame"], run.meta["trolley_frame"]} <= set(chains)
    assert sum(name.endswith("_axle") for name in chains) == 1 + len(run.pulley_ids)
    assert all(chain[-1] == world_frame for chain in chains.values()), chains


def test_unwritable_record_path_keeps_the_node_running_with_error(world, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    bad = blocker / "run.mcap"  # a path under a regular file cannot be created
    node = world.crane(record_path=str(bad), diagnostics_rate=10.0)
    probe = world.probe()
    world.connect(node)
    assert world.spin(lambda: len(probe.poses) >= 5 and probe.diagnostics, 5.0)
    status = probe.last_diagnostic()
    assert status["level"] == DiagnosticStatus.ERROR
    assert str(bad) in status["message"]
