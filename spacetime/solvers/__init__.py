"""Solvers: IPOPT (one start or a certified multistart), CasADi's SQP, the Witkin-Kass iteration,
continuation in objective weights, mesh refinement; the Solution they return.

One job per module: `solution` (Solution, MultiphaseSolution), `ipopt` (IPOPT's defaults, its
solvers built and cached, the compile policy), `sqp` (CasADi's sqpmethod), `witkin_kass`,
`dispatch` (one solve of an NLP by a named solver: the path every front end takes),
`single_phase` (`solve`), `multiphase` (`solve_multiphase`), `multistart` (starts, their order,
the certificate, parallel workers), `continuation`, `mesh_refinement`, `options` (checks of solver
options).
"""

from spacetime._lazy import lazy_exports

_PUBLIC = {
    "spacetime.solvers.solution": ("MultiphaseSolution", "Solution"),
    "spacetime.solvers.single_phase": ("solve",),
    "spacetime.solvers.multiphase": ("solve_multiphase",),
    "spacetime.solvers.multistart": ("solve_multistart",),
    "spacetime.solvers.continuation": ("solve_continuation", "with_weights"),
    "spacetime.solvers.mesh_refinement": (
        "MeshRefinement", "MultiphaseMeshRefinement", "refine_mesh", "refine_multiphase_mesh",
    ),
    "spacetime.nlp.checkpoint": ("Checkpoint", "load_checkpoint"),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
