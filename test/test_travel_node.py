"""crane_node with the trolley, the bridge and the hoist brake, through the real rclpy.

The node runs on the tick clock (conftest), with a probe in the same executor that commands the
trolley and the bridge and keeps what the node publishes. Expectations come from the crane file
(its travel limits and brake deceleration) and from the frames' geometry.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from crane_dynamics.interface import messages
from crane_dynamics.recording.reader import load_run
from crane_dynamics.recording.resimulate import resimulate

pytestmark = [pytest.mark.ros, pytest.mark.slow]

DEEP = QoSProfile(depth=500)


class TravelProbe:
    """Commands the trolley and the bridge; keeps both hook poses and the applied speeds."""

    def __init__(self, world):
        self.base = world.probe()
        node = self.base.node
        self.relative: list[PoseStamped] = []
        self.travel: list[JointState] = []
        node.create_subscription(PoseStamped, "hook_pose_trolley", self.relative.append, DEEP)
        node.create_subscription(
            JointState, "crane_node/applied_travel_speed", self.travel.append, DEEP
        )
        self.trolley = node.create_publisher(Float64, "trolley_speed_cmd", 10)
        self.bridge = node.create_publisher(Float64, "bridge_speed_cmd", 10)
        self.emergency_stop = node.create_client(Trigger, "crane_node/emergency_stop")
        self.release_brake = node.create_client(Trigger, "crane_node/release_brake")

    def send(
        self, trolley: float | None = None, bridge: float | None = None, drum: float | None = None
    ) -> None:
        if trolley is not None:
            self.trolley.publish(Float64(data=trolley))
        if bridge is not None:
            self.bridge.publish(Float64(data=bridge))
        if drum is not None:
            self.base.send(drum)

    def pairs(self) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """(stamp ns, world position, trolley-frame position) of the states both topics had."""
        relative = {messages.stamp_to_ns(m.header.stamp): m for m in self.relative}
        out = []
        for pose in self.base.poses:
            stamp = messages.stamp_to_ns(pose.header.stamp)
            if stamp in relative:
                p, q = pose.pose.position, relative[stamp].pose.position
                out.append((stamp, np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z])))
        return out


def test_trolley_command_moves_the_trolley_at_its_speed_within_its_limits(
    world,
    example_crane,
):
    node = world.crane(start_at_equilibrium=True, track_equilibrium=False, diagnostics_rate=10.0)
    probe = TravelProbe(world)
    world.connect(node)
    travel = example_crane.travel
    speed = 0.8 * travel.trolley_max_speed
    # The trolley reaches the speed after speed / a (1.6 s); keep on for 1 s more.
    ramp_s = speed / travel.trolley_max_acceleration
    assert world.spin(
        lambda: len(probe.base.poses) >= 50 * (ramp_s + 1.0) + 5,
        5.0 + 5 * ramp_s,
        every=lambda: probe.send(trolley=speed),
    )
    assert probe.travel and probe.travel[-1].name == ["trolley", "bridge"]
    assert probe.travel[-1].velocity[0] == speed and probe.travel[-1].velocity[1] == 0.0
    pairs = probe.pairs()
    assert len(pairs) >= 40
    # hook_pose (world) = hook_pose_trolley moved by the trolley along x (the bridge at 0).
    offsets = np.array([world_p - rel for _, world_p, rel in pairs])
    np.testing.assert_allclose(offsets[:, 1:], 0.0, atol=1e-9)
    t = np.array([p[0] - pairs[0][0] for p in pairs]) * 1e-9
    steady = t > t[0] + ramp_s + 0.1
    assert steady.sum() >= 20
    rate = np.polyfit(t[steady], offsets[steady, 0], 1)[0]
    assert rate == pytest.approx(speed, rel=1e-6)
    # Beyond the limit: clamped to the crane's trolley_max_speed, and counted.
    count = len(probe.travel)
    assert world.spin(
        lambda: (
            len(probe.travel) > count + 5
            and probe.base.diagnostics
            and "clamped" in probe.base.last_diagnostic()["message"]
        ),
        5.0,
        every=lambda: probe.send(trolley=10.0),
    )
    assert max(m.velocity[0] for m in probe.travel) == travel.trolley_max_speed
    # Non-finite: rejected, counted, never applied.
    for bad in (math.nan, math.inf):
        probe.send(trolley=bad)
    assert world.spin(lambda: probe.base.last_diagnostic()["rejected_nonfinite"] == "2", 3.0)
    assert all(math.isfinite(m.velocity[0]) for m in probe.travel)


def test_stale_travel_commands_stop_the_trolley_and_bridge(world):
    node = world.crane(
        start_at_equilibrium=True,
        track_equilibrium=False,
        command_timeout=0.2,
        diagnostics_rate=10.0,
    )
    probe = TravelProbe(world)
    world.connect(node)
    assert world.spin(
        lambda: probe.travel and probe.travel[-1].velocity[1] == 0.01,
        5.0,
        every=lambda: probe.send(trolley=0.1, bridge=0.01),
    )
    # No more commands: after the timeout (0.2 s = 10 steps of the node's time) both requests
    # are zero. Waited for by its content, not by a count of messages: on a loaded machine
    # the node catches up on several steps a tick, and those before the timeout still apply
    # the last command (it was fresh at their time).
    assert world.spin(lambda: list(probe.travel[-1].velocity) == [0.0, 0.0], 5.0)
    last_moving = max(
        messages.stamp_to_ns(m.header.stamp) for m in probe.travel if list(m.velocity) != [0.0, 0.0]
    )
    first_stopped = min(
        messages.stamp_to_ns(m.header.stamp)
        for m in probe.travel
        if messages.stamp_to_ns(m.header.stamp) > last_moving
    )
    assert list(probe.travel[-1].velocity) == [0.0, 0.0]
    assert 0 < first_stopped - last_moving <= 20_000_000  # at the next step (0.02 s)
    assert world.spin(
        lambda: "trolley_speed_cmd timed out" in probe.base.last_diagnostic()["message"], 3.0
    )
    assert probe.base.last_diagnostic()["level"] == DiagnosticStatus.WARN


def test_slewing_turns_the_world_pose_about_the_vertical_axis(world):
    node = world.crane(start_at_equilibrium=True, track_equilibrium=False)
    probe = TravelProbe(world)
    world.connect(node)
    # Out along the bridge, then turn: world = Rz(angle) (relative + trolley x).
    assert world.spin(
        lambda: len(probe.base.poses) >= 250,
        15.0,
        every=lambda: probe.send(trolley=0.2, bridge=0.012),
    )
    pairs = probe.pairs()
    stamp_ns, world_p, rel = pairs[-1]
    elapsed = (stamp_ns - node.stamp_ns(0)) * 1e-9
    assert math.hypot(world_p[0], world_p[1]) > 0.3
    # Recover the trolley position r and the angle from the two poses of one stamp: the
    # world xy is the trolley-frame xy shifted by r along x and turned by the bridge angle.
    # |world xy| = |rel xy + (r, 0)| and z is unchanged.
    assert world_p[2] == rel[2]
    r = -rel[0] + math.sqrt(world_p[0] ** 2 + world_p[1] ** 2 - rel[1] ** 2)
    angle = math.atan2(world_p[1], world_p[0]) - math.atan2(rel[1], rel[0] + r)
    assert 0.0 < angle < 0.012 * elapsed and 0.0 < r < 0.2 * elapsed
    # The orientations differ by the same turn about z.
    (last,) = [m for m in probe.base.poses if messages.stamp_to_ns(m.header.stamp) == stamp_ns]
    (relative,) = [m for m in probe.relative if messages.stamp_to_ns(m.header.stamp) == stamp_ns]
    q_world, q_rel = last.pose.orientation, relative.pose.orientation
    turned = messages.yawed(angle, (q_rel.x, q_rel.y, q_rel.z, q_rel.w))
    sign = 1.0 if turned[3] * q_world.w >= 0 else -1.0
    np.testing.assert_allclose(
        np.multiply(sign, turned), [q_world.x, q_world.y, q_world.z, q_world.w], atol=1e-9
    )


def test_emergency_stop_brakes_the_drum_and_holds_it(world, example_crane):
    node = world.crane(
        start_at_equilibrium=True,
        track_equilibrium=False,
        drum_max_acceleration=5.0,
        diagnostics_rate=10.0,
    )
    probe = TravelProbe(world)
    world.connect(node)
    joints = probe.base.joints
    assert world.spin(
        lambda: joints and joints[-1].velocity[0] == 1.0, 5.0, every=lambda: probe.send(drum=1.0)
    )
    reply = world.call(probe.emergency_stop, Trigger.Request())
    assert reply.success and "brake engaged" in reply.message
    count = len(joints)
    decel = example_crane.drum.brake_deceleration
    stopping = math.ceil(1.0 / (decel * 0.02))  # steps of 0.02 s from 1 rad/s to rest
    # Commands keep coming; the drum decelerates at the brake's rate and then stays at rest.
    assert world.spin(
        lambda: len(joints) > count + stopping + 25,
        5.0 + 0.05 * stopping,
        every=lambda: probe.send(drum=1.0),
    )
    speeds = np.array([j.velocity[0] for j in joints[count - 1 :]])
    braking = speeds[(speeds > 1e-9) & (speeds < 1.0 - 1e-9)]
    assert braking.size >= 3
    steps = np.diff(speeds[: int(np.argmax(speeds < 1e-12)) + 1])
    np.testing.assert_allclose(steps[steps < -1e-12][:-1], -decel * 0.02, rtol=1e-9)
    assert np.all(speeds[-20:] == 0.0)
    assert world.spin(lambda: "hoist brake engaged" in probe.base.last_diagnostic()["message"], 3.0)
    # Released: the drum follows its command again.
    assert world.call(probe.release_brake, Trigger.Request()).success
    assert world.spin(
        lambda: joints[-1].velocity[0] == 1.0, 5.0, every=lambda: probe.send(drum=1.0)
    )
    assert not world.call(probe.release_brake, Trigger.Request()).success


def test_recorded_travel_and_stop_resimulate_exactly(world, tmp_path):
    path = tmp_path / "run.mcap"
    node = world.crane(record_path=str(path), start_at_equilibrium=True, drum_max_acceleration=2.0)
    probe = TravelProbe(world)
    world.connect(node)
    assert world.spin(
        lambda: len(probe.base.poses) >= 60,
        5.0,
        every=lambda: probe.send(trolley=0.2, bridge=-0.01, drum=0.6),
    )
    assert world.call(probe.emergency_stop, Trigger.Request()).success
    assert world.spin(
        lambda: len(probe.base.poses) >= 100, 5.0, every=lambda: probe.send(trolley=-0.1, drum=0.6)
    )
    node.destroy_node()
    run = load_run(path)
    assert run.trolley_position.max() > 0.05 and run.bridge_angle.min() < -0.005
    assert run.brake_engaged[-1] == 1.0
    assert any(e.get("event") == "emergency_stop" for _, e in run.events)
    assert "/trolley_speed_cmd" in run.scan.topics and "/bridge_speed_cmd" in run.scan.topics
    result = resimulate(path)
    assert result.steps >= 99 and result.states_compared >= 99, result.report()
    assert result.max_difference == 0.0, result.report()
