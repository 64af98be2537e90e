"""A guess from keyframes: postures at given fractions of the duration, interpolated piecewise
linearly (a hand-made gait: stance, mid-swing, landing), for any model.

`linear_configuration_guess` goes straight from one posture to another; a step needs more (the
swing knee bends and straightens again, the stance foot stays put while the body passes over
it). Each entry of q is interpolated on its own; a free-flyer's quaternion is then normalised.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from spacetime.errors import ProblemError
from spacetime.limits import MAX_ANGLE, MAX_DISTANCE, MAX_DURATION, check_bound
from spacetime.transcriptions.base import Guess, node_fractions


def keyframe_guess(problem, fractions: Sequence[float], postures: Sequence[Sequence[float]], duration: float) -> Guess:
    """q through `postures` (one per entry of `fractions`, increasing from 0 to 1, each nq
    values: rad, m, quaternion entries) over `duration` (s), linearly between them."""
    model = problem.model
    s = np.asarray(fractions, dtype=float).ravel()
    if s.size < 2 or not np.all(np.isfinite(s)) or s[0] != 0.0 or s[-1] != 1.0 or np.any(np.diff(s) <= 0):
        raise ProblemError(f"keyframe guess: fractions must increase from 0 to 1, at least two, got {list(fractions)!r}")
    try:
        q_keys = np.asarray(postures, dtype=float)
    except (TypeError, ValueError):
        raise ProblemError("keyframe guess: postures must be arrays of numbers, one per keyframe") from None
    if q_keys.shape != (s.size, model.nq):
        raise ProblemError(f"keyframe guess: {s.size} fractions need {s.size} postures of {model.nq} values each, "
                           f"got shape {q_keys.shape}")
    if not (math.isfinite(duration) and duration > 0):
        raise ProblemError(f"keyframe guess: duration must be positive (s), got {duration}")
    check_bound("keyframe guess", "duration", duration, MAX_DURATION, "s")
    quaternions = [joint.idx_q + 3 for joint in model.pinocchio.joints[1:] if joint.shortname() == "JointModelFreeFlyer"]
    angles = [joint.idx_q for joint in model.pinocchio.joints[1:] if joint.shortname().startswith("JointModelR")
              and joint.nq == 1]
    check_bound("keyframe guess", "angle", q_keys[:, angles], MAX_ANGLE, "rad")
    others = [i for i in range(model.nq) if i not in angles]
    check_bound("keyframe guess", "position", q_keys[:, others], MAX_DISTANCE, "m")
    at = node_fractions(problem.transcription)
    q = np.vstack([np.interp(at, s, q_keys[:, i]) for i in range(model.nq)])
    for i in quaternions:
        norm = np.linalg.norm(q[i:i + 4], axis=0)
        if np.any(norm < 1e-9):
            raise ProblemError("keyframe guess: a free-flyer's quaternion interpolates through zero; give keyframes "
                               "closer together")
        q[i:i + 4] /= norm
    return Guess(q=q, dt=duration / (at.size - 1))
