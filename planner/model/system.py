"""The partitioned system: a Pinocchio model whose coordinates split into passive p and active q.

Coordinate order (a contract): passive = base_x, base_y, base_z, base_yaw, base_pitch,
base_roll (those present), then passive and secondary URDF joints in Pinocchio model order;
active = all other movable URDF joints, in Pinocchio model order.

The ZYX Euler base coordinates are singular at pitch = +-90 deg, where yaw and roll rates align.
This module is a leaf: it knows the partition and nothing built on it (the symbolic equations,
the formulation, the NLP's per-point functions are cached by their own layers, ``X.of(system)``).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Self

import numpy as np
import pinocchio as pin

SINGULAR_COS = 1e-3  # |cos pitch| below this: the ZYX Euler base coordinates are singular
PITCH_BOUND = np.radians(80.0)  # plans keep |pitch| below this where the singularity exists


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def geodesic_angle(R0: np.ndarray, R1: np.ndarray) -> float:
    """The rotation angle between two attitudes, in [0, pi]."""
    return float(np.arccos(np.clip(0.5 * (np.trace(R0.T @ R1) - 1.0), -1.0, 1.0)))


@dataclass(frozen=True, eq=False)
class PartitionedSystem:
    """A Pinocchio model with its coordinates split into passive p and active q (eq. (1)).

    ``model`` is the full model (virtual base joints first, then the URDF's joints); all joints
    have one coordinate, so configuration and velocity indices coincide. Equality is identity.
    """

    name: str
    model: pin.Model
    passive: list[str]
    active: list[str]
    passive_index: np.ndarray  # into the model's q / v
    active_index: np.ndarray
    stiffness: np.ndarray  # K, m x m (passive coordinates)
    damping: np.ndarray  # D, m x m
    frame: str  # operational frame
    frame_id: int
    components: list[str]  # of [x, y, z, roll, pitch, yaw]
    base_type: str  # free | flexible | fixed
    base_dofs: list[str]  # in coordinate order
    base_joint_id: int  # the joint carrying the URDF root body (0: welded to the world)
    root_link: str  # the URDF's root link
    secondary: list[str] = field(default_factory=list)  # macro-mini: actuated, analysed as p
    urdf_path: Path | None = None
    urdf_sha256: str | None = None
    robot: str | None = None  # an example-robot-data robot by name (``model.robot``)
    robot_version: str | None = None  # that package's version
    package_dirs: tuple[Path, ...] = ()  # where package:// URIs resolve first (robots.py)
    locked: dict[str, float] = field(default_factory=dict)  # joints removed at these values
    base_frame: str | None = None  # the base body's frame (model.base.body); None: root_link

    @property
    def base_body_frame(self) -> str:
        """The frame of the base body, in which the reaction on the base is given: the base
        body's (``model.base.body``), else the URDF root link's."""
        return self.base_frame or self.root_link
    # the layers' per-system objects (``PerSystem.of``), each under its own class: held by the
    # system, so they go when it goes (a weak-keyed cache whose values hold their key never
    # let go: 2000 fuzzed cases grew a process to 284 MB)
    caches: dict = field(default_factory=dict, repr=False, compare=False)

    def content_key(self) -> str:
        """A digest of what the dynamics and the task read from the system (joints, their
        placements and bodies, gravity, the partition, K and D, the operational frame, the
        base): equal for two systems built from the same model section, whatever their
        identity (``PlanningProblem.structure``: a plan of the same task on another build)."""
        key = self.caches.get("content_key")
        if key is None:
            model, digest = self.model, hashlib.sha256()
            for j in range(model.njoints):
                inertia = model.inertias[j]
                digest.update(f"{model.names[j]}:{model.joints[j].shortname()};".encode())
                for array in (model.jointPlacements[j].homogeneous, [inertia.mass],
                              inertia.lever, inertia.inertia):
                    digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
            frame = model.frames[self.frame_id]
            digest.update(f"{self.passive}{self.active}{self.components}{self.base_type}"
                          f"{self.base_dofs}{self.secondary}{frame.parentJoint}".encode())
            for array in (model.gravity.linear, self.stiffness, self.damping,
                          frame.placement.homogeneous):
                digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
            key = self.caches["content_key"] = digest.hexdigest()
        return key

    @property
    def m(self) -> int:
        """Number of passive coordinates."""
        return len(self.passive)

    @property
    def n(self) -> int:
        """Number of active coordinates."""
        return len(self.active)

    @property
    def has_free_base(self) -> bool:
        return self.base_type == "free" and bool(self.base_dofs)

    @property
    def attitude_null_space_defined(self) -> bool:
        """Whether the attitude-only reaction null space applies: a free base with rotation
        dofs, and no passive coordinates but the base's (zero momentum of the base
        coordinates is what eliminates its translation)."""
        return self.has_free_base and bool(self.base_rotation_dofs) and \
            self.m == len(self.base_dofs)

    @property
    def base_rotation_dofs(self) -> list[str]:
        return [d for d in self.base_dofs if d in ("yaw", "pitch", "roll")]

    @property
    def base_translation_dofs(self) -> list[str]:
        return [d for d in self.base_dofs if d in ("x", "y", "z")]

    @property
    def base_rotation_rows(self) -> list[int]:
        """Passive indices of the base rotation coordinates (yaw, pitch, roll order)."""
        return [self.passive_position(f"base_{d}") for d in self.base_rotation_dofs]

    @property
    def gravity(self) -> np.ndarray:
        return np.asarray(self.model.gravity.linear, dtype=float)

    @property
    def gravity_acts(self) -> bool:
        return bool(np.any(self.gravity != 0.0))

    @property
    def has_potential(self) -> bool:
        """Whether the passive coordinates have a potential (springs or gravity)."""
        return bool(np.any(self.stiffness)) or self.gravity_acts

    @property
    def euler_singular_dofs(self) -> bool:
        """Whether the base has yaw, pitch and roll: singular at pitch = +-90 deg."""
        return set(self.base_rotation_dofs) == {"yaw", "pitch", "roll"}

    def attitude_singularity(self, p) -> float | None:
        """|cos pitch| of a passive state where it is below ``SINGULAR_COS`` (yaw and roll rates
        align: H_p is singular and the attitude quantities undefined), else None."""
        if not self.euler_singular_dofs:
            return None
        value = abs(float(np.cos(np.asarray(p, dtype=float)[self.passive_position("base_pitch")])))
        return value if value < SINGULAR_COS else None

    def base_rotation(self, p) -> np.ndarray:
        """R = Rz(yaw) Ry(pitch) Rx(roll) of the base coordinates (absent dofs at zero)."""
        angles = {d: 0.0 for d in ("yaw", "pitch", "roll")}
        p = np.asarray(p, dtype=float)
        for dof in self.base_rotation_dofs:
            angles[dof] = float(p[self.passive_position(f"base_{dof}")])
        return _rz(angles["yaw"]) @ _ry(angles["pitch"]) @ _rx(angles["roll"])

    def conserved_momentum(self) -> list[tuple[int, int]]:
        """Components of the momentum h = [linear; angular about the COM] (world axes) that a free
        base conserves, each paired with the base coordinate whose row it stands for:
        ``(passive index, component of h)``. The linear momentum along a free translation axis
        with no gravity component; the angular momentum about z with x, y and yaw free and no
        other rotation (the planar base: the locks of z, roll and pitch exert a force along z and
        moments about x, y only), or all of it with all six dofs free (uniform gravity has no
        moment about the COM). Other components are not claimed, even where conserved (those
        coordinates keep their velocity defects); none for a flexible or fixed base. Internal
        forces (passive joints, their springs) leave h unchanged."""
        if not self.has_free_base:
            return []
        gravity = self.gravity
        index = {dof: i for i, dof in enumerate(self.base_dofs)}  # base coordinates come first
        pairs = [(index[a], axis) for axis, a in enumerate(("x", "y", "z"))
                 if a in index and gravity[axis] == 0.0]
        rotations, translations = set(self.base_rotation_dofs), set(self.base_translation_dofs)
        if rotations == {"yaw"} and {"x", "y"} <= translations:
            pairs.append((index["yaw"], 5))
        elif len(rotations) == 3 and len(translations) == 3:
            pairs += [(index["roll"], 3), (index["pitch"], 4), (index["yaw"], 5)]
        return sorted(pairs)

    def passive_position(self, name: str) -> int:
        """Index of a passive coordinate by name ('base_yaw', a joint name)."""
        return self.passive.index(name)

    @property
    def component_rows(self) -> np.ndarray:
        """Rows of the 6-row Jacobians ([lin; ang]) that the selected components keep."""
        rows = {"x": 0, "y": 1, "z": 2, "roll": 3, "pitch": 4, "yaw": 5}
        return np.array([rows[c] for c in self.components], dtype=int)

    def full_configuration(self, p, q) -> np.ndarray:
        """The model's q vector from passive and active parts."""
        x = np.zeros(self.model.nv)
        x[self.passive_index] = np.asarray(p, dtype=float).reshape(-1)
        x[self.active_index] = np.asarray(q, dtype=float).reshape(-1)
        return x

    def split(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Passive and active parts of a model-ordered vector."""
        x = np.asarray(x, dtype=float).reshape(-1)
        return x[self.passive_index], x[self.active_index]

    def active_limits(self) -> dict[str, np.ndarray]:
        """URDF position, velocity and effort limits of the active joints (inf where absent)."""
        idx = self.active_index
        return {
            "lower": np.asarray(self.model.lowerPositionLimit)[idx],
            "upper": np.asarray(self.model.upperPositionLimit)[idx],
            "velocity": np.asarray(self.model.velocityLimit)[idx],
            "effort": np.asarray(self.model.effortLimit)[idx],
        }

    def passive_forces(self, p, pd) -> np.ndarray:
        """F_p = -D p' - K dp (19)/(28); dp is the deflection from the zero position."""
        return -self.damping @ np.asarray(pd, float) - self.stiffness @ np.asarray(p, float)

    def units(self) -> dict[str, str]:
        """Position unit of every coordinate: m for prismatic joints and base translations."""
        out = {}
        for name in self.passive + self.active:
            joint = self.model.joints[self.model.getJointId(name)]
            out[name] = "m" if joint.shortname().startswith("JointModelP") else "rad"
        return out


class PerSystem:
    """Base of the objects a layer builds once per system: ``Cls.of(system)`` returns the one
    instance of ``Cls`` for ``system`` (built on first use, kept while the system lives), so that
    each layer builds what it owns (the system only keeps them, in ``caches``; it knows nothing
    of the layers)."""

    @classmethod
    def of(cls, system: PartitionedSystem) -> Self:
        instance = system.caches.get(cls)
        if instance is None:
            instance = system.caches[cls] = cls(system)
        return instance
