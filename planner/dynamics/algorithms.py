"""Rigid-body algorithms in CasADi over a Pinocchio ``Model``: the symbolic *cast* of the model.

``SymbolicModel(model)`` reads the joint tree, joint types, placements and inertias of a numeric
Pinocchio model once; its methods then build CasADi expressions with the same meaning as
Pinocchio's numeric functions:

=====================  =============================================================
``kinematics(q)``      placements liMi, oMi (``pin.forwardKinematics``)
``rnea(q, v, a)``      joint torques and joint forces (``pin.rnea``, ``data.f``)
``crba(q)``            joint-space inertia matrix (``pin.crba``, full symmetric)
``frame_placement``    oMf (``pin.updateFramePlacement``)
``frame_jacobian``     6 x nv, LOCAL_WORLD_ALIGNED (``pin.getFrameJacobian``)
``centroidal_momentum`` [linear; angular about the COM], world axes
                       (``pin.computeCentroidalMomentum``)
``center_of_mass``     (``pin.centerOfMass``)
=====================  =============================================================

Only one-DOF revolute and prismatic joints are supported (``joints.joint_kind``), so q and v have
the same size. Every method accepts ``casadi.SX`` (the intended use) or ``casadi.DM``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.dynamics.joints import JointKind, joint_kind
from planner.dynamics.spatial import (
    Force,
    Inertia,
    Motion,
    Placement,
    inertia_from_pinocchio,
    motion_cross_force,
    motion_cross_motion,
    placement_from_se3,
)
from planner.errors import ModelError


@dataclass(frozen=True)
class Kinematics:
    """Joint placements at one configuration: liMi (in the parent joint) and oMi (in the world)."""

    liMi: list[Placement | None]
    oMi: list[Placement]


def _dot(motion: Motion, force: Force) -> ca.SX:
    return ca.dot(motion[0], force[0]) + ca.dot(motion[1], force[1])


class SymbolicModel:
    """A Pinocchio model cast to CasADi expressions (see the module docstring)."""

    def __init__(self, model) -> None:
        self.kinds: list[JointKind | None] = [None] + [
            joint_kind(model.joints[i], model.names[i]) for i in range(1, model.njoints)
        ]  # refuses unsupported joints, naming them
        if model.nq != model.nv:  # pragma: no cover - implied by the joint kinds
            raise ModelError(f"model '{model.name}' has nq = {model.nq} != nv = {model.nv}")
        self.model = model
        self.nv = model.nv
        self.njoints = model.njoints
        self.parents = [int(model.parents[i]) for i in range(model.njoints)]
        self.index = [-1] + [int(model.joints[i].idx_v) for i in range(1, model.njoints)]
        self.placements = [placement_from_se3(model.jointPlacements[i])
                           for i in range(model.njoints)]
        self.inertias = [inertia_from_pinocchio(model.inertias[i])
                         for i in range(model.njoints)]
        self.subspaces = [None] + [kind.subspace() for kind in self.kinds[1:]]
        self.gravity = np.asarray(model.gravity.linear, dtype=float).copy()
        self.children: list[list[int]] = [[] for _ in range(model.njoints)]
        for i in range(1, model.njoints):
            self.children[self.parents[i]].append(i)

    # -- kinematics ------------------------------------------------------------------------------

    def kinematics(self, q: ca.SX) -> Kinematics:
        liMi: list[Placement | None] = [None]
        oMi = [Placement(ca.DM.eye(3), ca.DM.zeros(3, 1))]
        for i in range(1, self.njoints):
            M = self.placements[i] * self.kinds[i].transform(q[self.index[i]])
            liMi.append(M)
            parent = self.parents[i]
            oMi.append(M if parent == 0 else oMi[parent] * M)
        return Kinematics(liMi, oMi)

    def frame_placement(self, q: ca.SX, frame_id: int, kin: Kinematics | None = None) -> Placement:
        kin = kin or self.kinematics(q)
        frame = self.model.frames[frame_id]
        return kin.oMi[frame.parentJoint] * placement_from_se3(frame.placement)

    def support(self, joint_id: int) -> list[int]:
        """Joints from the root to ``joint_id`` (excluding the universe)."""
        chain = []
        while joint_id > 0:
            chain.append(joint_id)
            joint_id = self.parents[joint_id]
        return chain[::-1]

    def frame_jacobian(self, q: ca.SX, frame_id: int, kin: Kinematics | None = None) -> ca.SX:
        """6 x nv Jacobian of the frame origin: [linear; angular] velocity, world-aligned axes."""
        kin = kin or self.kinematics(q)
        origin = self.frame_placement(q, frame_id, kin).p
        J = ca.SX.zeros(6, self.nv)
        for j in self.support(self.model.frames[frame_id].parentJoint):
            v_at_world_origin, w = kin.oMi[j].act_motion(self.subspaces[j])
            J[0:3, self.index[j]] = v_at_world_origin + ca.cross(w, origin)
            J[3:6, self.index[j]] = w
        return J

    # -- dynamics --------------------------------------------------------------------------------

    def rnea(
        self, q: ca.SX, v: ca.SX, a: ca.SX, kin: Kinematics | None = None
    ) -> tuple[ca.SX, list[Force]]:
        """Recursive Newton-Euler: tau = M(q) a + c(q, v) (gravity included).

        Also returns, for every joint i, the spatial force transmitted through it onto its subtree,
        in joint i's frame (Pinocchio's ``data.f[i]`` after ``rnea``).
        """
        kin = kin or self.kinematics(q)
        zero = ca.DM.zeros(3, 1)
        vel: list[Motion] = [(zero, zero)]
        acc: list[Motion] = [(ca.DM(-self.gravity), zero)]
        forces: list[Force] = [(zero, zero)]
        for i in range(1, self.njoints):
            S, k, M = self.subspaces[i], self.index[i], kin.liMi[i]
            vJ = (S[0] * v[k], S[1] * v[k])
            vp = M.act_inv_motion(vel[self.parents[i]])
            vi = (vp[0] + vJ[0], vp[1] + vJ[1])
            ap = M.act_inv_motion(acc[self.parents[i]])
            cross = motion_cross_motion(vi, vJ)
            ai = (ap[0] + S[0] * a[k] + cross[0], ap[1] + S[1] * a[k] + cross[1])
            Iv = self.inertias[i].times_motion(vi)
            Ia = self.inertias[i].times_motion(ai)
            vxIv = motion_cross_force(vi, Iv)
            vel.append(vi)
            acc.append(ai)
            forces.append((Ia[0] + vxIv[0], Ia[1] + vxIv[1]))
        tau = ca.SX.zeros(self.nv, 1)
        for i in range(self.njoints - 1, 0, -1):
            tau[self.index[i]] = _dot(self.subspaces[i], forces[i])
            parent = self.parents[i]
            if parent > 0:
                fp = kin.liMi[i].act_force(forces[i])
                forces[parent] = (forces[parent][0] + fp[0], forces[parent][1] + fp[1])
        return tau, forces

    def wrench_on_body(self, joint_id: int, forces: list[Force], kin: Kinematics) -> Force:
        """Wrench that the subtrees of ``joint_id``'s children exert on its body, in its frame.

        ``forces`` are the joint forces of ``rnea``; the universe (``joint_id = 0``) is the
        ground a fixed-base URDF root is welded to.
        """
        f_lin, f_ang = ca.SX.zeros(3, 1), ca.SX.zeros(3, 1)
        for c in self.children[joint_id]:
            M = kin.liMi[c] if joint_id > 0 else kin.oMi[c]
            fc = M.act_force(forces[c])
            f_lin, f_ang = f_lin - fc[0], f_ang - fc[1]
        return f_lin, f_ang

    def crba(self, q: ca.SX, kin: Kinematics | None = None) -> ca.SX:
        """Composite rigid-body algorithm: the joint-space inertia matrix M(q), symmetric."""
        kin = kin or self.kinematics(q)
        composite: list[Inertia] = list(self.inertias)
        M = ca.SX.zeros(self.nv, self.nv)
        for i in range(self.njoints - 1, 0, -1):
            F = composite[i].times_motion(self.subspaces[i])
            ki = self.index[i]
            M[ki, ki] = _dot(self.subspaces[i], F)
            j = i
            while self.parents[j] > 0:
                F = kin.liMi[j].act_force(F)
                j = self.parents[j]
                kj = self.index[j]
                M[kj, ki] = M[ki, kj] = _dot(self.subspaces[j], F)
            parent = self.parents[i]
            if parent > 0:
                composite[parent] = composite[parent] + kin.liMi[i].act_inertia(composite[i])
        return M

    # -- centre of mass and momentum -------------------------------------------------------------

    def total_mass(self) -> float:
        return float(sum(float(self.model.inertias[i].mass) for i in range(1, self.njoints)))

    def center_of_mass(self, q: ca.SX, kin: Kinematics | None = None) -> ca.SX:
        kin = kin or self.kinematics(q)
        first_moment = ca.SX.zeros(3, 1)
        for i in range(1, self.njoints):
            body = self.inertias[i]
            oM = kin.oMi[i]
            first_moment += ca.mtimes(oM.R, body.h) + body.m * oM.p
        return first_moment / self.total_mass()

    def centroidal_momentum(self, q: ca.SX, v: ca.SX, kin: Kinematics | None = None) -> ca.SX:
        """[linear; angular momentum about the COM], world axes (Pinocchio's ``hg``)."""
        kin = kin or self.kinematics(q)
        zero = ca.DM.zeros(3, 1)
        vel: list[Motion] = [(zero, zero)]
        P, L = ca.SX.zeros(3, 1), ca.SX.zeros(3, 1)
        for i in range(1, self.njoints):
            S, k, M = self.subspaces[i], self.index[i], kin.liMi[i]
            vp = M.act_inv_motion(vel[self.parents[i]])
            vi = (vp[0] + S[0] * v[k], vp[1] + S[1] * v[k])
            vel.append(vi)
            h_world = kin.oMi[i].act_force(self.inertias[i].times_motion(vi))
            P, L = P + h_world[0], L + h_world[1]
        com = self.center_of_mass(q, kin)
        return ca.vertcat(P, L - ca.cross(com, P))
