"""A Problem has a model and an optional system (spacetime.problem.system.System: a model and its
transitions); a Walker is one system, and the core (model, problem, transcriptions, nlp, solvers)
knows no walker: it imports nothing of spacetime.walking."""

import ast
import dataclasses
import pathlib
import warnings

import casadi
import numpy as np
import pytest

import spacetime as st
from spacetime.problem.system import System

PACKAGE = pathlib.Path(st.__file__).resolve().parent
CORE = ("model", "problem", "transcriptions", "nlp", "solvers")


def test_a_walker_is_a_system_with_its_heel_strike_as_a_transition(walker):
    assert isinstance(walker, System)
    assert walker.transitions["heel_strike"] is walker.heel_strike
    problem = st.Problem(system=walker, objectives=[st.objectives.TorqueSquared()])
    assert problem.model is walker.model and problem.system is walker and problem.walker is walker
    assert problem.transition("heel_strike", "test") is walker.heel_strike


def test_a_model_alone_has_no_system_and_no_walker(compass_walker):
    problem = st.Problem(model=compass_walker, objectives=[st.objectives.TorqueSquared()])
    assert problem.system is None and problem.walker is None
    with pytest.raises(st.ProblemError, match="transition 'heel_strike' is not one of this problem's; it has no "
                                              "system with transitions"):
        problem.transition("heel_strike", "periodicity")


class Pendulum:
    """A system that is not a walker: a model and one transition of its own (velocity reversed)."""

    def __init__(self, model):
        self.model = model
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        self.transitions = {"bounce": casadi.Function("bounce", [q, v], [q, -v])}


def test_any_object_with_a_model_and_transitions_is_a_system(compass_walker):
    system = Pendulum(compass_walker)
    problem = st.Problem(system=system, objectives=[st.objectives.TorqueSquared()])
    assert problem.model is compass_walker and problem.walker is None  # a system, not a walker
    q, v = problem.transition("bounce", "test")(np.ones(2), np.ones(2))
    assert np.allclose(np.array(v).ravel(), -1.0)


def test_an_object_without_transitions_is_refused_with_what_a_system_needs(compass_walker):
    with pytest.raises(st.ProblemError, match="system str is not a spacetime system: it needs a `model`"):
        st.Problem(system="walker", objectives=[st.objectives.TorqueSquared()])


def test_walker_keyword_still_works_for_one_release_with_a_warning(walker):
    with pytest.warns(DeprecationWarning, match=r"Problem\(walker=...\) is deprecated: use Problem\(system=...\)"):
        problem = st.Problem(walker=walker, objectives=[st.objectives.TorqueSquared()])
    assert problem.system is walker and problem.walker is walker and problem.model is walker.model
    with pytest.raises(st.ProblemError, match="give system= only"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            st.Problem(walker=walker, system=Pendulum(walker.model), objectives=[st.objectives.TorqueSquared()])


def test_replace_keeps_or_changes_the_system_without_a_warning(walker, compass_walker):
    problem = st.Problem(system=walker, objectives=[st.objectives.TorqueSquared()])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        same = dataclasses.replace(problem, name="other")
        other = dataclasses.replace(problem, system=Pendulum(walker.model))
    assert same.system is walker and same.walker is walker
    assert isinstance(other.system, Pendulum) and other.walker is None


def _imported_modules(path: pathlib.Path) -> set[str]:
    """Every module a file imports, at its top or inside functions (absolute imports: the rule of
    the package)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


@pytest.mark.parametrize("layer", CORE)
def test_the_core_imports_nothing_of_walking(layer):
    offending = {str(path.relative_to(PACKAGE)): sorted(m for m in _imported_modules(path)
                                                       if m == "spacetime.walking" or m.startswith("spacetime.walking."))
                 for path in (PACKAGE / layer).rglob("*.py")}
    assert not {path: names for path, names in offending.items() if names}


@pytest.mark.parametrize("old, new", [
    ("spacetime.problem.guess_from_simulation", "spacetime.walking.guess_from_simulation"),
    ("spacetime.problem.guess_from_results", "spacetime.io.guess_from_results"),
    ("spacetime.problem.linear_walker_guess", "spacetime.walking.linear_walker_guess"),
    ("spacetime.problem.guesses.guess_from_simulation", "spacetime.walking.guess_from_simulation"),
    ("spacetime.io.results.simulation_results", "spacetime.walking.simulation_results"),
])
def test_the_walking_names_that_left_the_core_are_found_at_their_old_places(old, new):
    import importlib

    def resolve(path):
        module, _, name = path.rpartition(".")
        return getattr(importlib.import_module(module), name)

    with pytest.warns(DeprecationWarning, match=rf"{old.replace('.', '[.]')} is deprecated: use "):
        found = resolve(old)
    assert found is resolve(new)
