"""The Witkin-Kass two-step solver, CasADi's SQP, and the B-spline transcription.

Independent references: the closed-form optimum of the classic two-point boundary value problem
(a point mass moved between two rests in a given time with the least squared force: a cubic
position, a force linear in time), IPOPT on the very same NLP, and the passive limit cycle of
the hybrid simulator (scipy, tolerances 1e-12; checked in tests/test_limit_cycle.py).
"""

import math

import numpy as np
import pytest

import spacetime as st
from spacetime.solvers.witkin_kass import WitkinKassOptions
from test_downhill_walk import downhill_walk, seed_guess

MASS, DURATION, DISTANCE = 2.0, 1.0, 0.5
# The seed's iteration as the seed describes it: the objective's Hessian alone, inequalities by an
# active set (the default has the Lagrangian's Hessian and a log barrier on the inequalities).
SEED = {"hessian": "objective", "inequalities": "active-set"}
VARIANTS = [{}, SEED, {"hessian": "objective"}, {"inequalities": "active-set"}]
POINT_MASS = f"""<robot name="point_mass"><link name="base"/>
<link name="mass"><inertial><mass value="{MASS}"/><origin xyz="0 0 0"/>
<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="slider" type="prismatic"><parent link="base"/><child link="mass"/><axis xyz="1 0 0"/>
<limit lower="-10" upper="10" effort="100" velocity="10"/></joint></robot>"""


def rest_to_rest(transcription):
    """Move the mass by DISTANCE along x (horizontal: gravity does no work) in DURATION, from
    rest to rest, least sum of squared forces. Continuous optimum: x = L (3 s^2 - 2 s^3) with
    s = t / T, force u = m L (6 - 12 s) / T^2."""
    model = st.Model.from_urdf(POINT_MASS, root="fixed")
    return st.Problem(model=model, transcription=transcription, name="rest-to-rest",
                      constraints=[st.constraints.Duration(DURATION, DURATION),
                                   st.constraints.FixedState("initial", q=[0.0], v=[0.0]),
                                   st.constraints.FixedState("final", q=[DISTANCE], v=[0.0])],
                      objectives=[st.objectives.TorqueSquared()])


def cubic(t):
    s = t / DURATION
    return DISTANCE * (3 * s**2 - 2 * s**3), MASS * DISTANCE * (6 - 12 * s) / DURATION**2


@pytest.fixture(scope="module")
def walker():
    return st.walking.Walker.compass(slope=0.0525)


@pytest.fixture(scope="module")
def passive(walker):
    return st.walking.find_limit_cycle(walker, [-0.27, 0.54], [1.09, -0.72])


@pytest.mark.parametrize("solver, options", [("witkin-kass", v) for v in VARIANTS] + [("sqpmethod", {})],
                         ids=["witkin-kass", "witkin-kass-seed", "witkin-kass-objective-barrier",
                              "witkin-kass-lagrangian-active-set", "sqpmethod"])
def test_rest_to_rest_matches_ipopt_and_the_cubic(solver, options):
    """Trapezoidal collocation at 41 nodes, started at rest with a wrong duration. Both solvers
    solve the same NLP as IPOPT, so they must agree with it to solver tolerance (1e-6 N m; measured
    witkin-kass 1e-10). The discrete optimum differs from the continuous cubic by the
    discretisation: measured 1.8e-3 m in position (bound 3e-3 m), and the end nodes' forces are
    about half the continuous ones (the sum weights them like interior nodes), so forces are
    compared at the middle third only (measured 0.23 N of 2 to 6 N; bound 0.3 N)."""
    n = 41
    problem = rest_to_rest(st.transcriptions.Trapezoidal(n))
    guess = st.Guess(q=np.zeros((1, n)), dt=0.7 * DURATION / (n - 1))
    reference = st.solve(problem, guess, progress=False)
    solution = st.solve(problem, guess, progress=False, solver=solver, options=options)
    assert solution.success and solution.solver == solver, solution.status
    assert solution.max_constraint_violation < 1e-9
    np.testing.assert_allclose(solution.tau, reference.tau, atol=1e-6)
    assert solution.objective == pytest.approx(reference.objective, rel=1e-9)
    x, u = cubic(solution.t)
    assert np.abs(solution.q[:, 0] - x).max() < 3e-3
    middle = slice(n // 3, 2 * n // 3)
    assert np.abs(solution.tau[middle, 0] - u[middle]).max() < 0.3


@pytest.mark.parametrize("options", [{}, SEED], ids=["default", "seed"])
def test_witkin_kass_log_and_result_fields(options):
    """The iteration log has one entry per iteration, ends feasible, and the Solution carries
    the same fields as IPOPT's."""
    problem = rest_to_rest(st.transcriptions.Trapezoidal(21))
    solution = st.solve(problem, st.Guess(q=np.zeros((1, 21)), dt=0.05), progress=False, solver="witkin-kass",
                        options=options)
    assert solution.iterations == len(solution.log) > 1
    assert solution.log[0]["violation"] == pytest.approx(DISTANCE)  # the guess: at rest at 0, the end at L
    assert solution.log[-1]["violation"] < 1e-10
    assert {"objective_step", "projection_step", "step", "alpha", "regularisation", "active"} <= set(solution.log[0])
    assert solution.violations == [] and solution.solve_time_s > 0 and solution.build_time_s > 0


def test_bspline_of_one_cubic_piece_is_the_closed_form():
    """With 4 control points of degree 3 the spline is one cubic polynomial, and the four
    boundary conditions leave exactly one: the closed-form optimum, at every node and between
    (positions to 1e-12 m, forces to 1e-9 N: only rounding)."""
    problem = rest_to_rest(st.transcriptions.BSpline(nodes=15, control_points=4, degree=3))
    solution = st.solve(problem, st.Guess(q=np.zeros((1, 15)), dt=0.05), progress=False, solver="witkin-kass",
                        options=SEED)
    assert solution.success
    x, u = cubic(solution.t)
    np.testing.assert_allclose(solution.q[:, 0], x, atol=1e-12)
    np.testing.assert_allclose(solution.tau[:, 0], u, atol=1e-9)


def test_bspline_basis_is_a_partition_of_unity_with_exact_derivatives():
    """The clamped basis sums to 1 (so a constant is representable), and its derivative
    matrices match central differences of the basis (O(h^2) with h = 1e-5: 1e-6)."""
    from spacetime.transcriptions.bspline import bspline_basis

    s = np.linspace(0.01, 0.99, 37)
    B0, B1, B2 = bspline_basis(9, 5, s)
    np.testing.assert_allclose(B0.sum(axis=1), 1.0, atol=1e-12)
    h = 1e-5
    plus, minus = bspline_basis(9, 5, s + h)[0], bspline_basis(9, 5, s - h)[0]
    np.testing.assert_allclose(B1, (plus - minus) / (2 * h), atol=1e-6)
    plus1, minus1 = bspline_basis(9, 5, s + h)[1], bspline_basis(9, 5, s - h)[1]
    np.testing.assert_allclose(B2, (plus1 - minus1) / (2 * h), atol=1e-4)


def test_witkin_kass_finds_the_passive_gait_on_the_bspline_walker(walker, passive):
    """The seed's +-30 deg guess, at its own duration (0.667 s), with the B-spline transcription
    (20 control points, 100 collocation nodes): one solve with the seed's iteration (objective
    Hessian, active set) reaches the passive gait.
    The spline cannot represent the passive gait exactly, so torques are ~2e-3 N m, not zero
    (measured 1.66e-3; bound 5e-3), but the state after heel strike and the period equal the
    simulator's limit cycle to 1e-4 rad and 1e-5 s (measured 2e-8 rad and 3e-8 s), and the
    period equals IPOPT's gait of the shipped problem (trapezoidal, 0.734539 s) to 1e-4 s."""
    problem = downhill_walk(walker, st.transcriptions.BSpline(nodes=100, control_points=20))
    solution = st.solve(problem, seed_guess(problem, 30, 90), progress=False, solver="witkin-kass", options=SEED)
    assert solution.success, solution.status
    assert solution.max_abs_torque < 5e-3
    np.testing.assert_allclose(solution.q[0], passive.q, atol=1e-4)
    assert solution.period == pytest.approx(passive.period, abs=1e-5)
    assert solution.period == pytest.approx(0.734539, abs=1e-4)


@pytest.mark.slow
def test_default_witkin_kass_reaches_ipopt_on_the_bspline_walker(walker):
    """The default iteration (Lagrangian's Hessian, barrier) on the B-spline walker (20 control
    points, 100 nodes) from the +-30 deg guess at its own duration ends on IPOPT's solution of
    the very same NLP (st.solve's default: adaptive barrier): angles at every node to 1e-4 rad
    and the period to 1e-6 s (measured 7e-7 rad and 3e-7 s: both solvers' tolerances on a
    problem whose optimum has 1.7e-3 N m of torque). Without the switching condition in its line
    search (a nearly feasible descent step taken on the objective's Armijo test) it crawled for
    1000 iterations at 3 N m: the penalty rejected full steps whose violation grew as alpha^2."""
    problem = downhill_walk(walker, st.transcriptions.BSpline(nodes=100, control_points=20))
    guess = seed_guess(problem, 30, 90)
    solution = st.solve(problem, guess, progress=False, solver="witkin-kass")
    reference = st.solve(problem, guess, progress=False)
    assert reference.success and solution.success, (reference.status, solution.status)
    np.testing.assert_allclose(solution.q, reference.q, atol=1e-4)
    assert solution.period == pytest.approx(reference.period, abs=1e-6)


def test_unknown_solver_is_a_clear_error():
    problem = rest_to_rest(st.transcriptions.Trapezoidal(5))
    with pytest.raises(st.SolverError, match=r"unknown solver 'snopt'; choices: ipopt, witkin-kass, sqpmethod"):
        st.solve(problem, st.Guess(q=np.zeros((1, 5)), dt=0.25), progress=False, solver="snopt")


def test_unknown_witkin_kass_option_names_the_accepted_ones():
    with pytest.raises(st.SolverError, match=r"witkin-kass: unknown option 'maxiter'; accepted: max_iter, "):
        WitkinKassOptions.from_dict({"maxiter": 3})
    with pytest.raises(st.SolverError, match=r"option 'max_iter' must be an integer"):
        WitkinKassOptions.from_dict({"max_iter": 2.5})
    with pytest.raises(st.SolverError, match=r"option 'hessian' must be one of lagrangian, objective, got 'gauss'"):
        WitkinKassOptions.from_dict({"hessian": "gauss"})
    with pytest.raises(st.SolverError, match=r"option 'inequalities' must be one of barrier, active-set, got 1"):
        WitkinKassOptions.from_dict({"inequalities": 1})


@pytest.mark.parametrize("parameters, message", [
    ({"control_points": 3, "degree": 3}, r"a degree-3 spline needs at least 4 control points, got 3"),
    ({"degree": 1}, r"degree must be at least 2"),
    ({"nodes": 5, "control_points": 20}, r"5 nodes are too few for 20 control points"),
])
def test_bad_bspline_parameters(parameters, message):
    with pytest.raises(st.ProblemError, match=message):
        st.transcriptions.BSpline(**parameters)


@pytest.mark.slow
def test_seed_iteration_reaches_the_ipopt_gait_through_the_bspline(walker):
    """The seed's experiment from the +-30 deg guess with the seed's iteration (objective
    Hessian, active set): first on the reduced B-spline parameterisation (20 control points),
    then, warm-started from that motion, on the shipped problem's trapezoidal collocation at 100
    nodes. It ends on IPOPT's passive gait of that problem (the multistart's, computed here):
    angles at every node to 1e-4 rad (measured 1e-9), period to 1e-6 s, torques ~0 (measured
    1.4e-11 N m). Started directly on the trapezoidal problem, this variant ends in the
    grazing-foot local minimum (see README)."""
    coarse = downhill_walk(walker, st.transcriptions.BSpline(nodes=100, control_points=20))
    first = st.solve(coarse, seed_guess(coarse, 30, 90), progress=False, solver="witkin-kass", options=SEED)
    assert first.success, first.status
    fine = downhill_walk(walker, st.transcriptions.Trapezoidal(100))
    solution = st.solve(fine, st.Guess(q=first.q.T.copy(), dt=first.dt), progress=False, solver="witkin-kass",
                        options=SEED)
    reference = st.solve_multistart(fine, seed_guess(fine, 30, 90), progress=False)
    assert solution.success, solution.status
    assert solution.max_abs_torque < 1e-8
    np.testing.assert_allclose(solution.q, reference.q, atol=1e-4)
    assert solution.period == pytest.approx(reference.period, abs=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("amplitude_deg, rate_deg_per_s", [(1, 3), (30, 90)], ids=["+-1 deg", "+-30 deg"])
def test_witkin_kass_reaches_the_ipopt_gait_from_both_seed_guesses(walker, amplitude_deg, rate_deg_per_s):
    """The seed's experiments as the seed ran them: one Witkin-Kass solve from each linear guess
    at its own duration, directly on the shipped problem (trapezoidal, 100 nodes), default
    options (the Lagrangian's Hessian, the inequalities in a log barrier). It ends on the passive
    gait that IPOPT's multistart finds from the same guess (computed here): the angles at every
    node to 1e-4 rad and the period to 1e-6 s (measured 4e-10 / 1e-9 rad and 2e-10 / 5e-10 s: both
    solvers' tolerances), torques below 1e-7 N m (measured 2e-9 / 8e-9: the barrier's last mu)
    against the 0.15-10 N m of the local minima. A single IPOPT start ends in such a minimum
    from either guess."""
    problem = downhill_walk(walker, st.transcriptions.Trapezoidal(100))
    guess = seed_guess(problem, amplitude_deg, rate_deg_per_s)
    solution = st.solve(problem, guess, progress=False, solver="witkin-kass")
    reference = st.solve_multistart(problem, guess, progress=False)
    assert solution.success, solution.status
    assert solution.max_constraint_violation < 1e-8
    assert solution.max_abs_torque < 1e-7
    np.testing.assert_allclose(solution.q, reference.q, atol=1e-4)
    assert solution.period == pytest.approx(reference.period, abs=1e-6)
