"""At rest at the first or last node."""

from __future__ import annotations

from dataclasses import dataclass

import casadi

from spacetime.problem.modules import Constraint, check_end_node, end_node, register


@register
@dataclass(frozen=True)
class Rest(Constraint):
    """At rest at the first ("initial") or last ("final") node: every joint's velocity and
    acceleration are zero, so the torques there are the static ones that hold the posture."""

    node: str = "initial"
    name = "rest"
    mx_ready = True

    def __post_init__(self):
        check_end_node(self.name, self.node)

    def add(self, problem, nodes, nlp):
        k = end_node(nodes, self.node)
        nlp.constrain(f"{self.name}({self.node})", casadi.vertcat(nodes.v[:, k], nodes.a[:, k]), nodes=[k])
