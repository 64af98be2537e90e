"""Joint-angle tracking of a reference (motion capture, a CSV or OpenSim .mot file)."""

from __future__ import annotations

from dataclasses import dataclass, field

from spacetime.errors import ProblemError
from spacetime.problem.modules import joint_rows, register
from spacetime.problem.objectives.base import ReferenceTracking


@register
@dataclass(frozen=True)
class Tracking(ReferenceTracking):
    """Joint-angle tracking, for example of motion capture: sum_j int (q_j(t) - q_ref_j(t))^2 dt
    (rad^2 s) over the one-DoF `joints`. The reference is `times` (s) and `values` (rad; in a
    problem file `values_deg` for degrees), one row per time and one column per joint, or `file`,
    a CSV file with a `time` column and a column per joint, or an OpenSim `.mot` file."""

    joints: list[str] = field(default_factory=list)
    name = "tracking"
    needs = ("joint",)

    def __post_init__(self):
        if not self.joints or not all(isinstance(j, str) for j in self.joints):
            raise ProblemError(f"{self.name}: give the joints to track, a list of joint names")
        self.reference()

    def columns(self) -> list[str]:
        return list(self.joints)

    def motion(self, problem, nodes):
        joint_rows(self.name, problem, self.joints, of="model")
        rows = [problem.model.configuration_index(j) for j in self.joints]
        return nodes.q[rows, :]
