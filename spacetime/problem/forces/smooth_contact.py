"""Smooth sphere-floor contacts (OpenSim's SmoothSphereHalfSpaceForce) as one force element: forces
on the model from its position and speed alone, no states, no controls, no contact schedule.

The force law and its checks against OpenSim are in `spacetime.model.smooth_contact`; this element
hands a problem the contacts' generalized forces and, as quantities, each contact's force, point
and indentation and each body's ground reaction (force, moment about the world origin and centre
of pressure) for goals such as contact-force tracking.
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass

import casadi

from spacetime.errors import ModelError, ProblemError
from spacetime.model.smooth_contact import SmoothContact, SmoothContactSet
from spacetime.problem.forces.base import ForceElement


@dataclass(frozen=True)
class SmoothContacts(ForceElement):
    """Spheres on the model's frames against half-spaces (`SmoothContact` objects), or those of an OpenSim
    file (`SmoothContacts.from_osim(path)`). Quantities: "<contact>/force" (3, on the sphere's body,
    world axes), "<contact>/point" (3), "<contact>/indentation" (m, positive in contact), and per body
    carrying spheres "<body>/ground_reaction_force" (3), "<body>/ground_reaction_moment" (3, about the
    world origin) and, when its spheres share one half-space, "<body>/center_of_pressure" (3)."""

    contacts: tuple[SmoothContact, ...] = ()

    def __post_init__(self):
        contacts = tuple(self.contacts) if isinstance(self.contacts, (list, tuple)) else None
        if not contacts or not all(isinstance(c, SmoothContact) for c in contacts):
            raise ProblemError(f"force element '{self.name}': contacts must be a non-empty list of SmoothContact "
                               f"objects (spacetime.model.smooth_contact), got {self.contacts!r}")
        object.__setattr__(self, "contacts", contacts)

    @classmethod
    def from_osim(cls, path: str | pathlib.Path, name: str = "contacts") -> SmoothContacts:
        """The SmoothSphereHalfSpaceForce elements of an OpenSim model file (see
        `SmoothContactSet.from_osim`), for a problem on `Model.from_osim(path)`."""
        return cls(name, SmoothContactSet.from_osim(path).contacts)

    def contact_set(self, model) -> SmoothContactSet:
        """The contacts on `model` (ProblemError naming the element when a frame is missing)."""
        try:
            return SmoothContactSet(model, self.contacts)
        except ModelError as exc:
            raise ProblemError(f"force element '{self.name}': {exc}") from None

    def dynamics(self, model) -> casadi.Function:
        contacts = self.contact_set(model)
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        x, u = casadi.SX.sym("x", 0), casadi.SX.sym("u", 0)
        return casadi.Function(f"{self.name}_dynamics", [q, v, x, u], [casadi.SX(0, 1), contacts.generalized_forces(q, v)],
                               ["q", "v", "x", "u"], ["xdot", "tau"])

    def quantities(self, model) -> dict[str, casadi.Function]:
        contacts = self.contact_set(model)
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        x, u = casadi.SX.sym("x", 0), casadi.SX.sym("u", 0)
        out: dict[str, casadi.Function] = {}

        def add(name: str, value) -> None:
            out[name] = casadi.Function(name.replace("/", "_"), [q, v, x, u], [value], ["q", "v", "x", "u"], [name])

        for name in contacts.names:
            force, point, _, indentation, _ = contacts.contact_function(name)(q, v)
            add(f"{name}/force", force)
            add(f"{name}/point", point)
            add(f"{name}/indentation", indentation)
        for body in contacts.bodies:
            function = contacts.body_force(body)
            values = function(q, v)
            for label, value in zip(function.name_out(), values):
                add(f"{body}/{'ground_reaction_' + label if label in ('force', 'moment') else label}", value)
        return out
