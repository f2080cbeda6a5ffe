"""The robot's 3D scene along a plan: triangle meshes attached to named frames, the frames'
poses at sampled times, and the end-effector trace (for ``planner animate --html`` and the
keyframe strip).

Each URDF visual is placed by the name of its link: its pose is the system's
``oMf[frame of that name]`` times the visual's placement relative to that link in the URDF's own
model (Pinocchio's ``buildGeomFromUrdf``, VISUAL). So it does not matter how the system model
was assembled (virtual base joints, locked joints, a mounted base body): frames keep their
names. Meshes (STL, DAE, OBJ...) are read by Pinocchio's mesh loader (coal/assimp), primitives
are tessellated here. A mesh that cannot be found or read is drawn as a box and reported in
``Scene.warnings``; it never touches the dynamics. Links without visuals are drawn as sticks
from their origin to their children's joints; the base is the case's ``model.base.body`` (a box
sized from its inertia) when there is one, else the root link (its visuals, or a box sized
from its inertia).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from planner.model.robots import resolve_uri, search_dirs
from planner.model.urdf import load_urdf

MISSING_SIDE = 0.05  # m: the box drawn for a mesh that cannot be resolved
COLORS = {"stick": (0.27, 0.51, 0.71, 1.0), "missing": (0.9, 0.35, 0.2, 1.0),
          "base": (0.72, 0.72, 0.75, 1.0), "joint": (0.2, 0.2, 0.2, 1.0)}


@dataclass
class Mesh:
    vertices: np.ndarray  # (V, 3)
    triangles: np.ndarray  # (T, 3) vertex indices


@dataclass
class Item:
    """One drawn mesh: ``kind`` is visual (a URDF visual), missing (a URDF visual whose mesh
    could not be loaded: a box), stick or joint (a link without visuals), base (the base body)."""

    kind: str
    name: str
    frame: int  # index into Scene.frames
    local: np.ndarray  # 4x4 placement in that frame
    mesh: int  # index into Scene.meshes
    color: tuple[float, float, float, float]


@dataclass
class Scene:
    title: str
    times: np.ndarray  # (K,)
    frames: list[str]
    poses: np.ndarray  # (K, F, 4, 4) world poses of the frames
    items: list[Item]
    meshes: list[Mesh]
    trace: np.ndarray  # (K, 3) end-effector positions
    warnings: list[str] = field(default_factory=list)

    def world_vertices(self, k: int, item: Item) -> np.ndarray:
        """The item's vertices in the world at sample k."""
        pose = self.poses[k, item.frame] @ item.local
        return self.meshes[item.mesh].vertices @ pose[:3, :3].T + pose[:3, 3]

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper corners of a box around everything drawn over the whole motion."""
        points = [self.trace]
        for k in np.unique(np.linspace(0, len(self.times) - 1, 25).astype(int)):
            for item in self.items:
                vertices = self.meshes[item.mesh].vertices
                corners = _box_corners(vertices.min(axis=0), vertices.max(axis=0))
                pose = self.poses[k, item.frame] @ item.local
                points.append(corners @ pose[:3, :3].T + pose[:3, 3])
        points = np.vstack(points)
        return points.min(axis=0), points.max(axis=0)

    def bounds(self) -> tuple[np.ndarray, float]:
        """Centre and radius of a sphere around everything drawn over the whole motion."""
        lo, hi = self.extent()
        return 0.5 * (lo + hi), max(0.5 * float(np.linalg.norm(hi - lo)), 0.05)

    def is_planar(self) -> bool:
        """Whether everything moves in a plane z = const (then the view looks from above)."""
        _, radius = self.bounds()
        return bool(np.ptp(self.poses[:, :, 2, 3]) < 1e-9 * max(radius, 1.0)
                    and np.allclose(self.poses[:, :, 2, 2], 1.0, atol=1e-9))


def package_dirs(system) -> list[Path]:
    """Where ``package://`` URIs are looked up: as for the model (``robots.search_dirs`` of the
    case's ``model.package_dirs`` and its robot's package), then the URDF's ancestor folders."""
    return [*search_dirs(system.package_dirs), *Path(system.urdf_path).resolve().parents]


def _loadable(path: Path, scale: str | None, loader) -> bool:
    try:
        factors = np.array([float(s) for s in scale.split()]) if scale else np.ones(3)
        mesh = loader.load(str(path), factors if factors.size == 3 else np.ones(3))
    except (RuntimeError, ValueError):
        return False
    return mesh.num_tris > 0


def _resolved_urdf(urdf_path: Path, dirs: list[Path], loader) -> tuple[str, set, list[str]]:
    """The URDF text with every visual mesh given by its absolute path, or replaced by a box
    when it cannot be found or read; the (link, visual index) of those boxes and a note each."""
    root = ET.parse(urdf_path).getroot()
    missing, notes = set(), []
    for link in root.iter("link"):
        for index, visual in enumerate(link.findall("visual")):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            uri = mesh.get("filename", "")
            path = resolve_uri(uri, urdf_path, dirs)
            if path is not None and _loadable(path, mesh.get("scale"), loader):
                mesh.set("filename", str(path))
                continue
            geometry = visual.find("geometry")
            geometry.remove(mesh)
            ET.SubElement(geometry, "box", size=" ".join([str(MISSING_SIDE)] * 3))
            missing.add((link.get("name"), index))
            notes.append(f"{link.get('name')} ({uri}: {'unreadable' if path else 'not found'})")
    for joint in root.iter("joint"):  # urdfdom refuses these without a limit; the geometry
        if joint.get("type") in ("revolute", "prismatic") and joint.find("limit") is None:
            ET.SubElement(joint, "limit", effort="0", velocity="0")  # does not need one
    return ET.tostring(root, encoding="unicode"), missing, notes


def load_visuals(urdf_path: Path, urdf: pin.Model, dirs: list[Path]):
    """Pinocchio's VISUAL geometry of the URDF (on its own model), the visuals drawn as boxes
    (by geometry object index) and the warnings."""
    loader = pin.coal.CachedMeshLoader()
    text, missing, notes = _resolved_urdf(urdf_path, dirs, loader)
    geometry = pin.buildGeomFromUrdfString(urdf, text, pin.GeometryType.VISUAL, None,
                                           [str(d) for d in dirs], loader)
    seen: dict[str, int] = {}
    boxes = set()
    for g, obj in enumerate(geometry.geometryObjects):
        link = urdf.frames[obj.parentFrame].name
        if (link, seen.get(link, 0)) in missing:
            boxes.add(g)
        seen[link] = seen.get(link, 0) + 1
    warnings = []
    if notes:
        warnings.append(f"{len(notes)} visual mesh{'es' if len(notes) > 1 else ''} drawn as "
                        f"{'boxes' if len(notes) > 1 else 'a box'}: {', '.join(notes)}")
    return geometry, boxes, warnings


# -- tessellation -------------------------------------------------------------------------------


def _box_corners(lo, hi) -> np.ndarray:
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


def box_mesh(sides) -> Mesh:
    half = 0.5 * np.asarray(sides, dtype=float)
    vertices = _box_corners(-half, half)
    # corners indexed by bits (x, y, z) = (4, 2, 1); two triangles a face, outward
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    triangles = [t for a, b, c, d in faces for t in ((a, b, c), (a, c, d))]
    return Mesh(vertices, np.array(triangles))


def cylinder_mesh(radius: float, length: float, segments: int = 24) -> Mesh:
    """A closed cylinder along z, centred at the origin."""
    angle = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    half = 0.5 * length
    vertices = np.vstack([np.column_stack([ring, np.full(segments, -half)]),
                          np.column_stack([ring, np.full(segments, half)]),
                          [[0, 0, -half], [0, 0, half]]])
    i = np.arange(segments)
    j = (i + 1) % segments
    bottom, top = 2 * segments, 2 * segments + 1
    triangles = np.vstack([np.column_stack([i, j, j + segments]),
                           np.column_stack([i, j + segments, i + segments]),
                           np.column_stack([np.full(segments, bottom), j, i]),
                           np.column_stack([np.full(segments, top), i + segments,
                                            j + segments])])
    return Mesh(vertices, triangles)


def sphere_mesh(radius: float, rings: int = 10, segments: int = 16) -> Mesh:
    """A UV sphere: two poles and rings - 1 parallels of ``segments`` vertices."""
    polar = np.linspace(0.0, np.pi, rings + 1)[1:-1]
    angle = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    p, a = np.meshgrid(polar, angle, indexing="ij")
    ring_vertices = np.column_stack([(np.sin(p) * np.cos(a)).ravel(),
                                     (np.sin(p) * np.sin(a)).ravel(), np.cos(p).ravel()])
    vertices = radius * np.vstack([[0, 0, 1.0], ring_vertices, [0, 0, -1.0]])
    north, south = 0, len(vertices) - 1
    s = np.arange(segments)
    t = (s + 1) % segments
    caps = [np.column_stack([np.full(segments, north), 1 + s, 1 + t]),
            np.column_stack([np.full(segments, south), south - segments + t,
                             south - segments + s])]
    bands = []
    for r in range(rings - 2):
        v00, v01 = 1 + r * segments + s, 1 + r * segments + t
        v10, v11 = v00 + segments, v01 + segments
        bands += [np.column_stack([v00, v10, v11]), np.column_stack([v00, v11, v01])]
    return Mesh(vertices, np.vstack(caps + bands))


def geometry_mesh(geometry) -> Mesh:
    """Triangles of a coal geometry: meshes as loaded, primitives tessellated, anything else
    as its bounding box."""
    kind = type(geometry).__name__
    if kind.startswith("BVHModel") or kind.startswith("Convex"):
        triangles = [geometry.tri_indices(i) for i in range(geometry.num_tris)] \
            if hasattr(geometry, "tri_indices") else []
        return Mesh(np.asarray(geometry.vertices(), dtype=float).reshape(-1, 3),
                    np.array([[t[0], t[1], t[2]] for t in triangles], dtype=np.int64)
                    .reshape(-1, 3))
    if kind == "Box":
        return box_mesh(2.0 * np.asarray(geometry.halfSide))
    if kind == "Cylinder":
        return cylinder_mesh(geometry.radius, 2.0 * geometry.halfLength)
    if kind == "Sphere":
        return sphere_mesh(geometry.radius)
    if kind == "Capsule":
        body = cylinder_mesh(geometry.radius, 2.0 * geometry.halfLength)
        return merge([body, translated(sphere_mesh(geometry.radius), [0, 0, geometry.halfLength]),
                      translated(sphere_mesh(geometry.radius), [0, 0, -geometry.halfLength])])
    geometry.computeLocalAABB()
    box = geometry.aabb_local
    lo, hi = np.asarray(box.min_), np.asarray(box.max_)
    return translated(box_mesh(hi - lo), 0.5 * (lo + hi))


def translated(mesh: Mesh, offset) -> Mesh:
    return Mesh(mesh.vertices + np.asarray(offset, dtype=float), mesh.triangles)


def merge(meshes: list[Mesh]) -> Mesh:
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
    return Mesh(np.vstack([m.vertices for m in meshes]),
                np.vstack([m.triangles + o for m, o in zip(meshes, offsets, strict=True)]))


def segment_placement(a, b) -> np.ndarray:
    """The 4x4 placement that takes a z-axis segment centred at the origin onto a -> b."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    axis = (b - a) / np.linalg.norm(b - a)
    helper = np.array([1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, axis)
    x /= np.linalg.norm(x)
    placement = np.eye(4)
    placement[:3, :3] = np.column_stack([x, np.cross(axis, x), axis])
    placement[:3, 3] = 0.5 * (a + b)
    return placement


def principal_box(inertia: pin.Inertia) -> tuple[np.ndarray, np.ndarray]:
    """Sides of the uniform box with this mass and rotational inertia (about the COM), and its
    4x4 placement (at the COM, along the principal axes) in the inertia's frame."""
    moments, axes = np.linalg.eigh(np.asarray(inertia.inertia, dtype=float))
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1.0
    total = moments.sum()
    sides = np.sqrt(np.maximum(6.0 * (total - 2 * moments) / max(inertia.mass, 1e-12), 1e-4))
    placement = np.eye(4)
    placement[:3, :3], placement[:3, 3] = axes, np.asarray(inertia.lever, dtype=float)
    return np.clip(sides, 0.05, None), placement


# -- the scene ----------------------------------------------------------------------------------


class _Frames:
    """The frames items hang on: system frames by name, or the joint carrying the base body."""

    def __init__(self, model: pin.Model) -> None:
        self.model, self.names, self.refs = model, [], []

    def named(self, name: str, kind) -> int | None:
        model = self.model
        if model.existFrame(name, kind):
            fid = model.getFrameId(name, kind)
        elif model.existFrame(name):
            fid = model.getFrameId(name)
        else:
            return None
        return self._add(name, ("frame", fid))

    def joint(self, jid: int) -> int:
        return self._add(f"joint:{self.model.names[jid]}", ("joint", jid))

    def _add(self, name: str, ref) -> int:
        if ref not in self.refs:
            self.names.append(name)
            self.refs.append(ref)
        return self.refs.index(ref)

    def poses(self, data: pin.Data) -> np.ndarray:
        return np.array([(data.oMf[i] if kind == "frame" else data.oMi[i]).homogeneous
                         for kind, i in self.refs])


@dataclass
class _Parts:
    frames: _Frames
    items: list = field(default_factory=list)
    meshes: list = field(default_factory=list)
    keys: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)

    def mesh(self, key, make) -> int:
        if key is None or key not in self.keys:
            self.meshes.append(make())
            if key is None:
                return len(self.meshes) - 1
            self.keys[key] = len(self.meshes) - 1
        return self.keys[key]


def _link_frame(urdf: pin.Model, joint: int):
    """The URDF's first link (BODY frame) on a joint."""
    return next((f for f in urdf.frames if f.type == pin.FrameType.BODY and f.parentJoint == joint),
                None)


def _visual_items(parts: _Parts, urdf: pin.Model, geometry, boxes: set) -> None:
    for g, obj in enumerate(geometry.geometryObjects):
        link = urdf.frames[obj.parentFrame]
        frame = parts.frames.named(link.name, link.type)
        if frame is None:
            parts.warnings.append(f"no frame '{link.name}' in the system model: "
                                  f"visual {obj.name} not drawn")
            continue
        local = (link.placement.inverse() * obj.placement).homogeneous
        is_file = type(obj.geometry).__name__.startswith("BVHModel")
        key = ("mesh", obj.meshPath, tuple(obj.meshScale)) if is_file else None
        mesh = parts.mesh(key, lambda obj=obj: geometry_mesh(obj.geometry))
        missing = g in boxes
        color = COLORS["missing"] if missing else tuple(float(c) for c in obj.meshColor)
        parts.items.append(Item("missing" if missing else "visual", obj.name, frame, local,
                                mesh, color))


def _stick_ends(urdf: pin.Model, joint: int, tip_name: str) -> list[np.ndarray]:
    """Points (in the joint's frame) a link without visuals reaches: its children's joints and
    the operational frame."""
    ends = [urdf.jointPlacements[k].translation for k in range(1, urdf.njoints)
            if urdf.parents[k] == joint]
    ends += [f.placement.translation for f in urdf.frames
             if f.name == tip_name and f.parentJoint == joint]
    return [np.array(e) for e in ends if np.linalg.norm(e) > 1e-9]


def _stick_items(parts: _Parts, urdf: pin.Model, drawn: set, tip_name: str) -> None:
    bare = [j for j in range(urdf.njoints) if j not in drawn]
    lengths = [np.linalg.norm(e) for j in range(urdf.njoints)
               for e in _stick_ends(urdf, j, tip_name)]
    radius = float(np.clip(0.04 * np.median(lengths), 0.004, 0.05)) if lengths else 0.02
    for j in bare:
        link = _link_frame(urdf, j)
        frame = None if link is None else parts.frames.named(link.name, link.type)
        if frame is None:
            continue
        into_link = link.placement.inverse().homogeneous
        joint_mesh = parts.mesh(("joint", radius), lambda: sphere_mesh(1.5 * radius))
        if j > 0:
            parts.items.append(Item("joint", link.name, frame, into_link, joint_mesh,
                                    COLORS["joint"]))
        for end in _stick_ends(urdf, j, tip_name):
            length = float(np.linalg.norm(end))
            mesh = parts.mesh(("stick", radius, length),
                              lambda length=length: cylinder_mesh(radius, length, 16))
            parts.items.append(Item("stick", link.name, frame,
                                    into_link @ segment_placement(np.zeros(3), end), mesh,
                                    COLORS["stick"]))


def _inertia_matrix(value) -> np.ndarray:
    value = np.asarray(value, dtype=float)
    return value * np.eye(3) if value.ndim == 0 else np.diag(value) if value.ndim == 1 else value


def _base_items(parts: _Parts, system, case, urdf: pin.Model, drawn: set) -> None:
    body = case.model.base.body
    if body is not None:
        inertia = pin.Inertia(float(body.mass), np.asarray(body.com, dtype=float).reshape(3),
                              _inertia_matrix(body.inertia))
        frame, into = parts.frames.joint(system.base_joint_id), np.eye(4)
    elif 0 not in drawn and urdf.inertias[0].mass > 0:
        inertia, link = urdf.inertias[0], _link_frame(urdf, 0)
        frame = parts.frames.named(link.name, link.type)
        into = link.placement.inverse().homogeneous
    else:
        return
    sides, placement = principal_box(inertia)
    parts.items.append(Item("base", "base body", frame, into @ placement,
                            parts.mesh(None, lambda: box_mesh(sides)), COLORS["base"]))


def scene_parts(system, case) -> _Parts:
    """The items of a system (frames by name), their meshes and the warnings."""
    urdf = load_urdf(Path(system.urdf_path), file=case.label)
    geometry, boxes, warnings = load_visuals(Path(system.urdf_path), urdf,
                                             package_dirs(system))
    parts = _Parts(_Frames(system.model), warnings=warnings)
    _visual_items(parts, urdf, geometry, boxes)
    drawn = {obj.parentJoint for obj in geometry.geometryObjects}
    _stick_items(parts, urdf, drawn, system.frame)
    _base_items(parts, system, case, urdf, drawn)
    return parts


def scene_at(system, case, times, configurations, title: str) -> Scene:
    """The scene at the system's configurations (model-ordered rows) at these times."""
    parts = scene_parts(system, case)
    model = system.model
    data = model.createData()
    poses, trace = [], []
    for x in np.asarray(configurations, dtype=float):
        pin.forwardKinematics(model, data, x)
        pin.updateFramePlacements(model, data)
        poses.append(parts.frames.poses(data))
        trace.append(data.oMf[system.frame_id].translation.copy())
    return Scene(title=title, times=np.asarray(times, dtype=float), frames=parts.frames.names,
                 poses=np.array(poses).reshape(len(times), len(parts.frames.names), 4, 4),
                 items=parts.items, meshes=parts.meshes, trace=np.array(trace),
                 warnings=parts.warnings)


def sample_times(duration: float, fps: float) -> np.ndarray:
    """``fps`` samples a second over [0, duration], both ends included."""
    return np.linspace(0.0, duration, max(2, int(duration * fps) + 1))


def plan_configurations(plan, times: np.ndarray) -> np.ndarray:
    """The plan's model-ordered configurations at these times (the scheme's interpolant)."""
    system = plan.system
    return np.array([system.full_configuration(p, q) for p, q in
                     zip(plan.sample("p", times), plan.sample("q", times), strict=True)])


def plan_scene(plan, fps: float) -> Scene:
    """The scene along a plan, sampled ``fps`` times a second (the plan's interpolant)."""
    times = sample_times(plan.duration, fps)
    return scene_at(plan.system, plan.case, times, plan_configurations(plan, times),
                    f"{plan.system.name} ({plan.status})")
