"""A linear spring and damper on one joint: a force element without states or controls."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi

from spacetime.errors import ProblemError
from spacetime.problem.forces.base import ForceElement


@dataclass(frozen=True)
class JointSpring(ForceElement):
    """tau = -stiffness (q - rest) - damping v on `joint` (N m/rad and N m s/rad, or N/m and N s/m
    on a prismatic joint): a passive tendon, a ligament, an elastic exoskeleton. The quantity
    "<name>/torque" is that torque."""

    joint: str = ""
    stiffness: float = 0.0
    rest: float = 0.0
    damping: float = 0.0

    def __post_init__(self):
        for key in ("stiffness", "rest", "damping"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ProblemError(f"force element '{self.name}': {key} must be a finite number, got {value!r}")

    def _torque(self, model):
        one_dof = [j for j in model.joint_names if model.pinocchio.joints[model.joint_id(j)].nv == 1]
        if self.joint not in one_dof:
            raise ProblemError(f"force element '{self.name}': joint '{self.joint}' is not a one-DoF joint of the "
                               f"model; joints: {', '.join(one_dof)}")
        joint = model.pinocchio.joints[model.joint_id(self.joint)]
        if joint.nq != 1:
            raise ProblemError(f"force element '{self.name}': joint '{self.joint}' has {joint.nq} configuration "
                               "entries (a continuous joint's cos, sin); a spring needs an angle or a length")
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        row, index = model.velocity_index(self.joint), joint.idx_q
        torque = -self.stiffness * (q[index] - self.rest) - self.damping * v[row]
        return q, v, row, torque

    def dynamics(self, model):
        q, v, row, torque = self._torque(model)
        tau = casadi.SX.zeros(model.nv)
        tau[row] = torque
        x, u = casadi.SX.sym("x", 0), casadi.SX.sym("u", 0)
        return casadi.Function(f"{self.name}_dynamics", [q, v, x, u], [casadi.SX(0, 1), tau],
                               ["q", "v", "x", "u"], ["xdot", "tau"])

    def quantities(self, model):
        q, v, _, torque = self._torque(model)
        x, u = casadi.SX.sym("x", 0), casadi.SX.sym("u", 0)
        return {f"{self.name}/torque": casadi.Function(f"{self.name}_torque", [q, v, x, u], [torque])}
