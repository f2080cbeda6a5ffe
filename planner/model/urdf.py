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
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from planner.case import BASE_DOFS, COMPONENTS, BaseBody, Case, ModelSpec, load_case
from planner.dynamics.joints import UNBOUNDED_REVOLUTE, joint_kind, one_angle_joint
from planner.errors import InputError, ModelError
from planner.model.locking import frame_index, lock_joints, locked_values, read_mimics
from planner.model.physical import check_bodies
from planner.model.robots import RobotSource, resolve_robot
from planner.model.system import PartitionedSystem
from planner.model.urdf_file import load_urdf

_VIRTUAL_JOINT = {
    "x": pin.JointModelPX, "y": pin.JointModelPY, "z": pin.JointModelPZ,
    "yaw": pin.JointModelRZ, "pitch": pin.JointModelRY, "roll": pin.JointModelRX,
}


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


BASE_BODY_FRAME = "base_body"  # the frame of model.base.body (the reaction's frame then)


@dataclass(frozen=True)
class BaseBodyMount:
    """A base body (its inertia in its own frame) and the URDF root link's pose in it."""

    inertia: pin.Inertia
    mount: pin.SE3

    @classmethod
    def of(cls, body: BaseBody) -> BaseBodyMount:
        mount = pin.SE3(pin.rpy.rpyToMatrix(*np.asarray(body.mount.rpy, dtype=float)),
                        np.asarray(body.mount.xyz, dtype=float))
        return cls(pin.Inertia(body.mass, np.asarray(body.com, dtype=float), body.inertia),
                   mount)


def assemble_model(urdf: pin.Model, base_dofs: list[str], gravity,
                   body: BaseBodyMount | None = None) -> tuple[pin.Model, int]:
    """The full model: virtual base joints (in x, y, z, yaw, pitch, roll order) above the URDF,
    moving the URDF root link, or a base body (frame ``base_body``) with the root link fixed to
    it at its mount.

    Returns the model and the id of the joint that carries the base (root) body.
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
    mount = pin.SE3.Identity() if body is None else body.mount
    frame_map = {0: 0}
    if body is not None:
        model.appendBodyToJoint(base_joint, body.inertia, pin.SE3.Identity())
        frame_map[0] = model.addFrame(pin.Frame(BASE_BODY_FRAME, base_joint, len(model.frames) - 1,
                                                pin.SE3.Identity(), pin.FrameType.BODY), False)
    model.appendBodyToJoint(base_joint, mount.act(urdf.inertias[0]), pin.SE3.Identity())

    joint_map = {0: base_joint}
    for j in range(1, urdf.njoints):
        jm = one_angle_joint(urdf.joints[j])
        joint_kind(jm, urdf.names[j])  # refuse unsupported types with a clear error
        lower, upper, velocity, effort = _joint_limits(urdf, j)
        placement = mount * urdf.jointPlacements[j] if urdf.parents[j] == 0 \
            else urdf.jointPlacements[j]
        new = _add_joint(model, joint_map[urdf.parents[j]], jm, placement,
                         urdf.names[j], lower, upper, velocity, effort)
        model.appendBodyToJoint(new, urdf.inertias[j], pin.SE3.Identity())
        joint_map[j] = new

    for f, frame in enumerate(urdf.frames):
        if f == 0:
            continue
        placement = mount * frame.placement if frame.parentJoint == 0 else frame.placement
        copy = pin.Frame(frame.name, joint_map[frame.parentJoint], frame_map[frame.parentFrame],
                         placement, frame.type)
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
    urdf_path, robot = urdf_source(case)
    full, urdf, locked = _locked_urdf(case, urdf_path, "model.robot" if robot else "model.urdf")
    movable = [urdf.names[j] for j in range(1, urdf.njoints)]
    passive_specs = _passive_joints(spec, movable, urdf_path.name, label, locked)

    base_dofs = spec.base.ordered_dofs
    clash = [n for n in movable if n in {f"base_{d}" for d in BASE_DOFS}]
    if clash and base_dofs:
        raise InputError(f"URDF joint '{clash[0]}' clashes with the planner's virtual base "
                         "coordinate of the same name; rename it", file=label, field="model.urdf")
    body = spec.base.body
    if body is not None and BASE_BODY_FRAME in {f.name for f in urdf.frames}:
        raise InputError(f"the URDF has a link or frame named '{BASE_BODY_FRAME}', the name of "
                         "the base body's frame; rename it", file=label, field="model.base.body")
    model, base_joint = assemble_model(urdf, base_dofs, spec.gravity,
                                       None if body is None else BaseBodyMount.of(body))
    frame_name, components = _operational_frame(urdf, full, spec, urdf_path.name, label)
    frame_id = frame_index(model, frame_name)  # the link where a link and a joint share it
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
        base_frame=BASE_BODY_FRAME if body is not None else None,
        secondary=list(spec.secondary_joints), urdf_path=urdf_path,
        urdf_sha256=hashlib.sha256(urdf_path.read_bytes()).hexdigest(),
        robot=robot.name if robot else None, robot_version=robot.version if robot else None,
        package_dirs=tuple(case.package_dirs) + ((robot.package_dir,) if robot else ()),
        locked=locked)


def _locked_urdf(case: Case, path: Path, field: str) -> tuple[pin.Model, pin.Model,
                                                               dict[str, float]]:
    """The URDF's model as loaded, the same with the locked joints (and the mimic joints of
    locked masters) removed, and the locked values."""
    full = load_urdf(path, file=case.label, field=field)
    check_bodies(full, path, file=case.label, field=field)
    try:
        mimics = read_mimics(path)
    except ModelError as error:
        raise error.at(file=case.label, field=field) from None
    try:
        locked = locked_values(full, case.model.locked_joints, mimics, urdf_name=path.name,
                               file=case.label)
    except ModelError as error:  # e.g. a cycle of mimic joints
        raise error.at(file=case.label, field="model.locked_joints") from None
    reduced = lock_joints(full, locked)
    if reduced.njoints == 1:
        raise InputError("every movable joint is locked: nothing moves", file=case.label,
                         field="model.locked_joints")
    return full, reduced, locked


def urdf_source(case: Case) -> tuple[Path, RobotSource | None]:
    """The case's URDF file, and where it came from for a robot by name (``model.robot``)."""
    if case.model.robot is not None:
        robot = resolve_robot(case.model.robot, file=case.label)
        return robot.urdf, robot
    return case.urdf_path, None


def _passive_joints(spec: ModelSpec, movable: list[str], urdf_name: str, label: str,
                    locked: dict[str, float]) -> dict:
    """The case's passive joints by name, checked against the URDF (and the secondary ones)."""
    passive_specs = {pj.name: pj for pj in spec.passive_joints}
    named = [(f"model.passive_joints.{i}.name", pj.name)
             for i, pj in enumerate(spec.passive_joints)]
    for field, name in [*named, *((f"model.secondary_joints.{i}", name)
                                  for i, name in enumerate(spec.secondary_joints))]:
        if name in locked:
            raise InputError(f"joint '{name}' is locked (model.locked_joints): not a "
                             "coordinate", file=label, field=field)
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


def _operational_frame(urdf: pin.Model, full: pin.Model, spec: ModelSpec, urdf_name: str,
                       label: str) -> tuple[str, list[str]]:
    """The operational frame's name (default: the last frame of the only leaf joint left once
    the locked joints are removed) and its components."""
    if spec.end_effector is None:
        leaves = [j for j in range(1, urdf.njoints) if j not in set(urdf.parents)]
        if len(leaves) != 1:
            unlocked = " once the locked joints are removed" if urdf.njoints < full.njoints \
                else ""
            raise InputError(f"the URDF has several branches{unlocked} (leaf joints "
                             f"{', '.join(urdf.names[j] for j in leaves)}); name the "
                             "operational frame", file=label, field="model.end_effector")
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
