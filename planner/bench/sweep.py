"""``planner bench sweep``: a sweep of the P2 family (duration x goal) on a local Dask cluster.

- **rate**: cases per second with 1 and 2 worker processes, each single-threaded, from the
  first task's submission to the last row (every worker's imports and its one build included;
  the cluster's start-up reported apart); parallel efficiency ``rate(2) / (2 rate(1))``;
- **overhead per case**: ``wall x workers / cases`` minus the median time of a case in its
  worker (``Problem.solve``: warm start, IPOPT, replay), and that as a fraction of the median;
- **rebuilding every case** (``Problem(case)`` per case, as a loop over ``planner solve`` would)
  on a subset, for contrast;
- **scaling**: the scheduler's cost per task (no-op tasks, independent and chained), the driver's
  cost per row, each worker's warm-up, and what they predict for 64 workers.

Writes ``results/SWEEPS.md`` and ``results/bench-sweep.json``. Time it on a quiet machine.
"""

from __future__ import annotations

import itertools
import math
import statistics
import sys
import time
from pathlib import Path

from planner.bench.common import machine
from planner.interrupts import run_child, temporary_directory, write_text
from planner.jsonio import dumps
from planner.model.urdf import coordinate_names
from planner.sweep.engine import Options, dask_client, run_sweep
from planner.sweep.spec import Sweep, sweep_from_python
from planner.sweep.table import RowLog

CASE = Path(__file__).resolve().parents[2] / "problems/benchmarks/p2_flexible_2r.yaml"
DURATIONS = (0.8, 3.0)  # s
GOALS = (0.4, 1.6)  # joint1's goal, rad (joint2's as in P2)
PROJECTED_WORKERS = 64
NOOP_TASKS = 2000
CHAIN_TASKS = 200


def family(cases: int) -> Sweep:
    """About ``cases`` cases: a grid of durations by joint1 goals (1000 = 40 x 25)."""
    goals = max(2, round(math.sqrt(cases / 1.6)))
    durations = max(2, round(cases / goals))
    vary = {"task.duration": {"linspace": [*DURATIONS, durations]},
            "task.goal.joint1": {"linspace": [*GOALS, goals]}}
    return sweep_from_python(CASE, vary, coordinates=coordinate_names)


def subset(sweep: Sweep, count: int) -> Sweep:
    """The first ``count`` cases of ``sweep``."""
    return Sweep(**{**sweep.__dict__, "cases": sweep.cases[:count],
                    "structures": sweep.structures[:count]})


def timed_sweep(sweep: Sweep, workers: int, reuse: bool = True) -> dict:
    """One sweep on a new local cluster of ``workers`` processes, into a scratch folder."""
    timing: dict = {}
    with temporary_directory() as scratch:
        start = time.perf_counter()
        table = run_sweep(sweep, Options(out=Path(scratch) / "sweep", workers=workers,
                                         reuse=reuse, report=False, timing=timing))
        total = time.perf_counter() - start
    rows = table.to_pylist()
    wall = timing["last_row"] - timing["submitted"]
    case_s = [r["case_time_s"] for r in rows if r.get("case_time_s") is not None]
    builds = [r["build_time_s"] for r in rows if r.get("build_time_s")]
    median, mean = statistics.median(case_s), statistics.fmean(case_s)
    overhead = wall * workers / len(rows) - median
    return {**spans(timing.get("spans", []), len(rows)),
            "workers": workers, "cases": len(rows), "reuse": reuse, "wall_s": wall,
            "total_s": total, "cluster_start_s": timing["submitted"] - timing["start"],
            "first_row_s": timing["first_row"] - timing["submitted"],
            "rate": len(rows) / wall, "median_case_s": median,
            "median_ipopt_s": statistics.median(r["solve_time_s"] for r in rows),
            "median_replay_s": statistics.median(r["replay_time_s"] for r in rows),
            "builds": len(builds), "build_s": sum(builds),
            "median_build_s": statistics.median(builds) if builds else 0.0,
            "overhead_per_case_s": overhead, "overhead_fraction": overhead / median,
            "mean_case_s": mean, "overhead_vs_mean_s": wall * workers / len(rows) - mean,
            "statuses": {s: sum(r["status"] == s for r in rows)
                         for s in sorted({r["status"] for r in rows})}}


def spans(spans: list[tuple], cases: int) -> dict:
    """Where a worker's time went beyond its cases' solves, per case: waiting between two
    tasks (Dask: the result sent, the next task received) and, inside a task, what is not the
    case's solve (the case's data validated, a build, the row made)."""
    by_worker: dict[int, list[tuple]] = {}
    for case_s, pid, start, end in (s for s in spans if len(s) == 4):
        by_worker.setdefault(pid, []).append((start, end, case_s or 0.0))
    gaps = inside = 0.0
    for tasks in by_worker.values():
        tasks.sort()
        gaps += sum(max(0.0, b[0] - a[1]) for a, b in itertools.pairwise(tasks))
        inside += sum(end - start - case_s for start, end, case_s in tasks)
    return {"gap_per_case_s": gaps / max(cases, 1), "in_task_per_case_s": inside / max(cases, 1)}


def _noop(previous=None) -> int:
    return 0


def scheduler_costs(workers: int = 2) -> dict:
    """Dask's cost per task on a local cluster: no-op tasks submitted at once (throughput) and
    a chain of dependent no-ops (the latency a neighbour chain pays per case)."""
    with dask_client(workers, None) as client:
        client.gather(client.map(_noop, range(10), pure=False))  # warm
        start = time.perf_counter()
        client.gather(client.map(lambda i: 0, range(NOOP_TASKS), pure=False))
        independent = (time.perf_counter() - start) / NOOP_TASKS
        start = time.perf_counter()
        future = None
        for _ in range(CHAIN_TASKS):
            future = client.submit(_noop, future, pure=False)
        future.result()
        chained = (time.perf_counter() - start) / CHAIN_TASKS
    return {"per_task_s": independent, "per_chained_task_s": chained}


def shell_loop(sweep: Sweep, count: int = 3) -> dict:
    """Today's way: a ``planner solve --set ...`` process per case (compile cache as it is):
    the median wall time of ``count`` of them."""
    walls = []
    with temporary_directory() as scratch:
        for i, values in enumerate(sweep.cases[:count]):
            sets = [item for key, value in values.items()
                    for item in ("--set", f"{key}={value!r}")]
            start = time.perf_counter()
            run_child([sys.executable, "-m", "planner", "solve", str(CASE), *sets, "--quiet",
                       "--no-plots", "--out", str(Path(scratch) / str(i))], timeout=600)
            walls.append(time.perf_counter() - start)
    median = statistics.median(walls)
    return {"cases": len(walls), "median_case_s": median, "rate": 1.0 / median}


def driver_cost(row: dict, count: int = 2000) -> float:
    """The driver's time per row: JSON and an append + flush to rows.jsonl."""
    with temporary_directory() as scratch:
        log = RowLog(Path(scratch) / "rows.jsonl")
        start = time.perf_counter()
        for _ in range(count):
            log.append(row)
        log.close()
        return (time.perf_counter() - start) / count


def projection(one: dict, costs: dict, row_s: float, cases: int,
               workers: int = PROJECTED_WORKERS) -> dict:
    """What ``workers`` workers would do with ``cases`` cases, from the measured costs: each
    worker pays its warm-up (imports and one build: the first row's latency) once; the
    scheduler handles one task per case (its capacity 1 / per-task cost); the driver writes
    one row per case."""
    case_s = one["median_case_s"] + max(one["overhead_per_case_s"], 0.0)
    demand = workers / case_s  # tasks per second the workers ask for
    capacity = 1.0 / max(costs["per_task_s"], row_s)
    per_worker = cases / workers
    work = per_worker * case_s
    wall = max(work + one["first_row_s"], cases / capacity)
    return {"workers": workers, "cases": cases, "demand_tasks_per_s": demand,
            "capacity_tasks_per_s": capacity, "scheduler_load": demand / capacity,
            "wall_s": wall, "efficiency": work / wall}


def run(out_dir: str = "results", cases: int = 1000) -> dict:
    """The benchmark; writes SWEEPS.md and bench-sweep.json in ``out_dir``."""
    sweep = family(cases)
    runs = [timed_sweep(sweep, 1), timed_sweep(sweep, 2)]
    small = subset(sweep, min(len(sweep.cases), max(8, len(sweep.cases) // 10)))
    rebuild = [timed_sweep(small, 2, reuse=False), timed_sweep(small, 2)]
    loop = shell_loop(sweep)
    costs = scheduler_costs()
    row = {"case_id": 0, **{k: 1.0 for k in range(60)}}
    row_s = driver_cost({str(k): v for k, v in row.items()})
    report = {"machine": machine(), "case": str(CASE.relative_to(CASE.parents[2])),
              "cases": len(sweep.cases), "grid": {k: v.count for k, v in sweep.vary.items()},
              "runs": runs, "rebuild": rebuild, "shell_loop": loop, "scheduler": costs,
              "driver_row_s": row_s,
              "projection": [projection(runs[0], costs, row_s, n) for n in (1000, 100_000)]}
    report["efficiency"] = runs[1]["rate"] / (2 * runs[0]["rate"])
    out = Path(out_dir)
    write_text(out / "bench-sweep.json", dumps(report) + "\n")
    write_text(out / "SWEEPS.md", markdown(report))
    print(f"wrote {out / 'SWEEPS.md'}: {runs[0]['rate']:.2f} and {runs[1]['rate']:.2f} cases/s "
          f"on 1 and 2 workers (efficiency {report['efficiency']:.2f})")
    return report


def _verdict(ok: bool) -> str:
    return "met" if ok else "missed"


def markdown(report: dict) -> str:
    """SWEEPS.md from the benchmark's numbers."""
    m, runs, eff = report["machine"], report["runs"], report["efficiency"]
    grid = " x ".join(f"{count} `{key}`" for key, count in report["grid"].items())
    lines = ["# Sweeps: the P2 family on dask.distributed", "",
             f"`planner bench sweep --cases {report['cases']}` on {m['host']} ({m['cores']} "
             f"cores), {m['date']}, planner {m['planner']}, casadi {m['casadi']}. Case "
             f"`{report['case']}`, a grid of {grid} ({report['cases']} cases), each case's own "
             "warm start; a local cluster of single-threaded worker processes (one thread per "
             "worker, OpenMP/BLAS and planner's mapped functions at 1). Wall = from the first "
             "task's submission to the last row (each worker's imports and first build "
             "included; the cluster's start-up is apart).", "",
             "| workers | cases | wall [s] | cases/s | median case [s] (IPOPT, replay) | "
             "mean case [s] | overhead per case [s] | overhead / median | overhead vs mean "
             "[s] | builds | cluster start [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r['workers']} | {r['cases']} | {r['wall_s']:.1f} | {r['rate']:.2f} | "
                     f"{r['median_case_s']:.3f} ({r['median_ipopt_s']:.3f}, "
                     f"{r['median_replay_s']:.3f}) | {r['mean_case_s']:.3f} | "
                     f"{r['overhead_per_case_s']:.4f} | "
                     f"{100 * r['overhead_fraction']:.1f}% | {r['overhead_vs_mean_s']:.4f} | "
                     f"{r['builds']} | {r['cluster_start_s']:.1f} |")
    worst = max(r["overhead_fraction"] for r in runs)
    lines += ["", f"Parallel efficiency rate(2) / (2 rate(1)) = **{eff:.2f}** (target >= 0.8: "
                  f"{_verdict(eff >= 0.8)}). Overhead per case = wall x workers / cases - the "
                  f"median case time; at most {100 * worst:.1f}% of it (target <= 20%: "
                  f"{_verdict(worst <= 0.2)}). The case times are skewed (a few cases take "
                  "more iterations), so the median understates the work: the overhead against "
                  "the mean case time is the part no case's solve explains. Of it, per case: "
                  + "; ".join(f"{r['workers']} worker(s): {1e3 * r['gap_per_case_s']:.1f} ms "
                              f"waiting between tasks, {1e3 * r['in_task_per_case_s']:.1f} ms in "
                              "a task outside the solve (builds included)" for r in runs)
                  + " (a worker's imports come before its first task: in the first row's "
                    "latency). Statuses: "
                  + "; ".join(f"{r['workers']} worker(s): " + ", ".join(
                      f"{n} {s}" for s, n in r["statuses"].items()) for r in runs) + "."]
    lines += _rebuild_lines(report["rebuild"], report["shell_loop"])
    lines += _scaling_lines(report)
    return "\n".join(lines) + "\n"


def _rebuild_lines(rebuild: list[dict], loop: dict) -> list[str]:
    fresh, reused = rebuild
    per_fresh = fresh["median_case_s"] + fresh["median_build_s"]
    return ["", "## Rebuilding every case, for contrast", "",
            f"The first {fresh['cases']} cases on 2 workers, every case building its problem "
            "anew (`Problem(case)`, as a shell loop over `planner solve` would, without the "
            "process start-up) against one build per worker:", "",
            "| problem | cases/s | median case [s] | builds | build time [s] |",
            "|---|---|---|---|---|",
            f"| rebuilt per case | {fresh['rate']:.2f} | {per_fresh:.3f} (build "
            f"{fresh['median_build_s']:.3f}) | {fresh['builds']} | {fresh['build_s']:.1f} |",
            f"| built once per worker | {reused['rate']:.2f} | {reused['median_case_s']:.3f} | "
            f"{reused['builds']} | {reused['build_s']:.1f} |",
            f"| a `planner solve --set ...` process per case (one at a time) | "
            f"{loop['rate']:.2f} | {loop['median_case_s']:.3f} | {loop['cases']} | - |", "",
            f"A case on a built problem takes {reused['median_case_s']:.3f} s, rebuilding it "
            f"{per_fresh:.3f} s ({reused['rate'] / fresh['rate']:.1f}x the sweep's rate), a "
            f"process per case {loop['median_case_s']:.3f} s (mostly the process's start and "
            "imports). The builds here hit the compile cache (`PLANNER_CACHE`), as a sweep's "
            "do after its first."]


def _scaling_lines(report: dict) -> list[str]:
    costs, one = report["scheduler"], report["runs"][0]
    lines = ["", "## 64 workers", "",
             f"Measured here: a task costs the client, the scheduler and a worker together "
             f"{1e3 * costs['per_task_s']:.2f} ms when independent ({NOOP_TASKS} no-op tasks at "
             "once: an upper bound of the scheduler's own cost) and "
             f"{1e3 * costs['per_chained_task_s']:.2f} ms per task of a chain (a neighbour "
             f"warm start's hop); the driver {1e3 * report['driver_row_s']:.3f} ms per row "
             f"(JSON, append, flush); a worker's first row comes "
             f"{one['first_row_s']:.1f} s after submission (imports and its one build). "
             "A sweep task is one case, so the scheduler's load is the workers' demand "
             "(workers / case time) over its capacity (1 / cost per task):", "",
             "| workers | cases | demand [tasks/s] | capacity [tasks/s] | load | predicted "
             "efficiency |", "|---|---|---|---|---|---|"]
    for p in report["projection"]:
        lines.append(f"| {p['workers']} | {p['cases']} | {p['demand_tasks_per_s']:.0f} | "
                     f"{p['capacity_tasks_per_s']:.0f} | {p['scheduler_load']:.2f} | "
                     f"{p['efficiency']:.2f} |")
    lines += ["", "At 64 workers the scheduler runs well below its capacity (a case takes "
                  "hundreds of milliseconds, a task costs it about a millisecond), so it does "
                  "not limit the rate; what does is each worker's warm-up against its share "
                  "of the cases: with 1,000 cases a worker does about 16, and its first-row "
                  "latency is a visible part of that; with 100,000 it vanishes. A chained "
                  "(neighbour) sweep has 64 chains, one per worker, each hop paying the chained "
                  "latency above on top of its case. The prediction assumes workers on their "
                  "own cores (on this 2-core machine, the driver and the scheduler share the "
                  "cores with the two workers) and a shared file system for the case and its "
                  "URDF."]
    return lines
