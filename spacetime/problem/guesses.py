"""Initial guesses on a problem's nodes: from a previous solution, a forward simulation, a results
folder, or any sampled motion (the linear leg-angle guess is `spacetime.problem.problem.linear_walker_guess`).

Each resamples a motion onto the instants of the problem's nodes (`node_fractions` of its
transcription: another node count, an uneven mesh or another transcription than the motion's
own), keeping its duration. Angles are interpolated by cubic Hermite polynomials through the
samples' velocities, and the velocities through their accelerations when the motion has them,
so a guess from a converged solution is within the interpolation's O(h^4) of it.
"""

from __future__ import annotations

import pathlib

import numpy as np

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


def _check_joints(problem, joint_names, source: str) -> None:
    if list(joint_names) != list(problem.model.joint_names):
        raise ProblemError(f"guess from {source}: its joints ({', '.join(joint_names)}) are not the problem's "
                           f"({', '.join(problem.model.joint_names)})")


def guess_from_solution(solution, problem) -> Guess:
    """A guess from a `Solution` (of this or another transcription or node count of the same model)."""
    source = f"the solution of '{solution.problem}'"
    _check_joints(problem, solution.joint_names, source)
    return guess_from_trajectory(problem, solution.t, solution.q, solution.v, solution.a, source=source)


def guess_from_simulation(simulation, problem, step: int = -1) -> Guess:
    """A guess from a forward simulation: one of its steps (default the last, the closest to a
    limit cycle), heel strike to heel strike. Takes a `Simulation` or a `Step`."""
    from spacetime.walking.simulate import Simulation

    if isinstance(simulation, Simulation):
        if not simulation.steps:
            raise ProblemError(f"guess from a simulation: it completed no step ({simulation.message})")
        try:
            simulation = simulation.steps[step]
        except (IndexError, TypeError):
            raise ProblemError(f"guess from a simulation: no step {step!r}; it took {len(simulation.steps)} "
                               "(0 is the first, -1 the last)") from None
    if not all(hasattr(simulation, name) for name in ("t", "q", "v")):
        raise ProblemError(f"guess from a simulation: expected a spacetime Simulation or Step, got "
                           f"{type(simulation).__name__}")
    return guess_from_trajectory(problem, simulation.t, simulation.q, simulation.v, source="a simulated step")


def guess_from_results(results, problem) -> Guess:
    """A guess from a results folder (its path, or `load_results`' Results): its trajectory."""
    from spacetime.io.results import Results, load_results

    if not isinstance(results, Results):
        results = load_results(pathlib.Path(results))
    source = f"results folder {results.folder}"
    if results.t.size < 2:
        raise ProblemError(f"guess from {source}: its trajectory has {results.t.size} rows, fewer than 2")
    _check_joints(problem, results.metadata["joint_names"], source)
    return guess_from_trajectory(problem, results.t, results.q, results.v, results.a, source=source)
