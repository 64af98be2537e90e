"""A body segment's absolute angular velocity within bounds."""

from __future__ import annotations

from dataclasses import dataclass

import casadi

from spacetime.problem.constraints.base import SegmentRange
from spacetime.problem.modules import register


@register
@dataclass(frozen=True)
class SegmentAngularVelocityRange(SegmentRange):
    """Absolute angular velocity of a segment about y (rad/s)."""

    name = "segment_angular_velocity_range"

    def function(self, model):
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        _, angular = model.frame_velocity(self.link)(q, v)
        return casadi.Function("segment_angular_velocity", [q, v], [angular[1]])
