"""The walker's heel strike as a constraint: the swing foot lands on the slope at the last node."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi

from spacetime.errors import ProblemError
from spacetime.problem.modules import Constraint, register


@register
@dataclass(frozen=True)
class HeelStrike(Constraint):
    """The swing foot lands on the slope at the last node, ahead of the stance foot by at least
    `min_step_length` (m), and the trailing foot leaves the ground after the impact."""

    min_step_length: float = 0.05
    step_length: float | None = None  # exactly this (m), instead of at least min_step_length
    name = "heel_strike"
    mx_ready = True
    needs = ("walker",)

    def __post_init__(self):
        for key in ("min_step_length", "step_length"):
            value = getattr(self, key)
            if value is None and key == "step_length":
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
                raise ProblemError(f"{self.name}: {key} must be a non-negative number (m), got {value!r}")

    def add(self, problem, nodes, nlp):
        walker = problem.require_walker(self.name)
        q_end, v_end = nodes.q[:, -1], nodes.v[:, -1]
        xz = walker.swing_foot_position(q_end)
        last = [nodes.n - 1]
        nlp.constrain(f"{self.name}(foot on slope)", xz[1], nodes=last)
        if self.step_length is None:
            nlp.constrain(f"{self.name}(step length)", xz[0], self.min_step_length, math.inf, nodes=last)
        else:
            nlp.constrain(f"{self.name}(step length)", xz[0] - self.step_length, nodes=last)
        descent = swing_foot_height_rate(walker)(q_end, v_end)
        nlp.constrain(f"{self.name}(foot descending)", descent, -math.inf, 0.0, nodes=last)
        lift = walker.trailing_foot_velocity(q_end, v_end)[1]
        nlp.constrain(f"{self.name}(trailing foot lifts off)", lift, 0.0, math.inf, nodes=last)


def swing_foot_height_rate(walker) -> casadi.Function:
    """(q, v) -> d/dt of the swing foot's height above the slope; a function, so that it applies
    to any symbols (a derivative with respect to a slice of MX decisions is not defined)."""
    q, v = casadi.SX.sym("q", walker.nq), casadi.SX.sym("v", walker.model.nv)
    return casadi.Function("swing_foot_height_rate", [q, v],
                           [casadi.jtimes(walker.swing_foot_position(q)[1], q, v)])
