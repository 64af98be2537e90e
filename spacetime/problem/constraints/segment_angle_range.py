"""A body segment's absolute angle (its orientation in space) within bounds."""

from __future__ import annotations

from dataclasses import dataclass

import casadi

from spacetime.problem.constraints.base import SegmentRange
from spacetime.problem.modules import register


@register
@dataclass(frozen=True)
class SegmentAngleRange(SegmentRange):
    """Absolute angle of a segment (rad): its frame's rotation about y from upright, positive
    leaning forward (+x); within (-pi, pi]. For limits on a segment's orientation in space, where
    `joint_range` limits the angle between two segments."""

    name = "segment_angle_range"

    def function(self, model):
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        _, rotation = model.frame_placement(self.link)(q)
        return casadi.Function("segment_angle", [q, v], [casadi.atan2(rotation[0, 2], rotation[2, 2])])
