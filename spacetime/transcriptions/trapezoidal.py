"""Trapezoidal direct collocation: the trapezoidal rule's defects over the implicit-collocation base."""

from __future__ import annotations

from dataclasses import dataclass

import casadi

from spacetime.transcriptions.base import ImplicitCollocation
from spacetime.transcriptions.helpers import unit_norm_rows


@dataclass(frozen=True)
class Trapezoidal(ImplicitCollocation):
    """Trapezoidal direct collocation with implicit inverse dynamics.

    Decisions are the duration and q, v, a at n instants; the trapezoidal rule links them
    (q[k+1] - q[k] = dt (v[k] + v[k+1]) / 2, and the same for v and a), and Newton's laws hold
    at every node as tau = RNEA(q, v, a). The velocities are decisions, so the end nodes are
    the states just after and just before the impacts. Second-order accurate in dt, like the
    finite differences, but the optimizer may leave the trajectory kinematically inconsistent
    on its way to the solution.

    With a free-flyer (nq != nv) the q link holds on the configuration's Lie group,
    difference(q[k], q[k+1]) = dt (v[k] + v[k+1]) / 2 (Pinocchio's difference), and each
    quaternion keeps unit norm at every node.
    """

    nodes: int = 100
    mesh: tuple[float, ...] | None = None  # the node instants as fractions of the duration; None: even
    name = "trapezoidal"
    order = 2  # of the state's error in the time step
    min_nodes = 3
    lie_group = True

    def defects(self, model, state, x, rate, h):
        intervals = range(1, self.nodes)
        on_group = state == "q" and model.nq != model.nv
        # on the configuration's Lie group: q[k+1] = q[k] (+) h (v[k] + v[k+1]) / 2
        step = model.difference.map(self.nodes - 1)(x[:, :-1], x[:, 1:]) if on_group else x[:, 1:] - x[:, :-1]
        found = [(state, step - h / 2 * (rate[:, 1:] + rate[:, :-1]), intervals)]
        if on_group:  # difference reads only the direction of a quaternion
            found += [("unit quaternion", casadi.sum1(x[rows, :] ** 2) - 1, None) for rows in unit_norm_rows(model)]
        return found
