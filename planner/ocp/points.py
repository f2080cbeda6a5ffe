"""Per-point CasADi functions of the collocation NLP, built once per system
(``PointFunctions.of(system)``) and reused for every grid, scheme, objective weighting and solve.

A collocation point's variables are ``z = [p, q, pd, qd, pdd, qdd]``. ``constraint(lift)`` returns,
in one graph (the RNEA is shared): the passive rows of (1) as a residual ``tau_p - F_p`` (= 0 is
the dynamics constraint), the active rows ``tau_q`` (the joint torques) and, with ``lift``, the
wrench the arm exerts on the base (``EquationsOfMotion.base_wrench``). ``point_jacobian`` and
``point_hessian`` are its derivatives in z: the Jacobian of the stacked outputs and the Hessian
of their combination with multipliers, which the NLP scatters into its own derivatives.
"""

from __future__ import annotations

import hashlib
from functools import cached_property
from pathlib import Path

import casadi as ca

from planner import codegen
from planner.model.symbolic import EquationsOfMotion
from planner.model.system import PartitionedSystem, PerSystem

# the derivatives' cache keys (``codegen.derived``): this file's code derives them from the
# per-point functions, so a change to it is a new key
RECIPES = hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]


class PointFunctions(PerSystem):
    def __init__(self, system: PartitionedSystem) -> None:
        self.system = system
        m, n = system.m, system.n
        self.nv = m + n
        self.z = ca.SX.sym("z", 3 * self.nv)
        zs = ca.vertsplit(self.z, [0, m, m + n, 2 * m + n, 2 * m + 2 * n, 3 * m + 2 * n,
                                   3 * (m + n)])
        self.p, self.q, self.pd, self.qd, self.pdd, self.qdd = zs
        self._functions: dict = {}

    def _outputs(self, lift: bool | str) -> list[ca.SX]:
        """lift: False, True (the base wrench) or "dynamic" (minus its static part at rest)."""
        eq = EquationsOfMotion.of(self.system)
        args = (self.p, self.q, self.pd, self.qd, self.pdd, self.qdd)
        tau_p, tau_q = eq.inverse_dynamics(*args)
        outputs = [tau_p - eq.passive_force(self.p, self.pd), tau_q]
        if lift:
            wrench = eq.base_wrench(*args)
            if lift == "dynamic":
                zero_m, zero_n = ca.SX.zeros(self.system.m), ca.SX.zeros(self.system.n)
                wrench = wrench - eq.base_wrench(self.p, self.q, zero_m, zero_n, zero_m, zero_n)
            outputs.append(wrench)
        return outputs

    def constraint_rows(self, lift: bool) -> int:
        return self.system.m + self.system.n + (6 if lift else 0)

    def constraint(self, lift: bool) -> ca.Function:
        """z -> residual (m), tau (n)[, wrench (6)]."""
        return self._cached(("constraint", lift), lambda: ca.Function(
            "constraint", [self.z], self._outputs(lift), ["z"],
            ["residual", "tau", "wrench"][:3 if lift else 2]))

    def point_jacobian(self, lift: bool) -> ca.Function:
        """z -> d[residual; tau; wrench]/dz."""
        def build():
            stacked = ca.vertcat(*self._outputs(lift))
            return codegen.derived(
                ca.Function("point_jacobian", [self.z], [ca.jacobian(stacked, self.z)]),
                self.constraint(lift), f"point_jacobian {RECIPES}")
        return self._cached(("jacobian", lift), build)

    def point_hessian(self, lift: bool) -> ca.Function:
        """(z, lam) -> d^2 (lam . [residual; tau; wrench]) / dz^2, full symmetric pattern."""
        def build():
            stacked = ca.vertcat(*self._outputs(lift))
            lam = ca.SX.sym("lam", stacked.shape[0])
            H = ca.hessian(ca.dot(lam, stacked), self.z)[0]
            return codegen.derived(ca.Function("point_hessian", [self.z, lam], [H]),
                                   self.constraint(lift), f"point_hessian {RECIPES}")
        return self._cached(("hessian", lift), build)

    def momentum(self, components: tuple[int, ...]) -> ca.Function:
        """z -> the given components of the momentum h (rows of [linear; angular about the
        COM], world axes): a free base's conservation law (7) as collocation rows."""
        return self._cached(("momentum", components), lambda: ca.Function(
            "momentum", [self.z], [self._momentum(components)], ["z"], ["h"]))

    def momentum_jacobian(self, components: tuple[int, ...]) -> ca.Function:
        """z -> dh/dz (the selected components)."""
        return self._cached(("momentum_jacobian", components), lambda: codegen.derived(
            ca.Function("momentum_jacobian", [self.z],
                        [ca.jacobian(self._momentum(components), self.z)]),
            self.momentum(components), f"momentum_jacobian {RECIPES}"))

    def momentum_hessian(self, components: tuple[int, ...]) -> ca.Function:
        """(z, lam) -> d^2 (lam . h) / dz^2, full symmetric pattern."""
        def build():
            h = self._momentum(components)
            lam = ca.SX.sym("lam", h.shape[0])
            return codegen.derived(ca.Function("momentum_hessian", [self.z, lam],
                                               [ca.hessian(ca.dot(lam, h), self.z)[0]]),
                                   self.momentum(components), f"momentum_hessian {RECIPES}")
        return self._cached(("momentum_hessian", components), build)

    def _momentum(self, components: tuple[int, ...]) -> ca.SX:
        h = EquationsOfMotion.of(self.system).momentum(self.p, self.q, self.pd, self.qd)[0]
        return h[list(components)]

    def mapped(self, function: ca.Function, K: int) -> ca.Function:
        """One of these functions over K points (serial), built once per K."""
        return self._cached(("map", id(function), K), lambda: function.map(K))

    def _cached(self, key, build):
        if key not in self._functions:
            self._functions[key] = build()
        return self._functions[key]

    @cached_property
    def passive_acceleration(self) -> ca.Function:
        """z -> p'' from the passive rows of (1) for z's positions, rates and active
        accelerations (z's own p'' unused): H_p p'' = F_p - (H_pq q'' + c_p), the bracket
        being the RNEA at p'' = 0."""
        eq = EquationsOfMotion.of(self.system)
        coupled, _ = eq.inverse_dynamics(self.p, self.q, self.pd, self.qd,
                                         ca.SX.zeros(self.system.m), self.qdd)
        H_p = eq.mass_matrix(self.p, self.q)[0]
        pdd = ca.solve(H_p, eq.passive_force(self.p, self.pd) - coupled)
        return ca.Function("passive_acceleration", [self.z], [pdd], ["z"], ["pdd"])

    @cached_property
    def residual_energy(self) -> ca.Function:
        """(p, q, pd, p_eq) -> 1/2 p'^T H_p p' + V(p) - V(p_eq), the arm locked at q."""
        eq = EquationsOfMotion.of(self.system)
        p_eq = ca.SX.sym("p_eq", self.system.m)
        H_p = eq.mass_matrix(self.p, self.q)[0]
        V = eq.potential_energy(self.p, self.q)
        V_eq = eq.potential_energy(p_eq, self.q)
        energy = 0.5 * ca.bilin(H_p, self.pd, self.pd) + V - V_eq
        return ca.Function("residual_energy", [self.p, self.q, self.pd, p_eq], [energy],
                           ["p", "q", "pd", "p_eq"], ["energy"])

    @cached_property
    def equilibrium(self) -> ca.Function:
        """(p, q) -> K p + g_p(p, q): zero where the passive coordinates rest, arm locked at q."""
        eq = EquationsOfMotion.of(self.system)
        zero_m, zero_n = ca.SX.zeros(self.system.m), ca.SX.zeros(self.system.n)
        c_p = eq.bias(self.p, self.q, zero_m, zero_n)[0]  # gravity only, at rest
        return ca.Function("equilibrium", [self.p, self.q],
                           [ca.mtimes(ca.DM(self.system.stiffness), self.p) + c_p],
                           ["p", "q"], ["residual"])

    @cached_property
    def end_effector(self) -> ca.Function:
        return EquationsOfMotion.of(self.system).end_effector
