"""Files a solve writes: ``solution.json``, ``trajectory.csv``; and reading a plan back.

``solution.json`` holds everything needed to replay the plan elsewhere: the resolved case (its
URDF path made relative to the solution file, with the URDF's sha256), the knot values (rows =
knots; Hermite-Simpson midpoints under ``midpoints``), the metrics of the replay, the objective
terms, the solver's statistics and the provenance.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

from planner.jsonio import dumps


def units_of(system) -> dict[str, str]:
    """Position unit of every coordinate: m for prismatic joints and base translations."""
    units = {}
    for name in system.passive + system.active:
        joint = system.model.joints[system.model.getJointId(name)]
        units[name] = "m" if joint.shortname().startswith("JointModelP") else "rad"
    return units


def provenance(case) -> dict[str, Any]:
    import casadi
    import pinocchio

    from planner import __version__

    commit = None
    try:
        root = Path(__file__).resolve().parents[1]
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                                text=True, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        pass
    case_sha = hashlib.sha256(case.source.read_bytes()).hexdigest() \
        if case.source and case.source.is_file() else None
    return {"planner": __version__, "git_commit": commit, "casadi": casadi.__version__,
            "pinocchio": pinocchio.__version__, "case_sha256": case_sha}


def resolved_case(case, system, relative_to: Path) -> dict[str, Any]:
    """The case as validated (defaults filled in), its URDF path relative to ``relative_to``."""
    from planner.jsonio import to_jsonable

    data = to_jsonable(case.model_dump(mode="python", exclude_none=True))
    data["name"] = case.name
    urdf = Path(os.path.relpath(case.urdf_path, relative_to.resolve()))
    data["model"]["urdf"] = urdf.as_posix()
    data["model"]["urdf_sha256"] = system.urdf_sha256
    if case.source:
        data["source"] = Path(os.path.relpath(case.source.resolve(), relative_to.resolve())) \
            .as_posix()
    return data


def solution_dict(plan, out_dir: Path) -> dict[str, Any]:
    system, problem = plan.system, plan.problem
    K = plan.transcription.intervals + 1
    knots = {name: plan.knots(name) for name in ("q", "qd", "qdd", "p", "pd", "pdd")}
    mids = plan.midpoints()
    return {
        "case": resolved_case(problem.case, system, out_dir),
        "status": plan.status,
        "ipopt_status": plan.ipopt_status,
        "iterations": plan.iterations,
        "build_time_s": plan.build_time_s,
        "solve_time_s": plan.solve_time_s,
        "warm_start_time_s": plan.warm_start.get("time_s"),
        "replay_time_s": plan.replay_time_s,
        "active_joints": system.active,
        "passive_coordinates": system.passive,
        "units": units_of(system),
        "transcription": {"method": plan.transcription.name,
                          "intervals": plan.transcription.intervals},
        "warm_start": {k: v for k, v in plan.warm_start.items() if k != "time_s"},
        "duration": plan.duration,
        "t": plan.trajectory.t,
        **knots,
        "tau": plan.tau[:K],
        "midpoints": mids,
        "p_equilibrium": plan.p_equilibrium,
        "metrics": plan.metrics,
        "objective": plan.objective,
        "solver": plan.solver_stats,
        "attempts": plan.attempts,
        "provenance": provenance(problem.case),
    }


def write_solution(plan, out_dir: str | Path, dt: float | None = None) -> dict[str, Path]:
    """Write solution.json and trajectory.csv (``dt``: resample the CSV on that step)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"solution": out / "solution.json", "trajectory": out / "trajectory.csv"}
    paths["solution"].write_text(dumps(solution_dict(plan, out)) + "\n")
    write_trajectory_csv(plan, paths["trajectory"], dt)
    return paths


def write_trajectory_csv(plan, path: Path, dt: float | None = None) -> None:
    system = plan.system
    units = units_of(system)
    grid = plan.trajectory.t if dt is None else np.arange(0.0, plan.duration + 0.5 * dt, dt)
    grid = grid[grid <= plan.duration + 1e-12]
    columns = [("t [s]", grid)]
    for prefix, names, suffix in (("q", system.active, ""), ("qd", system.active, "/s"),
                                  ("qdd", system.active, "/s^2"), ("p", system.passive, ""),
                                  ("pd", system.passive, "/s"),
                                  ("pdd", system.passive, "/s^2")):
        values = plan.sample(prefix, grid)
        for j, name in enumerate(names):
            columns.append((f"{prefix}:{name} [{units[name]}{suffix}]", values[:, j]))
    tau = plan.sample("tau", grid)
    for j, name in enumerate(system.active):
        columns.append((f"tau:{name} [{'N' if units[name] == 'm' else 'N m'}]", tau[:, j]))
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([c[0] for c in columns])
        for i in range(len(grid)):
            writer.writerow([f"{c[1][i]:.10g}" for c in columns])


def read_solution(path: str | Path) -> dict[str, Any]:
    """A solution.json as plain data (numbers as numpy arrays where they are lists)."""
    from planner.errors import InputError

    path = Path(path)
    if not path.is_file():
        raise InputError("solution file not found", file=str(path))
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise InputError(f"not valid JSON ({error.msg} at line {error.lineno})",
                         file=str(path)) from None
    required = ("case", "status", "iterations", "build_time_s", "solve_time_s", "t", "q", "qd",
                "qdd", "p", "pd", "pdd", "tau", "transcription")
    if not isinstance(data, dict):
        raise InputError("not a planner solution file", file=str(path))
    for key in required:
        if key not in data:
            raise InputError("is missing: not a planner solution file", file=str(path),
                             field=key)
    from planner.transcription import SCHEMES

    spec = data["transcription"]
    if not isinstance(spec, dict) or spec.get("method") not in SCHEMES or \
            not isinstance(spec.get("intervals"), int):
        raise InputError("needs a known method and an integer number of intervals",
                         file=str(path), field="transcription")
    if not isinstance(data["case"], dict) or "model" not in data["case"]:
        raise InputError("is not a resolved case", file=str(path), field="case")
    if data["transcription"]["method"] == "hermite-simpson" and not data.get("midpoints"):
        raise InputError("is missing (Hermite-Simpson)", file=str(path), field="midpoints")
    return data
