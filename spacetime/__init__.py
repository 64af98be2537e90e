"""spacetime: spacetime constraints for biomechanics, motion and joint torques found together.

The data path is the layout: `model` (URDF -> Pinocchio -> symbolic functions) -> `problem`
(constraints, objectives, contacts, phases) -> `transcriptions` -> `nlp` -> `solvers` (Solution)
-> `io` (results, exports) -> `views`; `walking` is an application on that core, `problem_files`
read problems (walkers too) from TOML, `studies` run many solves, `cli` is the command line. The
top level holds the names most scripts need; the rest is in the namespaces (`spacetime.walking.find_limit_cycle`, `spacetime.constraints.JointRange`, ...).

`import spacetime` loads only this file and the exceptions: every other name is imported from its
module when first used (PEP 562), so that the command line and a script that needs one function
do not pay for the whole stack (Pinocchio, CasADi, SciPy, yourdfpy/trimesh, matplotlib, meshcat,
Dask).
"""

from spacetime import _interrupts

_interrupts.importing()  # the `spacetime` command: Ctrl-C while importing exits 130 in one line

import importlib
import sys
import types

from spacetime import _deprecated
from spacetime.errors import CompileError, ModelError, ProblemError, ResultsError, SolverError, SpacetimeError

# module -> the public names of the top level that it defines (besides the exceptions above)
_PUBLIC = {
    "spacetime.model.model": ("Model",),
    "spacetime.problem.problem": ("Problem",),
    "spacetime.problem.modules": ("Constraint", "Module", "Objective", "register"),
    "spacetime.problem.contacts": ("Contact",),
    "spacetime.problem.multiphase": ("MultiphaseProblem", "Phase"),
    "spacetime.transcriptions.base": ("Guess",),
    "spacetime.transcriptions.registry": ("register_transcription",),
    "spacetime.solvers.solution": ("MultiphaseSolution", "Solution"),
    "spacetime.solvers.single_phase": ("solve",),
    "spacetime.solvers.multiphase": ("solve_multiphase",),
    "spacetime.solvers.multistart": ("solve_multistart",),
    "spacetime.problem_files.loader": ("load_problem",),
    "spacetime.io.results": ("load_results", "write_results"),
    "spacetime.views.report": ("write_report",),
}
# attribute -> the module or package it names: the vocabulary of the layout
NAMESPACES = {
    "model": "spacetime.model", "problem": "spacetime.problem", "constraints": "spacetime.problem.constraints",
    "objectives": "spacetime.problem.objectives", "forces": "spacetime.problem.forces", "transcriptions": "spacetime.transcriptions",
    "nlp": "spacetime.nlp", "solvers": "spacetime.solvers", "io": "spacetime.io", "views": "spacetime.views",
    "walking": "spacetime.walking", "problem_files": "spacetime.problem_files", "studies": "spacetime.studies",
    "cli": "spacetime.cli",
}
_MODULE_OF = {name: module for module, names in _PUBLIC.items() for name in names}
ERRORS = ("CompileError", "ModelError", "ProblemError", "ResultsError", "SolverError", "SpacetimeError")

__all__ = [*ERRORS, *_MODULE_OF, *NAMESPACES]

_deprecated.install()


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is not None:
        value = getattr(importlib.import_module(module), name)
    elif name in NAMESPACES:
        value = importlib.import_module(NAMESPACES[name])
    else:
        value = _deprecated.moved_name(name)  # warns
        if value is None:
            if f"{__name__}.{name}" in _deprecated.MOVED_MODULES:
                return importlib.import_module(f"{__name__}.{name}")  # warns; the import binds it
            raise _deprecated.removed_name(name) or AttributeError(f"module {__name__!r} has no attribute {name!r}")
        return value  # not cached, so that each use of an old name warns
    globals()[name] = value  # later look-ups are plain attribute reads
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


class _Package(types.ModuleType):
    """Keeps a public name bound to its object when a module of the same name is imported: importing
    0.1's module path `spacetime.solve` (kept for one release) binds the package's attribute `solve`
    to that module, which would hide the function from `spacetime.solve(...)`."""

    def __setattr__(self, name: str, value) -> None:
        if isinstance(value, types.ModuleType) and name in _MODULE_OF:
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
# The command line ends the import phase of `_interrupts` when `cli.main` starts: with the names
# imported on first use, the heavy imports come after this file, while `spacetime.cli` is imported.
