"""A base body (``model.base.body``): the arm mounted on it against the same robot written as
one URDF by hand (the body a link, the mount a fixed joint): mass matrix, bias, Jacobians and
the reaction on the base agree to round-off; and the one-line errors of a bad body."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import yaml
from support import system_from_model

from planner.cli import main
from planner.model.numeric import NumericDynamics
from planner.model.robots import resolve_robot
from planner.model.symbolic import EquationsOfMotion
from planner.model.urdf import BASE_BODY_FRAME

GRAVITY = [0.0, -1.2, -9.81]
BODY = {"mass": 350.0, "com": [0.12, -0.05, 0.3],
        "inertia": [[60.0, 2.0, -1.5], [2.0, 45.0, 0.8], [-1.5, 0.8, 70.0]],
        "mount": {"xyz": [0.4, 0.1, 0.9], "rpy": [0.3, -0.2, 1.1]}}
BASES = {
    "free": {"type": "free", "dofs": "spatial"},
    "flexible": {"type": "flexible", "dofs": ["x", "z", "yaw", "pitch"],
                 "stiffness": [2e5, 3e5, 8e4, 9e4], "damping": 50.0},
    "fixed": {"type": "fixed"},
}


def one_urdf(urdf_path, tmp_path, body: dict = BODY):
    """The robot with the body as its root link and the mount as a fixed joint, by hand."""
    text = urdf_path.read_text()
    root = ET.fromstring(text.encode())
    children = {j.find("child").get("link") for j in root.findall("joint")}
    root_link = next(link.get("name") for link in root.findall("link")
                     if link.get("name") not in children)
    (xx, xy, xz), (_, yy, yz), (_, _, zz) = body["inertia"]
    added = (f'<link name="{BASE_BODY_FRAME}"><inertial><mass value="{body["mass"]!r}"/>'
             f'<origin xyz="{" ".join(map(repr, body["com"]))}" rpy="0 0 0"/>'
             f'<inertia ixx="{xx!r}" ixy="{xy!r}" ixz="{xz!r}" iyy="{yy!r}" iyz="{yz!r}" '
             f'izz="{zz!r}"/></inertial></link>'
             f'<joint name="mount" type="fixed"><parent link="{BASE_BODY_FRAME}"/>'
             f'<child link="{root_link}"/><origin xyz="{" ".join(map(repr, body["mount"]["xyz"]))}"'
             f' rpy="{" ".join(map(repr, body["mount"]["rpy"]))}"/></joint>')
    text = re.sub(r"(<robot[^>]*>)", lambda m: m.group(1) + added, text, count=1)
    path = tmp_path / f"{urdf_path.stem}_on_body.urdf"
    path.write_text(text)
    return path


def _states(system, seed):
    rng = np.random.default_rng(seed)
    p = rng.uniform(-0.3, 0.3, system.m)
    q = rng.uniform(-1.0, 1.0, system.n)
    return p, q, rng.uniform(-1, 1, system.m), rng.uniform(-1, 1, system.n), \
        rng.uniform(-1, 1, system.m), rng.uniform(-1, 1, system.n)


def _difference(mounted, by_hand, seed) -> float:
    assert mounted.passive == by_hand.passive and mounted.active == by_hand.active
    p, q, pd, qd, pdd, qdd = _states(mounted, seed)
    errors = []
    s_a, s_b = mounted, by_hand
    xa, xb = s_a.full_configuration(p, q), s_b.full_configuration(p, q)
    va, vb = s_a.full_configuration(pd, qd), s_b.full_configuration(pd, qd)
    da, db = s_a.model.createData(), s_b.model.createData()
    errors.append(np.abs(pin.crba(s_a.model, da, xa) - pin.crba(s_b.model, db, xb)).max())
    errors.append(np.abs(pin.nonLinearEffects(s_a.model, da, xa, va)
                         - pin.nonLinearEffects(s_b.model, db, xb, vb)).max())
    pin.computeJointJacobians(s_a.model, da, xa)
    pin.computeJointJacobians(s_b.model, db, xb)
    pin.updateFramePlacements(s_a.model, da)
    pin.updateFramePlacements(s_b.model, db)
    for frame in s_b.model.frames:
        if frame.type != pin.FrameType.BODY:
            continue
        fa, fb = s_a.model.getFrameId(frame.name), s_b.model.getFrameId(frame.name)
        errors.append(np.abs(da.oMf[fa].homogeneous - db.oMf[fb].homogeneous).max())
        errors.append(np.abs(
            pin.getFrameJacobian(s_a.model, da, fa, pin.LOCAL_WORLD_ALIGNED)
            - pin.getFrameJacobian(s_b.model, db, fb, pin.LOCAL_WORLD_ALIGNED)).max())
    wa = NumericDynamics(s_a).torques_and_wrench(p, q, pd, qd, pdd, qdd)
    wb = NumericDynamics(s_b).torques_and_wrench(p, q, pd, qd, pdd, qdd)
    errors += [np.abs(wa[0] - wb[0]).max(), np.abs(wa[1] - wb[1]).max()]
    return float(max(errors))


@pytest.mark.parametrize("base", list(BASES))
@pytest.mark.parametrize("robot", ["ur5", "kinova"])
def test_a_mounted_arm_is_the_same_robot_written_as_one_urdf(tmp_path, robot, base):
    urdf = resolve_robot(robot).urdf
    mounted = system_from_model({"robot": robot, "base": {**BASES[base], "body": BODY},
                                 "gravity": GRAVITY, "end_effector": "j2s6s200_end_effector"
                                 if robot == "kinova" else "tool0"})
    by_hand = system_from_model({"urdf": str(one_urdf(urdf, tmp_path)), "base": BASES[base],
                                 "gravity": GRAVITY, "end_effector": mounted.frame})
    assert mounted.base_body_frame == by_hand.root_link == BASE_BODY_FRAME
    links = {link.get("name") for link in ET.parse(urdf).getroot().findall("link")}
    assert links | {BASE_BODY_FRAME} <= {f.name for f in mounted.model.frames
                                          if f.type == pin.FrameType.BODY}  # the 3D view's
    if base != "fixed":  # the universe's body (a fixed base's) is not counted
        alone = pin.buildModelFromUrdf(str(urdf))
        assert pin.computeTotalMass(mounted.model) == pytest.approx(
            BODY["mass"] + pin.computeTotalMass(alone) + alone.inertias[0].mass, rel=1e-14)
    for seed in range(3):
        # measured: at most 1e-13 (ur5), the mass matrix's entries up to ~1e3
        assert _difference(mounted, by_hand, seed) < 1e-12


def test_the_reaction_is_the_wrench_of_the_arm_on_the_body_in_its_frame():
    """Symbolic (the NLP's) and numeric (the replay's) base wrench agree on a mounted arm, and
    the static one is the arm's weight: the root link (part of the base) is not in it."""
    system = system_from_model({"robot": "ur5", "base": {"type": "free", "body": BODY},
                                "gravity": GRAVITY})
    p, q, pd, qd, pdd, qdd = _states(system, 4)
    numeric = NumericDynamics(system).torques_and_wrench(p, q, pd, qd, pdd, qdd)[1]
    symbolic = np.asarray(EquationsOfMotion.of(system).base_wrench(p, q, pd, qd, pdd, qdd))
    np.testing.assert_allclose(symbolic.ravel(), numeric, atol=1e-10)  # measured 1e-12
    zero_m, zero_n = np.zeros(system.m), np.zeros(system.n)
    static = NumericDynamics(system).torques_and_wrench(p, q, zero_m, zero_n, zero_m, zero_n)[1]
    model, data = system.model, system.model.createData()
    pin.forwardKinematics(model, data, system.full_configuration(p, q))
    body_rotation = data.oMi[system.base_joint_id].rotation
    arm_mass = pin.computeTotalMass(model) - model.inertias[system.base_joint_id].mass
    weight_in_body = body_rotation.T @ (arm_mass * np.asarray(GRAVITY))
    np.testing.assert_allclose(static[:3], weight_in_body, atol=1e-9)


@pytest.mark.parametrize("body, field, words", [
    ({**BODY, "mount": {"xyz": [0.0, 1.0]}}, "model.base.body.mount.xyz", "at least 3"),
    ({**BODY, "mount": {"rpy": [0.0, 1.0, 2.0, 3.0]}}, "model.base.body.mount.rpy", "at most 3"),
    ({**BODY, "mount": [0.0, 0.0, 1.0]}, "model.base.body.mount", "dictionary"),
    ({**BODY, "mass": -3.0}, "model.base.body.mass", "negative mass"),
    ({**BODY, "mass": ".nan"}, "model.base.body.mass", "finite"),
    ({**BODY, "inertia": [1.0, 1.0, 3.0]}, "model.base.body.inertia", "triangle inequality"),
    ({**BODY, "inertia": [[1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]]}, "model.base.body.inertia",
     "positive semi-definite"),
    ({**BODY, "inertia": [[1.0, 0.5, 0], [0, 1.0, 0], [0, 0, 1.0]]}, "model.base.body.inertia",
     "symmetric"),
    ({**BODY, "com": [0.0, ".inf", 0.0]}, "model.base.body.com.1", "finite"),
    ({"com": [0, 0, 0]}, "model.base.body.mass", "required"),
    ({**BODY, "spin": 1.0}, "model.base.body.spin", "unknown key"),
])
def test_a_bad_body_is_one_line_exit_2(tmp_path, capsys, body, field, words):
    path = tmp_path / "case.yaml"
    text = yaml.safe_dump({"model": {"robot": "ur5", "base": {"type": "free", "body": body}}})
    path.write_text(text.replace("'.nan'", ".nan").replace("'.inf'", ".inf"))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"planner: error: {path}: {field}: "), err
    assert words in err


def test_a_body_without_inertia_is_a_point_mass():
    """``inertia`` defaults to 0 (the README): a body of mass only builds the same model as
    one with ``inertia: 0`` written out (it was refused: the default skipped its validator)."""
    def base_inertia(body: dict):
        system = system_from_model({"robot": "ur5", "base": {"type": "free", "body": body},
                                    "gravity": GRAVITY})
        return system.model.inertias[system.base_joint_id]

    point, written = base_inertia({"mass": 10.0}), base_inertia({"mass": 10.0, "inertia": 0.0})
    assert point.mass == written.mass
    np.testing.assert_array_equal(point.lever, written.lever)
    np.testing.assert_array_equal(point.inertia, written.inertia)
