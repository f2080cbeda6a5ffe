"""A planned motion's knot values and its interpolant between them.

The interpolant is the plan's own: what ``trajectory.csv``, the plots and the replay sample, and
what a robot would be sent. The replay imports this module, never the collocation scheme: the
knot values say which interpolant they define.

- With midpoint accelerations (Hermite-Simpson plans): the acceleration is quadratic through
  (acc_k, acc_c, acc_{k+1}) on each interval, velocity and position its exact integrals (cubic,
  quartic) from the knot values; for a solution of the Hermite-Simpson defects they meet every
  knot value and the midpoint velocity. A free base's coordinates have momentum rows in place of
  their velocity defects, so their integral may end ~1e-6 off the next knot: the interpolant
  reads every knot's own values there (T included), a jump that small.
- Without (trapezoidal plans): velocity linear between knots, position its integral
  (quadratic), acceleration constant per interval.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Trajectory:
    """Positions, velocities and accelerations at the knots (rows = knots) and, for Hermite-Simpson
    plans, the accelerations at the interval midpoints (rows = intervals)."""

    t: np.ndarray  # N + 1
    pos: np.ndarray  # (N + 1) x nv
    vel: np.ndarray
    acc: np.ndarray
    mid_acc: np.ndarray | None = None  # N x nv (Hermite-Simpson)

    @property
    def intervals(self) -> int:
        return len(self.t) - 1

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def columns(self, which: slice) -> Trajectory:
        """The same motion restricted to some coordinates (e.g. the active ones)."""
        return Trajectory(self.t, self.pos[:, which], self.vel[:, which], self.acc[:, which],
                          None if self.mid_acc is None else self.mid_acc[:, which])

    def interpolate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pos, vel, acc) of the interpolant at times t (rows = times); at every knot, that
        knot's values (a knot starts its interval, and T is the last knot's)."""
        k, s, h = self._locate(t)
        if self.mid_acc is None:
            v0, v1 = self.vel[k], self.vel[k + 1]
            acc = (v1 - v0) / h
            pos, vel = self.pos[k] + v0 * s + 0.5 * acc * s**2, v0 + acc * s
        else:
            a0, ac, a1 = self.acc[k], self.mid_acc[k], self.acc[k + 1]
            # quadratic a(s) = a0 + b s + c s^2 through (0, a0), (h/2, ac), (h, a1)
            b = (-3 * a0 + 4 * ac - a1) / h
            c = 2 * (a0 - 2 * ac + a1) / h**2
            acc = a0 + b * s + c * s**2
            vel = self.vel[k] + a0 * s + b * s**2 / 2 + c * s**3 / 3
            pos = self.pos[k] + self.vel[k] * s + a0 * s**2 / 2 + b * s**3 / 6 + c * s**4 / 12
        # a free base's coordinates keep momentum rows in place of velocity defects, so their
        # integral from knot N-1 ends within ~1e-6 of knot N, not on it: T reads knot N
        end = np.asarray(t, dtype=float).reshape(-1) >= self.t[-1]
        if np.any(end):
            pos, vel, acc = (np.array(x, dtype=float) for x in (pos, vel, acc))
            pos[end], vel[end], acc[end] = self.pos[-1], self.vel[-1], self.acc[-1]
        return pos, vel, acc

    def position_polynomial(self, k: int) -> np.ndarray:
        """Power-basis coefficients (rows: s^0, s^1, ...) of the interpolant's position on
        interval k, s = t - t_k (the same interpolant as ``interpolate``, for fast replays)."""
        h = self.t[k + 1] - self.t[k]
        if self.mid_acc is None:
            acc = (self.vel[k + 1] - self.vel[k]) / h
            return np.array([self.pos[k], self.vel[k], 0.5 * acc])
        a0, ac, a1 = self.acc[k], self.mid_acc[k], self.acc[k + 1]
        b = (-3 * a0 + 4 * ac - a1) / h
        c = 2 * (a0 - 2 * ac + a1) / h**2
        return np.array([self.pos[k], self.vel[k], a0 / 2, b / 6, c / 12])

    def stationary_times(self, order: int) -> np.ndarray:
        """Times inside the intervals where the interpolant's derivative of this order vanishes
        (order 1: where positions, order 2: where velocities have their extrema), over all
        coordinates: the exact extrema are at these times or at the knots."""
        times = []
        for k in range(self.intervals):
            h = self.t[k + 1] - self.t[k]
            coefficients = self.position_polynomial(k)  # rows: s^0, s^1, ...
            for j in range(coefficients.shape[1]):
                poly = np.polynomial.Polynomial(coefficients[:, j]).deriv(order)
                if poly.degree() < 1 or not np.any(poly.coef):
                    continue
                roots = poly.roots()
                real = roots[np.abs(roots.imag) <= 1e-12 * max(1.0, h)].real
                times.extend(self.t[k] + real[(real > 0.0) & (real < h)])
        return np.unique(np.asarray(times, dtype=float))

    def _locate(self, t: np.ndarray):
        """Interval of each time (a knot starts its interval; T ends the last), the time into
        it, and its length (column)."""
        t = np.clip(np.asarray(t, dtype=float), self.t[0], self.t[-1])
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.intervals - 1)
        return k, (t - self.t[k])[:, None], (self.t[k + 1] - self.t[k])[:, None]


class Polynomial:
    """A vector polynomial in power basis with its first two derivatives (Horner)."""

    def __init__(self, coefficients: np.ndarray) -> None:
        c = np.asarray(coefficients, dtype=float)
        powers = np.arange(len(c))[:, None]
        self.c0 = c[::-1]
        self.c1 = (c[1:] * powers[1:])[::-1]
        self.c2 = (c[2:] * powers[2:] * (powers[2:] - 1))[::-1]

    @staticmethod
    def _horner(c: np.ndarray, s: float) -> np.ndarray:
        out = c[0].copy()
        for row in c[1:]:
            out = out * s + row
        return out

    def __call__(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._horner(self.c0, s), self._horner(self.c1, s), self._horner(self.c2, s)
