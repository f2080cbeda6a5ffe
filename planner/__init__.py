"""planner: optimal-control planning for under-actuated manipulators.

After K. Yoshida, *A General Formulation for Under-Actuated Manipulators*: every system has the
partitioned equation of motion (1) over active coordinates q and passive coordinates p.

    import planner
    plan = planner.solve("problems/flexible_base/flexible_2r.yaml")
    plan.status, plan.metrics["residual_vibration_energy"], plan.sample("q", grid)

    problem = planner.build("problems/flexible_base/flexible_2r.yaml")   # once
    plan = problem.solve(goal=[1.2, -0.8], duration=2.5)                  # many times
    table = planner.sweep(case, {"task.duration": [1.5, 2.0, 2.5]}, workers=2)   # families

The public names below are loaded on first use (the command line starts without CasADi).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

from planner.version import __version__

_PUBLIC = {
    "Analysis": "planner.theory.analysis",
    "State": "planner.theory.analysis",
    "Case": "planner.case",
    "ModelSpec": "planner.case",
    "load_case": "planner.case",
    "InputError": "planner.errors",
    "PlannerError": "planner.errors",
    "StructureError": "planner.errors",
    "PartitionedSystem": "planner.model.system",
    "build_system": "planner.model.urdf",
    "Plan": "planner.ocp.plan",
    "Problem": "planner.ocp.pipeline",
    "build": "planner.ocp.pipeline",
    "simulate": "planner.ocp.pipeline",
    "solve": "planner.ocp.pipeline",
    "sweep": "planner.sweep",
}

__all__ = ["Analysis", "Case", "InputError", "ModelSpec", "PartitionedSystem", "Plan",
           "PlannerError", "Problem", "State", "StructureError", "__version__", "build",
           "build_system", "load_case", "simulate", "solve", "sweep"]


def __getattr__(name: str):
    if name in _PUBLIC:
        value = getattr(import_module(_PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'planner' has no attribute '{name}'")


if TYPE_CHECKING:  # pragma: no cover
    from planner.case import Case, ModelSpec, load_case
    from planner.errors import InputError, PlannerError, StructureError
    from planner.model.system import PartitionedSystem
    from planner.model.urdf import build_system
    from planner.ocp.pipeline import Problem, build, simulate, solve
    from planner.ocp.plan import Plan
    from planner.sweep import sweep
    from planner.theory.analysis import Analysis, State
