"""URDF text from a plain description of links and joints, and Pinocchio models from URDF text.

The seed models are written as URDF first and then loaded with
``pin.buildModelFromXML(text, pin.JointModelFreeFlyer())``, so the exported file is the model
by construction. Numbers are written with ``repr`` (the shortest text that reads back to the
same double), so a reloaded model equals the original bit for bit.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pinocchio as pin

from optgait.errors import ProblemError

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Link:
    """A rigid body: its mass, centre of mass and inertia in the link frame."""

    name: str
    """URDF link name; Pinocchio makes it a frame."""
    mass: float = 0.0
    """Mass [kg]; 0 for a massless frame or an intermediate link of a multi-axis joint."""
    com: Vec3 = (0.0, 0.0, 0.0)
    """Centre of mass in the link frame [m]."""
    inertia: tuple[float, float, float, float, float, float] = (0.0,) * 6
    """Inertia tensor about the centre of mass in link axes: ixx, ixy, ixz, iyy, iyz, izz
    [kg m^2] (tensor elements, as URDF writes them)."""

    def tensor(self) -> np.ndarray:
        """The 3 x 3 inertia tensor about the centre of mass [kg m^2]."""
        ixx, ixy, ixz, iyy, iyz, izz = self.inertia
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


@dataclass(frozen=True)
class Joint:
    """A joint between two links; revolute joints carry their limits."""

    name: str
    """URDF joint name; Pinocchio makes it a joint (and a frame)."""
    kind: Literal["revolute", "fixed"]
    """URDF joint type."""
    parent: str
    """Parent link name."""
    child: str
    """Child link name."""
    origin: Vec3 = (0.0, 0.0, 0.0)
    """Position of the joint frame in the parent link frame [m] (no rotation)."""
    axis: Vec3 = (0.0, 1.0, 0.0)
    """Rotation axis in the joint frame (unit vector)."""
    lower: float = 0.0
    """Lower position limit [rad]."""
    upper: float = 0.0
    """Upper position limit [rad]."""
    effort: float = 0.0
    """Torque limit [N m]."""
    velocity: float = 10.0
    """Speed limit [rad/s] (URDF requires one; optgait does not check it)."""


@dataclass(frozen=True)
class RobotDescription:
    """A tree of links and joints; ``links[0]`` is the root (the free-flyer body)."""

    name: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]

    def to_urdf(self) -> str:
        """URDF text of this robot."""
        robot = ET.Element("robot", name=self.name)
        for link in self.links:
            element = ET.SubElement(robot, "link", name=link.name)
            if link.mass > 0.0:
                inertial = ET.SubElement(element, "inertial")
                ET.SubElement(inertial, "origin", xyz=_vec(link.com), rpy="0 0 0")
                ET.SubElement(inertial, "mass", value=_num(link.mass))
                keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
                ET.SubElement(inertial, "inertia",
                              {k: _num(v) for k, v in zip(keys, link.inertia, strict=True)})
        for joint in self.joints:
            element = ET.SubElement(robot, "joint", name=joint.name, type=joint.kind)
            ET.SubElement(element, "parent", link=joint.parent)
            ET.SubElement(element, "child", link=joint.child)
            ET.SubElement(element, "origin", xyz=_vec(joint.origin), rpy="0 0 0")
            if joint.kind == "revolute":
                ET.SubElement(element, "axis", xyz=_vec(joint.axis))
                ET.SubElement(element, "limit", lower=_num(joint.lower),
                              upper=_num(joint.upper), effort=_num(joint.effort),
                              velocity=_num(joint.velocity))
        ET.indent(robot)
        return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def _num(value: float) -> str:
    return repr(float(value))


def _vec(values: Vec3) -> str:
    return " ".join(_num(v) for v in values)


def build_model(text: str, source: str = "<urdf>", field: str = "robot.urdf") -> pin.Model:
    """Load URDF text into a Pinocchio model with a free-flyer root joint.

    Raises
    ------
    ProblemError
        When Pinocchio cannot parse the text (naming ``field``).

    """
    with _quiet_stderr() as said:
        try:
            return pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
        except (RuntimeError, ValueError) as exc:
            error = exc
    lines = [line.strip() for line in str(error).splitlines() + said if line.strip()]
    message = lines[0] if lines else type(error).__name__
    raise ProblemError(source, field, f"not a loadable URDF ({message})") from None


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[list[str]]:
    """Hold back what C++ code (urdfdom) writes to file descriptor 2 during the block.

    Yields a list that holds the held-back lines once the block ends, so that a parse error
    can quote them in optgait's single error line instead of printing them before it.
    """
    said: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as held:
        os.dup2(held.fileno(), 2)
        try:
            yield said
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            held.seek(0)
            said.extend(held.read().decode("utf-8", "replace").splitlines())


def read_urdf(path: str | Path, source: str = "<problem>",
              field: str = "robot.urdf") -> str:
    """The text of a URDF file; a missing or unreadable file is a :class:`ProblemError`."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ProblemError(source, field, f"no such file: {path}") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ProblemError(source, field, f"cannot read {path} ({exc})") from None
