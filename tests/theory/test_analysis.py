"""``planner analyze``: the report's content against independent numeric computations."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
from support import reference_system

from planner.jsonio import dumps
from planner.theory.analysis import Analysis, State, render_text

KEYS = {"active_joints", "passive_coordinates", "H_p", "H_pq", "H_q", "c_p", "c_q", "J_p", "J_q",
        "end_effector_pose", "generalized_inertia", "generalized_jacobian", "R",
        "coupling_momentum", "reaction_force", "reaction_null_space",
        "attitude_reaction_null_space", "compensability", "coupling_map", "coupling_index"}


def _analysis(name, q=None, qd=None, qdd=None, p=None):
    s = reference_system(name)
    zeros_n, zeros_m = np.zeros(s.n), np.zeros(s.m)
    state = State(p=zeros_m if p is None else p, q=zeros_n if q is None else q, pd=zeros_m,
                  qd=zeros_n if qd is None else qd, qdd=qdd)
    return s, Analysis(s, state)


def test_json_report_has_the_contract_keys():
    s, a = _analysis("spatial_7dof", q=[0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    report = json.loads(dumps(a.as_dict()))
    assert set(report) >= KEYS
    assert report["active_joints"] == s.active and report["passive_coordinates"] == s.passive
    assert np.array(report["H_pq"]).shape == (6, 7)
    assert np.array(report["J_p"]).shape == (6, 6)
    rns = report["reaction_null_space"]
    assert rns["dimension"] == 1 and np.array(rns["basis"]).shape == (7, 1)
    assert np.array(rns["projector"]).shape == (7, 7)
    att = report["attitude_reaction_null_space"]
    assert att["dimension"] == 4 and np.array(att["basis"]).shape == (7, 4)
    assert set(report["compensability"]) >= {"index", "range_condition"}
    assert set(report["compensability"]["range_condition"]) == {"holds", "residual"}
    assert set(report["end_effector_pose"]) >= {"position", "rotation", "quaternion_wxyz"}


def test_empty_null_space_and_undefined_attitude_space():
    _, a = _analysis("long_reach_6r", q=[0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
    report = json.loads(dumps(a.as_dict()))
    assert report["reaction_null_space"]["dimension"] == 0
    assert report["reaction_null_space"]["basis"] == []
    assert report["attitude_reaction_null_space"] is None


def test_non_finite_numbers_become_null():
    assert json.loads(dumps({"x": float("inf"), "y": np.array([np.nan, 1.0])})) == {
        "x": None, "y": [None, 1.0]}


def test_reaction_null_space_basis_and_projector_agree_with_numpy_svd():
    s, a = _analysis("flexible_2r", q=[0.4, -0.9])
    data = s.model.createData()
    M = pin.crba(s.model, data, s.full_configuration([0.0], [0.4, -0.9]))
    H_pq = np.triu(M)[0, 1:]  # the single passive row
    null = np.array([-H_pq[1], H_pq[0]]) / np.linalg.norm(H_pq)
    basis = a.reaction_null_space.basis[:, 0]
    assert abs(abs(basis @ null) - 1.0) < 1e-12
    np.testing.assert_allclose(a.reaction_null_space.projector, np.outer(null, null), atol=1e-12)


def test_reaction_force_is_the_wrench_from_the_arm_with_consistent_passive_acceleration():
    s, a = _analysis("planar_3r", q=[0.3, 0.5, -0.4], qd=[0.2, -0.1, 0.3], qdd=[1.0, -2.0, 0.5])
    # the base is free: its acceleration follows from the passive rows; the wrench on it then
    # equals its own inertia times its acceleration (nothing else acts on it)
    model, data = s.model, s.model.createData()
    x = s.full_configuration(a.state.p, a.state.q)
    v = s.full_configuration(a.state.pd, a.state.qd)
    acc = s.full_configuration(a.pdd, a.state.qdd)
    tau = pin.rnea(model, data, x, v, acc)
    np.testing.assert_allclose(tau[s.passive_index], 0.0, atol=1e-10)
    b = s.base_joint_id
    body = model.inertias[b]
    expected = body * data.a_gf[b] + data.v[b].cross(body * data.v[b])
    np.testing.assert_allclose(a.reaction_wrench, expected.vector, atol=1e-10)


def test_text_report_names_the_quantities():
    _, a = _analysis("macro_mini", q=[0.3, 0.6])
    text = render_text(a)
    for words in ("generalized inertia tensor", "generalized Jacobian", "reaction null space",
                  "compensability", "dynamic-coupling index", "coupling map"):
        assert words in text


def test_the_text_tables_keep_whole_names_and_no_negative_zero():
    """Column names longer than the numbers' width are not cut (``panda_joint1``, not
    ``anda_joint1``), and -0.0 prints as 0."""
    from planner.theory.analysis import _fmt_matrix, _fmt_vector

    text = _fmt_matrix("A", np.array([[-0.0, 1.5]]), ["base_x"], ["panda_joint1", "j2"])
    header, row = text.splitlines()[1:]
    assert header.split() == ["panda_joint1", "j2"] and row.split() == ["base_x", "0", "1.5"]
    assert len(header) == len(row)  # the columns line up
    assert _fmt_vector("v", np.array([-0.0])) == "v: [0]"
