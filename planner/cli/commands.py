"""The verbs: each parses its arguments into the layers' calls and prints what they return.
No numerics here. Each verb writes its result folder through ``staged_directory``: a new folder
appears complete or not at all."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from planner.errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_UNVERIFIED, InputError
from planner.interrupts import staged_directory, temporary_directory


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
        value = float(text)
    except ValueError:
        raise InputError(f"'{text}' is not a number", field=option) from None
    if not np.isfinite(value):
        raise InputError(f"'{text}' is not a finite number", field=option)
    return value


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


def default_folder(case) -> Path:
    """``results/<name>/``, the case's name checked to be one folder's (not a path out of
    ``results/``)."""
    name = case.name or ""
    if not name.strip() or name in (".", "..") or any(c in name for c in "/\\\0"):
        raise InputError(f"'{name}' cannot name the output folder results/<name>/ (one folder's "
                         "name: no '/', not '.' or '..'); rename it or give --out",
                         file=str(case.source) if case.source else None, field="name")
    return Path("results") / name


def output_folder(out: Path, field: str = "--out") -> Path:
    """``out``, the folder a verb will write, checked before its work: an existing file there,
    a dangling link, or a place no folder can be made in, is bad input now, not an error
    after the solve."""
    try:
        if out.is_symlink() and not out.exists():
            raise InputError(f"{out} is a link to nothing ({os.readlink(out)})", field=field)
        if out.exists() and not out.is_dir():
            raise InputError(f"{out} is a file, not a folder", field=field)
        parent = next(p for p in (out.absolute(), *out.absolute().parents) if p.exists())
    except OSError as error:
        raise InputError(f"{out} cannot be looked up ({error.strerror})", field=field) from None
    if not parent.is_dir():
        raise InputError(f"{out} cannot be made: {parent} is a file", field=field)
    try:  # the one sure test: a folder made there (removed, also by an interrupt)
        with temporary_directory(parent):
            pass
    except OSError as error:
        raise InputError(f"{out} cannot be made in {parent} ({error.strerror})",
                         field=field) from None
    return out


def _nonnegative(value: float, option: str) -> None:
    if value < 0:
        raise InputError("must be >= 0", field=option)


def validate(args) -> int:
    from planner.case import load_case
    from planner.model.urdf import build_system
    from planner.ocp.problem import build_problem

    failed = 0
    for path in args.cases:  # every file, each bad one a line: exit 2 if any is bad
        try:
            case = load_case(path)
            system = build_system(case)
            plannable = case.task is not None and case.task.goal is not None
            if plannable:  # the plan's part of the case, resolved as solve would
                build_problem(case, system)
        except InputError as error:
            print(f"planner: error: {error}", file=sys.stderr, flush=True)
            failed += 1
            continue
        print(f"{path}: ok ({system.name}: {system.m} passive, {system.n} active coordinates"
              + ("" if plannable else "; no task.goal: analysis only") + ")", flush=True)
    return EXIT_BAD_INPUT if failed else EXIT_OK


def robots(args) -> int:
    from planner.model.robots import INSTALL, PACKAGE, available, installed_package

    package = installed_package()
    print(f"{PACKAGE} {package[1]}: {package[0] / PACKAGE / 'robots'}" if package else
          f"{PACKAGE} is not installed ({INSTALL}); the names model.robot takes:")
    for name, urdf, present in available():
        print(f"  {name:28s} {urdf}" + ("" if present or package is None else
                                         "  (not in this version)"))
    return EXIT_OK


def analyze(args) -> int:
    from planner.case import load_case
    from planner.jsonio import dumps
    from planner.model.physical import check_mass_matrix
    from planner.model.urdf import build_system
    from planner.theory.analysis import Analysis, State, render_text

    case = load_case(args.case)
    system = build_system(case)
    state = State(
        p=parse_coordinates(args.p, system.passive, "--p", np.zeros(system.m)),
        q=parse_coordinates(args.q, system.active, "--q", case.default_active_start(system)),
        pd=parse_coordinates(args.pd, system.passive, "--pd", np.zeros(system.m)),
        qd=parse_coordinates(args.qd, system.active, "--qd", np.zeros(system.n)),
        qdd=parse_coordinates(args.qdd, system.active, "--qdd", np.zeros(system.n)),
    )
    where, field = _analyzed_state(args, case)
    check_mass_matrix(system, state.p, state.q, file=case.label, field=field, where=where)
    analysis = Analysis(system, state)
    print(dumps(analysis.as_dict()) if args.json else render_text(analysis))
    return EXIT_OK


def _analyzed_state(args, case) -> tuple[str, str]:
    """Where the analyzed state came from: (the words for it, the field that set it)."""
    given = [option for option in ("--q", "--p") if getattr(args, option[2:]) is not None]
    if given:
        return "the state given by " + " and ".join(given), given[0]
    if case.task is not None and case.task.start is not None:
        return "task.start (passive coordinates zero)", "task.start"
    return "the zero configuration", "model.urdf"


def _energy(value: float | None) -> str:
    """The residual vibration energy, or n/a (a free base under gravity has no equilibrium)."""
    return "n/a" if value is None else f"{value:.3e} J"


def _backend(plan) -> str:
    backend = plan.solver_stats.get("backend", "ipopt")
    return "IPOPT" if backend == "ipopt" else backend


def _summary(plan, out: Path) -> str:
    m, refinement = plan.metrics, plan.refinement
    failed = f", failing {', '.join(plan.failed_checks)}" if plan.failed_checks else ""
    count = refinement.get("refinements", 0)
    grid = f"{plan.transcription.intervals} intervals" + (
        f" ({count} refinement{'s' if count > 1 else ''} from {refinement['requested']}: "
        f"{refinement['reason']})" if count else
        (" (auto)" if refinement.get("requested") == "auto" else ""))
    lines = [
        f"{plan.system.name}: {plan.status}{failed} ({_backend(plan)}: {plan.ipopt_status}, "
        f"{plan.iterations} iterations) with {plan.transcription.name}, {grid}, "
        f"T = {plan.duration:g} s",
        f"  time: build {plan.build_time_s:.2f} s, solve {plan.solve_time_s:.2f} s, "
        f"warm start ({plan.warm_start.get('kind')}) {plan.warm_start.get('time_s', 0):.2f} s, "
        f"replay {plan.replay_time_s:.2f} s",
        "  objective: " + ", ".join(f"{k} = {v:.6g}" for k, v in plan.objective.items()),
        f"  replay: deviation {m.get('replay_deviation', float('nan')):.2e} "
        f"(tolerance {plan.problem.settings.replay_tolerance:g}), residual vibration "
        f"energy {_energy(m.get('residual_vibration_energy'))}, peak reaction force "
        f"{m.get('max_reaction_force', 0):.4g} N, peak torque {m.get('peak_torque', 0):.4g}",
    ]
    if m.get("base_attitude_change") is not None:
        lines.append(f"  base attitude change {m['base_attitude_change']:.3e} rad "
                     f"(peak {m['peak_base_attitude_change']:.3e})")
    if len(plan.attempts) > 1:
        lines.append("  refinement: " + ", ".join(
            f"N={a['intervals']}: {a['status']}"
            + (f" ({', '.join(a['failed_checks'])})" if a.get("failed_checks") else "")
            for a in plan.attempts))
    lines.append(f"  wrote {out}/")
    return "\n".join(lines)


def solve(args) -> int:
    from planner.case import load_case
    from planner.io.plots import plot_plan
    from planner.io.results import write_solution
    from planner.model.urdf import coordinate_names
    from planner.ocp.pipeline import solve as solve_case

    case = load_case(args.case, args.set, coordinate_names)
    if args.dt is not None and args.dt <= 0:
        raise InputError("must be positive", field="--dt")
    _nonnegative(args.extra, "--extra")
    out = output_folder(Path(args.out) if args.out else default_folder(case))
    plan = solve_case(case, refine=args.refine, quiet=args.quiet, extra=args.extra)
    with staged_directory(out) as stage:  # a new folder appears complete or not at all
        write_solution(plan, stage.path, dt=args.dt)
        if not args.no_plots:
            plot_plan(plan, stage.path)
    print(_summary(plan, out))
    return EXIT_OK if plan.verified else EXIT_UNVERIFIED


def simulate(args) -> int:
    from planner.io.results import read_plan, write_json
    from planner.simulation import replay_report

    _nonnegative(args.extra, "--extra")
    path = Path(args.solution)
    plan = read_plan(path, args.set)
    output_folder(Path(args.out) if args.out else path.parent)
    if args.controller:
        return _control(args, plan, path)
    report = replay_report(plan, path, args.extra, torque_driven=args.torque_driven)
    replay, system = plan.replay, plan.system
    lines = [f"{system.name}: replay of {path} ({report['planned_status']}), "
             f"extra {args.extra:g} s",
             f"  passive deviation from the plan: {replay.deviation:.3e} "
             f"({report['replay_status']}"
             + (f": {', '.join(report['failed_checks'])} fail" if report["failed_checks"] else "")
             + ")",
             "  residual vibration: " + ("none (a free base under gravity has no equilibrium)"
                                         if replay.residual_energy is None else
                                         f"energy {replay.residual_energy:.3e} J at the stop")]
    if replay.residual_amplitude is not None and replay.residual_amplitude.size:
        lines.append("  amplitude while held still: " + ", ".join(
            f"{n} {a:.3e}" for n, a in zip(system.passive, replay.residual_amplitude,
                                          strict=True)))
    if args.torque_driven:
        open_loop = report["torque_driven"]
        lines.append(f"  torque-driven replay (open loop, pin.aba): active deviation "
                     f"{open_loop['active_deviation']:.3e}, passive deviation "
                     f"{open_loop['passive_deviation']:.3e}")
    out = Path(args.out) if args.out else path.parent
    with staged_directory(out) as stage:
        write_json(stage.path / "simulation.json", report)
        if not args.no_plots:
            from planner.io.plots import plot_passive_energy, plot_replay

            plot_replay(plan, stage.path / "simulate_replay.png")  # beside solve's figures
            if system.m and replay.p_equilibrium is not None:
                plot_passive_energy(plan, stage.path / "simulate_passive_energy.png")
    lines.append(f"  wrote {out / 'simulation.json'}")
    print("\n".join(lines))
    planned_ok = report["planned_status"] in ("optimal", "acceptable")
    return EXIT_OK if planned_ok and report["replay_status"] == "consistent" else EXIT_UNVERIFIED


def _control(args, plan, path) -> int:
    from planner.io.results import write_json
    from planner.simulation import control_report, control_runs

    system = plan.system
    if system.m == 0:
        raise InputError("the system has no passive coordinates to damp", field="--controller")
    gain = parse_gain(args.gain, system.m)
    xi = parse_coordinates(args.xi, system.active, "--xi", np.zeros(system.n))
    if args.extra <= 0:
        raise InputError("must be > 0 with --controller (the controller runs that long)",
                         field="--extra")
    runs = control_runs(plan, gain=gain, xi=xi, duration=args.extra,
                        start=args.controller_from, velocity_gain=args.velocity_gain)
    report = control_report(path, runs, gain=gain, xi=xi, duration=args.extra,
                            start=args.controller_from)
    lines = [f"{system.name}: vibration suppression (32) from the {args.controller_from} "
             f"of the plan, {args.extra:g} s, gain {args.gain}"]
    for name, run in runs.items():
        lines.append(f"  {name:17s} energy {run.energy[0]:.3e} -> {run.energy[-1]:.3e} J, "
                     f"decay rate {run.decay_rate():.3f} /s, peak torque {run.peak_torque:.3g}"
                     + (f", |H_pq (E - H_pq^+ H_pq) xi| <= {run.coupling_null.max():.1e}"
                        if name.endswith("xi") else ""))
    out = Path(args.out) if args.out else path.parent
    with staged_directory(out) as stage:
        write_json(stage.path / "control.json", report)
        if not args.no_plots:
            from planner.io.plots import plot_control

            plot_control(system.name, runs, stage.path / "control.png")
    lines.append(f"  wrote {out / 'control.json'}")
    print("\n".join(lines))
    return EXIT_OK


def compare(args) -> int:
    from planner.case import load_case
    from planner.compare import compare as compare_case
    from planner.compare import table, write
    from planner.model.urdf import coordinate_names

    case = load_case(args.case, args.set, coordinate_names)
    _nonnegative(args.extra, "--extra")
    out = output_folder(Path(args.out) if args.out else default_folder(case))
    comparison = compare_case(case, quiet=args.quiet, extra=args.extra)
    with staged_directory(out) as stage:
        paths = write(comparison, stage.path, plots=not args.no_plots)
        if args.animate:
            from planner.io.animate import animate_comparison

            paths["animation"] = animate_comparison(comparison, stage.path / "comparison.gif")
    paths = {key: stage.final(path) for key, path in paths.items()}
    print(f"{comparison.system.name}: three motions over T = {comparison.plan.duration:g} s, "
          "each replayed")
    print(table(comparison))
    print(f"wrote {paths['json']}, {paths['markdown'].name}"
          + (", figures" if not args.no_plots else "")
          + (f", {paths['animation'].name}" if "animation" in paths else ""))
    if not comparison.plan.verified:
        print(f"the optimized plan is {comparison.plan.status}: not a verified plan",
              file=sys.stderr)
        return EXIT_UNVERIFIED
    return EXIT_OK


def animate(args) -> int:
    from planner.io.results import read_plan

    path = Path(args.solution)
    if args.fps is not None and not args.fps > 0:
        raise InputError("must be positive", field="--fps")
    if args.keyframes and not 2 <= args.keyframe_count <= 12:
        raise InputError("must be between 2 and 12", field="--keyframe-count")
    if args.out and args.keyframes and not args.html:
        raise InputError("names the GIF or (with --html) the page; the strip's file is "
                         "--keyframes", field="--out")
    plan = read_plan(path)
    if not args.html and not args.keyframes:
        from planner.io.animate import animate_plan

        out = Path(args.out) if args.out else path.parent / "animation.gif"
        animate_plan(plan, out, fps=args.fps or 15.0)
        print(f"wrote {out}")
        return EXIT_OK
    return _animate_3d(plan, path, args)


def _animate_3d(plan, path: Path, args) -> int:
    from planner.io.html_view import write_html
    from planner.io.keyframes import write_keyframes
    from planner.io.scene import plan_scene

    scene = plan_scene(plan, args.fps or 30.0)
    for warning in scene.warnings:
        print(f"planner: warning: {warning}", file=sys.stderr)
    written = []
    if args.html:
        written.append(write_html(scene, Path(args.out) if args.out else path.parent / "view.html"))
    if args.keyframes:
        written.append(write_keyframes(scene, args.keyframes, args.keyframe_count))
    visuals = sum(item.kind in ("visual", "missing") for item in scene.items)
    print(f"wrote {', '.join(map(str, written))} ({visuals} URDF visuals"
          + (f", {sum(item.kind == 'missing' for item in scene.items)} drawn as boxes"
             if any(item.kind == "missing" for item in scene.items) else "") + ")")
    return EXIT_OK


def coupling_map(args) -> int:
    from planner.case import load_case
    from planner.io.plots import plot_maps
    from planner.model.urdf import build_system
    from planner.theory.maps import coupling_maps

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
    _workers(args)
    out = output_folder(Path(args.out) if args.out else default_folder(case))
    q0, p0 = case.default_active_start(system), np.zeros(system.m)
    if args.workers is not None or args.scheduler:
        from planner.sweep.maps import distributed_maps

        maps = distributed_maps(case, tuple(args.joints), args.grid, q0, p0,
                                workers=args.workers, scheduler=args.scheduler)
    else:
        maps = coupling_maps(system, q0, p0, tuple(args.joints), grid=args.grid)
    units = system.units()
    with staged_directory(out) as stage:
        maps.save(stage.path / "maps.npz")
        paths = [] if args.no_plots else plot_maps(maps, system.name, stage.path,
                                                   tuple(units[j] for j in args.joints))
    failing = int(np.sum(~maps.range_condition))
    print(f"{system.name}: maps over {args.grid} x {args.grid} of {args.joints[0]}, "
          f"{args.joints[1]} in {maps.time_s:.2f} s; range condition (35) fails at "
          f"{failing} of {maps.range_condition.size} points; reaction null space dimension "
          f"{int(maps.null_space_dimension.min())}..{int(maps.null_space_dimension.max())}")
    print(f"wrote {out / 'maps.npz'}" + (f" and {len(paths)} figures" if paths else ""))
    return EXIT_OK


def sweep(args) -> int:
    from planner.model.urdf import coordinate_names
    from planner.sweep.engine import Options, run_sweep
    from planner.sweep.report import summary_line
    from planner.sweep.spec import load_sweep

    _workers(args)
    definition = load_sweep(args.sweep, coordinate_names)
    out = output_folder(Path(args.out) if args.out else
                        Path("results") / "sweeps" / Path(args.sweep).stem)
    table = run_sweep(definition, Options(out=out, workers=args.workers,
                                          scheduler=args.scheduler, resume=args.resume,
                                          quiet=args.quiet, keep_plans=args.keep_plans,
                                          verbose=args.verbose))
    print(summary_line(table, out))
    return EXIT_OK


def _workers(args) -> None:
    if args.workers is not None and args.workers < 1:
        raise InputError("must be at least 1", field="--workers")
    if args.workers is not None and args.scheduler:
        raise InputError("applies to the local cluster only (the scheduler's cluster has its "
                         "own workers)", field="--workers")


def bench(args) -> int:
    if args.what == "dynamics":
        from planner.bench.dynamics import run

        run(out_dir=args.out, states=args.states, compile=not args.no_compile)
    elif args.what == "solve":
        from planner.bench.solve import run

        run(out_dir=args.out, quick=args.quick)
    elif args.what == "peers":
        from planner.bench.peers import run

        run(out_dir=args.out, repeats=1 if args.quick else 21)
    elif args.what == "fuzz":
        from planner.bench.fuzz import run
        from planner.cli import main

        cases = 10000 if args.cases is None else args.cases
        if cases < 1:
            raise InputError("must be at least 1", field="--cases")
        run(main, out_dir=args.out, cases=cases, seed=args.seed)
    elif args.what == "sweep":
        from planner.bench.sweep import run

        cases = 1000 if args.cases is None else args.cases
        if cases < 4:
            raise InputError("must be at least 4", field="--cases")
        run(out_dir=args.out, cases=cases)
    elif args.what == "hpipm":
        from planner.bench.hpipm import run

        run(out_dir=args.out)
    else:
        raise InputError(f"unknown benchmark '{args.what}'", field="bench")
    return EXIT_OK


