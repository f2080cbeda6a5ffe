"""The numpy integrator and spline against analytic solutions and scipy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline as ScipySpline

from planner.integrate import CubicSpline, dopri5


def test_dopri5_harmonic_oscillator_and_dense_output():
    omega = 7.0

    def f(t, y):
        return np.array([y[1], -omega**2 * y[0]])

    sol = dopri5(f, 0.0, [1.0, 0.0], 3.0, rtol=1e-10, atol=1e-12)
    t = np.linspace(0.0, 3.0, 301)  # in between steps too: the continuous extension
    y = sol(t)
    np.testing.assert_allclose(y[:, 0], np.cos(omega * t), atol=5e-9)
    np.testing.assert_allclose(y[:, 1], -omega * np.sin(omega * t), atol=5e-8)
    np.testing.assert_allclose(sol.y_end, [np.cos(21.0), -omega * np.sin(21.0)], atol=5e-8)


def test_dopri5_agrees_with_scipy_on_a_nonlinear_system():
    def f(t, y):  # a driven pendulum
        return np.array([y[1], -9.81 * np.sin(y[0]) + 0.5 * np.cos(1.3 * t) - 0.1 * y[1]])

    ours = dopri5(f, 0.0, [2.5, 0.0], 10.0, rtol=1e-10, atol=1e-12)
    ref = solve_ivp(f, (0.0, 10.0), [2.5, 0.0], method="DOP853", rtol=1e-12, atol=1e-14,
                    dense_output=True)
    t = np.linspace(0, 10, 57)
    np.testing.assert_allclose(ours(t), ref.sol(t).T, atol=1e-7)


def test_dopri5_tolerance_controls_the_error():
    """y' = -y over [0, 5]: the global relative error at the end follows rtol from 1e-4 to
    1e-10 (measured 1.87, 1.36, 1.15, 1.09 times rtol), within a factor [0.5, 4] of it."""
    def f(t, y):
        return -y

    for tol in (1e-4, 1e-6, 1e-8, 1e-10):
        end = dopri5(f, 0.0, [1.0], 5.0, rtol=tol, atol=tol * 1e-3).y_end[0]
        assert 0.5 * tol < abs(end / np.exp(-5) - 1) < 4 * tol, tol


def test_cubic_spline_matches_scipy_clamped_spline():
    x = np.sort(np.random.default_rng(1).uniform(0, 3, 12))
    y = np.column_stack([np.sin(x), x**3 - x])
    ours = CubicSpline(x, y)
    from planner.integrate import _end_slope

    start, end = _end_slope(x[:3], y[:3]), _end_slope(x[-3:][::-1], y[-3:][::-1])
    ref = ScipySpline(x, y, bc_type=((1, start), (1, end)))
    xs = np.linspace(x[0], x[-1], 101)
    for d in range(3):
        np.testing.assert_allclose(ours(xs, d), ref(xs, d), atol=1e-10)
    np.testing.assert_allclose(ours(x), y, atol=1e-12)  # interpolates
    with pytest.raises(ValueError):
        CubicSpline([0.0, 0.0, 1.0], [1.0, 2.0, 3.0])


def test_cubic_spline_reproduces_quadratics_and_lines():
    """Exact for quadratics (its end slopes are exact for them)."""
    x = np.linspace(-1, 2, 9)
    spline = CubicSpline(x, 3 * x**2 - 2 * x + 1)
    xs = np.linspace(-1, 2, 50)
    np.testing.assert_allclose(spline(xs)[:, 0], 3 * xs**2 - 2 * xs + 1, atol=1e-12)
    np.testing.assert_allclose(spline(xs, 2)[:, 0], 6.0, atol=1e-10)
    line = CubicSpline([0.0, 2.0], [[1.0], [5.0]])
    np.testing.assert_allclose(line([1.0]), [[3.0]])
