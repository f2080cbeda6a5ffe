"""Mesh refinement: where a plan's replay fails a check, split the intervals where the error is.

The local error of interval k is its replay from the plan's own state at t_k (so free of what
earlier intervals carried in) against the plan over the interval, per passive coordinate and
rate, relative to the gate's tolerance; the torque limit's excess on the replay's fine samples and
the planned-vs-replayed torques at the collocation points are assigned to the intervals they fall
in. An interval whose error ratio e exceeds 1 is split into ``ceil(e ** (1 / order))`` equal
pieces (2 to 4; order 3 for Hermite-Simpson rates, 2 for trapezoidal), as in the mesh-refinement
OCP codes (GPOPS-II, ICLOCS2); where no interval stands out but the plan still fails, every
interval is split in two (doubling, the fallback).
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


def local_errors(plan) -> np.ndarray:
    """Per interval, the largest error of the plan there over the gate's tolerance."""
    system, traj = plan.system, plan.trajectory
    N, m = plan.transcription.intervals, system.m
    errors = np.zeros(N)
    active = plan.active_trajectory()
    fine = plan.replay.fine
    if m:
        starts = np.hstack([plan.knots("p"), plan.knots("pd")])
        tolerance = np.concatenate(passive_tolerances(plan, plan.replay))
        for k, (t0, t1, solution) in enumerate(local_replays(system, active, starts)):
            t = np.linspace(t0, t1, 9)
            planned = np.hstack([plan.sample("p", t), plan.sample("pd", t)])
            errors[k] = np.max(np.abs(solution(t) - planned) / tolerance)
    interval = np.clip(np.searchsorted(traj.t, fine["t"], side="right") - 1, 0, N - 1)
    limit = plan.problem.torque_limit
    with np.errstate(invalid="ignore", divide="ignore"):
        excess = np.max((np.abs(fine["tau"]) - limit) / (LIMIT_TOLERANCE * limit), axis=1)
    np.maximum.at(errors, interval, np.where(np.isfinite(excess), excess, 0.0))
    times, ratios = torque_ratios(plan, plan.replay)
    ratio = np.max(ratios, axis=1) / TORQUE_TOLERANCE
    at = np.clip(np.searchsorted(traj.t, times, side="right") - 1, 0, N - 1)
    np.maximum.at(errors, at, ratio)
    return errors


def refined_mesh(plan) -> np.ndarray:
    """The next mesh of an unverified plan (boundaries in [0, 1])."""
    mesh = plan.transcription.mesh
    errors = local_errors(plan)
    order = 3 if plan.transcription.has_midpoints else 2
    pieces = np.where(errors > 1.0, np.clip(np.ceil(errors ** (1.0 / order)), 2, MAX_PIECES), 1)
    if not np.any(pieces > 1):  # nothing stands out: double
        pieces = np.full(len(errors), 2)
    boundaries = [mesh[:1]]
    for k, count in enumerate(pieces.astype(int)):
        boundaries.append(np.linspace(mesh[k], mesh[k + 1], count + 1)[1:])
    return np.concatenate(boundaries)
