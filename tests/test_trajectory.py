"""The plan's interpolant (``planner.trajectory``): its polynomials and its knot values."""

from __future__ import annotations

import numpy as np

from planner.trajectory import Trajectory


def _plan(rng, consistent: bool) -> Trajectory:
    """A Hermite-Simpson plan on 4 intervals; ``consistent``: its knots integrate from their
    left neighbours (as the Hermite-Simpson defects make them), else off by 1e-6 (a free
    base's coordinates, whose velocity defects are momentum rows)."""
    t = np.array([0.0, 0.3, 0.5, 0.9, 1.2])
    acc, mid = rng.normal(size=(5, 2)), rng.normal(size=(4, 2))
    pos, vel = [rng.normal(size=2)], [rng.normal(size=2)]
    for k in range(4):
        h = t[k + 1] - t[k]
        b = (-3 * acc[k] + 4 * mid[k] - acc[k + 1]) / h
        c = 2 * (acc[k] - 2 * mid[k] + acc[k + 1]) / h**2
        vel.append(vel[k] + acc[k] * h + b * h**2 / 2 + c * h**3 / 3
                   + (0.0 if consistent else 1e-6))
        pos.append(pos[k] + vel[k] * h + acc[k] * h**2 / 2 + b * h**3 / 6 + c * h**4 / 12)
    return Trajectory(t=t, pos=np.array(pos), vel=np.array(vel), acc=acc, mid_acc=mid)


def test_every_knot_reads_its_own_values(rng):
    """At each knot, T included, the interpolant gives that knot's values, also where the
    knots do not integrate from each other exactly."""
    for consistent in (True, False):
        plan = _plan(rng, consistent)
        pos, vel, acc = plan.interpolate(plan.t)
        np.testing.assert_array_equal(pos, plan.pos)
        np.testing.assert_array_equal(vel, plan.vel)
        np.testing.assert_array_equal(acc, plan.acc)


def test_consistent_knots_make_it_continuous(rng):
    """Where the knots integrate from their neighbours, just before T is T to rounding: the
    knot values at T are the polynomial's own end, no jump; off by 1e-6, the jump is that."""
    for consistent, jump in ((True, 1e-12), (False, 2e-6)):
        plan = _plan(rng, consistent)
        before = plan.interpolate(np.array([plan.t[-1] * (1 - 1e-14)]))[1][0]
        assert np.abs(before - plan.vel[-1]).max() <= jump
        if not consistent:
            assert np.abs(before - plan.vel[-1]).max() >= 1e-7
