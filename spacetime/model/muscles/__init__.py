"""Muscles of OpenSim models: paths through path points, the DeGroote-Fregly 2016 muscle, and a model's
`MuscleSet` of casadi Functions (lengths, velocities, moment arms, forces, activation dynamics)."""

from spacetime._lazy import lazy_exports

_PUBLIC = {
    "spacetime.model.muscles.muscle_set": ("MuscleSet", "QUANTITIES", "COMPLIANT_QUANTITIES"),
    "spacetime.model.muscles.degroote": ("DeGrooteFregly2016Muscle",),
    "spacetime.model.muscles.definition": ("MuscleDefinition",),
    "spacetime.model.muscles.paths": ("PathPoint", "ConditionalPathPoint", "MovingPathPoint", "MusclePath"),
    "spacetime.model.muscles.functions": ("Constant", "LinearFunction", "MultiplierFunction", "SimmSpline",
                                          "PiecewiseLinearFunction"),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
