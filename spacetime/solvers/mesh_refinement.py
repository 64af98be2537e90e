"""Mesh refinement: re-solve with nodes added where the discretisation error is large.

After each solve every interval is re-integrated (`spacetime.transcriptions.discretisation`); an interval whose
error in q exceeds the tolerance is split evenly into m pieces, m = ceil((error / tolerance)^(1 /
order)) (at most `max_split`): a transcription of `order` has a local error of O(h^order) or
smaller, so m pieces bring it about m^order times down. The refined problem is solved from the
previous solution resampled onto the new mesh (a warm start: a few iterations). Transcriptions
with a `mesh` (trapezoidal, hermite-simpson, multiple-shooting) are refined where needed; the
others (finite-differences) by doubling their intervals evenly.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from spacetime.errors import ProblemError
from spacetime.problem.guesses import guess_from_solution
from spacetime.solvers.multiphase import solve_multiphase
from spacetime.solvers.single_phase import solve
from spacetime.solvers.solution import Solution, with_discretisation_error


@dataclass(frozen=True, eq=False)
class MeshRefinement:
    """What refinement reached: the last solution and problem, and one record per solve."""

    solution: Solution
    problem: object  # the refined Problem
    converged: bool  # the largest interval error is within the tolerance
    tolerance: float  # rad
    rounds: tuple[dict, ...]  # per solve: nodes, max_q_rad, max_v_rad_s, intervals_split, status


def refined_mesh(knots: np.ndarray, errors: np.ndarray, tolerance: float, order: int, max_split: int) -> np.ndarray:
    """The knots with each interval whose error exceeds `tolerance` split evenly (see the module)."""
    pieces = [knots[:1]]
    for (start, end), error in zip(zip(knots[:-1], knots[1:]), errors):
        m = 1 if error <= tolerance else min(max_split, max(2, math.ceil((error / tolerance) ** (1 / order))))
        pieces.append(np.linspace(start, end, m + 1)[1:])
    fractions = np.concatenate(pieces)
    fractions[-1] = 1.0
    return fractions


def refined_transcription(transcription, errors: np.ndarray, tolerance: float, max_split: int):
    """`transcription` with a finer mesh: its intervals whose discretisation error (`errors`, one
    per interval, rad) exceeds `tolerance` split by `refined_mesh` when it has a `mesh`, else its
    intervals doubled evenly."""
    order = transcription.order
    if any(field.name == "mesh" for field in dataclasses.fields(transcription)):
        knots = np.linspace(0.0, 1.0, transcription.nodes) if transcription.mesh is None \
            else np.asarray(transcription.mesh)
        if len(errors) != knots.size - 1:
            raise ProblemError(f"mesh refinement: {len(errors)} interval errors for {knots.size - 1} intervals "
                               f"of {transcription.name}")
        fractions = refined_mesh(knots, errors, tolerance, order, max_split)
        return dataclasses.replace(transcription, nodes=int(fractions.size), mesh=tuple(fractions.tolist()))
    return dataclasses.replace(transcription, nodes=2 * transcription.nodes - 1)


def refine_mesh(problem, solution: Solution, tolerance: float = 1e-6, *, max_rounds: int = 6,
                max_nodes: int = 2000, max_split: int = 4, ipopt: dict | None = None,
                progress: bool = False) -> MeshRefinement:
    """Refine `problem`'s mesh from its `solution` until every interval's discretisation error in q
    is at most `tolerance` (rad), or `max_rounds` re-solves, or `max_nodes` nodes, or a failed solve."""
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
        raise ProblemError(f"mesh refinement: tolerance must be a positive number (rad), got {tolerance!r}")
    if not (isinstance(max_split, int) and max_split >= 2):
        raise ProblemError(f"mesh refinement: max_split must be an integer >= 2, got {max_split!r}")
    rounds = []
    for round_ in range(max_rounds + 1):
        if solution.discretisation_error is None:
            solution = with_discretisation_error(problem, solution)
        error = solution.discretisation_error
        if error is None:
            raise ProblemError(f"{problem.name}: mesh refinement needs the discretisation error, which could "
                               "not be computed (see the warning)")
        converged = bool(error.max_q <= tolerance)
        rounds.append({"nodes": problem.transcription.nodes, "instants": len(solution.t), "max_q_rad": error.max_q,
                       "max_v_rad_s": error.max_v, "status": solution.status,
                       "intervals_over_tolerance": int(np.sum(~(error.q <= tolerance)))})
        if progress:
            print(f"mesh {round_}: {problem.transcription.nodes} nodes, largest error {error.max_q:.3g} rad "
                  f"(tolerance {tolerance:.3g}), {solution.status}", flush=True)
        if converged or not solution.success or round_ == max_rounds:
            break
        transcription = refined_transcription(problem.transcription, error.q, tolerance, max_split)
        if transcription.nodes > max_nodes:
            break
        problem = dataclasses.replace(problem, transcription=transcription)
        solution = solve(problem, guess_from_solution(solution, problem), ipopt, progress=False)
    return MeshRefinement(solution=solution, problem=problem, converged=converged, tolerance=float(tolerance),
                          rounds=tuple(rounds))


@dataclass(frozen=True, eq=False)
class MultiphaseMeshRefinement:
    """What refinement of a multiphase motion reached: the last solution and problem, and per solve
    the mesh points and largest interval error of each phase that has one (phases with contacts
    have none: `spacetime.transcriptions.discretisation` does not yet include contact forces)."""

    solution: object  # MultiphaseSolution
    problem: object  # the refined MultiphaseProblem
    converged: bool
    tolerance: float  # rad
    rounds: tuple[dict, ...]  # per solve: {phase: {"nodes", "max_q_rad", "max_v_rad_s"}}, "status", "iterations"


def refine_multiphase_mesh(problem, solution, tolerance: float = 1e-4, *, max_rounds: int = 4,
                           max_split: int = 4, ipopt: dict | None = None,
                           symbols: type | None = None) -> MultiphaseMeshRefinement:
    """Refine the mesh of every phase of a multiphase motion whose discretisation error in q exceeds
    `tolerance` (rad), re-solving the whole motion warm-started from the last solution, until none
    does, or `max_rounds` re-solves, or a failed solve (as `refine_mesh` does for one phase).
    `symbols`: as in `solve_multiphase`."""
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
        raise ProblemError(f"mesh refinement: tolerance must be a positive number (rad), got {tolerance!r}")
    rounds = []
    for round_ in range(max_rounds + 1):
        errors = {name: phase.discretisation_error for name, phase in zip(solution.phase_names, solution.phases)
                  if phase.discretisation_error is not None}
        if not errors:
            raise ProblemError(f"{problem.name}: mesh refinement needs the discretisation error of at least one "
                               "phase (solve with check_discretisation=True; phases with contacts have none)")
        record = {name: {"nodes": problem.phase(name).problem.transcription.nodes, "max_q_rad": error.max_q,
                         "max_v_rad_s": error.max_v} for name, error in errors.items()}
        rounds.append({"phases": record, "status": solution.status, "iterations": solution.iterations,
                       "objective": solution.objective})
        converged = all(error.max_q <= tolerance for error in errors.values())
        if converged or not solution.success or round_ == max_rounds:
            break
        phases = []
        for phase in problem.phases:
            error = errors.get(phase.name)
            if error is not None and error.max_q > tolerance:
                transcription = refined_transcription(phase.problem.transcription, error.q, tolerance, max_split)
                phase = dataclasses.replace(phase, problem=dataclasses.replace(phase.problem,
                                                                               transcription=transcription))
            phases.append(phase)
        problem = dataclasses.replace(problem, phases=phases)
        guesses = [guess_from_solution(s, p.problem) for s, p in zip(solution.phases, problem.phases)]
        solution = solve_multiphase(problem, guesses, ipopt, progress=False, symbols=symbols)
    return MultiphaseMeshRefinement(solution=solution, problem=problem, converged=converged,
                                    tolerance=float(tolerance), rounds=tuple(rounds))
