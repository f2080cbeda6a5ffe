"""The ``Plan``: a solved NLP read back as a motion, its independent replay, and its verdict.

A replay that contradicts the plan can never leave it ``optimal``: ``verify`` replays it
(``planner.replay``, numeric Pinocchio and its own integrator, never the NLP) and downgrades
the status to ``unverified`` when any check of the gate fails (``planner.ocp.verification``:
passive motion and rates, each objective term, the limits between knots, the torques).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.ocp.problem import PlanningProblem, goal_error
from planner.ocp.transcription import Transcription
from planner.ocp.verification import Check, baseline_replay, verification
from planner.replay.simulate import Replay, replay
from planner.trajectory import Trajectory

VERIFIED = ("optimal", "acceptable")
IPOPT_STATUS = {
    "Solve_Succeeded": "optimal",
    "Solved_To_Acceptable_Level": "acceptable",
    "Infeasible_Problem_Detected": "infeasible",
}


@dataclass
class Plan:
    """A planned motion, its replay and its verdict."""

    problem: PlanningProblem
    transcription: Transcription
    status: str
    ipopt_status: str
    iterations: int
    build_time_s: float
    solve_time_s: float
    trajectory: Trajectory  # all coordinates, passive first
    tau: np.ndarray  # at the collocation points (knots, then midpoints)
    objective: dict[str, float]
    warm_start: dict
    solver_stats: dict
    p_equilibrium: np.ndarray | None = None
    replay: Replay | None = None
    metrics: dict = field(default_factory=dict)
    attempts: list[dict] = field(default_factory=list)
    replay_time_s: float = 0.0
    case: Any = None  # the case this plan solves (as validated), for its record
    verification: dict[str, Check] = field(default_factory=dict)  # the gate's checks
    refinement: dict = field(default_factory=dict)  # requested grid, refinements, why it ended
    multipliers: Any = field(default=None, repr=False)  # IPOPT's, for a refinement's start

    @property
    def failed_checks(self) -> list[str]:
        return [name for name, check in self.verification.items() if not check.ok]

    @property
    def system(self):
        return self.problem.system

    @property
    def verified(self) -> bool:
        return self.status in VERIFIED

    @property
    def duration(self) -> float:
        return float(self.trajectory.t[-1])

    def active_trajectory(self) -> Trajectory:
        return self.trajectory.columns(slice(self.system.m, None))

    def knots(self, name: str) -> np.ndarray:
        """Knot values of q, qd, qdd, p, pd, pdd (rows = knots)."""
        m, tr = self.system.m, self.trajectory
        block = {"q": tr.pos, "p": tr.pos, "qd": tr.vel, "pd": tr.vel, "qdd": tr.acc,
                 "pdd": tr.acc}[name]
        return block[:, m:] if name.startswith("q") else block[:, :m]

    def midpoints(self) -> dict[str, np.ndarray] | None:
        """Hermite-Simpson midpoint values (rows = intervals)."""
        if not self.transcription.has_midpoints:
            return None
        tr, m = self.trajectory, self.system.m
        K = self.transcription.intervals + 1
        h = self.transcription.steps(self.duration)
        ends = (tr.pos[:-1], tr.vel[:-1], tr.acc[:-1], tr.pos[1:], tr.vel[1:], tr.acc[1:])
        pos_c, vel_c = self.transcription.midpoint_state(*ends, h)
        return {"t": 0.5 * (tr.t[:-1] + tr.t[1:]), "q": pos_c[:, m:], "qd": vel_c[:, m:],
                "qdd": tr.mid_acc[:, m:], "p": pos_c[:, :m], "pd": vel_c[:, :m],
                "pdd": tr.mid_acc[:, :m], "tau": self.tau[K:]}

    def sample(self, name: str, grid: np.ndarray | None = None) -> np.ndarray:
        """A planned quantity on a time grid (default: the knots), through the plan's
        interpolant: q, qd, qdd, p, pd, pdd (rows = times) or tau (linear between points)."""
        grid = self.trajectory.t if grid is None else np.asarray(grid, dtype=float)
        if name == "tau":
            times = self.transcription.point_times(self.duration)
            order = np.argsort(times)
            return np.column_stack([np.interp(grid, times[order], self.tau[order, j])
                                    for j in range(self.tau.shape[1])])
        pos, vel, acc = self.trajectory.interpolate(grid)
        m = self.system.m
        block = {"q": pos, "p": pos, "qd": vel, "pd": vel, "qdd": acc, "pdd": acc}
        if name not in block:
            raise KeyError(f"unknown quantity '{name}' (q, qd, qdd, p, pd, pdd, tau)")
        values = block[name]
        return values[:, m:] if name.startswith("q") else values[:, :m]


def make_plan(nlp, raw: dict, warm: dict, problem: PlanningProblem | None = None) -> Plan:
    """The solver's raw result (``CollocationNLP.solve``) read back as a Plan (not verified)."""
    problem = problem or nlp.problem
    stats = raw["stats"]
    traj, tau, _, p_eq = nlp.unpack(raw["w"], problem)
    ipopt_status = str(stats.get("return_status", "unknown"))
    status = IPOPT_STATUS.get(ipopt_status, "failed")
    solver_stats = {k: v for k, v in stats.items()
                    if isinstance(v, (int, float, str, bool)) and not k.startswith("_")}
    solver_stats["objective"] = raw["f"]
    solver_stats["derivatives"] = nlp.derivatives
    solver_stats["compiled"] = nlp.compiled
    return Plan(problem=problem, transcription=nlp.transcription, status=status,
                ipopt_status=ipopt_status, iterations=int(stats.get("iter_count", 0)),
                build_time_s=nlp.build_time, solve_time_s=raw["solve_time"], trajectory=traj,
                tau=tau, objective={"total": raw["f"], **raw["terms"]},
                warm_start=warm, solver_stats=solver_stats, p_equilibrium=p_eq,
                multipliers=raw.get("multipliers"))


def verify(plan: Plan, extra: float = 3.0, cache: dict | None = None) -> Plan:
    """Replay the plan, set its metrics, its checks (``verification``) and its status (never
    ``optimal`` when a check fails); ``cache`` keeps the baseline replays by task."""
    problem = plan.problem
    m = problem.system.m
    mids = plan.midpoints()
    start = time.perf_counter()
    result = replay(problem.system, plan.active_trajectory(), problem.p_start,
                    problem.pd_start, plan_p=plan.knots("p"),
                    plan_mid_p=None if mids is None else mids["p"], extra=extra)
    plan.replay = result
    plan.replay_time_s = time.perf_counter() - start
    q_T = plan.knots("q")[-1]
    plan.metrics = result.metrics(problem.system, goal_error(problem, q_T, result.p[-1]
                                                             if m else np.zeros(0)))
    q_goal = problem.q_goal if problem.q_goal is not None else q_T

    def baseline():
        return baseline_replay(plan, q_goal, extra, cache)

    plan.verification = verification(plan, result, baseline)
    plan.replay_time_s = time.perf_counter() - start
    if plan.status in VERIFIED and plan.failed_checks:
        plan.status = "unverified"
    return plan
