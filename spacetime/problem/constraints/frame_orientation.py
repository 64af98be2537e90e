"""A frame keeps its first node's orientation."""

from __future__ import annotations

from dataclasses import dataclass

import casadi

from spacetime.errors import ProblemError
from spacetime.problem.constraints.base import check_frame
from spacetime.problem.modules import Constraint, register


@register
@dataclass(frozen=True)
class FrameOrientation(Constraint):
    """A frame keeps its first-node orientation at every node: a trunk kept level, a tray held flat.

    Written as the axial vector of R0^T Rk's antisymmetric part, sin(angle) times the axis of the
    rotation from the first node's orientation: three rows, zero for no rotation."""

    frame: str = ""
    name = "frame_orientation"
    mx_ready = True
    needs = ("frame",)

    def __post_init__(self):
        if not self.frame:
            raise ProblemError(f"{self.name}: give the frame")

    def add(self, problem, nodes, nlp):
        check_frame(self.name, problem.model, self.frame)
        q0, q = casadi.SX.sym("q0", problem.model.nq), casadi.SX.sym("q", problem.model.nq)
        placement = problem.model.frame_placement(self.frame)
        relative = placement(q0)[1].T @ placement(q)[1]
        axial = casadi.vertcat(relative[2, 1] - relative[1, 2], relative[0, 2] - relative[2, 0],
                               relative[1, 0] - relative[0, 1]) / 2
        turn = casadi.Function("frame_turn", [q0, q], [axial]).map(nodes.n - 1)
        nlp.constrain(f"{self.name}({self.frame})", turn(casadi.repmat(nodes.q[:, 0], 1, nodes.n - 1), nodes.q[:, 1:]),
                      nodes=range(1, nodes.n))
