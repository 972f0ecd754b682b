#!/usr/bin/env python3
"""An example anti-sway controller: moves the trolley ``distance`` metres (default 5) against
``crane_node`` through its topics, shaped on the model's swing period, optionally hoisting at
the same time and optionally with an LQR on the swing; it prints the residual swing.

The move is a trapezoid of trolley speed (``speed``, ``acceleration``: by default the crane
file's ``travel`` limits). It is shaped (``shaper``: ``zv``, ``zvd``, ``ei`` or ``none``) by
:class:`crane_dynamics.control.Shaper`, each impulse delayed by the swing's phase at the
period :class:`crane_dynamics.control.SwingPeriods` gives at the hook's measured height, so
the shaper follows the pendulum as the hook hoists (``drum_speed``, rad/s, during the move).
The commands are feedforward: what their timing (a command applies from the node's next
step) and a changing period leave of the distance is corrected by short shaped moves at the
end, so the trolley stops within 5 mm of it.

With ``lqr:=true``, once the shaped move is done, an LQR designed from
:func:`crane_dynamics.linearize` at the hook's height (the swing along the trolley's travel:
the block's offset, pitch and their rates, and the trolley) holds the trolley at the target
and damps what swing is left for two swing periods (the shaper's residual, a period that was
off, a disturbed load), instead of the correcting moves.

After the move (and the shaper's tail) it watches the hook for one swing period and prints
``residual swing X mm`` (half the peak-to-peak of the hook's offset relative to the trolley).

Run it against a node on simulated time (the controller follows the node's ``/clock``)::

    crane_node --ros-args -p publish_clock:=true -p start_at_equilibrium:=true \\
        -p track_equilibrium:=false &
    python examples/anti_sway_controller.py --ros-args -p use_sim_time:=true

``-p shaper:=none`` makes the same move unshaped, for comparison. The crane file must be the
node's (``crane_config``, default the package's ``polar_crane.yaml``). Exit code 0 once the
swing is measured, 1 if no crane answers or the crane reports a fault.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import Float64

import crane_dynamics as cd
from crane_dynamics import package_data
from crane_dynamics.control import Shaper, SwingPeriods
from crane_dynamics.control.moves import TrapezoidMove, residual_swing

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)  # the venv holds the message packages

CONTROL_RATE = 50.0  # Hz of the node's clock
WAIT_FOR_CRANE = 15.0  # s (wall clock) for the first hook pose (parameter wait_for_crane)
# The LQR's design model: the swing along the trolley's travel (linear model's states).
LQR_STATES = ("x", "ry", "vx", "wy", "trolley_position")
# What the commands' timing leaves of the distance (a command applies from the node's next
# step, a tick late or two under load) is corrected by short shaped moves at this speed.
POSITION_TOLERANCE = 0.005  # m
CORRECTION_SPEED = 0.05  # m/s
MAX_CORRECTIONS = 3
LQR_PERIODS = 2.0  # swing periods the LQR holds the target before the swing is watched
MATCH_SETTLE = 1.0  # s of zero commands once the node's subscriptions have matched


def quaternion_matrix(q) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


class SwingLqr:
    """An LQR on the trolley-direction swing, designed from ``cd.linearize`` at the hook's
    height: it holds the trolley at its target and damps what swing is left.

    Design model: the linear model's block offset, pitch, their rates and the trolley
    position (:data:`LQR_STATES`), driven by the trolley speed the LQR commands, whose rate
    (the trolley's acceleration) is the LQR's input, weighed and clipped to stay within the
    drive's limit. Its state is measured relative to the equilibrium at the target.
    """

    def __init__(self, crane: cd.Crane, height: float, period: float, acceleration: float):
        import control

        lin = cd.linearize(crane, height)
        system = lin.continuous
        index = [system.state_index(name) for name in LQR_STATES]
        n = len(index)
        augmented_a = np.zeros((n + 1, n + 1))
        augmented_a[:n, :n] = system.A[np.ix_(index, index)]
        augmented_a[:n, n] = system.B[index, system.inputs.index("trolley_speed")]
        augmented_b = np.zeros((n + 1, 1))
        augmented_b[n, 0] = 1.0
        self.dt = 1.0 / CONTROL_RATE
        design = control.c2d(control.ss(augmented_a, augmented_b, np.eye(n + 1), 0), self.dt)
        # Weights: a 1 cm swing (offset, or rate over the swing's frequency) costs as much as
        # a 10 cm trolley error, 0.1 m/s of speed, or 0.03 m/s^2 of acceleration.
        swing = 1 / 0.01**2
        q = np.diag(
            [swing, 0.0, swing * (period / (2 * math.pi)) ** 2, 0.0, 1 / 0.1**2, 1 / 0.1**2]
        )
        gain, _, _ = control.dlqr(design.A, design.B, q, np.array([[1 / 0.03**2]]))
        self.gain = np.asarray(gain)[0]
        self.limit = acceleration
        self.speed = 0.0
        self.last: tuple[float, float] | None = None  # time, rate
        self.offset = lin.extra["centre_of_mass_offset"]
        self.zero = np.zeros(n)

    def measured(self, pose, pose_trolley, twist, trolley: float) -> np.ndarray:
        """The design model's state from the node's messages (the bridge standing), less
        :attr:`zero` (the equilibrium at the target)."""
        rotation = quaternion_matrix(pose_trolley.pose.orientation)
        p = pose_trolley.pose.position
        com = np.array([p.x, p.y, p.z]) + rotation @ self.offset
        turn = quaternion_matrix(pose.pose.orientation) @ rotation.T  # the bridge's turn
        v, w = twist.twist.linear, twist.twist.angular
        omega = turn.T @ np.array([w.x, w.y, w.z])
        velocity = turn.T @ np.array([v.x, v.y, v.z]) + np.cross(omega, rotation @ self.offset)
        pitch = math.atan2(rotation[0, 2], rotation[2, 2])
        state = np.array([com[0], pitch, velocity[0], omega[1], trolley])
        return state - self.zero

    def command(self, measured: np.ndarray, now: float) -> float:
        """The trolley speed (m/s) at time ``now`` (s): the last one carried on at the last
        rate over the time that passed, then a new rate."""
        if self.last is not None:
            # A stalled controller (a starved CPU) does not integrate its last rate over the
            # stall: at most two ticks of it.
            self.speed += self.last[1] * min(now - self.last[0], 2.0 * self.dt)
        rate = float(np.clip(-self.gain @ np.append(measured, self.speed), -self.limit, self.limit))
        self.last = (now, rate)
        return self.speed


class AntiSwayController(Node):
    def __init__(self) -> None:
        super().__init__("anti_sway_controller")
        config = self.declare_parameter("crane_config", "").value or str(
            package_data.config_file(package_data.DEFAULT_CRANE_FILE)
        )
        self.crane = cd.load_crane(config)
        travel = self.crane.travel
        self.distance = float(self.declare_parameter("distance", 5.0).value)
        speed = self.declare_parameter("speed", travel.trolley_max_speed or 0.3).value
        accel = self.declare_parameter("acceleration", travel.trolley_max_acceleration or 0.1).value
        self.move = TrapezoidMove(self.distance, float(speed), float(accel))
        self.drum_speed = float(self.declare_parameter("drum_speed", 0.0).value)
        kind = str(self.declare_parameter("shaper", "zvd").value)
        self.use_lqr = bool(self.declare_parameter("lqr", False).value)
        # The shaper's period over the model's (1.0): to see what a period that is off does.
        self.period_scale = float(self.declare_parameter("period_scale", 1.0).value)
        self.wait_for_crane = float(self.declare_parameter("wait_for_crane", WAIT_FOR_CRANE).value)
        self.kind = kind
        self.segment: tuple[TrapezoidMove, float, Shaper | None] = (self.move, 0.0, None)
        self.corrections = 0
        self.trolley_pub = self.create_publisher(Float64, "trolley_speed_cmd", 10)
        self.drum_pub = self.create_publisher(Float64, "drum_speed_cmd", 10)
        self.create_subscription(PoseStamped, "hook_pose", self.on_pose, 10)
        self.create_subscription(PoseStamped, "hook_pose_trolley", self.on_pose_trolley, 10)
        self.create_subscription(TwistStamped, "hook_twist", self.on_twist, 10)
        self.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, 10)
        self.pose: PoseStamped | None = None
        self.pose_trolley: PoseStamped | None = None
        self.twist: TwistStamped | None = None
        self.periods: SwingPeriods | None = None
        self.lqr: SwingLqr | None = None
        self.lqr_until = -math.inf
        self.equilibrium_x = 0.0
        self.equilibrium_pitch = 0.0
        # The centre of mass in the block frame (the LQR's state is the centre of mass's).
        self.crane_offset = cd.Simulator(self.crane, track_equilibrium=False).body.centre_of_mass
        self.started_at: float | None = None
        self.matched_at: float | None = None
        self.start_trolley = 0.0
        self.start_x = 0.0
        self.watch_from = math.inf
        self.watch_period = math.nan
        self.samples: list[tuple[float, float]] = []
        self.fault = ""
        self.result: int | None = None
        self.timer = self.create_timer(1.0 / CONTROL_RATE, self.on_timer)

    # -- inputs: store only ---------------------------------------------------------------
    def on_pose(self, msg: PoseStamped) -> None:
        self.pose = msg

    def on_pose_trolley(self, msg: PoseStamped) -> None:
        self.pose_trolley = msg
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if stamp >= self.watch_from:
            self.samples.append((stamp, msg.pose.position.x - self.start_x))

    def on_twist(self, msg: TwistStamped) -> None:
        self.twist = msg

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if (
                status.name.startswith(self.get_namespace().rstrip("/") + "/crane_node")
                and status.level == DiagnosticStatus.ERROR
            ):
                self.fault = status.message

    # -- the move ---------------------------------------------------------------------------
    def seconds(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def trolley_position(self) -> float:
        """Along the bridge, from the world pose and the trolley-frame pose of one tick."""
        assert self.pose is not None and self.pose_trolley is not None
        rotation = quaternion_matrix(self.pose_trolley.pose.orientation)
        turn = quaternion_matrix(self.pose.pose.orientation) @ rotation.T
        world, relative = self.pose.pose.position, self.pose_trolley.pose.position
        origin = np.array([world.x, world.y, world.z]) - turn @ np.array(
            [relative.x, relative.y, relative.z]
        )
        return float(origin @ turn[:, 0])

    def on_timer(self) -> None:
        if self.fault:
            self.get_logger().error(f"crane fault: {self.fault}")
            self.finish(1)
            return
        if self.pose is None or self.pose_trolley is None or self.twist is None:
            return
        now = self.seconds()
        if self.started_at is None:
            # A command sent before the node's subscription has matched this publisher would
            # be lost: send zeros until both have matched, and for a settling second more.
            matched = (
                self.trolley_pub.get_subscription_count() and self.drum_pub.get_subscription_count()
            )
            if not matched or self.matched_at is None:
                self.matched_at = now if matched else None
            if self.matched_at is None or now - self.matched_at < MATCH_SETTLE:
                self.trolley_pub.publish(Float64(data=0.0))
                self.drum_pub.publish(Float64(data=0.0))
                return
        z = self.pose.pose.position.z
        if self.started_at is None:
            self.start(now, z)
            return
        assert self.periods is not None
        period = self.periods(z)
        trolley = self.trolley_position() - self.start_trolley
        move, began, shaped = self.segment
        t = now - began
        command = move.velocity(t)
        tail = 0.0
        if shaped is not None:
            command = shaped(t, command, period * self.period_scale)
            tail = shaped.impulses.duration(period * self.period_scale) * 1.1
        if t >= move.duration + tail and math.isinf(self.watch_from):
            # The segment is done: correct what the commands' timing left of the distance
            # (a short shaped move), or watch the swing.
            remaining = self.distance - trolley
            if self.use_lqr and self.lqr is None:
                # The LQR takes over: it holds the target and damps the swing for two periods.
                print(f"moved {trolley:.4f} m: the LQR holds {self.distance:g} m", flush=True)
                self.lqr = SwingLqr(self.crane, z, period, self.move.acceleration)
                self.lqr.zero = np.array([self.equilibrium_x, 0.0, 0.0, 0.0, self.distance])
                self.lqr.zero[1] = self.equilibrium_pitch
                self.segment = (TrapezoidMove(0.0, 1.0, 1.0), now, None)
                self.lqr_until = now + LQR_PERIODS * period
            elif self.lqr is not None and now < self.lqr_until:
                pass
            elif (
                self.lqr is None
                and abs(remaining) > POSITION_TOLERANCE
                and self.corrections < MAX_CORRECTIONS
            ):
                print(f"moved {trolley:.4f} m: correcting {remaining:+.4f} m", flush=True)
                self.corrections += 1
                correction = TrapezoidMove(remaining, CORRECTION_SPEED, self.move.acceleration)
                self.segment = (correction, now, None if shaped is None else Shaper(self.kind))
            else:
                self.watch_from = now
                self.watch_period = period
                print(
                    f"moved {trolley:.3f} m in {now - self.started_at:.1f} s "
                    f"({self.corrections} correction(s)); watching the swing for {period:.2f} s",
                    flush=True,
                )
        if self.lqr is not None:
            measured = self.lqr.measured(self.pose, self.pose_trolley, self.twist, trolley)
            command = self.lqr.command(measured, now)
        hoisting = now - self.started_at < self.move.duration
        self.trolley_pub.publish(Float64(data=float(command)))
        self.drum_pub.publish(Float64(data=self.drum_speed if hoisting else 0.0))
        if self.samples and self.samples[-1][0] >= self.watch_from + self.watch_period:
            times, offsets = (np.array(v) for v in zip(*self.samples))
            residual = residual_swing(times, offsets, self.watch_period, self.watch_from)
            print(
                f"residual swing {residual * 1e3:.3f} mm ({self.kind} shaper"
                f"{', LQR' if self.lqr else ''}, hook z {z:.2f} m, trolley moved "
                f"{trolley:.3f} m)",
                flush=True,
            )
            self.finish(0)

    def start(self, now: float, z: float) -> None:
        low, high = z - 1.0, z + 1.0
        if self.drum_speed:
            # The heights the hook passes during the move (12 falls, two drum ends).
            rise = self.drum_speed * self.move.duration * 2 * self.crane.drum.pitch_radius / 12
            low, high = min(z, z + rise) - 1.0, max(z, z + rise) + 1.0
        self.periods = SwingPeriods(self.crane, heights=np.linspace(low, high, 6))
        period = self.periods(z)
        self.start_trolley = self.trolley_position()
        assert self.pose_trolley is not None
        # The equilibrium relative to the trolley (the same at the target), for the LQR.
        rotation = quaternion_matrix(self.pose_trolley.pose.orientation)
        offset = rotation @ self.crane_offset
        self.equilibrium_x = self.pose_trolley.pose.position.x + offset[0]
        self.equilibrium_pitch = math.atan2(rotation[0, 2], rotation[2, 2])
        self.start_x = self.pose_trolley.pose.position.x
        self.started_at = self.seconds()
        shaped = None if self.kind == "none" else Shaper(self.kind)
        self.segment = (self.move, self.started_at, shaped)
        print(
            f"moving the trolley {self.distance:g} m from {self.start_trolley:.3f} m, hook z "
            f"{z:.2f} m, swing period {period:.3f} s, shaper {self.kind}"
            f"{', LQR' if self.use_lqr else ''}, drum {self.drum_speed:g} rad/s",
            flush=True,
        )

    def finish(self, code: int) -> None:
        self.trolley_pub.publish(Float64(data=0.0))
        self.drum_pub.publish(Float64(data=0.0))
        self.timer.cancel()
        self.result = code


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    try:
        node = AntiSwayController()
    except cd.CraneError as exc:
        print(f"anti_sway_controller: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        wall_deadline = time.monotonic() + node.wait_for_crane
        while rclpy.ok() and node.result is None:
            rclpy.spin_once(node, timeout_sec=0.1)
            if node.started_at is None and time.monotonic() > wall_deadline:
                print(
                    f"no crane: nothing on {node.resolve_topic_name('hook_pose')} within "
                    f"{node.wait_for_crane:g} s",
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
