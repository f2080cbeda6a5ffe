"""The sweep file (``SWEEP.yaml``): its schema, the cases it stands for, and their checks.

    case: ../problems/flexible_base/flexible_2r.yaml   # relative to the sweep file
    vary:                                   # key paths as in --set
      task.duration: {linspace: [0.8, 3.0, 12]}
      task.goal.0: {linspace: [0.2, 1.6, 8]}
      model.base.stiffness: [100, 200, 400] # a list is taken as is
    mode: grid                              # or {random: 500, seed: 1}
    warm_start: neighbour                   # or case (the default: the case's own)

``grid`` is the cartesian product in the order of ``vary`` (the last key fastest); ``random``
draws each key of each case independently from a seeded generator: a list's values uniformly,
a ``linspace`` range uniformly between its ends, a ``geomspace`` range log-uniformly. Every
case's overrides are applied to the case file's data and validated by the case schema before
any work starts: a bad key path, a value the schema refuses or an empty range is one
``InputError`` naming the sweep file and ``vary.<key>`` (exit 2).
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationError, field_validator

from planner.case import (
    Case,
    FieldError,
    Strict,
    case_from_dict,
    format_validation_error,
    read_case_data,
    set_path,
)
from planner.errors import InputError
from planner.jsonio import to_jsonable

MAX_CASES = 1_000_000
WARM_STARTS = ("case", "neighbour")
RANGES = ("linspace", "geomspace")


@dataclass(frozen=True)
class Values:
    """What one key varies over: ``items`` as listed, or a range (``linspace``/``geomspace``
    with its ``start``, ``stop`` and ``count``)."""

    items: tuple[Any, ...] = ()
    kind: str = "list"
    start: float = 0.0
    stop: float = 0.0
    count: int = 0

    def grid(self) -> list[Any]:
        if self.kind == "list":
            return list(self.items)
        space = np.linspace if self.kind == "linspace" else np.geomspace
        return [float(v) for v in space(self.start, self.stop, self.count)]

    def draw(self, rng: np.random.Generator) -> Any:
        """One random value: a listed one, or a point of the range (log-uniform for geomspace)."""
        if self.kind == "list":
            return self.items[int(rng.integers(len(self.items)))]
        if self.kind == "linspace":
            return float(rng.uniform(self.start, self.stop))
        return float(np.exp(rng.uniform(np.log(self.start), np.log(self.stop))))


def parse_values(value: Any) -> Values:
    """A ``vary`` entry: a list (as is) or ``{linspace|geomspace: [start, stop, count]}``."""
    if isinstance(value, list):
        if not value:
            raise ValueError("is empty: no value to vary over")
        return Values(items=tuple(value))
    if not (isinstance(value, dict) and len(value) == 1 and next(iter(value)) in RANGES):
        raise ValueError("must be a list of values or {linspace: [start, stop, count]} "
                         "(or geomspace)")
    kind, spec = next(iter(value.items()))
    if not (isinstance(spec, list) and len(spec) == 3):
        raise ValueError(f"{kind} needs [start, stop, count]")
    start, stop, count = spec
    for end in (start, stop):
        if isinstance(end, bool) or not isinstance(end, (int, float)) or not np.isfinite(end):
            raise ValueError(f"{kind}: start and stop must be finite numbers")
    if isinstance(count, bool) or not isinstance(count, int):
        raise ValueError(f"{kind}: count must be a whole number")
    if count < 1:
        raise ValueError(f"{kind}: count {count} is an empty range (at least 1)")
    if kind == "geomspace" and start * stop <= 0:
        raise ValueError("geomspace: start and stop must be non-zero and of one sign")
    return Values(kind=kind, start=float(start), stop=float(stop), count=count)


class RandomMode(Strict):
    random: int = Field(ge=1, le=MAX_CASES)
    seed: int = 0


class SweepFile(Strict):
    """The sweep file's schema."""

    case: Path
    vary: dict[str, Any]
    mode: Literal["grid"] | RandomMode = "grid"
    warm_start: Literal["case", "neighbour"] = "case"

    @field_validator("vary")
    @classmethod
    def _vary(cls, value: dict[str, Any]) -> dict[str, Any]:
        if not value:
            raise ValueError("needs at least one key path to vary")
        parsed = {}
        for key, values in value.items():
            if not isinstance(key, str) or not key or any(not p for p in key.split(".")):
                raise FieldError("is not a key path (section.key, as in --set)", field=str(key))
            try:
                parsed[key] = parse_values(values)
            except ValueError as error:
                raise FieldError(str(error), field=key) from None
        return parsed


@dataclass
class Sweep:
    """A validated sweep: the case file, what varies, the cases (``cases[i]`` is case_id
    ``i``: ``{key: value}``), the warm start, and the identities a resume checks."""

    label: str  # where errors say the sweep came from
    case_path: Path
    base: dict  # the case file's data
    vary: dict[str, Values]
    mode: str | dict
    warm_start: str
    cases: list[dict[str, Any]]
    structures: list[str]  # per case: what a built problem depends on (equal = one build)
    sweep_sha256: str
    case_sha256: str
    coordinates: tuple[list[str], list[str]] | None = None  # (active, passive), if a key names one

    @property
    def keys(self) -> list[str]:
        return list(self.vary)

    def case_data(self, case_id: int) -> dict:
        """The case file's data with case ``case_id``'s values in place."""
        return overridden(self.base, self.cases[case_id], file=self.label,
                          coordinates=self.coordinates)


def overridden(base: dict, values: dict[str, Any], *, file: str, names=None,
               coordinates: tuple | None = None) -> dict:
    """``base`` (a case's data) with ``values`` at their key paths; coordinate names from
    ``names()`` or ``coordinates`` (active, passive)."""
    if names is None and coordinates is not None:
        def names():
            return coordinates
    data = copy.deepcopy(base)
    for key, value in values.items():
        set_path(data, key, copy.deepcopy(value), file=file, field=f"vary.{key}", names=names)
    return data


def load_sweep(path: str | Path, coordinates=None) -> Sweep:
    """Read and check a sweep file (``coordinates``: a case -> its (active, passive) names, for
    key paths that name a coordinate, e.g. ``planner.model.urdf.coordinate_names``)."""
    path = Path(path)
    label = str(path)
    data = read_case_data(path, "sweep file")
    if not isinstance(data, dict):
        raise InputError("a sweep file must be a mapping (key: value) at the top level",
                         file=label)
    try:
        spec = SweepFile.model_validate(data)
    except ValidationError as error:
        where, message = format_validation_error(error)
        raise InputError(message, file=label, field=where) from None
    case_path = spec.case if spec.case.is_absolute() else path.parent / spec.case
    mode = spec.mode if spec.mode == "grid" else spec.mode.model_dump()
    return make_sweep(case_path, spec.vary, mode, spec.warm_start, label=label,
                      identity=path.read_bytes(), coordinates=coordinates)


def sweep_from_python(case: Case | str | Path, vary: dict[str, Any], mode: Any = "grid",
                      warm_start: str | None = None, coordinates=None) -> Sweep:
    """The sweep of ``planner.sweep(case, vary, mode=, warm_start=)``, checked as a file."""
    label = "<sweep>"
    try:
        spec = SweepFile.model_validate({"case": "case.yaml", "vary": vary, "mode": mode,
                                         "warm_start": warm_start or "case"})
    except ValidationError as error:
        where, message = format_validation_error(error)
        raise InputError(message, file=label, field=where) from None
    mode = spec.mode if spec.mode == "grid" else spec.mode.model_dump()
    identity = json.dumps(to_jsonable({"vary": vary, "mode": mode,
                                       "warm_start": spec.warm_start}), sort_keys=True)
    if isinstance(case, Case):
        if case.source is None:
            raise InputError("a sweep needs a case read from a file (its URDF path is relative "
                             "to it)", file=label, field="case")
        base = to_jsonable(case.model_dump(mode="python", exclude_none=True))
        if case.model.urdf is not None:  # a robot by name (model.robot) has none
            base["model"]["urdf"] = str(case.urdf_path)
        base["name"] = case.name
        return make_sweep(case.source, spec.vary, mode, spec.warm_start, label=label,
                          identity=identity.encode(), coordinates=coordinates, base=base)
    return make_sweep(Path(case), spec.vary, mode, spec.warm_start, label=label,
                      identity=identity.encode(), coordinates=coordinates)


def make_sweep(case_path: Path, vary: dict[str, Values], mode, warm_start: str, *, label: str,
               identity: bytes, coordinates=None, base: dict | None = None) -> Sweep:
    """The sweep's cases, each validated by the case schema (errors: ``vary.<key>``)."""
    if base is None:
        base = read_case_data(case_path)
        case_identity = case_path.read_bytes()  # the file as written
    else:
        case_identity = json.dumps(base, sort_keys=True).encode()  # a case given as a Case
    case = case_from_dict(copy.deepcopy(base), source=case_path)  # the file itself is valid
    memo: list = []

    def names() -> tuple[list[str], list[str]]:  # the system is built only if a key names one
        if not memo:
            if coordinates is None:
                raise InputError("coordinate names need the system", file=label, field="vary")
            memo.append(coordinates(case))
        return memo[0]

    cases = enumerate_cases(vary, mode, label)
    structures = [check_case(base, values, case_path, label, names, i)
                  for i, values in enumerate(cases)]
    return Sweep(label=label, case_path=case_path, base=base, vary=vary, mode=mode,
                 warm_start=warm_start, cases=cases, structures=structures,
                 sweep_sha256=hashlib.sha256(identity).hexdigest(),
                 case_sha256=hashlib.sha256(case_identity).hexdigest(),
                 coordinates=memo[0] if memo else None)


def enumerate_cases(vary: dict[str, Values], mode, label: str) -> list[dict[str, Any]]:
    """The cases in their fixed order: the grid's product (last key fastest), or the seeded
    random draws."""
    keys = list(vary)
    if mode == "grid":
        grids = [vary[key].grid() for key in keys]
        count = int(np.prod([len(g) for g in grids], dtype=float))
        if count > MAX_CASES:
            raise InputError(f"the grid has {count} cases, more than {MAX_CASES}", file=label,
                             field="vary")
        return [dict(zip(keys, combination, strict=True))
                for combination in itertools.product(*grids)]
    rng = np.random.default_rng(mode["seed"])
    return [{key: vary[key].draw(rng) for key in keys} for _ in range(mode["random"])]


def check_case(base: dict, values: dict[str, Any], case_path: Path, label: str, names,
               case_id: int) -> str:
    """Validate one case's data by the case schema; its structure key."""
    data = overridden(base, values, file=label, names=names)
    try:
        case = case_from_dict(data, source=case_path)
    except InputError as error:
        key = _blamed_key(error.field or "", list(values))
        shown = ", ".join(f"{k} = {_short(v)}" for k, v in values.items())
        raise InputError(f"{error.message} (case {case_id}: {shown})", file=label,
                         field=f"vary.{key}" if key else error.field) from None
    return structure_key(case)


def _blamed_key(field: str, keys: list[str]) -> str | None:
    """The varied key an error at ``field`` of the case is about."""
    for key in keys:
        if field == key or field.startswith(key + ".") or key.startswith(field + "."):
            return key
    return keys[0] if len(keys) == 1 else None


def _short(value: Any) -> str:
    text = json.dumps(to_jsonable(value))
    return text if len(text) <= 40 else text[:37] + "..."


# what ``Problem.solve`` changes without a new NLP (the rest of a case is its structure)
RESOLVABLE = ("task.start", "task.goal", "task.duration")


def structure_key(case: Case) -> str:
    """What a built problem of ``case`` depends on, as a string: the whole case but its start,
    goal values, duration value and objective weights (what ``Problem.solve`` changes), of
    which only the kinds remain (free or fixed time, joint or operational goal, which terms are
    non-zero)."""
    data = to_jsonable(case.model_dump(mode="python"))
    task = data.get("task") or {}
    goal = task.get("goal")
    task["goal"] = ("operational", sorted(k for k in goal if goal[k] is not None)) \
        if isinstance(goal, dict) and {"position", "orientation"} & set(goal) else "joint"
    task["start"] = None
    task["duration"] = "free" if isinstance(task.get("duration"), dict) else "fixed"
    objective = case.objective
    data["objective"] = {"terms": sorted(objective.weights()), "jerk": objective.jerk == "auto",
                         "static": getattr(objective.base_reaction, "static", None)}
    data.pop("name", None)
    return json.dumps(data, sort_keys=True)


def resolvable_changes(case: Case) -> dict[str, Any]:
    """The ``Problem.solve`` arguments that make a problem built for any case of the same
    structure solve ``case``."""
    task = case.task
    objective = {name: getattr(case.objective, name) for name in type(case.objective).model_fields}
    return {"start": task.start, "goal": task.goal, "duration": task.duration,
            "objective": objective}

