"""The NLP layer: decision variables with bounds and guesses, constraint blocks labelled by module and
node, compiled code generation, checkpoints of iterates (`spacetime.solvers.load_checkpoint`).
"""

from spacetime._lazy import lazy_exports

_PUBLIC = {
    "spacetime.nlp.nlp": ("NLP",),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
