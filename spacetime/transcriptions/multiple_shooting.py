"""Multiple shooting: the forward dynamics (ABA) integrated by RK4 across each interval, the
torques as controls."""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np

from spacetime.limits import MAX_SUBSTEPS, check_bound
from spacetime.nlp.nlp import NLP
from spacetime.transcriptions.base import Guess, Nodes, Transcription
from spacetime.transcriptions.helpers import check_count, duration_and_q, interval_lengths, rates_guess


@dataclass(frozen=True)
class MultipleShooting(Transcription):
    """Multiple shooting: the forward dynamics (ABA) integrated by RK4 across each interval.

    Decisions are the duration and q, v and the joint torques tau at the nodes; the torques vary
    linearly over each interval (continuous, like the collocation schemes' and defined at every
    node, so torque limits, the unactuated joints' zero torque and the effort objective read them
    the same way). Each interval is integrated from its first node's state by `substeps` classic
    Runge-Kutta steps, and the state it reaches must be the next node's (continuity). The node
    accelerations are a = ABA(q, v, tau). Fourth order in h / substeps. The torques are controls,
    not inverse dynamics, so contact forces cannot enter them; q' = v (no free-flyer quaternion).
    """

    nodes: int = 50
    substeps: int = 2  # RK4 steps per interval (each costs build time: the NLP holds 4 ABA per step)
    mesh: tuple[float, ...] | None = None  # the node instants as fractions of the duration; None: even
    name = "multiple-shooting"
    order = 4
    supports_contacts = False

    def __post_init__(self):
        super().__post_init__()
        check_count(self.name, "substeps", self.substeps, 1)
        check_bound(self.name, "substeps", self.substeps, MAX_SUBSTEPS)

    def transcribe(self, model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float]) -> Nodes:
        self.check_model(model)
        n = self.nodes
        dt, q, guess_dt = duration_and_q(model, nlp, guess, dt_bounds, n, self.name)
        v_guess, a_guess = rates_guess(model, guess, guess_dt, self.node_mesh())
        tau_guess = np.array(model.inverse_dynamics.map(n)(guess.q, v_guess, a_guess))
        v = nlp.variable("v", (model.nv, n), -np.inf, np.inf, v_guess)
        tau = nlp.variable("tau", (model.nv, n), -np.inf, np.inf, tau_guess)
        h = interval_lengths(dt * (n - 1), self.knots(), 1)
        q_end, v_end = self.interval(model).map(n - 1)(q[:, :-1], v[:, :-1], tau[:, :-1], tau[:, 1:], h)
        intervals = range(1, n)
        nlp.constrain(f"{self.name}(q)", q[:, 1:] - q_end, nodes=intervals)
        nlp.constrain(f"{self.name}(v)", v[:, 1:] - v_end, nodes=intervals)
        a = model.forward_dynamics.map(n)(q, v, tau)
        return self.assemble(q, v, a, tau, dt)

    def interval(self, model) -> casadi.Function:
        """(q, v, tau at the start, tau at the end, h) -> (q, v) at the end of one interval."""
        q0, v0 = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        tau0, tau1, h = casadi.SX.sym("tau0", model.nv), casadi.SX.sym("tau1", model.nv), casadi.SX.sym("h")
        forward = model.forward_dynamics
        step = h / self.substeps

        def rate(q, v, fraction):
            return v, forward(q, v, tau0 + fraction * (tau1 - tau0))

        q, v = q0, v0
        for j in range(self.substeps):
            s = j / self.substeps
            k1 = rate(q, v, s)
            k2 = rate(q + step / 2 * k1[0], v + step / 2 * k1[1], s + 0.5 / self.substeps)
            k3 = rate(q + step / 2 * k2[0], v + step / 2 * k2[1], s + 0.5 / self.substeps)
            k4 = rate(q + step * k3[0], v + step * k3[1], s + 1.0 / self.substeps)
            q = q + step / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v = v + step / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        return casadi.Function("rk4_interval", [q0, v0, tau0, tau1, h], [q, v],
                               ["q", "v", "tau0", "tau1", "h"], ["q_end", "v_end"])
