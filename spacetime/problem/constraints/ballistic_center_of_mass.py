"""In flight, the centre of mass follows the ballistic parabola (see spacetime.problem.flight)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np

from spacetime.problem.flight import check_flight, moving_rows
from spacetime.problem.modules import Constraint, register


@register
@dataclass(frozen=True)
class BallisticCenterOfMass(Constraint):
    """In flight, the centre of mass at every node is where the parabola from the first node puts
    it: c(t) = c0 + c'0 t + g t^2 / 2 and c'(t) = c'0 + g t (g the model's gravity vector)."""

    name = "ballistic_center_of_mass"
    mx_ready = True
    needs = ("floating_base", "flight")

    def add(self, problem, nodes, nlp):
        check_flight(problem, self.name)
        model = problem.model
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        state = casadi.Function("com_state", [q, v], [casadi.vertcat(*model.center_of_mass(q, v))])
        positions = [r for r in moving_rows(state, model, self.name) if r < 3]
        rows = positions + [3 + r for r in positions]  # each moving coordinate and its velocity
        com = state.map(nodes.n)(nodes.q, nodes.v)
        t = nodes.time - nodes.time[0]  # (1, n)
        g = casadi.DM(model.gravity)
        c0, c0_velocity = com[0:3, 0], com[3:6, 0]
        ones = np.ones((1, nodes.n))
        expected = casadi.vertcat(c0 @ ones + c0_velocity @ t + g @ (t ** 2) / 2, c0_velocity @ ones + g @ t)
        gap = com - expected
        nlp.constrain(self.name, casadi.vertcat(*[gap[r, 1:] for r in rows]), nodes=range(1, nodes.n))
