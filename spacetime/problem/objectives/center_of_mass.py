"""Centre-of-mass terms: its squared speed, or its squared deviation from a height, over time."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi

from spacetime.errors import ProblemError
from spacetime.problem.modules import Objective, register

CENTER_OF_MASS_TERMS = ("velocity", "height")


@register
@dataclass(frozen=True)
class CenterOfMass(Objective):
    """Center-of-mass terms (`model.center_of_mass`), integrated over the motion:
    `term = "velocity"`: the squared speed of the whole body's center of mass (m^2/s^2 times s),
    which favours a steady body; `"height"`: the squared deviation of its height (z, or the model's `up_axis`) from `height`
    (m; m^2 s), which holds the body at a level (a squat's depth, a walker's bobbing)."""

    term: str = "velocity"
    height: float = 0.0
    name = "center_of_mass"
    mx_ready = True
    lower_bound = 0.0  # squares
    integrand_nodes = "all"  # the centre of mass is known at every node

    def __post_init__(self):
        if self.term not in CENTER_OF_MASS_TERMS:
            raise ProblemError(f"{self.name}: unknown term {self.term!r}; choose one of "
                               f"{', '.join(CENTER_OF_MASS_TERMS)}")
        if isinstance(self.height, bool) or not isinstance(self.height, (int, float)) or not math.isfinite(self.height):
            raise ProblemError(f"{self.name}: height must be a number (m), got {self.height!r}")
        super().__post_init__()

    def label(self) -> str:
        return f"{self.name}({self.term})"

    def integrand(self, problem, nodes):
        """The squared speed (m^2/s^2) or squared height deviation (m^2) at every node, (1, n)."""
        model = problem.model
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        position, velocity = model.center_of_mass(q, v)
        value = casadi.sumsqr(velocity) if self.term == "velocity" else (position[model.up_axis] - self.height) ** 2
        per_node = casadi.Function(f"center_of_mass_{self.term}", [q, v], [value]).map(nodes.n)
        return per_node(nodes.q, nodes.v)
