"""The partitioned equation of motion (1)-(3) of a system, as named CasADi functions.

    [H_p    H_pq] [p'']   [c_p]   [F_p]   [J_p^T]
    [H_pq^T H_q ] [q''] + [c_q] = [F_q] + [J_q^T] F_ex                 (1)
    x' = J_p p' + J_q q'                                               (2)

``EquationsOfMotion.of(system)`` is the one instance of a system (cached here, by identity);
each function is built on first use from the project's own spatial-algebra port
(``planner.dynamics``); inputs and outputs are named (``p, q, pd, qd, pdd, qdd``).
"""

from __future__ import annotations

from functools import cached_property

import casadi as ca

from planner.dynamics.algorithms import SymbolicModel
from planner.model.system import PartitionedSystem, PerSystem


class EquationsOfMotion(PerSystem):
    """CasADi SX functions of the partitioned system (see the module docstring)."""

    def __init__(self, system: PartitionedSystem) -> None:
        self.system = system
        self.symbolic = SymbolicModel(system.model)
        m, n = system.m, system.n
        self.p, self.q = ca.SX.sym("p", m), ca.SX.sym("q", n)
        self.pd, self.qd = ca.SX.sym("pd", m), ca.SX.sym("qd", n)
        self.pdd, self.qdd = ca.SX.sym("pdd", m), ca.SX.sym("qdd", n)
        self._x = self._assemble(self.p, self.q)
        self._v = self._assemble(self.pd, self.qd)
        self._a = self._assemble(self.pdd, self.qdd)

    def _assemble(self, passive: ca.SX, active: ca.SX) -> ca.SX:
        x = ca.SX.zeros(self.system.model.nv, 1)
        for k, i in enumerate(self.system.passive_index):
            x[int(i)] = passive[k]
        for k, i in enumerate(self.system.active_index):
            x[int(i)] = active[k]
        return x

    def _split(self, vector: ca.SX) -> tuple[ca.SX, ca.SX]:
        s = self.system
        return vector[list(map(int, s.passive_index))], vector[list(map(int, s.active_index))]

    def _function(self, name: str, inputs: list[str], outputs: dict[str, ca.SX]) -> ca.Function:
        return ca.Function(name, [getattr(self, i) for i in inputs], list(outputs.values()),
                           inputs, list(outputs.keys()))

    @cached_property
    def kinematics(self):
        return self.symbolic.kinematics(self._x)

    # -- the blocks of (1) -----------------------------------------------------------------------

    @cached_property
    def mass_matrix(self) -> ca.Function:
        """(p, q) -> H_p (m x m), H_pq (m x n), H_q (n x n)."""
        M = self.symbolic.crba(self._x, self.kinematics)
        s = self.system
        P, Q = list(map(int, s.passive_index)), list(map(int, s.active_index))
        return self._function("mass_matrix", ["p", "q"],
                              {"H_p": M[P, P], "H_pq": M[P, Q], "H_q": M[Q, Q]})

    @cached_property
    def bias(self) -> ca.Function:
        """(p, q, pd, qd) -> c_p, c_q: Coriolis, centrifugal and gravity terms."""
        c, _ = self.symbolic.rnea(self._x, self._v, ca.SX.zeros(self.system.model.nv),
                                  self.kinematics)
        c_p, c_q = self._split(c)
        return self._function("bias", ["p", "q", "pd", "qd"], {"c_p": c_p, "c_q": c_q})

    @cached_property
    def _rnea(self):
        return self.symbolic.rnea(self._x, self._v, self._a, self.kinematics)

    @cached_property
    def inverse_dynamics(self) -> ca.Function:
        """(p, q, pd, qd, pdd, qdd) -> tau_p, tau_q: the left-hand side of (1), by RNEA."""
        tau_p, tau_q = self._split(self._rnea[0])
        return self._function("inverse_dynamics", ["p", "q", "pd", "qd", "pdd", "qdd"],
                              {"tau_p": tau_p, "tau_q": tau_q})

    @cached_property
    def base_wrench(self) -> ca.Function:
        """(p, q, pd, qd, pdd, qdd) -> wrench: what the arm exerts on the base body.

        [force; moment about the base frame's origin], in the base (URDF root link) frame;
        gravity on the arm included. This is the reaction of (21), as a physical wrench.
        """
        _, forces = self._rnea
        f, n = self.symbolic.wrench_on_body(self.system.base_joint_id, forces, self.kinematics)
        return self._function("base_wrench", ["p", "q", "pd", "qd", "pdd", "qdd"],
                              {"wrench": ca.vertcat(f, n)})

    @cached_property
    def passive_force(self) -> ca.Function:
        """(p, pd) -> F_p = -D p' - K dp, (19)/(28)."""
        s = self.system
        F_p = -ca.mtimes(ca.DM(s.damping), self.pd) - ca.mtimes(ca.DM(s.stiffness), self.p)
        return self._function("passive_force", ["p", "pd"], {"F_p": F_p})

    # -- kinematics of the operational point (2)-(3) ---------------------------------------------

    @cached_property
    def jacobians(self) -> ca.Function:
        """(p, q) -> J_p (6 x m), J_q (6 x n): [linear; angular] velocity of the operational
        frame's origin, world-aligned axes, all six rows."""
        J = self.symbolic.frame_jacobian(self._x, self.system.frame_id, self.kinematics)
        s = self.system
        return self._function(
            "jacobians", ["p", "q"],
            {"J_p": J[:, list(map(int, s.passive_index))],
             "J_q": J[:, list(map(int, s.active_index))]})

    @cached_property
    def end_effector(self) -> ca.Function:
        """(p, q) -> position (world), rotation (3 x 3, world_R_frame) of the operational frame."""
        M = self.symbolic.frame_placement(self._x, self.system.frame_id, self.kinematics)
        return self._function("end_effector", ["p", "q"],
                              {"position": ca.SX(M.p), "rotation": ca.SX(M.R)})

    # -- momentum ------------------------------------------------------------------------------

    @cached_property
    def momentum(self) -> ca.Function:
        """(p, q, pd, qd) -> h: the system's [linear; angular momentum about its COM], world
        axes; and com, the centre of mass."""
        h = self.symbolic.centroidal_momentum(self._x, self._v, self.kinematics)
        com = self.symbolic.center_of_mass(self._x, self.kinematics)
        return self._function("momentum", ["p", "q", "pd", "qd"], {"h": h, "com": com})

    @cached_property
    def potential_energy(self) -> ca.Function:
        """(p, q) -> V = 1/2 p^T K p - M g . com: springs and gravity (zero at p = 0, com = 0)."""
        s = self.system
        com = self.symbolic.center_of_mass(self._x, self.kinematics)
        gravity = ca.DM(self.symbolic.gravity)
        V = 0.5 * ca.bilin(ca.DM(s.stiffness), self.p, self.p) \
            - self.symbolic.total_mass() * ca.dot(gravity, com)
        return self._function("potential_energy", ["p", "q"], {"V": V})

    @cached_property
    def kinetic_energy(self) -> ca.Function:
        """(p, q, pd, qd) -> T = 1/2 v^T H v."""
        H_p, H_pq, H_q = self.mass_matrix(self.p, self.q)
        T = 0.5 * (ca.bilin(H_p, self.pd, self.pd) + 2 * ca.bilin(H_pq, self.pd, self.qd)
                   + ca.bilin(H_q, self.qd, self.qd))
        return self._function("kinetic_energy", ["p", "q", "pd", "qd"], {"T": T})


def base_rotation(system: PartitionedSystem, p) -> ca.SX:
    """R = Rz(yaw) Ry(pitch) Rx(roll) of (symbolic) base coordinates, absent dofs at zero."""
    def axis(name: str, angle) -> ca.SX:
        c, s = ca.cos(angle), ca.sin(angle)
        if name == "yaw":
            return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
        if name == "pitch":
            return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))
        return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))

    R = ca.SX.eye(3)
    for dof in ("yaw", "pitch", "roll"):
        if dof in system.base_rotation_dofs:
            R = ca.mtimes(R, axis(dof, p[system.passive_position(f"base_{dof}")]))
    return R
