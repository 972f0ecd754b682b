#!/usr/bin/env python3
"""Benchmark of a step with cold caches: what one step costs in a node, between its ticks.

``bench_model.py`` times steps back to back, with the kernels' code and data in the caches. A
node steps once a period and does other work in between (its executor takes 1000 commands a
second), or sleeps. This prints the CPU time (its thread) of one step, and of the state's
readout (the fields a node publishes, one compiled call), in three settings, p50 / p90 of
``--steps`` steps:

- back to back;
- after ``--gap`` ms asleep (an idle node between ticks);
- after ``--gap`` ms of other Python work (a busy executor between ticks).

The drive is a slow sine of the drum speed, as bench_node.py's commander sends.
Usage: python bench/bench_cold.py [--steps 300] [--gap 20]
"""

from __future__ import annotations

import argparse
import gc
import math
import time
from pathlib import Path

import crane_dynamics as cd
from crane_dynamics.model.state import readout

ROOT = Path(__file__).resolve().parents[1]


def other_work(seconds: float) -> int:
    """Python work for ``seconds``: objects made, formatted and dropped, as an executor's."""
    end = time.perf_counter() + seconds
    total = 0
    while time.perf_counter() < end:
        total += sum(len(str({"value": i, "name": f"n{i}"})) for i in range(200))
    return total


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300, help="steps per setting")
    parser.add_argument("--gap", type=float, default=20.0, help="ms between steps")
    args = parser.parse_args()
    sim = cd.Simulator(cd.load_crane(ROOT / "config" / "polar_crane.yaml"))
    dt, k = 0.02, 0
    for _ in range(100):  # warm up (numba's cache loaded, the tracking started)
        k += 1
        sim.step(0.8 * math.sin(k * dt * 2.0 * math.pi / 10.0), dt)
    gc.collect()
    gc.freeze()
    gap = args.gap * 1e-3
    print(
        f"one step of the paper's crane (dt {dt:g} s, tracking on) and its readout, CPU time "
        f"of the thread, p50 / p90 of {args.steps}:"
    )
    for setting, between in (
        ("back to back", None),
        (f"after {args.gap:g} ms asleep", time.sleep),
        (f"after {args.gap:g} ms of Python work", other_work),
    ):
        steps, readouts = [], []
        for _ in range(args.steps):
            if between is not None:
                between(gap)
            k += 1
            start = time.thread_time()
            state = sim.step(0.8 * math.sin(k * dt * 2.0 * math.pi / 10.0), dt)
            stepped = time.thread_time()
            readout(state)
            steps.append(stepped - start)
            readouts.append(time.thread_time() - stepped)
        steps.sort()
        readouts.sort()
        n = len(steps)
        print(
            f"  {setting:<32} step {1e6 * steps[n // 2]:6.1f} / {1e6 * steps[9 * n // 10]:6.1f} us"
            f"   readout {1e6 * readouts[n // 2]:5.1f} / {1e6 * readouts[9 * n // 10]:5.1f} us"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
