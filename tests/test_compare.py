"""planner compare: the three motions, replayed; the 1-DOF flexible base's reactionless curve."""

from __future__ import annotations

import json

import numpy as np
import pytest
from support import PROBLEMS

from planner.bench.solve import _headline_row
from planner.case import load_case
from planner.cli import main
from planner.compare import (
    MOTIONS,
    _violation_text,
    compare,
    limit_violations,
    peak_limit_ratio,
    table,
)
from planner.integrate import dopri5
from planner.jsonio import dumps
from planner.model.numeric import NumericDynamics
from planner.model.urdf import build_system
from planner.replay.simulate import replay_motion
from planner.theory.reactionless import null_space_projector, reactionless_path

REACTIONLESS = PROBLEMS / "flexible_base/flexible_2r_reactionless.yaml"
METRICS = {"replay_deviation", "base_attitude_change", "max_reaction_force",
           "residual_vibration_energy", "effort", "peak_torque", "goal_error"}


@pytest.fixture(scope="module")
def reactionless_comparison():
    return compare(load_case(REACTIONLESS))


def _moment_integral(motion):
    fine = motion.replay.fine
    return np.trapezoid(np.sum(fine["wrench"][:, 3:] ** 2, axis=1), fine["t"])


def test_case_goal_lies_on_the_reactionless_curve():
    case = load_case(REACTIONLESS)
    system = build_system(case)
    dyn = NumericDynamics(system)
    xi = np.array([0.2, -1.0])
    curve = dopri5(lambda t, q: null_space_projector(system, dyn, np.zeros(1), q, "full") @ xi,
                   0.0, np.zeros(2), 1.5, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(case.task.goal, curve.y_end, atol=1e-8)
    assert case.warm_start.kind == "linear"  # IPOPT does not start on the answer
    assert case.objective.weights()["base_reaction"].moment == 1.0


def _distance_to_polyline(points, polyline):
    """Each point's distance to the nearest segment of a polyline (rows)."""
    a, ab = polyline[:-1], np.diff(polyline, axis=0)
    out = []
    for x in points:
        s = np.clip(np.sum((x - a) * ab, axis=1) / np.sum(ab**2, axis=1), 0.0, 1.0)
        out.append(np.linalg.norm(a + s[:, None] * ab - x, axis=1).min())
    return np.array(out)


def test_optimized_plan_reproduces_the_reactionless_path(reactionless_comparison):
    """With base_reaction (the moment about the base), the optimized joint path lies on the
    one-dimensional reaction null space curve: within 4.6e-8 rad of the law's path (its
    reference integration; measured, against 2000 chords of it, whose own error is < 3e-9;
    the old bound, 1e-2 of the length, was 1.5e-2 rad), and both leave the replayed base
    reaction several orders of magnitude below the quintic baseline's."""
    c = reactionless_comparison
    law = c.motions["reactionless"]
    assert law.info["law"]["reached"] and law.info["reached"]
    assert law.info["stalled_at"] is None and law.info["finish"] is None
    assert law.info["note"].startswith("reaches the goal")
    problem = c.plan.problem
    path = reactionless_path(problem.system, problem.q_start, problem.q_goal, problem.p_start,
                             c.plan.duration, integrator="dopri5").path  # the reference
    curve = path(np.linspace(0.0, c.plan.duration, 2001))[0]
    plan_q = c.motions["optimized"].replay.fine["q"]
    assert _distance_to_polyline(plan_q, curve).max() < 2e-7
    baseline = _moment_integral(c.motions["baseline"])
    assert _moment_integral(c.motions["optimized"]) < 1e-4 * baseline
    assert _moment_integral(c.motions["reactionless"]) < 1e-6 * baseline
    assert c.motions["optimized"].metrics["max_reaction_moment"] < 1e-2 * \
        c.motions["baseline"].metrics["max_reaction_moment"]


def test_comparison_outputs(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", str(PROBLEMS / "flexible_base/flexible_2r.yaml"), "--quiet",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "(a) reactionless path" in text and "(c) quintic baseline" in text
    data = json.loads((out / "comparison.json").read_text())
    for name in MOTIONS:
        assert set(data[name]["metrics"]) >= METRICS
        assert set(data[name]["limit_violations"]) >= {"position", "velocity", "torque"}
    assert data["reactionless"]["law"]["null_space"] == "full"
    law = data["reactionless"]
    assert law["reached"] is False and law["progress"] == pytest.approx(0.2819, abs=1e-4)
    assert set(law["stalled_at"]) == {"t", "q"} and 0 < law["stalled_at"]["t"] < data["duration"]
    assert law["objective"]["total"] > 0 and not law["limit_violations"]["any"]
    assert "reactionless law (full null space): stalls 1.36 short" in text
    assert data["optimized"]["status"] == "optimal"
    # the optimized plan beats the baseline on what it optimizes, as replayed
    assert data["optimized"]["metrics"]["residual_vibration_energy"] < \
        0.05 * data["baseline"]["metrics"]["residual_vibration_energy"]
    md = (out / "comparison.md").read_text()
    assert md.count("|") > 30 and "limit violations" in md
    for png in ("comparison_joints", "comparison_base", "comparison_vibration"):
        assert (out / f"{png}.png").stat().st_size > 1000


def test_limit_violations_are_reported_not_hidden(reactionless_comparison):
    c = reactionless_comparison
    problem = c.plan.problem
    fine = dict(c.motions["baseline"].replay.fine)
    assert not limit_violations(problem, fine)["any"]
    fine["tau"] = fine["tau"] * 0 + problem.torque_limit * 1.5
    fine["qd"] = fine["qd"] * 0
    v = limit_violations(problem, fine)
    assert v["any"] and v["torque"]["excess"] == pytest.approx(0.5 * problem.torque_limit[0])
    assert v["torque"]["joint"] == "joint1"
    assert _violation_text(v) == f"torque +{0.5 * problem.torque_limit[0]:.2g} (joint1)"
    assert "limit violations" in table(c) and _violation_text(
        limit_violations(problem, c.motions["baseline"].replay.fine)) == "none"


def test_free_floating_attitude_comparison():
    """The paper's m = 3 case on the spatial arm: the attitude-only law (which gets within
    2e-4 rad of this reachable goal, then finishes straight) and the optimized plan keep the
    satellite's attitude far better than the baseline (replayed)."""
    c = compare(load_case(PROBLEMS / "free_floating/spatial_7dof_attitude.yaml"))
    law, plan, base = (c.motions[k].metrics for k in ("reactionless", "optimized", "baseline"))
    assert c.motions["reactionless"].info["law"]["null_space"] == "attitude"
    assert law["peak_base_attitude_change"] < 1e-6
    assert plan["base_attitude_change"] < 1e-6
    assert plan["peak_base_attitude_change"] < 1e-2 * base["peak_base_attitude_change"]


def test_objective_on_replay_matches_the_plan_objective(reactionless_comparison):
    """The objective evaluated on the replayed optimized motion is the NLP's objective."""
    c = compare(load_case(PROBLEMS / "free_floating/planar_3r.yaml"))
    replayed = c.motions["optimized"].objective
    assert replayed["total"] == pytest.approx(c.plan.objective["total"], rel=1e-3)
    for term in ("base_motion", "effort"):
        assert replayed[term] == pytest.approx(c.plan.objective[term], rel=1e-3)
    # the optimized plan is the best of the three on the case's own objective
    assert replayed["total"] <= min(c.motions[m].objective["total"]
                                    for m in ("reactionless", "baseline"))


def test_animations(tmp_path, reactionless_comparison):
    from PIL import Image

    from planner.io.animate import animate_comparison, animate_plan

    gif = animate_plan(reactionless_comparison.plan, tmp_path / "plan.gif", fps=3)
    with Image.open(gif) as image:
        assert image.n_frames == 7 and image.size[0] > 200
    both = animate_comparison(reactionless_comparison, tmp_path / "cmp.gif", fps=2)
    with Image.open(both) as image:
        assert image.n_frames == 5 and image.size[0] > 2.5 * image.size[1]


def test_a_gif_plays_in_real_time(tmp_path, reactionless_comparison):
    """At 15 fps (66.7 ms: no whole number of the centiseconds a GIF stores) the frames last
    70 ms and the motion's T is played in T to within half a frame (they lasted 60 ms: 10%
    fast)."""
    from PIL import Image

    from planner.io.animate import animate_plan

    plan = reactionless_comparison.plan
    gif = animate_plan(plan, tmp_path / "plan.gif", fps=15)
    with Image.open(gif) as image:
        durations = []
        for k in range(image.n_frames):
            image.seek(k)
            durations.append(image.info["duration"])
    assert set(durations) == {70}
    assert abs((len(durations) - 1) * 0.070 - plan.duration) <= 0.035


def test_animate_command_and_spatial_model(tmp_path):
    plan_dir = tmp_path / "plan"
    assert main(["solve", str(PROBLEMS / "flexible_base/flexible_2r.yaml"), "--quiet",
                 "--no-plots", "--out", str(plan_dir)]) == 0
    assert main(["animate", str(plan_dir / "solution.json"), "--fps", "2",
                 "--out", str(tmp_path / "a.gif")]) == 0
    assert (tmp_path / "a.gif").stat().st_size > 1000
    from planner.io.animate import Skeleton

    skeleton = Skeleton(build_system(load_case(PROBLEMS / "free_floating/spatial_7dof.yaml")))
    sample = skeleton.at(np.zeros(6), np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]))
    assert not skeleton.is_planar([sample])
    assert len(sample["segments"]) == 8 and sample["box"].shape == (8, 3)


@pytest.fixture(scope="module")
def stalled_comparisons():
    return {name: compare(load_case(PROBLEMS / f"flexible_base/{name}.yaml"))
            for name in ("flexible_2r", "flexible_2r_vibrating")}


def test_a_stalled_law_is_finished_within_the_duration_and_the_limits(stalled_comparisons):
    """flexible_2r: the law stalls 28% of the way. Its default split (equal peak accelerations)
    breaks the torque limit by +2.3 N m, which used to be tabulated as its J; the split that
    keeps the limits (on the replay's fine samples) is taken instead, over the same T, and the
    arm rests where the law stalled at stalled_at.t, then reaches the goal at T."""
    c = stalled_comparisons["flexible_2r"]
    motion, problem, T = c.motions["reactionless"], c.plan.problem, c.plan.duration
    info = motion.info
    assert not info["reached"] and info["finish"]["rule"] == "most limit margin"
    assert not motion.violations["any"] and motion.objective["total"] > 0
    assert info["finish"]["peak_limit_ratio"] <= 1.0
    fine = motion.replay.fine
    assert fine["t"][-1] == pytest.approx(T)
    np.testing.assert_allclose(fine["q"][-1], problem.q_goal, atol=1e-12)
    t_stall, q_stall = info["stalled_at"]["t"], info["stalled_at"]["q"]
    k = int(np.argmin(np.abs(fine["t"] - t_stall)))
    # at rest there: the nearest fine sample (1.8 ms away) is 1.6e-7 rad and 2.6e-4 rad/s off
    assert abs(fine["t"][k] - t_stall) <= 0.5 * T / 400
    assert np.abs(fine["q"][k] - q_stall).max() < 1e-6
    assert np.abs(fine["qd"][k]).max() < 1e-3
    law = reactionless_path(problem.system, problem.q_start, problem.q_goal, problem.p_start, T)
    default = replay_motion(problem.system, law.path, T, problem.p_start, problem.pd_start,
                            extra=0.0)
    assert limit_violations(problem, default.fine)["torque"]["excess"] > 2.0


def test_column_a_is_not_applicable_where_no_split_keeps_the_limits(stalled_comparisons):
    """flexible_2r_vibrating: no split of T between the law's path and a straight finish keeps
    the limits (a scan of 25 splits: each breaks the velocity or the torque limit, the least
    by 3.7%); (a) has no objective, a note says why, and every table shows n/a."""
    c = stalled_comparisons["flexible_2r_vibrating"]
    motion, problem, T = c.motions["reactionless"], c.plan.problem, c.plan.duration
    assert motion.objective is None and motion.violations["any"]
    assert "no split of T" in motion.info["note"] and "no objective" in motion.info["note"]
    law = reactionless_path(problem.system, problem.q_start, problem.q_goal, problem.p_start, T)
    for share in np.linspace(0.02, 0.98, 25):
        replay = replay_motion(problem.system, law.finished(share), T, problem.p_start,
                               problem.pd_start, extra=0.0, rtol=1e-6)
        assert peak_limit_ratio(problem, replay.fine) > 1.03
    data = json.loads(dumps(c.as_dict()))
    assert data["reactionless"]["objective"] is None and data["reactionless"]["note"]
    for markdown in (False, True):
        text = table(c, markdown=markdown)
        j_row = next(line for line in text.splitlines() if "objective J" in line)
        assert "n/a" in j_row and "no objective" in text
    assert _headline_row("flexible_2r_vibrating", c).split(" | ")[2] == "n/a"
