"""Benchmark of the recording tools. Prints the figures; exits 1 if a target is missed.

1. Recording overhead on the node's 50 Hz step: one publish period of the node (internal step
   0.02 s: one model step, the state messages built, markers at 10 Hz) timed without and with
   recording (the published messages, the applied command and the complete state), paced at
   50 Hz like the node's timer. With ``background=True`` (as the node records) the period only
   queues the work and a writer thread does it in the idle rest of the period: that is the
   step-time overhead (target < 10 %). The synchronous cost (what the writer thread spends per
   period, i.e. the CPU cost of recording) is printed too.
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

import numpy as np  # noqa: E402

import crane_dynamics as cd  # noqa: E402
from crane_dynamics.node import messages  # noqa: E402
from crane_dynamics.recording.analysis import analyze  # noqa: E402
from crane_dynamics.recording.recorder import RunRecorder  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "polar_crane.yaml"
DT = 0.02
MARKER_EVERY = 5


def overhead(periods: int, tmp: Path, background: bool, paced: bool) -> tuple[float, float]:
    """Mean node period work (ms) without recording, and the mean added by recording (ms)."""
    crane = cd.load_crane(CONFIG)
    builder = messages.StateMessages(crane)

    def node_period(sim: cd.Simulator, k: int, rec: RunRecorder | None) -> float:
        started = time.perf_counter()
        stamp_ns = k * int(DT * 1e9)
        applied = builder.applied_drum_speed(0.4, messages.stamp_from_ns(stamp_ns))
        if rec is not None:
            rec.record_message("~/applied_drum_speed", applied, stamp_ns)
        state = sim.step(0.4, DT)
        stamp = messages.stamp_from_ns(stamp_ns + int(DT * 1e9))
        published = builder.state_messages(state, stamp, with_markers=k % MARKER_EVERY == 0)
        if rec is not None:
            rec.record_state(state, stamp_ns + int(DT * 1e9), published=published)
        return time.perf_counter() - started

    plain, recorded = [], []
    sim_a, sim_b = cd.Simulator(crane), cd.Simulator(crane)
    sim_a.reset(at_equilibrium=True)
    sim_b.reset(at_equilibrium=True)
    with RunRecorder(tmp / f"overhead_{background}.mcap", crane, CONFIG.read_text(),
                     {"bench": True}, dt=DT, background=background) as rec:
        node_period(sim_b, 0, rec)           # first-use costs (type support, schemas)
        next_slot = time.monotonic()
        # Interleave the two in one 20 ms slot, so that both see the same machine load, and
        # alternate which goes first.
        for k in range(1, periods + 1):
            if k % 2:
                plain.append(node_period(sim_a, k, None))
                recorded.append(node_period(sim_b, k, rec))
            else:
                recorded.append(node_period(sim_b, k, rec))
                plain.append(node_period(sim_a, k, None))
            if paced:
                next_slot += DT
                time.sleep(max(0.0, next_slot - time.monotonic()))
    base = float(np.median(plain)) * 1e3
    return base, float(np.median(recorded)) * 1e3 - base


def write_hour(path: Path, states: int) -> float:
    """Write a run of ``states`` states like the node records it; returns the seconds taken."""
    crane = cd.load_crane(CONFIG)
    sim = cd.Simulator(crane)
    source = [sim.reset(at_equilibrium=True)]
    for k in range(3000):                      # one simulated minute, then cycled
        source.append(sim.step(0.3 if k < 1500 else -0.3, DT))
    started = time.perf_counter()
    step_ns = int(DT * 1e9)
    with RunRecorder(path, crane, CONFIG.read_text(), {"bench": "one hour"}, dt=DT,
                     marker_period_ns=MARKER_EVERY * step_ns) as rec:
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
    parser.add_argument("--periods", type=int, default=1000,
                        help="node periods timed (paced at 50 Hz)")
    parser.add_argument("--keep", metavar="FILE", help="keep (or reuse) the long run here")
    args = parser.parse_args()
    ok = True
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        base, added = overhead(args.periods, tmp, background=True, paced=True)
        share = 100.0 * added / base
        ok &= share < 10.0
        print(f"node period (model step + messages) at 50 Hz: median {base:.3f} ms; recording "
              f"(background writer) adds {added:.3f} ms = {share:.1f} % (target < 10 %)")
        base_s, added_s = overhead(min(args.periods, 500), tmp, background=False, paced=False)
        print(f"  synchronous recording cost per period (the writer thread's work): "
              f"{added_s:.3f} ms = {100.0 * added_s / base_s:.1f} % of a period's work")

        path = Path(args.keep) if args.keep else tmp / "hour.mcap"
        if not path.exists():
            seconds = write_hour(path, args.states)
            print(f"wrote {args.states} states ({args.states * DT / 3600:.2f} h at 50 Hz) in "
                  f"{seconds:.1f} s: {path.stat().st_size / 1e6:.1f} MB")
        started = time.perf_counter()
        report = analyze(path, tmp / "analysis", progress=False)
        seconds = time.perf_counter() - started
        ok &= seconds < 30.0
        print(f"analyze {args.states} states (load, 8 plots, CSV, summary): {seconds:.1f} s "
              f"(target < 30 s); {len(report.files)} files")
    print("all targets met" if ok else "TARGET MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
