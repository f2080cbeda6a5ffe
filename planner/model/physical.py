"""Physical models only: rigid bodies that can exist, and a mass matrix that can be inverted.

Each body as Pinocchio merges it (links fixed to a joint's link folded into one body) must be
a rigid body (``planner.case.rigid_body_fault``); a fault is reported for the URDF link whose
own ``<inertial>`` is at fault, else for the body's link. The joint-space mass matrix at the
state a plan starts from or an analysis evaluates must be positive definite and
well-conditioned (``CONDITION_LIMIT``), else the error names the joint along which it is
nearly singular.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from planner.case import rigid_body_fault
from planner.errors import ModelError
from planner.model.system import PartitionedSystem

CONDITION_LIMIT = 1e12  # of the mass matrix, largest over smallest eigenvalue


def check_bodies(urdf: pin.Model, path: Path, *, file: str, field: str = "model.urdf") -> None:
    """Refuse a URDF whose bodies (as Pinocchio merges them) are not rigid bodies, or whose
    ``<inertial>`` elements the URDF parser cannot read (it drops them, silently)."""
    inertials = link_inertials(path, file=file, field=field)
    for j in range(urdf.njoints):
        inertia = urdf.inertias[j]
        fault = rigid_body_fault(float(inertia.mass), np.asarray(inertia.inertia))
        if fault is None:
            continue
        links = body_links(urdf, j)
        own = [(link, rigid_body_fault(*inertials[link])) for link in links if link in inertials]
        if any(why for _, why in own):
            raise ModelError("; ".join(f"link '{link}': {why}" for link, why in own if why),
                             file=file, field=field)
        # each link a rigid body, their merge not: only the merge's own rounding could do it
        merged = f" (with the links fixed to it: {', '.join(links[1:])})" if links[1:] else ""
        raise ModelError(f"link '{links[0]}'{merged}: {fault}", file=file, field=field)


def body_links(urdf: pin.Model, joint: int) -> list[str]:
    """The URDF links of the body a joint carries: its own link first, then those fixed to it."""
    links = [f for f in urdf.frames if f.type == pin.FrameType.BODY and f.parentJoint == joint]
    own = [f.name for f in links if f.parentFrame == 0 or
           urdf.frames[f.parentFrame].type != pin.FrameType.FIXED_JOINT]
    return own[:1] + [f.name for f in links if f.name not in own[:1]]


INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def link_inertials(path: Path, *, file: str, field: str) -> dict[str, tuple[float, np.ndarray]]:
    """Each link's own ``<inertial>``: (mass, inertia about its COM in its inertial frame)."""
    out = {}
    for link in ET.parse(path).getroot().iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name")
        mass = _number(inertial.find("mass"), "value", name, file=file, field=field)
        element = inertial.find("inertia")
        xx, xy, xz, yy, yz, zz = (_number(element, key, name, file=file, field=field)
                                  for key in INERTIA_KEYS)
        out[name] = mass, np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    return out


def _number(element: ET.Element | None, key: str, link: str, *, file: str, field: str) -> float:
    """A numeric attribute of an ``<inertial>``'s ``<mass>`` or ``<inertia>``: required and
    finite, as the URDF parser reads it (which otherwise skips the element silently)."""
    tag = "mass" if key == "value" else "inertia"
    text = None if element is None else element.get(key)
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = float("nan")
    if np.isfinite(value):
        return value
    problem = f"has no <{tag}> element" if element is None else \
        f"<{tag}> has no {key} attribute" if text is None else \
        f"<{tag}> {key}={text!r} is not a finite number"
    raise ModelError(f"link '{link}': <inertial> {problem}", file=file, field=field)


def check_mass_matrix(system: PartitionedSystem, p, q, *, file: str, field: str,
                      where: str) -> None:
    """Refuse a state whose joint-space mass matrix is not positive definite with a condition
    number below ``CONDITION_LIMIT``, naming the joint with the largest component of the
    eigenvector of the smallest eigenvalue (``where``: the state, for the message); at the
    Euler singularity of the base coordinates, says so."""
    if system.attitude_singularity(p) is not None:
        pitch = float(np.asarray(p, dtype=float)[system.passive_position("base_pitch")])
        raise ModelError(f"base_pitch = {pitch:g} at {where} is at the Euler singularity "
                         "(|cos pitch| < 1e-3: yaw and roll align, H_p is singular and the "
                         "paper's quantities undefined)", file=file, field=field)
    names = np.empty(system.model.nv, dtype=object)
    names[system.passive_index], names[system.active_index] = system.passive, system.active
    M = pin.crba(system.model, system.model.createData(), system.full_configuration(p, q))
    M = np.triu(M) + np.triu(M, 1).T
    if not np.all(np.isfinite(M)):
        row = int(np.flatnonzero(~np.all(np.isfinite(M), axis=1))[0])
        raise ModelError(f"joint '{names[row]}': the mass matrix at {where} is not finite",
                         file=file, field=field)
    eigenvalues, vectors = np.linalg.eigh(M)
    joint = names[int(np.argmax(np.abs(vectors[:, 0])))]
    smallest, largest = float(eigenvalues[0]), float(eigenvalues[-1])
    if smallest <= 0.0:
        problem = f"not positive definite (smallest eigenvalue {smallest:.3g})"
    elif largest >= CONDITION_LIMIT * smallest:
        problem = (f"ill-conditioned (condition number {largest / smallest:.3g}, limit "
                   f"{CONDITION_LIMIT:.0e})")
    else:
        return
    raise ModelError(f"joint '{joint}': the mass matrix at {where} is {problem}; the "
                     "eigenvector of its smallest eigenvalue is mostly this joint",
                     file=file, field=field)
