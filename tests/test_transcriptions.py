"""Hermite-Simpson collocation and multiple shooting against the package's forward simulator.

The independent reference is the hybrid simulator's passive limit cycle (scipy DOP853 at 1e-12 and
Newton shooting; tests/test_limit_cycle.py checks it against published gaits): T = 0.7344606 s,
q+ = (-0.2712746, 0.5425492) rad. Each transcription's gait differs from it by its discretisation
error, O(h^order): the tolerances below are the errors measured at each node count with a margin
of 2-3, far below trapezoidal collocation's 7.7e-5 s at 100 nodes, and the node studies check the
orders themselves.
"""

import math

import casadi
import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from spacetime.walking.simulate import simulate, simulate_step


@pytest.fixture(scope="module")
def passive_step(walker, passive):
    """One simulated step of the passive gait, the warm start of the node studies."""
    return simulate(walker, passive.q, passive.v, 1)


def downhill_walk(transcription, nodes, **parameters):
    """The shipped problem file with another transcription (the file's own modules and options)."""
    loaded = st.load_problem("downhill-walk", nodes=nodes, transcription=transcription, check=False)
    if parameters:
        import dataclasses
        problem = dataclasses.replace(loaded.problem, transcription=dataclasses.replace(
            loaded.problem.transcription, **parameters))
        return loaded._replace(problem=problem, guess=st.walking.linear_walker_guess(problem, math.radians(30),
                                                                             math.radians(90)))
    return loaded


def errors_against_the_simulator(solution, passive):
    return abs(solution.period - passive.period), float(np.abs(solution.q[0] - passive.q).max())


# transcription, nodes, period tolerance (s), state-after-heel-strike tolerance (rad): 20 intervals each.
# Measured: Hermite-Simpson 8.4e-7 s and 2.3e-7 rad; multiple shooting (2 RK4 steps per interval)
# 2.2e-7 s and 2.8e-9 rad. Trapezoidal collocation needs 100 nodes for 7.7e-5 s and 2.7e-5 rad.
EVERY_TRANSCRIPTION = [("hermite-simpson", 21, 2e-6, 6e-7), ("multiple-shooting", 21, 6e-7, 1e-8)]


@pytest.mark.slow
@pytest.mark.parametrize("name, nodes, period_tolerance, state_tolerance", EVERY_TRANSCRIPTION,
                         ids=[case[0] for case in EVERY_TRANSCRIPTION])
def test_every_transcription_finds_the_passive_gait(walker, passive, name, nodes, period_tolerance,
                                                    state_tolerance):
    """The shipped problem as its file says (multistart from the +-30 deg linear guess): the zero
    torque gait, the simulator's period and state after heel strike within the scheme's error,
    and every node (midpoints included) on the simulated step to 10x that (the step is resampled
    at the solution's instants, so the comparison includes the period difference)."""
    loaded = st.load_problem("downhill-walk", nodes=nodes, transcription=name)
    solution = loaded.solve(progress=False)
    assert solution.success and solution.max_abs_torque < 1e-9, (solution.status, solution.max_abs_torque)
    period_error, state_error = errors_against_the_simulator(solution, passive)
    assert period_error < period_tolerance and state_error < state_tolerance, (period_error, state_error)
    simulated = simulate_step(walker, passive.q, passive.v, samples=len(solution.t))
    assert np.abs(solution.q - simulated.q).max() < 10 * state_tolerance + 2 * period_tolerance
    assert solution.discretisation_error is not None and len(solution.discretisation_error.q) == nodes - 1


@pytest.mark.slow
def test_hermite_simpson_is_fourth_order(passive, passive_step):
    """Halving h divides the period's and the state's error against the simulator by about 2^4 = 16
    (measured 15.9-16.4 from 10 to 40 intervals; accepted 13-19). Each solve starts from the
    simulated step, so only local convergence is at stake."""
    errors = []
    for intervals in (10, 20, 40):
        problem = downhill_walk("hermite-simpson", intervals + 1).problem
        solution = st.solve(problem, st.walking.guess_from_simulation(passive_step, problem), progress=False)
        assert solution.success and solution.max_abs_torque < 1e-9
        errors.append(errors_against_the_simulator(solution, passive))
    errors = np.array(errors)
    ratios = errors[:-1] / errors[1:]
    assert np.all((ratios > 13) & (ratios < 19)), (errors, ratios)
    assert errors[-1, 0] < 1e-7  # 40 intervals: 5e-8 s, a thousandth of trapezoidal's at 100 nodes


# The local error of one interval (the discretisation error re-integrates each interval from its
# first node) is O(h^(order + 1)) at the interval's end; for Hermite-Simpson the midpoint, a cubic
# interpolant, is O(h^4) and dominates. Ratios measured: trapezoidal 8.0-8.2, Hermite-Simpson
# 15.7-15.9, multiple shooting (one RK4 step per interval) 31.4-32.0.
LOCAL_ORDERS = [("trapezoidal", {}, 8, (6.5, 9.5)), ("hermite-simpson", {}, 16, (13, 19)),
                ("multiple-shooting", {"substeps": 1}, 32, (26, 38))]


@pytest.mark.parametrize("name, parameters, expected, accepted", LOCAL_ORDERS, ids=[c[0] for c in LOCAL_ORDERS])
def test_discretisation_error_falls_with_the_schemes_order(passive_step, name, parameters, expected, accepted):
    largest = []
    for intervals in (10, 20, 40):
        problem = downhill_walk(name, intervals + 1, **parameters).problem
        solution = st.solve(problem, st.walking.guess_from_simulation(passive_step, problem), progress=False)
        assert solution.success
        largest.append(solution.discretisation_error.max_q)
    ratios = np.array(largest[:-1]) / np.array(largest[1:])
    assert np.all((ratios > accepted[0]) & (ratios < accepted[1])), (expected, largest, ratios)


def test_an_uneven_mesh_gives_the_same_gait(passive, passive_step):
    """Hermite-Simpson on a mesh three times finer in its first half than in its second: the node
    instants are the mesh's, and the gait is the simulator's within the error of the coarse half's
    intervals (h = T/8: ~2e-5 s on an even mesh of that h; measured 4e-6 s, 1e-6 rad)."""
    mesh = np.concatenate([np.linspace(0, 0.5, 13), np.linspace(0.5, 1, 5)[1:]])
    problem = downhill_walk("hermite-simpson", mesh.size, mesh=tuple(mesh)).problem
    solution = st.solve(problem, st.walking.guess_from_simulation(passive_step, problem), progress=False)
    assert solution.success and solution.max_abs_torque < 1e-9
    points = problem.transcription.fractions()
    np.testing.assert_allclose(solution.t, solution.period * points, rtol=1e-14, atol=1e-15)
    period_error, state_error = errors_against_the_simulator(solution, passive)
    assert period_error < 2e-5 and state_error < 1e-5, (period_error, state_error)
    error = solution.discretisation_error.q
    assert error[12:].min() > 10 * error[:12].max()  # the coarse intervals are the inaccurate ones


def test_hermite_simpson_torque_squared_counts_every_instant(walker):
    """The seed's sum of squared torques with Hermite-Simpson sums over all 2 nodes - 1 instants,
    midpoints included, each once: at the guess it equals Pinocchio's numeric RNEA at the guess's
    q, v, a summed there. With integral = true the quadrature is Simpson's rule, exact for a cubic."""
    transcription = st.transcriptions.HermiteSimpson(nodes=5, mesh=(0.0, 0.1, 0.45, 0.7, 1.0))
    problem = st.Problem(system=walker, transcription=transcription, objectives=[st.objectives.TorqueSquared()])
    guess = st.walking.linear_walker_guess(problem, 0.3, 1.0)
    nlp, nodes = problem.build(guess)
    f, q, v, a, t, integral = casadi.Function("at_guess", [nlp.x], [
        nlp.f, nodes.q, nodes.v, nodes.a, nodes.time, nodes.integral(nodes.time ** 3)])(nlp.x0)
    q, v, a = np.array(q), np.array(v), np.array(a)
    data = walker.model.pinocchio.createData()
    tau = np.array([pin.rnea(walker.model.pinocchio, data, q[:, k], v[:, k], a[:, k]) for k in range(q.shape[1])])
    assert q.shape[1] == 9
    assert float(f) == pytest.approx(np.sum(tau ** 2), rel=1e-12)
    duration = float(np.array(t)[0, -1])
    assert duration == pytest.approx(guess.dt * 8)
    assert float(integral) == pytest.approx(duration ** 4 / 4, rel=1e-13)


def test_even_mesh_integral_is_the_trapezoidal_rule(walker):
    """TorqueSquared(integral=True) is the trapezoidal rule over the nodes where Newton's laws hold:
    finite differences impose them at interior nodes only, each weighing dt (the seed's sum);
    the trapezoidal and shooting transcriptions at every node, the two ends weighing dt / 2."""
    for transcription in (st.transcriptions.Trapezoidal(7), st.transcriptions.FiniteDifferences(7), st.transcriptions.MultipleShooting(7)):
        problem = st.Problem(system=walker, transcription=transcription,
                             objectives=[st.objectives.TorqueSquared(integral=True)])
        nlp, nodes = problem.build(st.walking.linear_walker_guess(problem, 0.3, 1.0))
        f, tau, dt = casadi.Function("at_guess", [nlp.x], [nlp.f, nodes.tau, nodes.dt])(nlp.x0)
        squared = np.sum(np.array(tau) ** 2, axis=0)
        if transcription.name != "finite-differences":
            squared[[0, -1]] /= 2
        assert float(f) == pytest.approx(float(dt) * np.sum(squared), rel=1e-12), transcription.name


def test_shooting_interval_is_rk4(walker):
    """One interval of multiple shooting is classic RK4 over ABA with linearly varying torques,
    written out here with Pinocchio's numeric ABA (2 substeps of h/2)."""
    model = walker.model
    shooting = st.transcriptions.MultipleShooting(nodes=3, substeps=2)
    q0, v0 = np.array([-0.2, 0.4]), np.array([1.0, -0.5])
    tau0, tau1, h = np.array([0.3, -0.1]), np.array([-0.2, 0.5]), 0.05
    q_end, v_end = shooting.interval(model)(q0, v0, tau0, tau1, h)
    data = model.pinocchio.createData()

    def rate(y, s):
        return np.concatenate([y[2:], pin.aba(model.pinocchio, data, y[:2], y[2:], tau0 + s * (tau1 - tau0))])

    y, step = np.concatenate([q0, v0]), h / 2
    for s in (0.0, 0.5):
        k1 = rate(y, s)
        k2 = rate(y + step / 2 * k1, s + 0.25)
        k3 = rate(y + step / 2 * k2, s + 0.25)
        k4 = rate(y + step * k3, s + 0.5)
        y = y + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(np.concatenate([np.ravel(q_end), np.ravel(v_end)]), y, rtol=1e-12, atol=1e-13)


def test_the_discretisation_error_of_the_true_motion_is_the_integrators(walker, passive, passive_step):
    """The simulated passive step itself, as a motion on 41 nodes: re-integrating each interval
    reproduces the next node to the two integrators' tolerances (1e-12; measured ~1e-12). Moving
    node 10 by 1e-4 rad shows in the interval ending there by exactly that, and in the one starting
    there by about that, and nowhere else."""
    from types import SimpleNamespace

    problem = st.Problem(system=walker, transcription=st.transcriptions.Trapezoidal(41), objectives=[st.objectives.TorqueSquared()])
    step = simulate_step(walker, passive.q, passive.v, samples=41)
    motion = SimpleNamespace(t=step.t, q=step.q.copy(), v=step.v, tau=np.zeros((41, 2)),
                             actuated=["root_joint", "hip_joint"])
    exact = st.transcriptions.discretisation_error(problem, motion)
    assert exact.max_q < 1e-10 and exact.max_v < 1e-9, (exact.max_q, exact.max_v)
    motion.q[10, 1] += 1e-4
    moved = st.transcriptions.discretisation_error(problem, motion)
    assert moved.q[9] == pytest.approx(1e-4, rel=1e-5)
    assert 0.5e-4 < moved.q[10] < 2e-4
    assert np.delete(moved.q, [9, 10]).max() < 1e-10


@pytest.mark.parametrize("make, message", [
    (lambda: st.transcriptions.HermiteSimpson(nodes=1), r"hermite-simpson: nodes must be an integer >= 2, got 1"),
    (lambda: st.transcriptions.MultipleShooting(substeps=0), r"multiple-shooting: substeps must be an integer >= 1, got 0"),
    (lambda: st.transcriptions.Trapezoidal(nodes=3, mesh=(0, 1)), r"trapezoidal: mesh has 2 fractions for nodes = 3; give one per node"),
    (lambda: st.transcriptions.HermiteSimpson(nodes=3, mesh=(0, 0.6, 0.5)), r"mesh must increase strictly from 0 .* to 1"),
    (lambda: st.transcriptions.MultipleShooting(nodes=2, mesh=(0.1, 1)), r"mesh must increase strictly from 0"),
    (lambda: st.transcriptions.HermiteSimpson(nodes=2, mesh="even"), r"mesh must be a list of numbers"),
])
def test_bad_transcription_settings_are_refused(make, message):
    with pytest.raises(st.ProblemError, match=message):
        make()


def test_a_free_flyer_model_is_refused_by_the_new_transcriptions():
    model = st.Model.from_urdf(st.model.compass_walker_urdf(), root="free-flyer")
    for transcription in (st.transcriptions.HermiteSimpson(4), st.transcriptions.MultipleShooting(4)):
        problem = st.Problem(model=model, transcription=transcription, objectives=[st.objectives.TorqueSquared()])
        guess = st.Guess(q=np.tile(model.neutral()[:, None], (1, len(st.transcriptions.node_fractions(transcription)))), dt=0.1)
        with pytest.raises(st.ProblemError, match=rf"{transcription.name}: the model has nq = 8 .* and nv = 7 .*needs q. = v"):
            problem.build(guess)


def test_the_problem_file_names_the_transcription(tmp_path):
    """[transcription] name and its parameters (mesh, substeps) from a file; the override wins."""
    text = st.problem_files.loader.find_problem("downhill-walk").read_text()
    path = tmp_path / "walk.toml"
    path.write_text(text.replace('name = "trapezoidal"\nnodes = 100',
                                 'name = "multiple-shooting"\nnodes = 5\nsubsteps = 3\nmesh = [0, 0.1, 0.5, 0.9, 1]'))
    loaded = st.load_problem(path)
    assert loaded.problem.transcription == st.transcriptions.MultipleShooting(5, substeps=3, mesh=(0.0, 0.1, 0.5, 0.9, 1.0))
    assert loaded.guess.q.shape == (2, 5)
    np.testing.assert_allclose(loaded.guess.q[0], np.radians(30) * (2 * np.array([0, 0.1, 0.5, 0.9, 1]) - 1))
    loaded = st.load_problem("downhill-walk", nodes=6, transcription="hermite-simpson")
    assert loaded.problem.transcription == st.transcriptions.HermiteSimpson(6) and loaded.guess.q.shape == (2, 11)
    assert loaded.metadata["overrides"] == {"transcription.name": "hermite-simpson", "transcription.nodes": 6}


@pytest.mark.parametrize("change, message", [
    ('name = "multiple-shooting"\nnodes = 10\nsubsteps = 0',
     r"transcription: multiple-shooting: substeps must be an integer >= 1, got 0"),
    ('name = "hermite-simpson"\nnodes = 4\nmesh = [0, 0.5, 1]',
     r"transcription: hermite-simpson: mesh has 3 fractions for nodes = 4; give one per node"),
    ('name = "trapezoidal"\nnodes = 4\nmesh = [0, "a", 0.5, 1]',
     r"transcription.mesh: must be an array of finite numbers \(trapezoidal.mesh\), got an array of 4"),
    ('name = "finite-differences"\nnodes = 10\nmesh = [0, 1]',
     r"transcription.mesh: 'finite_differences' has no parameter 'mesh'; parameters: nodes"),
    ('name = "simpson"\nnodes = 10',
     r"transcription.name: unknown transcription 'simpson'; known: b_spline, finite_differences, hermite_simpson, "
     r"multiple_shooting, trapezoidal"),
])
def test_bad_transcriptions_in_problem_files_are_refused(tmp_path, change, message):
    text = st.problem_files.loader.find_problem("downhill-walk").read_text()
    path = tmp_path / "walk.toml"
    path.write_text(text.replace('name = "trapezoidal"\nnodes = 100', change))
    with pytest.raises(st.ProblemError, match=message) as caught:
        st.load_problem(path)
    assert str(caught.value).startswith(f"{path}: ") and "\n" not in str(caught.value)


def test_the_command_line_takes_a_transcription(tmp_path, capsys):
    """`spacetime solve --transcription`: the results folder has every instant (2 nodes - 1 with
    Hermite-Simpson) and the discretisation error per interval; a wrong name is one error line."""
    from spacetime.cli import main

    out = tmp_path / "walk"
    code = main(["solve", "downhill-walk", "--transcription", "hermite-simpson", "--nodes", "6", "--quiet", "--no-report",
                 "--out", str(out)])
    results = st.load_results(out)
    assert code == (0 if results["success"] else 1)
    assert results["nodes"] == 11 and results["problem_file"]["overrides"]["transcription.name"] == "hermite-simpson"
    assert len(results["discretisation_error"]["q_rad"]) == 5
    capsys.readouterr()
    assert main(["solve", "downhill-walk", "--transcription", "simpson", "--out", str(tmp_path / "no")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "transcription.name (override): unknown transcription 'simpson'" in err
    assert not (tmp_path / "no").exists()
