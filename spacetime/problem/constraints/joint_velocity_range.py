"""A joint's velocity within bounds at every node."""

from __future__ import annotations

from dataclasses import dataclass

from spacetime.problem.constraints.base import JointQuantityRange
from spacetime.problem.modules import register


@register
@dataclass(frozen=True)
class JointVelocityRange(JointQuantityRange):
    """lower <= v[joint] <= upper (rad/s) at every node; one side alone bounds lengthening speed."""

    name = "joint_velocity_range"

    def rows(self, problem, nodes):
        return nodes.v, problem.model.velocity_index(self.joint), None
