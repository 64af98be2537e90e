"""Range of motion: a joint's angle (or position) within bounds at every node."""

from __future__ import annotations

from dataclasses import dataclass

from spacetime.problem.constraints.base import JointQuantityRange
from spacetime.problem.modules import register


@register
@dataclass(frozen=True)
class JointRange(JointQuantityRange):
    """Range of motion: lower <= q[joint] <= upper (rad) at every node."""

    name = "joint_range"

    def rows(self, problem, nodes):
        return nodes.q, problem.model.configuration_index(self.joint), None
