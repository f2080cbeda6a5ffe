"""Closed-loop vibration suppression in the reaction null space's orthogonal complement.

The paper's law (31)-(32) commands the joint rates

    q'_c = H_pq^+ G dp + (E - H_pq^+ H_pq) xi                     (32)

with dp the passive displacement from equilibrium: its first term maximally couples the arm to
the base, and since the coupling momentum it creates is L_m = H_pq q'_c = G dp (full row rank),
the base feels its rate as damping (H_p p'' + (D + G) p' + K dp = ... for a scalar gain); the
second term moves in the reaction null space and, instantaneously, changes nothing of that.

Here the command is tracked by an inner joint loop, computed torque on a first-order velocity
servo (q''_des = k_v (q'_c - q')), with the torques clipped to the limits, and the whole system
(active and passive) is integrated by ``pin.aba`` with the same independent Runge-Kutta
integrator as the replay. Everything is numeric Pinocchio.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planner.integrate import dopri5
from planner.model.numeric import NumericDynamics
from planner.theory import formulation as fm


@dataclass
class ControlRun:
    """A closed-loop (or held-still) simulation after the stop."""

    t: np.ndarray
    p: np.ndarray
    pd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    energy: np.ndarray  # passive energy about p_eq (arm at its current q)
    coupling_null: np.ndarray  # |H_pq (E - H_pq^+ H_pq) xi| along the run (0 without xi)
    saturated: float  # fraction of samples with a torque at its limit
    peak_torque: float

    def decay_rate(self) -> float:
        """Exponential decay rate of the passive energy [1/s]: least-squares slope of
        log(energy) against time (negative of), over the run."""
        keep = self.energy > 1e-300
        t, log_e = self.t[keep], np.log(self.energy[keep])
        if len(t) < 3:
            return 0.0
        slope = np.polyfit(t - t[0], log_e, 1)[0]
        return float(-slope)


def gain_matrix(gain, m: int) -> np.ndarray:
    """G: a scalar (times the identity) or an m x m matrix acting on the passive
    displacement (q'_c = H_pq^+ G dp)."""
    G = np.asarray(gain, dtype=float)
    if G.ndim == 0:
        return float(G) * np.eye(m)
    if G.shape != (m, m):
        raise ValueError(f"the gain must be a scalar or {m} x {m}")
    return G


def command(system, dyn: NumericDynamics, p, q, p_eq, G: np.ndarray, xi) -> tuple[np.ndarray,
                                                                                  np.ndarray]:
    """(32) at a state: the joint-rate command and its null-space part."""
    M = dyn.mass_matrix(system.full_configuration(p, q))
    H_pq = M[np.ix_(system.passive_index, system.active_index)]
    return fm.vibration_suppression(H_pq, p - p_eq, xi, G)


def simulate_control(system, x0: np.ndarray, v0: np.ndarray, duration: float, *,
                     gain=0.0, xi=None, p_eq=None, velocity_gain: float = 50.0,
                     torque_limit=None, dt: float = 0.01, hold: bool = False) -> ControlRun:
    """Run the law (32) (or, with ``hold``, keep the arm still) from the full state (x0, v0)."""
    dyn = NumericDynamics(system)
    model, data = system.model, system.model.createData()
    P, Q = system.passive_index, system.active_index
    m, n = system.m, system.n
    G = gain_matrix(gain, m)
    xi = np.zeros(n) if xi is None else np.asarray(xi, dtype=float)
    p_eq = np.zeros(m) if p_eq is None else np.asarray(p_eq, dtype=float)
    limit = np.full(n, np.inf) if torque_limit is None else np.asarray(torque_limit, float)
    q_hold = x0[Q].copy()

    def torques(x, v):
        p, q, pd, qd = x[P], x[Q], v[P], v[Q]
        if hold:  # a stiff joint servo holding the arm still
            qdd_des = -velocity_gain * qd - (velocity_gain**2 / 4) * (q - q_hold)
        else:
            qd_c, _ = command(system, dyn, p, q, p_eq, G, xi)
            qdd_des = velocity_gain * (qd_c - qd)
        pdd = dyn.passive_acceleration(p, pd, q, qd, qdd_des)
        a = np.zeros(model.nv)
        a[P], a[Q] = pdd, qdd_des
        tau = pin.rnea(model, data, x, v, a)[Q]
        return np.clip(tau, -limit, limit)

    def rhs(t, y):
        x, v = y[:model.nv], y[model.nv:]
        tau = np.zeros(model.nv)
        tau[Q] = torques(x, v)
        tau[P] = system.passive_forces(x[P], v[P])
        return np.concatenate([v, pin.aba(model, data, x, v, tau)])

    times = np.arange(0.0, duration + 0.5 * dt, dt)
    y = dopri5(rhs, 0.0, np.concatenate([x0, v0]), times[-1], rtol=1e-8, atol=1e-11)(times)
    x, v = y[:, :model.nv], y[:, model.nv:]
    energy = np.array([dyn.passive_energy(x[i, P], v[i, P], x[i, Q], p_eq)
                       for i in range(len(times))])
    null = np.zeros(len(times))
    tau = np.array([torques(x[i], v[i]) for i in range(len(times))])
    if not hold and np.any(xi):
        for i in range(len(times)):
            _, part = command(system, dyn, x[i, P], x[i, Q], p_eq, G, xi)
            H_pq = dyn.mass_matrix(x[i])[np.ix_(P, Q)]
            null[i] = np.linalg.norm(H_pq @ part)
    saturated = float(np.mean(np.any(np.abs(tau) >= limit * (1 - 1e-9), axis=1)))
    return ControlRun(times, x[:, P], v[:, P], x[:, Q], v[:, Q], energy, null, saturated,
                      float(np.abs(tau).max()))
