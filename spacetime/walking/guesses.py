"""A walker's initial guesses: leg angles varying linearly over the step, and a step of a forward
simulation (heel strike to heel strike), resampled on the problem's nodes."""

from __future__ import annotations

import numpy as np

from spacetime.errors import ProblemError
from spacetime.limits import MAX_ANGLE, MAX_DURATION, MAX_RATE, check_bound
from spacetime.problem.guesses import guess_from_trajectory
from spacetime.transcriptions.base import Guess, node_fractions
from spacetime.walking.simulate import Simulation


def linear_walker_guess(problem, amplitude: float, rate: float) -> Guess:
    """The seed's guess: leg angles varying linearly between the extremes over the step.

    The stance leg goes from -amplitude to +amplitude and the swing leg the other way, so both
    turn at `rate` (rad/s) and the step lasts 2 amplitude / rate. The angles are given at the
    instants of the transcription's nodes (`node_fractions`), whatever their spacing.
    """
    if not (amplitude > 0 and rate > 0):
        raise ProblemError(f"guess amplitude and rate must be positive, got {amplitude} rad and {rate} rad/s")
    check_bound("linear guess", "amplitude", amplitude, MAX_ANGLE, "rad")
    check_bound("linear guess", "rate", rate, MAX_RATE, "rad/s")
    check_bound("linear guess", "duration 2 amplitude / rate", 2 * amplitude / rate, MAX_DURATION, "s")
    walker = problem.require_walker("linear guess")
    if walker.nq != 2:
        raise ProblemError("the linear leg-angle guess is for two-angle walkers (stance, hip)")
    fractions = node_fractions(problem.transcription)
    n = fractions.size
    stance = amplitude * (2 * fractions - 1)
    swing = -stance
    q = np.vstack([stance, swing - stance])
    return Guess(q=q, dt=2 * amplitude / rate / (n - 1))


def guess_from_simulation(simulation, problem, step: int = -1) -> Guess:
    """A guess from a forward simulation: one of its steps (default the last, the closest to a
    limit cycle), heel strike to heel strike. Takes a `Simulation` or a `Step`."""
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
