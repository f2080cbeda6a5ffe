"""Spatial algebra over CasADi expressions, in Pinocchio's conventions.

A placement ``(R, p)`` maps coordinates of a child frame to its parent (``parent_M_child``).
Motions are ``(v, w)`` (linear first, as in Pinocchio), forces ``(f, n)``; inertias are
``(m, h, I)`` about the frame's origin: mass, first moment ``h = m c`` and rotational inertia about
the origin ``I = I_c - m [c]x^2``. All functions are pure and work for ``casadi.SX`` and numeric
``casadi.DM`` alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

Vector = ca.SX
Motion = tuple[ca.SX, ca.SX]
Force = tuple[ca.SX, ca.SX]


def skew(a: ca.SX) -> ca.SX:
    """Cross-product matrix: skew(a) @ b == a x b."""
    return ca.vertcat(
        ca.horzcat(0, -a[2], a[1]),
        ca.horzcat(a[2], 0, -a[0]),
        ca.horzcat(-a[1], a[0], 0),
    )


def clean(array: np.ndarray, eps: float = 1e-14) -> np.ndarray:
    """Round entries that are round-off of zero (cos(pi/2) = 6e-17) to exact zero.

    Exact zeros let CasADi simplify ``0 * x`` away, which keeps expression graphs small.
    """
    out = np.array(array, dtype=float, copy=True)
    out[np.abs(out) < eps] = 0.0
    return out


@dataclass(frozen=True)
class Placement:
    """A rigid transform parent_M_child = (R, p)."""

    R: ca.SX
    p: ca.SX

    def __mul__(self, other: Placement) -> Placement:
        return Placement(ca.mtimes(self.R, other.R), self.p + ca.mtimes(self.R, other.p))

    def act_motion(self, m: Motion) -> Motion:
        """Child-frame motion expressed in the parent frame."""
        w = ca.mtimes(self.R, m[1])
        return ca.mtimes(self.R, m[0]) + ca.cross(self.p, w), w

    def act_inv_motion(self, m: Motion) -> Motion:
        """Parent-frame motion expressed in the child frame."""
        v = m[0] - ca.cross(self.p, m[1])
        return ca.mtimes(self.R.T, v), ca.mtimes(self.R.T, m[1])

    def act_force(self, f: Force) -> Force:
        """Child-frame force expressed in the parent frame."""
        lin = ca.mtimes(self.R, f[0])
        return lin, ca.mtimes(self.R, f[1]) + ca.cross(self.p, lin)

    def act_inertia(self, inertia: Inertia) -> Inertia:
        """Child-frame inertia expressed about the parent frame's origin."""
        m, h, I = inertia.m, inertia.h, inertia.I
        Rh = ca.mtimes(self.R, h)
        P = skew(self.p)
        Hs = skew(Rh)
        I_parent = (
            ca.mtimes(ca.mtimes(self.R, I), self.R.T)
            - (ca.mtimes(Hs, P) + ca.mtimes(P, Hs))
            - m * ca.mtimes(P, P)
        )
        return Inertia(m, Rh + m * self.p, I_parent)


def placement_from_se3(M) -> Placement:
    """A numeric Pinocchio ``SE3`` as a constant placement."""
    return Placement(ca.DM(clean(M.rotation)), ca.DM(clean(M.translation)))


@dataclass(frozen=True)
class Inertia:
    """Spatial inertia about a frame's origin: mass, first moment m c, inertia about the origin."""

    m: ca.SX
    h: ca.SX
    I: ca.SX

    def __add__(self, other: Inertia) -> Inertia:
        return Inertia(self.m + other.m, self.h + other.h, self.I + other.I)

    def times_motion(self, motion: Motion) -> Force:
        """Spatial momentum I * (v, w) = (m v - h x w, I w + h x v)."""
        v, w = motion
        return self.m * v - ca.cross(self.h, w), ca.mtimes(self.I, w) + ca.cross(self.h, v)


def inertia_from_pinocchio(inertia) -> Inertia:
    """A numeric Pinocchio ``Inertia`` (about its COM) as (m, m c, I about origin)."""
    m = float(inertia.mass)
    c = np.asarray(inertia.lever, dtype=float)
    I_c = np.asarray(inertia.inertia, dtype=float)
    C = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    I_o = I_c - m * C @ C
    return Inertia(ca.DM(m), ca.DM(clean(m * c)), ca.DM(clean(I_o)))


def motion_cross_motion(a: Motion, b: Motion) -> Motion:
    """Spatial cross product a x b of two motions."""
    return ca.cross(a[1], b[0]) + ca.cross(a[0], b[1]), ca.cross(a[1], b[1])


def motion_cross_force(a: Motion, f: Force) -> Force:
    """Dual cross product a x* f."""
    return ca.cross(a[1], f[0]), ca.cross(a[1], f[1]) + ca.cross(a[0], f[0])
