"""Files: results folders (JSON + NPZ + CSV, versioned, written atomically: `results` the format,
`metadata` what a solve puts in it, `models` the model rebuilt from it, `folders` where it may go,
`schema` its value types, `summaries` words about it), OpenSim `.mot` and states `.sto` exports.
Problem files, which may name walkers, are read one layer up (`spacetime.problem_files`).
"""

from spacetime._lazy import lazy_exports

_PUBLIC = {
    "spacetime.io.results": ("Results", "Trajectory", "load_results", "write_results"),
    "spacetime.io.metadata": ("multiphase_results", "solution_results"),
    "spacetime.io.models": ("phase_models", "results_model"),
    "spacetime.io.guesses": ("guess_from_results",),
    "spacetime.io.export": ("opensim_motion", "opensim_states", "write_opensim_motion", "write_opensim_states"),
    "spacetime.motion_files": ("read_opensim_motion",),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
