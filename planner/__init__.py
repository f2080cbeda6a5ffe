"""planner: optimal-control planning for under-actuated manipulators.

After K. Yoshida, *A General Formulation for Under-Actuated Manipulators*: every system has the
partitioned equation of motion (1) over active coordinates q and passive coordinates p.

    import planner
    plan = planner.solve(planner.load_case("problems/flexible_base/flexible_2r.yaml"))
    plan.status, plan.metrics["residual_vibration_energy"], plan.sample("q", grid)
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("planner")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

from planner.analysis import Analysis, State
from planner.case import Case, ModelSpec, load_case
from planner.errors import InputError, PlannerError
from planner.solver import Plan, simulate, solve
from planner.system import PartitionedSystem, build_system

__all__ = [
    "Analysis",
    "Case",
    "InputError",
    "ModelSpec",
    "PartitionedSystem",
    "Plan",
    "PlannerError",
    "State",
    "__version__",
    "build_system",
    "load_case",
    "simulate",
    "solve",
]
