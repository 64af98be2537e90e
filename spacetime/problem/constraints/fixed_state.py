"""A given state (configuration and/or velocity) at the first or last node."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from spacetime.errors import ProblemError
from spacetime.problem.modules import Constraint, END_NODES, end_node, register


@register
@dataclass(frozen=True)
class FixedState(Constraint):
    """The state at the first ("initial") or last ("final") node equals q and/or v (rad, rad/s)."""

    node: str = "initial"
    q: list[float] | None = None
    v: list[float] | None = None
    name = "fixed_state"
    mx_ready = True

    def __post_init__(self):
        if self.node not in END_NODES:
            raise ProblemError(f"{self.name}: node must be 'initial' or 'final', got {self.node!r}")
        if self.q is None and self.v is None:
            raise ProblemError(f"{self.name}: give q, v or both")

    def add(self, problem, nodes, nlp):
        k = end_node(nodes, self.node)
        for label, value, quantity, size in (("q", self.q, nodes.q, problem.model.nq),
                                             ("v", self.v, nodes.v, problem.model.nv)):
            if value is None:
                continue
            value = np.asarray(value, dtype=float)
            if value.shape != (size,):
                raise ProblemError(f"{self.name}: {label} needs {size} values, got {value.shape}")
            gap = quantity[:, k] - value
            if label == "q" and problem.model.nq != problem.model.nv:
                # On the Lie group (a free-flyer's quaternion): nv rows, so that with the
                # transcription's unit-norm row the configuration is fixed without redundancy.
                if not pin.isNormalized(problem.model.pinocchio, value, 1e-9):
                    raise ProblemError(f"{self.name}: q is not a valid configuration (a quaternion of unit norm)")
                gap = problem.model.difference(value, quantity[:, k])
            nlp.constrain(f"{self.name}({self.node} {label})", gap, nodes=[k])
