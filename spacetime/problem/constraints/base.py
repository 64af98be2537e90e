"""What several constraint modules share: a joint's quantity within a range, a segment's quantity
within a range, a frame placed at given coordinates, the model's mirror map. Public, for modules
written outside spacetime too."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi

from spacetime.errors import ModelError, ProblemError
from spacetime.model.mirror import mirror_map
from spacetime.problem.modules import Constraint, check_end_node, check_range, end_node


@dataclass(frozen=True)
class JointQuantityRange(Constraint):
    """lower <= one joint's entry of a node-wise quantity <= upper; a subclass says which quantity
    (`rows`) and registers a name. The joint must be one of the model's (a ProblemError names them)."""

    joint: str
    lower: float = -math.inf
    upper: float = math.inf
    mx_ready = True
    needs = ("joint",)

    def __post_init__(self):
        check_range(f"{self.name} of {self.joint}", self.lower, self.upper)

    def rows(self, problem, nodes):
        """(the quantity, the joint's row in it, the nodes of its columns or None for every node)."""
        raise NotImplementedError

    def add(self, problem, nodes, nlp):
        check_joint(self.name, problem.model, self.joint)
        quantity, i, at = self.rows(problem, nodes)
        nlp.constrain(f"{self.name}({self.joint})", quantity[i, :], self.lower, self.upper, nodes=at)


def check_joint(module: str, model, joint: str) -> None:
    """ProblemError unless `joint` names a one-DoF joint of the model: the model's own message
    (which lists its joints), prefixed with the module."""
    try:
        model.velocity_index(joint)
    except ModelError as exc:
        raise ProblemError(f"{module}: {exc}") from None


def check_frame(module: str, model, frame: str) -> None:
    """ProblemError unless `frame` names a frame (a link, a joint) of the model: the model's own
    message (which lists its frames), prefixed with the module."""
    try:
        model.frame_id(frame)
    except ModelError as exc:
        raise ProblemError(f"{module}: {exc}") from None


@dataclass(frozen=True)
class SegmentRange(Constraint):
    """lower <= a sagittal quantity of one body segment (a URDF link) <= upper at every node, or
    with `node` "initial" or "final" at that node only (a posture window at touchdown); a subclass
    gives the quantity (`function`) and registers a name."""

    link: str
    lower: float = -math.inf
    upper: float = math.inf
    node: str | None = None
    mx_ready = True
    needs = ("frame",)

    def __post_init__(self):
        check_range(f"{self.name} of {self.link}", self.lower, self.upper)
        if self.node is not None:
            check_end_node(self.name, self.node)

    def function(self, model) -> casadi.Function:
        """(q, v) -> the quantity, for one node."""
        raise NotImplementedError

    def add(self, problem, nodes, nlp):
        check_frame(self.name, problem.model, self.link)
        if self.node is None:
            values = self.function(problem.model).map(nodes.n)(nodes.q, nodes.v)
            nlp.constrain(f"{self.name}({self.link})", values, self.lower, self.upper)
            return
        k = end_node(nodes, self.node)
        value = self.function(problem.model)(nodes.q[:, k], nodes.v[:, k])
        nlp.constrain(f"{self.name}({self.link} {self.node})", value, self.lower, self.upper, nodes=[k])


def place(nlp, label: str, position, values, k: int) -> None:
    """position[i] = values[i] at node k for each coordinate given (None: free), one block per
    coordinate labelled "<label> x)" (label opens the parenthesis: "frame_position(hand")."""
    for i, value in enumerate(values):
        if value is not None:
            nlp.constrain(f"{label} {'xyz'[i]})", position[i] - value, nodes=[k])


def model_mirror(module: str, model, tolerance: float):
    """The model's mirror map (`spacetime.model.mirror.mirror_map`), its ModelError as the module's
    ProblemError."""
    try:
        return mirror_map(model, tolerance=tolerance)
    except ModelError as exc:
        raise ProblemError(f"{module}: {exc}") from None
