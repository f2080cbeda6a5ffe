"""Mesh refinement: where a plan's replay fails a check, split the intervals where the error is.

The local error of interval k is its replay from the plan's own state at t_k (so free of what
earlier intervals carried in) against the plan over the interval, per passive coordinate and
rate, relative to the gate's tolerance; the torque limit's excess on the replay's fine samples and
the planned-vs-replayed torques at the collocation points are assigned to the intervals they fall
in. An interval whose error ratio e exceeds 1 is split into ``ceil(e ** (1 / order))`` equal
pieces (2 to 4; order 3 for Hermite-Simpson rates, 2 for trapezoidal), as in the mesh-refinement
OCP codes (GPOPS-II, ICLOCS2); where no interval stands out but the plan still fails, every
interval is split in two (doubling, the fallback).

Where the motion carries its errors on (a lightly damped base or link: the replay's passive
deviation over the whole motion exceeds the worst interval's by more than ``CARRIED``), the
intervals share one budget instead: the global deviation is taken as the sum of the local errors
(scaled to the measured deviation, c_k), splitting interval k into p_k pieces takes its share to
c_k / p_k ** order, and the pieces are the fewest of the equidistributed family
p_k = ceil(s c_k ** (1 / (order + 1))) that bring the sum to ``BUDGET`` of the tolerance (and
never fewer than the split rule gives an interval). Measured on ur10_mast's 127
intervals (deviation 3.5x the tolerance, the worst interval's 1.2x): the split rule added one
interval and left the deviation as it was; doubling cut it 15x, the local errors' sum 7.7x
(order 3). Where one refinement cannot reach the budget (all intervals at 4 pieces), the split
rule applies.
"""

from __future__ import annotations

import numpy as np

from planner.ocp.verification import (
    LIMIT_TOLERANCE,
    TORQUE_TOLERANCE,
    passive_tolerances,
    torque_ratios,
)
from planner.replay.simulate import local_replays

MAX_REFINEMENTS = 5
MAX_INTERVALS = 2000
MAX_PIECES = 4
CARRIED = 1.25  # global over worst local passive error above which the errors are carried
BUDGET = 0.5  # of the tolerance: where the shared budget aims the refined mesh's deviation
PASSIVE_CHECKS = ("passive_position", "passive_rate")


def local_errors(plan) -> np.ndarray:
    """Per interval, the largest error of the plan there over the gate's tolerance."""
    passive, other = interval_errors(plan)
    return np.maximum(passive, other)


def interval_errors(plan) -> tuple[np.ndarray, np.ndarray]:
    """Per interval, the passive motion's local error and the torques' (limit excess, planned
    against replayed), each over the gate's tolerance."""
    system, traj = plan.system, plan.trajectory
    N, m = plan.transcription.intervals, system.m
    passive = np.zeros(N)
    active = plan.active_trajectory()
    fine = plan.replay.fine
    if m:
        starts = np.hstack([plan.knots("p"), plan.knots("pd")])
        tolerance = np.concatenate(passive_tolerances(plan, plan.replay))
        for k, (t0, t1, solution) in enumerate(local_replays(system, active, starts)):
            t = np.linspace(t0, t1, 9)
            planned = np.hstack([plan.sample("p", t), plan.sample("pd", t)])
            passive[k] = np.max(np.abs(solution(t) - planned) / tolerance)
    other = np.zeros(N)
    interval = np.clip(np.searchsorted(traj.t, fine["t"], side="right") - 1, 0, N - 1)
    limit = plan.problem.torque_limit
    with np.errstate(invalid="ignore", divide="ignore"):
        excess = np.max((np.abs(fine["tau"]) - limit) / (LIMIT_TOLERANCE * limit), axis=1)
    np.maximum.at(other, interval, np.where(np.isfinite(excess), excess, 0.0))
    times, ratios = torque_ratios(plan, plan.replay)
    ratio = np.max(ratios, axis=1) / TORQUE_TOLERANCE
    at = np.clip(np.searchsorted(traj.t, times, side="right") - 1, 0, N - 1)
    np.maximum.at(other, at, ratio)
    return passive, other


def passive_deviation(plan) -> float:
    """The replay gate's worst passive deviation over its tolerance (0 without passive checks)."""
    checks = [plan.verification[name] for name in PASSIVE_CHECKS if name in plan.verification]
    return max((check.value / check.tolerance for check in checks), default=0.0)


def split_pieces(errors: np.ndarray, order: int) -> np.ndarray:
    """Pieces per interval by the split rule: ``ceil(e ** (1 / order))`` where e > 1."""
    return np.where(errors > 1.0, np.clip(np.ceil(errors ** (1.0 / order)), 2, MAX_PIECES), 1)


def shared_pieces(errors: np.ndarray, deviation: float, order: int) -> np.ndarray | None:
    """Pieces per interval, ``ceil(s * share ** (1 / (order + 1)))`` with the smallest scale s
    that brings the deviation, as the sum of the local errors scaled to it, to ``BUDGET``; None
    where 4 pieces everywhere would not (or the errors are not finite and positive)."""
    total = errors.sum()
    if deviation * MAX_PIECES ** -order > BUDGET or not np.isfinite(total) or total <= 0.0:
        return None
    share = deviation * (errors / total)
    weight = share ** (1.0 / (order + 1))

    def pieces(scale: float) -> np.ndarray:
        return np.clip(np.ceil(scale * weight), 1, MAX_PIECES)

    low, high = 0.0, MAX_PIECES / weight[weight > 0].min()  # high: 4 pieces wherever share > 0
    for _ in range(60):  # bisection on the scale: the sum falls as the scale grows
        middle = 0.5 * (low + high)
        if np.sum(share * pieces(middle) ** -float(order)) <= BUDGET:
            high = middle
        else:
            low = middle
    return pieces(high)


def refined_mesh(plan) -> np.ndarray:
    """The next mesh of an unverified plan (boundaries in [0, 1])."""
    mesh = plan.transcription.mesh
    passive, other = interval_errors(plan)
    order = 3 if plan.transcription.has_midpoints else 2
    pieces = split_pieces(np.maximum(passive, other), order)
    deviation = passive_deviation(plan)
    if deviation > 1.0 and deviation > CARRIED * passive.max():  # carried: one shared budget
        shared = shared_pieces(passive, deviation, order)
        if shared is not None:  # never fewer than the split rule's (an interval above 1)
            pieces = np.maximum(shared, pieces)
    if not np.any(pieces > 1):  # nothing stands out: double
        pieces = np.full(len(passive), 2)
    return split_mesh(mesh, pieces)


def split_mesh(mesh: np.ndarray, pieces: np.ndarray) -> np.ndarray:
    """``mesh`` with interval k split into ``pieces[k]`` equal ones."""
    boundaries = [mesh[:1]]
    for k, count in enumerate(np.asarray(pieces).astype(int)):
        boundaries.append(np.linspace(mesh[k], mesh[k + 1], count + 1)[1:])
    return np.concatenate(boundaries)
