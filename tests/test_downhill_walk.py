"""The seed's two experiments: the spacetime-constraints walker, started from linear guesses far
from the passive gait, must find that gait (zero torque) and agree with the forward simulation.

The independent reference is the hybrid simulator's limit cycle (scipy DOP853 at 1e-12 and Newton
shooting to 1e-10, tests/test_limit_cycle.py checks it against published gaits). The transcriptions
are second order in dt, so their gait differs from the continuous one by O(dt^2): at 100 nodes that
is ~1e-4 s in period and ~3e-5 rad in angle, and the study below shows it falling four-fold per
halving of dt.
"""

import math

import numpy as np
import pytest

import spacetime as st

SLOPE = 0.0525
SEED_GUESSES = {"+-1 deg, +-3 deg/s": (1.0, 3.0), "+-30 deg, +-90 deg/s": (30.0, 90.0)}


@pytest.fixture(scope="module")
def walker():
    return st.walking.Walker.compass(slope=SLOPE)


@pytest.fixture(scope="module")
def passive(walker):
    """The passive gait from the simulator, seeded near it (the README's numbers)."""
    return st.walking.find_limit_cycle(walker, [-0.27, 0.54], [1.09, -0.72])


def downhill_walk(walker, transcription, actuated=None):
    """The seed's problem as in problems/downhill-walk.toml."""
    return st.Problem(
        system=walker, transcription=transcription, actuated=actuated, name="downhill-walk",
        constraints=[st.constraints.JointRange("root_joint", -math.pi / 2, math.pi / 2),
                     st.constraints.JointRange("hip_joint", -math.pi / 2, math.pi / 2),
                     st.constraints.Duration(0.1, 1.0), st.constraints.Periodicity("heel_strike"), st.walking.HeelStrike(0.05),
                     st.walking.SwingFootClearance()],
        objectives=[st.objectives.TorqueSquared()])


def seed_guess(problem, amplitude_deg, rate_deg_per_s):
    return st.walking.linear_walker_guess(problem, math.radians(amplitude_deg), math.radians(rate_deg_per_s))


def assert_is_the_passive_gait(solution, passive, torque_bound):
    """Torque ~0; the state just after heel strike (first node) and the period equal the
    simulator's limit cycle to 1e-4 rad and 1e-4 s (the discretisation error at 100 nodes is
    ~3e-5 rad and ~8e-5 s); the whole trajectory follows the simulated step to 2e-4 rad."""
    assert solution.success, solution.status
    assert solution.max_abs_torque < torque_bound
    np.testing.assert_allclose(solution.q[0], passive.q, atol=1e-4)
    assert solution.period == pytest.approx(passive.period, abs=1e-4)
    simulated = np.column_stack([np.interp(solution.t, passive.step.t - passive.step.t[0], passive.step.q[:, j])
                                 for j in range(2)])
    assert np.abs(solution.q - simulated).max() < 2e-4


@pytest.mark.parametrize("guess", SEED_GUESSES, ids=list(SEED_GUESSES))
def test_seed_experiment_finds_the_passive_gait(walker, passive, guess):
    """Both seed guesses, with the shipped problem's transcription (trapezoidal, 100 nodes) and
    the multistart: the exact zero-torque orbit of the discrete problem is reached to 1e-9 N m
    (IPOPT at tol 1e-10, polished without gradient scaling; measured 4e-11)."""
    problem = downhill_walk(walker, st.transcriptions.Trapezoidal(100))
    solution = st.solve_multistart(problem, seed_guess(problem, *SEED_GUESSES[guess]), progress=False)
    assert_is_the_passive_gait(solution, passive, torque_bound=1e-9)
    # The sum of squared torques reached its lower bound 0: the multistart stopped at that start
    assert solution.multistart["certified_start"] is not None
    assert len(solution.starts) == solution.multistart["certified_start"] + 1 <= 10


def test_seed_transcription_finds_the_passive_gait_from_the_30_degree_guess(walker, passive):
    """The seed's own finite differences (dt and q only). Its torques converge to ~1e-5 N m only:
    IPOPT stops at its acceptable level there (measured 1e-5 to 2e-5), so the bound is 1e-4 N m,
    still five orders below the 10-20 N m of the local minima."""
    problem = downhill_walk(walker, st.transcriptions.FiniteDifferences(100))
    solution = st.solve_multistart(problem, seed_guess(problem, 30, 90), progress=False)
    assert_is_the_passive_gait(solution, passive, torque_bound=1e-4)


@pytest.mark.slow
@pytest.mark.parametrize("nodes, shift", [(100, 0.0), (99, 0.0), (100, 1e-9)],
                         ids=["100 nodes", "99 nodes", "guess + 1e-9 rad"])
def test_seed_transcription_finds_the_passive_gait_from_the_1_degree_guess(walker, passive, nodes, shift):
    """The seed's finite differences from +-1 deg, the hard case: with the multistart's monotone
    barrier started at mu = 1 all ten starts ended in the grazing-foot minimum (0.5935 s, 0.22
    N m), and whether one start escaped it depended on the last bits of the guess (1 of 10 at 101
    nodes or with the guess shifted by 1e-9 rad, 0 of 10 at 99 and 100 nodes). From mu = 100 the
    barrier keeps the swing foot off the slope in the first steps: 4, 1 and 4 of the ten starts
    reach the passive gait in these three cases (4 of 10 at 101 nodes, with -1e-9 rad). The same
    bound as from +-30 deg: IPOPT stops at its acceptable level (torques measured 2e-7 to 2e-6)."""
    problem = downhill_walk(walker, st.transcriptions.FiniteDifferences(nodes))
    guess = seed_guess(problem, 1, 3)
    solution = st.solve_multistart(problem, st.Guess(q=guess.q + shift, dt=guess.dt), progress=False)
    assert_is_the_passive_gait(solution, passive, torque_bound=1e-4)


def test_one_local_solve_is_not_enough(walker):
    """Why the multistart exists: a single IPOPT solve from the +-30 deg guess at its own duration
    ends in a local minimum with torques of newton-metres, not in the passive gait."""
    problem = downhill_walk(walker, st.transcriptions.Trapezoidal(100))
    solution = st.solve(problem, seed_guess(problem, 30, 90), progress=False)
    assert solution.success and solution.max_abs_torque > 1.0


def test_discretisation_error_shrinks_as_the_square_of_dt(walker, passive):
    """Trapezoidal collocation is second order: the error of the period and of the state after
    heel strike against the simulator falls about four-fold each time the number of intervals
    doubles (ratios measured 3.9-4.1; accepted 3.3-4.7). Each solve is warm-started from the
    previous solution resampled, so only local convergence is at stake here; like the multistart's
    polish, those solves run without IPOPT's gradient-based scaling, so that tol applies to the
    objective in its own units (with it, one solve stopped at 1.3e-8 N m; without, 1e-11 in 7-8
    iterations)."""
    errors, guess = [], None
    for intervals in (25, 50, 100, 200):
        problem = downhill_walk(walker, st.transcriptions.Trapezoidal(intervals + 1))
        if guess is None:
            guess = seed_guess(problem, 30, 90)
            solution = st.solve_multistart(problem, guess, progress=False)
        else:
            s = np.linspace(0, 1, intervals + 1)
            q = np.column_stack([np.interp(s, np.linspace(0, 1, len(previous.t)), previous.q[:, j]) for j in range(2)])
            solution = st.solve(problem, st.Guess(q=q.T, dt=previous.period / intervals),
                                {"nlp_scaling_method": "none"}, progress=False)
        assert solution.success and solution.max_abs_torque < 1e-8
        errors.append((abs(solution.period - passive.period), np.abs(solution.q[0] - passive.q).max()))
        previous = solution
    errors = np.array(errors)
    ratios = errors[:-1] / errors[1:]
    assert np.all((ratios > 3.3) & (ratios < 4.7)), (errors, ratios)
    assert errors[-1, 0] < 2e-5 and errors[-1, 1] < 1e-5  # 200 intervals: well inside the 1e-4 aims


def test_hip_motor_only_still_finds_the_passive_gait(walker, passive):
    """The variant with only a hip motor: the stance ankle's torque is constrained to zero at
    every node ("unactuated"), which the passive gait satisfies, so it is still the optimum."""
    problem = downhill_walk(walker, st.transcriptions.Trapezoidal(100), actuated=["hip_joint"])
    solution = st.solve_multistart(problem, seed_guess(problem, 30, 90), progress=False)
    assert solution.actuated == ["hip_joint"] and solution.tau.shape == (100, 1)
    assert_is_the_passive_gait(solution, passive, torque_bound=1e-9)


def test_an_infeasible_problem_names_its_violated_constraints(walker):
    """A step of at least 0.5 m with the hip limited to +-10 deg (legs of 1 m reach 2 sin 5 deg =
    0.17 m at most): IPOPT fails and the solution lists the violated blocks by module and node."""
    problem = st.Problem(
        system=walker, transcription=st.transcriptions.Trapezoidal(20), name="cramped",
        constraints=[st.constraints.JointRange("hip_joint", math.radians(-10), math.radians(10)), st.constraints.Periodicity("heel_strike"),
                     st.walking.HeelStrike(min_step_length=0.5)],
        objectives=[st.objectives.TorqueSquared()])
    solution = st.solve(problem, seed_guess(problem, 5, 15), progress=False)
    assert not solution.success
    assert solution.violations, solution.status
    modules = {v["module"] for v in solution.violations}
    assert modules & {"heel_strike(step length)", "joint_range(hip_joint)"}, modules
    assert all(isinstance(v["node"], int) for v in solution.violations)
