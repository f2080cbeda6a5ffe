"""``planner compare``: the optimized plan against the analytic reactionless path and a naive
baseline, all three replayed by the same independent integrator.

(a) ``reactionless``: the null-space ODE (30) integrated from the start toward the goal and
    time-scaled rest-to-rest over the same duration (where it stalls, the rest of the way is
    straight, and how close the reactionless part got is reported);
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
from planner.ocp.pipeline import Problem
from planner.ocp.plan import Plan
from planner.ocp.problem import goal_error
from planner.replay.simulate import Replay, replay_motion
from planner.theory.reactionless import reactionless_path, straight_path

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
        return LABELS[self.name]

    @property
    def objective(self) -> dict[str, float]:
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

    tol = 1e-9
    out = {"position": excess(fine["q"], problem.position_lower - tol,
                              problem.position_upper + tol),
           "velocity": excess(fine["qd"], -problem.velocity_limit * (1 + tol),
                              problem.velocity_limit * (1 + tol)),
           "torque": excess(fine["tau"], -problem.torque_limit * (1 + tol),
                            problem.torque_limit * (1 + tol))}
    out["any"] = any(v["excess"] > 0 for v in out.values())
    return out


def _path_metrics(problem, replay: Replay, q_goal) -> dict:
    metrics = replay.metrics(problem.system, 0.0)
    metrics["replay_deviation"] = None  # the motion is its own replay: nothing to compare
    metrics["goal_error"] = goal_error(problem, replay.fine["q"][-1],
                                        replay.p[-1] if problem.system.m else np.zeros(0))
    return metrics


def compare(case, *, quiet: bool = True, extra: float = 3.0, plan: Plan | None = None
            ) -> Comparison:
    """Solve (unless ``plan`` is given) and compare the three motions of ``case``."""
    if plan is None:
        case = case if isinstance(case, Case) else load_case(case)
        plan = Problem(case, quiet=quiet).solve(quiet=quiet, extra=extra)
    problem = plan.problem
    system, T = problem.system, plan.duration
    q_goal = plan.knots("q")[-1] if problem.q_goal is None else problem.q_goal
    motions = {"optimized": ComparedMotion("optimized", plan.replay, dict(plan.metrics),
                                   limit_violations(problem, plan.replay.fine),
                                   {"status": plan.status})}
    spec = problem.settings.warm_start
    law = reactionless_path(system, problem.q_start, q_goal, problem.p_start, T,
                            null_space=spec.null_space, gain=spec.gain, rtol=1e-10)
    for name, path, info in (
            ("reactionless", law.path, {"law": law.describe()}),
            ("baseline", straight_path(problem.q_start, q_goal, T), {})):
        replay = replay_motion(system, path, T, problem.p_start, problem.pd_start, extra=extra)
        motions[name] = ComparedMotion(name, replay, _path_metrics(problem, replay, q_goal),
                               limit_violations(problem, replay.fine), info)
    if problem.q_goal is None:
        motions["reactionless"].info["goal_configuration"] = q_goal
    for motion in motions.values():
        motion.info["objective_on_replay"] = objective_on_replay(problem, motion.replay)
    return Comparison(plan, {name: motions[name] for name in MOTIONS})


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
    """The comparison table (terminal or markdown)."""
    motions = comparison.motions
    header = ["", *[LABELS[m] for m in MOTIONS]]
    rows = [["objective J, replayed", *[_cell(motions[m].objective.get("total"))
                                         for m in MOTIONS]]]
    rows += [[label, *[_cell(motions[m].metrics.get(key)) for m in MOTIONS]]
             for label, key in ROWS]
    rows.append(["limit violations", *[_violation_text(motions[m].violations) for m in MOTIONS]])
    law = motions["reactionless"].info["law"]
    notes = [f"reactionless law ({law['null_space']} null space): "
             + ("reaches the goal" if law["reached"] else
                f"stalls {law['remaining']:.3g} short "
                f"({max(0.0, 100 * law['progress']):.1f}% of the way),"
                " then straight to the goal"),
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
