"""The duration of the motion as a cost."""

from __future__ import annotations

from dataclasses import dataclass

from spacetime.problem.modules import Objective, register


@register
@dataclass(frozen=True)
class MinimumTime(Objective):
    """The duration of the motion (s), weighted: the fastest motion the constraints allow, or
    with other terms a trade-off between speed and effort. Not an integral: its own `add`."""

    name = "minimum_time"
    mx_ready = True

    def lower_bound(self, problem) -> float:
        return problem.duration_bounds()[0]

    def add(self, problem, nodes, nlp):
        nlp.minimize(self.label(), self.weight * nodes.duration)
