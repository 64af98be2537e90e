"""Derived URDF models: an existing URDF with joints locked, limits replaced, frames added on its
bodies at given placements, and its root link turned, written back as URDF text.

A model shipped for another purpose (example-robot-data's `human`, y up, 36 joints) becomes the
model of one task (z up, the joints the task moves, physiological ranges, contact points on the
feet) without a second hand-edited copy of its file. Every change is made on the URDF itself, so
the derived text is all a results folder records and every tool reads it (Pinocchio, views,
mirror maps by names); the meshes keep their `package://` names.

- `lock_joints`: a revolute or prismatic joint becomes a fixed joint at a given angle (or
  displacement): its origin is composed with the joint's motion, so the child link stands where
  it stood at that angle, and the model loses that degree of freedom.
- `set_limits`: a revolute or prismatic joint's lower and upper position limits.
- `add_frames`: a massless link on a fixed joint at a placement (xyz, rpy) on a link: Pinocchio
  makes it a frame (its name is the link's), with no degree of freedom and no inertia.
- `turn_axes`: every link's axes turned by one rotation, the motion unchanged: a y-up model
  (x forward, z to the right) written z-up, so that its pelvis stands upright at a free-flyer's
  neutral configuration and its frames' lateral axis is y, as the mirror map's x-z plane expects.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from spacetime.errors import ModelError

_MOVING = ("revolute", "continuous", "prismatic")


def _parse(text: str, source: str) -> ElementTree.Element:
    try:
        return ElementTree.fromstring(text)
    except ElementTree.ParseError as exc:
        raise ModelError(f"{source}: not a URDF (XML): {exc}") from None


def _joints(robot: ElementTree.Element) -> dict[str, ElementTree.Element]:
    return {joint.get("name"): joint for joint in robot.findall("joint")}


def _links(robot: ElementTree.Element) -> set[str]:
    return {link.get("name") for link in robot.findall("link")}


def _vector(text: str | None, default=(0.0, 0.0, 0.0)) -> np.ndarray:
    return np.array([float(x) for x in text.split()]) if text else np.array(default, dtype=float)


def _numbers(values, size: int, what: str, source: str) -> np.ndarray:
    array = np.asarray(values, dtype=float).ravel()
    if array.size != size or not np.all(np.isfinite(array)):
        raise ModelError(f"{source}: {what} must be {size} finite numbers, got {values!r}")
    return array


def _unknown(kind: str, names, known, source: str) -> None:
    missing = sorted(set(names) - set(known))
    if missing:
        raise ModelError(f"{source}: no {kind} {', '.join(repr(m) for m in missing)}; {kind}s: {', '.join(sorted(known))}")


def lock_joints(text: str, angles: Mapping[str, float], source: str = "<urdf string>") -> str:
    """The URDF with each joint of `angles` fixed at its angle (rad; m for a prismatic joint)."""
    robot = _parse(text, source)
    joints = _joints(robot)
    _unknown("joint", angles, joints, source)
    for name, angle in angles.items():
        joint = joints[name]
        kind = joint.get("type")
        if kind not in _MOVING:
            raise ModelError(f"{source}: joint '{name}' is {kind}, not one of {', '.join(_MOVING)}: nothing to lock")
        value = float(_numbers([angle], 1, f"the locked value of '{name}'", source)[0])
        axis_element = joint.find("axis")
        axis = _vector(None if axis_element is None else axis_element.get("xyz"), (1.0, 0.0, 0.0))
        axis = axis / np.linalg.norm(axis)
        motion = (pin.SE3(pin.exp3(axis * value), np.zeros(3)) if kind != "prismatic"
                  else pin.SE3(np.eye(3), axis * value))
        _write_pose(joint, joint.find("origin"), _pose(joint.find("origin")) * motion)
        joint.set("type", "fixed")
        for child in ("axis", "limit", "dynamics", "mimic", "safety_controller", "calibration"):
            for element in joint.findall(child):
                joint.remove(element)
    return ElementTree.tostring(robot, encoding="unicode")


def set_limits(text: str, limits: Mapping[str, Sequence[float]], source: str = "<urdf string>") -> str:
    """The URDF with each joint of `limits` given (lower, upper) position limits (rad, or m)."""
    robot = _parse(text, source)
    joints = _joints(robot)
    _unknown("joint", limits, joints, source)
    for name, bounds in limits.items():
        lower, upper = _numbers(bounds, 2, f"the limits of '{name}'", source)
        if lower > upper:
            raise ModelError(f"{source}: joint '{name}': lower limit {lower} is above upper {upper}")
        joint = joints[name]
        if joint.get("type") not in ("revolute", "prismatic"):
            raise ModelError(f"{source}: joint '{name}' is {joint.get('type')}: only revolute and prismatic joints "
                             "take position limits")
        limit = joint.find("limit")
        if limit is None:
            limit = ElementTree.SubElement(joint, "limit", effort="0", velocity="0")
        limit.set("lower", repr(float(lower)))
        limit.set("upper", repr(float(upper)))
    return ElementTree.tostring(robot, encoding="unicode")


def add_frames(text: str, frames: Mapping[str, tuple], source: str = "<urdf string>") -> str:
    """The URDF with a massless link per entry of `frames`: name -> (parent link, xyz) or
    (parent link, xyz, rpy), on a fixed joint "<name>_joint" at that placement on the parent."""
    robot = _parse(text, source)
    links, joints = _links(robot), _joints(robot)
    for name, spec in frames.items():
        if not isinstance(spec, (tuple, list)) or len(spec) not in (2, 3):
            raise ModelError(f"{source}: frame '{name}' needs (parent link, xyz) or (parent link, xyz, rpy), got {spec!r}")
        parent = spec[0]
        _unknown("link", [parent], links, source)
        if name in links or f"{name}_joint" in joints:
            raise ModelError(f"{source}: frame '{name}': the model already has a link '{name}' or joint '{name}_joint'")
        xyz = _numbers(spec[1], 3, f"frame '{name}' xyz", source)
        rpy = _numbers(spec[2] if len(spec) == 3 else (0, 0, 0), 3, f"frame '{name}' rpy", source)
        ElementTree.SubElement(robot, "link", name=name)
        joint = ElementTree.SubElement(robot, "joint", name=f"{name}_joint", type="fixed")
        ElementTree.SubElement(joint, "origin", xyz=" ".join(repr(float(x)) for x in xyz),
                               rpy=" ".join(repr(float(x)) for x in rpy))
        ElementTree.SubElement(joint, "parent", link=parent)
        ElementTree.SubElement(joint, "child", link=name)
        links.add(name)
        joints[f"{name}_joint"] = joint
    return ElementTree.tostring(robot, encoding="unicode")


def _pose(element: ElementTree.Element | None) -> pin.SE3:
    xyz = _vector(None if element is None else element.get("xyz"))
    rpy = _vector(None if element is None else element.get("rpy"))
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)


def _write_pose(parent: ElementTree.Element, element: ElementTree.Element | None, placement: pin.SE3) -> None:
    if element is None:
        element = ElementTree.Element("origin")
        parent.insert(0, element)
    element.set("xyz", " ".join(repr(float(x)) for x in placement.translation))
    element.set("rpy", " ".join(repr(float(x)) for x in pin.rpy.matrixToRpy(placement.rotation)))


def turn_axes(text: str, rpy: Sequence[float], source: str = "<urdf string>") -> str:
    """The same model with every link's axes turned by R = rpy (rad, fixed x-y-z angles): a vector
    with coordinates c in a link's old axes has R c in its new ones. Joint origins become
    T X T^-1 (T the turn), joint axes R a, inertial, visual and collision origins T P, so that
    the kinematics and dynamics are unchanged but for the axes they are written in: the root's
    neutral pose is the old one turned by R^-1. A y-up model (x forward, z to the right) turned
    by rpy (pi/2, 0, 0) is z-up (x forward, y to the left), at a free-flyer's neutral pose too."""
    turn = _numbers(rpy, 3, "the axes' turn rpy", source)
    T = pin.SE3(pin.rpy.rpyToMatrix(*turn), np.zeros(3))
    robot = _parse(text, source)
    for joint in robot.findall("joint"):
        _write_pose(joint, joint.find("origin"), T * _pose(joint.find("origin")) * T.inverse())
        axis = joint.find("axis")
        if axis is not None:
            axis.set("xyz", " ".join(repr(float(x)) for x in T.rotation @ _vector(axis.get("xyz"))))
    for link in robot.findall("link"):
        for kind in ("inertial", "visual", "collision"):
            for element in link.findall(kind):
                _write_pose(element, element.find("origin"), T * _pose(element.find("origin")))
    return ElementTree.tostring(robot, encoding="unicode")
