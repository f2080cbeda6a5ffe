"""Coupling maps against independent constructions on numeric Pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from support import PROBLEMS, minor_volume, reference_system, system_from_model

from planner.cli import main
from planner.theory.formulation import RANK_RTOL
from planner.theory.maps import coupling_maps


def _least_squares(A, B):
    """The least-norm least-squares X of A X = B by complete orthogonal factorization (QR with
    column pivoting, LAPACK gelsy; no SVD), rank cut at RANK_RTOL; and that rank."""
    X, _, rank, _ = scipy.linalg.lstsq(A, B, cond=RANK_RTOL, lapack_driver="gelsy")
    return X, rank


def _index(volume, A):
    """1 / volume, or inf where A is rank deficient by its QR rank (gelsy's condition estimate
    against RANK_RTOL, not the SVD)."""
    rank = _least_squares(A, np.zeros(A.shape[0]))[1]
    return np.inf if rank < min(A.shape) else 1 / volume


def _reference(system, p, q):
    """(38), (36), (35), the null-space dimension and the least singular value of (14), by
    constructions that share nothing with the code's batched SVDs and pseudo-inverses:
    (38) = det H_p / sqrt(sum of the squared m x m minors of H_pq) (Cauchy-Binet, crba);
    (36) = 1 / Cauchy-Binet's minors of X = J_m^+ J_e, X by QR least squares, and (35)'s
    residual |J_e - J_m X| / |J_e|; the dimension n - the QR rank of H_pq; (14) from M^-1
    (pin.computeMinverse): J^ = J M^-1[:, Q] (M^-1[Q, Q])^-1."""
    model, data = system.model, system.model.createData()
    x = system.full_configuration(p, q)
    M = pin.crba(model, data, x)
    M = np.triu(M) + np.triu(M, 1).T
    P, Q = system.passive_index, system.active_index
    H_p, H_pq = M[np.ix_(P, P)], M[np.ix_(P, Q)]
    coupling = _index(minor_volume(H_pq) / np.linalg.det(H_p), np.linalg.solve(H_p, H_pq))
    J = pin.computeFrameJacobian(model, data, x, system.frame_id, pin.LOCAL_WORLD_ALIGNED)
    J = J[system.component_rows]
    J_p, J_q = J[:, P], J[:, Q]
    X, _ = _least_squares(J_q, J_p)
    compensability = _index(minor_volume(X), X)
    residual = np.linalg.norm(J_p - J_q @ X) / np.linalg.norm(J_p)
    dimension = system.n - _least_squares(H_pq, np.zeros(system.m))[1]
    Minv = pin.computeMinverse(model, data, x)
    Minv = np.triu(Minv) + np.triu(Minv, 1).T
    J_hat = J @ Minv[:, Q] @ np.linalg.inv(Minv[np.ix_(Q, Q)])
    return coupling, compensability, residual, dimension, np.linalg.svd(
        J_hat, compute_uv=False).min()


def _same_index(got, expected, rel):
    """Both infinite, or equal to ``rel``."""
    if np.isinf(expected) or np.isinf(got):
        return np.isinf(expected) and np.isinf(got)
    return got == pytest.approx(expected, rel=rel)


@pytest.mark.parametrize("name, joints", [("flexible_2r", ("joint1", "joint2")),
                                          ("spatial_7dof", ("panda_joint2", "panda_joint4")),
                                          ("flexible_arm_2link", ("joint1", "joint2")),
                                          ("planar_3r", ("joint2", "joint3"))])
def test_maps_agree_with_independent_constructions(name, joints, rng):
    """Every index compared, infinite ones included (planar_3r's (36) is infinite everywhere:
    J_m^+ J_e is 3 x 3 from two rows; its (38) at the straight arm). Measured over every cell
    of these grids: (38) <= 1.0e-10 relative (planar_3r's near-straight cells, index ~1e9;
    <= 5e-14 elsewhere), (36) <= 2.5e-11, (35)'s residual <= 2.5e-11 absolute (it holds on
    every cell here: residuals are rounding), (14)'s least singular value <= 4.5e-10."""
    system = reference_system(name)
    q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]) if name == "spatial_7dof" else \
        np.zeros(system.n)
    grid = 9 if name == "planar_3r" else 12
    maps = coupling_maps(system, q0, np.zeros(system.m), joints, grid=grid)
    i, j = (system.active.index(k) for k in joints)
    cells = [tuple(rng.integers(0, grid, size=2)) for _ in range(6)]
    cells += [(grid // 2, grid // 2)] if name == "planar_3r" else []  # the straight arm
    for a, b in cells:
        q = q0.copy()
        q[i], q[j] = maps.axes[0][a], maps.axes[1][b]
        coupling, comp, residual, dimension, smin = _reference(system, np.zeros(system.m), q)
        assert _same_index(maps.coupling_index[a, b], coupling, rel=1e-9)
        assert _same_index(maps.compensability_index[a, b], comp, rel=1e-9)
        assert maps.range_residual[a, b] == pytest.approx(residual, rel=1e-8, abs=1e-10)
        assert maps.null_space_dimension[a, b] == dimension
        assert maps.jacobian_min_singular_value[a, b] == pytest.approx(smin, rel=1e-8, abs=1e-12)
    if name == "planar_3r":
        assert np.isinf(maps.compensability_index).all()
        assert maps.coupling_index[grid // 2, grid // 2] == np.inf
        assert np.isfinite(maps.coupling_index[1:-1, 1:-1]).sum() == (grid - 2) ** 2 - 1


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
