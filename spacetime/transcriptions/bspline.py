"""A reduced parameterisation: each coordinate's trajectory a B-spline over the phase (Winzell
1998; Liu & Popovic 2002), so that a smooth motion needs far fewer decisions than one per node.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np

from spacetime.errors import ProblemError
from spacetime.limits import MAX_NODES, check_bound, check_memory
from spacetime.nlp.nlp import NLP
from spacetime.transcriptions.base import (ForceDynamics, Guess, Nodes, Transcription, force_decisions, force_nodes,
                                           trapezoidal_state_defects)
from spacetime.transcriptions.helpers import check_count, check_nlp_size


def bspline_basis(control_points: int, degree: int, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """B0, B1, B2 (len(s) x control_points): the clamped uniform B-spline basis on [0, 1] and its
    first and second derivatives with respect to s, at the points s."""
    from scipy.interpolate import BSpline as _ScipyBSpline  # imported where used, for a fast start

    interior = np.linspace(0.0, 1.0, control_points - degree + 1)[1:-1]
    knots = np.concatenate([np.zeros(degree + 1), interior, np.ones(degree + 1)])
    spline = _ScipyBSpline(knots, np.eye(control_points), degree)
    return spline(s), spline.derivative(1)(s), spline.derivative(2)(s)


@dataclass(frozen=True)
class BSpline(Transcription):
    """Trajectories as B-spline control points; Newton's laws at the nodes (collocation points).

    Decisions are the duration T and, per coordinate, `control_points` coefficients of a clamped
    B-spline of `degree` on the normalised time s = t / T. The nodes are `nodes` instants evenly
    spread over the phase; there q = C B(s), v = C B'(s) / T and a = C B''(s) / T^2 (exact
    derivatives of the spline, so the motion is kinematically consistent at every iterate), and
    tau = RNEA(q, v, a) at every node. The end nodes are the instants just after and just before
    the impacts. With fewer control points than nodes the motion is smoother than the grid, and
    a motion the spline cannot represent (the passive gait, exactly) costs some torque. q' = v (no
    free-flyer quaternion). `order` is the base's 2: the error is set by the control points
    rather than the nodes, and mesh refinement doubles the nodes.

    Force elements' states and controls are decisions at the nodes (not splines: an activation
    may change faster than the motion), x' = f(q, v, x, u) by the trapezoidal rule between nodes.
    """

    nodes: int = 100
    control_points: int = 20
    degree: int = 5
    name = "b-spline"
    min_nodes = 3
    supports_forces = True

    def __post_init__(self):
        super().__post_init__()
        for key in ("control_points", "degree"):
            check_count(self.name, key, getattr(self, key), 1)
            check_bound(self.name, key, getattr(self, key), MAX_NODES)
        if self.degree < 2:
            raise ProblemError(f"b-spline: degree must be at least 2 (accelerations), got {self.degree}")
        if self.control_points < self.degree + 1:
            raise ProblemError(f"b-spline: a degree-{self.degree} spline needs at least {self.degree + 1} "
                               f"control points, got {self.control_points}")
        if self.nodes < max(3, self.control_points // 2):
            raise ProblemError(f"b-spline: {self.nodes} nodes are too few for {self.control_points} "
                               f"control points (at least 3 and half as many as control points)")
        # Three dense bases (values, first and second derivatives), each also a casadi.DM.
        check_memory(self.name, f"its bases of {self.nodes} nodes x {self.control_points} control points",
                     6 * 8.0 * self.nodes * self.control_points)

    def transcribe(self, model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float],
                   forces: ForceDynamics | None = None) -> Nodes:
        self.check_model(model)
        n = self.nodes
        if guess.q.shape != (model.nq, n):
            raise ProblemError(f"initial guess q has shape {guess.q.shape}, expected ({model.nq}, {n})")
        check_nlp_size(model, n, self.name)
        B0, B1, B2 = bspline_basis(self.control_points, self.degree, np.linspace(0.0, 1.0, n))
        guess_dt = float(np.clip(guess.dt, *dt_bounds))
        duration = nlp.variable("duration", (1, 1), dt_bounds[0] * (n - 1), dt_bounds[1] * (n - 1),
                                guess_dt * (n - 1))
        fitted = np.linalg.lstsq(B0, guess.q.T, rcond=None)[0].T  # the guess's nearest spline
        control = nlp.variable("control_points", (model.nq, self.control_points), -np.inf, np.inf, fitted)
        q = casadi.mtimes(control, casadi.DM(B0.T))
        v = casadi.mtimes(control, casadi.DM(B1.T)) / duration
        a = casadi.mtimes(control, casadi.DM(B2.T)) / duration**2
        tau = model.inverse_dynamics.map(n)(q, v, a)
        nodes = self.assemble(q, v, a, tau, duration / (n - 1))
        if forces is None:
            return nodes
        x, u = force_decisions(nlp, forces, guess, n)
        xdot, element_tau = forces.dynamics.map(n)(q, v, x, u)
        trapezoidal_state_defects(nlp, f"{self.name}(x)", x, xdot, nodes.fractions, duration)
        return force_nodes(nodes, forces, x, u, element_tau)
