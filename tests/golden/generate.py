"""Golden results of every plannable case in problems/: what a change that must not alter the
numbers (a restructure) is checked against by ``tests/test_golden.py``.

    python tests/golden/generate.py            # rewrite tests/golden/*.json

Each file: status, IPOPT iterations, the objective (total and terms), the knot values of q and
p, and the torques at every collocation point, of ``planner.solve(case)`` with the case's own
settings.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


def plannable_cases() -> list[Path]:
    import planner
    from planner.case import case_files

    out = []
    for path in case_files(ROOT / "problems"):
        case = planner.load_case(path)
        if case.task is not None and case.task.goal is not None \
                and not case.model.secondary_joints:
            out.append(path)
    return out


def golden(path: Path) -> dict:
    import planner

    plan = planner.solve(planner.load_case(path), quiet=True)
    return {"case": path.relative_to(ROOT).as_posix(), "status": plan.status,
            "iterations": plan.iterations, "objective": plan.objective,
            "q": plan.knots("q").tolist(), "p": plan.knots("p").tolist(),
            "tau": plan.tau.tolist(), "urdf_sha256": plan.system.urdf_sha256}


def name(path: Path) -> str:
    return f"{path.parent.name}__{path.stem}"


def main(argv: list[str]) -> int:
    paths = plannable_cases()
    if argv:
        paths = [p for p in paths if p.stem in argv]
    for path in paths:
        record = golden(path)
        (HERE / f"{name(path)}.json").write_text(json.dumps(record) + "\n")
        print(f"{record['case']}: {record['status']}, {record['iterations']} iterations, "
              f"J = {record['objective']['total']:.10g}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
