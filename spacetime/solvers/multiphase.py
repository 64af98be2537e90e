"""`solve_multiphase`: a MultiphaseProblem from one guess per phase, by the path `solve` takes.

The whole motion is one NLP (`MultiphaseProblem.build`); `spacetime.solvers.dispatch` solves it as
it solves a single phase (the same solvers, options, warm starts and checkpoints), and each
phase's Solution is read off its own slice of the decision vector.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable

import numpy as np

from spacetime.nlp.checkpoint import Checkpoint, CheckpointWriter
from spacetime.problem.multiphase import MultiphaseProblem
from spacetime.solvers.dispatch import check_solver, solve_nlp, start_point
from spacetime.solvers.ipopt import COMPILE_FROM_DOF
from spacetime.solvers.solution import MultiphaseSolution, objective_and_violations, solution_at, with_discretisation_error
from spacetime.transcriptions import Guess


def solve_multiphase(problem: MultiphaseProblem, guesses: list[Guess], ipopt: dict | None = None,
                     progress: bool = True, violation_tolerance: float = 1e-6, x0: np.ndarray | None = None,
                     check_discretisation: bool = True, compiled: bool | None = None,
                     symbols: type | None = None, *, solver: str = "ipopt", options: dict | None = None,
                     checkpoint: str | os.PathLike | CheckpointWriter | None = None,
                     resume_from: str | os.PathLike | Checkpoint | None = None,
                     on_iteration: Callable[[dict], None] | None = None) -> MultiphaseSolution:
    """Solve a multiphase problem from one guess per phase, as `spacetime.solvers.solve` solves a
    single phase: the same `solver`s and options, warm start `x0` (a previous
    MultiphaseSolution's x), `checkpoint` and `resume_from`, `on_iteration`, and each phase's
    discretisation error. `symbols`: casadi.SX or MX (default `problem.symbols()`)."""
    check_solver(solver)
    started = time.perf_counter()
    nlp, parts, all_nodes = problem.build(guesses, symbols)
    x, writer, warm = start_point(problem.name, nlp, x0, solver, checkpoint, resume_from)
    largest = max(p.problem.model.nv for p in problem.phases)
    run = solve_nlp(problem.name, nlp, x, solver=solver, ipopt=ipopt, options=options, progress=progress,
                    compiled=compiled, worth_compiling=largest >= COMPILE_FROM_DOF, writer=writer, warm=warm,
                    on_iteration=on_iteration, started=started)
    # The whole motion's objective and violations (f and g recomputed at x, as `solve` does), then
    # each phase's own, from its slice of x: a phase's variables are contiguous (`NLP.include`).
    whole = objective_and_violations(nlp, run.x, violation_tolerance)
    phases, offset = [], 0
    for phase, part, nodes in zip(problem.phases, parts, all_nodes):
        size = part.x.numel()
        solution = dataclasses.replace(
            solution_at(phase.problem, part, nodes, run, violation_tolerance, x=run.x[offset:offset + size]),
            problem=phase.name)
        phases.append(with_discretisation_error(phase.problem, solution) if check_discretisation else solution)
        offset += size
    return MultiphaseSolution(
        problem=problem.name, status=run.status, success=run.success, iterations=run.iterations,
        solve_time_s=run.solve_time_s, build_time_s=run.build_time_s, **whole, phases=tuple(phases),
        phase_names=tuple(p.name for p in problem.phases), periodic=problem.periodic, x=run.x,
        transitions=tuple(p.transition if isinstance(p.transition, str) else "function" for p in problem.phases))
