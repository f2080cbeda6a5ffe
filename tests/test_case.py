"""Case files: shape validation with one-line errors naming the file and the field."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from support import MODELS, PROBLEMS

from planner.case import as_matrix, case_from_dict, load_case, parse_yaml, resolve_coordinates
from planner.errors import InputError
from planner.model.urdf import build_system

PLANAR = str(MODELS / "planar_3r_satellite.urdf")
FLEX = str(MODELS / "flexible_base_2r.urdf")


def _write(tmp_path, text: str, name: str = "case.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _error(tmp_path, data) -> InputError:
    path = _write(tmp_path, yaml.safe_dump(data) if not isinstance(data, str) else data)
    with pytest.raises(InputError) as info:
        build_system(load_case(path))
    message = str(info.value)
    assert message.startswith(str(path)), message
    assert "\n" not in message
    return info.value


BAD_CASES = [
    ({"model": {"base": {"type": "free"}}}, "model.urdf", "required"),
    ({"model": {"urdf": PLANAR, "bas": {"type": "free"}}}, "model.bas", "unknown key"),
    ({"modle": {"urdf": PLANAR}}, "modle", "unknown key"),
    ({"model": {"urdf": PLANAR, "base": {"type": "floating"}}}, "model.base.type", "free"),
    ({"model": {"urdf": PLANAR, "base": {"type": "free", "stiffness": 3.0}}},
     "model.base.stiffness", "flexible base only"),
    ({"model": {"urdf": PLANAR, "base": {"type": "fixed", "dofs": "planar"}}},
     "model.base.dofs", "does not apply"),
    ({"model": {"urdf": PLANAR, "base": {"type": "flexible", "dofs": "planar"}}},
     "model.base.stiffness", "required"),
    ({"model": {"urdf": FLEX, "base": {"type": "flexible", "dofs": ["x", "yaw"],
                                        "stiffness": [[1.0, 2.0], [0.0, 1.0]]}}},
     "model.base.stiffness", "symmetric"),
    ({"model": {"urdf": FLEX, "base": {"type": "flexible", "dofs": ["x", "yaw"],
                                        "stiffness": [[1.0, 2.0], [2.0, 1.0]]}}},
     "model.base.stiffness", "positive definite"),
    ({"model": {"urdf": FLEX, "base": {"type": "flexible", "dofs": ["yaw"], "stiffness": 1.0,
                                        "damping": -1.0}}}, "model.base.damping", "semi-definite"),
    ({"model": {"urdf": FLEX, "base": {"type": "flexible", "dofs": ["x", "yaw"],
                                        "stiffness": [1.0, 2.0, 3.0]}}},
     "model.base.stiffness", "2 entries"),
    ({"model": {"urdf": PLANAR, "base": {"type": "free", "dofs": ["x", "spin"]}}},
     "model.base.dofs", "spin"),
    ({"model": {"urdf": FLEX, "passive_joints": [{"name": "joint7"}]}},
     "model.passive_joints.0.name", "joint7"),
    ({"model": {"urdf": FLEX, "passive_joints": [{"name": "joint1", "stiffness": -2.0}]}},
     "model.passive_joints.0.stiffness", "greater than or equal"),
    ({"model": {"urdf": FLEX, "passive_joints": ["joint1", "joint2"]}},
     "model.passive_joints", "nothing is actuated"),
    ({"model": {"urdf": FLEX, "secondary_joints": ["elbow"]}}, "model.secondary_joints.0",
     "elbow"),
    ({"model": {"urdf": FLEX, "end_effector": "hand"}}, "model.end_effector.frame", "hand"),
    ({"model": {"urdf": FLEX, "end_effector": {"frame": "tip", "components": ["x", "w"]}}},
     "model.end_effector.components", "'w'"),
    ({"model": {"urdf": FLEX, "gravity": [0.0, 1.0]}}, "model.gravity", "at least 3"),
    ({"model": {"urdf": FLEX, "payload": {"mass": -1.0}}}, "model.payload.mass", "greater"),
    ({"model": {"urdf": FLEX}, "task": {"start": ["a", 1.0]}}, "task.start.0", "number"),
    ({"model": {"urdf": FLEX}, "task": {"duration": -1.0}}, "task.duration", "positive"),
    ({"model": {"urdf": FLEX}, "task": {"duration": {"min": 3.0, "max": 1.0}}},
     "task.duration.max", "smaller"),
    ({"model": {"urdf": FLEX}, "task": {"rest": "jerk"}}, "task.rest", "velocity"),
    ({"model": {"urdf": FLEX}, "task": {"goal": {"position": [1.0, 2.0]}}},
     "task.goal.position", "3 items"),
    ({"model": {"urdf": FLEX}, "objective": {"base_reaction": -1.0}},
     "objective.base_reaction", ">= 0"),
    ({"model": {"urdf": FLEX}, "objective": {"speed": 1.0}}, "objective.speed", "unknown key"),
    ({"model": {"urdf": FLEX}, "transcription": {"method": "euler"}},
     "transcription.method", "hermite-simpson"),
    ({"model": {"urdf": FLEX}, "warm_start": "magic"}, "warm_start.kind", "reactionless"),
    ({"model": {"urdf": str(MODELS / "missing.urdf")}}, "model.urdf", "not found"),
]


@pytest.mark.parametrize("data, field, words", BAD_CASES,
                         ids=[f"{c[1]}-{i}" for i, c in enumerate(BAD_CASES)])
def test_bad_case_names_file_and_field(tmp_path, data, field, words):
    error = _error(tmp_path, data)
    assert error.field == field
    assert words in error.message


def test_unparsable_urdf_and_yaml(tmp_path):
    broken = _write(tmp_path, "<robot><link", "broken.urdf")
    assert "not valid XML" in _error(tmp_path, {"model": {"urdf": str(broken)}}).message
    no_robot = _write(tmp_path, "<notarobot/>", "norobot.urdf")
    assert "<robot>" in _error(tmp_path, {"model": {"urdf": str(no_robot)}}).message
    dangling = _write(tmp_path, '<robot name="x"><link name="a"/><joint name="j" '
                      'type="revolute"><parent link="a"/><child link="b"/></joint></robot>',
                      "dangling.urdf")
    assert "cannot load" in _error(tmp_path, {"model": {"urdf": str(dangling)}}).message
    floating = _write(tmp_path, '<robot name="x"><link name="a"/><link name="b"/><joint '
                      'name="j" type="floating"><parent link="a"/><child link="b"/></joint>'
                      "</robot>", "floating.urdf")
    error = _error(tmp_path, {"model": {"urdf": str(floating)}})
    assert error.field == "model.urdf" and "floating" in error.message
    error = _error(tmp_path, "model: {urdf: [}")
    assert "not valid YAML at line 1" in error.message
    error = _error(tmp_path, "- just\n- a list\n")
    assert "mapping" in error.message


def test_a_key_given_twice_is_refused(tmp_path):
    """PyYAML keeps the last of two equal keys silently; a case file's reader refuses them,
    in block and flow style and as YAML reads them (``on`` and ``yes`` are both true), and
    names the lines; merges (``<<``) stay allowed, chains of them too."""
    error = _error(tmp_path, f"model: {{urdf: {FLEX}}}\ntask:\n  duration: 3.0\n"
                   "  duration: 2.0\n")
    assert "line 4" in error.message and \
        "the key 'duration' is given twice (as 'duration' at line 3)" in error.message
    error = _error(tmp_path, f"model: {{urdf: {FLEX}, urdf: {FLEX}}}\n")
    assert "'urdf' is given twice" in error.message
    error = _error(tmp_path, f"model: {{urdf: {FLEX}}}\nx: {{on: 1, yes: 2}}\n")
    assert "the key 'yes' is given twice (as 'on' at line 2)" in error.message
    merged = "base: &b {urdf: u}\nmodel:\n  <<: *b\n  urdf: v\n"
    chain = "d: &d {a: 0, b: 1}\ndefs: {inner: &i {<<: *d, a: 1}}\nm: {<<: *i}\n"
    for text in (merged, chain):
        assert parse_yaml(text) == yaml.safe_load(text)


def test_setting_inside_a_single_value_says_so(tmp_path):
    """--set limits.torque.joint2 where the case holds one torque limit for every joint."""
    with pytest.raises(InputError) as info:
        load_case(PROBLEMS / "flexible_base/flexible_2r.yaml", ["limits.torque.joint2=3"])
    assert info.value.field == "--set limits.torque.joint2"
    assert "'limits.torque' is a single value (5.0)" in info.value.message
    assert "--set limits.torque=" in info.value.message


def test_urdf_path_is_relative_to_the_case_file(tmp_path):
    (tmp_path / "sub").mkdir()
    target = tmp_path / "robot.urdf"
    target.write_text((MODELS / "flexible_base_2r.urdf").read_text())
    case = load_case(_write(tmp_path / "sub", "model: {urdf: ../robot.urdf}\n"))
    assert case.urdf_path == target.resolve()
    assert case.name == "case"  # default: the file's stem
    assert build_system(case).active == ["joint1", "joint2"]


def test_stiffness_forms():
    np.testing.assert_array_equal(as_matrix(2.0, 2, definite=True), 2 * np.eye(2))
    np.testing.assert_array_equal(as_matrix([1.0, 3.0], 2, definite=True), np.diag([1.0, 3.0]))
    full = [[2.0, 0.5], [0.5, 1.0]]
    np.testing.assert_array_equal(as_matrix(full, 2, definite=True), np.array(full))
    np.testing.assert_array_equal(as_matrix(0.0, 2, definite=False), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="positive definite"):
        as_matrix(0.0, 2, definite=True)


def test_coordinates_as_list_or_map():
    names = ["a", "b", "c"]
    np.testing.assert_array_equal(resolve_coordinates([1, 2, 3], names, file="f", field="x"),
                                  [1, 2, 3])
    np.testing.assert_array_equal(
        resolve_coordinates({"c": 3, "a": 1, "b": 2}, names, file="f", field="x"), [1, 2, 3])
    np.testing.assert_array_equal(
        resolve_coordinates({"b": 2}, names, file="f", field="x", default=0.0), [0, 2, 0])
    with pytest.raises(InputError, match="unknown coordinate 'd'"):
        resolve_coordinates({"d": 1}, names, file="f", field="x")
    with pytest.raises(InputError, match="missing coordinate 'a'"):
        resolve_coordinates({"b": 1}, names, file="f", field="x")
    with pytest.raises(InputError, match="expected 3 values"):
        resolve_coordinates([1, 2], names, file="f", field="x")


def test_python_api_mirrors_the_file():
    from planner import Case, ModelSpec

    case = Case(model=ModelSpec(urdf=FLEX, base={"type": "flexible", "dofs": ["yaw"],
                                                 "stiffness": 200.0, "damping": 0.5},
                                end_effector="tip"))
    same = case_from_dict({"model": {"urdf": FLEX, "base": {"type": "flexible", "dofs": ["yaw"],
                                                            "stiffness": 200.0, "damping": 0.5},
                                     "end_effector": "tip"}})
    assert case.model.base.stiffness.tolist() == same.model.base.stiffness.tolist() == [[200.0]]
    assert case.model.end_effector.frame == "tip"
    assert build_system(case).passive == ["base_yaw"]
    assert case.objective.weights() == {"base_reaction": 1.0, "effort": 1e-3}


def test_base_matrices_follow_the_coordinate_order(tmp_path):
    """Stiffness and damping are given in the order the dofs are listed; coordinates are
    always x, y, z, yaw, pitch, roll: the matrices are permuted with them."""
    path = _write(tmp_path, yaml.safe_dump({"model": {
        "urdf": PLANAR, "base": {"type": "flexible", "dofs": ["yaw", "x"],
                                 "stiffness": [100.0, 5000.0], "damping": [[1.0, 0.2],
                                                                         [0.2, 3.0]]}}}))
    system = build_system(load_case(path))
    assert system.passive == ["base_x", "base_yaw"]
    np.testing.assert_array_equal(system.stiffness, np.diag([5000.0, 100.0]))
    np.testing.assert_array_equal(system.damping, [[3.0, 0.2], [0.2, 1.0]])


def test_validate_checks_the_plan_too(tmp_path, capsys):
    from planner.cli import main

    path = _write(tmp_path, yaml.safe_dump({
        "model": {"urdf": FLEX}, "task": {"start": [0.0, 0.0], "goal": [5.0, 0.0]}}))
    assert main(["validate", str(path)]) == 2
    assert "task.goal" in capsys.readouterr().err
    path = _write(tmp_path, yaml.safe_dump({
        "model": {"urdf": FLEX}, "task": {"start": [0.0, 0.0], "goal": [0.5, 0.0]},
        "objective": {"time": 1.0}}), name="time.yaml")
    assert main(["validate", str(path)]) == 2
    assert "objective.time" in capsys.readouterr().err


def _set(data: dict, path: str, value) -> dict:
    """A copy of ``data`` with ``value`` at the dotted ``path`` (sections created)."""
    import copy

    out = copy.deepcopy(data)
    node, keys = out, path.split(".")
    for key in keys[:-1]:
        node = node[int(key)] if isinstance(node, list) else node.setdefault(key, {})
    if isinstance(node, list):
        node[int(keys[-1])] = value
    else:
        node[keys[-1]] = value
    return out


NONFINITE_BASE = {
    "model": {"urdf": FLEX, "base": {"type": "flexible", "dofs": ["yaw"], "stiffness": 200.0,
                                     "damping": 0.5},
              "end_effector": {"frame": "tip", "components": ["x", "y"]},
              "payload": {"mass": 1.0, "com": [0.0, 0.0, 0.0], "inertia": [0.1, 0.1, 0.1]},
              "gravity": [0.0, 0.0, 0.0]},
    "task": {"duration": 2.0, "start": [0.0, 0.0], "goal": [0.5, 0.5], "goal_tolerance": 1e-6,
             "passive_start": {"p": [0.0], "pd": [0.0]}, "passive_goal": {"p": [0.0]}},
    "objective": {"base_reaction": 1.0, "effort": 1e-3},
    "limits": {"torque": 5.0, "velocity": [3.0, 3.0]},
    "warm_start": {"kind": "reactionless", "gain": 2.0},
    "solver": {"replay_tolerance": 1e-4, "ipopt": {"tol": 1e-8}},
}

# (where the bad number goes, what it replaces there, the field the error names)
NONFINITE = [
    ("model.base.stiffness", "x", "model.base.stiffness"),
    ("model.base.stiffness", ["x"], "model.base.stiffness"),
    ("model.base.stiffness", [["x"]], "model.base.stiffness"),
    ("model.base.damping", "x", "model.base.damping"),
    ("model.payload.mass", "x", "model.payload.mass"),
    ("model.payload.com.1", "x", "model.payload.com.1"),
    ("model.payload.inertia", ["x", 0.1, 0.1], "model.payload.inertia"),
    ("model.gravity.2", "x", "model.gravity.2"),
    ("task.duration", "x", "task.duration"),
    ("task.duration", {"min": "x", "max": 3.0}, "task.duration.min"),
    ("task.start.0", "x", "task.start.0"),
    ("task.start", {"joint1": "x", "joint2": 0.0}, "task.start.joint1"),
    ("task.goal.1", "x", "task.goal.1"),
    ("task.goal", {"position": [0.3, "x", 0.0]}, "task.goal.position.1"),
    ("task.goal", {"orientation": {"quaternion_wxyz": [1.0, 0.0, 0.0, "x"]}},
     "task.goal.orientation.quaternion_wxyz.3"),
    ("task.goal_tolerance", "x", "task.goal_tolerance"),
    ("task.passive_start.p.0", "x", "task.passive_start.p.0"),
    ("task.passive_start.pd", {"base_yaw": "x"}, "task.passive_start.pd.base_yaw"),
    ("task.passive_goal.p.0", "x", "task.passive_goal.p.0"),
    ("objective.base_reaction", "x", "objective.base_reaction"),
    ("objective.base_reaction", {"force": "x", "moment": 1.0}, "objective.base_reaction.force"),
    ("objective.base_motion", {"base_yaw": "x"}, "objective.base_motion.base_yaw"),
    ("objective.effort", "x", "objective.effort"),
    ("limits.torque", "x", "limits.torque"),
    ("limits.velocity.1", "x", "limits.velocity.1"),
    ("limits.velocity", {"joint1": "x"}, "limits.velocity.joint1"),
    ("warm_start.gain", "x", "warm_start.gain"),
    ("solver.replay_tolerance", "x", "solver.replay_tolerance"),
    ("solver.ipopt.tol", "x", "solver.ipopt.tol"),
    ("transcription.intervals", "x", "transcription.intervals"),
]


def _fill(template, number: float):
    if template == "x":
        return number
    if isinstance(template, list):
        return [_fill(t, number) for t in template]
    if isinstance(template, dict):
        return {k: _fill(v, number) for k, v in template.items()}
    return template


@pytest.mark.parametrize("number", [float("nan"), float("inf"), -float("inf")],
                         ids=["nan", "inf", "-inf"])
def test_nan_and_inf_are_refused_in_every_numeric_field(tmp_path, capsys, number):
    from planner.cli import main

    path = _write(tmp_path, yaml.safe_dump(NONFINITE_BASE))
    assert main(["validate", str(path)]) == 0, capsys.readouterr().err
    capsys.readouterr()
    for where, template, field in NONFINITE:
        path.write_text(yaml.safe_dump(_set(NONFINITE_BASE, where, _fill(template, number))))
        assert main(["validate", str(path)]) == 2, (where, capsys.readouterr())
        err = capsys.readouterr().err
        assert err.startswith(f"planner: error: {path}: {field}: ") and err.count("\n") == 1, \
            (where, err)
        assert "finite" in err, (where, err)


def test_none_stays_the_way_to_say_no_limit(tmp_path, capsys):
    from planner.cli import main

    data = _set(_set(NONFINITE_BASE, "limits.torque", "none"), "limits.velocity", "none")
    path = _write(tmp_path, yaml.safe_dump(data))
    assert main(["validate", str(path)]) == 0, capsys.readouterr().err


@pytest.mark.parametrize("duration, message", [
    ("off", "must be a number of seconds"), ("1" + "0" * 400, "must be a finite number"),
    ("1.7e308", "between 1e-06 and 1e+06 s"), ("5.0e-300", "between 1e-06 and 1e+06 s"),
    ("{min: 1.0, max: 1.0e9}", "less than or equal to 1000000")])
def test_a_duration_no_motion_can_take_is_refused(tmp_path, capsys, duration, message):
    """Found by the fuzz: a YAML boolean, an integer beyond the float range and durations the
    automatic jerk weight overflowed on (T^5) are bad input naming task.duration."""
    from planner.cli import main

    path = tmp_path / "case.yaml"
    path.write_text(f"""model:
  urdf: {MODELS / 'flexible_base_2r.urdf'}
  base: {{type: flexible, dofs: [yaw], stiffness: 200.0}}
  end_effector: tip
task: {{duration: {duration}, start: [0, 0], goal: [1, 0]}}
""")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "task.duration" in err[0] and message in err[0], err
