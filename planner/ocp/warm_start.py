"""Initial guesses of the NLP.

- ``reactionless`` (the default): the analytic reactionless path (30) toward the goal
  (``planner.theory.reactionless``), time-scaled rest-to-rest, with the passive states that the
  passive dynamics produce under it; where the law stalls, the rest of the way is straight.
- ``linear``: straight interpolation from start to goal, the passive coordinates held.
- ``none``: IPOPT's own start.
- a ``Plan``: an earlier plan (of this problem or a neighbour), resampled onto this grid and
  time-scaled to this duration.

The reactionless path and the passive motion under it depend on the task only (not on the grid
or the weights): a ``cache`` dict, kept by the caller across solves, holds them by task.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from planner.integrate import dopri5
from planner.model.numeric import NumericDynamics, static_equilibrium
from planner.ocp.points import PointFunctions
from planner.ocp.problem import PlanningProblem, goal_configuration
from planner.ocp.transcription import Transcription
from planner.theory.reactionless import JointPath, reactionless_path
from planner.trajectory import Trajectory

KINDS = ("reactionless", "linear", "none")


def warm_start(problem: PlanningProblem, transcription: Transcription, spec, q_goal=None,
               cache: dict | None = None):
    """The initial guess of ``spec.kind``: (trajectory, torques and base wrenches at the
    collocation points) or None, and a description of what it was."""
    info: dict[str, Any] = {"kind": spec.kind}
    if spec.kind == "none":
        return None, info
    q_goal = goal_configuration(problem) if q_goal is None else q_goal
    T = problem.duration
    if spec.kind == "linear":
        return linear_guess(problem, transcription, q_goal, T), info
    cache = {} if cache is None else cache
    key = ("reactionless", spec.null_space, spec.gain, T,
           *(np.asarray(v, dtype=float).tobytes() for v in
             (problem.q_start, q_goal, problem.p_start, problem.pd_start)))
    if key not in cache:
        law = reactionless_path(problem.system, problem.q_start, q_goal, problem.p_start, T,
                                null_space=spec.null_space, gain=spec.gain)
        cache[key] = (law, passive_motion(problem, law.path, T))
    law, passive = cache[key]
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
    return point_values(problem, transcription, times, p, q, pd, qd, np.zeros_like(p), qdd)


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
        columns = point_columns(p, q, pd, qd, np.zeros_like(p), qdd)
        pf = PointFunctions.of(system)
        pdd = np.array(pf.mapped(pf.passive_acceleration, len(times))(columns)).T
    else:
        p = pd = pdd = np.zeros((len(times), 0))
    return point_values(problem, transcription, times, p, q, pd, qd, pdd, qdd)


def from_plan(problem: PlanningProblem, transcription: Transcription, plan):
    """An earlier plan's motion (a ``Plan``, or its ``Trajectory``: all coordinates, passive
    first) on this grid, time-scaled to this problem's duration."""
    T = problem.duration
    times = transcription.point_times(T)
    motion = plan if isinstance(plan, Trajectory) else plan.trajectory
    ratio = float(motion.t[-1]) / T
    pos, vel, acc = motion.interpolate(times * ratio)
    m = problem.system.m
    vel, acc = vel * ratio, acc * ratio**2
    return point_values(problem, transcription, times, pos[:, :m], pos[:, m:], vel[:, :m],
                        vel[:, m:], acc[:, :m], acc[:, m:])


def point_values(problem, transcription, times, p, q, pd, qd, pdd, qdd):
    """Point values (knots, then midpoints) as a Trajectory plus torques and base wrenches."""
    N1 = transcription.intervals + 1
    pos, vel, accel = np.hstack([p, q]), np.hstack([pd, qd]), np.hstack([pdd, qdd])
    pf = PointFunctions.of(problem.system)
    constraint = pf.mapped(pf.constraint(problem.wrench_mode), len(times))
    _, tau, wrench = constraint(point_columns(p, q, pd, qd, pdd, qdd))
    traj = Trajectory(t=times[:N1], pos=pos[:N1], vel=vel[:N1], acc=accel[:N1],
                      mid_acc=accel[N1:] if transcription.has_midpoints else None)
    return traj, np.array(tau).T, np.array(wrench).T


def point_columns(p, q, pd, qd, pdd, qdd) -> np.ndarray:
    """Point values (rows = points) as the columns z = [p; q; pd; qd; pdd; qdd] of the
    per-point functions."""
    return np.hstack([p, q, pd, qd, pdd, qdd]).T


def initial_guess(nlp, problem: PlanningProblem, spec, cache: dict | None = None) -> dict:
    """The warm start (``spec``: the case's ``warm_start`` section, or a ``Plan``) as a decision
    vector (``w``, None for IPOPT's own start) and its record."""
    start = time.perf_counter()
    if not hasattr(spec, "kind"):  # a plan, or a plan's trajectory
        guess, info = from_plan(problem, nlp.transcription, spec), {"kind": "plan"}
        motion = spec if isinstance(spec, Trajectory) else spec.trajectory
        q_goal = problem.q_goal if problem.q_goal is not None else \
            motion.pos[-1, problem.system.m:]
    else:
        q_goal = goal_configuration(problem) if spec.kind != "none" else None
        guess, info = warm_start(problem, nlp.transcription, spec, q_goal, cache)
    if guess is None:
        return {"w": None, **info, "time_s": time.perf_counter() - start}
    traj, tau, wrench = guess
    p_eq = static_equilibrium(problem.system, q_goal) if nlp.layout.equilibrium else None
    w = nlp.guess_from(traj, tau, wrench if nlp.layout.n_wrench else None, problem.duration,
                       p_eq)
    return {"w": w, **info, "time_s": time.perf_counter() - start}
