"""The HPIPM probe measures the stage form's QP itself: HPIPM, on the layout CasADi's interface
reads, finds the step IPOPT finds on the QP as transcribed (no timing is checked)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from support import PROBLEMS

from planner.bench import hpipm
from planner.case import load_case
from planner.ocp.pipeline import Problem
from planner.ocp.warm_start import initial_guess


@pytest.fixture(scope="module")
def qp():
    case = load_case(PROBLEMS / "benchmarks/p2_flexible_2r.yaml",
                     ["transcription.intervals=10", "solver.backend=fatrop"])
    return hpipm.stage_qp(Problem(case))


def test_the_layout_is_the_same_qp(qp):
    """Stage N's controls moved into its state (tied to copies) leave the QP's solution as it
    was: IPOPT's solutions of both agree, and the copies equal what they copy."""
    moved = hpipm.hpipm_layout(qp)
    c = qp.nu[-1]
    assert c > 0 and moved.nu[-1] == 0 and moved.nx[-1] == qp.nx[-1] + c
    assert len(moved.g) == len(qp.g) + c and moved.A.size1() == qp.A.size1() + c
    d, d_moved = hpipm.reference(qp), hpipm.reference(moved)
    x_N = len(qp.g) - c - qp.nx[-1]
    copies = d_moved[x_N:x_N + c]
    back = np.concatenate([d_moved[:x_N], d_moved[x_N + c:]])
    assert np.linalg.norm(back - d) <= 1e-10 * np.linalg.norm(d)  # measured 3e-16
    np.testing.assert_allclose(copies, d[-c:], atol=1e-10 * np.abs(d).max())


def test_hpipm_finds_the_reference_step(qp):
    """HPIPM against IPOPT (1e-12) on the same QP: 4e-9 relative measured at 10 intervals."""
    moved = hpipm.hpipm_layout(qp)
    d, stats, _ = moved.solve("hpipm", hpipm.hpipm_options(moved))
    assert stats["return_status"] == 0 or stats.get("success"), stats.get("return_status")
    d_ref = hpipm.reference(moved)
    assert np.linalg.norm(d - d_ref) <= 5e-8 * np.linalg.norm(d_ref)


def test_the_verdict_follows_the_ratio():
    def results(qp_ms: float) -> dict:
        grid = {"intervals": 50, "variables": 1, "rows": 1, "hpipm_iterations": 5,
                "hpipm_status": 0, "hpipm_mode": "robust",
                "qp_ms": qp_ms, "ms_per_hpipm_iteration": qp_ms / 5,
                "ipopt_ms_per_iteration": 2.0, "error": 1e-9, "error_default_bound": 1e-3}
        return {"machine": {"date": "d", "cores": 2, "casadi": "v"}, "bound": 1e4,
                "problems": {"P2": {"case": "c", "grids": [grid]}}}

    assert "is not faster per iteration" in hpipm.markdown(results(3.0))
    assert "may pay" in hpipm.markdown(results(1.0))
    unsolved = results(1.0)
    unsolved["problems"]["P2"]["grids"][0]["hpipm_status"] = 1
    text = hpipm.markdown(unsolved)
    assert "may pay" not in text and "1 of 1 QPs unsolved" in text


def test_the_qp_is_the_nlps_linearization(qp):
    """Checked against the NLP's own f and g, not the QP's assembly: along a step d (in the
    stage order), g(w0 + t d) - g(w0) -> t A d and f(w0 + t d) - f(w0) -> t g'd, and the rows'
    bounds are lbg - g(w0): IPOPT's QP step makes the linearized rows feasible."""
    case = load_case(PROBLEMS / "benchmarks/p2_flexible_2r.yaml",
                     ["transcription.intervals=10", "solver.backend=fatrop"])
    built = Problem(case)
    nlp, problem = built.nlp, built.problem
    stages = nlp.stages
    w0 = np.clip(initial_guess(nlp, problem, problem.settings.warm_start, {})["w"],
                 *nlp.variable_bounds(problem))
    fg = ca.Function("fg", [nlp.w, nlp.parameters.mx], [nlp._nlp["f"], nlp.g])
    par = nlp.parameter_values(problem)
    f0, g0 = (np.array(v).ravel() for v in fg(w0, par))
    d = hpipm.reference(qp)
    step = np.empty_like(d)
    step[stages.columns] = d  # back to the NLP's order
    lbg, ubg = nlp.constraint_bounds(problem)
    A = np.array(ca.densify(qp.A))
    for t in (1e-4, 1e-5):  # the difference quotients' error: 0.08 t (g) and 0.18 t (f)
        f1, g1 = (np.array(v).ravel() for v in fg(w0 + t * step, par))
        assert np.abs((g1 - g0)[stages.rows] / t - A @ d).max() <= t * np.abs(A @ d).max()
        assert abs((f1 - f0)[0] / t - qp.g @ d) <= t * abs(qp.g @ d)
    linear = g0 + (A @ d)[np.argsort(stages.rows)]  # g0 itself violates them by 2.2
    assert np.all(linear >= lbg - 1e-9) and np.all(linear <= ubg + 1e-9)  # 2e-15 measured
