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
from planner.case import case_files

GOLDEN = sorted((Path(__file__).resolve().parent / "golden").glob("*.json"))


def test_every_plannable_case_has_a_golden_record():
    recorded = {json.loads(path.read_text())["case"] for path in GOLDEN}
    cases = set()
    for path in case_files(ROOT / "problems"):
        case = planner.load_case(path)
        if case.task is not None and case.task.goal is not None \
                and not case.model.secondary_joints:
            cases.add(path.relative_to(ROOT).as_posix())
    assert cases == recorded


def zigzags(acc: np.ndarray) -> np.ndarray:
    """Per joint, the interior knots where the knot accelerations turn back and forth at the
    grid scale: consecutive changes of opposite signs, each above 5% of the peak |q''|."""
    change = np.diff(acc, axis=0)
    big = np.abs(change) > 0.05 * np.abs(acc).max(axis=0)
    return ((change[1:] * change[:-1] < 0) & big[1:] & big[:-1]).sum(axis=0)


def test_zigzags_are_counted():
    t = np.linspace(0.0, 1.0, 51)[:, None]
    smooth, chatter = np.sin(3 * t), np.sin(3 * t) + 0.2 * (-1.0) ** np.arange(51)[:, None]
    assert zigzags(smooth).tolist() == [0] and zigzags(chatter).tolist() == [49]


@pytest.mark.parametrize("path", GOLDEN, ids=[p.stem for p in GOLDEN])
def test_case_solves_as_recorded(path):
    """As recorded, and (issue 12) verified with no flags: every check of the replay gate
    passes, the fine replay keeps every limit within 1%, and the knot accelerations do not
    chatter (at most 10% of the knots turn back and forth; knot-only velocity bounds made
    long_reach_6r's wrist do so at 93 of 100)."""
    record = json.loads(path.read_text())
    plan = planner.solve(planner.load_case(ROOT / record["case"]), quiet=True)
    assert plan.system.urdf_sha256 == record.get("urdf_sha256", plan.system.urdf_sha256), \
        "the URDF changed since the record (an example-robot-data release?): regenerate it"
    assert plan.verified and not plan.failed_checks, plan.failed_checks
    for kind in ("position", "velocity", "torque"):
        assert plan.verification[f"limit.{kind}"].value <= 0.01
    assert zigzags(plan.knots("qdd")).max() <= 0.1 * (plan.transcription.intervals - 1)
    assert plan.status == record["status"]
    assert abs(plan.iterations - record["iterations"]) <= 1
    assert set(plan.objective) == set(record["objective"])
    for term, value in record["objective"].items():
        assert plan.objective[term] == pytest.approx(value, rel=1e-9, abs=1e-15), term
    for key, values in (("q", plan.knots("q")), ("p", plan.knots("p")), ("tau", plan.tau)):
        expected = np.asarray(record[key], dtype=float).reshape(values.shape)
        scale = max(1.0, float(np.abs(expected).max(initial=0.0)))
        assert float(np.abs(values - expected).max(initial=0.0)) <= 1e-7 * scale, key
