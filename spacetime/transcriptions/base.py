"""The base of every transcription: what a scheme declares, what it gives the rest of the package,
and the implicit-collocation base that trapezoidal and Hermite-Simpson collocation are hooks on.

A transcription turns one phase's motion into NLP decisions and node-wise quantities (`Nodes`:
q, v, a, tau and the time at each node); constraint and objective modules read only those, never
how they were obtained. A scheme is a frozen dataclass deriving from `Transcription` with:
- fields: `nodes` (its node count; the base checks it against `min_nodes`) and, for a scheme that
  takes an uneven mesh, `mesh` (the mesh points as fractions of the duration, checked by the base;
  a scheme without the field has an even mesh, `mesh` None);
- declared class attributes: `name` (the name problem files give), `order` (of the state's local
  error in the interval length, which mesh refinement uses), `mx_ready` (it works on casadi.MX
  decisions as well as SX), `supports_contacts` (its tau is inverse dynamics, so that contact
  forces can enter it: not a scheme whose torques are controls), `lie_group` (it transcribes a
  configuration that is not a vector space, nq != nv: a free-flyer's quaternion);
- `transcribe(model, nlp, guess, dt_bounds) -> Nodes`, and, where the defaults do not fit, the
  hooks `fractions()` (the node instants), `dynamics_nodes()` (where Newton's laws hold),
  `intervals()` (the nodes of each interval, for the discretisation error) and `quadrature()`
  (the weights of the time integral).
`register_transcription` (spacetime.transcriptions.registry) makes a scheme available by name.

An implicit-collocation scheme derives from `ImplicitCollocation` and gives only its `defects`:
the residuals that link a state to its rate over each interval (OpenSim Moco's CasOCTranscription
with CasOCTrapezoidal and CasOCHermiteSimpson is the same pattern).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import ClassVar

import casadi
import numpy as np

from spacetime.nlp.nlp import NLP
from spacetime.transcriptions.helpers import (check_count, check_mesh, duration_and_q, interval_lengths, node_shares,
                                              rates_guess, require_vector_space)


@dataclass(frozen=True)
class Nodes:
    """Node-wise quantities of one phase: each array is (size, n), one column per instant."""

    q: casadi.SX
    v: casadi.SX
    a: casadi.SX
    tau: casadi.SX  # generalized forces (inverse dynamics; shooting: its controls), all nv, at the dynamics nodes
    dt: casadi.SX   # the time increment (a decision variable)
    n: int
    dynamics_nodes: tuple[int, ...]  # the nodes where Newton's laws hold (columns of tau)
    # The instants of the nodes as fractions of the duration, 0 first and 1 last; None: evenly
    # spaced. On an uneven mesh dt is the mean increment, duration / (n - 1).
    mesh: tuple[float, ...] | None = None
    # Quadrature of the transcription: integral of f dt = duration * sum_j weights[j] f(dynamics
    # node j). None: each dynamics node weighs its share of the mesh (dt on an even mesh).
    weights: tuple[float, ...] | None = None
    # Contact forces by frame (spacetime.problem.contacts), (axes, len(dynamics_nodes)); empty without contacts
    forces: dict = field(default_factory=dict)

    @property
    def duration(self) -> casadi.SX:
        return (self.n - 1) * self.dt

    @property
    def fractions(self) -> np.ndarray:
        """The node instants as fractions of the duration (numbers, not decisions)."""
        return np.linspace(0.0, 1.0, self.n) if self.mesh is None else np.asarray(self.mesh, dtype=float)

    @property
    def time(self) -> casadi.SX:
        if self.mesh is None:
            return self.dt * casadi.DM(np.arange(self.n)).T
        return self.duration * casadi.DM(self.fractions).T

    def integral(self, values):
        """The time integral of a quantity known at the dynamics nodes, (rows, len(dynamics_nodes))
        -> (rows, 1), by the transcription's quadrature (the trapezoidal rule unless the
        transcription gives its own weights, as Hermite-Simpson does with Simpson's)."""
        weights = (node_shares(self.fractions)[list(self.dynamics_nodes)] if self.weights is None
                   else np.asarray(self.weights, dtype=float))
        return self.duration * casadi.mtimes(values, casadi.DM(weights))


@dataclass(frozen=True)
class Guess:
    """An initial guess on the node grid: q (nq, n) and the time increment dt."""

    q: np.ndarray
    dt: float  # duration / (columns - 1): the increment on an even grid, the mean one otherwise
    v: np.ndarray | None = None  # (nv, n) velocities; None: transcriptions differentiate q


@dataclass(frozen=True)
class Transcription:
    """Base of transcriptions: `nodes` and the declared capabilities, default node instants,
    intervals and quadrature; a scheme implements `transcribe` (see the module docstring)."""

    nodes: int = 100

    name: ClassVar[str] = ""
    order: ClassVar[int] = 2  # of the state's local error in the interval length h: O(h^(order + 1))
    mx_ready: ClassVar[bool] = False  # works on casadi.MX decisions too (spacetime.problem.modules.Module.mx_ready)
    supports_contacts: ClassVar[bool] = True  # tau is inverse dynamics, so contact forces can enter it
    lie_group: ClassVar[bool] = False  # works on a configuration that is not a vector space (nq != nv)
    min_nodes: ClassVar[int] = 2
    # The mesh points as fractions of the duration, None: even. A scheme that takes an uneven mesh
    # declares it as a dataclass field, `mesh: tuple[float, ...] | None = None`; the base checks it.
    mesh = None

    def __post_init__(self):
        check_count(self.name, "nodes", self.nodes, self.min_nodes)
        check_mesh(self)

    def check_model(self, model) -> None:
        """Refuse a model the scheme cannot transcribe: nq != nv without `lie_group`."""
        if not self.lie_group:
            require_vector_space(model, self.name)

    def transcribe(self, model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float]) -> Nodes:
        """Add this scheme's decisions and constraints for `model` to `nlp`, starting from `guess`
        (q at the instants of `fractions()`), with dt within `dt_bounds` (s); return the Nodes."""
        raise NotImplementedError(f"{type(self).__name__} does not implement transcribe")

    # --- hooks with defaults ----------------------------------------------------------------------
    def knots(self) -> np.ndarray:
        """The mesh points as fractions of the duration (even unless `mesh` is given)."""
        return np.linspace(0.0, 1.0, self.nodes) if self.mesh is None else np.asarray(self.mesh, dtype=float)

    def fractions(self) -> np.ndarray:
        """The instants of the nodes as fractions of the duration: where an initial guess gives q.
        Default: the mesh points."""
        return self.knots()

    def dynamics_nodes(self) -> tuple[int, ...]:
        """The nodes where Newton's laws hold (the columns of Nodes.tau). Default: every node."""
        return tuple(range(self.fractions().size))

    def intervals(self) -> list[tuple[int, ...]]:
        """The nodes of each interval, first to last (the discretisation error re-integrates each).
        Default: consecutive pairs of nodes."""
        return [(k, k + 1) for k in range(self.fractions().size - 1)]

    def quadrature(self) -> np.ndarray:
        """The weights of the time integral at the dynamics nodes, as fractions of the duration
        (`Nodes.integral`). Default: each dynamics node's share of the trapezoidal rule."""
        return node_shares(self.fractions())[list(self.dynamics_nodes())]

    # --- for schemes ------------------------------------------------------------------------------
    def node_mesh(self) -> tuple[float, ...] | None:
        """`Nodes.mesh`: the node instants on an uneven mesh, None on an even one."""
        return None if self.mesh is None else tuple(float(x) for x in self.fractions())

    def assemble(self, q, v, a, tau, dt) -> Nodes:
        """The Nodes of this scheme's quantities: its node count, dynamics nodes, mesh and quadrature."""
        return Nodes(q=q, v=v, a=a, tau=tau, dt=dt, n=int(self.fractions().size),
                     dynamics_nodes=self.dynamics_nodes(), mesh=self.node_mesh(),
                     weights=tuple(float(w) for w in self.quadrature()))


def node_fractions(transcription: Transcription) -> np.ndarray:
    """The instants of the nodes a transcription produces, as fractions of the duration: where an
    initial guess must give q (`Transcription.fractions`)."""
    return np.asarray(transcription.fractions(), dtype=float)


@dataclass(frozen=True)
class ImplicitCollocation(Transcription):
    """Direct collocation with implicit inverse dynamics: q, v and a are decisions at every node,
    the scheme's `defects` link q to v and v to a over each interval, and Newton's laws hold at
    every node as tau = RNEA(q, v, a) (no mass matrix is inverted and the expressions stay short;
    at the solution a is the forward dynamics of (q, v, tau)). The velocities are decisions, so
    the end nodes are the states just after and just before an impact.

    A scheme gives `defects`, and declares `lie_group` when they hold on the configuration's Lie
    group (nq != nv); otherwise such a model is refused.
    """

    mx_ready = True

    def transcribe(self, model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float]) -> Nodes:
        self.check_model(model)
        n = self.fractions().size
        dt, q, guess_dt = duration_and_q(model, nlp, guess, dt_bounds, n, self.name)
        v_guess, a_guess = rates_guess(model, guess, guess_dt, self.node_mesh())
        v = nlp.variable("v", (model.nv, n), -np.inf, np.inf, v_guess)
        a = nlp.variable("a", (model.nv, n), -np.inf, np.inf, a_guess)
        h = self.steps(dt, model.nv)
        for state, x, rate in (("q", q, v), ("v", v, a)):
            for label, residual, nodes in self.defects(model, state, x, rate, h):
                nlp.constrain(f"{self.name}({label})", residual, nodes=nodes)
        tau = model.inverse_dynamics.map(n)(q, v, a)
        return self.assemble(q, v, a, tau, dt)

    def steps(self, dt, rows: int):
        """The intervals' lengths h: dt on an even mesh, else (rows, intervals) (`interval_lengths`)."""
        return dt if self.mesh is None else interval_lengths(dt * (self.fractions().size - 1), self.knots(), rows)

    def defects(self, model, state: str, x, rate, h) -> Iterable[tuple[str, object, Iterable[int] | None]]:
        """The residuals, zero at a solution, that make `rate` (nv, n) the derivative of `x` (q or v,
        as `state` says) over every interval of lengths `h` (`steps`): (label, residual
        (rows, columns), the node of each column or None for every node). Labels name the NLP's
        blocks as "<name>(label)"."""
        raise NotImplementedError(f"{type(self).__name__} does not implement defects")
