"""PNG figures of a plan and its replay (matplotlib, headless). Each figure is written to a
temporary sibling and renamed into place; a new folder of figures appears complete or not at all
(``planner.interrupts``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.interrupts import atomic_path, staged_directory
from planner.model.numeric import NumericDynamics


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _positive(values: np.ndarray) -> np.ndarray:
    """Values for a log axis: exact zeros (e.g. at t = 0) are left out."""
    values = np.asarray(values, dtype=float)
    return np.where(values > 0, values, np.nan)


def finish(fig, path: Path) -> Path:
    """Lay out, save (atomically: a temporary sibling renamed into place) and close a figure."""
    fig.tight_layout()
    try:
        with atomic_path(path) as temporary:
            fig.savefig(temporary, dpi=110)
    finally:
        pyplot().close(fig)
    return Path(path)


def plot_plan(plan, out_dir: str | Path) -> list[Path]:
    """coordinates.png, torques.png, reaction.png, passive_energy.png, replay.png."""
    with staged_directory(out_dir) as stage:
        paths = _plan_figures(plan, stage.path)
    return [stage.final(path) for path in paths]


def _plan_figures(plan, out: Path) -> list[Path]:
    plt = pyplot()
    system, replay = plan.system, plan.replay
    t = np.linspace(0.0, plan.duration, 400)
    paths = [_plot_coordinates(plan, t, out / "coordinates.png")]

    fig, ax = plt.subplots(figsize=(8, 3.2))
    tau = plan.sample("tau", t)
    for j, name in enumerate(system.active):
        ax.plot(t, tau[:, j], label=name)
    limit = plan.problem.torque_limit
    for value in np.unique(limit[np.isfinite(limit)]):
        ax.axhline(value, color="0.6", ls=":", lw=0.8)
        ax.axhline(-value, color="0.6", ls=":", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("joint torque")
    ax.legend(fontsize=7, ncol=3)
    paths.append(finish(fig, out / "torques.png"))

    if replay is not None:
        fine = replay.fine
        fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        for j, label in enumerate(("fx", "fy", "fz")):
            axes[0].plot(fine["t"], fine["wrench"][:, j], label=label)
        for j, label in enumerate(("mx", "my", "mz")):
            axes[1].plot(fine["t"], fine["wrench"][:, 3 + j], label=label)
        axes[0].set_ylabel("force on base [N]")
        axes[1].set_ylabel("moment on base [N m]")
        axes[1].set_xlabel("t [s]")
        axes[0].set_title(f"reaction on the base ({system.base_body_frame} frame), replayed")
        for a in axes:
            a.legend(fontsize=7, ncol=3)
        paths.append(finish(fig, out / "reaction.png"))

    if replay is not None and system.m:
        if replay.p_equilibrium is not None:  # a free base under gravity has none
            paths.append(plot_passive_energy(plan, out / "passive_energy.png"))
        paths.append(plot_replay(plan, out / "replay.png"))
    return paths


def _plot_coordinates(plan, t: np.ndarray, path: Path) -> Path:
    """The planned active and passive coordinates through the plan's interpolant."""
    plt, system = pyplot(), plan.system
    rows = 2 if system.m else 1
    fig, axes = plt.subplots(rows, 1, figsize=(8, 3.2 * rows), sharex=True, squeeze=False)
    ax = axes[0, 0]
    q = plan.sample("q", t)
    for j, name in enumerate(system.active):
        ax.plot(t, q[:, j], label=name)
    ax.set_ylabel("active q")
    ax.legend(fontsize=7, ncol=3)
    ax.set_title(f"{system.name}: planned motion ({plan.status})")
    if system.m:
        ax = axes[1, 0]
        p = plan.sample("p", t)
        for j, name in enumerate(system.passive):
            ax.plot(t, p[:, j], label=name)
        ax.set_ylabel("passive p (plan)")
        ax.legend(fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("t [s]")
    return finish(fig, path)


def passive_energy_trace(plan) -> tuple[np.ndarray, np.ndarray]:
    """Passive energy about the final equilibrium (arm at q(t)), replayed, motion then hold."""
    replay, dyn = plan.replay, NumericDynamics(plan.system)
    fine, p_eq = replay.fine, replay.p_equilibrium
    during = [dyn.passive_energy(fine["p"][i], fine["pd"][i], fine["q"][i], p_eq)
              for i in range(len(fine["t"]))]
    t = np.concatenate([fine["t"], replay.hold.get("t", [])])
    energy = np.concatenate([during, replay.hold.get("energy", [])])
    return t, energy


def plot_passive_energy(plan, path: Path) -> Path:
    plt = pyplot()
    t, energy = passive_energy_trace(plan)
    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.plot(t, _positive(energy), label="replay")
    ax.axvline(plan.duration, color="0.5", ls="--", lw=0.8, label="stop")
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("passive energy [J]")
    ax.set_title("passive energy about the final equilibrium (arm held still after the stop)")
    ax.legend(fontsize=7)
    return finish(fig, path)


def plot_replay(plan, path: Path) -> Path:
    plt = pyplot()
    system, replay = plan.system, plan.replay
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    plan_p = plan.knots("p")
    for j, name in enumerate(system.passive):
        line, = axes[0].plot(replay.fine["t"], replay.fine["p"][:, j], label=f"{name} replay")
        axes[0].plot(plan.trajectory.t, plan_p[:, j], "o", ms=2.5, color=line.get_color())
        axes[1].semilogy(plan.trajectory.t, _positive(np.abs(replay.p[:, j] - plan_p[:, j])),
                         color=line.get_color(), label=name)
    if replay.hold:
        for j in range(system.m):
            axes[0].plot(replay.hold["t"], replay.hold["p"][:, j], color="0.6", lw=0.8)
    tolerance = plan.problem.settings.replay_tolerance
    axes[1].axhline(tolerance, color="r", ls=":", lw=0.8, label="replay tolerance")
    axes[0].set_ylabel("passive p (dots: plan)")
    axes[1].set_ylabel("|replay - plan|")
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"independent replay: max deviation {replay.deviation:.2e}")
    axes[0].legend(fontsize=7, ncol=3)
    axes[1].legend(fontsize=7, ncol=3)
    return finish(fig, path)


STYLES = {"reactionless": dict(color="tab:green", ls="--"),
          "optimized": dict(color="tab:blue", ls="-"),
          "baseline": dict(color="tab:red", ls=":")}


def plot_comparison(comparison, out_dir: str | Path) -> dict[str, Path]:
    """Overlays of the three motions (each with its ``label``): joint paths, passive
    coordinates, residual vibration."""
    with staged_directory(out_dir) as stage:
        paths = _comparison_figures(comparison, stage.path)
    return {key: stage.final(path) for key, path in paths.items()}


def _comparison_figures(comparison, out: Path) -> dict[str, Path]:
    plt = pyplot()
    system, motions = comparison.system, comparison.motions
    paths = {}

    n = system.n
    cols = 3 if n > 4 else (2 if n > 1 else 1)
    rows = int(np.ceil(n / cols)) + (1 if n == 2 else 0)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.6 * rows), squeeze=False)
    for j, name in enumerate(system.active):
        ax = axes.flat[j]
        for key, motion in motions.items():
            ax.plot(motion.replay.fine["t"], motion.replay.fine["q"][:, j], label=motion.label,
                    **STYLES[key])
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("t [s]", fontsize=8)
    if n == 2:  # the joint-space path itself
        ax = axes.flat[2]
        for key, motion in motions.items():
            q = motion.replay.fine["q"]
            ax.plot(q[:, 0], q[:, 1], label=motion.label, **STYLES[key])
        ax.set_xlabel(system.active[0], fontsize=8)
        ax.set_ylabel(system.active[1], fontsize=8)
        ax.set_title("joint-space path", fontsize=9)
    for ax in axes.flat[n + (1 if n == 2 else 0):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"{system.name}: joint motions")
    paths["joints"] = finish(fig, out / "comparison_joints.png")

    if system.m:
        paths.update(_plot_passive_comparison(comparison, out))
    return paths


def _plot_passive_comparison(comparison, out: Path) -> dict[str, Path]:
    """The three motions' passive coordinates and residual vibration energy, replayed."""
    plt = pyplot()
    system, motions = comparison.system, comparison.motions
    paths = {}
    m = system.m
    cols = 3 if m > 4 else (2 if m > 1 else 1)
    rows = int(np.ceil(m / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.6 * rows), squeeze=False)
    for i, name in enumerate(system.passive):
        ax = axes.flat[i]
        for key, motion in motions.items():
            r = motion.replay
            t = np.concatenate([r.fine["t"], r.hold.get("t", [])])
            p = np.concatenate([r.fine["p"][:, i], r.hold["p"][:, i]]) if r.hold else \
                r.fine["p"][:, i]
            ax.plot(t, p, label=motion.label, **STYLES[key])
        ax.axvline(comparison.plan.duration, color="0.6", lw=0.8)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("t [s]", fontsize=8)
    for ax in axes.flat[m:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"{system.name}: passive coordinates, replayed (stop at the grey line)")
    paths["base"] = finish(fig, out / "comparison_base.png")

    fig, ax = plt.subplots(figsize=(8, 3.2))
    for key, motion in motions.items():
        hold = motion.replay.hold
        if "energy" in hold:
            ax.plot(hold["t"], _positive(hold["energy"]), label=motion.label, **STYLES[key])
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("passive energy [J]")
    ax.set_title("residual vibration after the stop (arm held still)")
    ax.legend(fontsize=7)
    paths["vibration"] = finish(fig, out / "comparison_vibration.png")
    return paths


def plot_control(name: str, runs: dict, path: Path) -> Path:
    """Passive energy decay under the vibration-suppression law against the arm held still."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.4), sharex=True)
    for label, run in runs.items():
        axes[0].semilogy(run.t, _positive(run.energy),
                         label=f"{label} (decay {run.decay_rate():.2f}/s)")
        for j in range(run.p.shape[1]):
            axes[1].plot(run.t, run.p[:, j], label=label if j == 0 else None,
                         color=axes[0].lines[-1].get_color(), lw=1)
    axes[0].set_ylabel("passive energy [J]")
    axes[1].set_ylabel("passive p")
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(f"{name}: vibration suppression (32) vs the arm held still")
    axes[0].legend(fontsize=7)
    return finish(fig, path)


def plot_maps(maps, system_name: str, out_dir: str | Path,
              units: tuple[str, str] | None = None) -> list[Path]:
    """Heat maps; axes in degrees (revolute) or metres (``units`` "m": prismatic)."""
    with staged_directory(out_dir) as stage:
        paths = _map_figures(maps, system_name, stage.path, units)
    return [stage.final(path) for path in paths]


def _map_figures(maps, system_name: str, out: Path, units: tuple[str, str] | None
                 ) -> list[Path]:
    from matplotlib.colors import LogNorm

    plt = pyplot()
    prismatic = [unit == "m" for unit in units] if units else [False, False]
    degrees = [a if linear else np.degrees(a) for a, linear in zip(maps.axes, prismatic,
                                                                    strict=True)]
    extent = [degrees[0][0], degrees[0][-1], degrees[1][0], degrees[1][-1]]
    panels = [
        ("coupling_index", "dynamic-coupling index (38)", maps.coupling_index, True),
        ("compensability_index", "compensability index (36); hatched: (35) fails",
         maps.compensability_index, True),
        ("null_space_dimension", "reaction null-space dimension",
         maps.null_space_dimension.astype(float), False),
        ("jacobian_min_singular_value", "smallest singular value of J^ (14)",
         maps.jacobian_min_singular_value, False),
    ]
    paths = []
    for name, title, values, log in panels:
        fig, ax = plt.subplots(figsize=(5.6, 4.6))
        data = np.where(np.isfinite(values), values, np.nan).T
        positive = data[np.isfinite(data) & (data > 0)]
        norm = LogNorm(positive.min(), positive.max()) if log and positive.size and \
            positive.max() > positive.min() else None
        image = ax.imshow(data, origin="lower", extent=extent, aspect="auto", norm=norm,
                          cmap="viridis", interpolation="nearest")
        fig.colorbar(image, ax=ax)
        if name == "compensability_index" and not np.all(maps.range_condition):
            ax.contourf(degrees[0], degrees[1], (~maps.range_condition).T.astype(float),
                        levels=[0.5, 1.5], hatches=["//"], colors="none")
        ax.set_xlabel(f"{maps.joints[0]} [{'m' if prismatic[0] else 'deg'}]")
        ax.set_ylabel(f"{maps.joints[1]} [{'m' if prismatic[1] else 'deg'}]")
        ax.set_title(f"{system_name}: {title}", fontsize=9)
        paths.append(finish(fig, out / f"map_{name}.png"))
    return paths
