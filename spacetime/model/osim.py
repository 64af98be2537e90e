"""OpenSim models (.osim, OpenSim 4 format) read into a Pinocchio model, without the opensim package.

What is read: bodies (mass, centre of mass, inertia about the centre of mass in the body frame),
the joints of the JointSet (PinJoint, SliderJoint, PlanarJoint, BallJoint, FreeJoint, WeldJoint and
CustomJoint whose transform axes are linear or constant functions of one coordinate each), their
PhysicalOffsetFrames, the coordinates (names, ranges, default values, locked and clamped flags) and
gravity. The ground is Pinocchio's universe.

Each OpenSim coordinate becomes one Pinocchio joint of one degree of freedom named after the
coordinate, with the coordinate's sign and units (rad, m): `Model.velocity_index("knee_angle_r")`
finds it. Bodies are frames named after the body. A WeldJoint adds its child's inertia to the
parent body's joint at the fixed placement, and the child stays a frame.

Order: Pinocchio's algorithms need each joint's subtree contiguous in q and v, so the coordinates
are in depth-first order from the ground (siblings in the file's order), and a joint that both
translates and rotates (PlanarJoint, FreeJoint, a CustomJoint) has its translations, which are in the
parent's offset frame (Simbody's convention), before its rotations: 2D_gait.osim's q is (pelvis_tx,
pelvis_ty, pelvis_tilt, hip_flexion_l, knee_angle_l, ankle_angle_l, hip_flexion_r, knee_angle_r,
ankle_angle_r, lumbar). `OsimModel.coordinates` gives each coordinate's index in q (and v).

Speeds: v is the rate of every coordinate. On a BallJoint and a FreeJoint OpenSim's coordinates are
body-fixed X-Y-Z angles too, but Simbody's speeds there are angular velocities, not the angles' rates:
the configurations agree, the velocities differ by the angles' kinematic map (qdot = N(q) u).

What is refused, in one line naming the element, its name, its path and its line in the file:
spline-coupled or otherwise nonlinear CustomJoint axes, a coordinate driving more than one axis,
constraints (ConstraintSet entries), wrapping surfaces, unknown joint types and frames, OpenSim 3
files.

Smooth contact: ContactSphere and ContactHalfSpace geometry (on a body or the ground) and the
SmoothSphereHalfSpaceForce elements between them are read as they are written (`OsimModel.contacts`:
names, bodies, locations, orientations, radii and the force's parameters, with OpenSim's defaults
for the parameters a file leaves out); `spacetime.model.smooth_contact.SmoothContactSet.from_osim`
turns them into forces on the model. A force whose socket names no sphere or half-space, or
geometry on a frame that is neither a body nor the ground, is refused in one line.

Muscles: each DeGrooteFregly2016Muscle of the ForceSet or the model's components is read
(`OsimModel.muscles`, `spacetime.model.muscles`): its parameters and its GeometryPath of PathPoint,
ConditionalPathPoint and MovingPathPoint (locations as Constant, LinearFunction, SimmSpline,
NaturalCubicSpline, PiecewiseLinearFunction or MultiplierFunction of them). Refused, naming the
file, muscle and element: wrapping on its path (a PathWrap), a path of another kind than
GeometryPath, another kind of path point or function, a path point on an unknown body, a
coordinate unknown to a ConditionalPathPoint or MovingPathPoint, a malformed spline. Other muscle
types (Thelen2003Muscle, Millard2012EquilibriumMuscle, ...), path springs, actuators and other
forces, markers, contact geometry other than spheres and half-spaces, controllers and probes are not read yet: they are skipped with
one logging.info line that lists them.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import pathlib
import xml.parsers.expat
from collections import Counter
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin

from spacetime.errors import ModelError
from spacetime.model.muscles import functions as osim_functions
from spacetime.model.muscles.definition import MuscleDefinition
from spacetime.model.muscles.degroote import DeGrooteFregly2016Muscle
from spacetime.model.muscles.paths import ConditionalPathPoint, MovingPathPoint, MusclePath, PathPoint

log = logging.getLogger(__name__)

OPENSIM_GRAVITY = (0.0, -9.80665, 0.0)  # OpenSim's default when a model gives no <gravity>
JOINT_TYPES = ("PinJoint", "SliderJoint", "PlanarJoint", "BallJoint", "FreeJoint", "WeldJoint", "CustomJoint")
# Parts of a model that are read later or not at all; skipped, and said so.
_SKIPPED_SETS = ("ForceSet", "MarkerSet", "ContactGeometrySet", "ControllerSet", "ProbeSet", "components")
# Read into OsimModel.contacts, so not skipped.
CONTACT_TYPES = ("ContactSphere", "ContactHalfSpace", "SmoothSphereHalfSpaceForce")
# SmoothSphereHalfSpaceForce's properties and OpenSim 4.6's defaults for them
# (SmoothSphereHalfSpaceForce::constructProperties).
SMOOTH_CONTACT_DEFAULTS = {"stiffness": 1.0, "dissipation": 0.0, "static_friction": 0.0, "dynamic_friction": 0.0,
                           "viscous_friction": 0.0, "transition_velocity": 0.01, "constant_contact_force": 1e-5,
                           "hertz_smoothing": 300.0, "hunt_crossley_smoothing": 50.0}
MUSCLE_TYPES = ("DeGrooteFregly2016Muscle",)
# DeGrooteFregly2016Muscle's properties that are numbers and flags, with their kinds
_MUSCLE_NUMBERS = ("max_isometric_force", "optimal_fiber_length", "tendon_slack_length", "pennation_angle_at_optimal",
                   "max_contraction_velocity", "activation_time_constant", "deactivation_time_constant",
                   "activation_dynamics_smoothing", "default_activation", "default_normalized_tendon_force",
                   "active_force_width_scale", "fiber_damping", "passive_fiber_strain_at_one_norm_force",
                   "tendon_strain_at_one_norm_force", "min_control", "max_control")
_MUSCLE_FLAGS = ("ignore_passive_fiber_force", "ignore_tendon_compliance", "ignore_activation_dynamics")


@dataclasses.dataclass(frozen=True)
class OsimCoordinate:
    """One OpenSim coordinate as read: its joint, kind, range, default and flags, and its index in q."""

    name: str
    joint: str
    motion: str  # "rotational" (rad) or "translational" (m)
    default: float
    range: tuple[float, float]
    clamped: bool
    locked: bool
    index: int  # in q and in v (every coordinate is one entry of both)


@dataclasses.dataclass(frozen=True)
class OsimContactGeometry:
    """A ContactSphere or ContactHalfSpace as written: its body ("ground" for the ground), its frame's
    location and body-fixed X-Y-Z orientation in that body, the sphere's radius (None for a
    half-space, which fills x > 0 of its frame), and 'file:line' of the element."""

    kind: str  # "ContactSphere" or "ContactHalfSpace"
    name: str
    body: str
    location: tuple[float, float, float]
    orientation: tuple[float, float, float]
    radius: float | None
    where: str


@dataclasses.dataclass(frozen=True)
class OsimSmoothContact:
    """A SmoothSphereHalfSpaceForce as written: its sphere and half-space, its parameters (every
    name of SMOOTH_CONTACT_DEFAULTS, the file's value or OpenSim's default), whether it applies
    force (<appliesForce>), its path in the model and 'file:line' of the element."""

    name: str
    path: str
    sphere: OsimContactGeometry
    half_space: OsimContactGeometry
    parameters: dict[str, float]
    applies_force: bool
    where: str


@dataclasses.dataclass(frozen=True)
class OsimModel:
    """What `read_osim` built: the Pinocchio model and what it knows of the file.

    The coordinates' ranges are the Pinocchio model's position limits; their defaults are the
    configuration `pinocchio.referenceConfigurations["default"]`. Locked coordinates are free in the
    Pinocchio model (a lock is a constraint): fix them with bounds. `skipped` lists, one entry per
    element, what the file has and the model does not (muscles, contact geometry, markers, ...).
    `contacts` are the file's SmoothSphereHalfSpaceForce elements with their geometry.
    """

    pinocchio: pin.Model
    source: str
    coordinates: tuple[OsimCoordinate, ...]
    skipped: tuple[str, ...]
    contacts: tuple[OsimSmoothContact, ...] = ()
    muscles: tuple[MuscleDefinition, ...] = ()
    text: str = ""  # the file's text (a results folder records it to rebuild the model)

    def coordinate(self, name: str) -> OsimCoordinate:
        """The coordinate named `name`, or ModelError listing them."""
        for coordinate in self.coordinates:
            if coordinate.name == name:
                return coordinate
        raise ModelError(f"{self.source}: no coordinate '{name}'; coordinates: "
                         f"{', '.join(c.name for c in self.coordinates)}")


class _Document:
    """The parsed XML and the line on which each element starts (ElementTree keeps no lines)."""

    def __init__(self, text: str, source: str):
        self.source = source
        self.text = text
        self.lines: dict[int, int] = {}
        self.root = self._parse(text)

    def _parse(self, text: str) -> ElementTree.Element:
        parser = xml.parsers.expat.ParserCreate()
        stack: list[ElementTree.Element] = []
        top: list[ElementTree.Element] = []

        def start(tag, attributes):
            element = ElementTree.Element(tag, attributes)
            self.lines[id(element)] = parser.CurrentLineNumber
            (stack[-1].append(element) if stack else top.append(element))
            stack.append(element)

        def end(tag):
            stack.pop()

        def characters(data):
            if stack:
                element = stack[-1]
                if len(element):  # text after a child: tail of that child, not needed here
                    return
                element.text = (element.text or "") + data

        def doctype(*args):
            raise ModelError(f"{self.source}:{parser.CurrentLineNumber}: a <!DOCTYPE> declaration is not accepted "
                             "in an .osim file (OpenSim writes none)")

        parser.StartElementHandler, parser.EndElementHandler = start, end
        parser.CharacterDataHandler, parser.StartDoctypeDeclHandler = characters, doctype
        try:
            parser.Parse(text, True)
        except xml.parsers.expat.ExpatError as exc:
            raise ModelError(f"{self.source}: malformed XML at line {exc.lineno}, column {exc.offset + 1}: "
                             f"{xml.parsers.expat.ErrorString(exc.code)}") from None
        return top[0]

    def where(self, element: ElementTree.Element) -> str:
        """'file:line' of an element."""
        return f"{self.source}:{self.lines.get(id(element), '?')}"


def _numbers(document: _Document, element: ElementTree.Element | None, tag: str, count: int,
                  default: tuple[float, ...] | None, owner: str) -> tuple[float, ...]:
    """`count` numbers from the text of `element`'s child `tag` (or `default` when it is absent)."""
    child = None if element is None else element.find(tag)
    if child is None or not (child.text or "").strip():
        if default is None:
            raise ModelError(f"{document.where(element)}: {owner} has no <{tag}> ({count} numbers required)")
        return default
    try:
        values = tuple(float(word) for word in child.text.split())
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ModelError(f"{document.where(child)}: {owner} <{tag}> must be {count} finite number{'s' * (count > 1)}, "
                         f"got '{child.text.strip()}'")
    return values


def _flag(element: ElementTree.Element, tag: str) -> bool:
    child = element.find(tag)
    return child is not None and (child.text or "").strip().lower() == "true"


def _rotation_xyz(angles: tuple[float, float, float]) -> np.ndarray:
    """OpenSim's frame orientation: body-fixed rotations about X, then the new Y, then the new Z."""
    return pin.utils.rotate("x", angles[0]) @ pin.utils.rotate("y", angles[1]) @ pin.utils.rotate("z", angles[2])


@dataclasses.dataclass(frozen=True)
class _Axis:
    """One elementary motion of a joint: rotation ("R") or translation ("P") along a unit axis of
    the joint's moving frame, `slope * coordinate + offset` (no coordinate: constant `offset`)."""

    kind: str
    axis: np.ndarray
    coordinate: str | None
    slope: float = 1.0
    offset: float = 0.0


_X, _Y, _Z = np.eye(3)


class _Reader:
    """One pass over one file: raises at the first unsupported element, or (strict=False) lists them all."""

    def __init__(self, document: _Document, strict: bool):
        self.document = document
        self.source = document.source
        self.strict = strict
        self.problems: list[str] = []

    def refuse(self, element: ElementTree.Element, message: str) -> None:
        line = f"{self.document.where(element)}: {message}"
        if self.strict:
            raise ModelError(line)
        self.problems.append(line)

    def fail(self, element: ElementTree.Element, message: str):
        """An error that leaves nothing to read further, in either mode."""
        raise ModelError(f"{self.document.where(element)}: {message}")

    # --- the model element ----------------------------------------------------------------------
    def read(self) -> OsimModel:
        root = self.document.root
        if root.tag != "OpenSimDocument":
            self.fail(root, f"not an OpenSim model: the root element is <{root.tag}>, not <OpenSimDocument>")
        version = root.get("Version", "")
        if not version.isdigit() or int(version) < 40000:
            self.fail(root, f"OpenSimDocument Version '{version}' is not the OpenSim 4 format (40000 or later): "
                      "open and save the model with OpenSim 4")
        model = root.find("Model")
        if model is None:
            self.fail(root, "OpenSimDocument has no <Model>")
        units = model.find("length_units")
        if units is not None and (units.text or "").strip() not in ("meters", ""):
            self.fail(units, f"Model length_units '{units.text.strip()}' are not meters")
        gravity = _numbers(self.document, model, "gravity", 3, OPENSIM_GRAVITY, "Model")
        skipped = self.skipped(model)
        for constraint in self.objects(model, "ConstraintSet"):
            self.refuse(constraint, f"{constraint.tag} '{constraint.get('name', '')}' "
                        f"(/constraintset/{constraint.get('name', '')}) is not supported (no constraints yet)")
        bodies = self.bodies(model)
        joints = [element for element in self.objects(model, "JointSet")]
        pinocchio_model, coordinates = self.build(model, bodies, joints)
        pinocchio_model.gravity = pin.Motion(np.array(gravity), np.zeros(3))
        contacts = self.contacts(model, bodies)
        muscles = self.muscles(model, set(bodies), coordinates)
        if self.problems:
            raise ModelError("\n".join(self.problems))
        return OsimModel(pinocchio_model, self.source, coordinates, skipped, contacts, muscles, self.document.text)

    def objects(self, model: ElementTree.Element, set_tag: str) -> list[ElementTree.Element]:
        found = model.find(set_tag)
        objects = None if found is None else found.find("objects")
        return [] if objects is None else list(objects)

    def skipped(self, model: ElementTree.Element) -> tuple[str, ...]:
        """The elements not read (yet), each as 'Type name', logged once as one line."""
        entries: list[str] = []
        for tag in _SKIPPED_SETS:
            elements = list(model.find(tag)) if tag == "components" and model.find(tag) is not None \
                else self.objects(model, tag)
            entries += [f"{element.tag} '{element.get('name', '')}'" for element in elements
                        if element.tag not in CONTACT_TYPES
                        and not (element.tag in MUSCLE_TYPES and _applies_force(element))]
        if entries:
            kinds = Counter(entry.split(" ", 1)[0] for entry in entries)
            log.info("%s: not read (other muscles, forces and contacts come in later items): %s", self.source,
                     ", ".join(f"{count} {kind}" for kind, count in kinds.items()))
        return tuple(entries)

    # --- smooth contact ---------------------------------------------------------------------------
    def contacts(self, model: ElementTree.Element, bodies: dict[str, pin.Inertia]) -> tuple[OsimSmoothContact, ...]:
        """The SmoothSphereHalfSpaceForce elements (in <components> and in the ForceSet) with the
        ContactSphere and ContactHalfSpace geometry their sockets name."""
        geometry: dict[str, OsimContactGeometry] = {}
        for element in self.objects(model, "ContactGeometrySet"):
            if element.tag in ("ContactSphere", "ContactHalfSpace"):
                read = self.contact_geometry(element, bodies)
                if read is not None:
                    geometry[read.name] = read
        known = [element.get("name", "") for element in self.objects(model, "ContactGeometrySet")]
        components = model.find("components")
        forces = [(element, f"/{element.get('name', '')}") for element in ([] if components is None else components)
                  if element.tag == "SmoothSphereHalfSpaceForce"]
        forces += [(element, f"/forceset/{element.get('name', '')}") for element in self.objects(model, "ForceSet")
                   if element.tag == "SmoothSphereHalfSpaceForce"]
        contacts, names, older = [], set(), []
        for element, path in forces:
            name = element.get("name", "")
            owner = f"SmoothSphereHalfSpaceForce '{name}' ({path})"
            if not name or name in names:
                self.refuse(element, f"{owner}: a contact force needs a name of its own")
                continue
            names.add(name)
            ends = []
            for socket, kind in (("socket_sphere", "ContactSphere"), ("socket_half_space", "ContactHalfSpace")):
                reference = (element.findtext(socket) or "").strip()
                # /contactgeometryset/NAME, as OpenSim 4 writes it, or a relative path to it
                parts = [part for part in reference.split("/") if part not in ("", "..", ".")]
                named = parts[-1] if parts and (len(parts) == 1 or parts[:-1] == ["contactgeometryset"]) else None
                target = geometry.get(named) if named else None
                if not reference:
                    self.refuse(element, f"{owner} has no <{socket}> (the {kind} it acts on)")
                elif target is None:
                    self.refuse(element, f"{owner} {socket} '{reference}' names no ContactSphere or ContactHalfSpace "
                                f"of the ContactGeometrySet; contact geometry: {', '.join(known) or 'none'}")
                elif target.kind != kind:
                    self.refuse(element, f"{owner} {socket} '{reference}' is a {target.kind}, not a {kind}")
                else:
                    ends.append(target)
                    continue
                break
            if len(ends) != 2:
                continue
            parameters = {key: _numbers(self.document, element, key, 1, (default,), owner)[0]
                          for key, default in SMOOTH_CONTACT_DEFAULTS.items()}
            if element.find("derivative_smoothing") is not None and element.find("constant_contact_force") is None:
                older.append(name)
            applies = (element.findtext("appliesForce") or "true").strip().lower() != "false"
            contacts.append(OsimSmoothContact(name, path, ends[0], ends[1], parameters, applies,
                                              self.document.where(element)))
        if older:
            log.info("%s: SmoothSphereHalfSpaceForce %s: <derivative_smoothing> is an older name, which OpenSim 4.6 "
                     "ignores: their constant_contact_force is OpenSim's default, %g N, as in OpenSim",
                     self.source, ", ".join(older), SMOOTH_CONTACT_DEFAULTS["constant_contact_force"])
        return tuple(contacts)

    def contact_geometry(self, element: ElementTree.Element,
                         bodies: dict[str, pin.Inertia]) -> OsimContactGeometry | None:
        name = element.get("name", "")
        owner = f"{element.tag} '{name}' (/contactgeometryset/{name})"
        frame = (element.findtext("socket_frame") or "").strip()
        parts = [part for part in frame.split("/") if part not in ("", "..")]
        if parts == ["ground"]:
            body = "ground"
        elif len(parts) == 2 and parts[0] == "bodyset" and parts[1] in bodies:
            body = parts[1]
        else:
            what = "has no <socket_frame>" if not frame else f"socket_frame '{frame}' is not the ground or a body " \
                "(/ground or /bodyset/NAME)"
            self.refuse(element, f"{owner} {what}; bodies: {', '.join(bodies) or 'none'}")
            return None
        location = _numbers(self.document, element, "location", 3, (0.0, 0.0, 0.0), owner)
        orientation = _numbers(self.document, element, "orientation", 3, (0.0, 0.0, 0.0), owner)
        radius = _numbers(self.document, element, "radius", 1, None, owner)[0] \
            if element.tag == "ContactSphere" else None
        return OsimContactGeometry(element.tag, name, body, location, orientation, radius, self.document.where(element))

    # --- bodies ---------------------------------------------------------------------------------
    def bodies(self, model: ElementTree.Element) -> dict[str, pin.Inertia]:
        inertias: dict[str, pin.Inertia] = {}
        for body in self.objects(model, "BodySet"):
            name = body.get("name", "")
            owner = f"Body '{name}' (/bodyset/{name})"
            if body.tag != "Body":
                self.refuse(body, f"{body.tag} '{name}' (/bodyset/{name}) is not supported (only Body)")
                continue
            for wrap in self.objects(body, "WrapObjectSet"):
                self.refuse(wrap, f"{wrap.tag} '{wrap.get('name', '')}' on {owner} is not supported "
                            "(no wrapping surfaces yet)")
            if name in inertias or name == "ground" or not name:
                self.fail(body, f"{owner}: a body needs a name of its own, not the ground's or another body's")
            mass = _numbers(self.document, body, "mass", 1, None, owner)[0]
            if mass < 0:
                self.fail(body, f"{owner} has a negative mass {mass} kg")
            center = np.array(_numbers(self.document, body, "mass_center", 3, (0.0, 0.0, 0.0), owner))
            ixx, iyy, izz, ixy, ixz, iyz = _numbers(self.document, body, "inertia", 6, (0.0,) * 6, owner)
            about_center = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            eigenvalues = np.linalg.eigvalsh(about_center)
            if eigenvalues.min() < -1e-12 * max(1.0, np.abs(eigenvalues).max()):
                self.fail(body.find("inertia"), f"{owner} inertia is not physical: not positive semi-definite "
                          f"(principal moments {', '.join(f'{e:.6g}' for e in eigenvalues)} kg m^2)")
            inertias[name] = pin.Inertia(mass, center, about_center)
        return inertias

    # --- joints ---------------------------------------------------------------------------------
    def frame(self, joint: ElementTree.Element, socket: str, owner: str,
              bodies: dict[str, pin.Inertia]) -> tuple[str, pin.SE3]:
        """The body (or "ground") that a joint's socket frame is fixed to, and the frame's placement in it."""
        element = joint.find(socket)
        reference = "" if element is None else (element.text or "").strip()
        if not reference:
            self.fail(joint, f"{owner} has no <{socket}>")
        frames = joint.find("frames")
        offsets = {frame.get("name", ""): frame for frame in ([] if frames is None else frames)}
        placement = pin.SE3.Identity()
        seen: set[str] = set()
        while True:
            name = reference.rstrip("/").split("/")[-1]
            if name in offsets and name not in seen and not reference.startswith("/"):
                seen.add(name)
                frame = offsets[name]
                if frame.tag != "PhysicalOffsetFrame":
                    self.fail(frame, f"{frame.tag} '{name}' of {owner} is not supported (only PhysicalOffsetFrame)")
                frame_owner = f"PhysicalOffsetFrame '{name}' of {owner}"
                translation = _numbers(self.document, frame, "translation", 3, (0.0, 0.0, 0.0), frame_owner)
                orientation = _numbers(self.document, frame, "orientation", 3, (0.0, 0.0, 0.0), frame_owner)
                placement = pin.SE3(_rotation_xyz(orientation), np.array(translation)) * placement
                parent = frame.find("socket_parent")
                reference = "" if parent is None else (parent.text or "").strip()
                if not reference:
                    self.fail(frame, f"{frame_owner} has no <socket_parent>")
                element, owner, socket = parent, frame_owner, "socket_parent"
                continue
            if name == "ground" or name in bodies:
                return name, placement
            self.fail(element, f"{owner} {socket} '{reference}' is not a frame of the joint, the ground or a "
                      f"body; frames: {', '.join(offsets) or 'none'}; bodies: {', '.join(bodies) or 'none'}")

    def coordinates(self, joint: ElementTree.Element, owner: str) -> list[ElementTree.Element]:
        found = joint.find("coordinates")
        return [] if found is None else [c for c in found if c.tag == "Coordinate"]

    def axes(self, joint: ElementTree.Element, owner: str, names: list[str]) -> list[_Axis]:
        """The joint's motion as a chain of elementary axes, in the order the chain applies them."""
        kind = joint.tag
        count = {"PinJoint": 1, "SliderJoint": 1, "PlanarJoint": 3, "BallJoint": 3, "FreeJoint": 6, "WeldJoint": 0}
        if kind in count:
            if len(names) != count[kind]:
                self.fail(joint, f"{owner} has {len(names)} coordinates; a {kind} has {count[kind]}")
            return {
                "PinJoint": lambda: [_Axis("R", _Z, names[0])],
                "SliderJoint": lambda: [_Axis("P", _X, names[0])],
                # Simbody's Planar: translation in the parent's offset frame, then rotation about z
                "PlanarJoint": lambda: [_Axis("P", _X, names[1]), _Axis("P", _Y, names[2]), _Axis("R", _Z, names[0])],
                # body-fixed X-Y-Z angles, as OpenSim's BallJoint coordinates
                "BallJoint": lambda: [_Axis("R", _X, names[0]), _Axis("R", _Y, names[1]), _Axis("R", _Z, names[2])],
                "FreeJoint": lambda: [_Axis("P", _X, names[3]), _Axis("P", _Y, names[4]), _Axis("P", _Z, names[5]),
                                      _Axis("R", _X, names[0]), _Axis("R", _Y, names[1]), _Axis("R", _Z, names[2])],
                "WeldJoint": lambda: [],
            }[kind]()
        if kind == "CustomJoint":
            return self.custom_axes(joint, owner, names)
        self.refuse(joint, f"{owner} is not supported (joint types: {', '.join(JOINT_TYPES)})")
        return []  # listing only (strict=False): read on as if welded

    def custom_axes(self, joint: ElementTree.Element, owner: str, names: list[str]) -> list[_Axis]:
        """A CustomJoint's SpatialTransform: Simbody's function-based mobilizer translates along
        its three translation axes in the parent's offset frame, then turns about the rotation
        axes in order, each about the frame the previous ones left (body-fixed)."""
        transform = joint.find("SpatialTransform")
        if transform is None:
            self.fail(joint, f"{owner} has no <SpatialTransform>")
        by_name = {axis.get("name", ""): axis for axis in transform if axis.tag == "TransformAxis"}
        rotations, translations, used = [], [], Counter()
        for kind, label, chain in (("R", "rotation", rotations), ("P", "translation", translations)):
            for number in (1, 2, 3):
                element = by_name.get(f"{label}{number}")
                if element is None:
                    continue
                where = f"{owner} {label} axis {number}"
                direction = np.array(_numbers(self.document, element, "axis", 3, None, where))
                if np.linalg.norm(direction) == 0:
                    self.fail(element, f"{where}: the axis is zero")
                direction = direction / np.linalg.norm(direction)
                coordinates = (element.findtext("coordinates") or "").split()
                function = self.function(element)
                if len(coordinates) > 1:
                    self.refuse(element, f"{where} depends on {len(coordinates)} coordinates "
                                f"({', '.join(coordinates)}); only one per axis is supported")
                    continue
                coordinate = coordinates[0] if coordinates else None
                if coordinate is not None and coordinate not in names:
                    self.fail(element, f"{where} names coordinate '{coordinate}', not one of the joint's "
                              f"({', '.join(names) or 'none'})")
                tag = "LinearFunction" if function is None and coordinate is not None else \
                    ("Constant" if function is None else function.tag)
                if tag == "LinearFunction":
                    if function is None:
                        slope, intercept = 1.0, 0.0
                    else:
                        slope, intercept = _numbers(self.document, function, "coefficients", 2, (1.0, 0.0), where)
                    if coordinate is None:  # a linear function of nothing is its intercept
                        chain.append(_Axis(kind, direction, None, 0.0, intercept))
                        continue
                    if slope == 0:
                        chain.append(_Axis(kind, direction, None, 0.0, intercept))
                        continue
                    if kind == "R" and abs(abs(slope) - 1) > 1e-12:
                        self.refuse(element, f"{where}: LinearFunction of {coordinate} with slope {slope} is not "
                                    "supported on a rotation axis (only slope 1 or -1)")
                        continue
                    used[coordinate] += 1
                    chain.append(_Axis(kind, direction, coordinate, slope, intercept))
                elif tag == "Constant":
                    value = 0.0 if function is None else \
                        _numbers(self.document, function, "value", 1, (0.0,), where)[0]
                    chain.append(_Axis(kind, direction, None, 0.0, value))
                else:
                    of = f" of {coordinate}" if coordinate else ""
                    self.refuse(function, f"{owner} coordinate function {tag}{of} on {label} axis {number} is "
                                "not supported (only linear and constant functions)")
        for coordinate, times in used.items():
            if times > 1:
                self.refuse(joint, f"{owner} coordinate {coordinate} drives {times} axes; a coordinate may drive "
                            "only one (coupled axes are not supported)")
        for coordinate in names:
            if coordinate not in used and not self.problems:
                self.refuse(joint, f"{owner} coordinate {coordinate} drives no axis of its SpatialTransform")
        return translations + rotations

    def function(self, axis: ElementTree.Element) -> ElementTree.Element | None:
        """The function of a TransformAxis (OpenSim 4: its only element child besides the two
        known ones; older files wrap it in <function>)."""
        wrapper = axis.find("function")
        children = [child for child in (axis if wrapper is None else wrapper)
                    if child.tag not in ("coordinates", "axis")]
        return children[0] if children else None

    def build(self, model: ElementTree.Element, bodies: dict[str, pin.Inertia],
              joints: list[ElementTree.Element]) -> tuple[pin.Model, tuple[OsimCoordinate, ...]]:
        robot = pin.Model()
        robot.name = model.get("name", "")
        # where each body is: its Pinocchio joint and its frame in that joint's frame
        attached: dict[str, tuple[int, pin.SE3, int]] = {"ground": (0, pin.SE3.Identity(), 0)}
        parsed = []
        children: dict[str, ElementTree.Element] = {}
        seen_coordinates: set[str] = set()
        for joint in joints:
            name = joint.get("name", "")
            owner = f"{joint.tag} '{name}' (/jointset/{name})"
            parent, parent_offset = self.frame(joint, "socket_parent_frame", owner, bodies)
            child, child_offset = self.frame(joint, "socket_child_frame", owner, bodies)
            if child == "ground":
                self.fail(joint, f"{owner} has the ground as its child frame (reversed joints are not supported)")
            if child in children:
                self.fail(joint, f"{owner}: body '{child}' is already the child of joint "
                          f"'{children[child].get('name', '')}' (closed loops are not supported)")
            children[child] = joint
            coordinate_elements = self.coordinates(joint, owner)
            names = [c.get("name", "") for c in coordinate_elements]
            for element, coordinate in zip(coordinate_elements, names):
                if not coordinate or coordinate in seen_coordinates:
                    self.fail(element, f"{owner}: coordinate '{coordinate}' needs a name of its own (coordinate "
                              "names are unique in a model)")
                seen_coordinates.add(coordinate)
            parsed.append((joint, owner, parent, parent_offset, child, child_offset, coordinate_elements,
                           self.axes(joint, owner, names)))
        coordinates: dict[str, OsimCoordinate] = {}
        defaults: dict[str, float] = {}
        # Depth first, children in the file's order: Pinocchio's algorithms (CRBA, Jacobians) need
        # each joint's subtree to be contiguous in v; a breadth-first or file order breaks them.
        order = _depth_first(parsed)
        placed = {entry[4] for entry in order} | {"ground"}
        for entry in parsed:
            if entry[2] not in placed:
                joint, owner, parent = entry[:3]
                self.fail(joint, f"{owner}: its parent body '{parent}' is not connected to the ground "
                          "(or the joints form a loop)")
        for ready in order:
            for joint, owner, parent, parent_offset, child, child_offset, elements, axes in (ready,):
                parent_joint, parent_in_joint, parent_frame = attached[parent]
                placement = parent_in_joint * parent_offset
                by_name = {element.get("name", ""): element for element in elements}
                for axis in axes:
                    if axis.coordinate is None:
                        placement = placement * _fixed(axis, axis.offset)
                        continue
                    if axis.offset:
                        placement = placement * _fixed(axis, axis.offset)
                    element = by_name[axis.coordinate]
                    coordinate = self.coordinate(element, joint, axis)
                    lower, upper = coordinate.range  # q is the coordinate; the slope is in the axis
                    index = robot.addJoint(parent_joint, _joint_model(axis), placement, coordinate.name,
                                           np.array([np.inf]), np.array([np.inf]), np.array([lower]),
                                           np.array([upper]))
                    parent_frame = robot.addJointFrame(index, parent_frame)
                    coordinates[coordinate.name] = dataclasses.replace(coordinate, index=robot.joints[index].idx_q)
                    defaults[coordinate.name] = coordinate.default
                    parent_joint, placement = index, pin.SE3.Identity()
                body_in_joint = placement * child_offset.inverse()
                robot.appendBodyToJoint(parent_joint, bodies[child], body_in_joint)
                frame = robot.addFrame(pin.Frame(child, parent_joint, parent_frame, body_in_joint, pin.FrameType.BODY))
                attached[child] = (parent_joint, body_in_joint, frame)
        for body in bodies:
            if body not in attached:
                self.refuse(model, f"Body '{body}' (/bodyset/{body}) is the child of no joint")
        q = np.zeros(robot.nq)
        for name, coordinate in coordinates.items():
            q[coordinate.index] = defaults[name]
        robot.referenceConfigurations["default"] = q
        locked = [c.name for c in coordinates.values() if c.locked]
        if locked:
            log.warning("%s: coordinates %s are locked in the file but free in this model (a lock is a "
                        "constraint): bound them to their defaults to hold them", self.source, ", ".join(locked))
        ordered = tuple(sorted(coordinates.values(), key=lambda c: c.index))
        return robot, ordered

    def coordinate(self, element: ElementTree.Element, joint: ElementTree.Element, axis: _Axis) -> OsimCoordinate:
        name = element.get("name", "")
        owner = f"Coordinate '{name}' of {joint.tag} '{joint.get('name', '')}'"
        default = _numbers(self.document, element, "default_value", 1, (0.0,), owner)[0]
        lower, upper = _numbers(self.document, element, "range", 2, (-math.inf, math.inf), owner)
        if lower > upper:
            self.fail(element, f"{owner} range {lower} {upper} has its lower end above its upper end")
        return OsimCoordinate(name=name, joint=joint.get("name", ""),
                              motion="rotational" if axis.kind == "R" else "translational",
                              default=default, range=(lower, upper), clamped=_flag(element, "clamped"),
                              locked=_flag(element, "locked"), index=-1)

    # --- muscles --------------------------------------------------------------------------------
    def muscles(self, model: ElementTree.Element, bodies: set[str],
                coordinates: tuple[OsimCoordinate, ...]) -> tuple[MuscleDefinition, ...]:
        """The DeGrooteFregly2016Muscles of the ForceSet and of the model's components."""
        components = model.find("components")
        elements = self.objects(model, "ForceSet") + ([] if components is None else list(components))
        ranges = {c.name: c.range for c in coordinates}
        read = []
        for element in elements:
            if element.tag not in MUSCLE_TYPES or not _applies_force(element):
                continue
            muscle = self.muscle(element, bodies, ranges)
            if muscle is not None:
                read.append(muscle)
        names = Counter(m.name for m in read)
        for name, count in names.items():
            if count > 1 or not name:
                self.fail(model, f"{count} muscles are named '{name}': each muscle needs a name of its own")
        return tuple(read)

    def muscle(self, element: ElementTree.Element, bodies: set[str],
               ranges: dict[str, tuple[float, float]]) -> MuscleDefinition | None:
        name = element.get("name", "")
        owner = f"{element.tag} '{name}'"
        values: dict[str, object] = {}
        for key in _MUSCLE_NUMBERS:
            if element.find(key) is not None:
                values[key] = _numbers(self.document, element, key, 1, None, owner)[0]
        for key in _MUSCLE_FLAGS:
            child = element.find(key)
            if child is not None:
                word = (child.text or "").strip().lower()
                if word not in ("true", "false"):
                    self.fail(child, f"{owner} <{key}> must be true or false, got '{word}'")
                values[key] = word == "true"
        mode = (element.findtext("tendon_compliance_dynamics_mode") or "explicit").strip()
        if mode not in ("explicit", "implicit"):
            self.fail(element.find("tendon_compliance_dynamics_mode"), f"{owner} tendon_compliance_dynamics_mode "
                      f"'{mode}' is not one of explicit, implicit")
        parameters = DeGrooteFregly2016Muscle(name=name, **values)
        self.check_muscle(element, owner, parameters)
        paths = [child for child in element if child.tag.endswith("GeometryPath") or child.tag.endswith("Path")]
        if not paths:
            self.fail(element, f"{owner} has no <GeometryPath>")
        path = paths[0]
        if path.tag != "GeometryPath":
            self.refuse(path, f"{path.tag} of {owner} is not supported (only GeometryPath)")
            return None
        for wrap in self.objects(path, "PathWrapSet"):
            self.refuse(wrap, f"{wrap.tag} '{wrap.get('name', '')}' on the path of {owner} is not supported "
                        "(no wrapping yet)")
        points = [self.path_point(point, owner, bodies, ranges) for point in self.objects(path, "PathPointSet")]
        points = [point for point in points if point is not None]
        if len(points) < 2 and not self.problems:
            self.fail(path, f"{owner} has {len(points)} path point{'s' * (len(points) != 1)}; a path needs two or more")
        return MuscleDefinition(name, parameters, MusclePath(tuple(points)))

    def check_muscle(self, element: ElementTree.Element, owner: str, p: DeGrooteFregly2016Muscle) -> None:
        """OpenSim's bounds on the parameters (DeGrooteFregly2016Muscle::extendFinalizeFromProperties)."""
        positive = ("max_isometric_force", "optimal_fiber_length", "tendon_slack_length", "max_contraction_velocity",
                    "activation_time_constant", "deactivation_time_constant", "activation_dynamics_smoothing",
                    "default_activation", "passive_fiber_strain_at_one_norm_force", "tendon_strain_at_one_norm_force")
        for key in positive:
            if not getattr(p, key) > 0:
                self.fail(element, f"{owner} {key} must be greater than zero, got {getattr(p, key)}")
        checks = (("fiber_damping", p.fiber_damping >= 0, "at least zero"),
                  ("active_force_width_scale", p.active_force_width_scale >= 1, "at least one"),
                  ("pennation_angle_at_optimal", 0 <= p.pennation_angle_at_optimal < math.pi / 2, "in [0, pi/2)"),
                  ("default_normalized_tendon_force", 0 <= p.default_normalized_tendon_force <= 5, "in [0, 5]"),
                  ("max_control", p.max_control >= p.min_control, "at least min_control"))
        for key, ok, accepted in checks:
            if not ok:
                self.fail(element, f"{owner} {key} must be {accepted}, got {getattr(p, key)}")

    def path_point(self, element: ElementTree.Element, owner: str, bodies: set[str],
                   ranges: dict[str, tuple[float, float]]):
        name = element.get("name", "")
        where = f"{element.tag} '{name}' of {owner}"
        if element.tag not in ("PathPoint", "ConditionalPathPoint", "MovingPathPoint"):
            self.refuse(element, f"{where} is not supported (PathPoint, ConditionalPathPoint, MovingPathPoint)")
            return None
        frame = (element.findtext("socket_parent_frame") or "").strip()
        body = frame.rstrip("/").split("/")[-1]
        if body not in bodies and body != "ground":
            self.fail(element, f"{where}: socket_parent_frame '{frame}' is not a body of the model "
                      f"(bodies: ground, {', '.join(sorted(bodies))})")

        def coordinate(tag: str) -> str:
            text = (element.findtext(tag) or "").strip()
            coordinate_name = text.rstrip("/").split("/")[-1]
            if coordinate_name not in ranges:
                self.fail(element.find(tag) if element.find(tag) is not None else element,
                          f"{where}: {tag} '{text}' is not a coordinate of the model "
                          f"(coordinates: {', '.join(ranges)})")
            return coordinate_name

        if element.tag == "MovingPathPoint":
            functions, names = [], []
            for axis in "xyz":
                location = element.find(f"{axis}_location")
                socket = (element.findtext(f"socket_{axis}_coordinate") or "").strip()
                names.append(coordinate(f"socket_{axis}_coordinate") if socket else None)
                if location is None:
                    functions.append(osim_functions.Constant(0.0))  # OpenSim's default
                    continue
                children = list(location)
                if len(children) != 1:
                    self.fail(location, f"{where} <{axis}_location> must hold one function, got {len(children)}")
                functions.append(self.location_function(children[0], f"{where} {axis}_location"))
            used = {n for n in names if n is not None}
            if len(used) > 1:
                self.fail(element, f"{where}: x, y and z locations depend on different coordinates "
                          f"({', '.join(sorted(used))}); OpenSim requires one coordinate")
            return MovingPathPoint(name, body, tuple(functions), tuple(names),
                                   tuple(None if n is None else ranges[n] for n in names))
        location = _numbers(self.document, element, "location", 3, (0.0, 0.0, 0.0), where)
        if element.tag == "ConditionalPathPoint":
            low, high = _numbers(self.document, element, "range", 2, (0.0, 0.0), where)
            if low > high:
                self.fail(element.find("range"), f"{where} range {low} {high} has its lower end above its upper end")
            return ConditionalPathPoint(name, body, location, coordinate("socket_coordinate"), (low, high))
        return PathPoint(name, body, location)

    def location_function(self, element: ElementTree.Element, where: str):
        """A MovingPathPoint's function of its coordinate, as `spacetime.model.muscles.functions` reads it."""
        tag = element.tag
        owner = f"{where} {tag}"
        if tag == "Constant":
            return osim_functions.Constant(_numbers(self.document, element, "value", 1, (0.0,), owner)[0])
        if tag == "LinearFunction":
            slope, intercept = _numbers(self.document, element, "coefficients", 2, (1.0, 0.0), owner)
            return osim_functions.LinearFunction(slope, intercept)
        if tag == "MultiplierFunction":
            wrapper = element.find("function")
            inner = [child for child in (element if wrapper is None else wrapper) if child.tag != "scale"]
            if len(inner) != 1:
                self.fail(element, f"{owner} must hold one function, got {len(inner)}")
            scale = _numbers(self.document, element, "scale", 1, (1.0,), owner)[0]
            return osim_functions.MultiplierFunction(self.location_function(inner[0], where), scale)
        if tag in ("SimmSpline", "NaturalCubicSpline", "PiecewiseLinearFunction"):
            knots = []
            for axis in ("x", "y"):
                child = element.find(axis)
                try:
                    knots.append(tuple(float(word) for word in (child.text or "").split()) if child is not None else ())
                except ValueError:
                    self.fail(child, f"{owner} <{axis}> must be numbers, got '{(child.text or '').strip()}'")
            kind = osim_functions.PiecewiseLinearFunction if tag == "PiecewiseLinearFunction" \
                else osim_functions.SimmSpline
            try:
                return kind(*knots)
            except ValueError as exc:
                self.fail(element, f"{owner} is malformed: {exc}")
        self.fail(element, f"{owner} is not supported (functions: {', '.join(osim_functions.FUNCTION_TYPES)})")


def _applies_force(element: ElementTree.Element) -> bool:
    """A Force's appliesForce flag (true unless the file says false)."""
    return (element.findtext("appliesForce") or "true").strip().lower() != "false"


def _depth_first(parsed: list[tuple]) -> list[tuple]:
    """The joints (entries whose [2] is the parent body and [4] the child) in depth-first order from
    the ground, siblings in the file's order; joints not reached from the ground are left out."""
    order: list[tuple] = []

    def visit(body: str) -> None:
        for entry in parsed:
            if entry[2] == body:
                order.append(entry)
                visit(entry[4])

    visit("ground")
    return order


def _fixed(axis: _Axis, value: float) -> pin.SE3:
    """The constant transform of an axis at a fixed value (a rotation in rad, a translation in m)."""
    if axis.kind == "R":
        return pin.SE3(pin.AngleAxis(value, axis.axis).matrix(), np.zeros(3))
    return pin.SE3(np.eye(3), value * axis.axis)


def _joint_model(axis: _Axis):
    """Pinocchio's one-degree-of-freedom joint whose q is the coordinate: slope -1 reverses a
    rotation axis; on a translation axis any slope scales it (Pinocchio's prismatic joint moves by
    q times its axis vector, unit or not)."""
    direction = axis.slope * axis.axis
    for unit, (revolute, prismatic) in zip(np.eye(3), ((pin.JointModelRX, pin.JointModelPX),
                                                       (pin.JointModelRY, pin.JointModelPY),
                                                       (pin.JointModelRZ, pin.JointModelPZ))):
        if np.array_equal(direction, unit):
            return revolute() if axis.kind == "R" else prismatic()
    if axis.kind == "R":
        return pin.JointModelRevoluteUnaligned(direction)
    return pin.JointModelPrismaticUnaligned(direction)


def _document(path: str | pathlib.Path) -> _Document:
    if isinstance(path, str) and path.lstrip().startswith("<"):  # the text itself (a results record's)
        return _Document(path, "<osim string>")
    path = pathlib.Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: no such OpenSim model file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(f"{path}: cannot be read as UTF-8 text ({exc})") from None
    return _Document(text, str(path))


def read_osim(path: str | pathlib.Path) -> OsimModel:
    """Read an OpenSim 4 model file (or its text) into a Pinocchio model (see the module's docstring for what
    is read and what is refused); ModelError in one line at the first unsupported element."""
    return _Reader(_document(path), strict=True).read()


def unsupported_elements(path: str | pathlib.Path) -> list[str]:
    """Every unsupported element of an OpenSim model file, one line each (empty: `read_osim` reads it).

    Errors that leave nothing to read further (a malformed file, a missing frame) still raise.
    """
    reader = _Reader(_document(path), strict=False)
    try:
        reader.read()
    except ModelError as exc:
        if not reader.problems:
            raise
        if str(exc) != "\n".join(reader.problems):  # an error that stopped the reading: the last line
            return [*reader.problems, str(exc)]
    return reader.problems
