#!/usr/bin/env python3
"""Benchmark of crane_node: step latency at 50 Hz under a 1 kHz command stream, and CPU.

The node runs in this process (so its own timing figures can be read); a second process
publishes ``drum_speed_cmd`` at 1 kHz (a slow sine, so the crane moves without faults). After
the run it prints:

- latency: from each publish period's boundary (the state is due) to the end of its
  publication, wall time, p50 / p99 / max (target: p99 < 1 ms);
- the tick's work (wall time), its CPU time in the node's thread, the model step alone, the
  time inside rclpy's ``publish`` calls, and the tick's start delay from the last boundary it
  is due for (the executor's wake-up) (p50 / p99);
- missed publish periods (target: 0) and simulation time dropped for overload;
- CPU used by the node's process and by the commander, as a share of one core;
- commands received against commands sent, and the state messages the commander received.

The commander subscribes, as a controller would, to the state topics of ``--subscribe``
(default ``control``: hook_pose, hook_twist, joint_states, rope_tensions; ``all``: every
per-period topic and the applied commands; ``none``). The node publishes only on topics with
a subscriber, so the choice changes the node's work: compare runs with the same choice.

With ``--travel`` the commander also moves the trolley and slews the bridge (slow sines on
``trolley_speed_cmd`` and ``bridge_speed_cmd``, each at the command rate too).

Usage: python bench/bench_node.py [--duration 20] [--rate 50] [--command-rate 1000]
       [--no-equilibrium] [--record PATH] [--travel] [--subscribe control|all|none]
       [--thread-priority N]
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import subprocess
import sys
import textwrap
import time
import uuid

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from crane_dynamics.node.crane_node import CraneNode, TickStats

COMMANDER = textwrap.dedent("""
    import json, math, os, sys, threading, time
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64
    from crane_dynamics.interface import topics
    from crane_dynamics.interface.rclpy_qos import to_rclpy
    namespace, rate, duration = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    travel = sys.argv[4] == "travel"
    subscribed = [name for name in sys.argv[5].split(",") if name]
    rclpy.init()
    node = rclpy.create_node("bench_commander", namespace=namespace)
    # The state topics a controller listens to, taken in a thread of their own.
    listener = rclpy.create_node("bench_listener", namespace=namespace)
    received = {name: 0 for name in subscribed}
    def counter(name):
        def count(msg):
            received[name] += 1
        return count
    for name in subscribed:
        topic = topics.topic(name)
        listener.create_subscription(topic.msg_type, name.replace("~/", "crane_node/"),
                                     counter(name), to_rclpy(topic.qos))
    executor = SingleThreadedExecutor()
    executor.add_node(listener)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    pub = node.create_publisher(Float64, "drum_speed_cmd", 10)
    trolley = node.create_publisher(Float64, "trolley_speed_cmd", 10)
    bridge = node.create_publisher(Float64, "bridge_speed_cmd", 10)
    deadline = time.monotonic() + 5.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    start = time.monotonic()
    sent, loops, period = 0, 0, 1.0 / rate
    while True:
        now = time.monotonic() - start
        if now >= duration:
            break
        pub.publish(Float64(data=0.8 * math.sin(2.0 * math.pi * now / 10.0)))
        sent += 1
        if travel:
            trolley.publish(Float64(data=0.2 * math.sin(2.0 * math.pi * now / 16.0)))
            bridge.publish(Float64(data=0.01 * math.sin(2.0 * math.pi * now / 20.0)))
            sent += 2
        loops += 1
        pause = start + loops * period - time.monotonic()
        if pause > 0:
            time.sleep(pause)
    time.sleep(0.2)
    print(json.dumps({"sent": sent, "received": received}))
    executor.shutdown(timeout_sec=1.0)
    # Joined before the interpreter exits: a thread still inside rclpy's wait then aborts
    # the process ("terminate called without an active exception").
    spinner.join(timeout=2.0)
    listener.destroy_node()
    node.destroy_node()
    rclpy.try_shutdown()
""")


SUBSCRIPTIONS = {
    "control": ("hook_pose", "hook_twist", "joint_states", "rope_tensions"),
    "all": (
        "hook_pose",
        "hook_pose_trolley",
        "hook_twist",
        "static_pose",
        "joint_states",
        "rope_tensions",
        "markers",
        "~/applied_drum_speed",
        "~/applied_travel_speed",
    ),
    "none": (),
}


def percentiles(values, qs=(50, 99, 100)) -> list[float]:
    data = sorted(values)
    if not data:
        return [float("nan")] * len(qs)
    return [1e3 * data[min(len(data) - 1, int(q / 100.0 * len(data)))] for q in qs]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="seconds (default 20)")
    parser.add_argument("--rate", type=float, default=50.0, help="publish rate, Hz")
    parser.add_argument("--command-rate", type=float, default=1000.0, help="commands per s")
    parser.add_argument(
        "--no-equilibrium", action="store_true", help="track_equilibrium false (no static_pose)"
    )
    parser.add_argument("--marker-rate", type=float, default=10.0, help="markers, Hz")
    parser.add_argument("--record", default="", help="record_path (MCAP) during the run")
    parser.add_argument(
        "--travel", action="store_true", help="also command the trolley and the bridge (slow sines)"
    )
    parser.add_argument(
        "--subscribe",
        choices=tuple(SUBSCRIPTIONS),
        default="control",
        help="state topics the commander subscribes to (default control)",
    )
    parser.add_argument(
        "--thread-priority",
        type=int,
        default=0,
        help="the node's thread_priority (SCHED_FIFO 1-99; default 0: normal)",
    )
    args = parser.parse_args()

    namespace = f"/bench{uuid.uuid4().hex[:6]}"
    context = Context()
    rclpy.init(context=context)
    try:
        node = CraneNode(
            context=context,
            namespace=namespace,
            parameter_overrides=[
                Parameter("publish_rate", value=args.rate),
                Parameter("internal_step", value=1.0 / args.rate),
                Parameter("track_equilibrium", value=not args.no_equilibrium),
                Parameter("marker_rate", value=args.marker_rate),
                Parameter("record_path", value=args.record),
                Parameter("thread_priority", value=args.thread_priority),
            ],
        )
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        commander = subprocess.Popen(
            [
                sys.executable,
                "-c",
                COMMANDER,
                namespace,
                str(args.command_rate),
                str(args.duration),
                "travel" if args.travel else "drum",
                ",".join(SUBSCRIPTIONS[args.subscribe]),
            ],
            stdout=subprocess.PIPE,
            text=True,
        )
        # As crane_node's main() does; after the commander started, which must not inherit it
        # (a controller of its own runs at normal priority).
        realtime = node.use_thread_priority()
        # Warm up (discovery, first allocations), then measure from a clean slate.
        warm_until = time.monotonic() + 1.0
        wanted = [node._pubs[name] for name in SUBSCRIPTIONS[args.subscribe]]
        discovery_deadline = time.monotonic() + 10.0
        while time.monotonic() < discovery_deadline and not all(
            pub.get_subscription_count() for pub in wanted
        ):
            executor.spin_once(timeout_sec=0.05)
            warm_until = time.monotonic() + 1.0
        gc.collect()  # a full collection takes ~0.1 s here: the ticks catch up before the
        gc.freeze()  # measurement (as crane_node's main() does after start-up)
        while time.monotonic() < warm_until:
            executor.spin_once(timeout_sec=0.05)
        node.stats = TickStats(window=int(args.duration * args.rate * 2) + 100)
        cpu0, wall0 = time.process_time(), time.monotonic()
        end = wall0 + args.duration - 1.0
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        cpu, wall = time.process_time() - cpu0, time.monotonic() - wall0
        stats, steps = node.stats, node._steps
        fault = node._fault
        sent_text, _ = commander.communicate(timeout=args.duration + 30)
        children = os.times()
        commander_cpu = children.children_user + children.children_system
        CraneNode.drop_thread_priority()  # as crane_node's main does before tearing down
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)

    latency = percentiles(stats.latency_s)
    tick = percentiles(stats.tick_s)
    step = percentiles(stats.step_s)
    tick_cpu = percentiles(getattr(stats, "tick_cpu_s", ()))
    publishing = percentiles(getattr(stats, "publish_s", ()))
    start_delay = percentiles(getattr(stats, "start_delay_s", ()))
    report = json.loads(sent_text.strip() or '{"sent": 0, "received": {}}')
    sent = int(report["sent"])
    print(
        f"crane_node benchmark: {args.rate:g} Hz publish, {args.command_rate:g} Hz commands, "
        f"{wall:.1f} s measured, track_equilibrium={not args.no_equilibrium}"
        + f", subscribed: {args.subscribe}"
        + (", trolley and bridge moving" if args.travel else "")
        + (f", recording to {args.record}" if args.record else "")
        + (f", node thread SCHED_FIFO {args.thread_priority}" if realtime else "")
    )
    print(
        f"  latency (period boundary -> published): p50 {latency[0]:.2f} ms  "
        f"p99 {latency[1]:.2f} ms  max {latency[2]:.2f} ms   (target p99 < 1 ms)"
    )
    print(
        f"  tick work (step + publish):              p50 {tick[0]:.2f} ms  "
        f"p99 {tick[1]:.2f} ms  max {tick[2]:.2f} ms"
    )
    print(
        f"  tick CPU time (its thread):              p50 {tick_cpu[0]:.2f} ms  "
        f"p99 {tick_cpu[1]:.2f} ms  max {tick_cpu[2]:.2f} ms"
    )
    print(
        f"  model step alone:                        p50 {step[0]:.2f} ms  "
        f"p99 {step[1]:.2f} ms  max {step[2]:.2f} ms"
    )
    print(
        f"  in rclpy publish (per tick):             p50 {publishing[0]:.2f} ms  "
        f"p99 {publishing[1]:.2f} ms  max {publishing[2]:.2f} ms"
    )
    print(
        f"  tick start after its boundary:           p50 {start_delay[0]:.2f} ms  "
        f"p99 {start_delay[1]:.2f} ms  max {start_delay[2]:.2f} ms"
    )
    print(
        f"  publish periods: {len(stats.latency_s)} published, {stats.missed_periods} missed "
        f"(target 0), {stats.dropped_s:.2f} s dropped; {steps} steps in all"
    )
    print(
        f"  CPU: node process {100.0 * cpu / wall:.1f} % of one core; commander "
        f"{100.0 * commander_cpu / args.duration:.1f} %"
    )
    print(
        f"  commands: {sent / args.duration:.0f} /s sent, {stats.commands / wall:.0f} /s "
        "received during the measurement"
        + (f"; FAULT {fault.code}: {fault.message}" if fault else "")
    )
    if report["received"]:
        print(
            "  state messages received by the commander (whole run): "
            + ", ".join(f"{name} {count}" for name, count in report["received"].items())
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
