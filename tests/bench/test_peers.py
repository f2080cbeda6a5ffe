"""``planner bench peers`` report: the targets are judged on the run's own numbers."""

from __future__ import annotations

from planner.bench.peers import markdown


def _entry(tool, repeat, J, status="optimal", success=True, first=1.0):
    return {"tool": tool, "first_s": first, "first_status": status, "repeat_s": [repeat] * 5,
            "iterations": 10, "status": status, "success": success, "objective": J,
            "replay": {"objective_on_replay": J, "replay_deviation": 1e-6,
                       "peak_joint_rate": 1.0}}


def _results(planner_first_status="optimal"):
    machine = {k: "?" for k in ("date", "cpu", "cores", "planner", "casadi", "pinocchio")}
    p1 = {"case": "p1.yaml",
          "planner": _entry("planner", 0.2, 0.036, status=planner_first_status),
          "crocoddyl-rk4": _entry("crocoddyl-rk4", 1.0, 0.08),  # 5x: met
          "crocoddyl-euler": _entry("crocoddyl-euler", 0.3, 0.03),  # 1.5x, better J: missed
          "drake": _entry("drake", 3.0, 0.036, success=True)}  # 15x: missed
    p2 = {"case": "p2.yaml", "planner": _entry("planner", 0.1, 5e-4),
          "drake": _entry("drake", 100.0, 7e-4, status="Max iteration exceeded",
                          success=False)}
    return {"machine": machine, "problems": {"P1": p1, "P2": p2}}


def test_targets_are_judged_on_the_numbers():
    text = markdown(_results())
    targets = text[text.index("## Targets"):]
    assert "- P1: first solve 1.00 s, optimal: met" in targets
    assert "vs crocoddyl-rk4: 5x faster (target 2x): met; optimum on the replay 0.036 vs " \
           "0.08: met" in targets
    assert "vs crocoddyl-euler: 1.5x faster (target 2x): **missed**; optimum on the replay " \
           "0.036 vs 0.03: **missed**" in targets
    assert "vs drake: 15x faster (target 20x): **missed**" in targets
    assert "the target does not apply (Drake did not converge: Max iteration exceeded)" in targets
    assert "P1 0.200 s (median 0.200 s)" in targets  # the first repeat, disclosed


def test_an_unverified_first_solve_misses_the_first_solve_target():
    targets = markdown(_results("unverified"))
    assert "- P1: first solve 1.00 s, unverified: **missed**" in targets
