"""A frame's origin at given coordinates at the first or last node."""

from __future__ import annotations

import math
from dataclasses import dataclass

from spacetime.errors import ProblemError
from spacetime.problem.constraints.base import check_frame, place
from spacetime.problem.modules import Constraint, check_end_node, end_node, register


@register
@dataclass(frozen=True)
class FramePosition(Constraint):
    """A frame's origin at the first ("initial") or last ("final") node is at x, y and/or z (m,
    world axes; a coordinate left out is free): the hands on a box's handles, a foot on a mark."""

    frame: str = ""
    node: str = "initial"
    x: float | None = None
    y: float | None = None
    z: float | None = None
    name = "frame_position"
    mx_ready = True
    needs = ("frame",)

    def __post_init__(self):
        check_end_node(self.name, self.node)
        if not self.frame:
            raise ProblemError(f"{self.name}: give the frame")
        given = [(axis, value) for axis, value in zip("xyz", (self.x, self.y, self.z)) if value is not None]
        if not given:
            raise ProblemError(f"{self.name}({self.frame}): give x, y or z (m)")
        for axis, value in given:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ProblemError(f"{self.name}({self.frame}): {axis} must be a number (m), got {value!r}")

    def add(self, problem, nodes, nlp):
        check_frame(self.name, problem.model, self.frame)
        k = end_node(nodes, self.node)
        position, _ = problem.model.frame_placement(self.frame)(nodes.q[:, k])
        place(nlp, f"{self.name}({self.frame}", position, (self.x, self.y, self.z), k)
