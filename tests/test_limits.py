"""Sizes have bounds: a request that would run for hours or exhaust memory ends in one line.

Each bound (nodes, substeps, simulation steps, guess angles, rates and durations, animated
steps, sweep grids) is refused where it applies for every entry point, the Python constructors
and functions, so the problem files and the CLI inherit it. The message names the place, the
key, the value, the bound and the way past it (SPACETIME_NO_LIMITS=1), which the tests also use.
Memory estimates refuse what the machine cannot hold before anything large is allocated. No
test here allocates more than a few megabytes, on main or after the fix: on main each of these
cases ran for minutes or exhausted memory.
"""

import numpy as np
import pytest

import spacetime as st
from spacetime import limits
from spacetime.studies import sweep
from spacetime.cli import main
from spacetime.problem_files.loader import find_problem
from spacetime.problem.problem import linear_configuration_guess
from spacetime.walking.guesses import linear_walker_guess
from spacetime.walking.simulate import simulate
from spacetime.transcriptions import Guess, difference_matrices

LIFT = "set SPACETIME_NO_LIMITS=1 to go past it deliberately"


def bound_message(where: str, key: str, value: str, bound: str) -> str:
    return rf"^{where}: {key} = {value}, beyond the bound of {bound}; {LIFT}$"


@pytest.mark.parametrize("make, where, key", [
    (lambda n: st.transcriptions.FiniteDifferences(nodes=n), "finite-differences", "nodes"),
    (lambda n: st.transcriptions.Trapezoidal(nodes=n), "trapezoidal", "nodes"),
    (lambda n: st.transcriptions.HermiteSimpson(nodes=n), "hermite-simpson", "nodes"),
    (lambda n: st.transcriptions.MultipleShooting(nodes=n), "multiple-shooting", "nodes"),
    (lambda n: st.transcriptions.BSpline(nodes=n), "b-spline", "nodes"),
    (lambda n: st.transcriptions.MultipleShooting(substeps=n), "multiple-shooting", "substeps"),
])
def test_transcription_sizes_are_bounded(make, where, key, monkeypatch):
    bound = limits.MAX_SUBSTEPS if key == "substeps" else limits.MAX_NODES
    with pytest.raises(st.ProblemError, match=bound_message(where, key, "1000000000", str(bound))):
        make(10**9)
    make(bound)  # the bound itself is accepted (constructors allocate nothing)
    monkeypatch.setenv(limits.NO_LIMITS, "1")
    assert getattr(make(bound + 1), key) == bound + 1


def test_finite_difference_matrices_are_sparse():
    """On main they were dense, 16 n^2 bytes: 6.4 GB at 20000 nodes for 3 n nonzeros each."""
    D1, D2 = difference_matrices(20_000)
    n = 20_000  # three-point stencils, four-point D2 at the ends; D1's central zero is not stored
    assert (D1.nnz, D2.nnz) == (2 * (n - 2) + 6, 3 * (n - 2) + 8)


def test_nlp_beyond_the_machines_memory_is_refused_before_building(solo12):
    """solo12 with a free flyer (nq = 19, nv = 18): 10^5 trapezoidal nodes would need hundreds of
    GB (the estimate: about (nq + 2 nv)^2 Jacobian and Hessian nonzeros per node, 1 kB each)."""
    nodes = limits.MAX_NODES
    estimate = limits.BYTES_PER_NONZERO * nodes * (solo12.nq + 2 * solo12.nv) ** 2
    if (limits.available_memory() or np.inf) > estimate:
        pytest.skip("this machine has more memory than the estimate")
    problem = st.Problem(model=solo12, transcription=st.transcriptions.Trapezoidal(nodes=nodes), objectives=[st.objectives.TorqueSquared()])
    guess = Guess(q=np.tile(solo12.neutral()[:, None], (1, nodes)), dt=0.01)
    with pytest.raises(st.ProblemError, match=r"^trapezoidal: an NLP of 100000 nodes for a model with nq = 19, "
                                              r"nv = 18 needs about [\d.]+ GB of memory and the machine has [\d.]+ GB "
                                              rf"available; make it smaller, or {LIFT}$"):
        problem.build(guess)


@pytest.fixture(scope="module")
def solo12():
    return st.Model.from_robot("solo12", root="free-flyer")


@pytest.fixture(scope="module")
def walker():
    return st.walking.Walker.compass()


def test_simulation_steps_and_states_are_bounded(walker):
    """v = 1e300 rad/s made the integrator run without end on main; 10^6 steps take hours."""
    with pytest.raises(st.ProblemError, match=bound_message("simulate", "steps", "1000000", "10000")):
        simulate(walker, [0.2, -0.4], [-1.0, 0.5], 10**6)
    with pytest.raises(st.ModelError, match=r"^walker state: \|v\| reaches 1e\+300 rad/s, beyond the bound of 1000 "
                                            rf"rad/s; {LIFT}$"):
        simulate(walker, [0.2, -0.4], [1e300, 0.0], 3)
    with pytest.raises(st.ModelError, match=r"\|q\| reaches 100 rad, beyond the bound of 12.5664 rad"):
        simulate(walker, [100.0, 0.0], [0.0, 0.0], 1)
    with pytest.raises(st.ProblemError, match="steps must be a positive integer, got inf"):
        simulate(walker, [0.2, -0.4], [-1.0, 0.5], float("inf"))


@pytest.fixture(scope="module")
def walk_problem():
    return st.load_problem("downhill-walk", check=False).problem


@pytest.mark.parametrize("amplitude, rate, message", [
    (1e300, 1.0, r"amplitude = 1e\+300 rad, beyond the bound of 12.5664 rad"),
    (0.5, 1e300, r"rate = 1e\+300 rad/s, beyond the bound of 1000 rad/s"),
    (0.5, 1e-300, r"duration 2 amplitude / rate = 1e\+300 s, beyond the bound of 3600 s"),
])
def test_linear_guess_is_bounded(walk_problem, amplitude, rate, message):
    with pytest.raises(st.ProblemError, match=rf"^linear guess: {message}; {LIFT}$"):
        linear_walker_guess(walk_problem, amplitude, rate)


def test_configuration_guess_is_bounded(walk_problem):
    with pytest.raises(st.ProblemError, match=r"initial angle\| reaches 1e\+300 rad"):
        linear_configuration_guess(walk_problem, [1e300, 0.0], [0.0, 0.0], 1.0)
    with pytest.raises(st.ProblemError, match=r"duration = 1e\+12 s, beyond the bound of 3600 s"):
        linear_configuration_guess(walk_problem, [0.1, 0.0], [0.0, 0.0], 1e12)


def test_multistart_durations_are_bounded(walk_problem, tmp_path):
    """A start stretched to 1e308 s was accepted (finite, positive); a stopped solve then
    re-integrated its intervals for ever in the discretisation check (the problem-file fuzzer's
    hang). Refused in the file and in the API, before any solve."""
    text = find_problem("passive-step").read_text().replace("multistart = true",
                                                               "multistart = true\ndurations = [0.7, 1e308]")
    path = tmp_path / "long.toml"
    path.write_text(text)
    with pytest.raises(st.ProblemError, match=rf"long.toml: line \d+: solver.durations: 1e\+308 s is beyond the bound of 3600 s; {LIFT}$"):
        st.load_problem(path)
    guess = linear_walker_guess(walk_problem, 0.5, 1.0)
    with pytest.raises(st.SolverError, match=rf"^downhill-walk: \|multistart durations\| reaches 1e\+308 s, beyond the bound of 3600 s; {LIFT}$"):
        st.solve_multistart(walk_problem, guess, durations=[0.7, 1e308])


def test_sweep_grids_are_bounded_before_they_are_allocated(monkeypatch):
    """On main parse_values allocated COUNT floats (8 GB for 10^9) and grid() built the product."""
    with pytest.raises(st.ProblemError, match=r"^slope: range '0:1:1000000000': COUNT = 1000000000, beyond the "
                                              rf"bound of 100000; {LIFT}$"):
        sweep.parse_values("0:1:1000000000", "slope")
    values = list(range(1000))
    with pytest.raises(st.ProblemError, match=r"^sweep: the grid of 1000 x 1000 x 1000 values: items = 1000000000, "
                                              rf"beyond the bound of 100000; {LIFT}$"):
        sweep.grid({"a": values, "b": values, "c": values})
    monkeypatch.setenv(limits.NO_LIMITS, "1")
    assert len(sweep.parse_values("0:1:100001")) == 100001


def test_bound_messages_show_the_value_in_one_line():
    with pytest.raises(st.ProblemError, match=r"^here: x = nan, beyond"):
        limits.check_bound("here", "x", float("nan"), 1.0)
    limits.check_bound("here", "x", np.zeros(0), 1.0)  # nothing to bound


@pytest.fixture(scope="module")
def passive(tmp_path_factory):
    folder = tmp_path_factory.mktemp("limits") / "passive"
    assert main(["simulate", "passive-walker", "--steps", "2", "--quiet", "--no-report", "--out", str(folder)]) == 0
    return folder


@pytest.mark.parametrize("argv, message", [
    (["solve", "downhill-walk", "--nodes", "1000000000"], "transcription: trapezoidal: nodes = 1000000000, beyond"),
    (["solve", "downhill-walk", "--guess-amplitude-deg", "1e300"], "guess: linear guess: amplitude = 1.74533e\\+298 rad"),
    (["simulate", "passive-walker", "--steps", "100000000"], "simulate: steps = 100000000, beyond the bound of 10000"),
    (["simulate", "passive-walker", "--stance-rate-deg-per-s", "1e300"], r"walker state: \|v\| reaches"),
    (["sweep", "downhill-walk", "--param", "slope=0:1:1000000000"], "COUNT = 1000000000, beyond the bound"),
    (["report", "PASSIVE", "--steps", "1000000000"], "animation: steps = 1000000000, beyond the bound of 1000"),
])
def test_cli_refuses_in_one_line_with_exit_2(argv, message, passive, tmp_path, capsys):
    argv = [str(passive) if arg == "PASSIVE" else arg for arg in argv]
    if argv[0] in ("simulate", "sweep"):
        argv += ["--out", str(tmp_path / "out")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("spacetime: error: ") and LIFT in err, err
    assert __import__("re").search(message, err), err
