"""Files: results folders (JSON + NPZ + CSV, versioned, written atomically: `results` the format,
`metadata` what a solve puts in it, `models` the model rebuilt from it, `folders` where it may go,
`schema` its value types, `summaries` words about it), OpenSim `.mot` and states `.sto` exports; OpenSim tables and external
loads are read here too (`spacetime.tables`, `spacetime.external_loads`, foundation modules).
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
    "spacetime.tables": ("CoordinateData", "Table", "lowpass_filter", "model_columns", "read_table", "write_table"),
    "spacetime.external_loads": ("ExternalLoad", "loads_by_body", "read_external_loads"),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
