"""Planning, measured on the replay (never on the plan itself)."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pinocchio as pin
import pytest
from support import PROBLEMS

import planner
from planner.case import load_case
from planner.errors import InputError
from planner.integrate import dopri5
from planner.model.numeric import NumericDynamics
from planner.model.urdf import build_system
from planner.ocp.nlp import CollocationNLP
from planner.ocp.plan import make_plan, verify
from planner.ocp.problem import build_problem
from planner.ocp.transcription import make_transcription
from planner.ocp.warm_start import initial_guess
from planner.replay.simulate import replay_motion
from planner.simulation import open_loop
from planner.theory.reactionless import null_space_projector, straight_path

FLEX = PROBLEMS / "flexible_base/flexible_2r.yaml"
REACHABLE = PROBLEMS / "free_floating/planar_3r_reactionless.yaml"


def _case(path, **changes):
    """A case with dotted-path changes, e.g. ``objective__effort=1e-2``."""
    case = load_case(path)
    for key, value in changes.items():
        section, name = key.split("__")
        setattr(getattr(case, section), name, value)
    return case


def test_reactionless_reachable_goal_keeps_the_satellite_attitude():
    """The goal of planar_3r_reactionless.yaml is the end of the attitude-only law; the plan
    (Hermite-Simpson, auto's 52 intervals) ends with the base attitude unchanged to < 1e-6 rad in
    its replay. The goal is checked on end states the plan does not fix: the replay's (the
    interpolant at T, at rest) and the open-loop one of its torques through pin.aba, which
    ends 8.5e-5 rad from the goal, 4.4e-5 rad/s from rest, the satellite turned 1.8e-6 rad
    (measured on 50 uniform intervals)."""
    case = load_case(REACHABLE)
    system = build_system(case)
    dyn = NumericDynamics(system)
    xi = np.array([0.6, -0.4, 0.5])
    law = dopri5(lambda t, q: null_space_projector(system, dyn, np.zeros(3), q, "attitude") @ xi,
                 0.0, np.zeros(3), 1.5, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(case.task.goal, law.y_end, atol=1e-8)  # the file is what it says

    plan = planner.solve(case, quiet=True)
    assert plan.transcription.intervals == 52  # auto: verified on the first grid
    assert plan.status == "optimal" and plan.verified
    assert plan.metrics["replay_deviation"] < 1e-6
    assert plan.metrics["base_attitude_change"] < 1e-6
    fine = plan.replay.fine
    assert np.abs(fine["q"][-1] - case.task.goal).max() < 1e-12
    assert np.abs(fine["qd"][-1]).max() < 1e-12
    torque_driven = open_loop(plan)
    assert np.abs(torque_driven["q"][-1] - case.task.goal).max() < 2e-4
    assert np.abs(torque_driven["qd"][-1]).max() < 1e-4
    yaw = system.passive_position("base_yaw")
    assert abs(torque_driven["p"][-1, yaw] - torque_driven["p"][0, yaw]) < 5e-6


def test_residual_vibration_beats_the_quintic_baseline():
    """A flexible base: >= 95% less replayed residual energy than quintic interpolation."""
    case = load_case(FLEX)
    plan = planner.solve(case, quiet=True)
    assert plan.verified
    problem = plan.problem
    baseline = replay_motion(problem.system, straight_path(problem.q_start, problem.q_goal,
                                                           problem.duration),
                             problem.duration, problem.p_start, problem.pd_start)
    assert plan.metrics["residual_vibration_energy"] < 0.05 * baseline.residual_energy
    assert baseline.residual_energy > 1e-4  # the baseline does shake the base


@pytest.mark.parametrize("term, metric", [("residual_vibration", "residual_vibration_energy"),
                                          ("effort", "effort"),
                                          ("base_reaction", "max_reaction_force")])
def test_raising_a_weight_does_not_raise_its_term(term, metric):
    """Each term, as replayed, does not grow when its weight grows tenfold."""
    weights = {"residual_vibration": 1.0, "effort": 1e-3, "base_reaction": 1e-3}
    values = []
    for factor in (1.0, 10.0):
        case = load_case(FLEX)
        for name, w in weights.items():
            setattr(case.objective, name, w * (factor if name == term else 1.0))
        plan = planner.solve(case, quiet=True)
        assert plan.verified, plan.status
        if term == "base_reaction":  # the integral itself, from the replayed wrench
            fine = plan.replay.fine
            values.append(np.trapezoid(np.sum(fine["wrench"] ** 2, axis=1), fine["t"]))
        else:
            values.append(plan.metrics[metric])
    assert values[1] <= values[0] * (1 + 1e-6), values


def test_impossible_goal_is_reported_not_returned(tmp_path):
    """Inside the joint limits but out of reach of the torque bound in the time given."""
    from planner.cli import main

    case = _case(FLEX)
    case.limits.torque = 0.01
    case.task.duration = 0.3
    plan = planner.solve(case, quiet=True)
    assert plan.status in ("infeasible", "failed")
    assert not plan.verified
    assert main(["solve", str(FLEX), "--quiet", "--no-plots", "--out", str(tmp_path),
                 "--set", "limits.torque=0.01", "--set", "task.duration=0.3"]) == 3
    assert (tmp_path / "solution.json").is_file()  # what it has is still written


def test_a_grid_too_coarse_to_trust_is_unverified():
    """20 intervals for a flexible arm whose second mode is at ~9 Hz: IPOPT converges, the
    replay disagrees, and the plan is not reported optimal."""
    case = load_case(PROBLEMS / "flexible_arm/flexible_arm_2link.yaml")
    case.transcription.intervals = 20
    plan = planner.solve(case, quiet=True)
    assert plan.ipopt_status == "Solve_Succeeded"
    assert plan.status == "unverified"
    assert plan.metrics["replay_deviation"] > case.solver.replay_tolerance


def test_refine_splits_the_mesh_until_the_replay_agrees():
    """50 explicit intervals for the flexible arm: --refine splits the intervals where the
    local errors are, warm-starting each mesh from the last plan, until the gate passes."""
    case = load_case(PROBLEMS / "flexible_arm/flexible_arm_2link.yaml")
    case.transcription.intervals = 50
    plan = planner.solve(case, quiet=True, refine=True)
    assert plan.attempts[0]["intervals"] == 50 and plan.attempts[0]["status"] == "unverified"
    assert plan.verified and plan.transcription.intervals > 50
    assert plan.refinement["refinements"] == len(plan.attempts) - 1 >= 1
    assert plan.warm_start["kind"] == "plan"
    sizes = [a["intervals"] for a in plan.attempts]
    assert sizes == sorted(sizes) and len(set(sizes)) == len(sizes)
    assert not plan.transcription.uniform or plan.transcription.intervals == 2 * sizes[-2]


def test_warm_starts_reach_the_same_optimum():
    results = {}
    for kind in ("reactionless", "linear", "none"):
        case = load_case(FLEX)
        case.warm_start.kind = kind
        results[kind] = planner.solve(case, quiet=True)
    reference = results["reactionless"]
    assert reference.warm_start["kind"] == "reactionless"
    for kind, plan in results.items():
        assert plan.verified, kind
        assert plan.warm_start["kind"] == kind
        assert plan.objective["total"] == pytest.approx(reference.objective["total"], rel=1e-6)
        np.testing.assert_allclose(plan.knots("q"), reference.knots("q"), atol=1e-4)


def test_transcriptions_converge_to_the_same_plan():
    """Hermite-Simpson and trapezoidal agree better and better as the grid is refined. (The
    trapezoidal plan is second order: at 200 intervals its knot torques, those of the mean of
    the accelerations either side, still differ from the torques its motion needs by 0.8% of
    the limit, and the gate refuses it; Hermite-Simpson verifies on both grids.)"""
    differences = []
    for N in (50, 200):
        plans = {}
        for method in ("hermite-simpson", "trapezoidal"):
            case = load_case(FLEX)
            case.transcription.method, case.transcription.intervals = method, N
            plans[method] = planner.solve(case, quiet=True)
        assert plans["hermite-simpson"].verified
        grid = np.linspace(0.0, 2.0, 201)
        differences.append(np.abs(plans["hermite-simpson"].sample("q", grid)
                                  - plans["trapezoidal"].sample("q", grid)).max())
    assert differences[1] < 0.25 * differences[0]
    assert differences[1] < 1e-2


def _every_term_case():
    """The free joint under gravity with every kind of term: lifted wrench, smoothness,
    residual vibration about a variable equilibrium p_eq, an operational goal."""
    case = load_case(PROBLEMS / "free_joint/free_joint_3r.yaml")
    case.task.passive_goal = None
    case.task.goal = planner.case.OperationalGoal(position=[0.6, -0.8, 0.0])
    for name, weight in (("base_reaction", 1e-3), ("residual_vibration", 1.0),
                         ("smoothness", 1e-4), ("effort", 1e-2)):
        setattr(case.objective, name, weight)
    return case


ALL_SCHEMES = (("hermite-simpson", "compressed"), ("hermite-simpson", "separated"),
               ("trapezoidal", "compressed"))


@pytest.mark.parametrize("which", ["planar_3r", "every_term", "spatial_7dof"])
def test_structured_derivatives_match_casadi_ones(which):
    """The scattered per-point Jacobian and Hessian equal CasADi's own on the whole graph
    (spatial_7dof: all six momentum rows, in (roll, pitch, yaw) pairing), on a uniform and an
    uneven mesh, at the duration built for and at another one (T is a parameter: the scatter
    matrices are polynomials in it)."""
    case = _every_term_case() if which == "every_term" else load_case(
        PROBLEMS / f"free_floating/{which}.yaml")
    system = build_system(case)
    problem = build_problem(case, system)
    rng = np.random.default_rng(3)
    schemes = ALL_SCHEMES if which != "spatial_7dof" else ALL_SCHEMES[::2]
    uneven = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, 8))])
    meshes = (None, uneven / uneven[-1])
    longer = dataclasses.replace(problem, duration=1.7 * problem.duration,
                                 duration_bounds=(1.7 * problem.duration,) * 2)
    for (method, midpoints), mesh, solve_for in itertools.product(schemes, meshes,
                                                                  (problem, longer)):
        transcription = make_transcription(method, 8, mesh)
        nlps = {d: CollocationNLP(problem, transcription, quiet=True, derivatives=d,
                                  compile=False, midpoints=midpoints)
                for d in ("structured", "casadi")}
        w = initial_guess(nlps["casadi"], problem, case.warm_start)["w"]
        w = w + 0.01 * rng.normal(size=w.shape)
        lam = rng.normal(size=nlps["casadi"].g.shape[0])
        out = {}
        for d, nlp in nlps.items():
            par = nlp.parameter_values(solve_for)
            jac = nlp.solver.get_function("nlp_jac_g")(w, par)[1].full()
            hess = nlp.solver.get_function("nlp_hess_l")(w, par, 0.7, lam).full()
            out[d] = (jac, np.triu(hess))
        assert "MXFunction" in str(nlps["structured"].solver.get_function("nlp_hess_l"))
        scale = np.abs(out["casadi"][1]).max()
        jac_scale = max(1.0, np.abs(out["casadi"][0]).max())
        np.testing.assert_allclose(out["structured"][0], out["casadi"][0],
                                   atol=1e-12 * jac_scale)
        np.testing.assert_allclose(out["structured"][1], out["casadi"][1], atol=1e-12 * scale)
    if which == "every_term":
        nlp = nlps["structured"]
        assert nlp.layout.n_wrench == 6 and nlp.layout.equilibrium == system.m
        assert {"base_reaction", "smoothness", "residual_vibration"} <= set(nlp.term_names)


def test_free_final_time_with_time_weight():
    case = load_case(FLEX)
    case.task.duration = planner.case.Duration(min=1.0, max=4.0)
    case.objective.time = 1e-3
    plan = planner.solve(case, quiet=True)
    assert plan.verified
    assert 1.0 <= plan.duration <= 4.0
    assert plan.objective["time"] == pytest.approx(1e-3 * plan.duration)


def test_operational_goal_is_met_with_the_replayed_base():
    """An end-effector position goal on a flexible base: the tip reaches it with the base as
    replayed (deflected), not just as planned."""
    case = load_case(FLEX)
    case.task.goal = planner.case.OperationalGoal(position=[0.3, 0.8, 0.0])
    plan = planner.solve(case, quiet=True)
    assert plan.verified
    assert plan.metrics["goal_error"] < 1e-5
    assert plan.problem.q_goal is None and plan.problem.task_goal.position_rows == [0, 1]


def test_passive_goal_at_rest():
    """The free joint ends at its passive goal, at rest, in the replay: measured 7.7e-6 rad
    and 2.2e-5 rad/s off (the replay deviation is 1.5e-5 rad)."""
    case = load_case(PROBLEMS / "free_joint/free_joint_3r.yaml")
    plan = planner.solve(case, quiet=True)
    assert plan.verified
    p_goal = plan.problem.p_goal
    assert np.abs(plan.replay.p[-1] - p_goal).max() < 3e-5
    assert np.abs(plan.replay.pd[-1]).max() < 1e-4


def test_sample_and_simulate_api():
    plan = planner.solve(load_case(FLEX), quiet=True)
    grid = np.linspace(0, plan.duration, 7)
    q = plan.sample("q", grid)
    assert q.shape == (7, 2)
    np.testing.assert_allclose(plan.sample("q", plan.trajectory.t), plan.knots("q"), atol=1e-12)
    np.testing.assert_allclose(q[-1], plan.problem.q_goal, atol=1e-9)
    assert plan.sample("tau", grid).shape == (7, 2)
    with pytest.raises(KeyError):
        plan.sample("speed")
    replay = planner.simulate(plan, extra=1.0)
    assert replay.hold["t"][-1] == pytest.approx(plan.duration + 1.0)
    assert replay.deviation < 1e-5


def test_solve_problem_reuses_the_problem():
    problem = planner.build(load_case(FLEX))
    first, second = problem.solve(), problem.solve()
    assert first.objective["total"] == pytest.approx(second.objective["total"], rel=1e-12)


def _planar_momentum(system, p, q, pd, qd) -> np.ndarray:
    """[P_x, P_y, L_z] (about the COM) of a state, by numeric Pinocchio."""
    v = np.zeros(system.model.nv)
    v[system.passive_index], v[system.active_index] = pd, qd
    data = system.model.createData()
    pin.computeCentroidalMomentum(system.model, data, system.full_configuration(p, q), v)
    return data.hg.vector[[0, 1, 5]].copy()


def _replayed_momenta(plan) -> np.ndarray:
    """[P_x, P_y, L_z] at every sample of the plan's replay (the motion, then the hold)."""
    system, fine, hold = plan.problem.system, plan.replay.fine, plan.replay.hold
    motion = zip(*(fine[k] for k in ("p", "q", "pd", "qd")), strict=True)
    q_T, still = fine["q"][-1], np.zeros(system.n)
    held = ((p, q_T, pd, still) for p, pd in zip(hold["p"], hold["pd"], strict=True))
    return np.array([_planar_momentum(system, *row) for row in (*motion, *held)])


def test_free_base_plan_keeps_its_momentum():
    """P1 (free-floating, 50 intervals): the replay of the plan, integrated from the base's
    own dynamics (not the NLP's momentum rows), keeps the start momentum (zero) to 2.5e-8
    over the motion and the hold (measured; the integrator's rtol is 1e-9), and agrees with the
    plan better with the momentum rows than with velocity defects (measured 1.4e-5 vs
    1.1e-4); both reach the same optimum."""
    case = load_case(PROBLEMS / "benchmarks/p1_planar_3r.yaml")
    system = build_system(case)
    problem = build_problem(case, system)
    transcription = make_transcription("hermite-simpson", 50)
    plans = {}
    for conserve in (True, False):
        nlp = CollocationNLP(problem, transcription, quiet=True, conserve_momentum=conserve)
        guess = initial_guess(nlp, problem, case.warm_start)
        plans[conserve] = verify(make_plan(nlp, nlp.solve(guess.pop("w")), guess))
        assert nlp.conserved == ((0, 1, 5) if conserve else ())
    plan = plans[True]
    np.testing.assert_allclose(_replayed_momenta(plan), 0.0, atol=1e-7)  # from rest: zero
    deviation = {k: v.metrics["replay_deviation"] for k, v in plans.items()}
    assert deviation[True] < 0.3 * deviation[False]
    assert plan.objective["total"] == pytest.approx(plans[False].objective["total"], rel=1e-4)


@pytest.mark.skipif(any(__import__("ctypes.util").util.find_library(name)
                        for name in ("hsl", "coinhsl")), reason="an HSL library is installed")
def test_a_linear_solver_without_its_library_is_bad_input():
    """IPOPT accepts ``linear_solver: ma27`` at construction and refuses it at run time
    (Invalid_Option, with a garbage iteration count): bad input, not a failed solve."""
    case = load_case(FLEX)
    case.solver.ipopt = {"linear_solver": "ma27"}
    with pytest.raises(InputError, match="Invalid_Option") as error:
        planner.solve(case, quiet=True)
    assert error.value.field == "solver.ipopt"


def test_a_moving_base_keeps_its_start_momentum():
    """P1 from a drifting, turning base: the replay keeps the start momentum (non-zero) to
    1.5e-8 over the motion and the hold (measured), and agrees with the plan."""
    case = load_case(PROBLEMS / "benchmarks/p1_planar_3r.yaml")
    case.task.passive_start = planner.case.PassiveState(p=[0.1, -0.2, 0.3],
                                                         pd=[0.01, -0.02, 0.03])
    plan = planner.solve(case, quiet=True)
    assert plan.verified
    start = _planar_momentum(plan.problem.system, [0.1, -0.2, 0.3], case.task.start,
                             [0.01, -0.02, 0.03], np.zeros(3))
    assert np.abs(start).min() > 1e-2
    replayed = _replayed_momenta(plan)
    np.testing.assert_allclose(replayed, np.tile(start, (len(replayed), 1)), atol=1e-7)


@pytest.mark.parametrize("path", ["flexible_arm/flexible_arm_2link.yaml",
                                  "free_floating/spatial_7dof.yaml"])
def test_warm_start_points_are_those_of_numeric_pinocchio(path, rng):
    """The warm start's passive accelerations, torques and base wrenches (CasADi per-point
    functions mapped over the points) against numeric Pinocchio (rnea, crba) point by point."""
    from planner.ocp.points import PointFunctions
    from planner.ocp.warm_start import point_columns, point_values

    case = load_case(PROBLEMS / path)
    problem = build_problem(case, build_system(case))
    system = problem.system
    m, n = system.m, system.n
    transcription = make_transcription("hermite-simpson", 3)
    K = transcription.points
    p, pd, pdd = (0.2 * rng.standard_normal((K, m)) for _ in range(3))
    q, qd, qdd = (rng.standard_normal((K, n)) for _ in range(3))
    got_pdd = np.array(PointFunctions.of(system).passive_acceleration.map(K)(
        point_columns(p, q, pd, qd, np.zeros_like(p), qdd))).T
    _, tau, wrench = point_values(problem, transcription, transcription.point_times(1.0),
                                 p, q, pd, qd, pdd, qdd)
    dyn = NumericDynamics(system)
    for i in range(K):
        assert np.allclose(got_pdd[i], dyn.passive_acceleration(p[i], pd[i], q[i], qd[i],
                                                                qdd[i]), rtol=1e-9, atol=1e-9)
        tau_i, wrench_i = dyn.torques_and_wrench(p[i], q[i], pd[i], qd[i], pdd[i], qdd[i])
        assert np.allclose(tau[i], tau_i, rtol=1e-9, atol=1e-9)
        assert np.allclose(wrench[i], wrench_i, rtol=1e-9, atol=1e-9)


def test_mapped_functions_use_threads_only_for_enough_work(monkeypatch):
    import casadi as ca

    import planner.ocp.derivatives as nlp_module

    monkeypatch.setattr(nlp_module, "THREADS", 2)
    x = ca.SX.sym("x")
    small = ca.Function("small", [x], [ca.sin(x) * x])  # a few instructions
    assert nlp_module.mapped(small, 100).class_name() == "Map"
    assert nlp_module.mapped(small, 100, work=5_000).class_name() == "ThreadMap"  # 500 k
    assert nlp_module.mapped(small, 10, work=5_000).class_name() == "Map"  # 50 k


def test_a_plans_trajectory_warm_starts_as_the_plan_does():
    """A sweep's neighbour warm start is the previous plan's trajectory (what travels between
    workers): the same guess as the plan itself, so the same solve to the last bit."""
    problem = planner.build(load_case(FLEX))
    plan = problem.solve()
    from_plan = problem.solve(duration=2.2, warm_start=plan)
    from_trajectory = problem.solve(duration=2.2, warm_start=plan.trajectory)
    assert from_trajectory.warm_start["kind"] == "plan"
    assert from_trajectory.objective == from_plan.objective
    assert from_trajectory.iterations == from_plan.iterations


def test_a_plan_of_another_build_carries_its_multipliers():
    """``multipliers=True`` with a plan of the same task from another build (another grid):
    the two systems are equal in content though not the same object, so the multipliers
    carry (fewer iterations than from the motion alone); another model is another key, and
    another task is a warning, not a silent fresh start."""
    import warnings

    from planner.errors import PlannerWarning
    from planner.ocp.pipeline import same_task

    case = PROBLEMS / "free_floating/planar_3r.yaml"
    first = planner.build(case)
    finer = planner.build(load_case(case, ["transcription.intervals=80"]))
    assert first.system is not finer.system
    assert first.system.content_key() == finer.system.content_key()
    assert same_task(first.problem, finer.problem)
    heavier = planner.build(load_case(case, ["model.payload.mass=2.0"]))
    assert heavier.system.content_key() != first.system.content_key()
    plan = first.solve()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        carried = finer.solve(warm_start=plan, multipliers=True)
    motion = finer.solve(warm_start=plan)
    assert carried.iterations < motion.iterations  # measured 11 against 14
    assert carried.objective["total"] == pytest.approx(motion.objective["total"], rel=1e-6)
    with pytest.warns(PlannerWarning, match="not a plan of this task"):
        finer.solve(warm_start=plan, multipliers=True, duration=6.0)
