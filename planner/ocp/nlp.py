"""The transcribed NLP, built once and solved many times.

Decision vector ``w`` (blocks, in order): the knot values ``[p; q; pd; qd; pdd; qdd]`` (one column
per knot), the passive midpoint accelerations (Hermite-Simpson), the joint torques ``tau`` at every
collocation point, the base wrench at every point (when ``base_reaction`` is weighted), the final
time (free T), and the passive equilibrium ``p_eq`` (residual vibration under gravity).

Torques and wrenches are *lifted*: they are variables tied to the dynamics by equality
constraints, ``tau_j = tau_q(z_j)`` and ``wrench_j = wrench(z_j)``, so that effort, smoothness and
base reaction are quadratic in ``w`` and the torque limits are simple bounds. Constraints ``g``:
the scheme's defects (linear in ``w``), a free base's conserved momentum at the knots in place
of its velocity defects (``system.conserved_momentum``), at every point ``[tau_p - F_p;
tau_q - tau_j; wrench - wrench_j](z_j)`` (the passive rows of (1) are the dynamics), and terminal
conditions (``planner.ocp.terminal``).

What a re-solve may change is not built in: the start, the goal and the limits are bounds; the
duration (a fixed T), the objective's weights, the start attitude and an operational goal's
position and rotation are NLP parameters (``Parameters``). ``solve(guess, problem)`` takes any
problem of the same ``structure()`` as the one it was built for.

Derivatives, ``derivatives="structured"`` (the default for a fixed T): assembled from per-point
functions (``planner.ocp.derivatives``). ``derivatives="casadi"`` lets CasADi differentiate the
expanded graph instead (used for a free final time, and by the tests to cross-check the
assembly).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from planner.errors import InputError, StructureError
from planner.interrupts import activity
from planner.ocp import costs
from planner.ocp import derivatives as dv
from planner.ocp.multipliers import REFINE_OPTIONS, Multipliers
from planner.ocp.points import PointFunctions
from planner.ocp.problem import PlanningProblem, structure_change
from planner.ocp.terminal import terminal_rows
from planner.ocp.transcription import Transcription, make_transcription
from planner.trajectory import Trajectory

WARM_START = {"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-6,
              "ipopt.warm_start_mult_bound_push": 1e-6}
# MUMPS without its own scaling of the KKT system (IPOPT's defaults: the MC64 permuting
# scaling 7 and the scaling 77, recomputed at every factorization; IPOPT scales the NLP itself),
# ordered by QAMD (pivot order 6) instead of MUMPS's automatic choice (AMF on small systems,
# METIS on larger ones: from 100 intervals on P3, 400 on P2): QAMD's factor grows linearly
# with the intervals (P2: x8.06 from 50 to 400, METIS x11.6; tests/ocp/test_nlp.py), and an
# iteration of P3 on 800 intervals costs 0.52 s instead of 1.65 (the per-iteration tables of
# two runs); the same iterations to the same J on the first grids, ur10_mast's 100 -> 72
LINEAR_SOLVER = {"ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0,
                 "ipopt.mumps_pivot_order": 6}


def conserved_components(problem: PlanningProblem) -> list[tuple[int, int]]:
    """The free-base momentum components the NLP keeps as rows (``conserved_momentum``), none
    with a passive goal: the last knot's row would hold fixed values only."""
    return [] if problem.p_goal is not None else problem.system.conserved_momentum()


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
    next_rows: int = 0  # stage form: each interval's controls of the next knot (else 0)

    def sizes(self) -> list[tuple[str, int, int]]:
        """(name, rows, columns) of the blocks, in order."""
        return [("X", 3 * self.nv, self.knots), ("M", self.mid_rows, self.mids),
                ("tau", self.n_tau, self.points), ("wrench", self.n_wrench, self.points),
                ("T", int(self.free_time), 1), ("p_eq", self.equilibrium, 1),
                ("Y", self.next_rows, self.knots - 1)]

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


class Parameters:
    """The NLP parameter vector: the objective's scale, the duration (fixed T), each cost term's
    weights, the start attitude (``base_attitude``), an operational goal's position and
    rotation (column-major), in this order; only those the problem has."""

    def __init__(self, problem: PlanningProblem, objective: costs.CostSum) -> None:
        blocks = [("scale", 1)]
        if not problem.free_time:
            blocks.append(("T", 1))
        blocks += [(term.name, term.size) for term in objective.terms]
        if "base_attitude" in objective.names:
            blocks.append(("attitude_start", 9))  # R_0, column-major
        goal = problem.task_goal
        if goal is not None and goal.position is not None:
            blocks.append(("goal_position", 3))
        if goal is not None and goal.rotation is not None:
            blocks.append(("goal_rotation", 9))
        self.slices, start = {}, 0
        for name, size in blocks:
            self.slices[name] = slice(start, start + size)
            start += size
        self.size = start
        self.costs = objective
        self.mx, self.sx = ca.MX.sym("par", self.size), ca.SX.sym("par", self.size)

    def index(self, name: str) -> int | None:
        return self.slices[name].start if name in self.slices else None

    def of(self, symbol, name: str):
        """The named block of a parameter symbol (MX or SX), or None."""
        return symbol[self.slices[name]] if name in self.slices else None

    def values(self, problem: PlanningProblem, scale: float) -> np.ndarray:
        out = np.zeros(self.size)
        out[self.slices["scale"]] = scale
        if "T" in self.slices:
            out[self.slices["T"]] = problem.duration
        for term in self.costs.terms:
            out[self.slices[term.name]] = term.weights(problem)
        if "attitude_start" in self.slices:
            R_0 = problem.system.base_rotation(problem.p_start)
            out[self.slices["attitude_start"]] = R_0.reshape(-1, order="F")
        if "goal_position" in self.slices:
            out[self.slices["goal_position"]] = problem.task_goal.position
        if "goal_rotation" in self.slices:
            out[self.slices["goal_rotation"]] = problem.task_goal.rotation.reshape(-1, order="F")
        return out


class CollocationNLP:
    """The transcribed problem; ``solve(guess, problem)`` runs IPOPT from an initial guess."""

    point_degree = 1  # the points' map z = A(T) w is affine in T

    @property
    def backend_name(self) -> str:
        return getattr(self, "backend", "ipopt")

    def __init__(self, problem: PlanningProblem, transcription: Transcription | None = None, *,
                 ipopt: dict[str, Any] | None = None, quiet: bool = False,
                 derivatives: str | None = None, compile: bool | str | None = None,
                 midpoints: str = "compressed", conserve_momentum: bool = True) -> None:
        start = time.perf_counter()
        settings = problem.settings
        self.problem, self.system = problem, problem.system
        self.transcription = transcription or make_transcription(
            settings.method, settings.intervals, settings.mesh)
        self.derivatives = "casadi" if problem.free_time else \
            (derivatives or settings.derivatives)
        self.compile = settings.compile if compile is None else compile
        self.quiet, self.compiled, self._pending = quiet, False, None
        self._interpreted_on_threads = False  # long interpreted per-point maps on the cores
        self.costs = costs.CostSum(problem)
        self.uses_equilibrium = bool(problem.weights.residual_vibration and problem.gravity_acts)
        self.layout = self._layout(midpoints)
        self.parameters = Parameters(problem, self.costs)
        self.w = ca.MX.sym("w", self.layout.size)
        self._build(midpoints, conserve_momentum)
        self._options = self._ipopt_options({**settings.ipopt, **(ipopt or {})}, quiet)
        self._user_options = {f"ipopt.{k}" for k in {**settings.ipopt, **(ipopt or {})}}
        self._solvers: dict[tuple[bool, bool, bool], ca.Function] = {}
        self.solver = self._solver(quiet, cold=False)
        self.build_time = time.perf_counter() - start

    # -- building ------------------------------------------------------------------------------

    def _layout(self, midpoints: str) -> Layout:
        problem, transcription = self.problem, self.transcription
        m, n = self.system.m, self.system.n
        N = transcription.intervals
        return Layout(nv=m + n, m=m, knots=N + 1, mids=N if transcription.has_midpoints else 0,
                      points=transcription.points, n_tau=n,
                      n_wrench=6 if "base_reaction" in self.costs.names else 0,
                      mid_rows=3 * (m + n) if midpoints == "separated" else m,
                      free_time=problem.free_time,
                      equilibrium=m if self.uses_equilibrium else 0)

    def _build(self, midpoints: str, conserve_momentum: bool) -> None:
        """The NLP's expressions: objective f (scaled by a parameter) and constraints g."""
        b = self.layout.split(self.w)
        par = self.parameters.mx
        T = b["T"] if self.problem.free_time else self.parameters.of(par, "T")
        defects, momentum_rows = self._momentum_rows(self._collocation(b, T, midpoints),
                                                     b["X"], conserve_momentum)
        limit_rows = self._limit_rows(self._ends(b, self.transcription.steps(T)),
                                      self.transcription.steps(T))
        self.n_defects = defects.shape[0]
        self._linear = ca.vertcat(defects, limit_rows)  # linear in w
        point_rows = self._point_rows(b)
        quadratic, terms = self._running_cost(b, T)
        u, end = self._terminal(b)
        f_T, g_T = end["function"](u, par)
        if end["terms"]:
            terms.update(zip(end["terms"], end["terms_function"].call([u, par]), strict=True))
        self.term_names = list(terms)
        self._terms = ca.Function("terms", [self.w, par], list(terms.values()))
        self.f = quadratic + f_T
        self.g = ca.vertcat(self._linear, *momentum_rows, ca.vec(point_rows), g_T)
        self.n_linear = self._linear.shape[0]  # defects, then the interpolant's limit rows
        self.n_momentum = len(self.conserved) * self.transcription.intervals
        self.first_point_row = self.n_linear + self.n_momentum
        self.terminal = end
        self._tau_fn = ca.Function("tau", [self.w], [b["tau"]])
        self.scale = self.parameters.of(par, "scale")
        self._nlp = {"x": self.w, "p": par, "f": self.scale * self.f, "g": self.g}
        self._derivative_options = self._structured(quadratic, u) \
            if self.derivatives == "structured" else {"expand": True}

    def _collocation(self, b: dict, T, midpoints: str) -> tuple:
        """The collocation points (knots, then midpoints, kept as ``_points``) and the scheme's
        linear defects: (position defects, velocity defects, midpoint links).

        Hermite-Simpson: the active midpoint accelerations are the knot mean, so the active
        motion is a C2 cubic spline (free ones let IPOPT ring between knots and midpoints,
        exploiting the grid); the passive ones are free, fixed by the dynamics there.
        "compressed": the midpoint states are expressions of the knots (fewer variables);
        "separated": they are variables tied to the knots by linear constraints (each point's
        Hessian block stays its own)."""
        nv, m = self.layout.nv, self.system.m
        transcription = self.transcription
        X = b["X"]
        h = transcription.steps(T)
        ends = self._ends(b, h)
        A_mid, points, links = None, X, []
        if transcription.has_midpoints:
            pos_c, vel_c = transcription.midpoint_state(*ends, h)
            mean_acc = 0.5 * (ends[2][m:, :] + ends[5][m:, :])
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
        return pos_defect, vel_defect, links

    def _ends(self, b: dict, h) -> tuple:
        """(pos_k, vel_k, acc_k, pos_k1, vel_k1, acc_k1) of every interval (columns): the knot
        variables on both ends."""
        nv, X = self.layout.nv, b["X"]
        pos, vel, acc = X[:nv, :], X[nv:2 * nv, :], X[2 * nv:, :]
        return pos[:, :-1], vel[:, :-1], acc[:, :-1], pos[:, 1:], vel[:, 1:], acc[:, 1:]

    def _momentum_rows(self, defects, X, conserve_momentum: bool) -> tuple[ca.MX, list[ca.MX]]:
        """A free base's momentum is conserved (7): at knots 1..N its conserved components are
        rows h_c(z_k) = h_c(z_0), in place of those base coordinates' velocity defects. The
        count is unchanged, and the discrete plan then keeps the momentum the replay keeps:
        with the velocity defects the quadrature error of the accelerations accumulated into
        a momentum, and a drift of the base (P1, 50 intervals: 1.1e-4 -> 1.4e-5 rad, m)."""
        conserved = conserved_components(self.problem) if conserve_momentum else []
        self.conserved = tuple(component for _, component in conserved)
        pos_defect, vel_defect, links = defects
        rows = []
        if conserved:
            replaced = {coordinate for coordinate, _ in conserved}
            vel_defect = vel_defect[[i for i in range(self.layout.nv) if i not in replaced], :]
            rows = self._conserved_rows(X)
        defects = ca.vertcat(ca.vec(ca.vertcat(pos_defect, vel_defect)),
                             *[ca.vec(link) for link in links])
        return defects, rows

    def _conserved_rows(self, X) -> list[ca.MX]:
        """h_c(z_k) at knots 1..N, the conserved components ``self.conserved``."""
        momentum = PointFunctions.of(self.system).momentum(self.conserved)
        return [ca.vec(dv.mapped(momentum, self.transcription.intervals)(X[:, 1:]))]

    def _limit_rows(self, ends: tuple, h) -> ca.MX:
        """The active joints' position and velocity limits along the interpolant between the
        knots (the knots themselves are bounds on their variables): bounds on the interior
        Bernstein coefficients of each interval's position and velocity polynomials, which
        contain the polynomial (``Transcription.bernstein``). Rows for joints with a finite
        limit only, joint fastest, then interval, then coefficient."""
        m = self.system.m
        pos, vel, acc, _, _, acc_next = ends
        positions, velocities = self.transcription.bernstein(
            pos[m:, :], vel[m:, :], acc[m:, :], acc_next[m:, :], h)
        problem, rows = self.problem, []
        self._limited = {
            "position": np.flatnonzero(np.isfinite(problem.position_lower)
                                       | np.isfinite(problem.position_upper)),
            "velocity": np.flatnonzero(np.isfinite(problem.velocity_limit))}
        self._limit_counts = {}
        for kind, coefficients in (("position", positions), ("velocity", velocities)):
            joints = self._limited[kind].tolist()
            blocks = [ca.vec(B[joints, :]) for B in coefficients] if joints else []
            self._limit_counts[kind] = len(coefficients) if joints else 0
            rows += blocks
        return ca.vertcat(*rows) if rows else ca.MX(0, 1)

    def _limit_bounds(self, problem: PlanningProblem) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of the limit rows for ``problem`` (same joints as at build)."""
        N = self.transcription.intervals
        lower, upper = [], []
        for kind in ("position", "velocity"):
            joints = self._limited[kind]
            if kind == "position":
                lo, hi = problem.position_lower[joints], problem.position_upper[joints]
            else:
                hi = problem.velocity_limit[joints]
                lo = -hi
            for _ in range(self._limit_counts[kind]):
                lower.append(np.tile(lo, N))
                upper.append(np.tile(hi, N))
        if not lower:
            return np.zeros(0), np.zeros(0)
        return np.concatenate(lower), np.concatenate(upper)

    def _point_rows(self, b: dict) -> ca.MX:
        """[tau_p - F_p; tau_q - tau_j; wrench - wrench_j] at every point (columns)."""
        lift_wrench = self.layout.n_wrench > 0 and self.problem.wrench_mode
        constraint = PointFunctions.of(self.system).constraint(lift_wrench)
        outputs = dv.mapped(constraint, self.transcription.points)(self._points)
        lifted = [outputs[1] - b["tau"]]
        if lift_wrench:
            lifted.append(outputs[2] - b["wrench"])
        point_rows = ca.vertcat(outputs[0], *lifted)  # rows_pt x K, one column per point
        self.rows_per_point = point_rows.shape[0]
        return point_rows

    def _running_cost(self, b: dict, T) -> tuple[Any, dict[str, Any]]:
        """The running terms (quadratic in w for a fixed T), by name, and their sum."""
        nv, m = self.layout.nv, self.system.m
        at = costs.Running(T=T, quadrature=ca.DM(self.transcription.quadrature()),
                           tau=b["tau"], wrench=b["wrench"],
                           passive_rates=self._points[nv:nv + m, :],
                           time_order=list(self.transcription.time_order()),
                           spacing=None if self.transcription.uniform else
                           self.transcription.point_spacing(),
                           active_change=self._acceleration_change(b, T),
                           steps=self.transcription.steps(T))
        par = self.parameters.mx
        terms = {term.name: term.nlp(at, self.parameters.of(par, term.name))
                 for term in self.costs.running}
        return (sum(terms.values()) if terms else ca.MX(0)), terms

    def _acceleration_change(self, b: dict, T) -> ca.MX:
        """a_{k+1} - a_k of the active coordinates on every interval (columns)."""
        m = self.system.m
        ends = self._ends(b, self.transcription.steps(T))
        return ends[5][m:, :] - ends[2][m:, :]

    def _terminal(self, b: dict) -> tuple[ca.MX, dict]:
        """Terminal variables u = [pos_N; vel_N; p_eq], the terminal cost terms and rows as SX
        functions of (u, parameters)."""
        nv, m = self.layout.nv, self.system.m
        X = b["X"]
        u = ca.vertcat(X[:nv, -1], X[nv:2 * nv, -1],
                       *([b["p_eq"]] if self.uses_equilibrium else []))
        us, ps = ca.SX.sym("u", u.shape[0]), self.parameters.sx
        p_N, q_N, pd_N = us[:m], us[m:nv], us[nv:nv + m]
        p_eq = us[2 * nv:] if self.uses_equilibrium else None
        R_0 = self.parameters.of(ps, "attitude_start")
        at = costs.Terminal(p=p_N, q=q_N, pd=pd_N, p_eq=ca.SX.zeros(m) if p_eq is None else p_eq,
                            attitude_start=None if R_0 is None else ca.reshape(R_0, 3, 3))
        terms = {term.name: term.nlp(at, self.parameters.of(ps, term.name))
                 for term in self.costs.terminal}
        rotation = self.parameters.of(ps, "goal_rotation")
        rows = terminal_rows(self.problem, p_N, q_N, p_eq, self.parameters.of(ps, "goal_position"),
                             None if rotation is None else ca.reshape(rotation, 3, 3))
        cost = sum(terms.values()) if terms else ca.SX(0)
        self._u = u
        return u, {"u": us, "terms": list(terms), "rows": rows,
                   "cost": cost,
                   "function": ca.Function("terminal", [us, ps], [cost, rows.g], ["u", "par"],
                                           ["f", "g"]),
                   "terms_function": ca.Function("terminal_terms", [us, ps],
                                                 list(terms.values()))}

    def _ipopt_options(self, ipopt: dict[str, Any], quiet: bool) -> dict[str, Any]:
        """IPOPT with the adaptive barrier, started at the warm start as given (pushed 1e-6, not
        1e-2, into the bounds), MUMPS without its own scaling and ordered by QAMD
        (``LINEAR_SOLVER``): the ablation table of `planner bench solve` shows what each buys;
        a case may override any. Without a guess (warm start "none") IPOPT's default start is
        used (``WARM_START`` dropped)."""
        options = {"ipopt.tol": 1e-8, "ipopt.max_iter": 1000, "ipopt.mu_strategy": "adaptive",
                   **WARM_START, **LINEAR_SOLVER, "ipopt.print_level": 0 if quiet else 5,
                   "ipopt.sb": "yes",
                   "print_time": False, **self._derivative_options}
        for key, value in ipopt.items():
            options[f"ipopt.{key}"] = value
        return options

    def _solver(self, quiet: bool, cold: bool, refine: bool = False) -> ca.Function:
        """The IPOPT solver of this NLP, quiet or printing, from the warm start as given or from
        IPOPT's own initialization (``cold``: a start that is no guess), or from a refinement's
        primal and dual start (``refine``: a small barrier, ``multipliers.REFINE_OPTIONS``, where
        the case sets none of those options); built on first use."""
        key = (quiet, cold, refine)
        if key not in self._solvers:
            options = {**self._options, "ipopt.print_level": 0 if quiet else 5}
            if "ipopt.print_level" in self._user_options:
                options["ipopt.print_level"] = self._options["ipopt.print_level"]
            if refine:
                options.update({k: v for k, v in REFINE_OPTIONS.items()
                                if k not in self._user_options})
            if cold:
                options = {k: v for k, v in options.items()
                           if k not in WARM_START or k in self._user_options}
            self._solvers[key] = self._nlpsol(options)
        return self._solvers[key]

    def _nlpsol(self, options: dict[str, Any]) -> ca.Function:
        """``nlpsol`` with these options; IPOPT's refusal of a user option is bad input."""
        try:
            return ca.nlpsol("planner", "ipopt", self._nlp, options)
        except RuntimeError as error:
            if not self._user_options:
                raise
            ca.nlpsol("check", "ipopt", self._nlp, {k: v for k, v in options.items()
                                                    if k not in self._user_options})
            detail = str(error).strip().splitlines()[-1]
            raise InputError(f"IPOPT rejected the options: {detail}",
                             file=self.problem.label, field="solver.ipopt") from None

    # -- structured derivatives ----------------------------------------------------------------

    def _structured(self, quadratic, u) -> dict:
        """Custom ``jac_g`` and ``hess_lag`` assembled from per-point functions."""
        layout, w, par = self.layout, self.w, self.parameters.mx
        nw = layout.size
        ws, ps = ca.SX.sym("w", nw), self.parameters.sx
        as_sx = ca.Function("as_sx", [w, par], [ca.vec(self._points), quadratic, u,
                                                self._linear]).expand()
        Z_s, quad_s, u_s, defects_s = as_sx(ws, ps)
        lift_wrench = layout.n_wrench > 0 and self.problem.wrench_mode
        pf = PointFunctions.of(self.system)
        functions = [pf.point_jacobian(lift_wrench), pf.point_hessian(lift_wrench)]
        if self.conserved:
            functions += [pf.momentum_jacobian(self.conserved),
                          pf.momentum_hessian(self.conserved)]
        self._parts = {
            "A": dv.PolynomialRows.polynomial(ca.jacobian(Z_s, ws), ps,
                                              self.parameters.index("T"), self.point_degree),
            "D": ca.Function("D", [ps], [ca.jacobian(defects_s, ws)]),  # linear rows = D w
            "Q": ca.Function("Q", [ps], [ca.triu(ca.hessian(quad_s, ws)[0])]),
            "U": ca.Function("U", [ws], [ca.jacobian(u_s, ws)])(np.zeros(nw)),  # u = U w
            "u": u, "functions": functions, "scatters": {}}
        compiled, self.compiled, self._pending = dv.maybe_compiled(
            functions, self.compile, name=self.system.name, label=self.problem.label,
            quiet=self.quiet)
        return self._derivative_functions(compiled)

    def upgrade(self) -> bool:
        """Swap in the compiled per-point derivatives once a background compile has cached
        them (the same functions: the solution agrees to round-off); whether it did."""
        if not self._pending or self.derivatives != "structured":
            return False
        compiled = dv.loaded(self._parts["functions"], self._pending)
        if compiled is None:
            return False
        self.compiled, self._pending = True, None
        self._derivative_options = self._derivative_functions(compiled)
        self._options.update(self._derivative_options)
        self._solvers.clear()
        self.solver = self._solver(self.quiet, cold=False)
        return True

    def settle(self, timeout: float = 900.0) -> bool:
        """Wait (at most ``timeout`` s) for the background compile of this NLP's derivatives
        and swap it in: what a benchmark does before timing repeats, so that they all run the
        same code; whether the compiled library is in use."""
        from planner import codegen

        if self._pending:
            codegen.start_queued()  # queued for after the first solve: wanted now
        end = time.monotonic() + timeout
        while self._pending and time.monotonic() < end:
            if self.upgrade():
                break
            if any(codegen.failed_path(library).exists() for library in self._pending) or \
                    not all(map(codegen.coming, self._pending)):
                break  # failed, or never started (not allowed any more, no cache)
            time.sleep(0.2)
        return self.compiled

    def _derivative_functions(self, compiled: list[ca.Function]) -> dict:
        """``jac_g`` and ``hess_lag`` over the per-point functions ``compiled``, each one
        ``Assembly`` of its parts (built once, reused by ``upgrade``): the point rows, the
        lifted variables' -I, the linear rows, the terminal rows, the momentum rows; the
        points' Lagrangian, the quadratic objective, the terminal Lagrangian, the momentum."""
        parts, w, par = self._parts, self.w, self.parameters.mx
        A, u, nw, K = parts["A"], parts["u"], self.layout.size, self.transcription.points
        # compiled code runs 5-15x faster than CasADi's interpreter: that much less work to
        # share between threads
        work = [f.n_instructions() / (dv.COMPILED_SPEEDUP if self.compiled else 1.0)
                for f in parts["functions"]]
        self._interpreted_on_threads = not self.compiled and any(
            dv.threaded(v, K) for v in work)  # the solver's BLAS: dv.solver_blas_threads
        z_size, ng = 3 * self.layout.nv, self.g.shape[0]
        T = self.parameters.of(par, "T")
        Zm = ca.reshape(self._points, z_size, K)
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
        weight_f = lam_f * self.scale  # the objective's weight in the Lagrangian
        jac, hess = self._point_derivatives(A, compiled, work, Zm, lam_g)
        D, Q = parts["D"](par), parts["Q"](par)
        jac.append((lambda: dv.Entries.of_sparsity(parts["D"].sparsity_out(0)), dv.nonzeros(D)))
        hess.append((lambda: dv.Entries.of_sparsity(parts["Q"].sparsity_out(0)),
                     weight_f * dv.nonzeros(Q)))
        jac_T, hess_T = self._terminal_derivatives(u, parts["U"], weight_f, lam_g)
        jac += jac_T
        hess += hess_T
        if self.conserved:
            jac_h, hess_h = self._momentum_derivatives(A, compiled[2:], work[2:], Zm, lam_g)
            jac.append(jac_h)
            hess.append(hess_h)
        return {"jac_g": ca.Function("jac_g", [w, par], [self.g, self._assembled(
                    "jac", (ng, nw), jac, T)]),
                "hess_lag": ca.Function("hess_lag", [w, par, lam_f, lam_g], [self._assembled(
                    "hess", (nw, nw), hess, T)])}

    def _assembled(self, key: str, shape, parts: list, T) -> ca.MX:
        """The matrix of ``parts`` ((entries maker, source values) pairs, the entries made
        once per NLP)."""
        scatters = self._parts["scatters"]
        if key not in scatters:
            scatters[key] = dv.Assembly(shape, [make() for make, _ in parts])
        return scatters[key]([values for _, values in parts], T)

    def _point_derivatives(self, A, compiled, work, Zm, lam_g) -> tuple[list, list]:
        """The point rows' Jacobian parts (the per-point Jacobians, the constant -I of the
        lifted variables) and their Lagrangian's Hessian part."""
        K, z_size, rows_pt = self.transcription.points, 3 * self.layout.nv, self.rows_per_point
        jac_pt, hess_pt = compiled[:2]
        row_offsets = np.arange(K) * rows_pt + self.first_point_row
        J_vals = dv.nonzeros(dv.mapped(jac_pt, K, work[0])(Zm))
        first = self.first_point_row
        lam_pts = ca.reshape(lam_g[first:first + rows_pt * K], rows_pt, K)
        lift_wrench = self.layout.n_wrench > 0
        lam_dynamics = lam_pts[:PointFunctions.of(self.system).constraint_rows(lift_wrench), :]
        H_vals = dv.nonzeros(dv.mapped(hess_pt, K, work[1])(Zm, lam_dynamics))
        lifted = self._lifted_entries()
        jac = [(lambda: dv.jacobian_scatter(A, z_size, jac_pt.sparsity_out(0), row_offsets, K),
                J_vals),
               (lambda: lifted, -ca.DM.ones(lifted.n_src))]
        hess = [(lambda: dv.hessian_scatter(A, z_size, hess_pt.sparsity_out(0), K), H_vals)]
        return jac, hess

    def _terminal_derivatives(self, u, U, weight_f, lam_g) -> tuple[list, list]:
        """The terminal rows' Jacobian and the terminal Lagrangian's Hessian (small, dense in
        u) as parts on w: u = U w is a selection (knot N's positions and rates, p_eq)."""
        end, par = self.terminal, self.parameters.mx
        rows_g = end["rows"].g
        n_T = rows_g.shape[0]
        us, ps = end["u"], self.parameters.sx
        U_rows, U_cols = (np.array(v) for v in U.sparsity().get_triplet())
        if not (len(U_rows) == U.shape[0] and np.array_equal(np.sort(U_rows),
                                                             np.arange(U.shape[0]))
                and np.all(np.array(U.nonzeros()) == 1.0)):
            raise AssertionError("the terminal variables are not a selection of w")
        selection = np.empty(U.shape[0], dtype=np.int64)
        selection[U_rows] = U_cols
        jac_T_fn = ca.Function("jac_T", [us, ps], [ca.jacobian(rows_g, us)])
        sigma, mu = ca.SX.sym("sigma"), ca.SX.sym("mu", n_T)
        L_T = sigma * end["cost"] + ca.dot(mu, rows_g)
        hess_T_fn = ca.Function("hess_T", [us, sigma, mu, ps], [ca.hessian(L_T, us)[0]])
        H_T = hess_T_fn(u, weight_f, lam_g[self.g.shape[0] - n_T:], par)

        def upper() -> dv.Entries:  # H_T is symmetric (full pattern): its upper part on w
            r, c = (np.array(v, dtype=np.int64) for v in
                    hess_T_fn.sparsity_out(0).get_triplet())
            keep = np.flatnonzero(selection[r] <= selection[c])
            return dv.Entries.constant(selection[r][keep], selection[c][keep],
                                       hess_T_fn.sparsity_out(0).nnz(), src=keep)

        jac = [(lambda: dv.Entries.of_sparsity(jac_T_fn.sparsity_out(0), self.g.shape[0] - n_T,
                                               selection),
                dv.nonzeros(jac_T_fn(u, par)))] if n_T else []
        return jac, [(upper, dv.nonzeros(H_T))]

    def _momentum_derivatives(self, A, compiled, work, Zm, lam_g) -> tuple[tuple, tuple]:
        """The momentum rows at knots 1..N (points 1..N of A, pure selections of w)."""
        jac_h, hess_h = compiled
        N, n_c = self.transcription.intervals, len(self.conserved)
        z_size = 3 * self.layout.nv
        A_knots = A.rows(z_size, (N + 1) * z_size)
        assert A_knots.degree == 0, "knot values are variables, whatever T"
        Z_knots = Zm[:, 1:N + 1]
        J_h = dv.nonzeros(dv.mapped(jac_h, N, work[0])(Z_knots))
        lam_h = ca.reshape(lam_g[self.n_linear:self.first_point_row], n_c, N)
        H_h = dv.nonzeros(dv.mapped(hess_h, N, work[1])(Z_knots, lam_h))
        return ((lambda: dv.jacobian_scatter(A_knots, z_size, jac_h.sparsity_out(0),
                                             self.n_linear + np.arange(N) * n_c, N), J_h),
                (lambda: dv.hessian_scatter(A_knots, z_size, hess_h.sparsity_out(0), N), H_h))

    def _lifted_entries(self) -> dv.Entries:
        """Where the constant -I of the point rows ``tau(z_j) - tau_j`` (and wrench) in the
        lifted variables lies in jac_g (source values: -1)."""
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
        return dv.Entries.constant(np.concatenate(rows), np.concatenate(cols))

    # -- bounds and parameters of one problem --------------------------------------------------

    def check(self, problem: PlanningProblem) -> None:
        """Refuse a problem this NLP was not built for (``StructureError`` naming the key)."""
        if problem is self.problem:
            return
        key = structure_change(self.problem, problem)
        if key is not None:
            raise StructureError(f"changes the structure of the NLP built for "
                                 f"{self.problem.name}; build the problem again",
                                 file=problem.label, field=key)

    def variable_bounds(self, problem: PlanningProblem) -> tuple[np.ndarray, np.ndarray]:
        layout = self.layout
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
                               p_eq=-np.inf, Y=-np.inf)
        upper = layout.flatten(X=hi, M=np.inf, tau=torque, wrench=np.inf, T=T_hi, p_eq=np.inf,
                               Y=np.inf)
        return lower, upper

    def constraint_bounds(self, problem: PlanningProblem) -> tuple[np.ndarray, np.ndarray]:
        n_eq = self.first_point_row + self.rows_per_point * self.transcription.points
        lo_T, hi_T = self.terminal["rows"].bounds(problem)
        lower, upper = np.zeros(n_eq), np.zeros(n_eq)
        lower[self.n_defects:self.n_linear], upper[self.n_defects:self.n_linear] = \
            self._limit_bounds(problem)
        if self.conserved:  # h_c(z_k) = h_c(z_0), the momentum of the start state
            momentum = np.tile(self.start_momentum(problem), self.transcription.intervals)
            lower[self.n_linear:self.first_point_row] = momentum
            upper[self.n_linear:self.first_point_row] = momentum
        return (np.concatenate([lower, lo_T]), np.concatenate([upper, hi_T]))

    def start_momentum(self, problem: PlanningProblem | None = None) -> np.ndarray:
        """The conserved momentum components at t = 0 (the start state, joints at rest)."""
        problem, nv = problem or self.problem, self.layout.nv
        z0 = np.zeros(3 * nv)
        z0[:nv] = np.concatenate([problem.p_start, problem.q_start])
        z0[nv:nv + self.system.m] = problem.pd_start
        h = PointFunctions.of(self.system).momentum(self.conserved)(z0)
        return np.array(h).ravel()

    def objective_scale(self) -> float:
        """The objective's scale for IPOPT: N / 50. Each variable's share of a quadrature
        shrinks like 1/N, and with it the objective gradient that IPOPT's dual tolerance is
        measured against; without this, P1 on 400 intervals took 451 iterations, with it 24.
        (A warm-start-independent rule: the same problem gets the same tolerance.)"""
        return max(1.0, self.transcription.intervals / 50.0)

    def parameter_values(self, problem: PlanningProblem | None = None) -> np.ndarray:
        return self.parameters.values(problem or self.problem, self.objective_scale())

    # -- solving -------------------------------------------------------------------------------

    def solve(self, guess: np.ndarray | None, problem: PlanningProblem | None = None, *,
              quiet: bool | None = None, multipliers: Multipliers | None = None) -> dict:
        """IPOPT on ``problem`` (default: the one built for) from ``guess`` (None: IPOPT's own
        start); with ``multipliers`` (an earlier solve's, of the same task: a refinement),
        from those too where they carry onto this grid (``planner.ocp.multipliers``)."""
        problem = problem or self.problem
        self.check(problem)
        start = time.perf_counter()
        lbw, ubw = self.variable_bounds(problem)
        lbg, ubg = self.constraint_bounds(problem)
        x0 = np.clip(np.zeros(self.layout.size) if guess is None else guess, lbw, ubw)
        scale = self.objective_scale()
        duals = self.carried(multipliers) if guess is not None else None
        solver = self._solver(self.quiet if quiet is None else quiet, cold=guess is None,
                              refine=duals is not None)
        par = self.parameters.values(problem, scale)
        solver_name = "IPOPT" if self.backend_name == "ipopt" else self.backend_name
        start_duals = {"lam_g0": duals[0], "lam_x0": duals[1]} if duals else {}
        with activity(f"solving with {solver_name}"), \
                dv.solver_blas_threads(1 if self._interpreted_on_threads else None):
            result = solver(x0=x0, p=par, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg, **start_duals)
        stats = solver.stats()
        if stats.get("return_status") == "Invalid_Option":  # e.g. an HSL solver, no library
            raise InputError("IPOPT refused the options at run time (Invalid_Option; a linear "
                             "solver whose library is missing?)", file=problem.label,
                             field="solver.ipopt")
        w = np.array(result["x"]).ravel()
        blocks = self.multiplier_blocks()
        found = None if blocks is None or "lam_g" not in result else Multipliers(
            g=np.array(result["lam_g"]).ravel(), x=np.array(result["lam_x"]).ravel(),
            blocks=blocks, transcription=self.transcription, scale=scale)
        return {"w": w, "f": float(result["f"]) / scale, "multipliers": found,
                "terms": self.objective_terms(w, problem),
                "stats": {**stats, "objective_scale": scale, "backend": self.backend_name},
                "solve_time": time.perf_counter() - start}

    def multiplier_blocks(self) -> tuple[tuple, tuple] | None:
        """How the rows of g and the entries of w lie along the grid: (name, rows per column,
        kind) per block (``planner.ocp.multipliers``); None for a form whose multipliers are not
        carried (separated midpoints, the stage form, another backend). Laid out once per NLP."""
        if not hasattr(self, "_multiplier_blocks"):
            self._multiplier_blocks = self._lay_out_multipliers()
        return self._multiplier_blocks

    def _lay_out_multipliers(self) -> tuple[tuple, tuple] | None:
        N = self.transcription.intervals
        if self.backend_name != "ipopt" or self.layout.next_rows or \
                self.layout.mid_rows > self.system.m or self.n_defects % N:
            return None
        rows = [("defects", self.n_defects // N, "interval")]
        for kind in ("position", "velocity"):
            rows += [(f"{kind}_limits_{c}", len(self._limited[kind]), "interval")
                     for c in range(self._limit_counts[kind])]
        rows += [("momentum", len(self.conserved), "knot1"),
                 ("points", self.rows_per_point, "point"),
                 ("terminal", self.g.shape[0] - self.first_point_row
                  - self.rows_per_point * self.transcription.points, "one")]
        kinds = {"X": "knot", "M": "interval", "tau": "point", "wrench": "point"}
        entries = [(name, r, kinds.get(name, "one")) for name, r, c in self.layout.sizes()
                   if r * c]
        return tuple(b for b in rows if b[1]), tuple(entries)

    def carried(self, multipliers: Multipliers | None) -> tuple[np.ndarray, np.ndarray] | None:
        """An earlier solve's multipliers on this grid (None where they do not carry)."""
        blocks = self.multiplier_blocks()
        if multipliers is None or blocks is None or \
                self._options.get("ipopt.warm_start_init_point") != "yes":
            return None  # (IPOPT would not start from them)
        return multipliers.on(blocks, self.transcription, self.objective_scale())

    def guess_from(self, traj: Trajectory, tau: np.ndarray, wrench: np.ndarray | None, T: float,
                   p_eq: np.ndarray | None) -> np.ndarray:
        """A decision vector from a trajectory and the torques/wrenches at the points."""
        m = self.system.m
        X = np.vstack([traj.pos.T, traj.vel.T, traj.acc.T])
        M = 0.0
        if traj.mid_acc is not None:
            h = self.transcription.steps(T)
            ends = (traj.pos[:-1], traj.vel[:-1], traj.acc[:-1], traj.pos[1:], traj.vel[1:],
                    traj.acc[1:])
            pos_c, vel_c = self.transcription.midpoint_state(*ends, h)
            M = np.vstack([pos_c.T, vel_c.T, traj.mid_acc.T]) if self.layout.mid_rows > m \
                else traj.mid_acc[:, :m].T
        return self.layout.flatten(X=X, M=M, tau=tau.T,
                                   wrench=0.0 if wrench is None else wrench.T, T=T,
                                   p_eq=0.0 if p_eq is None else p_eq)

    def unpack(self, w: np.ndarray, problem: PlanningProblem | None = None
               ) -> tuple[Trajectory, np.ndarray, float, np.ndarray | None]:
        """Trajectory (all coordinates), torques at the points, T and p_eq of a solution."""
        problem = problem or self.problem
        b = self.layout.split(np.asarray(w, dtype=float))
        X, nv, m = b["X"], self.layout.nv, self.system.m
        T = float(b["T"][0, 0]) if b["T"] is not None else problem.duration
        t = self.transcription.knot_times(T)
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

    def objective_terms(self, w: np.ndarray, problem: PlanningProblem | None = None
                        ) -> dict[str, float]:
        par = self.parameters.values(problem or self.problem, 1.0)
        values = self._terms.call([ca.DM(w), ca.DM(par)])
        return {name: float(v) for name, v in zip(self.term_names, values, strict=True)}
