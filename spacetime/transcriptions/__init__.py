"""Transcriptions: how a phase's motion becomes decision variables and node-wise quantities
(`Nodes`), and the discretisation error of a solved motion.

Each scheme is a small subclass of `Transcription` (base.py), one file each; the implicit
collocation schemes are `defects` over `ImplicitCollocation`. `register_transcription` makes a
scheme of your own available by name in problem files.
"""

from spacetime._lazy import lazy_exports

_PUBLIC = {
    "spacetime.transcriptions.base": ("Guess", "ImplicitCollocation", "Nodes", "Transcription", "node_fractions"),
    "spacetime.transcriptions.finite_differences": ("FiniteDifferences", "difference_matrices"),
    "spacetime.transcriptions.trapezoidal": ("Trapezoidal",),
    "spacetime.transcriptions.hermite_simpson": ("HermiteSimpson", "simpson_weights"),
    "spacetime.transcriptions.multiple_shooting": ("MultipleShooting",),
    "spacetime.transcriptions.bspline": ("BSpline", "bspline_basis"),
    "spacetime.transcriptions.registry": ("TRANSCRIPTIONS", "register_transcription", "resolve_transcription"),
    "spacetime.transcriptions.discretisation": ("DiscretisationError", "discretisation_error", "reintegrate"),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
