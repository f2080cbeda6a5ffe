"""The command line's grammar: verbs, options, their help (argparse)."""

from __future__ import annotations

import argparse

from planner.cli import commands
from planner.errors import EXIT_BAD_INPUT
from planner.version import __version__

# options that take a comma-separated list which may start with a minus sign
VECTOR_OPTIONS = ("--q", "--p", "--qd", "--pd", "--qdd", "--xi", "--gain")


def join_vector_options(argv: list[str]) -> list[str]:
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


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="planner",
        description="Optimal-control planner for under-actuated manipulators "
                    "(after K. Yoshida, 'A General Formulation for Under-Actuated Manipulators').",
    )
    parser.add_argument("--version", action="version", version=_version_text())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for add in (_validate, _analyze, _solve, _simulate, _map, _compare, _animate, _robots, _sweep,
                _bench):
        add(sub)
    return parser


def _validate(sub) -> None:
    validate = sub.add_parser("validate", help="check case files (exit 0, or 2 with the error)")
    validate.add_argument("cases", nargs="+", metavar="CASE.yaml")
    validate.set_defaults(run=commands.validate)


def _robots(sub) -> None:
    robots = sub.add_parser(
        "robots", help="the robots model.robot can name (example-robot-data)",
        description="List the example-robot-data robots a case can name with model.robot, "
                    "their URDF inside the package, and whether the installed package has it "
                    "(the optional extra: pip install 'planner[robots]').")
    robots.set_defaults(run=commands.robots)


def _analyze(sub) -> None:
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
    analyze.set_defaults(run=commands.analyze)


def _solve(sub) -> None:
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
                       help="while the replay contradicts the plan, refine the mesh where "
                            "the error is (up to 5 times), as intervals: auto does")
    solve.add_argument("--quiet", action="store_true", help="no IPOPT progress output")
    solve.add_argument("--dt", type=float, help="resample trajectory.csv with this step [s]")
    solve.add_argument("--extra", type=float, default=3.0,
                       help="seconds the replay holds the arm still after the stop (3)")
    solve.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    solve.set_defaults(run=commands.solve)


def _simulate(sub) -> None:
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
    simulate.add_argument("--set", action="append", metavar="model.KEY=VALUE",
                          help="replay on a changed model (any model key), e.g. "
                               "--set model.base.stiffness=180: how robust the plan is")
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
    simulate.set_defaults(run=commands.simulate)


def _map(sub) -> None:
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
    mapper.add_argument("--workers", type=int,
                        help="compute the grid in chunks on a local Dask cluster of N "
                             "single-threaded processes")
    mapper.add_argument("--scheduler", metavar="ADDRESS",
                        help="compute the grid in chunks on the Dask cluster at ADDRESS "
                             "(tcp://HOST:PORT)")
    mapper.set_defaults(run=commands.coupling_map)


def _compare(sub) -> None:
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
    comp.set_defaults(run=commands.compare)


def _animate(sub) -> None:
    anim = sub.add_parser(
        "animate", help="a plan as a stick-figure GIF, or a 3D page with the robot's meshes",
        description="Animate a solution. By default a stick-figure GIF: links from Pinocchio's "
                    "joint placements, the base body as a box, the end-effector trace, a clock; "
                    "2D for planar models, 3D otherwise. --html writes instead one "
                    "self-contained HTML page (works offline) that plays the plan in 3D with "
                    "the URDF's visuals (meshes, boxes, cylinders, spheres; sticks for links "
                    "without visuals), the base body, the end-effector trace, a time slider "
                    "and play/pause; --keyframes writes a PNG strip of the same scene at a few "
                    "times. A visual mesh that cannot be found or read is drawn as a box, "
                    "with one warning.")
    anim.add_argument("solution", metavar="SOLUTION.json")
    anim.add_argument("--out", metavar="FILE",
                      help="the GIF (default animation.gif beside the solution) or, with "
                           "--html, the page (default view.html beside it)")
    anim.add_argument("--fps", type=float, default=None,
                      help="GIF frames per second (15); with --html, samples of the motion "
                           "per second (30, interpolated between samples)")
    anim.add_argument("--html", action="store_true", help="write the 3D page instead of the GIF")
    anim.add_argument("--keyframes", metavar="FILE.png",
                      help="also (or, without --html, only) write a PNG strip of keyframes")
    anim.add_argument("--keyframe-count", type=int, default=4, metavar="N",
                      help="keyframes in the strip, evenly spaced from t = 0 to T (4)")
    anim.set_defaults(run=commands.animate)


def _sweep(sub) -> None:
    sweep = sub.add_parser(
        "sweep", help="solve a family of cases (a grid or random draws) on a Dask cluster",
        description="Solve every case of SWEEP.yaml (a case file and the key paths it varies, "
                    "as in --set) on a local Dask cluster of single-threaded processes or on "
                    "the cluster at --scheduler; one row per case in rows.jsonl as each "
                    "finishes, then sweep.parquet, sweep.md and figures. Exit 0 when every case "
                    "has a row (failed cases are rows), 2 for a bad sweep file, 130 on Ctrl-C "
                    "(--resume continues).")
    sweep.add_argument("sweep", metavar="SWEEP.yaml")
    sweep.add_argument("--out", help="output directory (default results/sweeps/<sweep name>/)")
    sweep.add_argument("--workers", type=int,
                       help="local cluster: worker processes (default: the cores)")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on the Dask cluster at ADDRESS (tcp://HOST:PORT)")
    sweep.add_argument("--resume", action="store_true",
                       help="continue a sweep in --out: skip the cases that have a row")
    sweep.add_argument("--keep-plans", action="store_true",
                       help="also write each case's plans/<case_id>/solution.json")
    sweep.add_argument("--quiet", action="store_true", help="no progress line")
    sweep.add_argument("--verbose", action="store_true", help="show Dask's own logging")
    sweep.set_defaults(run=commands.sweep)


def _bench(sub) -> None:
    bench = sub.add_parser("bench", help="benchmarks; results go to results/")
    bench.add_argument("what", choices=["dynamics", "solve", "peers", "fuzz", "sweep", "hpipm"])
    bench.add_argument("--quick", action="store_true",
                       help="solve: a few cases, one repeat, a short grid sweep; peers: one "
                            "repeat")
    bench.add_argument("--out", default="results", help="directory of the report (results/)")
    bench.add_argument("--states", type=int, default=1000, help="batch size (1000)")
    bench.add_argument("--no-compile", action="store_true",
                       help="skip the C-compiled variant (needs a C compiler)")
    bench.add_argument("--cases", type=int, default=None,
                       help="fuzz: how many mutated cases (10000); sweep: cases of the P2 "
                            "sweep (1000)")
    bench.add_argument("--seed", type=int, default=1, help="fuzz: the random seed (1)")
    bench.set_defaults(run=commands.bench)


def _version_text() -> str:
    try:
        import casadi
        import pinocchio

        return (f"planner {__version__} (casadi {casadi.__version__}, "
                f"pinocchio {pinocchio.__version__})")
    except ImportError:  # pragma: no cover
        return f"planner {__version__}"


