"""Reading and checking URDF text before Pinocchio sees it, so that bad input gets a clear message."""

from __future__ import annotations

import logging
import math
import pathlib
import xml.etree.ElementTree as ET
import xml.parsers.expat

import numpy as np

from spacetime.errors import ModelError

log = logging.getLogger(__name__)

# Below this (kg m^2) a negative principal moment is rounding in a robot file, not a modelling error.
NEGATIVE_INERTIA_TOLERANCE = 1e-6

# Masses (kg), inertias (kg m^2), lengths (m) beyond this are typos; past about 1e100 the mass
# matrix overflows to infinity.
MAX_MAGNITUDE = 1e9

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


def read_urdf(path_or_xml: str | pathlib.Path) -> tuple[str, str]:
    """The URDF text and a label naming where it came from (the file, or "<urdf string>")."""
    if isinstance(path_or_xml, str) and path_or_xml.lstrip().startswith("<"):
        return path_or_xml, "<urdf string>"
    path = pathlib.Path(path_or_xml)
    if not path.is_file():
        raise ModelError(f"{path}: no such URDF file")
    try:
        return path.read_text(encoding="utf-8"), str(path)
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(f"{path}: cannot be read as UTF-8 text ({exc})") from None


class _Declaration(Exception):
    """A document type declaration, found while scanning (its kind and line)."""


def _refuse_declarations(text: str, source: str) -> None:
    """Refuse any <!DOCTYPE> (and with it any entity declaration) in one line.

    Python's parser would expand internal entities that urdfdom (TinyXML2) leaves alone, so the
    checks and Pinocchio would read two different robots; URDF has no use for a DTD.
    """
    scanner = xml.parsers.expat.ParserCreate()

    def found(kind):
        def handler(*args):
            raise _Declaration(kind, scanner.CurrentLineNumber)
        return handler

    scanner.StartDoctypeDeclHandler = found("a <!DOCTYPE> declaration")
    scanner.EntityDeclHandler = found("an <!ENTITY> declaration")
    try:
        scanner.Parse(text, True)
    except _Declaration as declaration:
        kind, line = declaration.args
        raise ModelError(f"{source}: line {line} has {kind}; URDF files must not declare a DTD or entities "
                         "(Pinocchio's parser would not expand them): remove it and write the values out") from None
    except xml.parsers.expat.ExpatError:
        pass  # reported by the parse below, with its position


def check_urdf(text: str, source: str, check_mimics: bool = False) -> ET.Element:
    """Parse and check a URDF; return its <robot> element or raise ModelError naming the fault.

    With `check_mimics`, also that every <mimic> can be followed (see `_check_mimics`); without,
    a <mimic> needs only a joint name and finite numbers (urdfdom reads it either way)."""
    _refuse_declarations(text, source)
    try:
        robot = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{source}: not well-formed XML ({exc})") from None
    if robot.tag != "robot":
        raise ModelError(f"{source}: the root element is <{robot.tag}>, a URDF needs <robot>")
    if not robot.get("name"):
        raise ModelError(f"{source}: <robot> has no name")
    links = _check_links(robot, source)
    materials = set()
    for material in robot.findall("material"):
        name = material.get("name")
        if name is None:
            raise ModelError(f"{source}: a top-level <material> has no name")
        if name in materials:
            raise ModelError(f"{source}: material '{name}' is declared twice")
        materials.add(name)
        if material.find("color") is None and material.find("texture") is None:
            raise ModelError(f"{source}: material '{name}' defines no <color rgba=...> or <texture filename=...>")
        _check_material(material, f"{source}: <material name='{name}'>")
    _check_joints(robot, links, source, check_mimics)
    return robot


def _check_links(robot: ET.Element, source: str) -> list[str]:
    names = []
    for link in robot.findall("link"):
        name = link.get("name")
        if not name:
            raise ModelError(f"{source}: a <link> has no name")
        if name in names:
            raise ModelError(f"{source}: link '{name}' is declared twice")
        names.append(name)
        inertial = link.find("inertial")
        if inertial is not None:
            _check_inertial(inertial, f"{source}: link '{name}'")
        for kind in ("visual", "collision"):
            for element in link.findall(kind):
                _check_geometry(element, f"{source}: link '{name}' <{kind}>")
    if not names:
        raise ModelError(f"{source}: the robot has no <link>")
    return names


SHAPES = ("box", "cylinder", "sphere", "mesh")


def _check_geometry(element: ET.Element, where: str) -> None:
    """A <visual> or <collision>: one shape with finite positive sizes, a named material with a
    colour of four finite numbers (what urdfdom would otherwise reject with C++ error lines)."""
    _check_origin(element, where)
    geometry = element.find("geometry")
    if geometry is None:
        raise ModelError(f"{where}: no <geometry>")
    shapes = list(geometry)
    if len(shapes) != 1 or shapes[0].tag not in SHAPES:
        found = ", ".join(f"<{shape.tag}>" for shape in shapes) or "nothing"
        raise ModelError(f"{where}: <geometry> must hold one of {', '.join(SHAPES)}; found {found}")
    shape = shapes[0]
    if shape.tag == "box":
        size = _vector(shape, "size", where)
        if not np.all(size > 0):
            raise ModelError(f"{where}: <box size='{shape.get('size')}'> needs three positive lengths (m)")
    elif shape.tag in ("cylinder", "sphere"):
        for attribute in ("radius", "length") if shape.tag == "cylinder" else ("radius",):
            if not _number(shape, attribute, where, bounded=True) > 0:
                raise ModelError(f"{where}: <{shape.tag} {attribute}='{shape.get(attribute)}'> must be positive (m)")
    else:
        filename = shape.get("filename")
        if not filename or not filename.strip():
            raise ModelError(f"{where}: <mesh> needs a filename")
        _vector(shape, "scale", where, optional=True)
    material = element.find("material")
    if material is not None:
        if material.get("name") is None:
            raise ModelError(f"{where}: <material> has no name")
        _check_material(material, where)


def _check_material(material: ET.Element, where: str) -> None:
    color = material.find("color")
    if color is not None:
        raw = color.get("rgba")
        try:
            rgba = [float(x) for x in (raw or "").split()]
        except ValueError:
            rgba = []
        if len(rgba) != 4 or not all(0 <= x <= 1 for x in rgba):
            raise ModelError(f"{where}: material '{material.get('name')}' <color rgba='{raw}'> is not four numbers "
                             "from 0 to 1 (red, green, blue, alpha)")


def _check_inertial(inertial: ET.Element, where: str) -> None:
    _check_origin(inertial, where)
    mass = inertial.find("mass")
    if mass is None:
        raise ModelError(f"{where}: <inertial> has no <mass>")
    m = _number(mass, "value", where, bounded=True)
    if m < 0:
        raise ModelError(f"{where}: mass {m} is negative")
    inertia = inertial.find("inertia")
    if inertia is None:
        raise ModelError(f"{where}: <inertial> has no <inertia>")
    i = {k: _number(inertia, k, where, bounded=True) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    matrix = np.array([[i["ixx"], i["ixy"], i["ixz"]],
                       [i["ixy"], i["iyy"], i["iyz"]],
                       [i["ixz"], i["iyz"], i["izz"]]])
    eigenvalues = np.linalg.eigvalsh(matrix)
    shown = np.array2string(eigenvalues, precision=4)
    # Shipped robots (example-robot-data among them) carry slightly unphysical inertias that
    # Pinocchio accepts: refuse only what is clearly wrong, and warn about the rest.
    if eigenvalues.min() < -NEGATIVE_INERTIA_TOLERANCE:
        raise ModelError(f"{where}: the inertia matrix is not positive semi-definite (eigenvalues {shown} kg m^2)")
    a, b, c = eigenvalues
    if a < 0 or a + b < c * (1 - 1e-6):
        log.warning("%s: inertia with principal moments %s kg m^2 is not that of a rigid body", where, shown)


def _check_joints(robot: ET.Element, links: list[str], source: str, check_mimics: bool = False) -> None:
    parent_of: dict[str, str] = {}
    names: set[str] = set()
    for joint in robot.findall("joint"):
        name = joint.get("name")
        if not name:
            raise ModelError(f"{source}: a <joint> has no name")
        if name in names:
            raise ModelError(f"{source}: joint '{name}' is declared twice")
        names.add(name)
        where = f"{source}: joint '{name}'"
        kind = joint.get("type")
        if kind not in JOINT_TYPES:
            raise ModelError(f"{where} has type '{kind}'; the URDF types are {', '.join(JOINT_TYPES)}")
        ends = {}
        for end in ("parent", "child"):
            element = joint.find(end)
            link = element.get("link") if element is not None else None
            if link is None:
                raise ModelError(f"{where}: no <{end} link=...>")
            if link not in links:
                raise ModelError(f"{where}: {end} link '{link}' is not declared")
            ends[end] = link
        if ends["child"] in parent_of:
            raise ModelError(f"{where}: link '{ends['child']}' already has parent "
                             f"'{parent_of[ends['child']]}'; a URDF is a tree")
        parent_of[ends["child"]] = ends["parent"]
        _check_origin(joint, where)
        axis = joint.find("axis")
        if axis is not None:
            xyz = _vector(axis, "xyz", where)
            if kind in ("revolute", "continuous", "prismatic") and np.linalg.norm(xyz) == 0:
                raise ModelError(f"{where}: the axis is zero")
        limit = joint.find("limit")
        if limit is None and kind in ("revolute", "prismatic"):
            raise ModelError(f"{where}: a {kind} joint needs <limit lower=... upper=... effort=... velocity=...>")
        if limit is not None and kind in ("revolute", "prismatic"):
            for attribute in ("effort", "velocity"):
                _number(limit, attribute, where)  # urdfdom requires both
        if limit is not None:
            lower = _number(limit, "lower", where, default=-math.inf)
            upper = _number(limit, "upper", where, default=math.inf)
            if kind in ("revolute", "prismatic") and lower > upper:
                raise ModelError(f"{where}: limit lower {lower} is above upper {upper}")
    _check_mimics(robot, source, check_mimics)
    roots = [link for link in links if link not in parent_of]
    if len(roots) != 1:
        raise ModelError(f"{source}: the links form {'no tree (a cycle)' if not roots else 'several trees'}; "
                         f"root links found: {roots or 'none'}")
    for link in links:  # every link must reach the root without revisiting a link
        seen = set()
        while link in parent_of:
            if link in seen:
                raise ModelError(f"{source}: the joints form a cycle through link '{link}'")
            seen.add(link)
            link = parent_of[link]


MIMIC_TYPES = ("revolute", "prismatic")


def _check_mimics(robot: ET.Element, source: str, followed: bool) -> None:
    """A <mimic> makes its joint follow another, q = multiplier q_other + offset: it must name a
    joint and give finite numbers; when it is to be `followed`, the other joint must exist and
    move on one coordinate (revolute or prismatic), and not mimic a third joint."""
    kinds = {joint.get("name"): joint.get("type") for joint in robot.findall("joint")}
    mimicked = {}
    for joint in robot.findall("joint"):
        mimic = joint.find("mimic")
        if mimic is None:
            continue
        name, where = joint.get("name"), f"{source}: joint '{joint.get('name')}'"
        other = mimic.get("joint")
        if not other:
            raise ModelError(f"{where}: <mimic> names no joint (joint=...)")
        for attribute in ("multiplier", "offset"):
            _number(mimic, attribute, where, default=0.0)
        if not followed or joint.get("type") == "fixed":  # a fixed joint does not move: nothing to follow
            continue
        if other == name or other not in kinds:
            raise ModelError(f"{where}: <mimic joint='{other}'> must name another joint of the robot; joints: "
                             f"{', '.join(n for n in kinds if n != name)}")
        for joint_name, kind in ((name, kinds[name]), (other, kinds[other])):
            if kind not in MIMIC_TYPES:
                raise ModelError(f"{where} mimics '{other}': joint '{joint_name}' is {kind}; mimic joints and the "
                                 f"joints they follow must be {' or '.join(MIMIC_TYPES)} (one coordinate each)")
        mimicked[name] = other
    for name, other in mimicked.items():
        if other in mimicked:
            raise ModelError(f"{source}: joint '{name}' mimics '{other}', which mimics '{mimicked[other]}'; a joint "
                             f"can only follow a joint that mimics none: make '{name}' mimic '{mimicked[other]}'")


def mimic_joints(robot: ET.Element) -> dict[str, str]:
    """The joints that mimic another (name -> the joint it follows), of a checked <robot>."""
    return {joint.get("name"): joint.find("mimic").get("joint") for joint in robot.findall("joint")
            if joint.find("mimic") is not None and joint.get("type") != "fixed"}


def _check_origin(element: ET.Element, where: str) -> None:
    origin = element.find("origin")
    if origin is not None:
        _vector(origin, "xyz", where, optional=True)
        _vector(origin, "rpy", where, optional=True)


def _number(element: ET.Element, attribute: str, where: str, default: float | None = None,
            bounded: bool = False) -> float:
    raw = element.get(attribute)
    if raw is None:
        if default is None:
            raise ModelError(f"{where}: <{element.tag}> has no {attribute}")
        return default
    try:
        value = float(raw)
    except ValueError:
        raise ModelError(f"{where}: <{element.tag} {attribute}='{raw}'> is not a number") from None
    if not math.isfinite(value):
        raise ModelError(f"{where}: <{element.tag} {attribute}='{raw}'> is not finite")
    if bounded and abs(value) > MAX_MAGNITUDE:
        raise ModelError(f"{where}: <{element.tag} {attribute}='{raw}'> is beyond {MAX_MAGNITUDE:g} in magnitude "
                         "(SI units: kg, m, kg m^2)")
    return value


def _vector(element: ET.Element, attribute: str, where: str, optional: bool = False) -> np.ndarray:
    raw = element.get(attribute)
    if raw is None:
        if optional:
            return np.zeros(3)
        raise ModelError(f"{where}: <{element.tag}> has no {attribute}")
    try:
        values = np.array([float(x) for x in raw.split()])
    except ValueError:
        raise ModelError(f"{where}: <{element.tag} {attribute}='{raw}'> is not three numbers") from None
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise ModelError(f"{where}: <{element.tag} {attribute}='{raw}'> is not three finite numbers")
    if np.abs(values).max() > MAX_MAGNITUDE:
        raise ModelError(f"{where}: <{element.tag} {attribute}='{raw}'> is beyond {MAX_MAGNITUDE:g} in magnitude "
                         "(SI units: m, rad)")
    return values
