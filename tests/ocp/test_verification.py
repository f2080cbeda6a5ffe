"""Verified means executable: the replay gate checks every claim of a plan, limits hold between
knots, the mesh is refined where the error is; measured on the replay, never on the plan."""

from __future__ import annotations

import json

import numpy as np
import pytest
from support import PROBLEMS

import planner
from planner.case import load_case
from planner.cli import main
from planner.model.numeric import NumericDynamics, is_minimum, static_equilibrium
from planner.ocp.pipeline import Problem
from planner.trajectory import Trajectory

FLEX = PROBLEMS / "flexible_base/flexible_2r.yaml"
BOOM = PROBLEMS / "flexible_base/long_reach_6r.yaml"


def test_a_coarse_grid_that_hides_vibration_is_caught_on_the_objective():
    """flexible_2r on 16 intervals: the passive positions replay within their tolerance of a
    grid this coarse, but the replayed residual vibration is not the planned one (the old gate,
    positions at the knots within 1e-4, passed it)."""
    case = load_case(FLEX)
    case.transcription.intervals = 16
    plan = planner.solve(case, quiet=True)
    assert plan.status == "unverified"
    check = plan.verification["objective.residual_vibration"]
    assert not check.ok and check.value > check.tolerance
    assert abs(check.where["replayed"] - check.where["planned"]) > 0.1 * check.where["replayed"]
    assert plan.metrics["replay_deviation"] < 1e-4  # what the old gate looked at


def test_velocity_limits_hold_between_knots_even_on_a_coarse_grid():
    """The boom's wrist hits its velocity limit: with bounds at the knots only it reached
    18 rad/s against 3.2 between knots; the Bernstein rows keep the interpolant within the
    limit on any grid (sampled 50 times per interval here, plus the exact extrema)."""
    case = load_case(BOOM)
    case.transcription.intervals = 30
    plan = Problem(case).solve()
    limit = plan.problem.velocity_limit
    t = np.concatenate([np.linspace(0.0, plan.duration, 30 * 50 + 1),
                        plan.active_trajectory().stationary_times(2)])
    peak = np.abs(plan.sample("qd", t)).max(axis=0)
    assert np.all(peak <= limit * (1 + 1e-6)), peak / limit
    assert np.any(peak >= limit * (1 - 1e-3))  # the limit is active somewhere
    assert plan.verification["limit.velocity"].ok


def test_stationary_times_are_the_interpolant_extrema(rng):
    """The exact extrema of a Hermite-Simpson interpolant (knot values that satisfy its
    defects) are at its knots or its stationary times: a dense sampling finds nothing beyond."""
    t = np.linspace(0.0, 1.0, 6)
    acc, mid = rng.normal(size=(6, 2)) * 20, rng.normal(size=(5, 2)) * 20
    pos, vel = np.zeros((6, 2)), np.zeros((6, 2))
    pos[0], vel[0] = rng.normal(size=2), rng.normal(size=2)
    for k in range(5):  # each knot where the interpolant of the interval before ends
        piece = Trajectory(t[k:k + 2], pos[k:k + 2], vel[k:k + 2], acc[k:k + 2], mid[k:k + 1])
        end = piece.interpolate(np.array([t[k + 1] - 1e-15]))
        pos[k + 1], vel[k + 1] = end[0][0], end[1][0]
    traj = Trajectory(t, pos, vel, acc, mid_acc=mid)
    dense = np.linspace(0.0, 1.0, 200001)
    for order, column in ((1, 0), (2, 1)):
        values = traj.interpolate(dense)[column]
        candidates = np.vstack([traj.interpolate(traj.stationary_times(order))[column],
                                traj.interpolate(t)[column]])
        scale = np.abs(values).max()
        assert np.all(candidates.max(axis=0) >= values.max(axis=0) - 1e-9 * scale)
        assert np.all(candidates.min(axis=0) <= values.min(axis=0) + 1e-9 * scale)


def test_auto_refines_only_where_the_error_is():
    """free_joint_3r from auto's first grid (52 intervals; on 50 uniform ones its base rates were
    off by 10x their tolerance): the next mesh splits some intervals, not all, and verifies."""
    plan = planner.solve(load_case(PROBLEMS / "free_joint/free_joint_3r.yaml"), quiet=True)
    assert plan.verified
    assert plan.attempts[0]["intervals"] == 52 and plan.attempts[0]["status"] == "unverified"
    assert 52 < plan.transcription.intervals < 104
    spans = np.diff(plan.transcription.mesh)
    assert np.isclose(spans, 0.02).sum() >= 10  # first-grid intervals left whole
    assert plan.refinement == {"requested": "auto", "refinements": len(plan.attempts) - 1,
                               "reason": "verified"}


def test_solution_records_the_gate_and_the_grid(tmp_path):
    out = tmp_path / "p"
    assert main(["solve", str(PROBLEMS / "free_joint/free_joint_3r.yaml"), "--quiet",
                 "--no-plots", "--out", str(out)]) == 0
    data = json.loads((out / "solution.json").read_text())
    grid = data["transcription"]
    assert grid["requested"] == "auto" and grid["refinements"] >= 1
    assert len(grid["mesh"]) == grid["intervals"] + 1 and grid["mesh"][-1] == 1.0
    checks = data["verification"]
    assert {"passive_position", "passive_rate", "limit.position", "limit.velocity",
            "limit.torque", "torque", "objective.effort"} <= set(checks)
    assert all(set(c) >= {"value", "tolerance", "ok"} and c["ok"] for c in checks.values())
    # read back: the same mesh and checks
    assert main(["simulate", str(out / "solution.json"), "--no-plots", "--extra", "0.5"]) == 0
    report = json.loads((out / "simulation.json").read_text())
    assert report["replay_status"] == "consistent" and not report["failed_checks"]


def test_simulate_on_a_perturbed_model_reports_the_same_checks(tmp_path, capsys):
    out = tmp_path / "flex"
    assert main(["solve", str(FLEX), "--quiet", "--no-plots", "--out", str(out)]) == 0
    code = main(["simulate", str(out / "solution.json"), "--no-plots",
                 "--set", "model.base.stiffness=150"])
    report = json.loads((out / "simulation.json").read_text())
    assert code == 3 and report["replay_status"] == "contradicts the plan"
    assert "passive_position" in report["failed_checks"]
    assert main(["simulate", str(out / "solution.json"), "--set", "task.duration=3"]) == 2
    assert "model keys only" in capsys.readouterr().err


def test_simulate_exits_3_for_a_plan_that_was_not_verified(tmp_path):
    out = tmp_path / "bad"
    assert main(["solve", str(FLEX), "--quiet", "--no-plots", "--out", str(out),
                 "--set", "limits.torque=0.01", "--set", "task.duration=0.3",
                 "--set", "transcription.intervals=20"]) == 3
    assert json.loads((out / "solution.json").read_text())["status"] in ("infeasible", "failed")
    assert main(["simulate", str(out / "solution.json"), "--no-plots"]) == 3


def test_analyze_at_the_euler_singularity_is_one_line(capsys):
    path = str(PROBLEMS / "free_floating/spatial_7dof.yaml")
    for pitch in ("1.5707963267948966", "1.5707", "-1.5708"):
        assert main(["analyze", path, "--p", f"base_pitch={pitch}"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "Euler singularity" in err[0] and "Traceback" not in err[0]
    assert main(["analyze", path, "--p", "base_pitch=1.5"]) == 0


def test_a_spatial_plan_stays_clear_of_the_singularity():
    """Starting at 76 deg of pitch, a motion that pitches the satellite further up is held
    at the 80 deg bound (the replay checks it)."""
    case = load_case(PROBLEMS / "free_floating/spatial_7dof.yaml")
    case.task.passive_start = planner.case.PassiveState(p={"base_pitch": np.radians(76.0)})
    case.transcription.intervals = 50
    plan = Problem(case).solve()
    pitch = np.abs(plan.replay.fine["p"][:, plan.system.passive_position("base_pitch")])
    assert plan.verification["base_pitch"].ok
    assert pitch.max() <= np.radians(80.0) + 1e-4
    assert plan.problem.passive_upper[plan.system.passive_position("base_pitch")] == \
        pytest.approx(np.radians(80.0))


def test_attitude_change_is_the_geodesic_angle():
    """A yaw of 0.3 and a roll of 0.4 from rest: the metric is the rotation angle between the
    two attitudes (not the Euler-angle difference), and the objective 3 - tr(R0^T RT)."""
    system = planner.build_system(load_case(PROBLEMS / "free_floating/spatial_7dof.yaml"))
    p0, p1 = np.zeros(6), np.zeros(6)
    p1[system.passive_position("base_yaw")] = 0.3
    p1[system.passive_position("base_roll")] = 0.4
    R0, R1 = system.base_rotation(p0), system.base_rotation(p1)
    from planner.model.system import geodesic_angle

    angle = geodesic_angle(R0, R1)
    import pinocchio as pin

    assert angle == pytest.approx(np.linalg.norm(pin.log3(R0.T @ R1)), rel=1e-12)
    assert angle < np.hypot(0.3, 0.4)  # not the Euler difference
    assert 3.0 - np.trace(R0.T @ R1) == pytest.approx(2 * (1 - np.cos(angle)), rel=1e-12)


def test_a_flexible_base_under_gravity_starts_at_its_equilibrium():
    """Without passive_start, the boom starts sagged under the arm, at rest: the replayed
    passive accelerations at t = 0 vanish (numeric Pinocchio); passive_start: zero is the old
    default, where the spring is unbalanced."""
    case = load_case(BOOM)
    case.task.passive_start = None
    problem = Problem(case).problem
    system = problem.system
    assert np.abs(problem.p_start).max() > 1e-3
    dyn = NumericDynamics(system)
    zero_n = np.zeros(system.n)
    pdd = dyn.passive_acceleration(problem.p_start, np.zeros(system.m), problem.q_start, zero_n,
                                   zero_n)
    assert np.abs(pdd).max() < 1e-9
    assert is_minimum(system, problem.p_start, problem.q_start)
    np.testing.assert_allclose(problem.p_start, static_equilibrium(system, problem.q_start))
    case.task.passive_start = "zero"
    unbalanced = Problem(case).problem
    assert np.all(unbalanced.p_start == 0.0)
    assert np.abs(dyn.passive_acceleration(unbalanced.p_start, np.zeros(system.m),
                                           problem.q_start, zero_n, zero_n)).max() > 1e-2


def test_base_reaction_excludes_the_static_weight_by_default():
    """Under gravity, base_reaction penalizes the wrench minus the static wrench of the same
    configuration at rest: the arm held still costs nothing, on the replay (numeric Pinocchio)
    and in the NLP's lifted wrench (CasADi); ``static: include`` is the whole wrench."""
    from planner.ocp.costs import BaseReaction
    from planner.ocp.points import PointFunctions
    from planner.replay.simulate import replay_motion
    from planner.theory.reactionless import straight_path

    case = load_case(BOOM)
    case.objective = planner.case.Objective(base_reaction=1.0, effort=1e-4)
    case.transcription.intervals = 10
    problem = Problem(case).problem
    system, q, p = problem.system, problem.q_start, problem.p_start
    still = replay_motion(system, straight_path(q, q, 1.0), 1.0, p, np.zeros(system.m),
                          extra=0.0)
    weight = np.linalg.norm(still.fine["wrench"][0, :3])
    assert weight > 100.0  # the arm's weight on the boom
    assert BaseReaction(problem).on_replay(problem, still) < 1e-12 * weight**2
    z = np.concatenate([p, q, np.zeros(2 * (system.m + system.n))])
    pf = PointFunctions.of(system)
    dynamic, whole = (np.array(pf.constraint(mode)(z)[2]).ravel() for mode in ("dynamic", True))
    assert np.abs(dynamic).max() < 1e-9 * weight
    np.testing.assert_allclose(whole, still.fine["static_wrench"][0], atol=1e-9 * weight)
    case.objective.base_reaction = planner.case.ReactionWeights(static="include")
    included = Problem(case).problem
    assert included.wrench_mode is True
    assert BaseReaction(included).on_replay(included, still) == pytest.approx(
        weight**2 + np.sum(still.fine["static_wrench"][0, 3:] ** 2), rel=1e-6)


def test_residual_vibration_on_a_free_base_under_gravity_is_refused(tmp_path, capsys):
    case = tmp_path / "falling.yaml"
    case.write_text(f"""
model:
  urdf: {PROBLEMS.parent / 'models/planar_3r_satellite.urdf'}
  base: {{type: free, dofs: planar}}
  gravity: [0.0, -9.81, 0.0]
task: {{duration: 1.0, start: [0, 0, 0], goal: [0.1, 0, 0]}}
objective: {{residual_vibration: 1.0}}
""")
    assert main(["validate", str(case)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "objective.residual_vibration" in err[0]
