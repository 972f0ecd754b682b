#!/usr/bin/env python3
"""Benchmark of one rclpy publish on this machine: the floor under crane_node's latency.

Publishes the node's state messages (``hook_pose``'s PoseStamped, ``joint_states``'s
JointState, ``rope_tensions``' Float64MultiArray, filled from a model state as the node fills
them) with the node's state QoS, first with no subscriber, then every 2 ms to a subscriber in
another process (as a controller listens), and prints the wall and CPU time of each
``publish`` call (median, p99). The node publishes four such messages a period to a
controller: four of these calls are the middleware's share of its tick (docs/node.md).

Usage: python bench/bench_publish.py [--count 1000]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import textwrap
import time
import uuid

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

import rclpy
from rclpy.context import Context

import crane_dynamics as cd
from crane_dynamics.interface import messages, topics
from crane_dynamics.interface.rclpy_qos import to_rclpy

SUBSCRIBER = textwrap.dedent("""
    import sys, rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from crane_dynamics.interface import topics
    from crane_dynamics.interface.rclpy_qos import to_rclpy
    namespace, name = sys.argv[1], sys.argv[2]
    rclpy.init()
    node = rclpy.create_node("bench_publish_listener", namespace=namespace)
    topic = topics.topic(name)
    node.create_subscription(topic.msg_type, name, lambda msg: None, to_rclpy(topic.qos))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
""")


def timed(publisher, msg, count: int, pause: float) -> tuple[list[float], list[float]]:
    """Wall and CPU seconds of ``count`` publishes, ``pause`` seconds apart, sorted."""
    wall, cpu = [], []
    for _ in range(count):
        started, started_cpu = time.perf_counter(), time.thread_time()
        publisher.publish(msg)
        cpu.append(time.thread_time() - started_cpu)
        wall.append(time.perf_counter() - started)
        if pause:
            time.sleep(pause)
    return sorted(wall), sorted(cpu)


def figure(values: list[float]) -> str:
    return (
        f"median {1e6 * values[len(values) // 2]:6.1f} us  "
        f"p99 {1e6 * values[min(len(values) - 1, int(0.99 * len(values)))]:7.1f} us"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=1000, help="publishes per case")
    args = parser.parse_args()
    crane = cd.load_crane(
        os.path.join(os.path.dirname(__file__), "..", "config", "polar_crane.yaml")
    )
    sim = cd.Simulator(crane)
    sim.reset(at_equilibrium=True)
    state = sim.step(0.3, 0.02)
    built = messages.StateMessages(crane, "world", "hook_block", "crane_trolley")
    filled = built.state_messages(state, messages.stamp_from_ns(0), with_markers=False)
    namespace = f"/benchpub{uuid.uuid4().hex[:6]}"
    context = Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("bench_publish", namespace=namespace, context=context)
        print(
            f"one rclpy publish ({os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')}, "
            f"the node's state QoS), {args.count} per case:"
        )
        for name in ("hook_pose", "joint_states", "rope_tensions"):
            topic = topics.topic(name)
            publisher = node.create_publisher(topic.msg_type, name, to_rclpy(topic.qos))
            msg = filled[name]
            timed(publisher, msg, 50, 0.0)
            wall, cpu = timed(publisher, msg, args.count, 0.0)
            print(f"  {name:<14} no subscriber:           wall {figure(wall)}  CPU {figure(cpu)}")
            listener = subprocess.Popen([sys.executable, "-c", SUBSCRIBER, namespace, name])
            try:
                deadline = time.monotonic() + 20.0
                while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
                    time.sleep(0.01)
                if publisher.get_subscription_count() == 0:
                    print(f"  {name}: the subscriber was not discovered in 20 s")
                    return 1
                time.sleep(1.0)
                wall, cpu = timed(publisher, msg, args.count, 0.002)
                print(
                    f"  {name:<14} subscriber in a process: wall {figure(wall)}  CPU {figure(cpu)}"
                )
            finally:
                listener.terminate()
                listener.wait(timeout=10)
            node.destroy_publisher(publisher)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    return 0


if __name__ == "__main__":
    sys.exit(main())
