"""No earlier heel strike: the walker's swing foot stays above the slope once the legs have split."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi

from spacetime.errors import ProblemError
from spacetime.problem.modules import Constraint, register


@register
@dataclass(frozen=True)
class SwingFootClearance(Constraint):
    """No earlier heel strike: at interior nodes, once the legs have split (swing foot ahead of
    the stance foot), the swing foot is above the slope.

    Written max(x, 0) * z >= 0, so it binds only ahead of the stance foot; behind it the foot may
    scuff through the slope, as the seed's model assumes (ground clearance by foot retraction).
    Without it, the periodic problem has a spurious zero-torque orbit whose swing foot passes
    through the slope.

    `retraction` (m) lets the swing foot be that far below the slope ahead of the stance foot: a
    swing leg longer than the stance leg (a leg-length discrepancy) cannot clear the slope near
    mid-stance, and is assumed shortened by the discrepancy (knee and ankle flexion a compass
    model does not have), as the seed assumes foot retraction behind the stance foot.
    """

    retraction: float = 0.0
    name = "swing_foot_clearance"
    mx_ready = True
    needs = ("walker",)

    def __post_init__(self):
        value = self.retraction
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value < math.inf:
            raise ProblemError(f"{self.name}: retraction must be a non-negative length (m), got {value!r}")

    def add(self, problem, nodes, nlp):
        walker = problem.require_walker(self.name)
        interior = range(1, nodes.n - 1)
        xz = walker.swing_foot_position.map(nodes.n - 2)(nodes.q[:, 1:-1])
        height = xz[1, :] + self.retraction if self.retraction else xz[1, :]
        nlp.constrain(self.name, casadi.fmax(xz[0, :], 0) * height, 0.0, math.inf, nodes=interior)
