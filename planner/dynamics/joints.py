"""The joint types the symbolic layer supports: one-DOF revolute and prismatic joints.

Every one-DOF Pinocchio joint with a constant motion subspace ``S = [lin; ang]`` is either a
revolute (``lin = 0``) or a prismatic (``ang = 0``) joint about/along a unit axis in its own
frame; the axis is read from Pinocchio itself (``JointModel.calc``), so aligned (RX, PY, ...),
unaligned and unbounded (URDF ``continuous``) variants all map here. Anything else is refused.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np

from planner.dynamics.spatial import Motion, Placement, clean, skew
from planner.errors import ModelError

UNBOUNDED_REVOLUTE = ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
                      "JointModelRevoluteUnboundedUnaligned")
SUPPORTED = (
    "JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
    "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned",
)


@dataclass(frozen=True)
class JointKind:
    """A revolute or prismatic joint about/along ``axis`` (unit, joint frame)."""

    type: Literal["revolute", "prismatic"]
    axis: np.ndarray

    def transform(self, qi: ca.SX) -> Placement:
        """Placement of the joint's child frame in its parent-side frame, at angle/offset qi."""
        a = self.axis
        if self.type == "prismatic":
            return Placement(ca.DM.eye(3), ca.DM(a) * qi)
        c, s = ca.cos(qi), ca.sin(qi)
        axis_index = np.flatnonzero(a)
        if len(axis_index) == 1 and a[axis_index[0]] == 1.0:
            k = int(axis_index[0])
            i, j = (k + 1) % 3, (k + 2) % 3
            R = ca.SX.eye(3)
            R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
            return Placement(R, ca.SX.zeros(3, 1))
        A = skew(ca.DM(a))
        R = ca.DM.eye(3) + s * A + (1 - c) * ca.mtimes(A, A)  # Rodrigues
        return Placement(R, ca.SX.zeros(3, 1))

    def subspace(self) -> Motion:
        """Motion subspace S (a single spatial motion), joint frame."""
        zero = ca.DM.zeros(3, 1)
        axis = ca.DM(self.axis)
        return (axis, zero) if self.type == "prismatic" else (zero, axis)


def joint_kind(joint_model, name: str) -> JointKind:
    """Classify a Pinocchio joint model; refuse what the symbolic layer does not implement."""
    shortname = joint_model.shortname()
    if shortname in UNBOUNDED_REVOLUTE:
        raise ModelError(
            f"joint '{name}' is unbounded ({shortname}, two configuration numbers); "
            "convert it with planner.dynamics.joints.one_angle_joint first"
        )
    if shortname not in SUPPORTED:
        raise ModelError(
            f"joint '{name}' has type {shortname}, which the symbolic dynamics does not support "
            "(supported: one-DOF revolute, continuous and prismatic joints)"
        )
    S = _subspace(joint_model)
    lin, ang = S[:3], S[3:]
    if np.linalg.norm(lin) < 1e-12:
        return JointKind("revolute", clean(ang / np.linalg.norm(ang)))
    if np.linalg.norm(ang) < 1e-12:
        return JointKind("prismatic", clean(lin / np.linalg.norm(lin)))
    raise ModelError(f"joint '{name}' ({shortname}) is neither purely revolute nor prismatic")


def _subspace(joint_model) -> np.ndarray:
    """The constant motion subspace [lin; ang] of a one-DOF joint, from Pinocchio."""
    data = joint_model.createData()
    neutral = np.array([1.0, 0.0]) if joint_model.nq == 2 else np.zeros(1)
    joint_model.calc(data, neutral)
    return np.asarray(data.S, dtype=float).reshape(6)


def one_angle_joint(joint_model):
    """A URDF ``continuous`` joint (Pinocchio: cos/sin, two numbers) as one unbounded angle.

    Returns the equivalent one-number revolute joint model (same axis); other joints unchanged.
    """
    import pinocchio as pin

    if joint_model.shortname() not in UNBOUNDED_REVOLUTE:
        return joint_model
    axis = clean(_subspace(joint_model)[3:])
    named = {(1.0, 0.0, 0.0): pin.JointModelRX, (0.0, 1.0, 0.0): pin.JointModelRY,
             (0.0, 0.0, 1.0): pin.JointModelRZ}
    key = tuple(float(x) for x in axis)
    if key in named:
        return pin.JointModel(named[key]())
    return pin.JointModel(pin.JointModelRevoluteUnaligned(axis))
