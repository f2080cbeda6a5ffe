"""Running a sweep on ``dask.distributed``: a local cluster of single-threaded worker
processes, or the user's cluster by its scheduler's address.

The cases still to do are split into contiguous chunks. With ``warm_start: neighbour`` each
chunk is a chain, one per worker: every case is a task that depends on the previous case of its
chunk and starts from that case's plan (the row's ``warm_start_from``), so the result does not
depend on the order in which Dask runs them. Without it every case is an independent task.
Rows come back as each task finishes and are appended to ``rows.jsonl`` at once; the table,
``sweep.parquet`` and ``sweep.md`` are written at the end.
"""

from __future__ import annotations

import asyncio
import logging
import os
import secrets
import sys
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext, suppress
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from planner.errors import InputError
from planner.interrupts import activity, on_interrupt, write_text
from planner.ocp.plan import VERIFIED
from planner.sweep.spec import Sweep
from planner.sweep.table import (
    CLUSTER_FAILURE,
    PARQUET,
    ROWS,
    RowLog,
    check_resume,
    lost,
    manifest,
    read_manifest,
    read_rows,
    to_table,
    write_manifest,
    write_parquet,
)
from planner.sweep.worker import (
    SINGLE_THREAD,
    Job,
    Outcome,
    Setup,
    SweepWorker,
    failed_row,
    run_case,
)

LOGS_ENV = "PLANNER_DASK_LOGS"  # set (to 1) to see Dask's own logging
CONNECT_TIMEOUT_S = 30
WORKERS_TIMEOUT_S = 120


def cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@dataclass
class Options:
    """How to run a sweep (the command line's flags)."""

    out: Path | None = None
    workers: int | None = None
    scheduler: str | None = None
    resume: bool = False
    quiet: bool = True
    keep_plans: bool = False
    verbose: bool = False
    reuse: bool = True  # False: build every case anew (the benchmark's contrast)
    chains: int | None = None  # neighbour chains (default: --workers, the cores of a local
    # cluster, a resumed sweep's own, else the scheduler's worker threads at submit)
    extra: float = 3.0
    report: bool = True  # sweep.md and figures (with an out folder)
    timing: dict | None = None  # filled with the run's times (the benchmark)


@contextmanager
def dask_logging(verbose: bool) -> Iterator[int]:
    """Dask's loggers at CRITICAL unless asked (``verbose`` or ``PLANNER_DASK_LOGS``)."""
    level = logging.WARNING if verbose or os.environ.get(LOGS_ENV) else logging.CRITICAL
    loggers = [logging.getLogger(name) for name in ("distributed", "dask", "tornado", "bokeh")]
    before = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(level)
    try:
        yield level
    finally:
        for logger, previous in zip(loggers, before, strict=True):
            logger.setLevel(previous)


@contextmanager
def dask_client(workers: int | None, scheduler: str | None, verbose: bool = False
                ) -> Iterator[Any]:
    """A ``distributed.Client``: of the cluster at ``scheduler``, or of a new local cluster of
    ``workers`` single-threaded processes (default: the cores), closed at the end. The sweep's
    worker plugin is registered on it."""
    from distributed import Client, LocalCluster

    with dask_logging(verbose) as level:
        if scheduler:
            with activity(f"connecting to the Dask scheduler at {scheduler}"):
                try:
                    client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
                except (OSError, TimeoutError, ValueError) as error:
                    raise InputError(f"cannot connect to a Dask scheduler at {scheduler} "
                                     f"({error})", field="--scheduler") from None
            cluster = None
        else:
            count = workers or cores()
            with activity(f"starting a local Dask cluster of {count} workers"), \
                    warnings.catch_warnings():
                if level > logging.WARNING:
                    warnings.simplefilter("ignore")  # e.g. "port 8787 is already in use"
                # no dashboard; the scheduler's own HTTP routes on a free local port
                cluster = LocalCluster(n_workers=count, threads_per_worker=1, processes=True,
                                       dashboard_address="127.0.0.1:0",
                                       scheduler_kwargs={"dashboard": False},
                                       silence_logs=level, env=dict(SINGLE_THREAD))
                client = Client(cluster)
        try:
            client.register_plugin(SweepWorker(local=cluster is not None))
            with on_interrupt(kill_local_processes) if cluster is not None else nullcontext():
                yield client
        finally:
            with suppress(Exception):  # closing a cluster that is going away anyway
                client.close()
                if cluster is not None:
                    cluster.close()


def kill_local_processes() -> None:
    """On an interrupt: end this process's children at once (the local cluster's workers and
    multiprocessing's resource tracker, which would otherwise print a warning after the
    interrupt's line)."""
    import psutil

    group = os.getpgrp()
    for process in psutil.Process().children(recursive=True):
        with suppress(psutil.Error, OSError):
            if os.getpgid(process.pid) == group:  # not a background compile (its own group)
                process.kill()


def worker_slots(client) -> int:
    """How many tasks the cluster runs at once (its workers' threads), once it has one."""
    client.wait_for_workers(1, timeout=WORKERS_TIMEOUT_S)
    return max(1, sum(client.nthreads().values()))


def chunks(jobs: list[Job], count: int) -> list[list[Job]]:
    """``jobs`` in ``count`` contiguous chunks of near-equal size (in order)."""
    count = max(1, min(count, len(jobs)))
    size, extra = divmod(len(jobs), count)
    out, start = [], 0
    for index in range(count):
        end = start + size + (index < extra)
        out.append(jobs[start:end])
        start = end
    return [chunk for chunk in out if chunk]


def submit(client, jobs: list[Job], setup: Setup, chains: int | None, total: int
           ) -> dict[str, Job]:
    """Every job as a task: {future: job}. With ``chains`` (``neighbour``), chained within
    contiguous chunks of the whole sweep (``total`` cases; the chunks do not depend on which
    cases are done, so a resumed sweep keeps its chains; its first remaining case of a chunk
    starts from the case's own warm start)."""
    shared = client.scatter(setup, broadcast=True, hash=False)
    nonce = secrets.token_hex(4)
    if chains:
        which = {job.case_id: job for job in jobs}
        groups = [[which[i] for i in chunk if i in which]
                  for chunk in chunks(list(range(total)), chains)]
    else:
        groups = [[job] for job in jobs]
    neighbour = bool(chains)
    futures = {}
    for group in groups:
        previous = None
        for job in group:
            future = client.submit(run_case, job, previous, shared,
                                   key=f"planner-case-{job.case_id}-{nonce}")
            futures[future] = job
            previous = future if neighbour else None
    return futures


class Progress:
    """Cases done, those of this run not verified (of them failed: an error or a failed
    solve; the others unverified or infeasible), rate and ETA on stderr: rewritten in place on
    a terminal, a line every ``EVERY_S`` otherwise."""

    EVERY_S = 10.0
    TERMINAL_S = 0.25

    def __init__(self, total: int, done: int, failed: int, enabled: bool) -> None:
        self.total, self.done, self.failed = total, done, failed
        self.unverified = failed
        self.enabled = enabled
        self.terminal = enabled and sys.stderr.isatty()
        self.start = time.perf_counter()
        self.new = 0
        self.shown = 0.0

    def update(self, row: dict[str, Any]) -> None:
        self.done += 1
        self.new += 1
        self.failed += row.get("status") in ("error", "failed")
        self.unverified += row.get("status") not in VERIFIED
        now = time.perf_counter()
        if self.enabled and now - self.shown >= (self.TERMINAL_S if self.terminal
                                                 else self.EVERY_S):
            self.show(now)

    def line(self, now: float) -> str:
        elapsed = max(now - self.start, 1e-9)
        rate = self.new / elapsed
        left = self.total - self.done
        eta = f"{left / rate:.0f} s" if rate > 0 else "?"
        return (f"sweep: {self.done}/{self.total} cases, {self.unverified} not verified "
                f"({self.failed} failed), {rate:.2f} cases/s, ETA {eta}")

    def show(self, now: float) -> None:
        self.shown = now
        if self.terminal:
            sys.stderr.write("\r" + self.line(now) + "\x1b[K")
        else:
            sys.stderr.write(self.line(now) + "\n")
        sys.stderr.flush()

    def clear(self) -> None:
        """End the terminal's progress line (before an interrupt's line)."""
        if self.terminal:
            os.write(2, b"\r\x1b[K")

    def finish(self) -> None:
        if self.enabled:
            self.show(time.perf_counter())
            if self.terminal:
                sys.stderr.write("\n")


def run_sweep(sweep: Sweep, options: Options):
    """Run every case of ``sweep`` that has no row yet; the whole table (``pyarrow.Table``)."""
    out = options.out
    urdf = urdf_sha256(sweep)
    identity = manifest(sweep, urdf)
    rows: list[dict[str, Any]] = []
    chains = options.workers or (None if options.scheduler else cores())
    if out is not None:
        check_resume(out, identity, resume=options.resume)
        out.mkdir(parents=True, exist_ok=True)
        rows = [row for row in read_rows(out / ROWS)
                if row["case_id"] < len(sweep.cases) and not (options.resume and lost(row))]
        if options.resume:
            chains = read_manifest(out).get("chains", chains)
        write_manifest(out, {**identity, "chains": chains})
    options = replace(options, chains=chains)
    done = {row["case_id"] for row in rows}
    jobs = [Job(i, values, sweep.structures[i]) for i, values in enumerate(sweep.cases)
            if i not in done]
    if jobs:
        setup = Setup(token=f"{sweep.sweep_sha256}:{sweep.case_sha256}:{urdf}",
                      label=sweep.label,
                      case_path=str(sweep.case_path.resolve()), base=sweep.base,
                      coordinates=sweep.coordinates, extra=options.extra, reuse=options.reuse,
                      plans_dir=str((out / "plans").resolve())
                      if out is not None and options.keep_plans else None)
        rows += execute(sweep, jobs, setup, options)
    table = to_table(rows, sweep.keys)
    if out is not None:
        write_parquet(table, out / PARQUET)
        if options.report:
            from planner.sweep.report import write_report

            write_report(sweep, table, out)
    return table


def execute(sweep: Sweep, jobs: list[Job], setup: Setup, options: Options
            ) -> list[dict[str, Any]]:
    """The jobs on the cluster; their rows, each appended to rows.jsonl as it arrives."""
    from distributed import as_completed

    out = options.out
    log = RowLog(out / ROWS) if out is not None else None
    total, before = len(sweep.cases), len(sweep.cases) - len(jobs)
    progress = Progress(total, before, 0, enabled=not options.quiet)
    rows: list[dict[str, Any]] = []
    where = f" in {out / ROWS}" if out is not None else ""
    timing = {} if options.timing is None else options.timing
    timing["start"] = time.perf_counter()
    try:
        with dask_client(options.workers, options.scheduler, options.verbose) as client, \
                on_interrupt(progress.clear):
            timing["submitted"] = time.perf_counter()
            chains = None
            if sweep.warm_start == "neighbour":
                chains = options.chains or worker_slots(client)
                if out is not None and not options.chains:
                    write_manifest(out, {**read_manifest(out), "chains": chains})
            futures = submit(client, jobs, setup, chains, total)
            finished = as_completed(list(futures))
            while True:
                with activity(f"sweeping: {before + len(rows)} of {total} cases{where} "
                              "(--resume continues)"):
                    future = next(finished, None)
                    if future is None:
                        break
                    outcome = _outcome(future, futures.pop(future))
                    rows.append(outcome.row)
                    timing.setdefault("spans", []).append(
                        (outcome.row.get("case_time_s"), *outcome.span))
                    if log is not None:
                        log.append(outcome.row)
                    if outcome.solution is not None:
                        write_text(Path(setup.plans_dir) / str(outcome.row["case_id"])
                                   / "solution.json", outcome.solution)
                    progress.update(outcome.row)
                    timing.setdefault("first_row", time.perf_counter())
            timing["last_row"] = time.perf_counter()
        progress.finish()
    finally:
        if log is not None:
            log.close()
    return rows


def _outcome(future, job: Job) -> Outcome:
    """A task's outcome; a task that Dask itself lost (its worker died) as a failed row."""
    try:
        return future.result()
    except (Exception, asyncio.CancelledError) as error:  # CancelledError: a BaseException
        return Outcome(row={"case_id": job.case_id, **job.values, **failed_row(
            f"{CLUSTER_FAILURE}: {type(error).__name__}: {error}")})
    finally:
        future.release()


def urdf_sha256(sweep: Sweep) -> str | None:
    """The sha256 of the case's URDF (``model.urdf`` or the robot's by ``model.robot``)."""
    import hashlib

    from planner.case import case_from_dict
    from planner.model.urdf import urdf_source

    case = case_from_dict(dict(sweep.base), source=sweep.case_path)
    try:
        path, _ = urdf_source(case)
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except (OSError, InputError):
        return None
