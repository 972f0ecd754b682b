"""crane_node against the real model, in-process: lift rate, layouts, safety, reset, namespaces.

Every test runs the node on its wall-clock timer in a private context, with a probe node in the
same executor that publishes commands and records what the node publishes. Waits are bounded
by deadlines (conftest.spin_until). Physical expectations are derived from the crane file.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest
import rclpy
from conftest import DEADLINE_SCALE, install_tick_clock, spin_until
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from node_helpers import DEEP, Probe
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64, Int32
from std_srvs.srv import Trigger

import crane_dynamics as cd
from crane_dynamics.interface import messages
from crane_dynamics.node.crane_node import CraneNode

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def stamp_s(msg) -> float:
    return messages.stamp_to_ns(msg.header.stamp) * 1e-9


def rise_rate_per_drum_speed(crane) -> float:
    """Hook rise per unit drum speed (m/rad): each drum end winds r per radian, shared by the
    falls (spans joining the block to the trolley or drum)."""
    on_block = {p.id for p in crane.pulleys if p.on_block}
    on_block |= {a.id for a in crane.anchors if a.on_block}
    nodes = (crane.reeving.start, *crane.pulley_ids, crane.reeving.end)
    falls = sum((a in on_block) != (b in on_block) for a, b in zip(nodes[:-1], nodes[1:]))
    return len(crane.drum.ends) * crane.drum.pitch_radius / falls


# ------------------------------------------------------------------------------ the lift run

LIFT = dict(start_at_equilibrium=True, track_equilibrium=False, drum_max_acceleration=5.0)
LIFT_SPEED = 1.0  # rad/s


@pytest.fixture(scope="module")
def lift_run():
    """One 2.4 s lift at 1 rad/s, shared by the tests that look at its messages (the node on
    the tick clock, conftest)."""
    with pytest.MonkeyPatch.context() as monkeypatch:
        install_tick_clock(monkeypatch)
        yield from _lift_run()


def _lift_run():
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    try:
        probe = Probe(context)
        node = CraneNode(
            context=context, parameter_overrides=[Parameter(k, value=v) for k, v in LIFT.items()]
        )
        executor.add_node(probe.node)
        executor.add_node(node)
        start = time.monotonic()
        # Discovery before the first tick, so that the probe sees every step from step 0.
        deadline = start + 5.0
        while (
            time.monotonic() < deadline
            and node._pubs["~/applied_drum_speed"].get_subscription_count() == 0
        ):
            time.sleep(0.005)
        spin_until(
            executor, lambda: len(probe.poses) >= 120, 10.0, every=lambda: probe.send(LIFT_SPEED)
        )
        sim = node._steps * node._dt
        # Stop stepping, then collect the messages still in flight.
        node._tick_timer.cancel()
        spin_until(
            executor,
            lambda: (
                len(probe.poses) == len(probe.joints) == len(probe.tensions)
                and len(probe.applied) >= node._steps
                and len(probe.markers) >= (len(probe.poses) + 4) // 5
            ),
            2.0,
        )
        yield {
            "probe": probe,
            "node": node,
            "sim": sim,
            "epoch_ns": node.time.epoch_ns,
            "step_ns": node._step_ns,
        }
        executor.remove_node(node)
        node.destroy_node()
        probe.node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_command_stream_lifts_hook_at_the_drum_kinematic_rate(lift_run, example_crane):
    probe = lift_run["probe"]
    assert len(probe.poses) == len(probe.joints)
    # Keep the poses where the drum turns at the commanded speed (after its 0.2 s ramp).
    steady = [
        (stamp_s(p), p.pose.position.z)
        for p, j in zip(probe.poses, probe.joints)
        if abs(j.velocity[0] - LIFT_SPEED) < 1e-9
    ]
    assert len(steady) >= 60, "the drum did not reach the commanded speed for 1.2 s"
    t, z = np.array(steady).T
    rate = np.polyfit(t - t[0], z, 1)[0]
    expected = LIFT_SPEED * rise_rate_per_drum_speed(example_crane)  # 0.1083 m/s
    # 1 %: the block's vertical bounce modulates the instantaneous rate by < 0.3 %, and the
    # fleet angles and the helix lead change the winding by < 0.01 %; averaged over > 1.2 s.
    assert rate == pytest.approx(expected, rel=0.01)


def test_tensions_and_joint_states_have_the_documented_layout(lift_run, example_crane):
    probe = lift_run["probe"]
    names = ["drum"] + [f"pulley_{p}" for p in example_crane.pulley_ids]
    for joints, tensions in zip(probe.joints, probe.tensions):
        assert joints.name == names
        assert len(joints.position) == len(joints.velocity) == len(names)
        assert messages.span_names_from_layout(tensions) == example_crane.span_names
        assert len(tensions.data) == len(example_crane.span_names)
        assert all(map(math.isfinite, [*joints.position, *joints.velocity, *tensions.data]))
    # Markers at marker_rate (10 Hz): every 5th state of 50 Hz, each showing a published state.
    assert len(probe.markers) == pytest.approx(len(probe.poses) / 5, abs=2)
    pose_stamps = {messages.stamp_to_ns(p.header.stamp) for p in probe.poses}
    for array in probe.markers:
        (rope,) = [m for m in array.markers if m.ns == "rope"]
        assert messages.stamp_to_ns(rope.header.stamp) in pose_stamps
        assert len(rope.points) == 2 * len(example_crane.span_names)


def test_tensions_equal_the_core_model_for_the_applied_commands(lift_run, example_crane):
    """Re-simulate from the applied commands: the model is deterministic, so equal to 1e-12."""
    probe, step_ns, epoch = lift_run["probe"], lift_run["step_ns"], lift_run["epoch_ns"]
    applied = [(messages.stamp_to_ns(m.header.stamp), m.velocity[0]) for m in probe.applied]
    assert applied[0][0] == epoch, "the probe missed the first steps"
    assert [s for s, _ in applied] == [epoch + k * step_ns for k in range(len(applied))]
    crane = example_crane
    sim = cd.Simulator(crane, track_equilibrium=False)
    sim.set_drum_limits(max_speed=crane.drum.max_speed, max_acceleration=5.0)
    sim.reset(at_equilibrium=True)
    expected = {}
    for k, (_, command) in enumerate(applied):
        state = sim.step(command, step_ns * 1e-9)
        expected[epoch + (k + 1) * step_ns] = state
    compared = 0
    for joints, tensions in zip(probe.joints, probe.tensions):
        state = expected.get(messages.stamp_to_ns(joints.header.stamp))
        if state is None:
            continue
        assert joints.position[0] == pytest.approx(state.drum_angle, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(tensions.data, state.span_tensions, rtol=1e-12)
        compared += 1
    assert compared >= 100
    # The lift tensions are the weight shared by 12 falls, within friction (eta = 0.98 per
    # sheave gives a spread of about 1.02^6 = 13 % around the mean).
    mean = np.mean(probe.tensions[-1].data)
    weight_share = crane.total_mass * crane.gravity / 12
    assert mean == pytest.approx(weight_share, rel=0.02)


# --------------------------------------------------------------------------------- safety


def test_stale_command_ramps_the_drum_to_a_stop_with_warn(world):
    node = world.crane(command_timeout=0.3, drum_max_acceleration=5.0, diagnostics_rate=10.0)
    probe = world.probe()
    world.connect(node)
    assert world.spin(
        lambda: len(probe.joints) > 0 and probe.joints[-1].velocity[0] == 1.0,
        5.0,
        every=lambda: probe.send(1.0),
    )
    assert world.spin(lambda: abs(probe.joints[-1].velocity[0]) < 1e-9, 3.0)
    # The last command to arrive (commands sent before the first wait ended may still have
    # been in flight then): the timeout counts from its receipt.
    received_ns = node._drum.command.received_ns
    timeout_ns = 0.3e9
    for msg in probe.applied:
        step_start = messages.stamp_to_ns(msg.header.stamp) - node.time.epoch_ns
        if step_start - received_ns > timeout_ns:
            assert msg.velocity[0] == 0.0
        elif step_start >= received_ns:
            assert msg.velocity[0] == 1.0
    # The stop is a ramp at the drum's acceleration limit (5 rad/s^2: 0.2 s from 1 rad/s).
    speeds = [j.velocity[0] for j in probe.joints]
    falling = [s for s in speeds[speeds.index(1.0) :] if 1e-9 < s < 1.0]
    assert len(falling) >= 5
    assert world.spin(lambda: "timed out" in probe.last_diagnostic()["message"], 2.0)
    assert probe.last_diagnostic()["level"] == DiagnosticStatus.WARN


def test_commands_slower_than_the_timeout_warn_and_show_their_rate(world):
    # ros2 topic pub without -r: commands further apart than command_timeout.
    node = world.crane(command_timeout=0.2, diagnostics_rate=10.0)
    probe = world.probe()
    world.connect(node)
    probe.send(0.5)
    assert world.spin(
        lambda: probe.diagnostics and "timed out" in probe.last_diagnostic()["message"], 5.0
    )
    assert float(probe.last_diagnostic()["command_rate"]) > 0.0
    probe.send(0.5)
    assert world.spin(
        lambda: "came after command_timeout" in probe.last_diagnostic()["message"], 5.0
    )
    status = probe.last_diagnostic()
    assert status["level"] == DiagnosticStatus.WARN
    assert status["late_commands"] == "1"
    assert "1 command(s) came after command_timeout (0.2 s)" in status["message"]
    # Two commands in the last 5 s of simulated time.
    assert 0.0 < float(status["command_rate"]) <= 2.0 / 0.2


def test_non_finite_commands_are_rejected_and_counted(world):
    node = world.crane(diagnostics_rate=10.0)
    probe = world.probe()
    world.connect(node)
    assert world.spin(
        lambda: probe.applied and probe.applied[-1].velocity[0] == 0.5,
        5.0,
        every=lambda: probe.send(0.5),
    )
    for bad in (math.nan, math.inf, -math.inf):
        probe.send(bad)
    assert world.spin(
        lambda: probe.diagnostics and probe.last_diagnostic()["rejected_nonfinite"] == "3", 3.0
    )
    assert probe.last_diagnostic()["level"] == DiagnosticStatus.WARN
    assert "non-finite" in probe.last_diagnostic()["message"]
    assert all(math.isfinite(m.velocity[0]) for m in probe.applied)
    assert probe.applied[-1].velocity[0] == 0.5  # the last good command still applies
    assert all(math.isfinite(p.pose.position.z) for p in probe.poses)


def test_command_publishers_the_node_cannot_hear_are_reported(world):
    """A controller whose commands never arrive (a best-effort publisher against the reliable
    subscription, or another message type) is named in the diagnostics; a matching one is
    not. The graph stands in for rclpy's per-wait QoS-event handlers."""
    node = world.crane(diagnostics_rate=10.0)
    probe = world.probe()
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    probe.node.create_publisher(Float64, "drum_speed_cmd", best_effort)
    # Another type on a topic needs another participant (Fast DDS refuses it in one).
    other = Context()
    rclpy.init(context=other)
    try:
        stranger = rclpy.create_node("stranger", context=other)
        stranger.create_publisher(Int32, "trolley_speed_cmd", 10)
        world.connect(node)

        def reported() -> bool:
            # Both named: the graph may hold an endpoint before its node's name.
            return (
                bool(probe.diagnostics)
                and probe.last_diagnostic()["unheard_command_publishers"] == "2"
                and "/stranger" in probe.last_diagnostic()["message"]
                and "/probe" in probe.last_diagnostic()["message"]
            )

        assert world.spin(reported, 5.0)
        status = probe.last_diagnostic()
        stranger.destroy_node()
    finally:
        rclpy.try_shutdown(context=other)
    assert status["level"] == DiagnosticStatus.WARN
    assert "/probe publishes /drum_speed_cmd with an incompatible QoS" in status["message"]
    assert (
        "/stranger publishes /trolley_speed_cmd as std_msgs/msg/Int32, not std_msgs/msg/Float64"
    ) in status["message"]
    assert "bridge_speed_cmd" not in status["message"]
    assert len(node._unheard_logged) == 2  # each logged once, whatever the rate


def test_a_topic_alone_is_filled_and_published_for_its_subscriber(world):
    """The node fills only the messages someone takes: a listener to the static pose and the
    odometry alone gets both every period (the other state topics have no subscriber), and
    they agree with each other's frame of the same state: a finite static pose near the
    block's (the crane starts at rest at its equilibrium, the drum held)."""
    # A namespace of its own: no other test's subscriber (still being unmatched) can listen.
    node = world.crane(namespace="/alone", start_at_equilibrium=True)
    listener = rclpy.create_node("lone_listener", namespace="/alone", context=world.context)
    static: list[PoseStamped] = []
    odometry: list[Odometry] = []
    listener.create_subscription(PoseStamped, "static_pose", static.append, DEEP)
    listener.create_subscription(Odometry, "hook_odom", odometry.append, DEEP)
    world.add(listener)
    assert node._pubs["hook_pose"].get_subscription_count() == 0
    assert world.spin(lambda: len(static) >= 5 and len(odometry) >= 5, 5.0)
    last = static[-1].pose.position
    hook = odometry[-1].pose.pose.position
    assert all(math.isfinite(v) for v in (last.x, last.y, last.z))
    assert math.dist((last.x, last.y, last.z), (hook.x, hook.y, hook.z)) < 1e-3


def test_the_ticks_time_in_publish_is_a_part_of_the_tick_and_zero_unheard(world):
    """``stats.publish_s`` (the benchmark's and the diagnostics' split of a tick's latency)
    is the time in rclpy's publish: zero while no one listens (nothing is published), and
    once someone does, more than zero in a tick that published and never more than the
    tick's own wall time, which contains it. ``stats.start_delay_s``, from the last
    boundary a tick is due for to its start, is within one step: a later boundary would be
    due too."""
    node = world.crane(namespace="/timed")
    assert world.spin(lambda: node.stats.ticks >= 5, 5.0)
    assert len(node.stats.publish_s) == len(node.stats.tick_s)
    assert all(0.0 <= delay < node._dt for delay in node.stats.start_delay_s)
    assert set(node.stats.publish_s) == {0.0}
    listener = rclpy.create_node("timed_listener", namespace="/timed", context=world.context)
    poses: list[PoseStamped] = []
    listener.create_subscription(PoseStamped, "hook_pose", poses.append, DEEP)
    world.add(listener)
    ticks = node.stats.ticks
    assert world.spin(lambda: len(poses) >= 5 and node.stats.ticks >= ticks + 5, 5.0)
    heard = list(zip(node.stats.publish_s, node.stats.tick_s))[-5:]
    assert all(0.0 < publishing <= tick for publishing, tick in heard), heard


def test_commands_beyond_the_limit_are_clamped(world, example_crane):
    node = world.crane(diagnostics_rate=10.0, drum_max_acceleration=10.0)
    probe = world.probe()
    world.connect(node)
    limit = example_crane.drum.max_speed
    assert world.spin(
        lambda: probe.joints and probe.joints[-1].velocity[0] == limit,
        5.0,
        every=lambda: probe.send(5 * limit),
    )
    assert max(m.velocity[0] for m in probe.applied) == limit
    assert world.spin(
        lambda: probe.diagnostics and "clamped" in probe.last_diagnostic()["message"], 2.0
    )


def test_load_mass_changes_at_run_time_and_tensions_follow(world, example_crane):
    node = world.crane(load_mass=50000.0, start_at_equilibrium=True, track_equilibrium=False)
    probe = world.probe()
    world.connect(node)
    assert world.spin(lambda: len(probe.tensions) >= 60, 5.0)
    before = np.mean([sum(m.data) for m in probe.tensions[-50:]])
    client = AsyncParameterClient(probe.node, "crane_node")
    assert client.wait_for_services(timeout_sec=5.0)
    refused = client.set_parameters([Parameter("load_mass", value=-3.0)])
    assert world.spin(refused.done, 5.0)
    assert not refused.result().results[0].successful
    assert "load_mass" in refused.result().results[0].reason
    future = client.set_parameters([Parameter("load_mass", value=100000.0)])
    assert world.spin(future.done, 5.0) and future.result().results[0].successful
    count = len(probe.tensions)
    assert world.spin(lambda: len(probe.tensions) >= count + 60, 5.0)
    after = np.mean([sum(m.data) for m in probe.tensions[-50:]])
    # At rest the falls carry the weight: the sum of tensions scales with block + load mass.
    # 2 %: the block bounces after the step change (< 2 % peak), averaged over 1 s.
    block = example_crane.block.mass
    assert after / before == pytest.approx((block + 100000.0) / (block + 50000.0), rel=0.02)


def test_reset_returns_to_the_start_and_waits_for_a_new_command(world, example_crane):
    node = world.crane(drum_max_acceleration=5.0)
    probe = world.probe()
    world.connect(node)
    start_z = example_crane.block.start_position[2]
    assert world.spin(
        lambda: probe.poses and probe.poses[-1].pose.position.z > start_z + 0.03,
        5.0,
        every=lambda: probe.send(1.2),
    )
    world.spin(lambda: False, 0.1)  # let the commands in flight arrive: the controller stopped
    response = world.call(probe.reset, Trigger.Request())
    assert response.success, response.message
    count = len(probe.poses)
    assert world.spin(lambda: len(probe.poses) >= count + 10, 3.0)
    after = probe.poses[count:]
    # Right after the reset the block is at the start, at rest, with the drum stopped: the
    # command from before the reset does not restart it.
    assert after[0].pose.position.z == pytest.approx(start_z, abs=1e-3)
    since_reset = [j for j in probe.joints if stamp_s(j) >= stamp_s(after[0])]
    assert len(since_reset) >= 9
    assert all(abs(j.velocity[0]) < 1e-9 for j in since_reset)
    # Stamps go on increasing through the reset.
    stamps = [stamp_s(p) for p in probe.poses]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))


def test_model_fault_stops_the_drum_with_error_and_reset_recovers(world, example_crane):
    # Start 0.2 m below the two-block limit (rims 0.3 m apart at z = -1.605) and hoist.
    node = world.crane(
        start_position=[0.0, 0.0, -1.8],
        drum_max_acceleration=5.0,
        diagnostics_rate=10.0,
        track_equilibrium=False,
    )
    probe = world.probe()
    world.connect(node)
    assert world.spin(
        lambda: probe.diagnostics and probe.last_diagnostic()["level"] == DiagnosticStatus.ERROR,
        6.0,
        every=lambda: probe.send(1.2),
    )
    status = probe.last_diagnostic()
    assert status["fault"] == "two_block" and "two_block" in status["message"]
    # Halted: no more state messages, but the node serves its reset.
    count = len(probe.poses)
    world.spin(lambda: False, 0.2)
    assert len(probe.poses) == count
    assert all(p.pose.position.z < -1.59 for p in probe.poses)
    response = world.call(probe.reset, Trigger.Request())
    assert response.success and "two_block" in response.message
    assert world.spin(
        lambda: (
            len(probe.poses) > count + 5
            and probe.last_diagnostic()["level"] != DiagnosticStatus.ERROR
        ),
        3.0,
    )
    assert probe.poses[count].pose.position.z == pytest.approx(-1.8, abs=1e-3)


def test_a_non_finite_state_halts_the_node_before_it_reaches_a_topic(world):
    # A model that returns a NaN tension from its 10th step on (the compiled step would fault
    # itself; this is the node's own guard): the node halts with ERROR non_finite, and every
    # tension that went out is finite.
    class NanFromStepTen(cd.Simulator):
        steps = 0

        def step(self, *args, **kwargs):
            state = super().step(*args, **kwargs)
            NanFromStepTen.steps += 1
            if NanFromStepTen.steps < 10:
                return state
            tensions = state.span_tensions.copy()
            tensions[3] = math.nan
            return dataclasses.replace(state, span_tensions=tensions)

    node = world.crane(
        simulator_factory=NanFromStepTen, track_equilibrium=False, diagnostics_rate=10.0
    )
    probe = world.probe()
    world.connect(node)
    assert world.spin(
        lambda: probe.diagnostics and probe.last_diagnostic()["level"] == DiagnosticStatus.ERROR,
        6.0,
        every=lambda: probe.send(0.2),
    )
    assert probe.last_diagnostic()["fault"] == "non_finite"
    assert node._fault is not None and node._steps >= 9
    world.spin(lambda: False, 0.2)
    assert probe.tensions and all(np.isfinite(list(m.data)).all() for m in probe.tensions)
    assert len(probe.tensions) <= 9


def test_markers_are_built_only_while_someone_listens_and_then_at_marker_rate(world):
    # Markers are the costliest message: without a subscriber (and no recording) the node
    # does not build them; with one, one in marker_every publish periods (10 Hz of 50 Hz).
    # A namespace of its own: no subscriber of an earlier test can still be matched.
    node = world.crane("/markers_gated", track_equilibrium=False)
    built = []
    original = node._builder.markers
    node._builder.markers = lambda state, stamp: built.append(stamp) or original(state, stamp)
    assert world.spin(lambda: node._publishes >= 25, 10.0)
    assert built == []
    probe = world.probe("/markers_gated")
    deadline = time.monotonic() + 5.0 * DEADLINE_SCALE
    while node._pubs["markers"].get_subscription_count() == 0 and time.monotonic() < deadline:
        world.spin(lambda: False, 0.01)
    start = node._publishes
    assert world.spin(lambda: node._publishes >= start + 50 and len(probe.markers) >= 9, 10.0)
    periods = node._publishes - start
    assert abs(len(built) - periods / 5) <= 1
    stamps = sorted(messages.stamp_to_ns(s) for s in built)
    assert {b - a for a, b in zip(stamps, stamps[1:])} == {5 * node._step_ns}


# ---------------------------------------------------------------------------- side by side


def test_two_cranes_run_in_two_namespaces(world, example_crane):
    one, two = world.crane("/crane1"), world.crane("/crane2")
    probe1, probe2 = world.probe("/crane1"), world.probe("/crane2")
    world.connect(one)
    world.connect(two)
    start_z = example_crane.block.start_position[2]
    assert one.get_fully_qualified_name() == "/crane1/crane_node"
    assert world.spin(
        lambda: (
            probe1.poses
            and probe1.poses[-1].pose.position.z > start_z + 0.01
            and len(probe2.joints) > 20
        ),
        5.0,
        every=lambda: probe1.send(1.2),
    )
    assert all(abs(j.velocity[0]) < 1e-9 for j in probe2.joints)
    assert all(p.pose.position.z < start_z + 0.005 for p in probe2.poses)
    assert world.call(probe2.reset, Trigger.Request()).success


def test_published_clock_starts_at_zero_and_stamps_the_states(world):
    """With publish_clock the simulation has its own clock from 0, and every state is
    stamped with a time that clock showed (the rate is tested on a controlled clock in
    test_node_time.py)."""
    node = world.crane(
        publish_clock=True, real_time_factor=4.0, track_equilibrium=False, marker_rate=0.0
    )
    probe = world.probe()
    world.connect(node)
    assert world.spin(lambda: len(probe.clock) > 20 and len(probe.poses) > 20, 5.0)
    assert messages.stamp_to_ns(probe.clock[0].clock) < 5e9
    clock_times = {messages.stamp_to_ns(c.clock) for c in probe.clock}
    stamps = [messages.stamp_to_ns(p.header.stamp) for p in probe.poses]
    assert set(s for s in stamps if s <= max(clock_times)) <= clock_times
