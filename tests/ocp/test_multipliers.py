"""A refinement's dual start: an earlier solve's multipliers carried onto the refined grid,
checked against the refined solve's own converged multipliers and by what IPOPT does with
them (the same optimum, fewer iterations)."""

from __future__ import annotations

import numpy as np
import pytest
from support import PROBLEMS

from planner.case import load_case
from planner.errors import PlannerWarning
from planner.model.urdf import build_system
from planner.ocp import multipliers as mm
from planner.ocp import pipeline
from planner.ocp.mesh import refined_mesh
from planner.ocp.nlp import CollocationNLP
from planner.ocp.problem import build_problem
from planner.ocp.stage import StageNLP

P1 = PROBLEMS / "free_floating/planar_3r.yaml"  # 50 -> 52 intervals on its first refinement


def _uniform(path, intervals: int = 50):
    """The case on ``intervals`` uniform intervals (auto's default mesh verifies P1 at once)."""
    case = load_case(path)
    case.transcription.intervals = intervals
    return case


def _nlp(path, method=None, **options) -> CollocationNLP:
    case = load_case(path)
    case.solver.compile = False
    if method:
        case.transcription.method = method
    return CollocationNLP(build_problem(case, build_system(case)), quiet=True, **options)


@pytest.mark.parametrize("path, method", [
    (P1, None),  # a free base: momentum rows at knots 1..N
    (PROBLEMS / "flexible_base/flexible_2r_reactionless.yaml", None),  # the lifted base wrench
    (PROBLEMS / "flexible_base/flexible_2r_vibrating.yaml", None),  # p_eq
    (PROBLEMS / "flexible_base/flexible_2r_task.yaml", None),  # terminal rows
    (P1, "trapezoidal"),  # no midpoints
])
def test_the_blocks_lay_out_every_row_and_variable(path, method):
    nlp = _nlp(path, method)
    g_blocks, w_blocks = nlp.multiplier_blocks()
    T = nlp.transcription
    assert sum(r * mm.columns(k, T) for _, r, k in g_blocks) == nlp.g.shape[0]
    assert sum(r * mm.columns(k, T) for _, r, k in w_blocks) == nlp.layout.size
    rng = np.random.default_rng(0)
    g, x = rng.standard_normal(nlp.g.shape[0]), rng.standard_normal(nlp.layout.size)
    same = mm.Multipliers(g=g, x=x, blocks=(g_blocks, w_blocks), transcription=T,
                          scale=nlp.objective_scale())
    lam_g, lam_x = nlp.carried(same)  # onto its own grid: unchanged
    assert np.array_equal(lam_g, g) and np.array_equal(lam_x, x)


def test_forms_that_do_not_carry_them():
    assert _nlp(P1, midpoints="separated").multiplier_blocks() is None
    case = load_case(P1)
    case.solver.compile = False
    stage = StageNLP(build_problem(case, build_system(case)), quiet=True)
    assert stage.multiplier_blocks() is None
    other = _nlp(PROBLEMS / "flexible_base/flexible_2r.yaml")
    nlp = _nlp(P1)
    foreign = mm.Multipliers(g=np.zeros(other.g.shape[0]), x=np.zeros(other.layout.size),
                             blocks=other.multiplier_blocks(),
                             transcription=other.transcription, scale=1.0)
    assert nlp.carried(foreign) is None  # another structure: the motion alone


@pytest.fixture(scope="module")
def refinement():
    """P1 solved on 50 intervals (unverified: its replay asks for more), the gate's refined
    build, and the refined solve from the motion alone and from the motion and the
    multipliers."""
    problem = pipeline.build(_uniform(P1))
    plan = problem.solve()
    assert plan.status == "unverified"
    refined = problem.remeshed(refined_mesh(plan), plan)
    motion = refined.solve(warm_start=plan)
    both = refined.solve(warm_start=plan, multipliers=True)
    return plan, refined, motion, both


def _block_errors(nlp, carried, own) -> dict[str, float]:
    """Relative 2-norm error of each block of lam_g."""
    errors, start = {}, 0
    for name, rows, kind in nlp.multiplier_blocks()[0]:
        count = rows * mm.columns(kind, nlp.transcription)
        a, b = carried[start:start + count], own[start:start + count]
        errors[name] = np.linalg.norm(a - b) / np.linalg.norm(b)
        start += count
    return errors


def test_carried_multipliers_approximate_the_finer_grids_own():
    """P1 from 50 onto 100 uniform intervals (the objective's scale doubles, each point's
    weight halves): each block of the carried lam_g against the 100-interval optimum's own,
    measured 0.5% (defects), 2.9% (momentum rows), 11.9% (point rows); without the ratio of
    the scales the defects' would be 50% off, without the weights the momentum rows' 100%."""
    problem = pipeline.build(_uniform(P1))
    plan = problem.solve()
    finer = problem.remeshed(np.linspace(0.0, 1.0, 101), plan)
    own = finer.solve(warm_start=plan, multipliers=True)
    motion = finer.solve(warm_start=plan)
    lam_g, _ = finer.nlp.carried(plan.multipliers)
    errors = _block_errors(finer.nlp, lam_g, own.multipliers.g)
    assert errors["defects"] < 0.01
    assert errors["momentum"] < 0.05
    assert errors["points"] < 0.15
    unscaled = _block_errors(finer.nlp, lam_g / 2.0, own.multipliers.g)
    assert unscaled["defects"] > 0.4
    assert own.iterations < motion.iterations  # measured 8 against 16
    assert own.objective["total"] == pytest.approx(motion.objective["total"], rel=1e-9)


def test_a_refinement_started_from_them_finds_the_same_optimum_sooner(refinement):
    """Measured: 3 iterations against 12 from the motion alone, J equal to 1e-10."""
    _, _, motion, both = refinement
    assert both.status == motion.status == "optimal"
    assert both.objective["total"] == pytest.approx(motion.objective["total"], rel=1e-8)
    assert both.iterations * 2 <= motion.iterations
    assert np.allclose(both.trajectory.pos, motion.trajectory.pos, rtol=0, atol=1e-5)


def test_the_pipelines_refinements_start_from_them(monkeypatch):
    seen = []
    original = CollocationNLP.solve

    def recorded(self, guess, problem=None, *, quiet=None, multipliers=None):
        seen.append(multipliers is not None and self.carried(multipliers) is not None)
        return original(self, guess, problem, quiet=quiet, multipliers=multipliers)

    monkeypatch.setattr(CollocationNLP, "solve", recorded)
    plan = pipeline.solve(_uniform(P1), quiet=True, refine=True)
    assert len(plan.attempts) >= 2 and plan.verified
    assert seen == [False] + [True] * (len(plan.attempts) - 1)


def test_only_a_plan_of_the_same_task_lends_them(refinement, monkeypatch):
    """A plan of another goal (a sweep's neighbour) or another duration lends its motion
    only: its multipliers belong to another problem."""
    plan, refined, _, _ = refinement
    assert pipeline.same_task(plan.problem, refined.problem)
    moved = dict(goal=[g + 0.1 for g in plan.problem.q_goal])
    other = refined.changed(**moved)
    assert not pipeline.same_task(plan.problem, pipeline.build(other).problem)
    longer = refined.changed(duration=1.1 * plan.problem.duration)
    assert not pipeline.same_task(plan.problem, pipeline.build(longer).problem)
    seen = []
    original = CollocationNLP.solve

    def recorded(self, guess, problem=None, *, quiet=None, multipliers=None):
        seen.append(multipliers)
        return original(self, guess, problem, quiet=quiet, multipliers=multipliers)

    monkeypatch.setattr(CollocationNLP, "solve", recorded)
    with pytest.warns(PlannerWarning, match="not a plan of this task"):  # said, not silent
        refined.solve(warm_start=plan, multipliers=True, **moved)
    refined.solve(warm_start=plan, multipliers=True)
    assert seen[0] is None and seen[1] is plan.multipliers
