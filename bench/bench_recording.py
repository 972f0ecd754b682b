"""Benchmark of the recording tools. Prints the figures; exits 1 if a target is missed.

1. Recording overhead on the node's 50 Hz step: one publish period of the node (internal step
   0.02 s: one model step, the state messages built, markers at 10 Hz) timed without and with
   recording (the published messages, the applied command and the complete state), one period
   per 20 ms slot like the node's timer, plain and recorded slots alternating. With
   ``background=True`` (as the node records) the tick only queues the work, and the writer
   thread does it once the tick is over: the time the tick spends in the recorder's calls is
   the step-time overhead (target < 10 %); the difference of the period medians is printed as
   a cross-check (it also holds the machine's noise). The synchronous cost (what the writer
   thread spends per period, and what ``simulate --out`` pays) is printed too.
2. Analysing a one-hour run at 50 Hz (180,000 states): the file is written with the node's
   topics (states cycled from a simulated minute, re-stamped), then ``analyze`` (load, eight
   plots, CSV, summary) is timed. Target: < 30 s.

Usage: .venv/bin/python bench/bench_recording.py [--states N] [--keep FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

import numpy as np

import crane_dynamics as cd
from crane_dynamics.interface import messages
from crane_dynamics.recording.analysis import analyze
from crane_dynamics.recording.recorder import RunRecorder

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "polar_crane.yaml"
DT = 0.02
MARKER_EVERY = 5


def overhead(periods: int, tmp: Path, background: bool, paced: bool) -> tuple[float, float, float]:
    """Median node period (ms) without recording, the median added by recording (ms, the
    difference of the two medians: noisy on a shared machine), and the median time the
    period spends in the recorder's calls (ms: exactly what recording adds to the tick)."""
    crane = cd.load_crane(CONFIG)
    builder = messages.StateMessages(crane)

    in_calls: list[float] = []

    def node_period(sim: cd.Simulator, k: int, rec: RunRecorder | None) -> float:
        started = time.perf_counter()
        stamp_ns = k * int(DT * 1e9)
        applied = builder.applied_drum_speed(0.4, messages.stamp_from_ns(stamp_ns))
        spent = 0.0
        if rec is not None:
            mark = time.perf_counter()
            rec.record_message("~/applied_drum_speed", applied, stamp_ns)
            spent += time.perf_counter() - mark
        state = sim.step(0.4, DT)
        stamp = messages.stamp_from_ns(stamp_ns + int(DT * 1e9))
        published = builder.state_messages(state, stamp, with_markers=k % MARKER_EVERY == 0)
        if rec is not None:
            mark = time.perf_counter()
            rec.record_state(state, stamp_ns + int(DT * 1e9), published=published)
            spent += time.perf_counter() - mark
            in_calls.append(spent)
        return time.perf_counter() - started

    plain, recorded = [], []
    sim_a, sim_b = cd.Simulator(crane), cd.Simulator(crane)
    sim_a.reset(at_equilibrium=True)
    sim_b.reset(at_equilibrium=True)
    with RunRecorder(
        tmp / f"overhead_{background}.mcap",
        crane,
        CONFIG.read_text(),
        {"bench": True},
        dt=DT,
        background=background,
    ) as rec:
        node_period(sim_b, 0, rec)  # first-use costs (type support, schemas)
        next_slot = time.monotonic()
        # One period per 20 ms slot, alternating plain and recorded ones, so that both see the
        # same machine load and the writer thread has the rest of its slot, as in the node.
        for k in range(1, 2 * periods + 1):
            if k % 2:
                plain.append(node_period(sim_a, k // 2, None))
            else:
                recorded.append(node_period(sim_b, k // 2, rec))
            if paced:
                next_slot += DT
                time.sleep(max(0.0, next_slot - time.monotonic()))
    base = float(np.median(plain)) * 1e3
    return (base, float(np.median(recorded)) * 1e3 - base, float(np.median(in_calls[1:])) * 1e3)


def write_hour(path: Path, states: int) -> float:
    """Write a run of ``states`` states like the node records it; returns the seconds taken."""
    crane = cd.load_crane(CONFIG)
    sim = cd.Simulator(crane)
    source = [sim.reset(at_equilibrium=True)]
    for k in range(3000):  # one simulated minute, then cycled
        source.append(sim.step(0.3 if k < 1500 else -0.3, DT))
    started = time.perf_counter()
    step_ns = int(DT * 1e9)
    with RunRecorder(
        path,
        crane,
        CONFIG.read_text(),
        {"bench": "one hour"},
        dt=DT,
        marker_period_ns=MARKER_EVERY * step_ns,
    ) as rec:
        rec.record_reset(0, None, True)
        for k in range(states):
            state = dataclasses.replace(source[k % len(source)], t=k * DT)
            if k:
                rec.record_applied((k - 1) * step_ns, 0.3)
            rec.record_state(state, k * step_ns)
    return time.perf_counter() - started


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=180_000, help="states in the long run")
    parser.add_argument(
        "--periods", type=int, default=1000, help="node periods timed (paced at 50 Hz)"
    )
    parser.add_argument("--keep", metavar="FILE", help="keep (or reuse) the long run here")
    args = parser.parse_args()
    ok = True
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        base, added, calls = overhead(args.periods, tmp, background=True, paced=True)
        share = 100.0 * calls / base
        ok &= share < 10.0
        print(f"node period (model step + messages) at 50 Hz: median {base:.3f} ms")
        print(
            f"  recording (background writer, as the node records) adds {calls:.3f} ms to the "
            f"tick = {share:.1f} % (target < 10 %)"
        )
        print(
            f"  cross-check, difference of the period medians with and without: "
            f"{added:+.3f} ms ({100.0 * added / base:+.1f} %; includes machine noise)"
        )
        base_s, _, calls_s = overhead(min(args.periods, 500), tmp, background=False, paced=False)
        print(
            f"  synchronous recording (simulate --out; the writer thread's work per period): "
            f"{calls_s:.3f} ms = {100.0 * calls_s / base_s:.1f} % of a period"
        )

        path = Path(args.keep) if args.keep else tmp / "hour.mcap"
        if not path.exists():
            seconds = write_hour(path, args.states)
            print(
                f"wrote {args.states} states ({args.states * DT / 3600:.2f} h at 50 Hz) in "
                f"{seconds:.1f} s: {path.stat().st_size / 1e6:.1f} MB"
            )
        started = time.perf_counter()
        report = analyze(path, tmp / "analysis", progress=False)
        seconds = time.perf_counter() - started
        ok &= seconds < 30.0
        print(
            f"analyze {args.states} states (load, 8 plots, CSV, summary): {seconds:.1f} s "
            f"(target < 30 s); {len(report.files)} files"
        )
    print("all targets met" if ok else "TARGET MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
