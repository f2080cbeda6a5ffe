"""Every plannable case of problems/ solves as it did when tests/golden/ was written
(``python tests/golden/generate.py``): the guard of changes that must not move the numbers.

Tolerances: a restructure reorders floating-point operations but not the method, so the same
IPOPT run (iterations within 1), the objective to 1e-9 relative and the knot values and torques
to 1e-7 of their scale; a change that means to move the numbers regenerates the files and says
why in its commit.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support import ROOT

import planner

GOLDEN = sorted((Path(__file__).resolve().parent / "golden").glob("*.json"))


def test_every_plannable_case_has_a_golden_record():
    recorded = {json.loads(path.read_text())["case"] for path in GOLDEN}
    cases = set()
    for path in (ROOT / "problems").rglob("*.yaml"):
        case = planner.load_case(path)
        if case.task is not None and case.task.goal is not None \
                and not case.model.secondary_joints:
            cases.add(path.relative_to(ROOT).as_posix())
    assert cases == recorded


@pytest.mark.parametrize("path", GOLDEN, ids=[p.stem for p in GOLDEN])
def test_case_solves_as_recorded(path):
    record = json.loads(path.read_text())
    plan = planner.solve(planner.load_case(ROOT / record["case"]), quiet=True)
    assert plan.status == record["status"]
    assert abs(plan.iterations - record["iterations"]) <= 1
    assert set(plan.objective) == set(record["objective"])
    for term, value in record["objective"].items():
        assert plan.objective[term] == pytest.approx(value, rel=1e-9, abs=1e-15), term
    for key, values in (("q", plan.knots("q")), ("p", plan.knots("p")), ("tau", plan.tau)):
        expected = np.asarray(record[key], dtype=float).reshape(values.shape)
        scale = max(1.0, float(np.abs(expected).max(initial=0.0)))
        assert float(np.abs(values - expected).max(initial=0.0)) <= 1e-7 * scale, key
