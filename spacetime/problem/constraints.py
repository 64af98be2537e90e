"""Constraint modules: limits, boundary conditions, periodicity, and the walker's ground contact."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi
import numpy as np
import pinocchio as pin

from spacetime.errors import ModelError, ProblemError
from spacetime.model.mirror import TOLERANCE as MIRROR_TOLERANCE, mirror_map
from spacetime.problem.modules import Module, register


def _check_range(name: str, lower: float, upper: float) -> None:
    if any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in (lower, upper)):
        raise ProblemError(f"{name}: lower and upper must be numbers, got {lower!r} and {upper!r}")
    if math.isnan(lower) or math.isnan(upper) or lower > upper:
        raise ProblemError(f"{name}: lower {lower} must not be above upper {upper}")


@dataclass(frozen=True)
class _JointQuantityRange(Module):
    """lower <= one joint's entry of a node-wise quantity <= upper; subclasses say which quantity."""

    joint: str
    lower: float = -math.inf
    upper: float = math.inf
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        _check_range(f"{self.name} of {self.joint}", self.lower, self.upper)

    def _rows(self, problem, nodes):
        """(the quantity, the joint's row in it, the nodes of its columns)."""
        raise NotImplementedError

    def add(self, problem, nodes, nlp):
        quantity, i, at = self._rows(problem, nodes)
        nlp.constrain(f"{self.name}({self.joint})", quantity[i, :], self.lower, self.upper, nodes=at)


@register
@dataclass(frozen=True)
class JointRange(_JointQuantityRange):
    """Range of motion: lower <= q[joint] <= upper (rad) at every node."""

    name = "joint_range"

    def _rows(self, problem, nodes):
        return nodes.q, problem.model.configuration_index(self.joint), None


@register
@dataclass(frozen=True)
class JointVelocityRange(_JointQuantityRange):
    """lower <= v[joint] <= upper (rad/s) at every node; one side alone bounds lengthening speed."""

    name = "joint_velocity_range"

    def _rows(self, problem, nodes):
        return nodes.v, problem.model.velocity_index(self.joint), None


@register
@dataclass(frozen=True)
class TorqueRange(_JointQuantityRange):
    """lower <= tau[joint] <= upper (N m) at every node where Newton's laws hold."""

    name = "torque_range"

    def _rows(self, problem, nodes):
        return nodes.tau, problem.model.velocity_index(self.joint), nodes.dynamics_nodes


@register
@dataclass(frozen=True)
class Duration(Module):
    """lower <= duration of the phase <= upper (s)."""

    lower: float = 0.0
    upper: float = math.inf
    name = "duration"
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        _check_range(self.name, self.lower, self.upper)
        if self.lower < 0:
            raise ProblemError(f"{self.name}: lower {self.lower} s is negative")

    def add(self, problem, nodes, nlp):
        nlp.constrain(self.name, nodes.duration, self.lower, self.upper, nodes=[nodes.n - 1])


@register
@dataclass(frozen=True)
class FixedState(Module):
    """The state at the first ("initial") or last ("final") node equals q and/or v (rad, rad/s)."""

    node: str = "initial"
    q: list[float] | None = None
    v: list[float] | None = None
    name = "fixed_state"
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        if self.node not in ("initial", "final"):
            raise ProblemError(f"{self.name}: node must be 'initial' or 'final', got {self.node!r}")
        if self.q is None and self.v is None:
            raise ProblemError(f"{self.name}: give q, v or both")

    def add(self, problem, nodes, nlp):
        k = 0 if self.node == "initial" else nodes.n - 1
        for label, value, quantity, size in (("q", self.q, nodes.q, problem.model.nq),
                                             ("v", self.v, nodes.v, problem.model.nv)):
            if value is None:
                continue
            value = np.asarray(value, dtype=float)
            if value.shape != (size,):
                raise ProblemError(f"{self.name}: {label} needs {size} values, got {value.shape}")
            gap = quantity[:, k] - value
            if label == "q" and problem.model.nq != problem.model.nv:
                # On the Lie group (a free-flyer's quaternion): nv rows, so that with the
                # transcription's unit-norm row the configuration is fixed without redundancy.
                if not pin.isNormalized(problem.model.pinocchio, value, 1e-9):
                    raise ProblemError(f"{self.name}: q is not a valid configuration (a quaternion of unit norm)")
                gap = problem.model.difference(value, quantity[:, k])
            nlp.constrain(f"{self.name}({self.node} {label})", gap, nodes=[k])


@register
@dataclass(frozen=True)
class Periodicity(Module):
    """The last state, carried through a transition map, is the first state.

    transition "heel_strike": the walker's impact and leg relabelling (no final state is given,
    only that it maps onto the initial one); "identity": plain periodicity; "mirror": the model's
    left/right mirror image (`spacetime.model.mirror_map`), moved back by `forward` (m) along x: a
    half-stride, periodic modulo the mirror and a forward step.
    """

    transition: str = "heel_strike"
    forward: float = 0.0  # m; "mirror" only
    mirror_tolerance: float = MIRROR_TOLERANCE  # "mirror" only: the model's asymmetry allowed (see mirror_map)
    name = "periodicity"
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        if self.transition not in PERIODICITY_TRANSITIONS:
            raise ProblemError(f"{self.name}: transition must be one of {', '.join(PERIODICITY_TRANSITIONS)}, "
                               f"got {self.transition!r}")
        if isinstance(self.forward, bool) or not isinstance(self.forward, (int, float)) or not math.isfinite(self.forward):
            raise ProblemError(f"{self.name}: forward must be a finite number (m), got {self.forward!r}")
        if self.forward and self.transition != "mirror":
            raise ProblemError(f"{self.name}: a forward step goes with transition 'mirror', not '{self.transition}'")

    def add(self, problem, nodes, nlp):
        q_end, v_end = nodes.q[:, -1], nodes.v[:, -1]
        if self.transition == "heel_strike":
            q_end, v_end = problem.require_walker(self.name).heel_strike(q_end, v_end)
        elif self.transition == "mirror":
            mirror = _mirror(self.name, problem.model, self.mirror_tolerance)
            q_end, v_end = mirror.transition(self.forward)(q_end, v_end)
        gap_q = q_end - nodes.q[:, 0]
        if problem.model.nq != problem.model.nv:
            # On the Lie group (a free-flyer's quaternion): nv rows, none repeating the transcription's
            # unit-norm row.
            gap_q = problem.model.difference(nodes.q[:, 0], q_end)
        gap = casadi.vertcat(gap_q, v_end - nodes.v[:, 0])
        nlp.constrain(f"{self.name}({self.transition})", gap, nodes=[0])


PERIODICITY_TRANSITIONS = ("heel_strike", "identity", "mirror")


def _mirror(module: str, model, tolerance: float):
    """The model's mirror map, its ModelError as the module's ProblemError."""
    try:
        return mirror_map(model, tolerance=tolerance)
    except ModelError as exc:
        raise ProblemError(f"{module}: {exc}") from None


@register
@dataclass(frozen=True)
class MirrorSymmetric(Module):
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
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        if not isinstance(self.base_only, bool):
            raise ProblemError(f"{self.name}: base_only must be true or false, got {self.base_only!r}")

    def add(self, problem, nodes, nlp):
        model = problem.model
        mirror = _mirror(self.name, model, self.tolerance)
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


@register
@dataclass(frozen=True)
class HeelStrike(Module):
    """The swing foot lands on the slope at the last node, ahead of the stance foot by at least
    `min_step_length` (m), and the trailing foot leaves the ground after the impact."""

    min_step_length: float = 0.05
    step_length: float | None = None  # exactly this (m), instead of at least min_step_length
    name = "heel_strike"
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        for key in ("min_step_length", "step_length"):
            value = getattr(self, key)
            if value is None and key == "step_length":
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
                raise ProblemError(f"{self.name}: {key} must be a non-negative number (m), got {value!r}")

    def add(self, problem, nodes, nlp):
        walker = problem.require_walker(self.name)
        q_end, v_end = nodes.q[:, -1], nodes.v[:, -1]
        xz = walker.swing_foot_position(q_end)
        last = [nodes.n - 1]
        nlp.constrain(f"{self.name}(foot on slope)", xz[1], nodes=last)
        if self.step_length is None:
            nlp.constrain(f"{self.name}(step length)", xz[0], self.min_step_length, math.inf, nodes=last)
        else:
            nlp.constrain(f"{self.name}(step length)", xz[0] - self.step_length, nodes=last)
        descent = _height_rate(walker)(q_end, v_end)
        nlp.constrain(f"{self.name}(foot descending)", descent, -math.inf, 0.0, nodes=last)
        lift = walker.trailing_foot_velocity(q_end, v_end)[1]
        nlp.constrain(f"{self.name}(trailing foot lifts off)", lift, 0.0, math.inf, nodes=last)


def _height_rate(walker) -> casadi.Function:
    """(q, v) -> d/dt of the swing foot's height; a function, so that it applies to any symbols
    (a derivative with respect to a slice of MX decisions is not defined)."""
    q, v = casadi.SX.sym("q", walker.nq), casadi.SX.sym("v", walker.model.nv)
    return casadi.Function("swing_foot_height_rate", [q, v],
                           [casadi.jtimes(walker.swing_foot_position(q)[1], q, v)])


@register
@dataclass(frozen=True)
class SwingFootClearance(Module):
    """No earlier heel strike: at interior nodes, once the legs have split (swing foot ahead of
    the stance foot), the swing foot is above the slope.

    Written max(x, 0) * z >= 0, so it binds only ahead of the stance foot; behind it the foot may
    scuff through the slope, as the seed's model assumes (ground clearance by foot retraction).
    Without it, the periodic problem has a spurious zero-torque orbit whose swing foot passes
    through the slope.

    `retraction` (m) lets the swing foot be that far below the slope ahead of the stance foot: a
    swing leg longer than the stance leg (a leg-length discrepancy) cannot clear the slope near
    mid-stance, and is assumed shortened by the discrepancy (knee and ankle flexion a compass
    model does not have), as the seed assumes foot retraction behind the stance foot.
    """

    retraction: float = 0.0
    name = "swing_foot_clearance"
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        value = self.retraction
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value < math.inf:
            raise ProblemError(f"{self.name}: retraction must be a non-negative length (m), got {value!r}")

    def add(self, problem, nodes, nlp):
        walker = problem.require_walker(self.name)
        interior = range(1, nodes.n - 1)
        xz = walker.swing_foot_position.map(nodes.n - 2)(nodes.q[:, 1:-1])
        height = xz[1, :] + self.retraction if self.retraction else xz[1, :]
        nlp.constrain(self.name, casadi.fmax(xz[0, :], 0) * height, 0.0, math.inf, nodes=interior)


@register
@dataclass(frozen=True)
class LengtheningVelocityLimit(Module):
    """Spasticity: a joint turns no faster than `threshold` (rad/s) in the direction that
    lengthens the spastic muscle; the other direction is free.

    `lengthening` is the sign of the joint velocity that stretches the muscle ("negative" or
    "positive"). For the compass walker's `hip_joint` (hip angle = swing leg minus stance leg), the
    hip velocity is negative while the swing leg swings forward: that stretches the swing hip's
    extensors (hamstrings, gluteus maximus), so spastic hamstrings are `lengthening = "negative"`.
    The same bound as `joint_velocity_range` with one side, named for what it models.
    """

    joint: str = ""
    threshold: float = math.inf
    lengthening: str = "negative"
    name = "lengthening_velocity_limit"
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        if self.lengthening not in ("negative", "positive"):
            raise ProblemError(f"{self.name}: lengthening must be 'negative' or 'positive' (the sign of the "
                               f"joint velocity that stretches the muscle), got {self.lengthening!r}")
        value = self.threshold
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
            raise ProblemError(f"{self.name}: threshold must be a non-negative speed (rad/s, or "
                               f"threshold_deg_per_s), got {value!r}")
        if not self.joint:
            raise ProblemError(f"{self.name}: give the joint")

    def add(self, problem, nodes, nlp):
        i = problem.model.velocity_index(self.joint)
        lower, upper = (-self.threshold, math.inf) if self.lengthening == "negative" else (-math.inf, self.threshold)
        nlp.constrain(f"{self.name}({self.joint})", nodes.v[i, :], lower, upper)


def _end_node(module: str, node: str) -> None:
    if node not in ("initial", "final"):
        raise ProblemError(f"{module}: node must be 'initial' or 'final', got {node!r}")


@dataclass(frozen=True)
class _SegmentRange(Module):
    """lower <= a sagittal quantity of one body segment (a URDF link) <= upper at every node, or
    with `node` "initial" or "final" at that node only (a posture window at touchdown)."""

    link: str
    lower: float = -math.inf
    upper: float = math.inf
    node: str | None = None
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        _check_range(f"{self.name} of {self.link}", self.lower, self.upper)
        if self.node is not None:
            _end_node(self.name, self.node)

    def _function(self, model) -> casadi.Function:
        """(q, v) -> the quantity, for one node."""
        raise NotImplementedError

    def add(self, problem, nodes, nlp):
        if self.node is None:
            values = self._function(problem.model).map(nodes.n)(nodes.q, nodes.v)
            nlp.constrain(f"{self.name}({self.link})", values, self.lower, self.upper)
            return
        k = 0 if self.node == "initial" else nodes.n - 1
        value = self._function(problem.model)(nodes.q[:, k], nodes.v[:, k])
        nlp.constrain(f"{self.name}({self.link} {self.node})", value, self.lower, self.upper, nodes=[k])


@register
@dataclass(frozen=True)
class SegmentAngleRange(_SegmentRange):
    """Absolute angle of a segment (rad): its frame's rotation about y from upright, positive
    leaning forward (+x); within (-pi, pi]. For limits on a segment's orientation in space, where
    `joint_range` limits the angle between two segments."""

    name = "segment_angle_range"

    def _function(self, model):
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        _, rotation = model.frame_placement(self.link)(q)
        return casadi.Function("segment_angle", [q, v], [casadi.atan2(rotation[0, 2], rotation[2, 2])])


@register
@dataclass(frozen=True)
class SegmentAngularVelocityRange(_SegmentRange):
    """Absolute angular velocity of a segment about y (rad/s)."""

    name = "segment_angular_velocity_range"

    def _function(self, model):
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        _, angular = model.frame_velocity(self.link)(q, v)
        return casadi.Function("segment_angular_velocity", [q, v], [angular[1]])


@register
@dataclass(frozen=True)
class FramePosition(Module):
    """A frame's origin at the first ("initial") or last ("final") node is at x, y and/or z (m,
    world axes; a coordinate left out is free): the hands on a box's handles, a foot on a mark."""

    frame: str = ""
    node: str = "initial"
    x: float | None = None
    y: float | None = None
    z: float | None = None
    name = "frame_position"
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        _end_node(self.name, self.node)
        if not self.frame:
            raise ProblemError(f"{self.name}: give the frame")
        given = [(axis, value) for axis, value in zip("xyz", (self.x, self.y, self.z)) if value is not None]
        if not given:
            raise ProblemError(f"{self.name}({self.frame}): give x, y or z (m)")
        for axis, value in given:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ProblemError(f"{self.name}({self.frame}): {axis} must be a number (m), got {value!r}")

    def add(self, problem, nodes, nlp):
        k = 0 if self.node == "initial" else nodes.n - 1
        position, _ = problem.model.frame_placement(self.frame)(nodes.q[:, k])
        _place(nlp, f"{self.name}({self.frame}", position, (self.x, self.y, self.z), k)


def _place(nlp, label: str, position, values, k: int) -> None:
    """position[i] = values[i] at node k for each coordinate given (None: free)."""
    for i, value in enumerate(values):
        if value is not None:
            nlp.constrain(f"{label} {'xyz'[i]})", position[i] - value, nodes=[k])


@register
@dataclass(frozen=True)
class Rest(Module):
    """At rest at the first ("initial") or last ("final") node: every joint's velocity and
    acceleration are zero, so the torques there are the static ones that hold the posture."""

    node: str = "initial"
    name = "rest"
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        _end_node(self.name, self.node)

    def add(self, problem, nodes, nlp):
        k = 0 if self.node == "initial" else nodes.n - 1
        nlp.constrain(f"{self.name}({self.node})", casadi.vertcat(nodes.v[:, k], nodes.a[:, k]), nodes=[k])


@register
@dataclass(frozen=True)
class CenterOfMassPosition(Module):
    """The whole body's center of mass at the node at fraction `at` of the duration (0 the first
    node, 1 the last; it must be a node's instant) is at x, y and/or z (m, world axes; left out:
    free): the lowest point of a squat, the height of a jump."""

    at: float = 1.0
    x: float | None = None
    y: float | None = None
    z: float | None = None
    name = "center_of_mass_position"
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        if isinstance(self.at, bool) or not isinstance(self.at, (int, float)) or not 0 <= self.at <= 1:
            raise ProblemError(f"{self.name}: at must be a fraction of the duration in [0, 1], got {self.at!r}")
        given = [value for value in (self.x, self.y, self.z) if value is not None]
        if not given or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                            for v in given):
            raise ProblemError(f"{self.name}: give x, y or z as finite numbers (m), got {self.x!r}, {self.y!r}, "
                               f"{self.z!r}")

    def add(self, problem, nodes, nlp):
        fractions = nodes.fractions
        k = int(np.argmin(np.abs(fractions - self.at)))
        if abs(fractions[k] - self.at) > 1e-9:
            raise ProblemError(f"{self.name}: no node at fraction {self.at} of the duration; the nodes are at "
                               f"{', '.join(f'{f:.6g}' for f in fractions)}")
        position, _ = problem.model.center_of_mass(nodes.q[:, k], nodes.v[:, k])
        _place(nlp, f"{self.name}(at {self.at}", position, (self.x, self.y, self.z), k)


@register
@dataclass(frozen=True)
class UrdfJointLimits(Module):
    """Every one-DoF joint within the position limits its URDF gives, at every node (joints whose
    limits are infinite, as a floating base's, are left free)."""

    name = "urdf_joint_limits"
    kind = "constraint"
    mx_ready = True

    def add(self, problem, nodes, nlp):
        model = problem.model
        lower, upper = model.lower_position_limit, model.upper_position_limit
        for joint in model.joint_names:
            j = model.pinocchio.joints[model.joint_id(joint)]
            i = j.idx_q
            # Pinocchio writes "no limit" as +-1.8e308 (the largest float), not as infinity
            if j.nq == 1 and j.nv == 1 and -1e300 < lower[i] and upper[i] < 1e300:
                nlp.constrain(f"{self.name}({joint})", nodes.q[i, :], lower[i], upper[i])


@register
@dataclass(frozen=True)
class FrameOrientation(Module):
    """A frame keeps its first-node orientation at every node: a trunk kept level, a tray held flat.

    Written as the axial vector of R0^T Rk's antisymmetric part, sin(angle) times the axis of the
    rotation from the first node's orientation: three rows, zero for no rotation."""

    frame: str = ""
    name = "frame_orientation"
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        if not self.frame:
            raise ProblemError(f"{self.name}: give the frame")

    def add(self, problem, nodes, nlp):
        q0, q = casadi.SX.sym("q0", problem.model.nq), casadi.SX.sym("q", problem.model.nq)
        placement = problem.model.frame_placement(self.frame)
        relative = placement(q0)[1].T @ placement(q)[1]
        axial = casadi.vertcat(relative[2, 1] - relative[1, 2], relative[0, 2] - relative[2, 0],
                               relative[1, 0] - relative[0, 1]) / 2
        turn = casadi.Function("frame_turn", [q0, q], [axial]).map(nodes.n - 1)
        nlp.constrain(f"{self.name}({self.frame})", turn(casadi.repmat(nodes.q[:, 0], 1, nodes.n - 1), nodes.q[:, 1:]),
                      nodes=range(1, nodes.n))


@register
@dataclass(frozen=True)
class FrameAboveGround(Module):
    """A frame's origin at or above the ground (z >= 0) at every node: the foot in flight."""

    frame: str = ""
    name = "frame_above_ground"
    kind = "constraint"
    mx_ready = True

    def __post_init__(self):
        if not self.frame:
            raise ProblemError(f"{self.name}: give the frame")

    def add(self, problem, nodes, nlp):
        position = problem.model.frame_placement(self.frame).map(nodes.n)(nodes.q)[0]
        nlp.constrain(f"{self.name}({self.frame})", position[2, :], 0.0, math.inf)


# The flight phase's constraints are defined with the centroidal quantities they need; listed here
# too, so that `spacetime.constraints` holds every built-in constraint.
from spacetime.problem.flight import BallisticCenterOfMass, ConservedAngularMomentum  # noqa: E402, F401
