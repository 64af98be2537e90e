"""The names of spacetime 0.1, before the package was laid out in subpackages, kept for one release.

`spacetime.<old name>` still gives the same object as its new place, with a DeprecationWarning
that names the new place; so does importing an old module path (`spacetime.results` is now
`spacetime.io.results`). Remove in 0.3.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

# namespace -> the names of 0.1's top level that now live there (and not at the top any more)
MOVED_NAMES = {
    "spacetime.constraints": ("BallisticCenterOfMass", "CenterOfMassPosition", "ConservedAngularMomentum",
        "Duration", "FixedState", "FrameAboveGround", "FrameOrientation", "FramePosition",
        "JointRange", "JointVelocityRange", "LengtheningVelocityLimit", "MirrorSymmetric", "Periodicity", "Rest",
        "SegmentAngleRange", "SegmentAngularVelocityRange", "TorqueRange", "UrdfJointLimits"),
    "spacetime.io": ("Results", "Trajectory", "guess_from_results",
        "multiphase_results", "opensim_motion", "read_opensim_motion", "results_model",
        "solution_results", "write_opensim_motion"),
    "spacetime.model": ("CompassWalkerParameters", "FiveLinkBipedParameters", "JumperParameters", "LifterParameters",
        "MirrorMap", "ROOTS", "compass_walker_urdf", "five_link_biped_urdf", "jumper_urdf", "lifter_urdf", "mirror_map",
        "mirror_transition", "mirrored_names", "write_compass_walker", "write_five_link_biped", "write_jumper",
        "write_lifter"),
    "spacetime.objectives": ("CenterOfMass", "FrameTracking", "JointAccelerationSquared", "MechanicalWork",
        "MinimumTime", "TorqueRate", "TorqueSquared", "Tracking", "piecewise_linear", "read_reference"),
    "spacetime.problem_files": ("LoadedMultiphase", "LoadedProblem", "available_problems", "problem_parameters"),
    "spacetime.problem": ("centroidal_angular_momentum", "contact_axes", "contact_impulse",
        "guess_from_solution", "guess_from_trajectory", "impact", "impact_transition",
        "linear_configuration_guess"),
    "spacetime.solvers": ("Checkpoint", "MeshRefinement", "MultiphaseMeshRefinement", "load_checkpoint",
        "refine_mesh", "refine_multiphase_mesh", "solve_continuation", "with_weights"),
    "spacetime.studies": ("Engine", "GroupingTolerances", "attractor", "bifurcation_diagram", "period_doubling_slope",
        "period_one_branch", "SearchResult", "SweepResult", "load_optima", "load_sweep",
        "search_optima"),
    "spacetime.transcriptions": ("BSpline", "DiscretisationError", "FiniteDifferences", "HermiteSimpson",
        "MultipleShooting", "Nodes", "Trapezoidal", "discretisation_error", "node_fractions", "reintegrate"),
    "spacetime.views": ("LiveView", "animation_html", "live_view", "report_html"),
    "spacetime.walking": ("HeelStrike", "LimitCycle", "Simulation", "Step", "StrideCycle", "StrideStability",
        "SwingFootClearance", "Walker",
        "find_limit_cycle", "find_stride_cycle", "floquet_multipliers",
        "guess_from_simulation",
        "heel_strike_report", "linear_walker_guess", "poincare_map",
        "seed_forward_run", "simulation_results", "slope_gravity", "stride_stability"),
}
NAME_HOME = {name: home for home, names in MOVED_NAMES.items() for name in names}

# 0.1's names and modules that are no longer in the package (they were an example living in it),
# -> where they are now. Reading one raises an AttributeError (importing one, an ImportError) that says so.
REMOVED_NAMES = {
    "jump": "examples/jump/jump.py; the jumper's URDF and crouch are in spacetime.model.generators.jumper",
    "jump_problem": "examples/jump/jump.py (jump_problem), outside the package",
    "solve_jump": "examples/jump/jump.py (solve_jump), outside the package",
}
REMOVED_MODULES = {
    "spacetime.jump": "examples/jump/jump.py (the jump), spacetime.model.generators.jumper (the jumper's URDF) "
                      "and spacetime.objectives.JointAccelerationSquared",
}

# 0.1's modules -> where their code is now. spacetime.model, spacetime.problem and spacetime.cli are
# packages now, with the old modules' public names.
MOVED_MODULES = {
    "spacetime._meshcat_server": "spacetime.views.meshcat_server",
    "spacetime.bifurcation": "spacetime.studies.bifurcation",
    "spacetime.bspline": "spacetime.transcriptions.bspline",
    "spacetime.checkpoint": "spacetime.nlp.checkpoint",
    "spacetime.codegen": "spacetime.nlp.codegen",
    "spacetime.compass_walker": "spacetime.model.generators.compass_walker",
    "spacetime.contacts": "spacetime.problem.contacts",
    "spacetime.continuation": "spacetime.solvers.continuation",
    "spacetime.discretisation": "spacetime.transcriptions.discretisation",
    "spacetime.engine": "spacetime.studies.engine",
    "spacetime.export": "spacetime.io.export",
    "spacetime.five_link_biped": "spacetime.model.generators.five_link_biped",
    "spacetime.flight": "spacetime.problem.flight",
    "spacetime.guesses": "spacetime.problem.guesses",
    "spacetime.lifting": "spacetime.model.generators.lifter",
    "spacetime.limit_cycle": "spacetime.walking.limit_cycle",
    "spacetime.mesh": "spacetime.solvers.mesh_refinement",
    "spacetime.mirror": "spacetime.model.mirror",
    "spacetime.modules": "spacetime.problem.modules",
    "spacetime.multiphase": "spacetime.problem.multiphase",
    "spacetime.multiphase_file": "spacetime.problem_files.multiphase",
    "spacetime.plots": "spacetime.views.plots",
    "spacetime.problem_file": "spacetime.problem_files.loader",
    "spacetime.report": "spacetime.views.report",
    "spacetime.results": "spacetime.io.results",
    "spacetime.robots": "spacetime.model.robots",
    "spacetime.search": "spacetime.studies.search",
    "spacetime.simulate": "spacetime.walking.simulate",
    "spacetime.solve": "spacetime.solvers",  # split into the package's modules (solution, ipopt, ...)
    "spacetime.solver_options": "spacetime.solvers.options",
    "spacetime.sweep": "spacetime.studies.sweep",
    "spacetime.symbolic": "spacetime.model.symbolic",
    "spacetime.transcription": "spacetime.transcriptions",
    "spacetime.urdf": "spacetime.model.urdf",
    "spacetime.urdf_writer": "spacetime.model.urdf_writer",
    "spacetime.view": "spacetime.views.view",
    "spacetime.walker": "spacetime.walking.walker",
    "spacetime.witkin_kass": "spacetime.solvers.witkin_kass",
}

# Module paths that are namespaces of the layout, not deprecated: `from spacetime.constraints import
# JointRange` is how a script names a built-in constraint.
ALIASES = {
    "spacetime.constraints": "spacetime.problem.constraints",
    "spacetime.objectives": "spacetime.problem.objectives",
    "spacetime.forces": "spacetime.problem.forces",
}


# Names that modules or namespaces of the core held (0.1's spacetime.problem and spacetime.guesses,
# and spacetime.results) and that moved to an application, which the core does not import: their
# old places find them here, with a DeprecationWarning, without an import in the core's code.
MOVED_OUT = {
    "spacetime.problem": {"guess_from_simulation": "spacetime.walking", "guess_from_results": "spacetime.io",
                          "linear_walker_guess": "spacetime.walking"},
    "spacetime.problem.guesses": {"guess_from_simulation": "spacetime.walking", "guess_from_results": "spacetime.io"},
    "spacetime.io.results": {"simulation_results": "spacetime.walking", "limit_cycle_summary": "spacetime.walking"},
    # the walker's constraint modules (spacetime.constraints is spacetime.problem.constraints)
    "spacetime.constraints": {"HeelStrike": "spacetime.walking", "SwingFootClearance": "spacetime.walking"},
}


def moved_out(namespace: str, name: str):
    """The object `namespace.name` stood for before it moved out (`MOVED_OUT`), with a
    DeprecationWarning naming its new place; None if it is not one."""
    home = MOVED_OUT.get(namespace, {}).get(name)
    if home is None:
        return None
    warnings.warn(f"{namespace}.{name} is deprecated: use {home}.{name} (spacetime 0.2 moved it)",
                  DeprecationWarning, stacklevel=3)
    return getattr(importlib.import_module(home), name)


def moved_name(name: str):
    """The object an old top-level name stood for, with a DeprecationWarning; None if it is not one."""
    home = NAME_HOME.get(name)
    if home is None:
        return None
    warnings.warn(f"spacetime.{name} is deprecated: use {home}.{name} (spacetime 0.2 moved it)",
                  DeprecationWarning, stacklevel=3)
    return getattr(importlib.import_module(home), name)


def removed_name(name: str) -> AttributeError | None:
    """The error for a name of 0.1 that spacetime 0.2 removed, naming what to use; None if it is not one."""
    if name not in REMOVED_NAMES:
        return None
    return AttributeError(f"spacetime.{name} was removed in spacetime 0.2: it is an example now, "
                          f"{REMOVED_NAMES[name]}; put that folder on sys.path and import it from there")


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports an old module path as the module that now holds its code (the same module object)."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname in REMOVED_MODULES:
            raise ModuleNotFoundError(f"the module {fullname} was removed in spacetime 0.2: it is an example "
                                      f"now, see {REMOVED_MODULES[fullname]}", name=fullname)
        if fullname not in MOVED_MODULES and fullname not in ALIASES:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec):
        if spec.name in ALIASES:
            return importlib.import_module(ALIASES[spec.name])
        new = MOVED_MODULES[spec.name]
        warnings.warn(f"the module {spec.name} is deprecated: use {new} (spacetime 0.2 moved it)",
                      DeprecationWarning, stacklevel=2)
        return importlib.import_module(new)

    def exec_module(self, module):
        pass  # the module is the new one, already executed


def install() -> None:
    if not any(isinstance(finder, _MovedModules) for finder in sys.meta_path):
        sys.meta_path.append(_MovedModules())
