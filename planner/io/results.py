"""Files a solve writes: ``solution.json``, ``trajectory.csv``; and reading a plan back.

``solution.json`` holds everything needed to replay the plan elsewhere: the resolved case (its
URDF path made relative to the solution file, with the URDF's sha256), the knot values (rows =
knots; Hermite-Simpson midpoints under ``midpoints``), the metrics of the replay, the objective
terms, the solver's statistics and the provenance. Every file is written to a temporary sibling
and renamed into place (``planner.interrupts``).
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

from planner.case import apply_overrides, case_from_dict, is_file
from planner.errors import InputError
from planner.interrupts import atomic_path, run_child, staged_directory, write_text
from planner.jsonio import dumps, to_jsonable
from planner.model.urdf import build_system
from planner.ocp.plan import Plan
from planner.ocp.problem import build_problem
from planner.ocp.transcription import SCHEMES, make_transcription
from planner.trajectory import Trajectory


def provenance(case) -> dict[str, Any]:
    import casadi
    import pinocchio

    from planner.version import __version__

    commit = None
    try:
        root = Path(__file__).resolve().parents[2]
        commit = run_child(["git", "rev-parse", "HEAD"], cwd=root, text=True,
                           timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        pass
    case_sha = hashlib.sha256(case.source.read_bytes()).hexdigest() \
        if case.source and case.source.is_file() else None
    return {"planner": __version__, "git_commit": commit, "casadi": casadi.__version__,
            "pinocchio": pinocchio.__version__, "case_sha256": case_sha}


def resolved_case(case, system, relative_to: Path) -> dict[str, Any]:
    """The case as validated (defaults filled in), its URDF path relative to ``relative_to``."""
    data = to_jsonable(case.model_dump(mode="python", exclude_none=True))
    data["name"] = case.name
    if case.model.robot is None:
        urdf = Path(os.path.relpath(system.urdf_path, relative_to.resolve()))
        data["model"]["urdf"] = urdf.as_posix()
    else:  # a robot by name: the package's version (the URDF is the package's, by name)
        data["model"]["robot_package"] = {"name": "example-robot-data",
                                          "version": system.robot_version}
    data["model"]["urdf_sha256"] = system.urdf_sha256
    if case.model.package_dirs:
        data["model"]["package_dirs"] = [
            Path(os.path.relpath(d, relative_to.resolve())).as_posix() for d in case.package_dirs]
    if case.source:
        data["source"] = Path(os.path.relpath(case.source.resolve(), relative_to.resolve())) \
            .as_posix()
    return data


def solution_dict(plan: Plan, out_dir: Path) -> dict[str, Any]:
    system = plan.system
    K = plan.transcription.intervals + 1
    knots = {name: plan.knots(name) for name in ("q", "qd", "qdd", "p", "pd", "pdd")}
    mids = plan.midpoints()
    return {
        "case": resolved_case(plan.case, system, out_dir),
        "status": plan.status,
        "ipopt_status": plan.ipopt_status,  # the solver's status, whichever the backend
        "backend": plan.solver_stats.get("backend", "ipopt"),
        "iterations": plan.iterations,
        "build_time_s": plan.build_time_s,
        "solve_time_s": plan.solve_time_s,
        "warm_start_time_s": plan.warm_start.get("time_s"),
        "replay_time_s": plan.replay_time_s,
        "active_joints": system.active,
        "passive_coordinates": system.passive,
        "units": system.units(),
        "transcription": {"method": plan.transcription.name,
                          "intervals": plan.transcription.intervals,
                          "requested": plan.refinement.get("requested",
                                                           plan.problem.settings.requested),
                          "mesh": plan.transcription.mesh,
                          "refinements": plan.refinement.get("refinements", 0),
                          "ended": plan.refinement.get("reason")},
        "verification": {name: check.as_dict() for name, check in plan.verification.items()},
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
        "provenance": provenance(plan.case),
    }


def write_solution(plan: Plan, out_dir: str | Path, dt: float | None = None) -> dict[str, Path]:
    """Write solution.json and trajectory.csv (``dt``: resample the CSV on that step); a new
    folder appears with both or not at all, each file is replaced atomically."""
    with staged_directory(out_dir) as stage:
        out = stage.path
        paths = {"solution": out / "solution.json", "trajectory": out / "trajectory.csv"}
        write_text(paths["solution"], dumps(solution_dict(plan, stage.target)) + "\n")
        write_trajectory_csv(plan, paths["trajectory"], dt)
    return {key: stage.final(path) for key, path in paths.items()}


def write_trajectory_csv(plan: Plan, path: Path, dt: float | None = None) -> None:
    system = plan.system
    units = system.units()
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
    with atomic_path(path) as temporary, temporary.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([c[0] for c in columns])
        for i in range(len(grid)):
            writer.writerow([f"{c[1][i]:.10g}" for c in columns])


def read_solution(path: str | Path) -> dict[str, Any]:
    """A solution.json as plain data (numbers as numpy arrays where they are lists)."""
    path = Path(path)
    if not is_file(path, file=str(path)):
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


def _check_urdf_unchanged(recorded: dict, system, path: Path) -> None:
    """Refuse to replay a plan on a URDF other than the one it was made with (sha256)."""
    expected = recorded.get("urdf_sha256")
    if expected and expected != system.urdf_sha256:
        made = (recorded.get("robot_package") or {}).get("version")
        versions = f"; made with example-robot-data {made}, this is {system.robot_version}" \
            if system.robot else ""
        raise InputError(f"the URDF has changed since this plan was made (sha256 differs"
                         f"{versions})", file=str(path),
                         field="case.model.robot" if system.robot else "case.model.urdf")


def read_plan(path: str | Path, model_overrides: list[str] | None = None) -> Plan:
    """A ``Plan`` rebuilt from a solution.json: the case is re-validated and its system rebuilt
    from the URDF next to the solution (refused when the URDF's sha256 changed);
    ``model_overrides`` (``model.key=value``) change the model the plan is replayed on."""
    path = Path(path)
    data = read_solution(path)
    case_data = dict(data["case"])
    case_data.pop("source", None)
    case_data["model"] = {k: v for k, v in case_data["model"].items()
                          if k not in ("urdf_sha256", "robot_package")}
    for assignment in model_overrides or []:
        if not assignment.strip().startswith("model."):
            raise InputError(f"'{assignment}': simulate changes model keys only",
                             field="--set")
    case_data = apply_overrides(case_data, model_overrides or [], str(path))
    case = case_from_dict(case_data, source=path)
    system = build_system(case)
    _check_urdf_unchanged(data["case"]["model"], system, path)
    problem = build_problem(case, system)
    spec = data["transcription"]
    transcription = make_transcription(spec["method"], int(spec["intervals"]),
                                       spec.get("mesh"))
    m, n = system.m, system.n
    if len(data.get("passive_coordinates", [None] * m)) != m or \
            len(data.get("active_joints", [None] * n)) != n:
        raise InputError("the changed model has other coordinates than the plan's",
                         file=str(path), field="--set")

    def rows(key, width):
        return np.asarray(data[key], dtype=float).reshape(-1, width)

    pos = np.hstack([rows("p", m), rows("q", n)])
    vel = np.hstack([rows("pd", m), rows("qd", n)])
    acc = np.hstack([rows("pdd", m), rows("qdd", n)])
    tau = rows("tau", n)
    mid_acc = None
    mids = data.get("midpoints")
    if transcription.has_midpoints:
        mid_acc = np.hstack([np.asarray(mids["pdd"], float).reshape(-1, m),
                             np.asarray(mids["qdd"], float).reshape(-1, n)])
        tau = np.vstack([tau, np.asarray(mids["tau"], float).reshape(-1, n)])
    trajectory = Trajectory(t=np.asarray(data["t"], float), pos=pos, vel=vel, acc=acc,
                            mid_acc=mid_acc)
    p_eq = data.get("p_equilibrium")
    return Plan(problem=problem, transcription=transcription, status=data["status"],
                ipopt_status=data.get("ipopt_status", ""), iterations=data["iterations"],
                build_time_s=data["build_time_s"], solve_time_s=data["solve_time_s"],
                trajectory=trajectory, tau=tau, objective=data.get("objective", {}),
                warm_start=data.get("warm_start", {}), solver_stats=data.get("solver", {}),
                p_equilibrium=None if p_eq is None else np.asarray(p_eq, float),
                metrics=data.get("metrics", {}), attempts=data.get("attempts", []), case=case,
                refinement={"requested": spec.get("requested", spec["intervals"]),
                            "refinements": spec.get("refinements", 0),
                            "reason": spec.get("ended")})


def write_json(path: str | Path, report: Any) -> Path:
    """A report as JSON (numpy arrays as lists, non-finite numbers as null), written
    atomically."""
    return write_text(path, dumps(report) + "\n")
