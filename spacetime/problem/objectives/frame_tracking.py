"""A frame's path tracking a reference (a marker, a hand, a foot)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi

from spacetime.errors import ProblemError
from spacetime.problem.constraints.base import check_frame
from spacetime.problem.modules import register
from spacetime.problem.objectives.base import ReferenceTracking


@register
@dataclass(frozen=True)
class FrameTracking(ReferenceTracking):
    """A frame's path: sum over `axes` of int (p_i(t) - p_ref_i(t))^2 dt (m^2 s), p the frame's
    origin in world axes: a marker, a hand, a foot. The reference is `times` (s) and `values` (m),
    one column per axis, or `file`, a CSV file with a `time` column and one per axis (x, y, z)."""

    frame: str = ""
    axes: str = "xyz"
    name = "frame_tracking"
    needs = ("frame",)

    def __post_init__(self):
        if not self.frame:
            raise ProblemError(f"{self.name}: give the frame to track")
        if not self.axes or any(a not in "xyz" for a in self.axes) or len(set(self.axes)) != len(self.axes):
            raise ProblemError(f"{self.name}({self.frame}): axes must be distinct letters among x, y, z, "
                               f"got {self.axes!r}")
        self.reference()

    def label(self) -> str:
        return f"{self.name}({self.frame})"

    def columns(self) -> list[str]:
        return list(self.axes)

    def motion(self, problem, nodes):
        check_frame(self.name, problem.model, self.frame)
        q = casadi.SX.sym("q", problem.model.nq)
        position, _ = problem.model.frame_placement(self.frame)(q)
        rows = ["xyz".index(a) for a in self.axes]
        return casadi.Function("frame_path", [q], [position[rows]]).map(nodes.n)(nodes.q)
