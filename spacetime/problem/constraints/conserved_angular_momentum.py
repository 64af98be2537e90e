"""In flight, the angular momentum about the centre of mass is constant (see spacetime.problem.flight)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np

from spacetime.problem.flight import centroidal_angular_momentum, check_flight, moving_rows
from spacetime.problem.modules import Constraint, register


@register
@dataclass(frozen=True)
class ConservedAngularMomentum(Constraint):
    """In flight, the angular momentum about the centre of mass at every node equals the first
    node's (`centroidal_angular_momentum`; a planar model's only moving row is about y)."""

    name = "conserved_angular_momentum"
    mx_ready = True
    needs = ("floating_base", "flight")

    def add(self, problem, nodes, nlp):
        check_flight(problem, self.name)
        momentum = centroidal_angular_momentum(problem.model)
        rows = moving_rows(momentum, problem.model, self.name)
        L = momentum.map(nodes.n)(nodes.q, nodes.v)
        gap = L[:, 1:] - L[:, 0] @ np.ones((1, nodes.n - 1))
        nlp.constrain(self.name, casadi.vertcat(*[gap[r, :] for r in rows]), nodes=range(1, nodes.n))
