"""What a view draws of a model's bodies: its visual elements, each fixed to a joint of the
Pinocchio model with a placement in that joint's frame.

From a URDF (`urdf_visuals`): every `<visual>` of every link, in the order of the model's body
frames as Pinocchio's geometry loader lists them (boxes, cylinders, spheres, capsules, and meshes
through `spacetime.views.meshes`, scaled as `<mesh scale>` says),
its `<origin>` in the link's frame, its colour from its `<material>` (inline, or named at the
robot's top level). The link's frame is Pinocchio's body frame of that name, so links merged by
fixed joints ride on the joint they were merged into. A mesh whose file cannot be found or read
is drawn as a simple shape: the box with the link's inertia (`inertia_box`) where the link has a
mass, else a small sphere at the link's origin; one warning line names the file and the link.

Without a URDF (an OpenSim model, `Model.from_osim`, ships no mesh files here): a stick figure
(`stick_figure`), a sphere at each joint (but a prismatic one) and a cylinder from each joint to
each child joint, and for a body without children, to twice its centre of mass.
"""

from __future__ import annotations

import logging
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from spacetime.views.meshes import Mesh, load, resolve, search_folders

log = logging.getLogger(__name__)

GREY = (0.9, 0.9, 0.9, 1.0)  # a visual without a colour of its own (as Pinocchio draws it)
MISSING = (0.9, 0.55, 0.2, 0.6)  # a link whose mesh is missing: its simple shape, see-through orange
STICK_RADIUS = 0.015  # m, a stick figure's segments
JOINT_RADIUS = 0.025  # m, a stick figure's joints
SMALL_SPHERE = 0.02  # m, a massless link whose mesh is missing


@dataclass(frozen=True, eq=False)
class Visual:
    """One visual element: `shape` "box" (size: full sides), "sphere" (radius), "cylinder" or
    "capsule" (radius, length, along z) or "mesh" (size: the scale per axis) with its `mesh`; `placement`
    (4 x 4) in the frame of Pinocchio joint `joint`; `missing` is the mesh file name a simple shape
    stands in for ("" otherwise)."""

    name: str
    link: str
    joint: int
    placement: np.ndarray
    shape: str
    size: tuple[float, ...]
    color: tuple[float, float, float, float]
    mesh: Mesh | None = None
    missing: str = ""


def visuals(model) -> list[Visual]:
    """The visual elements of a `Model`: its URDF's, or a stick figure for a model without one or
    whose URDF has no <visual> (a bare pendulum: nothing else would be drawn)."""
    if model.urdf is None:
        return stick_figure(model.pinocchio)
    return urdf_visuals(model.pinocchio, model.urdf, model.package_dirs, model.source) or stick_figure(model.pinocchio)


def placements(pin_model, elements: list[Visual], configurations: np.ndarray) -> np.ndarray:
    """World placements (frames, elements, 4, 4) of the elements at each configuration."""
    import pinocchio as pin

    data = pin_model.createData()
    out = np.zeros((len(configurations), len(elements), 4, 4))
    for k, q in enumerate(configurations):
        pin.forwardKinematics(pin_model, data, q)
        out[k] = [data.oMi[v.joint].homogeneous @ v.placement for v in elements]
    return out


def _numbers(text: str | None, count: int, default: tuple[float, ...]) -> tuple[float, ...]:
    if text is None:
        return default
    values = tuple(float(x) for x in text.split())
    if len(values) != count:
        raise ValueError(f"{text!r} is not {count} numbers")
    return values


def origin_matrix(element) -> np.ndarray:
    """An `<origin xyz rpy>` (or its absence) as a 4 x 4 matrix; rpy: roll about x, then pitch
    about y, then yaw about z, all about fixed axes (URDF's convention: R = Rz Ry Rx)."""
    matrix = np.eye(4)
    if element is None:
        return matrix
    x, y, z = _numbers(element.get("xyz"), 3, (0.0, 0.0, 0.0))
    roll, pitch, yaw = _numbers(element.get("rpy"), 3, (0.0, 0.0, 0.0))
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    matrix[:3, :3] = rz @ ry @ rx
    matrix[:3, 3] = (x, y, z)
    return matrix


def urdf_visuals(pin_model, urdf: str, package_dirs=(), source: str = "model") -> list[Visual]:
    """The `<visual>` elements of a URDF, on the joints of `pin_model` (built from that URDF)."""
    import pinocchio as pin

    robot = ET.fromstring(urdf)
    colors = {m.get("name"): _rgba(m) for m in robot.findall("material") if _rgba(m) is not None}
    folders = search_folders(package_dirs)
    out, links = [], []
    for link in robot.findall("link"):
        if not link.findall("visual"):
            continue
        frame_id = pin_model.getFrameId(link.get("name"), pin.FrameType.BODY)
        if frame_id >= len(pin_model.frames):  # a link Pinocchio did not keep: nothing to fix it to
            log.warning("%s: link '%s' has no body frame in the model; its visuals are not drawn", source,
                        link.get("name"))
            continue
        links.append((frame_id, link))
    # In the order of the model's body frames (the tree, depth first), as Pinocchio's geometry
    # loader lists them: the scene's element numbers do not depend on the file's order of links.
    for frame_id, link in sorted(links, key=lambda pair: pair[0]):
        name = link.get("name")
        visual_elements = link.findall("visual")
        frame = pin_model.frames[frame_id]
        in_joint = frame.placement.homogeneous
        for k, visual in enumerate(visual_elements):
            element_name = f"{name}_{k}"  # as Pinocchio names its geometry objects
            material = visual.find("material")
            color = None
            if material is not None:
                color = _rgba(material) or colors.get(material.get("name"))
            color = color or GREY
            geometry = visual.find("geometry")
            shape = geometry[0] if geometry is not None and len(geometry) else None
            out.append(_element(shape, element_name, link, frame.parentJoint, in_joint,
                                origin_matrix(visual.find("origin")), color, folders, source))
    return out


def _rgba(material) -> tuple[float, float, float, float] | None:
    color = material.find("color")
    if color is None or color.get("rgba") is None:
        return None
    return tuple(float(x) for x in color.get("rgba").split())


def _element(shape, name, link, joint, in_joint, origin, color, folders, source) -> Visual:
    """One visual element; `in_joint` is the link's placement in its joint's frame, `origin` the visual's in the link's."""
    link_name, placement = link.get("name"), in_joint @ origin
    tag = None if shape is None else shape.tag
    if tag == "box":
        return Visual(name, link_name, joint, placement, "box", _numbers(shape.get("size"), 3, (0.1, 0.1, 0.1)), color)
    if tag == "sphere":
        return Visual(name, link_name, joint, placement, "sphere", (float(shape.get("radius", 0.05)),), color)
    if tag in ("cylinder", "capsule"):  # a capsule (Pinocchio's URDF extension): a cylinder with round ends
        return Visual(name, link_name, joint, placement, tag,
                      (float(shape.get("radius", 0.05)), float(shape.get("length", 0.1))), color)
    filename = "" if shape is None else shape.get("filename", "")
    if tag == "mesh":
        scale = _numbers(shape.get("scale"), 3, (1.0, 1.0, 1.0))
        path = resolve(filename, folders)
        if path is None:
            why = f"mesh {filename} not found"
        else:
            try:
                return Visual(name, link_name, joint, placement, "mesh", scale, color, load(path))
            except Exception as exc:  # noqa: BLE001  a file that does not read is a missing mesh, never a crash
                why = f"mesh {filename} unreadable: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
    else:
        why = f"<{tag}> is not a shape drawn here" if tag is not None else "a visual without a geometry"
    missing = filename or (f"<{tag}>" if tag else "")
    log.warning("%s: link '%s': %s; drawn as a simple shape", source, link_name, why)
    box = inertia_box(link)
    if box is None:
        return Visual(name, link_name, joint, placement, "sphere", (SMALL_SPHERE,), MISSING, missing=missing)
    centre, sides = box  # at the link's centre of mass, along its principal axes (not at the visual's origin)
    return Visual(name, link_name, joint, in_joint @ centre, "box", sides, MISSING, missing=missing)


def inertia_box(link) -> tuple[np.ndarray, tuple[float, float, float]] | None:
    """The box of uniform density with the link's mass and rotational inertia (about its centre of
    mass): (its placement in the link's frame, its full sides), or None for a massless link.
    For sides a, b, c along the principal axes, I1 = m (b^2 + c^2) / 12 and so on, so
    a^2 = 6 (I2 + I3 - I1) / m."""
    inertial = link.find("inertial")
    if inertial is None or inertial.find("mass") is None:
        return None
    mass = float(inertial.find("mass").get("value", 0.0))
    if not mass > 0:
        return None
    element = inertial.find("inertia")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    ixx, ixy, ixz, iyy, iyz, izz = (float(element.get(k, 0.0)) if element is not None else 0.0 for k in keys)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    principal, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    total = principal.sum()
    sides = tuple(float(math.sqrt(max(6 * (total - 2 * p) / mass, 0.0)) or 0.01) for p in principal)
    placement = origin_matrix(inertial.find("origin"))
    box = np.eye(4)
    box[:3, :3] = axes
    return placement @ box, sides


def stick_figure(pin_model) -> list[Visual]:
    """Spheres at the joints and cylinders (along z, as URDF's) between a joint and each of its
    children, or to twice the centre of mass of a body without children."""
    children: dict[int, list[int]] = {}
    for j in range(1, pin_model.njoints):
        children.setdefault(pin_model.parents[j], []).append(j)
    out = []
    for j in range(1, pin_model.njoints):
        name = pin_model.names[j]
        if "P" not in pin_model.joints[j].shortname().removeprefix("JointModel")[:1]:  # no ball on a slider
            out.append(Visual(f"{name}_joint", name, j, np.eye(4), "sphere", (JOINT_RADIUS,), GREY))
        ends = [pin_model.jointPlacements[c].translation for c in children.get(j, [])]
        if not ends:
            com = np.asarray(pin_model.inertias[j].lever, dtype=float)
            ends = [2 * com] if np.linalg.norm(com) > 1e-3 else []
        for k, end in enumerate(ends):
            length = float(np.linalg.norm(end))
            if length < 1e-6:
                continue
            out.append(Visual(f"{name}_{k}", name, j, _segment(np.asarray(end, dtype=float)), "cylinder",
                              (STICK_RADIUS, length), (0.55, 0.6, 0.7, 1.0)))
    return out


def _segment(end: np.ndarray) -> np.ndarray:
    """The placement of a z-axis cylinder from the origin to `end`: centred, z along `end`."""
    z = end / np.linalg.norm(end)
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    matrix = np.eye(4)
    matrix[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    matrix[:3, 3] = end / 2
    return matrix
