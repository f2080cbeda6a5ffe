"""Shared test helpers: the reference systems of problems/ and random states."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.case import case_from_dict, load_case
from planner.model.urdf import build_system

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
MODELS = ROOT / "models"
DATA = Path(__file__).resolve().parent / "data"

# one case per model family (the model: sections the tests exercise)
REFERENCE_CASES = {
    "planar_3r": PROBLEMS / "free_floating/planar_3r.yaml",
    "spatial_7dof": PROBLEMS / "free_floating/spatial_7dof.yaml",
    "flexible_2r": PROBLEMS / "flexible_base/flexible_2r.yaml",
    "long_reach_6r": PROBLEMS / "flexible_base/long_reach_6r.yaml",
    "flexible_arm_2link": PROBLEMS / "flexible_arm/flexible_arm_2link.yaml",
    "free_joint_3r": PROBLEMS / "free_joint/free_joint_3r.yaml",
    "macro_mini": PROBLEMS / "macro_mini/macro_mini.yaml",
}

_SYSTEMS: dict = {}


def reference_system(name: str):
    """The system of a reference case, built once per test session."""
    if name not in _SYSTEMS:
        _SYSTEMS[name] = build_system(load_case(REFERENCE_CASES[name]))
    return _SYSTEMS[name]


def system_from_model(model: dict, name: str = "inline"):
    """A system from a ``model:`` section given as a dict (paths relative to problems/x/)."""
    source = PROBLEMS / "free_floating" / f"{name}.yaml"
    return build_system(case_from_dict({"name": name, "model": model}, source=source))


def payload_system():
    """The spatial free-floater with a 2 kg off-centre payload in the hand."""
    if "payload" not in _SYSTEMS:
        _SYSTEMS["payload"] = system_from_model({
            "urdf": "../../models/spatial_7dof_satellite.urdf",
            "base": {"type": "free", "dofs": "spatial"},
            "end_effector": "tip",
            "payload": {"mass": 2.0, "com": [0.02, -0.01, 0.08],
                        "inertia": [0.004, 0.005, 0.003]},
            "gravity": [0.0, 0.0, -9.81],
        }, name="payload")
    return _SYSTEMS["payload"]


ALL_SYSTEMS = [*REFERENCE_CASES, "payload"]


def get_system(name: str):
    return payload_system() if name == "payload" else reference_system(name)


def random_state(system, rng, scale: float = 1.0):
    """(p, q, pd, qd) with configurations inside the joint limits (bounded ones)."""
    limits = system.active_limits()
    lo = np.where(np.isfinite(limits["lower"]), limits["lower"], -np.pi)
    hi = np.where(np.isfinite(limits["upper"]), limits["upper"], np.pi)
    q = rng.uniform(lo, hi)
    p = scale * 0.3 * rng.uniform(-1, 1, system.m)
    return p, q, scale * rng.normal(size=system.m), scale * rng.normal(size=system.n)


# -- numeric reference simulation (Pinocchio only, independent of the CasADi layer) --------------


def wrench_to_fext(system, data, x, wrench_lwa):
    """A wrench [f; n] at the operational frame's origin, world-aligned axes, as pin.aba's fext."""
    import pinocchio as pin

    model = system.model
    pin.framesForwardKinematics(model, data, x)
    origin = data.oMf[system.frame_id].translation
    at_world_origin = pin.SE3(np.eye(3), origin).act(pin.Force(np.asarray(wrench_lwa, float)))
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    joint = model.frames[system.frame_id].parentJoint
    fext[joint] = data.oMi[joint].actInv(at_world_origin)
    return fext


def computed_torque_step(system, data, x, v, qdd):
    """Accelerations of full forward dynamics (pin.aba) under the inverse-dynamics torques that
    realize the active accelerations ``qdd``; passive coordinates feel only F_p."""
    import pinocchio as pin

    model = system.model
    P, Q = system.passive_index, system.active_index
    F_p = system.passive_forces(x[P], v[P])
    M = pin.crba(model, data, x)
    M = np.triu(M) + np.triu(M, 1).T
    c = pin.rnea(model, data, x, v, np.zeros(model.nv))
    a = np.zeros(model.nv)
    a[Q] = qdd
    if len(P):
        a[P] = np.linalg.solve(M[np.ix_(P, P)], F_p - c[P] - M[np.ix_(P, Q)] @ qdd)
    tau = pin.rnea(model, data, x, v, a)
    tau[P] = F_p
    return pin.aba(model, data, x, v, tau)


def rk4(f, x, v, t0, T, steps):
    """Integrate x'' = f(t, x, v) with classical RK4; returns (x, v) at t0 + T."""
    h = T / steps
    t = t0
    for _ in range(steps):
        k1v, k1a = v, f(t, x, v)
        k2v, k2a = v + 0.5 * h * k1a, f(t + 0.5 * h, x + 0.5 * h * k1v, v + 0.5 * h * k1a)
        k3v, k3a = v + 0.5 * h * k2a, f(t + 0.5 * h, x + 0.5 * h * k2v, v + 0.5 * h * k2a)
        k4v, k4a = v + h * k3a, f(t + h, x + h * k3v, v + h * k3a)
        x = x + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        v = v + h / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
        t += h
    return x, v


def kinetic_mass_matrix(system, x):
    """M(x) from Pinocchio's kinetic energy alone (forward kinematics and body inertias: no
    crba, no CasADi): T is quadratic in v, so M_ij = (T(e_i + e_j) - T(e_i - e_j)) / 2, a
    central difference exact for any step up to rounding (~1e-16 |M|)."""
    import pinocchio as pin

    model, data = system.model, system.model.createData()
    E = np.eye(model.nv)

    def T(v):
        return pin.computeKineticEnergy(model, data, x, v)

    return np.array([[(T(E[i] + E[j]) - T(E[i] - E[j])) / 2 for j in range(model.nv)]
                     for i in range(model.nv)])


def passive_momentum(system, x, v):
    """The momentum conjugate to the passive coordinates, dT/dp' (= H_p p' + H_pq q'), by the
    same exact central differences of Pinocchio's kinetic energy."""
    import pinocchio as pin

    model, data = system.model, system.model.createData()
    out = np.zeros(system.m)
    for i, k in enumerate(system.passive_index):
        e = np.zeros(model.nv)
        e[k] = 1.0
        out[i] = (pin.computeKineticEnergy(model, data, x, v + e)
                  - pin.computeKineticEnergy(model, data, x, v - e)) / 2
    return out


def minor_volume(A) -> float:
    """The product of the singular values of A over its smaller dimension k, by Cauchy-Binet:
    sqrt of the sum of the squared k x k minors (no SVD, no inverse)."""
    from itertools import combinations

    A = np.atleast_2d(np.asarray(A, dtype=float))
    if A.shape[0] > A.shape[1]:
        A = A.T
    k = A.shape[0]
    return float(np.sqrt(sum(np.linalg.det(A[:, list(cols)]) ** 2
                             for cols in combinations(range(A.shape[1]), k))))
