"""Backward (implicit) Euler collocation: a transcription written outside spacetime, as hooks on
its implicit-collocation base."""

from dataclasses import dataclass

import spacetime as st
from spacetime.transcriptions import ImplicitCollocation


@st.register_transcription
@dataclass(frozen=True)
class BackwardEuler(ImplicitCollocation):
    """Backward Euler collocation with implicit inverse dynamics.

    Decisions are the duration and q, v, a at the nodes (the base's); over each interval of
    length h the state takes one backward Euler step, q[k+1] - q[k] = h v[k+1] and
    v[k+1] - v[k] = h a[k+1], and Newton's laws hold at every node as tau = RNEA(q, v, a). The
    local error of a step is O(h^2), so the error at a given time is first order in h (`order`).
    The base checks `nodes` and `mesh`, makes the decisions, guesses v and a from the guess's q
    and gives the Nodes; q' = v (no free-flyer quaternion), as the base requires without
    `lie_group`.
    """

    nodes: int = 50
    mesh: tuple[float, ...] | None = None  # the node instants as fractions of the duration; None: even
    name = "backward-euler"
    order = 1

    def defects(self, model, state, x, rate, h):
        """One residual block per state: x[k+1] - x[k] - h x'[k+1] at nodes 1 .. nodes - 1."""
        return [(state, x[:, 1:] - x[:, :-1] - h * rate[:, 1:], range(1, self.nodes))]
