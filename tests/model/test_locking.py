"""Locked joints (``model.locked_joints``) and mimic joints: the reduced system against the
full model with those joints held at their values, the frames kept, the one-line errors."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import yaml
from support import DATA

from planner.case import load_case
from planner.cli import main
from planner.errors import InputError
from planner.model.robots import resolve_robot
from planner.model.urdf import assemble_model, build_system, load_urdf
from planner.ocp.problem import build_problem

GRAVITY = [0.0, 0.0, -9.81]


def _case(tmp_path, model: dict, task: dict | None = None):
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump({"model": model, **({"task": task} if task else {})}))
    return load_case(path)


def _full_model(urdf_path, base_dofs):
    """The URDF with nothing locked (a mimic joint as an ordinary joint), on the same base."""
    return assemble_model(load_urdf(urdf_path, file="x"), base_dofs, GRAVITY)[0]


def _compare_with_held_joints(system, full, locked: dict[str, float], seed: int) -> float:
    """Largest difference between the reduced system and the full model with the locked joints
    held (zero rate and acceleration): mass matrix, bias, every frame's pose and Jacobian."""
    rng = np.random.default_rng(seed)
    names = system.passive + system.active
    x, v, a = (rng.uniform(-0.6, 0.6, system.model.nv) for _ in range(3))
    index = [full.getJointId(n) for n in names]
    cols = np.array([full.joints[j].idx_v for j in index])
    xf, vf, af = (np.zeros(full.nv) for _ in range(3))
    for vec, small in ((xf, x), (vf, v), (af, a)):
        vec[cols] = small[[system.model.joints[system.model.getJointId(n)].idx_v
                           for n in names]]
    for name, value in locked.items():
        xf[full.joints[full.getJointId(name)].idx_q] = value
    order = [system.model.joints[system.model.getJointId(n)].idx_v for n in names]
    reduced, rd = system.model, system.model.createData()
    fd = full.createData()
    errors = [np.abs(pin.crba(reduced, rd, x)[np.ix_(order, order)]
                     - pin.crba(full, fd, xf)[np.ix_(cols, cols)]).max(),
              np.abs(pin.rnea(reduced, rd, x, v, a)[order] - pin.rnea(full, fd, xf, vf, af)[cols])
              .max()]
    pin.computeJointJacobians(reduced, rd, x)
    pin.computeJointJacobians(full, fd, xf)
    pin.updateFramePlacements(reduced, rd)
    pin.updateFramePlacements(full, fd)
    for f, frame in enumerate(full.frames):
        if frame.type != pin.FrameType.BODY:
            continue
        g = reduced.getFrameId(frame.name, pin.FrameType.BODY)
        errors.append(np.abs(rd.oMf[g].homogeneous - fd.oMf[f].homogeneous).max())
        Jr = pin.getFrameJacobian(reduced, rd, g, pin.LOCAL_WORLD_ALIGNED)[:, order]
        Jf = pin.getFrameJacobian(full, fd, f, pin.LOCAL_WORLD_ALIGNED)[:, cols]
        errors.append(np.abs(Jr - Jf).max())
    return float(max(errors))


def test_panda_with_its_fingers_locked_is_the_full_model_with_them_held(tmp_path):
    case = _case(tmp_path, {"robot": "panda", "base": {"type": "free"}, "gravity": GRAVITY,
                            "locked_joints": {"panda_finger_joint1": 0.015}})
    system = build_system(case)
    assert system.locked == {"panda_finger_joint1": 0.015, "panda_finger_joint2": 0.015}
    assert system.active == [f"panda_joint{i}" for i in range(1, 8)]
    assert system.frame == "panda_hand_tcp"  # the last frame the leaf joint carried
    full = _full_model(resolve_robot("panda").urdf, system.base_dofs)
    for seed in range(3):
        assert _compare_with_held_joints(system, full, system.locked, seed) < 1e-12  # 4e-15


def test_a_locked_continuous_joint_and_the_kinova_frames(tmp_path):
    locked = {"j2s6s200_joint_6": 0.7, "j2s6s200_joint_4": -2.5}
    system = build_system(_case(tmp_path, {"robot": "kinova", "base": {"type": "flexible",
                                "dofs": ["z", "roll"], "stiffness": 1e4},
                                "gravity": GRAVITY, "locked_joints": locked}))
    full_urdf = load_urdf(resolve_robot("kinova").urdf, file="x")
    full, _ = assemble_model(full_urdf, system.base_dofs, GRAVITY)
    assert _compare_with_held_joints(system, full, locked, 1) < 1e-12


def test_every_urdf_link_stays_a_frame(tmp_path):
    """The 3D view draws meshes by link name: locking merges bodies, never drops a frame."""
    system = build_system(_case(tmp_path, {"robot": "panda", "locked_joints":
                                           ["panda_finger_joint1", "panda_joint7"]}))
    links = [link.get("name") for link in ET.parse(system.urdf_path).getroot().findall("link")]
    frames = {f.name for f in system.model.frames if f.type == pin.FrameType.BODY}
    assert set(links) <= frames
    parents = [f.parentFrame for f in system.model.frames]
    assert all(p < i for i, p in enumerate(parents) if i)  # one frame tree, parents first


def test_a_mimic_joint_is_locked_with_its_master(tmp_path):
    urdf = DATA / "mimic_3r.urdf"
    system = build_system(_case(tmp_path, {"urdf": str(urdf), "base": {"type": "free"},
                                           "gravity": GRAVITY, "locked_joints": {"j2": 0.2}}))
    assert system.locked == pytest.approx({"j2": 0.2, "j3": -2 * 0.2 + 0.1})
    assert system.active == ["j1"] and system.frame == "tool"
    full = _full_model(urdf, system.base_dofs)
    assert _compare_with_held_joints(system, full, system.locked, 2) < 1e-12


@pytest.mark.parametrize("model, task, field, words", [
    ({"robot": "panda"}, None, "model.locked_joints", "lock 'panda_finger_joint1'"),
    ({"robot": "panda", "locked_joints": ["panda_finger_joint2"]}, None,
     "model.locked_joints", "mimics 'panda_finger_joint1'"),
    ({"robot": "panda", "locked_joints": {"panda_finger_joint1": 0.05}}, None,
     "model.locked_joints.panda_finger_joint1", "outside the joint's limits [0, 0.04]"),
    ({"robot": "panda", "locked_joints": {"panda_finger_joint1": 0.01,
                                          "panda_finger_joint2": 0.02}}, None,
     "model.locked_joints.panda_finger_joint2", "locked at 0.01 by its rule"),
    ({"robot": "panda", "locked_joints": ["panda_hand_joint"]}, None,
     "model.locked_joints.panda_hand_joint", "no movable joint 'panda_hand_joint'"),
    ({"robot": "panda", "locked_joints": [1, 2]}, None, "model.locked_joints", "joint names"),
    ({"robot": "panda", "locked_joints": ["panda_finger_joint1", "panda_finger_joint1"]}, None,
     "model.locked_joints", "twice"),
    ({"robot": "panda", "locked_joints": {"panda_finger_joint1": float("nan")}}, None,
     "model.locked_joints.panda_finger_joint1", "finite"),
    ({"robot": "panda", "locked_joints": ["panda_finger_joint1"],
      "passive_joints": ["panda_finger_joint2"]}, None, "model.passive_joints.0.name",
     "is locked"),
    ({"robot": "panda", "locked_joints": ["panda_finger_joint1"]},
     {"start": {"panda_finger_joint1": 0.0}, "goal": [0.0] * 7},
     "task.start.panda_finger_joint1", "is locked (model.locked_joints): not a coordinate"),
    ({"robot": "panda", "locked_joints": ["panda_finger_joint1"]},
     {"start": [0.0, 0, 0, -1.5, 0, 1.5, 0], "goal": {"panda_joint1": 0.0, "panda_joint2": 0,
      "panda_joint3": 0, "panda_joint4": -1.5, "panda_joint5": 0, "panda_joint6": 1.5,
      "panda_joint7": 0, "panda_finger_joint2": 0.0}}, "task.goal.panda_finger_joint2",
     "is locked"),
    ({"urdf": str(DATA / "mimic_3r.urdf"), "locked_joints": ["j1"]}, None,
     "model.locked_joints", "URDF joint 'j3' mimics 'j2'"),
    ({"urdf": str(DATA / "mimic_3r.urdf"), "locked_joints": {"j1": 0.0, "j2": 0.0}}, None,
     "model.locked_joints", "every movable joint is locked"),
])
def test_bad_locks_are_one_line_exit_2(tmp_path, capsys, model, task, field, words):
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump({"model": model, **({"task": task} if task else {})}))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"planner: error: {path}: {field}: "), err
    assert words in err


def test_limits_naming_a_locked_joint_are_refused(tmp_path):
    case = _case(tmp_path, {"robot": "panda", "locked_joints": ["panda_finger_joint1"]},
                 {"start": [0.0, 0, 0, -1.5, 0, 1.5, 0], "goal": [0.1, 0, 0, -1.5, 0, 1.5, 0]})
    case.limits.torque = {"panda_finger_joint1": 5.0}
    with pytest.raises(InputError, match=r"limits\.torque\.panda_finger_joint1: joint"):
        build_problem(case, build_system(case))


def test_several_leaves_left_need_an_end_effector(tmp_path):
    case = _case(tmp_path, {"urdf": str(DATA / "mimic_3r.urdf"), "locked_joints": {"j2": 0.0}})
    assert build_system(case).frame == "tool"  # the leaf's last frame
    message = re.escape("several branches once the locked joints are removed (leaf joints "
                        "j1, j4); name the operational frame")
    two_arms = DATA / "mimic_3r.urdf"
    text = two_arms.read_text().replace(
        '<link name="tool"/>', '<link name="tool"/><link name="side"><inertial><mass '
        'value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>'
        '</inertial></link><joint name="j4" type="revolute"><parent link="base"/><child '
        'link="side"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" '
        'velocity="1"/></joint>')
    branched = tmp_path / "branched.urdf"
    branched.write_text(text)
    with pytest.raises(InputError, match=message):
        build_system(_case(tmp_path, {"urdf": str(branched), "locked_joints": {"j2": 0.0}}))


def test_a_link_and_a_joint_sharing_a_name(tmp_path):
    """The Z1's fixed joint and link are both 'gripperStator': locking its gripper keeps one
    frame tree, and the end effector named so is the link."""
    system = build_system(_case(tmp_path, {"robot": "z1", "locked_joints": ["jointGripper"],
                                           "gravity": GRAVITY,
                                           "end_effector": "gripperStator"}))
    frame = system.model.frames[system.frame_id]
    assert frame.name == "gripperStator" and frame.type == pin.FrameType.BODY
    parents = [f.parentFrame for f in system.model.frames]
    assert all(p < i for i, p in enumerate(parents) if i)
    full = _full_model(resolve_robot("z1").urdf, system.base_dofs)
    assert _compare_with_held_joints(system, full, system.locked, 3) < 1e-12


def test_a_mimic_locked_outside_its_own_limits_is_refused(tmp_path, capsys):
    """j3 = -2 j2 + 0.1: j2 locked at 0.8 puts j3 at -1.5, outside j3's limits made [-1, 1]."""
    text = (DATA / "mimic_3r.urdf").read_text().replace(
        '<limit lower="-2.5" upper="2.5"', '<limit lower="-1" upper="1"')
    urdf = tmp_path / "mimic_3r.urdf"
    urdf.write_text(text)
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump({"model": {"urdf": str(urdf), "locked_joints": {"j2": 0.8},
                                              "end_effector": "tool"}}))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith(f"planner: error: {path}: model.locked_joints.j2: "), err
    assert "'j3' mimics 'j2' and would be locked at -1.5, outside its limits [-1, 1]" in err
