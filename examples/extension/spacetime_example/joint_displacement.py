"""A constraint module written outside spacetime: how far one joint moves over the motion."""

from dataclasses import dataclass

import spacetime as st


@st.register
@dataclass(frozen=True)
class JointDisplacement(st.Constraint):
    """The joint's coordinate changes by `distance` (m for a prismatic joint, rad for a revolute
    one) from the first node to the last: where the motion starts is left to other constraints."""

    joint: str = ""
    distance: float = 0.0
    name = "joint_displacement"
    mx_ready = True

    def __post_init__(self):
        if not self.joint:
            raise st.ProblemError(f"{self.name}: give the joint")

    def add(self, problem, nodes, nlp):
        if self.joint not in problem.model.joint_names:
            raise st.ProblemError(f"{self.name}: '{self.joint}' is not a joint of the model; joints: "
                                  f"{', '.join(problem.model.joint_names)}")
        row = problem.model.configuration_index(self.joint)
        nlp.constrain(f"{self.name}({self.joint})", nodes.q[row, nodes.n - 1] - nodes.q[row, 0] - self.distance,
                      nodes=[nodes.n - 1])
