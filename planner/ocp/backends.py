"""Structure-exploiting solvers of the stage-form NLP (``planner.ocp.stage``).

``fatrop`` (Vanroye et al.; an interior-point method like IPOPT's, with a Riccati recursion in
place of a sparse LDL^T of the KKT system), through CasADi's ``nlpsol`` plugin in its manual
structure mode: the decision vector and the rows in stage order, gap rows x_{k+1} - F(x_k, u_k).

CasADi's plugin has no ``jac_g`` or ``hess_lag`` option; it builds ``nlp_jac_g`` and
``nlp_hess_l`` from the NLP's graph unless its function cache already holds functions of those
names (the ``cache`` option), so the structured derivatives of the IPOPT backend (per-point
functions, compiled where they are) go in there, permuted to the stage order; fatrop's Hessian
output is the full symmetric matrix with the Lagrangian's gradient beside it.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from planner.case import fatrop_options_fault
from planner.errors import InputError

BACKENDS = ("ipopt", "fatrop")

FATROP_DEFAULTS: dict[str, Any] = {
    # IPOPT's tol 1e-8 leaves J within 5e-11 of the optimum (P3); fatrop's 1e-8 within 2e-6,
    # its 1e-10 within 5e-11 (`tests/ocp/test_backends.py` holds J to 1e-6 on the library)
    "tol": 1e-10,
    "max_iter": 1000,
    # started at the warm start: from fatrop's 1e-1, P2 ends in another local optimum (J
    # 7.2e-4 against 5.4e-4); from 1e-8 long_reach_6r does (+1.2e-5) and flexible_2r_vibrating
    # takes 725 iterations (33 from 1e-6), though P3 (Hermite-Simpson) takes 11 against 17
    "mu_init": 1e-6,
}

# fatrop's own return flag, as the plan's solver status (IPOPT's words where they exist:
# ``planner.ocp.plan`` reads them the same way, an acceptable stop goes through the gate)
FATROP_STATUS = {0: "Solve_Succeeded", 1: "Maximum_Iterations_Exceeded",
                 2: "Solved_To_Acceptable_Level", 3: "Infeasible_Problem_Detected",
                 4: "fatrop_line_search_failed", 5: "fatrop_step_computation_failed",
                 6: "fatrop_unknown_failure"}


class FatropSolver:
    """fatrop on a ``StageNLP``, called as CasADi's nlpsol is (``x0, p, lbx, ubx, lbg, ubg``)
    in the parent's order, returning the same dict (x, f, g, lam_g, lam_x)."""

    def __init__(self, nlp, options: dict[str, Any], quiet: bool) -> None:
        self.label = nlp.problem.label
        fault = fatrop_options_fault(options)  # the API's options, as a case file's
        if fault:
            raise InputError(fault[1], file=self.label, field=f"solver.fatrop.{fault[0]}")
        stages = nlp.stages
        self.columns, self.rows = stages.columns, stages.rows
        self._inverse_columns = np.argsort(self.columns)
        self._inverse_rows = np.argsort(self.rows)
        n, n_p, m = nlp.layout.size, nlp.parameters.size, nlp.g.shape[0]
        S, P = ca.MX.sym("s", n), ca.MX.sym("p", n_p)
        w = S[self._inverse_columns.tolist()]
        columns, rows = self.columns.tolist(), self.rows.tolist()
        derivatives = nlp._derivative_options
        # f and g as separate calls: CasADi's nlp_f, nlp_grad_f then evaluate f alone (one
        # call of both made them 30-70x slower on P3)
        f = ca.Function("f", [nlp.w, nlp.parameters.mx], [nlp._nlp["f"]])(w, P)
        g = ca.Function("g", [nlp.w, nlp.parameters.mx], [nlp.g])(w, P)[rows]
        cache = {}
        if "jac_g" in derivatives:  # the structured derivatives, in stage order
            _, J_w = derivatives["jac_g"](w, P)
            sigma, lam = ca.MX.sym("sigma"), ca.MX.sym("lam", m)
            H_w = derivatives["hess_lag"](w, P, sigma, lam[self._inverse_rows.tolist()])
            J_s = J_w[rows, columns]
            cache = {
                "nlp_jac_g": ca.Function("nlp_jac_g", [S, P], [g, J_s], ["x", "p"],
                                         ["g", "jac_g_x"]),
                "nlp_hess_l": ca.Function(
                    "nlp_hess_l", [S, P, sigma, lam],
                    # one reverse sweep of the graph: half the time of J^T lambda by J
                    [ca.jtimes(ca.vertcat(f, g), S, ca.vertcat(sigma, lam), True),
                     ca.triu2symm(H_w)[columns, columns]],
                    ["x", "p", "lam_f", "lam_g"], ["grad_gamma_x", "hess_gamma_x_x"])}
        settings = {**FATROP_DEFAULTS, **options, "print_level": 0 if quiet else 5}  # IPOPT's 5
        if "print_level" in options:
            settings["print_level"] = options["print_level"]
        self.solver = ca.nlpsol("planner_fatrop", "fatrop", {"x": S, "p": P, "f": f, "g": g}, {
            "structure_detection": "manual", "N": stages.N, "nx": stages.nx, "nu": stages.nu,
            "ng": stages.ng, "expand": not cache, "print_time": False, "cache": cache,
            "fatrop": settings})
        self._check_hessian(stages)

    def _check_hessian(self, stages) -> None:
        """Every Hessian entry in a stage's block: CasADi's plugin drops any other silently."""
        H = self.solver.get_function("nlp_hess_l").sparsity_out(1)
        bounds = np.cumsum([0] + [x + u for x, u in zip(stages.nx, stages.nu, strict=True)])
        stage = np.searchsorted(bounds, np.arange(bounds[-1]), side="right") - 1
        r, c = (np.array(v, dtype=int) for v in H.get_triplet())
        if np.any(stage[r] != stage[c]):
            raise AssertionError("the stage form's Hessian couples stages")

    def __call__(self, *, x0, p, lbx, ubx, lbg, ubg) -> dict:
        cols, rows = self.columns, self.rows
        try:
            result = self.solver(x0=np.asarray(x0)[cols], p=p, lbx=np.asarray(lbx)[cols],
                                 ubx=np.asarray(ubx)[cols], lbg=np.asarray(lbg)[rows],
                                 ubg=np.asarray(ubg)[rows])
        except RuntimeError as error:  # fatrop reads its options at the solve
            detail = str(error).strip().splitlines()[-1]
            if "option" not in detail.lower() and "generic_type" not in str(error):
                raise
            raise InputError(f"fatrop rejected the options: {detail.split(': ', 1)[-1]}",
                             file=self.label, field="solver.fatrop") from None
        x = np.array(result["x"]).ravel()[self._inverse_columns]
        return {"x": x, "f": result["f"],
                "g": np.array(result["g"]).ravel()[self._inverse_rows],
                "lam_g": np.array(result["lam_g"]).ravel()[self._inverse_rows],
                "lam_x": np.array(result["lam_x"]).ravel()[self._inverse_columns]}

    def stats(self) -> dict:
        stats = dict(self.solver.stats())
        fatrop = stats.pop("fatrop", {})
        stats.update({f"fatrop_{k}": v for k, v in fatrop.items()})
        flag = int(fatrop.get("return_flag", -1))
        stats["return_status"] = FATROP_STATUS.get(flag, f"fatrop_flag_{flag}")
        stats["backend"] = "fatrop"
        return stats
