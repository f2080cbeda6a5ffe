"""Robots by name (``model.robot``): example-robot-data's URDFs, package:// URIs, what
solution.json records of them, and the one-line errors."""

from __future__ import annotations

import hashlib
import importlib.metadata
import re

import pinocchio as pin
import pytest
import yaml

from planner.case import case_from_dict, load_case
from planner.cli import main
from planner.errors import InputError
from planner.io.results import resolved_case
from planner.model import robots
from planner.model.urdf import build_system

ARMS = ("panda", "ur5", "ur10", "kinova", "z1", "xarm7")


def _package_file(relative: str):
    """The file as the installed distribution lists it (the package's own record)."""
    distribution = importlib.metadata.distribution("example-robot-data")
    wanted = f"{robots.SHARE}/example-robot-data/robots/{relative}"
    entry = next(f for f in distribution.files if f.as_posix() == wanted)
    return distribution.locate_file(entry)


def _case(tmp_path, model: dict, name: str = "case"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"model": model}))
    return load_case(path)


@pytest.mark.parametrize("name", ARMS)
def test_a_robot_by_name_is_the_package_urdf(tmp_path, name):
    source = robots.resolve_robot(name)
    expected = _package_file(robots.CATALOGUE[name])
    assert source.urdf.resolve() == expected.resolve()
    assert source.version == importlib.metadata.version("example-robot-data")
    fingers = ["panda_finger_joint1"] if name == "panda" else []  # its mimic finger follows
    system = build_system(_case(tmp_path, {"robot": name, "locked_joints": fingers}))
    assert system.robot == name and system.robot_version == source.version
    assert system.urdf_sha256 == hashlib.sha256(expected.read_bytes()).hexdigest()
    reference = pin.buildModelFromUrdf(str(expected))  # movable joints as Pinocchio has them
    assert system.active == [reference.names[j] for j in range(1, reference.njoints)
                             if "finger" not in reference.names[j] or name != "panda"]


def test_every_listed_robot_of_the_installed_package_is_there():
    present = {name for name, _, there in robots.available() if there}
    assert set(ARMS) <= present
    assert len(present) >= 60  # 5.0.0 has all 71; 6.0.0 dropped the Bravo 7 arms
    for name in present:
        assert _package_file(robots.CATALOGUE[name]).is_file()


def test_solution_records_the_robot_its_version_and_sha(tmp_path):
    case = _case(tmp_path, {"robot": "ur5"})
    system = build_system(case)
    data = resolved_case(case, system, tmp_path / "out")
    assert data["model"]["robot"] == "ur5" and "urdf" not in data["model"]
    assert data["model"]["robot_package"] == {
        "name": "example-robot-data", "version": importlib.metadata.version("example-robot-data")}
    assert data["model"]["urdf_sha256"] == hashlib.sha256(
        _package_file(robots.CATALOGUE["ur5"]).read_bytes()).hexdigest()
    # what read_plan validates again: the recorded keys removed, the case as it was
    model = {k: v for k, v in data["model"].items() if k not in ("urdf_sha256", "robot_package")}
    again = case_from_dict({**data, "model": model}, source=tmp_path / "out" / "solution.json")
    assert build_system(again).urdf_sha256 == system.urdf_sha256


def test_package_uris_resolve_like_pinocchio_loaders(tmp_path):
    source = robots.resolve_robot("panda")
    mesh = "package://example-robot-data/robots/panda_description/meshes/visual/link0.dae"
    found = robots.resolve_uri(mesh, source.urdf, [source.package_dir])
    assert found == source.package_dir / mesh.removeprefix("package://")
    assert found.is_file()
    # the case's own package_dirs (relative to the case file) come first
    own = tmp_path / "pkgs" / "example-robot-data/robots/panda_description/meshes/visual"
    own.mkdir(parents=True)
    (own / "link0.dae").write_bytes(b"mine")
    case = _case(tmp_path, {"robot": "ur5", "package_dirs": ["pkgs"]})
    assert case.package_dirs == [(tmp_path / "pkgs").resolve()]
    system = build_system(case)
    assert robots.resolve_uri(mesh, system.urdf_path, system.package_dirs) == \
        (tmp_path / "pkgs").resolve() / mesh.removeprefix("package://")
    assert robots.resolve_uri("package://nowhere/x.stl", system.urdf_path, system.package_dirs) \
        is None
    (tmp_path / "rel.stl").write_text("solid")
    assert robots.resolve_uri("rel.stl", tmp_path / "a.urdf") == tmp_path / "rel.stl"


@pytest.mark.parametrize("model, field, words", [
    ({"robot": "pandaa"}, "model.robot", "close matches: panda"),
    ({"robot": "no_such_thing"}, "model.robot", "`planner robots` lists all"),
    ({"robot": "ur5", "urdf": "x.urdf"}, "model.robot", "not both"),
    ({"end_effector": "tip"}, "model.urdf", "or model.robot"),
])
def test_bad_robot_names_one_line_exit_2(tmp_path, capsys, model, field, words):
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump({"model": model}))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"planner: error: {path}: {field}: ")
    assert words in err


def test_without_the_extra_the_error_names_the_pip_command(tmp_path, capsys, monkeypatch):
    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(robots.importlib.metadata, "distribution", missing)
    path = tmp_path / "case.yaml"
    path.write_text("model: {robot: ur5}\n")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err == (f"planner: error: {path}: model.robot: robot 'ur5' needs the "
                   "example-robot-data package, which is not installed: "
                   "pip install 'planner[robots]'\n")
    with pytest.raises(InputError, match="not installed"):
        robots.resolve_robot("panda")
    assert main(["robots"]) == 0
    assert "is not installed (pip install 'planner[robots]')" in capsys.readouterr().out


def test_planner_robots_lists_the_names(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    for name in ARMS:
        assert f"  {name} " in out


def test_a_robot_this_version_lacks_says_so(monkeypatch):
    monkeypatch.setitem(robots.CATALOGUE, "ghost", "ghost_description/urdf/ghost.urdf")
    version = importlib.metadata.version("example-robot-data")
    with pytest.raises(InputError, match=re.escape(
            f"model.robot: robot 'ghost' is not in the installed example-robot-data {version} "
            "(no ghost_description/urdf/ghost.urdf)")):
        robots.resolve_robot("ghost")
