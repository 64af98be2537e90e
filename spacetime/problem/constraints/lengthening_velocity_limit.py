"""Spasticity: a joint turns no faster than a threshold in the direction that stretches a muscle."""

from __future__ import annotations

import math
from dataclasses import dataclass

from spacetime.errors import ProblemError
from spacetime.problem.constraints.base import check_joint
from spacetime.problem.modules import Constraint, register


@register
@dataclass(frozen=True)
class LengtheningVelocityLimit(Constraint):
    """Spasticity: a joint turns no faster than `threshold` (rad/s) in the direction that
    lengthens the spastic muscle; the other direction is free.

    `lengthening` is the sign of the joint velocity that stretches the muscle ("negative" or
    "positive"). For the compass walker's `hip_joint` (hip angle = swing leg minus stance leg), the
    hip velocity is negative while the swing leg swings forward: that stretches the swing hip's
    extensors (hamstrings, gluteus maximus), so spastic hamstrings are `lengthening = "negative"`.
    The same bound as `joint_velocity_range` with one side, named for what it models.
    """

    joint: str = ""
    threshold: float = math.inf
    lengthening: str = "negative"
    name = "lengthening_velocity_limit"
    mx_ready = True
    needs = ("joint",)

    def __post_init__(self):
        if self.lengthening not in ("negative", "positive"):
            raise ProblemError(f"{self.name}: lengthening must be 'negative' or 'positive' (the sign of the "
                               f"joint velocity that stretches the muscle), got {self.lengthening!r}")
        value = self.threshold
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
            raise ProblemError(f"{self.name}: threshold must be a non-negative speed (rad/s, or "
                               f"threshold_deg_per_s), got {value!r}")
        if not self.joint:
            raise ProblemError(f"{self.name}: give the joint")

    def add(self, problem, nodes, nlp):
        check_joint(self.name, problem.model, self.joint)
        i = problem.model.velocity_index(self.joint)
        lower, upper = (-self.threshold, math.inf) if self.lengthening == "negative" else (-math.inf, self.threshold)
        nlp.constrain(f"{self.name}({self.joint})", nodes.v[i, :], lower, upper)
