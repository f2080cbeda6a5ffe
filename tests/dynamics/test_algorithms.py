"""The CasADi spatial-algebra port against Pinocchio's numeric algorithms, on random states."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from support import ALL_SYSTEMS, DATA, get_system, random_state

from planner.dynamics.algorithms import SymbolicModel
from planner.errors import ModelError
from planner.model.symbolic import EquationsOfMotion

TOL = 1e-9


def _full_M(model, data, x):
    M = pin.crba(model, data, x)
    return np.triu(M) + np.triu(M, 1).T


@pytest.mark.parametrize("name", ALL_SYSTEMS)
def test_partitioned_blocks_match_pinocchio(name, rng):
    system = get_system(name)
    model, data, eq = system.model, system.model.createData(), EquationsOfMotion.of(system)
    P, Q = system.passive_index, system.active_index
    for _ in range(5):
        p, q, pd, qd = random_state(system, rng)
        pdd, qdd = rng.normal(size=system.m), rng.normal(size=system.n)
        x, v = system.full_configuration(p, q), system.full_configuration(pd, qd)
        a = system.full_configuration(pdd, qdd)

        M = _full_M(model, data, x)
        H_p, H_pq, H_q = (np.array(h) for h in eq.mass_matrix(p, q))
        np.testing.assert_allclose(H_p, M[np.ix_(P, P)], atol=TOL, rtol=0)
        np.testing.assert_allclose(H_pq, M[np.ix_(P, Q)], atol=TOL, rtol=0)
        np.testing.assert_allclose(H_q, M[np.ix_(Q, Q)], atol=TOL, rtol=0)

        c = pin.rnea(model, data, x, v, np.zeros(model.nv))  # Coriolis + gravity
        c_p, c_q = (np.array(h).ravel() for h in eq.bias(p, q, pd, qd))
        np.testing.assert_allclose(c_p, c[P], atol=TOL, rtol=0)
        np.testing.assert_allclose(c_q, c[Q], atol=TOL, rtol=0)

        tau = pin.rnea(model, data, x, v, a)
        tau_p, tau_q = (np.array(h).ravel() for h in eq.inverse_dynamics(p, q, pd, qd, pdd, qdd))
        np.testing.assert_allclose(tau_p, tau[P], atol=TOL, rtol=0)
        np.testing.assert_allclose(tau_q, tau[Q], atol=TOL, rtol=0)

        # forward dynamics: solving (1) with our blocks reproduces pin.aba
        H = np.block([[H_p, H_pq], [H_pq.T, H_q]])
        tau_rand = rng.normal(size=model.nv)
        acc = pin.aba(model, data, x, v, tau_rand)
        ours = np.linalg.solve(H, np.concatenate([tau_rand[P], tau_rand[Q]])
                               - np.concatenate([c_p, c_q]))
        np.testing.assert_allclose(ours, np.concatenate([acc[P], acc[Q]]), atol=1e-8, rtol=1e-9)


@pytest.mark.parametrize("name", ALL_SYSTEMS)
def test_frame_kinematics_and_momentum_match_pinocchio(name, rng):
    system = get_system(name)
    model, data, eq = system.model, system.model.createData(), EquationsOfMotion.of(system)
    P, Q = system.passive_index, system.active_index
    for _ in range(5):
        p, q, pd, qd = random_state(system, rng)
        x, v = system.full_configuration(p, q), system.full_configuration(pd, qd)

        J = pin.computeFrameJacobian(model, data, x, system.frame_id, pin.LOCAL_WORLD_ALIGNED)
        J_p, J_q = (np.array(j) for j in eq.jacobians(p, q))
        np.testing.assert_allclose(J_p, J[:, P], atol=TOL, rtol=0)
        np.testing.assert_allclose(J_q, J[:, Q], atol=TOL, rtol=0)

        pin.framesForwardKinematics(model, data, x)
        oMf = data.oMf[system.frame_id]
        position, rotation = eq.end_effector(p, q)
        np.testing.assert_allclose(np.array(position).ravel(), oMf.translation, atol=TOL)
        np.testing.assert_allclose(np.array(rotation), oMf.rotation, atol=TOL)

        hg = pin.computeCentroidalMomentum(model, data, x, v)
        h, com = eq.momentum(p, q, pd, qd)
        np.testing.assert_allclose(np.array(h).ravel(), hg.vector, atol=TOL, rtol=0)
        np.testing.assert_allclose(np.array(com).ravel(), pin.centerOfMass(model, data, x),
                                   atol=TOL)

        T = float(eq.kinetic_energy(p, q, pd, qd))
        assert pytest.approx(pin.computeKineticEnergy(model, data, x, v), abs=TOL) == T


@pytest.mark.parametrize("name", ALL_SYSTEMS)
def test_base_wrench_is_newton_euler_of_the_base_body(name, rng):
    """The wrench the arm exerts on the root body closes the root body's Newton-Euler equation."""
    system = get_system(name)
    model, data, eq = system.model, system.model.createData(), EquationsOfMotion.of(system)
    b = system.base_joint_id
    for _ in range(3):
        p, q, pd, qd = random_state(system, rng)
        pdd, qdd = rng.normal(size=system.m), rng.normal(size=system.n)
        x, v = system.full_configuration(p, q), system.full_configuration(pd, qd)
        a = system.full_configuration(pdd, qdd)
        pin.rnea(model, data, x, v, a)
        if b == 0:  # welded to the world: the wrench is what the ground feels from the arm
            expected = -sum((data.liMi[c].act(data.f[c]) for c in range(1, model.njoints)
                             if model.parents[c] == 0), pin.Force.Zero()).vector
        else:
            body = model.inertias[b]
            net = body * data.a_gf[b] + data.v[b].cross(body * data.v[b])
            expected = (net - data.f[b]).vector  # net force = joint force + wrench from the arm
        wrench = np.array(eq.base_wrench(p, q, pd, qd, pdd, qdd)).ravel()
        np.testing.assert_allclose(wrench, expected, atol=TOL, rtol=0)


def test_unaligned_prismatic_and_continuous_joints(rng):
    """Negative and oblique axes, a prismatic joint and a continuous joint (as one angle)."""
    from planner.model.urdf import assemble_model, load_urdf

    urdf = load_urdf(DATA / "odd_joints.urdf", file="odd_joints.urdf")
    model, _ = assemble_model(urdf, ["x", "yaw", "roll"], [0.5, -1.0, -9.81])
    assert model.nq == model.nv == 6
    symbolic = SymbolicModel(model)
    q, v, a = (ca.SX.sym(n, model.nv) for n in "qva")
    tau, _ = symbolic.rnea(q, v, a)
    f = ca.Function("f", [q, v, a], [tau, symbolic.crba(q)])
    data = model.createData()
    for _ in range(5):
        x, vn, an = rng.uniform(-2, 2, 6), rng.normal(size=6), rng.normal(size=6)
        tau_n, M = f(x, vn, an)
        np.testing.assert_allclose(np.array(tau_n).ravel(), pin.rnea(model, data, x, vn, an),
                                   atol=TOL)
        np.testing.assert_allclose(np.array(M), _full_M(model, data, x), atol=TOL)
        # the continuous joint at angle t is the original model at (cos t, sin t)
        urdf_q = np.concatenate([x[3:5], [np.cos(x[5]), np.sin(x[5])]])
        full_data, urdf_data = model.createData(), urdf.createData()
        pin.framesForwardKinematics(model, full_data, np.concatenate([[0, 0, 0], x[3:]]))
        pin.framesForwardKinematics(urdf, urdf_data, urdf_q)
        tip = urdf.getFrameId("l3")
        np.testing.assert_allclose(full_data.oMf[model.getFrameId("l3")].homogeneous,
                                   urdf_data.oMf[tip].homogeneous, atol=TOL)


def test_unsupported_joint_is_refused():
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(ModelError, match="ball"):
        SymbolicModel(model)
    helical = pin.Model()
    helical.addJoint(0, pin.JointModelHX(0.1), pin.SE3.Identity(), "screw")
    with pytest.raises(ModelError, match="screw"):
        SymbolicModel(helical)
