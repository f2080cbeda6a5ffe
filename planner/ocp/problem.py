"""A planning problem: the case's task, limits, objective and solver settings resolved against its
system.

Everything here is numeric and checked: vectors are in coordinate order, limits are arrays
(``inf`` where unbounded), objective weights are per coordinate; errors name the field. The
problem carries everything the layers above need (its settings, the label its errors name), so
nothing reads the case behind it. ``structure()`` is what a built NLP depends on: two problems
with the same structure are solved by the same NLP with other bounds and parameters.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pinocchio as pin

from planner.case import (
    DEFAULT_INTERVALS,
    Case,
    Duration,
    OperationalGoal,
    ReactionWeights,
    WarmStart,
    resolve_coordinates,
)
from planner.errors import InputError
from planner.model.numeric import equilibrium_residual, is_minimum, static_equilibrium
from planner.model.physical import check_mass_matrix
from planner.model.system import PITCH_BOUND, PartitionedSystem
from planner.ocp.transcription import graded_mesh

ROTATION_COMPONENTS = ("roll", "pitch", "yaw")
TERMS = ("base_reaction", "base_motion", "base_attitude", "residual_vibration", "effort",
         "smoothness", "jerk", "time")


@dataclass(frozen=True)
class TaskGoal:
    """An operational-frame goal on the selected components (world frame)."""

    position: np.ndarray | None  # 3
    rotation: np.ndarray | None  # 3 x 3, world_R_frame
    position_rows: list[int]  # which of x, y, z
    rotation_rows: list[int]  # which of roll (x), pitch (y), yaw (z) of the orientation error
    tolerance: float


@dataclass(frozen=True)
class Weights:
    """Resolved objective weights (0 = term absent)."""

    reaction_force: float = 0.0
    reaction_moment: float = 0.0
    reaction_static: bool = False  # base_reaction includes the static wrench (static: include)
    base_motion: np.ndarray = field(default_factory=lambda: np.zeros(0))  # per passive coord
    base_attitude: float = 0.0
    residual_vibration: float = 0.0
    effort: float = 0.0
    smoothness: float = 0.0
    jerk: float = 0.0
    time: float = 0.0

    def active_terms(self) -> list[str]:
        terms = []
        if self.reaction_force or self.reaction_moment:
            terms.append("base_reaction")
        if np.any(self.base_motion):
            terms.append("base_motion")
        for name in ("base_attitude", "residual_vibration", "effort", "smoothness", "jerk",
                     "time"):
            if getattr(self, name):
                terms.append(name)
        return terms


@dataclass(frozen=True)
class Settings:
    """How the problem is transcribed, started and solved (the case's ``transcription``,
    ``warm_start`` and ``solver`` sections)."""

    method: str
    intervals: int
    requested: int | str  # the case's transcription.intervals: a number or "auto"
    mesh: tuple[float, ...] | None  # interval boundaries in [0, 1] (None: uniform)
    warm_start: WarmStart
    ipopt: dict[str, Any]
    replay_tolerance: float
    compile: bool | str
    derivatives: str
    backend: str = "ipopt"
    fatrop: dict[str, Any] = field(default_factory=dict)

    @property
    def auto(self) -> bool:
        return self.requested == "auto"

    @classmethod
    def of_case(cls, case: Case) -> Settings:
        requested = case.transcription.intervals
        mesh = tuple(graded_mesh(DEFAULT_INTERVALS).tolist()) if requested == "auto" else None
        return cls(method=case.transcription.method,
                   intervals=len(mesh) - 1 if mesh else requested,
                   requested=requested, mesh=mesh, warm_start=case.warm_start.model_copy(),
                   ipopt=dict(case.solver.ipopt),
                   replay_tolerance=case.solver.replay_tolerance, compile=case.solver.compile,
                   derivatives=case.solver.derivatives, backend=case.solver.backend,
                   fatrop=dict(case.solver.fatrop))


@dataclass(frozen=True)
class PlanningProblem:
    """A rest-to-rest point-to-point motion of the arm of ``system``."""

    system: PartitionedSystem
    name: str
    label: str  # where error messages say the problem came from (the case file)
    settings: Settings
    q_start: np.ndarray
    q_goal: np.ndarray | None  # joint-space goal, or None with ``task_goal``
    task_goal: TaskGoal | None
    p_start: np.ndarray
    pd_start: np.ndarray
    p_goal: np.ndarray | None
    duration: float  # nominal T (the midpoint of [min, max] for a free final time)
    duration_bounds: tuple[float, float]  # equal for a fixed T
    rest: str  # velocity | acceleration
    torque_limit: np.ndarray
    velocity_limit: np.ndarray
    position_lower: np.ndarray  # active
    position_upper: np.ndarray
    passive_lower: np.ndarray
    passive_upper: np.ndarray
    weights: Weights

    @property
    def free_time(self) -> bool:
        return self.duration_bounds[0] != self.duration_bounds[1]

    @property
    def has_potential(self) -> bool:
        """Whether the passive coordinates have a potential (springs or gravity)."""
        return self.system.has_potential

    @property
    def gravity_acts(self) -> bool:
        return self.system.gravity_acts

    @property
    def wrench_mode(self) -> bool | str:
        """What the NLP lifts as the base wrench: the whole wrench (True), or "dynamic", the
        wrench minus its static part at rest (``base_reaction`` with ``static: exclude`` under
        gravity; without gravity the two are the same)."""
        dynamic = self.gravity_acts and not self.weights.reaction_static
        return "dynamic" if dynamic else True

    def structure(self) -> dict[str, Any]:
        """What an NLP built for this problem depends on, by the case key that sets it."""
        goal = self.task_goal
        return {
            "model": self.system.content_key(),
            "transcription.method": self.settings.method,
            "transcription.intervals": self.settings.intervals,
            "transcription.mesh": self.settings.mesh,
            "task.duration": "free" if self.free_time else "fixed",
            "task.goal": "joint" if goal is None else
            ("operational", goal.position is not None, goal.rotation is not None,
             tuple(goal.position_rows), tuple(goal.rotation_rows)),
            "task.passive_goal": self.p_goal is not None,
            "task.rest": self.rest,
            "objective.base_reaction.static": self.wrench_mode,
            "limits.position": tuple(np.isfinite(self.position_lower)
                                     | np.isfinite(self.position_upper)),
            "limits.velocity": tuple(np.isfinite(self.velocity_limit)),
            **{f"objective.{term}": term in self.weights.active_terms() for term in TERMS},
        }


def structure_change(built: PlanningProblem, new: PlanningProblem) -> str | None:
    """The first case key whose change needs a new NLP, or None: a term may be weighted 0 where
    it was not at build, not the other way round (the NLP has no variables for it)."""
    before, after = built.structure(), new.structure()
    for key, value in after.items():
        if key.startswith("objective."):
            if value and not before[key]:
                return key
        elif value != before[key]:
            return key
    return None


def _limit_vector(value, urdf: np.ndarray, names: list[str], *, file: str, field: str,
                  kind: str) -> np.ndarray:
    if value == "urdf":
        out = np.asarray(urdf, dtype=float).copy()
        out[~np.isfinite(out)] = np.inf
        zero = [names[i] for i in np.flatnonzero(out <= 0.0)]
        if zero:
            raise InputError(f"the URDF gives joint '{zero[0]}' no {kind} limit (0); "
                             f"set {field} explicitly", file=file, field=field)
        return out
    if value == "none":
        return np.full(len(names), np.inf)
    if isinstance(value, (int, float)):
        out = np.full(len(names), float(value))
    else:
        out = resolve_coordinates(value, names, file=file, field=field, default=np.inf)
    if np.any(out <= 0.0):
        raise InputError("limits must be positive", file=file, field=field)
    return out


def build_problem(case: Case, system: PartitionedSystem) -> PlanningProblem:
    """Resolve ``case``'s task against ``system`` (errors name the field)."""
    file = case.label
    _check_plannable(case, system)
    task = case.task
    limits = _limits(case, system)
    q_start = resolve_coordinates(task.start, system.active, file=file, field="task.start")
    _check_within(q_start, limits["position_lower"], limits["position_upper"], system.active,
                  file, "task.start")
    q_goal, task_goal = None, None
    if isinstance(task.goal, OperationalGoal):
        task_goal = _task_goal(task.goal, system, task.goal_tolerance, file)
    else:
        q_goal = resolve_coordinates(task.goal, system.active, file=file, field="task.goal")
        _check_within(q_goal, limits["position_lower"], limits["position_upper"],
                      system.active, file, "task.goal")
    p_start, pd_start = _passive_start(case, system, q_start)
    check_mass_matrix(system, p_start, q_start, file=file, field="task.start",
                      where="task.start")
    p_goal = None if task.passive_goal is None else resolve_coordinates(
        task.passive_goal.p, system.passive, file=file, field="task.passive_goal.p")
    if isinstance(task.duration, Duration):
        bounds = (task.duration.min, task.duration.max)
        duration = 0.5 * (bounds[0] + bounds[1])
    else:
        duration = float(task.duration)
        bounds = (duration, duration)
    weights = _weights(case, system, free_time=bounds[0] != bounds[1])
    if weights.residual_vibration and system.gravity_acts and system.has_free_base:
        raise InputError("a free base under gravity has no equilibrium to vibrate about",
                         file=file, field="objective.residual_vibration")
    problem = PlanningProblem(
        system=system, name=case.name or system.name, label=file,
        settings=Settings.of_case(case), q_start=q_start, q_goal=q_goal, task_goal=task_goal,
        p_start=p_start, pd_start=pd_start, p_goal=p_goal, duration=duration,
        duration_bounds=bounds, rest=task.rest, weights=weights, **limits)
    if case.objective.jerk == "auto" and case.transcription.method == "hermite-simpson":
        jerk = auto_jerk_weight(problem, goal_configuration(problem))
        problem = replace(problem, weights=replace(weights, jerk=jerk))
    return problem


JERK_RATIO = 3e-10  # the auto jerk weight: what the quintic pays for its jerk, over its effort


def auto_jerk_weight(problem: PlanningProblem, q_goal: np.ndarray) -> float:
    """The default ``jerk`` weight: ``JERK_RATIO * E_B / K_B``, with E_B the effort term of the
    quintic rest-to-rest motion to the goal (numeric inverse dynamics, passive coordinates held
    at their start; the effort weight 1e-3 where effort is not weighted) and K_B its jerk
    integral 720 |q_goal - q_start|^2 / T^5. A motion as smooth as the quintic pays 1e-8 of
    that effort; one whose jerk integral is 10^6 times the quintic's (an impulsive optimum, a
    light joint that neither cost nor dynamics sees) pays 1%: enough to resolve its
    accelerations on the grid (measured in results/BENCHMARKS.md)."""
    system, T = problem.system, problem.duration
    with np.errstate(all="ignore"):
        distance = float(np.sum((q_goal - problem.q_start) ** 2))
    if distance == 0.0 or not np.isfinite(distance):
        return 0.0
    t = np.linspace(0.0, T, 201)
    s, sd, sdd = (t / T), np.full_like(t, 1.0 / T), np.zeros_like(t)
    profile = (10 * s**3 - 15 * s**4 + 6 * s**5, (30 * s**2 - 60 * s**3 + 30 * s**4) * sd,
               (60 * s - 180 * s**2 + 120 * s**3) * sd**2 + sdd)
    step = q_goal - problem.q_start
    model, data = system.model, system.model.createData()
    zero = np.zeros(system.m)
    effort = 0.0
    torques = []
    for i in range(len(t)):
        q, qd, qdd = (problem.q_start + profile[0][i] * step, profile[1][i] * step,
                      profile[2][i] * step)
        tau = pin.rnea(model, data, system.full_configuration(problem.p_start, q),
                       system.full_configuration(zero, qd), system.full_configuration(zero, qdd))
        torques.append(np.sum(tau[system.active_index] ** 2))
    with np.errstate(all="ignore"):
        effort = (problem.weights.effort or 1e-3) * float(np.trapezoid(torques, t))
        weight = JERK_RATIO * effort / (720.0 * distance / T**5)
    return weight if np.isfinite(weight) else 0.0  # a goal too far for any weight to mean much


def _check_plannable(case: Case, system: PartitionedSystem) -> None:
    """The sections a plan needs, and the combinations it cannot have."""
    file = case.label
    if system.secondary:
        raise InputError("secondary (macro-mini) joints are for analysis only; planning needs "
                         "passive coordinates", file=file, field="model.secondary_joints")
    task = case.task
    if task is None:
        raise InputError("is required to plan a motion", file=file, field="task")
    for key in ("start", "goal"):
        if getattr(task, key) is None:
            raise InputError("is required to plan a motion", file=file, field=f"task.{key}")
    if case.warm_start.null_space == "attitude" and not system.attitude_null_space_defined:
        raise InputError("the attitude-only null space needs a free base with rotation dofs "
                         "and no other passive coordinates", file=file,
                         field="warm_start.null_space")
    for term in ("jerk", "smoothness"):
        weight = getattr(case.objective, term)
        if isinstance(weight, float) and weight and case.transcription.method == "trapezoidal":
            raise InputError("needs the hermite-simpson transcription (the trapezoidal "
                             "interpolant's acceleration, and so its torque, jumps at the knots)",
                             file=file, field=f"objective.{term}")
    if task.rest == "acceleration" and case.transcription.method == "trapezoidal":
        raise InputError("rest: acceleration needs the hermite-simpson transcription (the "
                         "trapezoidal interpolant does not use the knot accelerations)",
                         file=file, field="task.rest")
    _refuse_locked_names(case, system)


def _refuse_locked_names(case: Case, system: PartitionedSystem) -> None:
    """A locked joint is not a coordinate: naming one where coordinates are named is an
    error that says so (rather than an unknown name)."""
    task, limits = case.task, case.limits
    passive = task.passive_start if not isinstance(task.passive_start, str) else None
    maps = {"task.start": task.start, "task.goal": task.goal,
            "limits.torque": limits.torque, "limits.velocity": limits.velocity,
            "task.passive_start.p": passive and passive.p,
            "task.passive_start.pd": passive and passive.pd,
            "task.passive_goal.p": task.passive_goal and task.passive_goal.p}
    for where, value in maps.items():
        for name in value if isinstance(value, dict) else ():
            if name in system.locked:
                raise InputError(f"joint '{name}' is locked (model.locked_joints): not a "
                                 "coordinate", file=case.label, field=f"{where}.{name}")


def _limits(case: Case, system: PartitionedSystem) -> dict[str, np.ndarray]:
    """Torque, velocity and position limits of the active joints, position limits of the
    passive ones (arrays, inf where unbounded)."""
    file = case.label
    urdf = system.active_limits()
    unbounded = case.limits.position == "none"
    passive = [np.asarray(limit)[system.passive_index].copy()
               for limit in (system.model.lowerPositionLimit, system.model.upperPositionLimit)]
    if system.euler_singular_dofs:  # stay clear of the Euler singularity at pitch = +-90 deg
        pitch = system.passive_position("base_pitch")
        passive[0][pitch], passive[1][pitch] = -PITCH_BOUND, PITCH_BOUND
    return {
        "torque_limit": _limit_vector(case.limits.torque, urdf["effort"], system.active,
                                      file=file, field="limits.torque", kind="effort"),
        "velocity_limit": _limit_vector(case.limits.velocity, urdf["velocity"], system.active,
                                        file=file, field="limits.velocity", kind="velocity"),
        "position_lower": np.full(system.n, -np.inf) if unbounded else urdf["lower"],
        "position_upper": np.full(system.n, np.inf) if unbounded else urdf["upper"],
        "passive_lower": np.where(unbounded_passive(system), -np.inf, passive[0])
        if unbounded else passive[0],
        "passive_upper": np.where(unbounded_passive(system), np.inf, passive[1])
        if unbounded else passive[1],
    }


def unbounded_passive(system: PartitionedSystem) -> np.ndarray:
    """Passive coordinates that ``limits.position: none`` unbounds (all but the pitch bound
    that keeps a free base away from its Euler singularity)."""
    keep = np.zeros(system.m, dtype=bool)
    if system.euler_singular_dofs:
        keep[system.passive_position("base_pitch")] = True
    return ~keep


def _passive_start(case: Case, system: PartitionedSystem, q_start: np.ndarray):
    """(p, p') at t = 0: as given (a map may name some coordinates only: the others start at
    zero), or at rest at the static equilibrium of the arm at its start."""
    ps, file = case.task.passive_start, case.label
    if ps is None:  # under gravity at rest where it can be: its static equilibrium
        ps = "equilibrium" if system.gravity_acts and not system.has_free_base and system.m \
            else "zero"
    if ps == "equilibrium":
        return _equilibrium_start(system, q_start, file), np.zeros(system.m)
    if ps == "zero":
        return np.zeros(system.m), np.zeros(system.m)
    p_start = np.zeros(system.m) if ps.p is None else resolve_coordinates(
        ps.p, system.passive, file=file, field="task.passive_start.p", default=0.0)
    pd_start = np.zeros(system.m) if ps.pd is None else resolve_coordinates(
        ps.pd, system.passive, file=file, field="task.passive_start.pd", default=0.0)
    if system.attitude_singularity(p_start) is not None:
        raise InputError("base_pitch is at the Euler singularity (|cos pitch| < 1e-3, where yaw "
                         "and roll align); plans keep |pitch| <= 80 deg", file=file,
                         field="task.passive_start.p")
    return p_start, pd_start


def _equilibrium_start(system: PartitionedSystem, q_start: np.ndarray, file: str) -> np.ndarray:
    """The static equilibrium of the passive coordinates with the arm at its start: the
    minimum of the potential that Newton reaches from p = 0 (a maximum is refused)."""
    if system.has_free_base and system.gravity_acts:
        raise InputError("a free base under gravity has no equilibrium (it falls)", file=file,
                         field="task.passive_start")
    try:
        p = static_equilibrium(system, q_start)
    except InputError as error:
        raise error.at(file=file, field="task.passive_start") from None
    if equilibrium_residual(system, p, q_start) > 1e-9:
        raise InputError("Newton from p = 0 finds no static equilibrium (springs and gravity do "
                         "not balance); give task.passive_start", file=file,
                         field="task.passive_start")
    if not is_minimum(system, p, q_start):
        raise InputError("the equilibrium nearest p = 0 is not a minimum of the potential (an "
                         "unstable one); give task.passive_start", file=file,
                         field="task.passive_start")
    return p


def _check_within(q, lower, upper, names, file, field_name):
    for i, name in enumerate(names):
        if not lower[i] - 1e-12 <= q[i] <= upper[i] + 1e-12:
            raise InputError(f"{name} = {q[i]:g} is outside its position limits "
                             f"[{lower[i]:g}, {upper[i]:g}]", file=file, field=field_name)


def _task_goal(goal: OperationalGoal, system: PartitionedSystem, tolerance: float,
               file: str) -> TaskGoal:
    position_rows = [i for i, c in enumerate("xyz") if c in system.components]
    rotation_rows = [i for i, c in enumerate(ROTATION_COMPONENTS) if c in system.components]
    if goal.position is not None and not position_rows:
        raise InputError("model.end_effector.components select no position component",
                         file=file, field="task.goal.position")
    if goal.orientation is not None and not rotation_rows:
        raise InputError("model.end_effector.components select no orientation component",
                         file=file, field="task.goal.orientation")
    rotation = None
    if goal.orientation is not None:
        w, x, y, z = goal.orientation.quaternion_wxyz
        rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
    return TaskGoal(
        position=None if goal.position is None else np.asarray(goal.position, dtype=float),
        rotation=rotation,
        position_rows=position_rows if goal.position is not None else [],
        rotation_rows=rotation_rows if goal.orientation is not None else [],
        tolerance=tolerance)


def _weights(case: Case, system: PartitionedSystem, *, free_time: bool) -> Weights:
    objective, file = case.objective, case.label
    reaction = objective.base_reaction
    if isinstance(reaction, ReactionWeights):
        force, moment, static = reaction.force, reaction.moment, reaction.static == "include"
    else:
        force = moment = float(reaction)
        static = False
    motion = objective.base_motion
    if isinstance(motion, dict):
        base_motion = resolve_coordinates(motion, system.passive, file=file,
                                          field="objective.base_motion", default=0.0)
    else:
        base_motion = np.full(system.m, float(motion))
    if objective.base_attitude and not (system.has_free_base and system.base_rotation_dofs):
        raise InputError("applies to a free base with rotation dofs", file=file,
                         field="objective.base_attitude")
    if objective.residual_vibration and system.m == 0:
        raise InputError("needs passive coordinates", file=file,
                         field="objective.residual_vibration")
    if objective.time and not free_time:
        raise InputError("needs a free final time (task.duration: {min, max})", file=file,
                         field="objective.time")
    weights = Weights(reaction_force=force, reaction_moment=moment, reaction_static=static,
                      base_motion=base_motion,
                      base_attitude=objective.base_attitude,
                      residual_vibration=objective.residual_vibration, effort=objective.effort,
                      smoothness=objective.smoothness,
                      jerk=0.0 if objective.jerk == "auto" else objective.jerk, time=objective.time)
    if not weights.active_terms():
        raise InputError("has no term with a positive weight", file=file, field="objective")
    return weights


# -- the goal in joint space and how far from it a motion ends --------------------------------


def goal_configuration(problem: PlanningProblem) -> np.ndarray:
    """The active goal: task.goal, or for an operational goal a numeric IK solution
    (Levenberg-Marquardt on the selected components from the start, passive coordinates at
    their start, steps capped and kept within the joint limits)."""
    if problem.q_goal is not None:
        return problem.q_goal
    system, goal = problem.system, problem.task_goal
    model, data = system.model, system.model.createData()
    rows = list(goal.position_rows) + [3 + r for r in goal.rotation_rows]

    def error(q):
        x = system.full_configuration(problem.p_start, q)
        pin.framesForwardKinematics(model, data, x)
        return _goal_residual(goal, data.oMf[system.frame_id]), x

    with np.errstate(all="ignore"):  # a goal out of any reach: the best it gets
        return _levenberg_marquardt(problem, error, rows)


def _levenberg_marquardt(problem: PlanningProblem, error, rows) -> np.ndarray:
    """Damped least squares on the goal's residual, steps capped at 0.2 and kept within the
    joint limits."""
    system = problem.system
    model, data = system.model, system.model.createData()
    q, damping = problem.q_start.copy(), 1e-3
    e, x = error(q)
    for _ in range(500):
        if np.abs(e).max() < 1e-10:
            break
        J = pin.computeFrameJacobian(model, data, x, system.frame_id, pin.LOCAL_WORLD_ALIGNED)
        Jq = J[rows][:, system.active_index]
        step = Jq.T @ np.linalg.solve(Jq @ Jq.T + damping * np.eye(len(rows)), -e)
        step *= min(1.0, 0.2 / max(np.abs(step).max(), 1e-300))
        q_new = np.clip(q + step, problem.position_lower, problem.position_upper)
        e_new, x_new = error(q_new)
        if np.linalg.norm(e_new) < np.linalg.norm(e):
            q, e, x, damping = q_new, e_new, x_new, max(damping / 3, 1e-9)
        else:
            damping *= 5
            if damping > 1e6:
                break
    return q


def _goal_residual(goal: TaskGoal, oMf) -> np.ndarray:
    """The selected components of the operational frame's error from the goal."""
    parts = []
    if goal.position is not None:
        parts.append((oMf.translation - goal.position)[goal.position_rows])
    if goal.rotation is not None:
        parts.append(pin.log3(oMf.rotation @ goal.rotation.T)[goal.rotation_rows])
    return np.concatenate(parts)


def goal_error(problem: PlanningProblem, q_T: np.ndarray, p_T: np.ndarray) -> float:
    """Distance to the goal at T: joint space, or the operational goal's selected components
    with the given (replayed) passive coordinates."""
    if problem.q_goal is not None:
        return float(np.abs(q_T - problem.q_goal).max())
    system = problem.system
    data = system.model.createData()
    pin.framesForwardKinematics(system.model, data, system.full_configuration(p_T, q_T))
    return float(np.abs(_goal_residual(problem.task_goal, data.oMf[system.frame_id])).max())
