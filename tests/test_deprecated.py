"""0.1's names and module paths still work for one release, each with a DeprecationWarning naming
its new place, and give the same object as the new place (spacetime._deprecated)."""

import importlib
import subprocess
import sys

import pytest

import spacetime as st
from spacetime import _deprecated
from conftest import subprocess_environment

# 0.1's __all__ besides the exceptions, written out here (not read from the package) so that a
# name dropped from the shim fails this test
OLD_ALL = """BSpline BallisticCenterOfMass CenterOfMass CenterOfMassPosition Checkpoint CompassWalkerParameters
ConservedAngularMomentum Contact DiscretisationError Duration Engine FiniteDifferences FiveLinkBipedParameters
FixedState FrameAboveGround FrameOrientation FramePosition FrameTracking GroupingTolerances Guess HeelStrike
HermiteSimpson JointAccelerationSquared JointRange JointVelocityRange JumperParameters LengtheningVelocityLimit
LifterParameters LimitCycle LiveView LoadedMultiphase LoadedProblem MechanicalWork MeshRefinement MinimumTime
MirrorMap MirrorSymmetric Model Module MultiphaseMeshRefinement MultiphaseProblem MultiphaseSolution
MultipleShooting Nodes Periodicity Phase Problem ROOTS Rest Results SearchResult SegmentAngleRange
SegmentAngularVelocityRange Simulation Solution Step StrideCycle StrideStability SweepResult SwingFootClearance
TorqueRange TorqueRate TorqueSquared Tracking Trajectory Trapezoidal UrdfJointLimits Walker animation_html
attractor available_problems bifurcation_diagram centroidal_angular_momentum compass_walker_urdf contact_axes
contact_impulse discretisation_error find_limit_cycle find_stride_cycle five_link_biped_urdf floquet_multipliers
guess_from_results guess_from_simulation guess_from_solution guess_from_trajectory heel_strike_report impact
impact_transition jump_problem jumper_urdf lifter_urdf linear_configuration_guess linear_walker_guess live_view
load_checkpoint load_optima load_problem load_results load_sweep mirror_map mirror_transition mirrored_names
multiphase_results node_fractions opensim_motion period_doubling_slope period_one_branch piecewise_linear
poincare_map problem_parameters read_opensim_motion read_reference refine_mesh refine_multiphase_mesh register
reintegrate report_html results_model search_optima seed_forward_run simulation_results slope_gravity
solution_results solve solve_continuation solve_jump solve_multiphase solve_multistart stride_stability
with_weights write_compass_walker write_five_link_biped write_jumper write_lifter write_opensim_motion
write_report write_results""".split()

# 0.1's names that 0.2 removed (they were an example living in the package, now examples/jump), each
# with the example that replaces it: marked here by hand too, so that a name dropped silently fails
REMOVED = {"jump_problem": "examples/jump/jump.py", "solve_jump": "examples/jump/jump.py"}

OLD_MODULES = """bifurcation bspline checkpoint codegen compass_walker contacts continuation discretisation
engine export five_link_biped flight guesses lifting limit_cycle mesh mirror modules multiphase multiphase_file
plots problem_file report results robots search simulate solve solver_options sweep symbolic
transcription urdf urdf_writer view walker witkin_kass""".split()


@pytest.mark.parametrize("name", OLD_ALL)
def test_every_name_of_0_1_gives_the_same_object(name):
    if name in REMOVED:  # test_the_removed_names_say_which_example_replaces_them
        assert name not in _deprecated.NAME_HOME and name not in st.__all__
        return
    home = _deprecated.NAME_HOME.get(name)
    if home is None:  # still at the top level: no warning
        assert name in st.__all__
        return
    with pytest.warns(DeprecationWarning, match=rf"spacetime\.{name} is deprecated: use {home}\.{name}"):
        old = getattr(st, name)
    assert old is getattr(importlib.import_module(home), name)


@pytest.mark.parametrize("name", sorted(REMOVED))
def test_the_removed_names_say_which_example_replaces_them(name):
    """A removed name is an AttributeError (as for any missing attribute, so hasattr stays False)
    whose message names the example to use instead."""
    with pytest.raises(AttributeError, match=rf"spacetime\.{name} was removed in spacetime 0\.2: it is an example "
                                             rf"now, {REMOVED[name]} \({name}\)"):
        getattr(st, name)
    assert not hasattr(st, name)


def test_the_jump_module_says_where_it_went():
    """0.1's spacetime.jump, an example that lived in the package: its attribute and its import
    both name the example and the jumper's new home."""
    with pytest.raises(AttributeError, match=r"spacetime\.jump was removed in spacetime 0\.2: it is an example now, "
                                             r"examples/jump/jump\.py; the jumper's URDF and crouch are in "
                                             r"spacetime\.model\.generators\.jumper"):
        st.jump
    with pytest.raises(ModuleNotFoundError, match=r"spacetime\.jump was removed in spacetime 0\.2: it is an example "
                                                  r"now, see examples/jump/jump\.py"):
        importlib.import_module("spacetime.jump")


def test_the_old_module_paths_import_the_new_modules():
    # in a fresh interpreter: an old path must not be in sys.modules before it is imported
    code = ("import importlib, warnings, spacetime\n"
            f"for old in {OLD_MODULES!r}:\n"
            "    with warnings.catch_warnings(record=True) as caught:\n"
            "        warnings.simplefilter('always')\n"
            "        module = importlib.import_module('spacetime.' + old)\n"
            "    new = spacetime._deprecated.MOVED_MODULES['spacetime.' + old]\n"
            "    assert module is importlib.import_module(new), old\n"
            "    assert any(issubclass(w.category, DeprecationWarning) and new in str(w.message) for w in caught), old\n"
            "from spacetime.results import load_results\n"
            "assert load_results is spacetime.io.load_results\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env=subprocess_environment())
    assert run.returncode == 0, run.stderr


def test_the_packages_that_replaced_modules_keep_their_names():
    # spacetime.model, spacetime.problem and spacetime.nlp were modules in 0.1 and are packages now
    from spacetime.model import ROOTS, Model
    from spacetime.nlp import NLP
    from spacetime.problem import Problem, linear_configuration_guess

    assert Model is st.Model and Problem is st.Problem and ROOTS and callable(linear_configuration_guess)
    assert NLP.__module__ == "spacetime.nlp.nlp"


def test_constraints_and_objectives_are_module_paths_without_a_warning():
    code = ("import warnings\nwarnings.simplefilter('error')\n"
            "from spacetime.constraints import JointRange, BallisticCenterOfMass\n"
            "from spacetime.objectives import TorqueSquared\nimport spacetime as st\n"
            "assert st.constraints.JointRange is JointRange and st.objectives.TorqueSquared is TorqueSquared\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env=subprocess_environment())
    assert run.returncode == 0, run.stderr


def test_the_walker_s_constraints_moved_to_walking_and_are_still_read_from_constraints():
    # in a fresh interpreter, so that the warning is not swallowed by an earlier import
    code = ("import warnings\nimport spacetime as st\n"
            "with warnings.catch_warnings(record=True) as caught:\n"
            "    warnings.simplefilter('always')\n"
            "    from spacetime.constraints import HeelStrike\n"
            "    clearance = st.constraints.SwingFootClearance\n"
            "assert HeelStrike is st.walking.HeelStrike and clearance is st.walking.SwingFootClearance\n"
            "messages = [str(w.message) for w in caught if issubclass(w.category, DeprecationWarning)]\n"
            "assert any('spacetime.constraints.HeelStrike is deprecated: use spacetime.walking.HeelStrike' in m "
            "for m in messages), messages\n"
            "assert any('use spacetime.walking.SwingFootClearance' in m for m in messages), messages\n"
            "from spacetime.problem.modules import REGISTRY\n"
            "assert REGISTRY['heel_strike'] is HeelStrike and REGISTRY['swing_foot_clearance'] is clearance\n"
            "assert 'HeelStrike' not in st.constraints.__all__\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env=subprocess_environment())
    assert run.returncode == 0, run.stderr
