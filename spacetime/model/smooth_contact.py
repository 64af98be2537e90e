"""Smooth sphere-floor contact (OpenSim's SmoothSphereHalfSpaceForce) as forces on a model, from (q, v).

A contact is a sphere fixed on a frame of the model pressing into a half-space (a floor) fixed on
another frame, usually the world. The force law is the one of Serrancoli et al. (2019, IEEE TNSRE,
"Subject-exoskeleton contact model calibration leads to accurate interaction force predictions"),
as OpenSim 4.6 computes it (Simbody's SmoothSphereHalfSpaceForce):

- indentation d = r - (distance of the sphere's centre from the plane, outward positive);
- Hertz normal force, smoothed so that it and its derivatives exist everywhere:
  fh = 4/3 k sqrt(r k) (d^2 + cf)^(3/4) (1 + tanh(bd d)) / 2 with k = E^(2/3) / 2 (two materials of
  plane-strain modulus E, Sherman et al. 2011), cf the constant contact force, bd the Hertz smoothing;
- Hunt-Crossley dissipation: fn = fh (1 + 3/2 c vn) (1 + tanh(bv (vn + 2/(3 c)))) / 2, vn the rate of
  indentation, c the dissipation, bv the Hunt-Crossley smoothing (no cut-off term when c = 0);
- friction against the tangential slip velocity vt, smoothed through vs = sqrt(|vt|^2 + cf):
  ff = fn (min(vs/vt0, 1) (ud + 2 (us - ud) / (1 + (vs/vt0)^2)) + uv vs), along -vt/vs, with static,
  dynamic and viscous coefficients us, ud, uv and the transition velocity vt0;
- applied at the point midway between the sphere's surface and the plane, along the normal, with
  its velocity the velocity of that point on the sphere's body less that on the half-space's body.

The force on the sphere's body is (fn n_out - ff vt/vs) (n_out the plane's outward normal), and the
half-space's body receives the opposite. Each contact's Functions take (q, v) and give the force on
the sphere's body in world axes, the point of application, the moment about the sphere frame's
origin (what OpenSim's getRecordValues reports as the sphere's torque), the indentation, and the
generalized forces on the model, J^T w summed over both bodies (J the frame Jacobian in world-aligned
axes at each frame's origin, w the wrench there), so that M a + h = tau + generalized_force.

`SmoothContactSet.from_osim(path)` reads an OpenSim model's contacts; on any other model (URDF),
give `SmoothContact` objects, each a `ContactSphere` against a `ContactHalfSpace`
(`ContactHalfSpace.floor()`).
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from collections.abc import Sequence

import casadi
import numpy as np

from spacetime.errors import ModelError
from spacetime.model.model import Model
from spacetime.model.osim import SMOOTH_CONTACT_DEFAULTS as OPENSIM_DEFAULTS  # the reader's defaults, one list

WORLD = "universe"  # Pinocchio's world frame; OpenSim's ground
_UNLOADED = 1e-9  # N: below this normal force a foot's centre of pressure is not defined


def _finite_vector(value, size: int, what: str) -> tuple[float, ...]:
    try:
        array = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        array = np.zeros(0)
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise ModelError(f"{what} must be {size} finite numbers, got {value!r}")
    return tuple(float(x) for x in array)


@dataclasses.dataclass(frozen=True)
class SmoothContactParameters:
    """The parameters of OpenSim's SmoothSphereHalfSpaceForce, with OpenSim's defaults and units.

    stiffness: plane-strain modulus E (N/m^2); dissipation: Hunt-Crossley c (s/m); static, dynamic and
    viscous friction (viscous in s/m); transition_velocity (m/s) between static and dynamic friction;
    constant_contact_force: the cf that keeps the force and its derivatives non-zero (it enters as
    m^2 under the square root of the indentation and as (m/s)^2 under that of the slip speed);
    hertz_smoothing (1/m) and hunt_crossley_smoothing (s/m): the tanh steepnesses.
    """

    stiffness: float = OPENSIM_DEFAULTS["stiffness"]
    dissipation: float = OPENSIM_DEFAULTS["dissipation"]
    static_friction: float = OPENSIM_DEFAULTS["static_friction"]
    dynamic_friction: float = OPENSIM_DEFAULTS["dynamic_friction"]
    viscous_friction: float = OPENSIM_DEFAULTS["viscous_friction"]
    transition_velocity: float = OPENSIM_DEFAULTS["transition_velocity"]
    constant_contact_force: float = OPENSIM_DEFAULTS["constant_contact_force"]
    hertz_smoothing: float = OPENSIM_DEFAULTS["hertz_smoothing"]
    hunt_crossley_smoothing: float = OPENSIM_DEFAULTS["hunt_crossley_smoothing"]

    # what each parameter must be: (positive, not negative)
    _RULES = {"stiffness": "positive", "dissipation": "non-negative", "static_friction": "non-negative",
              "dynamic_friction": "non-negative", "viscous_friction": "non-negative",
              "transition_velocity": "positive", "constant_contact_force": "positive",
              "hertz_smoothing": "positive", "hunt_crossley_smoothing": "positive"}

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            rule = self._RULES[field.name]
            try:
                number = float(value)
            except (TypeError, ValueError):
                number = math.nan
            if not math.isfinite(number) or (number <= 0 if rule == "positive" else number < 0):
                raise ModelError(f"smooth contact parameter {field.name} must be a {rule} finite number, "
                                 f"got {value!r}")
            object.__setattr__(self, field.name, number)

    def as_dict(self) -> dict[str, float]:
        return {field.name: getattr(self, field.name) for field in dataclasses.fields(self)}


@dataclasses.dataclass(frozen=True)
class ContactSphere:
    """A sphere of `radius` (m) centred at `location` (m) in the frame named `frame` of the model."""

    name: str
    frame: str
    radius: float
    location: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        try:
            radius = math.nan if isinstance(self.radius, bool) else float(self.radius)
        except (TypeError, ValueError):
            radius = math.nan
        if not (math.isfinite(radius) and radius > 0):
            raise ModelError(f"ContactSphere '{self.name}': radius must be a positive finite number (m), "
                             f"got {self.radius!r}")
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "location", _finite_vector(self.location, 3, f"ContactSphere '{self.name}' location"))


@dataclasses.dataclass(frozen=True)
class ContactHalfSpace:
    """A half-space: everything on the +x side of a plane frame placed in the model's frame `frame`
    at `location` with rotation `rotation` (3 x 3, its columns the plane frame's axes), OpenSim's
    ContactHalfSpace convention. Its outward normal (towards the spheres) is the plane frame's -x."""

    name: str
    frame: str = WORLD
    location: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[tuple[float, float, float], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

    def __post_init__(self):
        object.__setattr__(self, "location", _finite_vector(self.location, 3, f"ContactHalfSpace '{self.name}' location"))
        flat = _finite_vector(self.rotation, 9, f"ContactHalfSpace '{self.name}' rotation (3 x 3)")
        R = np.array(flat).reshape(3, 3)
        if not (np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0):
            raise ModelError(f"ContactHalfSpace '{self.name}' rotation is not a rotation matrix (orthonormal, "
                             f"determinant 1): {R.tolist()}")
        object.__setattr__(self, "rotation", tuple(tuple(row) for row in R.tolist()))

    @classmethod
    def floor(cls, name: str = "floor", up: Sequence[float] = (0.0, 0.0, 1.0), height: float = 0.0,
              frame: str = WORLD) -> ContactHalfSpace:
        """A floor whose surface is the plane at `height` along the unit direction `up` (z up by
        default, spacetime's convention; OpenSim's models have y up), solid below it."""
        up = np.array(_finite_vector(up, 3, f"ContactHalfSpace '{name}' up"))
        if np.linalg.norm(up) == 0:
            raise ModelError(f"ContactHalfSpace '{name}': up must not be zero")
        up = up / np.linalg.norm(up)
        x = -up  # into the solid
        helper = np.eye(3)[np.argmin(np.abs(x))]
        y = np.cross(helper, x)
        y /= np.linalg.norm(y)
        R = np.column_stack([x, y, np.cross(x, y)])
        return cls(name, frame, tuple(float(height) * up), tuple(map(tuple, R)))

    @classmethod
    def from_orientation(cls, name: str, frame: str, location: Sequence[float],
                         orientation: Sequence[float]) -> ContactHalfSpace:
        """OpenSim's form: `orientation` as body-fixed X-Y-Z rotation angles (rad)."""
        a, b, c = _finite_vector(orientation, 3, f"ContactHalfSpace '{name}' orientation")
        R = _rotation("x", a) @ _rotation("y", b) @ _rotation("z", c)
        return cls(name, frame, tuple(location), tuple(map(tuple, R)))

    @property
    def normal(self) -> np.ndarray:
        """The outward normal in `frame`'s axes (towards the side the spheres are on)."""
        return -np.array(self.rotation)[:, 0]


def _rotation(axis: str, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]), "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


@dataclasses.dataclass(frozen=True)
class SmoothContact:
    """One sphere against one half-space with the force law's parameters."""

    name: str
    sphere: ContactSphere
    half_space: ContactHalfSpace
    parameters: SmoothContactParameters = SmoothContactParameters()

    def __post_init__(self):
        for field, kind in (("sphere", ContactSphere), ("half_space", ContactHalfSpace),
                            ("parameters", SmoothContactParameters)):
            if not isinstance(getattr(self, field), kind):
                raise ModelError(f"SmoothContact '{self.name}': {field} must be a {kind.__name__}, got "
                                 f"{type(getattr(self, field)).__name__}")


def contact_force_law(parameters: SmoothContactParameters, radius: float, indentation, normal_velocity,
                      slip_velocity):
    """The force law alone: (normal force fn, friction force vector) from the indentation (m), its
    rate (m/s, positive going in) and the tangential slip velocity (3, world axes) of the sphere's
    contact point relative to the half-space. The friction vector opposes the slip: the force on
    the sphere is fn n_out + friction. Takes numbers (the friction then comes back as a casadi.DM)
    or CasADi expressions."""
    p = parameters
    k = 0.5 * p.stiffness ** (2.0 / 3.0)
    # written as Simbody writes it, so that the two agree to rounding
    hertz = (4.0 / 3.0) * k * math.sqrt(radius * k) * casadi.sqrt(indentation ** 2 + p.constant_contact_force) ** 1.5
    hertz = hertz * (0.5 + 0.5 * casadi.tanh(p.hertz_smoothing * indentation))
    normal = hertz * (1.0 + 1.5 * p.dissipation * normal_velocity)
    if p.dissipation > 0:  # with c = 0 the cut-off sits at -infinity: its factor is one
        normal = normal * (0.5 + 0.5 * casadi.tanh(p.hunt_crossley_smoothing
                                                   * (normal_velocity + 2.0 / (3.0 * p.dissipation))))
    slip = casadi.sqrt(casadi.sumsqr(slip_velocity) + p.constant_contact_force)
    ratio = slip / p.transition_velocity
    coefficient = casadi.fmin(ratio, 1.0) * (p.dynamic_friction + 2 * (p.static_friction - p.dynamic_friction)
                                             / (1 + ratio ** 2)) + p.viscous_friction * slip
    return normal, -normal * coefficient * slip_velocity / slip


class SmoothContactSet:
    """The smooth contacts of one model: their names and parameters, and CasADi Functions of (q, v).

    Per contact (`contact_function(name)`): force on the sphere's body (3, world axes), point of
    application (3, world), moment about the sphere frame's origin (3, world axes), indentation (m,
    positive in contact) and generalized forces (nv). For the set: `generalized_forces` (nv, all
    contacts), `group_force(names)`, the sum over a group of contacts of the force, its moment about
    the world origin and the centre of pressure on their half-space (the ground reaction force
    that Moco's contact tracking compares with a GRF file), and `body_force(frame)`, that of the
    spheres on one frame (one foot).
    """

    def __init__(self, model: Model, contacts: Sequence[SmoothContact], *, source: str | None = None):
        self.model = model
        self.source = source or model.source
        self.contacts: tuple[SmoothContact, ...] = tuple(contacts)
        frames = model.frame_names
        seen: set[str] = set()
        for contact in self.contacts:
            if not isinstance(contact, SmoothContact):
                raise ModelError(f"{self.source}: a SmoothContactSet takes SmoothContact objects, got "
                                 f"{type(contact).__name__}")
            if contact.name in seen:
                raise ModelError(f"{self.source}: two smooth contacts are named '{contact.name}'")
            seen.add(contact.name)
            for part, frame in (("sphere", contact.sphere.frame), ("half-space", contact.half_space.frame)):
                if frame not in frames:
                    raise ModelError(f"{self.source}: smooth contact '{contact.name}': its {part} is on frame "
                                     f"'{frame}', which the model does not have; frames: {', '.join(frames)}")
        self._functions: dict[tuple, casadi.Function] = {}

    @classmethod
    def from_osim(cls, path: str | pathlib.Path, model: Model | None = None) -> SmoothContactSet:
        """The SmoothSphereHalfSpaceForce elements of an OpenSim model file (those with
        <appliesForce> false left out), on `model` (default: `Model.from_osim(path)`). Bodies are
        the model's frames of the same names, the ground its world frame."""
        from spacetime.model.osim import read_osim

        osim = read_osim(path)
        model = Model(osim.pinocchio, source=str(path)) if model is None else model
        contacts = []
        for read in osim.contacts:
            if not read.applies_force:
                continue
            try:
                parameters = SmoothContactParameters(**read.parameters)
                s, h = read.sphere, read.half_space
                sphere = ContactSphere(s.name, WORLD if s.body == "ground" else s.body, s.radius,
                                       _sphere_location(s))
                half_space = ContactHalfSpace.from_orientation(h.name, WORLD if h.body == "ground" else h.body,
                                                               h.location, h.orientation)
            except ModelError as exc:
                raise ModelError(f"{read.where}: SmoothSphereHalfSpaceForce '{read.name}' ({read.path}): "
                                 f"{exc}") from None
            contacts.append(SmoothContact(read.name, sphere, half_space, parameters))
        return cls(model, contacts, source=str(path))

    # --- names ----------------------------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        return [contact.name for contact in self.contacts]

    @property
    def bodies(self) -> list[str]:
        """The frames that carry spheres, in the contacts' order (one per foot in a gait model)."""
        return list(dict.fromkeys(contact.sphere.frame for contact in self.contacts))

    def contact(self, name: str) -> SmoothContact:
        for contact in self.contacts:
            if contact.name == name:
                return contact
        raise ModelError(f"{self.source}: no smooth contact '{name}'; contacts: {', '.join(self.names) or 'none'}")

    def __len__(self) -> int:
        return len(self.contacts)

    def __repr__(self) -> str:
        return f"SmoothContactSet({self.names}, source={self.source!r})"

    # --- functions ------------------------------------------------------------------------------
    def _symbols(self):
        q = casadi.SX.sym("q", self.model.nq)
        v = casadi.SX.sym("v", self.model.nv)
        return q, v

    def _frame(self, frame: str, q, v, kinematics: dict | None = None):
        """Origin, rotation, origin velocity and angular velocity (world axes) and the world-aligned
        Jacobian of a frame; constants for the world frame. `kinematics` keeps each frame's
        expressions for the other contacts on it (two spheres on one foot: one set of calls)."""
        if kinematics is not None and frame in kinematics:
            return kinematics[frame]
        if frame == WORLD:
            found = np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), None
        else:
            position, rotation = self.model.frame_placement(frame)(q)
            linear, angular = self.model.frame_velocity(frame, "local_world_aligned")(q, v)
            jacobian = self.model.frame_jacobian(frame, "local_world_aligned")(q)
            found = position, rotation, linear, angular, jacobian
        if kinematics is not None:
            kinematics[frame] = found
        return found

    def _expressions(self, contact: SmoothContact, q, v, kinematics: dict | None = None) -> dict:
        sphere, half = contact.sphere, contact.half_space
        p_s, R_s, v_s, w_s, J_s = self._frame(sphere.frame, q, v, kinematics)
        p_h, R_h, v_h, w_h, J_h = self._frame(half.frame, q, v, kinematics)
        centre = p_s + casadi.mtimes(R_s, casadi.DM(sphere.location))
        plane_origin = p_h + casadi.mtimes(R_h, casadi.DM(half.location))
        inward = casadi.mtimes(R_h, casadi.DM(np.array(half.rotation)[:, 0]))  # into the half-space
        indentation = sphere.radius + casadi.dot(centre - plane_origin, inward)
        point = centre + (sphere.radius - 0.5 * indentation) * inward
        velocity = (v_s + casadi.cross(w_s, point - p_s)) - (v_h + casadi.cross(w_h, point - p_h))
        rate = casadi.dot(velocity, inward)
        slip = velocity - rate * inward
        normal, friction = contact_force_law(contact.parameters, sphere.radius, indentation, rate, slip)
        force = -normal * inward + friction  # on the sphere's body
        torque = casadi.cross(point - p_s, force)
        generalized = casadi.DM.zeros(self.model.nv)
        if J_s is not None:
            generalized = generalized + casadi.mtimes(J_s.T, casadi.vertcat(force, torque))
        if J_h is not None:
            generalized = generalized + casadi.mtimes(J_h.T, casadi.vertcat(-force, casadi.cross(point - p_h, -force)))
        return {"force": force, "point": point, "torque": torque, "indentation": indentation,
                "generalized_force": generalized}

    def contact_function(self, name: str) -> casadi.Function:
        """(q, v) -> (force, point, torque, indentation, generalized_force) of one contact (see the class)."""
        contact = self.contact(name)
        key = ("contact", name)
        if key not in self._functions:
            q, v = self._symbols()
            out = self._expressions(contact, q, v)
            self._functions[key] = casadi.Function(f"smooth_contact_{name}", [q, v], list(out.values()),
                                                   ["q", "v"], list(out))
        return self._functions[key]

    @property
    def generalized_forces(self) -> casadi.Function:
        """(q, v) -> generalized_force (nv): every contact's, summed (zero for an empty set)."""
        key = ("generalized",)
        if key not in self._functions:
            q, v = self._symbols()
            total, kinematics = casadi.SX.zeros(self.model.nv), {}
            for contact in self.contacts:
                total = total + self._expressions(contact, q, v, kinematics)["generalized_force"]
            self._functions[key] = casadi.Function("smooth_contact_generalized_forces", [q, v], [total],
                                                   ["q", "v"], ["generalized_force"])
        return self._functions[key]

    def body_force(self, body: str) -> casadi.Function:
        """(q, v) -> (force, moment, center_of_pressure) on one frame from all its spheres (one foot):
        `group_force` of the contacts whose sphere is on `body`."""
        names = [contact.name for contact in self.contacts if contact.sphere.frame == body]
        if not names:
            raise ModelError(f"{self.source}: no smooth contact has its sphere on '{body}'; bodies with "
                             f"spheres: {', '.join(self.bodies) or 'none'}")
        return self.group_force(names, label=body)

    def group_force(self, names: Sequence[str], label: str | None = None) -> casadi.Function:
        """(q, v) -> (force, moment, center_of_pressure) from a group of contacts, as on the bodies
        carrying their spheres (Moco's contact tracking sums such a group and compares it with one
        force of a GRF file): the summed force (world axes), its moment about the world origin, and
        the point of the contacts' plane about which the moment is normal to the plane (given when
        the group's spheres share one half-space; it divides by the normal force, and below 1e-9 N,
        a foot off the floor, it is only kept finite: it then means nothing)."""
        names = list(names)
        contacts = [self.contact(name) for name in names]
        if not contacts or len(set(names)) != len(names):
            raise ModelError(f"{self.source}: a contact group needs one or more distinct contacts, got {names}")
        key = ("group", tuple(names))
        if key not in self._functions:
            q, v = self._symbols()
            force, moment, kinematics = casadi.SX.zeros(3), casadi.SX.zeros(3), {}
            for contact in contacts:
                out = self._expressions(contact, q, v, kinematics)
                force = force + out["force"]
                moment = moment + casadi.cross(out["point"], out["force"])
            outputs = [force, moment]
            labels = ["force", "moment"]
            if len({contact.half_space for contact in contacts}) == 1:
                half = contacts[0].half_space
                p_h, R_h = self._frame(half.frame, q, v, kinematics)[:2]
                origin = p_h + casadi.mtimes(R_h, casadi.DM(half.location))
                n = -casadi.mtimes(R_h, casadi.DM(np.array(half.rotation)[:, 0]))
                about_origin = moment - casadi.cross(origin, force)
                # a foot off the floor has no centre of pressure; the floor on the divisor keeps it finite
                outputs.append(origin + casadi.cross(n, about_origin) / casadi.fmax(casadi.dot(n, force), _UNLOADED))
                labels.append("center_of_pressure")
            name = f"smooth_contact_group_{label or '_'.join(names)}"
            self._functions[key] = casadi.Function(name, [q, v], outputs, ["q", "v"], labels)
        return self._functions[key]


def _sphere_location(geometry) -> tuple[float, float, float]:
    """The sphere's centre in its body: OpenSim places a ContactGeometry's frame at `location` with
    `orientation`; a sphere's centre is that frame's origin, whatever the orientation."""
    return tuple(geometry.location)
