"""The left/right mirror map of a model: joints and frames paired by their names, checked against
the model's geometry, as signed permutations of q and v.

A reflection M = diag(1, -1, 1) through the sagittal (x, z) plane maps a pose (p, R) to
(M p, M R M), a rotation about axis a by theta to a rotation about -M a by theta (an angular
velocity is a pseudovector: w -> -M w) and a translation d along a to d along M a. The mirror
image of a configuration q is the configuration whose every frame stands where the reflection of
its partner's frame stood: for each joint, its partner's coordinates with a sign that follows
from the axes. For a free-flyer base: y -> -y, the quaternion (x, y, z, w) -> (-x, y, -z, w), and
its body-frame velocity (v, w) -> (M v, -M w).

Joints and frames pair when their names differ only by side tokens (left/right, Left/Right,
LEFT/RIGHT, l/r, L/R between separators, the leg letters of FL/FR, RL/RR, LF/RF, LH/RH, camel
case LeftArm/lHip, prefix letters LLEG/RARM); names with no partner map to themselves. `pairs`
gives partners by hand where names do not tell. Every pairing is then checked at the neutral
and at random configurations with Pinocchio's kinematics: each joint's motion (world twists) and
each body's inertia must be the mirror image of its partner's (else ModelError); frames that are
not at the mirror image of their partner (a camera on one side) are listed as unmirrored.
"""

from __future__ import annotations

import itertools
import logging
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import casadi
import numpy as np
import pinocchio as pin

from spacetime.errors import ModelError

log = logging.getLogger(__name__)

# The sagittal plane: x-z for z-up models (URDF), x-y for y-up ones (OpenSim's, gravity along -y).
PLANES = ("xz", "xy")
REFLECTIONS = {"xz": np.diag([1.0, -1.0, 1.0]), "xy": np.diag([1.0, 1.0, -1.0])}
# Real robot files are symmetric to the rounding of their decimals (Bolt 1.2e-6, the G1's and
# iCub's hips 3e-6) or not quite (ANYmal's base center of mass, 7e-5): above this mismatch,
# relative to the model's reach and mass, a pairing is refused.
TOLERANCE = 1e-5
# A paired body's center of mass should also lie within this (relative to the model's reach, or
# the tolerance if larger) of its partner's reflection, whatever its mass: far above the rounding
# of real files (Solo's thighs 2.7e-5 m), far below a wrong pairing (Talos's fingertips, whose
# names pair them, 6.4 cm apart), which the mass-weighted check lets through for a body of a few
# grams on a robot of 90 kg. Such pairs are reported (a warning, MirrorMap.asymmetric_bodies).
BODY_TOLERANCE = 1e-3
_CHECKS = 4  # random configurations of the geometric check

_SEPARATORS = re.compile(r"([_\-. /:]+)")
_WORDS = {"left": "right", "right": "left", "Left": "Right", "Right": "Left", "LEFT": "RIGHT", "RIGHT": "LEFT",
          "l": "r", "r": "l", "L": "R", "R": "L"}
_SIDE = {"L": "R", "R": "L"}


def _token_swaps(token: str) -> list[str]:
    """The mirror images of one separator-delimited token that differ from it (usually none or one)."""
    if token in _WORDS:
        return [_WORDS[token]]
    swaps = []
    if len(token) == 2 and token.isupper():
        first, second = token
        if second in _SIDE and first in "FHRMB":  # FL, HR, RL (rear left), ML
            swaps.append(first + _SIDE[second])
        elif first in _SIDE and second in "FHMB":  # LF, RH
            swaps.append(_SIDE[first] + second)
    for word in ("left", "right", "Left", "Right", "LEFT", "RIGHT"):
        rest = token[len(word):]
        if token.startswith(word) and rest and (rest[0].isupper() or rest[0].isdigit()) and not word.isupper():
            swaps.append(_WORDS[word] + rest)  # LeftUpLeg, leftHip
        if token.endswith(word) and len(token) > len(word) and word[0].isupper() and token[-len(word) - 1].islower():
            swaps.append(token[: -len(word)] + _WORDS[word])  # hipLeft
    if len(token) >= 3 and token[0] in "lrLR" and token[1].isupper() and (token[0].islower() or token[1:].isupper()):
        swaps.append(_WORDS[token[0]] + token[1:])  # lHip, LLEG, RARM
    return swaps


def mirrored_names(name: str) -> list[str]:
    """Every name that differs from `name` by swapping the side of one or more of its tokens."""
    parts = _SEPARATORS.split(name)
    options = [[part] + ([] if index % 2 else _token_swaps(part)) for index, part in enumerate(parts)]
    names = {"".join(choice) for choice in itertools.product(*options)}
    names.discard(name)
    return sorted(names)


def _pair_by_names(names: list[str], kind: str, source: str) -> dict[str, str]:
    """name -> partner for names that pair through their side tokens (each pairing both ways)."""
    known = set(names)
    partners = {}
    for name in names:
        candidates = [other for other in mirrored_names(name) if other in known]
        if len(candidates) > 1:
            raise ModelError(f"{source}: {kind} '{name}' could pair by name with any of {', '.join(candidates)}; "
                             "give pairs={...}")
        if candidates:
            partners[name] = candidates[0]
    for name, other in partners.items():
        if partners.get(other) != name:
            raise ModelError(f"{source}: {kind} '{name}' pairs by name with '{other}', which pairs with "
                             f"'{partners.get(other, other)}'; give pairs={{...}}")
    return partners


@dataclass(frozen=True)
class MirrorMap:
    """The left/right mirror image of configurations and velocities of one model, as signed
    permutations: mirrored q[i] = q_sign[i] * q[q_index[i]] (and the same for v, accelerations
    and generalized forces with v_index, v_sign). Built by `mirror_map`; an involution."""

    source: str  # the model's source (its URDF file)
    plane: str
    joint_pairs: tuple[tuple[str, str], ...]  # (joint, partner), each pair once; the others map to themselves
    frame_pairs: tuple[tuple[str, str], ...]
    # Frames (sensors, tools) that are not at the mirror image of their partner or of themselves,
    # with the largest mismatch found (relative): they have no mirror image in this model.
    unmirrored_frames: tuple[tuple[str, float], ...]
    q_index: tuple[int, ...]
    q_sign: tuple[float, ...]
    v_index: tuple[int, ...]
    v_sign: tuple[float, ...]
    forward_index: int | None  # the q index of the base's forward (x) translation, None without one
    largest_error: float  # the geometric check's largest mismatch, relative to the model's size
    # Frames whose names pair them but whose placements do not mirror each other (so both are in
    # unmirrored_frames): (frame, partner by name, largest distance in m from the partner's
    # reflection, largest turn from it in degrees)
    refused_frame_pairs: tuple[tuple[str, str, float, float], ...] = ()
    # Joint pairs whose bodies' centers of mass are not at each other's reflection (beyond
    # BODY_TOLERANCE of the reach), though the mass-weighted check passed: (joint, partner, metres)
    asymmetric_bodies: tuple[tuple[str, str, float], ...] = ()

    @property
    def q_matrix(self) -> np.ndarray:
        """The map on q as a matrix (nq x nq)."""
        return _matrix(self.q_index, self.q_sign)

    @property
    def v_matrix(self) -> np.ndarray:
        """The map S on v, accelerations and generalized forces (nv x nv, orthogonal, S S = I)."""
        return _matrix(self.v_index, self.v_sign)

    def configuration(self, q):
        """The mirror image of q: a vector or a (nq, nodes) array, numpy or casadi."""
        return _apply(q, self.q_index, self.q_sign, "q")

    def velocity(self, v):
        """The mirror image of v (or of an acceleration, or of generalized forces): numpy or casadi."""
        return _apply(v, self.v_index, self.v_sign, "v")

    def configuration_asymmetry(self, q, entries: Sequence[int] | None = None):
        """The independent rows of q - mirror(q) (one per pair, one per entry that changes sign):
        zero exactly when q is its own mirror image. numpy or casadi, a vector or (nq, nodes);
        `entries`: only the rows of these q indices."""
        return _asymmetry(q, self.q_index, self.q_sign, "q", entries)

    def velocity_asymmetry(self, v, entries: Sequence[int] | None = None):
        """The independent rows of v - mirror(v), as `configuration_asymmetry` (also for accelerations)."""
        return _asymmetry(v, self.v_index, self.v_sign, "v", entries)

    def partner(self, name: str) -> str:
        """The mirror partner of a joint or frame (itself when it has none); ModelError for a frame
        without a mirror image."""
        for frame, error in self.unmirrored_frames:
            if frame == name:
                named = [f"; its name pairs it with '{b if a == name else a}', {d:.3g} m from its reflection and "
                         f"turned {turn:.3g} deg" for a, b, d, turn in self.refused_frame_pairs if name in (a, b)]
                raise ModelError(f"{self.source}: frame '{name}' has no mirror image in this model (the geometric "
                                 f"check found it {error:.2g} away, relative to the model's reach){''.join(named)}")
        for a, b in self.joint_pairs + self.frame_pairs:
            if name in (a, b):
                return b if name == a else a
        return name

    def transition(self, forward: float = 0.0) -> casadi.Function:
        """(q-, v-) -> (q+, v+): the mirror image, moved back by `forward` (m) along x.

        A half-stride that advanced by `forward` ends, through this map, where it started:
        periodic modulo the mirror map and a forward step (a multiphase transition)."""
        if isinstance(forward, bool) or not isinstance(forward, (int, float)) or not math.isfinite(forward):
            raise ModelError(f"{self.source}: the forward step must be a finite number (m), got {forward!r}")
        if forward != 0.0 and self.forward_index is None:
            raise ModelError(f"{self.source}: a forward step needs a base that translates along x (a free-flyer "
                             "or planar-xz root); this model has none")
        nq, nv = len(self.q_index), len(self.v_index)
        q, v = casadi.SX.sym("q", nq), casadi.SX.sym("v", nv)
        shift = np.zeros(nq)
        if forward:
            shift[self.forward_index] = forward
        return casadi.Function("mirror", [q, v], [self.configuration(q) - shift, self.velocity(v)],
                               ["q_minus", "v_minus"], ["q_plus", "v_plus"])


def _matrix(index, sign) -> np.ndarray:
    matrix = np.zeros((len(index), len(index)))
    matrix[np.arange(len(index)), list(index)] = sign
    return matrix


def _apply(x, index, sign, label):
    if isinstance(x, (casadi.SX, casadi.MX, casadi.DM)):
        if x.shape[0] != len(index):
            raise ModelError(f"mirror: {label} has {x.shape[0]} rows, the model {len(index)}")
        return casadi.diag(casadi.DM(sign)) @ x[list(index), :] if x.shape[1] > 1 else x[list(index)] * casadi.DM(sign)
    x = np.asarray(x, dtype=float)
    if x.shape[:1] != (len(index),):
        raise ModelError(f"mirror: {label} has shape {x.shape}, the model needs {len(index)} rows")
    signs = np.asarray(sign).reshape((-1,) + (1,) * (x.ndim - 1))
    return signs * x[list(index)]


def _asymmetry(x, index, sign, label, entries=None):
    rows = [i for i, (j, s) in enumerate(zip(index, sign))
            if (j > i or (j == i and s < 0)) and (entries is None or i in entries)]
    difference = x - _apply(x, index, sign, label)
    return difference[rows, :] if isinstance(difference, (casadi.SX, casadi.MX, casadi.DM)) else difference[rows]


def _reflect_twists(columns: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Spatial velocities (linear, angular; world axes at the origin), reflected: (M v, -M w)."""
    return np.vstack([M @ columns[:3], -M @ columns[3:]])


def _joint_pairs(model, pairs: dict | None) -> tuple[dict[str, str], dict[str, str]]:
    """joint -> partner and frame -> partner (both ways), from the names and the hand-given pairs."""
    source = model.source
    joints, frames = model.joint_names, model.frame_names
    by_joint = _pair_by_names(joints, "joint", source)
    by_frame = _pair_by_names(sorted(set(frames)), "frame", source)
    if pairs is not None:
        if not isinstance(pairs, dict):
            raise ModelError(f"{source}: pairs must be a dict of joint (or frame) name -> name, got {pairs!r}")
        given: dict[str, str] = {}
        for a, b in pairs.items():
            for name in (a, b):
                if name not in joints and name not in frames:
                    raise ModelError(f"{source}: pairs: '{name}' is neither a joint nor a frame; joints: "
                                     f"{', '.join(joints)}")
            if (a in joints) != (b in joints):
                raise ModelError(f"{source}: pairs: '{a}' and '{b}' must both be joints or both frames")
            for x, y in ((a, b), (b, a)):
                if given.get(x, y) != y:
                    raise ModelError(f"{source}: pairs: '{x}' is paired with both '{given[x]}' and '{y}'")
                given[x] = y
        for x in given:  # a hand-given partner replaces the names' partner, both ways
            target = by_joint if x in joints else by_frame
            old = target.pop(x, None)
            if old is not None and old not in given:
                target.pop(old, None)
        for x, y in given.items():
            (by_joint if x in joints else by_frame)[x] = y
        # A joint's own frame (Pinocchio names it after the joint) follows the joint.
        for x, y in given.items():
            if x in joints and x in frames and y in frames:
                by_frame[x], by_frame[y] = y, x
    return by_joint, by_frame


def _joint_blocks(model, by_joint: dict[str, str], M: np.ndarray, tolerance: float):
    """Per joint: (joint, partner, A) with A the signed permutation taking the joint's velocity
    coordinates to its partner's in the mirrored motion, from the world Jacobians at neutral."""
    pinocchio_model = model.pinocchio
    data = pinocchio_model.createData()
    q0 = model.neutral()
    pin.computeJointJacobians(pinocchio_model, data, q0)
    blocks = []
    for joint_id, joint in enumerate(pinocchio_model.joints):
        if joint_id == 0:
            continue
        name = pinocchio_model.names[joint_id]
        other = by_joint.get(name, name)
        other_id = pinocchio_model.getJointId(other)
        partner = pinocchio_model.joints[other_id]
        how = "paired by name or pairs" if other != name else "no partner by name: mapped to itself"
        if partner.shortname() != joint.shortname() and (partner.nq, partner.nv) != (joint.nq, joint.nv):
            raise ModelError(f"{model.source}: joint '{name}' ({joint.shortname()}) cannot mirror '{other}' "
                             f"({partner.shortname()}, {how}): different kinds of joint")
        J = pin.getJointJacobian(pinocchio_model, data, joint_id, pin.WORLD)[:, joint.idx_v: joint.idx_v + joint.nv]
        Jp = pin.getJointJacobian(pinocchio_model, data, other_id, pin.WORLD)[:, partner.idx_v: partner.idx_v + partner.nv]
        target = _reflect_twists(J, M)
        A = np.linalg.lstsq(Jp, target, rcond=None)[0]
        signed = np.round(A)
        scale = max(1.0, float(np.abs(J).max()))
        if (np.abs(Jp @ A - target).max() > tolerance * scale or np.abs(A - signed).max() > tolerance
                or not all(np.count_nonzero(row) == 1 for row in signed)
                or not all(np.count_nonzero(col) == 1 for col in signed.T)):
            raise ModelError(f"{model.source}: joint '{other}' is not the mirror image of '{name}' ({how}): at the "
                             f"neutral configuration its motion (world twists, linear then angular) is "
                             f"{_shown(Jp)}, expected the reflection of '{name}''s, {_shown(target)} up to signs")
        blocks.append((joint_id, other_id, signed))
    return blocks


def _shown(columns: np.ndarray) -> str:
    return "; ".join("(" + ", ".join(f"{x:.4g}" for x in col) + ")" for col in columns.T)


def _configuration_map(model, blocks) -> tuple[list[int], list[float]]:
    """q index and sign per q entry, from each joint's velocity block A (see the module docstring)."""
    pinocchio_model = model.pinocchio
    index, sign = list(range(model.nq)), [1.0] * model.nq
    for joint_id, other_id, A in blocks:
        joint, partner = pinocchio_model.joints[joint_id], pinocchio_model.joints[other_id]
        nq, nv = joint.nq, joint.nv
        if nq == nv:  # angles and translations: the velocity's map
            mapped = {r: r for r in range(nv)}
        elif (nq, nv) == (2, 1):  # unbounded revolute, (cos, sin): the angle's sign on sin
            mapped = {1: 0}
        elif (nq, nv) == (4, 3):  # spherical: the quaternion's vector part maps like the angular velocity
            mapped = {r: r for r in range(3)}
        elif (nq, nv) == (7, 6) and not A[:3, 3:].any() and not A[3:, :3].any():  # free-flyer: position, quaternion
            mapped = {r: r for r in range(6)}
        else:
            raise ModelError(f"{model.source}: joint '{pinocchio_model.names[joint_id]}' ({joint.shortname()}, "
                             f"nq={nq}, nv={nv}): the mirror map handles revolute, prismatic, planar-xz, spherical "
                             "and free-flyer joints")
        # q entries without a velocity row (cos, a quaternion's w) keep their place and sign.
        offset = 1 if (nq, nv) == (2, 1) else 0
        for q_row, v_row in mapped.items():
            column = int(np.flatnonzero(A[v_row])[0])
            index[partner.idx_q + q_row] = joint.idx_q + column + offset
            sign[partner.idx_q + q_row] = float(A[v_row, column])
        for q_row in set(range(nq)) - set(mapped):
            index[partner.idx_q + q_row] = joint.idx_q + q_row
    return index, sign


def _velocity_map(model, blocks) -> tuple[list[int], list[float]]:
    pinocchio_model = model.pinocchio
    index, sign = list(range(model.nv)), [1.0] * model.nv
    for joint_id, other_id, A in blocks:
        joint, partner = pinocchio_model.joints[joint_id], pinocchio_model.joints[other_id]
        for row in range(joint.nv):
            column = int(np.flatnonzero(A[row])[0])
            index[partner.idx_v + row] = joint.idx_v + column
            sign[partner.idx_v + row] = float(A[row, column])
    return index, sign


def _frame_partners(model, by_joint: dict[str, str], by_frame: dict[str, str]) -> list[tuple[int, int, str]]:
    """Frame id -> partner id for every frame but the world, with how it was paired: by name, by
    its joint (a frame whose name does not tell, on a joint whose partner is another joint: the
    frame at the same place in the partner's chain, found below in the geometric check), or itself."""
    frames = model.pinocchio.frames
    ids: dict[str, list[int]] = {}
    for i, frame in enumerate(frames):
        ids.setdefault(frame.name, []).append(i)
    result = []
    for name, own in ids.items():
        if name == "universe":
            continue
        other = by_frame.get(name)
        if other is not None:
            if len(ids[other]) != len(own):
                raise ModelError(f"{model.source}: frame name '{name}' is used {len(own)} times and its partner "
                                 f"'{other}' {len(ids[other])} times")
            result += [(a, b, f"paired with '{other}'") for a, b in zip(own, ids[other])]
            continue
        for i in own:
            joint = model.pinocchio.names[frames[i].parentJoint]
            if by_joint.get(joint, joint) == joint:
                result.append((i, i, "mapped to itself"))
            else:
                result.append((i, -1, f"on joint '{joint}', whose partner is '{by_joint[joint]}'"))
    return result


def _reflect_pose(placement: pin.SE3, M: np.ndarray) -> pin.SE3:
    return pin.SE3(M @ placement.rotation @ M, M @ placement.translation)


def _check_geometry(model, M, q_map, v_map, frame_pairs, blocks, tolerance: float):
    """Forward kinematics at random states, the mirrored state against the reflection of the
    original: each joint's motion (its world twists) and body (its inertia in world axes), which
    carry the dynamics, and each frame's placement and velocity.

    A joint or body that does not mirror its partner is a ModelError. Frames (joint frames
    included: a joint frame turned about its own axis moves the same) that do not mirror are
    returned with their mismatch, as frames without a mirror image. A frame that only its joint
    pairs gets the frame on the partner joint that matches. Returns (frame pairs, frames without
    a mirror image, largest relative error of the joints, bodies and paired frames).
    """
    pinocchio_model, frames = model.pinocchio, model.pinocchio.frames
    partner_joint = {a: b for a, b, _ in blocks}
    rng = np.random.default_rng(20261215)
    states, configurations = [], []
    for q, v in (model.random_state(rng) for _ in range(_CHECKS)):
        pair = []
        configurations.append((q, _apply(q, *q_map, "q")))
        for x, w in ((q, v), (_apply(q, *q_map, "q"), _apply(v, *v_map, "v"))):
            data = pinocchio_model.createData()
            pin.forwardKinematics(pinocchio_model, data, x, w)
            pin.updateFramePlacements(pinocchio_model, data)
            pair.append(data)
        states.append(pair)
    # Errors relative to the model's reach (at least 1 m) and its mass.
    length = max(1.0, max(float(np.linalg.norm(p.translation)) for data, _ in states for p in data.oMf))
    mass = max(float(sum(inertia.mass for inertia in pinocchio_model.inertias)), 1e-12)

    def mismatch(i: int, j: int) -> float:
        errors = [0.0]
        for data, mirrored in states:
            errors.append(_pose_error(mirrored.oMf[j], _reflect_pose(data.oMf[i], M), length))
            velocity = pin.getFrameVelocity(pinocchio_model, data, i, pin.LOCAL_WORLD_ALIGNED)
            velocity_m = pin.getFrameVelocity(pinocchio_model, mirrored, j, pin.LOCAL_WORLD_ALIGNED)
            errors += [float(np.abs(velocity_m.linear - M @ velocity.linear).max()) / length,
                       float(np.abs(velocity_m.angular + M @ velocity.angular).max())]
        return max(errors)

    def distance(i: int, j: int) -> tuple[float, float]:
        """Largest distance (m) and turn (deg) between a frame and the reflection of its partner."""
        apart, turned = 0.0, 0.0
        for data, mirrored in states:
            target = _reflect_pose(data.oMf[i], M)
            apart = max(apart, float(np.linalg.norm(mirrored.oMf[j].translation - target.translation)))
            cosine = (np.trace(target.rotation.T @ mirrored.oMf[j].rotation) - 1) / 2
            turned = max(turned, math.degrees(math.acos(min(1.0, max(-1.0, cosine)))))
        return apart, turned

    largest, pairs, unmirrored, refused, apart = 0.0, [], [], [], {}
    for i, j, how in frame_pairs:
        if j < 0:  # the frame at the reflected place on the partner joint
            # The frame at the same place in the partner joint's list of frames, or else any of
            # the same type that matches (a fixed joint and its link share a placement).
            joint = partner_joint.get(frames[i].parentJoint, frames[i].parentJoint)
            own = [k for k, f in enumerate(frames) if f.parentJoint == frames[i].parentJoint]
            theirs = [k for k, f in enumerate(frames) if f.parentJoint == joint]
            ordered = [theirs[own.index(i)]] if len(own) == len(theirs) else []
            matching = [k for k in ordered + theirs if frames[k].type == frames[i].type and mismatch(i, k) <= tolerance]
            j = matching[0] if matching else -1
        error = mismatch(i, j) if j >= 0 else math.inf
        if error > tolerance:
            name = frames[i].name
            unmirrored.append((name, error))
            if how.startswith("paired with") and frames[i].name < frames[j].name:  # each pair once
                refused.append((name, frames[j].name, *distance(i, j)))
            continue
        largest = max(largest, error)
        pairs.append((i, j))
    for (data, mirrored), (q, qm) in zip(states, configurations):
        pin.computeJointJacobians(pinocchio_model, data, q)
        pin.computeJointJacobians(pinocchio_model, mirrored, qm)
        for joint_id, other_id, A in blocks:
            joint, partner = pinocchio_model.joints[joint_id], pinocchio_model.joints[other_id]
            J = pin.getJointJacobian(pinocchio_model, data, joint_id, pin.WORLD)[:, joint.idx_v: joint.idx_v + joint.nv]
            Jp = pin.getJointJacobian(pinocchio_model, mirrored, other_id, pin.WORLD)[:, partner.idx_v:
                                                                                        partner.idx_v + partner.nv]
            target = _reflect_twists(J, M)
            error = float(np.abs(Jp @ A - target).max()) / length
            largest = max(largest, error)
            if error > tolerance:
                raise ModelError(f"{model.source}: joint '{pinocchio_model.names[other_id]}' does not move as the "
                                 f"mirror image of '{pinocchio_model.names[joint_id]}': in a mirrored configuration its "
                                 f"world twists are {_shown(Jp @ A)}, the reflection's {_shown(target)} "
                                 f"(relative mismatch {error:.2g}, expected below {tolerance:g})")
            world = data.oMi[joint_id].act(pinocchio_model.inertias[joint_id])
            world_m = mirrored.oMi[other_id].act(pinocchio_model.inertias[other_id])
            errors = (abs(world_m.mass - world.mass) / mass,
                      float(np.abs(world_m.mass * world_m.lever - M @ (world.mass * world.lever)).max()) / (mass * length),
                      float(np.abs(world_m.inertia - M @ world.inertia @ M).max()) / (mass * length ** 2))
            largest = max(largest, *errors)
            # A small body (a fingertip) weighs little against the whole robot: a pair's bodies must
            # also have their centers of mass at each other's reflection, in metres, or be reported.
            offset = float(np.linalg.norm(world_m.lever - M @ world.lever))
            if other_id != joint_id and world.mass > 0 and offset / length > max(tolerance, BODY_TOLERANCE):
                pair = tuple(sorted((pinocchio_model.names[joint_id], pinocchio_model.names[other_id])))
                apart[pair] = max(apart.get(pair, 0.0), offset)
            if max(errors) > tolerance:
                which = (f"the body of joint '{pinocchio_model.names[other_id]}' does not mirror the body of "
                         f"'{pinocchio_model.names[joint_id]}'" if other_id != joint_id else
                         f"the body of joint '{pinocchio_model.names[joint_id]}' (no partner by name or pairs: mapped "
                         "to itself) is not its own mirror image")
                offset = float(np.linalg.norm(world_m.lever - M @ world.lever))
                raise ModelError(
                    f"{model.source}: {which}: mass {world_m.mass:.6g} kg against {world.mass:.6g} kg, center of "
                    f"mass {offset:.3g} m from the reflection's (relative mismatch {max(errors):.2g}, expected below "
                    f"{tolerance:g})")
    return pairs, unmirrored, largest, refused, tuple((a, b, d) for (a, b), d in sorted(apart.items()))


def _vector(x) -> str:
    return "(" + ", ".join(f"{value:.4g}" for value in x) + ")"


def _pose_error(placement: pin.SE3, target: pin.SE3, length: float) -> float:
    """Largest mismatch of two poses: position relative to `length`, rotation matrix entries."""
    return max(float(np.abs(placement.translation - target.translation).max()) / length,
               float(np.abs(placement.rotation - target.rotation).max()))


def _forward_index(model) -> int | None:
    """The q index of the root's translation along x: a free-flyer's, a planar-xz root's, a prismatic x."""
    if model.nv == 0:
        return None
    root = model.pinocchio.joints[1]
    kind = root.shortname()
    if kind == "JointModelFreeFlyer" or kind == "JointModelPX":
        return root.idx_q
    if kind == "JointModelComposite" and root.nq == 3:
        data = model.pinocchio.createData()
        pin.computeJointJacobians(model.pinocchio, data, model.neutral())
        J = pin.getJointJacobian(model.pinocchio, data, 1, pin.WORLD)[:, root.idx_v]
        if np.allclose(J, [1, 0, 0, 0, 0, 0]):
            return root.idx_q
    return None


def sagittal_plane(model) -> str:
    """"xy" for a model whose gravity points along y (OpenSim's convention), else "xz"."""
    g = np.asarray(model.gravity, dtype=float)
    return "xy" if abs(g[1]) > 0 and g[0] == 0 and g[2] == 0 else "xz"


def mirror_map(model, pairs: dict[str, str] | None = None, plane: str | None = None,
               tolerance: float = TOLERANCE) -> MirrorMap:
    """The left/right mirror map of `model` through the sagittal `plane` ("xz", or "xy"; default
    `sagittal_plane(model)`: the one that contains gravity), from its joint and frame
    names (or `pairs`, joint or frame name -> name, where they do not tell), checked against its
    geometry to `tolerance` (relative to the model's reach and mass); ModelError naming the joint or
    body that does not mirror its partner."""
    if plane is None:
        plane = sagittal_plane(model)
    if plane not in PLANES:
        raise ModelError(f"{model.source}: mirror plane '{plane}' is not one of {', '.join(PLANES)}")
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) or not 0 < tolerance < 1:
        raise ModelError(f"{model.source}: mirror tolerance must be a number between 0 and 1, got {tolerance!r}")
    M = REFLECTIONS[plane]
    gravity = model.gravity
    if np.abs(M @ gravity - gravity).max() > tolerance * max(1.0, float(np.linalg.norm(gravity))):
        raise ModelError(f"{model.source}: gravity {_vector(gravity)} m/s^2 is not symmetric about the {plane} "
                         "plane: mirrored motions would not be motions")
    by_joint, by_frame = _joint_pairs(model, pairs)
    blocks = _joint_blocks(model, by_joint, M, tolerance)
    q_map, v_map = _configuration_map(model, blocks), _velocity_map(model, blocks)
    frame_pairs, unmirrored, largest, refused, apart = _check_geometry(
        model, M, q_map, v_map, _frame_partners(model, by_joint, by_frame), blocks, tolerance)
    if apart:
        shown = [f"'{a}' and '{b}' (centers of mass {d:.3g} m from each other's reflection)" for a, b, d in apart]
        log.warning("%s: joints paired (by name or pairs) whose bodies are not at each other's mirror image, though "
                    "the dynamics mirror to the tolerance (the bodies are light, or their offsets cancel): %s",
                    model.source, "; ".join(shown[:6]) + (f"; and {len(shown) - 6} more" if len(shown) > 6 else ""))
    if refused:
        shown = [f"'{a}' and '{b}' ({d:.3g} m from each other's reflection, turned {turn:.3g} deg)"
                 for a, b, d, turn in refused]
        log.warning("%s: frames paired by name but not at each other's mirror image, so left without one: %s",
                    model.source, "; ".join(shown[:6]) + (f"; and {len(shown) - 6} more" if len(shown) > 6 else ""))
    frames, names = model.pinocchio.frames, model.pinocchio.names
    joint_pairs = tuple(sorted({tuple(sorted((names[a], names[b]))) for a, b, _ in blocks if a != b}))
    frame_names = tuple(sorted({tuple(sorted((frames[a].name, frames[b].name))) for a, b in frame_pairs if a != b}))
    return MirrorMap(source=model.source, plane=plane, joint_pairs=joint_pairs, frame_pairs=frame_names,
                     unmirrored_frames=tuple(unmirrored), q_index=tuple(q_map[0]), q_sign=tuple(q_map[1]),
                     v_index=tuple(v_map[0]), v_sign=tuple(v_map[1]), forward_index=_forward_index(model),
                     largest_error=largest, refused_frame_pairs=tuple(refused), asymmetric_bodies=apart)


def mirror_transition(model, forward: float = 0.0, pairs: dict[str, str] | None = None,
                      tolerance: float = TOLERANCE) -> casadi.Function:
    """The mirror map as a transition between phases (spacetime.problem.multiphase.Phase), (q-, v-) ->
    (q+, v+), moved back by `forward` (m) along x: see `MirrorMap.transition`."""
    return mirror_map(model, pairs=pairs, tolerance=tolerance).transition(forward)
