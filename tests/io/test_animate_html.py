"""``planner animate --html`` / ``--keyframes``: the 3D scene (visuals placed by frame name,
checked against Pinocchio's own geometry placements on the URDF's model; meshes as their files
hold them; primitives; sticks; the base body; a missing mesh) and the page itself in headless
Chromium (offline, no console error, one mesh per URDF visual, the robot's pixels move).

The Panda test needs the ``example-robot-data`` package (the test extra installs it)."""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from browser import Browser, chromium_or_skip
from support import DATA, PROBLEMS

from planner.case import case_from_dict
from planner.cli import main
from planner.io.results import resolved_case
from planner.io.scene import (
    box_mesh,
    cylinder_mesh,
    load_visuals,
    scene_at,
    scene_parts,
    sphere_mesh,
)
from planner.jsonio import dumps
from planner.model.urdf import build_system

ARM_DIR = DATA / "mesh_arm"
ARM_URDF = ARM_DIR / "urdf/mesh_arm.urdf"
ARM_VISUALS = 6  # <visual> elements in mesh_arm.urdf


def arm_case(urdf: Path = ARM_URDF, base: dict | None = None) -> dict:
    return {"name": "mesh_arm",
            "model": {"urdf": str(urdf), "base": base or {"type": "free", "dofs": "spatial"},
                      "end_effector": "tip"},
            "task": {"duration": 2.0, "start": [0.0, 0.0, 0.0], "goal": [1.5, 0.8, -1.0]}}


def write_motion(case_data: dict, out: Path, p_end, q_end, duration: float = 2.0,
                 knots: int = 41) -> Path:
    """A solution.json of a smooth rest-to-rest motion from (zero, the task's start) to
    (p_end, q_end) (no solve: the page only needs a plan to play)."""
    case = case_from_dict(case_data, source=out / "case.yaml")
    system = build_system(case)
    t = np.linspace(0.0, duration, knots)
    u = t / duration
    shape = (3 * u**2 - 2 * u**3, (6 * u - 6 * u**2) / duration, (6 - 12 * u) / duration**2)
    p, pd, pdd = (np.outer(f, p_end) for f in shape)
    q_start = np.asarray(case_data["task"]["start"], dtype=float)
    q, qd, qdd = (np.outer(f, np.asarray(q_end) - q_start) for f in shape)
    q = q + q_start
    out.mkdir(parents=True, exist_ok=True)
    data = {"case": resolved_case(case, system, out), "status": "optimal", "iterations": 0,
            "build_time_s": 0.0, "solve_time_s": 0.0, "t": t, "q": q, "qd": qd, "qdd": qdd,
            "p": p, "pd": pd, "pdd": pdd, "tau": np.zeros_like(q),
            "transcription": {"method": "trapezoidal", "intervals": knots - 1},
            "active_joints": system.active, "passive_coordinates": system.passive}
    (out / "solution.json").write_text(dumps(data))
    return out / "solution.json"


def base_pose(p: np.ndarray) -> pin.SE3:
    """The base's pose from x, y, z, yaw, pitch, roll by hand: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    x, y, z, yaw, pitch, roll = p
    rotation = pin.utils.rotate("z", yaw) @ pin.utils.rotate("y", pitch) @ \
        pin.utils.rotate("x", roll)
    return pin.SE3(rotation, np.array([x, y, z]))


def page_scene(html: Path) -> dict:
    text = html.read_text()
    match = re.search(r'<script type="application/json" id="planner-scene">(.*?)</script>', text,
                      re.S)
    return json.loads(match.group(1))


def count_visuals(urdf: Path) -> int:
    return len(ET.parse(urdf).getroot().findall("link/visual"))


# -- the scene ----------------------------------------------------------------------------------


def test_visuals_sit_where_pinocchio_places_them_on_the_urdf_model(rng):
    case = case_from_dict(arm_case(), source=ARM_DIR / "case.yaml")
    system = build_system(case)
    p, q = rng.uniform(-1, 1, 6), rng.uniform(-2, 2, 3)
    x = system.full_configuration(p, q)
    scene = scene_at(system, case, [0.0], [x], "test")
    # the reference: Pinocchio's geometry placements on the URDF's own (fixed-root) model,
    # carried by the base pose computed by hand
    urdf = pin.buildModelFromUrdf(str(ARM_URDF))
    geometry = pin.buildGeomFromUrdf(urdf, str(ARM_URDF), pin.GeometryType.VISUAL,
                                     package_dirs=[str(DATA), str(ARM_URDF.parent)])
    q_urdf = np.array([q[system.active.index(urdf.names[j])] for j in range(1, urdf.njoints)])
    data, gdata = urdf.createData(), geometry.createData()
    pin.forwardKinematics(urdf, data, q_urdf)
    pin.updateGeometryPlacements(urdf, data, geometry, gdata)
    visuals = [it for it in scene.items if it.kind == "visual"]
    assert [it.name for it in visuals] == [g.name for g in geometry.geometryObjects]
    assert len(visuals) == ARM_VISUALS == count_visuals(ARM_URDF)
    for g, item in enumerate(visuals):
        expected = (base_pose(p) * gdata.oMg[g]).homogeneous
        # measured: 2.2e-16
        np.testing.assert_allclose(scene.poses[0, item.frame] @ item.local, expected,
                                   atol=1e-12, rtol=0)
    assert not scene.warnings


def _stl_vertices(path: Path) -> np.ndarray:
    rows = [line.split()[1:] for line in path.read_text().splitlines()
            if line.strip().startswith("vertex")]
    return np.unique(np.array(rows, dtype=float), axis=0)


def test_meshes_are_the_files_triangles_scaled():
    case = case_from_dict(arm_case(), source=ARM_DIR / "case.yaml")
    parts = scene_parts(build_system(case), case)
    by_name = {it.name: parts.meshes[it.mesh] for it in parts.items}
    wedge, cap = by_name["link1_1"], by_name["link2_1"]  # the STL (scale 1 1.5 2), the OBJ
    expected = _stl_vertices(ARM_DIR / "meshes/wedge.stl") * [1.0, 1.5, 2.0]
    np.testing.assert_allclose(np.unique(wedge.vertices, axis=0), expected, atol=1e-7)
    assert len(wedge.triangles) == 8
    obj = [line.split()[1:] for line in (ARM_DIR / "meshes/cap.obj").read_text().splitlines()
           if line.startswith("v ")]
    np.testing.assert_allclose(np.unique(cap.vertices, axis=0),
                               np.unique(np.array(obj, dtype=float), axis=0), atol=1e-7)
    assert len(cap.triangles) == 6


def _signed_volume(mesh) -> float:
    a, b, c = (mesh.vertices[mesh.triangles[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _closed(mesh) -> bool:
    """Every directed edge once and its reverse once: closed, consistently wound."""
    edges = [(t[i], t[(i + 1) % 3]) for t in mesh.triangles.tolist() for i in range(3)]
    return len(set(edges)) == len(edges) and all((b, a) in set(edges) for a, b in edges)


def test_primitives_are_closed_outward_solids_of_their_size():
    box = box_mesh([0.4, 0.3, 0.2])
    assert _closed(box) and _signed_volume(box) == pytest.approx(0.024, rel=1e-12)
    np.testing.assert_allclose(np.ptp(box.vertices, axis=0), [0.4, 0.3, 0.2])
    n, r, length = 24, 0.03, 0.4
    cylinder = cylinder_mesh(r, length, n)
    assert _closed(cylinder)  # an inscribed n-gon prism: its volume exactly
    assert _signed_volume(cylinder) == pytest.approx(0.5 * n * r**2 * np.sin(2 * np.pi / n)
                                                     * length, rel=1e-12)
    sphere = sphere_mesh(0.04)
    np.testing.assert_allclose(np.linalg.norm(sphere.vertices, axis=1), 0.04, rtol=1e-12)
    assert _closed(sphere)  # inscribed: a little less than the ball (measured: 0.951 of it)
    assert 0.95 < _signed_volume(sphere) / (4 / 3 * np.pi * 0.04**3) < 1.0


def test_links_without_visuals_are_sticks_to_their_children(rng):
    case = case_from_dict(arm_case(), source=ARM_DIR / "case.yaml")
    system = build_system(case)
    x = system.full_configuration(rng.uniform(-1, 1, 6), rng.uniform(-2, 2, 3))
    scene = scene_at(system, case, [0.0], [x], "test")
    sticks = [it for it in scene.items if it.kind == "stick"]
    assert [it.name for it in sticks] == ["link3"]  # the only link without visuals
    data = system.model.createData()
    pin.framesForwardKinematics(system.model, data, x)
    pose = scene.poses[0, sticks[0].frame] @ sticks[0].local
    half = 0.5 * np.ptp(scene.meshes[sticks[0].mesh].vertices[:, 2])
    ends = [pose[:3, :3] @ [0, 0, s * half] + pose[:3, 3] for s in (-1, 1)]
    # measured: 1.1e-16
    np.testing.assert_allclose(ends[0], data.oMi[system.model.getJointId("joint3")].translation,
                               atol=1e-12)
    np.testing.assert_allclose(ends[1], data.oMf[system.frame_id].translation, atol=1e-12)


def _box_inertia(mass: float, sides) -> np.ndarray:
    a, b, c = sides
    return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def test_the_base_body_is_a_box_of_its_inertia_on_the_base_joint(rng):
    body = {"mass": 200.0, "com": [0.1, -0.05, 0.2], "inertia": [20.0, 30.0, 40.0],
            "mount": {"xyz": [0.0, 0.0, 0.5], "rpy": [0.0, 0.3, 0.0]}}
    case = case_from_dict(arm_case(base={"type": "free", "dofs": "spatial", "body": body}),
                          source=ARM_DIR / "case.yaml")
    system = build_system(case)
    x = system.full_configuration(rng.uniform(-1, 1, 6), rng.uniform(-2, 2, 3))
    scene = scene_at(system, case, [0.0], [x], "body")
    (base,) = [it for it in scene.items if it.kind == "base"]
    sides = np.ptp(scene.meshes[base.mesh].vertices, axis=0)
    rotation = base.local[:3, :3]
    # the uniform box of these sides and mass, turned by the placement, has the body's inertia
    np.testing.assert_allclose(rotation @ _box_inertia(200.0, sides) @ rotation.T,
                               np.diag([20.0, 30.0, 40.0]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(base.local[:3, 3], body["com"])
    data = system.model.createData()
    pin.forwardKinematics(system.model, data, x)
    pin.updateFramePlacements(system.model, data)
    body_frame = data.oMf[system.model.getFrameId(system.base_body_frame)]
    np.testing.assert_allclose(scene.poses[0, base.frame], body_frame.homogeneous, atol=1e-12)


def test_without_visuals_the_root_link_is_a_box_of_its_inertia():
    case = case_from_dict({"name": "p3", "model": {"urdf": "../../models/planar_3r_satellite.urdf",
                                                   "base": {"type": "free", "dofs": "planar"},
                                                   "end_effector": "tip"}},
                          source=PROBLEMS / "free_floating/p3.yaml")
    parts = scene_parts(build_system(case), case)
    kinds = [it.kind for it in parts.items]
    assert kinds.count("base") == 1 and kinds.count("stick") == 4 and "visual" not in kinds
    (base,) = [it for it in parts.items if it.kind == "base"]
    sides = np.ptp(parts.meshes[base.mesh].vertices, axis=0)
    # the satellite: 40 kg, 6.67 kg m^2 about each axis (models/planar_3r_satellite.urdf)
    np.testing.assert_allclose(_box_inertia(40.0, sides), 6.67 * np.eye(3), rtol=1e-12)


def test_a_missing_mesh_is_a_box_and_one_warning(tmp_path, capsys, rng):
    copy = tmp_path / "mesh_arm"
    shutil.copytree(ARM_DIR, copy)
    (copy / "meshes/wedge.stl").unlink()
    (copy / "meshes/cap.obj").write_text("this is not a mesh\n")
    urdf = copy / "urdf/mesh_arm.urdf"
    out = tmp_path / "plan"
    solution = write_motion(arm_case(urdf), out, np.zeros(6), [0.5, 0.5, 0.5])
    assert main(["animate", str(solution), "--html"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("planner: warning: 2 visual meshes drawn as boxes")
    assert "link1 (package://mesh_arm/meshes/wedge.stl: not found)" in err[0]
    assert "link2 (../meshes/cap.obj: unreadable)" in err[0]
    kinds = [it["kind"] for it in page_scene(out / "view.html")["items"]]
    assert kinds.count("missing") == 2 and kinds.count("visual") == ARM_VISUALS - 2
    # the dynamics never read the visuals: the same mass matrix as with the meshes in place
    ours = build_system(case_from_dict(arm_case(), source=ARM_DIR / "case.yaml"))
    theirs = build_system(case_from_dict(arm_case(urdf), source=out / "case.yaml"))
    x = ours.full_configuration(rng.uniform(-1, 1, 6), rng.uniform(-2, 2, 3))
    np.testing.assert_array_equal(pin.crba(ours.model, ours.model.createData(), x),
                                  pin.crba(theirs.model, theirs.model.createData(), x))


def test_the_geometry_reads_a_urdf_whatever_its_joint_limits(tmp_path):
    """A revolute joint without <limit> (urdfdom refuses it) does not stop the visuals."""
    copy = tmp_path / "mesh_arm"
    shutil.copytree(ARM_DIR, copy)
    urdf = copy / "urdf/mesh_arm.urdf"
    root = ET.parse(urdf).getroot()
    joint = next(j for j in root.findall("joint") if j.get("name") == "joint1")
    joint.remove(joint.find("limit"))
    ET.ElementTree(root).write(urdf)
    model = pin.buildModelFromUrdf(str(ARM_URDF))  # the same tree, as the system loads it
    geometry, boxes, warnings = load_visuals(urdf, model, [copy.parent])
    assert len(geometry.geometryObjects) == ARM_VISUALS and not boxes and not warnings


def test_a_mesh_with_a_malformed_scale_is_a_box(tmp_path):
    copy = tmp_path / "mesh_arm"
    shutil.copytree(ARM_DIR, copy)
    urdf = copy / "urdf/mesh_arm.urdf"
    urdf.write_text(urdf.read_text().replace('scale="1 1.5 2"', 'scale="1 one-and-a-half 2"'))
    model = pin.buildModelFromUrdf(str(ARM_URDF))
    geometry, boxes, warnings = load_visuals(urdf, model, [copy.parent])
    assert len(geometry.geometryObjects) == ARM_VISUALS and len(boxes) == 1
    assert len(warnings) == 1 and "wedge.stl: unreadable" in warnings[0]


def test_animate_options_are_checked(tmp_path):
    solution = write_motion(arm_case(), tmp_path, np.zeros(6), [0.5, 0.5, 0.5])
    assert main(["animate", str(solution), "--html", "--fps", "0"]) == 2
    assert main(["animate", str(solution), "--keyframes", "k.png", "--keyframe-count", "1"]) == 2
    assert main(["animate", str(solution), "--keyframes", "k.png", "--out", "x.html"]) == 2
    assert not list(tmp_path.glob("*.html")) and not list(tmp_path.glob("*.png"))


def test_keyframes_of_a_solved_plan(tmp_path):
    """End to end on a real solve (P1: no visuals: sticks and the satellite's box)."""
    from PIL import Image

    out = tmp_path / "p1"
    assert main(["solve", str(PROBLEMS / "free_floating/planar_3r.yaml"), "--quiet",
                 "--no-plots", "--out", str(out)]) == 0
    strip = tmp_path / "strip.png"
    assert main(["animate", str(out / "solution.json"), "--keyframes", str(strip),
                 "--keyframe-count", "3"]) == 0
    assert not (out / "view.html").exists() and not (out / "animation.gif").exists()
    image = np.asarray(Image.open(strip).convert("L"), dtype=float)
    width = image.shape[1] // 3
    panels = [image[:, i * width:(i + 1) * width] for i in range(3)]
    assert all((panel < 200).sum() > 200 for panel in panels)  # something drawn in each
    assert np.abs(panels[0] - panels[2]).mean() > 1.0  # the arm moved between t = 0 and T
    assert main(["animate", str(out / "solution.json"), "--html"]) == 0
    page = page_scene(out / "view.html")
    assert page["planar"] and page["duration"] == 5.0  # opens looking down on the x-y plane
    assert sorted({it["kind"] for it in page["items"]}) == ["base", "joint", "stick"]


# -- the page in headless Chromium ----------------------------------------------------------------


def _robot_pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)
    return image[:-40].min(axis=2) < 235  # not the white background (the bar excluded)


def _check_page(html: Path, visuals: int, fragment: bool = False) -> dict:
    binary = chromium_or_skip()
    browser = Browser(binary)
    try:
        browser.open(html)
        stats = browser.evaluate("plannerView.stats()")
        # it opens playing, in real time
        later = "new Promise(done => setTimeout(() => done(plannerView.time()), 400))"
        assert 0.0 < browser.evaluate(later) <= stats["duration"]
        browser.evaluate("plannerView.show('trace', false); plannerView.show('grid', false)")
        browser.evaluate("plannerView.setTime(0)")
        start = _robot_pixels(browser.screenshot())
        browser.evaluate(f"plannerView.setTime({stats['duration']})")
        end = _robot_pixels(browser.screenshot())
        assert browser.problems() == []
        assert set(browser.requests()) == {html.resolve().as_uri()}  # nothing else fetched
        if fragment:
            browser.open(html, "t=0.5")  # a time in the address: paused there
            assert browser.evaluate(later) == 0.5
    finally:
        browser.close()
    assert stats["error"] == 0 and stats["webgl"].startswith("WebGL 2.0")
    assert stats["visuals"] + stats["missing"] == visuals  # one mesh drawn per URDF visual
    assert start.sum() > 2000 and end.sum() > 2000
    # the robot moved: pixels that changed, measured 0.66 (mesh arm), 1.19 (Panda) of its own
    assert (start ^ end).sum() > 0.2 * start.sum()
    assert "http://" not in html.read_text() and "https://" not in html.read_text()
    return stats


def test_the_page_plays_the_mesh_arm_offline(tmp_path, capsys):
    solution = write_motion(arm_case(), tmp_path, [0.1, 0.05, 0.0, 0.3, 0.1, 0.0],
                            [1.5, 0.8, -1.0])
    assert main(["animate", str(solution), "--html", "--out", str(tmp_path / "arm.html")]) == 0
    assert capsys.readouterr().err == ""
    stats = _check_page(tmp_path / "arm.html", count_visuals(ARM_URDF), fragment=True)
    assert stats["missing"] == 0 and stats["items"] == ARM_VISUALS + 2  # + link3's stick, joint


def _panda_urdf() -> Path:
    """example-robot-data's Panda URDF (its meshes by package:// URI)."""
    from planner.model.robots import installed_package, resolve_robot

    if installed_package() is None:
        if os.environ.get("CI") == "true":
            pytest.fail("example-robot-data is not installed (the robots extra installs it)")
        pytest.skip("example-robot-data is not installed")
    return resolve_robot("panda").urdf


def test_the_page_plays_the_panda_with_its_meshes(tmp_path, capsys):
    """model.robot: panda, its fingers locked (the second a mimic of the first)."""
    urdf = _panda_urdf()
    case = {"name": "panda", "model": {"robot": "panda", "base": {"type": "free",
                                                                  "dofs": "spatial"},
                                       "locked_joints": {"panda_finger_joint1": 0.02},
                                       "end_effector": "panda_hand_tcp"},
            "task": {"duration": 2.0, "start": [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8],
                     "goal": [1.2, 0.3, 0.0, -1.2, 0.0, 2.2, 0.0]}}
    solution = write_motion(case, tmp_path, [0.05, 0.0, 0.0, 0.2, 0.0, 0.0],
                            case["task"]["goal"])
    assert main(["animate", str(solution), "--html"]) == 0
    assert capsys.readouterr().err == ""
    stats = _check_page(tmp_path / "view.html", count_visuals(urdf))
    # every triangle of the DAE meshes as Pinocchio loads them, nothing else
    model = pin.buildModelFromUrdf(str(urdf))
    share = urdf.parents[4]  # .../share: holds example-robot-data/robots/panda_description
    geometry = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL,
                                     package_dirs=[str(share)])
    assert stats["items"] == count_visuals(urdf) == 11
    assert stats["triangles"] == sum(g.geometry.num_tris for g in geometry.geometryObjects)
