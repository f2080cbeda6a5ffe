"""The objective: cost terms by name, each with its symbolic form for the NLP and its numeric
form on a replayed motion, in one place (a named sum, as Crocoddyl's ``CostModelSum``).

Running terms, integrated by the scheme's quadrature over the collocation points (quadratic in
the NLP's lifted torques and wrenches) and by the trapezoidal rule on a replay's fine grid:

- ``base_reaction``: w_f |f|^2 + w_m |n|^2 of the wrench [f; n] the arm exerts on the base (21);
- ``base_motion``: sum_i w_i pd_i^2, the passive rates;
- ``effort``: |tau|^2;  ``smoothness``: |tau'|^2 (finite differences between points);
- ``time``: T itself (free final time).

Terminal terms, functions of the final knot ``u = [pos_N; vel_N; p_eq]``:

- ``base_attitude``: 3 - tr(R_0^T R_T) of a free base's attitude (about theta^2);
- ``residual_vibration``: the passive energy left at T with the arm locked at the goal, about
  the locked-arm equilibrium: 1/2 p'^T H_p p' + V(p) - V(p_eq), V = springs + gravity. Without
  gravity p_eq = 0; with gravity p_eq is a variable constrained to K p_eq + g_p(p_eq, q_N) = 0.

Weights are NLP parameters (a built NLP is re-solved with other weights); each term says how
many it has (``size``) and reads them from the problem (``weights``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from planner.model.symbolic import base_rotation
from planner.ocp.points import PointFunctions
from planner.ocp.problem import PlanningProblem


@dataclass
class Running:
    """What a running term is integrated from, in the NLP: the duration, the quadrature weights,
    and the lifted torques, wrenches and the points' passive rates (one column per point)."""

    T: Any
    quadrature: ca.DM
    tau: ca.MX
    wrench: ca.MX | None
    passive_rates: ca.MX
    time_order: list[int]
    spacing: np.ndarray | None = None  # fractions of T between points in time order (uneven)
    active_change: ca.MX | None = None  # a_{k+1} - a_k of the active coordinates, per interval
    steps: object = None  # h: scalar (uniform mesh) or a row of per-interval steps


@dataclass
class Terminal:
    """What a terminal term is a function of: the final knot and the equilibrium about which
    the residual energy is measured (``p_eq``, zero without gravity), the start attitude (R_0,
    3 x 3)."""

    p: ca.SX
    q: ca.SX
    pd: ca.SX
    p_eq: ca.SX
    attitude_start: ca.SX


class Term:
    """One named cost term: its weight parameters, its NLP form, its value on a replay."""

    name: ClassVar[str]
    running: ClassVar[bool] = True

    def __init__(self, problem: PlanningProblem) -> None:
        self.problem = problem

    @property
    def size(self) -> int:
        return 1

    def weights(self, problem: PlanningProblem) -> np.ndarray:
        return np.array([getattr(problem.weights, self.name)], dtype=float)

    def nlp(self, at: Running | Terminal, w) -> Any:
        raise NotImplementedError

    def on_replay(self, problem: PlanningProblem, replay) -> float:
        raise NotImplementedError


def _sum_squares(rows) -> Any:
    return ca.sum1(rows**2)


class BaseReaction(Term):
    name = "base_reaction"

    @property
    def size(self) -> int:
        return 2

    def weights(self, problem: PlanningProblem) -> np.ndarray:
        return np.array([problem.weights.reaction_force, problem.weights.reaction_moment])

    def nlp(self, at: Running, w):
        wr, q = at.wrench, at.quadrature
        return at.T * (w[0] * ca.mtimes(_sum_squares(wr[:3, :]), q)
                       + w[1] * ca.mtimes(_sum_squares(wr[3:, :]), q))

    def on_replay(self, problem, replay) -> float:
        w, fine = self.weights(problem), replay.fine
        wrench = fine["wrench"] if problem.wrench_mode is True else \
            fine["wrench"] - fine["static_wrench"]
        return float(np.trapezoid(w[0] * np.sum(wrench[:, :3] ** 2, axis=1)
                                  + w[1] * np.sum(wrench[:, 3:] ** 2, axis=1), fine["t"]))


class BaseMotion(Term):
    name = "base_motion"

    @property
    def size(self) -> int:
        return self.problem.system.m

    def weights(self, problem: PlanningProblem) -> np.ndarray:
        return np.asarray(problem.weights.base_motion, dtype=float)

    def nlp(self, at: Running, w):
        return at.T * ca.mtimes(ca.mtimes(w.T, at.passive_rates**2), at.quadrature)

    def on_replay(self, problem, replay) -> float:
        fine = replay.fine
        return float(np.trapezoid(fine["pd"] ** 2 @ self.weights(problem), fine["t"]))


class Effort(Term):
    name = "effort"

    def nlp(self, at: Running, w):
        return at.T * w * ca.mtimes(_sum_squares(at.tau), at.quadrature)

    def on_replay(self, problem, replay) -> float:
        fine = replay.fine
        return float(problem.weights.effort * np.trapezoid(np.sum(fine["tau"] ** 2, axis=1),
                                                           fine["t"]))


class Smoothness(Term):
    name = "smoothness"

    def nlp(self, at: Running, w):
        rates = ca.diff(at.tau[:, at.time_order], 1, 1)
        if at.spacing is None:  # uniform: one step
            return w * ca.sumsqr(rates) / (at.T / (at.tau.shape[1] - 1))
        return w * ca.mtimes(ca.sum1(rates**2), ca.DM(1.0 / at.spacing)) / at.T

    def on_replay(self, problem, replay) -> float:
        fine = replay.fine
        rate = np.diff(fine["tau"], axis=0) / np.diff(fine["t"])[:, None]
        return float(problem.weights.smoothness
                     * np.sum(np.sum(rate**2, axis=1) * np.diff(fine["t"])))


class Jerk(Term):
    """The integral of the squared jerk of the active motion. Its acceleration is linear
    between knots (the midpoint acceleration is the knot mean), so the jerk is
    (a_{k+1} - a_k) / h_k on interval k and the integral sum_k |a_{k+1} - a_k|^2 / h_k. A small
    default weight resolves knot accelerations that neither the cost nor the passive dynamics
    see (a light wrist on a heavy boom)."""

    name = "jerk"

    def nlp(self, at: Running, w):
        change = at.active_change
        if not isinstance(at.steps, (ca.MX, ca.SX)) or at.steps.shape[1] == 1:
            return w * ca.sumsqr(change) / at.steps
        return w * ca.mtimes(ca.sum1(change**2), 1.0 / at.steps.T)

    def on_replay(self, problem, replay) -> float:
        fine = replay.fine
        dt = np.diff(fine["t"])
        rate = np.diff(fine["qdd"], axis=0) / dt[:, None]
        return float(problem.weights.jerk * np.sum(np.sum(rate**2, axis=1) * dt))


class Time(Term):
    name = "time"

    def nlp(self, at: Running, w):
        return w * at.T

    def on_replay(self, problem, replay) -> float:
        return float(problem.weights.time * replay.fine["t"][-1])


class BaseAttitude(Term):
    """3 - tr(R_0^T R_T): smooth, ~ theta^2 for a small rotation theta between the base's start
    and end attitudes (an arccos would have no gradient at zero), free of the Euler angles'
    wrap-around."""

    name = "base_attitude"
    running = False

    def nlp(self, at: Terminal, w):
        R_T = base_rotation(self.problem.system, at.p)
        return w * (3.0 - ca.trace(ca.mtimes(at.attitude_start.T, R_T)))

    def on_replay(self, problem, replay) -> float:
        system = problem.system
        R_0, R_T = system.base_rotation(problem.p_start), system.base_rotation(replay.fine["p"][-1])
        return float(problem.weights.base_attitude * (3.0 - np.trace(R_0.T @ R_T)))


class ResidualVibration(Term):
    name = "residual_vibration"
    running = False

    def nlp(self, at: Terminal, w):
        energy = PointFunctions.of(self.problem.system).residual_energy
        return w * energy(at.p, at.q, at.pd, at.p_eq)

    def on_replay(self, problem, replay) -> float:
        return float(problem.weights.residual_vibration * replay.residual_energy)


TERM_TYPES: tuple[type[Term], ...] = (BaseReaction, BaseMotion, Effort, Smoothness, Jerk,
                                      Time, BaseAttitude, ResidualVibration)


class CostSum:
    """The problem's weighted sum of terms (those with a non-zero weight), running terms first."""

    def __init__(self, problem: PlanningProblem) -> None:
        active = set(problem.weights.active_terms())
        self.terms = [kind(problem) for kind in TERM_TYPES if kind.name in active]

    @property
    def names(self) -> list[str]:
        return [term.name for term in self.terms]

    @property
    def running(self) -> list[Term]:
        return [term for term in self.terms if term.running]

    @property
    def terminal(self) -> list[Term]:
        return [term for term in self.terms if not term.running]

    def on_replay(self, problem: PlanningProblem, replay) -> dict[str, float]:
        """Each term on a replayed motion, and the ``total``."""
        values = {term.name: term.on_replay(problem, replay) for term in self.terms}
        return {**values, "total": float(sum(values.values()))}


def objective_on_replay(problem: PlanningProblem, replay) -> dict[str, float]:
    """The problem's objective terms evaluated on a replayed motion (same weights as the NLP;
    integrals by the trapezoidal rule on the replay's fine grid)."""
    return CostSum(problem).on_replay(problem, replay)
