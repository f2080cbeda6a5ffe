"""Building the partitioned system of a case from its URDF.

``build_system(case)`` loads the URDF, adds the virtual base joints above its root link
(prismatic x, y, z then revolute yaw, pitch, roll: R = Rz(yaw) Ry(pitch) Rx(roll), only the
dofs the case asks for), turns URDF ``continuous`` joints into one unbounded angle each, attaches
the payload, and records which coordinates are passive, their stiffness and damping, and the
operational frame. Every later layer just respects that split
(coordinate order: ``planner.model.system``).
"""

from __future__ import annotations

import hashlib
import io
import os
import xml.etree.ElementTree as ET
from contextlib import contextmanager, redirect_stderr
from pathlib import Path

import numpy as np
import pinocchio as pin

from planner.case import BASE_DOFS, COMPONENTS, Case, ModelSpec, is_file, load_case
from planner.dynamics.joints import UNBOUNDED_REVOLUTE, joint_kind, one_angle_joint
from planner.errors import InputError, ModelError
from planner.model.physical import check_bodies
from planner.model.system import PartitionedSystem

_VIRTUAL_JOINT = {
    "x": pin.JointModelPX, "y": pin.JointModelPY, "z": pin.JointModelPZ,
    "yaw": pin.JointModelRZ, "pitch": pin.JointModelRY, "roll": pin.JointModelRX,
}


@contextmanager
def _quiet_stderr():
    """Silence the C++ URDF parser's own messages; our error says what went wrong."""
    try:
        fd = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            with redirect_stderr(io.StringIO()):
                yield
    finally:
        os.dup2(fd, 2)
        os.close(fd)


def load_urdf(path: Path, *, file: str, field: str = "model.urdf") -> pin.Model:
    """Parse a URDF with Pinocchio (fixed root), with a clear error when it cannot."""
    if not is_file(path, file=file, field=field):
        raise InputError(f"URDF not found: {path}", file=file, field=field)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as error:
        raise InputError(f"URDF is not valid XML ({error})", file=file, field=field) from None
    if root.tag != "robot":
        raise InputError(f"URDF root element is <{root.tag}>, expected <robot>",
                         file=file, field=field)
    for joint in root.iter("joint"):
        if joint.get("type") in ("floating", "planar"):
            raise ModelError(
                f"URDF joint '{joint.get('name')}' has type {joint.get('type')}, which is not "
                "supported; declare a moving base with model.base instead", file=file, field=field)
        if joint.find("mimic") is not None:
            raise ModelError(f"URDF joint '{joint.get('name')}' is a mimic joint, which is not "
                             "supported", file=file, field=field)
    try:
        with _quiet_stderr():
            return pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as error:
        detail = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise InputError(f"Pinocchio cannot load the URDF: {detail}",
                         file=file, field=field) from None


def _joint_limits(urdf: pin.Model, j: int) -> tuple[float, float, float, float]:
    """(lower, upper, velocity, effort) of a URDF joint; an unbounded angle gets +-inf."""
    joint = urdf.joints[j]
    if joint.shortname() in UNBOUNDED_REVOLUTE:
        lower, upper = -np.inf, np.inf
    else:
        lower = float(urdf.lowerPositionLimit[joint.idx_q])
        upper = float(urdf.upperPositionLimit[joint.idx_q])
    return (lower, upper, float(urdf.velocityLimit[joint.idx_v]),
            float(urdf.effortLimit[joint.idx_v]))


def _add_joint(model: pin.Model, parent: int, joint_model, placement: pin.SE3, name: str,
               lower: float, upper: float, velocity: float, effort: float) -> int:
    return model.addJoint(parent, joint_model, placement, name, np.array([effort]),
                          np.array([velocity]), np.array([lower]), np.array([upper]))


def assemble_model(urdf: pin.Model, base_dofs: list[str], gravity) -> tuple[pin.Model, int]:
    """The full model: virtual base joints (in x, y, z, yaw, pitch, roll order) above the URDF.

    Returns the model and the id of the joint that carries the URDF root body.
    """
    model = pin.Model()
    model.name = urdf.name
    model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
    parent = 0
    for dof in (d for d in BASE_DOFS if d in base_dofs):
        joint = pin.JointModel(_VIRTUAL_JOINT[dof]())
        parent = _add_joint(model, parent, joint, pin.SE3.Identity(), f"base_{dof}",
                            -np.inf, np.inf, np.inf, 0.0)
        model.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
        model.addJointFrame(parent, -1)
    base_joint = parent
    model.appendBodyToJoint(base_joint, urdf.inertias[0], pin.SE3.Identity())

    joint_map = {0: base_joint}
    for j in range(1, urdf.njoints):
        jm = one_angle_joint(urdf.joints[j])
        joint_kind(jm, urdf.names[j])  # refuse unsupported types with a clear error
        lower, upper, velocity, effort = _joint_limits(urdf, j)
        new = _add_joint(model, joint_map[urdf.parents[j]], jm, urdf.jointPlacements[j],
                         urdf.names[j], lower, upper, velocity, effort)
        model.appendBodyToJoint(new, urdf.inertias[j], pin.SE3.Identity())
        joint_map[j] = new

    frame_map = {0: 0}
    for f, frame in enumerate(urdf.frames):
        if f == 0:
            continue
        copy = pin.Frame(frame.name, joint_map[frame.parentJoint], frame_map[frame.parentFrame],
                         frame.placement, frame.type)
        frame_map[f] = model.addFrame(copy, False)
    return model, base_joint


def attach_payload(model: pin.Model, frame_id: int, spec: ModelSpec) -> None:
    payload = spec.payload
    if payload.mass == 0.0 and payload.inertia is None:
        return
    frame = model.frames[frame_id]
    inertia_c = np.zeros((3, 3)) if payload.inertia is None else payload.inertia
    in_frame = pin.Inertia(payload.mass, np.asarray(payload.com, dtype=float), inertia_c)
    joint = frame.parentJoint
    model.inertias[joint] = model.inertias[joint] + frame.placement.act(in_frame)


def build_system(case: Case | ModelSpec | str | Path) -> PartitionedSystem:
    """Build the partitioned system of a case (or a case file, or a bare ``model:`` section)."""
    if isinstance(case, (str, Path)):
        case = load_case(case)
    if isinstance(case, ModelSpec):
        case = Case(model=case, name=None)
    spec, label = case.model, case.label
    urdf_path = case.urdf_path
    urdf = load_urdf(urdf_path, file=label)
    check_bodies(urdf, urdf_path, file=label)
    movable = [urdf.names[j] for j in range(1, urdf.njoints)]
    passive_specs = _passive_joints(spec, movable, urdf_path.name, label)

    base_dofs = spec.base.ordered_dofs
    clash = [n for n in movable if n in {f"base_{d}" for d in BASE_DOFS}]
    if clash and base_dofs:
        raise InputError(f"URDF joint '{clash[0]}' clashes with the planner's virtual base "
                         "coordinate of the same name; rename it", file=label, field="model.urdf")
    model, base_joint = assemble_model(urdf, base_dofs, spec.gravity)
    frame_name, components = _operational_frame(urdf, spec, urdf_path.name, label)
    frame_id = model.getFrameId(frame_name)
    attach_payload(model, frame_id, spec)
    partition = _partition(model, base_joint, spec, passive_specs)
    if not partition["active"]:
        raise InputError("every movable joint is passive: nothing is actuated",
                         file=label, field="model.passive_joints")
    return PartitionedSystem(
        name=case.name or urdf.name, model=model, **partition, frame=frame_name,
        frame_id=frame_id, components=components, base_type=spec.base.type,
        base_dofs=base_dofs, base_joint_id=base_joint,
        root_link=next(f.name for f in urdf.frames
                       if f.type == pin.FrameType.BODY and f.parentJoint == 0),
        secondary=list(spec.secondary_joints), urdf_path=urdf_path,
        urdf_sha256=hashlib.sha256(urdf_path.read_bytes()).hexdigest())


def _passive_joints(spec: ModelSpec, movable: list[str], urdf_name: str, label: str) -> dict:
    """The case's passive joints by name, checked against the URDF (and the secondary ones)."""
    passive_specs = {pj.name: pj for pj in spec.passive_joints}
    for i, pj in enumerate(spec.passive_joints):
        if pj.name not in movable:
            raise InputError(f"no movable joint '{pj.name}' in {urdf_name} "
                             f"(movable joints: {', '.join(movable)})",
                             file=label, field=f"model.passive_joints.{i}.name")
    if len(passive_specs) != len(spec.passive_joints):
        raise InputError("lists a joint twice", file=label, field="model.passive_joints")
    for i, name in enumerate(spec.secondary_joints):
        if name not in movable:
            raise InputError(f"no movable joint '{name}' in {urdf_name} "
                             f"(movable joints: {', '.join(movable)})",
                             file=label, field=f"model.secondary_joints.{i}")
        if name in passive_specs:
            raise InputError(f"joint '{name}' is both passive and secondary",
                             file=label, field=f"model.secondary_joints.{i}")
    return passive_specs


def _operational_frame(urdf: pin.Model, spec: ModelSpec, urdf_name: str,
                       label: str) -> tuple[str, list[str]]:
    """The operational frame's name (default: the last frame of the only leaf) and components."""
    if spec.end_effector is None:
        leaves = [j for j in range(1, urdf.njoints) if j not in set(urdf.parents)]
        if len(leaves) != 1:
            raise InputError("the URDF has several branches; name the operational frame",
                             file=label, field="model.end_effector")
        last_frames = [f for f in urdf.frames if f.parentJoint == leaves[0]]
        return last_frames[-1].name, list(COMPONENTS)
    frame_name = spec.end_effector.frame
    if frame_name not in [f.name for f in urdf.frames]:
        links = [f.name for f in urdf.frames if f.type == pin.FrameType.BODY]
        raise InputError(f"no link or frame '{frame_name}' in {urdf_name} "
                         f"(links: {', '.join(links)})",
                         file=label, field="model.end_effector.frame")
    return frame_name, spec.end_effector.components


def _partition(model: pin.Model, base_joint: int, spec: ModelSpec, passive_specs: dict) -> dict:
    """Passive and active coordinates in the contract's order, their indices, K and D."""
    base_dofs = spec.base.ordered_dofs
    passive, active, p_idx, q_idx = [], [], [], []
    stiff, damp = [], []
    for dof in base_dofs:
        passive.append(f"base_{dof}")
        p_idx.append(model.joints[model.getJointId(f"base_{dof}")].idx_v)
    for j in range(base_joint + 1, model.njoints):  # the URDF's joints, in model order
        name = model.names[j]
        v = model.joints[j].idx_v
        if name in passive_specs or name in spec.secondary_joints:
            passive.append(name)
            p_idx.append(v)
            stiff.append(passive_specs[name].stiffness if name in passive_specs else 0.0)
            damp.append(passive_specs[name].damping if name in passive_specs else 0.0)
        else:
            active.append(name)
            q_idx.append(v)
    nb, m = len(base_dofs), len(passive)
    K, D = np.zeros((m, m)), np.zeros((m, m))
    if spec.base.type == "flexible":
        K[:nb, :nb], D[:nb, :nb] = spec.base.stiffness, spec.base.damping
    K[nb:, nb:], D[nb:, nb:] = np.diag(stiff), np.diag(damp)
    return {"passive": passive, "active": active,
            "passive_index": np.array(p_idx, dtype=int),
            "active_index": np.array(q_idx, dtype=int), "stiffness": K, "damping": D}


def coordinate_names(case: Case) -> tuple[list[str], list[str]]:
    """The case's active and passive coordinate names, in coordinate order (what a
    ``--set task.goal.joint1=...`` override indexes by name: ``load_case(..., coordinates=)``)."""
    system = build_system(case)
    return list(system.active), list(system.passive)
