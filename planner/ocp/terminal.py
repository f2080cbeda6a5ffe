"""Terminal conditions of a planning problem, as SX expressions of the final knot
``u = [pos_N; vel_N; p_eq]`` and of the NLP parameters that locate the goal:

- an operational goal: the selected components of the frame's position error and of its
  orientation error ``sin(angle) * axis`` of ``R R_goal^T`` (world axes, the axes of the
  Jacobians' angular rows), each within ``goal_tolerance``; with all three orientation
  components also ``tr(R R_goal^T) >= 1`` (within 90 degrees, not the flip);
- the equilibrium of residual vibration under gravity: ``K p_eq + g_p(p_eq, q_N) = 0``.

Joint-space goals, passive goals and rest are bounds on the knot variables, not rows here.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.ocp.points import PointFunctions
from planner.ocp.problem import PlanningProblem


@dataclass
class TerminalRows:
    """The terminal constraint rows g(u, goal) and how to bound them for a given problem."""

    g: ca.SX
    kinds: list[str]  # per block: position | orientation | flip | equilibrium
    sizes: list[int]

    def bounds(self, problem: PlanningProblem) -> tuple[np.ndarray, np.ndarray]:
        lower, upper = [], []
        tolerance = problem.task_goal.tolerance if problem.task_goal is not None else 0.0
        for kind, size in zip(self.kinds, self.sizes, strict=True):
            if kind in ("position", "orientation"):
                lower += [-tolerance] * size
                upper += [tolerance] * size
            elif kind == "flip":
                lower.append(1.0)
                upper.append(3.0)
            else:
                lower += [0.0] * size
                upper += [0.0] * size
        return np.array(lower, dtype=float), np.array(upper, dtype=float)


def terminal_rows(problem: PlanningProblem, p_N: ca.SX, q_N: ca.SX, p_eq: ca.SX | None,
                  goal_position: ca.SX | None, goal_rotation: ca.SX | None) -> TerminalRows:
    """The rows of ``problem``'s terminal conditions; the goal enters as the given symbols
    (position: 3, rotation: 3 x 3 world_R_frame)."""
    pf = PointFunctions.of(problem.system)
    blocks, kinds = [], []
    goal = problem.task_goal
    if goal is not None:
        position, rotation = pf.end_effector(p_N, q_N)
        if goal.position is not None:
            blocks.append((position - goal_position)[goal.position_rows])
            kinds.append("position")
        if goal.rotation is not None:
            Re = ca.mtimes(rotation, goal_rotation.T)
            vee = 0.5 * ca.vertcat(Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1])
            blocks.append(vee[goal.rotation_rows])
            kinds.append("orientation")
            if len(goal.rotation_rows) == 3:
                blocks.append(ca.trace(Re))
                kinds.append("flip")
    if p_eq is not None:
        blocks.append(pf.equilibrium(p_eq, q_N))
        kinds.append("equilibrium")
    g = ca.vertcat(*blocks) if blocks else ca.SX(0, 1)
    return TerminalRows(g, kinds, [block.shape[0] for block in blocks])
