"""The joint-acceleration objective: a regularisation against motions the grid does not resolve."""

from __future__ import annotations

from dataclasses import dataclass

from spacetime.problem.modules import Objective, register


@register
@dataclass(frozen=True)
class JointAccelerationSquared(Objective):
    """weight * time integral of the actuated joints' squared accelerations (rad^2 s^-3), the
    floating base's left out, by the transcription's quadrature (`Nodes.integral`) over the nodes
    where Newton's laws hold: a regularisation against motions between the nodes that the grid
    does not resolve (the Witkin & Kass jump's flight, examples/jump)."""

    name = "joint_acceleration_squared"
    mx_ready = True

    def integrand(self, problem, nodes):
        """The actuated joints' squared accelerations, (joints, dynamics nodes)."""
        rows = [problem.model.velocity_index(joint) for joint in problem.actuated]
        return nodes.a[rows, list(nodes.dynamics_nodes)] ** 2
