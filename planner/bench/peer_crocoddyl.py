"""Crocoddyl peer for ``planner bench peers``: BoxFDDP on the same Pinocchio model.

The model is the planner's own assembled Pinocchio model (virtual base joints above the URDF
root), so both tools see identical dynamics. Under-actuation is an actuation model: the passive
coordinates get ``F_p = -K p - D p'`` (zero for a free base), the active joints the controls.
For a free base (no spring) the actuation is Crocoddyl's ``ActuationModelFull`` with zero-width
control bounds on the passive coordinates, all in C++; with springs it is a Python
``ActuationModelAbstract``. Closest equivalent costs (Crocoddyl's quadratic costs are
``1/2 w r^2``, so weights are doubled): running ``base_motion`` and ``effort`` as weighted state
and control residuals; ``residual_vibration`` as a terminal state cost
``1/2 (K p^2 + H_p p'^2)`` with H_p at the goal; and the rest-to-rest goal (active
coordinates at the goal, at rest), which FDDP cannot impose exactly, as a heavy terminal
penalty. Integrator: RK4 (or Euler), the planner's time grid (N intervals of T/N).
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass

import numpy as np

GOAL_WEIGHT = 1e5  # terminal penalty on the active goal and rest: Crocoddyl's "constraint"


def system_of(spec: dict):
    from planner.case import case_from_dict
    from planner.model.urdf import build_system

    base = spec["base"]
    model = {"urdf": spec["urdf"], "base": {"type": base["type"], "dofs": base["dofs"]},
             "gravity": spec.get("gravity", [0.0, 0.0, 0.0])}
    if base["type"] == "flexible":
        model["base"]["stiffness"] = base["stiffness"]
        model["base"]["damping"] = base["damping"]
    return build_system(case_from_dict({"name": spec["name"], "model": model}))


def actuation_model(crocoddyl, state, system):
    nv = system.model.nv
    P, Q = system.passive_index, system.active_index
    if not np.any(system.stiffness) and not np.any(system.damping):
        how = "full actuation, passive controls boxed to 0"
        return crocoddyl.ActuationModelFull(state), nv, how

    class PassiveSprings(crocoddyl.ActuationModelAbstract):
        """tau = S u on the active joints, F_p = -K p - D p' on the passive ones."""

        def __init__(self):
            crocoddyl.ActuationModelAbstract.__init__(self, state, len(Q))
            self.S = np.zeros((nv, len(Q)))
            self.S[Q, np.arange(len(Q))] = 1.0
            self.dx = np.zeros((nv, 2 * nv))
            self.dx[np.ix_(P, P)] = -system.stiffness
            self.dx[np.ix_(P, nv + P)] = -system.damping

        def calc(self, data, x, u=None):
            tau = np.zeros(nv)
            if u is not None:
                tau[Q] = u
            tau[P] = -system.stiffness @ x[P] - system.damping @ x[nv + P]
            data.tau[:] = tau

        def calcDiff(self, data, x, u=None):
            data.dtau_dx[:, :] = self.dx
            data.dtau_du[:, :] = self.S

        def commands(self, data, x, tau):
            data.u[:] = tau[Q]

    return PassiveSprings(), len(Q), "Python actuation model with the base spring-damper"


@dataclass(frozen=True)
class Shooting:
    """What a Crocoddyl shooting problem of the spec is built on: the system, its state and
    actuation models (``nu`` controls), the grid, the active joints' control columns and the
    torque limits as control bounds (zero-width on a free base's passive controls)."""

    system: object
    state: object
    actuation: object
    nu: int
    how: str
    T: float
    N: int
    columns: list[int]  # column of u for active joint i
    lower: np.ndarray
    upper: np.ndarray

    def control_index(self, i: int) -> int:
        return self.columns[i]


def shooting(crocoddyl, spec: dict) -> Shooting:
    system = system_of(spec)
    state = crocoddyl.StateMultibody(system.model)
    actuation, nu, how = actuation_model(crocoddyl, state, system)
    Q = system.active_index
    columns = [int(Q[i]) if nu == system.model.nv else i for i in range(system.n)]
    lower, upper = np.zeros(nu), np.zeros(nu)
    lower[columns] = -np.asarray(spec["torque_limit"], dtype=float)
    upper[columns] = np.asarray(spec["torque_limit"], dtype=float)
    return Shooting(system, state, actuation, nu, how, float(spec["duration"]),
                    int(spec["intervals"]), columns, lower, upper)


def build(spec: dict, integrator: str = "rk4"):
    import crocoddyl

    setup = shooting(crocoddyl, spec)
    system, state, actuation, nu, how = (setup.system, setup.state, setup.actuation, setup.nu,
                                         setup.how)
    nv = system.model.nv
    P, Q = system.passive_index, system.active_index
    T, N, lower, upper = setup.T, setup.N, setup.lower, setup.upper
    running = running_costs(crocoddyl, state, system, spec["objective"], nu,
                            setup.control_index)
    terminal = terminal_costs(crocoddyl, state, system, spec, nu)

    def dynamics(costs):
        dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, costs)
        dam.u_lb, dam.u_ub = lower, upper
        return dam

    if integrator == "rk4":
        def integrate(dam, step):
            return crocoddyl.IntegratedActionModelRK(dam, crocoddyl.RKType.four, step)
    else:
        def integrate(dam, step):
            return crocoddyl.IntegratedActionModelEuler(dam, step)

    running_model = integrate(dynamics(running), T / N)
    terminal_model = integrate(dynamics(terminal), 0.0)
    x0 = np.zeros(2 * nv)
    x0[P] = spec.get("p_start", np.zeros(system.m))
    x0[Q] = spec["q_start"]
    problem = crocoddyl.ShootingProblem(x0, [running_model] * N, terminal_model)
    # one thread: on this 2-core machine Crocoddyl's OpenMP split of the 50 nodes makes every
    # calc/calcDiff about 10x slower (thread synchronisation), so one is its best setting
    problem.nthreads = 1
    return system, problem, x0, nu, how


def running_costs(crocoddyl, state, system, objective: dict, nu: int, control_index):
    """base_motion (passive rates) and effort, as Crocoddyl residual costs."""
    nv, P = system.model.nv, system.passive_index
    running = crocoddyl.CostModelSum(state, nu)
    motion = objective.get("base_motion", {})
    if motion:
        w = np.zeros(2 * nv)
        for name, weight in motion.items():
            w[nv + P[system.passive.index(name)]] = 2.0 * weight
        running.addCost("base_motion", crocoddyl.CostModelResidual(
            state, crocoddyl.ActivationModelWeightedQuad(w),
            crocoddyl.ResidualModelState(state, np.zeros(2 * nv), nu)), 1.0)
    effort = objective.get("effort", 0.0)
    if effort:
        wu = np.zeros(nu)
        wu[[control_index(i) for i in range(system.n)]] = 2.0 * effort
        running.addCost("effort", crocoddyl.CostModelResidual(
            state, crocoddyl.ActivationModelWeightedQuad(wu),
            crocoddyl.ResidualModelControl(state, nu)), 1.0)
    return running


def terminal_costs(crocoddyl, state, system, spec: dict, nu: int, goal_penalty: bool = True):
    """The goal and rest as a stiff penalty (Crocoddyl's "constraint"; not for a solver that
    imposes it), and the residual vibration energy (quadratic about p = 0 with the goal's
    H_p)."""
    import pinocchio as pin

    model, objective = system.model, spec["objective"]
    nv, P, Q = model.nv, system.passive_index, system.active_index
    x_goal = np.zeros(2 * nv)
    x_goal[Q] = spec["q_goal"]
    terminal = crocoddyl.CostModelSum(state, nu)
    w_goal = np.zeros(2 * nv)
    w_goal[Q] = w_goal[nv + Q] = 2.0 * GOAL_WEIGHT
    if goal_penalty:
        terminal.addCost("goal", crocoddyl.CostModelResidual(
            state, crocoddyl.ActivationModelWeightedQuad(w_goal),
            crocoddyl.ResidualModelState(state, x_goal, nu)), 1.0)
    if objective.get("residual_vibration"):
        data = model.createData()
        M = pin.crba(model, data, system.full_configuration(spec.get("p_start", np.zeros(
            system.m)), spec["q_goal"]))
        H_p = M[np.ix_(P, P)]
        w_vib = np.zeros(2 * nv)
        w_vib[P] = np.diag(system.stiffness)
        w_vib[nv + P] = np.diag(H_p)
        terminal.addCost("residual_vibration", crocoddyl.CostModelResidual(
            state, crocoddyl.ActivationModelWeightedQuad(objective["residual_vibration"] * w_vib),
            crocoddyl.ResidualModelState(state, np.zeros(2 * nv), nu)), 1.0)
    return terminal


def initial_guess(spec: dict, system, x0, nu):
    """The same guess as Drake's and planner's ``linear``: the active coordinates straight from
    start to goal with their constant rates, the passive ones held at their start, zero
    controls. (From the start state held, FDDP took 2-30x longer and, with RK4 on P1, found a
    motion that exploits its 0.1 s step: joint rates of 16 rad/s.)"""
    N, T = int(spec["intervals"]), float(spec["duration"])
    nv = system.model.nv
    Q = system.active_index
    q0, qT = np.asarray(spec["q_start"], dtype=float), np.asarray(spec["q_goal"], dtype=float)
    xs = []
    for k in range(N + 1):
        x = x0.copy()
        x[Q] = q0 + (k / N) * (qT - q0)
        x[nv + Q] = (qT - q0) / T
        xs.append(x)
    return xs, [np.zeros(nu) for _ in range(N)]


def solve(spec: dict, repeats: int = 5, integrator: str = "rk4") -> dict:
    import crocoddyl

    start = time.perf_counter()
    system, problem, x0, nu, how = build(spec, integrator)
    solver = crocoddyl.SolverBoxFDDP(problem)
    build_s = time.perf_counter() - start
    times, converged = [], False
    for _ in range(max(1, repeats)):
        xs, us = initial_guess(spec, system, x0, nu)
        start = time.perf_counter()
        converged = solver.solve(xs, us, 1000, False)
        times.append(time.perf_counter() - start)
    return {"peer": f"crocoddyl-boxfddp-{integrator}",
            "version": getattr(crocoddyl, "__version__", "?"),
            **shooting_result(spec, system, solver, nu, converged), "build_s": build_s,
            "solve_s": times,
            "notes": f"{how}; the active goal and rest as a terminal penalty (weight "
                     f"{GOAL_WEIGHT:g}); {integrator} integration on the planner's grid"}


def shooting_result(spec: dict, system, solver, nu: int, converged: bool) -> dict:
    """A shooting solver's plan as the peers report it: status, iterations, cost, and the knot
    trajectory (times, q, q', p, p', the zero-order-hold torques, the last repeated at T)."""
    nv = system.model.nv
    P, Q = system.passive_index, system.active_index
    X, U = np.array(solver.xs), np.array(solver.us)
    tau = U[:, Q] if nu == nv else U
    tau = np.vstack([tau, tau[-1:]])
    T, N = float(spec["duration"]), int(spec["intervals"])
    return {"status": "converged" if converged else "not converged",
            "success": bool(converged), "iterations": int(solver.iter),
            "objective": float(solver.cost), "t": np.linspace(0.0, T, N + 1).tolist(),
            "q": X[:, Q].tolist(), "qd": X[:, nv + Q].tolist(),
            "p": X[:, P].tolist(), "pd": X[:, nv + P].tolist(), "tau": tau.tolist(),
            "control": "zero-order hold"}


if __name__ == "__main__":
    spec_path = sys.argv[1]
    reps = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    method = sys.argv[3] if len(sys.argv) > 3 else "rk4"
    with open(spec_path) as handle:
        print(json.dumps(solve(json.load(handle), reps, method)))
