"""An ideal actuator on one coordinate driven by a control: OpenSim's CoordinateActuator."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi
import numpy as np

from spacetime.errors import ProblemError
from spacetime.problem.forces.base import ForceElement


@dataclass(frozen=True)
class CoordinateActuator(ForceElement):
    """tau = optimal_force * u on `joint`, u the control "<name>/control" within [min_control,
    max_control] (OpenSim's CoordinateActuator: Moco's effort goals read u, not the torque; 2D_gait's
    lumbarAct has optimal_force 1 and controls in [-150, 150]). No states. The quantity
    "<name>/torque" is the generalized force."""

    joint: str = ""
    optimal_force: float = 1.0
    min_control: float = -math.inf
    max_control: float = math.inf

    def __post_init__(self):
        for key in ("optimal_force", "min_control", "max_control"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
                raise ProblemError(f"force element '{self.name}': {key} must be a number, got {value!r}")
        if not (math.isfinite(self.optimal_force) and self.optimal_force > 0):
            raise ProblemError(f"force element '{self.name}': optimal_force must be a positive finite number "
                               f"(N m, or N), got {self.optimal_force!r}")
        if self.min_control > self.max_control:
            raise ProblemError(f"force element '{self.name}': min_control {self.min_control} is above max_control "
                               f"{self.max_control}")

    def controls(self, model):
        return [f"{self.name}/control"]

    def control_bounds(self, model):
        return np.array([float(self.min_control)]), np.array([float(self.max_control)])

    def control_guess(self, model):
        lower, upper = self.control_bounds(model)
        if np.isfinite(lower[0]) and np.isfinite(upper[0]):
            return (lower + upper) / 2
        return np.clip(np.zeros(1), lower, upper)  # no torque when a bound is open, if the bounds allow it

    def _torque(self, model):
        one_dof = [j for j in model.joint_names if model.pinocchio.joints[model.joint_id(j)].nv == 1]
        if self.joint not in one_dof:
            raise ProblemError(f"force element '{self.name}': joint '{self.joint}' is not a one-DoF joint of the "
                               f"model; joints: {', '.join(one_dof)}")
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        x, u = casadi.SX.sym("x", 0), casadi.SX.sym("u", 1)
        return q, v, x, u, model.velocity_index(self.joint), self.optimal_force * u[0]

    def dynamics(self, model):
        q, v, x, u, row, torque = self._torque(model)
        tau = casadi.SX.zeros(model.nv)
        tau[row] = torque
        return casadi.Function(f"{self.name}_dynamics", [q, v, x, u], [casadi.SX(0, 1), tau],
                               ["q", "v", "x", "u"], ["xdot", "tau"])

    def quantities(self, model):
        q, v, x, u, _, torque = self._torque(model)
        return {f"{self.name}/torque": casadi.Function(f"{self.name}_torque", [q, v, x, u], [torque])}
