"""``planner compare``: the optimized plan against the analytic reactionless path and a naive
baseline, all three replayed by the same independent integrator.

(a) ``reactionless``: the null-space ODE (30) integrated from the start toward the goal and
    time-scaled rest-to-rest over the same duration. Where it stalls, the arm rests where it
    stalled and goes straight to the goal in the rest of T: the split of T is the default one
    (equal peak accelerations) if its replay keeps the limits, else the one with the most limit
    margin; if no split keeps them, (a) has no objective (``null``) and a ``note`` says why: a
    limit-breaking finish is never tabulated as the law's result;
(b) ``optimized``: the plan of ``planner solve``, replayed;
(c) ``baseline``: quintic joint-space interpolation of the same duration.

Every motion is checked against the joint position, velocity and torque limits on the replay's
fine grid: violations are reported (how much, where), not hidden.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planner.case import Case, load_case
from planner.interrupts import staged_directory, write_text
from planner.jsonio import dumps
from planner.ocp.costs import objective_on_replay
from planner.ocp.pipeline import solve
from planner.ocp.plan import Plan
from planner.ocp.problem import goal_error
from planner.replay.simulate import Replay, replay_motion
from planner.theory.reactionless import (
    REACH_TOLERANCE,
    ReactionlessPath,
    reactionless_path,
    straight_path,
)

MOTIONS = ("reactionless", "optimized", "baseline")
LABELS = {"reactionless": "(a) reactionless path", "optimized": "(b) optimized plan",
          "baseline": "(c) quintic baseline"}


@dataclass
class ComparedMotion:
    """One of the three motions: its replay, metrics and limit check."""

    name: str
    replay: Replay
    metrics: dict
    violations: dict
    info: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"metrics": self.metrics, "objective": self.objective,
                "limit_violations": self.violations, **self.info}

    @property
    def label(self) -> str:
        if self.info.get("feasible") is False:
            return LABELS[self.name] + " (breaks the limits)"
        return LABELS[self.name]

    @property
    def objective(self) -> dict[str, float] | None:
        """The case's objective on the replay; None for a motion (a) that has none."""
        return self.info.get("objective_on_replay", {})


@dataclass
class Comparison:
    plan: Plan
    motions: dict[str, ComparedMotion]

    @property
    def system(self):
        return self.plan.system

    def as_dict(self) -> dict:
        out = {name: motion.as_dict() for name, motion in self.motions.items()}
        out["case"] = self.system.name
        out["duration"] = self.plan.duration
        out["passive_coordinates"] = self.system.passive
        out["active_joints"] = self.system.active
        return out


LIMIT_RTOL = 1e-9  # a velocity or torque within (1 + this) of its limit keeps it


def limit_violations(problem, fine: dict) -> dict:
    """Largest excess over each limit on the replay's samples (0 when within)."""
    def excess(values, lower, upper):
        over = np.maximum(values - upper, 0.0)
        under = np.maximum(lower - values, 0.0)
        worst = np.maximum(over, under)
        j = np.unravel_index(np.argmax(worst), worst.shape) if worst.size else (0, 0)
        value = float(worst.max()) if worst.size else 0.0
        return {"excess": value, "joint": problem.system.active[j[1]] if value > 0 else None,
                "t": float(fine["t"][j[0]]) if value > 0 else None}

    tol = LIMIT_RTOL
    out = {"position": excess(fine["q"], problem.position_lower - tol,
                              problem.position_upper + tol),
           "velocity": excess(fine["qd"], -problem.velocity_limit * (1 + tol),
                              problem.velocity_limit * (1 + tol)),
           "torque": excess(fine["tau"], -problem.torque_limit * (1 + tol),
                            problem.torque_limit * (1 + tol))}
    out["any"] = any(v["excess"] > 0 for v in out.values())
    return out


def peak_limit_ratio(problem, fine: dict) -> float:
    """The largest |q'| / velocity limit and |tau| / torque limit on the replay's samples (the
    limits are kept when it is at most 1 + LIMIT_RTOL); 0 without finite limits."""
    ratios = [0.0]
    for values, limit in ((fine["qd"], problem.velocity_limit),
                          (fine["tau"], problem.torque_limit)):
        finite = np.isfinite(limit)
        if values.size and np.any(finite):
            ratios.append(float((np.abs(values[:, finite]) / limit[finite]).max()))
    return max(ratios)


def _path_metrics(problem, replay: Replay, q_goal) -> dict:
    metrics = replay.metrics(problem.system, 0.0)
    metrics["replay_deviation"] = None  # the motion is its own replay: nothing to compare
    metrics["goal_error"] = goal_error(problem, replay.fine["q"][-1],
                                        replay.p[-1] if problem.system.m else np.zeros(0))
    return metrics


def _replayed(name: str, problem, path, T: float, q_goal, extra: float,
              info: dict) -> ComparedMotion:
    replay = replay_motion(problem.system, path, T, problem.p_start, problem.pd_start,
                           extra=extra)
    return ComparedMotion(name, replay, _path_metrics(problem, replay, q_goal),
                          limit_violations(problem, replay.fine), info)


def compare(case, *, quiet: bool = True, extra: float = 3.0, plan: Plan | None = None
            ) -> Comparison:
    """Solve (unless ``plan`` is given) and compare the three motions of ``case``."""
    if plan is None:
        case = case if isinstance(case, Case) else load_case(case)
        plan = solve(case, quiet=quiet, extra=extra)  # refined as planner solve does
    problem = plan.problem
    T = plan.duration
    q_goal = plan.knots("q")[-1] if problem.q_goal is None else problem.q_goal
    motions = {"optimized": ComparedMotion("optimized", plan.replay, dict(plan.metrics),
                                   limit_violations(problem, plan.replay.fine),
                                   {"status": plan.status})}
    spec = problem.settings.warm_start
    law = reactionless_path(problem.system, problem.q_start, q_goal, problem.p_start, T,
                            null_space=spec.null_space, gain=spec.gain)
    motions["reactionless"] = reactionless_motion(problem, law, T, q_goal, extra)
    motions["baseline"] = _replayed("baseline", problem, straight_path(problem.q_start, q_goal, T),
                                    T, q_goal, extra, {})
    if problem.q_goal is None:
        motions["reactionless"].info["goal_configuration"] = q_goal
    for motion in motions.values():
        if "objective_on_replay" not in motion.info:
            motion.info["objective_on_replay"] = objective_on_replay(problem, motion.replay)
    return Comparison(plan, {name: motions[name] for name in MOTIONS})


def reactionless_motion(problem, law: ReactionlessPath, T: float, q_goal,
                        extra: float = 3.0) -> ComparedMotion:
    """Motion (a): the law's path where it reaches the goal; where it stalls, its part and a
    straight finish in the rest of T, split by ``choose_finish``; without an objective (and
    with a note saying why) where no split keeps the limits."""
    finish = None if law.reached else choose_finish(problem, law, T)
    path = law.path if law.reached else law.finished(finish["law_share"])
    stalled_at = None if law.reached else {"t": float(T * finish["law_share"]), "q": law.end}
    motion = _replayed("reactionless", problem, path, T, q_goal, extra, {
        "law": law.describe(), "reached": law.reached, "progress": law.progress,
        "stalled_at": stalled_at, "finish": finish})
    feasible = law.reached or not motion.violations["any"]
    motion.info["feasible"] = feasible
    if finish is not None:  # the pick's own ratio, on its full-accuracy replay
        finish["peak_limit_ratio"] = peak_limit_ratio(problem, motion.replay.fine)
    motion.info["note"] = law_note(law, finish, None if feasible else motion.violations)
    if not feasible:
        motion.info["objective_on_replay"] = None
    return motion


FINISH_SHARES = np.linspace(0.1, 0.9, 9)  # of T to the law's part: the scan of choose_finish
SEARCH_RTOL = 1e-6  # the scan's replays (peak ratios to ~1e-6)


def choose_finish(problem, law: ReactionlessPath, T: float) -> dict:
    """How a stalled law's motion splits T between its part and the straight finish: the
    default split (equal peak accelerations) where its replay keeps the velocity and torque
    limits, else the split of least ``peak_limit_ratio`` (the most margin: a scan of
    ``FINISH_SHARES``, refined by golden section around the best); all of T straight when the
    law stalled at the start."""
    def ratio(share: float) -> float:  # a search: the pick is replayed again at full rtol
        replay = replay_motion(problem.system, law.finished(share), T, problem.p_start,
                               problem.pd_start, extra=0.0, rtol=SEARCH_RTOL)
        return peak_limit_ratio(problem, replay.fine)

    share = law.default_share
    peak = ratio(share)
    if law.law_length < 1e-9:
        return {"law_share": 0.0, "rule": "straight", "peak_limit_ratio": peak}
    if peak <= 1.0 + LIMIT_RTOL:
        return {"law_share": share, "rule": "equal peak accelerations", "peak_limit_ratio": peak}
    share, peak = _least(ratio, FINISH_SHARES)
    return {"law_share": float(share), "rule": "most limit margin", "peak_limit_ratio": peak}


def _least(f, grid: np.ndarray, iterations: int = 10) -> tuple[float, float]:
    """(x, f(x)) of the least f over a grid in (0, 1), refined by golden section between the
    best point's neighbours (0 or 1 beyond the ends; f unimodal there, never evaluated at
    them)."""
    values = [f(float(x)) for x in grid]
    k = int(np.argmin(values))
    best = (float(grid[k]), values[k])
    a = float(grid[k - 1]) if k > 0 else 0.0
    b = float(grid[k + 1]) if k < len(grid) - 1 else 1.0
    golden = (np.sqrt(5.0) - 1.0) / 2.0
    c, d = b - golden * (b - a), a + golden * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iterations):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - golden * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + golden * (b - a)
            fd = f(d)
    return min([best, (c, fc), (d, fd)], key=lambda pair: pair[1])


def law_note(law: ReactionlessPath, finish: dict | None, violations: dict | None) -> str:
    """What motion (a) is, in one line; with ``violations`` (no split keeps the limits), why
    it has no objective."""
    if law.reached:
        return f"reaches the goal (within {REACH_TOLERANCE:g})"
    text = (f"stalls {law.remaining:.3g} short ({max(0.0, 100 * law.progress):.1f}% of the "
            "way)")
    broken = None if violations is None else _violation_text(violations)
    if finish["rule"] == "straight":
        return text + (" at the start: the motion is the straight line over all of T"
                       if broken is None else
                       f" at the start, and the straight line over all of T breaks the limits "
                       f"({broken}): no objective")
    rest = f"{finish['law_share'] * law.path.duration:.3g} s"
    if broken is not None:
        return text + ("; no split of T between its path and a straight finish keeps the "
                       f"limits (the least-violating, resting from t = {rest}: {broken}): "
                       "no objective")
    how = ("split for equal peak accelerations" if finish["rule"] == "equal peak accelerations"
           else "the split with the most limit margin")
    return text + f", rests there from t = {rest}, then straight to the goal ({how})"


ROWS = [
    ("base attitude change at T [rad]", "base_attitude_change"),
    ("peak base attitude change [rad]", "peak_base_attitude_change"),
    ("peak reaction force [N]", "max_reaction_force"),
    ("peak reaction moment [N m]", "max_reaction_moment"),
    ("residual vibration energy [J]", "residual_vibration_energy"),
    ("residual vibration amplitude", "residual_vibration_amplitude"),
    ("effort [N^2 m^2 s]", "effort"),
    ("peak torque [N m]", "peak_torque"),
    ("goal error", "goal_error"),
]


def _cell(value) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:.3e}"


def table(comparison: Comparison, markdown: bool = False) -> str:
    """The comparison table (terminal or markdown). A motion without an objective (a stalled
    law that no split finishes within the limits) shows "n/a" for it and its metrics; its
    limit violations and the note say why."""
    motions = comparison.motions
    header = ["", *[LABELS[m] for m in MOTIONS]]
    shown = {m: motions[m].metrics if motions[m].objective is not None else {} for m in MOTIONS}
    rows = [["objective J, replayed", *[_cell((motions[m].objective or {}).get("total"))
                                         for m in MOTIONS]]]
    rows += [[label, *[_cell(shown[m].get(key)) for m in MOTIONS]] for label, key in ROWS]
    rows.append(["limit violations", *[_violation_text(motions[m].violations) for m in MOTIONS]])
    law = motions["reactionless"].info["law"]
    notes = [f"reactionless law ({law['null_space']} null space): "
             + motions["reactionless"].info["note"],
             f"optimized plan: {comparison.plan.status}, replay deviation "
             f"{comparison.plan.metrics['replay_deviation']:.2e}"]
    if markdown:
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join([*lines, "", *[f"- {n}" for n in notes]])
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    fmt = "  ".join(f"{{:<{w}}}" if i == 0 else f"{{:>{w}}}" for i, w in enumerate(widths))
    return "\n".join([fmt.format(*header), *[fmt.format(*r) for r in rows], *notes])


def _violation_text(v: dict) -> str:
    parts = [f"{kind} +{v[kind]['excess']:.2g} ({v[kind]['joint']})"
             for kind in ("position", "velocity", "torque") if v[kind]["excess"] > 0]
    return "; ".join(parts) if parts else "none"


def write(comparison: Comparison, out_dir: str | Path, plots: bool = True) -> dict[str, Path]:
    """comparison.json, comparison.md and the figures; a new folder appears with all of them or
    not at all, each file is replaced atomically (``planner.interrupts``)."""
    with staged_directory(out_dir) as stage:
        out = stage.path
        paths = {"json": out / "comparison.json", "markdown": out / "comparison.md"}
        write_text(paths["json"], dumps(comparison.as_dict()) + "\n")
        name = comparison.system.name
        write_text(paths["markdown"], f"# {name}: reactionless path, optimized plan, baseline"
                   f"\n\nT = {comparison.plan.duration:g} s, each motion replayed by the "
                   "independent integrator.\n\n" + table(comparison, markdown=True) + "\n")
        if plots:
            from planner.io.plots import plot_comparison

            paths.update(plot_comparison(comparison, out))
    return {key: stage.final(path) for key, path in paths.items()}
