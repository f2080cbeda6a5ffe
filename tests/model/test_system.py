"""The partitioned system: coordinate order, virtual base joints, continuous joints, payload."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from support import MODELS, reference_system, system_from_model

from planner.model.symbolic import EquationsOfMotion
from planner.model.urdf import load_urdf


def test_coordinate_order_is_the_contract():
    assert reference_system("planar_3r").passive == ["base_x", "base_y", "base_yaw"]
    assert reference_system("spatial_7dof").passive == [
        "base_x", "base_y", "base_z", "base_yaw", "base_pitch", "base_roll"]
    assert reference_system("flexible_2r").passive == ["base_yaw"]
    arm = reference_system("flexible_arm_2link")
    assert arm.passive == ["link1_flex", "link2_flex"]
    assert arm.active == ["joint1", "joint2"]
    assert reference_system("free_joint_3r").passive == ["joint2"]
    # explicit dofs are put in coordinate order whatever order the case lists them in
    s = system_from_model({"urdf": "../../models/planar_3r_satellite.urdf",
                           "base": {"type": "free", "dofs": ["roll", "x", "yaw"]}})
    assert s.passive == ["base_x", "base_yaw", "base_roll"]


def test_base_pose_is_translation_then_zyx_euler():
    """base pose = (x, y, z) and R = Rz(yaw) Ry(pitch) Rx(roll)."""
    s = reference_system("spatial_7dof")
    model, data = s.model, s.model.createData()
    p = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6])
    x = s.full_configuration(p, np.zeros(7))
    pin.forwardKinematics(model, data, x)
    base = data.oMi[s.base_joint_id]
    yaw, pitch, roll = p[3:]
    R = pin.utils.rotate("z", yaw) @ pin.utils.rotate("y", pitch) @ pin.utils.rotate("x", roll)
    np.testing.assert_allclose(base.rotation, R, atol=1e-14)
    np.testing.assert_allclose(base.translation, p[:3], atol=1e-14)
    np.testing.assert_allclose(pin.rpy.matrixToRpy(base.rotation), [roll, pitch, yaw], atol=1e-12)


def test_virtual_base_carries_the_root_body_and_total_mass():
    urdf = load_urdf(MODELS / "spatial_7dof_satellite.urdf", file="x")
    s = reference_system("spatial_7dof")
    total_urdf = urdf.inertias[0].mass + pin.computeTotalMass(urdf)
    assert pin.computeTotalMass(s.model) == pytest.approx(total_urdf, rel=1e-14)
    assert s.model.inertias[s.base_joint_id].mass == pytest.approx(urdf.inertias[0].mass)
    assert s.root_link == "satellite"
    fixed = reference_system("free_joint_3r")
    assert fixed.base_joint_id == 0 and fixed.base_dofs == []


def test_continuous_joint_is_one_unbounded_angle():
    s = reference_system("long_reach_6r")
    assert s.model.nq == s.model.nv == 12
    j = s.model.getJointId("wrist_3_joint")
    assert s.model.joints[j].nq == 1
    limits = s.active_limits()
    assert np.isinf(limits["lower"][-1]) and np.isinf(limits["upper"][-1])
    assert limits["effort"][-1] == pytest.approx(28.0)
    # at angle t the planner's model is the URDF model at (cos t, sin t)
    urdf = load_urdf(MODELS / "long_reach_6r.urdf", file="x")
    q = np.array([0.3, -1.0, 1.2, -0.4, 0.7, 2.5])
    ours_data, urdf_data = s.model.createData(), urdf.createData()
    pin.framesForwardKinematics(s.model, ours_data, s.full_configuration(np.zeros(6), q))
    pin.framesForwardKinematics(urdf, urdf_data, np.concatenate([q[:5], [np.cos(2.5),
                                                                         np.sin(2.5)]]))
    ours = ours_data.oMf[s.model.getFrameId("tool0")]
    np.testing.assert_allclose(ours.homogeneous, urdf_data.oMf[urdf.getFrameId("tool0")]
                               .homogeneous, atol=1e-12)


def test_passive_stiffness_and_damping_blocks():
    s = reference_system("long_reach_6r")
    np.testing.assert_array_equal(np.diag(s.stiffness), [6e3, 6e3, 8e3, 600, 600, 400])
    arm = reference_system("flexible_arm_2link")
    np.testing.assert_array_equal(np.diag(arm.stiffness), [40.0, 15.0])
    np.testing.assert_array_equal(np.diag(arm.damping), [0.1, 0.02])
    p, pd = np.array([0.01, -0.02]), np.array([1.0, 0.0])
    np.testing.assert_allclose(arm.passive_forces(p, pd), [-0.4 - 0.1, 0.3])
    np.testing.assert_allclose(np.array(EquationsOfMotion.of(arm).passive_force(p, pd)).ravel(),
                               arm.passive_forces(p, pd))


def test_payload_is_fixed_to_the_end_effector():
    plain = reference_system("flexible_2r")
    loaded = system_from_model({"urdf": "../../models/flexible_base_2r.urdf",
                                "base": {"type": "flexible", "dofs": ["yaw"], "stiffness": 200.0},
                                "end_effector": "tip", "payload": {"mass": 1.5,
                                                                   "com": [0.1, 0.0, 0.0]}})
    assert pin.computeTotalMass(loaded.model) == pytest.approx(
        pin.computeTotalMass(plain.model) + 1.5)
    # a point mass 0.1 m beyond the tip (x = 1.3 m, arm straight): base inertia grows by m r^2
    H_plain = float(EquationsOfMotion.of(plain).mass_matrix([0.0], [0.0, 0.0])[0])
    H_loaded = float(EquationsOfMotion.of(loaded).mass_matrix([0.0], [0.0, 0.0])[0])
    assert H_loaded - H_plain == pytest.approx(1.5 * 1.3**2, rel=1e-12)


def test_default_end_effector_is_the_last_link():
    s = system_from_model({"urdf": "../../models/free_joint_3r.urdf"})
    assert s.frame == "tip"
    assert s.components == ["x", "y", "z", "roll", "pitch", "yaw"]


def _momentum_along_a_motion(system, seconds: float = 0.4, steps: int = 3200) -> np.ndarray:
    """h = [linear; angular about the COM] (world) along a forward simulation (pin.aba, RK4)
    from a moving start, joints driven by smooth torques, no forces on the base coordinates."""
    model, data = system.model, system.model.createData()
    nv, Q = model.nv, system.active_index
    amplitudes = np.linspace(1.0, 2.0, len(Q))

    def acceleration(t, x, v):
        tau = np.zeros(nv)
        tau[Q] = amplitudes * np.sin(3.0 * t + np.arange(len(Q)))
        return pin.aba(model, data, x, v, tau)

    x, v, dt, out = np.zeros(nv), np.linspace(0.2, 0.5, nv), seconds / steps, []
    for k in range(steps + 1):
        pin.computeCentroidalMomentum(model, data, x, v)
        out.append(data.hg.vector.copy())
        t = k * dt
        k1x, k1v = v, acceleration(t, x, v)
        k2x, k2v = v + dt / 2 * k1v, acceleration(t + dt / 2, x + dt / 2 * k1x, v + dt / 2 * k1v)
        k3x, k3v = v + dt / 2 * k2v, acceleration(t + dt / 2, x + dt / 2 * k2x, v + dt / 2 * k2v)
        k4x, k4v = v + dt * k3v, acceleration(t + dt, x + dt * k3x, v + dt * k3v)
        x = x + dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        v = v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return np.array(out)


@pytest.mark.parametrize("model, expected", [
    ({"urdf": "../../models/planar_3r_satellite.urdf",
      "base": {"type": "free", "dofs": "planar"}}, [(0, 0), (1, 1), (2, 5)]),
    ({"urdf": "../../models/planar_3r_satellite.urdf",
      "base": {"type": "free", "dofs": "planar"}, "gravity": [-9.81, 0.0, 0.0]},
     [(1, 1), (2, 5)]),  # falling along x: P_x is not kept
    ({"urdf": "../../models/spatial_7dof_satellite.urdf",
      "base": {"type": "free", "dofs": "spatial"}, "gravity": [0.0, 0.0, -9.81]},
     [(0, 0), (1, 1), (3, 5), (4, 4), (5, 3)]),
    ({"urdf": "../../models/planar_3r_satellite.urdf",
      "base": {"type": "free", "dofs": ["yaw"]}}, []),  # pinned: about the pin, not the COM
])
def test_conserved_momentum_is_conserved(model, expected):
    """The components a free base keeps (the collocation's momentum rows) stay constant along a
    forward simulation; the others are not claimed."""
    system = system_from_model(model)
    assert system.conserved_momentum() == expected
    h = _momentum_along_a_motion(system)
    scale = np.abs(h).max()
    kept = [component for _, component in expected]
    assert scale > 0.1
    np.testing.assert_allclose(h[:, kept], h[:1, kept].repeat(len(h), 0), atol=1e-9 * scale)
    dropped = [c for c in range(6) if c not in kept and np.abs(h[:, c]).max() > 1e-9 * scale]
    if model.get("gravity", [0.0])[0] != 0.0:
        assert 0 in dropped  # the fall shows in P_x


def _locked_arm_modes(system, q, p):
    """Frequencies [Hz] and damping ratios of the passive coordinates with the arm locked at
    q, linearized about the equilibrium p: H_p dp'' + D dp' + (K + dg_p/dp) dp = 0, gravity's
    stiffness dg_p/dp by central differences of pin.rnea (error ~1e-9 relative)."""
    model, data = system.model, system.model.createData()
    P, zero = system.passive_index, np.zeros(system.model.nv)

    def gravity(p_):
        return pin.rnea(model, data, system.full_configuration(p_, q), zero, zero)[P].copy()

    dg = np.column_stack([(gravity(p + 1e-6 * e) - gravity(p - 1e-6 * e)) / 2e-6
                          for e in np.eye(system.m)])
    M = pin.crba(model, data, system.full_configuration(p, q))
    H_p = (np.triu(M) + np.triu(M, 1).T)[np.ix_(P, P)]
    K = system.stiffness + 0.5 * (dg + dg.T)
    A = np.block([[np.zeros((system.m, system.m)), np.eye(system.m)],
                  [-np.linalg.solve(H_p, K), -np.linalg.solve(H_p, system.damping)]])
    poles = np.linalg.eigvals(A)
    poles = poles[poles.imag > 0]
    return np.sort(np.abs(poles) / (2 * np.pi)), np.sort(-poles.real / np.abs(poles))


def test_long_reach_case_states_its_boom_modes():
    """The numbers in long_reach_6r.yaml's comment are the boom's modes, computed from K, D,
    gravity and H_p at the (sagged) start and at the goal."""
    import re

    from support import PROBLEMS

    from planner.case import load_case
    from planner.model.numeric import static_equilibrium
    from planner.ocp.problem import build_problem

    path = PROBLEMS / "flexible_base/long_reach_6r.yaml"
    text = " ".join(path.read_text().replace("#", " ").split())
    stated = [float(x) for x in re.search(
        r"between ([\d.]+) and ([\d.]+) Hz at the start and between ([\d.]+) and ([\d.]+) Hz "
        r"at the goal, damped ([\d.]+) to ([\d.]+)% of critical", text).groups()]
    s = reference_system("long_reach_6r")
    problem = build_problem(load_case(path), s)
    start, ratios = _locked_arm_modes(s, problem.q_start, problem.p_start)
    goal, _ = _locked_arm_modes(s, problem.q_goal, static_equilibrium(s, problem.q_goal))
    computed = [start[0], start[-1], goal[0], goal[-1], 100 * ratios[0], 100 * ratios[-1]]
    np.testing.assert_allclose(computed, stated, atol=0.005 + 1e-9)


def test_per_system_objects_go_with_their_system():
    """A layer's per-system objects are built once and released with the system (a weak-keyed
    cache whose values hold the system kept every system of a long process alive)."""
    import gc
    import weakref

    from planner.ocp.points import PointFunctions
    from planner.theory.formulation import Formulation

    system = system_from_model({"urdf": "../../models/planar_3r_satellite.urdf",
                                "base": {"type": "free", "dofs": "planar"}}, name="released")
    eq, points = EquationsOfMotion.of(system), PointFunctions.of(system)
    assert EquationsOfMotion.of(system) is eq and PointFunctions.of(system) is points
    assert Formulation.of(system).eq is eq
    gone = weakref.ref(system)
    del system, eq, points
    gc.collect()
    assert gone() is None
