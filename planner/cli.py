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
VECTOR_OPTIONS = ("--q", "--p", "--qd", "--pd", "--qdd")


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
    from planner.system import build_system

    for path in args.cases:
        case = load_case(path)
        system = build_system(case)
        print(f"{path}: ok ({system.name}: {system.m} passive, {system.n} active coordinates)")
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


def _cmd_bench(args) -> int:
    if args.what == "dynamics":
        from planner.bench.dynamics import run

        run(out_dir=args.out, states=args.states, compile=not args.no_compile)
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

    bench = sub.add_parser("bench", help="benchmarks; results go to results/")
    bench.add_argument("what", choices=["dynamics"])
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
