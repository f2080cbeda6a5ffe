"""Coupling maps against an independent numpy computation on numeric Pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from support import PROBLEMS, reference_system, system_from_model

from planner.cli import main
from planner.theory.maps import coupling_maps


def _reference(system, p, q):
    """(38), (36), (35), null-space dimension, min sv of (14) from crba and frame Jacobians."""
    model, data = system.model, system.model.createData()
    x = system.full_configuration(p, q)
    M = pin.crba(model, data, x)
    P, Q = system.passive_index, system.active_index
    H_p, H_pq = M[np.ix_(P, P)], M[np.ix_(P, Q)]
    J = pin.computeFrameJacobian(model, data, x, system.frame_id, pin.LOCAL_WORLD_ALIGNED)
    rows = system.component_rows
    J_p, J_q = J[rows][:, P], J[rows][:, Q]
    C = np.linalg.inv(H_p) @ H_pq
    coupling = 1 / np.prod(np.linalg.svd(C, compute_uv=False))
    A = np.linalg.pinv(J_q) @ J_p
    product = np.prod(np.linalg.svd(A, compute_uv=False))
    compensability = np.inf if product == 0 else 1 / product
    residual = np.linalg.norm(J_p - J_q @ A) / np.linalg.norm(J_p)
    s = np.linalg.svd(H_pq, compute_uv=False)
    dimension = system.n - int(np.sum(s > 1e-9 * s.max()))
    J_hat = J_q - J_p @ C
    return coupling, compensability, residual, dimension, np.linalg.svd(
        J_hat, compute_uv=False).min()


@pytest.mark.parametrize("name, joints", [("flexible_2r", ("joint1", "joint2")),
                                          ("spatial_7dof", ("panda_joint2", "panda_joint4")),
                                          ("flexible_arm_2link", ("joint1", "joint2"))])
def test_maps_agree_with_numeric_pinocchio(name, joints, rng):
    system = reference_system(name)
    q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]) if name == "spatial_7dof" else \
        np.zeros(system.n)
    maps = coupling_maps(system, q0, np.zeros(system.m), joints, grid=12)
    i, j = (system.active.index(k) for k in joints)
    for _ in range(6):
        a, b = rng.integers(0, 12, size=2)
        q = q0.copy()
        q[i], q[j] = maps.axes[0][a], maps.axes[1][b]
        coupling, comp, residual, dimension, smin = _reference(system, np.zeros(system.m), q)
        assert maps.coupling_index[a, b] == pytest.approx(coupling, rel=1e-8)
        if np.isfinite(comp):
            assert maps.compensability_index[a, b] == pytest.approx(comp, rel=1e-6)
        assert maps.range_residual[a, b] == pytest.approx(residual, rel=1e-6, abs=1e-10)
        assert maps.null_space_dimension[a, b] == dimension
        assert maps.jacobian_min_singular_value[a, b] == pytest.approx(smin, rel=1e-8, abs=1e-12)


def test_range_condition_fails_where_expected():
    """The 2R arm on a 1-DOF base, grid of 45 degrees. Holding x, y of the tip: (35) holds
    except at the straight arm (J_m singular), where a base rotation moves the tip out of J_m's
    range unless the arm points along the base-to-shoulder line. Holding x, y, yaw: it fails
    except on that line."""
    planar = reference_system("flexible_2r")
    maps = coupling_maps(planar, np.zeros(2), np.zeros(1), ("joint1", "joint2"), grid=9)
    straight, aligned = 4, 4  # q2 = 0; q1 = 0 (the grid's ends are the limits, not +-pi)
    assert np.all(maps.null_space_dimension == 1)
    assert maps.range_condition[:, [c for c in range(1, 8) if c != straight]].all()
    for row in range(1, 8):
        assert maps.range_condition[row, straight] == (row == aligned)
    with_yaw = system_from_model({"urdf": "../../models/flexible_base_2r.urdf",
                                  "base": {"type": "flexible", "dofs": ["yaw"],
                                           "stiffness": 200.0},
                                  "end_effector": {"frame": "tip",
                                                   "components": ["x", "y", "yaw"]}})
    maps = coupling_maps(with_yaw, np.zeros(2), np.zeros(1), ("joint1", "joint2"), grid=9)
    for row in range(1, 8):
        assert maps.range_condition[row].all() == (row == aligned)
        assert maps.range_condition[row].any() == (row == aligned)


def test_map_command(tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["map", str(PROBLEMS / "flexible_base/flexible_2r.yaml"), "--joints", "joint1",
                 "joint2", "--grid", "15", "--out", str(out)]) == 0
    data = np.load(out / "maps.npz")
    assert data["coupling_index"].shape == (15, 15)
    assert set(data.files) >= {"compensability_index", "range_condition",
                               "null_space_dimension", "jacobian_min_singular_value"}
    for name in ("coupling_index", "compensability_index", "null_space_dimension",
                 "jacobian_min_singular_value"):
        assert (out / f"map_{name}.png").stat().st_size > 1000
    assert main(["map", str(PROBLEMS / "flexible_base/flexible_2r.yaml"), "--joints", "joint1",
                 "elbow"]) == 2
    assert "elbow" in capsys.readouterr().err
