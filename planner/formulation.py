"""The paper's quantities, from the partitioned equation of motion (1).

Symbolic (CasADi SX functions of the state, built once per system, ``Formulation``):

- generalized inertia tensor (13)      H^ = H_q - H_pq^T H_p^-1 H_pq
- generalized Jacobian (14)            J^ = J_q - J_p H_p^-1 H_pq
- R (24)                               R  = H_pq^T H_p^-1
- coupling momentum (20)               L_m = H_pq q'
- coupling force (21)                  F_m = H_pq q'' + (d/dt H_pq) q'
- coupling map (37)                    dp = -H_p^-1 H_pq dq
- vibration suppression (31)-(32)      q'_c = g H_pq^+ dp + (E - H_pq^+ H_pq) xi,
                                       with H_pq^+ = H_pq^T (H_pq H_pq^T)^-1 (full row rank)

With these, the active rows of (1) read (derived from (1), which fixes the paper's slips in
(11) and (23)):  H^ q'' + c^ = F_q + J^^T F_ex - R F_p,  c^ = c_q - R c_p.

Numeric, rank-dependent (numpy, relative rank tolerance ``RANK_RTOL``: singular values below
``RANK_RTOL`` times the largest count as zero): the reaction null space (29)-(30) with its
projector, basis and dimension; the attitude-only reaction null space of a free base; the
compensability range condition (35) and index (36); the dynamic-coupling index (38).

Indices (36) and (38): the paper leaves ``|.|`` undefined and (36) lacks a transpose. Here
``I(A) = 1 / prod(singular values of A)`` over the smaller dimension of A, i.e.
``det(A A^T)^(-1/2)`` or ``det(A^T A)^(-1/2)``, with A = J_m^+ J_e (selected components) for (36)
and A = H_p^-1 H_pq for (38). Both depend on units and on the base parametrization (Euler
angles here), unlike (13), (14) and null(H_pq), which are invariant.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

RANK_RTOL = 1e-9  # relative rank tolerance of the numeric helpers
RANGE_RTOL = 1e-8  # (35) holds when the relative residual is at most this


class Formulation:
    """The paper's quantities (13)-(37) as CasADi functions of one system's state."""

    def __init__(self, system) -> None:
        self.system = system
        self.eq = system.equations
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

    @cached_property
    def vibration_suppression(self) -> ca.Function:
        """(p, q, dp, xi, gain) -> qd_c = gain H_pq^+ dp + (E - H_pq^+ H_pq) xi (31)-(32).

        Assumes H_pq has full rank; H_pq^+ comes from a QR factorization (not the normal
        equations, which square the condition number); ``reaction_null_space`` is the rank-aware
        numeric counterpart.
        ``dp`` is the passive displacement from equilibrium.
        """
        H_pq = self._blocks[1]
        m, n = self.system.m, self.system.n
        dp, xi, gain = ca.SX.sym("dp", m), ca.SX.sym("xi", n), ca.SX.sym("gain")
        if m <= n:  # H_pq^T = Q R: H_pq^+ = Q R^-T
            Q, R = ca.qr(H_pq.T)
            pinv = ca.mtimes(Q, ca.solve(R.T, ca.SX.eye(m)))
        else:  # H_pq = Q R: H_pq^+ = R^-1 Q^T
            Q, R = ca.qr(H_pq)
            pinv = ca.solve(R, Q.T)
        projector = ca.SX.eye(n) - ca.mtimes(pinv, H_pq)
        qd_c = gain * ca.mtimes(pinv, dp) + ca.mtimes(projector, xi)
        return ca.Function("vibration_suppression", [self.p, self.q, dp, xi, gain], [qd_c],
                           ["p", "q", "dp", "xi", "gain"], ["qd_c"])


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


def inverse_product(singular_values: np.ndarray) -> np.ndarray:
    """1 / prod over the last axis (batched); inf where a singular value is zero."""
    product = np.prod(np.asarray(singular_values, dtype=float), axis=-1)
    safe = np.where(product > 0, product, 1.0)
    return np.where(product > 0, 1.0 / safe, np.inf)


def product_index(A: np.ndarray) -> float:
    """1 / prod(singular values of A) over its smaller dimension; inf when one is zero."""
    A = np.atleast_2d(np.asarray(A, dtype=float))
    if A.size == 0:
        return float("inf")
    return float(inverse_product(np.linalg.svd(A, compute_uv=False)))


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


def compensability(J_q: np.ndarray, J_p: np.ndarray, rows: np.ndarray,
                   rtol: float = RANK_RTOL, range_rtol: float = RANGE_RTOL) -> Compensability:
    """(33)-(36) on the selected Jacobian rows: J_m = J_q[rows], J_e = J_p[rows]."""
    J_m, J_e = np.asarray(J_q)[rows], np.asarray(J_p)[rows]
    J_m_pinv = pinv(J_m, rtol)
    A = J_m_pinv @ J_e
    scale = np.linalg.norm(J_e)
    residual = 0.0 if scale == 0.0 else float(np.linalg.norm(J_e - J_m @ A) / scale)
    return Compensability(product_index(A), residual <= range_rtol, residual, -A)


def coupling_index(H_p: np.ndarray, H_pq: np.ndarray) -> float:
    """Dynamic-coupling index (38): 1 / prod(singular values of H_p^-1 H_pq)."""
    return product_index(np.linalg.solve(H_p, H_pq))
