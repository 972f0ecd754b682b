"""Benchmark of a design study: cases per second on Dask, and the time per case against a
single `simulate` run of the same scenario.

Takes the first --cases cases of a study (default: config/studies/tolerances.yaml, the paper's
lift with the crane maker's tolerances) and measures, in this order:
  1. one nominal run of the scenario as `crane-dynamics simulate` does it (run_scenario and the
     summary, no CSV), in this process: wall and CPU time;
  2. the first --serial cases run serially in this process by crane_dynamics.study.run (crane
     replacement, metrics, rows): wall and CPU time per case, and the CPU ratio to the single
     run (CPU time depends less than wall time on what else the machine runs); then the time
     to build a case's crane (the study's own work per case, beside the lift itself);
  3. all --cases cases on a local Dask cluster of --workers single-threaded processes (default:
     one per core), Parquet parts written to a temporary directory: the cluster's start-up
     (not counted), cases per second and wall time per case.
Usage: python bench/bench_study.py [--cases N] [--serial K] [--workers W]
                                   [--evaluate statics] [--batch-size B] [STUDY]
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
    parser.add_argument(
        "study", nargs="?", default=str(ROOT / "config" / "studies" / "tolerances.yaml")
    )
    parser.add_argument("--cases", type=int, default=8, help="cases on Dask (default 8)")
    parser.add_argument(
        "--serial", type=int, default=1, help="cases run serially in this process (default 1)"
    )
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument(
        "--evaluate", choices=("scenario", "statics"), help="override the study's evaluation"
    )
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
    print(
        f"study {study.name}: {cases} cases of {study.scenario.name} ({study.evaluate}), "
        f"{len(study.parameters)} parameters, batches of {study.batch_size}; "
        f"{args.workers} worker(s)"
    )

    wall, cpu = time.perf_counter(), time.process_time()
    builder = SummaryBuilder()
    for record in run_scenario(study.scenario, study.crane):
        if record.is_output:
            builder.add(record.state)
    builder.build()
    single_wall, single_cpu = time.perf_counter() - wall, time.process_time() - cpu
    print(f"single simulate run: {single_wall:.2f} s wall, {single_cpu:.2f} s CPU")

    serial = min(args.serial, cases)
    if serial:
        first = dataclasses.replace(study, samples=serial) if study.kind == "monte_carlo" else study
        wall, cpu = time.perf_counter(), time.process_time()
        rows = run(first) if study.kind == "monte_carlo" else None
        if rows is None:  # a grid: its first cases, through the same per-case function
            from crane_dynamics.study import evaluate_case

            rows = [evaluate_case(study, case) for case in study.cases()[:serial]]
        serial_wall, serial_cpu = time.perf_counter() - wall, time.process_time() - cpu
        print(
            f"serial study, {serial} case(s): {serial_wall / serial:.2f} s wall, "
            f"{serial_cpu / serial:.2f} s CPU per case; CPU per case / single run = "
            f"{serial_cpu / serial / single_cpu:.3f}"
        )

    from crane_dynamics.study.metrics import build_crane

    sample = study.cases()[:cases]
    wall = time.perf_counter()
    for case in sample * max(1, 200 // len(sample)):
        build_crane(study.crane, case)
    replacements = max(1, 200 // len(sample)) * len(sample)
    print(
        f"building a case's crane ({len(study.parameters)} fields replaced): "
        f"{(time.perf_counter() - wall) / replacements * 1e3:.2f} ms"
    )

    start = time.perf_counter()
    cluster = LocalCluster(
        n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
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
    per_case = wall / len(frame)
    print(
        f"dask: cluster start-up {started:.1f} s; {len(frame)} cases ({statuses}) in "
        f"{wall:.1f} s: {len(frame) / wall:.3f} cases/s, {per_case:.2f} s wall per case "
        f"({per_case / single_wall:.2f} x the single run's wall time)"
    )
    print(f"a study of 1000 such cases: about {1000 * per_case / 60:.0f} min here")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
