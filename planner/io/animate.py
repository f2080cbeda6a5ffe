"""Stick-figure animations (GIF): links from Pinocchio's joint placements, the base body as a
box sized from its inertia, the end-effector trace and a clock. Planar models are drawn in
the x-y plane, others in 3D."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from planner.interrupts import atomic_path
from planner.io.scene import plan_configurations, principal_box


class Skeleton:
    """The geometry of a system at a configuration: segments, base box, end effector."""

    def __init__(self, system) -> None:
        self.system = system
        self.model, self.data = system.model, system.model.createData()
        model = self.model
        base = system.base_joint_id
        # the arm's joints: everything below the joint carrying the base body
        self.joints = [j for j in range(base + 1, model.njoints)]
        inertia = model.inertias[base]
        self.box = principal_box(inertia)[0] if inertia.mass > 0 else np.array([0.2, 0.2, 0.2])
        self.box_center = np.asarray(inertia.lever, dtype=float)

    def at(self, p, q) -> dict:
        return self.at_configuration(self.system.full_configuration(p, q))

    def at_configuration(self, x) -> dict:
        s, model, data = self.system, self.model, self.data
        pin.forwardKinematics(model, data, x)
        pin.updateFramePlacements(model, data)
        base = data.oMi[s.base_joint_id]
        segments = []
        for j in self.joints:
            parent = model.parents[j]
            start = base.act(self.box_center) if parent == s.base_joint_id else \
                data.oMi[parent].translation
            segments.append((np.array(start), data.oMi[j].translation.copy()))
        tip = data.oMf[s.frame_id].translation.copy()
        last = self.joints[-1] if self.joints else s.base_joint_id
        frame_joint = model.frames[s.frame_id].parentJoint
        segments.append((data.oMi[frame_joint if frame_joint else last].translation.copy(), tip))
        corners = _box_corners(self.box) + self.box_center
        box = (base.rotation @ corners.T).T + base.translation
        return {"segments": segments, "box": box, "tip": tip,
                "joints": np.array([data.oMi[j].translation for j in self.joints])}

    def is_planar(self, samples: list[dict]) -> bool:
        z = np.concatenate([np.concatenate([s["joints"][:, 2], [s["tip"][2]]])
                            for s in samples])
        axes_z = all(
            abs(abs(self.data.oMi[j].rotation[:, 2] @ np.array([0, 0, 1.0])) - 1) < 1e-9
            for j in self.joints)
        return bool(np.ptp(z) < 1e-9 and axes_z)


def _box_corners(size: np.ndarray) -> np.ndarray:
    half = 0.5 * np.asarray(size)
    return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half


_EDGES = [(0, 1), (0, 2), (0, 4), (1, 3), (1, 5), (2, 3), (2, 6), (3, 7), (4, 5), (4, 6),
          (5, 7), (6, 7)]


def _frames(skeleton, p_of_t, q_of_t, times):
    return [skeleton.at(p, q) for p, q in zip(p_of_t(times), q_of_t(times), strict=True)]


def _limits(samples, planar):
    points = np.vstack([np.vstack([*[seg for pair in s["segments"] for seg in pair], s["box"]])
                        for s in samples])
    lo, hi = points.min(axis=0), points.max(axis=0)
    center, half = 0.5 * (lo + hi), 0.55 * max(np.ptp(points[:, :2 if planar else 3], axis=0))
    return center, max(half, 0.1)


def _draw(ax, sample, trace, planar, title, t):
    ax.cla()
    dims = 2 if planar else 3
    for a, b in sample["segments"]:
        ax.plot(*[[a[i], b[i]] for i in range(dims)], color="tab:blue", lw=3,
                solid_capstyle="round")
    if len(sample["joints"]):
        ax.plot(*[sample["joints"][:, i] for i in range(dims)], "o", color="k", ms=4)
    box = sample["box"]
    if planar:
        outline = box[[0, 2, 6, 4, 0]] if np.ptp(box[:, 2]) > 0 else box[[0, 1, 3, 2, 0]]
        ax.fill(outline[:, 0], outline[:, 1], color="0.75", alpha=0.8)
    else:
        for i, j in _EDGES:
            ax.plot(*[[box[i, k], box[j, k]] for k in range(3)], color="0.5", lw=1)
    if len(trace) > 1:
        tr = np.array(trace)
        ax.plot(*[tr[:, i] for i in range(dims)], color="tab:orange", lw=1)
    ax.set_title(f"{title}\nt = {t:5.2f} s", fontsize=9)


def _render(panels, times, out: Path, fps: float) -> Path:
    """panels: list of (title, skeleton, samples); one GIF frame per time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    planar = all(sk.is_planar(samples) for _, sk, samples in panels)
    fig = plt.figure(figsize=(4.2 * len(panels), 4.2))
    axes = [fig.add_subplot(1, len(panels), i + 1, **({} if planar else {"projection": "3d"}))
            for i in range(len(panels))]
    limits = [_limits(samples, planar) for _, _, samples in panels]
    traces = [[] for _ in panels]

    def frame(k):
        for i, (title, _, samples) in enumerate(panels):
            traces[i].append(samples[k]["tip"])
            _draw(axes[i], samples[k], traces[i], planar, title, times[k])
            center, half = limits[i]
            axes[i].set_xlim(center[0] - half, center[0] + half)
            axes[i].set_ylim(center[1] - half, center[1] + half)
            if planar:
                axes[i].set_aspect("equal")
                axes[i].set_xlabel("x [m]", fontsize=8)
                axes[i].set_ylabel("y [m]", fontsize=8)
            else:
                axes[i].set_zlim(center[2] - half, center[2] + half)
        return []

    fig.subplots_adjust(left=0.1, right=0.97, wspace=0.3)
    animation = FuncAnimation(fig, frame, frames=len(times), blit=False)
    try:
        with atomic_path(out) as temporary:  # a temporary sibling, renamed into place
            animation.save(temporary, writer=PillowWriter(fps=fps))
    finally:
        plt.close(fig)
    return out


def gif_frames(duration: float, fps: float) -> tuple[np.ndarray, float]:
    """Frame times over [0, duration] and the GIF's frame rate: a GIF holds each frame's time
    in whole centiseconds (15 fps's 66.7 ms was stored as 60: the motion played 10% fast), so
    the rate is the nearest whole-centisecond one and the frames are spread over the motion
    at about that rate (real time to within half a frame)."""
    centiseconds = max(1, round(100.0 / fps))
    rate = 100.0 / centiseconds
    return np.linspace(0.0, duration, max(2, round(duration * rate) + 1)), rate


def animate_plan(plan, out: str | Path, fps: float = 15.0) -> Path:
    """The planned motion (active and passive coordinates through the scheme's interpolant)."""
    times, fps = gif_frames(plan.duration, fps)
    skeleton = Skeleton(plan.system)
    samples = [skeleton.at_configuration(x) for x in plan_configurations(plan, times)]
    return _render([(f"{plan.system.name} ({plan.status})", skeleton, samples)], times,
                   Path(out), fps)


def animate_comparison(comparison, out: str | Path, fps: float = 15.0) -> Path:
    """The replayed motions of ``planner compare`` side by side (each with its ``label``)."""
    times, fps = gif_frames(comparison.plan.duration, fps)
    panels = []
    for motion in comparison.motions.values():
        fine = motion.replay.fine
        skeleton = Skeleton(comparison.system)

        def interp(values, fine=fine):
            return lambda t: np.column_stack([np.interp(t, fine["t"], values[:, j])
                                              for j in range(values.shape[1])]) \
                if values.shape[1] else np.zeros((len(t), 0))

        samples = _frames(skeleton, interp(fine["p"]), interp(fine["q"]), times)
        panels.append((motion.label, skeleton, samples))
    return _render(panels, times, Path(out), fps)
