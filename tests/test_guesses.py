"""Initial guesses from a previous solution, a forward simulation and a results folder, in Python and
in problem files ([guess] name = "simulation" | "results"), and every error a user can reach."""

import pathlib
import textwrap

import numpy as np
import pytest

import spacetime as st
from spacetime.walking.simulate import seed_initial_state, simulate, simulate_step

PROBLEM = textwrap.dedent("""\
    name = "walk"

    [model]
    urdf = "models/compass_walker.urdf"

    [walker]
    stance_foot = "stance_foot"
    swing_foot = "swing_foot"
    slope = 0.0525

    [transcription]
    name = "hermite-simpson"
    nodes = 11

    [[constraints]]
    module = "duration"
    lower = 0.1
    upper = 1.0

    [[constraints]]
    module = "periodicity"
    transition = "heel_strike"

    [[constraints]]
    module = "heel_strike"

    [[objectives]]
    module = "torque_squared"

    [guess]
""")


def write(folder: pathlib.Path, guess: str) -> pathlib.Path:
    path = folder / "walk.toml"
    path.write_text(PROBLEM + textwrap.dedent(guess))
    return path


def test_a_simulated_step_is_resampled_at_the_nodes(walker, passive, small_walk):
    """The guess from a step simulated at 101 samples, at Hermite-Simpson's 21 instants, against the
    simulator asked for those instants directly: cubic Hermite interpolation between samples 7 ms
    apart is good to h^4 |q''''| / 384 ~ 1e-9 rad (tolerance 1e-8); the velocities, a cubic spline
    without accelerations, to ~1e-7 rad/s (tolerance 1e-6)."""
    problem = small_walk(st.transcriptions.HermiteSimpson(11))
    run = simulate(walker, passive.q, passive.v, 1)
    guess = st.walking.guess_from_simulation(run, problem)
    direct = simulate_step(walker, passive.q, passive.v, samples=21)
    assert guess.q.shape == (2, 21) and guess.v.shape == (2, 21)
    assert guess.dt == pytest.approx(run.steps[-1].period / 20, rel=1e-14)
    np.testing.assert_allclose(guess.q.T, direct.q, atol=1e-8)
    np.testing.assert_allclose(guess.v.T, direct.v, atol=1e-6)


def test_a_solution_seeds_another_transcription(walker, passive, small_walk):
    """A trapezoidal solution (31 nodes) resampled onto Hermite-Simpson's 41 instants: it keeps the
    duration and the end states, and the Hermite-Simpson solve from it reaches the passive gait
    within Hermite-Simpson's own error (2e-6 s at 20 intervals) in a few dozen iterations."""
    coarse = small_walk(st.transcriptions.Trapezoidal(31))
    first = st.solve(coarse, st.walking.guess_from_simulation(simulate(walker, passive.q, passive.v, 1), coarse),
                     progress=False)
    assert first.success
    fine = small_walk(st.transcriptions.HermiteSimpson(21))
    guess = st.problem.guess_from_solution(first, fine)
    assert guess.q.shape == (2, 41) and guess.dt * 40 == pytest.approx(first.period, rel=1e-14)
    np.testing.assert_allclose(guess.q[:, [0, -1]], first.q[[0, -1]].T, atol=1e-14)
    np.testing.assert_allclose(guess.v[:, [0, -1]], first.v[[0, -1]].T, atol=1e-14)
    solution = st.solve(fine, guess, progress=False)
    assert solution.success and solution.iterations < 40, (solution.status, solution.iterations)
    assert abs(solution.period - passive.period) < 2e-6


def test_problem_file_guesses_from_a_simulation_and_from_results(tmp_path, walker, passive):
    """[guess] name = "simulation" simulates the walker from the file's state (the seed's by
    default) and takes the last step; name = "results" reads a results folder beside the file.
    Each equals the Python function's guess."""
    loaded = st.load_problem(write(tmp_path, """\
        name = "simulation"
        q_deg = [-15, 30]
        v_deg_per_s = [60, -60]
        steps = 3
    """))
    q0, v0 = seed_initial_state()
    expected = st.walking.guess_from_simulation(simulate(walker, q0, v0, 3), loaded.problem)
    np.testing.assert_allclose(loaded.guess.q, expected.q, atol=1e-13)
    assert loaded.metadata["guess"] == {"name": "simulation", "q_rad": q0.tolist(), "v_rad_s": v0.tolist(), "steps": 3}
    default = st.load_problem(write(tmp_path, 'name = "simulation"\n'))
    assert default.metadata["guess"]["steps"] == 1

    solution = st.solve(loaded.problem, loaded.guess, progress=False)
    folder = st.write_results(tmp_path / "earlier", *st.io.solution_results(solution, walker, stability=False))
    from_results = st.load_problem(write(tmp_path, 'name = "results"\npath = "earlier"\n'))
    np.testing.assert_array_equal(from_results.guess.q, st.problem.guess_from_solution(solution, loaded.problem).q)
    assert from_results.metadata["guess"] == {"name": "results", "path": str(folder.resolve())}


BAD_GUESSES = [
    ('name = "spline"\n', r"guess.name: unknown guess 'spline'; known: linear, simulation, results"),
    ('name = "simulation"\nq_deg = [1, 2, 3]\n', r"guess.q_deg: must be an array of 2 numbers \(one per joint\)"),
    ('name = "simulation"\nq = [0.1, 0.2]\nq_deg = [1, 2]\n', r"guess.q: give q \(rad\) or q_deg, not both"),
    ('name = "simulation"\nsteps = 0\n', r"guess.steps: must be a positive integer, got int 0"),
    ('name = "simulation"\namplitude_deg = 3\n', r"guess.amplitude_deg: unknown key for the 'simulation' guess; "
                                                 r"accepted: name, q, q_deg, v, v_deg_per_s, steps"),
    ('name = "simulation"\nq_deg = [-60, 120]\nv_deg_per_s = [0, 0]\n',
     r"guess: the simulation for the guess failed: step 1 of 1: the walker fell"),
    ('name = "results"\n', r"guess.path: missing \(a string is required\)"),
    ('name = "results"\npath = "nowhere"\n', r"guess.path: no such results folder 'nowhere' \(looked for .*nowhere "
                                             r"and .*nowhere\)"),
]


@pytest.mark.parametrize("guess, message", BAD_GUESSES, ids=[f"case {i}" for i in range(len(BAD_GUESSES))])
def test_bad_guesses_in_problem_files_are_refused(tmp_path, guess, message):
    path = write(tmp_path, guess)
    with pytest.raises(st.ProblemError, match=message) as caught:
        st.load_problem(path)
    assert str(caught.value).startswith(f"{path}: ") and "\n" not in str(caught.value)


def test_a_results_folder_of_another_model_is_refused(tmp_path):
    """A results folder whose joints are not the problem's: named, with both joint lists."""
    folder = tmp_path / "other"
    trajectory = st.io.Trajectory(t=np.linspace(0, 1, 5), q=np.zeros((5, 3)), v=np.zeros((5, 3)), a=np.zeros((5, 3)),
                               tau=np.zeros((5, 0)), joint_names=["a", "b", "c"], actuated=[])
    metadata = {key: None for key in st.io.results.REQUIRED_KEYS}
    metadata["kind"] = "simulate"
    st.write_results(folder, metadata, trajectory)
    path = write(tmp_path, 'name = "results"\npath = "other"\n')
    with pytest.raises(st.ProblemError, match=r"guess.path: guess from results folder .*other: its joints \(a, b, c\) "
                                              r"are not the problem's \(root_joint, hip_joint\)"):
        st.load_problem(path)


def test_bad_trajectories_are_refused_in_python(walker, small_walk):
    problem = small_walk(st.transcriptions.Trapezoidal(5))
    t = np.linspace(0, 1, 4)
    with pytest.raises(st.ProblemError, match=r"guess from trajectory: q has shape \(4, 3\), expected \(4, 2\)"):
        st.problem.guess_from_trajectory(problem, t, np.zeros((4, 3)))
    with pytest.raises(st.ProblemError, match=r"its instants t must increase strictly"):
        st.problem.guess_from_trajectory(problem, t[::-1], np.zeros((4, 2)))
    with pytest.raises(st.ProblemError, match=r"needs at least 2 instants"):
        st.problem.guess_from_trajectory(problem, t[:1], np.zeros((1, 2)))
    with pytest.raises(st.ProblemError, match=r"v has non-finite values"):
        st.problem.guess_from_trajectory(problem, t, np.zeros((4, 2)), np.full((4, 2), np.nan))
    fell = simulate(walker, [-1.0, 2.0], [0.0, 0.0], 1)
    with pytest.raises(st.ProblemError, match=r"guess from a simulation: it completed no step \(step 1 of 1: "):
        st.walking.guess_from_simulation(fell, problem)
    with pytest.raises(st.ProblemError, match=r"expected a spacetime Simulation or Step, got str"):
        st.walking.guess_from_simulation("run", problem)
    with pytest.raises(st.ProblemError, match=r"initial guess v has shape \(2, 4\), expected \(2, 5\)"):
        problem.build(st.Guess(q=np.zeros((2, 5)), dt=0.1, v=np.zeros((2, 4))))
