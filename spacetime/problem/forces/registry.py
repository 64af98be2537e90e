"""Force elements by the names problem files give them: `[[forces]] type = "muscles"`.

One `Registry` (spacetime.registry) of force-element classes, found as modules are: registered
here or by user code (`register_force`), an installed distribution's `spacetime.forces` entry
point, or "package.module:Class" with its module allowed. The built-ins:

    muscles              Muscles: every muscle of the [model]'s .osim file
    smooth_contacts      SmoothContacts.from_osim of an .osim file (default the [model]'s)
    first_order_torque   FirstOrderTorque: a motor with activation dynamics on one joint
    joint_spring         JointSpring: a linear spring and damper on one joint

A table's keys are the element's parameters: the class's dataclass fields but `name` (checked
against their declared types), or, for a class whose fields a file cannot write (SmoothContacts
holds SmoothContact objects), the keyword parameters of its `from_table(name, model_file, ...)`
classmethod. `table_parameters(cls)` says which, with their types and defaults.
"""

from __future__ import annotations

import dataclasses
import inspect
import pathlib
import typing
from typing import Any

from spacetime.errors import ProblemError
from spacetime.problem.forces.base import ForceElement
from spacetime.problem.forces.coordinate_actuator import CoordinateActuator
from spacetime.problem.forces.first_order_torque import FirstOrderTorque
from spacetime.problem.forces.joint_spring import JointSpring
from spacetime.problem.forces.muscles import Muscles
from spacetime.problem.forces.smooth_contact import SmoothContacts
from spacetime.registry import Registry

FORCE_ELEMENTS: dict[str, type[ForceElement]] = {}
ENTRY_POINT_GROUP = "spacetime.forces"
NO_DEFAULT = inspect.Parameter.empty


def _checked(name: str, cls: Any) -> type[ForceElement]:
    """A usable force-element class: a dataclass subclass of ForceElement."""
    if not (isinstance(cls, type) and issubclass(cls, ForceElement) and dataclasses.is_dataclass(cls)):
        raise ProblemError(f"'{name}' is not a force element (a dataclass subclass of "
                           f"spacetime.problem.forces.ForceElement); force element types: {FORCES.known()}")
    return cls


FORCES = Registry(FORCE_ELEMENTS, "force element type", ENTRY_POINT_GROUP, _checked,
                  known_label="force element types")


def register_force(name: str, cls: type[ForceElement] | None = None):
    """Make a ForceElement class available as `type = name` in [[forces]] (also as a decorator:
    `@register_force("my_motor")`)."""
    if cls is None:
        return lambda given: register_force(name, given)
    return FORCES.register(name, _checked(name, cls))


def table_parameters(cls: type) -> dict[str, tuple[Any, Any]]:
    """parameter -> (declared type, default or NO_DEFAULT) of a [[forces]] table of this class:
    the keyword parameters of its `from_table` after (name, model_file), else its dataclass
    init fields but `name`."""
    from_table = getattr(cls, "from_table", None)
    if from_table is not None:
        hints = typing.get_type_hints(from_table)
        parameters = list(inspect.signature(from_table).parameters.values())[2:]
        return {p.name: (hints.get(p.name, Any), p.default) for p in parameters}
    from spacetime.problem.modules import field_types

    types = field_types(cls)
    out = {}
    for f in dataclasses.fields(cls):
        if f.init and f.name != "name":
            default = f.default if f.default is not dataclasses.MISSING else (
                f.default_factory() if f.default_factory is not dataclasses.MISSING else NO_DEFAULT)
            out[f.name] = (types.get(f.name, Any), default)
    return out


def build(cls: type, name: str, parameters: dict[str, Any], model_file: pathlib.Path | None) -> ForceElement:
    """The element of a [[forces]] table whose parameters are checked already."""
    from_table = getattr(cls, "from_table", None)
    if from_table is not None:
        return from_table(name, model_file, **parameters)
    return cls(name, **parameters)


class OsimContacts(SmoothContacts):
    """How [[forces]] type = "smooth_contacts" reads its contacts: from an .osim file."""

    @classmethod
    def from_table(cls, name: str, model_file: pathlib.Path | None, file: str | None = None) -> SmoothContacts:
        """SmoothContacts.from_osim of `file` (an .osim file: relative to the problem file, resolved
        by the reader), by default the [model]'s osim file."""
        path = file if file is not None else model_file
        if path is None or pathlib.Path(path).suffix.lower() != ".osim":
            raise ProblemError(f"force element '{name}': smooth_contacts reads its spheres from an .osim file: "
                               "give [model] osim, or file = an .osim file with SmoothSphereHalfSpaceForce elements")
        return SmoothContacts.from_osim(path, name=name)


for _name, _cls in (("muscles", Muscles), ("smooth_contacts", OsimContacts),
                    ("first_order_torque", FirstOrderTorque), ("joint_spring", JointSpring),
                  ("coordinate_actuator", CoordinateActuator)):
    FORCES.register(_name, _cls)


def type_name(element: ForceElement) -> str:
    """The [[forces]] type of an element: its registered name, else 'module:Class'."""
    cls = type(element)
    for name, registered in FORCE_ELEMENTS.items():
        if registered is cls or (registered is OsimContacts and cls is SmoothContacts):
            return name
    return f"{cls.__module__}:{cls.__qualname__}"
