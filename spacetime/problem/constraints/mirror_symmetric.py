"""Mirror symmetry: the motion is its own left/right mirror image."""

from __future__ import annotations

from dataclasses import dataclass

from spacetime.errors import ProblemError
from spacetime.model.mirror import TOLERANCE as MIRROR_TOLERANCE
from spacetime.problem.constraints.base import model_mirror
from spacetime.problem.modules import Constraint, register


@register
@dataclass(frozen=True)
class MirrorSymmetric(Constraint):
    """The motion is its own left/right mirror image (`spacetime.model.mirror_map`): a squat, a jump
    with both legs together. q equals its mirror image at every node; v and a at the first node
    where they are decisions of their own (the transcription then carries the symmetry to the
    other nodes, and imposing it there too would repeat constraints).

    `base_only`: only the floating base's rows (its y, roll and yaw). Enough when paired contacts
    hold the feet at mirrored points, so that the joints follow from the base; the full rows
    would repeat what the contacts impose, more equality constraints than variables on Solo's squat.
    """

    base_only: bool = False
    tolerance: float = MIRROR_TOLERANCE  # the model's asymmetry allowed (see mirror_map)
    name = "mirror_symmetric"
    mx_ready = True
    needs = ("mirror",)

    def __post_init__(self):
        if not isinstance(self.base_only, bool):
            raise ProblemError(f"{self.name}: base_only must be true or false, got {self.base_only!r}")

    def add(self, problem, nodes, nlp):
        model = problem.model
        mirror = model_mirror(self.name, model, self.tolerance)
        q_entries = v_entries = None
        if self.base_only:
            if model.nv == 0 or model.pinocchio.joints[1].shortname() not in ("JointModelFreeFlyer",
                                                                              "JointModelComposite"):
                raise ProblemError(f"{self.name}: base_only needs a floating base (free-flyer or planar-xz root); "
                                   f"{model.source} has none")
            root = model.pinocchio.joints[1]
            q_entries = range(root.idx_q, root.idx_q + root.nq)
            v_entries = range(root.idx_v, root.idx_v + root.nv)
        nlp.constrain(f"{self.name}(q)", mirror.configuration_asymmetry(nodes.q, q_entries))
        decisions = {variable[0] for variable in nlp.variables}
        for label, quantity in (("v", nodes.v), ("a", nodes.a)):
            if label in decisions:
                nlp.constrain(f"{self.name}({label})", mirror.velocity_asymmetry(quantity[:, 0], v_entries), nodes=[0])
