#!/usr/bin/env python3
"""An example hoist controller: lifts the hook by ``lift_height`` (default 10 m) against
``crane_node`` with a trapezoidal drum-speed profile, printing the hook position and the
largest rope tension as it goes.

The profile ramps the drum speed up at ``acceleration`` to ``drum_speed``, cruises, and ramps
down so that the hook stops at the target. When to start braking is decided on the measured
hook height: the controller estimates the hook rise per drum radian from ``joint_states`` and
``hook_pose`` while it lifts, so it needs no crane geometry.

Run it against a node in real time (the 10 m lift takes about 95 s at the example crane's
1.0 rad/s)::

    crane_node &
    python examples/lift_controller.py

or four times faster on simulated time::

    crane_node --ros-args -p publish_clock:=true -p real_time_factor:=4.0 \\
        -p track_equilibrium:=false &
    python examples/lift_controller.py --ros-args -p use_sim_time:=true

Add ``-r __ns:=/crane1`` to both to use a namespace. Exit code 0 once the hook has stopped
at the target, 1 if no crane answers or the crane reports a fault.
"""

from __future__ import annotations

import math
import os
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)  # the venv holds the message packages

CONTROL_RATE = 50.0  # Hz (of the node's clock: simulated time with use_sim_time)
PRINT_PERIOD = 2.0  # s between progress lines
WAIT_FOR_CRANE = 15.0  # s (wall clock) for the first hook pose


class LiftController(Node):
    """Trapezoidal drum-speed lift of ``lift_height`` m, braking on the measured height."""

    def __init__(self) -> None:
        super().__init__("lift_controller")
        self.lift_height = self.declare_parameter("lift_height", 10.0).value
        self.top_speed = self.declare_parameter("drum_speed", 1.0).value
        self.acceleration = self.declare_parameter("acceleration", 0.4).value
        self.command_pub = self.create_publisher(Float64, "drum_speed_cmd", 10)
        self.create_subscription(PoseStamped, "hook_pose", self.on_pose, 10)
        self.create_subscription(JointState, "joint_states", self.on_joints, 10)
        self.create_subscription(JointState, "span_tensions", self.on_tensions, 10)
        self.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, 10)
        self.start_z: float | None = None
        self.start_drum: float | None = None
        self.z = math.nan
        self.position = (math.nan, math.nan, math.nan)
        self.drum_angle = math.nan
        self.drum_speed = 0.0
        self.largest = (0.0, "")  # the largest span tension seen during the lift
        self.now_tension = (0.0, "")
        self.command = 0.0
        self.phase = "wait"  # wait -> accelerate -> cruise -> brake -> settle -> done
        self.started_at: float | None = None
        self.last_print = -math.inf
        self.fault = ""
        self.result: int | None = None
        self.timer = self.create_timer(1.0 / CONTROL_RATE, self.on_timer)

    # -- inputs: store only --------------------------------------------------------------
    def on_pose(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        self.position, self.z = (p.x, p.y, p.z), p.z

    def on_joints(self, msg: JointState) -> None:
        if "drum" in msg.name:
            i = msg.name.index("drum")
            self.drum_angle, self.drum_speed = msg.position[i], msg.velocity[i]

    def on_tensions(self, msg: JointState) -> None:
        # span_tensions: one joint per span, named by span, the tension (N) as effort.
        if msg.effort:
            i = max(range(len(msg.effort)), key=msg.effort.__getitem__)
            self.now_tension = (msg.effort[i], msg.name[i])
            if self.phase not in ("wait", "done") and msg.effort[i] > self.largest[0]:
                self.largest = self.now_tension

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if (
                status.name.startswith(self.get_namespace().rstrip("/") + "/crane_node")
                and status.level == DiagnosticStatus.ERROR
            ):
                self.fault = status.message

    # -- the profile ------------------------------------------------------------------------
    def seconds(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_timer(self) -> None:
        if self.fault:
            self.get_logger().error(f"crane fault: {self.fault}")
            self.finish(1)
            return
        if self.phase == "wait":
            if math.isnan(self.z) or math.isnan(self.drum_angle):
                return
            self.start_z, self.start_drum = self.z, self.drum_angle
            self.started_at = self.seconds()
            self.phase = "accelerate"
            print(
                f"lifting {self.lift_height:g} m from z = {self.z:.3f} m "
                f"(drum {self.top_speed:g} rad/s, {self.acceleration:g} rad/s^2)",
                flush=True,
            )
        step = self.acceleration / CONTROL_RATE
        lifted = self.z - self.start_z
        turned = self.drum_angle - self.start_drum
        # Hook rise per drum radian, measured so far (the reeving's ratio, e.g. 2 r / 12).
        rise_per_rad = lifted / turned if turned > 0.5 else None
        if self.phase in ("accelerate", "cruise") and rise_per_rad:
            braking = rise_per_rad * self.command**2 / (2.0 * self.acceleration)
            if lifted + braking >= self.lift_height:
                self.phase = "brake"
        if self.phase == "accelerate":
            self.command = min(self.top_speed, self.command + step)
            if self.command >= self.top_speed:
                self.phase = "cruise"
        elif self.phase == "brake":
            # Brake to arrive at the target: v^2 = 2 a d, re-planned on the remaining height.
            if rise_per_rad:
                remaining = max(self.lift_height - lifted, 0.0) / rise_per_rad
                self.command = min(
                    max(self.command - step, 0.0), math.sqrt(2.0 * self.acceleration * remaining)
                )
            else:
                self.command = max(self.command - step, 0.0)
            if self.command <= 0.0:
                self.command = 0.0
                self.phase = "settle"
        elif self.phase == "settle" and abs(self.drum_speed) < 1e-6:
            self.phase = "done"
        self.command_pub.publish(Float64(data=self.command))
        now = self.seconds()
        if now - self.last_print >= PRINT_PERIOD or self.phase == "done":
            self.last_print = now
            x, y, z = self.position
            print(
                f"t = {now - self.started_at:6.1f} s  hook ({x:+.3f}, {y:+.3f}, {z:+.3f}) m  "
                f"lifted {lifted:6.3f} m  drum {self.drum_speed:5.3f} rad/s  largest tension "
                f"{self.now_tension[0] / 1e3:7.2f} kN ({self.now_tension[1]})",
                flush=True,
            )
        if self.phase == "done":
            print(
                f"lifted {lifted:.2f} m in {now - self.started_at:.1f} s; largest tension "
                f"{self.largest[0] / 1e3:.2f} kN on span {self.largest[1]}",
                flush=True,
            )
            self.finish(0)

    def finish(self, code: int) -> None:
        self.command_pub.publish(Float64(data=0.0))
        self.timer.cancel()
        self.result = code


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    node = LiftController()
    try:
        wall_deadline = time.monotonic() + WAIT_FOR_CRANE
        while rclpy.ok() and node.result is None:
            rclpy.spin_once(node, timeout_sec=0.1)
            if node.phase == "wait" and time.monotonic() > wall_deadline:
                print(
                    f"no crane: nothing on {node.resolve_topic_name('hook_pose')} and "
                    f"{node.resolve_topic_name('joint_states')} within {WAIT_FOR_CRANE:g} s",
                    file=sys.stderr,
                )
                return 1
        return node.result if node.result is not None else 1
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
