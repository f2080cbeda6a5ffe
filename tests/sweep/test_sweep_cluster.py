"""Sweeps on a real ``distributed.LocalCluster`` of two worker processes (one for the module):
the rows are those of separate ``planner solve`` runs, a killed sweep resumes to the complete
table, a case that fails in a worker is a row, and ``planner map`` in chunks on the cluster
gives the maps of one process."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from distributed import LocalCluster
from support import PROBLEMS, ROOT

import planner
from planner.cli import main
from planner.io.results import read_plan

P2 = PROBLEMS / "benchmarks/p2_flexible_2r.yaml"
FLEXIBLE = PROBLEMS / "flexible_base/flexible_2r.yaml"
GRID = {"task.duration": [1.5, 2.0], "task.goal.joint1": [1.2, 1.4, 1.5707963267948966]}


@pytest.fixture(scope="module")
def scheduler():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": False},
                      silence_logs=50) as cluster:
        yield cluster.scheduler_address


def _numbers(row: dict) -> dict:
    return {k: v for k, v in row.items() if k.startswith(("objective.", "metrics."))}


def test_a_grid_gives_the_rows_of_separate_solves(scheduler, tmp_path, capsys):
    out = tmp_path / "sweep"
    table = planner.sweep(P2, GRID, scheduler=scheduler, out=out)
    rows = table.to_pylist()
    assert [r["case_id"] for r in rows] == list(range(6))
    assert pq.read_table(out / "sweep.parquet").to_pylist() == rows
    assert (out / "sweep.md").is_file() and (out / "status.png").is_file()
    assert sum(1 for r in rows if r["build_time_s"] > 0) <= 2  # once per worker
    for row in rows:
        sets = [f"task.duration={row['task.duration']!r}",
                f"task.goal.joint1={row['task.goal.joint1']!r}"]
        folder = tmp_path / f"solve{row['case_id']}"
        code = main(["solve", str(P2), "--quiet", "--no-plots", "--out", str(folder),
                     *(item for s in sets for item in ("--set", s))])
        solution = json.loads((folder / "solution.json").read_text())
        assert code == 0 and row["status"] == solution["status"] == "optimal"
        assert row["intervals"] == solution["transcription"]["intervals"] == 52
        assert not row["refined"] and row["iterations"] == solution["iterations"]
        expected = {**{f"objective.{k}": v for k, v in solution["objective"].items()},
                    **{f"metrics.{k}": v for k, v in solution["metrics"].items()}}
        assert _numbers(row).keys() == expected.keys()
        for key, value in expected.items():  # measured: equal to the last bit
            assert row[key] == (None if value is None else
                                pytest.approx(value, rel=1e-9, abs=1e-15)), key
        assert all(row[f"verification.{k}"] == v["ok"]
                   for k, v in solution["verification"].items())
    capsys.readouterr()


def test_a_case_refined_alone_is_the_separate_refined_solve(scheduler):
    """On a stiffer base the first grid fails the gate: each case is refined on its own (the
    built problem stays on its first grid), as ``planner.solve`` refines it."""
    vary = {"model.base.stiffness": [400.0], "task.duration": [2.6, 2.8, 3.0]}
    rows = planner.sweep(FLEXIBLE, vary, scheduler=scheduler).to_pylist()
    assert any(r["build_time_s"] == 0.0 for r in rows)  # 3 cases, 2 workers: one re-solved
    for row in rows:
        alone = planner.solve(planner.load_case(FLEXIBLE, [
            "model.base.stiffness=400.0", f"task.duration={row['task.duration']!r}"]),
            quiet=True)
        assert row["refined"] and row["intervals"] == alone.transcription.intervals > 52
        assert row["status"] == alone.status == "optimal"
        for key, value in alone.objective.items():  # measured: equal to the last bit
            assert row[f"objective.{key}"] == pytest.approx(value, rel=1e-9, abs=1e-15)


def test_neighbour_chains_and_structures(scheduler, tmp_path):
    """Two stiffnesses (two structures: each worker builds each once) by three durations,
    each case warm-started by the previous case of its chunk (one chunk per worker)."""
    vary = {"model.base.stiffness": [150.0, 250.0], "task.duration": [1.6, 1.8, 2.0]}
    rows = planner.sweep(P2, vary, warm_start="neighbour", scheduler=scheduler).to_pylist()
    assert [r["warm_start_from"] for r in rows] == [None, 0, 1, None, 3, 4]
    assert all(r["status"] == "optimal" for r in rows)
    assert sum(1 for r in rows if r["build_time_s"] > 0) == 2  # one structure per chunk here
    # from the neighbour's plan to the optimum of a case's own warm start
    alone = planner.solve(planner.load_case(P2, ["model.base.stiffness=250.0",
                                                 "task.duration=1.8"]), quiet=True)
    assert rows[4]["objective.total"] == pytest.approx(alone.objective["total"], rel=1e-6)


def test_a_case_that_fails_in_a_worker_is_a_row(scheduler, tmp_path, capsys):
    """joint2 = -4 is outside the URDF's limits: the schema lets it by, the solve's resolve
    against the system does not. --keep-plans writes the plan of the case that has one."""
    sweep = tmp_path / "fail.yaml"
    sweep.write_text(yaml.safe_dump({"case": str(P2), "vary": {"task.goal.joint2": [-1.0,
                                                                                   -4.0]}}))
    out = tmp_path / "s"
    assert main(["sweep", str(sweep), "--out", str(out), "--scheduler", scheduler,
                 "--keep-plans", "--quiet"]) == 0
    assert capsys.readouterr().out == f"sweep: 2 cases (1 verified, 1 failed); wrote {out}/\n"
    rows = pq.read_table(out / "sweep.parquet").to_pylist()
    assert rows[0]["status"] == "optimal" and rows[0]["error"] is None
    assert rows[1]["status"] == "error"
    assert rows[1]["error"].endswith("task.goal: joint2 = -4 is outside its position limits "
                                     "[-3.1416, 3.1416]")
    assert "| 1 | -4 | error | " in (out / "sweep.md").read_text()
    plan = read_plan(out / "plans/0/solution.json")  # its URDF found from where it is
    assert plan.objective["total"] == rows[0]["objective.total"]
    assert not (out / "plans/1").exists()


def _lines(path) -> list[str]:
    return path.read_text().splitlines() if path.is_file() else []


def _run_until(args: list[str], rows_path, rows: int, signum: int,
               keep: bool = False) -> subprocess.Popen:
    """``planner ARGS`` killed by ``signum`` once rows.jsonl has ``rows`` lines (``keep``: its
    child processes, as psutil sees them then, in ``.children``)."""
    import psutil

    process = subprocess.Popen([sys.executable, "-m", "planner", *args], cwd=ROOT,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    while len(_lines(rows_path)) < rows:
        assert process.poll() is None, process.stderr.read()
        assert time.monotonic() < deadline
        time.sleep(0.01)
    if keep:
        process.children = psutil.Process(process.pid).children(recursive=True)
    process.send_signal(signum)
    process.wait(timeout=20)
    return process


def test_a_killed_sweep_resumes_to_the_complete_table(scheduler, tmp_path):
    sweep = tmp_path / "kill.yaml"
    sweep.write_text(yaml.safe_dump({"case": str(P2), "warm_start": "neighbour", "vary": {
        "task.duration": [1.6, 1.8, 2.0, 2.2], "task.goal.joint1": [1.0, 1.2, 1.4, 1.5]}}))
    out = tmp_path / "out"
    rows_path = out / "rows.jsonl"
    args = ["sweep", str(sweep), "--out", str(out), "--scheduler", scheduler, "--quiet"]
    first = _run_until(args, rows_path, 3, signal.SIGINT)
    err = first.stderr.read()
    assert first.returncode == 130
    assert len(err.splitlines()) == 1 and err.startswith("planner: interrupted by SIGINT while "
                                                         "sweeping: "), err
    kept = _lines(rows_path)
    assert 3 <= len(kept) < 16
    second = _run_until([*args, "--resume"], rows_path, len(kept) + 2, signal.SIGKILL)
    assert second.returncode == -signal.SIGKILL
    assert _lines(rows_path)[:len(kept)] == kept  # a finished row is never lost or rewritten
    assert main([*args, "--resume"]) == 0
    lines = _lines(rows_path)
    ids = [json.loads(line)["case_id"] for line in lines]
    assert sorted(ids) == list(range(16))  # no duplicate, no lost row
    table = pq.read_table(out / "sweep.parquet").to_pylist()
    assert [r["case_id"] for r in table] == list(range(16))
    assert all(r["status"] == "optimal" for r in table)
    # the sweep changed: its rows are not this sweep's
    sweep.write_text(sweep.read_text().replace("2.2", "2.4"))
    assert main([*args, "--resume"]) == 2
    assert main(args) == 2  # rows there already, no --resume


def test_ctrl_c_on_a_local_cluster_leaves_one_line_and_no_process(tmp_path):
    """The sweep's own cluster: its workers and multiprocessing's helper end with it, silently
    (the resource tracker would warn about leaked semaphores after the interrupt's line)."""
    import psutil

    sweep = tmp_path / "local.yaml"
    sweep.write_text(yaml.safe_dump({"case": str(P2), "vary": {
        "task.duration": [1.6, 1.8, 2.0, 2.2, 2.4, 2.6, 2.8, 3.0]}}))
    out = tmp_path / "out"
    process = _run_until(["sweep", str(sweep), "--out", str(out), "--workers", "2", "--quiet"],
                         out / "rows.jsonl", 1, signal.SIGINT, keep=True)
    children = process.children
    assert process.returncode == 130
    err = process.stderr.read()
    assert len(err.splitlines()) == 1 and "while sweeping: " in err, err
    time.sleep(0.5)
    alive = [c for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    assert not alive, alive


def test_map_in_chunks_on_the_cluster_is_the_map_of_one_process(scheduler, tmp_path, capsys):
    case = str(PROBLEMS / "free_floating/planar_3r.yaml")
    common = ["map", case, "--joints", "joint1", "joint2", "--grid", "17", "--no-plots"]
    assert main([*common, "--out", str(tmp_path / "one")]) == 0
    assert main([*common, "--out", str(tmp_path / "many"), "--scheduler", scheduler]) == 0
    one, many = np.load(tmp_path / "one/maps.npz"), np.load(tmp_path / "many/maps.npz")
    for name in one.files:  # the same functions on the same points: equal to the last bit
        np.testing.assert_array_equal(one[name], many[name], err_msg=name)
    capsys.readouterr()


def test_workers_stay_single_threaded(scheduler):
    from distributed import Client

    from planner.sweep.worker import SweepWorker

    with Client(scheduler) as client:
        client.register_plugin(SweepWorker(local=False))

        def threads():
            from planner.ocp import derivatives

            return derivatives.THREADS, os.environ.get("OMP_NUM_THREADS")

        assert set(client.run(threads).values()) == {(1, "1")}
