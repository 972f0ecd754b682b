"""``crane-dynamics study STUDY.yaml --out DIR``: run a study on Dask and print its summary.

By default the command starts a local Dask cluster of one single-threaded worker process per
core (``--workers N`` to choose) and stops it at the end; ``--scheduler ADDRESS`` runs on an
existing cluster instead (its workers need crane_dynamics installed). The dashboard's address is
printed at the start, Dask's progress bar shows the batches. ``--resume`` completes the results
already in DIR. Exit codes: 0 done (faulting cases are results, not failures), 1 some cases
lost with their workers (``--resume`` runs them again), 2 bad input, 130 interrupted (the
finished batches stay in DIR for ``--resume``).
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from crane_dynamics.model.kernel_cache import announce_compiling


def add_command(subparsers: Any) -> None:
    """Register ``study`` on the main command's subparsers."""
    study = subparsers.add_parser(
        "study",
        help="run a design study (grid or tolerance Monte Carlo) on Dask",
        description="Run every case of a study file (a grid or a Monte Carlo over dotted "
        "fields of the crane) on a Dask cluster, write one Parquet row per case "
        "to DIR as batches finish, and print the summary: the probability of "
        "exceeding the requirement with its confidence interval and the "
        "sensitivity ranking (Monte Carlo), or plots over the grid.",
    )
    study.add_argument("study", help="study YAML (see config/studies/)")
    study.add_argument("--out", required=True, metavar="DIR", help="results directory")
    study.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="an existing Dask scheduler (default: a local cluster)",
    )
    study.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="worker processes of the local cluster (default: one per core)",
    )
    study.add_argument(
        "--resume",
        action="store_true",
        help="complete the results in DIR: run only the cases they lack",
    )
    study.add_argument(
        "--evaluate",
        choices=("scenario", "statics"),
        help="override the study file's evaluation (statics: equilibria along "
        "the lift only, a quick first pass)",
    )
    study.add_argument("--quiet", action="store_true", help="no progress bar")
    study.set_defaults(func=_study)


def _study(args: argparse.Namespace) -> int:
    from crane_dynamics.errors import ConfigError, CraneError

    try:
        import distributed  # noqa: F401
        import pandas  # noqa: F401
        import pyarrow  # noqa: F401
    except ImportError as exc:
        raise CraneError(
            f"study needs the package's study extra ({exc.name} is missing): "
            "pip install -r requirements.txt"
        ) from None
    from crane_dynamics.study.config import load_study
    from crane_dynamics.study.runner import ResultStore, print_start, run
    from crane_dynamics.study.summary import summarize

    if args.workers is not None and args.workers < 1:
        raise ConfigError("--workers", args.workers, "must be >= 1")
    if args.workers is not None and args.scheduler:
        raise ConfigError(
            "--workers", args.workers, "sizes the local cluster: not with --scheduler"
        )
    announce_compiling()  # here and in the local workers, which share this cache
    study = load_study(args.study)
    if args.evaluate:
        study = study.evaluated_by(args.evaluate)
    # Check the results directory before starting a cluster (one line if it is in the way).
    ResultStore(args.out, study, args.resume)
    print(
        f"study {study.name}: {study.case_count} {study.kind.replace('_', ' ')} cases of "
        f"{study.scenario.name} on {study.crane.name} ({study.evaluate}), batches of "
        f"{study.batch_size}",
        file=sys.stderr,
        flush=True,
    )

    from distributed import Client, LocalCluster

    cluster = None
    try:
        if args.scheduler:
            client = Client(args.scheduler)
        else:
            workers = args.workers or os.cpu_count() or 1
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0"
            )
            client = Client(cluster)
        try:
            print_start(client)
            frame = run(study, client=client, out=args.out, resume=True, progress=not args.quiet)
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()
    summary = summarize(study, frame, out=args.out)
    for line in summary.lines():
        print(line)
    print(f"cases: {os.path.join(args.out, 'cases.parquet')}")
    lost = int((frame["status"] == "lost").sum())
    if lost:
        print(
            f"crane-dynamics: {lost} case(s) lost with their worker: --resume runs them again",
            file=sys.stderr,
        )
        return 1
    return 0
