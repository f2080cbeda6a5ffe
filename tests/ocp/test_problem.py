"""A built problem solved many times: ``planner.build(case).solve(...)`` changes bounds and
parameters of one NLP and gives the plan a fresh build of the changed case gives."""

from __future__ import annotations

import numpy as np
import pytest
from support import PROBLEMS

import planner
from planner.case import load_case

FLEX = PROBLEMS / "flexible_base/flexible_2r.yaml"


def _same_plan(a, b, tol=1e-7):
    assert a.status == b.status
    assert a.objective.keys() == b.objective.keys()
    for term, value in b.objective.items():
        assert a.objective[term] == pytest.approx(value, rel=tol, abs=1e-14), term
    for name in ("q", "p", "qd"):
        scale = max(1.0, float(np.abs(b.knots(name)).max(initial=0.0)))
        assert np.abs(a.knots(name) - b.knots(name)).max(initial=0.0) <= tol * scale, name
    scale = max(1.0, float(np.abs(b.tau).max()))
    assert np.abs(a.tau - b.tau).max() <= tol * scale


def _fresh(path, edit):
    case = load_case(path)
    edit(case)
    return planner.solve(case, quiet=True)


@pytest.mark.parametrize("method", ["hermite-simpson", "trapezoidal"])
def test_resolve_with_another_goal_duration_and_weight_equals_a_fresh_build(method):
    """Duration and weights are NLP parameters: the Hermite-Simpson midpoint states and the
    scatter of the structured derivatives depend on T (polynomially), the quadratic objective's
    Hessian on both."""
    case = load_case(FLEX)
    case.transcription.method, case.transcription.intervals = method, 50
    problem = planner.build(case)
    plan = problem.solve(goal=[1.2, -0.8], duration=2.5, objective={"effort": 1e-2})
    assert problem.build_count == 1

    def edit(c):
        c.transcription.method, c.transcription.intervals = method, 50
        c.task.goal, c.task.duration, c.objective.effort = [1.2, -0.8], 2.5, 1e-2

    _same_plan(plan, _fresh(FLEX, edit))
    assert plan.duration == pytest.approx(2.5)
    np.testing.assert_allclose(plan.knots("q")[-1], [1.2, -0.8], atol=1e-12)
    assert plan.case.task.duration == 2.5  # the plan records the case it solved
    again = problem.solve()  # and the built case itself is unchanged
    _same_plan(again, planner.solve(case, quiet=True))
    assert problem.build_count == 1


def test_free_base_with_another_start_and_attitude_weight():
    """planar_3r_reactionless: momentum rows (bounds from the start state), base_attitude (the
    start attitude is a parameter), base_motion per coordinate."""
    path = PROBLEMS / "free_floating/planar_3r_reactionless.yaml"
    problem = planner.build(path)
    start = {"joint1": 0.2, "joint2": -0.1, "joint3": 0.3}
    plan = problem.solve(start=start, objective={"base_attitude": 10.0,
                                                 "base_motion": {"base_yaw": 2.0}})

    def edit(c):
        c.task.start, c.objective.base_attitude = start, 10.0
        c.objective.base_motion = {"base_yaw": 2.0}

    _same_plan(plan, _fresh(path, edit))
    assert problem.build_count == 1


def test_operational_goal_moves_without_a_rebuild():
    path = PROBLEMS / "flexible_base/flexible_2r_task.yaml"
    problem = planner.build(path)
    goal = problem.case.task.goal.model_dump(exclude_none=True)
    goal["position"] = [goal["position"][0] - 0.1, goal["position"][1] + 0.05, 0.0]
    plan = problem.solve(goal=goal)
    assert plan.verified and plan.metrics["goal_error"] < 1e-5

    def edit(c):
        c.task.goal = goal

    _same_plan(plan, _fresh(path, edit))
    assert problem.build_count == 1


def test_a_plan_warm_starts_its_neighbour():
    problem = planner.build(FLEX)
    first = problem.solve(goal=[1.5, -1.0])
    plan = problem.solve(goal=[1.55, -1.0], warm_start=first)
    assert plan.warm_start["kind"] == "plan" and plan.verified
    _same_plan(plan, problem.solve(goal=[1.55, -1.0]), tol=1e-5)


@pytest.mark.parametrize("change, key", [
    ({"objective": {"smoothness": 1e-3}}, "objective.smoothness"),
    ({"goal": {"position": [0.3, 0.8, 0.0]}}, "task.goal"),
    ({"duration": {"min": 1.0, "max": 3.0}}, "task.duration"),
])
def test_a_structural_change_says_to_build_again(change, key):
    problem = planner.build(FLEX)
    with pytest.raises(planner.StructureError, match="build the problem again") as error:
        problem.solve(**change)
    assert error.value.field == key
    assert problem.build_count == 1


def test_bad_values_are_input_errors_naming_the_field():
    problem = planner.build(FLEX)
    with pytest.raises(planner.InputError) as error:
        problem.solve(duration=-1.0)
    assert error.value.field == "task.duration"
    with pytest.raises(planner.InputError) as error:
        problem.solve(objective={"speed": 1.0})
    assert error.value.field == "objective.speed"
    with pytest.raises(planner.InputError) as error:
        problem.solve(goal=[1.0])
    assert error.value.field == "task.goal"
    with pytest.raises(planner.InputError):
        problem.solve(warm_start="zero")


def test_a_fixed_duration_for_a_free_one_is_a_structure_change():
    """The other way round (a free-time case built, a fixed T asked): a StructureError naming
    task.duration, not the schema's complaint about the free-time term."""
    problem = planner.build(PROBLEMS / "flexible_base/flexible_2r_free_time.yaml")
    with pytest.raises(planner.StructureError, match="build the problem again") as error:
        problem.solve(duration=2.0)
    assert error.value.field == "task.duration"
    assert problem.solve(duration={"min": 1.5, "max": 3.0}).status in ("optimal", "acceptable")
