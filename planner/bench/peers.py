"""``planner bench peers``: planner, Crocoddyl, mim-solvers and Drake on the same reference
problems.

For each reference problem of ``problems/benchmarks/`` (P1, P2; P3 for planner alone), in one
run on one machine:

- **first solve**: a fresh Python process with an empty cache, from the problem to the solution,
  including imports, model building, any derivative generation or compilation (wall time
  measured outside the process);
- **repeat solve**: the median of ``REPEATS`` (21) solves of the same built problem, each from
  the same fresh initial guess, never the previous solution (planner: the case's warm start
  computed from scratch in every repeat, the reactionless path included, then IPOPT; its
  replay timed apart; Crocoddyl, mim-solvers and Drake: straight-line active states with their
  constant rates, passive ones held, zero inputs); a peer whose first solve takes more than
  ``SLOW`` seconds is timed on ``SLOW_REPEATS`` (3) instead;
- iterations, each tool's own objective, and **planner's objective evaluated on the replay**
  of every solution (each peer's active trajectory prescribed as the tool defines it between
  its knots: Drake's DirectCollocation the cubic Hermite of its knot states; Crocoddyl, whose
  shooting nodes define none, the cubic spline of its knot positions clamped to its end rates,
  which for planner's Hermite-Simpson plans is planner's own interpolant; the passive rows
  integrated by planner's independent integrator), with the replayed terminal base
  disturbance / residual energy and how far each tool's own passive trajectory is from that
  replay. Each peer's torques are also replayed open loop (``pin.aba``; Crocoddyl's
  zero-order hold, Drake's first-order hold).
- a Crocoddyl plan that fails the replay check planner's plans pass (its own base trajectory
  further than the case's ``solver.replay_tolerance`` from the replay) is solved again on
  doubled grids, up to ``REFINE_UP_TO`` intervals, until one passes: the time a correct plan
  costs with that tool.

For Crocoddyl the spline, not a Hermite interpolant of its knot rates: those rates need not be
the derivative of any smooth motion through its knot positions. The (symplectic) Euler step has
q_{k+1} = q_k + h v_{k+1}, and the cubic Hermite through those knots and rates accelerates at
4 a_k and -2 a_k at an interval's ends instead of a_k: P2's Euler effort came out 5.7x too
large on the replay (0.00354 instead of 0.00062), more so on finer grids. The spline has a
smaller bias of its own on Euler's knots: they imply a start rate of a h / 2 where the plan
starts at rest, so near the ends the clamped spline overshoots (a constant a: 2.7a at one end,
-0.7a at the other; effort +3.5% on 50 intervals, decaying like 1/N).

Writes ``results/PEERS.md`` and ``results/peers.json``. The peers are an optional extra
(``pip install -e '.[peers]'``), never a runtime dependency.
"""

from __future__ import annotations

import json
import statistics
from pathlib import Path

import numpy as np

from planner.bench.common import Uncached, fresh_process, machine
from planner.case import DEFAULT_INTERVALS, load_case
from planner.compare import limit_violations
from planner.interrupts import temporary_directory, write_text
from planner.jsonio import dumps
from planner.model.urdf import build_system
from planner.ocp.costs import objective_on_replay
from planner.ocp.pipeline import Problem, solve
from planner.ocp.plan import VERIFIED
from planner.ocp.problem import build_problem
from planner.replay.simulate import replay_motion, torque_replay

PROBLEMS = {"P1": "problems/benchmarks/p1_planar_3r.yaml",
            "P2": "problems/benchmarks/p2_flexible_2r.yaml",
            "P3": "problems/benchmarks/p3_spatial_7dof.yaml"}
REFINE_UP_TO = 800  # intervals: the finest grid a failing Crocoddyl plan is solved again on
# tool -> (module, extra arguments)
PEERS = {"crocoddyl-rk4": ("planner.bench.peer_crocoddyl", ["rk4"]),
         "crocoddyl-euler": ("planner.bench.peer_crocoddyl", ["euler"]),
         "mim-csqp": ("planner.bench.peer_mim", []),
         "drake": ("planner.bench.peer_drake", [])}
REPEATS = 21  # timed solves per tool and problem (median)
SLOW, SLOW_REPEATS = 1.0, 3  # s: a solve slower than this is timed on SLOW_REPEATS only
# the targets of the speed issue: planner's repeat at most this [s], and at least this many
# times faster than each peer on the same grid
PLANNER_TARGETS = {"P1": 0.030, "P2": 0.008, "P3": 0.3}
FATROP = ["solver.backend=fatrop"]  # planner's structured backend, on the same grid
PLANNER_ROWS = ("planner", "planner-refined", "planner-fatrop", "planner-hs",
                "planner-hs-fatrop")
PEER_FACTORS = {"crocoddyl-rk4": 10.0, "crocoddyl-euler": 1.0, "mim-csqp": 3.0,
                "drake": 100.0}


def spec_from_case(path: Path) -> dict:
    """The reference problem as plain data, for the peers."""
    case = load_case(path)
    system = build_system(case)
    problem = build_problem(case, system)
    w = problem.weights
    objective = {}
    if np.any(w.base_motion):
        objective["base_motion"] = {name: float(v) for name, v in
                                    zip(system.passive, w.base_motion, strict=True) if v}
    if w.effort:
        objective["effort"] = w.effort
    if w.residual_vibration:
        objective["residual_vibration"] = w.residual_vibration
    return {"name": case.name, "urdf": str(system.urdf_path), "root_link": system.root_link,
            "base": {"type": system.base_type, "dofs": system.base_dofs,
                     "stiffness": system.stiffness[:len(system.base_dofs),
                                                   :len(system.base_dofs)].tolist(),
                     "damping": system.damping[:len(system.base_dofs),
                                               :len(system.base_dofs)].tolist()},
            "active": system.active, "passive": system.passive,
            "q_start": problem.q_start.tolist(), "q_goal": problem.q_goal.tolist(),
            "p_start": problem.p_start.tolist(), "duration": problem.duration,
            # uniform: auto's 50 (planner's first row here is on the same grid)
            "intervals": DEFAULT_INTERVALS if problem.settings.auto else problem.settings.intervals,
            "torque_limit": problem.torque_limit.tolist(),
            "gravity": list(system.model.gravity.linear), "objective": objective}


class HermiteMotion:
    """q(t) through knots by cubic Hermite interpolation of (q, q'): the peers' trajectories
    as a motion to replay."""

    def __init__(self, t, q, qd) -> None:
        self.t, self.q, self.qd = (np.asarray(a, dtype=float) for a in (t, q, qd))

    def __call__(self, t):
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), self.t[0], self.t[-1])
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)
        h = (self.t[k + 1] - self.t[k])[:, None]
        s = ((t - self.t[k]) / h[:, 0])[:, None]
        q0, q1, v0, v1 = self.q[k], self.q[k + 1], self.qd[k] * h, self.qd[k + 1] * h
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, \
            s**3 - s**2
        d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, \
            3 * s**2 - 2 * s
        e00, e10, e01, e11 = 12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2
        pos = h00 * q0 + h10 * v0 + h01 * q1 + h11 * v1
        vel = (d00 * q0 + d10 * v0 + d01 * q1 + d11 * v1) / h
        acc = (e00 * q0 + e10 * v0 + e01 * q1 + e11 * v1) / h**2
        return pos, vel, acc


def spline_rates(t, q, rate_start, rate_end) -> np.ndarray:
    """The knot rates of the C2 cubic spline through the knots (t_k, q_k) (rows = knots) with
    the end rates given (clamped): for the interior knots,
    h_k m_{k-1} + 2 (h_{k-1} + h_k) m_k + h_{k-1} m_{k+1}
        = 3 (h_k (q_k - q_{k-1}) / h_{k-1} + h_{k-1} (q_{k+1} - q_k) / h_k),
    solved by the Thomas algorithm (tridiagonal, diagonally dominant)."""
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float).reshape(len(t), -1)
    rates = np.empty_like(q)
    rates[0], rates[-1] = rate_start, rate_end
    n = len(t) - 1
    if n < 2:
        return rates
    h = np.diff(t)
    slope = np.diff(q, axis=0) / h[:, None]
    lower, upper = h[1:], h[:-1]  # coefficients of m_{k-1} and m_{k+1}, k = 1 .. n-1
    diagonal = 2.0 * (h[:-1] + h[1:])
    rhs = 3.0 * (h[1:, None] * slope[:-1] + h[:-1, None] * slope[1:])
    rhs[0] -= lower[0] * rates[0]
    rhs[-1] -= upper[-1] * rates[-1]
    c, d = np.empty(n - 1), np.empty_like(rhs)
    c[0], d[0] = upper[0] / diagonal[0], rhs[0] / diagonal[0]
    for k in range(1, n - 1):
        pivot = diagonal[k] - lower[k] * c[k - 1]
        c[k] = upper[k] / pivot
        d[k] = (rhs[k] - lower[k] * d[k - 1]) / pivot
    rates[n - 1] = d[-1]
    for k in range(n - 3, -1, -1):
        rates[k + 1] = d[k] - c[k] * rates[k + 2]
    return rates


def knot_spline(t, q, qd) -> HermiteMotion:
    """A tool's active motion for the replay: the cubic spline through its knot positions,
    clamped to its own start and end rates."""
    q = np.asarray(q, dtype=float).reshape(len(t), -1)
    qd = np.asarray(qd, dtype=float).reshape(len(t), -1)
    return HermiteMotion(t, q, spline_rates(t, q, qd[0], qd[-1]))


_PLANNER_FIRST = """
import json, sys
import planner
from planner.interrupts import run
case = planner.load_case(sys.argv[1], sys.argv[2:])
plan = run(lambda: planner.solve(case, quiet=True), "the first solve")
print(json.dumps({"status": plan.status, "iterations": plan.iterations,
                  "objective": plan.objective["total"],
                  "intervals": plan.transcription.intervals}))
"""


def planner_entry(path: Path, repeats: int, mesh=None, overrides=None) -> dict:
    """planner's first solve (a fresh process, ``planner.solve`` of the case file: its grid
    refined where the gate needs it) and its repeats on one built problem on ``mesh`` (None:
    the case's first grid): each the warm start from scratch (the reactionless path included)
    and IPOPT, the replay timed apart."""
    first_wall, first, error = fresh_process(["-c", _PLANNER_FIRST, str(path), *(overrides or [])])
    built = Problem(load_case(path, overrides), mesh=mesh, cache=Uncached())
    built.nlp.settle()  # every repeat on the same (compiled) code
    plans = [built.solve() for _ in range(repeats)]
    times = [plan.warm_start["time_s"] + plan.solve_time_s for plan in plans]
    plan, transcription = plans[-1], built.transcription
    backend = built.nlp.backend_name
    name = "planner" if backend == "ipopt" else f"planner with {backend}"
    return {"tool": f"{name} ({transcription.name}, N = {transcription.intervals})",
            "first_s": first_wall,
            "first_status": (first or {}).get("status", error), "first": first or {},
            "repeat_s": times, "warm_start_s": [p.warm_start["time_s"] for p in plans],
            "replay_s": [p.replay_time_s for p in plans],
            "iterations": plan.iterations, "status": plan.status,
            "objective": plan.objective["total"], "plan": plan}


def peer_entry(name: str, spec: dict, spec_path: Path, repeats: int) -> dict:
    module, extra = PEERS[name]
    first_wall, first, error = fresh_process(["-m", module, str(spec_path), "1", *extra])
    if first is None:
        return {"tool": name, "error": f"first solve failed: {error}"}
    import importlib

    if max(first.get("solve_s", [0.0])) > SLOW:
        repeats = min(repeats, SLOW_REPEATS)
    result = importlib.import_module(module).solve(spec, repeats, *extra)
    return {"tool": result["peer"], "first_s": first_wall, "first_status": first["status"],
            "repeat_s": result["solve_s"], "iterations": result["iterations"],
            "status": result["status"], "success": bool(result["success"]),
            "objective": result["objective"], "result": result}


def refined_peer_entry(name: str, spec: dict, problem, tolerance: float, folder: Path,
                       repeats: int) -> dict:
    """A peer whose plan fails the replay check, solved again on doubled grids (one solve
    each) until its plan passes, then timed there like on the case's grid."""
    import importlib

    module, extra = PEERS[name]
    sweep, intervals = [], int(spec["intervals"])
    label = f"{name} (refined)"
    while intervals < REFINE_UP_TO:
        intervals = min(2 * intervals, REFINE_UP_TO)
        print(f"  {name} on {intervals} intervals ...", flush=True)
        try:
            result = importlib.import_module(module).solve({**spec, "intervals": intervals}, 1,
                                                           *extra)
            replay = replay_peer(problem, result)
        except Exception as error:  # a peer's failure is a result, not the end of the run
            return {"tool": label, "sweep": sweep,
                    "error": f"the solve on {intervals} intervals failed ({error})"}
        sweep.append({"intervals": intervals, "solve_s": result["solve_s"][0],
                      "status": result["status"], "iterations": result["iterations"],
                      "replay_deviation": replay["replay_deviation"],
                      "objective_on_replay": replay["objective_on_replay"]})
        if result["success"] and replay["replay_deviation"] <= tolerance:
            refined = {**spec, "intervals": intervals}
            path = folder / f"{spec['name']}-{name}-{intervals}.json"
            write_text(path, json.dumps(refined))
            entry = peer_entry(name, refined, path, repeats)
            if "result" in entry:
                entry["replay"] = replay_peer(problem, entry.pop("result"))
            else:
                entry["error"] = (f"its plan passes on {intervals} intervals, but timing it "
                                  f"there failed ({entry['error']})")
            entry["tool"] = f"{entry['tool']} (N = {intervals})"
            return {**entry, "intervals": intervals, "sweep": sweep}
    if not sweep:
        return {"tool": label, "sweep": sweep,
                "error": f"its grid has {REFINE_UP_TO} or more intervals already"}
    last = sweep[-1]
    return {"tool": label, "sweep": sweep,
            "error": f"no grid up to {REFINE_UP_TO} intervals passes the replay check "
                     f"(deviation {last['replay_deviation']:.2g} at {last['intervals']})"}


def replay_peer(problem, result: dict) -> dict:
    """A peer's solution through planner's replay: kinematic (its knot spline, or Drake's
    cubic Hermite) and torque-driven."""
    system = problem.system
    t = np.asarray(result["t"], dtype=float)
    motion = HermiteMotion(t, result["q"], result["qd"]) if result.get("motion") == \
        "cubic hermite" else knot_spline(t, result["q"], result["qd"])
    replay = replay_motion(system, motion, float(t[-1]), problem.p_start, problem.pd_start)
    own_p = np.asarray(result["p"], dtype=float).reshape(len(t), -1)
    at_knots = np.array([np.interp(t, replay.t, replay.p[:, j]) for j in range(system.m)]).T
    deviation = float(np.abs(at_knots - own_p).max()) if system.m else 0.0
    tau = np.asarray(result["tau"], dtype=float)
    if result.get("control") == "zero-order hold":  # piecewise constant: sample the steps
        t_points = np.repeat(t, 2)[1:-1]
        tau_points = np.repeat(tau[:-1], 2, axis=0)
        t_points[1::2] -= 1e-9
    else:
        t_points, tau_points = t, tau
    open_loop = torque_replay(system, t_points, tau_points,
                              system.full_configuration(problem.p_start, result["q"][0]),
                              system.full_configuration(problem.pd_start, result["qd"][0]), t)
    metrics = replay.metrics(system, float(np.abs(np.asarray(result["q"])[-1]
                                                  - problem.q_goal).max()))
    limits = limit_violations(problem, replay.fine)
    return {"objective_on_replay": objective_on_replay(problem, replay)["total"],
            "limit_excess": {kind: limits[kind]["excess"] for kind in ("position", "velocity")},
            "replay_deviation": deviation,
            "base_attitude_change": metrics["base_attitude_change"],
            "residual_vibration_energy": metrics["residual_vibration_energy"],
            "goal_error": metrics["goal_error"],
            "peak_joint_rate": float(np.abs(np.asarray(result["qd"], dtype=float)).max()),
            "open_loop_active_deviation": float(np.abs(open_loop["q"] - np.asarray(
                result["q"])).max()),
            "open_loop_goal_error": float(np.abs(open_loop["q"][-1] - problem.q_goal).max())}


HERMITE_SIMPSON_50 = ["transcription.method=hermite-simpson", "transcription.intervals=50"]


def run(out_dir: str | Path = "results", repeats: int = REPEATS, root: Path | None = None,
        peers: tuple[str, ...] = tuple(PEERS)) -> Path:
    root = Path(root or Path.cwd())
    missing = [p for p in peers if not _available(p)]
    if missing:
        from planner.errors import InputError

        raise InputError(f"peer(s) not installed: {', '.join(missing)}; install the optional "
                         "extra with pip install -e '.[peers]'", field="bench peers")
    results = {"machine": _machine(), "repeats": repeats, "problems": {}}
    with temporary_directory() as tmp:  # removed also by an interrupt
        for label, rel in PROBLEMS.items():
            path = root / rel
            entry, problem = _planner_rows(label, path, repeats)
            if label != "P3":
                spec = spec_from_case(path)
                spec_path = Path(tmp) / f"{label}.json"
                write_text(spec_path, json.dumps(spec))
                tolerance = problem.settings.replay_tolerance
                for peer in peers:
                    print(f"{label}: {peer} ...", flush=True)
                    e = peer_entry(peer, spec, spec_path, repeats)
                    if "result" in e:
                        e["replay"] = replay_peer(problem, e.pop("result"))
                    entry[peer] = e
                    deviation = e.get("replay", {}).get("replay_deviation", 0.0)
                    if peer.startswith("crocoddyl") and not deviation <= tolerance:  # or NaN
                        entry[f"{peer}-refined"] = refined_peer_entry(
                            peer, spec, problem, tolerance, Path(tmp), repeats)
            results["problems"][label] = {"case": rel, "replay_tolerance":
                                          problem.settings.replay_tolerance, **entry}
    out = Path(out_dir)
    write_text(out / "peers.json", dumps(results, indent=1) + "\n")
    report = write_text(out / "PEERS.md", markdown(results))
    print(f"wrote {report}")
    return report


def _planner_rows(label: str, path: Path, repeats: int) -> tuple[dict, object]:
    """planner's rows of one problem: the peers' grid (50 uniform intervals), the grid the gate
    reaches from the case file where that one does not verify (its default first grid and
    refinements), the fatrop backend on the verified one, and for P3 the Hermite-Simpson
    variant of the speed target with both backends. Each row's first solve is the case file's
    (its default grid and the gate)."""
    print(f"{label}: planner ...", flush=True)
    uniform = np.linspace(0.0, 1.0, DEFAULT_INTERVALS + 1)  # the peers' grid: T / 50 steps
    entry = {"planner": planner_entry(path, repeats, uniform)}
    plan = entry["planner"].pop("plan")
    problem = plan.problem
    entry["planner"]["replay"] = _planner_replay(plan)
    mesh = uniform  # where planner's plans verify
    if plan.status == "unverified":  # also on the mesh the gate refines it to
        refined = solve(load_case(path), refine=True, quiet=True)
        if refined.verified:
            print(f"{label}: planner at {refined.transcription.intervals} ...",
                  flush=True)
            mesh = refined.transcription.mesh
            e = planner_entry(path, repeats, mesh)
            e["replay"] = _planner_replay(e.pop("plan"))
            entry["planner-refined"] = e
    print(f"{label}: planner with fatrop ...", flush=True)  # the same grid
    e = planner_entry(path, repeats, mesh, overrides=FATROP)
    e["replay"] = _planner_replay(e.pop("plan"))
    entry["planner-fatrop"] = e
    if label == "P3":  # the speed target's variant: Hermite-Simpson, 50 intervals
        for key, overrides in (("planner-hs", HERMITE_SIMPSON_50),
                               ("planner-hs-fatrop", [*HERMITE_SIMPSON_50, *FATROP])):
            print(f"{label}: {key}, hermite-simpson on 50 intervals ...", flush=True)
            e = planner_entry(path, repeats, overrides=overrides)
            e["replay"] = _planner_replay(e.pop("plan"))
            entry[key] = e
    return entry, problem


def _planner_replay(plan) -> dict:
    return {"objective_on_replay": objective_on_replay(plan.problem, plan.replay)["total"],
            "replay_deviation": plan.metrics["replay_deviation"],
            "base_attitude_change": plan.metrics["base_attitude_change"],
            "residual_vibration_energy": plan.metrics["residual_vibration_energy"],
            "goal_error": plan.metrics["goal_error"],
            "peak_joint_rate": float(np.abs(plan.knots("qd")).max())}


def _available(peer: str) -> bool:
    import importlib.util

    module = {"drake": "pydrake", "mim-csqp": "mim_solvers"}.get(peer, "crocoddyl")
    return importlib.util.find_spec(module) is not None


def _machine() -> dict:
    info = machine()
    import pinocchio  # noqa: F401  (first: mim_solvers finds Boost through what it loaded)

    for name, module in (("crocoddyl", "crocoddyl"), ("mim_solvers", "mim_solvers"),
                         ("drake", "pydrake")):
        try:
            imported = __import__(module)
            info[name] = getattr(imported, "__version__", "installed")
        except ImportError:
            info[name] = None
    return info


def markdown(results: dict) -> str:
    m = results["machine"]
    lines = [
        "# planner against Crocoddyl, mim-solvers and Drake",
        "",
        f"Generated by `planner bench peers` on {m['date']}: {m['cpu']}, {m['cores']} cores, "
        f"planner {m['planner']}, casadi {m['casadi']}, pinocchio {m['pinocchio']}, "
        f"crocoddyl {m.get('crocoddyl')}, mim-solvers {m.get('mim_solvers')}, "
        f"drake {m.get('drake')}.",
        "",
        "**first** = a fresh process with no cache (imports, model, derivative generation or "
        f"compilation, solve); **repeat** = median of {results.get('repeats', REPEATS)} solves "
        "of the built problem "
        "from the same fresh initial guess, never an earlier solution (planner: its case's "
        "warm start computed from scratch in every repeat, the reactionless path included, "
        "then IPOPT; its replay timed apart, below each table; Crocoddyl, mim-solvers and "
        "Drake: the active coordinates straight from start to goal with their constant rates, "
        "passive ones held, zero inputs; a tool whose first solve takes more than "
        f"{SLOW:g} s: median of {SLOW_REPEATS}). **J replayed** = planner's objective of the "
        "case evaluated on planner's "
        "independent replay of each tool's solution (its active trajectory prescribed as the "
        "tool defines it between its knots: Drake's the cubic Hermite of its knot states; "
        "Crocoddyl's, which its shooting nodes do not define, the cubic spline of its knot "
        "positions clamped to its end rates, as planner's own); **replay "
        "deviation** = how far the tool's own"
        " base trajectory is from that replay; **open loop** = the tool's torques replayed "
        "through `pin.aba`, largest active deviation from its own trajectory. **repeat ratio** "
        "= repeat time over planner's (its verified row: where the case's grid is too coarse to"
        " verify, planner is also run on the grid `--refine` reaches). A Crocoddyl row marked "
        "(N = n) is that peer on the first doubled grid where its plan passes the replay check "
        "(its base trajectory within the case's `solver.replay_tolerance` of the replay). "
        "Crocoddyl's replay follows its knot positions, not a Hermite interpolant of its knot "
        "rates: an Euler step's rates are not the derivative of any smooth motion through its "
        "knots, and that interpolant accelerates at 4x and -2x the step's acceleration.",
        ""]
    for label, entry in results["problems"].items():
        lines += _problem_section(label, entry)
    return "\n".join(lines + _targets(results))


def _problem_section(label: str, entry: dict) -> list[str]:
    """One problem's table (every tool) and the finer-grid sweeps of refined peers."""
    lines = [f"## {label}: `{entry['case']}`", "",
             "| tool | first [s] | repeat [s] | iterations | status | own objective | "
             "J replayed | replay deviation | residual energy [J] | base attitude at T "
             "[rad] | peak joint rate [rad/s] | open loop | repeat ratio |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    reference = entry.get("planner-refined", entry["planner"])  # the verified one
    planner_repeat = statistics.median(reference["repeat_s"])

    def f(x, fmt=".3g"):
        return "n/a" if x is None else format(x, fmt)

    for key in (*PLANNER_ROWS, *_with_refined(PEERS)):
        e = entry.get(key)
        if e is None:
            continue
        if "error" in e:
            lines.append(f"| {e['tool']} | {e['error']} |" + " |" * 11)
            continue
        r = e.get("replay", {})
        repeat = statistics.median(e["repeat_s"])
        lines.append(
            f"| {e['tool']} | {e['first_s']:.2f} | {repeat:.3f} | {e['iterations']} | "
            f"{e['status']} | {f(e['objective'], '.5g')} | "
            f"{f(r.get('objective_on_replay'), '.5g')} | {f(r.get('replay_deviation'))} | "
            f"{f(r.get('residual_vibration_energy'))} | "
            f"{f(r.get('base_attitude_change'))} | {f(r.get('peak_joint_rate'))} | "
            f"{f(r.get('open_loop_active_deviation'))} | "
            f"{f(repeat / planner_repeat, '.2g')} |")
    lines.append("")
    for key in PLANNER_ROWS:
        e = entry.get(key)
        if e is None or "error" in e or "warm_start_s" not in e:
            continue
        warm, total = statistics.median(e["warm_start_s"]), statistics.median(e["repeat_s"])
        solver = "fatrop" if key.endswith("fatrop") else "IPOPT"
        lines += [f"{e['tool']}: repeat {total * 1e3:.1f} ms = warm start "
                  f"{warm * 1e3:.1f} ms + {solver} (medians); its replay, timed apart, "
                  f"{statistics.median(e['replay_s']):.3f} s.", ""]
    for peer in PEERS:
        sweep = entry.get(f"{peer}-refined", {}).get("sweep")
        if sweep:
            steps = "; ".join(
                f"N = {r['intervals']}: deviation {r['replay_deviation']:.2g}, J replayed "
                f"{r['objective_on_replay']:.5g}, {r['solve_s']:.3f} s, {r['status']}"
                for r in sweep)
            lines += [f"{peer} on finer grids (one solve each): {steps}.", ""]
    return lines


def _refined_target(e: dict, refined: dict, tolerance, repeat: float, ours, factor) -> str:
    """The speed target against a peer on the grid where its plan first passes the check."""
    deviation = e.get("replay", {}).get("replay_deviation", float("nan"))
    failing = (f"its plan fails the replay check (deviation {deviation:.3g} > "
               f"{float('nan') if tolerance is None else tolerance:.3g})")
    if "error" in refined:
        found = "intervals" in refined  # a grid passed, its timed solves did not run
        return f"    - {failing}; {refined['error']}" + (
            "" if found else ": no correct plan of this peer to compare with")
    ratio = statistics.median(refined["repeat_s"]) / repeat
    theirs = refined.get("replay", {}).get("objective_on_replay")
    optimum = "" if ours is None or theirs is None else f"; {_optimum(ours, refined)}"
    return (f"    - {failing}; on the grid where it passes (N = {refined['intervals']}): "
            f"{ratio:.3g}x faster (target {factor:g}x): {_verdict(ratio >= factor)}{optimum}")


def _optimum(ours, e: dict) -> str:
    """planner's optimum against a peer's, both on the replay; not comparable where the peer's
    motion leaves the joint position or velocity limits planner's plans keep (the peers'
    problems have none)."""
    replay = e.get("replay", {})
    theirs = replay.get("objective_on_replay")
    if ours is None or theirs is None:
        return "no replayed objective to compare"
    text = f"optimum on the replay {ours:.5g} vs {theirs:.5g}"
    excess = {kind: value for kind, value in replay.get("limit_excess", {}).items() if value > 0}
    if excess:
        left = ", ".join(f"the joint {kind} limits by {value:.3g}"
                         for kind, value in excess.items())
        return f"{text}: does not apply (its motion leaves {left})"
    return f"{text}: {_verdict(ours <= theirs)}"


def _with_refined(peers) -> list[str]:
    return [key for peer in peers for key in (peer, f"{peer}-refined")]


def _verdict(ok: bool) -> str:
    return "met" if ok else "**missed**"


def _targets(results: dict) -> list[str]:
    """The speed issue's targets, each checked on this run's numbers."""
    out = ["## Targets", "",
           "planner's repeat (warm start from scratch + IPOPT, median) at most "
           + ", ".join(f"{t * 1e3:g} ms ({label})" for label, t in PLANNER_TARGETS.items())
           + " (P3: `--set transcription.method=hermite-simpson`, 50 intervals), on a plan "
           "the replay verifies (the first passing grid where 50 intervals does not verify); "
           "faster than each peer on the same grid by "
           + ", ".join(f"{factor:g}x ({peer})" for peer, factor in PEER_FACTORS.items())
           + " (where the peer converges); planner's optimum at least as good as each "
           "peer's, both evaluated on the replay. Where a Crocoddyl plan fails the replay "
           "check planner's plans pass (its base trajectory further from the replay than the "
           "case's `solver.replay_tolerance`), the speed target is also judged where that "
           f"peer's plan passes it (grids doubled up to {REFINE_UP_TO} intervals).", ""]
    for label, entry in results["problems"].items():
        key = "planner-hs" if label == "P3" and "planner-hs" in entry else (
            "planner-refined" if "planner-refined" in entry else "planner")
        reference = entry[key]
        if "error" in reference:
            out.append(f"- {label}: planner failed ({reference['error']})")
            continue
        repeat = statistics.median(reference["repeat_s"])
        ours = reference.get("replay", {}).get("objective_on_replay")
        target = PLANNER_TARGETS.get(label)
        verified = reference["status"] in VERIFIED
        verdict = "" if target is None else (
            f" (target {target * 1e3:g} ms, verified): {_verdict(repeat <= target and verified)}")
        out.append(f"- {label}: {reference['tool']} repeat {repeat * 1e3:.1f} ms, "
                   f"{reference['status']}{verdict}; first solve {reference['first_s']:.2f} s")
        structured = entry.get("planner-hs-fatrop" if key == "planner-hs" else "planner-fatrop")
        if structured is not None and "error" not in structured:
            fatrop = statistics.median(structured["repeat_s"])
            out.append(f"  - the fatrop backend on the same grid: {structured['tool']} repeat "
                       f"{fatrop * 1e3:.1f} ms ({structured['iterations']} iterations against "
                       f"{reference['iterations']}), {structured['status']}: "
                       f"{fatrop / repeat:.2g}x the IPOPT backend's time")
        for peer, factor in PEER_FACTORS.items():
            e = entry.get(peer)
            if e is None or "error" in e:
                continue
            ratio = statistics.median(e["repeat_s"]) / repeat
            speed = (f"{ratio:.3g}x faster (target {factor:g}x): {_verdict(ratio >= factor)}"
                     if e.get("success", True) else
                     f"{ratio:.3g}x faster; the target does not apply ({e['tool']} did not "
                     f"converge: {e['status']})")
            out.append(f"  - vs {e['tool']}: {speed}; {_optimum(ours, e)}")
            refined = entry.get(f"{peer}-refined")
            if refined is not None:
                out.append(_refined_target(e, refined, entry.get("replay_tolerance"), repeat,
                                           ours, factor))
    return [*out, ""]
