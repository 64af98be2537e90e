"""Files: results folders (JSON + NPZ + CSV, versioned, written atomically), OpenSim `.mot` exports,
TOML problem files.
"""

from spacetime._lazy import lazy_exports

_PUBLIC = {
    "spacetime.io.results": (
        "Results", "Trajectory", "load_results", "multiphase_results", "results_model", "simulation_results",
        "solution_results", "write_results",
    ),
    "spacetime.io.guesses": ("guess_from_results",),
    "spacetime.io.export": ("opensim_motion", "read_opensim_motion", "write_opensim_motion"),
    "spacetime.io.problem_file": ("LoadedProblem", "available_problems", "load_problem", "problem_parameters"),
    "spacetime.io.multiphase_file": ("LoadedMultiphase",),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
