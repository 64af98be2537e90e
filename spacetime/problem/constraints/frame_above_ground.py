"""A frame at or above the ground at every node."""

from __future__ import annotations

import math
from dataclasses import dataclass

from spacetime.errors import ProblemError
from spacetime.problem.constraints.base import check_frame
from spacetime.problem.modules import Constraint, register


@register
@dataclass(frozen=True)
class FrameAboveGround(Constraint):
    """A frame's origin at or above the ground (z >= 0, or y >= 0 for a y-up model: the model's
    `up_axis`) at every node: the foot in flight."""

    frame: str = ""
    name = "frame_above_ground"
    mx_ready = True
    needs = ("frame",)

    def __post_init__(self):
        if not self.frame:
            raise ProblemError(f"{self.name}: give the frame")

    def add(self, problem, nodes, nlp):
        check_frame(self.name, problem.model, self.frame)
        position = problem.model.frame_placement(self.frame).map(nodes.n)(nodes.q)[0]
        nlp.constrain(f"{self.name}({self.frame})", position[problem.model.up_axis, :], 0.0, math.inf)
