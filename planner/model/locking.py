"""Locked joints (``model.locked_joints``) and mimic joints, removed from the URDF's model.

A locked joint is not a coordinate: Pinocchio's reduced model (``pin.buildReducedModel``) fixes
its child to its parent at the locked value, merges their bodies and keeps every frame, before
the partition into passive and active coordinates. A URDF mimic joint (``<mimic joint="M"
multiplier="a" offset="b"/>``) follows its master, ``q = a q_M + b``: it is locked with its
master (at that value) when the master is locked; planner does not couple coordinates, so a
mimic joint whose master moves is refused with an error that names ``model.locked_joints``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from planner.dynamics.joints import UNBOUNDED_REVOLUTE
from planner.errors import InputError, ModelError

LIMIT_SLACK = 1e-12  # a locked value this far outside its limits is still within them


@dataclass(frozen=True)
class Mimic:
    """A mimic joint's rule: ``q = multiplier * q_master + offset``."""

    master: str
    multiplier: float
    offset: float

    def value(self, master: float) -> float:
        return self.multiplier * master + self.offset


def read_mimics(path: Path) -> dict[str, Mimic]:
    """The URDF's mimic joints by name (multiplier 1 and offset 0 by default)."""
    out = {}
    for joint in ET.parse(path).getroot().findall("joint"):
        mimic = joint.find("mimic")
        if mimic is None:
            continue
        try:
            multiplier = float(mimic.get("multiplier", 1.0))
            offset = float(mimic.get("offset", 0.0))
        except ValueError:
            raise ModelError(f"URDF joint '{joint.get('name')}': its <mimic> multiplier or "
                             "offset is not a number") from None
        out[joint.get("name")] = Mimic(mimic.get("joint"), multiplier, offset)
    return out


def locked_values(urdf: pin.Model, requested: dict[str, float], mimics: dict[str, Mimic], *,
                  urdf_name: str, file: str) -> dict[str, float]:
    """Every joint to lock, with its value: the requested ones (checked against the URDF's
    joints and limits) and the mimic joints of locked masters (a mimic joint whose master moves,
    or one locked at another value than its master's rule gives: an error)."""
    movable = [urdf.names[j] for j in range(1, urdf.njoints)]
    for name, value in requested.items():
        field = f"model.locked_joints.{name}"
        if name not in movable:
            raise InputError(f"no movable joint '{name}' in {urdf_name} (movable joints: "
                             f"{', '.join(movable)})", file=file, field=field)
        lower, upper = joint_range(urdf, name)
        if not lower - LIMIT_SLACK <= value <= upper + LIMIT_SLACK:
            raise InputError(f"{value:g} is outside the joint's limits [{lower:g}, {upper:g}]",
                             file=file, field=field)
    values = dict(requested)
    for name in _mimic_order(mimics):
        if name not in movable:
            continue
        rule = mimics[name]
        if rule.master not in values:
            raise ModelError(f"URDF joint '{name}' mimics '{rule.master}', and planner does not "
                             f"couple coordinates: lock '{rule.master}' (model.locked_joints: "
                             f"{{{rule.master}: value}}), and '{name}' follows it", file=file,
                             field="model.locked_joints")
        follows = rule.value(values[rule.master])
        if name in requested and abs(requested[name] - follows) > LIMIT_SLACK:
            raise InputError(f"'{name}' mimics '{rule.master}': locked at {follows:g} by its "
                             f"rule, not {requested[name]:g}; leave it out",
                             file=file, field=f"model.locked_joints.{name}")
        lower, upper = joint_range(urdf, name)
        if not lower - LIMIT_SLACK <= follows <= upper + LIMIT_SLACK:
            raise InputError(f"'{name}' mimics '{rule.master}' and would be locked at "
                             f"{follows:g}, outside its limits [{lower:g}, {upper:g}]",
                             file=file, field=f"model.locked_joints.{rule.master}")
        values[name] = follows
    return values


def _mimic_order(mimics: dict[str, Mimic]) -> list[str]:
    """Mimic joints with their masters first (a mimic of a mimic follows it)."""
    order: list[str] = []

    def visit(name: str, seen: tuple[str, ...]) -> None:
        if name in order or name not in mimics:
            return
        if name in seen:
            raise ModelError(f"URDF mimic joints form a cycle through '{name}'")
        visit(mimics[name].master, (*seen, name))
        order.append(name)

    for name in mimics:
        visit(name, ())
    return order


def joint_range(urdf: pin.Model, name: str) -> tuple[float, float]:
    """A URDF joint's position limits (+-inf for a continuous joint)."""
    joint = urdf.joints[urdf.getJointId(name)]
    if joint.shortname() in UNBOUNDED_REVOLUTE:
        return -np.inf, np.inf
    return (float(urdf.lowerPositionLimit[joint.idx_q]),
            float(urdf.upperPositionLimit[joint.idx_q]))


def lock_joints(urdf: pin.Model, values: dict[str, float]) -> pin.Model:
    """The reduced model with ``values``' joints fixed at those values (frames all kept)."""
    if not values:
        return urdf
    reference = pin.neutral(urdf)
    ids = []
    for name, value in values.items():
        j = urdf.getJointId(name)
        joint = urdf.joints[j]
        if joint.shortname() in UNBOUNDED_REVOLUTE:  # (cos, sin) of the angle
            reference[joint.idx_q:joint.idx_q + 2] = np.cos(value), np.sin(value)
        else:
            reference[joint.idx_q] = value
        ids.append(j)
    reduced = pin.buildReducedModel(urdf, sorted(ids), reference)
    _repair_parent_frames(reduced, urdf)
    return reduced


def _repair_parent_frames(reduced: pin.Model, urdf: pin.Model) -> None:
    """Pinocchio's reduced model leaves the frame of a locked joint its own parent frame:
    give it the parent frame it had in the full model (by name, a body first where a link and
    a joint share the name), so the frame tree stays one."""
    for f in range(1, len(reduced.frames)):
        frame = reduced.frames[f]
        if frame.parentFrame < f:
            continue
        own = frame_index(urdf, frame.name, prefer=pin.FrameType.JOINT)
        parent = urdf.frames[urdf.frames[own].parentFrame]
        frame.parentFrame = frame_index(reduced, parent.name, prefer=parent.type, before=f)
        reduced.frames[f] = frame


def frame_index(model: pin.Model, name: str, prefer=pin.FrameType.BODY,
                before: int | None = None) -> int:
    """The index of the frame ``name``: of type ``prefer`` where several frames share the name
    (a URDF link and a joint may), else the first; only among the first ``before`` frames."""
    matches = [i for i, frame in enumerate(model.frames[:before]) if frame.name == name]
    if not matches:
        raise ModelError(f"no frame '{name}' in the model")
    return next((i for i in matches if model.frames[i].type == prefer), matches[0])
