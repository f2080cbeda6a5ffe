"""A sweep's summary, ``sweep.md``, and its figures (matplotlib, Agg).

- ``status.png`` (always): each case's status, verified / unverified / infeasible / failed,
  over the first two varied keys (one panel per value of the others);
- ``<metric>.png``: a metric against the first varied key, one line per value of the others;
- ``<metric>_map.png``: with two varied keys or more, a heat map of the metric over the first
  two (one panel per value of the others).

A key whose values are not numbers (a goal given as a whole list) is drawn by the index of its
value. Panels and lines are capped (``MAX_PANELS``, ``MAX_LINES``); the table has every row.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from planner.interrupts import atomic_path, write_text

STATUS = {"verified": ("optimal", "acceptable"), "unverified": ("unverified",),
          "infeasible": ("infeasible",), "failed": ("failed", "error")}
STATUS_COLOURS = {"verified": "#2a9d4b", "unverified": "#e9a23b", "infeasible": "#c0392b",
                  "failed": "#555555"}
METRICS = ("objective.total", "metrics.residual_vibration_energy",
           "metrics.max_dynamic_reaction_force", "metrics.base_attitude_change",
           "metrics.peak_torque")
MAX_PANELS = 6
MAX_LINES = 8
LISTED = 20  # cases listed by name in sweep.md's "not verified" section


def category(status: str | None) -> str:
    return next((name for name, members in STATUS.items() if status in members), "failed")


def summary_line(table, out: Path | None) -> str:
    rows = table.to_pylist()
    counts = {name: 0 for name in STATUS}
    for row in rows:
        counts[category(row.get("status"))] += 1
    text = ", ".join(f"{count} {name}" for name, count in counts.items() if count)
    return f"sweep: {len(rows)} cases ({text or 'none'})" + (f"; wrote {out}/" if out else "")


class Axes:
    """A varied key as a plot axis: its distinct values, numeric or by index."""

    def __init__(self, key: str, values: list[Any]) -> None:
        self.key = key
        distinct: dict[str, Any] = {}
        for value in values:
            distinct.setdefault(json.dumps(value), value)
        self.numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool)
                           for v in distinct.values())
        items = list(distinct.values())
        self.values = sorted(items) if self.numeric else items
        self.labels = [_label(v) for v in self.values]

    def position(self, value: Any) -> float:
        if self.numeric:
            return float(value)
        return float(self.labels.index(_label(value)))


def _label(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    text = value if isinstance(value, str) else json.dumps(value)
    return text if len(text) <= 24 else text[:21] + "..."


def write_report(sweep, table, out: Path) -> Path:
    """sweep.md and the figures in ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    rows = table.to_pylist()
    keys = sweep.keys
    axes = [Axes(key, [row[key] for row in rows]) for key in keys]
    figures = [status_figure(rows, axes, out / "status.png")]
    for metric in METRICS:
        if not any(_finite(row.get(metric)) for row in rows):
            continue
        name = metric.split(".", 1)[1]
        figures.append(line_figure(rows, axes, metric, out / f"{name}.png"))
        if len(axes) >= 2 and axes[0].numeric and axes[1].numeric:
            figures.append(heat_map(rows, axes, metric, out / f"{name}_map.png"))
    return write_text(out / "sweep.md", markdown(sweep, rows, figures))


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and \
        math.isfinite(value)


def _panels(rows: list[dict], axes: list[Axes], first: int) -> list[tuple[str, list[dict]]]:
    """The rows split by the values of the keys from ``first`` on (capped)."""
    groups: dict[str, list[dict]] = {}
    for row in rows:
        title = ", ".join(f"{a.key} = {_label(row[a.key])}" for a in axes[first:])
        groups.setdefault(title, []).append(row)
    return list(groups.items())[:MAX_PANELS]


def _figure(count: int):
    import matplotlib.pyplot as plt

    columns = min(count, 3)
    lines = math.ceil(count / columns)
    figure, grid = plt.subplots(lines, columns, figsize=(4.2 * columns, 3.6 * lines),
                                squeeze=False)
    for extra in grid.ravel()[count:]:
        extra.set_visible(False)
    return figure, grid.ravel()


def _save(figure, path: Path) -> Path:
    import matplotlib.pyplot as plt

    figure.tight_layout()
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format="png", dpi=110)
    plt.close(figure)
    return path


def _ticks(plot, axis: Axes, which: str) -> None:
    if not axis.numeric:
        getattr(plot, f"set_{which}ticks")(range(len(axis.labels)))
        getattr(plot, f"set_{which}ticklabels")(axis.labels, fontsize=7)
    getattr(plot, f"set_{which}label")(axis.key)


def status_figure(rows: list[dict], axes: list[Axes], path: Path) -> Path:
    """Each case's status over the first two keys (the first alone: a strip)."""
    panels = _panels(rows, axes, 2)
    figure, plots = _figure(len(panels))
    for plot, (title, members) in zip(plots, panels, strict=False):
        for name, colour in STATUS_COLOURS.items():
            chosen = [r for r in members if category(r.get("status")) == name]
            x = [axes[0].position(r[axes[0].key]) for r in chosen]
            y = [axes[1].position(r[axes[1].key]) for r in chosen] if len(axes) > 1 \
                else [0.0] * len(chosen)
            plot.scatter(x, y, c=colour, marker="s", s=36, label=f"{name} ({len(chosen)})")
        _ticks(plot, axes[0], "x")
        if len(axes) > 1:
            _ticks(plot, axes[1], "y")
        else:
            plot.set_yticks([])
        plot.set_title(title or "status", fontsize=8)
        plot.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2)
    return _save(figure, path)


def line_figure(rows: list[dict], axes: list[Axes], metric: str, path: Path) -> Path:
    """``metric`` against the first key, a line per value of the others (verified cases;
    unverified ones as crosses)."""
    figure, plots = _figure(1)
    plot = plots[0]
    groups = _panels(rows, axes, 1)[:MAX_LINES]
    for title, members in groups:
        members = sorted(members, key=lambda r: axes[0].position(r[axes[0].key]))
        good = [r for r in members if category(r.get("status")) == "verified"
                and _finite(r.get(metric))]
        doubtful = [r for r in members if category(r.get("status")) == "unverified"
                    and _finite(r.get(metric))]
        line, = plot.plot([axes[0].position(r[axes[0].key]) for r in good],
                          [r[metric] for r in good], marker="o", ms=3, label=title or metric)
        plot.plot([axes[0].position(r[axes[0].key]) for r in doubtful],
                  [r[metric] for r in doubtful], "x", color=line.get_color())
    values = [r[metric] for r in rows if _finite(r.get(metric))]
    if values and min(values) > 0 and max(values) > 100 * min(values):
        plot.set_yscale("log")
    _ticks(plot, axes[0], "x")
    plot.set_ylabel(metric)
    plot.set_title(f"{metric} (x: unverified)", fontsize=9)
    if len(groups) > 1 or groups[0][0]:
        plot.legend(fontsize=6, loc="best")
    return _save(figure, path)


def heat_map(rows: list[dict], axes: list[Axes], metric: str, path: Path) -> Path:
    """``metric`` over the first two keys (verified cases; the others blank)."""
    panels = _panels(rows, axes, 2)
    figure, plots = _figure(len(panels))
    xs, ys = axes[0].values, axes[1].values
    for plot, (title, members) in zip(plots, panels, strict=False):
        grid = np.full((len(ys), len(xs)), np.nan)
        for r in members:
            if category(r.get("status")) == "verified" and _finite(r.get(metric)):
                grid[ys.index(r[axes[1].key]), xs.index(r[axes[0].key])] = r[metric]
        shown = grid if len(xs) > 1 and len(ys) > 1 else np.atleast_2d(grid)
        image = plot.pcolormesh(_edges(xs), _edges(ys), shown, shading="flat")
        figure.colorbar(image, ax=plot, label=metric)
        plot.set_xlabel(axes[0].key)
        plot.set_ylabel(axes[1].key)
        plot.set_title(title or metric, fontsize=8)
    return _save(figure, path)


def _edges(values: list[float]) -> np.ndarray:
    """Cell edges around sorted centres."""
    v = np.asarray(values, dtype=float)
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    middle = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - middle[0]], middle, [2 * v[-1] - middle[-1]]])


def markdown(sweep, rows: list[dict], figures: list[Path]) -> str:
    """sweep.md: what was varied, the counts by status, the times, the cases not verified."""
    counts = {name: 0 for name in STATUS}
    for row in rows:
        counts[category(row.get("status"))] += 1
    times = [r["case_time_s"] for r in rows if _finite(r.get("case_time_s"))]
    builds = [r["build_time_s"] for r in rows if _finite(r.get("build_time_s"))
              and r["build_time_s"] > 0]
    lines = [f"# Sweep: {sweep.label}", "",
             f"Case `{sweep.case_path}`; {len(rows)} cases ({_mode(sweep.mode)}), warm start: "
             f"{sweep.warm_start}.", "", "| key | values |", "|---|---|"]
    for key, values in sweep.vary.items():
        shown = f"{values.kind} [{values.start:g}, {values.stop:g}, {values.count}]" \
            if values.kind != "list" else ", ".join(_label(v) for v in values.items)
        lines.append(f"| `{key}` | {shown} |")
    lines += ["", "| status | cases |", "|---|---|"]
    lines += [f"| {name} | {count} |" for name, count in counts.items()]
    if times:
        lines += ["", f"Per case (in its worker: solves, replays, refinements): median "
                      f"{float(np.median(times)):.3f} s, total {sum(times):.1f} s; "
                      f"{len(builds)} builds, {sum(builds):.1f} s."]
    refined = sum(1 for r in rows if r.get("refined"))
    if refined:
        lines.append(f"{refined} cases were refined beyond the structure's grid.")
    lines += _not_verified(rows, sweep.keys)
    lines += ["", "## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures]
    return "\n".join(lines) + "\n"


def _mode(mode) -> str:
    return "grid" if mode == "grid" else f"random {mode['random']}, seed {mode['seed']}"


def _not_verified(rows: list[dict], keys: list[str]) -> list[str]:
    bad = [r for r in rows if category(r.get("status")) != "verified"]
    if not bad:
        return []
    lines = ["", f"## Not verified ({len(bad)})", "", "| case_id | "
             + " | ".join(f"`{k}`" for k in keys) + " | status | why |",
             "|---" * (len(keys) + 3) + "|"]
    for r in bad[:LISTED]:
        why = r.get("error") or r.get("failed_checks") or r.get("ipopt_status") or ""
        lines.append(f"| {r['case_id']} | " + " | ".join(_label(r[k]) for k in keys)
                     + f" | {r.get('status')} | {str(why).replace('|', '/')} |")
    if len(bad) > LISTED:
        lines.append(f"\n... and {len(bad) - LISTED} more (sweep.parquet has them all).")
    return lines
