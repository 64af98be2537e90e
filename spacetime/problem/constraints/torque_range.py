"""A joint's torque within bounds (a motor's limits) wherever Newton's laws hold."""

from __future__ import annotations

from dataclasses import dataclass

from spacetime.problem.constraints.base import JointQuantityRange
from spacetime.problem.modules import register


@register
@dataclass(frozen=True)
class TorqueRange(JointQuantityRange):
    """lower <= tau[joint] <= upper (N m) at every node where Newton's laws hold."""

    name = "torque_range"

    def rows(self, problem, nodes):
        return nodes.tau, problem.model.velocity_index(self.joint), nodes.dynamics_nodes
