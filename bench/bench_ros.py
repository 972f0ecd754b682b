"""Benchmark of the ROS tool-chain additions (TF, odometry, URDF, repair). Prints the figures.

1. What TF and odometry add to each publish period: building ``hook_odom`` and the
   ``frame_id -> block`` transform from a state (median and p99, microseconds), next to
   building the state messages the node already published.
2. Building the robot description (URDF) of the example crane (ms, once at start).
3. ``crane-dynamics repair`` throughput: a node-like recording of ``--seconds`` simulated
   seconds (states cycled from a simulated run, written with the node's recorder in ordered
   mode), cut at 90 % of its size, repaired; messages per second and MB per second.

Usage: .venv/bin/python bench/bench_ros.py [--seconds S]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

import numpy as np

import crane_dynamics as cd
from crane_dynamics.interface import (
    messages,
    tf,
    urdf,
)
from crane_dynamics.recording.recorder import RunRecorder
from crane_dynamics.recording.repair import repair

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "polar_crane.yaml"
DT = 0.02


def _states(crane: cd.Crane, count: int) -> list:
    sim = cd.Simulator(crane, track_equilibrium=False)
    sim.reset(hook_position=(0.3, 0.2, -28.0))
    return [sim.step(0.6, DT) for _ in range(count)]


def per_state_us(function, states: list, repeat: int = 3) -> tuple[float, float]:
    times = []
    for _ in range(repeat):
        for index, state in enumerate(states):
            stamp = messages.stamp_from_ns(index * 20_000_000)
            started = time.perf_counter()
            function(state, stamp)
            times.append(time.perf_counter() - started)
    data = np.array(times) * 1e6
    return float(np.median(data)), float(np.percentile(data, 99))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--seconds",
        type=float,
        default=300.0,
        help="simulated seconds of the recording to repair (default 300)",
    )
    args = parser.parse_args()
    crane = cd.load_crane(CONFIG)
    states = _states(crane, 250)
    frames = tf.CraneFrames(crane, "crane_trolley", "hook_block")
    builder = messages.StateMessages(crane)

    def tf_and_odom(state, stamp) -> None:
        frames.odometry(state, stamp)
        frames.block_transform(state, stamp)

    median, p99 = per_state_us(tf_and_odom, states)
    base_median, base_p99 = per_state_us(
        lambda s, stamp: builder.state_messages(s, stamp, with_markers=False), states
    )
    print(
        f"hook_odom + block transform per publish: median {median:.1f} us, p99 {p99:.1f} us "
        f"(the state messages: median {base_median:.1f} us, p99 {base_p99:.1f} us)"
    )

    started = time.perf_counter()
    for _ in range(20):
        urdf.robot_description(crane)
    print(f"robot description of {crane.name}: {(time.perf_counter() - started) / 20 * 1e3:.2f} ms")

    with tempfile.TemporaryDirectory() as tmp:
        source = Path(tmp) / "run.mcap"
        count = int(args.seconds / DT)
        with RunRecorder(
            source, crane, CONFIG.read_text(), {"bench": True}, dt=DT, ordered=True
        ) as recorder:
            for k in range(count):
                stamp_ns = k * 20_000_000
                state = states[k % len(states)]
                recorder.record_applied(stamp_ns, 0.6)
                recorder.record_state(state, stamp_ns + 20_000_000)
                recorder.release(stamp_ns + 20_000_000)
        data = source.read_bytes()
        cut = Path(tmp) / "cut.mcap"
        cut.write_bytes(data[: len(data) * 9 // 10])
        started = time.perf_counter()
        report = repair(cut, Path(tmp) / "repaired.mcap")
        elapsed = time.perf_counter() - started
        size_mb = len(data) * 0.9 / 1e6
        print(
            f"repair of a cut {args.seconds:g} s node-like recording ({size_mb:.1f} MB, "
            f"{report.messages} messages): {elapsed:.2f} s, "
            f"{report.messages / elapsed:,.0f} messages/s, {size_mb / elapsed:.1f} MB/s"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
