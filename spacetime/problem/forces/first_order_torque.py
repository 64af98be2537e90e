"""An ideal motor on one joint driven through first-order activation dynamics: an actuator delay."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi
import numpy as np

from spacetime.errors import ProblemError
from spacetime.problem.forces.base import ForceElement


@dataclass(frozen=True)
class FirstOrderTorque(ForceElement):
    """tau = peak * a on `joint`, with da/dt = (e - a) / time_constant: the activation a (state
    "<name>/activation") follows the excitation e (control "<name>/excitation") with a lag.

    Both lie in [lower, upper] (default [-1, 1]: a motor that pushes either way; [0, 1] for one
    that only pulls, like a muscle). `peak` in N m (N on a prismatic joint), `time_constant` in s.
    The quantity "<name>/torque" is peak * a.
    """

    joint: str = ""
    peak: float = 1.0
    time_constant: float = 0.05
    lower: float = -1.0
    upper: float = 1.0

    def __post_init__(self):
        for key in ("peak", "time_constant", "lower", "upper"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ProblemError(f"force element '{self.name}': {key} must be a finite number, got {value!r}")
        if not self.time_constant > 0:
            raise ProblemError(f"force element '{self.name}': time_constant must be positive (s), "
                               f"got {self.time_constant}")
        if self.lower > self.upper:
            raise ProblemError(f"force element '{self.name}': lower {self.lower} is above upper {self.upper}")

    def _row(self, model) -> int:
        one_dof = [j for j in model.joint_names if model.pinocchio.joints[model.joint_id(j)].nv == 1]
        if self.joint not in one_dof:
            raise ProblemError(f"force element '{self.name}': joint '{self.joint}' is not a one-DoF joint of the "
                               f"model; joints: {', '.join(one_dof)}")
        return model.velocity_index(self.joint)

    def states(self, model):
        return [f"{self.name}/activation"]

    def controls(self, model):
        return [f"{self.name}/excitation"]

    def state_bounds(self, model):
        return np.array([self.lower]), np.array([self.upper])

    def control_bounds(self, model):
        return np.array([self.lower]), np.array([self.upper])

    def state_guess(self, model):
        """At rest: zero activation (the nearest bound when zero is out of bounds). The controls'
        guess is the base's, the middle of their bounds (Moco's default guess)."""
        return np.array([min(max(0.0, self.lower), self.upper)])

    def dynamics(self, model):
        row = self._row(model)
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        a, e = casadi.SX.sym("a"), casadi.SX.sym("e")
        tau = casadi.SX.zeros(model.nv)
        tau[row] = self.peak * a
        return casadi.Function(f"{self.name}_dynamics", [q, v, a, e], [(e - a) / self.time_constant, tau],
                               ["q", "v", "x", "u"], ["xdot", "tau"])

    def quantities(self, model):
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        a, e = casadi.SX.sym("a"), casadi.SX.sym("e")
        return {f"{self.name}/torque": casadi.Function(f"{self.name}_torque", [q, v, a, e], [self.peak * a])}
