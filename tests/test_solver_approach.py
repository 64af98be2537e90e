"""[solver.approach]: a first IPOPT solve from the guess (with its own options, for example a
quasi-Newton Hessian) whose end starts the file's solve (problems/human-walk.toml's guide shows why: a
single IPOPT run from its guess diverges with the exact Hessian and stalls with L-BFGS, and its
recipe is such a pair of solves)."""

import pathlib
import shutil

import pytest

import spacetime as st
from spacetime.errors import ProblemError

DATA = pathlib.Path(__file__).parent / "data"


def arm_file(tmp_path, extra: str) -> pathlib.Path:
    """The muscle arm's reach (tests/data/problems/muscle-arm-reach.toml) with `extra` appended,
    beside a copy of its .osim so that its relative model path holds."""
    (tmp_path / "osim").mkdir(parents=True)
    shutil.copy(DATA / "osim" / "muscle_arm.osim", tmp_path / "osim")
    (tmp_path / "problems").mkdir()
    path = tmp_path / "problems" / "reach.toml"
    path.write_text((DATA / "problems" / "muscle-arm-reach.toml").read_text(encoding="utf-8") + extra, encoding="utf-8")
    return path


def test_the_approach_starts_the_solve_at_its_end(tmp_path):
    """An approach that converges on its own (L-BFGS, up to 500 iterations) hands the file's solve
    (exact Hessian) a start at the optimum: that solve then needs only a few iterations, where
    the same file without the approach needs dozens from the guess, and both end on the same
    optimum (objective to 1e-6 relative: IPOPT's tolerance 1e-8 on a convex-looking reach; the
    excitations agree to 1e-4, the size the dual tolerance leaves them)."""
    plain = st.load_problem(arm_file(tmp_path / "a", "")).solve(progress=False)
    path = arm_file(tmp_path / "b", '\n[solver.approach]\nhessian_approximation = "limited-memory"\nmax_iter = 500\n')
    loaded = st.load_problem(path)
    assert loaded.metadata["solver"]["approach"] == {"hessian_approximation": "limited-memory", "max_iter": 500}
    approached = loaded.solve(progress=False)
    assert plain.success and approached.success
    assert plain.iterations > 20 and approached.iterations < plain.iterations / 3
    assert approached.objective == pytest.approx(plain.objective, rel=1e-6)


@pytest.mark.parametrize("extra, words", [
    ('\n[solver]\nmultistart = true\n[solver.approach]\nmax_iter = 5\n', "needs name = \"ipopt\" and no multistart"),
    ('\n[solver.approach]\nno_such_option = 5\n', "solver.approach"),
    ('\n[solver.approach]\nmax_iter = [1, 2]\n', "solver.approach"),
])
def test_a_bad_approach_is_refused_in_one_line(tmp_path, extra, words):
    """Each mistake in [solver.approach] is one ProblemError line naming the key."""
    with pytest.raises(ProblemError) as caught:
        st.load_problem(arm_file(tmp_path, extra)).solve(progress=False)
    message = str(caught.value)
    assert "\n" not in message and words in message, message


def test_an_exact_solve_after_a_quasi_newton_one_builds_its_hessian(tmp_path):
    """The solver cache keeps an NLP's derivative functions by fingerprint; a limited-memory solve
    keeps none for the Hessian of the Lagrangian. An exact, compiled solve of the same NLP after it
    (what [solver.approach] does when the NLP is worth compiling, as human-walk's is) must build
    that Hessian, not fail on its absence (it raised KeyError 'nlp_hess_l' inside the cache), and
    reach the plain solve's optimum (objective to 1e-6 relative: IPOPT's tolerance)."""
    loaded = st.load_problem(arm_file(tmp_path, ""))
    st.solve(loaded.problem, loaded.guess, {**loaded.ipopt, "hessian_approximation": "limited-memory",
                                            "max_iter": 5}, progress=False, check_discretisation=False)
    compiled = st.solve(loaded.problem, loaded.guess, loaded.ipopt, progress=False, compiled=True,
                        check_discretisation=False)
    plain = st.solve(loaded.problem, loaded.guess, loaded.ipopt, progress=False, compiled=False,
                     check_discretisation=False)
    assert compiled.success and compiled.objective == pytest.approx(plain.objective, rel=1e-6)
