"""Cost terms by name, and the terminal conditions of a planning problem.

Running terms (integrated by the scheme's quadrature over the collocation points; in the NLP
they are quadratic in the lifted torques and wrenches, see ``planner.nlp``):

- ``base_reaction``: w_f |f|^2 + w_m |n|^2 of the wrench [f; n] the arm exerts on the base (21);
- ``base_motion``: sum_i w_i pd_i^2, the passive rates;
- ``effort``: |tau|^2;  ``smoothness``: |tau'|^2 (finite differences between points);
- ``time``: T itself (free final time).

Terminal terms, functions of the final knot ``u = [pos_N; vel_N; p_eq]``:

- ``base_attitude``: |attitude(T) - attitude(0)|^2 of a free base (Euler angles);
- ``residual_vibration``: the passive energy left at T with the arm locked at the goal, about
  the locked-arm equilibrium: 1/2 p'^T H_p p' + V(p) - V(p_eq), V = springs + gravity. Without
  gravity p_eq = 0; with gravity p_eq is a variable constrained to K p_eq + g_p(p_eq, q_N) = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.problem import PlanningProblem

RUNNING_TERMS = ("base_reaction", "base_motion", "effort", "smoothness", "time")
TERMINAL_TERMS = ("base_attitude", "residual_vibration")


@dataclass
class Terminal:
    """Terminal cost terms and constraints as SX expressions of u = [pos_N; vel_N; p_eq]."""

    u: ca.SX
    terms: dict[str, ca.SX]
    constraints: ca.SX
    lower: np.ndarray
    upper: np.ndarray

    def function(self) -> ca.Function:
        cost = sum(self.terms.values()) if self.terms else ca.SX(0)
        return ca.Function("terminal", [self.u], [cost, self.constraints], ["u"], ["f", "g"])

    def terms_function(self) -> ca.Function:
        return ca.Function("terminal_terms", [self.u], list(self.terms.values()))


def terminal(problem: PlanningProblem, uses_equilibrium: bool) -> Terminal:
    system, weights = problem.system, problem.weights
    m, n = system.m, system.n
    nv = m + n
    u = ca.SX.sym("u", 2 * nv + (m if uses_equilibrium else 0))
    p_N, q_N, pd_N = u[:m], u[m:nv], u[nv:nv + m]
    p_eq = u[2 * nv:] if uses_equilibrium else ca.SX.zeros(m)
    pf = system.point_functions
    terms: dict[str, ca.SX] = {}
    if weights.base_attitude:
        rows = [system.passive_position(f"base_{d}") for d in system.base_rotation_dofs]
        change = p_N[rows] - ca.DM(problem.p_start[rows])
        terms["base_attitude"] = weights.base_attitude * ca.sumsqr(change)
    if weights.residual_vibration:
        terms["residual_vibration"] = weights.residual_vibration * pf.residual_energy(
            p_N, q_N, pd_N, p_eq)

    constraints, lower, upper = [], [], []
    goal = problem.task_goal
    if goal is not None:
        position, rotation = pf.end_effector(p_N, q_N)
        if goal.position is not None:
            error = (position - ca.DM(goal.position))[goal.position_rows]
            constraints.append(error)
            lower += [-goal.tolerance] * error.shape[0]
            upper += [goal.tolerance] * error.shape[0]
        if goal.rotation is not None:
            # sin(angle) * axis of R R_goal^T: the orientation error in world axes, the axes of
            # the Jacobians' angular rows that the components select; smooth, zero at the goal
            Re = ca.mtimes(rotation, ca.DM(goal.rotation).T)
            vee = 0.5 * ca.vertcat(Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1])
            error = vee[goal.rotation_rows]
            constraints.append(error)
            lower += [-goal.tolerance] * error.shape[0]
            upper += [goal.tolerance] * error.shape[0]
            if len(goal.rotation_rows) == 3:  # trace >= 1: within 90 degrees, not the flip
                constraints.append(ca.trace(Re))
                lower.append(1.0)
                upper.append(3.0)
    if uses_equilibrium:
        constraints.append(pf.equilibrium(p_eq, q_N))
        lower += [0.0] * m
        upper += [0.0] * m
    g = ca.vertcat(*constraints) if constraints else ca.SX(0, 1)
    return Terminal(u, terms, g, np.array(lower, dtype=float), np.array(upper, dtype=float))
