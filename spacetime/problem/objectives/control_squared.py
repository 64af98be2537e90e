"""Effort on force elements' controls (excitations): the integral of |u|^exponent (Moco's MocoControlGoal)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi

from spacetime.errors import ProblemError
from spacetime.problem.constraints.state_bounds import matching
from spacetime.problem.modules import Objective, motion_integral, register


@register
@dataclass(frozen=True)
class ControlSquared(Objective):
    """Effort: sum over the controls matching `pattern` (a regular expression over their whole
    names, ".*/excitation"; default None: every control but the derivative controls, such as an
    implicit tendon's dF~T/dt, as Moco's MocoControlGoal) of the time integral of
    |u|^exponent, by the transcription's quadrature over every node (the controls are decisions at
    every node). `exponent` is an integer >= 2 (Moco's effort exponent; 2: squared excitations);
    with `divide_by_displacement` the integral is divided by that coordinate's change over the
    motion, q[joint](end) - q[joint](start) (the distance travelled, for a cost per metre: keep
    it positive with a constraint). Lower bound 0 when not divided."""

    pattern: str | None = None
    exponent: int = 2
    divide_by_displacement: str | None = None
    name = "control_squared"
    mx_ready = True
    needs = ("forces",)
    integrand_nodes = "all"

    def __post_init__(self):
        if isinstance(self.exponent, bool) or not isinstance(self.exponent, int) or self.exponent < 2:
            raise ProblemError(f"{self.name}: exponent must be an integer >= 2, got {self.exponent!r}")
        super().__post_init__()

    def lower_bound(self, problem):
        return 0.0 if self.divide_by_displacement is None else None  # a sum of non-negative powers

    def label(self):
        return self.name if self.pattern is None else f"{self.name}({self.pattern})"

    def integrand(self, problem, nodes):
        """|u|^exponent, one row per matching control, at every node."""
        if self.pattern is None:  # every control that is an input, not a state's derivative
            rows = [i for i, name in enumerate(nodes.control_names) if name not in nodes.derivative_controls]
            if not rows:  # no control at all (or only derivatives): say so as a pattern that matches none
                matching(self.name, "control", ".*", tuple(n for n in nodes.control_names
                                                         if n not in nodes.derivative_controls))
        else:
            rows = matching(self.name, "control", self.pattern, nodes.control_names)
        u = nodes.u[rows, :]
        return u**self.exponent if self.exponent % 2 == 0 else (u**2) ** (self.exponent / 2)

    def add(self, problem, nodes, nlp):
        integral = casadi.sum1(motion_integral(nodes, self.integrand(problem, nodes)))
        if self.divide_by_displacement is not None:
            model = problem.model
            joint = self.divide_by_displacement
            one_dof = [j for j in model.joint_names if model.pinocchio.joints[model.joint_id(j)].nv == 1]
            if joint not in one_dof:
                raise ProblemError(f"{self.name}: divide_by_displacement '{joint}' is not a one-DoF joint of the "
                                   f"model; joints: {', '.join(one_dof)}")
            row = model.pinocchio.joints[model.joint_id(joint)].idx_q
            integral = integral / (nodes.q[row, -1] - nodes.q[row, 0])
        nlp.minimize(self.label(), self.weight * integral)
