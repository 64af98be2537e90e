"""Effort: squared joint torques, summed over the nodes or integrated over time."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi

from spacetime.errors import ProblemError
from spacetime.problem.modules import Objective, register


@register
@dataclass(frozen=True)
class TorqueSquared(Objective):
    """Effort: weighted squared actuation torques summed over the nodes, sum_k sum_j w_j tau_jk^2.

    This is the seed's objective. With `integral = true` it is the time integral of squared
    torques by the transcription's quadrature (`Nodes.integral`: the trapezoidal rule over the
    nodes where Newton's laws hold, on even and uneven meshes; Simpson's for Hermite-Simpson);
    that form favours short motions. Without it every node where Newton's laws hold counts once,
    Hermite-Simpson's midpoints included. `weights` maps joint names to weights (default 1 for
    every actuated joint); `weight` scales the whole term.
    """

    weights: dict[str, float] = field(default_factory=dict)
    integral: bool = False
    name = "torque_squared"
    mx_ready = True
    lower_bound = 0.0  # a sum of squares (weights >= 0): a zero-torque motion is a global optimum

    def __post_init__(self):
        if not isinstance(self.weights, dict) or any(
                not isinstance(w, (int, float)) or w < 0 for w in self.weights.values()):
            raise ProblemError(f"{self.name}: weights must map joint names to non-negative numbers")
        super().__post_init__()

    def integrand(self, problem, nodes):
        """w_j tau_j^2, one row per actuated joint, at the dynamics nodes (N^2 m^2)."""
        unknown = set(self.weights) - set(problem.actuated)
        if unknown:
            raise ProblemError(f"{self.name}: weights for joints that are not actuated: {sorted(unknown)}; "
                               f"actuated: {problem.actuated}")
        rows = [self.weights.get(joint, 1.0) * nodes.tau[problem.model.velocity_index(joint), :] ** 2
                for joint in problem.actuated]
        return casadi.vertcat(*rows) if rows else casadi.DM.zeros(1, len(nodes.dynamics_nodes))

    def add(self, problem, nodes, nlp):
        if self.integral:
            super().add(problem, nodes, nlp)
            return
        nlp.minimize(self.label(), self.weight * casadi.sum1(casadi.sum2(self.integrand(problem, nodes))))
