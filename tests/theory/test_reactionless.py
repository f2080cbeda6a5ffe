"""The reactionless law (30): one integration wherever it runs (the flow), a reference it agrees
with, and a reach tolerance above their error."""

from __future__ import annotations

import numpy as np
import pytest
from support import PROBLEMS

from planner.case import load_case
from planner.model.urdf import build_system
from planner.ocp.problem import build_problem, goal_configuration
from planner.ocp.warm_start import PATH_SAMPLES
from planner.theory.reactionless import LAW_RTOL, REACH_TOLERANCE, reactionless_path

REACHABLE = {"planar_3r_reactionless": PROBLEMS / "free_floating/planar_3r_reactionless.yaml",
             "flexible_2r_reactionless": PROBLEMS / "flexible_base/flexible_2r_reactionless.yaml"}
STALLING = {"planar_3r": PROBLEMS / "free_floating/planar_3r.yaml",
            "spatial_7dof_attitude": PROBLEMS / "free_floating/spatial_7dof_attitude.yaml"}


def _law(path, rtol=LAW_RTOL, integrator="dopri5", **options):
    case = load_case(path)
    problem = build_problem(case, build_system(case))
    spec = problem.settings.warm_start
    return reactionless_path(problem.system, problem.q_start, goal_configuration(problem),
                             problem.p_start, problem.duration, null_space=spec.null_space,
                             gain=spec.gain, rtol=rtol, integrator=integrator, **options)


LIBRARY = sorted(p for p in PROBLEMS.rglob("*.yaml")
                 if p.parent.name not in ("sweeps", "macro_mini"))


@pytest.mark.parametrize("path", LIBRARY, ids=[p.stem for p in LIBRARY])
def test_the_flow_agrees_with_the_reference(path):
    """The law as the warm start and compare run it (CVODES over a CasADi right-hand side,
    damped projector, FLOW_RTOL; 100 spline samples) against the reference (dopri5 over numpy
    SVDs at LAW_RTOL, 400 samples): the same verdict, ends within 6e-6 (measured <= 3.0e-6,
    ur10_mast; <= 4e-7 elsewhere), paths within 3e-4 rad (measured <= 1.2e-4, kinova: the
    100-sample spline)."""
    flow = _law(path, integrator="cvodes", samples=PATH_SAMPLES)
    reference = _law(path)
    assert flow.reached == reference.reached
    assert np.abs(flow.end - reference.end).max() < 6e-6
    t = np.linspace(0.0, reference.path.duration, 200)
    assert np.abs(flow.path(t)[0] - reference.path(t)[0]).max() < 3e-4


@pytest.mark.parametrize("name", list(REACHABLE))
def test_the_law_reaches_the_goals_built_from_it(name):
    """Both goals were made by integrating (30) with a constant xi; the law (xi = gain
    (q_goal - q)) ends 1.12e-6 (planar_3r_reactionless) and 1.8e-10 (flexible_2r_reactionless)
    away (measured): reached, and its path ends at the goal."""
    law = _law(REACHABLE[name])
    assert law.reached and law.remaining <= REACH_TOLERANCE
    assert law.progress == pytest.approx(1.0, abs=1e-5)
    np.testing.assert_array_equal(law.path(np.array([law.path.duration]))[0][0],
                                  load_case(REACHABLE[name]).task.goal)


@pytest.mark.parametrize("path", [*REACHABLE.values(), *STALLING.values()],
                         ids=[*REACHABLE, *STALLING])
def test_reach_tolerance_is_above_the_integration_error(path):
    """At LAW_RTOL the law's end is within 1e-9 of a 1e-13 integration (measured <= 6.2e-11
    over problems/), four orders below REACH_TOLERANCE: what decides reached is the law, not
    the integration."""
    law, tight = _law(path), _law(path, rtol=1e-13)
    assert np.linalg.norm(law.end - tight.end) < 1e-9
    assert REACH_TOLERANCE >= 1e4 * 1e-9
    assert law.reached == tight.reached


def test_planar_3r_reactionless_stall_is_the_laws_own():
    """The 1.12e-6 that planar_3r_reactionless's law leaves is the steering law's, the same at
    every tolerance (the nonholonomic attitude constraint): it lies along the constrained
    direction, which REACH_TOLERANCE covers with a margin of 9."""
    remaining = [_law(REACHABLE["planar_3r_reactionless"], rtol).remaining
                 for rtol in (1e-8, 1e-10, 1e-12)]
    assert np.ptp(remaining) < 1e-9
    assert 1e-6 < remaining[0] < REACH_TOLERANCE / 5


def test_warm_start_and_compare_see_the_same_law():
    """One tolerance: the warm start's verdict (in solution.json) and compare's are the same
    numbers."""
    from planner.compare import compare

    comparison = compare(load_case(REACHABLE["planar_3r_reactionless"]))
    warm = comparison.plan.warm_start
    law = comparison.motions["reactionless"].info["law"]
    assert warm["reached"] and law["reached"]
    assert warm["remaining"] == law["remaining"] and warm["progress"] == law["progress"]
    assert comparison.motions["reactionless"].info["stalled_at"] is None
