"""A PNG strip of keyframes of a 3D scene (``planner animate --keyframes``): the scene of
``planner.io.scene`` at a few evenly spaced times, side by side, drawn by matplotlib (no browser
needed), from the same viewpoint as the HTML page opens with. Large meshes are simplified by
vertex clustering for the drawing (a thumbnail needs no 20,000-triangle link)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.interrupts import atomic_path
from planner.io.scene import Mesh, Scene

TRIANGLES_PER_MESH = 1500  # above this a mesh is clustered for the strip
CELLS_ACROSS = 60  # clustering grid: cells across the mesh's largest extent


def cluster(mesh: Mesh, cells: int = CELLS_ACROSS) -> Mesh:
    """The mesh with vertices merged per grid cell (at the cell's mean) and the triangles that
    collapse dropped."""
    if len(mesh.triangles) <= TRIANGLES_PER_MESH:
        return mesh
    lo = mesh.vertices.min(axis=0)
    size = max(float(np.ptp(mesh.vertices, axis=0).max()), 1e-12) / cells
    keys = np.floor((mesh.vertices - lo) / size).astype(np.int64)
    _, index, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    index = index.reshape(-1)
    vertices = np.zeros((len(counts), 3))
    np.add.at(vertices, index, mesh.vertices)
    triangles = index[mesh.triangles]
    keep = (triangles[:, 0] != triangles[:, 1]) & (triangles[:, 1] != triangles[:, 2]) & \
        (triangles[:, 0] != triangles[:, 2])
    return Mesh(vertices / counts[:, None], np.unique(triangles[keep], axis=0))


BASE_ALPHA = 0.3  # the base body's box in the strip


def view_angles(scene: Scene) -> tuple[float, float]:
    """(elevation, azimuth) in degrees: the page's opening view."""
    return (63.0, -90.0) if scene.is_planar() else (20.0, 34.0)


def _panel(ax, scene: Scene, meshes: list[Mesh], k: int, angles) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    elevation, azimuth = np.radians(angles)
    toward_eye = np.array([np.cos(elevation) * np.cos(azimuth),
                           np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
    faces, colors, base_faces = [], [], []
    for item in scene.items:
        mesh = meshes[item.mesh]
        pose = scene.poses[k, item.frame] @ item.local
        corners = (mesh.vertices @ pose[:3, :3].T + pose[:3, 3])[mesh.triangles]
        normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
        light = 0.35 + 0.65 * np.abs(normals @ toward_eye)
        shaded = np.clip(np.outer(light, item.color[:3]), 0.0, 1.0)
        if item.kind == "base":  # translucent: matplotlib sorts whole faces by depth, and the
            base_faces.append((corners, shaded))  # big box's faces hid the arm on it
        else:
            faces.append(corners)
            colors.append(shaded)
    for corners, shaded in base_faces:
        ax.add_collection3d(Poly3DCollection(corners, linewidths=0, facecolors=shaded,
                                             alpha=BASE_ALPHA))
    if faces:
        ax.add_collection3d(Poly3DCollection(np.concatenate(faces), linewidths=0,
                                             facecolors=np.concatenate(colors)))
    ax.plot(*scene.trace.T, color=(0.95, 0.75, 0.55), lw=0.8)
    ax.plot(*scene.trace[:k + 1].T, color=(0.9, 0.4, 0.0), lw=1.5)
    ax.set_title(f"t = {scene.times[k]:.2f} s", fontsize=9)


def write_keyframes(scene: Scene, out: str | Path, count: int = 4) -> Path:
    """Write the strip of ``count`` keyframes (t = 0 ... T) as a PNG, atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lo, hi = scene.extent()
    center, half = 0.5 * (lo + hi), max(0.5 * float(np.ptp(np.vstack([lo, hi]), axis=0).max()),
                                        0.05)
    meshes = [cluster(mesh) for mesh in scene.meshes]
    angles = view_angles(scene)
    samples = np.round(np.linspace(0, len(scene.times) - 1, count)).astype(int)
    fig = plt.figure(figsize=(2.6 * count, 2.9))
    try:
        for i, k in enumerate(samples):
            ax = fig.add_subplot(1, count, i + 1, projection="3d")
            _panel(ax, scene, meshes, int(k), angles)
            ax.set(xlim=(center[0] - half, center[0] + half),
                   ylim=(center[1] - half, center[1] + half),
                   zlim=(center[2] - half, center[2] + half))
            ax.set_box_aspect((1, 1, 1), zoom=1.3)
            ax.view_init(*angles)
            ax.set_axis_off()
        fig.text(0.01, 0.01, scene.title, fontsize=9, color="0.3")
        fig.subplots_adjust(left=0, right=1, bottom=0, top=0.9, wspace=0)
        with atomic_path(Path(out)) as temporary:
            fig.savefig(temporary, format="png", dpi=110, bbox_inches="tight", pad_inches=0.05)
    finally:
        plt.close(fig)
    return Path(out)
