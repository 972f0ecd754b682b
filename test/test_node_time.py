"""crane_node's time keeping: steps are due by elapsed monotonic time (no drift however late
the ticks are), and with use_sim_time the node follows an external /clock.
"""

from __future__ import annotations

import random

import numpy as np
import pytest
from crane_helpers import make_state
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from crane_dynamics.interface import messages
from crane_dynamics.node import crane_node
from crane_dynamics.node.crane_node import CraneNode

pytestmark = pytest.mark.ros


class FakeSimulator:
    """Stands in for the model where only the node's scheduling is under test."""

    max_trolley_speed = 0.25
    max_bridge_speed = 0.015
    brake_engaged = False

    def __init__(self, crane, track_equilibrium=True):
        self.state = make_state(crane)
        self.steps = 0

    def reset(self, hook_position=None, at_equilibrium=False):
        return self.state

    def step(self, drum_speed, dt, trolley_speed=0.0, bridge_speed=0.0):
        self.steps += 1
        return self.state

    def set_drum_limits(self, max_speed=None, max_acceleration=None):
        pass

    def set_load_mass(self, mass):
        pass


def test_late_ticks_catch_up_and_never_accumulate_drift(ros_context, monkeypatch):
    clock = {"ns": 10**12}
    monkeypatch.setattr(crane_node.time, "monotonic_ns", lambda: clock["ns"])
    node = CraneNode(
        context=ros_context,
        simulator_factory=FakeSimulator,
        parameter_overrides=[Parameter("marker_rate", value=0.0)],
    )
    try:
        start = clock["ns"]
        rng = random.Random(7)
        # Five simulated minutes of ticks, each 20 ms plus 0-15 ms of lateness, some very late
        # (up to 5 periods): after every tick the node has made exactly the steps due.
        for _ in range(20000):
            late = rng.choice((0, 1, 5, 15, 15, 100)) * 1_000_000 * rng.random()
            clock["ns"] += 20_000_000 + int(late)
            node._on_tick()
            elapsed = clock["ns"] - start
            assert node._steps == elapsed // 20_000_000
            if clock["ns"] - start > 300e9:
                break
        assert node._sim.steps == node._steps
        assert node.stats.missed_periods > 0 and node.stats.dropped_s == 0.0
    finally:
        node.destroy_node()


def test_publish_clock_runs_at_the_real_time_factor(ros_context, monkeypatch):
    """On a controlled monotonic clock: at real_time_factor 4, every 20 ms of wall time makes
    80 ms of simulated time, exactly, and the published clock is that time from 0."""
    clock = {"ns": 10**12}
    monkeypatch.setattr(crane_node.time, "monotonic_ns", lambda: clock["ns"])
    node = CraneNode(
        context=ros_context,
        simulator_factory=FakeSimulator,
        parameter_overrides=[
            Parameter("marker_rate", value=0.0),
            Parameter("publish_clock", value=True),
            Parameter("real_time_factor", value=4.0),
        ],
    )
    published: list[int] = []
    real_publish = node._publish

    def capture(name, msg):
        if name == "/clock":
            published.append(messages.stamp_to_ns(msg.clock))
        real_publish(name, msg)

    monkeypatch.setattr(node, "_publish", capture)
    try:
        for tick in range(1, 51):  # one wall second in 20 ms ticks
            clock["ns"] += 20_000_000
            node._on_tick()
            assert node._steps * node._step_ns == tick * 80_000_000
        assert published == [k * 20_000_000 for k in range(1, 201)]
    finally:
        node.destroy_node()


def test_use_sim_time_follows_an_external_clock(world):
    node = world.crane(use_sim_time=True, diagnostics_rate=10.0, track_equilibrium=False)
    probe = world.probe()
    world.connect(node)
    clock_pub = probe.node.create_publisher(Clock, "/clock", 10)
    # No clock yet: the node waits, and says so.
    assert world.spin(lambda: probe.diagnostics, 3.0)
    assert "waiting for /clock" in probe.last_diagnostic()["message"]
    assert probe.last_diagnostic()["level"] == DiagnosticStatus.WARN
    assert not probe.poses
    now = {"ns": 5_000_000_000}

    def advance():  # an external clock at 2 ms per spin: not the wall clock's pace
        now["ns"] += 2_000_000
        clock_pub.publish(Clock(clock=messages.stamp_from_ns(now["ns"])))

    assert world.spin(lambda: len(probe.poses) >= 20, 10.0, every=advance)
    stamps = np.array([messages.stamp_to_ns(p.header.stamp) for p in probe.poses])
    # Stamps are on the external clock, 20 ms apart, and never ahead of it.
    assert stamps[0] >= 5_000_000_000
    assert set(np.diff(stamps)) == {20_000_000}
    assert stamps[-1] <= now["ns"]
    # The clock stops (a paused bag): diagnostics say so once it stood still for 2 s (with
    # diagnostics at 10 Hz, within 2.1 s of wall time on an idle machine).
    assert world.spin(lambda: "/clock stopped" in probe.last_diagnostic()["message"], 3.0)
    status = probe.last_diagnostic()
    assert status["level"] == DiagnosticStatus.WARN
    assert f"/clock stopped at {now['ns'] * 1e-9:.3f} s: no new time for " in status["message"]


def test_several_internal_steps_per_publish_period(ros_context, monkeypatch):
    clock = {"ns": 10**12}
    monkeypatch.setattr(crane_node.time, "monotonic_ns", lambda: clock["ns"])
    node = CraneNode(
        context=ros_context,
        simulator_factory=FakeSimulator,
        parameter_overrides=[
            Parameter("internal_step", value=0.005),
            Parameter("marker_rate", value=0.0),
        ],
    )
    try:
        for _ in range(40):
            clock["ns"] += 20_000_000
            node._on_tick()
        # 0.8 s: 160 model steps of 5 ms, published every 4th (50 Hz).
        assert node._sim.steps == 160 and node._publishes == 40
        assert node.stats.missed_periods == 0
    finally:
        node.destroy_node()
