"""Every one-DoF joint within the position limits of its URDF."""

from __future__ import annotations

from dataclasses import dataclass

from spacetime.problem.modules import Constraint, register


@register
@dataclass(frozen=True)
class UrdfJointLimits(Constraint):
    """Every one-DoF joint within the position limits its URDF gives, at every node (joints whose
    limits are infinite, as a floating base's, are left free)."""

    name = "urdf_joint_limits"
    mx_ready = True

    def add(self, problem, nodes, nlp):
        model = problem.model
        lower, upper = model.lower_position_limit, model.upper_position_limit
        for joint in model.joint_names:
            j = model.pinocchio.joints[model.joint_id(joint)]
            i = j.idx_q
            # Pinocchio writes "no limit" as +-1.8e308 (the largest float), not as infinity
            if j.nq == 1 and j.nv == 1 and -1e300 < lower[i] and upper[i] < 1e300:
                nlp.constrain(f"{self.name}({joint})", nodes.q[i, :], lower[i], upper[i])
