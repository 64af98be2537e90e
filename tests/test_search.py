"""Multi-start search of the seed's downhill walk: distinct local optima, their grouping, their stability.

The physics checked: among the optima is the passive gait (torques ~0), whose period is the
simulator's passive limit cycle's to the discretisation error of 30 nodes, and whose reported
Floquet multipliers are those of `find_limit_cycle` started from the seed's own initial state
(an independent start, not the optimum's first node); the actuated optima replayed open loop in
the simulator come back to within the discretisation error of the solved gait. The search itself:
at least one optimum besides the passive gait, repeats grouped (counts add up to the successful
starts, members closer than the tolerances, optima farther apart), and the same seed gives the
same tables, on the serial engine and on a local Dask cluster alike.
"""

import csv
import json
import math

import numpy as np
import pytest

from spacetime.cli import main
from spacetime.studies.engine import Engine
from spacetime.errors import ProblemError
from spacetime.walking.limit_cycle import find_limit_cycle
from spacetime.io.results import load_results
from spacetime.problem_files.loader import load_problem
from spacetime.studies.search import (GroupingTolerances, draw_starts, load_optima, perturbation_generator, search_optima,
                              start_guess)
from spacetime.walking.simulate import seed_initial_state, simulate_step
from spacetime.transcriptions import Guess
from spacetime.walking.walker import Walker

NODES = 30
SERIAL = Engine(serial=True)
# Trapezoidal period error at 29 intervals: ~1e-3 s (test_sweep.py, README); the 30-node passive
# optimum's period must match the simulator's passive limit cycle to within that.
PERIOD_TOLERANCE = 2e-3


@pytest.fixture(scope="module")
def searched(tmp_path_factory):
    out = tmp_path_factory.mktemp("search") / "downhill"
    result = search_optima("downhill-walk", 8, out, seed=3, parameters={"nodes": NODES}, engine=SERIAL,
                           progress=False)
    return result


def rows(path):
    with open(path, newline="", encoding="utf-8") as stream:
        return list(csv.DictReader(stream))


@pytest.mark.slow
def test_search_finds_the_passive_gait_and_others_and_groups_repeats(searched):
    optima, starts = searched.optima, searched.starts
    assert searched.successful >= 6  # from these guesses the local solves converge; a few may not
    # every successful start is in exactly one optimum, every failed one in none
    assert sum(o["count"] for o in optima) == searched.successful
    assert all((row["optimum"] is not None) == row["success"] for row in starts)
    assert sorted(i for o in optima for i in map(int, o["starts"].split())) == \
        sorted(row["index"] for row in starts if row["success"])
    # lowest first, and at least one optimum besides the passive gait
    objectives = [o["objective"] for o in optima]
    assert objectives == sorted(objectives) and len(optima) >= 2
    assert sum(o["count"] > 1 for o in optima) >= 1  # some optimum is found more than once: repeats grouped
    passive = optima[0]
    assert passive["max_abs_torque"] < 1e-3 and passive["stability_of"] == "passive limit cycle"
    cycle = find_limit_cycle(Walker.compass(slope=0.0525), *seed_initial_state())
    assert passive["period_s"] == pytest.approx(cycle.period, abs=PERIOD_TOLERANCE)
    assert all(o["max_abs_torque"] > 1e-2 and o["stability_of"] == "open-loop torque replay" for o in optima[1:])
    # the passive gait reaches the objective's lower bound (0): certified; the others, with torques
    # above 1e-2 N m over a step, lie far above the certificate's tolerance (1e-6)
    assert passive["certified"] and not any(o["certified"] for o in optima[1:])
    assert all(row["certified"] == (row["optimum"] == 0) for row in starts)
    assert json.loads((searched.folder / "search.json").read_text())["certified"] is True
    # repeats agree far inside the tolerances (IPOPT's tol 1e-10 leaves ~1e-9), distinct optima do not
    tolerances = GroupingTolerances()
    for optimum in optima:
        assert optimum["spread_period_s"] < 1e-3 * tolerances.period_s
        assert optimum["spread_state"] < 1e-3 * tolerances.state
    for a, b in zip(optima, optima[1:]):
        assert (abs(a["period_s"] - b["period_s"]) > tolerances.period_s
                or abs(a["objective"] - b["objective"]) > tolerances.objective_relative * abs(b["objective"]))
    # the tables say the same as the result
    table = load_optima(searched.folder)
    assert [int(r["count"]) for r in table] == [o["count"] for o in optima]
    assert [r["certified"] for r in table] == [str(o["certified"]) for o in optima]
    assert len(rows(searched.folder / "starts.csv")) == 8


@pytest.mark.slow
def test_passive_multipliers_are_find_limit_cycles(searched):
    """The passive optimum's multipliers against find_limit_cycle from the seed's state: both are
    the eigenvalues of a central-difference Jacobian at the same fixed point (Newton to 1e-10), so
    they agree to the finite-difference error (~1e-8) and the table's 6 significant digits."""
    cycle = find_limit_cycle(Walker.compass(slope=0.0525), *seed_initial_state())
    reported = np.array([complex(m) for m in searched.optima[0]["floquet_multipliers"].split()])
    np.testing.assert_allclose(reported, cycle.floquet_multipliers, atol=1e-5)
    assert searched.optima[0]["stable"] is True and cycle.stable
    assert searched.optima[0]["largest_multiplier"] == pytest.approx(abs(cycle.floquet_multipliers[0]), abs=1e-8)
    # the best optimum's results folder is the passive gait, with the same multipliers
    best = load_results(searched.best)
    assert best.metadata["success"] and best.metadata["search"]["count"] == searched.optima[0]["count"]
    np.testing.assert_allclose([complex(*m) for m in best.metadata["floquet_multipliers"]],
                               cycle.floquet_multipliers, atol=1e-6)


@pytest.mark.slow
def test_torque_replay_reproduces_the_solved_gait(searched):
    """An actuated optimum's open-loop replay, checked in the simulator: one replayed step from the
    solved first node comes back to it up to a defect d = P(x) - x that is the discretisation's
    (30 nodes), and the reported fixed point is where Newton's linearisation puts it, x* - x =
    -(J - I)^-1 d (to 20% where |d| < 1e-2, the order beyond: the map is nonlinear over that
    distance). For the smooth grazing gait
    d and x* - x are below 1e-3 rad(/s), the 30-node trapezoidal error of the passive gait."""
    from spacetime.walking.limit_cycle import poincare_jacobian, poincare_map
    from spacetime.studies.search import torque_replay

    walker = Walker.compass(slope=0.0525)
    replayed = [o for o in searched.optima[1:] if o["fixed_point_distance"] is not None]
    assert replayed, "no actuated optimum's replay has a fixed point"
    for optimum in replayed:
        solution = optimum["solution"]
        law = torque_replay(walker, solution.t, solution.tau, solution.actuated)
        x = np.concatenate([solution.q[0], solution.v[0]])
        defect = np.concatenate(poincare_map(walker, solution.q[0], solution.v[0], law)) - x
        jacobian = poincare_jacobian(walker, solution.q[0], solution.v[0], law)
        predicted = float(np.abs(np.linalg.solve(jacobian - np.eye(4), defect)).max())
        if np.abs(defect).max() < 1e-2:
            assert optimum["fixed_point_distance"] == pytest.approx(predicted, rel=0.2)
        else:  # the slow, strongly unstable steps: the linearisation gives only the order
            assert predicted / 3 < optimum["fixed_point_distance"] < 3 * predicted
        assert optimum["stable"] == bool(optimum["largest_multiplier"] < 1)
    grazing = replayed[0]
    assert grazing["period_s"] < 0.62 and grazing["fixed_point_distance"] < 1e-3
    first = next(r for r in searched.starts if r["index"] == grazing["first_start"])
    assert first["optimum"] == grazing["optimum"]
    # replay of the passive best (zero torques): a step of the passive period
    best = load_results(searched.best)
    law = torque_replay(walker, best.t, best.tau, list(best.metadata["actuated"]))
    step = simulate_step(walker, best.q[0], best.v[0], law)
    assert step.period == pytest.approx(best.metadata["period_s"], abs=PERIOD_TOLERANCE)


def test_same_seed_same_tables_other_seed_other_starts(tmp_path):
    """Reproducible: the starts come from the recorded seed, and IPOPT is deterministic."""
    options = {"parameters": {"nodes": NODES}, "engine": SERIAL, "stability": False, "progress": False}
    search_optima("downhill-walk", 3, tmp_path / "a", seed=11, **options)
    search_optima("downhill-walk", 3, tmp_path / "b", seed=11, **options)
    search_optima("downhill-walk", 3, tmp_path / "c", seed=12, **options)
    for name in ("starts.csv", "optima.csv"):
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text()
    assert [r["amplitude_scale"] for r in rows(tmp_path / "a" / "starts.csv")] != \
        [r["amplitude_scale"] for r in rows(tmp_path / "c" / "starts.csv")]
    assert json.loads((tmp_path / "a" / "search.json").read_text())["seed"] == 11


def test_grid_design_is_an_even_grid_within_the_duration_bounds():
    """6 starts: 2 amplitude scales (0.5, 1.5) x 3 durations from 0.5 to 1.5 times 0.667 s, the
    upper one clipped to the 1 s bound; a prime count gives durations only, at the file's amplitude."""
    starts = draw_starts(6, None, "grid", 2 / 3, (0.1, 1.0))
    assert sorted({s["amplitude_scale"] for s in starts}) == [0.5, 1.5]
    assert sorted({s["duration_s"] for s in starts}) == pytest.approx([1 / 3, 2 / 3, 1.0])
    assert [s["index"] for s in starts] == list(range(6))
    prime = draw_starts(5, None, "grid", 2 / 3, (0.1, 1.0))
    assert {s["amplitude_scale"] for s in prime} == {1.0} and len({s["duration_s"] for s in prime}) == 5
    random = draw_starts(50, 4, "random", 2 / 3, (0.1, 1.0))
    assert all(0.5 <= s["amplitude_scale"] <= 1.5 and 1 / 3 <= s["duration_s"] <= 1.0 for s in random)


def test_bad_input_is_one_line(tmp_path, capsys):
    with pytest.raises(ProblemError, match="starts must be a positive integer, got 0"):
        search_optima("downhill-walk", 0, tmp_path / "x", engine=SERIAL)
    with pytest.raises(ProblemError, match="unknown problem 'no-such-walk'; available: .*downhill-walk"):
        search_optima("no-such-walk", 2, tmp_path / "x", engine=SERIAL)
    with pytest.raises(ProblemError, match="unknown design 'sobol'; choices: random, grid, perturbed"):
        search_optima("downhill-walk", 2, tmp_path / "x", design="sobol", engine=SERIAL)
    with pytest.raises(ProblemError, match="needs a seed"):
        draw_starts(2, None, "random", 0.5, (0.1, 1.0))
    with pytest.raises(ProblemError, match="a random perturbation needs a seed"):
        draw_starts(2, None, "grid", 0.5, (0.1, 1.0), perturbation=0.1)
    with pytest.raises(ProblemError, match=r"perturbation must be a standard deviation from 0 to 3.14159 rad "
                                           r"\(180 deg\), got -0.1"):
        draw_starts(2, 1, "random", 0.5, (0.1, 1.0), perturbation=-0.1)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "file").write_text("x")
    with pytest.raises(ProblemError, match="exists and is not empty"):
        search_optima("downhill-walk", 2, tmp_path / "full", engine=SERIAL)
    assert not (tmp_path / "x").exists()  # nothing written for bad input
    for argv, message in ((["--starts", "0"], "--starts must be at least 1, got 0"),
                          (["--design", "sobol"], "unknown --design 'sobol'; choices: random, grid, perturbed"),
                          (["--design", "perturbed"], "design 'perturbed' needs a perturbation above 0"),
                          (["--perturbation-deg", "-5"], "--perturbation-deg must be from 0 to 180 deg, got -5"),
                          (["--perturbation-deg", "nan"], "--perturbation-deg must be from 0 to 180 deg, got nan")):
        assert main(["search", "downhill-walk", *argv, "--serial", "--out", str(tmp_path / "y")]) == 2
        error = capsys.readouterr().err
        assert error.count("\n") == 1 and message in error
    assert main(["search", "no-such-walk", "--serial", "--out", str(tmp_path / "y")]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "unknown problem 'no-such-walk'" in error
    assert not (tmp_path / "y").exists()


@pytest.mark.slow
def test_command_writes_the_tables_and_the_best_folder(tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["search", "downhill-walk", "--starts", "2", "--seed", "3", "--set", f"nodes={NODES}",
                 "--serial", "--no-stability", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "[1/2] start 0" in printed and "[2/2] start 1" in printed and "distinct optima" in printed
    assert (out / "best" / "result.json").is_file() and len(rows(out / "starts.csv")) == 2
    # the best folder records the problem's modules, as `spacetime solve` does (the report reads them)
    modules = json.loads((out / "best" / "result.json").read_text())["modules"]
    assert "torque_squared" in json.dumps(modules)
    record = json.loads((out / "search.json").read_text())
    assert record["seed"] == 3 and record["starts"] == 2 and record["parameters"] == {"nodes": NODES}


@pytest.mark.slow
def test_local_dask_cluster_gives_the_serial_tables(tmp_path):
    """The starts run as tasks on two local worker processes finish in any order, yet the tables
    are the serial ones: the same guesses, and IPOPT deterministic in every process."""
    options = {"seed": 5, "parameters": {"nodes": NODES}, "stability": False, "progress": False}
    search_optima("downhill-walk", 3, tmp_path / "serial", engine=SERIAL, **options)
    search_optima("downhill-walk", 3, tmp_path / "dask", engine=Engine(workers=2), **options)
    for name in ("starts.csv", "optima.csv"):
        assert (tmp_path / "serial" / name).read_text() == (tmp_path / "dask" / name).read_text()
    assert "local Dask cluster" in json.loads((tmp_path / "dask" / "search.json").read_text())["engine"]


# --- random per-joint perturbations of the guess (Kelly 2017's multistart) ----------------------

def test_perturbations_are_independent_gaussians_per_joint_and_node_from_the_seed():
    """The perturbed starts' guesses minus the file's guess, pooled over 200 starts x 5 joints x 20
    nodes (N = 20000): mean 0 to 4 sigma / sqrt(N), standard deviation sigma to 3% (the sample
    deviation's own spread is sigma / sqrt(2 N) = 0.5%), no correlation between neighbouring nodes
    or joints beyond 4 / sqrt(N). The same seed gives the same guesses, a start's guess depends on
    the seed and its index only (not on how many starts are drawn), another seed gives others."""
    loaded = load_problem("lift-box", parameters={"nodes": 20})
    guess = loaded.guess
    own = guess.dt * (guess.q.shape[1] - 1)
    sigma = math.radians(10)

    def noises(count, seed):
        starts = draw_starts(count, seed, "perturbed", own, loaded.problem.duration_bounds(), perturbation=sigma)
        assert all(s["amplitude_scale"] == 1.0 and s["duration_s"] == own for s in starts)
        return np.array([start_guess(guess, 1.0, own, sigma, perturbation_generator(s)).q - guess.q for s in starts])

    noise = noises(200, 7)
    n = noise.size
    assert abs(noise.mean()) < 4 * sigma / math.sqrt(n)
    assert noise.std() == pytest.approx(sigma, rel=0.03)
    along_nodes = np.corrcoef(noise[:, :, 1:].ravel(), noise[:, :, :-1].ravel())[0, 1]
    across_joints = np.corrcoef(noise[:, 1:, :].ravel(), noise[:, :-1, :].ravel())[0, 1]
    assert abs(along_nodes) < 4 / math.sqrt(n) and abs(across_joints) < 4 / math.sqrt(n)
    np.testing.assert_array_equal(noises(10, 7), noise[:10])
    assert np.abs(noises(10, 8) - noise[:10]).min() > 0


@pytest.fixture(scope="module")
def lifts(tmp_path_factory):
    """lift-box at 20 nodes from 3 starts: amplitude and duration scaling (the random design)
    against the file's guess perturbed by N(0, 40 deg) at every node and joint."""
    folder = tmp_path_factory.mktemp("lifts")
    options = {"parameters": {"nodes": 20}, "engine": SERIAL, "stability": False, "progress": False}
    scaled = search_optima("lift-box", 3, folder / "scaled", seed=2, **options)
    perturbed = search_optima("lift-box", 3, folder / "perturbed", seed=2, design="perturbed",
                              perturbation=math.radians(40), **options)
    return scaled, perturbed


@pytest.mark.slow
def test_perturbed_starts_find_a_second_lifting_optimum_that_scaling_misses(lifts):
    """Lifting has distinct local optima that differ in shape, not in size: scaling the guess's
    angles about their mean (and its duration, fixed here) finds one; the perturbed guesses find
    it and another, costlier by more than 10%, whose angles differ from it by far more than the
    grouping tolerance (100 times). Each is
    a local minimum, not where IPOPT happened to stop: re-solved from its own solution moved by
    0.5 deg at every node and joint, it comes back to itself (objective to 1e-6 relative,
    angles to the 1e-3 rad tolerance)."""
    from spacetime.solvers.single_phase import solve

    scaled, perturbed = lifts
    assert scaled.successful == 3 and len(scaled.optima) == 1
    assert len(perturbed.optima) >= 2
    best, other = perturbed.optima[0], perturbed.optima[1]
    assert best["objective"] == pytest.approx(scaled.optima[0]["objective"], rel=1e-6)
    assert other["objective"] > 1.1 * best["objective"]
    tolerances = GroupingTolerances()
    distance = np.abs(best["solution"].q - other["solution"].q).max()
    assert distance > 100 * tolerances.trajectory
    for optimum in perturbed.optima:
        assert optimum["spread_trajectory"] < 1e-3 * tolerances.trajectory
    loaded = load_problem("lift-box", parameters={"nodes": 20})
    generator = np.random.default_rng(0)
    for optimum in (best, other):
        solution = optimum["solution"]
        moved = solution.q + generator.normal(0, math.radians(0.5), size=solution.q.shape)
        again = solve(loaded.problem, Guess(q=moved.T, dt=loaded.guess.dt), loaded.ipopt, progress=False,
                      check_discretisation=False)
        assert again.success and again.objective == pytest.approx(optimum["objective"], rel=1e-6)
        assert np.abs(again.q - solution.q).max() < tolerances.trajectory


@pytest.mark.slow
def test_the_perturbed_search_is_reproducible(lifts, tmp_path):
    """The same seed gives the same tables (the guesses come from the seed and the start's index,
    IPOPT is deterministic); search.json records sigma in rad and deg."""
    options = {"parameters": {"nodes": 20}, "engine": SERIAL, "stability": False, "progress": False}
    again = search_optima("lift-box", 3, tmp_path / "again", seed=2, design="perturbed",
                          perturbation=math.radians(40), **options)
    for name in ("starts.csv", "optima.csv"):
        assert (again.folder / name).read_text() == (lifts[1].folder / name).read_text()
    record = json.loads((again.folder / "search.json").read_text())
    assert record["perturbation_deg"] == pytest.approx(40)
    assert record["perturbation_rad"] == pytest.approx(math.radians(40))


@pytest.mark.slow
def test_the_command_takes_the_perturbation_in_degrees(lifts, tmp_path, capsys):
    """--perturbation-deg 40 is the API's perturbation of radians(40): the command's first start is
    the API search's first start (its guess, hence its solve, the same), and search.json says 40 deg."""
    out = tmp_path / "cli"
    assert main(["search", "lift-box", "--starts", "1", "--design", "perturbed", "--perturbation-deg", "40",
                 "--seed", "2", "--set", "nodes=20", "--serial", "--no-stability", "--out", str(out)]) == 0
    assert "perturbed by N(0, 40 deg) at every node and joint" in capsys.readouterr().out
    mine, theirs = rows(out / "starts.csv")[0], rows(lifts[1].folder / "starts.csv")[0]
    mine.pop("optimum"), theirs.pop("optimum")  # numbered among 1 and 3 starts
    assert mine == theirs
    assert json.loads((out / "search.json").read_text())["perturbation_deg"] == pytest.approx(40)
