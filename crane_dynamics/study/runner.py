"""Running a study's cases: serially, or on a Dask cluster; results written as they finish.

The results directory (``--out DIR``)::

    DIR/study.json              what was run: the study's fingerprint, name, case count, columns
    DIR/parts/part-NNNNNN.parquet   one file per finished batch (NNNNNN: its first case)
    DIR/cases.parquet           every row, sorted by case (written when all cases are done)

Each part file is written to a temporary name and renamed into place, so a part file that
exists is complete; ``resume`` reads the parts, and computes only the cases they lack. The rows
depend on the study only: the case values come from the study's seed and case number, each
case starts a fresh simulator, and no row holds a time or a worker's name, so the same study
gives the same rows, bit for bit, serially or on any number of workers.

On Dask the study (crane and scenario included) is scattered to every worker once; a batch of
cases is one task, with Dask's retries for a worker that died. A batch that still fails (its
worker died more often than the scheduler allows, or the cluster went away) is recorded with
``status = lost`` and the error, so that no case is lost or retried for ever; ``resume`` runs
lost cases again.
"""

from __future__ import annotations

import json
import os
import sys
import threading
import uuid
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from crane_dynamics.errors import ConfigError
from crane_dynamics.study.config import Case, Study
from crane_dynamics.study.metrics import empty_row, evaluate_case, metric_columns

PARTS = "parts"
CASES_FILE = "cases.parquet"
MANIFEST = "study.json"


def schema(study: Study) -> pa.Schema:
    """The results' columns: case, inputs, metrics (float64), then the status columns."""
    fields = [pa.field("case", pa.int64())]
    fields += [pa.field(c, pa.float64()) for c in study.input_columns]
    fields += [pa.field(c, pa.float64()) for c in metric_columns(study.crane, study.metrics)]
    fields += [
        pa.field("status", pa.string()),
        pa.field("fault", pa.string()),
        pa.field("message", pa.string()),
        pa.field("fault_time", pa.float64()),
    ]
    return pa.schema(fields)


def run_batch(study: Study, cases: list[Case]) -> list[dict[str, Any]]:
    """Evaluate a batch of cases (the Dask task; module level so workers import it)."""
    return [evaluate_case(study, case) for case in cases]


def lost_rows(study: Study, cases: list[Case], error: BaseException) -> list[dict[str, Any]]:
    """Rows for cases whose batch could not be computed (recorded, run again on resume)."""
    columns = metric_columns(study.crane, study.metrics)
    rows = []
    for case in cases:
        row = empty_row(study, case, columns)
        row.update(status="lost", message=f"{type(error).__name__}: {error}")
        rows.append(row)
    return rows


def batches(cases: list[Case], size: int) -> list[list[Case]]:
    return [cases[k : k + size] for k in range(0, len(cases), size)]


class ResultStore:
    """The results directory: the manifest, atomic part files, and the final table."""

    def __init__(self, out: str | Path, study: Study, resume: bool):
        self.root = Path(out)
        self.parts = self.root / PARTS
        self.schema = schema(study)
        manifest = {
            "study": study.name,
            "source": str(study.source),
            "fingerprint": study.fingerprint,
            "kind": study.kind,
            "cases": study.case_count,
            "columns": self.schema.names,
        }
        path = self.root / MANIFEST
        if path.exists():
            try:
                old = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                old = {}
            if not resume:
                raise ConfigError(
                    "--out",
                    str(self.root),
                    "already holds a study's results: "
                    "--resume to complete them, or choose another directory",
                )
            if old.get("fingerprint") != study.fingerprint:
                raise ConfigError(
                    "--resume",
                    str(self.root),
                    f"holds the results of another study ({old.get('study')!r} "
                    "or a different version of its files)",
                )
        elif self.root.exists() and any(self.root.iterdir()) and not resume:
            raise ConfigError("--out", str(self.root), "is not empty and holds no study")
        self.parts.mkdir(parents=True, exist_ok=True)
        self._write_atomic(path, json.dumps(manifest, indent=2).encode("utf-8"))

    @staticmethod
    def _write_atomic(path: Path, data: bytes) -> None:
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_bytes(data)
        os.replace(tmp, path)

    def done(self) -> set[int]:
        """Cases with a row in a part file (lost rows excepted: resume runs them again)."""
        done: set[int] = set()
        for table in self._tables():
            cases = table.column("case").to_pylist()
            status = table.column("status").to_pylist()
            done.update(c for c, s in zip(cases, status) if s != "lost")
        return done

    def _part_files(self) -> list[Path]:
        return sorted(self.parts.glob("part-*.parquet"))

    def _tables(self) -> Iterable[pa.Table]:
        for path in self._part_files():
            yield pq.read_table(path, schema=self.schema)

    def write(self, rows: list[dict[str, Any]]) -> None:
        """One part file for these rows, named by their first case, renamed into place."""
        table = pa.Table.from_pylist(rows, schema=self.schema)
        first = min(row["case"] for row in rows)
        name = f"part-{first:06d}"
        if any(row["status"] == "lost" for row in rows):
            name += "-lost"
        path = self.parts / f"{name}.parquet"
        tmp = self.parts / f".{name}.parquet.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, path)

    def table(self) -> pa.Table:
        """Every row, sorted by case; a case computed again after a loss keeps its new row."""
        tables = list(self._tables())
        if not tables:
            return self.schema.empty_table()
        table = pa.concat_tables(tables)
        rows = {}
        for row in table.to_pylist():
            if row["case"] not in rows or rows[row["case"]]["status"] == "lost":
                rows[row["case"]] = row
        return pa.Table.from_pylist([rows[c] for c in sorted(rows)], schema=self.schema)

    def finish(self) -> pa.Table:
        table = self.table()
        tmp = self.root / f".{CASES_FILE}.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, self.root / CASES_FILE)
        return table


def _run_serial(
    study: Study, todo: list[list[Case]], sink: Callable[[list[dict[str, Any]]], None]
) -> None:
    for batch in todo:
        sink(run_batch(study, batch))


def _run_dask(
    study: Study,
    todo: list[list[Case]],
    client: Any,
    sink: Callable[[list[dict[str, Any]]], None],
    progress: bool,
) -> None:
    from distributed import as_completed

    # The study holds the crane and the scenario: every worker gets them once.
    [study_future] = client.scatter([study], broadcast=True, hash=False)
    run_token = uuid.uuid4().hex[:8]  # keys unique to this run, named by the first case
    futures = {}
    for batch in todo:
        future = client.submit(
            run_batch,
            study_future,
            batch,
            retries=study.retries,
            key=f"study-{study.name}-case-{batch[0].index:06d}-{run_token}",
        )
        futures[future] = batch
    bar = None
    if progress and futures:
        from distributed.diagnostics.progressbar import progress as dask_progress

        # Dask's text progress bar blocks its thread until the futures finish: run it beside
        # the loop below, which writes each batch as it completes.
        bar = threading.Thread(
            target=dask_progress, args=(list(futures),), kwargs={"notebook": False}, daemon=True
        )
        bar.start()
    for future in as_completed(list(futures)):
        batch = futures.pop(future)
        if future.status == "finished":
            sink(future.result())
        else:
            # Failed after its retries (KilledWorker) or cancelled (the cluster went away).
            try:
                error = future.exception()
            except Exception as exc:  # noqa: BLE001 - a cancelled future raises here
                error = exc
            sink(lost_rows(study, batch, error))
        future.release()
    if bar is not None:
        bar.join(timeout=5.0)


def run(
    study: Study,
    client: Any = None,
    out: str | Path | None = None,
    resume: bool = False,
    progress: bool = False,
):
    """Run every case of ``study``; returns the rows as a pandas DataFrame sorted by case.

    ``client``: a ``distributed.Client`` to run the cases on its cluster, or None to run them
    serially in this process. ``out``: a results directory (see the module docstring) to which
    each batch is written as it finishes; with ``resume`` only the cases it lacks are run.
    """
    cases = study.cases()
    store = ResultStore(out, study, resume) if out is not None else None
    collected: list[dict[str, Any]] = []
    if store is not None:
        done = store.done()
        cases = [case for case in cases if case.index not in done]

        def sink(rows: list[dict[str, Any]]) -> None:
            store.write(rows)
    else:

        def sink(rows: list[dict[str, Any]]) -> None:
            collected.extend(rows)

    todo = batches(cases, study.batch_size)
    if client is None:
        _run_serial(study, todo, sink)
    else:
        _run_dask(study, todo, client, sink, progress)
    if store is not None:
        table = store.finish()
    else:
        collected.sort(key=lambda row: row["case"])
        table = pa.Table.from_pylist(collected, schema=schema(study))
    return table.to_pandas()


def print_start(client: Any) -> None:
    """The scheduler, the cluster's size and the dashboard's address, on stderr."""
    info = client.scheduler_info()
    count = len(info.get("workers", {}))
    print(
        f"dask: scheduler {client.scheduler.address}, {count} worker(s); dashboard "
        f"{client.dashboard_link}",
        file=sys.stderr,
        flush=True,
    )
