"""Regenerate test/data/segments_run.mcap: a node run cut into three segments.

Run from the repository root with the project venv:

    .venv/bin/python test/data/make_segments_mcap.py

The example crane's node (10 Hz states, no markers, the node's 0.02 s step) is driven as a
controller would drive it:

1. from rest at equilibrium (100 t), hoisting at 0.8 rad/s for about 5 s;
2. the ``load_mass`` parameter set to 50 t while hoisting, 4 s more, then ``~/emergency_stop``
   and 3 s held by the brake;
3. ``~/reset`` (back to the start at rest, the brake released, still 50 t), hoisting at
   1.0 rad/s for about 4 s, then the command 0 and 3 s at rest.

The file is committed; test_analysis_segments.py analyses it. The timings of the controller
are wall-clock, so a regenerated file differs in detail; the tests check each segment against
its own drum motion and load, not against fixed numbers of this file.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from crane_dynamics.node.crane_node import CraneNode
from crane_dynamics.recording.recorder import open_recorder

HERE = Path(__file__).resolve().parent
OUT = HERE / "segments_run.mcap"


def main() -> int:
    OUT.unlink(missing_ok=True)
    context = Context()
    rclpy.init(context=context)
    try:
        node = CraneNode(
            recorder_factory=open_recorder,
            context=context,
            parameter_overrides=[
                Parameter("record_path", value=str(OUT)),
                Parameter("start_at_equilibrium", value=True),
                Parameter("publish_rate", value=10.0),
                Parameter("marker_rate", value=0.0),
            ],
        )
        probe = rclpy.create_node("segments_controller", context=context)
        command = probe.create_publisher(Float64, "drum_speed_cmd", 10)
        services = {
            name: probe.create_client(Trigger, f"crane_node/{name}")
            for name in ("reset", "emergency_stop")
        }
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.add_node(probe)

        def sim_time() -> float:
            return float(node._steps) * node._dt

        def run_for(seconds: float, speed: float | None) -> None:
            """Spin for ``seconds`` of simulated time, commanding ``speed`` at 10 Hz of it
            (well within the node's 0.5 s command timeout)."""
            end = sim_time() + seconds
            sent = -1.0
            while sim_time() < end:
                if speed is not None and sim_time() >= sent + 0.1:
                    command.publish(Float64(data=speed))
                    sent = sim_time()
                executor.spin_once(timeout_sec=0.01)

        def call(name: str) -> None:
            client = services[name]
            assert client.wait_for_service(timeout_sec=10.0)
            future = client.call_async(Trigger.Request())
            deadline = time.monotonic() + 10.0
            while not future.done() and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.01)
            result = future.result()
            assert result is not None and result.success, name
            print(f"{name}: {result.message}")

        try:
            run_for(5.0, 0.8)
            node.set_parameters([Parameter("load_mass", value=50000.0)])
            run_for(4.0, 0.8)
            call("emergency_stop")
            run_for(3.0, 0.8)
            call("reset")
            run_for(4.0, 1.0)
            run_for(3.0, 0.0)
        finally:
            executor.shutdown()
            probe.destroy_node()
            node.destroy_node()  # finishes the recording
    finally:
        rclpy.try_shutdown(context=context)
    print(f"wrote {OUT} ({OUT.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
