"""The replay gate: a plan is ``optimal`` only if its independent replay confirms everything it
claims, each check against a documented tolerance (README, "How a plan is made, and checked").

- ``passive_position``, ``passive_rate``: the planned passive motion (its interpolant) against the
  replay over the whole motion (the fine samples and the midpoints), per coordinate within
  ``max(1e-7, min(cap, 1e-3 * range))``, ``range`` the coordinate's (or rate's) range over the
  replayed motion, ``cap`` the case's ``solver.replay_tolerance`` (1e-4);
- ``objective.<term>``: each term planned against replayed, ``|J_r - J_p| <= 0.1 |J_r| + 1e-6 B``,
  B the term on the replay of the quintic baseline (evaluated only where the first part fails);
- ``limit.position``, ``limit.velocity``, ``limit.torque``: the active joints' limits on the
  replay's fine samples (20 per interval) and the interpolant's exact extrema, within 1% of the
  limit (the value is the worst excess as a fraction of the limit: negative is a margin);
- ``torque``: the planned torques at the collocation points against the inverse dynamics of the
  replayed motion at the same times, within 1e-3 of the torque limit (of the peak replayed
  torque where a joint has none);
- ``base_pitch`` (a base with yaw, pitch and roll): |pitch| on the replay within the 80 deg the
  plan keeps from the Euler singularity.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planner.model.system import PITCH_BOUND
from planner.ocp.costs import CostSum
from planner.replay.simulate import Replay, replay_motion, samples
from planner.theory.reactionless import straight_path

PASSIVE_FLOOR, PASSIVE_RANGE = 1e-7, 1e-3
OBJECTIVE_RTOL, OBJECTIVE_BASELINE = 0.1, 1e-6
LIMIT_TOLERANCE = 0.01  # of the limit
TORQUE_TOLERANCE = 1e-3  # of the torque limit


@dataclass
class Check:
    """One claim of the plan against its replay."""

    value: float
    tolerance: float
    ok: bool
    where: dict = field(default_factory=dict)  # coordinate / joint / time / term

    def as_dict(self) -> dict:
        return {"value": self.value, "tolerance": self.tolerance, "ok": self.ok, **self.where}


def passive_tolerances(plan, replay: Replay) -> tuple[np.ndarray, np.ndarray]:
    """Per passive coordinate, the tolerances of its position and of its rate:
    ``max(1e-7, min(cap, 1e-3 * range))`` with the range over the replayed motion."""
    cap, fine = plan.problem.settings.replay_tolerance, replay.fine
    return tuple(np.maximum(PASSIVE_FLOOR, np.minimum(cap, PASSIVE_RANGE * np.ptp(values, axis=0)))
                 for values in (fine["p"], fine["pd"]))


def passive_checks(plan, replay: Replay) -> dict[str, Check]:
    """The planned passive positions and rates against the replay, over the whole motion."""
    system = plan.system
    if not system.m:
        return {}
    fine = replay.fine
    mids = plan.midpoints()
    t = fine["t"] if mids is None else np.concatenate([fine["t"], mids["t"]])
    y = replay.passive_at(t)
    tolerances = passive_tolerances(plan, replay)
    out = {}
    for name, planned, replayed, tolerance in (
            ("passive_position", plan.sample("p", t), y[:, :system.m], tolerances[0]),
            ("passive_rate", plan.sample("pd", t), y[:, system.m:], tolerances[1])):
        deviation = np.abs(planned - replayed).max(axis=0)
        worst = int(np.argmax(deviation / tolerance))
        out[name] = Check(float(deviation[worst]), float(tolerance[worst]),
                          bool(np.all(deviation <= tolerance)),
                          {"coordinate": system.passive[worst]})
    return out


def objective_checks(plan, replay: Replay, baseline) -> dict[str, Check]:
    """Each objective term as planned against the same term on the replay; ``baseline()``
    returns the replay of the quintic baseline (called only where needed)."""
    problem = plan.problem
    replayed = CostSum(problem).on_replay(problem, replay)
    out = {}
    for term, planned in plan.objective.items():
        if term == "total" or term not in replayed:
            continue
        gap = abs(replayed[term] - planned)
        tolerance = OBJECTIVE_RTOL * abs(replayed[term])
        if gap > tolerance:
            B = CostSum(problem).on_replay(problem, baseline())[term]
            tolerance += OBJECTIVE_BASELINE * abs(B)
        out[f"objective.{term}"] = Check(float(gap), float(tolerance), bool(gap <= tolerance),
                                         {"planned": planned, "replayed": replayed[term]})
    return out


def limit_checks(plan, replay: Replay) -> dict[str, Check]:
    """The active limits on the fine samples and the interpolant's exact extrema."""
    problem, active = plan.problem, plan.active_trajectory()
    fine = replay.fine
    out = {}
    extrema = {"position": active.stationary_times(1), "velocity": active.stationary_times(2)}
    for kind, column in (("position", 0), ("velocity", 1)):
        t = np.concatenate([fine["t"], extrema[kind]])
        values = active.interpolate(t)[column]
        if kind == "position":
            lower, upper = problem.position_lower, problem.position_upper
            span = upper - lower  # a one-sided limit: its own size (at least 1 rad or m)
            one_side = np.where(np.isfinite(upper), np.abs(upper), np.abs(lower))
            scale = np.where(np.isfinite(span), span, np.maximum(one_side, 1.0))
        else:
            upper = problem.velocity_limit
            lower, scale = -upper, upper
        out[f"limit.{kind}"] = _excess(values, lower, upper, scale, t, problem)
    limit = problem.torque_limit
    out["limit.torque"] = _excess(fine["tau"], -limit, limit, limit, fine["t"], problem)
    return out


def _excess(values, lower, upper, scale, t, problem) -> Check:
    """The worst excess over [lower, upper] as a fraction of ``scale`` (per joint)."""
    with np.errstate(invalid="ignore"):
        excess = np.maximum(values - upper, lower - values) / scale
    limited = np.broadcast_to(np.isfinite(lower) | np.isfinite(upper), excess.shape)
    # no limit: -inf; a replay that is not finite fails
    excess = np.where(~limited, -np.inf, np.where(np.isnan(excess), np.inf, excess))
    if not np.any(limited):  # no finite limit
        return Check(float("-inf"), LIMIT_TOLERANCE, True)
    i, j = np.unravel_index(np.argmax(excess), excess.shape)
    value = float(excess[i, j])
    return Check(value, LIMIT_TOLERANCE, value <= LIMIT_TOLERANCE,
                 {"joint": problem.system.active[j], "t": float(t[i])})


def torque_ratios(plan, replay: Replay) -> tuple[np.ndarray, np.ndarray]:
    """The collocation points' times and, per point and joint, |planned - replayed torque| over
    the torque limit (the peak replayed torque where a joint has none)."""
    problem, system = plan.problem, plan.system
    times = plan.transcription.point_times(plan.duration)
    q, qd, qdd = plan.active_trajectory().interpolate(times)
    replayed = samples(system, times, q, qd, qdd, replay.passive_at(times))["tau"]
    scale = np.where(np.isfinite(problem.torque_limit), problem.torque_limit,
                     np.abs(replay.fine["tau"]).max(axis=0))
    scale = np.where(scale > 0, scale, 1.0)
    return times, np.abs(plan.tau - replayed) / scale


def torque_check(plan, replay: Replay) -> Check:
    """The planned torques at the collocation points against the replayed motion's."""
    times, ratio = torque_ratios(plan, replay)
    system = plan.system
    i, j = np.unravel_index(np.argmax(ratio), ratio.shape)
    return Check(float(ratio[i, j]), TORQUE_TOLERANCE, bool(ratio[i, j] <= TORQUE_TOLERANCE),
                 {"joint": system.active[j], "t": float(times[i])})


def pitch_check(plan, replay: Replay) -> dict[str, Check]:
    """|pitch| of a base with yaw, pitch and roll on the replay, within the bound the plan
    keeps (80 deg) plus the passive position tolerance."""
    system = plan.system
    if not system.euler_singular_dofs:
        return {}
    pitch = np.abs(replay.fine["p"][:, system.passive_position("base_pitch")])
    i = int(np.argmax(pitch))
    tolerance = PITCH_BOUND + plan.problem.settings.replay_tolerance
    return {"base_pitch": Check(float(pitch[i]), float(tolerance), bool(pitch[i] <= tolerance),
                                {"t": float(replay.fine["t"][i])})}


def verification(plan, replay: Replay, baseline) -> dict[str, Check]:
    """Every check of the gate (see the module docstring)."""
    return {**passive_checks(plan, replay), **objective_checks(plan, replay, baseline),
            **limit_checks(plan, replay), "torque": torque_check(plan, replay),
            **pitch_check(plan, replay)}


def baseline_replay(plan, q_goal, extra: float, cache: dict | None = None) -> Replay:
    """The quintic joint-space motion of the plan's task, replayed (cached by task)."""
    problem = plan.problem
    key = ("baseline", plan.duration, extra,
           *(np.asarray(v, dtype=float).tobytes() for v in
             (problem.q_start, q_goal, problem.p_start, problem.pd_start)))
    cache = {} if cache is None else cache
    if key not in cache:
        cache[key] = replay_motion(problem.system, straight_path(problem.q_start, q_goal,
                                                                 plan.duration),
                                   plan.duration, problem.p_start, problem.pd_start,
                                   extra=extra)
    return cache[key]
