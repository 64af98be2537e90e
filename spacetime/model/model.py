"""A multibody model: a Pinocchio model plus its exact symbolic (CasADi) dynamics, built on demand."""

from __future__ import annotations

import hashlib
import logging
import pathlib
from collections.abc import Sequence

import casadi
import numpy as np
import pinocchio as pin

from spacetime.model import robots
from spacetime.model.analytical import ANALYTICAL_FUNCTIONS, Recipe, analytical_function
from spacetime.errors import ModelError
from spacetime.limits import model_memory_check
from spacetime.model.symbolic import CheckedFunction, build_function
from spacetime.model.urdf import check_urdf, mimic_joints, read_urdf

log = logging.getLogger(__name__)

# Bridge functions by (name, frame, reference, SHA-256 of the Pinocchio archive), for the process.
_BUILT: dict[tuple, casadi.Function] = {}
_BUILT_SIZE = 256

ROOTS = ("fixed", "revolute-x", "revolute-y", "revolute-z", "planar-xz", "free-flyer")
REFERENCE_FRAMES = ("local_world_aligned", "world", "local")
# How a model's functions are differentiated (`Model.derivatives`): "symbolic", CasADi's derivatives
# of the bridge's traced functions (second derivatives too, C code); "analytical", Pinocchio's
# numeric algorithms and analytical first derivatives (spacetime.model.analytical); "auto",
# analytical from ANALYTICAL_FROM_DOF degrees of freedom on.
DERIVATIVES = ("auto", "symbolic", "analytical")
# Measured (benchmarks/scale.py, docs/performance.md "Derivatives that scale"): on no model up to
# Talos's 50 degrees of freedom did the analytical path (L-BFGS) reach the optimum sooner than the
# symbolic one (exact Hessian); its iterations are cheaper, its iteration counts ten and more
# times larger. auto switches only beyond the models measured, where the symbolic Hessian's build
# time and memory (which the benchmark's probes show growing with nv) run out: an extrapolation.
# Every shipped problem (nv <= 18) stays on the symbolic path.
ANALYTICAL_FROM_DOF = 60


def _root_joint(root: str, source: str):
    """Pinocchio's joint for a root choice (None when the root link is welded to the world)."""
    if root == "fixed":
        return None
    if root.startswith("revolute-") and root[-1] in "xyz":
        return {"x": pin.JointModelRX, "y": pin.JointModelRY, "z": pin.JointModelRZ}[root[-1]]()
    if root == "planar-xz":
        # Sagittal plane: translation along x and z, then rotation about y; q = (x, z, pitch).
        joint = pin.JointModelComposite(3)
        joint.addJoint(pin.JointModelPX())
        joint.addJoint(pin.JointModelPZ())
        joint.addJoint(pin.JointModelRY())
        return joint
    if root == "free-flyer":
        return pin.JointModelFreeFlyer()
    raise ModelError(f"{source}: unknown root '{root}'; choose one of {', '.join(ROOTS)}")


def _continuous_as_revolute(unbounded: pin.Model, text: str, root, mimic: bool = False) -> pin.Model:
    """The model with each URDF `continuous` joint as a revolute joint without position limits.

    Pinocchio makes a continuous joint an unbounded revolute joint whose q is (cos, sin), so that
    nq != nv and q' != v. Its angle on the real line (the circle's universal cover, as Drake's
    URDF parser does) has the same dynamics, and it is what every transcription, guess, bound and
    problem file here expects: one angle in rad per joint, several turns told apart. The limits
    of its velocity and effort, its friction, damping and armature are the URDF's (copied)."""
    import xml.etree.ElementTree as ElementTree

    robot = ElementTree.fromstring(text)
    for element in robot.iter("joint"):
        if element.get("type") == "continuous":
            element.set("type", "revolute")
            limit = element.find("limit")
            if limit is None:  # urdfdom needs one on a revolute joint; the values are copied below
                limit = ElementTree.SubElement(element, "limit", effort="0", velocity="0")
            limit.set("lower", "-1"), limit.set("upper", "1")
    revolute_text = ElementTree.tostring(robot, encoding="unicode")
    model = pin.buildModelFromXML(revolute_text, mimic=mimic) if root is None else pin.buildModelFromXML(
        revolute_text, root, "root_joint", mimic=mimic)
    for name in ("effortLimit", "velocityLimit", "friction", "damping", "armature", "rotorInertia",
                 "rotorGearRatio"):
        if hasattr(model, name):
            setattr(model, name, np.array(getattr(unbounded, name)))
    lower, upper = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    largest = np.finfo(float).max  # Pinocchio's "no limit"
    for joint, before in zip(model.joints[1:], unbounded.joints[1:]):
        if before.shortname().startswith("JointModelRUB"):
            lower[joint.idx_q], upper[joint.idx_q] = -largest, largest
        else:
            width = before.nq
            lower[joint.idx_q:joint.idx_q + width] = unbounded.lowerPositionLimit[before.idx_q:before.idx_q + width]
            upper[joint.idx_q:joint.idx_q + width] = unbounded.upperPositionLimit[before.idx_q:before.idx_q + width]
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper
    return model


class Model:
    """A rigid multibody system: names, limits and gravity, and its dynamics as casadi.Function objects.

    The numeric parameters live in the Pinocchio model (`model.pinocchio`); the symbolic functions
    are built from its current state and cached, so changing a mass or the gravity on the Pinocchio
    side (or through `model.gravity`) changes every function asked for afterwards.

    `derivatives` says how the functions are differentiated (DERIVATIVES): "symbolic", Pinocchio's
    algorithms traced on casadi.SX and differentiated by CasADi (exact Hessians, compiled C);
    "analytical", Pinocchio's numeric algorithms with its analytical derivatives
    (`spacetime.model.analytical`: cheap Jacobians at humanoid size; the dynamics as the bridge's
    external C functions with exact second derivatives, or Python callbacks with a quasi-Newton
    Hessian where the bridge has no external form; the NLP itself is not compiled); "auto" (the default), analytical from ANALYTICAL_FROM_DOF degrees of freedom on
    (`derivative_path` says which).
    """

    def __init__(self, pinocchio_model: pin.Model, *, source: str = "<pinocchio model>",
                 urdf: str | None = None, package_dirs: Sequence[str] = (), osim: str | None = None,
                 up_axis: int = 2, derivatives: str = "auto"):
        if up_axis not in (0, 1, 2):
            raise ModelError(f"{source}: up_axis must be 0, 1 or 2 (the world x, y or z axis), got {up_axis!r}")
        if derivatives not in DERIVATIVES:
            raise ModelError(f"{source}: unknown derivatives '{derivatives}'; choose one of {', '.join(DERIVATIVES)}")
        self.derivatives = derivatives
        self.pinocchio = pinocchio_model
        self.source = source
        # The world axis normal to the ground, pointing up: z for URDF models (a walker's slope
        # tilts gravity, not the ground), y for OpenSim's. Contacts, frame_above_ground and the
        # centre of mass's height read it.
        self.up_axis = up_axis
        self.urdf = urdf  # the URDF text, when the model came from one (views draw its geometry)
        self.osim = osim  # the .osim text, when the model came from OpenSim (results rebuild it from it)
        self.package_dirs = tuple(package_dirs)
        self._cache: dict[tuple, CheckedFunction] = {}
        # the muscles of a model read from an .osim file (spacetime.model.muscles.MuscleSet), else None
        self.muscles = None
        # Pinocchio's data holds nv x nv x nv tensors and building a symbolic function costs more:
        # a chain of hundreds of links exhausts memory. Refused before either is allocated.
        model_memory_check(source, self.nv)
        massless = self.massless_joints
        if massless:
            log.warning("%s: joints %s move no mass or inertia: the mass matrix is singular and forward "
                        "dynamics undefined", source, ", ".join(massless))

    # --- construction -------------------------------------------------------------------------
    @classmethod
    def from_urdf(cls, path_or_xml: str | pathlib.Path, root: str = "fixed",
                  package_dirs: Sequence[str] = (), mimic: bool | None = None, derivatives: str = "auto") -> Model:
        """Load a URDF file (or URDF text); `root` chooses how its root link is attached to the world.

        `mimic` says what a joint with a <mimic> element becomes. True: it follows the joint it
        names (q = multiplier q_other + offset), with no coordinate, velocity or torque of its own
        (refused in one line where Pinocchio cannot follow it: a continuous joint, a mimic of a
        mimic). False: it is an independent degree of freedom. None (the default): independent,
        with a warning naming the joints, since the robots of example-robot-data with grippers
        (talos, romeo) have mimic joints that Pinocchio 4.1 cannot follow.
        """
        text, source = read_urdf(path_or_xml)
        joint = _root_joint(root, source)
        mimics = mimic_joints(check_urdf(text, source, check_mimics=bool(mimic)))
        if mimics and mimic is None:
            log.warning("%s: mimic joints made independent degrees of freedom: %s; load with mimic=True to "
                        "make them follow", source, ", ".join(f"{name} (mimics {other})" for name, other in mimics.items()))
        follow = bool(mimics) and bool(mimic)
        try:
            if joint is None:
                model = pin.buildModelFromXML(text, mimic=follow)
            else:
                model = pin.buildModelFromXML(text, joint, "root_joint", mimic=follow)
            if any(j.shortname().startswith("JointModelRUB") for j in model.joints[1:]):
                model = _continuous_as_revolute(model, text, joint, mimic=follow)
        except (RuntimeError, ValueError) as exc:
            hint = ("; Pinocchio follows a mimic joint only when the joint it names comes before it in the "
                    "tree's depth-first order: load with mimic=False to make them independent"
                    if follow and "mimic" in str(exc) else "")
            raise ModelError(f"{source}: Pinocchio could not build the model: "
                             f"{str(exc).strip().splitlines()[0]}{hint}") from None
        if source != "<urdf string>":
            package_dirs = (*package_dirs, str(pathlib.Path(source).resolve().parent))
        return cls(model, source=source, urdf=text, package_dirs=package_dirs, derivatives=derivatives)

    @classmethod
    def from_robot(cls, name: str, root: str = "free-flyer", mimic: bool | None = None,
                   derivatives: str = "auto") -> Model:
        """Load a robot shipped by example-robot-data, by its URDF's name (see `spacetime.model.robots`);
        `mimic` as in `from_urdf`."""
        path = robots.urdf_path(name)
        return cls.from_urdf(path, root=root, package_dirs=robots.package_dirs(), mimic=mimic, derivatives=derivatives)

    @classmethod
    def from_osim(cls, path: str | pathlib.Path, derivatives: str = "auto") -> Model:
        """Load an OpenSim 4 model file (.osim, or its text): bodies, joints, coordinates and gravity, without the
        opensim package (`spacetime.model.osim`: what is read, refused and skipped). Each coordinate
        is a one-degree-of-freedom joint of its name; its range is the position limit and its default
        value is `pinocchio.referenceConfigurations["default"]`. Up is y (`up_axis` 1), OpenSim's
        convention. Its DeGrooteFregly2016Muscles are `model.muscles`, a
        `spacetime.model.muscles.MuscleSet` (empty when the file has none)."""
        from spacetime.model.muscles.muscle_set import MuscleSet
        from spacetime.model.osim import read_osim

        osim = read_osim(path)
        model = cls(osim.pinocchio, source=osim.source, osim=osim.text, up_axis=1,  # OpenSim's ground: y up
                    derivatives=derivatives)
        indices = {c.name: model.configuration_index(c.name) for c in osim.coordinates}
        model.muscles = MuscleSet(model, osim.muscles, indices, source=osim.source)
        return model

    @classmethod
    def from_pinocchio(cls, pinocchio_model: pin.Model, derivatives: str = "auto") -> Model:
        """Wrap an existing Pinocchio model (copied, so the caller's object stays independent)."""
        if not isinstance(pinocchio_model, pin.Model):
            raise ModelError(f"from_pinocchio needs a pinocchio.Model, got {type(pinocchio_model).__name__}")
        return cls(pin.Model(pinocchio_model), derivatives=derivatives)

    # --- names, sizes, limits -----------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.pinocchio.name

    @property
    def nq(self) -> int:
        return self.pinocchio.nq

    @property
    def nv(self) -> int:
        return self.pinocchio.nv

    @property
    def joint_names(self) -> list[str]:
        """Names of the model's joints, the world ("universe") excluded, in Pinocchio's order."""
        return list(self.pinocchio.names)[1:]

    @property
    def frame_names(self) -> list[str]:
        return [frame.name for frame in self.pinocchio.frames]

    def joint_id(self, name: str) -> int:
        """Pinocchio's index of a joint, or ModelError listing the joints."""
        if name not in self.joint_names:
            raise ModelError(f"{self.source}: no joint '{name}'; joints: {', '.join(self.joint_names)}")
        return self.pinocchio.getJointId(name)

    def frame_id(self, name: str) -> int:
        """Pinocchio's index of a frame, or ModelError listing the frames."""
        names = self.frame_names
        if name not in names:
            raise ModelError(f"{self.source}: no frame '{name}'; frames: {', '.join(names)}")
        return names.index(name)

    def velocity_index(self, joint: str) -> int:
        """Index of a one-degree-of-freedom joint in v (and tau)."""
        j = self.pinocchio.joints[self.joint_id(joint)]
        if j.nv != 1:
            raise ModelError(f"{self.source}: joint '{joint}' has {j.nv} degrees of freedom, not one")
        return j.idx_v

    def configuration_index(self, joint: str) -> int:
        """Index of a one-degree-of-freedom joint in q."""
        j = self.pinocchio.joints[self.joint_id(joint)]
        if j.nq != 1:
            raise ModelError(f"{self.source}: joint '{joint}' has {j.nq} configuration entries, not one")
        return j.idx_q

    def units(self) -> dict[str, list[str]]:
        """The SI unit of each entry of q, v, a and tau (all nv generalized forces), from the joints:
        a direction of motion that turns a body (its joint Jacobian has an angular part) is in rad,
        rad/s, rad/s^2 and N m, one that only translates in m, m/s, m/s^2 and N; unit-norm entries
        of q (a quaternion, the (cos, sin) of an unbounded revolute joint) are numbers, "1"."""
        data = self.pinocchio.createData()
        jacobian = pin.computeJointJacobians(self.pinocchio, data, self.neutral())
        # reshaped: Pinocchio gives a one-velocity model's 6 x 1 Jacobian as a vector of 6
        jacobian = np.asarray(jacobian).reshape(6, self.nv)
        turns = np.linalg.norm(jacobian[3:], axis=0) > 0 if self.nv else np.zeros(0, dtype=bool)
        units: dict[str, list[str]] = {"q": [], "v": [], "a": [], "tau": []}
        for joint in self.pinocchio.joints[1:]:
            rows = turns[joint.idx_v: joint.idx_v + joint.nv]
            units["v"] += ["rad/s" if r else "m/s" for r in rows]
            units["a"] += ["rad/s^2" if r else "m/s^2" for r in rows]
            units["tau"] += ["N m" if r else "N" for r in rows]
            if joint.nq == joint.nv:
                units["q"] += ["rad" if r else "m" for r in rows]
            elif "FreeFlyer" in joint.shortname():  # position, then the quaternion
                units["q"] += ["m"] * 3 + ["1"] * 4
            else:
                units["q"] += ["1"] * joint.nq
        return units

    @property
    def massless_joints(self) -> list[str]:
        """Joints with a direction of motion that moves no mass or inertia, so that the mass
        matrix is singular and forward dynamics undefined (Pinocchio's ABA would return NaN).

        A direction counts when its mass-matrix diagonal entry vanishes at the neutral
        configuration and at two random ones (a zero at one configuration alone can be a pose in
        which a child's mass happens to lie on the joint's axis).
        """
        data = self.pinocchio.createData()
        rng = np.random.default_rng(0)
        configurations = [self.neutral()] + [self.random_state(rng)[0] for _ in range(2)]
        diagonals = np.array([np.diag(pin.crba(self.pinocchio, data, q)) for q in configurations])
        scale = max(float(np.abs(diagonals).max(initial=0.0)), 1e-300)
        massless = np.all(diagonals <= 1e-14 * scale, axis=0)
        return [self.pinocchio.names[joint.id] for joint in self.pinocchio.joints[1:]
                if massless[joint.idx_v: joint.idx_v + joint.nv].any()]

    @property
    def mimic_joints(self) -> list[str]:
        """Joints that follow another joint (URDF <mimic>): they have no coordinate of their own."""
        return [self.pinocchio.names[joint.id] for joint in self.pinocchio.joints[1:]
                if "Mimic" in joint.shortname()]

    @property
    def lower_position_limit(self) -> np.ndarray:
        return np.array(self.pinocchio.lowerPositionLimit)

    @property
    def upper_position_limit(self) -> np.ndarray:
        return np.array(self.pinocchio.upperPositionLimit)

    @property
    def velocity_limit(self) -> np.ndarray:
        return np.array(self.pinocchio.velocityLimit)

    @property
    def effort_limit(self) -> np.ndarray:
        return np.array(self.pinocchio.effortLimit)

    @property
    def gravity(self) -> np.ndarray:
        """Gravity's linear acceleration in the world frame (m/s^2)."""
        return np.array(self.pinocchio.gravity.linear)

    @gravity.setter
    def gravity(self, value: Sequence[float]) -> None:
        g = np.asarray(value, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ModelError(f"gravity must be three finite numbers (m/s^2), got {value!r}")
        self.pinocchio.gravity = pin.Motion(g, np.zeros(3))

    def neutral(self) -> np.ndarray:
        """The neutral configuration (zero angles, identity orientation)."""
        return pin.neutral(self.pinocchio)

    def random_state(self, rng: np.random.Generator, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """A configuration and velocity drawn around neutral (finite even where limits are infinite)."""
        q = pin.integrate(self.pinocchio, self.neutral(), scale * rng.uniform(-1, 1, self.nv))
        return q, scale * rng.uniform(-1, 1, self.nv)

    # --- symbolic functions -------------------------------------------------------------------
    @property
    def derivative_path(self) -> str:
        """"symbolic" or "analytical": the path `derivatives` chooses for this model ("auto":
        analytical from ANALYTICAL_FROM_DOF degrees of freedom on). On the analytical path the
        functions of `spacetime.model.analytical.ANALYTICAL_FUNCTIONS` are Pinocchio-evaluated
        callbacks with analytical Jacobians; the others stay traced."""
        if self.derivatives == "auto":
            return "analytical" if self.nv >= ANALYTICAL_FROM_DOF and not self.mimic_joints else "symbolic"
        if self.derivatives == "analytical" and self.mimic_joints:
            raise ModelError(f"{self.source}: no analytical derivatives for a model whose joints follow others "
                             f"(mimic: {', '.join(self.mimic_joints)}); use derivatives='symbolic'")
        return self.derivatives

    def _function(self, name: str, frame: str | None = None, reference: str = "local_world_aligned"):
        if reference not in REFERENCE_FRAMES:
            raise ModelError(f"unknown reference frame '{reference}'; choose one of {', '.join(REFERENCE_FRAMES)}")
        frame_id = -1 if frame is None else self.frame_id(frame)
        archive = self.pinocchio.saveToString()
        # Keyed by the model's content: every Model of the same robot, in the same state, shares
        # one built function (a walker's two models, a problem rebuilt for another guess, ...).
        key = (name, frame_id, reference, hashlib.sha256(archive.encode()).hexdigest())
        label = name if frame is None else f"{name}({frame})"
        if name in ANALYTICAL_FUNCTIONS and self.derivative_path == "analytical":
            key = ("analytical", *key)
            if key not in self._cache:
                self._cache[key] = analytical_function(Recipe(archive, name, frame_id, reference, label, self.source))
            return self._cache[key]
        if key not in self._cache:
            if key not in _BUILT:
                if len(_BUILT) >= _BUILT_SIZE:  # a long sweep over masses or gravity: forget the oldest
                    del _BUILT[next(iter(_BUILT))]
                _BUILT[key] = build_function(archive, name, frame_id, reference, label, self.source)
            self._cache[key] = CheckedFunction(_BUILT[key], label, self.source)
        return self._cache[key]

    @property
    def forward_dynamics(self) -> casadi.Function:
        """(q, v, tau) -> a, by the articulated-body algorithm (ABA).

        Refused (ModelError) for a model with massless joints: its mass matrix is singular and
        there is no acceleration to return, only NaN.
        """
        massless = self.massless_joints
        if massless:
            raise ModelError(f"{self.source}: no forward dynamics: joints {', '.join(massless)} move no mass or "
                             "inertia in some direction, so the mass matrix is singular; give the links they "
                             "carry mass and inertia, or use inverse dynamics")
        if self.mimic_joints:
            return self._mimic_forward_dynamics()
        return self._function("forward_dynamics")

    def _mimic_forward_dynamics(self) -> CheckedFunction:
        """a = M(q)^-1 (tau - h(q, v)): Pinocchio's ABA does not take mimic joints (its symbolic
        form would silently treat them as free), while CRBA and RNEA do."""
        key = ("forward_dynamics(mimic)", hashlib.sha256(self.pinocchio.saveToString().encode()).hexdigest())
        if key not in self._cache:
            symbol = casadi.SX if self.nv <= 12 else casadi.MX  # SX inlines the solve; MX keeps it one node
            q, v, tau = symbol.sym("q", self.nq), symbol.sym("v", self.nv), symbol.sym("tau", self.nv)
            M = self.mass_matrix(q)
            M = casadi.triu(M) + casadi.triu(M, False).T  # CRBA fills the upper triangle
            a = casadi.solve(M, tau - self.nonlinear_effects(q, v))
            function = casadi.Function("forward_dynamics", [q, v, tau], [a], ["q", "v", "tau"], ["a"])
            self._cache[key] = CheckedFunction(function, "forward_dynamics", self.source)
        return self._cache[key]

    @property
    def inverse_dynamics(self) -> casadi.Function:
        """(q, v, a) -> tau, by the recursive Newton-Euler algorithm (RNEA)."""
        return self._function("inverse_dynamics")

    @property
    def mass_matrix(self) -> casadi.Function:
        """q -> M (nv x nv, symmetric), by the composite rigid-body algorithm (CRBA)."""
        return self._function("mass_matrix")

    @property
    def nonlinear_effects(self) -> casadi.Function:
        """(q, v) -> h = C(q, v) v + g(q), so that M a + h = tau."""
        return self._function("nonlinear_effects")

    @property
    def generalized_gravity(self) -> casadi.Function:
        """q -> g(q), the torques that hold the model still against gravity."""
        return self._function("generalized_gravity")

    @property
    def kinetic_energy(self) -> casadi.Function:
        """(q, v) -> kinetic energy (J)."""
        return self._function("kinetic_energy")

    @property
    def potential_energy(self) -> casadi.Function:
        """q -> gravitational potential energy (J), zero at the world origin's height."""
        return self._function("potential_energy")

    @property
    def center_of_mass(self) -> casadi.Function:
        """(q, v) -> (position, velocity) of the whole model's center of mass, in the world frame."""
        return self._function("center_of_mass")

    @property
    def integrate(self) -> casadi.Function:
        """(q, v) -> q (+) v, the configuration reached by moving along v for unit time."""
        return self._function("integrate")

    @property
    def difference(self) -> casadi.Function:
        """(q0, q1) -> v such that integrate(q0, v) = q1."""
        return self._function("difference")

    def frame_placement(self, frame: str) -> casadi.Function:
        """q -> (position, rotation) of a frame in the world frame."""
        return self._function("frame_placement", frame)

    def frame_velocity(self, frame: str, reference: str = "local_world_aligned") -> casadi.Function:
        """(q, v) -> (linear, angular) velocity of a frame.

        "local_world_aligned" (the default): the velocity of the frame's origin, in world axes;
        "local": the same in the frame's own axes; "world": the spatial velocity at the world origin.
        """
        return self._function("frame_velocity", frame, reference)

    def frame_acceleration(self, frame: str, reference: str = "local_world_aligned") -> casadi.Function:
        """(q, v, a) -> (linear, angular) classical acceleration of a frame's origin.

        The linear part is the second time derivative of the origin's position (not the spatial
        acceleration), expressed in the axes that `reference` names (see `frame_velocity`).
        """
        return self._function("frame_acceleration", frame, reference)

    def frame_jacobian(self, frame: str, reference: str = "local_world_aligned") -> casadi.Function:
        """q -> J (6 x nv), rows linear then angular, so that (linear, angular) velocity = J v."""
        return self._function("frame_jacobian", frame, reference)

    def __repr__(self) -> str:
        return f"Model({self.name!r}, nq={self.nq}, nv={self.nv}, source={self.source!r})"

    def __setstate__(self, state):
        state.setdefault("derivatives", "auto")  # a Model pickled before the option existed
        # The bridge's functions unpickle as copies; share them through _BUILT as `_function`
        # does, so that several Models of one robot (a multiphase problem's phases) hold one
        # function again and the NLP built from the copy is the original's (the same fingerprint).
        cache = state.get("_cache", {})
        for key, function in list(cache.items()):
            if len(key) == 4 and key[0] != "analytical" and isinstance(function, CheckedFunction):
                shared = _BUILT.setdefault(key, casadi.Function(function))
                cache[key] = CheckedFunction(shared, function.label, function.source)
        self.__dict__.update(state)


def has_mimic_joints(pinocchio_model: pin.Model) -> bool:
    """Whether the model has mimic joints, which Pinocchio's ABA refuses."""
    return any("Mimic" in joint.shortname() for joint in pinocchio_model.joints[1:])


def numeric_forward_dynamics(pinocchio_model: pin.Model, data, q, v, tau, *, mimic: bool | None = None) -> np.ndarray:
    """Pinocchio's numeric ABA, or M^-1 (tau - h) for a model with mimic joints (which ABA refuses).

    `mimic`: `has_mimic_joints(pinocchio_model)` when the caller knows it (an integrator calls this
    thousands of times: the joints are then not scanned at every call); None: found here."""
    if not (has_mimic_joints(pinocchio_model) if mimic is None else mimic):
        return pin.aba(pinocchio_model, data, q, v, tau)
    M = pin.crba(pinocchio_model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    return np.linalg.solve(M, tau - pin.rnea(pinocchio_model, data, q, v, np.zeros(pinocchio_model.nv)))
