"""mim-solvers peer for ``planner bench peers``: CSQP, the constrained multiple-shooting SQP.

The same Crocoddyl shooting problem as ``peer_crocoddyl`` (planner's own Pinocchio model, the
same actuation, running costs and RK4 steps on planner's grid), but with the constraints hard:
the torque limits as bounds on the controls (a free base's passive controls fixed at zero) at
every node, and the rest-to-rest goal (active coordinates at the goal, at rest) as a terminal
equality, where FDDP needs a penalty. CSQP solves each SQP step's QP by ADMM on the Riccati
structure; its own stopping test (``termination_tolerance``, KKT residual) and QP tolerances at
their defaults, at most ``MAX_ITERATIONS`` (``SETTINGS``: the line search).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from planner.bench.peer_crocoddyl import (
    initial_guess,
    running_costs,
    shooting,
    shooting_result,
    terminal_costs,
)

MAX_ITERATIONS = 300
UNBOUNDED = 1e4  # the terminal state's free components: infinite bounds made CSQP diverge on P1
# CSQP at its defaults (filter line search), and where they do not converge its merit line
# search with the merit weights raised: at the defaults the full steps from the straight-line
# guess tore P1's gaps open (1.7 -> 330) and it diverged; the merit search stops short on P2
SETTINGS = {"defaults": {},
            "merit line search, mu 100": {"use_filter_line_search": False,
                                          "mu_dynamic": 100.0, "mu_constraint": 100.0}}


def build(spec: dict):
    import crocoddyl

    setup = shooting(crocoddyl, spec)
    system, state, actuation, nu, how = (setup.system, setup.state, setup.actuation, setup.nu,
                                         setup.how)
    nv = system.model.nv
    P, Q = system.passive_index, system.active_index
    T, N, lower, upper = setup.T, setup.N, setup.lower, setup.upper
    limits = crocoddyl.ConstraintModelManager(state, nu)
    limits.addConstraint("torque_limits", crocoddyl.ConstraintModelResidual(
        state, crocoddyl.ResidualModelControl(state, nu), lower, upper))
    x_goal = np.zeros(2 * nv)
    x_goal[Q] = spec["q_goal"]
    free = np.full(2 * nv, UNBOUNDED)
    free[Q] = free[nv + Q] = 0.0  # the active goal and rest, exactly
    goal = crocoddyl.ConstraintModelManager(state, nu)
    goal.addConstraint("goal", crocoddyl.ConstraintModelResidual(
        state, crocoddyl.ResidualModelState(state, x_goal, nu), -free, free))
    running = crocoddyl.DifferentialActionModelFreeFwdDynamics(
        state, actuation, running_costs(crocoddyl, state, system, spec["objective"], nu,
                                         setup.control_index), limits)
    terminal = crocoddyl.DifferentialActionModelFreeFwdDynamics(
        state, actuation, terminal_costs(crocoddyl, state, system, spec, nu, goal_penalty=False),
        goal)
    step = crocoddyl.RKType.four
    running_model = crocoddyl.IntegratedActionModelRK(running, step, T / N)
    terminal_model = crocoddyl.IntegratedActionModelRK(terminal, step, 0.0)
    x0 = np.zeros(2 * nv)
    x0[P] = spec.get("p_start", np.zeros(system.m))
    x0[Q] = spec["q_start"]
    problem = crocoddyl.ShootingProblem(x0, [running_model] * N, terminal_model)
    problem.nthreads = 1  # as for Crocoddyl: one thread is its best setting on 2 cores
    return system, problem, x0, nu, how


def solve(spec: dict, repeats: int = 5) -> dict:
    import importlib

    import pinocchio  # noqa: F401  (first: mim_solvers finds Boost through what it loaded)

    mim_solvers = importlib.import_module("mim_solvers")

    start = time.perf_counter()
    system, problem, x0, nu, how = build(spec)
    build_s = time.perf_counter() - start
    setting = "defaults"
    for setting in SETTINGS:  # the defaults; where they do not converge, the merit search
        solver = mim_solvers.SolverCSQP(problem)
        solver.with_callbacks = False
        for key, value in SETTINGS[setting].items():
            setattr(solver, key, value)
        times, converged = [], False
        for _ in range(max(1, repeats)):
            xs, us = initial_guess(spec, system, x0, nu)
            start = time.perf_counter()
            converged = solver.solve(xs, us, MAX_ITERATIONS, False)
            times.append(time.perf_counter() - start)
            if not converged:
                break
        if converged:
            break
    return {"peer": "mim-csqp-rk4" if setting == "defaults" else f"mim-csqp-rk4 ({setting})",
            "version": getattr(mim_solvers, "__version__", "?"),
            **shooting_result(spec, system, solver, nu, converged), "build_s": build_s,
            "solve_s": times, "setting": setting,
            "notes": f"{how}; torque limits and the terminal goal and rest as hard "
                     f"constraints; rk4 integration on the planner's grid; CSQP {setting}"}

if __name__ == "__main__":
    reps = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    with open(sys.argv[1]) as handle:
        print(json.dumps(solve(json.load(handle), reps)))
