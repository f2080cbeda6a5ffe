"""Analytic null-space (reactionless) paths: the warm start, and the comparison's motion (a).

The reactionless ODE (30), ``q' = (E - H_pq^+ H_pq) xi`` with ``xi = gain (q_goal - q)``, is
integrated in pseudo-time from the start toward the goal; the path it traces is then
time-scaled with a rest-to-rest (quintic) profile over [0, T], which keeps it reactionless (the
null-space condition H_pq q' = 0 does not depend on the speed along the path). The null space is
the attitude-only one for a free base with rotation dofs (the paper's m = 3 case), the full one
otherwise. The attitude-only constraint is nonholonomic and this simple steering law can stall
short of the goal: the path is then finished straight to the goal (the arm comes to rest where
the law stalled, then moves straight; the time is split in proportion to the square roots of
the two lengths, which equalizes their peak accelerations), and how far the reactionless part
got is reported (``planner compare`` chooses the split itself, within the limits). A goal is
*reactionlessly reachable* when the law ends within ``REACH_TOLERANCE`` of it (2-norm; the rest
is snapped). The law is integrated at ``LAW_RTOL`` wherever it runs (the warm start and
``planner compare``), so both see the same path and the same verdict. ``REACH_TOLERANCE`` is
above the law's error: its integration error at ``LAW_RTOL`` is at most 6e-11 rad over
problems/ (against rtol 1e-13), and on ``planar_3r_reactionless``, whose goal a constant xi
reaches along the attitude-only null space, this steering law stops 1.12e-6 rad away at every
rtol from 1e-8 to 1e-12: the nonholonomic constraint, not the integration (its distance from
the goal lies along the constrained direction).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from planner.integrate import CubicSpline, dopri5
from planner.model.numeric import NumericDynamics
from planner.theory import formulation as fm

LAW_RTOL = 1e-10  # the law's integration tolerance, wherever it runs (warm start, compare)
REACH_TOLERANCE = 1e-5  # rad: see the module docstring


@dataclass(frozen=True)
class JointPath:
    """A joint-space path q(lambda) by arc length, time-scaled rest-to-rest over [0, T]."""

    samples: np.ndarray  # points along the path, rows
    duration: float

    def __post_init__(self) -> None:
        steps = np.linalg.norm(np.diff(self.samples, axis=0), axis=1)
        keep = np.concatenate([[True], steps > 1e-9])
        samples = self.samples[keep]
        length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(samples, axis=0),
                                                                 axis=1))])
        if len(samples) >= 2:  # a C2 spline by chord length (samples come evenly spaced)
            object.__setattr__(self, "_spline", CubicSpline(length, samples))
        object.__setattr__(self, "samples", samples)
        object.__setattr__(self, "_length", length)

    @property
    def length(self) -> float:
        return float(self._length[-1])

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q', q'' at one time (the fast path an integrator's right-hand side calls)."""
        if self.length == 0.0:
            zeros = np.zeros(self.samples.shape[1])
            return self.samples[0].copy(), zeros, zeros.copy()
        T = self.duration
        s, sd, sdd = _quintic_scalar(min(max(t / T, 0.0), 1.0))
        L = self.length
        q, d1, d2 = self._spline.at(L * s)
        lam_d, lam_dd = L * sd / T, L * sdd / T**2
        return q, d1 * lam_d, d2 * lam_d**2 + d1 * lam_dd

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q', q'' at times t (rows)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = self.samples.shape[1]
        if self.length == 0.0:
            zeros = np.zeros((len(t), n))
            return np.repeat(self.samples[:1], len(t), axis=0), zeros, zeros.copy()
        T = self.duration
        s, sd, sdd = quintic(np.clip(t / T, 0.0, 1.0))
        lam, lam_d, lam_dd = self.length * s, self.length * sd / T, self.length * sdd / T**2
        q, d1, d2 = self._spline.all(lam)
        return q, d1 * lam_d[:, None], d2 * lam_d[:, None] ** 2 + d1 * lam_dd[:, None]


def _quintic_scalar(s: float) -> tuple[float, float, float]:
    s2 = s * s
    return (s2 * s * (10 - 15 * s + 6 * s2), 30 * s2 * (1 - 2 * s + s2),
            60 * s * (1 - 3 * s + 2 * s2))


def quintic(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rest-to-rest profile 10 s^3 - 15 s^4 + 6 s^5 and its first two derivatives in s."""
    return (10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4,
            60 * s - 180 * s**2 + 120 * s**3)


@dataclass(frozen=True)
class PathSequence:
    """Rest-to-rest joint paths one after the other; same interface as ``JointPath``."""

    parts: tuple[JointPath, ...]

    @property
    def duration(self) -> float:
        return float(sum(part.duration for part in self.parts))

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        start = 0.0
        for part in self.parts[:-1]:
            if t < start + part.duration:
                return part.at(t - start)
            start += part.duration
        return self.parts[-1].at(t - start)

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        starts = np.cumsum([0.0] + [part.duration for part in self.parts[:-1]])
        which = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.parts) - 1)
        n = self.parts[0].samples.shape[1]
        out = [np.zeros((len(t), n)) for _ in range(3)]
        for i, part in enumerate(self.parts):
            mask = which == i
            if np.any(mask):
                for slot, value in zip(out, part(t[mask] - starts[i]), strict=True):
                    slot[mask] = value
        return out[0], out[1], out[2]


@dataclass(frozen=True)
class ReactionlessPath:
    """The reactionless law's path toward the goal, finished straight if it stalled."""

    null_space: str  # full | attitude
    path: JointPath | PathSequence  # the law's path, or its default split with the finish
    end: np.ndarray  # where the reactionless part ended
    remaining: float  # |q_goal - end|
    progress: float  # 1 - remaining / |q_goal - q_start|
    reached: bool  # reactionlessly reachable: remaining <= REACH_TOLERANCE
    samples: np.ndarray | None = None  # the law's part (rows), from the start to ``end``
    goal: np.ndarray | None = None

    def describe(self) -> dict:
        return {"null_space": self.null_space, "reached": self.reached,
                "remaining": self.remaining, "progress": self.progress}

    @property
    def law_length(self) -> float:
        """Length of the law's part (0 when it stalled at the start)."""
        return 0.0 if self.samples is None else JointPath(self.samples, 1.0).length

    @property
    def default_share(self) -> float:
        """The share of T the default split gives the law's part (a stalled law): in proportion
        to the square roots of the two lengths, which equalizes their peak accelerations."""
        law = self.law_length
        if self.reached or law < 1e-9:
            return 1.0 if self.reached else 0.0
        return float(np.sqrt(law) / (np.sqrt(law) + np.sqrt(self.remaining)))

    def finished(self, share: float) -> JointPath | PathSequence:
        """A stalled law's part over ``share`` of T (the arm rests where it stalled), then
        straight to the goal over the rest; all of T straight when it stalled at the start."""
        T = self.path.duration
        if self.law_length < 1e-9:
            return straight_path(self.samples[0], self.goal, T)
        return PathSequence((JointPath(self.samples, T * share),
                             straight_path(self.end, self.goal, T * (1.0 - share))))


def default_null_space(system) -> str:
    return "attitude" if system.attitude_null_space_defined else "full"


def null_space_projector(system, dyn: NumericDynamics, p: np.ndarray, q: np.ndarray,
                         kind: str) -> np.ndarray:
    """E - A^+ A with A = H_pq (full) or the attitude rows of H_p^-1 H_pq (attitude)."""
    x = system.full_configuration(p, q)
    M = dyn.mass_matrix(x)
    P, Q = system.passive_index, system.active_index
    H_p, H_pq = M[np.ix_(P, P)], M[np.ix_(P, Q)]
    A = fm.attitude_coupling(system, H_p, H_pq) if kind == "attitude" else H_pq
    return fm.null_space(A).projector


def reactionless_path(system, q_start, q_goal, p_start, duration: float, *,
                      null_space: str | None = None, gain: float = 2.0,
                      rtol: float = LAW_RTOL) -> ReactionlessPath:
    """Integrate (30) toward the goal; finish straight if it stalls (see the module docstring)."""
    kind = null_space or default_null_space(system)
    if kind == "attitude" and not system.attitude_null_space_defined:
        raise ValueError("the attitude-only null space needs a free base with rotation dofs")
    dyn = NumericDynamics(system)
    q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
    distance = float(np.linalg.norm(q_goal - q_start))

    def rhs(_, q):
        return null_space_projector(system, dyn, p_start, q, kind) @ (gain * (q_goal - q))

    # the null-space component converges like exp(-gain s): 40 / gain reaches 1e-17 relative
    horizon = 40.0 / gain
    if distance > 0 and system.m:
        sol = dopri5(rhs, 0.0, q_start, horizon, rtol=rtol, atol=1e-3 * rtol)
        end = sol.y_end
        samples = _evenly_spaced(sol, horizon, SAMPLES)
    else:
        samples, end = np.array([q_start, q_goal]), q_goal.copy()
    remaining = float(np.linalg.norm(q_goal - end))
    reached = remaining <= REACH_TOLERANCE
    progress = 1.0 - remaining / distance if distance > 0 else 1.0
    if reached:
        samples[-1] = q_goal  # the last <= REACH_TOLERANCE snapped
    law = ReactionlessPath(kind, JointPath(samples, duration), end, remaining, progress,
                           reached, samples, q_goal)
    if reached:
        return law
    return replace(law, path=law.finished(law.default_share))


SAMPLES = 400


def _evenly_spaced(path, horizon: float, count: int) -> np.ndarray:
    """Points of a dense ODE solution at equal arc length (the law converges exponentially,
    so equal pseudo-time steps would crowd the end)."""
    sigma = horizon * np.linspace(0.0, 1.0, 20 * count) ** 3
    points = path(sigma)
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    if length[-1] == 0.0:
        return points[[0, -1]]
    targets = np.linspace(0.0, length[-1], count)
    return path(np.interp(targets, length, sigma))


def straight_path(q_start, q_goal, duration: float) -> JointPath:
    """The straight joint-space line, rest-to-rest quintic timing (the naive baseline)."""
    return JointPath(np.array([q_start, q_goal], dtype=float), duration)
