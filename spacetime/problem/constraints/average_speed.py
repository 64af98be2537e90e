"""Average speed: a coordinate or the center of mass advances by speed times duration."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi

from spacetime.errors import ProblemError
from spacetime.problem.modules import Constraint, joint_rows, register

AXES = ("x", "y", "z")
MEASURES = ("distance", *AXES)


@register
@dataclass(frozen=True)
class AverageSpeed(Constraint):
    """The motion's average speed is `speed` (m/s, or rad/s for a rotation): d = speed * T, with d
    the distance between the center of mass's first and last positions, |com(T) - com(0)| (the
    default, `axis = "distance"`: Moco's MocoAverageSpeedGoal), its advance along a world axis
    (`axis = "x"`, "y" or "z": x(T) - x(0), which may be negative), or the change of the one-DoF
    joint `joint` (a pelvis translation). Written without dividing by T, so it holds for a free
    duration too."""

    speed: float = 0.0
    joint: str = ""
    axis: str = "distance"
    name = "average_speed"
    mx_ready = True

    def __post_init__(self):
        if isinstance(self.speed, bool) or not isinstance(self.speed, (int, float)) or not math.isfinite(self.speed):
            raise ProblemError(f"{self.name}: speed must be a number (m/s), got {self.speed!r}")
        if self.axis not in MEASURES:
            raise ProblemError(f"{self.name}: axis must be one of {', '.join(MEASURES)}, got {self.axis!r}")
        if not isinstance(self.joint, str):
            raise ProblemError(f"{self.name}: joint must be a joint's name, got {self.joint!r}")

    def label(self) -> str:
        return f"{self.name}({self.joint or 'center_of_mass ' + self.axis})"

    def add(self, problem, nodes, nlp):
        model = problem.model
        if self.joint:
            joint_rows(self.name, problem, [self.joint], of="model")
            row = model.configuration_index(self.joint)
            first, last = nodes.q[row, 0], nodes.q[row, -1]
        else:
            zero = casadi.DM.zeros(model.nv)
            first = model.center_of_mass(nodes.q[:, 0], zero)[0]
            last = model.center_of_mass(nodes.q[:, -1], zero)[0]
            if self.axis != "distance":
                first, last = first[AXES.index(self.axis)], last[AXES.index(self.axis)]
        travelled = casadi.norm_2(last - first) if self.axis == "distance" else last - first
        nlp.constrain(self.label(), travelled - self.speed * nodes.duration, nodes=[0])
