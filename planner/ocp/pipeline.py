"""The one solve sequence, and a built problem solved many times.

    problem = planner.build(case)          # system, resolved task, transcribed NLP: once
    plan = problem.solve()                 # warm start -> IPOPT -> Plan -> replay
    plan = problem.solve(goal=[1.2, -0.8], duration=2.5, objective={"effort": 1e-2})

``Problem.solve`` changes only what the built NLP takes as bounds or parameters (start, goal,
duration, objective weights, warm start); anything else raises ``StructureError`` naming the
key. It never refines the grid: ``solve(case)`` does (``intervals: auto``, or ``refine``), by
building again on a mesh refined where the replay's checks fail (``planner.ocp.mesh``). Every
caller (the CLI, ``compare``, the benchmarks) goes through ``solve_once``.
"""

from __future__ import annotations

import warnings
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from planner import codegen
from planner.case import Case, format_validation_error, load_case
from planner.errors import InputError, PlannerWarning, StructureError
from planner.interrupts import activity
from planner.model.system import PartitionedSystem
from planner.model.urdf import build_system
from planner.ocp.mesh import MAX_INTERVALS, MAX_REFINEMENTS, refined_mesh
from planner.ocp.nlp import CollocationNLP
from planner.ocp.plan import Plan, make_plan, verify
from planner.ocp.problem import PlanningProblem, build_problem
from planner.ocp.stage import transcribed
from planner.ocp.warm_start import KINDS, initial_guess
from planner.replay.simulate import Replay
from planner.trajectory import Trajectory


def solve_once(nlp: CollocationNLP, problem: PlanningProblem, warm_start, *, quiet: bool = True,
               extra: float = 3.0, cache: dict | None = None, case: Case | None = None,
               multipliers: bool = False) -> Plan:
    """Warm start, IPOPT, the plan read back, its replay: the one solve sequence
    (``multipliers``: IPOPT starts from a warm-start plan's multipliers too)."""
    with activity("computing the warm start"):
        guess = initial_guess(nlp, problem, warm_start, cache)
    carried = multipliers and isinstance(warm_start, Plan) and \
        same_task(warm_start.problem, problem)
    if multipliers and not carried:
        warnings.warn(PlannerWarning(
            "multipliers=True: the warm start is not a plan of this task (on another grid at "
            "most), so IPOPT starts from its motion only"), stacklevel=3)
    duals = warm_start.multipliers if carried else None
    raw = nlp.solve(guess.pop("w"), problem, quiet=quiet, multipliers=duals)
    plan = make_plan(nlp, raw, guess, problem)
    plan.case = case
    with activity("replaying the plan"):
        return verify(plan, extra=extra, cache=cache)


GRID_KEYS = ("transcription.intervals", "transcription.mesh")


def same_task(planned: PlanningProblem, problem: PlanningProblem) -> bool:
    """Whether ``problem`` is ``planned`` on another grid at most (the same structure, start,
    goal, duration and weights): where a plan's multipliers carry over (a refinement)."""
    before, after = planned.structure(), problem.structure()
    if any(before[key] != after[key] for key in after if key not in GRID_KEYS):
        return False
    pairs = [(getattr(planned, name), getattr(problem, name))
             for name in ("q_start", "p_start", "pd_start", "q_goal", "p_goal", "duration")]
    pairs += [(getattr(planned.weights, f.name), getattr(problem.weights, f.name))
              for f in fields(problem.weights)]
    goals = planned.task_goal, problem.task_goal
    if None not in goals:
        pairs += [(goals[0].position, goals[1].position), (goals[0].rotation, goals[1].rotation)]
    return all(np.array_equal(a, b) for a, b in pairs)


class Problem:
    """A case built once (its system, its resolved task, its transcribed NLP) and solved many
    times without rebuilding. ``build_count`` counts NLP builds (one per ``Problem``).

    ``nlp_options`` are ``CollocationNLP`` keyword arguments (``midpoints``,
    ``conserve_momentum``, extra ``ipopt`` options), for ablations."""

    def __init__(self, case: Case, *, system: PartitionedSystem | None = None,
                 quiet: bool = True, cache: dict | None = None,
                 mesh: np.ndarray | None = None, resolved: PlanningProblem | None = None,
                 **nlp_options: Any) -> None:
        self.case = case
        self.mesh = None if mesh is None else tuple(float(x) for x in mesh)
        self.quiet = quiet
        self.build_count = 0
        self._nlp_options = nlp_options
        self._cache = {} if cache is None else cache  # reactionless paths, by task
        with activity("building the problem"):
            with activity("building the system"):
                self.system = system or build_system(case)
                self.problem = self._resolve(case, resolved)
            with activity("transcribing the NLP"):
                self.nlp = self._build()

    def _resolve(self, case: Case, resolved: PlanningProblem | None = None
                 ) -> PlanningProblem:
        """The case resolved against the system (or ``resolved``, that case already resolved),
        on this problem's mesh."""
        problem = resolved or build_problem(case, self.system)
        if self.mesh is None:
            return problem
        settings = replace(problem.settings, intervals=len(self.mesh) - 1, mesh=self.mesh)
        return replace(problem, settings=settings)

    def _build(self) -> CollocationNLP:
        nlp = transcribed(self.problem, quiet=self.quiet, **self._nlp_options)
        self.build_count += 1
        return nlp

    @property
    def transcription(self):
        return self.nlp.transcription

    def solve(self, *, start=None, goal=None, duration=None, objective: dict | None = None,
              warm_start=None, quiet: bool = True, extra: float = 3.0,
              multipliers: bool = False) -> Plan:
        """Solve again from a fresh warm start, without rebuilding the NLP.

        ``start``, ``goal``: active coordinates (list in coordinate order or ``{name: value}``);
        ``goal`` may be an operational goal ``{position, orientation}`` where the case has one.
        ``duration``: T, or ``{min, max}`` for a free-time case. ``objective``: ``{term:
        weight}`` for terms non-zero at build (the others keep the case's weights).
        ``warm_start``: ``reactionless``, ``linear``, ``none``, a ``Plan`` or a plan's
        ``Trajectory`` (all coordinates, passive first; e.g. a neighbour's, in a sweep).
        ``multipliers``: with a ``Plan`` of the same task (this case on another grid: a
        refinement), start IPOPT from its multipliers too, at a small barrier
        (``planner.ocp.multipliers``)."""
        motion = isinstance(warm_start, (Plan, Trajectory))
        case = self.changed(start=start, goal=goal, duration=duration, objective=objective,
                            warm_start=None if motion else warm_start)
        problem = self.problem if case is self.case else self._resolve(case)
        self.nlp.check(problem)
        self.nlp.upgrade()  # a background compile may have finished since the build
        spec = warm_start if motion else problem.settings.warm_start
        with codegen.foreground():  # the build's compile starts when this solve ends
            return solve_once(self.nlp, problem, spec, quiet=quiet, extra=extra,
                              cache=self._cache, case=case, multipliers=multipliers)

    def changed(self, *, start=None, goal=None, duration=None, objective: dict | None = None,
                warm_start: str | None = None) -> Case:
        """The case with these values in place (validated as in a case file), or the case
        itself when nothing changes."""
        changes = {"task.start": start, "task.goal": goal, "task.duration": duration,
                   "warm_start.kind": warm_start}
        changes = {key: _plain(value) for key, value in changes.items() if value is not None}
        if duration is not None and isinstance(changes["task.duration"], dict) != \
                self.problem.free_time:  # before the schema (a free-time term needs free T)
            built = "free" if self.problem.free_time else "fixed"
            raise StructureError(f"changes the structure of the NLP built for "
                                 f"{self.problem.name} (a {built} duration at build); build "
                                 "the problem again", file=self.case.label,
                                 field="task.duration")
        if warm_start is not None and warm_start not in KINDS:
            raise InputError(f"'{warm_start}' is not one of {', '.join(KINDS)}, a Plan or "
                             "a Trajectory",
                             file=self.case.label, field="warm_start")
        for term, weight in (objective or {}).items():
            if term not in type(self.case.objective).model_fields:
                raise InputError(f"unknown objective term '{term}'", file=self.case.label,
                                 field=f"objective.{term}")
            changes[f"objective.{term}"] = _plain(weight)
        if not changes:
            return self.case
        case = self.case.model_copy(deep=True)
        for key, value in changes.items():
            section, name = key.split(".")
            try:
                setattr(getattr(case, section), name, value)
            except ValidationError as error:
                field, message = format_validation_error(error)
                raise InputError(message, file=case.label,
                                 field=f"{section}.{field}" if field else key) from None
        return case

    def remeshed(self, mesh: np.ndarray, plan: Plan | None = None) -> Problem:
        """The same case (or the case ``plan`` solved: a ``solve`` with changes) on another mesh
        (interval boundaries in [0, 1]): a new build (the system and its per-system functions,
        the resolved task and the warm-start cache are shared)."""
        case, resolved = (self.case, self.problem) if plan is None else \
            (plan.case, plan.problem)
        return Problem(case, system=self.system, quiet=self.quiet, cache=self._cache,
                       mesh=mesh, resolved=resolved, **self._nlp_options)


def _plain(value):
    """numpy arrays and tuples as the lists a case holds."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    return value


def build(case: Case | str | Path, **nlp_options: Any) -> Problem:
    """Build a case (or a case file) once, to solve it many times (``Problem.solve``)."""
    return Problem(case if isinstance(case, Case) else load_case(case), **nlp_options)


def solve(case: Case | str | Path, *, refine: bool = False, quiet: bool = False,
          extra: float = 3.0) -> Plan:
    """Plan the case's motion: build, warm start, IPOPT, replay. With ``intervals: auto`` (the
    default) or ``refine``, while the replay fails a check, build again on a mesh refined where
    the error is (``planner.ocp.mesh``), warm-started by the last plan: up to
    ``MAX_REFINEMENTS`` refinements or ``MAX_INTERVALS`` intervals."""
    problem = Problem(case if isinstance(case, Case) else load_case(case), quiet=quiet)
    return solve_refined(problem, refine=refine, quiet=quiet, extra=extra)


def solve_refined(problem: Problem, *, refine: bool = False, quiet: bool = True,
                  extra: float = 3.0, **changes: Any) -> Plan:
    """``problem.solve(**changes)`` (start, goal, duration, objective, warm_start), then, with
    ``intervals: auto`` or ``refine``, refined alone while the replay fails a check (as
    ``solve``): the built problem stays on its grid, each refinement is a build of this case."""
    with codegen.foreground():  # no compile beside the refinements' builds and solves
        return _solve_refined(problem, refine=refine, quiet=quiet, extra=extra, **changes)


def _solve_refined(problem: Problem, *, refine: bool, quiet: bool, extra: float,
                   **changes: Any) -> Plan:
    plan = problem.solve(quiet=quiet, extra=extra, **changes)
    attempts = [_attempt(plan)]
    reason = "verified" if plan.verified else plan.status
    requested = problem.problem.settings.requested
    if refine or problem.problem.settings.auto:
        while plan.status == "unverified":
            if len(attempts) > MAX_REFINEMENTS:
                reason = f"still unverified after {MAX_REFINEMENTS} refinements"
                break
            mesh = refined_mesh(plan)
            if len(mesh) - 1 > MAX_INTERVALS:
                reason = f"still unverified: the next mesh has more than {MAX_INTERVALS} " \
                    "intervals"
                break
            refined = problem.remeshed(mesh, plan)
            candidate = refined.solve(quiet=quiet, extra=extra, warm_start=plan,
                                      multipliers=True)
            attempts.append(_attempt(candidate))
            if candidate.status in ("failed", "infeasible"):  # keep the converged plan
                reason = f"the solve on {candidate.transcription.intervals} intervals " \
                    f"ended {candidate.status}"
                break
            problem, plan = refined, candidate
            reason = "verified" if plan.verified else plan.status
    plan.attempts = attempts
    plan.refinement = {"requested": requested, "refinements": len(attempts) - 1,
                       "reason": reason}
    return plan


def _attempt(plan: Plan) -> dict:
    return {"intervals": plan.transcription.intervals, "status": plan.status,
            "failed_checks": plan.failed_checks,
            "replay_deviation": plan.metrics["replay_deviation"],
            "iterations": plan.iterations}


def simulate(plan: Plan, extra: float = 3.0) -> Replay:
    """Replay a plan with the independent integrator (and update its metrics and status)."""
    return verify(plan, extra=extra).replay
