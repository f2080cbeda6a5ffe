"""The paper's identities checked as physics against numeric Pinocchio (not as algebra)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from support import (
    ALL_SYSTEMS,
    computed_torque_step,
    get_system,
    kinetic_mass_matrix,
    minor_volume,
    passive_momentum,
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
def test_R_gives_the_torques_that_cancel_a_passive_force(name, rng):
    """(24) by forward dynamics: from the active rows of (1), a passive force dF_p changes the
    joint accelerations by -H^-1 R dF_p, so adding the joint torques R dF_p cancels it
    exactly (at any state, with any torques and end-point wrench), and R is the only matrix
    that does (the torque-to-acceleration map H^-1 is invertible). pin.aba, not the formula:
    the cancelled change is <= 4e-12 of the uncancelled one (measured, long_reach_6r)."""
    system = get_system(name)
    model, data, f = system.model, system.model.createData(), fm.Formulation.of(system)
    for _ in range(5):
        p, q, pd, qd = random_state(system, rng)
        x, v = system.full_configuration(p, q), system.full_configuration(pd, qd)
        tau = 5 * rng.normal(size=model.nv)
        fext = wrench_to_fext(system, data, x, 3 * rng.normal(size=6))
        dF = 10 * rng.normal(size=system.m)
        R = np.array(f.R(p, q))
        base = _joint_accelerations(system, data, x, v, tau, fext, 0.0, 0.0)
        moved = _joint_accelerations(system, data, x, v, tau, fext, dF, 0.0)
        cancelled = _joint_accelerations(system, data, x, v, tau, fext, dF, R @ dF)
        change = np.abs(moved - base).max()
        assert change > 1e-3
        np.testing.assert_allclose(cancelled, base, rtol=0, atol=4e-11 * change)


def _joint_accelerations(system, data, x, v, tau, fext, extra_p, extra_q):
    """q'' by pin.aba under ``tau`` plus passive forces ``extra_p`` and joint torques
    ``extra_q``."""
    t = np.array(tau, dtype=float)
    t[system.passive_index] += extra_p
    t[system.active_index] += extra_q
    return pin.aba(system.model, data, x, v, t, fext)[system.active_index].copy()


@pytest.mark.parametrize("name", ALL_SYSTEMS)
def test_coupling_map_is_the_passive_response_at_rest(name, rng):
    """(37) by forward dynamics: at rest, with the passive forces balancing gravity, any joint
    torques accelerate the passive coordinates by p'' = -H_p^-1 H_pq q'' (the passive rows of
    (1)); the joint accelerations span R^n, so this fixes the map. pin.aba: agreement to
    <= 1e-14 of p'' (measured)."""
    system = get_system(name)
    model, data, f = system.model, system.model.createData(), fm.Formulation.of(system)
    P, Q = system.passive_index, system.active_index
    zero = np.zeros(model.nv)
    for _ in range(5):
        p, q, _, _ = random_state(system, rng)
        x = system.full_configuration(p, q)
        tau = pin.rnea(model, data, x, zero, zero).copy()  # gravity held
        tau[Q] += 5 * rng.normal(size=system.n)
        a = pin.aba(model, data, x, zero, tau).copy()
        coupling = np.array(f.coupling_map(p, q))
        np.testing.assert_allclose(coupling @ a[Q], a[P], rtol=0,
                                   atol=1e-13 * np.abs(a[P]).max())


@pytest.mark.parametrize("name", ALL_SYSTEMS)
def test_vibration_command_gives_the_coupling_momentum_G_dp(name, rng):
    """(32) as physics: with the base at rest and the joints at the command's rates, the
    momentum conjugate to the passive coordinates (the coupling momentum (20)), measured by
    differences of Pinocchio's kinetic energy, is G dp (H_pq has full row rank here) for a
    non-symmetric G; the null-space part carries none and is the orthogonal projection of xi
    on the momentum's null space (scipy's SVD of the kinetic-energy H_pq), and without xi the
    command is the least-norm rates with that momentum. Measured: <= 2.1e-13 of |H_pq| |q'_c|
    (macro_mini), projections <= 4.2e-12 of |xi| (spatial_7dof)."""
    system = get_system(name)
    P, Q = system.passive_index, system.active_index
    rest = np.zeros(system.m)
    for _ in range(3):
        p, q, _, _ = random_state(system, rng)
        x = system.full_configuration(p, q)
        H_pq = kinetic_mass_matrix(system, x)[np.ix_(P, Q)]
        assert np.linalg.matrix_rank(H_pq) == system.m
        G = rng.normal(size=(system.m, system.m))
        dp, xi = 0.1 * rng.normal(size=system.m), rng.normal(size=system.n)
        command, null = fm.vibration_suppression(H_pq, dp, xi, G)
        least, _ = fm.vibration_suppression(H_pq, dp, 0 * xi, G)
        scale = np.linalg.norm(H_pq, 2)
        momentum = passive_momentum(system, x, system.full_configuration(rest, command))
        np.testing.assert_allclose(momentum, G @ dp, rtol=0,
                                   atol=2e-12 * scale * np.linalg.norm(command))
        momentum = passive_momentum(system, x, system.full_configuration(rest, null))
        np.testing.assert_allclose(momentum, 0.0, atol=2e-12 * scale * np.linalg.norm(xi))
        Z = scipy.linalg.null_space(H_pq)
        np.testing.assert_allclose(null, Z @ (Z.T @ xi), atol=4e-11 * np.linalg.norm(xi))
        np.testing.assert_allclose(Z.T @ least, 0.0, atol=4e-11 * np.linalg.norm(least))


@pytest.mark.parametrize("name", ALL_SYSTEMS)
def test_reaction_null_space_carries_no_passive_momentum(name, rng):
    """(29)-(30): joint rates along the reaction null space (from the CasADi H_pq and the
    SVD) give the base, held at rest, no momentum (differences of Pinocchio's kinetic energy:
    <= 6.3e-15 of |H_pq|, measured); unit rates orthogonal to it give it at least
    sigma_min(H_pq); its dimension is n - m (full row rank; none left when m >= n)."""
    system = get_system(name)
    P, Q = system.passive_index, system.active_index
    rest = np.zeros(system.m)
    for _ in range(3):
        p, q, _, _ = random_state(system, rng)
        x = system.full_configuration(p, q)
        _, H_pq, _ = _blocks(system, p, q)
        rns = fm.reaction_null_space(H_pq)
        assert rns.dimension == max(system.n - system.m, 0)
        scale = np.linalg.norm(H_pq, 2)
        for z in rns.basis.T[:rns.dimension]:
            momentum = passive_momentum(system, x, system.full_configuration(rest, z))
            np.testing.assert_allclose(momentum, 0.0, atol=6e-14 * scale)
        complement = scipy.linalg.orth(np.eye(system.n) - rns.projector)
        sigma_min = np.linalg.svd(kinetic_mass_matrix(system, x)[np.ix_(P, Q)],
                                  compute_uv=False).min()
        for w in complement.T:
            momentum = passive_momentum(system, x, system.full_configuration(rest, w))
            assert np.linalg.norm(momentum) >= (1 - 1e-9) * sigma_min


@pytest.mark.parametrize("name", ["planar_3r", "flexible_2r", "spatial_7dof", "long_reach_6r"])
def test_coupling_force_is_rate_of_coupling_momentum(name, rng):
    """(21) F_m = d/dt L_m with L_m = H_pq q' (20), along a path, by central differences
    extrapolated (Richardson, fourth order): their error is <= 4.5e-13 of |F_m| (measured, h =
    1e-3; the plain central difference at h = 1e-5 has 2e-10)."""
    system = reference_system(name)
    f = fm.Formulation.of(system)
    p0, q0, pd, qd = random_state(system, rng)
    qdd = rng.normal(size=system.n)

    def L_m(t):
        p, q, qd_t = p0 + pd * t, q0 + qd * t + 0.5 * qdd * t**2, qd + qdd * t
        return np.array(f.coupling_momentum(p, q, qd_t)).ravel()

    def central(h):
        return (L_m(h) - L_m(-h)) / (2 * h)

    h = 1e-3
    rate = (4 * central(h / 2) - central(h)) / 3
    F_m = np.array(f.coupling_force(p0, q0, pd, qd, qdd)).ravel()
    np.testing.assert_allclose(F_m, rate, rtol=0, atol=5e-12 * np.abs(F_m).max())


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


def test_product_index_is_a_determinant_and_infinite_at_a_rank_drop(rng):
    """I(A) = det(A A^T)^(-1/2) over the smaller dimension of A (Cauchy-Binet's minors too);
    a numerically rank-deficient A (rank 2 of 3, its third singular value 1e-12 of the largest:
    below the rank tolerance, not zero) is infinite, as for its null space and pseudo-inverse,
    not 1 / that value. (A product of 3x2 and 2x3 factors once gave rounding noise there; a
    newer LAPACK returns an exact 0, so the small value is planted.)"""
    wide = rng.normal(size=(2, 5))
    expected = 1 / np.sqrt(np.linalg.det(wide @ wide.T))
    assert fm.product_index(wide) == pytest.approx(expected, rel=1e-12)
    assert fm.product_index(wide.T) == pytest.approx(expected, rel=1e-12)
    assert fm.product_index(wide) == pytest.approx(1 / minor_volume(wide), rel=1e-12)
    assert fm.product_index(np.zeros((2, 3))) == float("inf")
    U, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    V, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    deficient = U @ np.diag([2.0, 0.8, 2e-12]) @ V.T
    s = np.linalg.svd(deficient, compute_uv=False)
    assert 0 < s[-1] < fm.RANK_RTOL * s[0]  # not an exact zero: 1 / it would give ~3e11
    assert fm.product_index(deficient) == float("inf")
    assert fm.null_space(deficient).dimension == 1
    batch = fm.product_index_batch(np.stack([deficient, rng.normal(size=(3, 3))]))
    assert batch[0] == float("inf") and np.isfinite(batch[1])
    assert np.isfinite(fm.inverse_product(s[:2]))
    assert fm.inverse_product(np.array([1.0, fm.RANK_RTOL])) == float("inf")  # at the tolerance
    assert fm.inverse_product(np.array([1.0, 2 * fm.RANK_RTOL])) == pytest.approx(
        0.5 / fm.RANK_RTOL)


def _crba_blocks(system, p, q):
    M = pin.crba(system.model, system.model.createData(), system.full_configuration(p, q))
    M = np.triu(M) + np.triu(M, 1).T
    P, Q = system.passive_index, system.active_index
    return M[np.ix_(P, P)], M[np.ix_(P, Q)]


@pytest.mark.parametrize("name", ALL_SYSTEMS)
def test_coupling_index_against_minors_and_the_papers_determinant(name, rng):
    """(38) against constructions that share nothing with the code's SVD of H_p^-1 H_pq:
    Cauchy-Binet, prod sv(H_p^-1 H_pq) = sqrt(sum of the squared m x m minors of H_pq) / det H_p
    (m <= n; crba, no inverse, no SVD), to 1e-12 (measured <= 6e-14); and for m = n the paper's
    literal 1 / |H_p^-1 H_pq H_pq^T H_p^-T|^(1/2), |.| the determinant, to 1e-6 (measured
    3.2e-7 on long_reach_6r, where that product has a condition number up to 7e12; <= 6e-12
    elsewhere)."""
    system = get_system(name)
    assert system.m <= system.n
    for _ in range(3):
        p, q, _, _ = random_state(system, rng)
        H_p, H_pq = _crba_blocks(system, p, q)
        index = fm.coupling_index(*_blocks(system, p, q)[:2])
        assert index == pytest.approx(np.linalg.det(H_p) / minor_volume(H_pq), rel=1e-12)
        if system.m == system.n:
            C = np.linalg.solve(H_p, H_pq)
            assert index == pytest.approx(np.linalg.det(C @ C.T) ** -0.5, rel=1e-6)


@pytest.mark.parametrize("name", ALL_SYSTEMS)
def test_compensability_index_against_minors_and_the_papers_determinant(name, rng):
    """(36) with A = J_m^+ J_e, J_m^+ from the normal equations J_m^T (J_m J_m^T)^-1 (J_m has
    full row rank here), not the SVD: 1 / prod sv(A) = 1 / Cauchy-Binet's minors of A, to
    2e-10 (measured <= 1.4e-11 over 30 states, free_joint_3r); for m = n the paper's literal
    1 / |A A^T|^(1/2), the determinant, to 2e-10 (measured <= 1.7e-11, long_reach_6r); and
    where A is rank deficient (planar_3r: two rows, three passive coordinates, so rank <= 2 of
    3; the code's index used to be ~8e15 there), infinite, with minors <= RANK_RTOL |A|^k."""
    system = get_system(name)
    rows = system.component_rows
    for _ in range(3):
        p, q, _, _ = random_state(system, rng)
        J_p, J_q = (np.array(j) for j in EquationsOfMotion.of(system).jacobians(p, q))
        J_m, J_e = J_q[rows], J_p[rows]
        A = J_m.T @ np.linalg.solve(J_m @ J_m.T, J_e)
        index = fm.compensability(J_q, J_p, rows).index
        volume, k = minor_volume(A), min(A.shape)
        if name == "planar_3r":
            assert index == float("inf")
            assert volume <= fm.RANK_RTOL * np.linalg.norm(A) ** k
            continue
        assert index == pytest.approx(1 / volume, rel=2e-10)
        if system.m == system.n:
            assert index == pytest.approx(np.linalg.det(A @ A.T) ** -0.5, rel=2e-10)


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
