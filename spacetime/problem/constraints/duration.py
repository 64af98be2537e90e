"""Bounds on a phase's duration."""

from __future__ import annotations

import math
from dataclasses import dataclass

from spacetime.errors import ProblemError
from spacetime.problem.modules import Constraint, check_range, register


@register
@dataclass(frozen=True)
class Duration(Constraint):
    """lower <= duration of the phase <= upper (s)."""

    lower: float = 0.0
    upper: float = math.inf
    name = "duration"
    mx_ready = True

    def __post_init__(self):
        check_range(self.name, self.lower, self.upper)
        if self.lower < 0:
            raise ProblemError(f"{self.name}: lower {self.lower} s is negative")

    def add(self, problem, nodes, nlp):
        nlp.constrain(self.name, nodes.duration, self.lower, self.upper, nodes=[nodes.n - 1])
