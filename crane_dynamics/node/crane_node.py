"""``crane_node``: the ROS 2 adapter between speed commands and the crane model.

This module owns the node's behaviour over time: when the model steps, which commands each
step uses (drum, trolley and bridge speeds, each with the same timeout, clamping and rejection
of non-finite values), what happens on a model fault, the reset and emergency-stop services,
run-time parameter changes, diagnostics, and the process entry point
:func:`main`. It does no physics (that is :class:`crane_dynamics.Simulator`) and builds no
message itself (that is :mod:`crane_dynamics.interface.messages`), and writes no file: with
``record_path`` set it hands its states to a recorder built by the ``recorder_factory`` it was
given (:mod:`crane_dynamics.interface.recorder`; the ``crane_node`` executable passes the
recording tools' factory), never importing the recording tools itself.

Timing: one steady-clock timer steps the model in fixed ``internal_step`` steps. The number
of steps due is computed from a monotonic start time (``(now - start) * real_time_factor``),
never by adding up timer periods, so simulated time cannot drift from the wall clock; a late
tick catches up. With ``use_sim_time`` and no ``publish_clock``, the steps follow the ROS
clock instead (e.g. ``/clock`` from a bag or another simulator). Callbacks only store
commands; everything else happens on the tick.
"""

from __future__ import annotations

import collections
import functools
import gc
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSCompatibility, qos_check_compatible
from rclpy.qos_overriding_options import QoSOverridingOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

import crane_dynamics
from crane_dynamics import drive
from crane_dynamics.errors import ConfigError, CraneError, CraneFault, RecordingError
from crane_dynamics.interface import messages, tf, topics, urdf
from crane_dynamics.interface.format import (
    EMERGENCY_STOP_EVENT,
    EQUILIBRIUM_EVERY_STEP,
    EQUILIBRIUM_OFF,
    RELEASE_BRAKE_EVENT,
)
from crane_dynamics.interface.qos import STATE as STATE_QOS
from crane_dynamics.interface.rclpy_qos import to_rclpy
from crane_dynamics.interface.recorder import (
    Recorder,
    RecorderFactory,
    RecordingRequest,
    SimulatorSetup,
)
from crane_dynamics.model.config import Crane, with_load_mass
from crane_dynamics.model.kernel_cache import cold_start_notice
from crane_dynamics.model.simulator import Simulator
from crane_dynamics.model.state import CraneState
from crane_dynamics.model.yaml_source import YamlSourceError, read_text
from crane_dynamics.node.parameters import NodeSettings, check_runtime_update, declare_and_read

# A tick never steps more than this much simulated time: beyond it the node is overloaded
# (or was suspended) and drops the time instead of freezing the executor while catching up.
MAX_CATCH_UP_S = 1.0
# Throttle for repeated warnings (clamped or rejected commands), seconds.
WARN_THROTTLE_S = 5.0
# Tick durations kept for the figures in diagnostics and the benchmark.
TIMING_WINDOW = 3000
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"  # rmw's name for an endpoint's undiscovered node


@dataclass
class _Command:
    value: float
    received_ns: int  # node simulation time at receipt


@dataclass
class _SpeedInput:
    """One speed command channel (drum, trolley or bridge): its topic, limit and counters."""

    name: str
    topic: topics.Topic
    unit: str
    limit: float
    command: _Command | None = None
    applied: float = 0.0
    clamped: int = 0
    rejected: int = 0

    def for_step(self, step_start_ns: int, timeout_s: float) -> float:
        """The value a step starting at ``step_start_ns`` uses: the last command clamped to the
        limit, or zero without one or once it is older than ``timeout_s`` (the model then
        ramps the drive to a stop within its acceleration limit)."""
        command = self.command
        if command is None or step_start_ns - command.received_ns > timeout_s * 1e9:
            return 0.0
        return max(-self.limit, min(self.limit, command.value))


@dataclass
class _Fault:
    code: str
    message: str
    sim_ns: int


class TickStats:
    """Timing of the ticks: work per tick, model step time, latency, missed publish periods.

    ``latency_s`` is, for each published state, the wall time from its publish period's
    boundary (when it became due) to the end of its publication. ``tick_cpu_s`` is
    the tick's CPU time in its thread: what the tick costs, apart from the time it waited
    (preempted on a busy machine, or blocked in the middleware). ``publish_s`` is the wall
    time a tick spent inside rclpy's ``publish`` (the middleware's write to each matched
    subscriber), and ``start_delay_s`` the wall time from the last boundary due to the tick's
    start (the executor's wake-up), so that a latency can be told apart into the executor's,
    the model's and the middleware's.
    """

    def __init__(self, window: int = TIMING_WINDOW):
        self.tick_s: collections.deque[float] = collections.deque(maxlen=window)
        self.tick_cpu_s: collections.deque[float] = collections.deque(maxlen=window)
        self.step_s: collections.deque[float] = collections.deque(maxlen=window)
        self.latency_s: collections.deque[float] = collections.deque(maxlen=window)
        self.publish_s: collections.deque[float] = collections.deque(maxlen=window)
        self.start_delay_s: collections.deque[float] = collections.deque(maxlen=window)
        self.publishing = 0.0  # the running tick's time in publish so far
        self.ticks = 0
        self.commands = 0
        self.missed_periods = 0
        self.dropped_s = 0.0

    def percentile_ms(self, which: str, q: float) -> float:
        data = sorted(getattr(self, which))
        if not data:
            return 0.0
        return 1e3 * data[min(len(data) - 1, int(q / 100.0 * len(data)))]


class CraneNode(Node):
    """The crane simulation node. See docs/node.md for the interface.

    ``simulator_factory`` builds the model from the crane (default: :class:`Simulator`);
    ``recorder_factory`` builds the recorder when ``record_path`` is set (without one, a
    ``record_path`` is reported as an error in diagnostics and the node runs unrecorded);
    keyword arguments are passed to :class:`rclpy.node.Node` (context, namespace,
    parameter_overrides, cli_args, ...). Raises ConfigError for a bad parameter or crane.
    """

    def __init__(
        self,
        node_name: str = "crane_node",
        *,
        simulator_factory: Callable[..., Any] | None = None,
        recorder_factory: RecorderFactory | None = None,
        **node_kwargs: Any,
    ):
        super().__init__(node_name, **node_kwargs)
        self._recorder_factory = recorder_factory
        try:
            self._setup(simulator_factory or Simulator)
        except BaseException:
            self.destroy_node()
            raise

    # ---------------------------------------------------------------------------- set-up

    def _setup(self, simulator_factory: Callable[..., Any]) -> None:
        notice = cold_start_notice()
        if notice is not None:
            # Minutes without a topic (loading the crane checks it with the kernels): say
            # why. `crane-dynamics compile` does it ahead.
            self.get_logger().info(notice)
        settings, crane = declare_and_read(self)
        self.settings: NodeSettings = settings
        self.crane: Crane = crane
        self._sim = simulator_factory(crane, track_equilibrium=settings.track_equilibrium)
        self._sim.set_drum_limits(
            max_speed=settings.drum_max_speed, max_acceleration=settings.drum_max_acceleration
        )
        self._state: CraneState = self._reset_model()
        prefix = settings.frame_prefix
        self._builder = messages.StateMessages(
            crane,
            prefix + settings.frame_id,
            prefix + settings.block_frame_id,
            prefix + settings.trolley_frame_id,
        )
        self._frames = tf.CraneFrames(
            crane,
            settings.frame_id,
            settings.block_frame_id,
            prefix,
            trolley_frame_id=settings.trolley_frame_id,
            bridge_frame_id=settings.bridge_frame_id,
        )
        # What goes out every step and every period, refilled in place (nothing allocated per
        # message); a recorder, which keeps its messages, gets fresh ones from _builder.
        self._reused = messages.PublishedStateMessages(self._builder)
        self._reused_odometry = self._frames.odometry_message(self._reused.stamp)

        self._step_ns = settings.step_ns
        self._dt = self._step_ns * 1e-9
        self._steps = 0  # internal steps since start: node simulation time
        self._publishes = 0
        self._marker_every = (
            0
            if settings.marker_rate <= 0.0
            else max(1, round(settings.publish_rate / settings.marker_rate))
        )
        self._command_timeout = settings.command_timeout
        self._drum = _SpeedInput("drum", topics.COMMAND_TOPIC, "rad/s", settings.drum_max_speed)
        self._trolley = _SpeedInput(
            "trolley", topics.TROLLEY_COMMAND_TOPIC, "m/s", float(self._sim.max_trolley_speed)
        )
        self._bridge = _SpeedInput(
            "bridge", topics.BRIDGE_COMMAND_TOPIC, "rad/s", float(self._sim.max_bridge_speed)
        )
        self._inputs = (self._drum, self._trolley, self._bridge)
        self._fault: _Fault | None = None
        self._reported = {"rejected": 0, "clamped": 0, "missed": 0, "dropped": 0.0}
        self.stats = TickStats()

        use_sim_time = self.get_parameter("use_sim_time").value
        self._follow_ros_clock = bool(use_sim_time) and not settings.publish_clock
        self._rtf = settings.real_time_factor
        # Stamps are epoch + steps * step. Following the wall clock, the epoch is the system
        # time at start, so stamps match it; publishing /clock, the simulation starts at 0;
        # following an external clock, the epoch is its first reading.
        if settings.publish_clock:
            self._epoch_ns: int | None = 0
        elif self._follow_ros_clock:
            self._epoch_ns = None
        else:
            self._epoch_ns = self.get_clock().now().nanoseconds

        self._pubs = {
            t.name: self._create_output(t.msg_type, t.name, t.qos)
            for t in topics.OUTPUT_TOPICS
            if t.name != topics.CLOCK or settings.publish_clock
        }
        self._pubs[tf.ODOM_TOPIC] = self._create_output(Odometry, tf.ODOM_TOPIC, STATE_QOS)
        self._pubs[urdf.DESCRIPTION_TOPIC] = self._create_output(
            String, urdf.DESCRIPTION_TOPIC, urdf.DESCRIPTION_QOS
        )
        self._tf_type = tf.tf_message_type()
        if self._tf_type is None:
            self.get_logger().info(
                "tf2_msgs is not installed: no /tf or /tf_static (hook_odom "
                "and hook_pose carry the block's pose)"
            )
        else:
            self._pubs[tf.TF_TOPIC] = self._create_output(self._tf_type, tf.TF_TOPIC, tf.TF_QOS)
            self._pubs[tf.TF_STATIC_TOPIC] = self._create_output(
                self._tf_type, tf.TF_STATIC_TOPIC, tf.TF_STATIC_QOS
            )
        # Reliability, depth and history are overridable at start:
        # -p qos_overrides./<ns>/drum_speed_cmd.subscription.reliability:=best_effort
        # Without rclpy's default QoS-event handlers: see _unheard_command_publishers.
        self._command_subscriptions = tuple(
            self.create_subscription(
                speed_input.topic.msg_type,
                speed_input.topic.name,
                functools.partial(self._on_command, speed_input),
                to_rclpy(speed_input.topic.qos),
                qos_overriding_options=QoSOverridingOptions.with_default_policies(),
                event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False),
            )
            for speed_input in self._inputs
        )
        self._unheard_logged: set[bytes] = set()
        self.create_service(Trigger, topics.RESET_SERVICE, self._on_reset)
        self.create_service(Trigger, topics.EMERGENCY_STOP_SERVICE, self._on_emergency_stop)
        self.create_service(Trigger, topics.RELEASE_BRAKE_SERVICE, self._on_release_brake)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)

        self._markers_due: tuple[CraneState, Any, int] | None = None
        self._markers_trigger = self.create_guard_condition(self._publish_markers)
        self._recorder: Recorder | None = None
        self._recording_problem: str | None = None
        self._recorder = self._open_recorder()
        self._publish_description()

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        tick_period = max(1.0 / (settings.publish_rate * self._rtf), 1e-3)
        self._start_mono_ns = time.monotonic_ns()
        self._tick_timer = self.create_timer(tick_period, self._on_tick, clock=steady)
        self._diag_timer = self.create_timer(
            1.0 / settings.diagnostics_rate, self._publish_diagnostics, clock=steady
        )
        self.get_logger().info(
            f"crane '{crane.name}' from {settings.crane_config}: step {settings.internal_step:g} s"
            f", publishing at {settings.publish_rate:g} Hz"
            + (f", /clock at {self._rtf:g}x real time" if settings.publish_clock else "")
            + (", following /clock" if self._follow_ros_clock else "")
        )

    def use_thread_priority(self) -> bool:
        """Give the calling thread, the one about to spin this node (its ticks, commands and
        services all run there), the real-time priority of ``thread_priority``. Returns
        whether it now has it; 0 changes nothing. Without the permission the node warns and
        runs on at normal priority: a priority is a request to the operating system, not
        the simulation's correctness.

        Why: on a machine whose cores the node shares (a controller, a recorder, a
        visualiser), a normal thread waits behind them at every tick; FIFO scheduling lets
        it preempt them. Measured on the 2-core development machine (docs/node.md, bench_node
        with no subscriber): the latency's p99 fell from 4.4 to 1.7 ms; with a subscriber
        less, since the tick then waits inside the middleware. Threads this one starts later
        inherit the priority; the middleware's, started earlier, keep theirs."""
        priority = self.settings.thread_priority
        if priority <= 0:
            return False
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except (AttributeError, OSError) as exc:
            reason = (
                exc.strerror
                if isinstance(exc, OSError) and exc.strerror
                else "not supported on this system"
            )
            self.get_logger().warn(
                f"thread_priority {priority}: real-time scheduling refused "
                f"({reason}); running at normal priority"
            )
            return False
        self.get_logger().info(f"thread_priority {priority}: the node's thread runs SCHED_FIFO")
        return True

    @staticmethod
    def drop_thread_priority() -> None:
        """Put the calling thread back to normal scheduling (if it runs real-time), before
        the node and its middleware are torn down.

        Why: tearing down at real-time priority, on a loaded machine, the middleware's
        participant was destroyed while its own threads (normal priority, preempted) were
        still in it: SIGSEGV in ``destroy_node`` in 2 of 8 SIGINTs beside two CPU-bound
        processes (none at normal priority). At normal priority they finish first."""
        try:
            if os.sched_getscheduler(0) in (os.SCHED_FIFO, os.SCHED_RR):
                os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except (AttributeError, OSError):
            pass  # no real-time scheduling here: nothing to drop

    def create_publisher(
        self,
        msg_type: Any,
        topic: str,
        qos_profile: Any,
        *,
        event_callbacks: PublisherEventCallbacks | None = None,
        **kwargs: Any,
    ) -> Any:
        """Node.create_publisher, by default without rclpy's default QoS-event handlers.

        rclpy gives every publisher two event handlers (incompatible QoS, incompatible type)
        that only log; each is a waitable that the Python executor adds to its wait set, in
        Python, on every wait: with the node's 13 publishers they made up most of the
        executor's cost per callback under a 1 kHz command stream (389 us a wait, against
        about 100 us without), delaying the tick and dropping commands. This covers the base
        class's own ``/parameter_events`` publisher too. A mismatched subscriber still hears
        of it: its own side logs the incompatible publisher (and the command subscriptions'
        mismatches are the node's diagnostics: see :meth:`_unheard_command_publishers`).
        """
        if event_callbacks is None:
            event_callbacks = PublisherEventCallbacks(use_default_callbacks=False)
        return super().create_publisher(
            msg_type, topic, qos_profile, event_callbacks=event_callbacks, **kwargs
        )

    def _create_output(self, msg_type: type, name: str, qos: Any) -> Any:
        """A publisher of the node's output, with the QoS of the interface's profile."""
        return self.create_publisher(msg_type, name, to_rclpy(qos))

    def _reset_model(self) -> CraneState:
        """Reset the model to the start; a start the model cannot take is a ConfigError."""
        start = self.settings.start_position
        value = list(start)
        try:
            state = self._sim.reset(
                hook_position=start, at_equilibrium=self.settings.start_at_equilibrium
            )
        except CraneFault as fault:
            raise ConfigError(
                "start_position", value, f"the model cannot start there ({fault.code}: {fault})"
            ) from None
        if not state.is_finite():
            raise ConfigError("start_position", value, "the model's start state is not finite")
        return state

    # ------------------------------------------------------------------------------ time

    def _sim_now_ns(self) -> int | None:
        """Node simulation time now (ns since the epoch), None while waiting for a clock."""
        if self._follow_ros_clock:
            now = self.get_clock().now().nanoseconds
            if self._epoch_ns is None:
                if now == 0:
                    return None
                self._epoch_ns = now
            return now - self._epoch_ns
        return int((time.monotonic_ns() - self._start_mono_ns) * self._rtf)

    def stamp_ns(self, sim_ns: int | None = None) -> int:
        """The stamp (ns) of node simulation time ``sim_ns``; default: the current step's."""
        return (self._epoch_ns or 0) + (self._steps * self._step_ns if sim_ns is None else sim_ns)

    # -------------------------------------------------------------------------- callbacks

    def _on_command(self, channel: _SpeedInput, msg: Float64) -> None:
        value = msg.data
        received = self._sim_now_ns()
        self.stats.commands += 1
        # Recorded as received, before any check: the file shows what the controller sent.
        stamp_ns = self.stamp_ns(received or 0)
        name = channel.topic.name
        if channel is self._drum:
            self._record(lambda recorder: recorder.record_command(stamp_ns, value))
        else:
            self._record(lambda recorder: recorder.record_message(name, msg, stamp_ns))
        if not math.isfinite(value):
            channel.rejected += 1
            self.get_logger().warn(
                f"rejected non-finite {name} {value!r} ({channel.rejected} so far)",
                throttle_duration_sec=WARN_THROTTLE_S,
            )
            return
        if abs(value) > channel.limit:
            channel.clamped += 1
            self.get_logger().warn(
                f"{name} {value:g} {channel.unit} beyond the limit "
                f"{channel.limit:g} {channel.unit}: clamped",
                throttle_duration_sec=WARN_THROTTLE_S,
            )
        channel.command = _Command(value, received if received is not None else 0)

    def _on_tick(self) -> None:
        start = time.perf_counter()
        start_cpu = time.thread_time()
        now_ns = self._sim_now_ns()
        if now_ns is None:
            return
        due = now_ns // self._step_ns - self._steps
        if due <= 0:
            if due < -1 and self._follow_ros_clock:
                # The external clock jumped back (a looping bag): continue from here.
                self._epoch_ns = self.get_clock().now().nanoseconds - self._steps * self._step_ns
            return
        limit = max(1, int(MAX_CATCH_UP_S / self._dt))
        if due > limit:
            self.stats.dropped_s += (due - limit) * self._dt
            if self._follow_ros_clock:
                self._epoch_ns = (self._epoch_ns or 0) + (due - limit) * self._step_ns
            else:
                self._start_mono_ns += int((due - limit) * self._step_ns / self._rtf)
            due = limit
        per_publish = self.settings.steps_per_publish
        boundaries = (self._steps + due) // per_publish - self._steps // per_publish
        self.stats.missed_periods += max(0, boundaries - 1)
        # Everything stamped before this step has been recorded (a command is stamped when it
        # arrives, never before the step due): the recorder may write it, in log-time order.
        release_ns = self.stamp_ns()
        self._record(lambda recorder: recorder.release(release_ns))
        self.stats.publishing = 0.0
        self.stats.start_delay_s.append(
            (now_ns - (self._steps + due) * self._step_ns) * 1e-9 / self._rtf
        )
        for _ in range(due):
            self._step_once()
            self._steps += 1
            if self._steps % per_publish == 0:
                self._publish_state()
                # From when this state was due (its period's boundary) to its publication:
                # each state of a tick that caught up on several counts its own.
                due_for_s = (now_ns - self._steps * self._step_ns) * 1e-9 / self._rtf
                self.stats.latency_s.append(due_for_s + time.perf_counter() - start)
        self.stats.ticks += 1
        self.stats.tick_s.append(time.perf_counter() - start)
        self.stats.tick_cpu_s.append(time.thread_time() - start_cpu)
        self.stats.publish_s.append(self.stats.publishing)

    def _step_once(self) -> None:
        if self._fault is not None:
            return  # halted: time runs on, the model stays at the last good state
        step_start_ns = self._steps * self._step_ns
        for channel in self._inputs:
            channel.applied = channel.for_step(step_start_ns, self._command_timeout)
        stamp_ns = self.stamp_ns()
        self._publish(
            topics.APPLIED_DRUM_SPEED, self._reused.applied_drum_speed(self._drum.applied, stamp_ns)
        )
        self._publish(
            topics.APPLIED_TRAVEL_SPEED,
            self._reused.applied_travel_speed(
                self._trolley.applied, self._bridge.applied, stamp_ns
            ),
        )
        applied = drive.DriveInput(
            drive.DRUM_SPEED,
            self._drum.applied,
            trolley_speed=self._trolley.applied,
            bridge_speed=self._bridge.applied,
        )
        self._record(lambda recorder: recorder.record_applied(stamp_ns, applied))
        started = time.perf_counter()
        try:
            state = drive.step(self._sim, applied, self._dt)
        except CraneFault as fault:
            self._enter_fault(fault.code, str(fault))
            return
        except Exception as exc:  # noqa: BLE001 - a model bug must not take the node down
            self.get_logger().error(f"model step raised {type(exc).__name__}: {exc}")
            self._enter_fault("internal", f"{type(exc).__name__}: {exc}")
            return
        self.stats.step_s.append(time.perf_counter() - started)
        if not self._finite(state):
            self._enter_fault("non_finite", "the model returned a non-finite state")
            return
        self._state = state

    def _finite(self, state: CraneState) -> bool:
        """Whether ``state`` may be adopted: nothing non-finite reaches a topic or the file.

        Recording, every field is written, so every field is checked. Otherwise only the
        published values are: the full check computes every field of the model's lazily
        built state (about 0.8 ms a step, most of the tick), and the model's compiled step
        already faults on a non-finite state of its own.
        """
        if self._recorder is not None:
            return bool(state.is_finite())
        return messages.published_values_finite(state)

    def _enter_fault(self, code: str, message: str) -> None:
        self._fault = _Fault(code, message, self._steps * self._step_ns)
        for channel in self._inputs:
            channel.applied = 0.0
        self.get_logger().error(
            f"model fault {code}: {message}; drum stopped, state frozen at "
            f"t = {self._state.t:.3f} s; call ~/reset to recover"
        )
        self._publish_diagnostics()

    def _publish(self, name: str, msg: Any) -> None:
        """Publish on a volatile topic, if anyone listens.

        A volatile message reaches only the subscribers matched when it is sent, so one
        without any goes nowhere: skipping it changes nothing anyone can see, and saves
        rclpy's conversion and the middleware's write (tens of microseconds a message).
        """
        publisher = self._pubs[name]
        if publisher.get_subscription_count():
            started = time.perf_counter()
            publisher.publish(msg)
            self.stats.publishing += time.perf_counter() - started

    def _wanted(self, name: str) -> bool:
        """Whether a message for ``name`` is worth building: a subscriber or the recording
        takes it."""
        return self._recorder is not None or self._pubs[name].get_subscription_count() > 0

    def _publish_state(self) -> None:
        stamp_ns = self.stamp_ns()
        stamp = messages.stamp_from_ns(stamp_ns)
        if self.settings.publish_clock:
            clock = ClockMsg(clock=stamp)
            self._publish(topics.CLOCK, clock)
            self._record(lambda recorder: recorder.record_message(topics.CLOCK, clock, stamp_ns))
        if self._fault is not None:
            return  # no live state while halted; diagnostics say why
        self._publishes += 1
        if self._recorder is None:
            # Only what someone takes is filled (and then published): see _publish.
            published = (
                self._reused.state_messages(self._state, stamp_ns)
                if any(self._wanted(name) for name in self._reused.topics)
                else {}
            )
            if self._wanted(tf.ODOM_TOPIC):
                published[tf.ODOM_TOPIC] = self._frames.fill_odometry(
                    self._reused_odometry, self._state
                )
        else:
            # The recorder queues these for its writer thread: they must not be refilled.
            published = self._builder.state_messages(self._state, stamp, with_markers=False)
            published[tf.ODOM_TOPIC] = self._frames.odometry(self._state, stamp)
        for name, msg in published.items():
            self._publish(name, msg)
        if self._tf_type is not None and self._wanted(tf.TF_TOPIC):
            transforms = tf.tf_message(
                self._tf_type, self._frames.dynamic_transforms(self._state, stamp)
            )
            self._publish(tf.TF_TOPIC, transforms)
            self._record(
                lambda recorder: recorder.record_message(
                    tf.TF_TOPIC, transforms, stamp_ns, tf.TF_QOS
                )
            )
        state = self._state
        self._record(lambda recorder: recorder.record_state(state, stamp_ns, published))
        # Markers on the first publish and every marker_every-th after it. They are for
        # display only and the costliest message to build, so they go out from their own
        # callback, right after this tick, instead of delaying the state.
        if (
            self._marker_every > 0
            and (self._publishes - 1) % self._marker_every == 0
            and self._wanted("markers")
        ):
            self._markers_due = (self._state, stamp, stamp_ns)
            self._markers_trigger.trigger()

    def _publish_description(self) -> None:
        """The latched messages, once: robot_description and (with tf2_msgs) /tf_static."""
        stamp_ns = self.stamp_ns()
        settings = self.settings
        # The description's root is the trolley, which carries the drum and the fixed pulleys;
        # the node's /tf places it in the world.
        description = String(
            data=urdf.robot_description(
                self.crane, settings.trolley_frame_id, settings.block_frame_id
            )
        )
        self._pubs[urdf.DESCRIPTION_TOPIC].publish(description)  # latched: for late joiners
        self._record(
            lambda recorder: recorder.record_message(
                urdf.DESCRIPTION_TOPIC, description, stamp_ns, urdf.DESCRIPTION_QOS
            )
        )
        if self._tf_type is not None:
            static = tf.tf_message(
                self._tf_type, self._frames.static_transforms(messages.stamp_from_ns(stamp_ns))
            )
            self._pubs[tf.TF_STATIC_TOPIC].publish(static)
            self._record(
                lambda recorder: recorder.record_message(
                    tf.TF_STATIC_TOPIC, static, stamp_ns, tf.TF_STATIC_QOS
                )
            )

    def _publish_markers(self) -> None:
        if self._markers_due is None:
            return
        state, stamp, stamp_ns = self._markers_due
        self._markers_due = None
        markers = self._builder.markers(state, stamp)
        self._publish("markers", markers)
        self._record(lambda recorder: recorder.record_message("markers", markers, stamp_ns))

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        try:
            self._state = self._reset_model()
        except CraneError as exc:
            response.success = False
            response.message = f"reset failed: {exc}"
            return response
        previous = self._fault
        self._fault = None
        self._record_reset()
        # A command from before the reset must not restart the drum, trolley or bridge.
        for channel in self._inputs:
            channel.command = None
            channel.applied = 0.0
        position = ", ".join(f"{v:.3f}" for v in self._state.hook_position)
        response.success = True
        response.message = f"reset to hook at ({position})" + (
            f"; cleared fault {previous.code}" if previous else ""
        )
        self.get_logger().info(response.message)
        return response

    def _on_emergency_stop(
        self, request: Trigger.Request, response: Trigger.Response
    ) -> Trigger.Response:
        """Engage the hoist brake: from the next step the drum decelerates at the brake's
        deceleration and stays held, whatever is commanded, until ~/release_brake or ~/reset.
        The trolley and bridge go on following their commands."""
        already = bool(self._sim.brake_engaged)
        self._sim.emergency_stop()
        self._record_event(EMERGENCY_STOP_EVENT)
        response.success = True
        drum = self.crane.drum
        # A crane file without a brake deceleration brakes at the drive's own limit (the
        # model's rule, crane_dynamics.model.config.Drum).
        deceleration = drum.brake_deceleration or drum.max_acceleration
        response.message = (
            "hoist brake already engaged"
            if already
            else f"hoist brake engaged at t = {self._steps * self._dt:.3f} s: the drum "
            f"stops at {deceleration:g} rad/s^2 and is held until "
            "~/release_brake or ~/reset"
        )
        self.get_logger().warn(f"emergency stop: {response.message}")
        return response

    def _on_release_brake(
        self, request: Trigger.Request, response: Trigger.Response
    ) -> Trigger.Response:
        """Release the hoist brake: the drum follows its commands again (from rest)."""
        if not self._sim.brake_engaged:
            response.success = False
            response.message = "the hoist brake is not engaged"
            return response
        self._sim.release_brake()
        self._record_event(RELEASE_BRAKE_EVENT)
        response.success = True
        response.message = "hoist brake released: the drum follows drum_speed_cmd again"
        self.get_logger().info(response.message)
        return response

    def _check_parameters(self, params: list[Parameter]) -> SetParametersResult:
        for param in params:
            # use_sim_time too is refused: the node chooses its time source at start.
            reason = check_runtime_update(param.name, param.value, self.crane)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        for param in params:
            if param.name == "load_mass":
                self._sim.set_load_mass(param.value)
                self.crane = with_load_mass(self.crane, param.value)
                self._record_event("load_mass", value=param.value)
                self.get_logger().info(f"load mass now {param.value:g} kg")
            elif param.name == "drum_max_speed":
                self._drum.limit = param.value
                self._sim.set_drum_limits(max_speed=param.value)
                self._record_event("drum_limits", max_speed=param.value)
            elif param.name == "drum_max_acceleration":
                self._sim.set_drum_limits(max_acceleration=param.value)
                self._record_event("drum_limits", max_acceleration=param.value)
            elif param.name == "command_timeout":
                self._command_timeout = param.value

    # ------------------------------------------------------------------------ diagnostics

    def diagnostic_status(self) -> DiagnosticStatus:
        """The node's status now: level, a one-line message, and its figures."""
        errors: list[str] = []
        warnings: list[str] = []
        now_ns = self._steps * self._step_ns
        values: dict[str, Any] = {"sim_time": now_ns * 1e-9, "model_time": self._state.t}
        if self._fault is not None:
            errors.append(f"fault {self._fault.code}: {self._fault.message}")
        values["fault"] = self._fault.code if self._fault else "none"
        if self._fault is not None:
            values["fault_sim_time"] = self._fault.sim_ns * 1e-9
        for channel in self._inputs:
            # The drum's keys keep their names of before the trolley and bridge had commands.
            key = "command" if channel is self._drum else f"{channel.name}_command"
            command = channel.command
            if command is None:
                if channel is self._drum:
                    values["command_age"] = "none received"
                continue
            age = max(0.0, (now_ns - command.received_ns) * 1e-9)
            values[f"{key}_age"] = age
            values[key] = command.value
            if age > self._command_timeout:
                what = "command" if channel is self._drum else channel.topic.name
                warnings.append(
                    f"{what} timed out ({age:.2f} s > {self._command_timeout:g} s)"
                    f": {channel.name} stopping"
                )
        for channel in self._inputs:
            values[f"applied_{channel.name}_speed"] = channel.applied
        values["drum_speed"] = float(self._state.drum_speed)
        values["trolley_position"] = float(self._state.trolley_position)
        values["trolley_speed"] = float(self._state.trolley_speed)
        values["bridge_angle"] = float(self._state.bridge_angle)
        values["bridge_speed"] = float(self._state.bridge_speed)
        values["brake_engaged"] = bool(self._state.brake_engaged)
        if self._state.brake_engaged:
            warnings.append(
                "hoist brake engaged (emergency stop): the drum is held; "
                "~/release_brake or ~/reset to go on"
            )
        tensions = self._state.span_tensions
        index = int(tensions.argmax()) if len(tensions) else 0
        limit = self.crane.limits.max_tension
        values["max_tension"] = float(tensions[index]) if len(tensions) else 0.0
        values["max_tension_span"] = self.crane.span_names[index] if len(tensions) else ""
        values["max_tension_limit"] = limit
        if len(tensions) and tensions[index] > limit:
            warnings.append(
                f"span {self.crane.span_names[index]} tension "
                f"{tensions[index]:.0f} N above the limit {limit:.0f} N"
            )
        values["load_mass"] = self.crane.load.mass
        values["step_time_last_ms"] = 1e3 * self.stats.step_s[-1] if self.stats.step_s else 0.0
        values["step_time_p99_ms"] = self.stats.percentile_ms("step_s", 99)
        values["tick_time_p99_ms"] = self.stats.percentile_ms("tick_s", 99)
        values["latency_p99_ms"] = self.stats.percentile_ms("latency_s", 99)
        values["publish_time_p99_ms"] = self.stats.percentile_ms("publish_s", 99)
        values["commands_received"] = self.stats.commands
        unheard = self._unheard_command_publishers()
        values["unheard_command_publishers"] = len(unheard)
        warnings.extend(f"{problem}: not received" for problem in unheard)
        counters = {
            "rejected": sum(channel.rejected for channel in self._inputs),
            "clamped": sum(channel.clamped for channel in self._inputs),
            "missed": self.stats.missed_periods,
            "dropped": self.stats.dropped_s,
        }
        values["rejected_nonfinite"] = counters["rejected"]
        values["clamped_commands"] = counters["clamped"]
        values["missed_periods"] = counters["missed"]
        values["dropped_time"] = counters["dropped"]
        news = {k: counters[k] - self._reported[k] for k in counters}
        if news["rejected"]:
            warnings.append(f"{news['rejected']} non-finite command(s) rejected")
        if news["clamped"]:
            limits = ", ".join(
                f"±{channel.limit:g} {channel.unit}" for channel in self._inputs if channel.clamped
            )
            warnings.append(f"{news['clamped']} command(s) clamped to {limits}")
        if news["missed"]:
            warnings.append(f"{news['missed']} publish period(s) missed")
        if news["dropped"] > 0.0:
            warnings.append(f"overloaded: {news['dropped']:.2f} s of simulation time dropped")
        values["real_time_factor"] = self._rtf
        values["version"] = crane_dynamics.__version__
        if self._follow_ros_clock and self._epoch_ns is None:
            warnings.append("waiting for /clock")
        values["record_path"] = self.settings.record_path or "off"
        recorder = self._recorder
        if recorder is not None and recorder.error is not None and not self._recording_problem:
            # The writer thread failed (full disk): report it now; the next call raises it.
            self._recording_problem = f"recording stopped: {recorder.error}"
            self.get_logger().error(self._recording_problem)
        if self._recording_problem:
            errors.append(self._recording_problem)
        if recorder is not None and recorder.dropped:
            warnings.append(f"recording dropped {recorder.dropped} message(s): the disk is slow")
        self._reported = counters
        if errors:
            level, text = DiagnosticStatus.ERROR, "; ".join(errors + warnings)
        elif warnings:
            level, text = DiagnosticStatus.WARN, "; ".join(warnings)
        else:
            level, text = DiagnosticStatus.OK, "running"
        return messages.diagnostic_status(
            level, f"{self.get_fully_qualified_name()}: simulation", text, self.crane.name, values
        )

    def _unheard_command_publishers(self) -> list[str]:
        """The publishers on the command topics whose messages never reach the node (another
        type, or a QoS the subscription cannot match), one line each; each is logged once.

        rclpy's default QoS-event handlers would log these when discovered, but each handler
        is a waitable that the Python executor re-adds to its wait set on every wait: the
        three subscriptions' six took some 15 % of the node's CPU under a 1 kHz command stream,
        and delayed the tick behind them. The graph is read here instead, at the diagnostics
        rate.
        """
        problems = []
        for subscription, channel in zip(self._command_subscriptions, self._inputs):
            topic, expected = subscription.topic_name, channel.topic.type_name
            for info in self.get_publishers_info_by_topic(topic):
                # The graph can hold an endpoint before its node's name (DDS discovers them
                # apart): it is named, and logged, once the name is known.
                named = info.node_name != UNKNOWN_NODE_NAME
                who = (
                    f"{info.node_namespace.rstrip('/')}/{info.node_name}"
                    if named
                    else "a node not yet discovered"
                )
                if info.topic_type != expected:
                    problem = f"{who} publishes {topic} as {info.topic_type}, not {expected}"
                else:
                    compatible, reason = qos_check_compatible(
                        info.qos_profile, subscription.qos_profile
                    )
                    if compatible != QoSCompatibility.ERROR:
                        continue
                    problem = f"{who} publishes {topic} with an incompatible QoS ({reason})"
                problems.append(problem)
                gid = bytes(info.endpoint_gid)
                if named and gid not in self._unheard_logged:
                    self._unheard_logged.add(gid)
                    self.get_logger().warn(f"{problem}: its commands do not reach the node")
        return problems

    def _publish_diagnostics(self) -> None:
        stamp_ns = self.stamp_ns()
        array = messages.diagnostic_array(
            messages.stamp_from_ns(stamp_ns), [self.diagnostic_status()]
        )
        self._publish(topics.DIAGNOSTICS, array)
        self._record(lambda recorder: recorder.record_message(topics.DIAGNOSTICS, array, stamp_ns))
        # Writes pause while halted: make sure the open chunk still closes within a second.
        self._record(lambda recorder: recorder.poll())

    # -------------------------------------------------------------------------- recording

    def _open_recorder(self) -> Recorder | None:
        """The run recorder when ``record_path`` is set; None otherwise or on error.

        An unwritable path does not stop the node: it runs on, with ERROR in diagnostics.
        """
        self._recording_problem = None
        settings = self.settings
        if not settings.record_path:
            return None
        if self._recorder_factory is None:
            self._recording_problem = (
                "recording failed: this node was started without a "
                "recorder (run the crane_node executable)"
            )
            self.get_logger().error(self._recording_problem)
            return None
        try:
            config_text = read_text(settings.crane_config)
            request = RecordingRequest(
                path=settings.record_path,
                crane=self.crane,
                config_text=config_text,
                run_info={
                    "node": self.get_fully_qualified_name(),
                    "parameters": {
                        p.name: p.value
                        for p in self.get_parameters(self.list_parameters([], 0).names)
                    },
                },
                drive=drive.DRUM_SPEED,
                dt=self._dt,
                simulator=SimulatorSetup(
                    equilibrium=EQUILIBRIUM_EVERY_STEP
                    if settings.track_equilibrium
                    else EQUILIBRIUM_OFF,
                    drum_max_speed=settings.drum_max_speed,
                    drum_max_acceleration=settings.drum_max_acceleration,
                ),
                frame_id=self._builder.frame_id,
                block_frame=self._builder.block_frame_id,
                trolley_frame=self._builder.trolley_frame_id,
                bridge_frame=self._frames.bridge_frame_id,
                frame_prefix=self._frames.prefix,
                namespace=self.get_namespace(),
                node_name=self.get_name(),
                time_offset_ns=self._epoch_ns or 0,
                # The writer thread serialises and writes; the tick only queues the messages.
                background=True,
                ordered=True,
            )
            recorder = self._recorder_factory(request)
        except (RecordingError, OSError, YamlSourceError) as exc:
            self._recording_problem = f"recording failed: {exc}"
            self.get_logger().error(self._recording_problem)
            return None
        self._recorder = recorder
        self._record_reset()
        self.get_logger().info(f"recording to {recorder.path}")
        return recorder

    def _record_reset(self) -> None:
        stamp_ns = self.stamp_ns()
        start, at_equilibrium = self.settings.start_position, self.settings.start_at_equilibrium
        self._record(lambda recorder: recorder.record_reset(stamp_ns, start, at_equilibrium))

    def _record_event(self, event: str, **data: Any) -> None:
        stamp_ns = self.stamp_ns()
        self._record(lambda recorder: recorder.record_event(stamp_ns, event, **data))

    def _record(self, write: Callable[[Recorder], None]) -> None:
        """Hand something to the recorder; a recording failure is reported, never raised."""
        recorder = self._recorder
        if recorder is None:
            return
        try:
            write(recorder)
        except RecordingError as exc:
            self._recorder = None
            self._recording_problem = f"recording stopped: {exc}"
            self.get_logger().error(self._recording_problem)

    def destroy_node(self) -> None:
        # Finalise the run file (summary and index) on every way out, SIGINT and SIGTERM too.
        recorder = getattr(self, "_recorder", None)
        if recorder is not None:
            self._record(lambda active: active.finish())
            self._recorder = None
        super().destroy_node()


def _usage() -> str:
    return (
        "usage: crane_node [--ros-args --params-file FILE -p NAME:=VALUE -r __ns:=/NS ...]\n"
        "Simulates a polar crane's hook block; see docs/node.md."
    )


def main(args: list[str] | None = None, recorder_factory: RecorderFactory | None = None) -> int:
    """Run the node until SIGINT or SIGTERM. Exit code 0 on a clean shutdown, 2 on bad input.

    ``recorder_factory`` records ``record_path`` (the ``crane_node`` executable,
    :func:`crane_dynamics.cli.node_main`, passes the recording tools' one)."""
    argv = list(sys.argv if args is None else args)
    try:
        own = rclpy.utilities.remove_ros_args(argv)[1:]
        if not own:
            rclpy.init(args=argv)
    except Exception as exc:  # noqa: BLE001 - rclpy's RCL errors (untyped) for bad --ros-args
        reason = str(exc).split(", at ")[0]
        for prefix in ("failed to initialize rcl: ", "Failed to parse ROS arguments: "):
            reason = reason.replace(prefix, "")
        print(f"crane_node: {reason}", file=sys.stderr)
        return 2
    if own:
        print(
            _usage()
            if own[0] in ("-h", "--help")
            else f"crane_node: unexpected argument {own[0]!r}\n{_usage()}",
            file=sys.stderr,
        )
        return 0 if own[0] in ("-h", "--help") else 2
    node = None
    executor = None
    try:
        node = CraneNode(recorder_factory=recorder_factory)
        # Everything allocated so far lives as long as the process: keep the garbage
        # collector from scanning it again and again (it shows in the step-time tail).
        gc.collect()
        gc.freeze()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        node.use_thread_priority()
        executor.spin()
    except ConfigError as exc:
        print(f"crane_node: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # A signal shuts the context down under a running callback, whose publish then
        # fails ("context is invalid"): that is the shutdown, not an error.
        if rclpy.utilities.ok():
            raise
    finally:
        # The first signal started the shutdown; a second one (an impatient Ctrl-C) must not
        # cut the run file's finish short or kill the process by the signal.
        _ignore_stop_signals()
        CraneNode.drop_thread_priority()
        # Tear down in order (executor, node, context) rather than leave it to the
        # interpreter's exit, whose order of destroying rclpy's handles is arbitrary (once
        # seen: a SIGSEGV on SIGINT under load).
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.utilities.try_shutdown()
    return 0


def _ignore_stop_signals() -> None:
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


if __name__ == "__main__":
    sys.exit(main())
