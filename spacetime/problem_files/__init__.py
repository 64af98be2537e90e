"""TOML problem files: the format declared once (`schema`, strict pydantic models; `json_schema` for
editors), found by name or path (`paths`), read into a Problem or a MultiphaseProblem (`reader`,
`multiphase`) with its guess (`guesses`), loaded with overrides (`loader`). Above walking in the
layers, since a problem file may name a walker.
"""

from spacetime._lazy import lazy_exports

_PUBLIC = {
    "spacetime.problem_files.loader": ("LoadedProblem", "available_problems", "load_problem", "problem_parameters"),
    "spacetime.problem_files.multiphase": ("LoadedMultiphase",),
    "spacetime.problem_files.json_schema": ("problem_file_schema",),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
