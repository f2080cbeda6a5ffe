"""The ``planner`` command line.

Exit codes: 0 success, 2 bad input (one line naming the file and the field), 3 a solve that did
not produce a verified plan, 1 a bug (with its traceback).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from planner import __version__
from planner.errors import EXIT_BAD_INPUT, EXIT_OK, InputError, PlannerError

# options that take a comma-separated list which may start with a minus sign
VECTOR_OPTIONS = ("--q", "--p", "--qd", "--pd", "--qdd", "--xi", "--gain")


def _join_vector_options(argv: list[str]) -> list[str]:
    """Accept ``--q -0.5,1`` as well as ``--q=-0.5,1`` (argparse alone rejects the first)."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] in VECTOR_OPTIONS and i + 1 < len(argv):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors as one line and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def parse_coordinates(text: str | None, names: list[str], option: str,
                      default: np.ndarray) -> np.ndarray:
    """``v1,v2,...`` in coordinate order, or ``name=value,...`` (others keep their default)."""
    values = np.array(default, dtype=float, copy=True)
    if text is None:
        return values
    items = [item.strip() for item in text.split(",") if item.strip()]
    if items and all("=" in item for item in items):
        for item in items:
            name, _, value = item.partition("=")
            if name.strip() not in names:
                raise InputError(f"unknown coordinate '{name.strip()}' "
                                 f"(known: {', '.join(names) or 'none'})", field=option)
            values[names.index(name.strip())] = _number(value, option)
        return values
    if len(items) != len(names):
        raise InputError(f"expected {len(names)} values ({', '.join(names) or 'none'}), "
                         f"got {len(items)}", field=option)
    return np.array([_number(item, option) for item in items], dtype=float)


def _number(text: str, option: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise InputError(f"'{text}' is not a number", field=option) from None


def _cmd_validate(args) -> int:
    from planner.case import load_case
    from planner.problem import build_problem
    from planner.system import build_system

    for path in args.cases:
        case = load_case(path)
        system = build_system(case)
        plannable = case.task is not None and case.task.goal is not None
        if plannable:  # the plan's part of the case, resolved as solve would
            build_problem(case, system)
        print(f"{path}: ok ({system.name}: {system.m} passive, {system.n} active coordinates"
              + ("" if plannable else "; no task.goal: analysis only") + ")")
    return EXIT_OK


def _cmd_analyze(args) -> int:
    from planner.analysis import Analysis, State, render_text
    from planner.case import load_case
    from planner.jsonio import dumps
    from planner.system import build_system

    case = load_case(args.case)
    system = build_system(case)
    q0 = case.default_active_start(system)
    state = State(
        p=parse_coordinates(args.p, system.passive, "--p", np.zeros(system.m)),
        q=parse_coordinates(args.q, system.active, "--q", q0),
        pd=parse_coordinates(args.pd, system.passive, "--pd", np.zeros(system.m)),
        qd=parse_coordinates(args.qd, system.active, "--qd", np.zeros(system.n)),
        qdd=parse_coordinates(args.qdd, system.active, "--qdd", np.zeros(system.n)),
    )
    analysis = Analysis(system, state)
    print(dumps(analysis.as_dict()) if args.json else render_text(analysis))
    return EXIT_OK


def apply_overrides(data: dict, assignments: list[str], file: str) -> dict:
    """``--set key.path=value`` (value parsed as YAML) applied to a case's data."""
    import yaml

    from planner.case import parse_yaml

    for assignment in assignments or []:
        key, sep, text = assignment.partition("=")
        if not sep or not key.strip():
            raise InputError(f"'{assignment}' is not key.path=value", field="--set")
        try:
            value = parse_yaml(text)
        except yaml.YAMLError:
            value = text
        node = data
        parts = key.strip().split(".")
        for part in parts[:-1]:
            child = node.get(part)
            if child is None or not isinstance(child, dict):
                child = {} if child is None else child
                if not isinstance(child, dict):
                    raise InputError(f"'{part}' is not a section", file=file,
                                     field=f"--set {key}")
                node[part] = child
            node = child
        node[parts[-1]] = value
    return data


def _load_case_with_overrides(path: str, assignments: list[str]):
    from pathlib import Path

    from planner.case import case_from_dict, load_case, parse_yaml

    if not assignments:
        return load_case(path)
    case = load_case(path)  # the file itself must be valid YAML and a valid case
    data = parse_yaml(Path(path).read_text())
    return case_from_dict(apply_overrides(data, assignments, path), source=case.source)


def _summary(plan, paths) -> str:
    m = plan.metrics
    lines = [
        f"{plan.system.name}: {plan.status} (IPOPT: {plan.ipopt_status}, "
        f"{plan.iterations} iterations) with {plan.transcription.name}, "
        f"{plan.transcription.intervals} intervals, T = {plan.duration:g} s",
        f"  time: build {plan.build_time_s:.2f} s, solve {plan.solve_time_s:.2f} s, "
        f"warm start ({plan.warm_start.get('kind')}) {plan.warm_start.get('time_s', 0):.2f} s, "
        f"replay {plan.replay_time_s:.2f} s",
        "  objective: " + ", ".join(f"{k} = {v:.6g}" for k, v in plan.objective.items()),
        f"  replay: deviation {m.get('replay_deviation', float('nan')):.2e} "
        f"(tolerance {plan.problem.case.solver.replay_tolerance:g}), residual vibration "
        f"energy {m.get('residual_vibration_energy', 0):.3e} J, peak reaction force "
        f"{m.get('max_reaction_force', 0):.4g} N, peak torque {m.get('peak_torque', 0):.4g}",
    ]
    if m.get("base_attitude_change") is not None:
        lines.append(f"  base attitude change {m['base_attitude_change']:.3e} rad "
                     f"(peak {m['peak_base_attitude_change']:.3e})")
    if len(plan.attempts) > 1:
        lines.append("  refinement: " + ", ".join(
            f"N={a['intervals']}: {a['status']} ({a['replay_deviation']:.1e})"
            for a in plan.attempts))
    lines.append(f"  wrote {paths['solution'].parent}/")
    return "\n".join(lines)


def _cmd_solve(args) -> int:
    from pathlib import Path

    from planner.errors import EXIT_UNVERIFIED
    from planner.plots import plot_plan
    from planner.results import write_solution
    from planner.solver import solve

    case = _load_case_with_overrides(args.case, args.set)
    if args.dt is not None and args.dt <= 0:
        raise InputError("must be positive", field="--dt")
    if args.extra < 0:
        raise InputError("must be >= 0", field="--extra")
    plan = solve(case, refine=args.refine, quiet=args.quiet, extra=args.extra)
    out = Path(args.out) if args.out else Path("results") / case.name
    paths = write_solution(plan, out, dt=args.dt)
    if not args.no_plots:
        plot_plan(plan, out)
    print(_summary(plan, paths))
    return EXIT_OK if plan.verified else EXIT_UNVERIFIED


def _cmd_simulate(args) -> int:
    from pathlib import Path

    from planner.errors import EXIT_UNVERIFIED
    from planner.jsonio import dumps
    from planner.results import read_solution
    from planner.solver import plan_from_solution, verify

    if args.extra < 0:
        raise InputError("must be >= 0", field="--extra")
    path = Path(args.solution)
    plan = plan_from_solution(read_solution(path), path)
    if args.controller:
        return _control(args, plan, path)
    planned_status = plan.status
    verify(plan, extra=args.extra)
    replay = plan.replay
    report = {"solution": str(path), "planned_status": planned_status,
              "replay_status": "consistent" if replay.deviation <=
              plan.problem.case.solver.replay_tolerance else "contradicts the plan",
              "metrics": plan.metrics, "extra_s": args.extra,
              "residual_vibration": {"energy_at_stop": replay.residual_energy,
                                     "amplitude_after_stop": replay.residual_amplitude,
                                     "p_equilibrium": replay.p_equilibrium,
                                     "hold": replay.hold}}
    system = plan.system
    lines = [f"{system.name}: replay of {path} ({planned_status}), extra {args.extra:g} s",
             f"  passive deviation from the plan: {replay.deviation:.3e} "
             f"({report['replay_status']})",
             f"  residual vibration: energy {replay.residual_energy:.3e} J at the stop"]
    if replay.residual_amplitude is not None and replay.residual_amplitude.size:
        lines.append("  amplitude while held still: " + ", ".join(
            f"{n} {a:.3e}" for n, a in zip(system.passive, replay.residual_amplitude,
                                          strict=True)))
    if args.torque_driven:
        from planner.simulate import torque_replay

        tr = plan.trajectory
        t_eval = tr.t
        times = plan.transcription.point_times(plan.duration)
        order = np.argsort(times)
        result = torque_replay(system, times[order], plan.tau[order],
                               system.full_configuration(tr.pos[0, :system.m],
                                                         tr.pos[0, system.m:]),
                               system.full_configuration(tr.vel[0, :system.m],
                                                         tr.vel[0, system.m:]), t_eval)
        dq = float(np.abs(result["q"] - plan.knots("q")).max())
        dp = float(np.abs(result["p"] - plan.knots("p")).max()) if system.m else 0.0
        report["torque_driven"] = {"active_deviation": dq, "passive_deviation": dp, **result}
        lines.append(f"  torque-driven replay (open loop, pin.aba): active deviation {dq:.3e}, "
                     f"passive deviation {dp:.3e}")
    out = Path(args.out) if args.out else path.parent
    out.mkdir(parents=True, exist_ok=True)
    (out / "simulation.json").write_text(dumps(report) + "\n")
    if not args.no_plots:
        from planner.plots import plot_passive_energy, plot_replay

        plot_replay(plan, out / "simulate_replay.png")  # beside solve's own figures
        if system.m:
            plot_passive_energy(plan, out / "simulate_passive_energy.png")
    lines.append(f"  wrote {out / 'simulation.json'}")
    print("\n".join(lines))
    return EXIT_OK if report["replay_status"] == "consistent" else EXIT_UNVERIFIED


def _cmd_compare(args) -> int:
    from pathlib import Path

    from planner.compare import compare, table, write

    case = _load_case_with_overrides(args.case, args.set)
    if args.extra < 0:
        raise InputError("must be >= 0", field="--extra")
    comparison = compare(case, quiet=args.quiet, extra=args.extra)
    out = Path(args.out) if args.out else Path("results") / case.name
    paths = write(comparison, out, plots=not args.no_plots)
    if args.animate:
        from planner.animate import animate_comparison

        paths["animation"] = animate_comparison(comparison, out / "comparison.gif")
    print(f"{comparison.system.name}: three motions over T = {comparison.plan.duration:g} s, "
          "each replayed")
    print(table(comparison))
    print(f"wrote {paths['json']}, {paths['markdown'].name}"
          + (", figures" if not args.no_plots else "")
          + (f", {paths['animation'].name}" if "animation" in paths else ""))
    if not comparison.plan.verified:
        from planner.errors import EXIT_UNVERIFIED

        print(f"the optimized plan is {comparison.plan.status}: not a verified plan",
              file=sys.stderr)
        return EXIT_UNVERIFIED
    return EXIT_OK


def _cmd_animate(args) -> int:
    from pathlib import Path

    from planner.animate import animate_plan
    from planner.results import read_solution
    from planner.solver import plan_from_solution

    path = Path(args.solution)
    plan = plan_from_solution(read_solution(path), path)
    out = Path(args.out) if args.out else path.parent / "animation.gif"
    if args.fps <= 0:
        raise InputError("must be positive", field="--fps")
    animate_plan(plan, out, fps=args.fps)
    print(f"wrote {out}")
    return EXIT_OK


def parse_gain(text: str, m: int):
    """--gain: a scalar, m comma-separated values (diagonal) or m rows separated by ';'."""
    try:
        rows = [[float(v) for v in row.split(",")] for row in text.split(";")]
    except ValueError:
        raise InputError(f"'{text}' is not a number, a list or a matrix", field="--gain") \
            from None
    G = np.array(rows)
    if G.size == 1:
        return float(G[0, 0])
    if G.shape == (1, m):
        return np.diag(G[0])
    if G.shape == (m, m):
        return G
    raise InputError(f"needs a scalar, {m} values or a {m} x {m} matrix", field="--gain")


def _control(args, plan, path) -> int:
    from pathlib import Path

    from planner.control import simulate_control
    from planner.jsonio import dumps
    from planner.solver import verify

    system = plan.system
    if system.m == 0:
        raise InputError("the system has no passive coordinates to damp", field="--controller")
    gain = parse_gain(args.gain, system.m)
    xi = parse_coordinates(args.xi, system.active, "--xi", np.zeros(system.n))
    problem = plan.problem
    if args.controller_from == "start":
        x0 = system.full_configuration(problem.p_start, problem.q_start)
        v0 = system.full_configuration(problem.pd_start, np.zeros(system.n))
        from planner.problem import static_equilibrium

        p_eq = static_equilibrium(system, problem.q_start) if problem.has_potential else None
    else:
        replay = verify(plan, extra=0.0).replay
        x0 = system.full_configuration(replay.p[-1], plan.knots("q")[-1])
        v0 = system.full_configuration(replay.pd[-1], np.zeros(system.n))
        p_eq = replay.p_equilibrium
    if args.extra <= 0:
        raise InputError("must be > 0 with --controller (the controller runs that long)",
                         field="--extra")
    duration = args.extra
    common = dict(p_eq=p_eq, torque_limit=problem.torque_limit,
                  velocity_gain=args.velocity_gain)
    runs = {"held still": simulate_control(system, x0, v0, duration, hold=True, **common),
            "rns-damping": simulate_control(system, x0, v0, duration, gain=gain, **common)}
    if np.any(xi):
        runs["rns-damping + xi"] = simulate_control(system, x0, v0, duration, gain=gain, xi=xi,
                                                    **common)
    report = {"solution": str(path), "controller": "rns-damping", "from": args.controller_from,
              "gain": gain, "xi": xi, "duration_s": duration, "runs": {}}
    lines = [f"{system.name}: vibration suppression (32) from the {args.controller_from} "
             f"of the plan, {duration:g} s, gain {args.gain}"]
    for name, run in runs.items():
        report["runs"][name] = {"decay_rate_per_s": run.decay_rate(),
                                "energy_start": run.energy[0], "energy_end": run.energy[-1],
                                "peak_torque": run.peak_torque,
                                "torque_saturated_fraction": run.saturated,
                                "null_space_coupling_max": float(run.coupling_null.max()),
                                "t": run.t, "energy": run.energy, "p": run.p, "q": run.q}
        lines.append(f"  {name:17s} energy {run.energy[0]:.3e} -> {run.energy[-1]:.3e} J, "
                     f"decay rate {run.decay_rate():.3f} /s, peak torque {run.peak_torque:.3g}"
                     + (f", |H_pq (E - H_pq^+ H_pq) xi| <= {run.coupling_null.max():.1e}"
                        if name.endswith("xi") else ""))
    out = Path(args.out) if args.out else path.parent
    out.mkdir(parents=True, exist_ok=True)
    (out / "control.json").write_text(dumps(report) + "\n")
    if not args.no_plots:
        from planner.plots import plot_control

        plot_control(system.name, runs, out / "control.png")
    lines.append(f"  wrote {out / 'control.json'}")
    print("\n".join(lines))
    return EXIT_OK


def _cmd_map(args) -> int:
    from pathlib import Path

    from planner.case import load_case
    from planner.maps import coupling_maps, plot_maps
    from planner.system import build_system

    case = load_case(args.case)
    system = build_system(case)
    if system.m == 0:
        raise InputError("the system has no passive coordinates: nothing couples",
                         file=case.label, field="model")
    for name in args.joints:
        if name not in system.active:
            raise InputError(f"'{name}' is not an active joint (active: "
                             f"{', '.join(system.active)})", file=case.label, field="--joints")
    if args.joints[0] == args.joints[1]:
        raise InputError("needs two different joints", field="--joints")
    if args.grid < 2:
        raise InputError("must be at least 2", field="--grid")
    q0 = case.default_active_start(system)
    p0 = np.zeros(system.m)
    maps = coupling_maps(system, q0, p0, tuple(args.joints), grid=args.grid)
    out = Path(args.out) if args.out else Path("results") / case.name
    npz = maps.save(out / "maps.npz")
    from planner.results import units_of

    units = units_of(system)
    paths = [] if args.no_plots else plot_maps(maps, system.name, out,
                                               tuple(units[j] for j in args.joints))
    failing = int(np.sum(~maps.range_condition))
    print(f"{system.name}: maps over {args.grid} x {args.grid} of {args.joints[0]}, "
          f"{args.joints[1]} in {maps.time_s:.2f} s; range condition (35) fails at "
          f"{failing} of {maps.range_condition.size} points; reaction null space dimension "
          f"{int(maps.null_space_dimension.min())}..{int(maps.null_space_dimension.max())}")
    print(f"wrote {npz}" + (f" and {len(paths)} figures" if paths else ""))
    return EXIT_OK


def _cmd_bench(args) -> int:
    if args.what == "dynamics":
        from planner.bench.dynamics import run

        run(out_dir=args.out, states=args.states, compile=not args.no_compile)
        return EXIT_OK
    if args.what == "solve":
        from planner.bench.solve import run

        run(out_dir=args.out, quick=args.quick)
        return EXIT_OK
    if args.what == "peers":
        from planner.bench.peers import run

        run(out_dir=args.out, repeats=1 if args.quick else 5)
        return EXIT_OK
    raise InputError(f"unknown benchmark '{args.what}'", field="bench")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="planner",
        description="Optimal-control planner for under-actuated manipulators "
                    "(after K. Yoshida, 'A General Formulation for Under-Actuated Manipulators').",
    )
    parser.add_argument("--version", action="version", version=_version_text())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    validate = sub.add_parser("validate", help="check case files (exit 0, or 2 with the error)")
    validate.add_argument("cases", nargs="+", metavar="CASE.yaml")
    validate.set_defaults(run=_cmd_validate)

    analyze = sub.add_parser(
        "analyze", help="the paper's quantities at one state",
        description="Evaluate the partitioned dynamics and the paper's quantities (13)-(38) at a "
                    "state. Vectors: comma-separated values in coordinate order, or "
                    "name=value pairs. Default state: the case's task.start (else zero), "
                    "passive coordinates zero, rates zero.")
    analyze.add_argument("case", metavar="CASE.yaml")
    for opt, what in (("--q", "active coordinates"), ("--p", "passive coordinates"),
                      ("--qd", "active rates"), ("--pd", "passive rates"),
                      ("--qdd", "active accelerations (for the reaction on the base)")):
        analyze.add_argument(opt, metavar="V1,V2,...", help=what)
    analyze.add_argument("--json", action="store_true", help="print one JSON object")
    analyze.set_defaults(run=_cmd_analyze)

    solve = sub.add_parser(
        "solve", help="plan a rest-to-rest motion, verify it by an independent replay",
        description="Plan the case's motion by direct collocation (IPOPT), replay it with an "
                    "independent integrator, write solution.json, trajectory.csv and plots. "
                    "Exit 0 for a verified optimal/acceptable plan, 3 otherwise (files still "
                    "written), 2 for bad input.")
    solve.add_argument("case", metavar="CASE.yaml")
    solve.add_argument("--out", help="output directory (default results/<name>/)")
    solve.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                       help="override a case value, e.g. --set transcription.intervals=100")
    solve.add_argument("--refine", action="store_true",
                       help="while the replay contradicts the plan, double the intervals "
                            "(up to three times)")
    solve.add_argument("--quiet", action="store_true", help="no IPOPT progress output")
    solve.add_argument("--dt", type=float, help="resample trajectory.csv with this step [s]")
    solve.add_argument("--extra", type=float, default=3.0,
                       help="seconds the replay holds the arm still after the stop (3)")
    solve.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    solve.set_defaults(run=_cmd_solve)

    simulate = sub.add_parser(
        "simulate", help="replay a solution with the independent integrator",
        description="Replay a plan: numeric Pinocchio, the planned active motion prescribed "
                    "through the transcription's interpolant, the passive rows integrated by "
                    "an adaptive Runge-Kutta method; then hold the arm still for --extra "
                    "seconds. Exit 3 when the replay contradicts the plan.")
    simulate.add_argument("solution", metavar="SOLUTION.json")
    simulate.add_argument("--extra", type=float, default=3.0,
                          help="seconds the arm is held still after the stop (3)")
    simulate.add_argument("--torque-driven", action="store_true",
                          help="also replay open loop: pin.aba driven by the planned torques")
    simulate.add_argument("--out", help="output directory (default: the solution's)")
    simulate.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    simulate.add_argument("--controller", choices=["rns-damping"],
                          help="closed-loop vibration suppression (32) for --extra seconds, "
                               "against the arm held still")
    simulate.add_argument("--gain", default="1.0", metavar="G",
                          help="rns-damping gain: scalar, m values (diagonal) or rows a,b;c,d")
    simulate.add_argument("--xi", metavar="V1,V2,...",
                          help="rns-damping: a constant null-space motion xi (joint rates)")
    simulate.add_argument("--controller-from", choices=["stop", "start"], default="stop",
                          help="run the controller after the plan's stop (default), or from "
                               "the case's start state instead of the plan")
    simulate.add_argument("--velocity-gain", type=float, default=50.0,
                          help="inner joint velocity loop gain [1/s] (50)")
    simulate.set_defaults(run=_cmd_simulate)

    mapper = sub.add_parser(
        "map", help="coupling and compensability maps over two joints",
        description="Over a grid of two active joints (the others at the start "
                    "configuration): the dynamic-coupling index (38), the compensability index "
                    "(36) with the set where (35) fails, the reaction null-space dimension and "
                    "the smallest singular value of the generalized Jacobian (14); heat maps "
                    "and maps.npz.")
    mapper.add_argument("case", metavar="CASE.yaml")
    mapper.add_argument("--joints", nargs=2, required=True, metavar=("J1", "J2"))
    mapper.add_argument("--grid", type=int, default=50, help="points per joint (50)")
    mapper.add_argument("--out", help="output directory (default results/<name>/)")
    mapper.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    mapper.set_defaults(run=_cmd_map)

    comp = sub.add_parser(
        "compare", help="reactionless path vs optimized plan vs quintic baseline",
        description="Solve the case, then replay three motions for the same task: (a) the "
                    "analytic reactionless path (30), (b) the optimized plan, (c) a quintic "
                    "joint-space baseline; check each against the limits; write "
                    "comparison.json, comparison.md and overlay plots.")
    comp.add_argument("case", metavar="CASE.yaml")
    comp.add_argument("--out", help="output directory (default results/<name>/)")
    comp.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                      help="override a case value")
    comp.add_argument("--extra", type=float, default=3.0,
                      help="seconds each replay holds the arm still after the stop (3)")
    comp.add_argument("--animate", action="store_true",
                      help="also write comparison.gif: the three motions side by side")
    comp.add_argument("--quiet", action="store_true", help="no IPOPT progress output")
    comp.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    comp.set_defaults(run=_cmd_compare)

    anim = sub.add_parser("animate", help="a stick-figure GIF of a plan",
                          description="Animate a solution: links from Pinocchio's frame "
                                      "placements, the base body as a box, the end-effector "
                                      "trace, a clock; 2D for planar models, 3D otherwise.")
    anim.add_argument("solution", metavar="SOLUTION.json")
    anim.add_argument("--out", metavar="FILE.gif", help="default: animation.gif beside it")
    anim.add_argument("--fps", type=float, default=15.0, help="frames per second (15)")
    anim.set_defaults(run=_cmd_animate)

    bench = sub.add_parser("bench", help="benchmarks; results go to results/")
    bench.add_argument("what", choices=["dynamics", "solve", "peers"])
    bench.add_argument("--quick", action="store_true",
                       help="solve: a few cases, one repeat, a short grid sweep; peers: one "
                            "repeat")
    bench.add_argument("--out", default="results", help="directory of the report (results/)")
    bench.add_argument("--states", type=int, default=1000, help="batch size (1000)")
    bench.add_argument("--no-compile", action="store_true",
                       help="skip the C-compiled variant (needs a C compiler)")
    bench.set_defaults(run=_cmd_bench)
    return parser


def _version_text() -> str:
    try:
        import casadi
        import pinocchio

        return (f"planner {__version__} (casadi {casadi.__version__}, "
                f"pinocchio {pinocchio.__version__})")
    except ImportError:  # pragma: no cover
        return f"planner {__version__}"


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_join_vector_options(list(sys.argv[1:] if argv is None else argv)))
    if not getattr(args, "run", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return args.run(args)
    except PlannerError as error:
        print(f"planner: error: {error}", file=sys.stderr)
        return error.exit_code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
