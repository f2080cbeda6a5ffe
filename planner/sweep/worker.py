"""What runs on a Dask worker: one case of a sweep, solved on a problem built once per
structure, read back as a row.

``SweepWorker`` is a Dask worker plugin: on every worker it limits planner's own threads to one
(each worker process is one solve on one core; OpenMP and BLAS are limited by Dask's nanny
before the process starts) and keeps the built problems, one per distinct structure (an LRU of
``MAX_PROBLEMS``), across the tasks of a sweep. ``run_case`` never raises for a case: a case that
fails (bad input found at the solve, an exception) is a row with ``status: error`` and its
``error``.
"""

from __future__ import annotations

import os
import signal
import threading
import time
import traceback
from collections import OrderedDict
from collections.abc import Callable
from contextlib import suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from distributed import WorkerPlugin, get_worker

from planner.case import case_from_dict
from planner.errors import InputError, one_line
from planner.io.results import solution_dict
from planner.jsonio import dumps, to_jsonable
from planner.ocp.derivatives import use_threads
from planner.ocp.pipeline import Problem, solve_refined
from planner.ocp.plan import Plan
from planner.sweep.spec import overridden, resolvable_changes
from planner.trajectory import Trajectory

PLUGIN = "planner-sweep"
MAX_PROBLEMS = 16  # built problems (one per structure) a worker keeps, least recently used out
CONVERGED = ("optimal", "acceptable", "unverified")  # plans a neighbour may start from
SINGLE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@dataclass(frozen=True)
class Setup:
    """What every case of one sweep shares (sent to each worker once)."""

    token: str  # the sweep's identity: its cached problems are its own
    label: str
    case_path: str
    base: dict
    coordinates: tuple | None
    extra: float = 3.0
    reuse: bool = True  # False: build every case's problem anew (for the benchmark's contrast)
    plans_dir: str | None = None  # --keep-plans: where each case's solution.json goes


@dataclass(frozen=True)
class Job:
    case_id: int
    values: dict[str, Any]
    structure: str


@dataclass
class Outcome:
    """A finished case: its row, and what the next case of its chunk may start from."""

    row: dict[str, Any]
    trajectory: Trajectory | None = None
    coordinates: tuple | None = None  # (passive, active) names of the trajectory's columns
    solution: str | None = None  # solution.json's text, with --keep-plans
    span: tuple = ()  # (worker process id, task start, task end): time.time() on the worker


@dataclass
class Built:
    problem: Problem
    lock: threading.Lock = field(default_factory=threading.Lock)


class SweepWorker(WorkerPlugin):
    """Per worker: one thread for planner's mapped functions, the built problems, and (on a
    local cluster, whose processes share the terminal) Ctrl-C left to the sweep's own process."""

    name = PLUGIN

    def __init__(self, local: bool = True) -> None:
        self.local = local  # the rest is made on the worker (setup): locks do not travel
        self.problems: OrderedDict = OrderedDict()
        self.lock: threading.Lock | None = None

    def setup(self, worker=None) -> None:
        self.lock = threading.Lock()
        use_threads(1)
        for key, value in SINGLE_THREAD.items():
            os.environ.setdefault(key, value)
        if self.local:
            with suppress(ValueError):  # not the main thread: nothing to do
                signal.signal(signal.SIGINT, signal.SIG_IGN)

    def cached(self, key: Any, make: Callable[[], Any]) -> tuple[Any, float]:
        """The value kept under ``key``, made now if new (and how long that took, else 0)."""
        with self.lock:
            if key in self.problems:
                self.problems.move_to_end(key)
                return self.problems[key], 0.0
        start = time.perf_counter()
        value = make()
        seconds = time.perf_counter() - start
        with self.lock:
            self.problems[key] = value
            while len(self.problems) > MAX_PROBLEMS:
                self.problems.popitem(last=False)
        return value, seconds

    def built(self, setup: Setup, job: Job, case) -> tuple[Built, float]:
        """The problem built for the job's structure (built now if new: and how long it took)."""
        return self.cached((setup.token, job.structure), lambda: Built(Problem(case, quiet=True)))


def worker_plugin() -> SweepWorker:
    """This worker's plugin (registered by the sweep's client)."""
    return get_worker().plugins[PLUGIN]


def run_case(job: Job, previous: Outcome | None, setup: Setup) -> Outcome:
    """Solve one case on this worker; its row (never an exception)."""
    start = time.time()
    outcome = solve_case(job, previous, setup, worker_plugin())
    outcome.span = (os.getpid(), start, time.time())
    return outcome


def solve_case(job: Job, previous: Outcome | None, setup: Setup, plugin: SweepWorker) -> Outcome:
    """One case: its case data, the problem of its structure (built once, or anew without
    ``reuse``), the warm start (the previous case's plan, for ``neighbour``), the solve refined
    alone where ``intervals: auto`` and the gate fails; the row."""
    row: dict[str, Any] = {"case_id": job.case_id, **job.values}
    try:
        case = case_from_dict(overridden(setup.base, job.values, file=setup.label,
                                         coordinates=setup.coordinates),
                              source=Path(setup.case_path))
        if setup.reuse:
            built, build_s = plugin.built(setup, job, case)
        else:
            begin = time.perf_counter()
            built = Built(Problem(case, quiet=True))
            build_s = time.perf_counter() - begin
        warm, source = neighbour(previous, built.problem)
        start = time.perf_counter()
        with built.lock:
            plan = solve_refined(built.problem, extra=setup.extra, warm_start=warm,
                                 **resolvable_changes(case))
        row.update(plan_row(plan, time.perf_counter() - start, build_s, source))
    except InputError as error:
        return Outcome(row={**row, **failed_row(str(error))})
    except Exception as error:  # a bug in one case is that case's row, not the sweep's end
        where = traceback.extract_tb(error.__traceback__)[-1]
        return Outcome(row={**row, **failed_row(
            f"{type(error).__name__}: {error} ({Path(where.filename).name}:{where.lineno})")})
    solution = None
    if setup.plans_dir is not None:
        folder = Path(setup.plans_dir) / f"{job.case_id}"
        solution = dumps(solution_dict(plan, folder)) + "\n"
    return Outcome(row=row, trajectory=plan.trajectory if plan.status in CONVERGED else None,
                   coordinates=(tuple(plan.system.passive), tuple(plan.system.active)),
                   solution=solution)


def neighbour(previous: Outcome | None, problem: Problem) -> tuple[Trajectory | None, int | None]:
    """The warm start a chunk's previous case gives: its plan's motion (when it converged, on
    the same coordinates), and its case_id; else (None, None): the case's own warm start."""
    if previous is None or previous.trajectory is None:
        return None, None
    system = problem.system
    if previous.coordinates != (tuple(system.passive), tuple(system.active)):
        return None, None
    return previous.trajectory, previous.row["case_id"]


def plan_row(plan: Plan, case_s: float, build_s: float, source: int | None) -> dict[str, Any]:
    """A plan's columns (the names of solution.json: ``objective.<term>``, ``metrics.<name>``,
    ``verification.<check>`` (ok) and ``verification.<check>.value``)."""
    row: dict[str, Any] = {
        "status": plan.status, "error": None, "warm_start_from": source,
        "intervals": plan.transcription.intervals,
        "refined": plan.refinement.get("refinements", 0) > 0,
        "refinements": plan.refinement.get("refinements", 0),
        "iterations": plan.iterations, "solve_time_s": plan.solve_time_s,
        "replay_time_s": plan.replay_time_s,
        "warm_start_time_s": plan.warm_start.get("time_s"),
        "case_time_s": case_s, "build_time_s": build_s, "duration": plan.duration,
        "ipopt_status": plan.ipopt_status, "failed_checks": ",".join(plan.failed_checks),
    }
    row.update({f"objective.{k}": v for k, v in plan.objective.items()})
    row.update({f"metrics.{k}": v for k, v in plan.metrics.items()})
    for name, check in plan.verification.items():
        row[f"verification.{name}"] = bool(check.ok)
        row[f"verification.{name}.value"] = check.value
    return to_jsonable(row)


def failed_row(message: str) -> dict[str, Any]:
    return {"status": "error", "error": one_line(message)}
