"""Periodicity through a landing: frames touch down at the last node, a perfectly inelastic impact
stops them, and the state after it, through a transition map (the mirror image), is the first state.

The impact is written implicitly, with its impulses as decisions (N s, world axes at each frame's
origin): M(q) (v+ - v-) = sum_k J_k(q)^T P_k and J_k(q) v+ = 0 along each frame's stopped axes,
where q, v- are the last node's state. No linear system is solved symbolically (the KKT solve of
`spacetime.problem.contacts.impact` grows as the cube of the model's size), and a flat foot can
land on two points: the heel stopped along x, y, z and the toe along y and z only, since a rigid
foot whose heel is at rest cannot move its toe along the heel-toe line (stopping the toe along x
too would repeat an equation, a rank-deficient Jacobian). M (v+ - v-) is inverse dynamics at zero
velocity minus gravity's torques, RNEA(q, 0, v+ - v-) - g(q), so that the mass matrix is never
formed.

v+ is not a decision either: with transition "mirror" it is S v(0) (the mirror map S is an
involution), with "identity" v(0). The configuration: the last one's mirror image (or itself) is
the first one, on the Lie group of a free-flyer base (`Model.difference`), with the base's
forward translation left free when `free_forward` is true (the step length is then a decision
of the optimum; its row of the difference is left out).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi
import numpy as np

from spacetime.errors import ProblemError
from spacetime.model.mirror import TOLERANCE as MIRROR_TOLERANCE
from spacetime.problem.constraints.base import check_frame, model_mirror
from spacetime.problem.modules import Constraint, register

IMPACT_TRANSITIONS = ("mirror", "identity")
_AXES = "xyz"


@register
@dataclass(frozen=True)
class ImpactPeriodicity(Constraint):
    """The landing `frames` (frame -> the world axes it stops along, "xyz" or a part of it) are on
    the ground at the last node (their vertical coordinate zero, `Model.up_axis`), an impulsive
    impact stops them there, and the post-impact state through `transition` ("mirror": the
    left/right mirror image; "identity") is the first state; `free_forward`: the base's forward
    translation is not periodic (a step of free length). Impulses whose axes include the vertical
    push (normal impulse >= 0) and, with a finite `mu`, stay within the friction pyramid
    |P_t| <= mu P_n. Their values are the NLP variable "impact impulse" (frame by frame, axis by axis)."""

    frames: dict[str, str] = field(default_factory=dict)
    transition: str = "mirror"
    free_forward: bool = True
    mu: float = math.inf
    mirror_tolerance: float = MIRROR_TOLERANCE
    name = "impact_periodicity"
    mx_ready = True

    def __post_init__(self):
        if not isinstance(self.frames, dict) or not self.frames:
            raise ProblemError(f"{self.name}: frames must map the landing frames to the axes they stop along "
                               f"(for example {{left_heel = \"xyz\", left_toe = \"yz\"}}), got {self.frames!r}")
        for frame, axes in self.frames.items():
            if not isinstance(axes, str) or not axes or any(a not in _AXES for a in axes) or len(set(axes)) != len(axes):
                raise ProblemError(f"{self.name}: frame '{frame}': axes must be letters of 'xyz', each once, "
                                   f"got {axes!r}")
        if self.transition not in IMPACT_TRANSITIONS:
            raise ProblemError(f"{self.name}: transition must be one of {', '.join(IMPACT_TRANSITIONS)}, "
                               f"got {self.transition!r}")
        if not isinstance(self.free_forward, bool):
            raise ProblemError(f"{self.name}: free_forward must be true or false, got {self.free_forward!r}")
        if isinstance(self.mu, bool) or not isinstance(self.mu, (int, float)) or not self.mu > 0:
            raise ProblemError(f"{self.name}: mu must be a positive number (or inf: no friction limit), got {self.mu!r}")

    def label(self) -> str:
        return f"{self.name}({', '.join(self.frames)} {self.transition})"

    def add(self, problem, nodes, nlp):
        model = problem.model
        for frame in self.frames:
            check_frame(self.name, model, frame)
        q_end, v_minus, q_first, v_first = nodes.q[:, -1], nodes.v[:, -1], nodes.q[:, 0], nodes.v[:, 0]
        if self.transition == "mirror":
            mirror = model_mirror(self.name, model, self.mirror_tolerance)
            q_mapped, v_plus = mirror.configuration(q_end), mirror.velocity(v_first)  # S v+ = v(0)
        else:
            q_mapped, v_plus = q_end, v_first
        up = model.up_axis
        heights = casadi.vertcat(*[model.frame_placement(frame)(q_end)[0][up] for frame in self.frames])
        nlp.constrain(f"{self.label()} touchdown", heights, nodes=[nodes.n - 1])

        sizes = [len(axes) for axes in self.frames.values()]
        lower = np.full((sum(sizes), 1), -np.inf)
        rows = 0
        for axes in self.frames.values():
            if _AXES[up] in axes:
                lower[rows + axes.index(_AXES[up])] = 0.0
            rows += len(axes)
        impulse = nlp.variable("impact impulse", (sum(sizes), 1), lower, np.inf, 0.0)
        stop, generalized, start = [], 0, 0
        for (frame, axes), size in zip(self.frames.items(), sizes):
            J = model.frame_jacobian(frame)(q_end)[[_AXES.index(a) for a in axes], :]
            P = impulse[start:start + size]
            stop.append(J @ v_plus)
            generalized = generalized + J.T @ P
            if math.isfinite(self.mu) and _AXES[up] in axes:
                normal = P[axes.index(_AXES[up])]
                tangential = [P[i] for i, a in enumerate(axes) if a != _AXES[up]]
                if tangential:
                    cone = casadi.vertcat(*[self.mu * normal + sign * t for t in tangential for sign in (1, -1)])
                    nlp.constrain(f"{self.label()} friction({frame})", cone, 0.0, math.inf, nodes=[nodes.n - 1])
            start += size
        zero = casadi.DM.zeros(model.nv)
        momentum = (model.inverse_dynamics(q_end, zero, v_plus - v_minus) - model.generalized_gravity(q_end)
                    - generalized)
        nlp.constrain(f"{self.label()} momentum", momentum, nodes=[nodes.n - 1])
        nlp.constrain(f"{self.label()} stop", casadi.vertcat(*stop), nodes=[nodes.n - 1])

        keep = list(range(model.nv))
        if self.free_forward:
            forward = _forward_row(model)
            if forward is None:
                raise ProblemError(f"{self.name}: free_forward needs a base that translates along x (a free-flyer or "
                                   "planar-xz root); give free_forward = false")
            q_row, v_row = forward
            q_mapped = casadi.vertcat(q_mapped[:q_row], q_first[q_row], q_mapped[q_row + 1:])
            keep.remove(v_row)
        gap = model.difference(q_first, q_mapped) if model.nq != model.nv else q_mapped - q_first
        nlp.constrain(f"{self.label()} configuration", gap[keep], nodes=[0])


def _forward_row(model) -> tuple[int, int] | None:
    """(q row, v row) of the base's forward translation (a free-flyer's or a planar-xz root's x)."""
    if model.nv == 0 or "root_joint" not in model.joint_names:
        return None
    root = model.pinocchio.joints[model.joint_id("root_joint")]
    if root.shortname() == "JointModelFreeFlyer" or (root.shortname() == "JointModelComposite" and root.nq == 3):
        return root.idx_q, root.idx_v
    return None
