"""Benchmark: ``crane-dynamics analyze`` of a one-hour node run (180,000 states at 50 Hz).

    .venv/bin/python bench/bench_analysis.py [--states N] [--keep FILE] [--profile]

The run is written as the node records it (states of a simulated minute of hoisting and
lowering, cycled; the commands applied; markers at 10 Hz), once: ``--keep FILE`` keeps it for
later runs. Then ``analyze`` runs as the CLI does (the 8 figures, the travel figures, the CSV,
the summary), timed as a whole and by stage: loading (the reader's), the summary, the static
path of Figs. 18-19, the figures, the CSV. Target: the whole under 10 s.
``--profile`` prints cProfile's top 25 functions by cumulative time.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import pstats
import resource
import sys
import tempfile
import time
from pathlib import Path

import crane_dynamics as cd
from crane_dynamics.recording.analysis import analyze
from crane_dynamics.recording.recorder import RunRecorder

CONFIG = Path(__file__).resolve().parents[1] / "config" / "polar_crane.yaml"
DT = 0.02
MARKER_EVERY = 5  # states: 10 Hz, the node's default


def write_run(path: Path, states: int) -> float:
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
        {"bench": "analysis"},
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
    parser.add_argument("--states", type=int, default=180_000, help="states in the run")
    parser.add_argument("--keep", metavar="FILE", help="keep (or reuse) the run here")
    parser.add_argument("--profile", action="store_true", help="print cProfile's top 25")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        path = Path(args.keep) if args.keep else tmp / "hour.mcap"
        if not path.exists():
            seconds = write_run(path, args.states)
            print(
                f"wrote {args.states} states ({args.states * DT / 3600:.2f} h at 50 Hz) in "
                f"{seconds:.1f} s: {path.stat().st_size / 1e6:.1f} MB"
            )
        from crane_dynamics.recording.reader import load_run

        started = time.perf_counter()
        run = load_run(path, inputs=False)
        load_s = time.perf_counter() - started
        print(f"load_run alone: {len(run)} states in {load_s:.2f} s (the reader's; target < 3 s)")
        del run

        stamps: list[tuple[float, str]] = []
        profiler = cProfile.Profile() if args.profile else None
        cpu = time.process_time()
        children = resource.getrusage(resource.RUSAGE_CHILDREN)
        started = time.perf_counter()
        if profiler is not None:
            profiler.enable()
        report = analyze(
            path,
            tmp / "analysis",
            on_file=lambda p: stamps.append((time.perf_counter(), p.name)),
            timings=(timings := {}),
        )
        if profiler is not None:
            profiler.disable()
        total = time.perf_counter() - started
        cpu = time.process_time() - cpu
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        child = (after.ru_utime + after.ru_stime) - (children.ru_utime + children.ru_stime)
        print(
            f"analyze: {total:.2f} s wall (target < 10 s), {len(report.files)} files, "
            f"{len(report.lines)} summary lines; CPU {cpu:.2f} s in the process, "
            f"{child:.2f} s in the CSV writer (a child, beside the figures)"
        )
        for stage, seconds in timings.items():
            if not stage.endswith("(CPU)"):
                print(f"  {stage}: {seconds:.2f} s wall, {timings[stage + ' (CPU)']:.2f} s CPU")
        previous = started
        for stamp, name in stamps:
            print(f"    {name} done after {stamp - previous:.2f} s")
            previous = stamp
        if profiler is not None:
            pstats.Stats(profiler).sort_stats("cumulative").print_stats(25)
    print("target met" if total < 10.0 else "TARGET MISSED")
    return 0 if total < 10.0 else 1


if __name__ == "__main__":
    sys.exit(main())
