"""Small numeric tools the replay and the warm starts need: an adaptive Runge-Kutta integrator
with dense output, and a C2 cubic spline. Plain numpy (scipy's versions cost half a second of
import time, a third of the first-solve budget); the tests check both against scipy.

``dopri5``: the Dormand-Prince 5(4) pair (FSAL, error per unit step controlled in a weighted RMS
norm, ``atol + rtol |y|``) with Shampine's 4th-order continuous extension (the coefficients of
Hairer and Wanner's DOPRI5 code), so the solution can be sampled anywhere in between steps.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Callable

import numpy as np

# Dormand-Prince 5(4) tableau
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = [
    [],
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
]
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
_E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])
_D = np.array([-12715105075 / 11282082432, 0.0, 87487479700 / 32700410799,
               -10690763975 / 1880347072, 701980252875 / 199316789632,
               -1453857185 / 822651844, 69997945 / 29380423])


class Solution:
    """Accepted steps of an integration, sampled by their continuous extension."""

    def __init__(self, t: list[float], coefficients: list[np.ndarray]) -> None:
        self.t = np.array(t)
        self.coefficients = np.array(coefficients)  # steps x 5 x dim

    @property
    def y_end(self) -> np.ndarray:
        c = self.coefficients[-1]
        return c[0] + c[1]

    def __call__(self, times) -> np.ndarray:
        """y at ``times`` (rows), within [t0, t_end]."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        step = np.clip(np.searchsorted(self.t, times, side="right") - 1, 0, len(self.t) - 2)
        h = self.t[step + 1] - self.t[step]
        theta = ((times - self.t[step]) / h)[:, None]
        c = self.coefficients[step]
        return c[:, 0] + theta * (c[:, 1] + (1 - theta) * (
            c[:, 2] + theta * (c[:, 3] + (1 - theta) * c[:, 4])))


def dopri5(f: Callable[[float, np.ndarray], np.ndarray], t0: float, y0, t1: float, *,
           rtol: float = 1e-10, atol: float = 1e-12, max_steps: int = 200_000) -> Solution:
    """Integrate y' = f(t, y) from t0 to t1 (t1 > t0)."""
    y = np.array(y0, dtype=float)
    t = float(t0)
    span = float(t1) - t
    if span <= 0.0:  # nothing to integrate: a constant "solution"
        zero = np.zeros_like(y)
        return Solution([t, t + 1.0], [np.array([y, zero, zero, zero, zero])])
    k1 = np.asarray(f(t, y), dtype=float)
    h = min(_initial_step(f, t, y, k1, rtol, atol), span)
    times, coefficients = [t], []
    for _ in range(max_steps):
        if t >= t1:
            return Solution(times, coefficients)
        h = min(h, t1 - t)
        k = [k1]
        for i in range(1, 7):
            k.append(np.asarray(f(t + _C[i] * h, y + h * sum(a * kj for a, kj in
                                                              zip(_A[i], k, strict=False))),
                                dtype=float))
        y_new = y + h * sum(b * kj for b, kj in zip(_B, k, strict=True) if b)
        error = h * sum(e * kj for e, kj in zip(_E, k, strict=True) if e)
        norm = _rms(error / (atol + rtol * np.maximum(np.abs(y), np.abs(y_new))))
        if norm <= 1.0:
            diff = y_new - y
            spline = h * k[0] - diff
            coefficients.append(np.array([
                y, diff, spline, diff - h * k[6] - spline,
                h * sum(d * kj for d, kj in zip(_D, k, strict=True) if d)]))
            t = t + h if t1 - (t + h) > 1e-14 * abs(t1) else float(t1)
            y, k1 = y_new, k[6]
            times.append(t)
        factor = 5.0 if norm == 0.0 else min(5.0, max(0.2, 0.9 * norm ** -0.2))
        if norm > 1.0:
            factor = min(factor, 1.0)
        h *= factor
        if norm > 1.0 and h < 1e-14 * max(1.0, abs(t)):  # rejected, and no smaller step left
            raise RuntimeError(f"step size underflow at t = {t:g}")
    raise RuntimeError(f"more than {max_steps} steps")


def _initial_step(f, t: float, y: np.ndarray, k1: np.ndarray, rtol: float, atol: float
                  ) -> float:
    """The first step: Hairer, Norsett and Wanner's estimate (Solving ODEs I, II.4), from the
    sizes of y, y' and of y'' (one explicit Euler step): robust to a tiny non-zero y."""
    scale = atol + rtol * np.abs(y)
    d0, d1 = _rms(y / scale), _rms(k1 / scale)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    k2 = np.asarray(f(t + h0, y + h0 * k1), dtype=float)
    d2 = _rms((k2 - k1) / scale) / h0
    h1 = max(1e-6, 1e-3 * h0) if max(d1, d2) <= 1e-15 else (0.01 / max(d1, d2)) ** 0.2
    return min(100.0 * h0, h1)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


class CubicSpline:
    """A C2 cubic spline through (x_i, y_i) (y rows, any number of columns), clamped at both
    ends with slopes from second-order one-sided differences (natural with two points)."""

    def __init__(self, x, y) -> None:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if y.ndim == 1:
            y = y[:, None]
        if len(x) < 2 or np.any(np.diff(x) <= 0):
            raise ValueError("x must be increasing, with at least two points")
        self.x, self.y = x, y
        self.xs_list = x.tolist()
        self._poly = None
        n = len(x)
        h = np.diff(x)
        slope = np.diff(y, axis=0) / h[:, None]
        if n == 2:
            self.M = np.zeros_like(y)
            return
        start = _end_slope(x[:3], y[:3])
        end = _end_slope(x[-3:][::-1], y[-3:][::-1])
        # second derivatives M_i: tridiagonal system (clamped ends)
        lower, diag, upper = np.zeros(n), np.zeros(n), np.zeros(n)
        rhs = np.zeros_like(y)
        diag[0], upper[0], rhs[0] = h[0] / 3, h[0] / 6, slope[0] - start
        diag[-1], lower[-1], rhs[-1] = h[-1] / 3, h[-1] / 6, end - slope[-1]
        lower[1:-1], diag[1:-1], upper[1:-1] = h[:-1] / 6, (h[:-1] + h[1:]) / 3, h[1:] / 6
        rhs[1:-1] = slope[1:] - slope[:-1]
        self.M = _thomas(lower, diag, upper, rhs)

    def at(self, x: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Value, first and second derivative at one point (fast path for integrators)."""
        if self._poly is None:
            h = np.diff(self.x)[:, None]
            slope = np.diff(self.y, axis=0) / h
            M0, M1 = self.M[:-1], self.M[1:]
            # y = y0 + b s + c s^2 + d s^3 on each interval, s = x - x_i
            b = slope - h * (2 * M0 + M1) / 6
            self._poly = (self.y[:-1], b, M0 / 2, (M1 - M0) / (6 * h))
        i = min(max(bisect_right(self.xs_list, x) - 1, 0), len(self.x) - 2)
        s = x - self.xs_list[i]
        a, b, c, d = (coefficient[i] for coefficient in self._poly)
        return (a + s * (b + s * (c + s * d)), b + s * (2 * c + 3 * s * d), 2 * c + 6 * s * d)

    def __call__(self, xs, derivative: int = 0) -> np.ndarray:
        if derivative not in (0, 1, 2):
            raise ValueError("derivative 0, 1 or 2")
        return self.all(xs)[derivative]

    def all(self, xs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Value, first and second derivative at xs (rows)."""
        xs = np.atleast_1d(np.asarray(xs, dtype=float))
        i = np.clip(np.searchsorted(self.x, xs, side="right") - 1, 0, len(self.x) - 2)
        h = (self.x[i + 1] - self.x[i])[:, None]
        a = (self.x[i + 1][:, None] - xs[:, None]) / h
        b = 1 - a
        y0, y1, M0, M1 = self.y[i], self.y[i + 1], self.M[i], self.M[i + 1]
        value = a * y0 + b * y1 + ((a**3 - a) * M0 + (b**3 - b) * M1) * h**2 / 6
        slope = (y1 - y0) / h + ((1 - 3 * a**2) * M0 + (3 * b**2 - 1) * M1) * h / 6
        return value, slope, a * M0 + b * M1


def _end_slope(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """dy/dx at x[0] from three points (second order), x[0] may be the last point."""
    h1, h2 = x[1] - x[0], x[2] - x[0]
    return (-(h1 + h2) / (h1 * h2) * y[0] + h2 / (h1 * (h2 - h1)) * y[1]
            - h1 / (h2 * (h2 - h1)) * y[2])


def _thomas(lower, diag, upper, rhs) -> np.ndarray:
    n = len(diag)
    c, d = np.zeros(n), np.zeros_like(rhs)
    c[0], d[0] = upper[0] / diag[0], rhs[0] / diag[0]
    for i in range(1, n):
        denominator = diag[i] - lower[i] * c[i - 1]
        c[i] = upper[i] / denominator if i < n - 1 else 0.0
        d[i] = (rhs[i] - lower[i] * d[i - 1]) / denominator
    x = np.zeros_like(rhs)
    x[-1] = d[-1]
    for i in range(n - 2, -1, -1):
        x[i] = d[i] - c[i] * x[i + 1]
    return x
