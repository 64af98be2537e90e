"""The five-link biped (RABBIT): its URDF's dynamics and heel strike against closed-form mechanics
written here from the segment geometry, in absolute link angles, independently of Pinocchio.

The reference: link k has absolute angle th_k (positive leaning forward, about y), unit vector
e(th) = (sin th, cos th) pointing up the link; stance knee P1 = l1 e1, hip P2 = P1 + l2 e2, torso
centre of mass P2 + (l3 - c3) e3, swing knee P4 = P2 - l4 e4, swing foot P5 = P4 - l5 e5, segment
centres c1 below the stance knee, c2 below the hip, c4 below the hip, c5 below the swing knee.
Lagrange's equations from kinetic energy sum(m |G'|^2 + I th'^2) / 2 and potential sum(m g z_G)
give M(th) th'' + h(th, th') = generalized forces, with the relative coordinates of the URDF
th = S q (S lower triangular ones). The heel strike is the inelastic impact of the floating body
(base translation added to every point) stopping P5, then the mirror relabelling th'_k = th_(6-k).
Both sides are exact, so they agree to rounding (1e-9 relative allows for the conditioning of the
5x5 and 7x7 solves).
"""

import casadi
import numpy as np
import pytest

import spacetime as st
from spacetime.transcriptions import node_fractions
from spacetime.model.generators.five_link_biped import FiveLinkBipedParameters

P = FiveLinkBipedParameters()
G = 9.81
S = np.tril(np.ones((5, 5)))  # absolute = S @ relative


def e(angle):
    return casadi.vertcat(casadi.sin(angle), casadi.cos(angle))


def points(th, base=None):
    """Segment centres of mass and the swing foot, (x, z), from the absolute angles."""
    l1, l2, l3, l4, l5 = P.shank_length, P.thigh_length, P.torso_length, P.thigh_length, P.shank_length
    c1, c2, c3, c4, c5 = P.shank_com, P.thigh_com, P.torso_com, P.thigh_com, P.shank_com
    origin = casadi.DM.zeros(2) if base is None else base
    knee = origin + l1 * e(th[0])
    hip = knee + l2 * e(th[1])
    swing_knee = hip - l4 * e(th[3])
    centres = [knee - c1 * e(th[0]), hip - c2 * e(th[1]), hip + (l3 - c3) * e(th[2]),
               hip - c4 * e(th[3]), swing_knee - c5 * e(th[4])]
    return centres, swing_knee - l5 * e(th[4])


MASSES = [P.shank_mass, P.thigh_mass, P.torso_mass, P.thigh_mass, P.shank_mass]
INERTIAS = [P.shank_inertia, P.thigh_inertia, P.torso_inertia, P.thigh_inertia, P.shank_inertia]


def lagrangian_terms(coordinates, rates, th, th_rates, centres):
    kinetic = sum(0.5 * m * casadi.sumsqr(casadi.jtimes(c, coordinates, rates)) for m, c in zip(MASSES, centres))
    kinetic += sum(0.5 * i * th_rates[k] ** 2 for k, i in enumerate(INERTIAS))
    potential = sum(m * G * c[1] for m, c in zip(MASSES, centres))
    return kinetic, potential


def reference_inverse_dynamics():
    """(th, th', th'') -> generalized forces in absolute angles, by Lagrange's equations."""
    th, w, a = (casadi.SX.sym(n, 5) for n in ("th", "w", "a"))
    centres, _ = points(th)
    kinetic, potential = lagrangian_terms(th, w, th, w, centres)
    dT_dw = casadi.gradient(kinetic, w)
    forces = (casadi.jtimes(dT_dw, th, w) + casadi.jtimes(dT_dw, w, a)
              - casadi.gradient(kinetic, th) + casadi.gradient(potential, th))
    return casadi.Function("reference_rnea", [th, w, a], [forces])


def reference_heel_strike():
    """(th-, th'-) -> (th+, th'+): the floating body's impact at the swing foot, then the mirror."""
    th, w = casadi.SX.sym("th", 5), casadi.SX.sym("w", 5)
    base = casadi.SX.sym("base", 2)
    coordinates = casadi.vertcat(base, th)
    rates = casadi.SX.sym("rates", 7)
    centres, foot = points(th, base)
    kinetic, _ = lagrangian_terms(coordinates, rates, th, rates[2:], centres)
    M = casadi.hessian(kinetic, rates)[0]
    J = casadi.jacobian(foot, coordinates)
    before = casadi.vertcat(0, 0, w)
    kkt = casadi.blockcat([[M, -J.T], [J, casadi.SX.zeros(2, 2)]])
    after = casadi.solve(kkt, casadi.vertcat(M @ before, 0, 0))[:7]
    mirror = casadi.DM(np.fliplr(np.eye(5)))
    f = casadi.Function("f", [th, w, base], [mirror @ th, mirror @ after[2:]])
    return casadi.Function("reference_heel_strike", [th, w], f(th, w, casadi.DM.zeros(2)))


@pytest.fixture(scope="module")
def biped():
    return st.walking.Walker.five_link_biped()


def random_states(count=5, seed=3):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-0.6, 0.6, 5), rng.uniform(-2, 2, 5), rng.uniform(-5, 5, 5)


def test_inverse_dynamics_is_lagranges_equations(biped):
    """RNEA of the URDF in relative coordinates equals S^T (generalized forces in absolute
    angles), the forces being Lagrange's equations of the segment geometry."""
    reference = reference_inverse_dynamics()
    for q, v, a in random_states():
        tau = np.array(biped.model.inverse_dynamics(q, v, a)).ravel()
        expected = S.T @ np.array(reference(S @ q, S @ v, S @ a)).ravel()
        assert np.allclose(tau, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_total_mass_and_standing_torques(biped):
    """Standing straight and still, upright (all angles zero): no torque anywhere; leaning the
    whole body by 0.1 rad, the ankle holds the weight's moment M g x_com (x_com from the
    segment masses and heights in the docstring)."""
    zero = np.zeros(5)
    assert np.allclose(np.array(biped.model.inverse_dynamics(zero, zero, zero)).ravel(), 0, atol=1e-12)
    heights = [P.shank_length - P.shank_com, P.shank_length + P.thigh_length - P.thigh_com,
               P.shank_length + P.thigh_length + P.torso_length - P.torso_com,
               P.shank_length + P.thigh_length - P.thigh_com, P.shank_length - P.shank_com]
    lean = 0.1
    moment = G * sum(m * h for m, h in zip(MASSES, heights)) * np.sin(lean)
    tau = np.array(biped.model.inverse_dynamics(np.r_[lean, 0, 0, 0, 0], zero, zero)).ravel()
    assert tau[0] == pytest.approx(-moment, rel=1e-12)  # gravity tips it forward; the ankle pulls back


def test_heel_strike_is_the_floating_impact_and_mirror(biped):
    reference = reference_heel_strike()
    for q, v, _ in random_states(seed=7):
        q_next, v_next = (np.array(x).ravel() for x in biped.heel_strike(q, v))
        th_next, w_next = (np.array(x).ravel() for x in reference(S @ q, S @ v))
        assert np.allclose(S @ q_next, th_next, atol=1e-12)
        assert np.allclose(S @ v_next, w_next, rtol=1e-9, atol=1e-9 * np.abs(w_next).max())


def test_swing_foot_is_where_the_geometry_puts_it(biped):
    for q, _, _ in random_states(seed=11):
        _, foot = points(S @ q)
        assert np.allclose(np.array(biped.swing_foot_position(q)).ravel(), np.array(foot).ravel(), atol=1e-12)


def test_bad_parameters_are_named():
    with pytest.raises(st.ModelError, match="thigh's centre of mass must lie on it"):
        st.model.five_link_biped_urdf(FiveLinkBipedParameters(thigh_com=0.5))
    with pytest.raises(st.ModelError, match="the torso needs a positive mass"):
        st.model.five_link_biped_urdf(FiveLinkBipedParameters(torso_mass=0.0))


# --- One step of walking: Kelly's five-link demo (OptimTraj) written by hand, against spacetime ----

STEP_TIME, STEP_LENGTH = 0.7, 0.5  # s, m: the demo's MAIN.m
TORQUE_LIMIT, RATE_LIMIT = 100.0, 10.0  # N m, rad/s
# The demo's guess (its q0, in its angles, which lean backward when positive): ours negated, and
# the final configuration its mirror image; linear in between.
GUESS_START = np.array([0.3, -0.7, 0.0, 0.5, 0.6])


def reference_step(nodes: int, quadrature: np.ndarray):
    """The demo's problem as its author wrote it, in absolute angles: states (th, th') and the
    four joint torques at the nodes, trapezoidal rule on the states with the forward dynamics of
    Lagrange's equations, periodic through the mirrored floating impact, step length and height
    at the end, the swing foot rising at the start and falling at the end, knees not
    hyperextended, every link within +-90 deg and +-10 rad/s, torques within +-100 N m, the stance
    ankle passive; least integral of squared torques, duration * sum_k quadrature[k] |u_k|^2.
    Returns (objective, th, w, u), arrays (rows, nodes)."""
    dt = STEP_TIME / (nodes - 1)
    th_s, w_s, a_s, u_s = (casadi.SX.sym(name, rows) for name, rows in (("th", 5), ("w", 5), ("a", 5), ("u", 4)))
    forces = reference_inverse_dynamics()(th_s, w_s, a_s)
    mass, bias = casadi.jacobian(forces, a_s), casadi.substitute(forces, a_s, casadi.DM.zeros(5))
    joint_to_absolute = casadi.DM(np.linalg.inv(S).T)  # joint torques -> generalized forces in th
    forward = casadi.Function("forward", [th_s, w_s, u_s],
                              [casadi.solve(mass, joint_to_absolute @ casadi.vertcat(0, u_s) - bias)])
    foot = points(th_s)[1]
    foot_position = casadi.Function("foot", [th_s], [foot])
    foot_height_rate = casadi.Function("height_rate", [th_s, w_s], [casadi.jtimes(foot[1], th_s, w_s)])

    th, w, u = (casadi.MX.sym(name, rows, nodes) for name, rows in (("th", 5), ("w", 5), ("u", 4)))
    a = forward.map(nodes)(th, w, u)
    th_next, w_next = reference_heel_strike()(th[:, -1], w[:, -1])
    rows = [  # (expression, lower, upper)
        (th[:, 1:] - th[:, :-1] - dt / 2 * (w[:, 1:] + w[:, :-1]), 0, 0),
        (w[:, 1:] - w[:, :-1] - dt / 2 * (a[:, 1:] + a[:, :-1]), 0, 0),
        (casadi.vertcat(th_next - th[:, 0], w_next - w[:, 0]), 0, 0),
        (foot_position(th[:, -1]) - casadi.DM([STEP_LENGTH, 0.0]), 0, 0),
        (foot_height_rate(th[:, 0], w[:, 0]), 0, np.inf),
        (foot_height_rate(th[:, -1], w[:, -1]), -np.inf, 0),
        (th[1, :] - th[0, :], -np.inf, 0),  # stance knee: flexion only
        (th[4, :] - th[3, :], 0, np.inf),  # swing knee: flexion only
    ]
    g = casadi.vertcat(*[casadi.vec(expression) for expression, _, _ in rows])
    lbg = np.concatenate([np.full(casadi.vec(e).shape[0], lo, dtype=float) for e, lo, _ in rows])
    ubg = np.concatenate([np.full(casadi.vec(e).shape[0], hi, dtype=float) for e, _, hi in rows])
    x = casadi.vertcat(casadi.vec(th), casadi.vec(w), casadi.vec(u))
    lbx = np.r_[np.full(5 * nodes, -np.pi / 2), np.full(5 * nodes, -RATE_LIMIT), np.full(4 * nodes, -TORQUE_LIMIT)]
    objective = STEP_TIME * casadi.sum1(casadi.mtimes(u ** 2, casadi.DM(quadrature)))
    start, end = GUESS_START, GUESS_START[::-1]
    x0 = np.r_[np.linspace(start, end, nodes).T.flatten(order="F"),
               np.tile((end - start) / STEP_TIME, nodes), np.zeros(4 * nodes)]
    solver = casadi.nlpsol("reference", "ipopt", {"x": x, "f": objective, "g": g},
                           {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10}, "print_time": False})
    result = solver(x0=x0, lbx=lbx, ubx=-lbx, lbg=lbg, ubg=ubg)
    assert solver.stats()["success"], solver.stats()["return_status"]
    values = np.array(result["x"]).ravel()
    th_, w_, u_ = np.split(values, [5 * nodes, 10 * nodes])
    return (float(result["f"]), th_.reshape(5, nodes, order="F"), w_.reshape(5, nodes, order="F"),
            u_.reshape(4, nodes, order="F"))


def trapezoidal_weights(nodes: int) -> np.ndarray:
    """The trapezoidal rule's weights as fractions of the duration, written out."""
    weights = np.full(nodes, 1.0 / (nodes - 1))
    weights[[0, -1]] /= 2
    return weights


def spacetime_step(nodes: int, transcription=None):
    """The same step through spacetime's modules (relative joint angles, inverse dynamics)."""
    walker = st.walking.Walker.five_link_biped()
    joints = ["stance_knee", "stance_hip", "swing_hip", "swing_knee"]
    links = ["stance_shank", "stance_thigh", "torso", "swing_thigh", "swing_shank"]
    constraints = [st.constraints.Duration(STEP_TIME, STEP_TIME), st.constraints.Periodicity("heel_strike"),
                   st.walking.HeelStrike(step_length=STEP_LENGTH),
                   st.constraints.JointRange("stance_knee", upper=0.0), st.constraints.JointRange("swing_knee", lower=0.0)]
    constraints += [st.constraints.SegmentAngleRange(link, -np.pi / 2, np.pi / 2) for link in links]
    constraints += [st.constraints.SegmentAngularVelocityRange(link, -RATE_LIMIT, RATE_LIMIT) for link in links]
    constraints += [st.constraints.TorqueRange(joint, -TORQUE_LIMIT, TORQUE_LIMIT) for joint in joints]
    problem = st.Problem(system=walker, transcription=transcription or st.transcriptions.Trapezoidal(nodes), actuated=joints,
                         name="five-link step", constraints=constraints,
                         objectives=[st.objectives.TorqueSquared(integral=True)])
    start, end = np.linalg.solve(S, GUESS_START), np.linalg.solve(S, GUESS_START[::-1])
    fractions = node_fractions(problem.transcription)
    guess = st.Guess(q=(start[:, None] + np.outer(end - start, fractions)), dt=STEP_TIME / (nodes - 1))
    return st.solve(problem, guess, progress=False)


def test_the_step_is_the_hand_written_problems_optimum():
    """Same discrete problem on both sides (trapezoidal states; u_k = RNEA(q_k, v_k, a_k) is the
    inverse of the reference's forward dynamics; the trapezoidal rule for the cost), so the
    optima agree to the solvers' tolerance: 1e-8 relative in cost, 1e-6 in angles and rates."""
    nodes = 25
    solution = spacetime_step(nodes)
    assert solution.success, solution.status
    cost, th, w, u = reference_step(nodes, trapezoidal_weights(nodes))
    assert solution.objective == pytest.approx(cost, rel=1e-8)
    assert np.allclose(solution.q @ S.T, th.T, atol=1e-6)
    assert np.allclose(solution.v @ S.T, w.T, atol=1e-6)
    assert np.allclose(solution.tau, u.T, atol=1e-5)


@pytest.mark.slow
def test_the_cost_converges_with_the_nodes():
    """Measured: trapezoidal 473.86 / 470.73 / 469.93 / 469.72 at 25 / 50 / 100 / 200 nodes, Hermite-
    Simpson 469.648 / 469.649 / 469.650 at 25 / 49 / 97 (N m)^2 s. The trapezoidal rule is
    second order, so successive differences shrink about four-fold and Richardson's extrapolation
    of 50 and 100 nodes estimates the continuous optimum; the fourth-order Hermite-Simpson at 25
    intervals must agree with it to 4 significant digits (1e-4 relative)."""
    costs = {n: spacetime_step(n).objective for n in (25, 50, 100)}
    assert costs[25] > costs[50] > costs[100]
    assert 3.5 < (costs[25] - costs[50]) / (costs[50] - costs[100]) < 4.5
    extrapolated = costs[100] - (costs[50] - costs[100]) / 3
    hermite_simpson = spacetime_step(25, st.transcriptions.HermiteSimpson(25))
    assert hermite_simpson.success
    assert hermite_simpson.objective == pytest.approx(extrapolated, rel=1e-4)


def test_the_problem_file_solves_to_the_converged_cost():
    """`spacetime solve five-link-walk` (Hermite-Simpson, 25 intervals): the continuous optimum,
    469.65 (N m)^2 s to 4 significant digits (the convergence study above), and the file's model
    is the generator's nominal output."""
    from conftest import MODELS
    assert (MODELS / "five_link_biped.urdf").read_text() == st.model.five_link_biped_urdf()
    solution = st.load_problem("five-link-walk").solve(progress=False)
    assert solution.success, solution.status
    assert solution.objective == pytest.approx(469.65, rel=1e-4)
    assert solution.max_abs_torque < TORQUE_LIMIT
