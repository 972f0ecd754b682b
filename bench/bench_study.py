"""Benchmark of a design study on Dask: cases per second, and the time per case against a
single `simulate` run of the same scenario.

Runs the first --cases cases of a study (default: config/studies/tolerances.yaml, the paper's
lift with the crane maker's tolerances) on a local Dask cluster of --workers single-threaded
processes (default: one per core), writing Parquet parts to a temporary directory, then times
one nominal run of the scenario as `crane-dynamics simulate` does it (run_scenario and the
summary, no CSV), in this process. Prints:
  - the cluster's start-up time (not counted in the rates),
  - cases per second and the wall time per case over the study,
  - the worker time per case (wall time x workers / cases) against the single run: the
    study's overhead per case (crane building, scheduling, Parquet) is the difference.
Usage: python bench/bench_study.py [--cases N] [--workers W] [--evaluate statics] [STUDY]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", nargs="?", default=str(ROOT / "config" / "studies" /
                                                        "tolerances.yaml"))
    parser.add_argument("--cases", type=int, default=8, help="cases to run (default 8)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--evaluate", choices=("scenario", "statics"),
                        help="override the study's evaluation")
    parser.add_argument("--batch-size", type=int, help="override the study's batch size")
    args = parser.parse_args()

    from distributed import Client, LocalCluster

    from crane_dynamics.scenario import SummaryBuilder, run_scenario
    from crane_dynamics.study import load_study, run

    study = load_study(args.study)
    if args.evaluate:
        study = study.evaluated_by(args.evaluate)
    changes = {"samples": args.cases} if study.kind == "monte_carlo" else {}
    if args.batch_size:
        changes["batch_size"] = args.batch_size
    study = dataclasses.replace(study, **changes)
    cases = min(args.cases, study.case_count)
    print(f"study {study.name}: {cases} cases of {study.scenario.name} ({study.evaluate}), "
          f"batches of {study.batch_size}, {args.workers} worker(s), {len(study.parameters)} "
          f"parameters")

    start = time.perf_counter()
    cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    client = Client(cluster)
    started = time.perf_counter() - start
    try:
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            frame = run(study, client=client, out=Path(out) / "study")
            wall = time.perf_counter() - start
    finally:
        client.close()
        cluster.close()
    statuses = ", ".join(f"{n} {s}" for s, n in frame["status"].value_counts().items())

    start = time.perf_counter()
    builder = SummaryBuilder()
    for record in run_scenario(study.scenario, study.crane):
        if record.is_output:
            builder.add(record.state)
    builder.build()
    single = time.perf_counter() - start

    per_case = wall / len(frame)
    worker_per_case = per_case * args.workers
    print(f"cluster start-up: {started:.1f} s")
    print(f"study: {len(frame)} cases ({statuses}) in {wall:.1f} s: {len(frame) / wall:.3f} "
          f"cases/s, {per_case:.2f} s wall per case, {worker_per_case:.2f} s worker time "
          f"per case")
    print(f"single simulate run (this process): {single:.2f} s; worker time per case / single "
          f"run = {worker_per_case / single:.2f}")
    print(f"a study of 1000 such cases: about {1000 * per_case / 60:.0f} min on "
          f"{args.workers} worker(s)")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
