"""The seed's transcription: decisions are the duration and q at n instants; v and a by finite
differences, Newton's laws at the interior nodes."""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np

from spacetime.errors import ProblemError
from spacetime.nlp.nlp import NLP
from spacetime.transcriptions.base import (ForceDynamics, Guess, Nodes, Transcription, force_decisions, force_nodes,
                                           trapezoidal_state_defects)
from spacetime.transcriptions.helpers import duration_and_q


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


@dataclass(frozen=True)
class FiniteDifferences(Transcription):
    """The seed's transcription: decisions are dt and q at n instants; v, a by finite differences.

    Torques come from inverse dynamics (RNEA) with central differences at the interior nodes,
    where Newton's laws are imposed. The two end nodes are the instants of heel strike: their
    velocities (one-sided differences) enter the impact map, and no dynamics is imposed there, so
    the discrete problem has an exact zero-torque orbit when the continuous one has a passive gait.
    Second-order accurate in dt, on an even mesh only; q' = v (no free-flyer quaternion).

    Force elements' states x and controls u are decisions at every node; x' = f(q, v, x, u) holds
    by the trapezoidal rule over each interval (second order, like the differences of q), with v
    the differences' velocity, so the end nodes' states follow from the motion as well.
    """

    nodes: int = 100
    name = "finite-differences"
    order = 2
    mx_ready = True  # works on casadi.MX decisions too (see spacetime.problem.modules.Module.mx_ready)
    min_nodes = 4
    supports_forces = True

    def dynamics_nodes(self) -> tuple[int, ...]:
        """The interior nodes: the ends' one-sided differences enter the impact map, not dynamics."""
        return tuple(range(1, self.nodes - 1))

    def transcribe(self, model, nlp: NLP, guess: Guess, dt_bounds: tuple[float, float],
                   forces: ForceDynamics | None = None) -> Nodes:
        self.check_model(model)
        n = self.nodes
        dt, q, _ = duration_and_q(model, nlp, guess, dt_bounds, n, self.name)
        # Sparse: with MX symbols a dense constant matrix would make every node depend on every other.
        D1, D2 = (_casadi_sparse(D.T) for D in difference_matrices(n))
        v = (q @ D1) / dt
        a = (q @ D2) / dt**2
        tau = model.inverse_dynamics.map(n - 2)(q[:, 1:-1], v[:, 1:-1], a[:, 1:-1])
        nodes = self.assemble(q, v, a, tau, dt)
        if forces is None:
            return nodes
        x, u = force_decisions(nlp, forces, guess, n)
        xdot, element_tau = forces.dynamics.map(n)(q, v, x, u)
        trapezoidal_state_defects(nlp, f"{self.name}(x)", x, xdot, nodes.fractions, nodes.duration)
        return force_nodes(nodes, forces, x, u, element_tau[:, 1:-1])
