"""The paper's quantities, from the partitioned equation of motion (1): every equation once,
for one state and, where maps need it, batched over many.

Symbolic (CasADi SX functions of the state, built once per system, ``Formulation.of(system)``):

- generalized inertia tensor (13)      H^ = H_q - H_pq^T H_p^-1 H_pq
- generalized Jacobian (14)            J^ = J_q - J_p H_p^-1 H_pq
- R (24)                               R  = H_pq^T H_p^-1
- coupling momentum (20)               L_m = H_pq q'
- coupling force (21)                  F_m = H_pq q'' + (d/dt H_pq) q'
- coupling map (37)                    dp = -H_p^-1 H_pq dq

With these, the active rows of (1) read (derived from (1), which fixes the paper's slips in
(11) and (23)):  H^ q'' + c^ = F_q + J^^T F_ex - R F_p,  c^ = c_q - R c_p.

Numeric, rank-dependent (numpy, relative rank tolerance ``RANK_RTOL``: singular values below
``RANK_RTOL`` times the largest count as zero): the reaction null space (29)-(30) with its
projector, basis and dimension; the attitude-only reaction null space of a free base; the
vibration-suppression command (31)-(32); the compensability range condition (35) and index
(36); the dynamic-coupling index (38); (35), (36), (38) and the null-space dimension also
batched over stacks of states (``*_batch``, for ``planner map``), the one-state forms being the
batch of one.

Indices (36) and (38): the paper leaves ``|.|`` undefined and (36) lacks a transpose. Here
``I(A) = 1 / prod(singular values of A)`` over the smaller dimension of A, i.e.
``det(A A^T)^(-1/2)`` or ``det(A^T A)^(-1/2)``, with A = J_m^+ J_e (selected components) for (36)
and A = H_p^-1 H_pq for (38); infinite where A is rank deficient by the same ``RANK_RTOL`` (the
rank its null space and pseudo-inverse see), not 1 / (rounding noise). Both depend on units
and on the base parametrization (Euler angles here), unlike (13), (14) and null(H_pq), which
are invariant.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from planner.model.symbolic import EquationsOfMotion
from planner.model.system import PartitionedSystem, PerSystem

RANK_RTOL = 1e-9  # relative rank tolerance of the numeric helpers
RANGE_RTOL = 1e-8  # (35) holds when the relative residual is at most this


class Formulation(PerSystem):
    """The paper's quantities (13)-(37) as CasADi functions of one system's state."""

    def __init__(self, system: PartitionedSystem) -> None:
        self.system = system
        self.eq = EquationsOfMotion.of(system)
        eq = self.eq
        self.p, self.q, self.pd, self.qd, self.qdd = eq.p, eq.q, eq.pd, eq.qd, eq.qdd

    @cached_property
    def _blocks(self):
        H_p, H_pq, H_q = self.eq.mass_matrix(self.p, self.q)
        J_p, J_q = self.eq.jacobians(self.p, self.q)
        U = ca.chol(H_p)  # H_p = U^T U, positive definite
        coupling = ca.solve(U, ca.solve(U.T, H_pq))  # H_p^-1 H_pq without an inverse
        return H_p, H_pq, H_q, J_p, J_q, coupling

    def _function(self, name, inputs, outputs) -> ca.Function:
        return ca.Function(name, [getattr(self, i) for i in inputs], list(outputs.values()),
                           inputs, list(outputs.keys()))

    @cached_property
    def generalized_inertia(self) -> ca.Function:
        """(p, q) -> H_hat (13)."""
        _, H_pq, H_q, _, _, coupling = self._blocks
        H_hat = H_q - ca.mtimes(H_pq.T, coupling)
        return self._function("generalized_inertia", ["p", "q"],
                              {"H_hat": 0.5 * (H_hat + H_hat.T)})

    @cached_property
    def generalized_jacobian(self) -> ca.Function:
        """(p, q) -> J_hat (14), 6 x n."""
        _, _, _, J_p, J_q, coupling = self._blocks
        return self._function("generalized_jacobian", ["p", "q"],
                              {"J_hat": J_q - ca.mtimes(J_p, coupling)})

    @cached_property
    def R(self) -> ca.Function:
        """(p, q) -> R = H_pq^T H_p^-1 (24), n x m."""
        _, _, _, _, _, coupling = self._blocks
        return self._function("R", ["p", "q"], {"R": coupling.T})  # H_p symmetric

    @cached_property
    def coupling_map(self) -> ca.Function:
        """(p, q) -> -H_p^-1 H_pq (37): quasi-static passive displacement per joint motion."""
        return self._function("coupling_map", ["p", "q"], {"map": -self._blocks[5]})

    @cached_property
    def coupling_momentum(self) -> ca.Function:
        """(p, q, qd) -> L_m = H_pq q' (20)."""
        return self._function("coupling_momentum", ["p", "q", "qd"],
                              {"L_m": ca.mtimes(self._blocks[1], self.qd)})

    @cached_property
    def coupling_force(self) -> ca.Function:
        """(p, q, pd, qd, qdd) -> F_m = d/dt (H_pq q') = H_pq q'' + (dH_pq/dt) q' (21)."""
        H_pq = self._blocks[1]
        L_m = ca.mtimes(H_pq, self.qd)
        state = ca.vertcat(self.p, self.q)
        rate = ca.vertcat(self.pd, self.qd)
        F_m = ca.mtimes(H_pq, self.qdd) + ca.jtimes(L_m, state, rate)
        return self._function("coupling_force", ["p", "q", "pd", "qd", "qdd"], {"F_m": F_m})


# -- numeric, rank-dependent helpers ---------------------------------------------------------------


def pinv(A: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """Moore-Penrose pseudo-inverse; singular values below rtol * max count as zero."""
    A = np.atleast_2d(np.asarray(A, dtype=float))
    if A.size == 0:
        return np.zeros((A.shape[1], A.shape[0]))
    return np.linalg.pinv(A, rcond=rtol)


@dataclass(frozen=True)
class NullSpace:
    """A null space: projector E - A^+ A, an orthonormal basis (n x k columns), k."""

    projector: np.ndarray
    basis: np.ndarray
    dimension: int

    def as_dict(self) -> dict:
        return {"projector": self.projector, "basis": self.basis if self.dimension else [],
                "dimension": self.dimension}


def null_space(A: np.ndarray, rtol: float = RANK_RTOL) -> NullSpace:
    """Null space of A (rows x n) with the relative rank tolerance rtol."""
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[1]
    if A.shape[0] == 0:
        return NullSpace(np.eye(n), np.eye(n), n)
    _, s, Vt = np.linalg.svd(A)
    r = int(np.sum(s > rtol * s.max())) if s.size and s.max() > 0 else 0
    basis = Vt[r:].T
    projector = np.eye(n) - Vt[:r].T @ Vt[:r]  # = E - A^+ A, with the same rank
    return NullSpace(projector, basis, n - r)


def reaction_null_space(H_pq: np.ndarray, rtol: float = RANK_RTOL) -> NullSpace:
    """The reaction null space (29)-(30): joint rates with H_pq q' = 0."""
    return null_space(H_pq, rtol)


def attitude_coupling(system, H_p: np.ndarray, H_pq: np.ndarray) -> np.ndarray | None:
    """Rows of H_p^-1 H_pq that map joint rates to base attitude rates (zero momentum).

    For a free base, zero momentum of the base coordinates, H_p p' + H_pq q' = 0 (7), gives
    p' = -H_p^-1 H_pq q'; keeping the attitude (the rotation rows of p') still while leaving
    the translation free is then ``attitude_coupling @ q' = 0``: the paper's m = 3 case.
    Defined for free bases with rotation dofs whose passive coordinates are all base dofs;
    None otherwise (a flexible base does not conserve momentum).
    """
    if not system.attitude_null_space_defined:
        return None
    rows = [system.passive_position(f"base_{d}") for d in system.base_rotation_dofs]
    return np.linalg.solve(H_p, H_pq)[rows]


def attitude_reaction_null_space(system, H_p, H_pq, rtol: float = RANK_RTOL) -> NullSpace | None:
    """Joint rates that leave a free base's attitude unchanged (translation free), or None."""
    A = attitude_coupling(system, H_p, H_pq)
    return None if A is None else null_space(A, rtol)


def vibration_suppression(H_pq: np.ndarray, dp: np.ndarray, xi: np.ndarray, G: np.ndarray,
                          rtol: float = RANK_RTOL) -> tuple[np.ndarray, np.ndarray]:
    """(31)-(32): the joint-rate command q'_c = H_pq^+ G dp + (E - H_pq^+ H_pq) xi and its
    null-space part; dp is the passive displacement from equilibrium, G (m x m) acts on it."""
    H_pq = np.atleast_2d(np.asarray(H_pq, dtype=float))
    H_pinv = pinv(H_pq, rtol)
    null = (np.eye(H_pq.shape[1]) - H_pinv @ H_pq) @ np.asarray(xi, dtype=float)
    return H_pinv @ (np.asarray(G, dtype=float) @ np.asarray(dp, dtype=float)) + null, null


def inverse_product(singular_values: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """1 / prod over the last axis (batched); inf where the values are rank deficient as
    ``null_space`` and ``pinv`` count it: a value at most ``rtol`` times the largest (or all
    zero, or none)."""
    s = np.asarray(singular_values, dtype=float)
    if s.shape[-1] == 0:
        return np.full(s.shape[:-1], np.inf)
    product = np.prod(s, axis=-1)
    largest = s.max(axis=-1)
    deficient = np.any(s <= rtol * largest[..., None], axis=-1) | ~(product > 0)
    return np.where(deficient, np.inf, 1.0 / np.where(deficient, 1.0, product))


def product_index_batch(A: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """1 / prod(singular values of A_i) over the smaller dimension, for a stack of matrices;
    inf where A_i is rank deficient (``inverse_product``) or empty."""
    A = np.asarray(A, dtype=float)
    if A.shape[-1] == 0 or A.shape[-2] == 0:
        return np.full(A.shape[:-2], np.inf)
    return inverse_product(np.linalg.svd(A, compute_uv=False), rtol)


def product_index(A: np.ndarray, rtol: float = RANK_RTOL) -> float:
    """1 / prod(singular values of A) over its smaller dimension; inf when A is rank
    deficient (a singular value at most ``rtol`` times the largest)."""
    return float(product_index_batch(np.atleast_2d(np.asarray(A, dtype=float))[None], rtol)[0])


@dataclass(frozen=True)
class Compensability:
    """Compensability of passive deflections by the joints at the operational point (33)-(36)."""

    index: float  # (36)
    holds: bool  # range condition (35)
    residual: float  # |(E - J_m J_m^+) J_e| / |J_e| (Frobenius), 0 when J_e = 0
    compensation: np.ndarray  # -J_m^+ J_e (34): joint correction per unit deflection

    def as_dict(self) -> dict:
        return {"index": self.index,
                "range_condition": {"holds": self.holds, "residual": self.residual}}


@dataclass(frozen=True)
class CompensabilityBatch:
    """(34)-(36) over a stack of states: arrays with one entry (or matrix) per state."""

    index: np.ndarray
    holds: np.ndarray
    residual: np.ndarray
    compensation: np.ndarray


def compensability_batch(J_m: np.ndarray, J_e: np.ndarray, rtol: float = RANK_RTOL,
                         range_rtol: float = RANGE_RTOL) -> CompensabilityBatch:
    """(33)-(36) for stacks J_m (k x r x n), J_e (k x r x m) of the selected Jacobian rows."""
    J_m, J_e = np.asarray(J_m, dtype=float), np.asarray(J_e, dtype=float)
    if J_m.shape[-2] == 0:
        J_m_pinv = np.zeros((*J_m.shape[:-2], J_m.shape[-1], 0))
    else:
        J_m_pinv = np.linalg.pinv(J_m, rcond=rtol)
    A = J_m_pinv @ J_e
    scale = np.linalg.norm(J_e, axis=(-2, -1))
    residual = np.where(scale > 0, np.linalg.norm(J_e - J_m @ A, axis=(-2, -1))
                        / np.where(scale > 0, scale, 1.0), 0.0)
    return CompensabilityBatch(product_index_batch(A, rtol), residual <= range_rtol, residual,
                               -A)


def compensability(J_q: np.ndarray, J_p: np.ndarray, rows: np.ndarray,
                   rtol: float = RANK_RTOL, range_rtol: float = RANGE_RTOL) -> Compensability:
    """(33)-(36) on the selected Jacobian rows: J_m = J_q[rows], J_e = J_p[rows]."""
    J_m, J_e = np.asarray(J_q, dtype=float)[rows], np.asarray(J_p, dtype=float)[rows]
    batch = compensability_batch(J_m[None], J_e[None], rtol, range_rtol)
    return Compensability(float(batch.index[0]), bool(batch.holds[0]),
                          float(batch.residual[0]), batch.compensation[0])


def coupling_index_batch(H_p: np.ndarray, H_pq: np.ndarray, rtol: float = RANK_RTOL
                         ) -> np.ndarray:
    """Dynamic-coupling index (38) over stacks of H_p (k x m x m) and H_pq (k x m x n)."""
    return product_index_batch(np.linalg.solve(H_p, H_pq), rtol)


def coupling_index(H_p: np.ndarray, H_pq: np.ndarray, rtol: float = RANK_RTOL) -> float:
    """Dynamic-coupling index (38): 1 / prod(singular values of H_p^-1 H_pq)."""
    H_p, H_pq = np.atleast_2d(H_p), np.atleast_2d(H_pq)
    if H_p.size == 0:
        return float("inf")
    return float(coupling_index_batch(H_p[None], H_pq[None], rtol)[0])


def null_space_dimension_batch(A: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """n - rank(A_i) for a stack of matrices (k x r x n), with the relative rank tolerance."""
    A = np.asarray(A, dtype=float)
    s = np.linalg.svd(A, compute_uv=False)
    rank = np.sum(s > rtol * s.max(axis=-1, keepdims=True), axis=-1)
    return A.shape[-1] - rank
