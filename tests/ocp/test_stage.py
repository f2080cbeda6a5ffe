"""The stage form: the same problem as the collocation NLP, chained stage by stage."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from support import PROBLEMS

import planner
import planner.ocp.pipeline
from planner.case import load_case
from planner.errors import InputError
from planner.ocp.nlp import CollocationNLP
from planner.ocp.stage import StageNLP
from planner.ocp.transcription import SCHEMES, make_transcription
from planner.ocp.warm_start import initial_guess


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
@pytest.mark.parametrize("uniform", [True, False])
def test_the_next_knot_zeroes_the_schemes_defects(scheme, uniform, rng):
    """F(x_k, u_k) solves the scheme's own defects: both are zero at (x_k, F), to round-off,
    on a uniform step and on a row of uneven ones."""
    transcription = SCHEMES[scheme](5)
    N, n = 5, 4  # numpy: rows are intervals
    pos, vel, acc, acc_next, acc_c = (rng.normal(size=(N, n)) for _ in range(5))
    h = 0.1 if uniform else rng.uniform(0.05, 0.2, size=N)
    vel_next = transcription.next_velocity(vel, acc, acc_next, acc_c, h)
    pos_next = transcription.next_position(pos, vel, acc, vel_next, acc_next, h)
    pos_defect, vel_defect = transcription.defects(pos, vel, acc, pos_next, vel_next, acc_next,
                                                   acc_c, h)
    np.testing.assert_allclose(pos_defect, 0.0, atol=1e-14)
    np.testing.assert_allclose(vel_defect, 0.0, atol=1e-14)


def _solved(nlp, problem) -> dict:
    guess = initial_guess(nlp, problem, problem.settings.warm_start, {})
    return nlp.solve(guess.pop("w"), problem, quiet=True)


@pytest.mark.parametrize("path, uneven", [
    ("benchmarks/p1_planar_3r.yaml", False),  # momentum rows, Hermite-Simpson, jerk
    ("benchmarks/p1_planar_3r.yaml", True),  # ... on a refined (uneven) mesh
    ("benchmarks/p3_spatial_7dof.yaml", False),  # 6-DOF base, trapezoidal
    ("flexible_base/flexible_2r_vibrating.yaml", False),  # p_eq under gravity
    ("flexible_base/flexible_2r_task.yaml", False),  # operational goal
    ("flexible_base/flexible_2r_reactionless.yaml", False)])  # the lifted base wrench
def test_the_stage_form_is_the_same_problem(path, uneven, rng):
    """IPOPT on the stage form ends where it ends on the collocation NLP (same J to 1e-8,
    measured <= 3e-9, IPOPT's tol; same knots to 1e-6): the change of variables and rows loses
    and adds nothing."""
    built = planner.build(PROBLEMS / path)
    if uneven:  # interval ends moved by up to 30% of a step
        N = built.problem.settings.intervals
        mesh = np.linspace(0.0, 1.0, N + 1)
        mesh[1:-1] += rng.uniform(-0.3, 0.3, N - 1) / N
        built = planner.ocp.pipeline.Problem(built.case, mesh=mesh)
    problem = built.problem
    reference, stage = CollocationNLP(problem, quiet=True), StageNLP(problem, quiet=True)
    a, b = _solved(reference, problem), _solved(stage, problem)
    assert a["stats"]["return_status"] == b["stats"]["return_status"] == "Solve_Succeeded"
    assert b["f"] == pytest.approx(a["f"], rel=1e-8, abs=1e-14)
    np.testing.assert_allclose(stage.unpack(b["w"])[0].pos, reference.unpack(a["w"])[0].pos,
                               atol=1e-6)


@pytest.mark.parametrize("path", ["benchmarks/p1_planar_3r.yaml",  # Hermite-Simpson: T^2
                                  "flexible_base/flexible_2r_reactionless.yaml"])  # the wrench
def test_the_stage_forms_assembled_derivatives_are_casadis(path, rng):
    """The stage form's Jacobian and Hessian, assembled from the per-point functions through a
    point map of degree 2 in T (Hessian scatter up to T^4), equal CasADi's on the whole graph
    to 1e-12, on an uneven mesh, at the duration built for and at 1.6 times it."""
    problem = planner.build(PROBLEMS / path).problem
    mesh = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, 8))])
    transcription = make_transcription(problem.settings.method, 8, mesh / mesh[-1])
    nlps = {d: StageNLP(problem, transcription, quiet=True, derivatives=d, compile=False)
            for d in ("structured", "casadi")}
    longer = dataclasses.replace(problem, duration=1.6 * problem.duration,
                                 duration_bounds=(1.6 * problem.duration,) * 2)
    w = initial_guess(nlps["casadi"], problem, problem.settings.warm_start, {})["w"]
    w = w + 0.01 * rng.normal(size=w.shape)
    lam = rng.normal(size=nlps["casadi"].g.shape[0])
    for solve_for in (problem, longer):
        out = {}
        for d, nlp in nlps.items():
            par = nlp.parameter_values(solve_for)
            out[d] = (nlp.solver.get_function("nlp_jac_g")(w, par)[1].full(),
                      np.triu(nlp.solver.get_function("nlp_hess_l")(w, par, 0.7, lam).full()))
        for structured, reference in zip(out["structured"], out["casadi"], strict=True):
            np.testing.assert_allclose(structured, reference,
                                       atol=1e-12 * max(1.0, np.abs(reference).max()))


def test_every_row_and_hessian_entry_lies_in_one_stage():
    """The stage order read from the derivatives' patterns: permuted, the Jacobian lies in the
    blocks [A B I; C D] of consecutive stages and the Hessian in the stages' diagonal blocks;
    the gap rows hold +1 on x_{k+1}."""
    problem = planner.build(PROBLEMS / "benchmarks/p1_planar_3r.yaml").problem
    nlp = StageNLP(problem, quiet=True)
    stages = nlp.stages
    assert problem.settings.intervals == stages.N and set(stages.nx) == {3 * nlp.layout.nv}
    jac, hess = nlp._derivative_options["jac_g"], nlp._derivative_options["hess_lag"]
    w, par = np.random.default_rng(1).normal(size=nlp.layout.size), nlp.parameter_values()
    J = np.array(jac(w, par)[1])[np.ix_(stages.rows, stages.columns)]
    H = np.array(hess(w, par, 1.0, np.ones(J.shape[0])))[np.ix_(stages.columns, stages.columns)]
    starts = np.cumsum([0] + [x + u for x, u in zip(stages.nx, stages.nu, strict=True)])
    row = 0
    for k in range(stages.N + 1):
        block = slice(starts[k], starts[k + 1])
        if k < stages.N:
            gap = J[row:row + stages.nx[k + 1]]
            np.testing.assert_array_equal(gap[:, starts[k + 1]:starts[k + 1] + stages.nx[k + 1]],
                                          np.eye(stages.nx[k + 1]))
            outside = np.delete(gap, np.r_[block, starts[k + 1]:starts[k + 1] + stages.nx[k + 1]],
                                axis=1)
            assert not outside.any()
            row += stages.nx[k + 1]
        path_rows = J[row:row + stages.ng[k]]
        assert not np.delete(path_rows, np.r_[block], axis=1).any()
        row += stages.ng[k]
        assert not np.delete(H[block], np.r_[block], axis=1).any()
    assert row == J.shape[0]


def test_what_the_stage_form_cannot_take_is_refused():
    """A free final time couples every stage, a torque smoothness term neighbouring ones:
    one-line errors naming solver.backend."""
    free = planner.build(PROBLEMS / "flexible_base/flexible_2r_free_time.yaml").problem
    with pytest.raises(InputError, match="fixed duration") as error:
        StageNLP(free, quiet=True)
    assert error.value.field == "solver.backend"
    case = load_case(PROBLEMS / "flexible_base/flexible_2r.yaml")
    case.objective.smoothness = 1e-3
    with pytest.raises(InputError, match="smoothness") as error:  # before any derivative
        planner.build(case, backend="fatrop", compile=True)
    assert error.value.field == "solver.backend"
