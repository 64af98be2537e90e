"""What transcriptions share besides their base class: checks of their settings, meshes, the
decisions every scheme has (the duration and q), guesses of v and a from a guess of q, and the
configuration's Lie group (unit-norm rows, differences between nodes).

Public so that a transcription written outside the package uses the same checks and the same
guesses as the built-in ones.
"""

from __future__ import annotations

import casadi
import numpy as np
import pinocchio as pin

from spacetime.errors import ProblemError
from spacetime.limits import MAX_NODES, check_bound, check_nlp_memory


def check_count(name: str, key: str, value, minimum: int) -> None:
    """Refuse a count that is not an integer >= minimum (a boolean is not a count); `nodes` also
    within the package's size bound."""
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise ProblemError(f"{name}: {key} must be an integer >= {minimum}, got {value!r}")
    if key == "nodes":
        check_bound(name, key, value, MAX_NODES)


def check_mesh(transcription) -> None:
    """Check (and store as a tuple of floats) a transcription's `mesh`: `nodes` fractions of the
    duration, increasing strictly from 0 to 1. None (an even mesh) is left alone."""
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


def interval_lengths(duration, fractions: np.ndarray, rows: int):
    """The mesh intervals' durations, (rows, intervals): each column one interval's length, from the
    mesh points' `fractions` of the (symbolic) `duration`; rows repeat it for a state of that size."""
    return casadi.repmat(duration * casadi.DM(np.diff(fractions)).T, rows, 1)


def node_shares(fractions: np.ndarray) -> np.ndarray:
    """Each node's share of the duration in the trapezoidal rule: half of each interval next to it.

    Interior nodes of an even mesh weigh dt (the seed's sum over its interior dynamics nodes);
    the end nodes weigh dt / 2, so that the integral is second-order accurate and exact for
    quantities varying linearly in time.
    """
    h = np.diff(fractions)
    return (np.concatenate([[0.0], h]) + np.concatenate([h, [0.0]])) / 2


def require_vector_space(model, name: str) -> None:
    """Refuse a model whose configuration is not a vector space (nq != nv: a free-flyer's or a
    spherical joint's quaternion, an unbounded joint's (cos, sin)) for a scheme that needs q' = v."""
    if model.nq != model.nv:
        raise ProblemError(f"{name}: the model has nq = {model.nq} configuration entries and nv = {model.nv} "
                           "velocities; this transcription needs q' = v (no free-flyer quaternion)")


def check_nlp_size(model, n: int, name: str) -> None:
    """Refuse, before building, an NLP of n nodes whose estimated memory exceeds the machine's.

    Per node, inverse dynamics couples the nq + 2 nv decisions of q, v and a: the Jacobian and
    the Hessian of the Lagrangian have about (nq + 2 nv)^2 nonzeros per node.
    """
    check_nlp_memory(name, n, model.nq, model.nv, float(model.nq + 2 * model.nv) ** 2)


def duration_and_q(model, nlp, guess, dt_bounds: tuple[float, float], n: int, transcription_name: str = "transcription"):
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


def rates_guess(model, guess, guess_dt: float, mesh) -> tuple[np.ndarray, np.ndarray]:
    """Guesses of v and a on the guess's nodes: the guess's own v if it has one, else dq/dt; then
    dv/dt. `mesh` None: even spacing guess_dt, else the node fractions."""
    n = guess.q.shape[1]
    spacing = guess_dt if mesh is None else guess_dt * (n - 1) * np.asarray(mesh, dtype=float)
    if guess.v is None and model.nq != model.nv:
        v = lie_gradient(model, np.asarray(guess.q, dtype=float), spacing)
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


def lie_gradient(model, q: np.ndarray, spacing) -> np.ndarray:
    """dq/dt on the configuration's Lie group (nv, n), by differences between neighbouring nodes
    (central inside, one-sided at the ends), like np.gradient's first order at the ends.
    `spacing`: the even time step, or the nodes' instants."""
    n = q.shape[1]
    t = spacing * np.arange(n) if np.ndim(spacing) == 0 else np.asarray(spacing, dtype=float)
    v = np.zeros((model.nv, n))
    for k in range(n):
        i, j = max(k - 1, 0), min(k + 1, n - 1)
        v[:, k] = pin.difference(model.pinocchio, q[:, i], q[:, j]) / (t[j] - t[i])
    return v
