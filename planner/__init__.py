"""planner: optimal-control planning for under-actuated manipulators.

After K. Yoshida, *A General Formulation for Under-Actuated Manipulators*: every system has the
partitioned equation of motion (1) over active coordinates q and passive coordinates p.

    import planner
    case = planner.load_case("problems/free_floating/planar_3r_reachable.yaml")
    system = planner.build_system(case)
    report = planner.Analysis(system, planner.State(p=..., q=..., pd=..., qd=...))
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("planner")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

from planner.analysis import Analysis, State
from planner.case import Case, ModelSpec, load_case
from planner.errors import InputError, PlannerError
from planner.system import PartitionedSystem, build_system

__all__ = [
    "Analysis",
    "Case",
    "InputError",
    "ModelSpec",
    "PartitionedSystem",
    "PlannerError",
    "State",
    "__version__",
    "build_system",
    "load_case",
]
