"""The whole body's centre of mass at given coordinates at one node."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from spacetime.errors import ProblemError
from spacetime.problem.constraints.base import place
from spacetime.problem.modules import Constraint, register


@register
@dataclass(frozen=True)
class CenterOfMassPosition(Constraint):
    """The whole body's center of mass at the node at fraction `at` of the duration (0 the first
    node, 1 the last; it must be a node's instant) is at x, y and/or z (m, world axes; left out:
    free): the lowest point of a squat, the height of a jump."""

    at: float = 1.0
    x: float | None = None
    y: float | None = None
    z: float | None = None
    name = "center_of_mass_position"
    mx_ready = True

    def __post_init__(self):
        if isinstance(self.at, bool) or not isinstance(self.at, (int, float)) or not 0 <= self.at <= 1:
            raise ProblemError(f"{self.name}: at must be a fraction of the duration in [0, 1], got {self.at!r}")
        given = [value for value in (self.x, self.y, self.z) if value is not None]
        if not given or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                            for v in given):
            raise ProblemError(f"{self.name}: give x, y or z as finite numbers (m), got {self.x!r}, {self.y!r}, "
                               f"{self.z!r}")

    def add(self, problem, nodes, nlp):
        fractions = nodes.fractions
        k = int(np.argmin(np.abs(fractions - self.at)))
        if abs(fractions[k] - self.at) > 1e-9:
            raise ProblemError(f"{self.name}: no node at fraction {self.at} of the duration; the nodes are at "
                               f"{', '.join(f'{f:.6g}' for f in fractions)}")
        position, _ = problem.model.center_of_mass(nodes.q[:, k], nodes.v[:, k])
        place(nlp, f"{self.name}(at {self.at}", position, (self.x, self.y, self.z), k)
