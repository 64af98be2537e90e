"""Initial guesses on a problem's nodes: from a previous solution or any sampled motion (a walker's
guesses, from a forward simulation or the linear leg-angles, are in `spacetime.walking.guesses`;
from a results folder, `spacetime.io.guesses`).

Each resamples a motion onto the instants of the problem's nodes (`node_fractions` of its
transcription: another node count, an uneven mesh or another transcription than the motion's
own), keeping its duration. Angles are interpolated by cubic Hermite polynomials through the
samples' velocities, and the velocities through their accelerations when the motion has them,
so a guess from a converged solution is within the interpolation's O(h^4) of it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from spacetime import _deprecated
from spacetime.errors import ProblemError
from spacetime.transcriptions.base import Guess, node_fractions


def guess_from_trajectory(problem, t, q, v=None, a=None, *, source: str = "trajectory") -> Guess:
    """A guess from a sampled motion: t (m,) s increasing, q (m, nq) rad, optional v (m, nv) rad/s
    and a (m, nv) rad/s^2; `source` names it in error messages."""
    from scipy.interpolate import CubicHermiteSpline, CubicSpline  # imported where used, for a fast start

    model = problem.model
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ProblemError(f"guess from {source}: needs at least 2 instants, got t of shape {t.shape}")
    arrays = {"q": (q, model.nq), "v": (v, model.nv), "a": (a, model.nv)}
    checked = {}
    for name, (values, size) in arrays.items():
        if values is None:
            checked[name] = None
            continue
        values = np.asarray(values, dtype=float)
        if values.shape != (t.size, size):
            raise ProblemError(f"guess from {source}: {name} has shape {values.shape}, expected ({t.size}, "
                               f"{size}) for {t.size} instants of the problem's model ({', '.join(model.joint_names)})")
        if not np.all(np.isfinite(values)):
            raise ProblemError(f"guess from {source}: {name} has non-finite values")
        checked[name] = values
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
        raise ProblemError(f"guess from {source}: its instants t must increase strictly")
    q, v, a = checked["q"], checked["v"], checked["a"]
    duration = float(t[-1] - t[0])
    fractions = node_fractions(problem.transcription)
    at = t[0] + duration * fractions
    if v is None:
        positions = CubicSpline(t, q, axis=0)
        v = positions.derivative()(t)
    else:
        positions = CubicHermiteSpline(t, q, v, axis=0)
    velocities = CubicSpline(t, v, axis=0) if a is None else CubicHermiteSpline(t, v, a, axis=0)
    return Guess(q=positions(at).T, dt=duration / (fractions.size - 1), v=velocities(at).T)


def check_joints(problem, joint_names, source: str) -> None:
    """ProblemError unless a motion's joints (`joint_names`) are the problem's model's, in order."""
    if list(joint_names) != list(problem.model.joint_names):
        raise ProblemError(f"guess from {source}: its joints ({', '.join(joint_names)}) are not the problem's "
                           f"({', '.join(problem.model.joint_names)})")


def guess_from_solution(solution, problem) -> Guess:
    """A guess from a `Solution` (of this or another transcription or node count of the same model).
    Force elements' states and controls that the solution has under the same names as the
    problem's elements are resampled too (linearly: they need not be smooth); the others start
    from the elements' own guesses."""
    source = f"the solution of '{solution.problem}'"
    check_joints(problem, solution.joint_names, source)
    guess = guess_from_trajectory(problem, solution.t, solution.q, solution.v, solution.a, source=source)
    if not getattr(problem, "forces", None) or getattr(solution, "element_tau", None) is None:
        return guess
    forces = problem.force_dynamics()
    t = np.asarray(solution.t, dtype=float)
    at = t[0] + (t[-1] - t[0]) * node_fractions(problem.transcription)
    found = {}
    for key, names, solved, constant in (("x", forces.states, solution.states, forces.state_guess),
                                         ("u", forces.controls, solution.controls, forces.control_guess)):
        found[key] = np.array([np.interp(at, t, solved[name]) if name in solved else np.full(at.size, constant[i])
                               for i, name in enumerate(names)]).reshape(len(names), at.size)
    return dataclasses.replace(guess, **found)


def __getattr__(name: str):
    """0.1's guesses of this module that moved out of the core, with a DeprecationWarning."""
    moved = _deprecated.moved_out(__name__, name)
    if moved is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return moved
