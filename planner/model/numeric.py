"""The partitioned equation of motion (1) evaluated numerically by Pinocchio (``crba``, ``rnea``,
gravity and its derivatives): the independent side of every check, never the symbolic layer.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planner.errors import ModelError
from planner.model.system import PartitionedSystem


class NumericDynamics:
    """Numeric Pinocchio evaluations of one system (one ``data``, reused)."""

    def __init__(self, system: PartitionedSystem) -> None:
        self.system = system
        self.model = system.model
        self.data = system.model.createData()
        self.P, self.Q = system.passive_index, system.active_index
        self._PP = np.ix_(self.P, self.P)
        nv = system.model.nv
        self._x, self._v, self._a = np.zeros(nv), np.zeros(nv), np.zeros(nv)
        self._K, self._D = system.stiffness, system.damping
        self._lower = np.tril_indices(nv, -1)

    def _state(self, p, q, pd, qd, pdd=None, qdd=None):
        x, v, a = self._x, self._v, self._a
        x[self.P], x[self.Q], v[self.P], v[self.Q] = p, q, pd, qd
        a[self.P] = 0.0 if pdd is None else pdd
        a[self.Q] = 0.0 if qdd is None else qdd
        return x, v, a

    def mass_matrix(self, x: np.ndarray) -> np.ndarray:
        """The joint-space inertia matrix, symmetric (Pinocchio may fill one triangle)."""
        M = pin.crba(self.model, self.data, x).copy()
        M[self._lower] = M.T[self._lower]
        return M

    def passive_acceleration(self, p, pd, q, qd, qdd) -> np.ndarray:
        """p'' from the passive rows of (1), given the active motion:
        H_p p'' = F_p - (H_pq q'' + c_p), the bracket being the RNEA at p'' = 0."""
        x, v, a = self._state(p, q, pd, qd, None, qdd)
        coupled = pin.rnea(self.model, self.data, x, v, a)[self.P]
        H_p = self.mass_matrix(x)[self._PP]
        F_p = -self._D @ pd - self._K @ p
        if len(F_p) == 1:
            return (F_p - coupled) / H_p[0]
        return np.linalg.solve(H_p, F_p - coupled)

    def passive_ode(self, active_at):
        """The passive rows of (1) as y' = f(t, y), y = [p; p'], under the active motion
        ``active_at(t) -> (q, q', q'')``."""
        m = self.system.m

        def rhs(t, y):
            q, qd, qdd = active_at(t)
            return np.concatenate([y[m:], self.passive_acceleration(y[:m], y[m:], q, qd, qdd)])

        return rhs

    def torques_and_wrench(self, p, q, pd, qd, pdd, qdd) -> tuple[np.ndarray, np.ndarray]:
        """Active joint torques (rows of (1)) and the wrench the arm exerts on the base body."""
        s = self.system
        x, v, a = self._state(p, q, pd, qd, pdd, qdd)
        tau = pin.rnea(self.model, self.data, x, v, a)
        b = s.base_joint_id
        wrench = pin.Force.Zero()
        for c in range(1, self.model.njoints):
            if self.model.parents[c] == b:
                wrench -= self.data.liMi[c].act(self.data.f[c])
        return tau[self.Q], wrench.vector.copy()

    def passive_energy(self, p, pd, q, p_eq) -> float:
        """1/2 p'^T H_p p' + V(p) - V(p_eq), the arm locked at q (V: springs and gravity)."""
        s = self.system
        H_p = self.mass_matrix(s.full_configuration(p, q))[self._PP]
        return float(0.5 * pd @ H_p @ pd + self.potential(p, q) - self.potential(p_eq, q))

    def potential(self, p, q) -> float:
        s = self.system
        gravity = pin.computePotentialEnergy(self.model, self.data, s.full_configuration(p, q))
        return float(0.5 * p @ s.stiffness @ p + gravity)


def static_equilibrium(system: PartitionedSystem, q: np.ndarray, p0: np.ndarray | None = None,
                       iterations: int = 50) -> np.ndarray:
    """Passive coordinates at rest under springs and gravity with the arm locked at q.

    Newton on K p + g_p(p, q) = 0 (numeric Pinocchio), from p0 (default zero).
    """
    model, data = system.model, system.model.createData()
    P = system.passive_index
    p = np.zeros(system.m) if p0 is None else np.array(p0, dtype=float)
    if system.m == 0:  # no passive coordinates: at rest wherever the arm is
        return p
    for _ in range(iterations):
        x = system.full_configuration(p, q)
        residual = system.stiffness @ p + pin.computeGeneralizedGravity(model, data, x)[P]
        dg = pin.computeGeneralizedGravityDerivatives(model, data, x)[np.ix_(P, P)]
        if not (np.all(np.isfinite(residual)) and np.all(np.isfinite(dg))):
            raise ModelError("no static equilibrium can be computed: the spring and gravity "
                             "forces are not finite numbers (gravity or stiffness too large)")
        step = np.linalg.lstsq(system.stiffness + dg, -residual, rcond=None)[0]
        p = p + step
        if np.abs(step).max() < 1e-13 * (1 + np.abs(p).max()):
            break
    return p


def equilibrium_residual(system: PartitionedSystem, p: np.ndarray, q: np.ndarray) -> float:
    """|K p + g_p(p, q)| relative to the forces it balances (at least 1 N or N m)."""
    x = system.full_configuration(p, q)
    gravity = pin.computeGeneralizedGravity(system.model, system.model.createData(), x)
    spring = system.stiffness @ p
    g_p = gravity[system.passive_index]
    scale = max(1.0, float(np.abs(spring).max(initial=0.0)), float(np.abs(g_p).max(initial=0.0)))
    return float(np.abs(spring + g_p).max(initial=0.0)) / scale


def is_minimum(system: PartitionedSystem, p: np.ndarray, q: np.ndarray) -> bool:
    """Whether the potential (springs and gravity, arm locked at q) has a minimum at p: its
    Hessian K + dg_p/dp positive semi-definite (a free coordinate's zero curvature allowed)."""
    if not system.m:
        return True
    model, data = system.model, system.model.createData()
    P = system.passive_index
    dg = pin.computeGeneralizedGravityDerivatives(model, data, system.full_configuration(p, q))
    hessian = system.stiffness + dg[np.ix_(P, P)]
    hessian = 0.5 * (hessian + hessian.T)
    scale = max(1.0, float(np.abs(hessian).max()))
    return bool(np.linalg.eigvalsh(hessian).min() >= -1e-9 * scale)
