"""``planner bench peers`` report: the targets are judged on the run's own numbers."""

from __future__ import annotations

import numpy as np
import pytest
from support import PROBLEMS

from planner.bench.peers import HermiteMotion, knot_spline, markdown, spline_rates


def _entry(tool, repeat, J, status="optimal", success=True, first=1.0):
    return {"tool": tool, "first_s": first, "first_status": status, "repeat_s": [repeat] * 5,
            "iterations": 10, "status": status, "success": success, "objective": J,
            "replay": {"objective_on_replay": J, "replay_deviation": 1e-6,
                       "peak_joint_rate": 1.0}}


def _results(planner_status="optimal"):
    machine = {k: "?" for k in ("date", "cpu", "cores", "planner", "casadi", "pinocchio")}
    p1 = {"case": "p1.yaml",
          "planner": _entry("planner", 0.02, 0.036, status=planner_status),
          "crocoddyl-rk4": _entry("crocoddyl-rk4", 0.1, 0.08),  # 5x: missed (10x)
          "crocoddyl-euler": _entry("crocoddyl-euler", 0.03, 0.03),  # 1.5x, better J
          "mim-csqp": _entry("mim-csqp", 0.3, 0.0361, success=False,
                             status="not converged"),  # 15x, not converged
          "drake": _entry("drake", 3.0, 0.036, success=True)}  # 150x: met
    p2 = {"case": "p2.yaml", "planner": _entry("planner", 0.01, 5e-4),  # 10 ms > 8 ms
          "drake": _entry("drake", 100.0, 7e-4, status="Max iteration exceeded",
                          success=False)}
    return {"machine": machine, "problems": {"P1": p1, "P2": p2}}


def test_targets_are_judged_on_the_numbers():
    text = markdown(_results())
    targets = text[text.index("## Targets"):]
    assert "- P1: planner repeat 20.0 ms, optimal (target 30 ms, verified): met" in targets
    assert "- P2: planner repeat 10.0 ms, optimal (target 8 ms, verified): **missed**" \
        in targets
    assert "vs crocoddyl-rk4: 5x faster (target 10x): **missed**; optimum on the replay " \
           "0.036 vs 0.08: met" in targets
    assert "vs crocoddyl-euler: 1.5x faster (target 1x): met; optimum on the replay " \
           "0.036 vs 0.03: **missed**" in targets
    assert "vs mim-csqp: 15x faster; the target does not apply (mim-csqp did not converge: " \
           "not converged)" in targets
    assert "vs drake: 150x faster (target 100x): met" in targets
    assert "the target does not apply (drake did not converge: Max iteration exceeded)" in targets


def test_an_unverified_plan_misses_the_speed_target():
    targets = markdown(_results("unverified"))
    assert "- P1: planner repeat 20.0 ms, unverified (target 30 ms, verified): **missed**" \
        in targets


def test_the_fatrop_backend_is_reported_beside_planner():
    """Its row in the problem's table, its repeat split (warm start + fatrop), and its time
    against the IPOPT backend's in Targets, on the same grid (P3: the Hermite-Simpson pair)."""
    results = _results()
    fatrop = {**_entry("planner with fatrop", 0.03, 0.036), "iterations": 25,
              "warm_start_s": [0.005] * 5, "replay_s": [0.1] * 5}
    results["problems"]["P1"]["planner-fatrop"] = fatrop
    text = markdown(results)
    table = text[text.index("## P1"):text.index("## P2")]
    assert "| planner with fatrop | 1.00 | 0.030 | 25 | optimal |" in table
    assert "planner with fatrop: repeat 30.0 ms = warm start 5.0 ms + fatrop" in table
    targets = text[text.index("## Targets"):]
    assert "  - the fatrop backend on the same grid: planner with fatrop repeat 30.0 ms (25 " \
           "iterations against 10), optimal: 1.5x the IPOPT backend's time" in targets


def _refined(tool, repeat, J, intervals):
    entry = _entry(tool, repeat, J)
    return {**entry, "tool": f"{tool} (N = {intervals})", "intervals": intervals,
            "sweep": [{"intervals": intervals, "solve_s": repeat, "status": "converged",
                       "iterations": 5, "replay_deviation": 5e-5, "objective_on_replay": J}]}


def test_a_peer_plan_failing_the_replay_check_is_also_judged_where_it_passes():
    results = _results()
    p1 = results["problems"]["P1"]
    p1["replay_tolerance"] = 1e-4
    p1["crocoddyl-euler"]["replay"]["replay_deviation"] = 0.4
    p1["crocoddyl-euler-refined"] = _refined("crocoddyl-euler", 1.0, 0.04, 800)
    p2 = results["problems"]["P2"]
    p2["replay_tolerance"] = 1e-4
    p2["crocoddyl-euler"] = _entry("crocoddyl-euler", 0.05, 6e-4)
    p2["crocoddyl-euler"]["replay"]["replay_deviation"] = 0.3
    p2["crocoddyl-euler-refined"] = {"tool": "crocoddyl-euler (refined)", "sweep": [],
                                     "error": "no grid up to 800 intervals passes the replay "
                                              "check (deviation 0.29 at 800)"}
    text = markdown(results)
    targets = text[text.index("## Targets"):]
    assert "- its plan fails the replay check (deviation 0.4 > 0.0001); on the grid where it " \
           "passes (N = 800): 50x faster (target 1x): met; optimum on the replay 0.036 vs " \
           "0.04: met" in targets
    assert "vs crocoddyl-euler: 5x faster (target 1x): met" in targets  # P2 grid
    assert "(deviation 0.29 at 800): no correct plan of this peer to compare with" in targets
    assert "| crocoddyl-euler (N = 800) | 1.00 | 1.000 |" in text  # its own table row
    assert "crocoddyl-euler on finer grids (one solve each): N = 800: deviation 5e-05" in text
    p1["crocoddyl-euler-refined"] = {"tool": "crocoddyl-euler (N = 800)", "intervals": 800,
                                     "error": "its plan passes on 800 intervals, but timing it "
                                              "there failed (first solve failed: ?)"}
    targets = markdown(results)
    assert "(deviation 0.4 > 0.0001); its plan passes on 800 intervals, but timing it there " \
           "failed (first solve failed: ?)\n" in targets  # no "no correct plan" there


def test_the_knot_spline_reproduces_a_cubic_on_an_uneven_grid():
    t = np.array([0.0, 0.3, 0.5, 1.1, 1.6, 2.0])
    c = np.array([[0.2, -1.0], [1.5, 0.3], [-0.7, 2.0], [0.4, -0.5]])  # q = sum c_i t^i

    def q(t):
        return sum(c[i] * np.asarray(t)[:, None] ** i for i in range(4))

    def qd(t):
        return sum(i * c[i] * np.asarray(t)[:, None] ** (i - 1) for i in range(1, 4))

    rates = spline_rates(t, q(t), qd(t)[0], qd(t)[-1])
    assert np.allclose(rates, qd(t), atol=1e-12)
    fine = np.linspace(0.0, 2.0, 97)
    assert np.allclose(knot_spline(t, q(t), qd(t)).__call__(fine)[0], q(fine), atol=1e-12)


def test_the_knot_spline_is_twice_continuously_differentiable():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.1, 0.5, 9))
    q = rng.normal(size=(9, 3))
    motion = knot_spline(t, q, rng.normal(size=(9, 3)))
    eps = 1e-9
    for tk in t[1:-1]:
        left, right = motion(np.array([tk - eps])), motion(np.array([tk + eps]))
        assert np.allclose(left[0], right[0], atol=1e-6)
        assert np.allclose(left[1], right[1], atol=1e-6)
        assert np.allclose(left[2], right[2], atol=1e-5)
    assert np.allclose(motion(t)[0], q, atol=1e-12)  # through the knots


def test_euler_knots_replayed_at_their_acceleration_not_the_hermite_one():
    """Symplectic Euler at constant acceleration a: v_k+1 = v_k + h a, q_k+1 = q_k + h v_k+1.
    The Hermite interpolant of those rates accelerates at 4a and -2a at each interval's ends;
    the knot spline at a (up to its end conditions)."""
    h, a, N = 0.1, 2.0, 40
    v = a * h * np.arange(N + 1)
    q = np.concatenate([[0.0], np.cumsum(h * v[1:])])
    t = h * np.arange(N + 1)
    inner = t[N // 2] + np.array([1e-9, h - 1e-9])  # an interval in the middle
    hermite = HermiteMotion(t, q[:, None], v[:, None])(inner)[2].ravel()
    assert np.allclose(hermite, [4 * a, -2 * a], rtol=1e-4)
    spline = knot_spline(t, q[:, None], v[:, None])(inner)[2].ravel()
    assert np.allclose(spline, a, rtol=1e-3)


def test_the_knot_spline_of_a_planner_plan_is_its_own_active_motion():
    """Hermite-Simpson with the active midpoint accelerations at the knot mean is a C2 cubic
    spline: replaying the peers along the knot spline treats them as planner's plans."""
    import planner

    plan = planner.solve(planner.load_case(PROBLEMS / "benchmarks" / "p2_flexible_2r.yaml"),
                         quiet=True)
    t = plan.trajectory.t  # the knots (the default mesh: the end intervals halved)
    fine = np.linspace(0.0, plan.duration, 333)
    q, qd, qdd = knot_spline(t, plan.knots("q"), plan.knots("qd"))(fine)
    assert np.allclose(q, plan.sample("q", fine), atol=1e-12)
    assert np.allclose(qd, plan.sample("qd", fine), atol=1e-11)
    assert np.allclose(qdd, plan.sample("qdd", fine), atol=1e-9)


def _fake_peer(monkeypatch, fail_at=None):
    """A peer whose replay deviation is 0.011 / N on N intervals (no solver, no subprocess)."""
    import sys
    import types

    import planner.bench.peers as peers

    module = types.ModuleType("fake_peer")

    def solve(spec, repeats=1, *extra):
        if spec["intervals"] == fail_at:
            raise RuntimeError("diverged")
        return {"peer": "fake", "success": True, "status": "converged", "iterations": 3,
                "solve_s": [1e-4 * spec["intervals"]] * repeats, "objective": 1.0,
                "intervals": spec["intervals"]}

    module.solve = solve
    monkeypatch.setitem(sys.modules, "fake_peer", module)
    monkeypatch.setitem(peers.PEERS, "fake", ("fake_peer", []))
    monkeypatch.setattr(peers, "replay_peer", lambda problem, result: {
        "replay_deviation": 0.011 / result["intervals"], "objective_on_replay": 1.0})

    def entry(name, spec, path, repeats):
        result = solve(spec, repeats)
        return {"tool": name, "first_s": 0.1, "first_status": "converged",
                "repeat_s": result["solve_s"], "iterations": 3, "status": "converged",
                "success": True, "objective": 1.0, "result": result}

    monkeypatch.setattr(peers, "peer_entry", entry)
    return peers


def test_a_failing_peer_is_solved_again_on_doubled_grids(monkeypatch, tmp_path):
    peers = _fake_peer(monkeypatch)
    spec = {"name": "p", "intervals": 50}
    found = peers.refined_peer_entry("fake", spec, None, 6e-5, tmp_path, 3)
    assert [r["intervals"] for r in found["sweep"]] == [100, 200]  # 1.1e-4, then 5.5e-5 passes
    assert found["intervals"] == 200 and found["tool"] == "fake (N = 200)"
    assert found["repeat_s"] == [0.02] * 3
    assert found["replay"]["replay_deviation"] == pytest.approx(5.5e-5)
    none = peers.refined_peer_entry("fake", spec, None, 1e-9, tmp_path, 3)
    assert [r["intervals"] for r in none["sweep"]] == [100, 200, 400, 800]
    assert none["error"] == "no grid up to 800 intervals passes the replay check " \
                            "(deviation 1.4e-05 at 800)"
    fine = peers.refined_peer_entry("fake", {"name": "p", "intervals": 800}, None, 1e-9,
                                    tmp_path, 3)
    assert fine["sweep"] == [] and "800 or more intervals already" in fine["error"]


def test_a_peer_failing_on_a_finer_grid_is_reported_not_raised(monkeypatch, tmp_path):
    peers = _fake_peer(monkeypatch, fail_at=400)
    failed = peers.refined_peer_entry("fake", {"name": "p", "intervals": 50}, None, 1e-9,
                                      tmp_path, 3)
    assert [r["intervals"] for r in failed["sweep"]] == [100, 200]
    assert failed["error"] == "the solve on 400 intervals failed (diverged)"


def test_a_peer_leaving_the_joint_limits_is_not_compared_on_its_optimum():
    """The peers' problems have no joint position or velocity limits: a peer motion that leaves
    them (on its replay) may find a lower J that no plan within the limits has."""
    results = _results()
    p1 = results["problems"]["P1"]
    p1["mim-csqp"]["success"] = True
    p1["mim-csqp"]["replay"]["limit_excess"] = {"position": 0.21, "velocity": 0.0}
    p1["mim-csqp"]["replay"]["objective_on_replay"] = 0.034
    targets = markdown(results)
    assert "optimum on the replay 0.036 vs 0.034: does not apply (its motion leaves the joint " \
           "position limits by 0.21)" in targets
