"""Contact-force tracking of measured ground reactions, as Moco's MocoContactTrackingGoal."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi
import numpy as np

from spacetime.errors import ProblemError, ResultsError
from spacetime.external_loads import read_external_loads
from spacetime.model.smooth_contact import WORLD
from spacetime.problem.modules import Objective, motion_integral, register
from spacetime.tables import natural_spline_of

PROJECTIONS = ("none", "vector", "plane")


@register
@dataclass(frozen=True)
class ContactForceTracking(Objective):
    """The smooth contacts' summed forces tracked against an OpenSim ExternalLoads file, as
    MocoContactTrackingGoal:

        J = weight / (m g) * int_0^T sum_j |P (F_j(t) - R_j(t))|^2 dt

    over the contact groups j of `groups` ({ExternalForce name: [smooth contact names]}): F_j
    is the sum of the group's "<contact>/force" quantities (a `SmoothContacts` force element's:
    the force on each sphere, world axes), R_j the ExternalForce's force columns of the file's
    data table (`spacetime.external_loads.read_external_loads`; expressed in ground) interpolated
    by the natural quintic spline, as Moco's GCVSplineSet, with the motion's t = 0 at the table's
    first time. When the ExternalForce is applied to the half-space's frame ("ground") rather
    than to the spheres' body, the force on the half-space, -F_j, is compared. m g is the model's
    total mass times the magnitude of its gravity (m when gravity is zero). `projection`: "none"
    compares the whole 3-D force, "vector" only its component along `projection_vector`,
    "plane" its part perpendicular to `projection_vector` ([0, 0, 1] with an OpenSim sagittal
    model, y up: fore-aft and vertical forces, the transverse left out). The integral is the
    transcription's quadrature over every node."""

    file: str = ""
    groups: dict[str, list[str]] = field(default_factory=dict)
    projection: str = "none"
    projection_vector: list[float] | None = None
    name = "contact_force_tracking"
    mx_ready = True
    needs = ("forces", "smooth_contact")
    integrand_nodes = "all"
    lower_bound = 0.0

    def __post_init__(self):
        if not isinstance(self.file, str) or not self.file:
            raise ProblemError(f"{self.name}: give the ExternalLoads file as file = \"....xml\"")
        if not isinstance(self.groups, dict) or not self.groups or not all(
                isinstance(key, str) and key and isinstance(names, (list, tuple)) and names
                and all(isinstance(n, str) and n for n in names) for key, names in self.groups.items()):
            raise ProblemError(f"{self.name}: groups must map ExternalForce names to non-empty lists of smooth "
                               f"contact names, e.g. {{Right_GRF = [\"contactHeel_r\", \"contactFront_r\"]}}; "
                               f"got {self.groups!r}")
        if self.projection not in PROJECTIONS:
            raise ProblemError(f"{self.name}: projection must be one of {', '.join(PROJECTIONS)}, got "
                               f"{self.projection!r}")
        if self.projection != "none":
            vector = self.projection_vector
            ok = isinstance(vector, (list, tuple)) and len(vector) == 3 and all(
                not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x) for x in vector)
            if not ok or np.linalg.norm(np.asarray(vector, dtype=float)) == 0:
                raise ProblemError(f"{self.name}: projection '{self.projection}' needs projection_vector, three "
                                   f"finite numbers not all zero; got {vector!r}")
        super().__post_init__()

    def label(self) -> str:
        return self.name

    def references(self):
        """[(ExternalForce name, contact names, sign, spline of its force (3 columns))], and the table's first time."""
        try:
            loads = read_external_loads(self.file)
        except ResultsError as exc:
            raise ProblemError(f"{self.name}: {exc}") from None
        found, start = [], None
        for group, names in self.groups.items():
            if group not in loads:
                raise ProblemError(f"{self.name}: {self.file} has no ExternalForce '{group}'; it has "
                                   f"{', '.join(loads)}")
            load = loads[group]
            if load.force_frame != "ground":
                raise ProblemError(f"{self.name}: ExternalForce '{group}' of {self.file} is expressed in "
                                   f"'{load.force_frame}'; only forces expressed in ground are supported")
            found.append((group, list(names), load.body, natural_spline_of(load.times, load.force)))
            start = float(load.times[0]) if start is None else start
        return start, found

    def model_forces(self, problem, nodes):
        """The groups' model forces at every node, one (3, n) block per group, in `groups`' order,
        signed as the ExternalForce's body says (on the spheres, or on the half-space)."""
        contacts = _contacts_of(problem, self.name)
        _, found = self.references()
        blocks = []
        for group, names, body, _ in found:
            total, signs = 0, []
            for contact_name in names:
                if contact_name not in contacts:
                    raise ProblemError(f"{self.name}: group '{group}' names '{contact_name}', which is not a smooth "
                                       f"contact of the problem; contacts: {', '.join(contacts)}")
                contact = contacts[contact_name]
                if contact.sphere.frame == body:
                    sign = 1.0
                elif contact.half_space.frame == body or (body == "ground" and contact.half_space.frame == WORLD):
                    sign = -1.0
                else:
                    raise ProblemError(f"{self.name}: ExternalForce '{group}' is applied to '{body}', but contact "
                                       f"'{contact_name}' has its sphere on '{contact.sphere.frame}' and its "
                                       f"half-space on '{contact.half_space.frame}'")
                total = total + sign * nodes.quantity(f"{contact_name}/force")
            blocks.append(total)
        return blocks

    def integrand(self, problem, nodes):
        """|P (F_j - R_j)|^2 per group, at every node (unnormalised)."""
        start, found = self.references()
        rows = []
        for model_force, (_, _, _, spline) in zip(self.model_forces(problem, nodes), found):
            error = model_force - spline(start + nodes.time)
            if self.projection != "none":
                n = np.asarray(self.projection_vector, dtype=float)
                n = casadi.DM(n / np.linalg.norm(n))
                along = casadi.mtimes(n, casadi.mtimes(n.T, error))
                error = along if self.projection == "vector" else error - along
            rows.append(casadi.sum1(error**2))
        return casadi.vertcat(*rows)

    def weight_of_model(self, problem) -> float:
        """m g: the model's total mass (kg) times its gravity's magnitude (m when there is none)."""
        import pinocchio

        model = problem.model.pinocchio
        mass = float(pinocchio.computeTotalMass(model))
        gravity = float(np.linalg.norm(model.gravity.linear))
        return mass * gravity if gravity > 1e-12 else mass

    def add(self, problem, nodes, nlp):
        integral = casadi.sum1(motion_integral(nodes, self.integrand(problem, nodes)))
        nlp.minimize(self.label(), self.weight * integral / self.weight_of_model(problem))


def _contacts_of(problem, where: str) -> dict:
    """The problem's smooth contacts by name, from its SmoothContacts force elements."""
    from spacetime.problem.forces.smooth_contact import SmoothContacts

    contacts = {}
    for element in problem.forces:
        if isinstance(element, SmoothContacts):
            contacts.update({contact.name: contact for contact in element.contacts})
    if not contacts:
        raise ProblemError(f"{where}: the problem has no smooth contacts (a SmoothContacts force element) whose "
                           "forces could track the file's")
    return contacts
