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
is snapped). The warm start and ``planner compare`` run the same law (``ReactionlessFlow``: CVODES
over a CasADi right-hand side, at ``FLOW_RTOL``), so both see the same end and the same verdict;
``integrator="dopri5"`` is the reference it is tested against (numpy SVD projector, at
``LAW_RTOL``). ``REACH_TOLERANCE`` is above the law's error: the reference's integration error at
``LAW_RTOL`` is at most 6e-11 rad over problems/ (against rtol 1e-13), the flow's end is within
3.0e-6 rad of the reference's there (ur10_mast, whose law stalls 1.2 rad short; 4e-7
elsewhere); and on ``planar_3r_reactionless``, whose goal a constant xi reaches along the
attitude-only null space, this steering law stops 1.12e-6 rad away at every rtol from 1e-8 to
1e-12: the nonholonomic constraint, not the integration (its distance from
the goal lies along the constrained direction).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache

import numpy as np

from planner.integrate import CubicSpline, dopri5
from planner.model.numeric import NumericDynamics
from planner.model.system import PerSystem
from planner.theory import formulation as fm

LAW_RTOL = 1e-10  # the reference integration's tolerance (``integrator="dopri5"``)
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

    def retimed(self, duration: float) -> JointPath:
        """The same path over another duration (the spline is not fitted again)."""
        if duration == self.duration:
            return self
        out = object.__new__(JointPath)
        out.__dict__.update(self.__dict__)
        object.__setattr__(out, "duration", float(duration))
        return out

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
        return 0.0 if self.samples is None else self._law_path(1.0).length

    def _law_path(self, duration: float) -> JointPath:
        """The law's part over ``duration``, its spline fitted once (``path`` holds it)."""
        fitted = self.path.parts[0] if isinstance(self.path, PathSequence) else self.path
        own = fitted if np.array_equal(fitted.samples, self.samples) else \
            JointPath(self.samples, duration)
        return own.retimed(duration)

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
        return PathSequence((self._law_path(T * share),
                             straight_path(self.end, self.goal, T * (1.0 - share))))


def default_null_space(system) -> str:
    return "attitude" if system.attitude_null_space_defined else "full"


def coupling(system, dyn: NumericDynamics, p: np.ndarray, q: np.ndarray, kind: str
             ) -> np.ndarray:
    """A = H_pq (full) or the attitude rows of H_p^-1 H_pq (attitude): the law moves in its
    null space."""
    x = system.full_configuration(p, q)
    M = dyn.mass_matrix(x)
    P, Q = system.passive_index, system.active_index
    H_p, H_pq = M[np.ix_(P, P)], M[np.ix_(P, Q)]
    return fm.attitude_coupling(system, H_p, H_pq) if kind == "attitude" else H_pq


def null_space_projector(system, dyn: NumericDynamics, p: np.ndarray, q: np.ndarray,
                         kind: str) -> np.ndarray:
    """E - A^+ A with A = ``coupling``."""
    A = coupling(system, dyn, p, q, kind)
    return fm.null_space(A).projector


HORIZON = 40.0  # gain x pseudo-time: the null-space component converges like exp(-gain s),
# 40 / gain reaches 1e-17 relative
FLOW_RTOL = 1e-7  # the law's tolerance (``integrator="cvodes"``: the warm start, compare)
FLOW_GRID = 400  # its output points in pseudo-time (cubed spacing), resampled by arc length
DAMPING = 1e-14  # the compiled projector's damping, relative to |A|^2 (RANK_RTOL^2 below it)


class ReactionlessFlow(PerSystem):
    """The law (30) of one system as a CasADi integrator (CVODES over an SX right-hand side):
    what the warm start runs, ~100x cheaper than ``dopri5`` over numpy SVDs. The projector is
    the damped E - A^T (A A^T + d I)^-1 A, d = DAMPING |A|_F^2, equal to the SVD's E - A^+ A
    to d / sigma_min^2 where A has full row rank; where A is rank-deficient it removes only
    the directions the SVD (``RANK_RTOL``) keeps, up to the damping's smoothing."""

    def __init__(self, system) -> None:
        self.system = system
        self._integrators: dict = {}
        self._rates: dict = {}

    def integrator(self, kind: str):
        """(x0 = q_start, p = [p_start; q_goal]) -> xf: q at ``flow_grid()``, one column each."""
        if kind not in self._integrators:
            import casadi as ca

            from planner.model.symbolic import EquationsOfMotion
            system, eq = self.system, EquationsOfMotion.of(self.system)
            m, n = system.m, system.n
            q, p_start, q_goal = ca.SX.sym("q", n), ca.SX.sym("p0", m), ca.SX.sym("qg", n)
            H_p, H_pq, _ = eq.mass_matrix(p_start, q)
            if kind == "attitude":
                rows = [system.passive_position(f"base_{d}") for d in system.base_rotation_dofs]
                A = ca.solve(H_p, H_pq)[rows, :]
            else:
                A = H_pq
            AAt = ca.mtimes(A, A.T)
            damping = ca.fmax(DAMPING * ca.trace(AAt), 1e-300)  # A = 0: all directions free
            damped = AAt + damping * ca.SX.eye(A.shape[0])
            step = q_goal - q
            rate = step - ca.mtimes(A.T, ca.solve(damped, ca.mtimes(A, step)))
            self._rates[kind] = ca.Function("rate", [q, ca.vertcat(p_start, q_goal)], [rate])
            self._integrators[kind] = ca.integrator(
                f"reactionless_{kind}", "cvodes",
                {"x": q, "p": ca.vertcat(p_start, q_goal), "ode": rate}, 0.0,
                flow_grid().tolist(), {"reltol": FLOW_RTOL, "abstol": 1e-3 * FLOW_RTOL,
                 "linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional",
                 "max_num_steps": 100_000})
        return self._integrators[kind]

    def rates(self, kind: str):
        """(q, [p_start; q_goal]) -> the law's rate at q (columns: one each)."""
        self.integrator(kind)
        return self._rates[kind]


@cache
def flow_grid() -> np.ndarray:
    return HORIZON * np.linspace(0.0, 1.0, FLOW_GRID) ** 3


def _by_arc_length(sigma: np.ndarray, points: np.ndarray, rates, count: int) -> np.ndarray:
    """``count`` points of a curve at (nearly) equal arc length, from its values at increasing
    ``sigma`` and ``rates(indices)``, its rates at some of them (cubic Hermite between them, so
    that the points lie on the curve to O(h^4); the arc length is the polyline's)."""
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    if length[-1] == 0.0:
        return points[[0, -1]]
    keep = np.concatenate([[True], np.diff(length) > 0])
    at = np.interp(np.linspace(0.0, length[-1], count), length[keep], sigma[keep])
    i = np.clip(np.searchsorted(sigma, at, side="right") - 1, 0, len(sigma) - 2)
    needed, where = np.unique(np.concatenate([i, i + 1]), return_inverse=True)
    slopes = rates(needed)
    d0, d1 = slopes[where[:count]], slopes[where[count:]]
    h = (sigma[i + 1] - sigma[i])[:, None]
    u = (at[:, None] - sigma[i][:, None]) / h
    return ((2 * u**3 - 3 * u**2 + 1) * points[i] + (u**3 - 2 * u**2 + u) * h * d0
            + (-2 * u**3 + 3 * u**2) * points[i + 1] + (u**3 - u**2) * h * d1)


def _flow(system, kind: str, q_start, p_start, q_goal):
    """The flow's points on ``flow_grid()`` (columns) and its rates at some of them, or None
    where CVODES fails or returns non-finite values (the caller then integrates the
    reference)."""
    flow = ReactionlessFlow.of(system)
    parameters = np.concatenate([p_start, q_goal])
    try:
        points = np.array(flow.integrator(kind)(x0=q_start, p=parameters)["xf"])
    except RuntimeError:
        return None
    if not np.all(np.isfinite(points)):
        return None
    rate = flow.rates(kind)
    return points, lambda at: np.array(rate(points[:, at], parameters)).T


def reactionless_path(system, q_start, q_goal, p_start, duration: float, *,
                      null_space: str | None = None, gain: float = 2.0,
                      rtol: float = LAW_RTOL, integrator: str = "cvodes",
                      samples: int | None = None) -> ReactionlessPath:
    """Integrate (30) toward the goal; finish straight if it stalls (see the module docstring).

    ``integrator``: "cvodes" (``ReactionlessFlow``, at ``FLOW_RTOL``: what the warm start and
    ``planner compare`` run; ``rtol`` unused; the reference where CVODES fails) or "dopri5"
    (numpy, SVD projector, at ``rtol``: the reference; the two end within 3.0e-6 rad and their
    paths within 1.2e-4 rad on every library case, tested). ``gain`` only scales the
    pseudo-time: the path is the same for every gain."""
    kind = null_space or default_null_space(system)
    if kind == "attitude" and not system.attitude_null_space_defined:
        raise ValueError("the attitude-only null space needs a free base with rotation dofs")
    if integrator not in ("cvodes", "dopri5"):
        raise ValueError(f"integrator: cvodes or dopri5, not {integrator!r}")
    if samples is not None and samples < 2:
        raise ValueError("samples: at least 2")
    q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
    p_start = np.asarray(p_start, float)
    distance = float(np.linalg.norm(q_goal - q_start))
    count = samples or SAMPLES
    moves = distance > 0 and system.m
    if moves and integrator == "cvodes" and not fm.null_space(
            coupling(system, NumericDynamics(system), p_start, q_start, kind)).dimension:
        samples, end = np.array([q_start, q_start]), q_start.copy()  # no null space to move in
    elif moves and integrator == "cvodes" and (flow := _flow(system, kind, q_start, p_start,
                                                             q_goal)) is not None:
        points, rate = flow
        end = points[:, -1].copy()
        samples = _by_arc_length(flow_grid(), points.T, rate, count)
    elif moves:
        dyn = NumericDynamics(system)

        def rhs(_, q):
            return null_space_projector(system, dyn, p_start, q, kind) @ (gain * (q_goal - q))

        horizon = HORIZON / gain
        sol = dopri5(rhs, 0.0, q_start, horizon, rtol=rtol, atol=1e-3 * rtol)
        end = sol.y_end
        samples = _evenly_spaced(sol, horizon, count)
    else:
        samples, end = np.array([q_start, q_goal]), q_goal.copy()
    remaining = float(np.linalg.norm(q_goal - end))
    reached = remaining <= REACH_TOLERANCE
    progress = 1.0 - remaining / distance if distance > 0 else 1.0
    if reached:
        samples[-1] = q_goal  # the last <= REACH_TOLERANCE snapped
    fitted = JointPath(samples, duration)
    law = ReactionlessPath(kind, fitted, end, remaining, progress, reached, fitted.samples,
                           q_goal)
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
