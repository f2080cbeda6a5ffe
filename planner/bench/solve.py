"""``planner bench solve``: solve times, iterations and status over the problem library.

- **first solve**: a fresh Python process with an empty compile cache, from the case file to the
  verified plan (imports, model, symbolic functions, any compile, warm start, IPOPT, replay);
  wall time measured outside the process.
- **repeat solve**: the same built NLP in one process, a fresh warm start each time (never the
  previous solution): median of ``repeats`` of (warm start + IPOPT); IPOPT alone and the replay
  are reported too. The warm start is computed from scratch in every repeat, the reactionless
  path included; a background compile of the derivatives is waited for first (all repeats on
  compiled code).
- **warm starts**: iterations of each warm start (reactionless, linear, none) per case.
- **grid sweep**: the reference planar case over 25 ... 400 intervals: time per iteration.
- **per-iteration cost**: P1, P2, P3 (Hermite-Simpson) and a real arm on a 6-DOF base, 25 ...
  800 intervals, their first ``PROFILE_ITERATIONS`` IPOPT iterations split by IPOPT's own timing
  statistics (KKT factorization, back-solves, derivative callbacks, the rest).

Writes ``results/BENCHMARKS.md`` and the raw numbers to ``results/bench-solve.json``; and
``results/COMPARISON.md``: ``planner compare`` on every case (figures in ``results/figures/``).
"""

from __future__ import annotations

import itertools
import statistics
from pathlib import Path

import numpy as np

from planner.bench.common import Uncached, fresh_process, ipopt_timing, machine
from planner.case import case_files, load_case
from planner.errors import InputError
from planner.interrupts import temporary_directory, write_text
from planner.jsonio import dumps
from planner.ocp.backends import BACKENDS
from planner.ocp.nlp import conserved_components
from planner.ocp.pipeline import Problem, solve

WARM_STARTS = ("reactionless", "linear", "none")
SWEEP = (25, 50, 100, 200, 400)
SWEEP_CASE = "problems/free_floating/planar_3r.yaml"

_FIRST_SOLVE = """
import json, sys, time
start = time.perf_counter()
import planner
from planner.interrupts import phase_seconds, run
from planner.ocp import pipeline
imported = time.perf_counter() - start
plan = run(lambda: pipeline.solve(sys.argv[1], quiet=True), "the first solve")
print(json.dumps({"inside_s": time.perf_counter() - start, "status": plan.status,
                  "import_s": imported, "phases": phase_seconds(),
                  "iterations": plan.iterations, "build_s": plan.build_time_s,
                  "ipopt_s": plan.solve_time_s, "replay_s": plan.replay_time_s,
                  "intervals": plan.transcription.intervals,
                  "refinements": plan.refinement.get("refinements", 0),
                  "compiled": bool(plan.solver_stats.get("compiled", False))}))
"""


def first_solve(case: Path) -> dict:
    """A fresh process, empty compile cache: wall time from process start to verified plan."""
    wall, result, error = fresh_process(["-c", _FIRST_SOLVE, str(case)], timeout=3600)
    if result is None:
        return {"wall_s": wall, "error": [error]}
    return {"wall_s": wall, **result}


def repeat_solves(case_path: Path, kinds=WARM_STARTS, repeats: int = 5,
                  mesh=None) -> dict:
    """Per warm start: median (warm start + IPOPT) over ``repeats`` solves of one built problem
    on ``mesh`` (the verified one; None: the case's first grid); the replay of each solve is
    timed apart."""
    built = Problem(load_case(case_path), mesh=mesh, cache=Uncached())
    built.nlp.settle()  # every repeat on the same (compiled) code
    nlp = built.nlp
    out = {"intervals": nlp.transcription.intervals, "method": nlp.transcription.name,
           "build_s": nlp.build_time, "compiled": nlp.compiled, "warm_starts": {}}
    for kind in kinds:
        plans = [built.solve(warm_start=kind) for _ in range(repeats)]
        warm = [plan.warm_start["time_s"] for plan in plans]
        ipopt = [plan.solve_time_s for plan in plans]
        plan = plans[-1]
        stats = plan.solver_stats
        out["warm_starts"][kind] = {
            "repeat_s": statistics.median([w + i for w, i in zip(warm, ipopt, strict=True)]),
            "ipopt_s": statistics.median(ipopt),
            "warm_start_first_s": warm[0], "warm_start_s": statistics.median(warm),
            "iterations": plan.iterations, "status": plan.status,
            "ms_per_iteration": 1e3 * statistics.median(ipopt) / max(plan.iterations, 1),
            "replay_s": plan.replay_time_s, "objective": plan.objective["total"],
            "replay_deviation": plan.metrics["replay_deviation"],
            "t_wall_hess_s": stats.get("t_wall_nlp_hess_l"),
            "t_wall_jac_s": stats.get("t_wall_nlp_jac_g"),
            "t_wall_g_s": stats.get("t_wall_nlp_g"), "ipopt_last_s": plan.solve_time_s,
            "t_wall_f_s": (stats.get("t_wall_nlp_f") or 0.0) + (stats.get("t_wall_nlp_grad_f")
                                                                  or 0.0),
            "reactionless_reached": plan.warm_start.get("reached")}
    return out


def zigzags(acc) -> np.ndarray:
    """Per joint, interior knots where the knot accelerations turn back and forth at the grid
    scale (consecutive changes of opposite signs, each above 5% of the peak |q''|)."""
    change = np.diff(acc, axis=0)
    big = np.abs(change) > 0.05 * np.abs(acc).max(axis=0)
    return ((change[1:] * change[:-1] < 0) & big[1:] & big[:-1]).sum(axis=0)


def gate_report(case_path: Path) -> tuple[dict, object]:
    """The case as ``planner solve`` plans it (intervals auto): the grid it ends on, every check
    of the gate, the worst limit margins; its accelerations against a mesh 4x finer (each
    interval in four) and without the jerk term on the same mesh."""
    plan = solve(load_case(case_path), quiet=True)
    mesh = plan.transcription.mesh
    out = {"status": plan.status, "requested": plan.refinement.get("requested"),
           "intervals": plan.transcription.intervals,
           "refinements": plan.refinement.get("refinements", 0),
           "attempts": plan.attempts,
           "checks": {k: c.as_dict() for k, c in plan.verification.items()},
           "zigzags": int(zigzags(plan.knots("qdd")).max())}
    finer = np.concatenate([[0.0], *[np.linspace(a, b, 5)[1:] for a, b in
                                      itertools.pairwise(mesh)]])
    fine = Problem(load_case(case_path), mesh=finer).solve(warm_start=plan)
    peak = np.abs(fine.knots("qdd")).max(axis=0)
    difference = np.abs(plan.knots("qdd") - fine.knots("qdd")[::4]).max(axis=0)
    out["finer"] = {"intervals": fine.transcription.intervals, "status": fine.status,
                    "acceleration_difference": float(np.max(difference / np.maximum(peak,
                                                                                     1e-300)))}
    if "jerk" in plan.objective:
        case = load_case(case_path)
        case.objective.jerk = 0.0
        plain = Problem(case, mesh=mesh).solve(warm_start=plan)
        own = {k: v for k, v in plan.objective.items() if k not in ("total", "jerk")}
        plain_own = {k: v for k, v in plain.objective.items() if k != "total"}
        out["jerk"] = {"weight": plan.problem.weights.jerk, "term": plan.objective["jerk"],
                       "own": sum(own.values()), "without": sum(plain_own.values()),
                       "zigzags_without": int(zigzags(plain.knots("qdd")).max())}
    return out, plan


def grid_sweep(case_path: Path, intervals=SWEEP) -> list[dict]:
    rows = []
    for N in intervals:
        case = load_case(case_path)
        case.transcription.intervals = N
        plan = solve(case, quiet=True)
        rows.append({"intervals": N, "iterations": plan.iterations, "ipopt_s": plan.solve_time_s,
                     "build_s": plan.build_time_s,
                     "ms_per_iteration": 1e3 * plan.solve_time_s / max(plan.iterations, 1),
                     "status": plan.status,
                     "replay_deviation": plan.metrics["replay_deviation"],
                     "objective": plan.objective["total"]})
    return rows


PROFILE_CASES = {  # label -> (case, overrides): the stage sizes of the speed issue
    "P1": ("problems/benchmarks/p1_planar_3r.yaml", []),
    "P2": ("problems/benchmarks/p2_flexible_2r.yaml", []),
    "P3": ("problems/benchmarks/p3_spatial_7dof.yaml",
           ["transcription.method=hermite-simpson"]),
    "Panda": ("problems/real/panda_spacecraft.yaml", []),
}
PROFILE_GRIDS = (25, 50, 100, 200, 400, 800)
PROFILE_ITERATIONS = 10  # IPOPT iterations timed per grid (at most: P2 converges in fewer)


def iteration_profile(case_path: Path, overrides: list[str], intervals: int,
                      backend: str = "ipopt") -> dict:
    """One solve on ``intervals`` uniform intervals, the solver stopped after
    ``PROFILE_ITERATIONS``, its time per iteration split by its own timing statistics: the KKT
    factorization, the back-solves, the derivative callbacks, the rest. IPOPT: MUMPS's numeric
    factorization = the augmented system's solves less their back-solves and symbolic analysis.
    fatrop: its search direction (the Riccati factorization with its solves: one number)."""
    case = load_case(case_path, [*overrides, f"transcription.intervals={intervals}"])
    if backend == "fatrop":
        built = Problem(case, backend="fatrop", fatrop={"max_iter": PROFILE_ITERATIONS})
        built.nlp.settle()
        plan = built.solve()
        stats = plan.solver_stats
        iterations = max(int(stats.get("iter_count", plan.iterations) or 0), 1)
        timing = {k[len("fatrop_"):]: v for k, v in stats.items() if k.startswith("fatrop_")}
        total = timing.get("time_total", plan.solve_time_s)
        factorization = timing.get("compute_sd_time", 0.0)
        callbacks = sum(v for k, v in timing.items() if k.startswith("eval_")
                        and k.endswith("_time"))
        parts = (("total", total), ("factorization", factorization), ("back-solves", 0.0),
                 ("analysis", 0.0), ("callbacks", callbacks),
                 ("rest", max(total - factorization - callbacks, 0.0)))
    else:
        with temporary_directory() as tmp:
            log = Path(tmp) / "ipopt.txt"
            built = Problem(case, ipopt={"print_timing_statistics": "yes",
                                         "output_file": str(log), "file_print_level": 3,
                                         "max_iter": PROFILE_ITERATIONS})
            built.nlp.settle()
            plan = built.solve()
            timing = ipopt_timing(log.read_text())
        stats = plan.solver_stats
        iterations = max(int(stats.get("iter_count", plan.iterations) or 0), 1)
        solves = timing.get("StdAugSystemSolverMultiSolve", 0.0)
        back = timing.get("LinearSystemBackSolve", 0.0)
        analysis = timing.get("LinearSystemSymbolicFactorization", 0.0)
        callbacks = timing.get("Function Evaluations", 0.0)
        total = timing.get("OverallAlgorithm", plan.solve_time_s)
        parts = (("total", total), ("factorization", max(solves - back - analysis, 0.0)),
                 ("back-solves", back), ("analysis", analysis), ("callbacks", callbacks),
                 ("rest", max(total - solves - callbacks, 0.0)))
    return {"intervals": intervals, "iterations": iterations, "backend": backend,
            "variables": built.nlp.layout.size, "constraints": int(built.nlp.g.shape[0]),
            "compiled": built.nlp.compiled,
            "ms": {name: 1e3 * value / iterations for name, value in parts}}


def iteration_profiles(root: Path, grids=PROFILE_GRIDS) -> dict:
    out = {}
    for label, (case, overrides) in PROFILE_CASES.items():
        out[label] = {"case": case, "overrides": overrides, "grids": []}
        for backend, N in itertools.product(BACKENDS, grids):
            print(f"per-iteration cost: {label} on {N} intervals, {backend} ...", flush=True)
            out[label]["grids"].append(iteration_profile(root / case, overrides, N, backend))
    return out


VARIANTS = {  # name -> CollocationNLP keyword arguments
    "default": {},
    "velocity defects": {"conserve_momentum": False},  # no free-base momentum rows
    "monotone barrier": {"ipopt": {"mu_strategy": "monotone"}},
    "IPOPT's own start": {"ipopt": {"warm_start_init_point": "no"}},  # the guess pushed 1e-2 in
    "MUMPS's scaling": {"ipopt": {"mumps_permuting_scaling": 7, "mumps_scaling": 77}},
    "MUMPS's ordering": {"ipopt": {"mumps_pivot_order": 7}},  # its automatic choice, not QAMD
    "fatrop backend": {"backend": "fatrop"},  # the stage form, fatrop's Riccati
}


def ablation(case_path: Path) -> dict:
    """The case solved by the default NLP and by each variant that applies to it (the
    velocity-defect one only where the base conserves momentum): IPOPT iterations and time,
    status, replay deviation, objective; default warm start."""
    case = load_case(case_path)
    out = {"intervals": None, "variants": {}}
    for name, options in VARIANTS.items():
        try:
            built = Problem(case, **options)
        except InputError as error:  # the stage form refuses a free T
            out["variants"][name] = {"refused": error.message}
            continue
        built.nlp.settle()
        out["intervals"] = built.transcription.intervals
        if "conserve_momentum" in options and not conserved_components(built.problem):
            continue
        plan = built.solve()
        out["variants"][name] = {"iterations": plan.iterations, "ipopt_s": plan.solve_time_s,
                                 "status": plan.status, "objective": plan.objective["total"],
                                 "replay_deviation": plan.metrics["replay_deviation"]}
    return out


def library(root: Path) -> list[Path]:
    """The plannable cases of problems/ (macro-mini is analysis only)."""
    cases = []
    for path in case_files(root / "problems"):
        if path.parent.name == "benchmarks":  # the peers' reference problems: bench peers
            continue
        case = load_case(path)
        if case.task is not None and case.task.goal is not None and not case.model.secondary_joints:
            cases.append(path)
    return cases


def run(out_dir: str | Path = "results", quick: bool = False, root: Path | None = None) -> Path:
    root = Path(root or Path.cwd())
    cases = library(root)
    if quick:
        cases = [c for c in cases if c.stem in ("planar_3r", "flexible_2r",
                                                 "planar_3r_reactionless")]
    repeats = 1 if quick else 5
    results = {"machine": machine(), "cases": {}, "ablation": {}, "sweep": []}
    plans = {}
    for path in cases:
        rel = path.relative_to(root).as_posix()
        print(f"{rel}: first solve ...", flush=True)
        entry = {"first": first_solve(path)}
        print(f"{rel}: the gate ...", flush=True)
        entry["gate"], plan = gate_report(path)
        plans[path] = plan
        print(f"{rel}: repeat solves ...", flush=True)
        entry.update(repeat_solves(path, repeats=repeats, mesh=plan.transcription.mesh))
        results["cases"][rel] = entry
    print("ablations ...", flush=True)
    ablated = [root / "problems/benchmarks/p1_planar_3r.yaml", *cases]
    for path in ablated[:2] if quick else ablated:
        results["ablation"][path.relative_to(root).as_posix()] = ablation(path)
    print("grid sweep ...", flush=True)
    results["sweep"] = grid_sweep(root / SWEEP_CASE, SWEEP[:3] if quick else SWEEP)
    results["profiles"] = iteration_profiles(root, PROFILE_GRIDS[:2] if quick else PROFILE_GRIDS)
    out = Path(out_dir)
    write_text(out / "bench-solve.json", dumps(results, indent=1) + "\n")
    report = write_text(out / "BENCHMARKS.md", markdown(results, quick))
    print(f"wrote {report}")
    comparison_report(cases, root, out, plans)
    return report


def comparison_report(cases: list[Path], root: Path, out: Path,
                      plans: dict | None = None) -> Path:
    """results/COMPARISON.md: the compare table of every case, figures in results/figures/
    (``plans``: the cases' plans already made, by path)."""
    plans = plans or {}
    from planner.compare import compare, table, write
    from planner.io.plots import plot_comparison

    figures = out / "figures"
    sections, headline, notes = [], [], []
    for path in cases:
        rel = path.relative_to(root).as_posix()
        print(f"{rel}: compare ...", flush=True)
        comparison = compare(load_case(path), plan=plans.get(path))
        name = comparison.system.name
        write(comparison, out / "compare" / name, plots=False)
        figs = plot_comparison(comparison, figures / name)
        links = " ".join(f"[{k}](figures/{name}/{p.name})" for k, p in figs.items())
        sections.append(f"## {name}\n\n`{rel}`, T = {comparison.plan.duration:g} s. "
                        f"Figures: {links}\n\n{table(comparison, markdown=True)}\n")
        headline.append(_headline_row(name, comparison))
        law = comparison.motions["reactionless"]
        if law.objective is None:
            notes.append(f"- {name}, (a) n/a: the reactionless law {law.info['note']}")
    text = ["# Reactionless path vs optimized plan vs quintic baseline", "",
            "Generated by `planner bench solve` (each case: `planner compare CASE.yaml`). "
            "Every number is measured on the independent replay of the motion. (a) is the "
            "reactionless law (30); where it stalls, the arm rests where it stalled and goes "
            "straight to the goal in the rest of T, the time split so that the motion keeps "
            "the position, velocity and torque limits; n/a where no split keeps them.", "",
            "## Headline", "", *HEADLINE_HEADER, *headline, "", *notes,
            *([""] if notes else []), *sections]
    report = write_text(out / "COMPARISON.md", "\n".join(text) + "\n")
    print(f"wrote {report}")
    return report


def markdown(results: dict, quick: bool) -> str:
    m = results["machine"]
    lines = [
        "# Solve benchmarks",
        "",
        f"Generated by `planner bench solve{' --quick' if quick else ''}` on {m['date']}: "
        f"{m['cpu']}, {m['cores']} cores, Python {m['python']}, casadi {m['casadi']}, "
        f"pinocchio {m['pinocchio']}, planner {m['planner']}.",
        "",
        "**first** = a fresh process with an empty compile cache, from the case file to the "
        "verified plan, everything included (imports, symbolic functions, mesh refinements, "
        "a C compile where the case's `solver.compile` asks for it before the solve, marked "
        "(compile); `auto` compiles in the background, next section), warm start, IPOPT, "
        "replay). "
        "**repeat** = the same built NLP on the verified mesh (N) with a fresh default warm "
        "start (median; warm start + IPOPT; the warm start computed from scratch in every "
        "repeat, the reactionless path included; the derivatives compiled; the replay is "
        "listed apart). Iterations and status are IPOPT's and the replay's verdict.",
        "",
        "| case | N | first [s] | repeat [s] | IPOPT [s] | iterations | ms/iteration "
        "| replay [s] | status | replay deviation |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += _solve_rows(results)
    lines += _first_solve_section(results)
    lines += _gate_section(results)
    lines += _warm_start_section(results)
    lines += _ipopt_time_section(results)
    lines += _ablation_section(results)
    lines += _sweep_section(results)
    lines += _profile_section(results)
    lines += ["", _targets(results), ""]
    return "\n".join(lines)


def _solve_rows(results: dict) -> list[str]:
    lines = []
    for name, c in results["cases"].items():
        default = c["warm_starts"]["reactionless"]
        first = c["first"]
        compiled_first = first.get("phases", {}).get("compiling C code", 0.0) > 0.0 \
            if "phases" in first else first.get("compiled")
        first_cell = f"{first['wall_s']:.2f}" + (" (compile)" if compiled_first else "")
        if "error" in first:
            first_cell = f"error: {first['error']}"
        lines.append(
            f"| {name} | {c['intervals']} | {first_cell} | {default['repeat_s']:.2f} | "
            f"{default['ipopt_s']:.2f} | {default['iterations']} | "
            f"{default['ms_per_iteration']:.1f} | {default['replay_s']:.2f} | "
            f"{default['status']} | {default['replay_deviation']:.1e} |")
    return lines


FIRST_PHASES = (("system", "building the system"), ("NLP", "transcribing the NLP"),
                ("compile", "compiling C code"), ("warm start", "computing the warm start"),
                ("IPOPT", "solving with IPOPT"), ("replay", "replaying the plan"))


def _first_solve_section(results: dict) -> list[str]:
    """The first solve of each case by phase (summed over its grids), from the fresh
    process's own clock."""
    lines = ["", "## First solve by phase", "",
             "The **first** column above, split by phase inside the process (each summed over "
             "the grids the gate tried): imports; the system (URDF, base, partition); the NLP "
             "(symbolic functions, transcription, derivative assembly; a foreground C compile is "
             "listed apart and included); warm start; IPOPT; the replay and its checks; the "
             "rest (start-up, plans, refinement decisions). Where `solver.compile: auto` meets "
             "large uncached derivatives, the first solve runs them interpreted and, as it ends, "
             "starts their compile in the background for the next run (**background** = how "
             "long that compile ran on after the first solve ended). A refinement's solve "
             "starts from the last grid's motion and multipliers.", "",
             "| case | grids | import | " + " | ".join(n for n, _ in FIRST_PHASES)
             + " | rest | first [s] | background [s] |",
             "|---|---|---|" + "---|" * len(FIRST_PHASES) + "---|---|---|"]
    for name, c in results["cases"].items():
        first = c["first"]
        if "phases" not in first:
            continue
        phases = first["phases"]
        cells = [phases.get(label, 0.0) for _, label in FIRST_PHASES]
        inner = [v for (n, _), v in zip(FIRST_PHASES, cells, strict=True) if n != "compile"]
        rest = first["wall_s"] - first["import_s"] - sum(inner)
        background = first.get("background_compile_s")
        lines.append(f"| {name} | {first.get('refinements', 0) + 1} | {first['import_s']:.2f} | "
                     + " | ".join(f"{v:.2f}" for v in cells) + f" | {rest:.2f} | "
                     f"{first['wall_s']:.2f} | "
                     + ("-" if background is None else f"{background:.1f}") + " |")
    return lines


def _gate_section(results: dict) -> list[str]:
    lines = ["", "## The gate: grids, checks, limits, resolution", "",
             "`planner solve CASE` with no flags (`intervals: auto`): the grid it ends on and how "
             "it got there, the worst check of the replay gate (value over tolerance; below 1 "
             "passes), the worst limit margins on the fine replay (excess as a fraction of the "
             "limit: negative is a margin), grid-scale zig-zags of the knot accelerations (most "
             "in any joint), the largest difference of the knot accelerations from the same case "
             "on a mesh 4x finer (fraction of the peak |q''|), and the jerk term: its automatic "
             "weight, its share of J, the case's own objective with and without it (same mesh), "
             "and the zig-zags without it.", "",
             "| case | grid | worst check | limit margins (pos, vel, torque) | zig-zags | 4x finer "
             "| jerk weight | jerk term | own J | own J without jerk | zig-zags without |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, c in results["cases"].items():
        g = c.get("gate")
        if not g:
            continue
        checks = g["checks"]
        ratios = {k: v["value"] / v["tolerance"] for k, v in checks.items()
                  if not k.startswith("limit") and v["tolerance"] > 0}
        worst = max(ratios, key=ratios.get)
        margins = ", ".join(f"{checks[f'limit.{k}']['value']:+.3f}"
                            for k in ("position", "velocity", "torque"))
        grid = " -> ".join(str(a["intervals"]) for a in g["attempts"])
        jerk = g.get("jerk")
        cells = ["n/a"] * 5 if jerk is None else [
            f"{jerk['weight']:.2g}", f"{jerk['term'] / max(jerk['own'], 1e-300):.2%} of J",
            f"{jerk['own']:.6g}", f"{jerk['without']:.6g}", str(jerk["zigzags_without"])]
        lines.append(f"| {name} | {grid} ({g['status']}) | {worst} {ratios[worst]:.2f} | "
                     f"{margins} | {g['zigzags']} | "
                     f"{g['finer']['acceleration_difference']:.1%} | " + " | ".join(cells) + " |")
    return lines


def _warm_start_section(results: dict) -> list[str]:
    lines = ["", "## Warm starts (IPOPT iterations; status)", "",
              "| case | reactionless goal reached | reactionless | linear | none |",
              "|---|---|---|---|---|"]
    for name, c in results["cases"].items():
        w = c["warm_starts"]
        cells = [f"{w[k]['iterations']} ({w[k]['status']})" for k in WARM_STARTS]
        lines.append(f"| {name} | {w['reactionless'].get('reactionless_reached')} | "
                     + " | ".join(cells) + " |")
    return lines


def _ipopt_time_section(results: dict) -> list[str]:
    lines = ["", "## Where the IPOPT time goes (default warm start, last repeat)", "",
              "Function and derivative evaluations as IPOPT's callbacks timed them; the rest of "
              "IPOPT's wall time is its own work, almost all of it the sparse LDL^T "
              "factorizations and solves of the KKT system (MUMPS).", "",
              "| case | IPOPT [s] | objective + gradient [s] | constraints [s] | Jacobian [s] | "
              "Hessian [s] | IPOPT itself [s] | share of IPOPT itself |",
              "|---|---|---|---|---|---|---|---|"]
    for name, c in results["cases"].items():
        d = c["warm_starts"]["reactionless"]
        parts = [d.get(k) or 0.0 for k in ("t_wall_f_s", "t_wall_g_s", "t_wall_jac_s",
                                           "t_wall_hess_s")]
        total = d.get("ipopt_last_s", d["ipopt_s"])
        own = total - sum(parts)
        lines.append(f"| {name} | {total:.3f} | " + " | ".join(f"{v:.3f}" for v in parts)
                     + f" | {own:.3f} | {own / max(total, 1e-12):.0%} |")
    return lines


def _ablation_section(results: dict) -> list[str]:
    lines = ["", "## Ablations: what the defaults buy", "",
              "Each case solved by the default NLP and by variants of it, one change each "
              "(default warm start): **velocity defects** = without the free-base momentum rows "
              "(7) (the base velocity defects instead; free bases only); **monotone barrier** = "
              "IPOPT's `mu_strategy: monotone` instead of the default `adaptive`; **IPOPT's own "
              "start** = `warm_start_init_point: no` (IPOPT moves the warm start 1e-2 into its "
              "bounds instead of 1e-6); **MUMPS's scaling** = IPOPT's default "
              "`mumps_permuting_scaling: 7, mumps_scaling: 77` (the default turns MUMPS's own "
              "scaling of the KKT system off); **MUMPS's ordering** = `mumps_pivot_order: 7` "
              "(MUMPS's automatic choice of the fill-reducing ordering; the default is QAMD, 6); "
              "**fatrop backend** = `solver.backend: fatrop`: the "
              "stage form of the same NLP solved by fatrop (its solve time in the IPOPT "
              "column).", "",
              "| case | N | variant | iterations | IPOPT [s] | status | replay deviation | "
              "objective |", "|---|---|---|---|---|---|---|---|"]
    for name, c in results.get("ablation", {}).items():
        for variant, r in c["variants"].items():
            if "refused" in r:
                lines.append(f"| {name} | {c['intervals']} | {variant} | - | - | refused: "
                             f"{r['refused']} | - | - |")
                continue
            lines.append(f"| {name} | {c['intervals']} | {variant} | {r['iterations']} | "
                         f"{r['ipopt_s']:.2f} | {r['status']} | {r['replay_deviation']:.1e} | "
                         f"{r['objective']:.8g} |")
    return lines


def _sweep_section(results: dict) -> list[str]:
    lines = ["", f"## Grid sweep: {SWEEP_CASE}", "",
              "| intervals | iterations | IPOPT [s] | ms/iteration | build [s] | status "
              "| replay deviation | objective |", "|---|---|---|---|---|---|---|---|"]
    for r in results["sweep"]:
        lines.append(f"| {r['intervals']} | {r['iterations']} | {r['ipopt_s']:.2f} | "
                     f"{r['ms_per_iteration']:.1f} | {r['build_s']:.2f} | {r['status']} | "
                     f"{r['replay_deviation']:.1e} | {r['objective']:.5g} |")
    return lines


# "linear in N": the cost per interval never rises above this times its least on the smaller
# grids (a fixed cost per iteration makes it fall with N, a superlinear factorization rise)
LINEAR_RISE = 1.5


def _profile_section(results: dict) -> list[str]:
    profiles = results.get("profiles")
    if not profiles:
        return []
    lines = ["", "## Per-iteration cost, per backend", "",
             f"Each problem on uniform grids, the solver stopped after {PROFILE_ITERATIONS} "
             "iterations (P2 converges in fewer), milliseconds per iteration from the solver's "
             "own timing statistics. IPOPT + MUMPS: **factorization** = MUMPS's numeric LDL^T "
             "of the KKT system (the augmented system's solves less their back-solves and "
             "symbolic analysis), **back-solves**, **analysis** (MUMPS's ordering and symbolic "
             "factorization, once per solve, spread over its iterations). fatrop (the stage "
             "form): **factorization** = its search direction, the Riccati recursion with its "
             "solves (fatrop reports them as one; back-solves and analysis 0). Both: "
             "**callbacks** = objective, constraints, Jacobian and Hessian evaluations, "
             "**rest** = the solver's own vector work. **per interval** = total / N (flat = "
             "linear in N).", "",
             "| problem | backend | N | variables | constraints | iterations | total [ms] | "
             "factorization | back-solves | analysis | callbacks | rest | per interval [ms] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, p in profiles.items():
        for g in p["grids"]:
            ms = g["ms"]
            lines.append(f"| {label} | {g.get('backend', 'ipopt')} | {g['intervals']} | "
                         f"{g['variables']} | "
                         f"{g['constraints']} | {g['iterations']} | {ms['total']:.1f} | "
                         f"{ms['factorization']:.1f} | {ms['back-solves']:.1f} | "
                         f"{ms['analysis']:.1f} | {ms['callbacks']:.1f} | {ms['rest']:.1f} | "
                         f"{ms['total'] / g['intervals']:.2f} |")
    lines.append("")
    for label, p in profiles.items():
        for backend in BACKENDS:
            grids = [g for g in p["grids"] if g.get("backend", "ipopt") == backend]
            if len(grids) >= 2:
                a, b = grids[0], grids[-1]
                growth = b["ms"]["total"] / a["ms"]["total"]
                sets = "".join(f" --set {o}" for o in p["overrides"])
                per = [g["ms"]["total"] / g["intervals"] for g in grids]
                rise = max(c / min(per[:i + 1]) for i, c in enumerate(per))
                verdict = "met" if rise <= LINEAR_RISE else "**missed**"
                lines.append(f"- {label} (`{p['case']}`{sets}), {backend}: x{growth:.1f} per "
                             f"iteration for x{b['intervals'] / a['intervals']:.0f} intervals "
                             f"({a['intervals']} -> {b['intervals']}); per interval "
                             f"{min(per):.2f} .. {max(per):.2f} ms, rising at most x{rise:.2f} "
                             f"as N grows (linear in N: at most x{LINEAR_RISE}): {verdict}.")
    return lines


REAL_ARMS_ON_SPATIAL_BASES = ("problems/real/panda_spacecraft.yaml",
                              "problems/real/kinova_free_floating.yaml")


def _targets(results: dict) -> str:
    cases = results["cases"]
    out = ["## Targets (issue: planner)", ""]
    p1 = cases.get("problems/free_floating/planar_3r.yaml")
    if p1:
        d = p1["warm_starts"]["reactionless"]
        out.append(f"- planar free-floating 3R, T = 5 s, {p1['intervals']} intervals: first "
                   f"solve {p1['first']['wall_s']:.2f} s (target < 1.5 s), repeat "
                   f"{d['repeat_s']:.2f} s (target < 0.5 s), {d['status']}.")
    sp = cases.get("problems/free_floating/spatial_7dof.yaml")
    if sp:
        d = sp["warm_starts"]["reactionless"]
        out.append(f"- spatial 7-DOF on a 6-DOF free base, {sp['intervals']} intervals: repeat "
                   f"{d['repeat_s']:.2f} s, first {sp['first']['wall_s']:.2f} s, its "
                   "per-point derivatives interpreted, compiled in the background once it ends "
                   "(target < 5 s).")
    for name in REAL_ARMS_ON_SPATIAL_BASES:
        c = cases.get(name)
        if c:
            first = c["first"]["wall_s"]
            out.append(f"- {name} (a real arm on a 6-DOF base), the default grid and the full "
                       f"gate: first solve {first:.2f} s on {c['first'].get('refinements', 0) + 1}"
                       f" grid(s) (target < 3 s: {'met' if first < 3.0 else 'missed'}).")
    for name, c in cases.items():
        w = c["warm_starts"]
        if w["reactionless"].get("reactionless_reached"):
            ratio = w["linear"]["iterations"] / max(w["reactionless"]["iterations"], 1)
            out.append(f"- reactionlessly reachable goal {name}: reactionless "
                       f"{w['reactionless']['iterations']} vs linear "
                       f"{w['linear']['iterations']} iterations ({ratio:.1f}x; target >= 2x).")
    sweep = results["sweep"]
    if len(sweep) >= 2:
        a, b = sweep[0], sweep[-1]
        growth = b["ms_per_iteration"] / a["ms_per_iteration"]
        out.append(f"- time per iteration from {a['intervals']} to {b['intervals']} intervals: "
                   f"x{growth:.1f} for x{b['intervals'] / a['intervals']:.0f} intervals "
                   "(target: about linear).")
    return "\n".join(out)


HEADLINE_HEADER = [
    "| case | objective | J (a) reactionless | J (b) optimized | J (c) baseline | "
    "(b) status |", "|---|---|---|---|---|---|"]


def _headline_row(name: str, comparison) -> str:
    """The case's own objective, evaluated on each of the three replayed motions."""
    weights = comparison.plan.case.objective.weights()
    label = " + ".join(weights)
    cells = [(comparison.motions[m].objective or {}).get("total")
             for m in ("reactionless", "optimized", "baseline")]  # None: n/a (see the notes)
    text = ["n/a" if c is None else f"{c:.3e}" for c in cells]
    return (f"| {name} | {label} | {text[0]} | {text[1]} | {text[2]} | "
            f"{comparison.plan.status} |")
