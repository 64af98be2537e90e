"""Objective modules (spacetime.problem.objectives) against closed forms, small solves, continuation and
bad input.

Values at a known motion are computed by handing a module numeric node quantities (a `Nodes`
of numbers) and evaluating the term it adds, so each check is of the formula alone; the solves
then check that the terms drive IPOPT where they should.
"""

import math
import pathlib

import casadi
import numpy as np
import pytest

import spacetime as st
from spacetime.nlp.nlp import NLP
from spacetime.transcriptions import Nodes

SLOPE = 0.0525
# Compass walker (Goswami et al.): hip 10 kg at 1 m, two 5 kg legs with their masses at 0.5 m.
HIP_MASS, LEG_MASS, LEG_LENGTH, LEG_MASS_AT = 10.0, 5.0, 1.0, 0.5


@pytest.fixture(scope="module")
def walker():
    return st.walking.Walker.compass(slope=SLOPE)


@pytest.fixture(scope="module")
def problem(walker):
    return st.Problem(system=walker, objectives=[st.objectives.TorqueSquared()])


def numeric_nodes(q, v, a, tau, duration, dt_symbol=None):
    """Nodes of numbers (each (size, n)) on an even mesh, Newton's laws at every node."""
    n = q.shape[1]
    dt = casadi.DM(duration / (n - 1)) if dt_symbol is None else dt_symbol
    return Nodes(q=casadi.DM(q), v=casadi.DM(v), a=casadi.DM(a), tau=casadi.DM(tau), dt=dt, n=n,
                 dynamics_nodes=tuple(range(n)))


def term(module, problem, nodes):
    nlp = NLP()
    module.add(problem, nodes, nlp)
    (_, expression), = nlp.objective_terms
    return float(casadi.evalf(expression))


def swinging_motion(walker, n=401, duration=0.8):
    """Both joints moving smoothly (q = A sin(w t) + offset) with the torques inverse dynamics
    gives (Pinocchio's RNEA): a known actuated motion of a conservative system."""
    t = np.linspace(0, duration, n)
    amplitude, w, offset = np.array([[0.3], [0.6]]), np.array([[4.0], [6.0]]), np.array([[0.1], [-0.2]])
    q = amplitude * np.sin(w * t) + offset
    v = amplitude * w * np.cos(w * t)
    a = -amplitude * w**2 * np.sin(w * t)
    tau = np.column_stack([np.array(walker.model.inverse_dynamics(q[:, k], v[:, k], a[:, k])).ravel()
                           for k in range(n)])
    return t, q, v, a, tau


def energy(walker, q, v):
    return float(walker.model.kinetic_energy(q, v)) + float(walker.model.potential_energy(q))


def test_work_equals_the_change_of_mechanical_energy(walker, problem):
    """The joint powers' integral is the change of kinetic + potential energy (the actuated
    system is conservative otherwise). The smoothing cancels exactly in 2 W+ - W|.|
    ((P + s)/2 * 2 - s = P), which is the signed work; the trapezoidal rule at 401 nodes is within
    ~1e-4 J of the integral (O(h^2) with |P''| ~ 1e3 W/s^2; measured 2e-5 J), 1e-3 J allowed."""
    t, q, v, a, tau = swinging_motion(walker)
    nodes = numeric_nodes(q, v, a, tau, t[-1])
    positive = term(st.objectives.MechanicalWork(work="positive"), problem, nodes)
    absolute = term(st.objectives.MechanicalWork(work="absolute"), problem, nodes)
    change = energy(walker, q[:, -1], v[:, -1]) - energy(walker, q[:, 0], v[:, 0])
    assert abs(change) > 1.0  # the motion does work: the check is not 0 = 0
    assert 2 * positive - absolute == pytest.approx(change, abs=1e-3)


def test_positive_and_absolute_work_within_the_smoothing_of_the_exact_ones(walker, problem):
    """Against max(P, 0) and |P| integrated by the same trapezoidal rule in numpy: the smoothing
    costs at most epsilon (W) per joint over the duration, epsilon * T * 2 J in all."""
    t, q, v, a, tau = swinging_motion(walker)
    nodes = numeric_nodes(q, v, a, tau, t[-1])
    power = tau * v
    epsilon = 1e-2
    exact_positive = np.trapezoid(np.maximum(power, 0), t, axis=1).sum()
    exact_absolute = np.trapezoid(np.abs(power), t, axis=1).sum()
    bound = epsilon * t[-1] * 2
    assert abs(term(st.objectives.MechanicalWork(work="positive", epsilon=epsilon), problem, nodes) - exact_positive) <= bound
    assert abs(term(st.objectives.MechanicalWork(work="absolute", epsilon=epsilon), problem, nodes) - exact_absolute) <= bound
    hip = term(st.objectives.MechanicalWork(work="absolute", joints=["hip_joint"], epsilon=1e-6), problem, nodes)
    assert hip == pytest.approx(np.trapezoid(np.abs(power[1]), t), abs=1e-5)


def test_cost_of_transport_is_positive_work_over_weight_times_step_length(walker, problem):
    """The walker's last posture (stance angle alpha, hip -2 alpha: legs symmetric) puts the swing
    foot 2 L sin(alpha) ahead along the slope; the weight is (10 + 5 + 5) kg times g."""
    t, q, v, a, tau = swinging_motion(walker)
    alpha = 0.2
    q[:, -1] = [alpha, -2 * alpha]
    nodes = numeric_nodes(q, v, a, tau, t[-1])
    positive = term(st.objectives.MechanicalWork(work="positive"), problem, nodes)
    weight = (HIP_MASS + 2 * LEG_MASS) * 9.81
    expected = positive / (weight * 2 * LEG_LENGTH * math.sin(alpha))
    assert term(st.objectives.MechanicalWork(work="cost_of_transport"), problem, nodes) == pytest.approx(expected, rel=1e-3)


def test_torque_rate_of_linearly_varying_torques_is_slope_squared_times_duration(walker, problem):
    """tau_j = s_j t: the finite differences are exact, so the value is (s_1^2 + s_2^2) T to rounding."""
    n, duration, slopes = 21, 0.7, np.array([[3.0], [-5.0]])
    t = np.linspace(0, duration, n)
    zeros = np.zeros((2, n))
    nodes = numeric_nodes(zeros, zeros, zeros, slopes * t, duration)
    assert term(st.objectives.TorqueRate(), problem, nodes) == pytest.approx((9 + 25) * duration, rel=1e-12)
    assert term(st.objectives.TorqueRate(joints=["hip_joint"], weight=2), problem, nodes) == pytest.approx(2 * 25 * duration)


def test_minimum_time_is_the_weighted_duration(problem):
    zeros = np.zeros((2, 11))
    nodes = numeric_nodes(zeros, zeros, zeros, zeros, 0.63)
    assert term(st.objectives.MinimumTime(weight=3.0), problem, nodes) == pytest.approx(3 * 0.63, rel=1e-12)


def test_center_of_mass_terms_of_a_rigid_rotation(walker, problem):
    """Legs together (hip 0) turning about the stance foot at w: the center of mass, at
    r = (10 * 1 + 5 * 0.5 + 5 * 0.5) / 20 = 0.75 m from the foot, moves at r w; at rest upright its
    height is r, so the height term is (r - h)^2 T. Constant integrands: exact to rounding."""
    r = (HIP_MASS * LEG_LENGTH + 2 * LEG_MASS * LEG_MASS_AT) / (HIP_MASS + 2 * LEG_MASS)
    n, duration, w = 11, 0.5, 2.0
    t = np.linspace(0, duration, n)
    q = np.vstack([w * t - 0.5, np.zeros(n)])
    v = np.vstack([np.full(n, w), np.zeros(n)])
    zeros = np.zeros((2, n))
    nodes = numeric_nodes(q, v, zeros, zeros, duration)
    assert term(st.objectives.CenterOfMass("velocity"), problem, nodes) == pytest.approx((r * w) ** 2 * duration, rel=1e-9)
    upright = numeric_nodes(zeros, zeros, zeros, zeros, duration)
    assert term(st.objectives.CenterOfMass("height", height=0.7), problem, upright) == pytest.approx(
        (r - 0.7) ** 2 * duration, rel=1e-9)


def test_tracking_the_reference_itself_is_zero_and_a_shift_costs_its_square(walker, problem):
    """Reference sampled at the node times: zero. Shifted by c on both joints: 2 c^2 T exactly
    (a constant integrand)."""
    t, q, v, a, tau = swinging_motion(walker, n=41)
    nodes = numeric_nodes(q, v, a, tau, t[-1])
    joints = ["root_joint", "hip_joint"]
    assert term(st.objectives.Tracking(joints=joints, times=t, values=q.T), problem, nodes) == pytest.approx(0, abs=1e-14)
    c = 0.05
    shifted = st.objectives.Tracking(joints=joints, times=t + 2.0, values=q.T + c)  # the reference's own clock
    assert term(shifted, problem, nodes) == pytest.approx(2 * c**2 * t[-1], rel=1e-9)


def test_tracking_interpolates_at_symbolic_node_times(walker, problem):
    """With the duration a decision the node times are symbols: the term, evaluated at a
    duration, equals numpy's piecewise-linear interpolation (np.interp) of a coarse reference at
    those times integrated by the trapezoidal rule, including past the reference's end (held)."""
    n = 31
    dt = casadi.SX.sym("dt")
    reference_t = np.array([0.0, 0.2, 0.5, 0.6, 1.0])
    reference_q = np.array([0.0, 0.3, -0.1, 0.2, 0.4])
    q = np.vstack([np.linspace(-0.2, 0.3, n), np.zeros(n)])
    zeros = np.zeros((2, n))
    nodes = numeric_nodes(q, zeros, zeros, zeros, None, dt_symbol=dt)
    nlp = NLP()
    st.objectives.Tracking(joints=["root_joint"], times=reference_t, values=reference_q).add(problem, nodes, nlp)
    value = casadi.Function("f", [dt], [nlp.objective_terms[0][1]])
    for duration in (0.45, 0.8, 1.3):
        t = np.linspace(0, duration, n)
        expected = np.trapezoid((q[0] - np.interp(t, reference_t, reference_q)) ** 2, t)
        assert float(value(duration / (n - 1))) == pytest.approx(expected, rel=1e-10)


def test_frame_tracking_of_the_hip_path(walker, problem):
    """The hip (swing leg's top, 1 m from the stance foot) on its own path is zero; 0.1 m above
    it costs 0.01 T (z only) exactly."""
    n, duration = 21, 0.6
    t = np.linspace(0, duration, n)
    stance = 0.4 * t - 0.1
    q = np.vstack([stance, np.zeros(n)])
    zeros = np.zeros((2, n))
    nodes = numeric_nodes(q, zeros, zeros, zeros, duration)
    frame = [f for f in walker.model.frame_names if "hip" in f][0]
    path = np.column_stack([LEG_LENGTH * np.sin(stance), LEG_LENGTH * np.cos(stance)])
    module = st.objectives.FrameTracking(frame=frame, axes="xz", times=t, values=path)
    assert term(module, problem, nodes) == pytest.approx(0, abs=1e-14)
    lifted = st.objectives.FrameTracking(frame=frame, axes="z", times=t, values=path[:, 1] + 0.1)
    assert term(lifted, problem, nodes) == pytest.approx(0.01 * duration, rel=1e-9)


def test_tracking_reads_csv_and_mot_files(tmp_path, walker, problem):
    """The same reference from a CSV file (radians) and an OpenSim .mot file (degrees) gives the
    arrays' value."""
    t, q, v, a, tau = swinging_motion(walker, n=41)
    nodes = numeric_nodes(q, v, a, tau, t[-1])
    joints = ["root_joint", "hip_joint"]
    expected = term(st.objectives.Tracking(joints=joints, times=t, values=q.T + 0.02), problem, nodes)
    csv = tmp_path / "reference.csv"
    csv.write_text("time,hip_joint,root_joint\n" + "\n".join(
        f"{t[k]:.17g},{q[1, k] + 0.02:.17g},{q[0, k] + 0.02:.17g}" for k in range(t.size)))
    mot = tmp_path / "reference.mot"
    mot.write_text("reference\nversion=1\nnRows=41\nnColumns=3\ninDegrees=yes\nendheader\ntime\troot_joint\thip_joint\n"
                   + "\n".join(f"{t[k]:.17g}\t{math.degrees(q[0, k] + 0.02):.17g}\t{math.degrees(q[1, k] + 0.02):.17g}"
                               for k in range(t.size)))
    for path in (csv, mot):
        assert term(st.objectives.Tracking(joints=joints, file=str(path)), problem, nodes) == pytest.approx(expected, rel=1e-9)


# --- solves -------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def passive(walker):
    """The passive gait from the hybrid simulator (tests/test_limit_cycle.py checks it)."""
    return st.walking.find_limit_cycle(walker, [-0.27, 0.54], [1.09, -0.72])


def downhill_walk(walker, objectives, transcription):
    """problems/downhill-walk.toml's constraints with the given objectives."""
    return st.Problem(
        system=walker, transcription=transcription, name="downhill-walk", objectives=objectives,
        constraints=[st.constraints.JointRange("root_joint", -math.pi / 2, math.pi / 2),
                     st.constraints.JointRange("hip_joint", -math.pi / 2, math.pi / 2),
                     st.constraints.Duration(0.1, 1.0), st.constraints.Periodicity("heel_strike"), st.walking.HeelStrike(0.05),
                     st.walking.SwingFootClearance()])


def passive_tracking(passive):
    return st.objectives.Tracking(joints=["root_joint", "hip_joint"], times=passive.step.t - passive.step.t[0],
                       values=passive.step.q)


def deviation_from(passive, solution):
    t = passive.step.t - passive.step.t[0]
    reference = np.column_stack([np.interp(solution.t, t, passive.step.q[:, j]) for j in range(2)])
    return np.abs(solution.q - reference).max()


def test_tracking_the_simulated_passive_gait_reproduces_it(walker, passive):
    """Tracking the simulator's passive step (with a 1e-4 effort term: tracking alone leaves the
    torques free, and they grow to 1e6 N m where the discrete dynamics cannot follow the
    continuous gait exactly) from the seed's 1-degree guess, trapezoidal at 40 nodes: the step is
    the passive one to 1e-3 rad (measured 5e-4: the O(dt^2) discretisation error at 40 nodes) and
    1e-3 s in period (measured 4e-4 s), with torques under 0.02 N m (measured 5e-3)."""
    problem = downhill_walk(walker, [passive_tracking(passive), st.objectives.TorqueSquared(weight=1e-4)], st.transcriptions.Trapezoidal(40))
    solution = st.solve(problem, st.walking.linear_walker_guess(problem, math.radians(1), math.radians(3)), progress=False)
    assert solution.success, solution.status
    assert deviation_from(passive, solution) < 1e-3
    assert solution.period == pytest.approx(passive.period, abs=1e-3)
    assert solution.max_abs_torque < 0.02


def test_minimum_positive_work_downhill_is_zero(walker):
    """Walking down the slope needs no motor work: the passive gait does none. Minimising positive
    work from the seed's guess finds a step whose positive work, computed from the solution's
    torques and velocities with the exact max(P, 0), is under 1e-3 J (measured 0). It need not be
    the passive gait: braking (negative work) is free in this measure, and the smoothed term is
    even slightly below zero for it (-epsilon/2 per joint and second), so IPOPT found a 1 s step
    that brakes with torques of hundreds of N m; add effort to choose among such gaits."""
    problem = downhill_walk(walker, [st.objectives.MechanicalWork("positive")], st.transcriptions.Trapezoidal(40))
    solution = st.solve(problem, st.walking.linear_walker_guess(problem, math.radians(1), math.radians(3)), progress=False)
    assert solution.success, solution.status
    power = solution.tau * solution.v
    assert np.trapezoid(np.maximum(power, 0), solution.t, axis=0).sum() < 1e-3


def test_continuation_from_tracking_to_effort_finds_the_passive_gait(walker, passive):
    """The seed's transcription (finite differences, 100 nodes) from the 30-degree guess: a
    direct solve of the effort problem ends in a local minimum (measured: a 0.59 s step with
    0.22 N m torques). Continuation first tracks the passive step (tracking 1, effort 1e-4), then
    turns tracking off (weight 0, same NLP): it ends on the zero-torque passive gait, the
    problem's global minimum, to 2e-4 rad (the discretisation error at 100 nodes; measured
    8e-5) with torques under 1e-6 N m (measured 4e-11). IPOPT reports Error_In_Step_Computation
    at that exact zero-cost point (objective 1e-19), so the last stage is checked by its
    constraints (violation under 1e-10, measured 1e-14) and the simulator, not by its status."""
    problem = downhill_walk(walker, [passive_tracking(passive), st.objectives.TorqueSquared()], st.transcriptions.FiniteDifferences(100))
    guess = st.walking.linear_walker_guess(problem, math.radians(30), math.radians(90))
    direct = st.solve(st.solvers.with_weights(problem, {"tracking": 0.0}), guess, progress=False)
    assert direct.max_abs_torque > 0.1  # the local minimum: the continuation has something to improve on
    first, last = st.solvers.solve_continuation(problem, guess, [{"tracking": 1.0, "torque_squared": 1e-4},
                                                         {"tracking": 0.0, "torque_squared": 1.0}], progress=False)
    assert first.success, first.status
    assert last.max_constraint_violation < 1e-10
    assert last.max_abs_torque < 1e-6
    assert deviation_from(passive, last) < 2e-4
    assert last.period == pytest.approx(passive.period, abs=2e-4)


# --- bad input ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("make, message", [
    (lambda: st.objectives.MechanicalWork("total"), "mechanical_work: unknown work 'total'; choose one of absolute, positive, "
                                         "cost_of_transport"),
    (lambda: st.objectives.MechanicalWork(epsilon=0), "mechanical_work: epsilon must be a positive power (W), got 0"),
    (lambda: st.objectives.TorqueRate(weight=-1), "torque_rate: weight must be a non-negative number, got -1"),
    (lambda: st.objectives.MinimumTime(weight=-0.5), "minimum_time: weight must be a non-negative number, got -0.5"),
    (lambda: st.objectives.CenterOfMass("speed"), "center_of_mass: unknown term 'speed'; choose one of velocity, height"),
    (lambda: st.objectives.Tracking(joints=["hip_joint"]), "tracking: give the reference either as times and values or as a file"),
    (lambda: st.objectives.Tracking(joints=["hip_joint"], times=[0, 1]), "tracking: give both times (s) and values"),
    (lambda: st.objectives.Tracking(joints=["hip_joint", "root_joint"], times=[0, 1, 2], values=[[0, 0], [1, 1]]),
     "tracking: values must have one row per time and one column per tracked coordinate, shape (3, 2); got (2, 2)"),
    (lambda: st.objectives.Tracking(joints=["hip_joint"], times=[[0, 1]], values=[0, 1]),
     "tracking: times must be a list of at least two instants (s), got shape (1, 2)"),
    (lambda: st.objectives.Tracking(joints=["hip_joint"], times=[0, 1, 1], values=[0, 1, 2]), "tracking: times must increase strictly"),
    (lambda: st.objectives.Tracking(joints=["hip_joint"], times=[0, 1], values=[0, 1], weight=-2),
     "tracking: weight must be a non-negative number, got -2"),
    (lambda: st.objectives.Tracking(joints=["hip_joint"], file="missing.csv"), "tracking: no reference file missing.csv"),
    (lambda: st.objectives.FrameTracking(frame="hip", axes="xw", times=[0, 1], values=[0, 1]),
     "frame_tracking(hip): axes must be distinct letters among x, y, z, got 'xw'"),
])
def test_bad_settings_are_refused_in_one_line(make, message):
    with pytest.raises(st.ProblemError) as error:
        make()
    assert str(error.value) == message


def test_unknown_joints_and_walkerless_cost_of_transport_are_refused(walker, problem):
    zeros = np.zeros((2, 11))
    nodes = numeric_nodes(zeros, zeros, zeros, zeros, 0.5)
    with pytest.raises(st.ProblemError, match=r"^torque_rate: \['knee'\] are not actuated joints; choose among "
                                              r"root_joint, hip_joint$"):
        term(st.objectives.TorqueRate(joints=["knee"]), problem, nodes)
    with pytest.raises(st.ProblemError, match=r"^tracking: \['knee'\] are not one-DoF joints of the model"):
        term(st.objectives.Tracking(joints=["knee"], times=[0, 1], values=[0, 1]), problem, nodes)
    no_walker = st.Problem(model=walker.model, objectives=[st.objectives.TorqueSquared()], name="pendulum")
    with pytest.raises(st.ProblemError, match="^pendulum: mechanical_work work 'cost_of_transport' needs a walker"):
        term(st.objectives.MechanicalWork("cost_of_transport"), no_walker, nodes)


def test_bad_reference_files_and_continuation_weights(tmp_path, problem):
    csv = tmp_path / "reference.csv"
    csv.write_text("time,knee\n0,1\n1,2\n")
    with pytest.raises(st.ProblemError, match=r"^tracking: .*reference.csv has no column \['hip_joint'\]; its "
                                              r"columns: time, knee$"):
        st.objectives.Tracking(joints=["hip_joint"], file=str(csv))
    with pytest.raises(st.ProblemError, match=r"^problem: continuation weights for objectives \['tracking'\] the "
                                              r"problem does not have; its objectives: torque_squared$"):
        st.solvers.with_weights(problem, {"tracking": 1.0})
    with pytest.raises(st.ProblemError, match="^torque_squared: weight must be a non-negative number, got -1"):
        st.solvers.with_weights(problem, {"torque_squared": -1})


def test_sx_and_mx_builds_give_the_same_objective(walker, passive):
    """Every new module is marked mx_ready: the problem built with casadi.MX symbols has the same
    objective at the guess as with SX (to rounding), so the MX path is no other formula."""
    objectives = [st.objectives.MechanicalWork("absolute"), st.objectives.MechanicalWork("cost_of_transport"), st.objectives.TorqueRate(),
                  st.objectives.MinimumTime(), st.objectives.CenterOfMass("velocity"), passive_tracking(passive),
                  st.objectives.FrameTracking(frame="hip", axes="z", times=[0, 1], values=[0.9, 1.0])]
    problem = downhill_walk(walker, objectives, st.transcriptions.Trapezoidal(11))
    assert problem.symbols() is casadi.MX
    guess = st.walking.linear_walker_guess(problem, 0.3, 1.0)
    values = []
    for symbols in (casadi.SX, casadi.MX):
        nlp, _ = problem.build(guess, symbols)
        values.append(float(casadi.Function("f", [nlp.x], [nlp.f])(nlp.x0)))
    assert values[0] == pytest.approx(values[1], rel=1e-12)
    assert values[0] > 0


def test_a_problem_file_tracks_a_reference_file_beside_it(tmp_path):
    """[[objectives]] module = "tracking" with a relative `file`: found beside the problem file
    (not in the working folder), in degrees in a .mot file, read as radians."""
    text = (pathlib.Path(__file__).parents[1] / "problems" / "downhill-walk.toml").read_text()
    (tmp_path / "walk.toml").write_text(text + '\n[[objectives]]\nmodule = "tracking"\njoints = ["hip_joint"]\n'
                                               'file = "gait.mot"\nweight = 0.5\n')
    (tmp_path / "gait.mot").write_text("gait\ninDegrees=yes\nendheader\ntime\thip_joint\n0\t10\n1\t20\n")
    problem, _, _, _ = st.load_problem(tmp_path / "walk.toml")
    tracking, = [o for o in problem.objectives if o.name == "tracking"]
    times, values = tracking.reference()
    np.testing.assert_allclose(values[:, 0], np.radians([10, 20]), rtol=1e-15)
    assert tracking.weight == 0.5 and list(times) == [0, 1]
