"""Transcriptions: how a phase's motion becomes decision variables and node-wise quantities
(`Nodes`), and the discretisation error of a solved motion.
"""

from spacetime._lazy import lazy_exports

_PUBLIC = {
    "spacetime.transcriptions.transcription": (
        "FiniteDifferences", "Guess", "HermiteSimpson", "MultipleShooting", "Nodes", "Trapezoidal",
        "node_fractions",
    ),
    "spacetime.transcriptions.bspline": ("BSpline",),
    "spacetime.transcriptions.discretisation": ("DiscretisationError", "discretisation_error", "reintegrate"),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
