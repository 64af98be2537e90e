"""Solvers: IPOPT (one start or a certified multistart), CasADi's SQP, the Witkin-Kass iteration,
continuation in objective weights, mesh refinement; the Solution they return.
"""

from spacetime._lazy import lazy_exports

_PUBLIC = {
    "spacetime.solvers.solver": ("Solution", "solve", "solve_multistart"),
    "spacetime.problem.multiphase": ("MultiphaseSolution", "solve_multiphase"),
    "spacetime.solvers.continuation": ("solve_continuation", "with_weights"),
    "spacetime.solvers.mesh_refinement": (
        "MeshRefinement", "MultiphaseMeshRefinement", "refine_mesh", "refine_multiphase_mesh",
    ),
    "spacetime.nlp.checkpoint": ("Checkpoint", "load_checkpoint"),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
