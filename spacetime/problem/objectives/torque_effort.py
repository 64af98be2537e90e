"""Effort with an exponent: the time integral of |torque|^p, optionally per distance travelled (Moco's
MocoControlGoal on torques)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi

from spacetime.errors import ProblemError
from spacetime.problem.modules import Objective, register


@register
@dataclass(frozen=True)
class TorqueEffort(Objective):
    """Moco's MocoControlGoal on joint torques: weight * int sum_j w_j |tau_j|^p dt, by the
    transcription's quadrature over the nodes where Newton's laws hold; divided by the distance
    the center of mass travels (|com(T) - com(0)|, Moco's divide_by_displacement) and/or by the
    duration when asked. `exponent` p is an integer >= 2 (Moco's rule; |x|^p is then twice
    differentiable); p = 2 is `torque_squared` with integral = true. `weights` maps actuated
    joints to weights (default 1)."""

    exponent: int = 2
    weights: dict[str, float] = field(default_factory=dict)
    divide_by_displacement: bool = False
    divide_by_duration: bool = False
    name = "torque_effort"
    mx_ready = True
    lower_bound = 0.0

    def __post_init__(self):
        if isinstance(self.exponent, bool) or not isinstance(self.exponent, int) or self.exponent < 2:
            raise ProblemError(f"{self.name}: exponent must be an integer >= 2, got {self.exponent!r}")
        if not isinstance(self.weights, dict) or any(
                isinstance(w, bool) or not isinstance(w, (int, float)) or not (w >= 0 and math.isfinite(w))
                for w in self.weights.values()):
            raise ProblemError(f"{self.name}: weights must map joint names to non-negative numbers")
        for flag in ("divide_by_displacement", "divide_by_duration"):
            if not isinstance(getattr(self, flag), bool):
                raise ProblemError(f"{self.name}: {flag} must be true or false, got {getattr(self, flag)!r}")
        super().__post_init__()

    def label(self) -> str:
        return f"{self.name}(p={self.exponent})"

    def integrand(self, problem, nodes):
        """w_j |tau_j|^p, one row per actuated joint, at the dynamics nodes."""
        unknown = set(self.weights) - set(problem.actuated)
        if unknown:
            raise ProblemError(f"{self.name}: weights for joints that are not actuated: {sorted(unknown)}; "
                               f"actuated: {problem.actuated}")
        rows = []
        for joint in problem.actuated:
            tau = nodes.tau[problem.model.velocity_index(joint), :]
            power = tau**self.exponent if self.exponent % 2 == 0 else casadi.fabs(tau) ** self.exponent
            rows.append(self.weights.get(joint, 1.0) * power)
        return casadi.vertcat(*rows) if rows else casadi.DM.zeros(1, len(nodes.dynamics_nodes))

    def add(self, problem, nodes, nlp):
        value = casadi.sum1(nodes.integral(self.integrand(problem, nodes)))
        if self.divide_by_displacement:
            value = value / displacement(problem.model, nodes)
        if self.divide_by_duration:
            value = value / nodes.duration
        nlp.minimize(self.label(), self.weight * value)


def displacement(model, nodes):
    """|com(T) - com(0)|: the distance between the center of mass's first and last positions."""
    zero = casadi.DM.zeros(model.nv)
    first, _ = model.center_of_mass(nodes.q[:, 0], zero)
    last, _ = model.center_of_mass(nodes.q[:, -1], zero)
    return casadi.norm_2(last - first)
