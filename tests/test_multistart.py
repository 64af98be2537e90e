"""The multistart's certificate, its order of starts, its worker processes and its progress display.

The problem is the seed's downhill walk on 20 trapezoidal nodes (problems/downhill-walk.toml): its
objective, the sum of squared torques, is bounded below by 0, and the passive gait reaches 0 (to
about 1e-16 (N m)^2 before the polish); its other local minima at 20 nodes lie at 6.7e-4 and above.
So a start that converges to within CERTIFICATE_TOLERANCE (1e-6) of 0 is the global optimum, and
the multistart may stop there. What is checked: the bound each objective declares; that the
certified multistart ends on the gait the full multistart ends on; that worker processes change
nothing but the time; that checkpoints of a certified multistart resume; what the display prints;
that a problem pickles, so that another process (a cluster's worker) can solve a start of it.
"""

import concurrent.futures
import dataclasses
import importlib
import io
import json
import math
import multiprocessing
import pickle
import subprocess
import sys

import numpy as np
import pytest

import spacetime as st
from spacetime.cli import main
from spacetime.problem_files.loader import load_problem
from spacetime.progress import Progress

from conftest import subprocess_environment

multistart_module = importlib.import_module("spacetime.solvers.multistart")
dispatch_module = importlib.import_module("spacetime.solvers.dispatch")
progress_module = importlib.import_module("spacetime.progress")


@pytest.fixture(scope="module")
def walk():
    return load_problem("downhill-walk", nodes=20)


@dataclasses.dataclass(frozen=True)
class UnboundedEffort(st.objectives.TorqueSquared):
    """The seed's effort, declaring no lower bound: a user module that says nothing about one."""

    lower_bound = None
    name = "unbounded_effort"


@dataclasses.dataclass(frozen=True)
class OffsetEffort(st.objectives.TorqueSquared):
    """Effort plus 3, with a valid but loose bound as a method: 3 + sum tau^2 >= 2."""

    name = "offset_effort"

    def lower_bound(self, problem):
        return 2.0

    def add(self, problem, nodes, nlp):
        super().add(problem, nodes, nlp)
        nlp.minimize("offset", self.weight * 3.0)


def with_objectives(problem, objectives):
    return dataclasses.replace(problem, objectives=objectives)


def test_objectives_declare_their_lower_bounds_and_the_problem_sums_them(walk):
    """Weighted sums of the terms' bounds: squares give 0, minimum time weight x the shortest
    duration allowed (the file's Duration lower bound, 0.1 s), a method is called with the
    problem; one term without a bound (positive work, whose smoothing goes below 0; a user
    module) leaves the problem without one."""
    problem = walk.problem
    assert problem.lower_bound() == 0.0
    assert with_objectives(problem, [st.objectives.TorqueSquared(weight=3.0), st.objectives.MinimumTime(weight=2.0)]).lower_bound() == (
        pytest.approx(2.0 * 0.1, abs=1e-15))
    assert with_objectives(problem, [OffsetEffort(weight=0.5), st.objectives.TorqueRate()]).lower_bound() == 1.0
    assert with_objectives(problem, [st.objectives.TorqueSquared(), st.objectives.MechanicalWork(work="absolute")]).lower_bound() == 0.0
    assert with_objectives(problem, [st.objectives.TorqueSquared(), st.objectives.MechanicalWork(work="positive")]).lower_bound() is None
    assert with_objectives(problem, [UnboundedEffort()]).lower_bound() is None

    @dataclasses.dataclass(frozen=True)
    class Broken(st.objectives.TorqueSquared):
        lower_bound = "zero"
        name = "broken"

    with pytest.raises(st.ProblemError, match=r"downhill-walk: objective 'broken' declares lower_bound 'zero'; "
                                              r"it must be a finite number or None"):
        with_objectives(problem, [Broken()]).lower_bound()


def test_the_certified_multistart_stops_at_the_passive_gait_the_full_one_finds(walk):
    """The first start (monotone barrier, the guess at 0.8 of its duration) reaches the bound:
    the multistart stops there, says which start certified, and ends on the gait that running
    all ten starts ends on (the same period to 1e-6 s and torques below 1e-8 N m: both the
    passive gait of the 20-node problem, each polished to about 1e-21)."""
    certified = st.solve_multistart(walk.problem, walk.guess, progress=False)
    full = st.solve_multistart(walk.problem, walk.guess, progress=False, certify=False)
    record = certified.multistart
    assert record["lower_bound"] == 0.0 and record["tolerance"] == multistart_module.CERTIFICATE_TOLERANCE
    assert record["certified_start"] == len(certified.starts) - 1 < len(full.starts) == 10
    assert [barrier for _, barrier in record["order"]] == ["monotone"] * 5 + ["adaptive"] * 5
    own = walk.guess.dt * 19
    assert [d for d, _ in record["order"][:5]] == pytest.approx([own * s for s in multistart_module.STRETCH_ORDER])
    assert full.multistart["certified_start"] is None and full.multistart["lower_bound"] is None
    assert certified.starts == full.starts[:len(certified.starts)]  # the same starts in the same order
    assert certified.success and certified.objective < 1e-12 and full.objective < 1e-12
    assert certified.period == pytest.approx(full.period, abs=1e-6)
    assert certified.max_abs_torque < 1e-8 and full.max_abs_torque < 1e-8
    assert certified.iterations < full.iterations


def test_without_a_lower_bound_every_start_runs(walk):
    problem = with_objectives(walk.problem, [UnboundedEffort()])
    solution = st.solve_multistart(problem, walk.guess, durations=[0.5, 0.6], progress=False)
    assert len(solution.starts) == 4 and solution.multistart["certified_start"] is None
    assert solution.multistart["lower_bound"] is None


def test_a_start_above_the_bound_does_not_certify(walk):
    """The certificate needs the objective within the tolerance of the bound and a converged,
    feasible solve; a local minimum (the 20-node problem's 6.7e-4 one), or a solve stopped early
    near 0, is none."""
    certified = st.solve_multistart(walk.problem, walk.guess, progress=False)
    assert multistart_module.certifies(certified, 0.0)
    assert not multistart_module.certifies(dataclasses.replace(certified, objective=6.7e-4), 0.0)
    assert not multistart_module.certifies(dataclasses.replace(certified, success=False), 0.0)
    assert not multistart_module.certifies(dataclasses.replace(certified, max_constraint_violation=1e-3), 0.0)
    assert not multistart_module.certifies(certified, None)
    # A bound that no motion reaches (2, where the least objective is 3): no start certifies, all run.
    offset = with_objectives(walk.problem, [OffsetEffort()])
    solution = st.solve_multistart(offset, walk.guess, durations=[0.5], progress=False)
    assert solution.multistart["lower_bound"] == 2.0 and solution.multistart["certified_start"] is None
    assert len(solution.starts) == 2 and solution.objective == pytest.approx(3.0, abs=1e-9)


@pytest.mark.parametrize("certify", [True, False])
def test_worker_processes_give_the_serial_answer(walk, certify):
    """Two worker processes: the same starts, in the same order, ending the same, and the same x
    to the last bit (the same IPOPT on the same NLP from the same point); the certified run stops
    the start still running in the other worker, and no worker process is left behind."""
    durations = None if certify else [0.5, 0.7]
    serial = st.solve_multistart(walk.problem, walk.guess, durations, progress=False, certify=certify)
    parallel = st.solve_multistart(walk.problem, walk.guess, durations, progress=False, certify=certify, workers=2)
    assert parallel.starts == serial.starts
    np.testing.assert_array_equal(parallel.x, serial.x)
    assert parallel.objective == serial.objective
    assert {**parallel.multistart, "workers": 1} == serial.multistart and parallel.multistart["workers"] == 2
    assert not multiprocessing.active_children()


def test_bad_workers_are_refused(walk):
    with pytest.raises(st.SolverError, match=r"downhill-walk: multistart workers must be a positive integer, got 0"):
        st.solve_multistart(walk.problem, walk.guess, progress=False, workers=0)
    with pytest.raises(st.SolverError, match=r"downhill-walk: multistart executor must be a concurrent.futures.Executor"):
        st.solve_multistart(walk.problem, walk.guess, progress=False, executor="tcp://127.0.0.1:8786")


def test_an_executor_of_fresh_processes_gives_the_serial_answer(walk):
    """The starts sent to a pool of two spawned processes (nothing inherited: the problem travels
    pickled, as to a cluster's workers): the same starts ending the same, and the same x to the
    last bit; with the certificate, the starts after the certified one are not taken."""
    serial = st.solve_multistart(walk.problem, walk.guess, progress=False)
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(2, mp_context=context) as executor:
        remote = st.solve_multistart(walk.problem, walk.guess, progress=False, executor=executor)
    assert remote.starts == serial.starts and remote.multistart == serial.multistart
    assert serial.multistart["certified_start"] is not None and len(serial.starts) < len(serial.multistart["order"])
    np.testing.assert_array_equal(remote.x, serial.x)
    assert remote.objective == serial.objective and remote.iterations == serial.iterations


@pytest.mark.slow
def test_a_dask_cluster_gives_the_serial_answer(walk):
    """The same through a local Dask cluster of two worker processes (`Client.get_executor()`):
    what a scheduler address on a real cluster does, with every start run on a worker."""
    distributed = pytest.importorskip("distributed")
    durations = [0.5, 0.7]
    serial = st.solve_multistart(walk.problem, walk.guess, durations, progress=False, certify=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = st.solve_multistart(walk.problem, walk.guess, durations, progress=False, certify=False,
                                     executor=client.get_executor())
    assert remote.starts == serial.starts
    np.testing.assert_array_equal(remote.x, serial.x)


def test_a_certified_multistart_resumes_without_solving_a_start_again(tmp_path, walk, monkeypatch):
    """The checkpoint of a multistart that certified says so: resuming it solves no start (only
    the polish) and ends where the uninterrupted run ended. With two workers the finished starts
    are recorded as well."""
    for workers in (1, 2):
        path = tmp_path / f"certified-{workers}.npz"
        first = st.solve_multistart(walk.problem, walk.guess, progress=False, checkpoint=path, workers=workers)
        solved, solve = [], multistart_module.solve
        monkeypatch.setattr(multistart_module, "solve", lambda *a, **k: solved.append(k.get("x0")) or solve(*a, **k))
        again = st.solve_multistart(walk.problem, walk.guess, progress=False, checkpoint=path, resume_from=path,
                                    workers=workers)
        monkeypatch.setattr(multistart_module, "solve", solve)
        assert len(solved) == 1 and solved[0] is not None  # the polish, warm from the certified start
        assert again.starts == first.starts and again.multistart["certified_start"] == first.multistart["certified_start"]
        assert abs(again.objective - first.objective) < 1e-15


def test_iteration_records_are_the_solvers_own(walk, monkeypatch):
    """`on_iteration` gets IPOPT's record of each iteration (every one with PROGRESS_EVERY_S = 0):
    iterations 0 to N, the last objective the solution's (IPOPT's unscaled f), a positive barrier
    parameter, constraint violations that end below IPOPT's constr_viol_tol (1e-10)."""
    monkeypatch.setattr(dispatch_module, "PROGRESS_EVERY_S", 0.0)
    records = []
    solution = st.solve(walk.problem, walk.guess, progress=False, check_discretisation=False,
                        on_iteration=records.append)
    assert [r["iteration"] for r in records] == list(range(solution.iterations + 1))
    assert records[-1]["objective"] == pytest.approx(solution.objective, rel=1e-9, abs=1e-15)
    assert all(r["barrier"] > 0 for r in records) and records[-1]["constraint_violation"] < 1e-10
    assert all(r["elapsed_s"] >= 0 for r in records)


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_display_is_live_on_a_terminal_plain_elsewhere_and_silent_when_quiet(monkeypatch):
    info = {"iteration": 7, "objective": 12.5, "constraint_violation": 3e-4, "barrier": 0.01, "elapsed_s": 1.25}
    monkeypatch.setenv("TERM", "xterm")
    monkeypatch.setattr(progress_module, "PLAIN_EVERY_S", 0.0)
    plain, terminal, quiet = io.StringIO(), Terminal(), Terminal()
    for stream, enabled in ((plain, True), (terminal, True), (quiet, False)):
        with Progress(enabled, total=1000, stream=stream) as display:
            display.begin(1, "start  1")
            display.update(1, info)
            display.end(1)
            display.line("start  1 -> done")
    assert plain.getvalue() == ("  start  1: iteration 7, objective 12.5, constraint violation 3.0e-04, barrier "
                                "1.0e-02, 1.2 s\nstart  1 -> done\n")
    assert "start  1 -> done" in terminal.getvalue() and "\x1b[" in terminal.getvalue()  # rich's live bar
    assert quiet.getvalue() == ""
    monkeypatch.setenv("TERM", "dumb")
    assert progress_module.display_mode(True, Terminal()) == "plain"


def test_the_command_line_says_certified_global_optimum(tmp_path, capsys):
    out = tmp_path / "walk"
    assert main(["solve", "downhill-walk", "--nodes", "20", "--no-report", "--workers", "2", "--out", str(out)]) == 0
    stdout = capsys.readouterr().out
    metadata = json.loads((out / "result.json").read_text())
    assert metadata["certified_global_optimum"] is True
    assert metadata["multistart"]["certified_start"] == len(metadata["starts"]) - 1
    assert len(metadata["multistart"]["order"]) == 10 and metadata["multistart"]["lower_bound"] == 0.0
    assert "  certified global optimum: start 1 of 10 reached the objective's lower bound 0 within 1e-06" in stdout
    assert main(["solve", "downhill-walk", "--nodes", "20", "--quiet", "--all-starts", "--out",
                 str(tmp_path / "all")]) == 0
    assert capsys.readouterr().out == f"{tmp_path / 'all'}\n"  # quiet: the folder only, no bar, no line
    metadata = json.loads((tmp_path / "all" / "result.json").read_text())
    assert metadata["certified_global_optimum"] is False and len(metadata["starts"]) == 10
    assert main(["solve", "downhill-walk", "--nodes", "20", "--workers", "0", "--out", str(tmp_path / "w")]) == 2
    assert "multistart workers must be a positive integer, got 0" in capsys.readouterr().err
    assert math.isfinite(metadata["objective"])


def test_a_sweep_item_warm_started_into_a_local_minimum_falls_back_to_the_certified_multistart(tmp_path, walk):
    """The neighbour's solution given as the warm start is the 20-node problem's local minimum
    (a 0.58 s step at objective 6.7e-4 (N m)^2, reached from the guess at 0.83 s with the monotone
    barrier): the warm solve converges there again. That is no longer the item's answer: it
    misses the bound 0, so the item is solved by the multistart, which certifies the passive gait,
    and its row says why."""
    from spacetime.studies.sweep import run_item

    local = st.solve(walk.problem, st.Guess(q=walk.guess.q, dt=0.8333 / 19), multistart_module.CAREFUL_BARRIER,
                     progress=False, check_discretisation=False)
    assert local.success and 1e-4 < local.objective < 1e-3, local.objective
    settings = {"out": str(tmp_path), "problem": "downhill-walk", "fixed": {"transcription.nodes": 20},
                "stability": False}
    outcome = run_item({"index": 1, "chain": 0, "parameters": {"walker.slope": 0.0525}},
                       {"x": local.x, "row": {"index": 0}}, settings)
    row = outcome["row"]
    assert row["success"] and row["objective"] < 1e-12 and row["max_abs_torque"] < 1e-8
    assert row["start"] == ("cold (the warm start from item 0 ended at objective 0.000667, above the objective's "
                            "lower bound 0: not certified; solved by the certified multistart)")
    metadata = json.loads((tmp_path / row["folder"] / "result.json").read_text())
    assert metadata["certified_global_optimum"] is True


def test_a_continuation_ending_in_a_local_minimum_falls_back_to_the_certified_multistart(walk):
    """One stage of effort from the file's +-30 deg guess: the single IPOPT solve ends in the
    20-node problem's local minimum (objective 6.7e-4, tests/test_checkpoint.py's cold solve).
    The continuation's answer is the certified multistart's instead, and says why; without the
    certificate it stays where the stage ended."""
    kept = st.solvers.solve_continuation(walk.problem, walk.guess, [{"torque_squared": 1.0}], certify=False, progress=False)
    assert kept[-1].success and 1e-4 < kept[-1].objective < 1e-3 and not kept[-1].multistart
    solutions = st.solvers.solve_continuation(walk.problem, walk.guess, [{"torque_squared": 1.0}], progress=False)
    last = solutions[-1]
    assert last.success and last.objective < 1e-12 and last.multistart["certified_start"] is not None
    assert last.multistart["fallback"].startswith("the continuation's last stage ended at objective 0.000667, above "
                                                  "the objective's lower bound 0: not certified")


@pytest.mark.parametrize("name", st.problem_files.available_problems())
def test_every_shipped_problem_pickles_into_the_same_nlp(name):
    """A Problem (and a MultiphaseProblem) pickles with its model's CasADi functions, and the copy
    builds the very NLP of the original (the same fingerprint: every expression and bound)."""
    loaded = load_problem(name)
    copy = pickle.loads(pickle.dumps(loaded.problem))
    guess = loaded.guesses if hasattr(loaded, "guesses") else loaded.guess
    assert copy.build(guess)[0].fingerprint() == loaded.problem.build(guess)[0].fingerprint()


CHILD = """
import pickle, sys
import numpy as np
import spacetime as st
with open(sys.argv[1], "rb") as stream:
    problem, guess = pickle.load(stream)
solution = st.solve(problem, guess, progress=False, check_discretisation=False, compiled=False)
np.save(sys.argv[2], solution.x)
print(solution.iterations)
"""


def test_a_pickled_problem_is_solved_by_another_process_as_here(tmp_path, walk):
    """What a worker on a cluster does with a start: a fresh interpreter unpickles the problem and
    its guess and solves it; it makes the same IPOPT run as this process (equal iterations, x to
    1e-12: the same operations on the same machine)."""
    here = st.solve(walk.problem, walk.guess, progress=False, check_discretisation=False, compiled=False)
    sent = tmp_path / "start.pickle"
    sent.write_bytes(pickle.dumps((walk.problem, walk.guess)))
    run = subprocess.run([sys.executable, "-c", CHILD, str(sent), str(tmp_path / "x.npy")], capture_output=True,
                         text=True, timeout=300, env=subprocess_environment())
    assert run.returncode == 0, run.stderr[-2000:]
    assert int(run.stdout.split()[-1]) == here.iterations
    np.testing.assert_allclose(np.load(tmp_path / "x.npy"), here.x, rtol=0, atol=1e-12)
