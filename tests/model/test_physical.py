"""Physical models only: bodies that can exist and a mass matrix that can be inverted, refused
otherwise through the command line in one line naming the link, the joint or the case field."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
import yaml
from support import MODELS, PROBLEMS

from planner.case import INERTIA_RTOL, rigid_body_fault
from planner.cli import main
from planner.errors import ModelError
from planner.model.physical import CONDITION_LIMIT, body_links, check_bodies

ROD = ('<inertial><origin xyz="0.2 0 0"/><mass value="1"/>'
       '<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>')


def inertial(mass: float | str, ixx=0.1, iyy=0.1, izz=0.1, ixy=0.0, xyz="0.2 0 0") -> str:
    return (f'<inertial><origin xyz="{xyz}"/><mass value="{mass}"/><inertia ixx="{ixx}" '
            f'ixy="{ixy}" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>')


def arm_urdf(link2: str = ROD, bracket: str = "", link3: str | None = None,
             tip: str = "") -> str:
    """A 2R (or 3R) arm: base, joint1, link1 with a link 'bracket' fixed to it, joint2, link2,
    a massless 'tip' fixed to link2 (and with ``link3``, joint3 carrying link3 beyond link2)."""
    third = "" if link3 is None else (
        '<joint name="joint3" type="revolute"><parent link="link2"/><child link="link3"/>'
        '<origin xyz="0.4 0 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-3" upper="3" effort="5" velocity="3"/></joint>'
        f'<link name="link3">{link3}</link>')
    return f"""<robot name="arm">
  <link name="base">{inertial(5.0, xyz="0 0 0")}</link>
  <joint name="joint1" type="revolute"><parent link="base"/><child link="link1"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="5" velocity="3"/></joint>
  <link name="link1">{inertial(2.0, 0.001, 0.04, 0.04, xyz="0.25 0 0")}</link>
  <joint name="bracket_joint" type="fixed"><parent link="link1"/><child link="bracket"/>
    <origin xyz="0.5 0 0"/></joint>
  <link name="bracket">{bracket}</link>
  <joint name="joint2" type="revolute"><parent link="bracket"/><child link="link2"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="5" velocity="3"/></joint>
  <link name="link2">{link2}</link>
  <joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/>
    <origin xyz="0.4 0 0"/></joint>
  <link name="tip">{tip}</link>{third}
</robot>"""


def write_case(tmp_path, urdf: str, **sections) -> str:
    (tmp_path / "arm.urdf").write_text(urdf)
    case = {"model": {"urdf": "arm.urdf", "base": {"type": "flexible", "dofs": ["yaw"],
                                                   "stiffness": 50.0},
                      "end_effector": "tip"}, **sections}
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump(case))
    return str(path)


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def assert_refused(capsys, path: str, verbs, *words: str) -> None:
    for verb in verbs:
        code, out, err = run(capsys, verb, path)
        assert code == 2, (verb, out, err)
        assert err.endswith("\n") and err.count("\n") == 1, err
        assert err.startswith(f"planner: error: {path}: "), err
        for word in words:
            assert word in err, (verb, err)


BAD_LINKS = [
    (arm_urdf(link2=inertial(-1.0)), "link 'link2': negative mass (-1 kg)"),
    (arm_urdf(link2=inertial(1.0, 1.0, 1.0, 1.0, ixy=2.0)),  # principal moments -1, 1, 3
     "link 'link2': inertia is not positive semi-definite (principal moments -1, 1, 3"),
    (arm_urdf(link2=inertial(1.0, 0.1, 0.1, 1.0)),
     "link 'link2': inertia violates the triangle inequality (principal moments 0.1, 0.1, 1"),
    (arm_urdf(link2=inertial(0.0, 0.1, 0.1, 0.1)),
     "link 'link2': zero mass with a non-zero inertia"),
    # the bracket is folded into link1's body: the error names the bracket, not link1
    (arm_urdf(bracket=inertial(-5.0, 0.0, 0.0, 0.0)), "link 'bracket': negative mass (-5 kg)"),
    # link2 and the tip fixed to it are one body: both faults named
    (arm_urdf(link2=inertial(-1.0), tip=inertial(0.0, 0.1, 0.1, 0.1)),
     "link 'link2': negative mass (-1 kg); link 'tip': zero mass with a non-zero inertia"),
    (arm_urdf(link2=inertial("nan")), "link 'link2': <inertial> <mass> value='nan' is not a "
                                      "finite number"),
    (arm_urdf(link2=ROD.replace(' ixy="0"', "")),
     "link 'link2': <inertial> <inertia> has no ixy attribute"),
]


@pytest.mark.parametrize("urdf, words", BAD_LINKS, ids=[w for _, w in BAD_LINKS])
def test_a_body_that_cannot_exist_is_one_line_naming_the_link(tmp_path, capsys, urdf, words):
    path = write_case(tmp_path, urdf)
    assert_refused(capsys, path, ("validate", "analyze"), f": model.urdf: {words}")


LEGAL = [
    arm_urdf(link2=inertial(1.0, 0.0, 0.0, 0.0)),  # a point mass
    arm_urdf(link2=inertial(1.0, 0.0, 0.01, 0.01)),  # a thin rod: the triangle's equality
    arm_urdf(link2=ROD, bracket=""),  # massless frames: the bracket and the tip
    # a massless link between two joints: joint2 still moves link3
    arm_urdf(link2="", link3=ROD),
]


@pytest.mark.parametrize("urdf", LEGAL, ids=["point-mass", "thin-rod", "massless-frames",
                                             "massless-link"])
def test_point_masses_and_massless_frames_stay_legal(tmp_path, capsys, urdf):
    path = write_case(tmp_path, urdf, task={"start": [0.3, 0.2] if "link3" not in urdf
                                            else [0.3, 0.2, 0.1]})
    for verb in ("validate", "analyze"):
        code, out, err = run(capsys, verb, path)
        assert (code, err) == (0, ""), (verb, err)
    code, out, _ = run(capsys, "analyze", path, "--json")
    report = json.loads(out)
    assert code == 0 and max(np.abs(report[key]).max() for key in ("H_p", "H_pq", "H_q")) < 2.0


def test_a_merged_body_at_fault_is_named_by_its_link(tmp_path):
    """Links each a rigid body whose merge is not (which only rounding could make): the body's
    own link is named, with the links fixed to it."""
    path = tmp_path / "arm.urdf"
    path.write_text(arm_urdf())
    urdf = pin.buildModelFromUrdf(str(path))
    assert body_links(urdf, 2) == ["link2", "tip"] and body_links(urdf, 0) == ["base"]
    check_bodies(urdf, path, file="f")
    urdf.inertias[2] = pin.Inertia(-1.0, np.zeros(3), np.eye(3))
    with pytest.raises(ModelError, match=r"^f: model.urdf: link 'link2' \(with the links fixed "
                                         r"to it: tip\): negative mass \(-1 kg\)$"):
        check_bodies(urdf, path, file="f")


def test_triangle_inequality_to_its_tolerance():
    rod = np.diag([0.0, 1.0, 1.0])  # the limit: a thin rod
    assert rigid_body_fault(1.0, rod) is None
    over = 1.0 + 10 * INERTIA_RTOL * 2.0  # 10x the tolerance (trace 2) beyond it
    assert "triangle" in rigid_body_fault(1.0, np.diag([0.0, 1.0, over]))
    assert rigid_body_fault(1.0, np.diag([0.0, 1.0, 1.0 + 0.1 * INERTIA_RTOL * 2.0])) is None
    assert "semi-definite" in rigid_body_fault(1.0, np.diag([-10 * INERTIA_RTOL, 1.0, 1.0]))
    assert rigid_body_fault(1.0, np.diag([-0.1 * INERTIA_RTOL, 1.0, 1.0])) is None
    assert rigid_body_fault(0.0, np.zeros((3, 3))) is None
    assert "zero mass" in rigid_body_fault(0.0, np.diag([0.0, 0.0, 1e-300]))
    assert "finite" in rigid_body_fault(float("inf"), np.eye(3))
    skew = np.eye(3)
    skew[0, 1] = 10 * INERTIA_RTOL * 3.0
    assert "not symmetric" in rigid_body_fault(1.0, skew)
    huge = np.diag([0.02, 0.02, 1.7e308])  # no overflow on the way: scaled first
    assert "triangle" in rigid_body_fault(1.0, huge)
    assert rigid_body_fault(1.0, np.diag([1e308, 1e308, 1.7e308])) is None


def test_a_joint_that_moves_no_mass_is_named(tmp_path, capsys):
    """A massless link at the end of joint2: the mass matrix is singular along joint2."""
    path = write_case(tmp_path, arm_urdf(link2=""), task={"start": [0.3, 0.2],
                                                          "goal": [0.5, 0.5]})
    assert_refused(capsys, path, ("validate", "analyze"), ": task.start: joint 'joint2': the "
                   "mass matrix at task.start", "not positive definite")
    # analysis only (no goal): validate has no state to check, analyze names the option
    path = write_case(tmp_path, arm_urdf(link2=""))
    assert run(capsys, "validate", path)[0] == 0
    assert_refused(capsys, path, ("analyze",), ": model.urdf: joint 'joint2'")
    code, _, err = run(capsys, "analyze", path, "--q", "0.1,0.2")
    assert code == 2 and ": --q: joint 'joint2': the mass matrix at the state given by --q" in err


def test_a_nearly_massless_joint_is_ill_conditioned(tmp_path, capsys):
    """A 1e-12 kg point mass 0.2 m out on joint2: H's smallest eigenvalue is 4.0e-14, its
    largest 0.51: condition number 1.3e13, over the limit; 1e-6 kg: 1.3e7, under it."""
    path = write_case(tmp_path, arm_urdf(link2=inertial(1e-12, 0.0, 0.0, 0.0)),
                      task={"start": [0.3, 0.2]})
    assert_refused(capsys, path, ("analyze",), "joint 'joint2'", "ill-conditioned",
                   f"limit {CONDITION_LIMIT:.0e}")
    path = write_case(tmp_path, arm_urdf(link2=inertial(1e-6, 0.0, 0.0, 0.0)),
                      task={"start": [0.3, 0.2]})
    assert run(capsys, "analyze", path)[0] == 0


PAYLOADS = [
    ({"mass": 0.0, "inertia": [0.1, 0.1, 0.1]}, "model.payload.inertia: zero mass"),
    ({"mass": 1.0, "inertia": [0.1, 0.1, 1.0]}, "model.payload.inertia: inertia violates the "
                                                "triangle inequality"),
    ({"mass": 1.0, "inertia": [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]},
     "model.payload.inertia: must be symmetric positive semi-definite"),
    ({"mass": -1.0}, "model.payload.mass: Input should be greater than or equal to 0"),
]


@pytest.mark.parametrize("payload, words", PAYLOADS, ids=[w for _, w in PAYLOADS])
def test_a_payload_that_cannot_exist_names_the_case_field(tmp_path, capsys, payload, words):
    case = yaml.safe_load((PROBLEMS / "free_floating/planar_3r_payload.yaml").read_text())
    case["model"]["urdf"] = str(MODELS / "planar_3r_satellite.urdf")
    case["model"]["payload"] = payload
    path = tmp_path / "payload.yaml"
    path.write_text(yaml.safe_dump(case))
    assert_refused(capsys, str(path), ("validate", "analyze"), f"{path}: {words}")
    case["model"]["payload"] = {"mass": 2.0}  # a point mass
    path.write_text(yaml.safe_dump(case))
    assert run(capsys, "validate", str(path))[:1] == (0,)


def test_a_mass_matrix_beyond_the_float_range_is_refused(tmp_path, capsys):
    """A legal but absurd payload (1e308 kg, 10 m off the hand): the mass matrix overflows."""
    case = yaml.safe_load((PROBLEMS / "free_floating/planar_3r_payload.yaml").read_text())
    case["model"]["urdf"] = str(MODELS / "planar_3r_satellite.urdf")
    case["model"]["payload"] = {"mass": 1e308, "com": [10.0, 0.0, 0.0]}
    path = tmp_path / "payload.yaml"
    path.write_text(yaml.safe_dump(case))
    assert_refused(capsys, str(path), ("validate", "analyze"), ": task.start: joint 'base_x': "
                   "the mass matrix at task.start", "is not finite")
