"""Walking, one application on the generic core: the walker system (a biped on a slope with its
heel strike; a `spacetime.problem.system.System`), its constraint modules (`HeelStrike`,
`SwingFootClearance`), its guesses, hybrid forward simulation, limit
cycles and Floquet multipliers, and its parts of results folders
(`results`: the walking fields of result.json, simulations) and of views (`animation`: steps
down the slope), which io and views reach through the walker's hooks, never by importing walking.
The bifurcation diagram over slopes is a study: `spacetime.studies.bifurcation_diagram`.
"""

from spacetime._lazy import lazy_exports

# The walker's constraint modules register their names (heel_strike, swing_foot_clearance) for
# problem files whenever walking is used; they are small and import only casadi.
from spacetime.walking import heel_strike as _heel_strike, swing_foot_clearance as _swing_foot_clearance  # noqa: F401

_PUBLIC = {
    "spacetime.walking.walker": ("Walker", "slope_gravity"),
    "spacetime.walking.heel_strike": ("HeelStrike", "swing_foot_height_rate"),
    "spacetime.walking.swing_foot_clearance": ("SwingFootClearance",),
    "spacetime.walking.guesses": ("guess_from_simulation", "linear_walker_guess"),
    "spacetime.walking.results": ("limit_cycle_summary", "simulation_results"),
    "spacetime.walking.simulate": ("Simulation", "Step", "heel_strike_report", "seed_forward_run"),
    "spacetime.walking.limit_cycle": (
        "LimitCycle", "StrideCycle", "StrideStability", "find_limit_cycle", "find_stride_cycle",
        "floquet_multipliers", "poincare_map", "stride_stability",
    ),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
