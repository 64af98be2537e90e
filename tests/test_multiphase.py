"""Multiphase problems: two-step strides of the compass walker, checked against independent physics.

- The heel strike of a walker with unequal legs (`Walker.compass_pair`) against the impact written
  here from the point masses: angular momentum conserved about the landing foot (the only
  impulse acts there) and, for the trailing leg, about the hip (its only impulse is at the hip).
- With equal legs, the two-step periodic problem reproduces the one-step passive gait.
- With a 3% shorter left leg, the optimizer finds an asymmetric stride and the torques it costs;
  the work of the solved torques equals the change of mechanical energy (computed here from the
  point masses) in each step, and over the stride the torques' and gravity's work equals the
  kinetic energy lost in the two impacts.
- Past the period-doubling slope, the two-step problem's passive solution is the simulator's
  period-two attractor.
- Bad input: clear errors before any solve.
"""

import math

import casadi
import numpy as np
import pytest

import spacetime as st
from spacetime.errors import ProblemError, ResultsError
from spacetime.problem.multiphase import MultiphaseProblem, Phase
from spacetime.solvers.multiphase import solve_multiphase

NODES = 15  # Hermite-Simpson mesh points per step: 29 nodes, fourth order
SHORT = 0.97  # the left leg's length (m) in the discrepancy tests; the right leg is 1 m


def walk_phase(walker, name, retraction=0.0, nodes=NODES, periodic=False):
    """One step of the seed's walk (Hermite-Simpson, integral of squared torques)."""
    constraints = [st.constraints.JointRange("root_joint", -1.5, 1.5), st.constraints.JointRange("hip_joint", -1.5, 1.5),
                   st.constraints.Duration(0.1, 1.0), st.walking.HeelStrike(0.05), st.walking.SwingFootClearance(retraction)]
    if periodic:
        constraints.append(st.constraints.Periodicity("heel_strike"))
    return st.Problem(constraints=constraints, objectives=[st.objectives.TorqueSquared(integral=True)],
                      transcription=st.transcriptions.HermiteSimpson(nodes), system=walker, name=name)


def stride(walkers, retraction=0.0, nodes=NODES):
    """Two steps, left stance then right stance, periodic through the heel strike at both."""
    left, right = walkers
    return MultiphaseProblem([Phase(walk_phase(left, "left", retraction, nodes)),
                              Phase(walk_phase(right, "right", 0.0, nodes))], periodic=True, name="stride")


def discrepancy(short=SHORT):
    """Left leg `short` m (point mass at its middle), right leg 1 m: `compass_pair` stands on the left first."""
    return st.model.CompassWalkerParameters(stance_a=short / 2, stance_b=short / 2)


def stretched(solution, factor):
    """A guess with the solution's shape and `factor` times its duration."""
    return st.Guess(q=solution.q.T, dt=solution.dt * factor, v=solution.v.T / factor)


# --- the point masses, written from the geometry ------------------------------------------------------
def legs(parameters, stance_first=True):
    """((a, b) of the stance leg, (a, b) of the swing leg)."""
    stance, swing = parameters.leg("stance"), parameters.leg("swing")
    return (stance, swing) if stance_first else (swing, stance)


def point_masses(parameters, q, v, stance_first=True):
    """[(mass, position, velocity)] in the slope frame (x forward, z normal), stance foot at the
    origin: hip at L_stance (sin, cos) of the stance angle, each leg's mass a above its foot."""
    (sa, sb), (wa, wb) = legs(parameters, stance_first)
    stance, swing = q[0], q[0] + q[1]
    along = lambda angle: np.array([math.sin(angle), math.cos(angle)])
    turning = lambda angle, rate: rate * np.array([math.cos(angle), -math.sin(angle)])
    hip, hip_velocity = (sa + sb) * along(stance), (sa + sb) * turning(stance, v[0])
    return [(parameters.leg_mass, sa * along(stance), sa * turning(stance, v[0])),
            (parameters.hip_mass, hip, hip_velocity),
            (parameters.leg_mass, hip - wb * along(swing), hip_velocity - wb * turning(swing, v[0] + v[1]))]


def swing_foot(parameters, q, stance_first=True):
    (sa, sb), (wa, wb) = legs(parameters, stance_first)
    swing = q[0] + q[1]
    return (sa + sb) * np.array([math.sin(q[0]), math.cos(q[0])]) - (wa + wb) * np.array([math.sin(swing), math.cos(swing)])


def angular_momentum(masses, point):
    """About the y axis through `point` (x forward, z up)."""
    return sum(m * ((r[1] - point[1]) * u[0] - (r[0] - point[0]) * u[1]) for m, r, u in masses)


def energy(parameters, slope, q, v, stance_first=True):
    """Kinetic plus potential energy (J); gravity g (sin slope, -cos slope) in the slope frame."""
    g = st.walking.walker.STANDARD_GRAVITY * np.array([math.sin(slope), -math.cos(slope)])
    return sum(0.5 * m * u @ u - m * g @ r for m, r, u in point_masses(parameters, q, v, stance_first))


def independent_heel_strike(parameters, q, v, stance_first=True):
    """(q+, v+) from the two momentum balances, the new stance leg pivoting about the landing foot."""
    before = point_masses(parameters, q, v, stance_first)
    foot = swing_foot(parameters, q, stance_first)
    trailing_before = [before[0]]
    q_after = np.array([q[0] + q[1], -q[1]])  # the old swing leg stands, the hip angle changes sign

    def after(v_after):  # the same masses, positions unchanged, velocities of the new stance
        masses = point_masses(parameters, q_after, v_after, not stance_first)
        shift = foot  # the new stance foot is at the old swing foot
        return [(m, r + shift, u) for m, r, u in masses]

    hip = before[1][1]
    balances = lambda v_after: np.array([
        angular_momentum(after(v_after), foot),
        angular_momentum([after(v_after)[2]], hip)])  # the trailing leg is the new swing leg
    target = np.array([angular_momentum(before, foot), angular_momentum(trailing_before, hip)])
    basis = np.array([balances(e) for e in np.eye(2)]).T  # the balances are linear in v+
    return q_after, np.linalg.solve(basis, target)


def test_point_mass_geometry_is_the_urdf():
    """The test's geometry (stance foot at the origin, angles leaning forward) is the walker's."""
    parameters = discrepancy()
    for walker, first in zip(st.walking.Walker.compass_pair(parameters), (True, False)):
        q = np.array([0.3, -0.7])
        position, _ = walker.model.frame_placement("swing_foot")(q)
        np.testing.assert_allclose(np.array(position).ravel()[[0, 2]], swing_foot(parameters, q, first), atol=1e-14)


@pytest.mark.parametrize("stance_first", [True, False], ids=["short-stance", "long-stance"])
def test_unequal_leg_heel_strike_conserves_angular_momentum(stance_first):
    """The heel strike of each walker of the pair equals the impact solved from the two momentum
    balances written here. Pre-impact states: the swing foot on the slope (L_s cos th_s = L_w cos
    th_w), velocities of either sign. Tolerance: both sides are a 2 x 2 solve on numbers of
    order one, so 1e-12 is rounding; a wrong landing model (its masses at the wrong distances)
    is off by percent."""
    parameters = discrepancy(0.95)
    walker = st.walking.Walker.compass_pair(parameters)[0 if stance_first else 1]
    (sa, sb), (wa, wb) = legs(parameters, stance_first)
    rng = np.random.default_rng(3)
    for _ in range(6):
        stance = rng.uniform(0.35, 0.6)
        swing = -math.acos((sa + sb) * math.cos(stance) / (wa + wb))
        q, v = np.array([stance, swing - stance]), rng.uniform(-3, 3, 2)
        assert abs(swing_foot(parameters, q, stance_first)[1]) < 1e-14
        q_after, v_after = (np.array(x).ravel() for x in walker.heel_strike(q, v))
        q_expected, v_expected = independent_heel_strike(parameters, q, v, stance_first)
        np.testing.assert_allclose(q_after, q_expected, atol=1e-14)
        np.testing.assert_allclose(v_after, v_expected, rtol=1e-12, atol=1e-12)


def test_equal_legs_pair_is_the_interchangeable_walker():
    """With equal legs both walkers of the pair give the one-walker heel strike (to rounding)."""
    pair, single = st.walking.Walker.compass_pair(), st.walking.Walker.compass()
    q, v = np.array([0.25, -0.5]), np.array([-1.1, 0.4])
    for walker in pair:
        np.testing.assert_allclose(np.array(walker.heel_strike(q, v)[1]), np.array(single.heel_strike(q, v)[1]),
                                   rtol=1e-13, atol=1e-14)


# --- solves ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def one_step():
    problem = walk_phase(st.walking.Walker.compass(), "one-step", periodic=True)
    solution = st.solve_multistart(problem, st.walking.linear_walker_guess(problem, math.radians(30), math.radians(90)),
                                   progress=False)
    assert solution.success and solution.max_abs_torque < 1e-8
    return solution


@pytest.fixture(scope="module")
def equal_stride(one_step):
    """From the passive step stretched to 0.9 and 1.1 times its duration: the optimizer must
    make the two steps equal again."""
    return solve_multiphase(stride(st.walking.Walker.compass_pair()), [stretched(one_step, 0.9), stretched(one_step, 1.1)],
                            progress=False)


def test_equal_legs_two_steps_are_the_one_step_passive_gait(one_step, equal_stride):
    """Each step of the two-step stride is the one-step solution: the same discrete problem's
    zero-torque orbit, so the same nodes to the solver's tolerance (1e-7), torques ~0."""
    assert equal_stride.success, equal_stride.status
    assert equal_stride.max_abs_torque < 1e-7
    for phase in equal_stride.phases:
        assert abs(phase.period - one_step.period) < 1e-7
        np.testing.assert_allclose(phase.q, one_step.q, atol=1e-7)
        np.testing.assert_allclose(phase.v, one_step.v, atol=1e-6)
    assert abs(equal_stride.period - 2 * one_step.period) < 2e-7


@pytest.fixture(scope="module")
def unequal_stride(equal_stride):
    """A 3% shorter left leg, continued from the equal-leg stride. The long right leg, swinging
    while the left one stands, may pass up to the discrepancy below the slope (`retraction`)."""
    parameters = discrepancy()
    walkers = st.walking.Walker.compass_pair(parameters, slope=st.walking.Walker.compass().slope)
    problem = stride(walkers, retraction=1.0 - SHORT)
    guesses = [st.Guess(q=p.q.T, dt=p.dt, v=p.v.T) for p in equal_stride.phases]
    return parameters, walkers, solve_multiphase(problem, guesses, progress=False)


def work(solution):
    """The torques' work over a step (J): Simpson's rule on tau . v over the Hermite-Simpson nodes
    (the actuated joints are all joints here)."""
    power = np.sum(solution.tau * solution.v, axis=1)
    h = np.diff(solution.t[::2])
    return float(np.sum(h / 6 * (power[0:-1:2] + 4 * power[1::2] + power[2::2])))


def test_leg_length_discrepancy_gives_an_asymmetric_stride_and_its_energy_balances(unequal_stride):
    """The two steps differ (period and step length) and cost torque; the energy is checked
    against the point masses: per step, work of the torques = change of mechanical energy; over
    the stride, work of torques + work of gravity (M g sin(slope) x the stride length) = kinetic
    energy lost in the impacts. Tolerance: the collocation holds the dynamics to O(h^4) and
    Simpson's rule integrates the power to O(h^4); at 14 intervals per step the per-step mismatch
    measured is 6e-5 J (of works of 0.8 and 2.0 J and energies of ~100 J), so 5e-4 J."""
    parameters, walkers, solution = unequal_stride
    assert solution.success, solution.status
    left, right = solution.phases
    steps = [float(w.swing_foot_position(p.q[-1])[0]) for w, p in zip(walkers, solution.phases)]
    assert abs(left.period - right.period) > 0.05, (left.period, right.period)
    assert abs(steps[0] - steps[1]) > 0.01, steps
    assert solution.max_abs_torque > 0.1 and solution.objective > 0.1
    slope = walkers[0].slope
    works = []
    for phase, first in zip(solution.phases, (True, False)):
        works.append(work(phase))
        change = energy(parameters, slope, phase.q[-1], phase.v[-1], first) - energy(parameters, slope, phase.q[0],
                                                                                    phase.v[0], first)
        assert abs(works[-1] - change) < 5e-4, (works[-1], change)
    losses = []
    for before, after, first in ((left, right, True), (right, left, False)):
        kinetic = lambda q, v, stance_first: sum(0.5 * m * u @ u for m, _, u in point_masses(parameters, q, v,
                                                                                             stance_first))
        losses.append(kinetic(before.q[-1], before.v[-1], first) - kinetic(after.q[0], after.v[0], not first))
    assert min(losses) > 0  # an inelastic impact loses energy
    total_mass = parameters.hip_mass + 2 * parameters.leg_mass
    gravity_work = total_mass * st.walking.walker.STANDARD_GRAVITY * math.sin(slope) * sum(steps)
    assert abs(sum(works) + gravity_work - sum(losses)) < 5e-4, (sum(works), gravity_work, losses)


def test_results_folder_round_trips(tmp_path, equal_stride):
    """One folder: the phases' rows concatenated in time, with each phase's rows in `phases`."""
    metadata, trajectory = st.io.multiphase_results(equal_stride, [p.problem.walker for p in
                                                                stride(st.walking.Walker.compass_pair()).phases])
    folder = st.write_results(tmp_path / "stride", metadata, trajectory)
    loaded = st.load_results(folder)
    assert loaded["kind"] == "multiphase" and [p["name"] for p in loaded["phases"]] == ["left", "right"]
    for name, phase in zip(("left", "right"), equal_stride.phases):
        part = loaded.phase(name)
        np.testing.assert_array_equal(part.q, phase.q)
        np.testing.assert_allclose(part.t - part.t[0], phase.t, atol=1e-15)
    assert loaded["period_s"] == pytest.approx(equal_stride.period)
    assert loaded.phase("right").t[0] == pytest.approx(equal_stride.phases[0].period)
    with pytest.raises(ResultsError, match="no phase 'middle'.*left, right"):
        loaded.phase("middle")


def test_the_unequal_stride_is_drawn_as_a_walk_on_its_own_legs(tmp_path, unequal_stride):
    """The view of a multiphase walk plays its phases in turn (4 steps: two strides), each step
    standing on its own leg: step k's stance foot is pinned at the sum of the previous steps'
    lengths along the slope, and the other foot sits at the length of ITS leg from the hip
    (0.97 m on the left, 1 m on the right), checked with the closed-form geometry of the floating
    compass walker to rounding (1e-12 m). Each phase is rebuilt from its own record."""
    import spacetime.views.view as view

    parameters, walkers, solution = unequal_stride
    metadata, trajectory = st.io.multiphase_results(solution, walkers)
    results = st.load_results(st.write_results(tmp_path / "stride", metadata, trajectory))
    assert [w.model.urdf for w in st.io.results.phase_models(results)] == [w.model.urdf for w in walkers]
    played = view.motion(results, steps=4)
    assert played.steps == 4 and played.note == ""
    steps = [float(w.swing_foot_position(p.q[-1])[0]) for w, p in zip(walkers, solution.phases)]
    starts = np.cumsum([0.0] + [p.period for p in solution.phases] * 2)
    landed = np.cumsum([0.0] + steps * 2)
    left, right = SHORT, 1.0  # the floating model's "stance" leg is the left one, "swing" the right
    for time, (x, z, pitch, hip) in zip(played.times, played.configurations):
        k = min(int(np.searchsorted(starts, time, side="right")) - 1, 3)
        foot_a = np.array([x, z])
        hip_point = foot_a + left * np.array([math.sin(pitch), math.cos(pitch)])
        foot_b = hip_point - right * np.array([math.sin(pitch + hip), math.cos(pitch + hip)])
        np.testing.assert_allclose(foot_a if k % 2 == 0 else foot_b, [landed[k], 0.0], atol=1e-12)
    assert played.times[-1] == pytest.approx(starts[-1], rel=1e-12)


# --- period two ----------------------------------------------------------------------------------------
def test_period_two_gait_past_the_flip_is_the_simulators_attractor():
    """At 4.6 degrees (past the flip at 4.3909) the simulator settles on a long and a short step.
    The two-step periodic problem, started from the simulator's (unstable) period-one step
    stretched to 0.95 and 1.05 of its period, finds a zero-torque two-step gait whose step
    periods are the attractor's. Tolerance: Hermite-Simpson is fourth order; the period error
    against the simulator measured at 20 / 30 / 40 intervals per step is 1.4e-6 / 2.7e-7 / 8.9e-8 s
    (15 times smaller for half the step: fourth order), so 1e-6 s at 30. (From this guess at 10 or
    15 intervals IPOPT ends on the period-one gait, also a zero-torque two-step solution.)"""
    from spacetime.studies.bifurcation import attractor, period_one_branch
    from spacetime.walking.simulate import simulate_step

    slope = math.radians(4.6)
    period_one = period_one_branch(np.radians([3.0, 4.0, 4.6]))[-1]
    found = attractor(slope, period_one.q + 1e-4, period_one.v, transient=300, recorded=4)
    assert found.order == 2
    walker = st.walking.Walker.compass(slope=slope)
    problem = MultiphaseProblem([Phase(walk_phase(walker, "first", nodes=31)),
                                 Phase(walk_phase(walker, "second", nodes=31))], periodic=True, name="period-two")
    step = simulate_step(walker, period_one.q, period_one.v, samples=61)
    guesses = [st.problem.guess_from_trajectory(problem.phases[0].problem, (step.t - step.t[0]) * s, step.q, step.v * 1 / s)
               for s in (0.95, 1.05)]
    solution = solve_multiphase(problem, guesses, progress=False)
    assert solution.success and solution.max_abs_torque < 1e-6
    periods = sorted(p.period for p in solution.phases)
    np.testing.assert_allclose(periods, sorted(found.periods[:2]), atol=1e-6)
    assert periods[1] - periods[0] > 0.05  # not the period-one gait (0.7563 s twice)


# --- one solve path -----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def lone_step():
    """One step of the seed's walk, small enough to solve in a second, and its guess."""
    problem = walk_phase(st.walking.Walker.compass(), "lone", nodes=8, periodic=True)
    return problem, st.walking.linear_walker_guess(problem, math.radians(30), math.radians(90))


def test_a_one_phase_motion_is_solved_as_solve_solves_its_problem(lone_step):
    """solve_multiphase takes the path of solve (spacetime.solvers.dispatch): a motion of one
    non-periodic phase is that phase's NLP under the phase's labels, so IPOPT makes the same run
    (equal iterations and status; x to 1e-12, the rounding of an identical sequence of operations)."""
    problem, guess = lone_step
    single = st.solve(problem, guess, progress=False, compiled=False)
    multi = solve_multiphase(MultiphaseProblem([Phase(problem)], name="lone-motion"), [guess], progress=False,
                             compiled=False)
    assert single.success and multi.success, (single.status, multi.status)
    assert (multi.iterations, multi.status, multi.phases[0].solver) == (single.iterations, single.status, "ipopt")
    np.testing.assert_allclose(multi.x, single.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(multi.phases[0].q, single.q, rtol=0, atol=1e-12)
    assert multi.objective == pytest.approx(single.objective, rel=1e-12, abs=1e-15)


def test_a_multiphase_checkpoint_holds_the_solution_and_resumes_it(tmp_path, lone_step):
    """A multiphase solve checkpoints as a single one does: the file holds the final iterate
    (the solution's x, exactly), and resuming from it (its multipliers too) converges in fewer
    iterations than the cold solve to the same minimum: IPOPT's tol 1e-10 on the scaled KKT error
    leaves x to about 1e-7 (rad, rad/s, s) between runs from different iterates, the objective
    (of order 1e-3 N^2 m^2 s) to a few 1e-9."""
    problem, guess = lone_step
    motion = MultiphaseProblem([Phase(problem, name="first"), Phase(walk_phase(st.walking.Walker.compass(), "second",
                                                                               nodes=8))], name="two-steps")
    guesses = [guess, guess]
    path = tmp_path / "motion.npz"
    solution = solve_multiphase(motion, guesses, progress=False, compiled=False, checkpoint=path)
    assert solution.success, solution.status
    saved = st.solvers.load_checkpoint(path)
    assert saved.iteration == solution.iterations
    np.testing.assert_array_equal(saved.x, solution.x)
    again = solve_multiphase(motion, guesses, progress=False, compiled=False, resume_from=path)
    assert again.success and again.iterations < solution.iterations, (again.status, again.iterations)
    np.testing.assert_allclose(again.x, solution.x, rtol=0, atol=1e-6)
    assert abs(again.objective - solution.objective) < 1e-8
    with pytest.raises(st.SolverError, match="two-steps: checkpoints are for ipopt and sqpmethod, not witkin-kass"):
        solve_multiphase(motion, guesses, progress=False, solver="witkin-kass", checkpoint=path)
    with pytest.raises(ResultsError, match="not of 'other' as built now"):
        solve_multiphase(MultiphaseProblem([Phase(problem)], name="other"), [guess], progress=False, resume_from=path)


# --- bad input -------------------------------------------------------------------------------------------
def test_errors_before_solving():
    compass = walk_phase(st.walking.Walker.compass(), "compass")
    five_link = st.Problem(objectives=[st.objectives.TorqueSquared()], system=st.walking.Walker.five_link_biped(), name="five-link")
    with pytest.raises(ProblemError, match=r"transition 'compass' -> 'five-link'.*sizes \(\(2, 1\), \(2, 1\)\).*"
                                           r"'five-link' starts with q \(5, 1\)"):
        MultiphaseProblem([Phase(compass, "identity"), Phase(five_link)])
    q, v = casadi.SX.sym("q", 3), casadi.SX.sym("v", 2)
    with pytest.raises(ProblemError, match=r"inputs of sizes \(\(3, 1\), \(2, 1\)\), the phase's state is q \(2, 1\)"):
        MultiphaseProblem([Phase(compass, casadi.Function("bad", [q, v], [q[:2], v])),
                           Phase(walk_phase(st.walking.Walker.compass(), "next"))])
    with pytest.raises(ProblemError, match="transition must be one of heel_strike, identity, mirror, impact or a casadi.Function"):
        Phase(compass, "teleport")
    slow = st.Problem(constraints=[st.constraints.Duration(0.8, 1.0), st.constraints.Duration(0.1, 0.5)], objectives=[st.objectives.TorqueSquared()],
                      system=st.walking.Walker.compass(), name="slow")
    with pytest.raises(ProblemError, match="phase 'slow': its duration bounds conflict, lower 0.8 s is above upper 0.5 s"):
        MultiphaseProblem([Phase(slow), Phase(compass)])
    with pytest.raises(ProblemError, match="phase names must be unique, 'compass'"):
        MultiphaseProblem([Phase(compass), Phase(compass)])
    left, right = st.walking.Walker.compass_pair(discrepancy())
    with pytest.raises(ProblemError, match="'a' lands on its walker's landing model, but phase 'b' stands on another"):
        MultiphaseProblem([Phase(walk_phase(left, "a")), Phase(walk_phase(left, "b"))])
    problem = stride((left, right))
    with pytest.raises(ProblemError, match="no phase 'middle'; phases: left, right"):
        problem.phase("middle")
    with pytest.raises(ProblemError, match="1 guesses for 2 phases"):
        problem.build([st.walking.linear_walker_guess(problem.phases[0].problem, 0.3, 1.0)])
    with pytest.raises(ProblemError, match=r"phase 'right': initial guess q has shape \(2, 5\)"):
        problem.build([st.walking.linear_walker_guess(problem.phases[0].problem, 0.3, 1.0),
                       st.Guess(q=np.zeros((2, 5)), dt=0.1)])
    with pytest.raises(ProblemError, match="swing_foot_clearance: retraction must be a non-negative length"):
        st.walking.SwingFootClearance(-0.01)
