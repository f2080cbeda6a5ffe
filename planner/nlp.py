"""The transcribed NLP, built once and solved many times.

Decision vector ``w`` (blocks, in order): the knot values ``[p; q; pd; qd; pdd; qdd]`` (one column
per knot), the passive midpoint accelerations (Hermite-Simpson), the joint torques ``tau`` at every
collocation point, the base wrench at every point (when ``base_reaction`` is weighted), the final
time (free T), and the passive equilibrium ``p_eq`` (residual vibration under gravity).

Torques and wrenches are *lifted*: they are variables tied to the dynamics by equality
constraints, ``tau_j = tau_q(z_j)`` and ``wrench_j = wrench(z_j)``, so that effort, smoothness and
base reaction are quadratic in ``w`` and the torque limits are simple bounds. Constraints ``g``:
the scheme's defects (linear for a fixed T), a free base's conserved momentum at the knots in
place of its velocity defects (``system.conserved_momentum``), at every point ``[tau_p - F_p;
tau_q - tau_j; wrench - wrench_j](z_j)`` (the passive rows of (1) are the dynamics), and terminal
conditions.

Derivatives, ``derivatives="structured"`` (the default for a fixed T): the Lagrangian is a sum of
per-point terms of ``z_j = A_j w`` plus a quadratic and a small terminal part, so its Jacobian and
Hessian are assembled from per-point CasADi functions (built once per system, mapped over the
points) by constant sparse scatter matrices, ``sum_j A_j^T H_j A_j``: no derivative generation of
the whole graph. ``derivatives="casadi"`` lets CasADi differentiate the expanded graph instead
(used for a free final time, and by the tests to cross-check the assembly).
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from planner import objectives
from planner.errors import InputError
from planner.problem import PlanningProblem
from planner.transcription import Trajectory, Transcription

WARM_START = {"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-6,
              "ipopt.warm_start_mult_bound_push": 1e-6}
COMPILE_ABOVE = 40_000  # per-point derivative instructions above which "auto" compiles
THREADS = max(1, min(2, os.cpu_count() or 1))
THREADED_WORK = 100_000  # instructions per mapped call above which it runs on THREADS
COMPILED_SPEEDUP = 5.0  # compiled per-point derivatives over interpreted ones, at the least:
# 4.5x (P1 point_jacobian, 1.6 k instructions) to 15x (P3 point_hessian, 56 k), 101 points


def conserved_components(problem: PlanningProblem) -> list[tuple[int, int]]:
    """The free-base momentum components the NLP keeps as rows (``conserved_momentum``), none
    with a passive goal: the last knot's row would hold fixed values only."""
    return [] if problem.p_goal is not None else problem.system.conserved_momentum()


def _mapped(function: ca.Function, K: int, work: float | None = None) -> ca.Function:
    """``function`` over K points, on the machine's cores when the work pays for starting the
    threads (each call starts them: P2's per-point functions, 11-76 k instructions over the
    points, took 5 ms more per solve on two threads than on one). ``work``: the function's
    instructions when it cannot say (compiled), in interpreted-instruction equivalents."""
    if work is None:
        work = function.n_instructions()
    if THREADS > 1 and work * K >= THREADED_WORK:
        return function.map(K, "thread", THREADS)
    return function.map(K)


@dataclass(frozen=True)
class Layout:
    """Sizes and offsets of the blocks of the decision vector."""

    nv: int
    m: int
    knots: int
    mids: int  # intervals with midpoint accelerations (Hermite-Simpson), else 0
    points: int
    n_tau: int
    n_wrench: int  # 6 when the base wrench is lifted, else 0
    mid_rows: int  # rows of the midpoint block: 3 nv (separated) or m (compressed)
    free_time: bool
    equilibrium: int  # size of p_eq (0 when not a variable)

    def sizes(self) -> list[tuple[str, int, int]]:
        """(name, rows, columns) of the blocks, in order."""
        return [("X", 3 * self.nv, self.knots), ("M", self.mid_rows, self.mids),
                ("tau", self.n_tau, self.points), ("wrench", self.n_wrench, self.points),
                ("T", int(self.free_time), 1), ("p_eq", self.equilibrium, 1)]

    @property
    def size(self) -> int:
        return sum(r * c for _, r, c in self.sizes())

    def offsets(self) -> dict[str, tuple[int, int, int]]:
        out, start = {}, 0
        for name, rows, cols in self.sizes():
            out[name] = (start, rows, cols)
            start += rows * cols
        return out

    def split(self, w) -> dict:
        """The blocks of a flat vector (CasADi or numpy), as matrices (None when empty)."""
        out = {}
        for name, (start, rows, cols) in self.offsets().items():
            if rows * cols == 0:
                out[name] = None
                continue
            block = w[start:start + rows * cols]
            out[name] = ca.reshape(block, rows, cols) if isinstance(block, (ca.MX, ca.SX, ca.DM)) \
                else np.reshape(block, (rows, cols), order="F")
        return out

    def flatten(self, **blocks) -> np.ndarray:
        parts = []
        for name, rows, cols in self.sizes():
            if rows * cols == 0:
                continue
            value = np.asarray(blocks.get(name, 0.0), dtype=float)
            value = value.reshape(rows, cols, order="F") if value.size == rows * cols else \
                np.broadcast_to(value, (rows, cols))
            parts.append(np.reshape(value, -1, order="F"))
        return np.concatenate(parts) if parts else np.zeros(0)


class CollocationNLP:
    """The transcribed problem; ``solve(guess)`` runs IPOPT from an initial guess."""

    def __init__(self, problem: PlanningProblem, transcription: Transcription, *,
                 ipopt: dict[str, Any] | None = None, quiet: bool = False,
                 derivatives: str = "structured", compile: bool | str = "auto",
                 midpoints: str = "compressed", conserve_momentum: bool = True) -> None:
        start = time.perf_counter()
        self.problem, self.transcription = problem, transcription
        system = self.system = problem.system
        weights = problem.weights
        m, n = system.m, system.n
        nv = m + n
        N, K = transcription.intervals, transcription.points
        self.derivatives = "casadi" if problem.free_time else derivatives
        self.compile = compile
        self.quiet = quiet
        self.compiled = False
        lift_wrench = bool(weights.reaction_force or weights.reaction_moment)
        self.uses_equilibrium = bool(weights.residual_vibration and problem.gravity_acts)
        self.layout = layout = Layout(
            nv=nv, m=m, knots=N + 1, mids=N if transcription.has_midpoints else 0, points=K,
            n_tau=n, n_wrench=6 if lift_wrench else 0,
            mid_rows=3 * nv if midpoints == "separated" else m, free_time=problem.free_time,
            equilibrium=m if self.uses_equilibrium else 0)

        w = self.w = ca.MX.sym("w", layout.size)
        b = layout.split(w)
        X = b["X"]
        T = b["T"] if problem.free_time else problem.duration
        h = T / N
        pos, vel, acc = X[:nv, :], X[nv:2 * nv, :], X[2 * nv:, :]
        ends = (pos[:, :-1], vel[:, :-1], acc[:, :-1], pos[:, 1:], vel[:, 1:], acc[:, 1:])
        # Hermite-Simpson: the active midpoint accelerations are the knot mean, so the active
        # motion is a C2 cubic spline (free ones let IPOPT ring between knots and midpoints,
        # exploiting the grid); the passive ones are free, fixed by the dynamics there.
        # "compressed": the midpoint states are expressions of the knots (fewer variables);
        # "separated": they are variables tied to the knots by linear constraints (each point's
        # Hessian block stays its own).
        A_mid = None
        points = X
        links = []
        if transcription.has_midpoints:
            pos_c, vel_c = transcription.midpoint_state(*ends, h)
            mean_acc = 0.5 * (acc[m:, :-1] + acc[m:, 1:])
            if midpoints == "separated":
                Mz = b["M"]
                links = [Mz[:nv, :] - pos_c, Mz[nv:2 * nv, :] - vel_c,
                         Mz[2 * nv + m:, :] - mean_acc]
            else:
                Mz = ca.vertcat(pos_c, vel_c, *([b["M"]] if m else []), mean_acc)
            A_mid = Mz[2 * nv:, :]
            points = ca.horzcat(X, Mz)
        pos_defect, vel_defect = transcription.defects(*ends, A_mid, h)
        self._points = points

        # A free base's momentum is conserved (7): at knots 1..N its conserved components are
        # rows h_c(z_k) = h_c(z_0), in place of those base coordinates' velocity defects. The
        # count is unchanged, and the discrete plan then keeps the momentum the replay keeps:
        # with the velocity defects the quadrature error of the accelerations accumulated into
        # a momentum, and a drift of the base (P1, 50 intervals: 1.1e-4 -> 1.4e-5 rad, m).
        conserved = conserved_components(problem) if conserve_momentum else []
        self.conserved = tuple(component for _, component in conserved)
        if conserved:
            replaced = {coordinate for coordinate, _ in conserved}
            vel_defect = vel_defect[[i for i in range(nv) if i not in replaced], :]
            momentum_rows = [ca.vec(_mapped(system.point_functions.momentum(self.conserved),
                                            N)(X[:, 1:]))]
        else:
            momentum_rows = []

        pf = system.point_functions
        constraint = pf.constraint(lift_wrench)
        outputs = _mapped(constraint, K)(points)
        residual, tau_z = outputs[0], outputs[1]
        lifted = [tau_z - b["tau"]]
        if lift_wrench:
            lifted.append(outputs[2] - b["wrench"])
        point_rows = ca.vertcat(residual, *lifted)  # rows_pt x K, one column per point
        self.rows_per_point = point_rows.shape[0]

        # objective: quadratic in w (for a fixed T) plus terminal terms
        q = ca.DM(transcription.quadrature())
        tau_v = b["tau"]
        terms: dict[str, Any] = {}
        if lift_wrench:
            wr = b["wrench"]
            terms["base_reaction"] = T * (
                weights.reaction_force * ca.mtimes(ca.sum1(wr[:3, :] ** 2), q)
                + weights.reaction_moment * ca.mtimes(ca.sum1(wr[3:, :] ** 2), q))
        if np.any(weights.base_motion):
            pd_points = points[nv:nv + m, :]
            terms["base_motion"] = T * ca.mtimes(
                ca.mtimes(ca.DM(weights.base_motion).T, pd_points**2), q)
        if weights.effort:
            terms["effort"] = T * weights.effort * ca.mtimes(ca.sum1(tau_v**2), q)
        if weights.smoothness:
            order = list(transcription.time_order())
            dt = T / (K - 1)
            terms["smoothness"] = weights.smoothness * ca.sumsqr(
                ca.diff(tau_v[:, order], 1, 1)) / dt
        if weights.time:
            terms["time"] = weights.time * T
        quadratic = sum(terms.values()) if terms else ca.MX(0)

        # terminal variables u = [pos_N; vel_N; p_eq]: terminal cost and constraints
        u = ca.vertcat(pos[:, -1], vel[:, -1], *([b["p_eq"]] if self.uses_equilibrium else []))
        self._u = u
        end = objectives.terminal(problem, self.uses_equilibrium)
        f_T, g_T = end.function()(u)
        if end.terms:
            values = end.terms_function().call([u])
            terms.update(dict(zip(end.terms, values, strict=True)))
        self.term_names = list(terms)
        self._terms = ca.Function("terms", [w], list(terms.values()))
        objective = quadratic + f_T

        g_blocks = [ca.vertcat(ca.vec(ca.vertcat(pos_defect, vel_defect)),
                               *[ca.vec(link) for link in links]), *momentum_rows,
                    ca.vec(point_rows), g_T]
        self.g = ca.vertcat(*g_blocks)
        self.f = objective
        self.n_defects = g_blocks[0].shape[0]  # the linear ones
        self.n_momentum = len(self.conserved) * N
        self.first_point_row = self.n_defects + self.n_momentum
        self.lbw, self.ubw = self._variable_bounds()
        self.lbg, self.ubg = self._constraint_bounds(g_T.shape[0], (end.lower, end.upper))
        self._tau_fn = ca.Function("tau", [w], [b["tau"]])

        # adaptive barrier updates, and IPOPT started at the warm start as given (pushed 1e-6,
        # not 1e-2, into the bounds): see the ablation table of `planner bench solve` for what
        # each buys; a case may override either. Without a guess (warm start "none") the
        # default start is used (``WARM_START`` dropped).
        options = {"ipopt.tol": 1e-8, "ipopt.max_iter": 1000, "ipopt.mu_strategy": "adaptive",
                   **WARM_START, "ipopt.print_level": 0 if quiet else 5, "ipopt.sb": "yes",
                   "print_time": False}
        for key, value in (ipopt or {}).items():
            options[f"ipopt.{key}"] = value
        # the objective is scaled per solve (a parameter): its gradients shrink like 1/N with
        # the quadrature weights, which makes IPOPT's dual tolerance ever tighter on fine grids
        self.scale = ca.MX.sym("scale")
        nlp = {"x": w, "p": self.scale, "f": self.scale * objective, "g": self.g}
        if self.derivatives == "structured":
            options.update(self._structured(quadratic, point_rows, u, end))
        else:
            options["expand"] = True
        self._nlp, self._options, self._cold = nlp, options, None
        self._user_options = {f"ipopt.{k}" for k in (ipopt or {})}
        try:
            self.solver = ca.nlpsol("planner", "ipopt", nlp, options)
        except RuntimeError as error:
            if not ipopt:
                raise
            user = {f"ipopt.{k}" for k in ipopt}
            ca.nlpsol("check", "ipopt", nlp, {k: v for k, v in options.items()
                                              if k not in user})  # fine without them?
            detail = str(error).strip().splitlines()[-1]
            raise InputError(f"IPOPT rejected the options: {detail}",
                             file=problem.case.label, field="solver.ipopt") from None
        self.build_time = time.perf_counter() - start

    # -- structured derivatives ----------------------------------------------------------------

    def _structured(self, quadratic, point_rows, u, end: objectives.Terminal) -> dict:
        """Custom ``jac_g`` and ``hess_lag`` assembled from per-point functions."""
        layout, w = self.layout, self.w
        nw, K = layout.size, self.transcription.points
        pf = self.system.point_functions
        lift_wrench = layout.n_wrench > 0
        ws = ca.SX.sym("w", nw)
        as_sx = ca.Function("as_sx", [w], [ca.vec(self._points), quadratic, u,
                                           self.g[:self.n_defects]]).expand()
        Z_s, quad_s, u_s, defects_s = as_sx(ws)
        zero = np.zeros(nw)
        A_matrix = ca.Function("A", [ws], [ca.jacobian(Z_s, ws)])(zero)  # points = A w
        A = _Rows(A_matrix)
        D = ca.Function("D", [ws], [ca.jacobian(defects_s, ws)])(zero)  # defects = D w
        Q = ca.Function("Q", [ws], [ca.triu(ca.hessian(quad_s, ws)[0])])(zero)
        U = ca.Function("U", [ws], [ca.jacobian(u_s, ws)])(zero)  # u = U w (a selection)
        z_size = 3 * layout.nv
        lifted = self._lifted_jacobian()  # d(point rows)/d(lifted tau, wrench) = -I

        derivatives = [pf.point_jacobian(lift_wrench), pf.point_hessian(lift_wrench)]
        if self.conserved:
            derivatives += [pf.momentum_jacobian(self.conserved),
                            pf.momentum_hessian(self.conserved)]
        jac_pt, hess_pt, *momentum = self._maybe_compiled(*derivatives)
        # compiled code runs 5-15x faster than CasADi's interpreter: that much less work to
        # share between threads
        work = [f.n_instructions() / (COMPILED_SPEEDUP if self.compiled else 1.0)
                for f in derivatives]
        rows_pt = self.rows_per_point
        # per-point z-jacobian of the point rows: the constraint function's outputs stacked
        J_sp = jac_pt.sparsity_out(0)
        H_sp = hess_pt.sparsity_out(0)
        row_offsets = np.arange(K) * rows_pt + self.first_point_row
        ng = self.g.shape[0]
        S_J, J_global = _jacobian_scatter(A, z_size, J_sp, row_offsets, K, ng)
        S_H, H_global = _hessian_scatter(A, z_size, H_sp, K)

        # Jacobian: defects (constant), points (scattered + lifted), terminal (small, via U)
        n_T = end.constraints.shape[0]
        Ud = U
        jac_T_fn = ca.Function("jac_T", [end.u], [ca.jacobian(end.constraints, end.u)])
        jac_T = ca.mtimes(jac_T_fn(u), Ud) if n_T else ca.MX(0, nw)
        Zm = ca.reshape(self._points, z_size, K)
        J_vals = _nonzeros(_mapped(jac_pt, K, work[0])(Zm))
        J_points = ca.sparsity_cast(ca.mtimes(S_J, J_vals), J_global)
        n_pt_rows = rows_pt * K
        jac = ca.vertcat(D, ca.MX(self.n_momentum + n_pt_rows, nw), jac_T) + J_points + lifted

        # Hessian of the Lagrangian: points (scattered), quadratic (constant), terminal
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
        weight_f = lam_f * self.scale  # the objective's weight in the Lagrangian
        first = self.first_point_row
        lam_pts = ca.reshape(lam_g[first:first + n_pt_rows], rows_pt, K)
        lam_T = lam_g[first + n_pt_rows:]
        lam_dynamics = lam_pts[:pf.constraint_rows(lift_wrench), :]
        H_vals = _nonzeros(_mapped(hess_pt, K, work[1])(Zm, lam_dynamics))
        H_points = ca.sparsity_cast(ca.mtimes(S_H, H_vals), H_global)
        sigma, mu = ca.SX.sym("sigma"), ca.SX.sym("mu", n_T)
        f_end = sum(end.terms.values()) if end.terms else ca.SX(0)
        L_T = sigma * f_end + ca.dot(mu, end.constraints)
        hess_T_fn = ca.Function("hess_T", [end.u, sigma, mu], [ca.hessian(L_T, end.u)[0]])
        H_T = hess_T_fn(u, weight_f, lam_T)
        hess = H_points + weight_f * Q + ca.triu(ca.mtimes(ca.mtimes(Ud.T, H_T), Ud))
        if self.conserved:  # the momentum rows at knots 1..N: points 1..N of A
            jac_h, hess_h = momentum
            N, n_c = self.transcription.intervals, len(self.conserved)
            A_knots = _Rows(A_matrix[z_size:(N + 1) * z_size, :])
            Z_knots = Zm[:, 1:N + 1]
            S_Jh, Jh_global = _jacobian_scatter(A_knots, z_size, jac_h.sparsity_out(0),
                                                self.n_defects + np.arange(N) * n_c, N, ng)
            J_h = _nonzeros(_mapped(jac_h, N, work[2])(Z_knots))
            jac += ca.sparsity_cast(ca.mtimes(S_Jh, J_h), Jh_global)
            lam_h = ca.reshape(lam_g[self.n_defects:first], n_c, N)
            S_Hh, Hh_global = _hessian_scatter(A_knots, z_size, hess_h.sparsity_out(0), N)
            H_h = _nonzeros(_mapped(hess_h, N, work[3])(Z_knots, lam_h))
            hess += ca.sparsity_cast(ca.mtimes(S_Hh, H_h), Hh_global)
        jac_g = ca.Function("jac_g", [w, self.scale], [self.g, jac])
        hess_lag = ca.Function("hess_lag", [w, self.scale, lam_f, lam_g], [hess])
        return {"jac_g": jac_g, "hess_lag": hess_lag}

    def _maybe_compiled(self, *functions: ca.Function) -> list[ca.Function]:
        """The per-point derivative functions, compiled to C when asked (``compile: true``),
        or with ``auto`` when already cached or large (the compile is paid once per system,
        then cached on disk)."""
        from planner import codegen

        if self.compile is False:
            return list(functions)
        if not codegen.compiler_available():
            if self.compile is True:
                raise InputError("no C compiler found (install gcc, or set CC)",
                                 file=self.problem.case.label, field="solver.compile")
            return list(functions)
        large = sum(f.n_instructions() for f in functions) > COMPILE_ABOVE
        cached = all(map(codegen.is_cached, functions))
        if self.compile == "auto" and not (large or cached):
            return list(functions)
        if not cached and not self.quiet:
            print(f"planner: compiling the per-point derivatives of {self.system.name} with "
                  f"{codegen.compiler()} (once; cached in {codegen.cache_dir()})",
                  file=sys.stderr, flush=True)
        try:
            compiled = codegen.compiled_many(list(functions))
        except (RuntimeError, OSError) as error:
            print(f"planner: compiling failed ({str(error).splitlines()[0]}); using the "
                  "interpreted functions", file=sys.stderr)
            return list(functions)
        self.compiled = True
        return compiled

    def _lifted_jacobian(self) -> ca.DM:
        """The constant -I of the point rows ``tau(z_j) - tau_j`` (and wrench) in the lifted
        variables, as a sparse block of jac_g."""
        layout, m = self.layout, self.system.m
        rows_pt, K = self.rows_per_point, self.transcription.points
        rows, cols = [], []
        for name, first_row in (("tau", m), ("wrench", m + layout.n_tau)):
            start, size, _ = layout.offsets()[name]
            if size == 0:
                continue
            j, i = np.divmod(np.arange(size * K), size)
            rows.append(self.first_point_row + j * rows_pt + first_row + i)
            cols.append(start + j * size + i)
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        return _triplet(rows, cols, -np.ones(len(rows)), (self.g.shape[0], layout.size))

    # -- bounds --------------------------------------------------------------------------------

    def _variable_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        problem, layout = self.problem, self.layout
        m, nv = self.system.m, layout.nv
        lo = np.full((3 * nv, layout.knots), -np.inf)
        hi = np.full((3 * nv, layout.knots), np.inf)
        lo[:m], hi[:m] = problem.passive_lower[:, None], problem.passive_upper[:, None]
        lo[m:nv], hi[m:nv] = problem.position_lower[:, None], problem.position_upper[:, None]
        lo[nv + m:2 * nv] = -problem.velocity_limit[:, None]
        hi[nv + m:2 * nv] = problem.velocity_limit[:, None]

        def fix(rows, k, value):
            lo[rows, k] = value
            hi[rows, k] = value

        fix(slice(0, m), 0, problem.p_start)
        fix(slice(m, nv), 0, problem.q_start)
        fix(slice(nv, nv + m), 0, problem.pd_start)
        fix(slice(nv + m, 2 * nv), 0, 0.0)
        if problem.q_goal is not None:
            fix(slice(m, nv), -1, problem.q_goal)
        fix(slice(nv + m, 2 * nv), -1, 0.0)
        if problem.rest == "acceleration":
            fix(slice(2 * nv + m, 3 * nv), 0, 0.0)
            fix(slice(2 * nv + m, 3 * nv), -1, 0.0)
        if problem.p_goal is not None:
            fix(slice(0, m), -1, problem.p_goal)
            fix(slice(nv, nv + m), -1, 0.0)
        torque = np.repeat(problem.torque_limit[:, None], layout.points, axis=1)
        T_lo, T_hi = problem.duration_bounds
        lower = layout.flatten(X=lo, M=-np.inf, tau=-torque, wrench=-np.inf, T=T_lo,
                               p_eq=-np.inf)
        upper = layout.flatten(X=hi, M=np.inf, tau=torque, wrench=np.inf, T=T_hi, p_eq=np.inf)
        return lower, upper

    def _constraint_bounds(self, n_terminal: int, terminal_bounds) -> tuple[np.ndarray,
                                                                              np.ndarray]:
        n_eq = self.first_point_row + self.rows_per_point * self.transcription.points
        lo_T, hi_T = terminal_bounds
        assert len(lo_T) == n_terminal
        equal = np.zeros(n_eq)
        if self.conserved:  # h_c(z_k) = h_c(z_0), the momentum of the start state
            equal[self.n_defects:self.first_point_row] = np.tile(self.start_momentum(),
                                                                  self.transcription.intervals)
        return (np.concatenate([equal, lo_T]), np.concatenate([equal, hi_T]))

    def start_momentum(self) -> np.ndarray:
        """The conserved momentum components at t = 0 (the start state, joints at rest)."""
        problem, nv = self.problem, self.layout.nv
        z0 = np.zeros(3 * nv)
        z0[:nv] = np.concatenate([problem.p_start, problem.q_start])
        z0[nv:nv + self.system.m] = problem.pd_start
        h = self.system.point_functions.momentum(self.conserved)(z0)
        return np.array(h).ravel()

    # -- solving -------------------------------------------------------------------------------

    def objective_scale(self) -> float:
        """The objective's scale for IPOPT: N / 50. Each variable's share of a quadrature
        shrinks like 1/N, and with it the objective gradient that IPOPT's dual tolerance is
        measured against; without this, P1 on 400 intervals took 451 iterations, with it 24.
        (A warm-start-independent rule: the same problem gets the same tolerance.)"""
        return max(1.0, self.transcription.intervals / 50.0)

    def solve(self, guess: np.ndarray | None) -> dict:
        start = time.perf_counter()
        x0 = np.clip(np.zeros(self.layout.size) if guess is None else guess, self.lbw, self.ubw)
        scale = self.objective_scale()
        solver = self.solver if guess is not None else self._cold_solver()
        result = solver(x0=x0, p=scale, lbx=self.lbw, ubx=self.ubw, lbg=self.lbg, ubg=self.ubg)
        stats = solver.stats()
        if stats.get("return_status") == "Invalid_Option":  # e.g. an HSL solver, no library
            raise InputError("IPOPT refused the options at run time (Invalid_Option; a linear "
                             "solver whose library is missing?)", file=self.problem.case.label,
                             field="solver.ipopt")
        return {"w": np.array(result["x"]).ravel(), "f": float(result["f"]) / scale,
                "stats": {**stats, "objective_scale": scale},
                "solve_time": time.perf_counter() - start}

    def _cold_solver(self) -> ca.Function:
        """The solver without the warm-start options (built on first use): IPOPT's own
        initialization for a start that is no guess."""
        if self._cold is None:
            options = {k: v for k, v in self._options.items()
                       if k not in WARM_START or k in self._user_options}
            self._cold = ca.nlpsol("planner", "ipopt", self._nlp, options)
        return self._cold

    def guess_from(self, traj: Trajectory, tau: np.ndarray, wrench: np.ndarray | None, T: float,
                   p_eq: np.ndarray | None) -> np.ndarray:
        """A decision vector from a trajectory and the torques/wrenches at the points."""
        m = self.system.m
        X = np.vstack([traj.pos.T, traj.vel.T, traj.acc.T])
        M = 0.0
        if traj.mid_acc is not None:
            h = traj.t[1] - traj.t[0]
            ends = (traj.pos[:-1], traj.vel[:-1], traj.acc[:-1], traj.pos[1:], traj.vel[1:],
                    traj.acc[1:])
            pos_c, vel_c = self.transcription.midpoint_state(*ends, h)
            M = np.vstack([pos_c.T, vel_c.T, traj.mid_acc.T]) if self.layout.mid_rows > m \
                else traj.mid_acc[:, :m].T
        return self.layout.flatten(X=X, M=M, tau=tau.T,
                                   wrench=0.0 if wrench is None else wrench.T, T=T,
                                   p_eq=0.0 if p_eq is None else p_eq)

    def unpack(self, w: np.ndarray) -> tuple[Trajectory, np.ndarray, float, np.ndarray | None]:
        """Trajectory (all coordinates), torques at the points, T and p_eq of a solution."""
        b = self.layout.split(np.asarray(w, dtype=float))
        X, nv, m = b["X"], self.layout.nv, self.system.m
        T = float(b["T"][0, 0]) if b["T"] is not None else self.problem.duration
        t = np.linspace(0.0, T, self.layout.knots)
        acc = X[2 * nv:].T
        mid_acc = None
        if self.transcription.has_midpoints:
            if self.layout.mid_rows > m:
                mid_acc = b["M"][2 * nv:].T
            else:
                passive = b["M"].T if b["M"] is not None else np.zeros((self.layout.mids, 0))
                mid_acc = np.hstack([passive, 0.5 * (acc[:-1, m:] + acc[1:, m:])])
        traj = Trajectory(t=t, pos=X[:nv].T, vel=X[nv:2 * nv].T, acc=acc, mid_acc=mid_acc)
        p_eq = b["p_eq"].ravel() if b["p_eq"] is not None else None
        return traj, b["tau"].T, T, p_eq

    def objective_terms(self, w: np.ndarray) -> dict[str, float]:
        values = self._terms.call([ca.DM(w)])
        return {name: float(v) for name, v in zip(self.term_names, values, strict=True)}


# -- sparse assembly helpers ---------------------------------------------------------------------


class _Rows:
    """Row access to a sparse CasADi matrix (CSR arrays)."""

    def __init__(self, matrix: ca.DM) -> None:
        rows, cols = (np.array(v, dtype=np.int64) for v in matrix.sparsity().get_triplet())
        values = np.array(matrix.nonzeros())
        order = np.lexsort((cols, rows))
        self.indices, self.data = cols[order], values[order]
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=matrix.shape[0]))])
        self.shape = matrix.shape


def _triplet(rows, cols, values, shape) -> ca.DM:
    """A sparse DM from triplets, duplicates summed."""
    keys = np.asarray(cols, dtype=np.int64) * shape[0] + np.asarray(rows, dtype=np.int64)
    unique, inverse = np.unique(keys, return_inverse=True)
    summed = np.bincount(inverse, weights=values, minlength=len(unique))
    sp = ca.Sparsity.triplet(shape[0], shape[1], (unique % shape[0]).tolist(),
                             (unique // shape[0]).tolist())
    return ca.DM(sp, summed)


def _nonzeros(expr: ca.MX) -> ca.MX:
    """The nonzeros of a sparse expression as a dense column (their storage order)."""
    return ca.sparsity_cast(expr, ca.Sparsity.dense(expr.nnz(), 1))


def _global_pattern(rows: np.ndarray, cols: np.ndarray, shape) -> tuple[ca.Sparsity, np.ndarray]:
    """A CasADi sparsity holding (rows, cols), and each pair's position in its nonzeros."""
    keys = cols.astype(np.int64) * shape[0] + rows
    unique, inverse = np.unique(keys, return_inverse=True)  # column-major = CasADi's order
    sp = ca.Sparsity.triplet(shape[0], shape[1], (unique % shape[0]).tolist(),
                             (unique // shape[0]).tolist())
    return sp, inverse


def _expand_rows(A: _Rows, rows: np.ndarray):
    """For each requested row of A, its entries: (which request, column, value)."""
    lengths = A.indptr[rows + 1] - A.indptr[rows]
    request = np.repeat(np.arange(len(rows)), lengths)
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    entry = A.indptr[rows][request] + np.arange(len(request)) - offsets[request]
    return request, A.indices[entry], A.data[entry]


def _scatter(rows, cols, src, coef, n_src: int, shape) -> tuple[ca.DM, ca.Sparsity]:
    """S and the global sparsity with nz(global) = S @ source values (duplicates summed)."""
    keep = coef != 0.0
    rows, cols, src, coef = rows[keep], cols[keep], src[keep], coef[keep]
    sp, position = _global_pattern(rows, cols, shape)
    return _triplet(position, src, coef, (sp.nnz(), n_src)), sp


def _jacobian_scatter(A: _Rows, z_size: int, J_sp: ca.Sparsity,
                      row_offsets: np.ndarray, K: int, n_rows: int):
    """Scatter of the per-point Jacobians J_j (pattern J_sp) into the rows J_j A_j of jac_g."""
    J_rows, J_cols = (np.array(v) for v in J_sp.get_triplet())
    nnz_pt = len(J_rows)
    point = np.repeat(np.arange(K), nnz_pt)
    local = np.tile(np.arange(nnz_pt), K)
    request, cols, coef = _expand_rows(A, point * z_size + J_cols[local])
    rows = row_offsets[point[request]] + J_rows[local[request]]
    src = point[request] * nnz_pt + local[request]
    return _scatter(rows, cols, src, coef, nnz_pt * K, (n_rows, A.shape[1]))


def _hessian_scatter(A: _Rows, z_size: int, H_sp: ca.Sparsity, K: int):
    """Scatter of the per-point Hessians H_j (full pattern H_sp) into triu(sum A_j^T H_j A_j)."""
    H_rows, H_cols = (np.array(v) for v in H_sp.get_triplet())
    nnz_pt = len(H_rows)
    point = np.repeat(np.arange(K), nnz_pt)
    local = np.tile(np.arange(nnz_pt), K)
    r1, r2 = point * z_size + H_rows[local], point * z_size + H_cols[local]
    len1 = A.indptr[r1 + 1] - A.indptr[r1]
    len2 = A.indptr[r2 + 1] - A.indptr[r2]
    pairs = len1 * len2
    k = np.repeat(np.arange(len(r1)), pairs)
    t = np.arange(len(k)) - np.concatenate([[0], np.cumsum(pairs)[:-1]])[k]
    e1 = A.indptr[r1[k]] + t // len2[k]
    e2 = A.indptr[r2[k]] + t % len2[k]
    g1, g2 = A.indices[e1], A.indices[e2]
    upper = g1 <= g2
    nw = A.shape[1]
    src = (point[k] * nnz_pt + local[k])[upper]
    return _scatter(g1[upper], g2[upper], src, (A.data[e1] * A.data[e2])[upper], nnz_pt * K,
                    (nw, nw))
