"""A planning problem: the case's task, limits and objective resolved against its system.

Everything here is numeric and checked: vectors are in coordinate order, limits are arrays
(``inf`` where unbounded), objective weights are per coordinate; errors name the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from planner.case import Case, Duration, OperationalGoal, ReactionWeights, resolve_coordinates
from planner.errors import InputError
from planner.system import PartitionedSystem

ROTATION_COMPONENTS = ("roll", "pitch", "yaw")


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
    base_motion: np.ndarray = field(default_factory=lambda: np.zeros(0))  # per passive coord
    base_attitude: float = 0.0
    residual_vibration: float = 0.0
    effort: float = 0.0
    smoothness: float = 0.0
    time: float = 0.0

    def active_terms(self) -> list[str]:
        terms = []
        if self.reaction_force or self.reaction_moment:
            terms.append("base_reaction")
        if np.any(self.base_motion):
            terms.append("base_motion")
        for name in ("base_attitude", "residual_vibration", "effort", "smoothness", "time"):
            if getattr(self, name):
                terms.append(name)
        return terms


@dataclass(frozen=True)
class PlanningProblem:
    """A rest-to-rest point-to-point motion of the arm of ``system``."""

    system: PartitionedSystem
    case: Case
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
    cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)  # warm starts

    @property
    def free_time(self) -> bool:
        return self.duration_bounds[0] != self.duration_bounds[1]

    @property
    def has_potential(self) -> bool:
        """Whether the passive coordinates have a potential (springs or gravity)."""
        return bool(np.any(self.system.stiffness)) or self.gravity_acts

    @property
    def gravity_acts(self) -> bool:
        return bool(np.any(np.asarray(self.system.model.gravity.linear) != 0.0))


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


def static_equilibrium(system: PartitionedSystem, q: np.ndarray, p0: np.ndarray | None = None,
                       iterations: int = 50) -> np.ndarray:
    """Passive coordinates at rest under springs and gravity with the arm locked at q.

    Newton on K p + g_p(p, q) = 0 (numeric Pinocchio), from p0 (default zero).
    """
    model, data = system.model, system.model.createData()
    P = system.passive_index
    p = np.zeros(system.m) if p0 is None else np.array(p0, dtype=float)
    for _ in range(iterations):
        x = system.full_configuration(p, q)
        residual = system.stiffness @ p + pin.computeGeneralizedGravity(model, data, x)[P]
        dg = pin.computeGeneralizedGravityDerivatives(model, data, x)[np.ix_(P, P)]
        step = np.linalg.lstsq(system.stiffness + dg, -residual, rcond=None)[0]
        p = p + step
        if np.abs(step).max() < 1e-13 * (1 + np.abs(p).max()):
            break
    return p


def build_problem(case: Case, system: PartitionedSystem) -> PlanningProblem:
    """Resolve ``case``'s task against ``system`` (errors name the field)."""
    file = case.label
    if system.secondary:
        raise InputError("secondary (macro-mini) joints are for analysis only; planning needs "
                         "passive coordinates", file=file, field="model.secondary_joints")
    task = case.task
    if task is None:
        raise InputError("is required to plan a motion", file=file, field="task")
    if task.start is None:
        raise InputError("is required to plan a motion", file=file, field="task.start")
    if task.goal is None:
        raise InputError("is required to plan a motion", file=file, field="task.goal")

    limits = system.active_limits()
    position_lower, position_upper = limits["lower"], limits["upper"]
    if case.limits.position == "none":
        position_lower = np.full(system.n, -np.inf)
        position_upper = np.full(system.n, np.inf)
    passive_lower = np.asarray(system.model.lowerPositionLimit)[system.passive_index].copy()
    passive_upper = np.asarray(system.model.upperPositionLimit)[system.passive_index].copy()
    if case.limits.position == "none":
        passive_lower[:], passive_upper[:] = -np.inf, np.inf

    q_start = resolve_coordinates(task.start, system.active, file=file, field="task.start")
    _check_within(q_start, position_lower, position_upper, system.active, file, "task.start")
    q_goal, task_goal = None, None
    if isinstance(task.goal, OperationalGoal):
        task_goal = _task_goal(task.goal, system, task.goal_tolerance, file)
    else:
        q_goal = resolve_coordinates(task.goal, system.active, file=file, field="task.goal")
        _check_within(q_goal, position_lower, position_upper, system.active, file, "task.goal")

    if task.passive_start == "equilibrium":
        p_start, pd_start = static_equilibrium(system, q_start), np.zeros(system.m)
    else:
        ps = task.passive_start
        # a map may name some coordinates only: the others start at zero
        p_start = np.zeros(system.m) if ps is None or ps.p is None else resolve_coordinates(
            ps.p, system.passive, file=file, field="task.passive_start.p", default=0.0)
        pd_start = np.zeros(system.m) if ps is None or ps.pd is None else resolve_coordinates(
            ps.pd, system.passive, file=file, field="task.passive_start.pd", default=0.0)
    p_goal = None if task.passive_goal is None else resolve_coordinates(
        task.passive_goal.p, system.passive, file=file, field="task.passive_goal.p")

    if isinstance(task.duration, Duration):
        bounds = (task.duration.min, task.duration.max)
        duration = 0.5 * (bounds[0] + bounds[1])
    else:
        duration = float(task.duration)
        bounds = (duration, duration)

    torque = _limit_vector(case.limits.torque, limits["effort"], system.active, file=file,
                           field="limits.torque", kind="effort")
    velocity = _limit_vector(case.limits.velocity, limits["velocity"], system.active,
                             file=file, field="limits.velocity", kind="velocity")
    weights = _weights(case, system, free_time=bounds[0] != bounds[1])
    if case.warm_start.null_space == "attitude" and not system.attitude_null_space_defined:
        raise InputError("the attitude-only null space needs a free base with rotation dofs "
                         "and no other passive coordinates", file=file,
                         field="warm_start.null_space")
    if task.rest == "acceleration" and case.transcription.method == "trapezoidal":
        raise InputError("rest: acceleration needs the hermite-simpson transcription (the "
                         "trapezoidal interpolant does not use the knot accelerations)",
                         file=file, field="task.rest")
    problem = PlanningProblem(
        system=system, case=case, q_start=q_start, q_goal=q_goal, task_goal=task_goal,
        p_start=p_start, pd_start=pd_start, p_goal=p_goal, duration=duration,
        duration_bounds=bounds, rest=task.rest, torque_limit=torque, velocity_limit=velocity,
        position_lower=position_lower, position_upper=position_upper,
        passive_lower=passive_lower, passive_upper=passive_upper, weights=weights)
    if weights.residual_vibration and problem.gravity_acts and system.has_free_base:
        raise InputError("a free base under gravity has no equilibrium to vibrate about",
                         file=file, field="objective.residual_vibration")
    return problem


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
        force, moment = reaction.force, reaction.moment
    else:
        force = moment = float(reaction)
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
    weights = Weights(reaction_force=force, reaction_moment=moment, base_motion=base_motion,
                      base_attitude=objective.base_attitude,
                      residual_vibration=objective.residual_vibration, effort=objective.effort,
                      smoothness=objective.smoothness, time=objective.time)
    if not weights.active_terms():
        raise InputError("has no term with a positive weight", file=file, field="objective")
    return weights
