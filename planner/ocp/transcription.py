"""Direct-collocation schemes: swappable strategies, as in rockit.

Inverse-dynamics collocation of a second-order system: the decision variables are, at every knot
k = 0..N, the positions, velocities and accelerations of all coordinates; a scheme adds its own
interior variables (Hermite-Simpson: the accelerations at the interval midpoints), says how the
knots are tied together (linear "defect" constraints), where the collocation points are (where
the dynamics rows of (1) hold and the running cost is sampled), with which quadrature weights,
and how to interpolate a solution between knots (``interpolate``; the replay prescribes the
active motion through exactly this interpolant).

- ``Trapezoidal``: x_{k+1} - x_k = h/2 (x'_k + x'_{k+1}) for x = (pos, vel); points = knots.
  Interpolant: velocity linear, position quadratic, acceleration constant per interval.
- ``HermiteSimpson`` (compressed form): midpoint pos_c = (pos_k + pos_{k+1})/2 + h/8 (vel_k -
  vel_{k+1}), vel_c likewise from the accelerations; Simpson defects
  x_{k+1} - x_k = h/6 (x'_k + 4 x'_c + x'_{k+1}); points = knots and midpoints. Interpolant:
  acceleration quadratic through (acc_k, acc_c, acc_{k+1}), velocity and position its exact
  integrals (cubic, quartic), which meet every knot value and the midpoint velocity exactly.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class Transcription(ABC):
    """A collocation scheme with N intervals of equal length h = T / N."""

    name: str = ""
    has_midpoints: bool = False

    def __init__(self, intervals: int = 50) -> None:
        if intervals < 2:
            raise ValueError("at least 2 intervals")
        self.intervals = int(intervals)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(intervals={self.intervals})"

    # -- structure ---------------------------------------------------------------------------

    @property
    def points(self) -> int:
        """Number of collocation points (knots first, then any midpoints)."""
        N = self.intervals
        return 2 * N + 1 if self.has_midpoints else N + 1

    def point_times(self, T: float = 1.0) -> np.ndarray:
        """Times of the collocation points, knots first then midpoints."""
        N = self.intervals
        knots = np.linspace(0.0, T, N + 1)
        if not self.has_midpoints:
            return knots
        return np.concatenate([knots, 0.5 * (knots[:-1] + knots[1:])])

    def time_order(self) -> np.ndarray:
        """Indices that sort the collocation points by time."""
        return np.argsort(self.point_times(), kind="stable")

    @abstractmethod
    def quadrature(self) -> np.ndarray:
        """Weights w such that integral_0^T f dt ~ T * sum_j w_j f(point_j)."""

    @abstractmethod
    def defects(self, pos_k, vel_k, acc_k, pos_k1, vel_k1, acc_k1, acc_c, h):
        """The defect constraints (= 0) tying knot k to knot k + 1, as (pos_defect, vel_defect)."""


class Trapezoidal(Transcription):
    name = "trapezoidal"

    def quadrature(self) -> np.ndarray:
        N = self.intervals
        w = np.full(N + 1, 1.0 / N)
        w[[0, -1]] = 0.5 / N
        return w

    def defects(self, pos_k, vel_k, acc_k, pos_k1, vel_k1, acc_k1, acc_c, h):
        return (pos_k1 - pos_k - h / 2 * (vel_k + vel_k1),
                vel_k1 - vel_k - h / 2 * (acc_k + acc_k1))


class HermiteSimpson(Transcription):
    name = "hermite-simpson"
    has_midpoints = True

    def quadrature(self) -> np.ndarray:
        N = self.intervals
        knots = np.full(N + 1, 2.0 / (6 * N))
        knots[[0, -1]] = 1.0 / (6 * N)
        return np.concatenate([knots, np.full(N, 4.0 / (6 * N))])

    def midpoint_state(self, pos_k, vel_k, acc_k, pos_k1, vel_k1, acc_k1, h):
        """(pos_c, vel_c) at the interval midpoint."""
        pos_c = (pos_k + pos_k1) / 2 + h / 8 * (vel_k - vel_k1)
        vel_c = (vel_k + vel_k1) / 2 + h / 8 * (acc_k - acc_k1)
        return pos_c, vel_c

    def defects(self, pos_k, vel_k, acc_k, pos_k1, vel_k1, acc_k1, acc_c, h):
        _, vel_c = self.midpoint_state(pos_k, vel_k, acc_k, pos_k1, vel_k1, acc_k1, h)
        return (pos_k1 - pos_k - h / 6 * (vel_k + 4 * vel_c + vel_k1),
                vel_k1 - vel_k - h / 6 * (acc_k + 4 * acc_c + acc_k1))


SCHEMES = {"hermite-simpson": HermiteSimpson, "trapezoidal": Trapezoidal}


def make_transcription(method: str, intervals: int) -> Transcription:
    return SCHEMES[method](intervals)
