"""Reading a URDF file into a Pinocchio model (fixed root), as users have their URDFs.

A revolute or prismatic joint without ``<limit>`` (which urdfdom, the URDF parser under
Pinocchio, refuses) loads as a joint without position, velocity and torque limits, with one
warning naming the joints (the case's ``limits`` can still bound velocity and torque). Any URDF
that urdfdom or Pinocchio refuses is one line that quotes urdfdom's own reason (the joint or
link and what is wrong), which it prints to stderr: it is captured there, not shown.
"""

from __future__ import annotations

import io
import os
import sys
import tempfile
import warnings
import xml.etree.ElementTree as ET
from contextlib import contextmanager, redirect_stderr
from pathlib import Path

import numpy as np
import pinocchio as pin

from planner.case import is_file
from planner.errors import InputError, ModelError, PlannerWarning

LIMITED_TYPES = ("revolute", "prismatic")  # urdfdom requires a <limit> of these


@contextmanager
def captured_stderr():
    """Redirect file descriptor 2 (the C++ parsers' messages) to a buffer; yields a list
    that holds the captured text once the block ends."""
    text: list[str] = []
    try:
        saved = os.dup(2)
    except OSError:
        yield text
        return
    with tempfile.TemporaryFile(mode="w+b") as sink:
        try:
            sys.stderr.flush()
            os.dup2(sink.fileno(), 2)
            with redirect_stderr(io.StringIO()):
                yield text
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text.append(sink.read().decode("utf-8", errors="replace"))


def parser_reason(messages: str) -> str | None:
    """urdfdom's first error line (the most specific), without its source location."""
    for line in messages.splitlines():
        line = line.strip()
        if line.startswith("Error:"):
            return " ".join(line.removeprefix("Error:").split())
    return None


def read_root(path: Path, *, file: str, field: str) -> ET.Element:
    """The URDF's <robot> element (not XML, or another root: one-line errors)."""
    if not is_file(path, file=file, field=field):
        raise InputError(f"URDF not found: {path}", file=file, field=field)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as error:
        raise InputError(f"URDF is not valid XML ({error})", file=file, field=field) from None
    if root.tag != "robot":
        raise InputError(f"URDF root element is <{root.tag}>, expected <robot>",
                         file=file, field=field)
    return root


def load_urdf(path: Path, *, file: str, field: str = "model.urdf") -> pin.Model:
    """Parse a URDF with Pinocchio (fixed root), with a clear error when it cannot."""
    root = read_root(path, file=file, field=field)
    unlimited = []
    for joint in root.findall("joint"):
        kind = joint.get("type")
        if kind in ("floating", "planar"):
            raise ModelError(
                f"URDF joint '{joint.get('name')}' has type {kind}, which is not "
                "supported; declare a moving base with model.base instead", file=file, field=field)
        if kind in (*LIMITED_TYPES, "continuous"):
            _check_axis(joint, file=file, field=field)
        if kind in LIMITED_TYPES and joint.find("limit") is None:
            ET.SubElement(joint, "limit", {"effort": "0", "velocity": "0"})  # for urdfdom
            unlimited.append(joint.get("name"))
    with captured_stderr() as messages:
        try:
            model = pin.buildModelFromXML(ET.tostring(root, encoding="unicode")) if unlimited \
                else pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as error:
            model, failure = None, str(error).strip()
    if model is None:
        reason = parser_reason("".join(messages)) or \
            (failure.splitlines()[0] if failure else "no reason given")
        raise InputError(f"Pinocchio cannot load the URDF: {reason}", file=file, field=field)
    if unlimited:
        _unlimit(model, unlimited)
        warnings.warn(PlannerWarning(
            f"{path.name}: joint{'s' if len(unlimited) > 1 else ''} "
            f"{', '.join(unlimited)} {'have' if len(unlimited) > 1 else 'has'} no <limit>: "
            "loaded without position, velocity and torque limits (limits.velocity and "
            "limits.torque can bound them)"), stacklevel=2)
    return model


def _check_axis(joint: ET.Element, *, file: str, field: str) -> None:
    """A moving joint's ``<axis xyz>`` (default x) must be three numbers, not all zero."""
    axis = joint.find("axis")
    text = "1 0 0" if axis is None or axis.get("xyz") is None else axis.get("xyz")
    try:
        values = np.array([float(v) for v in text.split()])
    except ValueError:
        values = np.zeros(0)
    if len(values) != 3 or not np.all(np.isfinite(values)) or not np.any(values):
        raise ModelError(f"URDF joint '{joint.get('name')}': <axis xyz=\"{text}\"> is not a "
                         "direction (three finite numbers, not all zero)", file=file, field=field)


def _unlimit(model: pin.Model, names: list[str]) -> None:
    """No position, velocity or torque limit on these joints."""
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    velocity, effort = model.velocityLimit.copy(), model.effortLimit.copy()
    for name in names:
        joint = model.joints[model.getJointId(name)]
        lower[joint.idx_q], upper[joint.idx_q] = -np.inf, np.inf
        velocity[joint.idx_v] = effort[joint.idx_v] = np.inf
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper
    model.velocityLimit, model.effortLimit = velocity, effort
