"""The YAML planning case: schema, loading and validation.

The Python classes mirror the file one-to-one (``Case(model=ModelSpec(...), ...)``); a case is
checked in two stages: its shape here (types, allowed keys, ranges), its names against the
URDF when the system is built (``planner.system.build_system``). Every error names the file and
the field, e.g. ``problems/p.yaml: model.base.stiffness: must be symmetric positive definite``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from planner.errors import InputError

BASE_DOFS = ("x", "y", "z", "yaw", "pitch", "roll")
DOF_GROUPS = {"planar": ["x", "y", "yaw"], "spatial": list(BASE_DOFS)}
COMPONENTS = ("x", "y", "z", "roll", "pitch", "yaw")


class FieldError(ValueError):
    """A validation error located at a sub-field of the section being validated."""

    def __init__(self, message: str, field: str | None = None):
        super().__init__(message)
        self.message, self.field = message, field


class Strict(BaseModel):
    """A case-file section: unknown keys are errors, values are validated on assignment too."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False,
                              arbitrary_types_allowed=True, allow_inf_nan=False)


def as_matrix(value: Any, size: int, *, definite: bool,
              entries: str = "one per base dof") -> np.ndarray:
    """Stiffness/damping forms: scalar, diagonal list, or full symmetric matrix (size x size).

    ``definite``: positive definite (stiffness) rather than semi-definite (damping).
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ValueError("must be a number, a list of numbers or a list of lists") from None
    if not np.all(np.isfinite(array)):
        raise ValueError("must be finite (no NaN or inf)")
    if array.ndim == 0:
        matrix = float(array) * np.eye(size)
    elif array.ndim == 1:
        if len(array) != size:
            raise ValueError(f"a diagonal list needs {size} entries ({entries}), "
                             f"got {len(array)}")
        matrix = np.diag(array)
    elif array.ndim == 2:
        if array.shape != (size, size):
            raise ValueError(f"a full matrix must be {size} x {size}, got "
                             f"{array.shape[0]} x {array.shape[1]}")
        matrix = array
    else:
        raise ValueError("must be a number, a list of numbers or a list of lists")
    if not np.allclose(matrix, matrix.T, rtol=1e-12, atol=1e-12):
        raise ValueError("must be symmetric")
    smallest = float(np.linalg.eigvalsh(matrix).min()) if size else 0.0
    if definite and smallest <= 0.0:
        raise ValueError(f"must be symmetric positive definite (smallest eigenvalue {smallest:g})")
    if not definite and smallest < -1e-12 * max(1.0, float(np.abs(matrix).max())):
        raise ValueError(
            f"must be symmetric positive semi-definite (smallest eigenvalue {smallest:g})")
    return matrix


INERTIA_RTOL = 1e-9  # of the inertia's trace: the tolerance of the rigid-body conditions


def rigid_body_fault(mass: float, inertia: Any) -> str | None:
    """Why ``mass`` (kg) and ``inertia`` (about the COM, 3 x 3, kg m^2) are not a rigid body,
    or None: mass >= 0; the inertia symmetric positive semi-definite with each principal moment
    at most the sum of the other two (both to ``INERTIA_RTOL`` of its trace); zero mass only
    with zero inertia (a point mass and a massless frame are rigid bodies)."""
    I = np.asarray(inertia, dtype=float)
    if not (np.isfinite(mass) and np.all(np.isfinite(I))):
        return "mass and inertia must be finite"
    if mass < 0.0:
        return f"negative mass ({mass:g} kg)"
    if mass == 0.0:
        return None if not np.any(I) else \
            f"zero mass with a non-zero inertia (largest entry {np.abs(I).max():g} kg m^2)"
    scale = float(np.abs(I).max()) or 1.0  # the conditions are scale-free: no overflow
    J = I / scale
    tolerance = INERTIA_RTOL * abs(float(np.trace(J)))
    if np.abs(J - J.T).max() > tolerance:
        return "inertia is not symmetric"
    moments = np.linalg.eigvalsh(0.5 * (J + J.T))
    text = ", ".join(f"{m * scale:.6g}" for m in moments)
    if moments[0] < -tolerance:
        return f"inertia is not positive semi-definite (principal moments {text} kg m^2)"
    if moments[2] > moments[0] + moments[1] + tolerance:
        return (f"inertia violates the triangle inequality (principal moments {text} kg m^2: "
                "the largest exceeds the sum of the other two)")
    return None


class Mount(Strict):
    """The URDF root link's pose in the base body's frame (URDF ``origin``: m, and rad with
    R = Rz(yaw) Ry(pitch) Rx(roll))."""

    xyz: list[float] = Field(default_factory=lambda: [0.0, 0.0, 0.0], min_length=3, max_length=3)
    rpy: list[float] = Field(default_factory=lambda: [0.0, 0.0, 0.0], min_length=3, max_length=3)


class BaseBody(Strict):
    """A rigid body the base coordinates move (a spacecraft, a platform), the URDF root link
    fixed to it at ``mount``: mass (kg), COM (m, body frame), inertia about the COM in the body
    frame (scalar, diagonal or 3 x 3, kg m^2)."""

    mass: float
    com: list[float] = Field(default_factory=lambda: [0.0, 0.0, 0.0], min_length=3, max_length=3)
    inertia: Any = Field(0.0, validate_default=True)  # a point mass unless given
    mount: Mount = Field(default_factory=Mount)

    @field_validator("inertia")
    @classmethod
    def _inertia(cls, value: Any) -> Any:
        return as_matrix(value, 3, definite=False, entries="x, y, z")

    @model_validator(mode="after")
    def _rigid(self) -> BaseBody:
        fault = rigid_body_fault(self.mass, self.inertia)
        if fault:
            raise FieldError(fault, field="mass" if "mass (" in fault else "inertia")
        return self


class BaseSpec(Strict):
    """The base and how it is attached to the world (virtual joints above the URDF root)."""

    type: Literal["free", "flexible", "fixed"] = "fixed"
    dofs: list[str] | None = None
    stiffness: Any = None  # in the order `dofs` lists them; stored in coordinate order
    damping: Any = None
    body: BaseBody | None = None  # without it, the URDF root link is the base body

    @field_validator("dofs", mode="before")
    @classmethod
    def _dofs(cls, value: Any) -> Any:
        if isinstance(value, str):
            if value not in DOF_GROUPS:
                raise ValueError(f"'{value}' is not one of planar, spatial or a list of "
                                 f"{', '.join(BASE_DOFS)}")
            return DOF_GROUPS[value]
        if isinstance(value, list):
            for dof in value:
                if dof not in BASE_DOFS:
                    raise ValueError(f"unknown base dof '{dof}' (allowed: {', '.join(BASE_DOFS)})")
            if len(set(value)) != len(value):
                raise ValueError("lists a dof twice")
        return value

    @model_validator(mode="after")
    def _applies(self) -> BaseSpec:
        if self.type == "fixed":
            if self.dofs:
                raise FieldError("does not apply to a fixed base", field="dofs")
        elif not self.dofs:
            self.__dict__["dofs"] = list(BASE_DOFS)
        for key in ("stiffness", "damping"):
            value = getattr(self, key)
            if value is not None and self.type != "flexible":
                raise FieldError(f"applies to a flexible base only (this base is {self.type})",
                                 field=key)
        if self.type == "flexible":
            if self.stiffness is None:
                raise FieldError("is required for a flexible base", field="stiffness")
            n = len(self.dofs)
            # matrices are given in the order the dofs are listed; coordinates are always in
            # x, y, z, yaw, pitch, roll order: permute
            order = [self.dofs.index(d) for d in self.ordered_dofs]
            try:
                K = as_matrix(self.stiffness, n, definite=True)
            except ValueError as error:
                raise FieldError(str(error), field="stiffness") from None
            try:
                D = as_matrix(0.0 if self.damping is None else self.damping, n, definite=False)
            except ValueError as error:
                raise FieldError(str(error), field="damping") from None
            self.__dict__["stiffness"] = K[np.ix_(order, order)]
            self.__dict__["damping"] = D[np.ix_(order, order)]
            self.__dict__["dofs"] = self.ordered_dofs
        return self

    @property
    def ordered_dofs(self) -> list[str]:
        """The base dofs in coordinate order: x, y, z, yaw, pitch, roll."""
        return [d for d in BASE_DOFS if d in (self.dofs or [])]


class PassiveJoint(Strict):
    """A URDF joint that is passive: elastic (stiffness > 0) or free (stiffness 0)."""

    name: str
    stiffness: float = Field(0.0, ge=0.0)
    damping: float = Field(0.0, ge=0.0)


class EndEffector(Strict):
    """The operational point x: a URDF link or frame, and the task components it controls."""

    frame: str
    components: list[str] = Field(default_factory=lambda: list(COMPONENTS))

    @field_validator("components")
    @classmethod
    def _components(cls, value: list[str]) -> list[str]:
        for c in value:
            if c not in COMPONENTS:
                raise ValueError(f"unknown component '{c}' (allowed: {', '.join(COMPONENTS)})")
        if len(set(value)) != len(value) or not value:
            raise ValueError("must list each component at most once, and at least one")
        return [c for c in COMPONENTS if c in value]


class Payload(Strict):
    """A rigid payload fixed to the end-effector frame (point mass unless ``inertia`` is given)."""

    mass: float = Field(0.0, ge=0.0)
    com: list[float] = Field(default_factory=lambda: [0.0, 0.0, 0.0], min_length=3, max_length=3)
    inertia: Any = None  # about the COM, in the end-effector frame: scalar, diagonal or 3 x 3

    @field_validator("inertia")
    @classmethod
    def _inertia(cls, value: Any) -> Any:
        return None if value is None else as_matrix(value, 3, definite=False, entries="x, y, z")

    @model_validator(mode="after")
    def _rigid(self) -> Payload:
        inertia = np.zeros((3, 3)) if self.inertia is None else self.inertia
        fault = rigid_body_fault(self.mass, inertia)  # the mass is >= 0 and finite by now
        if fault:
            raise FieldError(fault, field="inertia")
        return self


class ModelSpec(Strict):
    """The ``model:`` section: which robot, which coordinates are passive, the operational point."""

    urdf: Path | None = None
    robot: str | None = None  # an example-robot-data robot by name (the extra ``robots``)
    package_dirs: list[Path] = Field(default_factory=list)  # for package:// URIs
    locked_joints: dict[str, float] = Field(default_factory=dict)  # or a list: at zero
    base: BaseSpec = Field(default_factory=BaseSpec)
    passive_joints: list[PassiveJoint] = Field(default_factory=list)
    secondary_joints: list[str] = Field(default_factory=list)
    end_effector: EndEffector | None = None
    payload: Payload = Field(default_factory=Payload)
    gravity: list[float] = Field(default_factory=lambda: [0.0, 0.0, 0.0],
                                 min_length=3, max_length=3)

    @field_validator("passive_joints", mode="before")
    @classmethod
    def _passive_names(cls, value: Any) -> Any:
        if isinstance(value, list):
            return [{"name": v} if isinstance(v, str) else v for v in value]
        return value

    @field_validator("end_effector", mode="before")
    @classmethod
    def _frame_alone(cls, value: Any) -> Any:
        return {"frame": value} if isinstance(value, str) else value

    @field_validator("locked_joints", mode="before")
    @classmethod
    def _locked_at_zero(cls, value: Any) -> Any:
        if isinstance(value, list):
            if not all(isinstance(v, str) for v in value):
                raise ValueError("must be a list of joint names or a {joint: value} map")
            if len(set(value)) != len(value):
                raise ValueError("lists a joint twice")
            return dict.fromkeys(value, 0.0)
        return value

    @model_validator(mode="after")
    def _one_robot(self) -> ModelSpec:
        if self.urdf is not None and self.robot is not None:
            raise FieldError("give model.urdf or model.robot, not both", field="robot")
        if self.urdf is None and self.robot is None:
            raise FieldError("is required (or model.robot: a robot of example-robot-data by "
                             "name)", field="urdf")
        return self


Coordinates = list[float] | dict[str, float]


DURATION_RANGE = (1e-6, 1e6)  # s: what a motion of a robot can take


class Duration(Strict):
    """A free final time: T in [min, max]."""

    min: float = Field(ge=DURATION_RANGE[0], le=DURATION_RANGE[1])
    max: float = Field(ge=DURATION_RANGE[0], le=DURATION_RANGE[1])

    @model_validator(mode="after")
    def _ordered(self) -> Duration:
        if self.max < self.min:
            raise FieldError("must not be smaller than min", field="max")
        return self


class Orientation(Strict):
    quaternion_wxyz: list[float] = Field(min_length=4, max_length=4)

    @field_validator("quaternion_wxyz")
    @classmethod
    def _unit(cls, value: list[float]) -> list[float]:
        norm = float(np.linalg.norm(value))
        if not np.isfinite(norm) or norm < 1e-9:
            raise ValueError("must be a non-zero quaternion")
        return [float(v) / norm for v in value]


class OperationalGoal(Strict):
    """A goal for the operational frame, world frame; restricted to end_effector.components."""

    position: list[float] | None = Field(None, min_length=3, max_length=3)
    orientation: Orientation | None = None

    @model_validator(mode="after")
    def _something(self) -> OperationalGoal:
        if self.position is None and self.orientation is None:
            raise FieldError("needs a position, an orientation or both")
        return self


class PassiveState(Strict):
    """Passive coordinates (and rates) as a list in coordinate order or a {name: value} map."""

    p: Coordinates | None = None
    pd: Coordinates | None = None


class PassiveGoal(Strict):
    p: Coordinates


class Task(Strict):
    """The ``task:`` section: a rest-to-rest point-to-point motion of the arm."""

    duration: float | Duration = 5.0
    start: Coordinates | None = None
    goal: Coordinates | OperationalGoal | None = None
    passive_start: PassiveState | Literal["equilibrium", "zero"] | None = None
    passive_goal: PassiveGoal | None = None
    rest: Literal["velocity", "acceleration"] = "velocity"
    goal_tolerance: float = Field(1e-6, gt=0.0)

    @field_validator("duration", mode="before")
    @classmethod
    def _duration(cls, value: Any) -> Any:
        if isinstance(value, dict):
            return Duration.model_validate(value)
        if isinstance(value, bool):  # YAML's yes/no/on/off: not a number of seconds
            raise ValueError("must be a number of seconds or {min, max}")
        if isinstance(value, (int, float)):
            try:
                seconds = float(value)
            except OverflowError:
                raise ValueError("must be a finite number") from None
            if not np.isfinite(seconds):
                return value  # NaN and inf: the float's own error
            if seconds <= 0:
                raise ValueError("must be positive")
            if not DURATION_RANGE[0] <= seconds <= DURATION_RANGE[1]:
                raise ValueError(f"must be between {DURATION_RANGE[0]:g} and "
                                 f"{DURATION_RANGE[1]:g} s")
        return value

    @field_validator("goal", mode="before")
    @classmethod
    def _goal_kind(cls, value: Any) -> Any:
        if isinstance(value, dict) and set(value) & {"position", "orientation"}:
            return OperationalGoal.model_validate(value)
        return value


class ReactionWeights(Strict):
    """``base_reaction`` as weights of the force and the moment; ``static: exclude`` (the
    default) penalizes the dynamic reaction, the wrench minus the static wrench of the same
    configuration at rest (the arm's weight, which no motion removes); ``include`` all of it."""

    force: float = Field(1.0, ge=0.0)
    moment: float = Field(1.0, ge=0.0)
    static: Literal["exclude", "include"] = "exclude"


DEFAULT_OBJECTIVE = {"base_reaction": 1.0, "effort": 1e-3}


class Objective(Strict):
    """The ``objective:`` section: a weighted sum of named terms (weights >= 0).

    Terms not listed weigh 0, but ``jerk``, whose default ``auto`` is a small weight relative
    to the effort of the quintic motion (``planner.ocp.problem.auto_jerk_weight``); without an
    ``objective:`` section the objective is ``base_reaction: 1.0, effort: 1.0e-3``.
    """

    base_reaction: float | ReactionWeights = 0.0
    base_motion: float | dict[str, float] = 0.0
    base_attitude: float = Field(0.0, ge=0.0)
    residual_vibration: float = Field(0.0, ge=0.0)
    effort: float = Field(0.0, ge=0.0)
    smoothness: float = Field(0.0, ge=0.0)
    jerk: float | Literal["auto"] = "auto"
    time: float = Field(0.0, ge=0.0)

    @field_validator("base_reaction", "base_motion", "jerk", mode="after")
    @classmethod
    def _nonnegative(cls, value: Any) -> Any:
        weights = value.values() if isinstance(value, dict) else \
            [value] if isinstance(value, float) else []
        for w in weights:
            if w < 0:
                raise ValueError("weights must be >= 0")
        return value

    def weights(self) -> dict[str, Any]:
        """The non-zero terms the case chose (the automatic jerk regularizer is not one)."""
        out = {}
        for key in type(self).model_fields:
            value = getattr(self, key)
            if value == "auto":
                continue
            zero = value == 0.0 if isinstance(value, float) else (
                isinstance(value, dict) and not any(value.values())) or (
                isinstance(value, ReactionWeights) and value.force == value.moment == 0.0)
            if not zero:
                out[key] = value
        return out


LimitValue = Literal["urdf", "none"] | float | list[float] | dict[str, float]


class Limits(Strict):
    """The ``limits:`` section: ``urdf`` (default) | ``none`` | a scalar | a per-joint list/map."""

    torque: LimitValue = "urdf"
    velocity: LimitValue = "urdf"
    position: Literal["urdf", "none"] = "urdf"


DEFAULT_INTERVALS = 50  # ``intervals: auto`` starts from these, the end ones halved (52)


class TranscriptionSpec(Strict):
    """``intervals``: a number (that grid, refined only with ``--refine``), or ``auto``: start at
    ``DEFAULT_INTERVALS`` uniform intervals with the first and last halved (52 in all,
    ``planner.ocp.transcription.graded_mesh``) and refine the mesh where the replay's checks
    fail."""

    method: Literal["hermite-simpson", "trapezoidal"] = "hermite-simpson"
    intervals: int | Literal["auto"] = "auto"

    @field_validator("intervals")
    @classmethod
    def _range(cls, value: Any) -> Any:
        if isinstance(value, int) and not 2 <= value <= 5000:
            raise ValueError("must be auto or between 2 and 5000")
        return value


class WarmStart(Strict):
    kind: Literal["reactionless", "linear", "none"] = "reactionless"
    null_space: Literal["full", "attitude"] | None = None
    gain: float = Field(2.0, gt=0.0)


FATROP_POSITIVE = ("tol", "tol_acceptable", "mu_init", "bound_push", "bound_frac",
                   "constr_viol_tol", "compl_inf_tol")
FATROP_COUNTS = ("max_iter", "acceptable_iter", "print_level")


def fatrop_options_fault(options: dict[str, Any]) -> tuple[str, str] | None:
    """(key, reason) of the first fatrop option planner knows to be out of range (fatrop
    itself hangs on a negative mu_init), else None; unknown keys are fatrop's to refuse."""
    for key, value in options.items():
        if key in FATROP_COUNTS and (isinstance(value, bool) or not isinstance(value, int)
                                     or value < 0):
            return key, "must be a whole number >= 0"
        if key in FATROP_POSITIVE and (isinstance(value, bool)
                                       or not isinstance(value, (int, float))
                                       or not np.isfinite(value) or value <= 0):
            return key, "must be a positive number"
    return None


class SolverSpec(Strict):
    ipopt: dict[str, Any] = Field(default_factory=dict)
    replay_tolerance: float = Field(1e-4, gt=0.0)
    compile: bool | Literal["auto"] = "auto"  # per-point derivatives compiled to C
    derivatives: Literal["structured", "casadi"] = "structured"
    backend: Literal["ipopt", "fatrop"] = "ipopt"
    fatrop: dict[str, Any] = Field(default_factory=dict)

    @field_validator("compile", mode="before")
    @classmethod
    def _compile_choice(cls, value: Any) -> Any:
        if value is not True and value is not False and value != "auto":
            raise FieldError(f"must be true, false or auto, not {value!r}")
        return value

    @field_validator("ipopt", "fatrop")
    @classmethod
    def _finite_options(cls, value: dict[str, Any]) -> dict[str, Any]:
        for key, option in value.items():
            if isinstance(option, float) and not np.isfinite(option):
                raise FieldError("must be finite (no NaN or inf)", field=str(key))
        return value

    @field_validator("fatrop")
    @classmethod
    def _fatrop_ranges(cls, value: dict[str, Any]) -> dict[str, Any]:
        fault = fatrop_options_fault(value)
        if fault:
            raise FieldError(fault[1], field=fault[0])
        return value

    @model_validator(mode="after")
    def _options_of_the_backend(self) -> SolverSpec:
        for backend in ("ipopt", "fatrop"):
            if getattr(self, backend) and self.backend != backend:
                raise FieldError(f"options for backend '{backend}', but the backend is "
                                 f"'{self.backend}' (solver.backend)", field=backend)
        return self


class Case(Strict):
    """A planning case, as in the YAML file."""

    name: str | None = None
    model: ModelSpec
    task: Task | None = None
    objective: Objective = Field(default_factory=lambda: Objective(**DEFAULT_OBJECTIVE))
    limits: Limits = Field(default_factory=Limits)
    transcription: TranscriptionSpec = Field(default_factory=TranscriptionSpec)
    warm_start: WarmStart = Field(default_factory=WarmStart)
    solver: SolverSpec = Field(default_factory=SolverSpec)
    source: Path | None = Field(None, exclude=True)  # the file it came from, if any

    @field_validator("warm_start", mode="before")
    @classmethod
    def _warm_start_kind(cls, value: Any) -> Any:
        return {"kind": value} if isinstance(value, str) else value

    @property
    def base_dir(self) -> Path:
        return self.source.parent if self.source else Path.cwd()

    @property
    def urdf_path(self) -> Path | None:
        """``model.urdf`` made absolute; None for a robot by name (``planner.model.robots``)."""
        path = self.model.urdf
        if path is None:
            return None
        return path if path.is_absolute() else (self.base_dir / path).resolve()

    @property
    def package_dirs(self) -> list[Path]:
        """``model.package_dirs`` made absolute (relative to the case file)."""
        return [d if d.is_absolute() else (self.base_dir / d).resolve()
                for d in self.model.package_dirs]

    @property
    def label(self) -> str:
        """Where error messages say the case came from."""
        return str(self.source) if self.source else "<case>"

    def default_active_start(self, system) -> np.ndarray:
        """task.start resolved against the system, or zeros."""
        if self.task is None or self.task.start is None:
            return np.zeros(system.n)
        return resolve_coordinates(self.task.start, system.active, file=self.label,
                                   field="task.start")


def resolve_coordinates(value: Coordinates, names: list[str], *, file: str, field: str,
                        default: float | None = None) -> np.ndarray:
    """A list in coordinate order, or a {name: value} map (missing names take ``default``,
    or are an error when there is none)."""
    if isinstance(value, dict):
        unknown = [k for k in value if k not in names]
        if unknown:
            raise InputError(f"unknown coordinate '{unknown[0]}' (known: {', '.join(names)})",
                             file=file, field=f"{field}.{unknown[0]}")
        missing = [k for k in names if k not in value]
        if missing and default is None:
            raise InputError(f"missing coordinate '{missing[0]}' (a map must name all of "
                             f"{', '.join(names)})", file=file, field=field)
        return np.array([float(value.get(k, default)) for k in names])
    if len(value) != len(names):
        raise InputError(f"expected {len(names)} values ({', '.join(names)}), got {len(value)}",
                         file=file, field=field)
    return np.array(value, dtype=float)


def _is_type_tag(part: Any) -> bool:
    """Pydantic puts the member type of a union in error locations ('list[float]', 'Duration')."""
    text = str(part)
    return "[" in text or text in _TYPE_TAGS or text in {c.__name__ for c in _sections()}


_TYPE_TAGS = {"float", "int", "str", "bool", "list", "dict"}


def _sections(cls: type = Strict) -> list[type]:
    """Every section class of the schema (they tag the union members they stand for)."""
    return [c for sub in cls.__subclasses__() for c in (sub, *_sections(sub))]


def _rank(error: dict) -> tuple[int, int]:
    """Deeper first, then a wrong value before a wrong word (the literal's error lists the
    right ones) before a wrong type (the least is the most telling)."""
    depth = sum(not _is_type_tag(p) for p in error["loc"])
    kind = error["type"]
    return -depth, 1 if kind == "literal_error" else 2 if kind.endswith(("_type", "_parsing")) \
        else 0


def format_validation_error(error: ValidationError) -> tuple[str, str]:
    """The first error of a pydantic validation, as (field path, message)."""
    errors = error.errors()
    # a mistyped key shows as "unknown key" and as "required": the first says more; of the
    # members of a union, the one that got deepest into the value, then one whose type fit
    first = next((e for e in errors if e["type"] == "extra_forbidden"), None) or \
        min(errors, key=_rank)
    loc = [str(p) for p in first["loc"] if not _is_type_tag(p)]
    message = first["msg"]
    ctx_error = (first.get("ctx") or {}).get("error")
    if isinstance(ctx_error, FieldError):
        message = ctx_error.message
        if ctx_error.field:
            loc = [*loc, *ctx_error.field.split(".")]
    elif first["type"] == "extra_forbidden":
        message = "unknown key"
    elif first["type"] == "missing":
        message = "is required"
    message = message.removeprefix("Value error, ")
    return ".".join(loc), message


def case_from_dict(data: Any, source: Path | None = None) -> Case:
    """Validate a case given as plain data (what YAML parses to)."""
    label = str(source) if source else "<case>"
    if not isinstance(data, dict):
        raise InputError("a case file must be a mapping (key: value) at the top level",
                         file=label)
    if {"case", "status", "transcription", "t"} <= data.keys():  # planner solve's output
        raise InputError("a plan's solution.json, not a case file (planner simulate and "
                         "planner animate read plans)", file=label)
    try:
        case = Case.model_validate({**data, "source": source})
    except ValidationError as error:
        field, message = format_validation_error(error)
        raise InputError(message, file=label, field=field) from None
    if case.name is None:
        case.name = source.stem if source else "case"
    return case


class _Loader(yaml.SafeLoader):
    """YAML 1.1 reads ``1e-3`` (no dot) as a string; a case file means a number. A key given
    twice in one mapping is an error (PyYAML keeps the last one silently)."""

    def __init__(self, stream) -> None:
        super().__init__(stream)
        self._checked: set[int] = set()  # the mappings whose own keys were checked

    def flatten_mapping(self, node: yaml.MappingNode) -> None:
        """Refuse a key given twice among a mapping's own keys, checked once per mapping
        before PyYAML inlines its merges (``<<``: merged keys that the mapping overrides, and
        those of a merged mapping that has merges of its own, are not duplicates)."""
        if id(node) not in self._checked:
            self._checked.add(id(node))
            seen: dict[Any, yaml.Node] = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # an unhashable key: PyYAML's own error follows
                    continue
                if first is not None:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"the key {key_node.value!r} is given twice (as "
                        f"{first.value!r} at line {first.start_mark.line + 1})",
                        key_node.start_mark)
                seen[key] = key_node
        super().flatten_mapping(node)

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        """PyYAML's constructors raise ValueError or KeyError where a scalar does not fit its
        type (``!!int 1e3``, ``!!bool maybe``, the date ``2001-13-45``): a YAML error here."""
        try:
            return super().construct_object(node, deep=deep)
        except (ValueError, KeyError, TypeError) as error:
            tag = str(node.tag).rsplit(":", 1)[-1]
            raise yaml.constructor.ConstructorError(
                None, None, f"{node.value!r} is not a valid {tag} ({error})",
                node.start_mark) from None


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    __import__("re").compile(r"""^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"""),
    list("-+0123456789"))


def parse_yaml(text: str):
    return yaml.load(text, Loader=_Loader)


SWEEPS = "sweeps"  # the folder of problems/ that holds sweep files, not cases


def case_files(folder: str | Path) -> list[Path]:
    """The case files under ``folder`` (``problems/``), sorted; the sweep files of its
    ``sweeps/`` folder are not cases."""
    folder = Path(folder)
    return sorted(path for path in folder.rglob("*.yaml")
                  if SWEEPS not in path.relative_to(folder).parts[:-1])


def is_file(path: Path, *, file: str | None = None, field: str | None = None) -> bool:
    """Whether ``path`` names a file; a path the system cannot look up at all (a name too
    long, a directory that cannot be searched) is bad input, not a bug."""
    try:
        return path.is_file()
    except OSError as error:
        raise InputError(f"the path cannot be looked up ({error.strerror})", file=file,
                         field=field) from None


def load_case(path: str | Path, overrides: list[str] | None = None,
              coordinates: CoordinateNames | None = None) -> Case:
    """Read and validate a YAML case file (names are checked against the URDF later), with
    ``key.path=value`` overrides (``--set``) applied on top of the file's own values.

    ``coordinates`` (a case -> its active and passive coordinate names, e.g.
    ``planner.model.urdf.coordinate_names``) lets an override index a coordinate list by name
    (``task.goal.joint1``); positions (``task.goal.0``) need nothing."""
    path = Path(path)
    data = read_case_data(path)
    if not overrides:
        return case_from_dict(data, source=path)
    case = case_from_dict(data, source=path)  # the file itself must be a valid case
    names = None if coordinates is None else _once(lambda: coordinates(case))
    return case_from_dict(apply_overrides(data, overrides, str(path), names), source=path)


def read_case_data(path: Path, what: str = "case file") -> Any:
    """A case file's (or another planner YAML file's) data, not validated yet."""
    if not is_file(path, file=str(path)):
        raise InputError(f"a folder, not a {what}" if path.is_dir() else f"{what} not found",
                         file=str(path))
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as error:
        raise InputError(f"not UTF-8 text (byte {error.object[error.start]:#04x} at offset "
                         f"{error.start})", file=str(path)) from None
    try:
        return parse_yaml(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        raise InputError(f"not valid YAML{where}: {problem}", file=str(path)) from None
    except RecursionError:  # PyYAML's reader recurses once per level of nesting
        raise InputError("nested too deeply for the YAML reader", file=str(path)) from None


CoordinateNames = Callable[["Case"], tuple[list[str], list[str]]]  # -> (active, passive)
Names = Callable[[], tuple[list[str], list[str]]]  # the (active, passive) names, on demand

# the lists that hold one value per coordinate, by whose coordinates
ACTIVE_LISTS = ("task.start", "task.goal", "limits.torque", "limits.velocity")
PASSIVE_LISTS = ("task.passive_start.p", "task.passive_start.pd", "task.passive_goal.p")
BASE_LISTS = ("model.base.stiffness", "model.base.damping")  # in model.base.dofs' order


def _once(compute: Callable[[], Any]) -> Callable[[], Any]:
    """``compute``, called at most once."""
    memo: list = []

    def get() -> Any:
        if not memo:
            memo.append(compute())
        return memo[0]

    return get


def apply_overrides(data: dict, assignments: list[str], file: str,
                    names: Names | None = None) -> dict:
    """``key.path=value`` assignments (values parsed as YAML) applied to a case's data; a path
    may index a list by position (``task.goal.0``, ``model.base.stiffness.1``) or by coordinate
    name (``task.goal.joint1``: ``names`` gives the system's names; ``model.base.stiffness.yaw``
    needs none)."""
    for assignment in assignments or []:
        key, sep, text = assignment.partition("=")
        if not sep or not key.strip():
            raise InputError(f"'{assignment}' is not key.path=value", field="--set")
        try:
            value = parse_yaml(text)
        except yaml.YAMLError:
            value = text
        set_path(data, key.strip(), value, file=file, field=f"--set {key.strip()}",
                 names=names)
    return data


def set_path(data: dict, key: str, value: Any, *, file: str | None, field: str,
             names: Names | None = None) -> None:
    """Put ``value`` at the dotted ``key`` of a case's data (sections are created as needed;
    list entries by position or coordinate name); errors name ``field``."""
    parts = key.split(".")
    node: Any = data
    for depth, part in enumerate(parts):
        where = ".".join(parts[:depth])
        last = depth == len(parts) - 1
        if isinstance(node, list):
            part = _list_index(data, node, where, part, names, file=file, field=field)
        elif not isinstance(node, dict):
            raise InputError(f"'{parts[depth - 1]}' is not a section", file=file, field=field)
        if last:
            node[part] = value
            return
        child = node[part] if isinstance(node, list) else node.get(part)
        if child is None:
            if isinstance(node, list):
                raise InputError(f"'{where}.{part}' is empty: nothing to index", file=file,
                                 field=field)
            child = node[part] = {}
        if not isinstance(child, (dict, list)):
            whole = ".".join(parts[:depth + 1])
            raise InputError(f"'{whole}' is a single value ({child!r}) in this case, not a "
                             f"section or a list: set it whole (--set {whole}=...)"
                             if isinstance(node, dict) else
                             f"'{where}.{part}' is a value, not a list", file=file, field=field)
        node = child


def _list_index(data: dict, items: list, where: str, part: str, names: Names | None, *,
                file: str | None, field: str) -> int:
    """The position in the list at ``where`` that ``part`` names: a number from 0, or a
    coordinate name of that list."""
    if (part.isascii() and part.isdigit()):
        if int(part) >= len(items):
            raise InputError(f"position {part} is out of range: {where} has {len(items)} "
                             f"entries (0..{len(items) - 1})", file=file, field=field)
        return int(part)
    coordinates = _list_names(data, where, names)
    if coordinates is None:
        raise InputError(f"'{part}' is not a position in {where} (0..{len(items) - 1})"
                         + ("; coordinate names need the system" if where in ACTIVE_LISTS
                            + PASSIVE_LISTS else ""), file=file, field=field)
    if part not in coordinates:
        raise InputError(f"'{part}' is not a coordinate of {where} (known: "
                         f"{', '.join(coordinates) or 'none'})", file=file, field=field)
    if len(items) != len(coordinates):
        raise InputError(f"{where} has {len(items)} entries, not one per coordinate "
                         f"({', '.join(coordinates)})", file=file, field=field)
    return coordinates.index(part)


def _list_names(data: dict, where: str, names: Names | None) -> list[str] | None:
    """The coordinate names of the list at ``where``, in its order, or None."""
    if where in BASE_LISTS:
        base = (data.get("model") or {}).get("base") or {}
        dofs = base.get("dofs") if isinstance(base, dict) else None
        if dofs is None:
            return list(BASE_DOFS)
        return DOF_GROUPS.get(dofs, dofs) if isinstance(dofs, str) else \
            [str(d) for d in dofs] if isinstance(dofs, list) else None
    if names is None or where not in ACTIVE_LISTS + PASSIVE_LISTS:
        return None
    active, passive = names()
    return list(active if where in ACTIVE_LISTS else passive)
