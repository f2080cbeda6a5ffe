"""The collocation NLP in stage form, for solvers that exploit the optimal-control structure.

The same problem as ``planner.ocp.nlp.CollocationNLP`` (same objective, same feasible set of
motions), written as a chain of stages k = 0..N: a state ``x_k = [pos; vel; acc]`` of knot k and
controls ``u_k`` whose rows involve no other stage, tied by gap rows

    x_{k+1} - F(x_k, u_k) = 0,

linear in (x_k, u_k) for a fixed T. The scheme's defects are implicit in x_{k+1} (the position
defect holds vel_{k+1}, the velocity defect acc_{k+1}), so the next knot's accelerations are
controls of stage k (``Y``) and F solves the defects for pos_{k+1} and vel_{k+1}
(``Transcription.next_velocity``, ``next_position``). A free base's conserved momentum rows
(7) replace those base coordinates' velocity defects: their next velocities are controls too,
and the rows h_c(x_k) = h_c(x_0) are path rows of stage k. Everything that read knot k+1 from
interval k (the Hermite-Simpson midpoint states, the Bernstein limit rows) reads F(x_k, u_k)
instead, so each row and each Hessian block lies in one stage. The lifted torques and wrenches
of a point are controls of its stage; p_eq is a control of stage N.

``stage_order()`` says, for the decision vector and the constraint rows of the parent's layout,
their order stage by stage (x_0, u_0, x_1, u_1, ..., x_N, u_N; gap rows of stage k, then its
path rows), which a structure-exploiting solver reads (``planner.ocp.backends``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from planner.errors import InputError
from planner.ocp.nlp import CollocationNLP, Layout, conserved_components
from planner.trajectory import Trajectory


@dataclass(frozen=True)
class Stages:
    """The stage structure of an NLP: per stage the number of states, controls and path rows,
    and the permutations from the parent's order (``columns``: decision vector, ``rows``:
    constraints) into the stage order."""

    nx: list[int]
    nu: list[int]
    ng: list[int]
    columns: np.ndarray  # stage-ordered position i holds the parent's variable columns[i]
    rows: np.ndarray  # likewise for the constraint rows

    @property
    def N(self) -> int:
        return len(self.nx) - 1


class StageNLP(CollocationNLP):
    """The collocation NLP in stage form (see the module docstring); solved by IPOPT like its
    parent, or by a structure-exploiting backend over ``stages``."""

    point_degree = 2  # the substituted knot enters the midpoints with h^2

    def __init__(self, problem, transcription=None, *, backend: str = "ipopt",
                 fatrop: dict[str, Any] | None = None, **options) -> None:
        if problem.free_time:
            raise InputError("the stage form needs a fixed duration (a free T couples every "
                             "stage); use solver.backend: ipopt", file=problem.label,
                             field="solver.backend")
        if problem.weights.smoothness:
            raise InputError("the smoothness term couples the torques of neighbouring stages; "
                             "use solver.backend: ipopt", file=problem.label,
                             field="solver.backend")
        if options.get("midpoints", "compressed") != "compressed" or \
                not options.get("conserve_momentum", True):
            raise ValueError("the stage form has compressed midpoints and momentum rows")
        if backend != "ipopt" and (problem.settings.ipopt or options.get("ipopt")):
            raise InputError(f"options for backend 'ipopt', but the backend is '{backend}'",
                             file=problem.label, field="solver.ipopt")
        self.backend = backend
        self._fatrop_options = {**problem.settings.fatrop, **(fatrop or {})}
        self._stages: Stages | None = None
        super().__init__(problem, transcription, **options)

    @property
    def stages(self) -> Stages:
        if self._stages is None:
            self._stages = self.stage_order()
        return self._stages

    def _solver(self, quiet: bool, cold: bool, refine: bool = False):
        """IPOPT on the stage form (``backend: ipopt``: the reference), or fatrop (no
        multipliers are carried to either: ``multiplier_blocks`` is None)."""
        if self.backend == "ipopt":
            return super()._solver(quiet, cold, refine)
        key = (quiet, False)
        if key not in self._solvers:
            from planner.ocp.backends import FatropSolver

            self._solvers[key] = FatropSolver(self, self._fatrop_options, quiet)
        return self._solvers[key]

    # -- the stage form ------------------------------------------------------------------------

    def _layout(self, midpoints: str) -> Layout:
        layout = super()._layout(midpoints)
        self._replaced = [coordinate for coordinate, _ in conserved_components(self.problem)]
        return dataclasses.replace(layout, next_rows=layout.nv + len(self._replaced))

    def _ends(self, b: dict, h) -> tuple:
        """Knot k's variables and F(x_k, u_k) in place of knot k+1's (built once: every row
        that reads knot k+1 reads the same expressions)."""
        if getattr(self, "_ends_built", None) is None:
            self._ends_built = self._substituted_ends(b, h)
        return self._ends_built

    def _substituted_ends(self, b: dict, h) -> tuple:
        nv, m = self.layout.nv, self.system.m
        X, Y, transcription = b["X"], b["Y"], self.transcription
        pos, vel, acc = X[:nv, :-1], X[nv:2 * nv, :-1], X[2 * nv:, :-1]
        acc_next = Y[:nv, :]
        acc_c = None
        if transcription.has_midpoints:  # passive: variables; active: the knot mean
            acc_c = ca.vertcat(*([b["M"]] if m else []), 0.5 * (acc[m:, :] + acc_next[m:, :]))
        vel_next = transcription.next_velocity(vel, acc, acc_next, acc_c, h)
        if self._replaced:
            rows = {c: nv + j for j, c in enumerate(self._replaced)}
            vel_next = ca.vertcat(*[Y[rows[i], :] if i in rows else vel_next[i, :]
                                    for i in range(nv)])
        pos_next = transcription.next_position(pos, vel, acc, vel_next, acc_next, h)
        return pos, vel, acc, pos_next, vel_next, acc_next

    def _momentum_rows(self, defects, X, conserve_momentum: bool):
        """The gap rows x_{k+1} - F(x_k, u_k) (in place of the defects, which F zeroes) and the
        conserved momentum at knots 1..N."""
        conserved = conserved_components(self.problem)
        self.conserved = tuple(component for _, component in conserved)
        b = self.layout.split(self.w)
        par = self.parameters.mx
        h = self.transcription.steps(self.parameters.of(par, "T"))
        _, _, _, pos_next, vel_next, acc_next = self._ends(b, h)
        gaps = ca.vec(X[:, 1:] - ca.vertcat(pos_next, vel_next, acc_next))
        return gaps, self._conserved_rows(X) if conserved else []

    def _variable_stages(self) -> np.ndarray:
        """Each variable's stage and role, as (stage, 0 for a state / 1 for a control)."""
        layout, N = self.layout, self.transcription.intervals
        K = self.transcription.points
        stage, role = np.zeros(layout.size, dtype=int), np.ones(layout.size, dtype=int)
        point_stage = np.concatenate([np.arange(N + 1), np.arange(N)])[:K]
        for name, (start, rows, cols) in layout.offsets().items():
            if rows * cols == 0:
                continue
            column = np.repeat(np.arange(cols), rows)
            block = slice(start, start + rows * cols)
            if name == "X":
                stage[block], role[block] = column, 0
            elif name in ("Y", "M"):
                stage[block] = column
            elif name in ("tau", "wrench"):
                stage[block] = point_stage[column]
            else:  # p_eq (free T is refused)
                stage[block] = N
        return np.stack([stage, role])

    def stage_order(self) -> Stages:
        """The stage structure, read from the Jacobian's and the Hessian's patterns and
        checked: every row but the gaps and every Hessian entry lies in one stage."""
        N, nx = self.transcription.intervals, 3 * self.layout.nv
        stage, role = self._variable_stages()
        columns = np.lexsort((np.arange(len(stage)), role, stage))
        J = self._pattern("jac_g", 1)
        rows_of = [[] for _ in range(N + 1)]
        n_gaps = self.n_defects
        assert n_gaps == N * nx
        J_rows, J_cols = (np.array(v, dtype=int) for v in J.get_triplet())
        lo = np.full(J.size1(), N + 1)
        hi = np.full(J.size1(), -1)
        np.minimum.at(lo, J_rows, stage[J_cols])
        np.maximum.at(hi, J_rows, stage[J_cols])
        gap_stage = np.arange(n_gaps) // nx  # interval k's gaps: stage k and x_{k+1} only
        next_state = (stage[J_cols] == gap_stage[np.minimum(J_rows, n_gaps - 1)] + 1) & \
            (role[J_cols] == 0)
        in_gap = J_rows < n_gaps
        if np.any(in_gap & (stage[J_cols] != gap_stage[np.minimum(J_rows, n_gaps - 1)])
                  & ~next_state):
            raise AssertionError("a gap row reads beyond its stage and the next state")
        for row in range(n_gaps, J.size1()):
            if lo[row] != hi[row]:
                raise AssertionError(f"constraint row {row} spans stages {lo[row]}..{hi[row]}")
            rows_of[lo[row]].append(row)
        order = []
        for k in range(N + 1):
            if k < N:
                order += list(range(k * nx, (k + 1) * nx))
            order += rows_of[k]
        H = self._pattern("hess_lag", 0)
        H_rows, H_cols = (np.array(v, dtype=int) for v in H.get_triplet())
        crossing = stage[H_rows] != stage[H_cols]
        if np.any(crossing):
            raise AssertionError("the Lagrangian's Hessian couples stages")
        counts = np.bincount(stage, minlength=N + 1)
        states = np.bincount(stage[role == 0], minlength=N + 1)
        return Stages(nx=states.tolist(), nu=(counts - states).tolist(),
                      ng=[len(r) for r in rows_of], columns=columns, rows=np.array(order))

    def _pattern(self, name: str, output: int) -> ca.Sparsity:
        """The sparsity of a derivative function's output (structured or CasADi's own)."""
        function = self._derivative_options.get(name)
        if function is not None:
            return function.sparsity_out(output)
        if name == "jac_g":
            return ca.jacobian_sparsity(self.g, self.w)
        lam = ca.MX.sym("lam", self.g.shape[0])
        return ca.hessian(self._nlp["f"] + ca.dot(lam, self.g), self.w)[0].sparsity()

    # -- guesses and solutions -----------------------------------------------------------------

    def guess_from(self, traj: Trajectory, tau: np.ndarray, wrench: np.ndarray | None, T: float,
                   p_eq: np.ndarray | None) -> np.ndarray:
        w = super().guess_from(traj, tau, wrench, T, p_eq)
        start, rows, cols = self.layout.offsets()["Y"]
        nv = self.layout.nv
        Y = np.vstack([traj.acc[1:].T, traj.vel[1:, self._replaced].T]) if self._replaced \
            else traj.acc[1:].T
        assert Y.shape == (rows, cols) and rows >= nv
        w[start:start + rows * cols] = np.reshape(Y, -1, order="F")
        return w


def transcribed(problem, transcription=None, **options) -> CollocationNLP:
    """The NLP of ``problem`` for its ``solver.backend``: the stage form for a structured
    backend, the collocation NLP for IPOPT."""
    backend = options.pop("backend", problem.settings.backend)
    if backend == "ipopt":
        if options.pop("fatrop", None) or problem.settings.fatrop:
            raise InputError("options for backend 'fatrop', but the backend is 'ipopt'",
                             file=problem.label, field="solver.fatrop")
        return CollocationNLP(problem, transcription, **options)
    return StageNLP(problem, transcription, backend=backend, **options)
