"""Two frames kept apart along a world axis at every node: feet that do not cross."""

from __future__ import annotations

import math
from dataclasses import dataclass

from spacetime.errors import ProblemError
from spacetime.problem.constraints.base import check_frame
from spacetime.problem.modules import Constraint, check_range, register

_AXES = "xyz"


@register
@dataclass(frozen=True)
class FrameSeparation(Constraint):
    """lower <= (position of `frame` - position of `other`) along world `axis` <= upper at every
    node (m): a swing foot kept on its side of the stance foot (axis "y", lower a step width),
    which a model without collisions would otherwise pass through."""

    frame: str = ""
    other: str | None = None  # a frame name; None (not "") so that it is not read as a choice
    axis: str = "y"
    lower: float = -math.inf
    upper: float = math.inf
    name = "frame_separation"
    mx_ready = True
    needs = ("frame",)

    def __post_init__(self):
        if not self.frame or not self.other:
            raise ProblemError(f"{self.name}: give frame and other")
        if self.axis not in tuple(_AXES):
            raise ProblemError(f"{self.name}({self.frame}, {self.other}): axis must be one of x, y, z, got {self.axis!r}")
        check_range(f"{self.name}({self.frame}, {self.other})", self.lower, self.upper)

    def label(self) -> str:
        return f"{self.name}({self.frame} - {self.other} {self.axis})"

    def add(self, problem, nodes, nlp):
        for frame in (self.frame, self.other):
            check_frame(self.name, problem.model, frame)
        row = _AXES.index(self.axis)
        a = problem.model.frame_placement(self.frame).map(nodes.n)(nodes.q)[0][row, :]
        b = problem.model.frame_placement(self.other).map(nodes.n)(nodes.q)[0][row, :]
        nlp.constrain(self.label(), a - b, self.lower, self.upper)
