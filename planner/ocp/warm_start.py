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

import casadi as ca
import numpy as np

from planner.model.numeric import NumericDynamics, static_equilibrium
from planner.model.system import PerSystem
from planner.ocp.points import PointFunctions
from planner.ocp.problem import PlanningProblem, goal_configuration
from planner.ocp.transcription import Transcription
from planner.theory.reactionless import JointPath, reactionless_path
from planner.trajectory import Trajectory

KINDS = ("reactionless", "linear", "none")
PATH_SAMPLES = 100  # the warm start's reactionless path: spline knots along it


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
    entry = cache.get(key)
    if entry is None:
        law = reactionless_path(problem.system, problem.q_start, q_goal, problem.p_start, T,
                                null_space=spec.null_space, gain=spec.gain,
                                integrator="cvodes", samples=PATH_SAMPLES)
        entry = cache[key] = (law, passive_motion(problem, law.path, T))
    law, passive = entry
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


ROLLOUT_STEPS = 100  # RK4 steps over T at the least
ROLLOUT_PHASE = 0.25  # the fastest passive mode's |eigenvalue| x step, at the most


class PassiveRollout(PerSystem):
    """The passive rows of (1) integrated under a given active motion by fixed-step RK4, one
    CasADi fold over the steps (``mapaccum``): the warm start's passive motion."""

    def __init__(self, system) -> None:
        self.system = system
        m, n = system.m, system.n
        pf = PointFunctions.of(system)
        y, h = ca.SX.sym("y", 2 * m), ca.SX.sym("h")
        ends = [ca.SX.sym(name, 3 * n) for name in ("a0", "am", "a1")]

        def rate(y, a):  # a = [q; qd; qdd]
            z = ca.vertcat(y[:m], a[:n], y[m:], a[n:2 * n], ca.SX.zeros(m), a[2 * n:])
            return ca.vertcat(y[m:], pf.passive_acceleration(z))

        k1 = rate(y, ends[0])
        k2 = rate(y + 0.5 * h * k1, ends[1])
        k3 = rate(y + 0.5 * h * k2, ends[1])
        k4 = rate(y + h * k3, ends[2])
        self.step = ca.Function("rk4", [y, *ends, h], [y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
        self._folds: dict[int, ca.Function] = {}

    def steps(self, y0: np.ndarray, q0: np.ndarray, T: float) -> int:
        """RK4 steps over T: ``ROLLOUT_STEPS``, or more where the fastest mode of the passive
        spring-damper at the start (the largest |eigenvalue| of [[0, E], [-H_p^-1 K,
        -H_p^-1 D]]) would turn more than ``ROLLOUT_PHASE`` per step (RK4 is stable to 2.8)."""
        system, m = self.system, self.system.m
        K, D = system.stiffness, system.damping
        if not np.any(K) and not np.any(D):
            return ROLLOUT_STEPS
        M = NumericDynamics(system).mass_matrix(system.full_configuration(y0[:m], q0))
        H_p = M[np.ix_(system.passive_index, system.passive_index)]
        linear = np.block([[np.zeros((m, m)), np.eye(m)],
                           [-np.linalg.solve(H_p, K), -np.linalg.solve(H_p, D)]])
        fastest = float(np.abs(np.linalg.eigvals(linear)).max())
        return max(ROLLOUT_STEPS, int(np.ceil(T * fastest / ROLLOUT_PHASE)))

    def __call__(self, y0: np.ndarray, path, T: float) -> np.ndarray:
        """y = [p; p'] at ``steps(T) + 1`` equally spaced times over [0, T] (rows)."""
        S = self.steps(y0, path(np.zeros(1))[0][0], T)
        if S not in self._folds:
            if len(self._folds) >= 8:  # a sweep of durations: keep the last few step counts
                self._folds.pop(next(iter(self._folds)))
            self._folds[S] = self.step.mapaccum("rollout", S)
        t = np.linspace(0.0, T, S + 1)
        nodes = np.concatenate([t, 0.5 * (t[:-1] + t[1:])])
        active = np.hstack(path(nodes)).T  # [q; qd; qdd] columns
        Y = self._folds[S](y0, active[:, :S], active[:, S + 1:], active[:, 1:S + 1],
                           np.full((1, S), T / S))
        return np.vstack([y0, np.array(Y).T])


def passive_motion(problem: PlanningProblem, path: JointPath, T: float):
    """The passive states [p, p'] that the passive dynamics produce under an active path, from
    the passive start, as a function of time (``PassiveRollout``, interpolated by cubic
    Hermite pieces; held at the start where the integration fails)."""
    system = problem.system
    y0 = np.concatenate([problem.p_start, problem.pd_start])

    def held(t):
        return np.tile(y0, (len(np.atleast_1d(t)), 1))

    if not system.m:
        return held
    rollout = PassiveRollout.of(system)
    y = rollout(y0, path, T)
    if not np.all(np.isfinite(y)):
        return held
    t = np.linspace(0.0, T, len(y))
    q, qd, qdd = path(t)
    m = system.m
    pf = PointFunctions.of(system)
    pdd = np.array(pf.mapped(pf.passive_acceleration, len(t))(
        point_columns(y[:, :m], q, y[:, m:], qd, np.zeros((len(t), m)), qdd))).T
    return HermiteCurve(t, y, np.hstack([y[:, m:], pdd]))


class HermiteCurve:
    """A C1 curve through values y_i with slopes d_i at increasing times t_i (rows)."""

    def __init__(self, t: np.ndarray, y: np.ndarray, d: np.ndarray) -> None:
        self.t, self.y, self.d = t, y, d

    def __call__(self, times) -> np.ndarray:
        times = np.atleast_1d(np.asarray(times, dtype=float))
        i = np.clip(np.searchsorted(self.t, times, side="right") - 1, 0, len(self.t) - 2)
        h = (self.t[i + 1] - self.t[i])[:, None]
        s = (times[:, None] - self.t[i][:, None]) / h
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        return (h00 * self.y[i] + h10 * h * self.d[i] + h01 * self.y[i + 1]
                + h11 * h * self.d[i + 1])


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
