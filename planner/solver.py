"""NLP assembly, warm start, IPOPT, and the verified ``Plan``.

``CollocationNLP(problem, transcription)`` builds the nonlinear program once (per-point
functions of the system mapped over the collocation points, the scheme's linear defects, the
bounds) and can then be solved repeatedly from different initial guesses. ``solve(case)`` is the
whole job: build, warm-start, solve, replay (``planner.simulate``), and report a status that a
replay which contradicts the plan can never make ``optimal``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.case import Case, load_case
from planner.errors import InputError
from planner.integrate import dopri5
from planner.nlp import CollocationNLP
from planner.problem import PlanningProblem, build_problem, static_equilibrium
from planner.reactionless import JointPath, reactionless_path
from planner.simulate import NumericDynamics, Replay, replay
from planner.system import build_system
from planner.transcription import Trajectory, Transcription, make_transcription

VERIFIED = ("optimal", "acceptable")
IPOPT_STATUS = {
    "Solve_Succeeded": "optimal",
    "Solved_To_Acceptable_Level": "acceptable",
    "Infeasible_Problem_Detected": "infeasible",
}


# -- warm starts -------------------------------------------------------------------------------


def goal_configuration(problem: PlanningProblem) -> np.ndarray:
    """The active goal: task.goal, or for an operational goal a numeric IK solution
    (Levenberg-Marquardt on the selected components from the start, passive coordinates at
    their start, steps capped and kept within the joint limits)."""
    if problem.q_goal is not None:
        return problem.q_goal
    import pinocchio as pin

    system, goal = problem.system, problem.task_goal
    model, data = system.model, system.model.createData()
    rows = list(goal.position_rows) + [3 + r for r in goal.rotation_rows]

    def error(q):
        x = system.full_configuration(problem.p_start, q)
        pin.framesForwardKinematics(model, data, x)
        oMf = data.oMf[system.frame_id]
        parts = []
        if goal.position is not None:
            parts.append((oMf.translation - goal.position)[goal.position_rows])
        if goal.rotation is not None:
            parts.append(pin.log3(oMf.rotation @ goal.rotation.T)[goal.rotation_rows])
        return np.concatenate(parts), x

    q, damping = problem.q_start.copy(), 1e-3
    e, x = error(q)
    for _ in range(500):
        if np.abs(e).max() < 1e-10:
            break
        J = pin.computeFrameJacobian(model, data, x, system.frame_id, pin.LOCAL_WORLD_ALIGNED)
        Jq = J[rows][:, system.active_index]
        step = Jq.T @ np.linalg.solve(Jq @ Jq.T + damping * np.eye(len(rows)), -e)
        step *= min(1.0, 0.2 / max(np.abs(step).max(), 1e-300))
        q_new = np.clip(q + step, problem.position_lower, problem.position_upper)
        e_new, x_new = error(q_new)
        if np.linalg.norm(e_new) < np.linalg.norm(e):
            q, e, x, damping = q_new, e_new, x_new, max(damping / 3, 1e-9)
        else:
            damping *= 5
            if damping > 1e6:
                break
    return q


def warm_start(problem: PlanningProblem, transcription: Transcription, spec, q_goal=None):
    """The initial guess of ``spec.kind``: (trajectory, torques and base wrenches at the
    collocation points) or None, and a description of what it was."""
    info: dict[str, Any] = {"kind": spec.kind}
    if spec.kind == "none":
        return None, info
    q_goal = goal_configuration(problem) if q_goal is None else q_goal
    T = problem.duration
    system = problem.system
    if spec.kind == "linear":
        return linear_guess(problem, transcription, q_goal, T), info
    # the law's path and the passive motion under it depend on neither the grid nor the
    # weights: computed once per problem (like the per-point derivatives, once per system)
    key = ("reactionless", spec.null_space, spec.gain, np.asarray(q_goal).tobytes(), T)
    if key not in problem.cache:
        law = reactionless_path(system, problem.q_start, q_goal, problem.p_start, T,
                                null_space=spec.null_space, gain=spec.gain, rtol=1e-7)
        problem.cache[key] = (law, passive_motion(problem, law.path, T))
    law, passive = problem.cache[key]
    info.update({"gain": spec.gain, **law.describe()})
    return fill_passive(problem, transcription, law.path, T, passive), info


def linear_guess(problem: PlanningProblem, transcription: Transcription, q_goal, T: float):
    """Straight interpolation: the active coordinates linear in time from start to goal, the
    passive ones held at their start; rates and accelerations those of the interpolation, the
    torques and wrench of that (inconsistent) state."""
    times = transcription.point_times(T)
    n_points = len(times)
    s = (times / T)[:, None]
    q = problem.q_start + s * (q_goal - problem.q_start)
    qd = np.repeat(((q_goal - problem.q_start) / T)[None], n_points, axis=0)
    qdd = np.zeros_like(q)
    p = np.repeat(problem.p_start[None], n_points, axis=0)
    pd = np.zeros_like(p)
    return _trajectory(problem, transcription, times, p, q, pd, qd, np.zeros_like(p), qdd)


def passive_motion(problem: PlanningProblem, path: JointPath, T: float):
    """The passive states [p, p'] that the passive dynamics produce under an active path, from
    the passive start, as a function of time (held at the start where the integration fails)."""
    y0 = np.concatenate([problem.p_start, problem.pd_start])

    def held(t):
        return np.tile(y0, (len(np.atleast_1d(t)), 1))

    if not problem.system.m:
        return held
    rhs = NumericDynamics(problem.system).passive_ode(path.at)
    try:  # a guess, not a replay: loose tolerances
        return dopri5(rhs, 0.0, y0, T, rtol=1e-5, atol=1e-8)
    except RuntimeError:
        return held


def fill_passive(problem: PlanningProblem, transcription: Transcription, path: JointPath,
                 T: float, passive=None):
    """Knot (and midpoint) values of an active path, with the passive states that the passive
    dynamics produce under it (``passive_motion``, computed here unless given); and the joint
    torques and base wrenches at the collocation points."""
    system = problem.system
    m = system.m
    times = transcription.point_times(T)
    q, qd, qdd = path(times)
    if m:
        y = (passive or passive_motion(problem, path, T))(times)
        if not np.all(np.isfinite(y)):
            y = np.tile(np.concatenate([problem.p_start, problem.pd_start]), (len(times), 1))
        p, pd = y[:, :m], y[:, m:]
        points = _points(p, q, pd, qd, np.zeros_like(p), qdd)
        pf = system.point_functions
        pdd = np.array(pf.mapped(pf.passive_acceleration, len(times))(points)).T
    else:
        p = pd = pdd = np.zeros((len(times), 0))
    return _trajectory(problem, transcription, times, p, q, pd, qd, pdd, qdd)


def _trajectory(problem, transcription, times, p, q, pd, qd, pdd, qdd):
    """Point values (knots, then midpoints) as a Trajectory plus torques and base wrenches."""
    N1 = transcription.intervals + 1
    pos, vel, accel = np.hstack([p, q]), np.hstack([pd, qd]), np.hstack([pdd, qdd])
    pf = problem.system.point_functions
    constraint = pf.mapped(pf.constraint(True), len(times))
    _, tau, wrench = constraint(_points(p, q, pd, qd, pdd, qdd))
    traj = Trajectory(t=times[:N1], pos=pos[:N1], vel=vel[:N1], acc=accel[:N1],
                      mid_acc=accel[N1:] if transcription.has_midpoints else None)
    return traj, np.array(tau).T, np.array(wrench).T


def _points(p, q, pd, qd, pdd, qdd) -> np.ndarray:
    """Point values (rows = points) as the columns z = [p; q; pd; qd; pdd; qdd] of the
    per-point functions."""
    return np.hstack([p, q, pd, qd, pdd, qdd]).T


# -- the plan ----------------------------------------------------------------------------------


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
        m = self.system.m
        tr = self.trajectory
        return Trajectory(tr.t, tr.pos[:, m:], tr.vel[:, m:], tr.acc[:, m:],
                          None if tr.mid_acc is None else tr.mid_acc[:, m:])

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
        h = tr.t[1] - tr.t[0]
        ends = (tr.pos[:-1], tr.vel[:-1], tr.acc[:-1], tr.pos[1:], tr.vel[1:], tr.acc[1:])
        pos_c, vel_c = self.transcription.midpoint_state(*ends, h)
        return {"t": 0.5 * (tr.t[:-1] + tr.t[1:]), "q": pos_c[:, m:], "qd": vel_c[:, m:],
                "qdd": tr.mid_acc[:, m:], "p": pos_c[:, :m], "pd": vel_c[:, :m],
                "pdd": tr.mid_acc[:, :m], "tau": self.tau[K:]}

    def sample(self, name: str, grid: np.ndarray | None = None) -> np.ndarray:
        """A planned quantity on a time grid (default: the knots), through the scheme's
        interpolant: q, qd, qdd, p, pd, pdd (rows = times) or tau (linear between points)."""
        grid = self.trajectory.t if grid is None else np.asarray(grid, dtype=float)
        if name == "tau":
            times = self.transcription.point_times(self.duration)
            order = np.argsort(times)
            return np.column_stack([np.interp(grid, times[order], self.tau[order, j])
                                    for j in range(self.tau.shape[1])])
        pos, vel, acc = self.transcription.interpolate(self.trajectory, grid)
        m = self.system.m
        block = {"q": pos, "p": pos, "qd": vel, "pd": vel, "qdd": acc, "pdd": acc}
        if name not in block:
            raise KeyError(f"unknown quantity '{name}' (q, qd, qdd, p, pd, pdd, tau)")
        values = block[name]
        return values[:, m:] if name.startswith("q") else values[:, :m]


def _goal_error(problem: PlanningProblem, plan_q_T: np.ndarray, p_T: np.ndarray) -> float:
    """Distance to the goal at T: joint space, or the operational goal's selected components
    with the *replayed* passive coordinates."""
    if problem.q_goal is not None:
        return float(np.abs(plan_q_T - problem.q_goal).max())
    import pinocchio as pin

    system, goal = problem.system, problem.task_goal
    data = system.model.createData()
    pin.framesForwardKinematics(system.model, data, system.full_configuration(p_T, plan_q_T))
    oMf = data.oMf[system.frame_id]
    errors = []
    if goal.position is not None:
        errors.append(np.abs(oMf.translation - goal.position)[goal.position_rows])
    if goal.rotation is not None:
        errors.append(np.abs(pin.log3(oMf.rotation @ goal.rotation.T))[goal.rotation_rows])
    return float(np.concatenate(errors).max())


def verify(plan: Plan, extra: float = 3.0) -> Plan:
    """Replay the plan and set its metrics and status (never ``optimal`` if the replay
    deviates by more than ``solver.replay_tolerance``)."""
    problem = plan.problem
    m = problem.system.m
    mids = plan.midpoints()
    start = time.perf_counter()
    result = replay(problem.system, plan.transcription, plan.active_trajectory(),
                    problem.p_start, problem.pd_start, plan_p=plan.knots("p"),
                    plan_mid_p=None if mids is None else mids["p"], extra=extra)
    plan.replay = result
    plan.replay_time_s = time.perf_counter() - start
    q_T = plan.knots("q")[-1]
    plan.metrics = result.metrics(problem.system, _goal_error(problem, q_T, result.p[-1]
                                                              if m else np.zeros(0)))
    tolerance = problem.case.solver.replay_tolerance
    if plan.status in VERIFIED and result.deviation > tolerance:
        plan.status = "unverified"
    return plan


def simulate(plan: Plan, extra: float = 3.0) -> Replay:
    """Replay a plan with the independent integrator (and update its metrics and status)."""
    return verify(plan, extra=extra).replay


def solve_problem(problem: PlanningProblem, *, refine: bool = False, quiet: bool = False,
                  extra: float = 3.0) -> Plan:
    """Build, warm-start, solve and verify; with ``refine``, double the intervals (up to three
    times) while the replay contradicts the plan."""
    case = problem.case
    intervals = case.transcription.intervals
    attempts = []
    plan = None
    for attempt in range(4 if refine else 1):
        transcription = make_transcription(case.transcription.method, intervals * 2**attempt)
        nlp = CollocationNLP(problem, transcription, ipopt=case.solver.ipopt, quiet=quiet,
                             derivatives=case.solver.derivatives, compile=case.solver.compile)
        guess = initial_guess(nlp, case.warm_start)
        raw = nlp.solve(guess.pop("w"))
        info = guess
        plan = make_plan(nlp, raw, info)
        verify(plan, extra=extra)
        attempts.append({"intervals": transcription.intervals, "status": plan.status,
                         "replay_deviation": plan.metrics["replay_deviation"],
                         "iterations": plan.iterations})
        plan.attempts = list(attempts)
        if plan.status != "unverified":
            break
    return plan


def initial_guess(nlp: CollocationNLP, spec) -> dict:
    """The warm start as a decision vector (``w``, None for IPOPT's default) and its record."""
    problem = nlp.problem
    start = time.perf_counter()
    q_goal = goal_configuration(problem) if spec.kind != "none" else None
    guess, info = warm_start(problem, nlp.transcription, spec, q_goal)
    if guess is None:
        return {"w": None, **info, "time_s": time.perf_counter() - start}
    traj, tau, wrench = guess
    p_eq = static_equilibrium(problem.system, q_goal) if nlp.layout.equilibrium else None
    w = nlp.guess_from(traj, tau, wrench if nlp.layout.n_wrench else None, problem.duration,
                       p_eq)
    return {"w": w, **info, "time_s": time.perf_counter() - start}


def make_plan(nlp: CollocationNLP, raw: dict, warm: dict) -> Plan:
    stats = raw["stats"]
    traj, tau, _, p_eq = nlp.unpack(raw["w"])
    ipopt_status = str(stats.get("return_status", "unknown"))
    status = IPOPT_STATUS.get(ipopt_status, "failed")
    solver_stats = {k: v for k, v in stats.items()
                    if isinstance(v, (int, float, str, bool)) and not k.startswith("_")}
    solver_stats["objective"] = raw["f"]
    solver_stats["derivatives"] = nlp.derivatives
    solver_stats["compiled"] = nlp.compiled
    return Plan(problem=nlp.problem, transcription=nlp.transcription, status=status,
                ipopt_status=ipopt_status, iterations=int(stats.get("iter_count", 0)),
                build_time_s=nlp.build_time, solve_time_s=raw["solve_time"], trajectory=traj,
                tau=tau, objective={"total": raw["f"], **nlp.objective_terms(raw["w"])},
                warm_start=warm, solver_stats=solver_stats, p_equilibrium=p_eq)


def solve(case: Case | str, *, refine: bool = False, quiet: bool = False,
          extra: float = 3.0) -> Plan:
    """Plan the case's motion (see ``solve_problem``)."""
    if not isinstance(case, Case):
        case = load_case(case)
    system = build_system(case)
    problem = build_problem(case, system)
    return solve_problem(problem, refine=refine, quiet=quiet, extra=extra)


def plan_from_solution(data: dict, path) -> Plan:
    """A ``Plan`` rebuilt from a solution.json (as read by ``planner.results.read_solution``):
    the case is re-validated and its system rebuilt from the URDF next to the solution."""
    from pathlib import Path

    from planner.case import case_from_dict

    path = Path(path)
    case_data = dict(data["case"])
    case_data.pop("source", None)
    case_data["model"] = {k: v for k, v in case_data["model"].items() if k != "urdf_sha256"}
    case = case_from_dict(case_data, source=path)
    system = build_system(case)
    expected = data["case"]["model"].get("urdf_sha256")
    if expected and expected != system.urdf_sha256:
        raise InputError("the URDF has changed since this plan was made (sha256 differs)",
                         file=str(path), field="case.model.urdf")
    problem = build_problem(case, system)
    spec = data["transcription"]
    transcription = make_transcription(spec["method"], int(spec["intervals"]))
    m = system.m

    def rows(key, width):
        return np.asarray(data[key], dtype=float).reshape(-1, width)

    pos = np.hstack([rows("p", m), rows("q", system.n)])
    vel = np.hstack([rows("pd", m), rows("qd", system.n)])
    acc = np.hstack([rows("pdd", m), rows("qdd", system.n)])
    tau = rows("tau", system.n)
    mid_acc = None
    mids = data.get("midpoints")
    if transcription.has_midpoints:
        mid_acc = np.hstack([np.asarray(mids["pdd"], float).reshape(-1, m),
                             np.asarray(mids["qdd"], float).reshape(-1, system.n)])
        tau = np.vstack([tau, np.asarray(mids["tau"], float).reshape(-1, system.n)])
    trajectory = Trajectory(t=np.asarray(data["t"], float), pos=pos, vel=vel, acc=acc,
                            mid_acc=mid_acc)
    p_eq = data.get("p_equilibrium")
    return Plan(problem=problem, transcription=transcription, status=data["status"],
                ipopt_status=data.get("ipopt_status", ""), iterations=data["iterations"],
                build_time_s=data["build_time_s"], solve_time_s=data["solve_time_s"],
                trajectory=trajectory, tau=tau, objective=data.get("objective", {}),
                warm_start=data.get("warm_start", {}), solver_stats=data.get("solver", {}),
                p_equilibrium=None if p_eq is None else np.asarray(p_eq, float),
                metrics=data.get("metrics", {}), attempts=data.get("attempts", []))
