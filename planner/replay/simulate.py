"""Forward simulation of a plan, independent of the transcription and of the symbolic layer.

The replay prescribes the planned active motion through the plan's own interpolant
(``planner.trajectory``) and integrates the passive rows of (1),

    H_p p'' = F_p - c_p - H_pq q''          (numeric Pinocchio: crba, rnea)

with an adaptive Runge-Kutta method (Dormand-Prince 5(4), ``planner.integrate.dopri5``, tight
tolerances, restarted at every knot where the interpolant's acceleration may kink), then holds
the arm still and keeps integrating to see what vibration is left. ``torque_replay`` is the
open-loop alternative: ``pin.aba`` driven by the planned torques.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from planner.integrate import dopri5
from planner.model.numeric import NumericDynamics, static_equilibrium
from planner.model.system import PartitionedSystem, geodesic_angle
from planner.trajectory import Polynomial, Trajectory

RTOL, ATOL = 1e-9, 1e-12  # the motion (compared with the plan at 1e-4 and below)
HOLD_RTOL, HOLD_ATOL = 1e-8, 1e-11  # the free vibration after the stop


@dataclass
class Replay:
    """The replayed passive motion: at the knots, on a fine grid, and after the stop."""

    t: np.ndarray  # knots
    p: np.ndarray  # rows = knots
    pd: np.ndarray
    deviation: float  # max |p_replay - p_plan| over the knots (and midpoints)
    fine: dict = field(default_factory=dict)  # t, q, qd, qdd, p, pd, pdd, tau, wrench
    hold: dict = field(default_factory=dict)  # t, p, pd, energy after the stop
    p_equilibrium: np.ndarray | None = None
    residual_energy: float | None = 0.0  # at T, arm locked at the goal (None: no equilibrium)
    residual_amplitude: np.ndarray | None = None  # max |p - p_eq| while held still
    pieces: list = field(default_factory=list, repr=False)  # (t0, t1, dense solution) per interval

    def passive_at(self, t) -> np.ndarray:
        """[p, p'] of the replayed motion at times t (rows) within the motion, from the
        integrator's dense output."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if not self.pieces:  # no passive coordinates
            return np.zeros((len(t), 2 * self.p.shape[1]))
        starts = np.array([piece[0] for piece in self.pieces])
        which = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.pieces) - 1)
        out = np.zeros((len(t), 2 * self.p.shape[1]))
        for i in np.unique(which):
            mask = which == i
            out[mask] = self.pieces[i][2](np.clip(t[mask], *self.pieces[i][:2]))
        return out

    def metrics(self, system, q_goal_error: float) -> dict:
        """The replay's share of ``solution.json``'s ``metrics``."""
        fine = self.fine
        wrench = fine["wrench"]
        tau = fine["tau"]
        t = fine["t"]
        metrics = {
            "replay_deviation": self.deviation,
            "max_reaction_force": float(np.linalg.norm(wrench[:, :3], axis=1).max()),
            "max_reaction_moment": float(np.linalg.norm(wrench[:, 3:], axis=1).max()),
            "max_dynamic_reaction_force": float(np.linalg.norm(
                (wrench - fine["static_wrench"])[:, :3], axis=1).max()),
            "residual_vibration_energy": self.residual_energy,
            "residual_vibration_amplitude": None if self.residual_energy is None else
            float(np.max(self.residual_amplitude))
            if self.residual_amplitude is not None and self.residual_amplitude.size else 0.0,
            "effort": float(np.trapezoid(np.sum(tau**2, axis=1), t)),
            "peak_torque": float(np.abs(tau).max()),
            "goal_error": q_goal_error,
        }
        if system.has_free_base and system.base_rotation_dofs:  # geodesic angles from t = 0
            R_0 = system.base_rotation(fine["p"][0])
            change = [geodesic_angle(R_0, system.base_rotation(p)) for p in fine["p"]]
            metrics["base_attitude_change"] = change[-1]
            metrics["peak_base_attitude_change"] = float(np.max(change))
        else:
            metrics["base_attitude_change"] = None
            metrics["peak_base_attitude_change"] = None
        return metrics


SAMPLES_PER_INTERVAL = 20  # the fine grid the limits and the objective are checked on


def replay(system: PartitionedSystem, traj_active: Trajectory, p0, pd0, *, plan_p=None,
           plan_mid_p=None, extra: float = 3.0, samples_per_interval: int = SAMPLES_PER_INTERVAL,
           hold_dt: float = 0.01) -> Replay:
    """Replay a planned active motion (``traj_active``: a ``Trajectory`` of active coordinates).

    ``plan_p`` (knots) and ``plan_mid_p`` (midpoints) are the planned passive coordinates the
    replay is compared with.
    """
    dyn = NumericDynamics(system)
    m = system.m
    t_knots = traj_active.t

    y = np.concatenate([p0, pd0])
    knots_y = [y]
    fine_t, fine_y = [], []
    mid_y, pieces = [], []
    for k in range(len(t_knots) - 1):
        t0, t1 = t_knots[k], t_knots[k + 1]
        grid = np.linspace(t0, t1, samples_per_interval + 1)
        if m:
            active = Polynomial(traj_active.position_polynomial(k))
            rhs = dyn.passive_ode(lambda t, active=active, t0=t0: active(t - t0))
            sol = dopri5(rhs, t0, y, t1, rtol=RTOL, atol=ATOL)
            ys = sol(grid)
            mid_y.append(sol(0.5 * (t0 + t1))[0])
            pieces.append((t0, t1, sol))
            y = sol.y_end
        else:
            ys = np.zeros((len(grid), 0))
            mid_y.append(np.zeros(0))
        fine_t.append(grid[:-1])
        fine_y.append(ys[:-1])
        knots_y.append(y)
    fine_t.append(t_knots[-1:])
    fine_y.append(np.atleast_2d(y))
    knots = np.array(knots_y)
    fine_t = np.concatenate(fine_t)
    fine = _samples(dyn, fine_t, *traj_active.interpolate(fine_t), np.concatenate(fine_y))

    deviation = 0.0
    if plan_p is not None and m:
        deviation = float(np.abs(knots[:, :m] - plan_p).max())
        if plan_mid_p is not None:
            deviation = max(deviation, float(np.abs(np.array(mid_y)[:, :m] - plan_mid_p).max()))

    result = Replay(t=t_knots, p=knots[:, :m], pd=knots[:, m:], deviation=deviation, fine=fine,
                    pieces=pieces)
    _hold(dyn, result, traj_active.pos[-1], extra, hold_dt)
    return result


def local_replays(system: PartitionedSystem, traj_active: Trajectory, starts: np.ndarray
                  ) -> list:
    """Each interval replayed alone from the plan's own passive state at its start (``starts``:
    rows = knots, [p, p']): (t0, t1, dense solution) per interval. Their differences from the
    plan are the local errors of the discretization, free of what earlier intervals carried in
    (mesh refinement splits the intervals where they are large)."""
    dyn = NumericDynamics(system)
    pieces = []
    for k in range(traj_active.intervals):
        t0, t1 = traj_active.t[k], traj_active.t[k + 1]
        active = Polynomial(traj_active.position_polynomial(k))
        rhs = dyn.passive_ode(lambda t, active=active, t0=t0: active(t - t0))
        pieces.append((t0, t1, dopri5(rhs, t0, starts[k], t1, rtol=RTOL, atol=ATOL)))
    return pieces


def replay_motion(system, motion, duration: float, p0, pd0, *, extra: float = 3.0,
                  samples: int = 400, hold_dt: float = 0.01, rtol: float = RTOL) -> Replay:
    """Replay any smooth active motion ``motion(t) -> (q, qd, qdd)`` (rows = times), e.g. a
    reactionless path or the naive quintic baseline: same integrator, same metrics (``rtol``
    looser than ``RTOL`` only for a search that replays its pick again at ``RTOL``)."""
    dyn = NumericDynamics(system)
    m = system.m
    grid = np.linspace(0.0, duration, samples + 1)

    at = getattr(motion, "at", None) or (lambda t: tuple(a[0] for a in motion(np.array([t]))))
    rhs = dyn.passive_ode(at)
    y0 = np.concatenate([p0, pd0])
    ys = dopri5(rhs, 0.0, y0, duration, rtol=rtol, atol=ATOL * rtol / RTOL)(grid) if m else \
        np.zeros((len(grid), 0))
    q, qd, qdd = motion(grid)
    fine = _samples(dyn, grid, q, qd, qdd, ys)
    result = Replay(t=grid, p=ys[:, :m], pd=ys[:, m:], deviation=0.0, fine=fine)
    _hold(dyn, result, q[-1], extra, hold_dt)
    return result


def samples(system: PartitionedSystem, t, q, qd, qdd, y) -> dict:
    """The replayed motion's full state, passive accelerations (the passive rows of (1)),
    joint torques and base wrench (numeric Pinocchio) at times t, from the active motion and the
    replayed passive states y = [p, p']."""
    return _samples(NumericDynamics(system), t, q, qd, qdd, y)


def _samples(dyn, t, q, qd, qdd, y) -> dict:
    m = dyn.system.m
    p, pd = y[:, :m], y[:, m:]
    pdd = np.array([dyn.passive_acceleration(p[i], pd[i], q[i], qd[i], qdd[i])
                    for i in range(len(t))]) if m else np.zeros((len(t), 0))
    tau, wrench = zip(*(dyn.torques_and_wrench(p[i], q[i], pd[i], qd[i], pdd[i], qdd[i])
                        for i in range(len(t))), strict=True)
    out = {"t": t, "q": q, "qd": qd, "qdd": qdd, "p": p, "pd": pd, "pdd": pdd,
           "tau": np.array(tau), "wrench": np.array(wrench)}
    # the static part of the wrench: the arm's weight at rest in the same configuration
    zero_m, zero_n = np.zeros(m), np.zeros(dyn.system.n)
    out["static_wrench"] = np.array([dyn.torques_and_wrench(p[i], q[i], zero_m, zero_n, zero_m,
                                                            zero_n)[1] for i in range(len(t))]) \
        if dyn.system.gravity_acts else np.zeros_like(out["wrench"])
    return out


def _hold(dyn, result: Replay, q_final, extra: float, dt: float) -> None:
    """Arm held still at q_final for ``extra`` seconds: what passive motion is left."""
    system = dyn.system
    m = system.m
    if m == 0:
        return
    p_T, pd_T = result.p[-1], result.pd[-1]
    # a free base under gravity has no equilibrium (it falls): no residual figure there
    has_equilibrium = not (system.has_free_base and system.gravity_acts)
    p_eq = None
    if has_equilibrium:
        p_eq = static_equilibrium(system, q_final, p0=p_T) if system.has_potential else \
            p_T.copy()
        result.residual_energy = dyn.passive_energy(p_T, pd_T, q_final, p_eq)
    else:
        result.residual_energy = None
    result.p_equilibrium = p_eq
    zero = np.zeros(system.n)
    times = np.linspace(0.0, extra, max(2, round(extra / dt) + 1)) if extra > 0 else \
        np.zeros(1)

    rhs = dyn.passive_ode(lambda t: (q_final, zero, zero))
    if extra > 0:
        y = dopri5(rhs, 0.0, np.concatenate([p_T, pd_T]), times[-1], rtol=HOLD_RTOL,
                   atol=HOLD_ATOL)(times)
        p_hold, pd_hold = y[:, :m], y[:, m:]
    else:
        p_hold, pd_hold = p_T[None], pd_T[None]
    result.hold = {"t": result.t[-1] + times, "p": p_hold, "pd": pd_hold}
    if has_equilibrium:
        result.hold["energy"] = np.array([dyn.passive_energy(p_hold[i], pd_hold[i], q_final,
                                                             p_eq) for i in range(len(times))])
        result.residual_amplitude = np.abs(p_hold - p_eq).max(axis=0)


def torque_replay(system, t_points: np.ndarray, tau_points: np.ndarray, x0: np.ndarray,
                  v0: np.ndarray, t_eval: np.ndarray) -> dict:
    """Open-loop replay: ``pin.aba`` driven by the planned torques (linear between points);
    passive coordinates feel F_p. Returns the full state at ``t_eval``."""
    model, data = system.model, system.model.createData()
    P, Q = system.passive_index, system.active_index
    nv = model.nv

    def rhs(t, y):
        x, v = y[:nv], y[nv:]
        tau = np.zeros(nv)
        tau[Q] = np.array([np.interp(t, t_points, tau_points[:, j]) for j in range(len(Q))])
        tau[P] = system.passive_forces(x[P], v[P])
        return np.concatenate([v, pin.aba(model, data, x, v, tau)])

    y = dopri5(rhs, t_eval[0], np.concatenate([x0, v0]), t_eval[-1], rtol=1e-9,
               atol=1e-11)(t_eval)
    x, v = y[:, :nv], y[:, nv:]
    return {"t": t_eval, "p": x[:, P], "q": x[:, Q], "pd": v[:, P], "qd": v[:, Q]}
