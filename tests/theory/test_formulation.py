"""The paper's identities checked as physics against numeric Pinocchio (not as algebra)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from support import (
    ALL_SYSTEMS,
    computed_torque_step,
    get_system,
    random_state,
    reference_system,
    rk4,
    system_from_model,
    wrench_to_fext,
)

from planner.model.symbolic import EquationsOfMotion
from planner.theory import formulation as fm


def _blocks(system, p, q):
    H_p, H_pq, H_q = (np.array(h) for h in EquationsOfMotion.of(system).mass_matrix(p, q))
    return H_p, H_pq, H_q


@pytest.mark.parametrize("name", ALL_SYSTEMS)
def test_generalized_inertia_and_jacobian_predict_forward_dynamics(name, rng):
    """(13), (14), (24): H^ q'' + c^ = tau + J^^T F_ex - R F_p, against pin.aba."""
    system = get_system(name)
    model, data, f, eq = system.model, system.model.createData(), fm.Formulation.of(system), \
        EquationsOfMotion.of(system)
    Q = system.active_index
    for _ in range(5):
        p, q, pd, qd = random_state(system, rng)
        tau_q = rng.normal(size=system.n) * 5
        F_ex = rng.normal(size=6) * 3
        F_p = system.passive_forces(p, pd)  # spring-damper forces of a deflected base / links
        x, v = system.full_configuration(p, q), system.full_configuration(pd, qd)
        tau = system.full_configuration(F_p, tau_q)
        qdd_true = pin.aba(model, data, x, v, tau, wrench_to_fext(system, data, x, F_ex))[Q]

        H_hat = np.array(f.generalized_inertia(p, q))
        J_hat = np.array(f.generalized_jacobian(p, q))
        R = np.array(f.R(p, q))
        c_p, c_q = (np.array(c).ravel() for c in eq.bias(p, q, pd, qd))
        c_hat = c_q - R @ c_p
        qdd = np.linalg.solve(H_hat, tau_q + J_hat.T @ F_ex - R @ F_p - c_hat)
        np.testing.assert_allclose(qdd, qdd_true, rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("name", ALL_SYSTEMS)
def test_formulation_matrices_against_numpy(name, rng):
    """R (24), coupling map (37) and (32) against numpy on Pinocchio's crba."""
    system = get_system(name)
    model, data, f = system.model, system.model.createData(), fm.Formulation.of(system)
    P, Q = system.passive_index, system.active_index
    p, q, _, _ = random_state(system, rng)
    x = system.full_configuration(p, q)
    M = pin.crba(model, data, x)
    M = np.triu(M) + np.triu(M, 1).T
    H_p, H_pq = M[np.ix_(P, P)], M[np.ix_(P, Q)]
    np.testing.assert_allclose(np.array(f.R(p, q)), H_pq.T @ np.linalg.inv(H_p), atol=1e-9)
    np.testing.assert_allclose(np.array(f.coupling_map(p, q)), -np.linalg.inv(H_p) @ H_pq,
                               atol=1e-9)
    dp, xi, gain = rng.normal(size=system.m), rng.normal(size=system.n), 1.7
    command, _ = fm.vibration_suppression(H_pq, dp, xi, gain * np.eye(system.m))
    pinv = np.linalg.pinv(H_pq)
    expected = gain * pinv @ dp + (np.eye(system.n) - pinv @ H_pq) @ xi
    np.testing.assert_allclose(command, expected, rtol=0, atol=1e-10 * np.abs(expected).max())
    # the null-space part carries no coupling momentum (20)
    null_part = fm.vibration_suppression(H_pq, 0 * dp, xi, gain * np.eye(system.m))[0]
    scale = np.linalg.norm(H_pq, 2) * np.linalg.norm(xi)
    np.testing.assert_allclose(H_pq @ null_part, 0.0, atol=1e-12 * scale)


@pytest.mark.parametrize("name", ["planar_3r", "flexible_2r", "spatial_7dof", "long_reach_6r"])
def test_coupling_force_is_rate_of_coupling_momentum(name, rng):
    """(21) F_m = d/dt L_m with L_m = H_pq q' (20), by central differences along a path."""
    system = reference_system(name)
    f = fm.Formulation.of(system)
    p0, q0, pd, qd = random_state(system, rng)
    qdd = rng.normal(size=system.n)

    def L_m(t):
        p, q, qd_t = p0 + pd * t, q0 + qd * t + 0.5 * qdd * t**2, qd + qdd * t
        return np.array(f.coupling_momentum(p, q, qd_t)).ravel()

    h = 1e-5
    rate = (L_m(h) - L_m(-h)) / (2 * h)
    F_m = np.array(f.coupling_force(p0, q0, pd, qd, qdd)).ravel()
    np.testing.assert_allclose(F_m, rate, rtol=1e-6, atol=1e-6)


def _base_drift(system, q0, direction, horizon, coordinates):
    """Start at rest, drive q'' = direction with inverse-dynamics torques through pin.aba;
    the largest change of the given passive coordinates after ``horizon``."""
    data = system.model.createData()
    x0 = system.full_configuration(np.zeros(system.m), q0)
    x, _ = rk4(lambda t, x, v: computed_torque_step(system, data, x, v, direction),
               x0, np.zeros(system.model.nv), 0.0, horizon, 40)
    dp = system.split(x - x0)[0]
    return float(np.abs(dp[coordinates]).max())


def _order(drift, h):
    return np.log2(drift(h) / drift(h / 2))


@pytest.mark.parametrize("name", ["flexible_2r", "spatial_7dof"])
def test_reaction_null_space_motion_leaves_the_base_at_rest(name, rng):
    """(30): accelerating from rest along the reaction null space, fed to pin.aba with the
    inverse-dynamics torques, leaves the base at rest (undeflected) to first order: the base
    moves as h^4 (the null space turns as q moves), against h^2 for any other direction."""
    system = reference_system(name)
    _, q0, _, _ = random_state(system, rng)
    _, H_pq, _ = _blocks(system, np.zeros(system.m), q0)
    rns = fm.reaction_null_space(H_pq)
    assert rns.dimension == system.n - system.m
    null = rns.basis[:, 0]
    other = H_pq.T[:, 0] / np.linalg.norm(H_pq.T[:, 0])  # in the orthogonal complement
    all_p = np.arange(system.m)

    def drift_null(h):
        return _base_drift(system, q0, null, h, all_p)

    def drift_other(h):
        return _base_drift(system, q0, other, h, all_p)

    h = 0.05
    assert drift_null(h) < 1e-3 * drift_other(h)
    assert _order(drift_null, h) > 3.5
    assert _order(drift_other, h) == pytest.approx(2.0, abs=0.2)


@pytest.mark.parametrize("name", ["planar_3r", "spatial_7dof"])
def test_attitude_reaction_null_space_keeps_base_attitude(name, rng):
    """The attitude-only null space of a free base (the paper's m = 3 case): the base may
    translate (to second order) but its attitude changes only to fourth order."""
    system = reference_system(name)
    _, q0, _, _ = random_state(system, rng)
    H_p, H_pq, _ = _blocks(system, np.zeros(system.m), q0)
    attitude = fm.attitude_reaction_null_space(system, H_p, H_pq)
    rotations = len(system.base_rotation_dofs)
    assert attitude.dimension == system.n - rotations
    assert fm.reaction_null_space(H_pq).dimension == max(system.n - system.m, 0)
    rows = np.array([system.passive_position(f"base_{d}") for d in system.base_rotation_dofs])
    trans = np.array([system.passive_position(f"base_{d}") for d in system.base_translation_dofs])
    # an attitude-preserving direction outside the full reaction null space
    full = fm.reaction_null_space(H_pq).basis
    null = attitude.basis @ rng.normal(size=attitude.dimension)
    null -= full @ (full.T @ null)
    null /= np.linalg.norm(null)
    A = fm.attitude_coupling(system, H_p, H_pq)
    other = A[0] / np.linalg.norm(A[0])
    h = 0.05
    assert _base_drift(system, q0, null, h, rows) < 1e-3 * _base_drift(system, q0, other, h, rows)
    assert _order(lambda s: _base_drift(system, q0, null, s, rows), h) > 3.5
    # ... while the base translates at second order: translation is left free
    assert _order(lambda s: _base_drift(system, q0, null, s, trans), h) == pytest.approx(2, abs=0.2)


def test_attitude_null_space_is_not_defined_for_flexible_bases():
    for name in ("flexible_2r", "long_reach_6r", "flexible_arm_2link", "free_joint_3r"):
        system = reference_system(name)
        p, q = np.zeros(system.m), np.zeros(system.n)
        H_p, H_pq, _ = _blocks(system, p, q)
        assert fm.attitude_reaction_null_space(system, H_p, H_pq) is None


def test_coupling_map_predicts_free_base_displacement(rng):
    """(37) dp = -H_p^-1 H_pq dq: a small rest-to-rest joint motion of a free-floating arm
    displaces the base by the coupling map times dq, to first order in |dq|."""
    system = reference_system("planar_3r")
    data = system.model.createData()
    q0 = np.array([0.3, -0.6, 0.9])
    coupling = np.array(fm.Formulation.of(system).coupling_map(np.zeros(3), q0))
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    T = 1.0

    def errors(size):
        dq = size * direction

        def qdd(t):  # quintic rest-to-rest profile s(t)
            s = t / T
            return dq * (60 * s - 180 * s**2 + 120 * s**3) / T**2

        x0 = system.full_configuration(np.zeros(3), q0)
        x, _ = rk4(lambda t, x, v: computed_torque_step(system, data, x, v, qdd(t)),
                   x0, np.zeros(6), 0.0, T, 200)
        dp = system.split(x - x0)[0]
        return np.linalg.norm(dp - coupling @ dq), np.linalg.norm(coupling @ dq)

    err_small, scale_small = errors(1e-2)
    err_half, _ = errors(5e-3)
    assert err_small < 1e-2 * scale_small  # first-order agreement
    assert np.log2(err_small / err_half) == pytest.approx(2.0, abs=0.2)  # error is O(|dq|^2)


def _compensation_errors(system, p, q, components_rows, eps):
    eq = EquationsOfMotion.of(system)
    J_p, J_q = (np.array(j) for j in eq.jacobians(p, q))
    comp = fm.compensability(J_q, J_p, components_rows)
    direction = np.ones(system.m) / np.sqrt(system.m)

    def pose(p_, q_):
        position, rotation = eq.end_effector(p_, q_)
        rpy = pin.rpy.matrixToRpy(np.array(rotation))
        return np.concatenate([np.array(position).ravel(), rpy])

    x0 = pose(p, q)
    de = eps * direction
    dphi = comp.compensation @ de  # (34)
    compensated = np.abs(pose(p + de, q + dphi) - x0)[components_rows].max()
    uncompensated = np.abs(pose(p + de, q) - x0)[components_rows].max()
    return comp, compensated, uncompensated


def test_compensation_cancels_end_point_error_when_range_condition_holds():
    """(34) cancels a small passive deflection's end-point error to first order when (35)
    holds; when it fails, a first-order error remains."""
    planar = reference_system("flexible_2r")  # components x, y; J_m is 2 x 2
    p, q = np.zeros(1), np.array([0.7, -1.1])
    rows = planar.component_rows
    comp, err1, raw1 = _compensation_errors(planar, p, q, rows, 1e-3)
    _, err2, _ = _compensation_errors(planar, p, q, rows, 5e-4)
    assert comp.holds and comp.residual < 1e-12
    assert err1 < 1e-2 * raw1
    assert np.log2(err1 / err2) == pytest.approx(2.0, abs=0.2)

    # the same arm asked to hold x, y and yaw: the base rotation is not in range(J_m)
    rows_xyyaw = np.array([0, 1, 5])
    comp, err1, raw1 = _compensation_errors(planar, p, q, rows_xyyaw, 1e-3)
    _, err2, _ = _compensation_errors(planar, p, q, rows_xyyaw, 5e-4)
    assert not comp.holds and comp.residual > 1e-2
    assert np.log2(err1 / err2) == pytest.approx(1.0, abs=0.2)  # a first-order error remains

    arm = reference_system("flexible_arm_2link")  # 2 elastic joints, compensated by 2 joints
    p, q = np.zeros(arm.m), np.array([0.4, 0.9])
    comp, err1, raw1 = _compensation_errors(arm, p, q, arm.component_rows, 1e-3)
    assert comp.holds and err1 < 1e-2 * raw1


def test_indices_are_inverse_products_of_singular_values(rng):
    """(36), (38) as defined: det(A A^T)^(-1/2) over the smaller dimension of A."""
    wide = rng.normal(size=(2, 5))
    tall = wide.T
    expected = 1 / np.sqrt(np.linalg.det(wide @ wide.T))
    assert fm.product_index(wide) == pytest.approx(expected, rel=1e-12)
    assert fm.product_index(tall) == pytest.approx(expected, rel=1e-12)
    assert fm.product_index(np.zeros((2, 3))) == float("inf")

    system = reference_system("flexible_2r")
    p, q = np.zeros(1), np.array([0.2, 0.5])
    H_p, H_pq, _ = _blocks(system, p, q)
    C = np.linalg.solve(H_p, H_pq)  # 1 x 2
    assert fm.coupling_index(H_p, H_pq) == pytest.approx(1 / np.linalg.norm(C), rel=1e-12)
    J_p, J_q = (np.array(j) for j in EquationsOfMotion.of(system).jacobians(p, q))
    A = np.linalg.solve(J_q[:2], J_p[:2])  # J_m square here: J_m^+ = J_m^-1
    comp = fm.compensability(J_q, J_p, system.component_rows)
    assert comp.index == pytest.approx(1 / np.linalg.norm(A), rel=1e-10)


@pytest.mark.parametrize("name", ["planar_3r", "spatial_7dof"])
def test_symbolic_momentum_is_conserved_along_free_motion(name, rng):
    """Zero torques, zero gravity: our symbolic momentum is constant along pin.aba's motion."""
    system = reference_system(name)
    model, data, eq = system.model, system.model.createData(), EquationsOfMotion.of(system)
    p, q, pd, qd = random_state(system, rng, scale=0.5)
    x0, v0 = system.full_configuration(p, q), system.full_configuration(pd, qd)
    tau = np.zeros(model.nv)

    def momentum(x, v):
        (p_, q_), (pd_, qd_) = system.split(x), system.split(v)
        return np.array(eq.momentum(p_, q_, pd_, qd_)[0]).ravel()

    h0 = momentum(x0, v0)
    x, v = x0, v0
    for _ in range(10):
        x, v = rk4(lambda t, x, v: pin.aba(model, data, x, v, tau), x, v, 0.0, 0.05, 25)
        np.testing.assert_allclose(momentum(x, v), h0, atol=1e-8 * (1 + np.abs(h0).max()))
    assert np.linalg.norm(x - x0) > 0.1  # it did move


def test_reactionless_wrench_on_the_base_vanishes(rng):
    """At rest, accelerating along the reaction null space exerts no wrench on a free base."""
    system = reference_system("spatial_7dof")
    eq = EquationsOfMotion.of(system)
    _, q, _, _ = random_state(system, rng)
    p = np.zeros(6)
    H_p, H_pq, _ = _blocks(system, p, q)
    qdd = fm.reaction_null_space(H_pq).basis[:, 0]
    pdd = np.linalg.solve(H_p, -H_pq @ qdd)
    wrench = np.array(eq.base_wrench(p, q, np.zeros(6), np.zeros(7), pdd, qdd)).ravel()
    np.testing.assert_allclose(wrench, 0.0, atol=1e-10)
    generic = np.array(eq.base_wrench(p, q, np.zeros(6), np.zeros(7), pdd, H_pq[0])).ravel()
    assert np.abs(generic).max() > 1.0


def test_secondary_joints_are_analysed_on_the_p_side():
    system = reference_system("macro_mini")
    assert system.passive == ["mini_joint1", "mini_joint2"]
    assert system.active == ["macro_joint1", "macro_joint2"]
    assert system.secondary == ["mini_joint1", "mini_joint2"]
    flex = system_from_model({"urdf": "../../models/macro_mini.urdf",
                              "secondary_joints": ["mini_joint2"]})
    assert flex.passive == ["mini_joint2"]
