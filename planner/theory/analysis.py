"""``planner analyze``: every quantity of the formulation at one state, as data and as text."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from planner.errors import InputError
from planner.model.symbolic import EquationsOfMotion
from planner.theory import formulation as fm


@dataclass
class State:
    """A state of the partitioned system: coordinates, rates and active accelerations."""

    p: np.ndarray
    q: np.ndarray
    pd: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        for key in ("p", "q", "pd", "qd"):
            setattr(self, key, np.asarray(getattr(self, key), dtype=float).reshape(-1))
        self.qdd = np.zeros_like(self.q) if self.qdd is None else \
            np.asarray(self.qdd, dtype=float).reshape(-1)


def _np(x) -> np.ndarray:
    return np.array(x, dtype=float)


def _vec(x) -> np.ndarray:
    return np.array(x, dtype=float).reshape(-1)


class Analysis:
    """The formulation evaluated at one state; ``as_dict()`` gives the ``--json`` report."""

    def __init__(self, system, state: State) -> None:
        if system.attitude_singularity(state.p) is not None:
            raise InputError(f"base_pitch = {state.p[system.passive_position('base_pitch')]:g} "
                             "is at the Euler singularity (|cos pitch| < 1e-3: yaw and roll "
                             "align, H_p is singular and the paper's quantities undefined)",
                             field="--p")
        self.system = system
        self.state = state
        self.formulation = fm.Formulation.of(system)
        s, eq = state, EquationsOfMotion.of(system)
        self.H_p, self.H_pq, self.H_q = map(_np, eq.mass_matrix(s.p, s.q))
        self.c_p, self.c_q = map(_vec, eq.bias(s.p, s.q, s.pd, s.qd))
        self.J_p, self.J_q = map(_np, eq.jacobians(s.p, s.q))
        position, rotation = eq.end_effector(s.p, s.q)
        self.position, self.rotation = _vec(position), _np(rotation)
        self.F_p = _vec(eq.passive_force(s.p, s.pd))
        # passive accelerations that go with qdd: the passive rows of (1), F_ex = 0
        self.pdd = np.linalg.solve(self.H_p, self.F_p - self.c_p - self.H_pq @ s.qdd) \
            if system.m else np.zeros(0)
        f = self.formulation
        self.H_hat = _np(f.generalized_inertia(s.p, s.q))
        self.J_hat = _np(f.generalized_jacobian(s.p, s.q))
        self.R = _np(f.R(s.p, s.q))
        self.coupling_map = _np(f.coupling_map(s.p, s.q))
        self.coupling_momentum = _vec(f.coupling_momentum(s.p, s.q, s.qd))
        self.coupling_force = _vec(f.coupling_force(s.p, s.q, s.pd, s.qd, s.qdd))
        self.reaction_wrench = _vec(eq.base_wrench(s.p, s.q, s.pd, s.qd, self.pdd, s.qdd))
        h, com = eq.momentum(s.p, s.q, s.pd, s.qd)
        self.momentum, self.com = _vec(h), _vec(com)

    @cached_property
    def reaction_null_space(self) -> fm.NullSpace:
        return fm.reaction_null_space(self.H_pq)

    @cached_property
    def attitude_reaction_null_space(self) -> fm.NullSpace | None:
        return fm.attitude_reaction_null_space(self.system, self.H_p, self.H_pq)

    @cached_property
    def compensability(self) -> fm.Compensability:
        return fm.compensability(self.J_q, self.J_p, self.system.component_rows)

    @cached_property
    def coupling_index(self) -> float:
        return fm.coupling_index(self.H_p, self.H_pq)

    def as_dict(self) -> dict:
        s, st = self.system, self.state
        attitude = self.attitude_reaction_null_space
        return {
            "system": s.name,
            "active_joints": s.active,
            "passive_coordinates": s.passive,
            "state": {"p": st.p, "q": st.q, "pd": st.pd, "qd": st.qd, "qdd": st.qdd,
                      "pdd": self.pdd},
            "H_p": self.H_p, "H_pq": self.H_pq, "H_q": self.H_q,
            "c_p": self.c_p, "c_q": self.c_q,
            "J_p": self.J_p, "J_q": self.J_q,
            "F_p": self.F_p,
            "end_effector_pose": {"frame": s.frame, "position": self.position,
                                  "rotation": self.rotation,
                                  "quaternion_wxyz": quaternion_wxyz(self.rotation)},
            "generalized_inertia": self.H_hat,
            "generalized_jacobian": self.J_hat,
            "R": self.R,
            "coupling_momentum": self.coupling_momentum,
            "coupling_force": self.coupling_force,
            "reaction_force": self.reaction_wrench,
            "reaction_force_frame": s.base_body_frame,
            "momentum": {"linear": self.momentum[:3], "angular_about_com": self.momentum[3:],
                         "com": self.com},
            "reaction_null_space": self.reaction_null_space.as_dict(),
            "attitude_reaction_null_space": None if attitude is None else attitude.as_dict(),
            "compensability": {**self.compensability.as_dict(), "components": s.components},
            "coupling_map": self.coupling_map,
            "coupling_index": self.coupling_index,
            "rank_tolerance": fm.RANK_RTOL,
        }


def quaternion_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix."""
    import pinocchio as pin

    quat = pin.Quaternion(np.asarray(R, dtype=float))
    out = np.array([quat.w, quat.x, quat.y, quat.z])
    return -out if out[0] < 0 else out


def _fmt_matrix(name: str, A: np.ndarray, rows: list[str] | None = None,
                cols: list[str] | None = None) -> str:
    A = np.atleast_2d(A)
    if A.size == 0:
        return f"{name}: (empty)"
    lines = [f"{name} ({A.shape[0]} x {A.shape[1]}):"]
    width = max([len(r) for r in rows] if rows else [0])
    column = max([11] + [len(c) for c in cols or []])  # whole names (panda_joint1)
    if cols:
        lines.append(" " * (width + 2) + " ".join(f"{c:>{column}}" for c in cols))
    for i, row in enumerate(A):
        label = f"{rows[i]:<{width}}  " if rows else "  "
        lines.append(label + " ".join(f"{x + 0.0:>{column}.5g}" for x in row))  # no "-0"
    return "\n".join(lines)


def _fmt_vector(name: str, v: np.ndarray, labels: list[str] | None = None) -> str:
    if labels:
        return f"{name}: " + ", ".join(f"{k} = {x + 0.0:.6g}"
                                       for k, x in zip(labels, v, strict=True))
    return f"{name}: [" + ", ".join(f"{x + 0.0:.6g}" for x in v) + "]"


def render_text(analysis: Analysis) -> str:
    """A readable report of ``analysis`` (the default output of ``planner analyze``)."""
    a, s = analysis, analysis.system
    P, Q = s.passive, s.active
    six = ["vx", "vy", "vz", "wx", "wy", "wz"]
    wrench = ["fx", "fy", "fz", "mx", "my", "mz"]
    rns, att, comp = a.reaction_null_space, a.attitude_reaction_null_space, a.compensability
    out = [
        f"system {s.name}: m = {s.m} passive, n = {s.n} active; base {s.base_type}"
        + (f" ({', '.join(s.base_dofs)})" if s.base_dofs else "")
        + f"; operational frame '{s.frame}' ({', '.join(s.components)})",
        _fmt_vector("q", a.state.q, Q), _fmt_vector("p", a.state.p, P) if s.m else "p: (none)",
        "",
        "Equation of motion (1)",
        _fmt_matrix("H_p", a.H_p, P, P), _fmt_matrix("H_pq", a.H_pq, P, Q),
        _fmt_matrix("H_q", a.H_q, Q, Q),
        _fmt_vector("c_p", a.c_p), _fmt_vector("c_q", a.c_q), _fmt_vector("F_p", a.F_p),
        _fmt_matrix("J_p", a.J_p, six, P), _fmt_matrix("J_q", a.J_q, six, Q),
        _fmt_vector("end-effector position", a.position, ["x", "y", "z"]),
        "",
        "Paper's quantities",
        _fmt_matrix("generalized inertia tensor H^ (13)", a.H_hat, Q, Q),
        _fmt_matrix("generalized Jacobian J^ (14)", a.J_hat, six, Q),
        _fmt_matrix("R (24)", a.R, Q, P),
        _fmt_vector("coupling momentum L_m (20)", a.coupling_momentum, P),
        _fmt_vector("coupling force F_m (21), generalized", a.coupling_force, P),
        _fmt_vector(f"reaction on the base, wrench in '{s.base_body_frame}' frame",
                    a.reaction_wrench, wrench),
        _fmt_matrix("coupling map (37)", a.coupling_map, P, Q),
        f"reaction null space (30): dimension {rns.dimension}",
    ]
    if rns.dimension:
        out.append(_fmt_matrix("  basis", rns.basis, Q))
    if att is not None:
        out.append(f"attitude-only reaction null space: dimension {att.dimension}")
        if att.dimension:
            out.append(_fmt_matrix("  basis", att.basis, Q))
    out += [
        f"compensability (35): range condition {'holds' if comp.holds else 'fails'} "
        f"(residual {comp.residual:.3g}); index (36) = {comp.index:.6g}",
        f"dynamic-coupling index (38) = {a.coupling_index:.6g}",
        _fmt_vector("momentum [linear; angular about COM]", a.momentum, wrench),
    ]
    return "\n".join(out)
