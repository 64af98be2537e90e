"""The joint-acceleration objective: a regularisation against motions the grid does not resolve."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi

from spacetime.errors import ProblemError
from spacetime.problem.modules import Objective, register


@register
@dataclass(frozen=True)
class JointAccelerationSquared(Objective):
    """weight * time integral of the actuated joints' squared accelerations (rad^2 s^-3), the
    floating base's left out, by the transcription's quadrature (`Nodes.integral`) over the nodes
    where Newton's laws hold: a regularisation against motions between the nodes that the grid
    does not resolve (the Witkin & Kass jump's flight, examples/jump)."""

    weight: float = field(default=1.0, kw_only=True)
    name = "joint_acceleration_squared"
    mx_ready = True

    def __post_init__(self):
        weight = self.weight
        if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight >= 0 or not math.isfinite(weight):
            raise ProblemError(f"{self.name}: weight must be a non-negative number, got {weight!r}")

    def add(self, problem, nodes, nlp):
        rows = [problem.model.velocity_index(joint) for joint in problem.actuated]
        squared = nodes.a[rows, list(nodes.dynamics_nodes)] ** 2
        nlp.minimize(self.name, self.weight * casadi.sum1(nodes.integral(squared)))
