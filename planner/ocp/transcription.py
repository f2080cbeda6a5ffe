"""Direct-collocation schemes: swappable strategies, as in rockit.

Inverse-dynamics collocation of a second-order system: the decision variables are, at every knot
k = 0..N, the positions, velocities and accelerations of all coordinates; a scheme adds its own
interior variables (Hermite-Simpson: the accelerations at the interval midpoints), says how the
knots are tied together (linear "defect" constraints), where the collocation points are (where
the dynamics rows of (1) hold and the running cost is sampled), with which quadrature weights,
and how the interpolant's limits hold between knots (``limit_rows``). Between knots a solution is
the interpolant of ``planner.trajectory.Trajectory`` that the scheme's defects integrate exactly
(the replay prescribes the active motion through it).

The mesh: interval k spans the fraction ``mesh[k+1] - mesh[k]`` of the duration T (uniform by
default); h_k = T (mesh[k+1] - mesh[k]). Mesh refinement splits intervals where a check of the
replay fails.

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

import casadi as ca
import numpy as np


def _scaled(h, X):
    """h X for a scalar h or a row of per-interval steps (one per column of X)."""
    if isinstance(h, (ca.MX, ca.SX, ca.DM)) and h.shape[1] > 1:
        return ca.repmat(h, X.shape[0], 1) * X
    if isinstance(h, np.ndarray) and h.ndim == 1 and h.size > 1:
        return h[:, None] * X  # numpy: rows = intervals
    return h * X


class Transcription(ABC):
    """A collocation scheme on a mesh of N intervals (uniform, h = T / N, unless given)."""

    name: str = ""
    has_midpoints: bool = False

    def __init__(self, intervals: int = 50, mesh: np.ndarray | None = None) -> None:
        if mesh is not None:
            mesh = np.asarray(mesh, dtype=float)
            intervals = len(mesh) - 1
            if mesh[0] != 0.0 or mesh[-1] != 1.0 or np.any(np.diff(mesh) <= 0):
                raise ValueError("a mesh increases from 0 to 1")
        if intervals < 2:
            raise ValueError("at least 2 intervals")
        self.intervals = int(intervals)
        uniform = mesh is None or np.allclose(np.diff(mesh), 1.0 / self.intervals,
                                              rtol=0.0, atol=1e-15)
        self.mesh = np.linspace(0.0, 1.0, self.intervals + 1) if uniform else mesh
        self.uniform = uniform

    def __repr__(self) -> str:
        return f"{type(self).__name__}(intervals={self.intervals}" + \
            ("" if self.uniform else ", mesh=...") + ")"

    # -- structure ---------------------------------------------------------------------------

    @property
    def fractions(self) -> np.ndarray:
        """Each interval's share of the duration."""
        return np.diff(self.mesh)

    def steps(self, T):
        """h: T / N on a uniform mesh, else the row of per-interval steps (CasADi or numpy)."""
        if self.uniform:
            return T / self.intervals
        if isinstance(T, (ca.MX, ca.SX)):
            return T * ca.DM(self.fractions).T
        return T * self.fractions

    @property
    def points(self) -> int:
        """Number of collocation points (knots first, then any midpoints)."""
        N = self.intervals
        return 2 * N + 1 if self.has_midpoints else N + 1

    def knot_times(self, T: float = 1.0) -> np.ndarray:
        return np.linspace(0.0, T, self.intervals + 1) if self.uniform else T * self.mesh

    def point_times(self, T: float = 1.0) -> np.ndarray:
        """Times of the collocation points, knots first then midpoints."""
        knots = self.knot_times(T)
        if not self.has_midpoints:
            return knots
        return np.concatenate([knots, 0.5 * (knots[:-1] + knots[1:])])

    def time_order(self) -> np.ndarray:
        """Indices that sort the collocation points by time."""
        return np.argsort(self.point_times(), kind="stable")

    def point_spacing(self) -> np.ndarray:
        """Fractions of T between consecutive points in time order (uniform: 1 / (K - 1))."""
        if self.uniform:
            return np.full(self.points - 1, 1.0 / (self.points - 1))
        return np.diff(np.sort(self.point_times()))

    @abstractmethod
    def quadrature(self) -> np.ndarray:
        """Weights w such that integral_0^T f dt ~ T * sum_j w_j f(point_j)."""

    @abstractmethod
    def defects(self, pos_k, vel_k, acc_k, pos_k1, vel_k1, acc_k1, acc_c, h):
        """The defect constraints (= 0) tying knot k to knot k + 1, as (pos_defect, vel_defect)."""

    @abstractmethod
    def next_velocity(self, vel_k, acc_k, acc_k1, acc_c, h):
        """vel_{k+1} that zeroes the velocity defect (the stage form's x_{k+1} = F(x_k, u_k))."""

    @abstractmethod
    def next_position(self, pos_k, vel_k, acc_k, vel_k1, acc_k1, h):
        """pos_{k+1} that zeroes the position defect, given vel_{k+1}."""

    @abstractmethod
    def bernstein(self, pos_k, vel_k, acc_k, acc_k1, h) -> tuple[list, list]:
        """Interior Bernstein coefficients of the active interpolant on each interval: (those of
        the position polynomial, those of the velocity polynomial). The polynomial lies in the
        convex hull of its Bernstein coefficients, so bounds on them (and on the knots) hold the
        limits along the whole interval, as linear rows; the active midpoint accelerations are
        the knot mean (see ``planner.ocp.nlp``)."""


class Trapezoidal(Transcription):
    name = "trapezoidal"

    def quadrature(self) -> np.ndarray:
        N = self.intervals
        if self.uniform:
            w = np.full(N + 1, 1.0 / N)
            w[[0, -1]] = 0.5 / N
            return w
        f = self.fractions
        return 0.5 * (np.concatenate([f, [0.0]]) + np.concatenate([[0.0], f]))

    def defects(self, pos_k, vel_k, acc_k, pos_k1, vel_k1, acc_k1, acc_c, h):
        return (pos_k1 - pos_k - _scaled(h / 2, vel_k + vel_k1),
                vel_k1 - vel_k - _scaled(h / 2, acc_k + acc_k1))

    def next_velocity(self, vel_k, acc_k, acc_k1, acc_c, h):
        return vel_k + _scaled(h / 2, acc_k + acc_k1)

    def next_position(self, pos_k, vel_k, acc_k, vel_k1, acc_k1, h):
        return pos_k + _scaled(h / 2, vel_k + vel_k1)

    def bernstein(self, pos_k, vel_k, acc_k, acc_k1, h):
        # q(s) = q_k + v_k s + (v_{k+1} - v_k) s^2 / (2h): B1 = q_k + v_k h / 2; v linear
        return [pos_k + _scaled(h / 2, vel_k)], []


class HermiteSimpson(Transcription):
    name = "hermite-simpson"
    has_midpoints = True

    def quadrature(self) -> np.ndarray:
        N = self.intervals
        if self.uniform:
            knots = np.full(N + 1, 2.0 / (6 * N))
            knots[[0, -1]] = 1.0 / (6 * N)
            return np.concatenate([knots, np.full(N, 4.0 / (6 * N))])
        f = self.fractions
        knots = (np.concatenate([f, [0.0]]) + np.concatenate([[0.0], f])) / 6
        return np.concatenate([knots, 4.0 * f / 6])

    def midpoint_state(self, pos_k, vel_k, acc_k, pos_k1, vel_k1, acc_k1, h):
        """(pos_c, vel_c) at the interval midpoint."""
        pos_c = (pos_k + pos_k1) / 2 + _scaled(h / 8, vel_k - vel_k1)
        vel_c = (vel_k + vel_k1) / 2 + _scaled(h / 8, acc_k - acc_k1)
        return pos_c, vel_c

    def defects(self, pos_k, vel_k, acc_k, pos_k1, vel_k1, acc_k1, acc_c, h):
        _, vel_c = self.midpoint_state(pos_k, vel_k, acc_k, pos_k1, vel_k1, acc_k1, h)
        return (pos_k1 - pos_k - _scaled(h / 6, vel_k + 4 * vel_c + vel_k1),
                vel_k1 - vel_k - _scaled(h / 6, acc_k + 4 * acc_c + acc_k1))

    def next_velocity(self, vel_k, acc_k, acc_k1, acc_c, h):
        return vel_k + _scaled(h / 6, acc_k + 4 * acc_c + acc_k1)

    def next_position(self, pos_k, vel_k, acc_k, vel_k1, acc_k1, h):
        # the Simpson position defect with vel_c substituted: h/6 (3 v_k + 3 v_k1 + h/2 (a_k -
        # a_k1))
        return pos_k + _scaled(h / 2, vel_k + vel_k1) + _scaled(h * h / 12, acc_k - acc_k1)

    def bernstein(self, pos_k, vel_k, acc_k, acc_k1, h):
        # active: a(s) linear from a_k to a_{k+1} (midpoint = mean), so with t = s / h
        # v = v_k + a_k h t + (a_{k+1} - a_k) h t^2 / 2: B1 = v_k + a_k h / 2;
        # q = q_k + v_k h t + a_k h^2 t^2 / 2 + (a_{k+1} - a_k) h^2 t^3 / 6:
        # B1 = q_k + v_k h / 3, B2 = q_k + 2 v_k h / 3 + a_k h^2 / 6
        return ([pos_k + _scaled(h / 3, vel_k),
                 pos_k + _scaled(2 * h / 3, vel_k) + _scaled(h * h / 6, acc_k)],
                [vel_k + _scaled(h / 2, acc_k)])


SCHEMES = {"hermite-simpson": HermiteSimpson, "trapezoidal": Trapezoidal}


def graded_mesh(intervals: int) -> np.ndarray:
    """``intervals`` uniform intervals with the first and the last halved (intervals + 2 in
    all): where ``intervals: auto`` starts. A rest-to-rest motion starts and stops its
    accelerations there, and that is where the library's first grids failed: on 50 uniform
    intervals every free-floating case that failed the replay gate failed it in the first or
    last interval alone (Kinova's last at 6.9x the tolerance, every other below 0.35x), and the
    refinement split just those (50 -> 51 or 52)."""
    if intervals < 2:
        raise ValueError("a graded mesh needs at least 2 intervals")
    mesh = np.linspace(0.0, 1.0, intervals + 1)
    return np.concatenate([[0.0, mesh[1] / 2], mesh[1:-1], [(mesh[-2] + 1.0) / 2, 1.0]])


def make_transcription(method: str, intervals: int, mesh: np.ndarray | None = None
                       ) -> Transcription:
    return SCHEMES[method](intervals, mesh)
