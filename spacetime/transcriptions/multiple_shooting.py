"""Multiple shooting: the forward dynamics (ABA) integrated by RK4 across each interval, the
torques as controls."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi
import numpy as np

from spacetime.limits import MAX_SUBSTEPS, check_bound
from spacetime.nlp.nlp import NLP
from spacetime.transcriptions.base import ForceDynamics, Guess, Nodes, Transcription, force_decisions, force_guess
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

    Force elements' states x join the integrated state (q, v, x) and their controls u vary
    linearly over each interval like the torques; the elements' generalized forces are evaluated
    inside every Runge-Kutta stage, added to the motor torques tau (the decisions, `Nodes.tau`).
    """

    nodes: int = 50
    substeps: int = 2  # RK4 steps per interval (each costs build time: the NLP holds 4 ABA per step)
    mesh: tuple[float, ...] | None = None  # the node instants as fractions of the duration; None: even
    name = "multiple-shooting"
    order = 4
    supports_contacts = False
    supports_forces = True

    def __post_init__(self):
        super().__post_init__()
        check_count(self.name, "substeps", self.substeps, 1)
        check_bound(self.name, "substeps", self.substeps, MAX_SUBSTEPS)

    def transcribe(self, model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float],
                   forces: ForceDynamics | None = None) -> Nodes:
        self.check_model(model)
        n = self.nodes
        dt, q, guess_dt = duration_and_q(model, nlp, guess, dt_bounds, n, self.name)
        v_guess, a_guess = rates_guess(model, guess, guess_dt, self.node_mesh())
        tau_guess = np.array(model.inverse_dynamics.map(n)(guess.q, v_guess, a_guess))
        v = nlp.variable("v", (model.nv, n), -np.inf, np.inf, v_guess)
        if forces is not None:
            x, u = force_decisions(nlp, forces, guess, n)
            x_guess, u_guess = force_guess(forces, guess, n)
            tau_guess = tau_guess - np.array(forces.dynamics.map(n)(guess.q, v_guess, x_guess, u_guess)[1])
        tau = nlp.variable("tau", (model.nv, n), -np.inf, np.inf, tau_guess)
        h = interval_lengths(dt * (n - 1), self.knots(), 1)
        intervals = range(1, n)
        if forces is None:
            q_end, v_end = self.interval(model).map(n - 1)(q[:, :-1], v[:, :-1], tau[:, :-1], tau[:, 1:], h)
        else:
            q_end, v_end, x_end = self.interval(model, forces).map(n - 1)(
                q[:, :-1], v[:, :-1], tau[:, :-1], tau[:, 1:], h, x[:, :-1], u[:, :-1], u[:, 1:])
            if x.shape[0]:
                nlp.constrain(f"{self.name}(x)", x[:, 1:] - x_end, nodes=intervals)
        nlp.constrain(f"{self.name}(q)", q[:, 1:] - q_end, nodes=intervals)
        nlp.constrain(f"{self.name}(v)", v[:, 1:] - v_end, nodes=intervals)
        if forces is None:
            a = model.forward_dynamics.map(n)(q, v, tau)
            return self.assemble(q, v, a, tau, dt)
        element_tau = forces.dynamics.map(n)(q, v, x, u)[1]
        a = model.forward_dynamics.map(n)(q, v, tau + element_tau)
        return dataclasses.replace(self.assemble(q, v, a, tau, dt), x=x, u=u, element_tau=element_tau,
                                   state_names=tuple(forces.states), control_names=tuple(forces.controls),
                                   quantities=dict(forces.quantities))

    def interval(self, model, forces: ForceDynamics | None = None) -> casadi.Function:
        """(q, v, tau at the start, tau at the end, h) -> (q, v) at the end of one interval; with
        force elements, also (x at the start, u at the start, u at the end) -> x at the end."""
        if forces is not None:
            return self._interval_with_forces(model, forces)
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

    def _interval_with_forces(self, model, forces: ForceDynamics) -> casadi.Function:
        """`interval` with the force elements' states integrated alongside (q, v)."""
        k, m = len(forces.states), len(forces.controls)
        q0, v0 = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        tau0, tau1, h = casadi.SX.sym("tau0", model.nv), casadi.SX.sym("tau1", model.nv), casadi.SX.sym("h")
        x0, u0, u1 = casadi.SX.sym("x", k), casadi.SX.sym("u0", m), casadi.SX.sym("u1", m)
        forward, elements = model.forward_dynamics, forces.dynamics
        step = h / self.substeps

        def rate(q, v, x, fraction):
            u = u0 + fraction * (u1 - u0)
            xdot, element_tau = elements(q, v, x, u)
            return v, forward(q, v, tau0 + fraction * (tau1 - tau0) + element_tau), xdot

        y = (q0, v0, x0)
        for j in range(self.substeps):
            s = j / self.substeps
            k1 = rate(*y, s)
            k2 = rate(*(yi + step / 2 * ki for yi, ki in zip(y, k1)), s + 0.5 / self.substeps)
            k3 = rate(*(yi + step / 2 * ki for yi, ki in zip(y, k2)), s + 0.5 / self.substeps)
            k4 = rate(*(yi + step * ki for yi, ki in zip(y, k3)), s + 1.0 / self.substeps)
            y = tuple(yi + step / 6 * (a + 2 * b + 2 * c + d) for yi, a, b, c, d in zip(y, k1, k2, k3, k4))
        return casadi.Function("rk4_interval_forces", [q0, v0, tau0, tau1, h, x0, u0, u1], list(y),
                               ["q", "v", "tau0", "tau1", "h", "x", "u0", "u1"], ["q_end", "v_end", "x_end"])
