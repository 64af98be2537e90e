"""Transcriptions: how a phase's motion becomes decision variables and node-wise quantities.

Constraint and objective modules read only the `Nodes` a transcription produces (q, v, a, tau,
time), never how they were obtained.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np

from .errors import ProblemError
from .nlp import NLP


@dataclass(frozen=True)
class Nodes:
    """Node-wise quantities of one phase: each array is (size, n), one column per instant."""

    q: casadi.SX
    v: casadi.SX
    a: casadi.SX
    tau: casadi.SX  # generalized forces from inverse dynamics, all nv, at the dynamics nodes
    dt: casadi.SX   # the time increment (a decision variable)
    n: int
    dynamics_nodes: tuple[int, ...]  # the nodes where Newton's laws hold (columns of tau)

    @property
    def duration(self) -> casadi.SX:
        return (self.n - 1) * self.dt

    @property
    def time(self) -> casadi.SX:
        return self.dt * casadi.DM(np.arange(self.n)).T


@dataclass(frozen=True)
class Guess:
    """An initial guess on the node grid: q (nq, n) and the time increment dt."""

    q: np.ndarray
    dt: float


def difference_matrices(n: int) -> tuple[np.ndarray, np.ndarray]:
    """D1, D2 (n x n) such that v = Q D1^T / dt and a = Q D2^T / dt^2, second order everywhere.

    Central differences at interior nodes and one-sided second-order differences at the two ends,
    so that no difference straddles the impact that joins the last node to the first.
    """
    if n < 4:
        raise ProblemError(f"finite differences need at least 4 nodes, got {n}")
    D1, D2 = np.zeros((n, n)), np.zeros((n, n))
    for k in range(1, n - 1):
        D1[k, k - 1:k + 2] = [-0.5, 0.0, 0.5]
        D2[k, k - 1:k + 2] = [1.0, -2.0, 1.0]
    D1[0, :3] = [-1.5, 2.0, -0.5]
    D1[-1, -3:] = [0.5, -2.0, 1.5]
    D2[0, :4] = [2.0, -5.0, 4.0, -1.0]
    D2[-1, -4:] = [-1.0, 4.0, -5.0, 2.0]
    return D1, D2


def _duration_and_q(model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float], n: int):
    """The decisions every transcription has: the duration (order one, like the angles; dt
    follows from it) and q at the n nodes. Returns (dt, q, the guess's dt within bounds)."""
    if guess.q.shape != (model.nq, n):
        raise ProblemError(f"initial guess q has shape {guess.q.shape}, expected ({model.nq}, {n})")
    guess_dt = float(np.clip(guess.dt, *dt_bounds))
    duration = nlp.variable("duration", (1, 1), dt_bounds[0] * (n - 1), dt_bounds[1] * (n - 1),
                            guess_dt * (n - 1))
    q = nlp.variable("q", (model.nq, n), -np.inf, np.inf, guess.q)
    return duration / (n - 1), q, guess_dt


@dataclass(frozen=True)
class FiniteDifferences:
    """The seed's transcription: decisions are dt and q at n instants; v, a by finite differences.

    Torques come from inverse dynamics (RNEA) with central differences at the interior nodes,
    where Newton's laws are imposed. The two end nodes are the instants of heel strike: their
    velocities (one-sided differences) enter the impact map, and no dynamics is imposed there, so
    the discrete problem has an exact zero-torque orbit when the continuous one has a passive gait.
    Second-order accurate in dt.
    """

    nodes: int = 100
    name = "finite-differences"

    def __post_init__(self):
        if not isinstance(self.nodes, int) or self.nodes < 4:
            raise ProblemError(f"finite-differences: nodes must be an integer >= 4, got {self.nodes!r}")

    def transcribe(self, model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float]) -> Nodes:
        n = self.nodes
        dt, q, _ = _duration_and_q(model, nlp, guess, dt_bounds, n)
        D1, D2 = difference_matrices(n)
        v = (q @ D1.T) / dt
        a = (q @ D2.T) / dt**2
        interior = tuple(range(1, n - 1))
        tau = model.inverse_dynamics.map(n - 2)(q[:, 1:-1], v[:, 1:-1], a[:, 1:-1])
        return Nodes(q=q, v=v, a=a, tau=tau, dt=dt, n=n, dynamics_nodes=interior)


@dataclass(frozen=True)
class Trapezoidal:
    """Trapezoidal direct collocation with implicit inverse dynamics.

    Decisions are the duration and q, v, a at n instants; the trapezoidal rule links them
    (q[k+1] - q[k] = dt (v[k] + v[k+1]) / 2, and the same for v and a), and Newton's laws hold
    at every node as tau = RNEA(q, v, a). The velocities are decisions, so the end nodes are
    the states just after and just before the impacts. Second-order accurate in dt, like the
    finite differences, but the optimizer may leave the trajectory kinematically inconsistent
    on its way to the solution.
    """

    nodes: int = 100
    name = "trapezoidal"

    def __post_init__(self):
        if not isinstance(self.nodes, int) or isinstance(self.nodes, bool) or self.nodes < 3:
            raise ProblemError(f"trapezoidal: nodes must be an integer >= 3, got {self.nodes!r}")

    def transcribe(self, model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float]) -> Nodes:
        n = self.nodes
        dt, q, guess_dt = _duration_and_q(model, nlp, guess, dt_bounds, n)
        v_guess = np.gradient(guess.q, guess_dt, axis=1)
        v = nlp.variable("v", (model.nv, n), -np.inf, np.inf, v_guess)
        a = nlp.variable("a", (model.nv, n), -np.inf, np.inf, np.gradient(v_guess, guess_dt, axis=1))
        intervals = range(1, n)
        nlp.constrain("trapezoidal(q)", q[:, 1:] - q[:, :-1] - dt / 2 * (v[:, 1:] + v[:, :-1]), nodes=intervals)
        nlp.constrain("trapezoidal(v)", v[:, 1:] - v[:, :-1] - dt / 2 * (a[:, 1:] + a[:, :-1]), nodes=intervals)
        tau = model.inverse_dynamics.map(n)(q, v, a)
        return Nodes(q=q, v=v, a=a, tau=tau, dt=dt, n=n, dynamics_nodes=tuple(range(n)))


TRANSCRIPTIONS = {FiniteDifferences.name: FiniteDifferences, Trapezoidal.name: Trapezoidal}
