"""Continuation: a sequence of solves whose objective weights change from stage to stage.

Each stage starts from the previous stage's solution (every decision, velocities included). The
weights change the objective's values, never the NLP's structure (a weight of zero keeps its
term, worth nothing), so every stage's decision vector fits the next. A typical use: first track
measured data or a known gait, where the solver converges easily, then hand the motion over to
effort or work, which alone would lead the solver from a poor guess into a local minimum.
"""

from __future__ import annotations

import dataclasses

from spacetime.errors import ProblemError
from spacetime.problem.problem import Problem
from spacetime.solvers.multistart import certifies, solve_multistart
from spacetime.solvers.single_phase import solve
from spacetime.solvers.solution import Solution
from spacetime.transcriptions.base import Guess


def with_weights(problem: Problem, weights: dict[str, float]) -> Problem:
    """The problem with the objectives named in `weights` (their registered names, for example
    "torque_squared") given those weights; the others keep theirs."""
    names = [objective.name for objective in problem.objectives]
    unknown = sorted(set(weights) - set(names))
    if unknown:
        raise ProblemError(f"{problem.name}: continuation weights for objectives {unknown} the problem does not "
                           f"have; its objectives: {', '.join(names)}")
    objectives = [dataclasses.replace(o, weight=weights[o.name]) if o.name in weights else o
                  for o in problem.objectives]  # replace reruns the modules' checks (negative weights)
    return dataclasses.replace(problem, objectives=objectives)


def solve_continuation(problem: Problem, guess: Guess, weights_schedule: list[dict[str, float]],
                       certify: bool = True, **solve_options) -> list[Solution]:
    """Solve `problem` once per stage of `weights_schedule` (a list of {objective name: weight}),
    each stage warm-started from the previous one's solution; returns every stage's Solution,
    the last being the answer. `solve_options` go to `spacetime.solvers.solve` (ipopt, progress, ...).

    With `certify`, when the last stage's objective declares a lower bound (`Problem.lower_bound`)
    and its solution converged above it (a local minimum, where a sum of squares can reach 0),
    that stage is solved again by the certified multistart (`spacetime.solvers.solve_multistart`,
    from `guess`), whose Solution replaces it if it converged lower; its `multistart` record
    says why (`fallback`)."""
    if not weights_schedule:
        raise ProblemError(f"{problem.name}: the continuation schedule has no stage")
    problems = [with_weights(problem, weights) for weights in weights_schedule]  # all checked before solving
    solutions: list[Solution] = []
    for stage in problems:
        x0 = solutions[-1].x if solutions else None
        solutions.append(solve(stage, guess, x0=x0, **solve_options))
    last, bound = solutions[-1], problems[-1].lower_bound()
    if certify and bound is not None and last.success and not certifies(last, bound):
        shared = {key: value for key, value in solve_options.items()
                  if key in ("ipopt", "progress", "compiled", "solver", "options")}
        again = solve_multistart(problems[-1], guess, **shared)
        if again.success and again.objective < last.objective:
            reason = (f"the continuation's last stage ended at objective {last.objective:.3g}, above the "
                      f"objective's lower bound {bound:g}: not certified; solved by the certified multistart")
            solutions[-1] = dataclasses.replace(again, multistart={**again.multistart, "fallback": reason})
    return solutions
