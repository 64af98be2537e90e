"""Studies over many solves: the local or Dask engine, parameter sweeps with continuation, searches
of distinct local optima, the passive walker's bifurcation diagram over slopes (its attractors,
period-one branch and period doubling).
"""

from spacetime._lazy import lazy_exports

_PUBLIC = {
    "spacetime.studies.engine": ("Engine",),
    "spacetime.studies.sweep": ("SweepResult", "load_sweep"),
    "spacetime.studies.bifurcation": ("attractor", "bifurcation_diagram", "period_doubling_slope", "period_one_branch"),
    "spacetime.studies.search": ("GroupingTolerances", "SearchResult", "load_optima", "search_optima"),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
