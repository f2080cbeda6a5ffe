"""The warm start's two integrations against independent references: the passive motion (one RK4
fold over the CasADi passive dynamics) against dopri5 over Pinocchio's numeric dynamics, and the
reactionless flow's damped projector against the SVD projector."""

from __future__ import annotations

import numpy as np
import pytest
from support import PROBLEMS

from planner.case import load_case
from planner.integrate import dopri5
from planner.model.numeric import NumericDynamics
from planner.model.urdf import build_system
from planner.ocp.problem import build_problem, goal_configuration
from planner.ocp.warm_start import PATH_SAMPLES, passive_motion
from planner.theory.reactionless import (
    ReactionlessFlow,
    default_null_space,
    null_space_projector,
    reactionless_path,
)

CASES = {"flexible_2r": PROBLEMS / "flexible_base/flexible_2r.yaml",
         "flexible_arm_2link": PROBLEMS / "flexible_arm/flexible_arm_2link.yaml",
         "planar_3r": PROBLEMS / "free_floating/planar_3r.yaml",
         "spatial_7dof": PROBLEMS / "free_floating/spatial_7dof.yaml",
         "free_joint_3r": PROBLEMS / "free_joint/free_joint_3r.yaml"}


def _problem(path):
    case = load_case(path)
    return build_problem(case, build_system(case))


# of the passive range, measured: 4.2e-5 (flexible_2r), 4.9e-6 (flexible_arm_2link, 438 steps
# for its fastest mode), 3.5e-4 (planar_3r), 2.9e-4 (spatial_7dof), 1.2e-4 (free_joint_3r): RK4
# at T/100 over a path whose third derivative jumps at its spline knots (a guess: IPOPT closes it)
PASSIVE_ERROR = {"flexible_2r": 1e-4, "flexible_arm_2link": 1e-5, "planar_3r": 7e-4,
                 "spatial_7dof": 6e-4, "free_joint_3r": 3e-4}


@pytest.mark.parametrize("name", list(CASES))
def test_the_passive_motion_is_the_passive_dynamics_under_the_path(name):
    """The rollout's [p, p'] at 200 times against dopri5 (rtol 1e-10) of the passive rows of (1)
    by numeric Pinocchio (``NumericDynamics.passive_ode``) under the same active path."""
    problem = _problem(CASES[name])
    spec = problem.settings.warm_start
    T = problem.duration
    law = reactionless_path(problem.system, problem.q_start, goal_configuration(problem),
                            problem.p_start, T, null_space=spec.null_space, gain=spec.gain,
                            samples=PATH_SAMPLES)
    y0 = np.concatenate([problem.p_start, problem.pd_start])
    reference = dopri5(NumericDynamics(problem.system).passive_ode(law.path.at), 0.0, y0, T,
                       rtol=1e-10, atol=1e-12)
    t = np.linspace(0.0, T, 200)
    expected, got = reference(t), passive_motion(problem, law.path, T)(t)
    scale = max(float(np.abs(expected).max()), 1e-3)
    assert np.abs(got - expected).max() <= PASSIVE_ERROR[name] * scale


@pytest.mark.parametrize("name", ["planar_3r", "spatial_7dof", "flexible_2r",
                                  "flexible_arm_2link"])
def test_the_flow_rate_is_the_null_space_projection(name):
    """At random configurations, the flow's right-hand side (damped projector in CasADi) equals
    (E - A^+ A)(q_goal - q) with the SVD's projector (numpy, Pinocchio's mass matrix) to 1e-10
    of |q_goal - q| (measured <= 3.6e-11; flexible_arm_2link: an empty null space, rate 0)."""
    problem = _problem(CASES[name])
    system = problem.system
    kind = default_null_space(system)
    rate = ReactionlessFlow.of(system).rates(kind)
    dyn = NumericDynamics(system)
    rng = np.random.default_rng(7)
    q_goal = goal_configuration(problem)
    for _ in range(20):
        q = problem.q_start + rng.normal(scale=0.5, size=system.n)
        step = q_goal - q
        expected = null_space_projector(system, dyn, problem.p_start, q, kind) @ step
        got = np.array(rate(q, np.concatenate([problem.p_start, q_goal]))).ravel()
        assert np.abs(got - expected).max() <= 1e-10 * np.linalg.norm(step)


def test_repeats_without_a_warm_start_cache_compute_it_again():
    """``Uncached`` (the benchmarks' repeats): the warm start is computed in every solve, the
    gate's own cache still works, and the plans are the same."""
    from planner.bench.common import Uncached
    from planner.ocp.pipeline import Problem

    cache = Uncached()
    built = Problem(load_case(CASES["flexible_2r"]), cache=cache)
    first, second = built.solve(), built.solve()
    assert not any(key[0] == "reactionless" for key in cache)
    assert first.status == second.status == "optimal"
    assert first.objective["total"] == second.objective["total"]
