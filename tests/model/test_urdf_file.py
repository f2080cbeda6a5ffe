"""URDFs as users have them: revolute joints without <limit> load unlimited with one warning;
a URDF urdfdom refuses is one line with urdfdom's reason."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
import yaml
from support import DATA

from planner.cli import main
from planner.errors import InputError, PlannerWarning
from planner.model.urdf import build_system, load_urdf

LIMITLESS = DATA / "limitless_2r.urdf"
WARNING = ("limitless_2r.urdf: joints shoulder, elbow have no <limit>: loaded without "
           "position, velocity and torque limits (limits.velocity and limits.torque can bound "
           "them)")


def test_joints_without_limit_load_unlimited_with_a_warning(tmp_path):
    with pytest.warns(PlannerWarning, match=re.escape(WARNING)):
        model = load_urdf(LIMITLESS, file="x")
    assert np.all(np.isinf(model.lowerPositionLimit)) and np.all(model.lowerPositionLimit < 0)
    assert np.all(np.isposinf(model.upperPositionLimit))
    assert np.all(np.isposinf(model.velocityLimit)) and np.all(np.isposinf(model.effortLimit))
    # the dynamics are the URDF's: the same file with limits written in, through urdfdom alone
    limited = tmp_path / "limited.urdf"
    limited.write_text(LIMITLESS.read_text().replace(
        "</joint>", '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'))
    reference = pin.buildModelFromUrdf(str(limited))
    q, v = np.array([0.3, -0.7]), np.array([0.5, 1.1])
    np.testing.assert_array_equal(pin.crba(model, model.createData(), q),
                                  pin.crba(reference, reference.createData(), q))
    np.testing.assert_array_equal(pin.rnea(model, model.createData(), q, v, v),
                                  pin.rnea(reference, reference.createData(), q, v, v))


def test_the_command_line_warns_once_in_one_line_and_the_case_can_bound_them(tmp_path, capsys):
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump({
        "model": {"urdf": str(LIMITLESS), "base": {"type": "free", "dofs": "planar"},
                  "end_effector": "hand"},
        "task": {"duration": 2.0, "start": [0.0, 0.5], "goal": [1.0, -0.5]},
        "limits": {"torque": {"shoulder": 20.0, "elbow": 10.0}, "velocity": 2.0}}))
    assert main(["validate", str(path)]) == 0
    captured = capsys.readouterr()
    assert captured.err == f"planner: warning: {WARNING}\n"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PlannerWarning)
        system = build_system(path)
    assert system.active == ["shoulder", "elbow"]
    assert np.all(np.isposinf(system.active_limits()["effort"]))


BROKEN = {
    "no parent": ('<joint name="j" type="fixed"><child link="b"/></joint>',
                  "Joint [j] is missing a parent and/or child link specification"),
    "unknown child": ('<joint name="j" type="fixed"><parent link="a"/><child link="c"/></joint>',
                      "child link [c] of joint [j] not found"),
    "unknown type": ('<joint name="j" type="hinge"><parent link="a"/><child link="b"/></joint>',
                     "Joint [j] has no known type [hinge]"),
    "limit without effort": ('<joint name="j" type="revolute"><parent link="a"/><child '
                             'link="b"/><limit lower="0" upper="1" velocity="1"/></joint>',
                             "joint [j]: limit has no effort"),
    "zero axis": ('<joint name="j" type="continuous"><parent link="a"/><child link="b"/>'
                  '<axis xyz="0 0 0"/></joint>', "URDF joint 'j': <axis xyz=\"0 0 0\"> is not a "
                  "direction"),
    "two links a": ('<link name="a"/>', "link 'a' is not unique"),
    "two roots": ('<link name="c"/>', "Two root links found"),
}


@pytest.mark.parametrize("name", list(BROKEN))
def test_a_refused_urdf_says_why_in_one_line(tmp_path, capsys, name):
    element, reason = BROKEN[name]
    urdf = tmp_path / "broken.urdf"
    links = '<link name="a"/>' if name == "unknown child" else '<link name="a"/><link name="b"/>'
    if name in ("two links a", "two roots"):
        element = element + '<joint name="j" type="fixed"><parent link="a"/><child link="b"/>' \
            "</joint>"
    urdf.write_text(f'<robot name="r">{links}{element}</robot>')
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump({"model": {"urdf": str(urdf)}}))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith(f"planner: error: {path}: model.urdf: ")
    assert reason in err
    with pytest.raises(InputError, match=re.escape(reason)):
        load_urdf(urdf, file="x")
