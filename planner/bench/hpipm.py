"""``planner bench hpipm``: would an SQP backend around HPIPM pay? Its QP, measured.

The speed issue's third lever is CasADi's ``sqpmethod`` with ``qpsol: hpipm`` (a Riccati-based
interior-point QP solver; both in CasADi's wheel). Each SQP iteration solves one QP of the NLP,
so if one such QP costs more than IPOPT's *whole* iteration on the same problem, no SQP around it is
faster per iteration, whatever its iteration count. This measures that QP: the stage form's
(``planner.ocp.stage``) at the warm start, the Lagrangian's Hessian at zero multipliers shifted
to be positive definite (an SQP's first QP; HPIPM needs a convex QP), solved by HPIPM and, as the
reference, by IPOPT to 1e-12; beside it IPOPT's time per iteration on the same problem and grid
(the default backend: IPOPT on the collocation NLP, what an SQP backend would replace).

CasADi's HPIPM interface reads controls at stages 0..N-1 only (its control blocks end at N-1),
and the stage form has controls at stage N (the last knot's torques). So here those are states
of stage N, each tied by a gap row to a copy among stage N-1's controls (``hpipm_layout``): the
same QP with as many more variables and rows. The interface also bounds every variable, putting
``inf`` in place of an infinite bound; at its default (1e8) HPIPM's step on P1 is off by 0.5-4%
(the table's last column), at 1e4 (far outside every bound the library's cases set) by 1e-4.

Writes ``results/HPIPM.md`` and ``results/hpipm.json``.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from planner.bench.common import machine
from planner.case import load_case
from planner.interrupts import write_text
from planner.jsonio import dumps
from planner.ocp.pipeline import Problem
from planner.ocp.warm_start import initial_guess

CASES = {  # label -> case: the P1 and P2
    "P1": "problems/benchmarks/p1_planar_3r.yaml",
    "P2": "problems/benchmarks/p2_flexible_2r.yaml",
}
GRIDS = (25, 50, 100)
BOUND = 1e4  # HPIPM's stand-in for an infinite bound (CasADi's default: 1e8)
REPEATS = 5
MODES = ("robust", "balance")  # HPIPM's; its "speed" modes stop at a min_step on P1
IPOPT_ITERATIONS = 10
STATUS = {0: "solved", 1: "max_iter", 2: "min_step", 3: "nan", 4: "inconsistent"}  # HPIPM's


@dataclass(frozen=True)
class QP:
    """min 1/2 d'H d + g'd  s.t.  lba <= A d <= uba, lbx <= d <= ubx, in the stage order."""

    H: ca.DM
    g: np.ndarray
    A: ca.DM
    lba: np.ndarray
    uba: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    nx: list[int]
    nu: list[int]
    ng: list[int]

    def solve(self, plugin: str, options: dict) -> tuple[np.ndarray, dict, float]:
        """(d, the solver's stats, wall seconds of the solve alone)."""
        solver = ca.conic("qp", plugin, {"h": self.H.sparsity(), "a": self.A.sparsity()},
                          options)
        start = time.perf_counter()
        out = solver(h=self.H, g=self.g, a=self.A, lba=self.lba, uba=self.uba, lbx=self.lbx,
                     ubx=self.ubx)
        seconds = time.perf_counter() - start
        return np.array(out["x"]).ravel(), dict(solver.stats()), seconds


def stage_qp(built: Problem) -> QP:
    """The stage form's QP at the warm start (``built``: a ``StageNLP``, backend fatrop)."""
    nlp, problem = built.nlp, built.problem
    stages = nlp.stages
    guess = initial_guess(nlp, problem, problem.settings.warm_start, {})["w"]
    lbw, ubw = nlp.variable_bounds(problem)
    lbg, ubg = nlp.constraint_bounds(problem)
    w0 = np.clip(guess, lbw, ubw)
    f, g, w = nlp._nlp["f"], nlp.g, nlp.w
    point = ca.Function("qp_data", [w, nlp.parameters.mx],
                        [ca.gradient(f, w), ca.jacobian(g, w), ca.hessian(f, w)[0], g])
    grad, J, H, g0 = point(w0, nlp.parameter_values(problem))
    cols, rows = stages.columns, stages.rows
    H = np.array(ca.densify(H))[np.ix_(cols, cols)]
    least = float(np.linalg.eigvalsh(H)[0])
    H = H + (max(0.0, -least) + 1e-6 * max(1.0, float(np.abs(H).max()))) * np.eye(len(H))
    g0 = np.array(g0).ravel()[rows]
    return QP(H=ca.sparsify(ca.DM(H)), g=np.array(grad).ravel()[cols],
              A=ca.DM(J)[rows.tolist(), cols.tolist()], lba=lbg[rows] - g0, uba=ubg[rows] - g0,
              lbx=lbw[cols] - w0[cols], ubx=ubw[cols] - w0[cols], nx=list(stages.nx),
              nu=list(stages.nu), ng=list(stages.ng))


def hpipm_layout(qp: QP) -> QP:
    """``qp`` with stage N's controls made states of stage N, each equal (a gap row of stage
    N-1) to a new control of stage N-1: the layout CasADi's HPIPM interface reads."""
    N, c = len(qp.nx) - 1, qp.nu[-1]
    if c == 0:
        return qp
    n, m = len(qp.g), qp.A.size1()
    last = n - c  # stage N's controls: the last c variables
    x_N = last - qp.nx[N]  # where stage N's state starts
    # columns: [.. stage N-1 .., copies, x_N, u_N]; the copies take the positions x_N..x_N+c
    order = np.concatenate([np.arange(x_N), np.arange(n, n + c), np.arange(x_N, n)])
    split = sum(qp.nx[k + 1] + qp.ng[k] for k in range(N - 1)) + qp.nx[N]  # after N-1's gaps
    row_order = np.concatenate([np.arange(split), np.arange(m, m + c), np.arange(split, m)])
    ties = ca.horzcat(ca.DM(c, last), ca.DM.eye(c), -ca.DM.eye(c))  # u_N - copy = 0
    A = ca.vertcat(ca.horzcat(qp.A, ca.DM(m, c)), ties)
    H = ca.diagcat(qp.H, ca.DM(c, c))
    zeros = np.zeros(c)
    return QP(H=H[order.tolist(), order.tolist()], g=np.concatenate([qp.g, zeros])[order],
              A=A[row_order.tolist(), order.tolist()],
              lba=np.concatenate([qp.lba, zeros])[row_order],
              uba=np.concatenate([qp.uba, zeros])[row_order],
              lbx=np.concatenate([qp.lbx, np.full(c, -np.inf)])[order],
              ubx=np.concatenate([qp.ubx, np.full(c, np.inf)])[order],
              nx=[*qp.nx[:-1], qp.nx[N] + c], nu=[*qp.nu[:-2], qp.nu[N - 1] + c, 0],
              ng=list(qp.ng))


def hpipm_options(qp: QP, bound: float = BOUND) -> dict:
    return {"N": len(qp.nx) - 1, "nx": qp.nx, "nu": qp.nu, "ng": qp.ng, "inf": bound,
            "error_on_fail": False}


def reference(qp: QP) -> np.ndarray:
    """The QP solved by IPOPT to 1e-12 (CasADi's ``nlpsol`` QP plugin)."""
    d, _, _ = qp.solve("nlpsol", {"nlpsol": "ipopt", "error_on_fail": False, "nlpsol_options": {
        "ipopt.tol": 1e-12, "ipopt.print_level": 0, "print_time": False}})
    return d


def ipopt_ms_per_iteration(case_path: Path, intervals: int) -> tuple[float, int]:
    """IPOPT's whole iteration on the same problem and grid (the default backend, on the
    collocation NLP), median of ``REPEATS``."""
    case = load_case(case_path, [f"transcription.intervals={intervals}"])
    built = Problem(case, ipopt={"max_iter": IPOPT_ITERATIONS})
    built.nlp.settle()
    times, iterations = [], 1
    for _ in range(REPEATS):
        plan = built.solve()
        iterations = max(plan.iterations, 1)
        times.append(plan.solve_time_s / iterations)
    return 1e3 * statistics.median(times), iterations


def measure(case_path: Path, intervals: int) -> dict:
    case = load_case(case_path, [f"transcription.intervals={intervals}", "solver.backend=fatrop"])
    qp = hpipm_layout(stage_qp(Problem(case)))
    d_ref = reference(qp)

    def error(d: np.ndarray) -> float:
        return float(np.linalg.norm(d - d_ref) / max(np.linalg.norm(d_ref), 1e-300))

    best = None  # HPIPM's modes, the fastest that solves (P1 on 100: only "balance" does)
    for mode in MODES:
        options = {**hpipm_options(qp), "hpipm": {"mode": mode}}
        times, d, stats = [], None, {}
        for _ in range(REPEATS):
            d, stats, seconds = qp.solve("hpipm", options)
            times.append(seconds)
        run = {"mode": mode, "ms": 1e3 * statistics.median(times), "d": d,
               "status": int(stats.get("return_status", -1)),
               "iterations": int(stats.get("iter_count", 0))}
        if best is None or (run["status"] == 0, -run["ms"]) > (best["status"] == 0, -best["ms"]):
            best = run
    stalled, _, _ = qp.solve("hpipm", {**hpipm_options(qp, 1e8), "hpipm": {"mode": best["mode"]}})
    ipopt_ms, ipopt_iterations = ipopt_ms_per_iteration(case_path, intervals)
    return {"intervals": intervals, "variables": len(qp.g), "rows": int(qp.A.size1()),
            "hpipm_mode": best["mode"], "hpipm_status": best["status"],
            "hpipm_iterations": best["iterations"], "qp_ms": best["ms"],
            "ms_per_hpipm_iteration": best["ms"] / max(best["iterations"], 1),
            "error": error(best["d"]), "error_default_bound": error(stalled),
            "ipopt_ms_per_iteration": ipopt_ms, "ipopt_iterations": ipopt_iterations}


def run(out_dir: str | Path = "results", root: Path | None = None,
        grids=GRIDS) -> Path:
    root = Path(root or Path.cwd())
    results = {"machine": machine(), "bound": BOUND, "problems": {}}
    for label, case in CASES.items():
        results["problems"][label] = {"case": case, "grids": []}
        for N in grids:
            print(f"HPIPM's QP: {label} on {N} intervals ...", flush=True)
            results["problems"][label]["grids"].append(measure(root / case, N))
    out = Path(out_dir)
    write_text(out / "hpipm.json", dumps(results, indent=1) + "\n")
    report = write_text(out / "HPIPM.md", markdown(results))
    print(f"wrote {report}")
    return report


def markdown(results: dict) -> str:
    m = results["machine"]
    lines = ["# HPIPM's QP against IPOPT's iteration", "",
             f"{m['date']}, {m['cores']} cores, casadi {m['casadi']}. `planner bench hpipm` "
             "(`planner/bench/hpipm.py` says what is measured and why).", "",
             "One QP of the stage form at the warm start (an SQP's first), solved by HPIPM "
             f"(infinite bounds as {results['bound']:.0e}; the faster of its modes "
             f"{' and '.join(MODES)} that solves; median of {REPEATS}), against "
             "IPOPT's whole iteration on the same problem and grid (the default backend, on the "
             f"collocation NLP; the wall time of its call over its first "
             f"{IPOPT_ITERATIONS} iterations, set-up included as the QP's is; median of "
             f"{REPEATS}). **error**: HPIPM's step against IPOPT's solution of the same QP to "
             "1e-12 (relative); **error at 1e8**: the same with CasADi's default bound.", "",
             "| problem | N | QP variables | QP rows | HPIPM mode | status | HPIPM iterations | "
             "QP [ms] | per HPIPM iteration [ms] | IPOPT per iteration [ms] | "
             "QP / IPOPT iteration | error | error at 1e8 |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, p in results["problems"].items():
        for g in p["grids"]:
            lines.append(
                f"| {label} | {g['intervals']} | {g['variables']} | {g['rows']} | "
                f"{g['hpipm_mode']} | {STATUS.get(g['hpipm_status'], g['hpipm_status'])} | "
                f"{g['hpipm_iterations']} | {g['qp_ms']:.1f} | "
                f"{g['ms_per_hpipm_iteration']:.2f} | {g['ipopt_ms_per_iteration']:.1f} | "
                f"x{g['qp_ms'] / g['ipopt_ms_per_iteration']:.1f} | {g['error']:.0e} | "
                f"{g['error_default_bound']:.0e} |")
    grids = [g for p in results["problems"].values() for g in p["grids"]]
    ratios = [g["qp_ms"] / g["ipopt_ms_per_iteration"] for g in grids if g["hpipm_status"] == 0]
    unsolved = len(grids) - len(ratios)
    if ratios:
        verdict = ("every QP costs more than IPOPT's whole iteration on its problem, so an SQP "
                   "around HPIPM is not faster per iteration at any of these grids"
                   if min(ratios) > 1 else
                   "some QP costs less than IPOPT's iteration: an SQP backend may pay there")
        lines += ["", f"- QP / IPOPT iteration, the solved QPs: x{min(ratios):.1f} .. "
                  f"x{max(ratios):.1f}: {verdict}."]
    if unsolved:
        lines.append(f"- {unsolved} of {len(grids)} QPs unsolved in every mode (their time is "
                     "no QP's cost).")
    lines.append("")
    return "\n".join(lines)
