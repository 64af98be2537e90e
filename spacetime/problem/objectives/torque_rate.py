"""Smoothness of actuation: squared torque rates integrated over time."""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np

from spacetime.problem.modules import Objective, joint_rows, register


@register
@dataclass(frozen=True)
class TorqueRate(Objective):
    """Smoothness of actuation: the time integral of squared torque rates, sum_j int (dtau_j/dt)^2 dt.

    The rate on each interval between consecutive dynamics nodes is the finite difference
    (tau_j(k+1) - tau_j(k)) / h_k, h_k the interval's duration (a decision when the duration is
    free), and the integral sums rate^2 h_k: exact for torques varying linearly between the nodes,
    so a torque of constant slope s gives s^2 times the span of the dynamics nodes (the whole
    duration, except for finite differences, whose dynamics nodes leave out the two ends).
    `joints`: default every actuated joint. Not an integrand at the nodes (the rate lives on the
    intervals), so it writes its own sum.
    """

    joints: list[str] | None = None
    name = "torque_rate"
    mx_ready = True
    lower_bound = 0.0  # squared rates

    def add(self, problem, nodes, nlp):
        rows = joint_rows(self.name, problem, self.joints)
        instants = nodes.fractions[list(nodes.dynamics_nodes)]
        h = casadi.DM(np.diff(instants)).T * nodes.duration  # (1, intervals)
        change = casadi.diff(nodes.tau[rows, :], 1, 1)  # along the nodes (columns)
        squared_rate = change**2 / casadi.repmat(h, len(rows), 1)  # (rate^2) h = change^2 / h
        nlp.minimize(self.label(), self.weight * casadi.sum2(casadi.sum1(squared_rate)))
