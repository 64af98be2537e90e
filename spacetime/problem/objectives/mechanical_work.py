"""Mechanical work of the joints (absolute or positive), or the walker's cost of transport."""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np
import pinocchio as pin

from spacetime.errors import ProblemError
from spacetime.problem.modules import Objective, joint_rows, register
from spacetime.problem.objectives.base import smooth_absolute

WORK_KINDS = ("absolute", "positive", "cost_of_transport")


@register
@dataclass(frozen=True)
class MechanicalWork(Objective):
    """Mechanical work of the joints: the time integral of the joint powers P_j = tau_j qdot_j.

    `work = "absolute"` integrates |P_j| (total work done, positive and negative), `"positive"`
    only max(P_j, 0) (the work motors must supply; braking is free), `"cost_of_transport"` the
    positive work divided by body weight times the distance walked (dimensionless; walkers only:
    the distance is the step length, the swing foot's x along the slope at the last node).
    |.| and max(., 0) are not differentiable at zero power, where a passive motion sits, so they
    are smoothed: |P| ~ sqrt(P^2 + eps^2) - eps (exact at P = 0, within eps of |P|) and
    max(P, 0) ~ (P + that) / 2; `epsilon` is in watts, per joint, so the integral is within
    epsilon * duration (J) of the exact one per joint. The smoothed positive power tends to
    -eps/2 for strongly negative power, so braking is even slightly rewarded: alone, positive
    work does not single out one gait among those that do no positive work; add effort. The powers are taken at the dynamics nodes
    and integrated by the transcription's quadrature (`Nodes.integral`). `joints`: default every
    actuated joint.
    """

    work: str = "positive"
    joints: list[str] | None = None
    epsilon: float = 1e-2
    name = "mechanical_work"
    mx_ready = True

    def lower_bound(self, problem) -> float | None:
        # sqrt(P^2 + eps^2) - eps >= 0; the smoothed positive power goes down to -eps/2 (braking)
        return 0.0 if self.work == "absolute" else None

    def __post_init__(self):
        if self.work not in WORK_KINDS:
            raise ProblemError(f"{self.name}: unknown work {self.work!r}; choose one of {', '.join(WORK_KINDS)}")
        if isinstance(self.epsilon, bool) or not isinstance(self.epsilon, (int, float)) or not self.epsilon > 0:
            raise ProblemError(f"{self.name}: epsilon must be a positive power (W), got {self.epsilon!r}")
        super().__post_init__()

    def label(self) -> str:
        return f"{self.name}({self.work})"

    def power(self, problem, nodes):
        """Joint powers tau_j qdot_j (W), (joints, dynamics nodes)."""
        rows = joint_rows(self.name, problem, self.joints)
        return nodes.tau[rows, :] * nodes.v[rows, list(nodes.dynamics_nodes)]

    def integrand(self, problem, nodes):
        """The smoothed absolute or positive joint powers (W), (joints, dynamics nodes)."""
        power = self.power(problem, nodes)
        if self.work == "absolute":
            return smooth_absolute(power, self.epsilon)
        return (power + smooth_absolute(power, self.epsilon)) / 2

    def add(self, problem, nodes, nlp):
        if self.work != "cost_of_transport":
            super().add(problem, nodes, nlp)
            return
        if problem.walker is None:
            raise ProblemError(f"{problem.name}: {self.name} work 'cost_of_transport' needs a walker (the "
                               "distance is its step length); use work 'positive' for other motions")
        total = casadi.sum1(nodes.integral(self.integrand(problem, nodes)))
        distance = problem.walker.swing_foot_position(nodes.q[:, nodes.n - 1])[0]
        weight_n = pin.computeTotalMass(problem.model.pinocchio) * float(np.linalg.norm(problem.model.gravity))
        nlp.minimize(self.label(), self.weight * (total / (weight_n * distance)))
