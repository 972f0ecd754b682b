"""``crane_node``: the ROS 2 adapter between speed commands and the crane model.

This module wires the node to rclpy: the subscriptions, timers, publishers and services, what
happens on a model fault, the reset and emergency-stop services, run-time parameter changes,
and the process entry point :func:`main`. The logic is in helpers without rclpy: the command
channels (:mod:`crane_dynamics.node.commands`: timeout, clamping, rejection of non-finite
values), the steps due (:mod:`crane_dynamics.node.clock`) and the status
(:mod:`crane_dynamics.node.diagnostics`, from :meth:`CraneNode.snapshot`). It does no physics (that is :class:`crane_dynamics.Simulator`) and builds no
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
from crane_dynamics.model.yaml_source import YamlSourceError, read_text, refuse_special_file
from crane_dynamics.node import diagnostics
from crane_dynamics.node.clock import ClockWatch, SimTime, StepClock
from crane_dynamics.node.commands import SpeedInput, late_warning
from crane_dynamics.node.parameters import NodeSettings, check_runtime_update, declare_and_read

# Throttle for repeated warnings (clamped or rejected commands), seconds.
WARN_THROTTLE_S = 5.0
# Tick durations kept for the figures in diagnostics and the benchmark.
TIMING_WINDOW = 3000
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"  # rmw's name for an endpoint's undiscovered node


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
        self._step_clock = StepClock(self._step_ns)
        self._clock_watch = ClockWatch()
        self._steps = 0  # internal steps since start: node simulation time
        self._publishes = 0
        self._marker_every = (
            0
            if settings.marker_rate <= 0.0
            else max(1, round(settings.publish_rate / settings.marker_rate))
        )
        self._command_timeout = settings.command_timeout
        self._drum = SpeedInput("drum", topics.COMMAND_TOPIC, "rad/s", settings.drum_max_speed)
        self._trolley = SpeedInput(
            "trolley", topics.TROLLEY_COMMAND_TOPIC, "m/s", float(self._sim.max_trolley_speed)
        )
        self._bridge = SpeedInput(
            "bridge", topics.BRIDGE_COMMAND_TOPIC, "rad/s", float(self._sim.max_bridge_speed)
        )
        self._inputs = (self._drum, self._trolley, self._bridge)
        self._fault: _Fault | None = None
        self._reported: diagnostics.Counters = dict(diagnostics.NO_COUNTS)
        self.stats = TickStats()

        use_sim_time = self.get_parameter("use_sim_time").value
        self._rtf = settings.real_time_factor
        # Stamps are epoch + steps * step (node/clock.py says which epoch).
        self.time = SimTime(
            follow_ros_clock=bool(use_sim_time) and not settings.publish_clock,
            publish_clock=settings.publish_clock,
            real_time_factor=self._rtf,
            system_now_ns=self.get_clock().now().nanoseconds,
        )
        self._follow_ros_clock = self.time.follows_ros_clock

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
        self.time.start(time.monotonic_ns())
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
        with no subscriber): the latency's p99 is 1.7 ms with it and 4.4 ms without; with a
        subscriber it helps less, since the tick then waits inside the middleware. Threads this one starts later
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
        ros_clock_ns = self.get_clock().now().nanoseconds if self._follow_ros_clock else 0
        return self.time.now_ns(time.monotonic_ns(), ros_clock_ns)

    def stamp_ns(self, sim_ns: int | None = None) -> int:
        """The stamp (ns) of node simulation time ``sim_ns``; default: the current step's."""
        return self.time.stamp_ns(self._steps * self._step_ns if sim_ns is None else sim_ns)

    # -------------------------------------------------------------------------- callbacks

    def _on_command(self, channel: SpeedInput, msg: Float64) -> None:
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
        receipt = channel.receive(value, received or 0, self._command_timeout)
        if receipt.rejected:
            self.get_logger().warn(
                f"rejected non-finite {name} {value!r} ({channel.rejected} so far)",
                throttle_duration_sec=WARN_THROTTLE_S,
            )
            return
        if receipt.clamped:
            self.get_logger().warn(
                f"{name} {value:g} {channel.unit} beyond the limit "
                f"{channel.limit:g} {channel.unit}: clamped",
                throttle_duration_sec=WARN_THROTTLE_S,
            )
        if receipt.late_by_s is not None:
            self.get_logger().warn(
                late_warning(channel, receipt.late_by_s, self._command_timeout),
                throttle_duration_sec=WARN_THROTTLE_S,
            )

    def _on_tick(self) -> None:
        start = time.perf_counter()
        start_cpu = time.thread_time()
        now_ns = self._sim_now_ns()
        if now_ns is None:
            return
        wanted = self._step_clock.due(now_ns, self._steps)
        if wanted.steps == 0:
            if self._follow_ros_clock and self._step_clock.jumped_back(now_ns, self._steps):
                # The external clock jumped back (a looping bag): continue from here.
                self.time.restart_at(
                    self.get_clock().now().nanoseconds, self._steps * self._step_ns
                )
            return
        due = wanted.steps
        if wanted.dropped:
            self.stats.dropped_s += wanted.dropped * self._dt
            self.time.drop(wanted.dropped * self._step_ns)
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
                # Its stamp is the reused messages' one: set even when none of them is filled.
                self._reused.set_stamp(stamp_ns)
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
            channel.clear()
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
                self.get_logger().info(f"drum_max_speed now {param.value:g} rad/s")
            elif param.name == "drum_max_acceleration":
                self._sim.set_drum_limits(max_acceleration=param.value)
                self._record_event("drum_limits", max_acceleration=param.value)
                self.get_logger().info(f"drum_max_acceleration now {param.value:g} rad/s^2")
            elif param.name == "command_timeout":
                self._command_timeout = param.value
                self.get_logger().info(f"command_timeout now {param.value:g} s")

    # ------------------------------------------------------------------------ diagnostics

    def diagnostic_status(self) -> DiagnosticStatus:
        """The node's status now: level, a one-line message, and its figures
        (:func:`crane_dynamics.node.diagnostics.status` of a snapshot of the node)."""
        message, self._reported = diagnostics.status(self.snapshot(), self._reported)
        return message

    def snapshot(self) -> diagnostics.Snapshot:
        """What the diagnostics are made of, now. Reading it logs what is new to log: a
        command publisher the node cannot hear, a recording that failed in its thread."""
        now_ns = self._steps * self._step_ns
        channels = []
        for channel in self._inputs:
            command = channel.command
            channels.append(
                diagnostics.Channel(
                    name=channel.name,
                    topic=channel.topic.name,
                    unit=channel.unit,
                    limit=channel.limit,
                    command=None if command is None else command.value,
                    command_age_s=0.0
                    if command is None
                    else max(0.0, (now_ns - command.received_ns) * 1e-9),
                    rate_hz=channel.rate_hz(now_ns),
                    applied=channel.applied,
                    clamped=channel.clamped,
                    rejected=channel.rejected,
                    late=channel.late,
                )
            )
        clock_problem = None
        if self.time.waiting:
            clock_problem = "waiting for /clock"
        elif self._follow_ros_clock:
            reading = self.get_clock().now().nanoseconds
            stalled = self._clock_watch.stalled_for_s(reading, time.monotonic_ns())
            if stalled is not None:
                clock_problem = (
                    f"/clock stopped at {reading * 1e-9:.3f} s: no new time for "
                    f"{stalled:.1f} s (the simulation waits for it)"
                )
        recorder = self._recorder
        if recorder is not None and recorder.error is not None and not self._recording_problem:
            # The writer thread failed (full disk): report it now; the next call raises it.
            self._recording_problem = f"recording stopped: {recorder.error}"
            self.get_logger().error(self._recording_problem)
        state, stats, fault = self._state, self.stats, self._fault
        return diagnostics.Snapshot(
            name=f"{self.get_fully_qualified_name()}: simulation",
            hardware_id=self.crane.name,
            sim_time_s=now_ns * 1e-9,
            model_time_s=float(state.t),
            fault=None if fault is None else (fault.code, fault.message, fault.sim_ns * 1e-9),
            channels=tuple(channels),
            command_timeout_s=self._command_timeout,
            drum_speed=float(state.drum_speed),
            trolley_position=float(state.trolley_position),
            trolley_speed=float(state.trolley_speed),
            bridge_angle=float(state.bridge_angle),
            bridge_speed=float(state.bridge_speed),
            brake_engaged=bool(state.brake_engaged),
            span_names=tuple(self.crane.span_names),
            span_tensions=tuple(float(t) for t in state.span_tensions),
            max_tension_limit=float(self.crane.limits.max_tension),
            load_mass=float(self.crane.load.mass),
            step_time_last_ms=1e3 * stats.step_s[-1] if stats.step_s else 0.0,
            step_time_p99_ms=stats.percentile_ms("step_s", 99),
            tick_time_p99_ms=stats.percentile_ms("tick_s", 99),
            latency_p99_ms=stats.percentile_ms("latency_s", 99),
            publish_time_p99_ms=stats.percentile_ms("publish_s", 99),
            commands_received=stats.commands,
            unheard=tuple(self._unheard_command_publishers()),
            missed_periods=stats.missed_periods,
            dropped_s=stats.dropped_s,
            real_time_factor=self._rtf,
            version=crane_dynamics.__version__,
            clock_problem=clock_problem,
            record_path=self.settings.record_path,
            recording_problem=self._recording_problem,
            recording_dropped=recorder.dropped if recorder is not None else 0,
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
                time_offset_ns=self.time.epoch_ns or 0,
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
        f"Simulates a polar crane's hook block; see {_node_doc()}."
    )


def _node_doc() -> str:
    """Where this install keeps docs/node.md: ``share/crane_dynamics/doc`` (colcon), else the
    source checkout's ``docs/``."""
    from crane_dynamics.package_data import config_dir

    config = config_dir()
    if config is not None:
        for folder in ("doc", "docs"):
            path = config.parent / folder / "node.md"
            if path.is_file():
                return str(path)
    return "docs/node.md in the crane_dynamics sources"


def main(args: list[str] | None = None, recorder_factory: RecorderFactory | None = None) -> int:
    """Run the node until SIGINT or SIGTERM. Exit code 0 on a clean shutdown, 2 on bad input.

    ``recorder_factory`` records ``record_path`` (the ``crane_node`` executable,
    :func:`crane_dynamics.cli.node_main`, passes the recording tools' one)."""
    argv = list(sys.argv if args is None else args)
    special = _special_params_file(argv)
    if special is not None:
        print(f"crane_node: {special}", file=sys.stderr)
        return 2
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


def _special_params_file(argv: list[str]) -> str | None:
    """The line refusing a ``--params-file`` that is a FIFO, a device or a socket (rcl would
    block reading it), before rclpy opens it; None if there is none."""
    for option, path in zip(argv, argv[1:]):
        if option != "--params-file":
            continue
        try:
            refuse_special_file(path)
        except YamlSourceError as exc:
            return f"--params-file {path}: {exc.reason}"
    return None


def _ignore_stop_signals() -> None:
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)


if __name__ == "__main__":
    sys.exit(main())
