"""An earlier solve's multipliers carried onto another grid of the same problem: the warm start of
a refinement (``planner.ocp.pipeline``), with its primal motion (``warm_start.from_plan``).

The rows of g and the entries of w come in blocks laid along the grid (``CollocationNLP.
multiplier_blocks``): one column per knot, per knot after the first, per interval, per
collocation point, or not on the grid. A new column takes the multipliers of the old column
nearest in time of the same kind (a knot's from a knot, a midpoint's from a midpoint), times
the ratio of the objective's scales (IPOPT's multipliers are those of ``objective_scale() f``,
N / 50 above 50 intervals), and times the ratio of the columns' weights (the point rows'
quadrature weights, the intervals' and knots' shares of T): a condition along the motion has a
multiplier density times h, where the defects' multipliers are a costate (no weight) and the
knot variables' bounds at the ends are boundary values (P1 onto twice the intervals: 0.5% off
the finer optimum's own for the defects, 2.9% for the momentum rows, 100% without their
weights).

With them IPOPT starts at a small barrier (``REFINE_OPTIONS``). Measured on the first
refinement of the library's twelve cases that refined from 50 uniform intervals (before the
default first grid halved its end intervals), against the motion alone: 103 iterations in
all against 180 (Kinova 22 -> 6, Panda 20 -> 7, long_reach_6r 32 -> 12, ur10_mast 22 -> 13;
flexible_arm_2link's 50 -> 142 intervals 12 -> 20), the same J to 5e-9 relative except
flexible_2r_reactionless, whose J of 5e-9 (under IPOPT's tol) moves by 5e-4 relative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.ocp.transcription import Transcription

KINDS = ("knot", "knot1", "interval", "point", "one")
REFINE_OPTIONS = {"ipopt.mu_init": 1e-9, "ipopt.warm_start_bound_push": 1e-9,
                  "ipopt.warm_start_mult_bound_push": 1e-9,
                  "ipopt.warm_start_slack_bound_push": 1e-9}

Block = tuple[str, int, str]  # (name, rows per column, kind)


@dataclass(frozen=True)
class Multipliers:
    """IPOPT's multipliers of g (``lam_g``) and of the bounds on w (``lam_x``), with the blocks
    and the grid they are laid on."""

    g: np.ndarray
    x: np.ndarray
    blocks: tuple[tuple[Block, ...], tuple[Block, ...]]  # (rows of g, entries of w)
    transcription: Transcription
    scale: float  # the objective's scale in the NLP IPOPT solved (``objective_scale``)

    def on(self, blocks: tuple[tuple[Block, ...], tuple[Block, ...]],
           transcription: Transcription, scale: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(lam_g, lam_x) on another grid with these blocks, for an objective scaled by
        ``scale``; None where the blocks differ in anything but their number of columns, or
        the scheme differs (another structure)."""
        mine, theirs = self.blocks, blocks
        if mine != theirs or type(transcription) is not type(self.transcription):
            return None
        ratio = scale / self.scale  # IPOPT's multipliers are those of scale * f
        return (ratio * carried(self.g, mine[0], self.transcription, transcription),
                ratio * carried(self.x, mine[1], self.transcription, transcription))


def columns(kind: str, transcription: Transcription) -> int:
    N = transcription.intervals
    return {"knot": N + 1, "knot1": N, "interval": N, "point": transcription.points,
            "one": 1}[kind]


def _times(kind: str, transcription: Transcription) -> np.ndarray:
    knots = transcription.knot_times(1.0)
    return {"knot": knots, "knot1": knots[1:], "interval": 0.5 * (knots[:-1] + knots[1:]),
            "point": transcription.point_times(1.0), "one": np.zeros(1)}[kind]


def _nearest(old: np.ndarray, new: np.ndarray) -> np.ndarray:
    """For each new time, the index of the nearest old time."""
    right = np.clip(np.searchsorted(old, new), 1, len(old) - 1)
    left = right - 1
    return np.where(np.abs(new - old[left]) <= np.abs(old[right] - new), left, right)


def _point_sources(old: Transcription, new: Transcription) -> np.ndarray:
    """For each new collocation point, the old one it takes from (knot from knot, midpoint
    from midpoint)."""
    old_t, new_t = old.point_times(1.0), new.point_times(1.0)
    n_old, n_new = old.intervals + 1, new.intervals + 1
    sources = [_nearest(old_t[:n_old], new_t[:n_new])]
    if new.has_midpoints:
        sources.append(n_old + _nearest(old_t[n_old:], new_t[n_new:]))
    return np.concatenate(sources)


def _weights(kind: str, transcription: Transcription) -> np.ndarray:
    """Each column's share of the duration: a condition that holds along the motion has
    multipliers of that size (a density times it)."""
    if kind == "point":
        return transcription.quadrature()
    h = transcription.fractions
    if kind == "interval":
        return h
    knots = 0.5 * (np.concatenate([h, [0.0]]) + np.concatenate([[0.0], h]))  # trapezoid
    return knots[1:] if kind == "knot1" else knots


def carried(values: np.ndarray, blocks, old: Transcription, new: Transcription) -> np.ndarray:
    """The multipliers ``values`` (laid as ``blocks`` on ``old``) on ``new``: each column
    from the nearest old one, scaled by the ratio of their weights, except the defects' (a
    costate: no density) and the knot variables' bounds at the two ends (boundary values)."""
    out, start = [], 0
    for name, rows, kind in blocks:
        count = rows * columns(kind, old)
        block = np.asarray(values[start:start + count]).reshape(-1, rows).T  # rows x columns
        start += count
        if kind == "one":
            out.append(block.T.ravel())
            continue
        source = _point_sources(old, new) if kind == "point" else \
            _nearest(_times(kind, old), _times(kind, new))
        scale = np.ones(len(source)) if name == "defects" else \
            _weights(kind, new) / _weights(kind, old)[source]
        if kind == "knot":
            scale[[0, -1]] = 1.0
        out.append((block[:, source] * scale).T.ravel())
    if start != len(values):
        raise AssertionError(f"the blocks hold {start} multipliers, not {len(values)}")
    return np.concatenate(out) if out else np.zeros(0)
