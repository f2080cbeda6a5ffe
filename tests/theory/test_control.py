"""Vibration suppression (32): faster decay than holding still; the null-space part is free."""

from __future__ import annotations

import json

import numpy as np
import pytest
from support import PROBLEMS, passive_momentum

import planner
from planner.cli import main, parse_gain
from planner.errors import InputError
from planner.model.numeric import NumericDynamics, static_equilibrium
from planner.model.urdf import build_system
from planner.ocp.problem import build_problem
from planner.theory.control import command, gain_matrix, simulate_control

VIBRATING = PROBLEMS / "flexible_base/flexible_2r_vibrating.yaml"


def _start(path):
    case = planner.load_case(path)
    system = build_system(case)
    problem = build_problem(case, system)
    x0 = system.full_configuration(problem.p_start, problem.q_start)
    v0 = system.full_configuration(problem.pd_start, np.zeros(system.n))
    p_eq = static_equilibrium(system, problem.q_start) if problem.has_potential else None
    return system, problem, x0, v0, p_eq


@pytest.fixture(scope="module")
def vibrating_runs():
    system, problem, x0, v0, p_eq = _start(VIBRATING)
    common = dict(p_eq=p_eq, torque_limit=problem.torque_limit)
    xi = np.array([0.4, -0.2])
    return system, {
        "hold": simulate_control(system, x0, v0, 3.0, hold=True, **common),
        "law": simulate_control(system, x0, v0, 3.0, gain=20.0, **common),
        "law+xi": simulate_control(system, x0, v0, 3.0, gain=20.0, xi=xi, **common)}


def test_law_damps_faster_than_holding_still(vibrating_runs):
    _, runs = vibrating_runs
    hold, law = runs["hold"], runs["law"]
    assert hold.energy[0] == pytest.approx(law.energy[0])
    assert law.decay_rate() > 10 * hold.decay_rate()
    assert law.energy[-1] < 1e-3 * hold.energy[-1]
    assert law.peak_torque <= 5.0 + 1e-9  # the case's torque limit is respected


def test_null_space_motion_is_free(vibrating_runs):
    """Adding (E - H_pq^+ H_pq) xi gives the base no momentum at any state of the run (the
    momentum conjugate to the base, by differences of Pinocchio's kinetic energy: <= 4.9e-16
    of |H_pq| |xi|, measured; bound 1e-14) and leaves the decay rate unchanged within 15% (the
    spaces are orthogonal only instantaneously: H_pq changes as the arm moves)."""
    system, runs = vibrating_runs
    with_xi, without = runs["law+xi"], runs["law"]
    dyn = NumericDynamics(system)
    G, xi, rest = gain_matrix(20.0, 1), np.array([0.4, -0.2]), np.zeros(1)
    worst = 0.0
    for i in range(0, len(with_xi.t), 10):
        p, q = with_xi.p[i], with_xi.q[i]
        x = system.full_configuration(p, q)
        _, null = command(system, dyn, p, q, np.zeros(1), G, xi)
        scale = np.linalg.norm(dyn.mass_matrix(x)[np.ix_(system.passive_index,
                                                            system.active_index)])
        momentum = passive_momentum(system, x, system.full_configuration(rest, null))
        worst = max(worst, float(np.abs(momentum).max()) / (scale * np.linalg.norm(xi)))
        assert np.linalg.norm(null) > 0.05 * np.linalg.norm(xi)
    assert worst < 1e-14
    assert with_xi.decay_rate() == pytest.approx(without.decay_rate(), rel=0.15)
    assert np.abs(with_xi.q[-1] - without.q[-1]).max() > 0.1  # xi did move the arm


def test_command_gives_the_coupling_momentum_G_dp():
    """The command (32) at one state of the 2R arm: with the base at rest, the base's momentum
    (Pinocchio's kinetic energy, not H_pq H_pq^+) is G dp with or without the null-space part
    (2.8e-16 relative, measured; bound 5e-15); the null part moves the arm."""
    system = build_system(planner.load_case(VIBRATING))
    dyn = NumericDynamics(system)
    p, q, rest = np.array([0.01]), np.array([0.3, -0.5]), np.zeros(1)
    x, G = system.full_configuration(p, q), gain_matrix(20.0, 1)
    full, null = command(system, dyn, p, q, np.zeros(1), G, np.array([0.4, -0.2]))
    base, _ = command(system, dyn, p, q, np.zeros(1), G, np.zeros(2))
    assert np.linalg.norm(null) > 0.1
    for rates in (full, base):
        momentum = passive_momentum(system, x, system.full_configuration(rest, rates))
        np.testing.assert_allclose(momentum, G @ p, rtol=5e-15)


def test_gain_forms():
    assert parse_gain("20", 2) == 20.0
    np.testing.assert_array_equal(parse_gain("1,2", 2), np.diag([1.0, 2.0]))
    np.testing.assert_array_equal(parse_gain("1,2;3,4", 2), [[1, 2], [3, 4]])
    with pytest.raises(InputError):
        parse_gain("1,2,3", 2)
    with pytest.raises(ValueError):
        gain_matrix(np.eye(3), 2)


def test_simulate_with_controller_command(tmp_path, capsys):
    out = tmp_path / "plan"
    assert main(["solve", str(VIBRATING), "--quiet", "--no-plots", "--out", str(out)]) == 0
    assert main(["simulate", str(out / "solution.json"), "--controller", "rns-damping",
                 "--gain", "20", "--xi", "0.4,-0.2", "--controller-from", "start",
                 "--extra", "2"]) == 0
    text = capsys.readouterr().out
    assert "rns-damping + xi" in text and "held still" in text
    report = json.loads((out / "control.json").read_text())
    runs = report["runs"]
    assert runs["rns-damping"]["decay_rate_per_s"] > 5 * runs["held still"]["decay_rate_per_s"]
    assert (out / "control.png").stat().st_size > 1000
