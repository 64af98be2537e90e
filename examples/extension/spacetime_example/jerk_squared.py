"""An objective module written outside spacetime: the squared jerk of the joints (Flash & Hogan
1985: hand movements between two points follow the least time integral of squared jerk)."""

from dataclasses import dataclass, field

import casadi
import numpy as np

import spacetime as st


@st.register
@dataclass(frozen=True)
class JerkSquared(st.Objective):
    """weight * sum over `joints` (default every actuated joint) of the time integral of the
    squared jerk, int (da/dt)^2 dt (m^2 s^-5 or rad^2 s^-5).

    The jerk on each interval is the finite difference (a[k+1] - a[k]) / h_k, h_k the interval's
    duration, and the integral sums jerk^2 h_k: exact for accelerations varying linearly between
    the nodes. A rest-to-rest move of D in T, with zero accelerations at both ends, has the least
    value 720 D^2 / T^5 (the quintic 10 s^3 - 15 s^4 + 6 s^5 of s = t / T).
    """

    joints: list[str] | None = None
    weight: float = field(default=1.0, kw_only=True)
    name = "jerk_squared"
    mx_ready = True
    lower_bound = 0.0  # a sum of squares

    def __post_init__(self):
        if isinstance(self.weight, bool) or not self.weight >= 0 or not np.isfinite(self.weight):
            raise st.ProblemError(f"{self.name}: weight must be a non-negative number, got {self.weight!r}")

    def add(self, problem, nodes, nlp):
        joints = list(problem.actuated) if self.joints is None else list(self.joints)
        unknown = [joint for joint in joints if joint not in problem.actuated]
        if unknown:
            raise st.ProblemError(f"{self.name}: {unknown} are not actuated joints; choose among "
                                  f"{', '.join(problem.actuated)}")
        rows = [problem.model.velocity_index(joint) for joint in joints]
        h = nodes.duration * casadi.DM(np.diff(nodes.fractions)).T  # (1, intervals)
        change = casadi.diff(nodes.a[rows, :], 1, 1)  # along the nodes (columns)
        nlp.minimize(self.name, self.weight * casadi.sum2(casadi.sum1(change**2 / casadi.repmat(h, len(rows), 1))))
