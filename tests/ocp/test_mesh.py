"""Mesh refinement: the split rule where one interval makes the error, the shared budget where
the motion carries it on, each judged by the replay gate on the mesh it proposes."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from support import PROBLEMS

from planner.case import load_case
from planner.ocp import mesh as meshing
from planner.ocp.pipeline import Problem


def test_shared_pieces_meet_the_budget_with_the_fewest_pieces():
    rng = np.random.default_rng(3)
    errors = rng.lognormal(-1.0, 1.0, 120)
    errors[7] = 0.0  # an interval that makes no error is never split
    deviation, order = 3.5, 3
    pieces = meshing.shared_pieces(errors, deviation, order)
    share = errors * deviation / errors.sum()
    assert np.sum(share * pieces ** -3.0) <= meshing.BUDGET
    assert pieces[7] == 1 and pieces.min() >= 1 and pieces.max() <= meshing.MAX_PIECES
    order_of = np.argsort(errors)
    assert np.all(np.diff(pieces[order_of]) >= 0)  # more error, never fewer pieces
    # fewer than halving every interval that errs, which meets the budget too (3.5 / 8 <= 0.5)
    assert pieces.sum() - 1 < 2 * np.count_nonzero(errors)
    # the budget is tight: one piece fewer on every split interval misses it
    fewer = np.where(pieces > 1, pieces - 1, 1)
    assert np.sum(share * fewer ** -3.0) > meshing.BUDGET


def test_shared_pieces_leave_it_to_the_split_rule_beyond_one_refinement():
    errors = np.ones(50)
    assert meshing.shared_pieces(errors, 40.0, 3) is None  # 40 / 4^3 > 0.5
    assert meshing.shared_pieces(errors, 30.0, 3) is not None
    assert meshing.shared_pieces(np.zeros(50), 3.0, 3) is None


def test_split_mesh_divides_each_interval_evenly():
    mesh = np.array([0.0, 0.2, 1.0])
    np.testing.assert_allclose(meshing.split_mesh(mesh, np.array([2, 1])), [0, 0.1, 0.2, 1.0])
    np.testing.assert_allclose(meshing.split_mesh(mesh, np.array([1, 4])),
                               [0, 0.2, 0.4, 0.6, 0.8, 1.0])


@pytest.fixture(scope="module")
def carried_plan():
    """The flexible arm on the split rule's first refinement (50 -> 142 intervals): its
    lightly damped links carry the intervals' errors on (deviation 22.7x the tolerance, the worst
    interval's 13.7x)."""
    case = load_case(PROBLEMS / "flexible_arm/flexible_arm_2link.yaml")
    case.transcription.intervals = 50
    problem = Problem(case, quiet=True)
    plan = problem.solve()
    problem = problem.remeshed(meshing.refined_mesh(plan), plan)
    return problem, problem.solve(warm_start=plan, multipliers=True)


def test_carried_errors_verify_on_the_shared_budgets_mesh(carried_plan):
    problem, plan = carried_plan
    assert plan.status == "unverified"
    passive, other = meshing.interval_errors(plan)
    deviation = meshing.passive_deviation(plan)
    assert deviation > meshing.CARRIED * passive.max()
    shared = meshing.refined_mesh(plan)
    split = meshing.split_mesh(plan.transcription.mesh,
                               meshing.split_pieces(np.maximum(passive, other), 3))
    plans = {name: problem.remeshed(mesh, plan).solve(warm_start=plan, multipliers=True)
             for name, mesh in (("shared", shared), ("split", split))}
    assert plans["shared"].verified  # one refinement
    assert plans["split"].status == "unverified"  # the split rule needs one more (doubling)
    assert len(shared) - 1 < 2 * (len(split) - 1)  # the split rule's next step: doubling (394)


def test_an_interval_above_the_tolerance_is_split_under_the_shared_budget_too(monkeypatch):
    """Twelve intervals at 2.3x, one at 1.01x, deviation 3.0 (carried): the budget alone would
    leave the last whole; the split rule's two pieces stand."""

    plan = SimpleNamespace(  # what refined_mesh reads of a plan, besides its errors
        transcription=SimpleNamespace(mesh=np.linspace(0.0, 1.0, 14), has_midpoints=True),
        verification={"passive_rate": SimpleNamespace(value=3.0, tolerance=1.0)})

    passive = np.array([2.3] * 12 + [1.01])
    alone = meshing.shared_pieces(passive, 3.0, 3)
    assert alone[-1] == 1
    monkeypatch.setattr(meshing, "interval_errors", lambda plan: (passive, np.zeros(13)))
    mesh = meshing.refined_mesh(plan)
    assert np.all(np.diff(mesh)[-2:] == pytest.approx(1 / 26))


def test_the_default_mesh_halves_the_intervals_where_rest_to_rest_motions_fail():
    """planar_3r on 50 uniform intervals fails the gate in its end intervals (the motion
    starts and stops its accelerations there); auto's first grid, the same intervals with the
    first and last halved, verifies at once."""
    case = load_case(PROBLEMS / "free_floating/planar_3r.yaml")
    case.transcription.intervals = 50
    uniform = Problem(case, quiet=True).solve()
    assert uniform.status == "unverified"
    errors = meshing.local_errors(uniform)
    assert int(np.argmax(errors)) in (0, 49) and np.sort(errors)[-3] < 1.0  # only the ends
    auto = Problem(load_case(PROBLEMS / "free_floating/planar_3r.yaml"), quiet=True).solve()
    assert auto.transcription.intervals == 52 and auto.verified
    spans = np.diff(auto.transcription.mesh)
    np.testing.assert_allclose(spans[[0, 1, -2, -1]], 0.01)
    np.testing.assert_allclose(spans[2:-2], 0.02)
