"""Transcriptions: how a phase's motion becomes decision variables and node-wise quantities.

Constraint and objective modules read only the `Nodes` a transcription produces (q, v, a, tau,
time), never how they were obtained.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi
import numpy as np
import pinocchio as pin

from spacetime.errors import ProblemError
from spacetime.limits import MAX_NODES, MAX_SUBSTEPS, check_bound, check_nlp_memory
from spacetime.nlp.nlp import NLP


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


def node_shares(fractions: np.ndarray) -> np.ndarray:
    """Each node's share of the duration in the trapezoidal rule: half of each interval next to it.

    Interior nodes of an even mesh weigh dt (the seed's sum over its interior dynamics nodes);
    the end nodes weigh dt / 2, so that the integral is second-order accurate and exact for
    quantities varying linearly in time.
    """
    h = np.diff(fractions)
    return (np.concatenate([[0.0], h]) + np.concatenate([h, [0.0]])) / 2


def difference_matrices(n: int) -> tuple["scipy.sparse.csr_array", "scipy.sparse.csr_array"]:
    """D1, D2 (n x n, sparse) such that v = Q D1^T / dt and a = Q D2^T / dt^2, second order everywhere.

    Central differences at interior nodes and one-sided second-order differences at the two ends,
    so that no difference straddles the impact that joins the last node to the first. Sparse: a
    dense pair would take 16 n^2 bytes (6 GB at 20000 nodes) for 3 n nonzeros each.
    """
    import scipy.sparse  # here, not at the top: the solve path starts without SciPy

    if n < 4:
        raise ProblemError(f"finite differences need at least 4 nodes, got {n}")
    interior = np.arange(1, n - 1)
    rows = np.concatenate([[0, 0, 0], np.repeat(interior, 3), [n - 1] * 3])
    cols = np.concatenate([[0, 1, 2], (interior[:, None] + np.arange(-1, 2)).ravel(), [n - 3, n - 2, n - 1]])
    first = np.concatenate([[-1.5, 2.0, -0.5], np.tile([-0.5, 0.0, 0.5], n - 2), [0.5, -2.0, 1.5]])
    rows2 = np.concatenate([[0] * 4, np.repeat(interior, 3), [n - 1] * 4])
    cols2 = np.concatenate([[0, 1, 2, 3], (interior[:, None] + np.arange(-1, 2)).ravel(), np.arange(n - 4, n)])
    second = np.concatenate([[2.0, -5.0, 4.0, -1.0], np.tile([1.0, -2.0, 1.0], n - 2), [-1.0, 4.0, -5.0, 2.0]])
    D1 = scipy.sparse.csr_array((first, (rows, cols)), shape=(n, n))
    D2 = scipy.sparse.csr_array((second, (rows2, cols2)), shape=(n, n))
    D1.eliminate_zeros()
    return D1, D2


def _casadi_sparse(matrix) -> casadi.DM:
    """A scipy sparse matrix as a casadi.DM with the same structure (no dense copy)."""
    coo = matrix.tocoo()
    sparsity = casadi.Sparsity.triplet(coo.shape[0], coo.shape[1], coo.row.tolist(), coo.col.tolist())
    return casadi.DM(sparsity, coo.data.tolist())


def check_nlp_size(model, n: int, name: str) -> None:
    """Refuse, before building, an NLP of n nodes whose estimated memory exceeds the machine's.

    Per node, inverse dynamics couples the nq + 2 nv decisions of q, v and a: the Jacobian and
    the Hessian of the Lagrangian have about (nq + 2 nv)^2 nonzeros per node.
    """
    check_nlp_memory(name, n, model.nq, model.nv, float(model.nq + 2 * model.nv) ** 2)


def _duration_and_q(model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float], n: int,
                    transcription_name: str = "transcription"):
    """The decisions every transcription has: the duration (order one, like the angles; dt
    follows from it) and q at the n nodes. Returns (dt, q, the guess's dt within bounds)."""
    if guess.q.shape != (model.nq, n):
        raise ProblemError(f"initial guess q has shape {guess.q.shape}, expected ({model.nq}, {n})")
    check_nlp_size(model, n, transcription_name)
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
    mx_ready = True  # works on casadi.MX decisions too (see spacetime.problem.modules.Module.mx_ready)

    def __post_init__(self):
        if not isinstance(self.nodes, int) or self.nodes < 4:
            raise ProblemError(f"finite-differences: nodes must be an integer >= 4, got {self.nodes!r}")
        check_bound(self.name, "nodes", self.nodes, MAX_NODES)

    def transcribe(self, model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float]) -> Nodes:
        n = self.nodes
        dt, q, _ = _duration_and_q(model, nlp, guess, dt_bounds, n, self.name)
        # Sparse: with MX symbols a dense constant matrix would make every node depend on every other.
        D1, D2 = (_casadi_sparse(D.T) for D in difference_matrices(n))
        v = (q @ D1) / dt
        a = (q @ D2) / dt**2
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

    With a free-flyer (nq != nv) the q link holds on the configuration's Lie group,
    difference(q[k], q[k+1]) = dt (v[k] + v[k+1]) / 2 (Pinocchio's difference), and each
    quaternion keeps unit norm at every node.
    """

    nodes: int = 100
    mesh: tuple[float, ...] | None = None  # the node instants as fractions of the duration; None: even
    name = "trapezoidal"
    order = 2  # of the state's error in the time step
    mx_ready = True

    def __post_init__(self):
        if not isinstance(self.nodes, int) or isinstance(self.nodes, bool) or self.nodes < 3:
            raise ProblemError(f"trapezoidal: nodes must be an integer >= 3, got {self.nodes!r}")
        check_bound(self.name, "nodes", self.nodes, MAX_NODES)
        _check_mesh(self)

    def fractions(self) -> np.ndarray:
        """The node instants as fractions of the duration."""
        return _knots(self)

    def transcribe(self, model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float]) -> Nodes:
        n = self.nodes
        dt, q, guess_dt = _duration_and_q(model, nlp, guess, dt_bounds, n, self.name)
        v_guess, a_guess = _rates_guess(model, guess, guess_dt, self.mesh)
        v = nlp.variable("v", (model.nv, n), -np.inf, np.inf, v_guess)
        a = nlp.variable("a", (model.nv, n), -np.inf, np.inf, a_guess)
        intervals = range(1, n)
        h = dt if self.mesh is None else _steps(dt * (n - 1), self.fractions(), model.nv)
        if model.nq == model.nv:
            nlp.constrain("trapezoidal(q)", q[:, 1:] - q[:, :-1] - h / 2 * (v[:, 1:] + v[:, :-1]), nodes=intervals)
        else:  # on the configuration's Lie group: q[k+1] = q[k] (+) h (v[k] + v[k+1]) / 2
            step = model.difference.map(n - 1)(q[:, :-1], q[:, 1:])
            nlp.constrain("trapezoidal(q)", step - h / 2 * (v[:, 1:] + v[:, :-1]), nodes=intervals)
            for rows in unit_norm_rows(model):  # difference reads only the direction of a quaternion
                nlp.constrain("trapezoidal(unit quaternion)", casadi.sum1(q[rows, :] ** 2) - 1)
        nlp.constrain("trapezoidal(v)", v[:, 1:] - v[:, :-1] - h / 2 * (a[:, 1:] + a[:, :-1]), nodes=intervals)
        tau = model.inverse_dynamics.map(n)(q, v, a)
        return Nodes(q=q, v=v, a=a, tau=tau, dt=dt, n=n, dynamics_nodes=tuple(range(n)), mesh=self.mesh)


# --- Hermite-Simpson collocation and multiple shooting, and the meshes they share -------------------
# Every transcription below (and Trapezoidal) takes an optional `mesh`: the instants of its mesh
# points as fractions of the duration, so that mesh refinement can put nodes where the
# discretisation error is large. They need one velocity entry per configuration entry (q' = v).

def _check_count(name: str, key: str, value, minimum: int) -> None:
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise ProblemError(f"{name}: {key} must be an integer >= {minimum}, got {value!r}")
    if key == "nodes":
        check_bound(name, key, value, MAX_NODES)


def _check_mesh(transcription) -> None:
    """Check (and store as a tuple) a transcription's mesh: `nodes` fractions from 0 to 1, increasing."""
    mesh, name, nodes = transcription.mesh, transcription.name, transcription.nodes
    if mesh is None:
        return
    if isinstance(mesh, (str, bytes)) or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in np.ravel(np.asarray(mesh, dtype=object))):
        raise ProblemError(f"{name}: mesh must be a list of numbers (fractions of the duration), got {mesh!r}")
    fractions = np.asarray(mesh, dtype=float)
    if fractions.ndim != 1 or fractions.size != nodes:
        raise ProblemError(f"{name}: mesh has {fractions.size} fractions for nodes = {nodes}; give one per node")
    if fractions[0] != 0.0 or fractions[-1] != 1.0 or not np.all(np.diff(fractions) > 0):
        raise ProblemError(f"{name}: mesh must increase strictly from 0 (the first node) to 1 (the last), "
                           f"got {fractions.tolist()}")
    object.__setattr__(transcription, "mesh", tuple(float(x) for x in fractions))


def _knots(transcription) -> np.ndarray:
    """The mesh points of a transcription as fractions of the duration."""
    if transcription.mesh is None:
        return np.linspace(0.0, 1.0, transcription.nodes)
    return np.asarray(transcription.mesh, dtype=float)


def _steps(duration, fractions: np.ndarray, rows: int):
    """The mesh intervals' durations, (rows, intervals): each column one interval's length."""
    return casadi.repmat(duration * casadi.DM(np.diff(fractions)).T, rows, 1)


def _check_state_space(model, name: str) -> None:
    if model.nq != model.nv:
        raise ProblemError(f"{name}: the model has nq = {model.nq} configuration entries and nv = {model.nv} "
                           "velocities; this transcription needs q' = v (no free-flyer quaternion)")


def _rates_guess(model, guess: Guess, guess_dt: float, mesh) -> tuple[np.ndarray, np.ndarray]:
    """Guesses of v and a on the guess's nodes: the guess's own v if it has one, else dq/dt; then
    dv/dt. `mesh` None: even spacing guess_dt, else the node fractions."""
    n = guess.q.shape[1]
    spacing = guess_dt if mesh is None else guess_dt * (n - 1) * np.asarray(mesh, dtype=float)
    if guess.v is None and model.nq != model.nv:
        v = _lie_gradient(model, np.asarray(guess.q, dtype=float), spacing)
    elif guess.v is None:
        v = np.gradient(guess.q, spacing, axis=1)
    else:
        v = np.asarray(guess.v, dtype=float)
        if v.shape != (model.nv, n):
            raise ProblemError(f"initial guess v has shape {v.shape}, expected ({model.nv}, {n})")
    return v, np.gradient(v, spacing, axis=1)


def unit_norm_rows(model) -> list[list[int]]:
    """The entries of q that must keep unit norm: each quaternion (free-flyer, spherical joint) and
    each (cos, sin) pair of an unbounded revolute joint."""
    blocks = []
    for joint in model.pinocchio.joints[1:]:
        kind = joint.shortname()
        if "FreeFlyer" in kind:
            blocks.append(list(range(joint.idx_q + 3, joint.idx_q + 7)))
        elif "Spherical" in kind or "RevoluteUnbounded" in kind:
            blocks.append(list(range(joint.idx_q, joint.idx_q + joint.nq)))
        elif joint.nq != joint.nv:
            raise ProblemError(f"{model.source}: joint {model.pinocchio.names[joint.id]} ({kind}) has nq != nv "
                               "and no known unit-norm parameterisation")
    return blocks


def _lie_gradient(model, q: np.ndarray, spacing) -> np.ndarray:
    """dq/dt on the configuration's Lie group (nv, n), by differences between neighbouring nodes
    (central inside, one-sided at the ends), like np.gradient's first order at the ends."""
    n = q.shape[1]
    t = spacing * np.arange(n) if np.ndim(spacing) == 0 else np.asarray(spacing, dtype=float)
    v = np.zeros((model.nv, n))
    for k in range(n):
        i, j = max(k - 1, 0), min(k + 1, n - 1)
        v[:, k] = pin.difference(model.pinocchio, q[:, i], q[:, j]) / (t[j] - t[i])
    return v


def node_fractions(transcription) -> np.ndarray:
    """The instants of the nodes a transcription produces, as fractions of the duration: where an
    initial guess must give q. Transcriptions without a `fractions()` method: `nodes`, evenly."""
    if hasattr(transcription, "fractions"):
        return np.asarray(transcription.fractions(), dtype=float)
    return np.linspace(0.0, 1.0, transcription.nodes)


@dataclass(frozen=True)
class HermiteSimpson:
    """Hermite-Simpson direct collocation, separated form, with implicit inverse dynamics.

    Each mesh interval [t_k, t_k+1] of length h has a midpoint t_m. Decisions are the duration and
    q, v, a at the mesh points and at the midpoints; for x = q with x' = v, and for x = v with
    x' = a, the state's cubic (Hermite) interpolant gives the midpoint and Simpson's rule the step:
        x_m = (x_k + x_k+1) / 2 + h / 8 (x'_k - x'_k+1),
        x_k+1 - x_k = h / 6 (x'_k + 4 x'_m + x'_k+1),
    and Newton's laws hold at every node, midpoints included, as tau = RNEA(q, v, a) (implicit,
    as in `Trapezoidal`: no mass matrix is inverted and the expressions stay short; at the solution
    a is the forward dynamics of (q, v, tau), so the accuracy is that of the forward form).
    The separated form keeps the midpoint states as decisions (the compressed form substitutes
    the first equation into the second): a larger but sparser problem, and the midpoints are nodes
    like any other, so limits and path constraints hold there too.

    The Nodes are the 2 nodes - 1 instants, mesh points and midpoints in time order; every module
    reads them unchanged. Torques vary quadratically over an interval (through its three nodes).
    The state's error is fourth order in h, against the trapezoidal rule's second.
    """

    nodes: int = 50  # mesh points; the phase has 2 nodes - 1 instants
    mesh: tuple[float, ...] | None = None  # the mesh points as fractions of the duration; None: even
    name = "hermite-simpson"
    order = 4
    mx_ready = True  # builds 3x faster on the five-link walk (0.54 s against 1.85 s), same iterates

    def __post_init__(self):
        _check_count(self.name, "nodes", self.nodes, 2)
        _check_mesh(self)

    def fractions(self) -> np.ndarray:
        """The instants of the nodes (mesh points and midpoints, in time order) as fractions."""
        knots = _knots(self)
        points = np.empty(2 * knots.size - 1)
        points[0::2], points[1::2] = knots, (knots[:-1] + knots[1:]) / 2
        return points

    def intervals(self) -> list[tuple[int, ...]]:
        """The nodes of each mesh interval: (mesh point, midpoint, mesh point)."""
        return [(2 * k, 2 * k + 1, 2 * k + 2) for k in range(self.nodes - 1)]

    def transcribe(self, model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float]) -> Nodes:
        _check_state_space(model, self.name)
        points = self.fractions()
        n = points.size
        mesh = None if self.mesh is None else tuple(points)
        dt, q, guess_dt = _duration_and_q(model, nlp, guess, dt_bounds, n, self.name)
        v_guess, a_guess = _rates_guess(model, guess, guess_dt, mesh)
        v = nlp.variable("v", (model.nv, n), -np.inf, np.inf, v_guess)
        a = nlp.variable("a", (model.nv, n), -np.inf, np.inf, a_guess)
        start, middle, end = (list(range(first, n, 2))[: self.nodes - 1] for first in (0, 1, 2))
        h = _steps(dt * (n - 1), _knots(self), model.nv)
        for label, x, rate in (("q", q, v), ("v", v, a)):
            x0, xm, x1 = x[:, start], x[:, middle], x[:, end]
            f0, fm, f1 = rate[:, start], rate[:, middle], rate[:, end]
            nlp.constrain(f"{self.name}({label} midpoint)", xm - (x0 + x1) / 2 - h / 8 * (f0 - f1), nodes=middle)
            nlp.constrain(f"{self.name}({label})", x1 - x0 - h / 6 * (f0 + 4 * fm + f1), nodes=end)
        tau = model.inverse_dynamics.map(n)(q, v, a)
        return Nodes(q=q, v=v, a=a, tau=tau, dt=dt, n=n, dynamics_nodes=tuple(range(n)), mesh=mesh,
                     weights=tuple(simpson_weights(_knots(self))))


def simpson_weights(knots: np.ndarray) -> np.ndarray:
    """Simpson's rule on mesh points and midpoints (2 knots - 1 nodes), as fractions of the
    duration: h/6 at each end of an interval and 4h/6 at its midpoint."""
    h = np.diff(knots)
    weights = np.zeros(2 * knots.size - 1)
    weights[0:-1:2] += h / 6
    weights[2::2] += h / 6
    weights[1::2] += 4 * h / 6
    return weights


@dataclass(frozen=True)
class MultipleShooting:
    """Multiple shooting: the forward dynamics (ABA) integrated by RK4 across each interval.

    Decisions are the duration and q, v and the joint torques tau at the nodes; the torques vary
    linearly over each interval (continuous, like the collocation schemes' and defined at every
    node, so torque limits, the unactuated joints' zero torque and the effort objective read them
    the same way). Each interval is integrated from its first node's state by `substeps` classic
    Runge-Kutta steps, and the state it reaches must be the next node's (continuity). The node
    accelerations are a = ABA(q, v, tau). Fourth order in h / substeps.
    """

    nodes: int = 50
    substeps: int = 2  # RK4 steps per interval (each costs build time: the NLP holds 4 ABA per step)
    mesh: tuple[float, ...] | None = None  # the node instants as fractions of the duration; None: even
    name = "multiple-shooting"
    order = 4

    def __post_init__(self):
        _check_count(self.name, "nodes", self.nodes, 2)
        _check_count(self.name, "substeps", self.substeps, 1)
        check_bound(self.name, "substeps", self.substeps, MAX_SUBSTEPS)
        _check_mesh(self)

    def fractions(self) -> np.ndarray:
        """The node instants as fractions of the duration."""
        return _knots(self)

    def transcribe(self, model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float]) -> Nodes:
        _check_state_space(model, self.name)
        n = self.nodes
        dt, q, guess_dt = _duration_and_q(model, nlp, guess, dt_bounds, n, self.name)
        v_guess, a_guess = _rates_guess(model, guess, guess_dt, self.mesh)
        tau_guess = np.array(model.inverse_dynamics.map(n)(guess.q, v_guess, a_guess))
        v = nlp.variable("v", (model.nv, n), -np.inf, np.inf, v_guess)
        tau = nlp.variable("tau", (model.nv, n), -np.inf, np.inf, tau_guess)
        h = _steps(dt * (n - 1), _knots(self), 1)
        q_end, v_end = self.interval(model).map(n - 1)(q[:, :-1], v[:, :-1], tau[:, :-1], tau[:, 1:], h)
        intervals = range(1, n)
        nlp.constrain(f"{self.name}(q)", q[:, 1:] - q_end, nodes=intervals)
        nlp.constrain(f"{self.name}(v)", v[:, 1:] - v_end, nodes=intervals)
        a = model.forward_dynamics.map(n)(q, v, tau)
        return Nodes(q=q, v=v, a=a, tau=tau, dt=dt, n=n, dynamics_nodes=tuple(range(n)), mesh=self.mesh)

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

