"""Period-one gaits by Newton shooting, against published passive-walking results.

Sources:
- Garcia, Chatterjee, Ruina & Coleman, "The simplest walking model: stability, complexity, and
  scaling", J. Biomech. Eng. 120:281-288 (1998), Table 1 at slope gamma = 0.009 rad, as carried
  in Garcia's own 1998 simulation code and in an independent Floquet study of the model (both
  found with the search tool; the paper's full text was not retrievable): long-period gait
  theta* = 0.20031090049483, theta_dot* = -0.19983247291764, multipliers -0.191 +- 0.556i
  (Garcia's code comment: -0.19120868949940 +- 0.55633363687106i); short-period gait
  theta* = 0.19393736960624, theta_dot* = -0.20386692731962, multipliers 4.000, 0.459. Garcia's
  theta is the stance angle, positive with the hip behind the stance foot, and time is scaled by
  sqrt(l/g); here q0 = -theta and v = sqrt(g/l) x Garcia's rates, with l = 1 m, g = 9.81 m/s^2.
  His fixed point is reproduced to 1e-9; his multipliers differ from ours by ~1e-3, which an
  independent integration of his own equations written below (not using spacetime) attributes to
  the finite-difference Jacobian of 1998: it agrees with ours to 1e-5.
- Goswami, Thuilot & Espiau, INRIA research report 2996 (1996): the nominal compass gait
  (m_H = 10 kg, m = 5 kg, a = b = 0.5 m) at 3 deg walks with a step period of 0.735 s and half
  inter-leg angle 0.271 rad (values as quoted by an independent reimplementation's README found
  with the search tool; the report itself was not retrievable), stable.

Garcia's model has massless feet; the compass walker approaches it with a leg mass ratio -> 0 at
a = 0. The package's `walker.heel_strike` stays accurate to machine precision down to a ratio of
1e-8 (tests/test_heel_strike.py), so the limit is taken with the package's own walker.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import spacetime.walking.simulate as sim
from spacetime.model.generators.compass_walker import CompassWalkerParameters
from spacetime.errors import ProblemError, SolverError
from spacetime.walking.limit_cycle import (LimitCycle, find_limit_cycle, floquet_multipliers, poincare_jacobian,
                                   poincare_map)
from spacetime.walking.walker import STANDARD_GRAVITY, Walker

G = STANDARD_GRAVITY
GARCIA_SLOPE = 0.009
GARCIA_LONG = (0.20031090049483, -0.19983247291764)
GARCIA_LONG_MULTIPLIERS = -0.191 + 0.556j
GARCIA_SHORT = (0.19393736960624, -0.20386692731962)
GARCIA_SHORT_MULTIPLIERS = (4.000, 0.459)


def simplest_walker(leg_mass_ratio: float) -> Walker:
    """Garcia's simplest walker approached by the compass walker: point-mass legs at the feet."""
    parameters = CompassWalkerParameters(hip_mass=1.0, leg_mass=leg_mass_ratio, a=0.0, b=1.0)
    return Walker.compass(parameters, slope=GARCIA_SLOPE)


def from_garcia(theta: float, theta_dot: float) -> tuple[np.ndarray, np.ndarray]:
    """Garcia's post-strike (theta, theta_dot) as the walker's (q, v): the swing leg follows from
    his collision law, phi = 2 theta and phi_dot = theta_dot (1 - cos 2 theta)."""
    rate = math.sqrt(G)  # 1 / sqrt(l / g) with l = 1 m
    q = np.array([-theta, 2 * theta])
    v = np.array([-theta_dot, theta_dot * (1 - math.cos(2 * theta))]) * rate
    return q, v


def to_garcia(cycle: LimitCycle) -> tuple[float, float]:
    return -cycle.q[0], -cycle.v[0] / math.sqrt(G)


def garcia_step(theta: float, theta_dot: float, gamma: float = GARCIA_SLOPE):
    """One step of Garcia's simplest walker from his equations, in his variables and time units.

    theta'' = sin(theta - gamma), phi'' = sin(phi) (theta'^2 - cos(theta - gamma)) + sin(theta -
    gamma); heel strike when phi - 2 theta = 0 with the stance leg past the normal (theta < 0;
    the crossing with theta > 0 is the swing foot scuffing behind the stance foot); then
    theta+ = -theta-, theta'+ = cos(2 theta-) theta'-. Returns ((theta+, theta'+), step time).
    """
    def rhs(t, y):
        theta, phi, theta_rate, phi_rate = y
        theta_acceleration = math.sin(theta - gamma)
        phi_acceleration = math.sin(phi) * (theta_rate**2 - math.cos(theta - gamma)) + theta_acceleration
        return [theta_rate, phi_rate, theta_acceleration, phi_acceleration]

    def strike(t, y):
        return y[1] - 2 * y[0]
    strike.terminal = True

    tight = dict(method="DOP853", rtol=1e-13, atol=1e-13)
    t, y = 0.0, np.array([theta, 2 * theta, theta_dot, theta_dot * (1 - math.cos(2 * theta))])
    while True:
        # Leave the surface phi = 2 theta (a step starts on it) before watching for the next crossing.
        departed = solve_ivp(rhs, (t, t + 0.01), y, **tight)
        t, y = t + 0.01, departed.y[:, -1]
        crossing = solve_ivp(rhs, (t, t + 20.0), y, events=strike, **tight)
        t, y = float(crossing.t_events[0][0]), crossing.y_events[0][0]
        if y[0] < 0:
            return (-y[0], math.cos(2 * y[0]) * y[2]), t


def garcia_fixed_point(guess):
    """Newton on Garcia's 2-D stride map; its multipliers from a central-difference Jacobian (step
    1e-6: his map is smooth to the integrator's 1e-13, so the error is ~1e-7)."""
    def jacobian(z):
        columns = []
        for dz in 1e-6 * np.eye(2):
            columns.append((np.array(garcia_step(*(z + dz))[0]) - np.array(garcia_step(*(z - dz))[0])) / 2e-6)
        return np.column_stack(columns)

    z = np.array(guess, float)
    for _ in range(4):
        z = z - np.linalg.solve(jacobian(z) - np.eye(2), np.array(garcia_step(*z)[0]) - z)
    return z, garcia_step(*z)[1], floquet_multipliers(jacobian(z))


def upper(multipliers: np.ndarray) -> complex:
    """The member of a complex-conjugate pair with positive imaginary part."""
    return complex(multipliers[np.argmax(multipliers.imag)])


@pytest.fixture(scope="module")
def nominal_walker() -> Walker:
    return Walker.compass(slope=0.0525)


@pytest.fixture(scope="module")
def nominal_cycle(nominal_walker) -> LimitCycle:
    return find_limit_cycle(nominal_walker, *sim.seed_initial_state())


@pytest.fixture(scope="module")
def garcia_limit() -> dict:
    """Garcia's long-period gait at leg mass ratios 1e-6 and 1e-8."""
    return {ratio: find_limit_cycle(simplest_walker(ratio), *from_garcia(*GARCIA_LONG))
            for ratio in (1e-6, 1e-8)}


# --- the nominal compass walker ---------------------------------------------------------------

def test_newton_result_is_a_fixed_point_of_the_simulators_map(nominal_walker, nominal_cycle):
    """P(x*) = x* to 1e-10 rad, rad/s: the map is integrated at rtol = atol = 1e-12, so its value is
    known to ~1e-11, and Newton's tolerance is 1e-10."""
    assert nominal_cycle.residual < 1e-10
    q, v = poincare_map(nominal_walker, nominal_cycle.q, nominal_cycle.v)
    np.testing.assert_allclose(q, nominal_cycle.q, atol=1e-10)
    np.testing.assert_allclose(v, nominal_cycle.v, atol=1e-10)
    # and it keeps walking on it, step after step
    run = sim.simulate(nominal_walker, nominal_cycle.q, nominal_cycle.v, 5)
    fixed = np.r_[nominal_cycle.q, nominal_cycle.v]
    np.testing.assert_allclose(run.states_after_strike(), np.tile(fixed, (5, 1)), atol=1e-9)
    assert run.steps[-1].period == pytest.approx(nominal_cycle.period, abs=1e-10)


def test_seed_forward_run_converges_to_the_fixed_point(nominal_walker, nominal_cycle):
    """The seed's 100 passive steps end on the shooting method's gait. The distance to it shrinks
    geometrically at the rate of the largest multiplier: fitted over steps 5-45 (where it is well
    above the 1e-12 floor), within 0.01 of |lambda_1| (the complex pair makes it oscillate)."""
    run = sim.seed_forward_run(nominal_walker)
    fixed = np.r_[nominal_cycle.q, nominal_cycle.v]
    distance = np.abs(run.states_after_strike() - fixed).max(axis=1)
    assert distance[-1] < 1e-10
    rate = math.exp(np.polyfit(np.arange(5, 45), np.log(distance[5:45]), 1)[0])
    assert rate == pytest.approx(abs(nominal_cycle.floquet_multipliers[0]), abs=0.01)


def test_nominal_gait_is_stable_with_one_structural_zero(nominal_cycle):
    multipliers = nominal_cycle.floquet_multipliers
    assert multipliers.dtype == complex and multipliers.shape == (4,)
    assert np.all(np.diff(np.abs(multipliers)) <= 0)  # largest magnitude first
    assert nominal_cycle.stable and np.abs(multipliers).max() < 1
    assert abs(multipliers[-1]) < 1e-6  # the flow direction (finite-difference error ~1e-8)
    assert abs(multipliers[-2]) > 0.05  # massive legs: only one structurally zero multiplier


def test_structural_zero_is_the_flow_direction_and_the_impact_surface(nominal_walker, nominal_cycle):
    """DP f(x*) = 0 (starting later on the same orbit gives the same next strike), and the
    swing-foot height gradient n annihilates DP from the left (every image is a post-impact state,
    trailing foot on the slope). Both to 1e-6 of the scales involved: the Jacobian's entries are
    accurate to ~1e-8 (h = 1e-5 central differences at an integrator accuracy of 1e-12)."""
    q, v = nominal_cycle.q, nominal_cycle.v
    jacobian = nominal_cycle.jacobian
    flow = np.r_[v, np.array(nominal_walker.model.forward_dynamics(q, v, np.zeros(2))).ravel()]
    assert np.abs(jacobian @ flow).max() < 1e-6 * np.abs(flow).max()
    height = lambda q: float(np.array(nominal_walker.swing_foot_position(q)).ravel()[1])
    gradient = np.array([(height(q + dq) - height(q - dq)) / 2e-6 for dq in 1e-6 * np.eye(2)])
    normal = np.r_[gradient, 0.0, 0.0]
    assert abs(height(q)) < 1e-12
    assert np.abs(normal @ jacobian).max() < 1e-6 * np.abs(jacobian).max()


def test_impact_loss_balances_the_descent(nominal_walker, nominal_cycle):
    """On a passive limit cycle the kinetic energy lost at each heel strike is what gravity gives
    per step: M g sin(gamma) x step length (M = 20 kg), to 1e-9 relative (integration error)."""
    step = nominal_cycle.step
    model = nominal_walker.model
    loss = float(model.kinetic_energy(step.q_before_strike, step.v_before_strike)) - float(
        model.kinetic_energy(step.q_after_strike, step.v_after_strike))
    gain = 20.0 * G * math.sin(0.0525) * step.step_length
    assert loss == pytest.approx(gain, rel=1e-9)


def test_goswami_compass_gait_at_three_degrees():
    """Goswami et al.'s nominal gait at 3 deg: period 0.735 s (3 digits given: +-0.001 s, plus 1 ms
    for rounding), half inter-leg angle 0.271 rad (+-0.0005), a stable period-one gait. The step
    length follows from alpha on equal legs (2 l sin alpha)."""
    walker = Walker.compass(slope=math.radians(3.0))
    cycle = find_limit_cycle(walker, *sim.seed_initial_state())
    assert cycle.period == pytest.approx(0.735, abs=0.002)
    alpha = -cycle.q[0]  # just after the strike the new stance leg is alpha behind the normal
    assert alpha == pytest.approx(0.271, abs=5e-4)
    assert cycle.q[1] == pytest.approx(2 * alpha, abs=1e-12)
    assert cycle.step_length == pytest.approx(2 * math.sin(alpha), abs=1e-10)
    assert cycle.stable


# --- Garcia et al.'s simplest walker ----------------------------------------------------------

def test_simplest_walker_with_the_package_heel_strike():
    """At a foot mass ratio of 1e-4: Garcia's fixed point to 3e-5 (the finite foot mass shifts it
    by 1.5e-5; 4 published digits would allow 5e-5), and a stable gait."""
    walker = Walker.compass(CompassWalkerParameters(hip_mass=1.0, leg_mass=1e-4, a=0.0, b=1.0),
                            slope=GARCIA_SLOPE)
    cycle = find_limit_cycle(walker, *from_garcia(*GARCIA_LONG))
    theta, theta_dot = to_garcia(cycle)
    assert theta == pytest.approx(GARCIA_LONG[0], abs=3e-5)
    assert theta_dot == pytest.approx(GARCIA_LONG[1], abs=3e-5)
    assert cycle.stable


def test_simplest_walker_fixed_point_matches_garcia(garcia_limit):
    """Leg mass ratio 1e-8: Garcia's 14-digit fixed point to 1e-8 (the remaining foot mass shifts
    it by ~1e-9, Newton stops at 1e-10). Insensitive to the ratio: from 1e-6 to 1e-8 it moves by
    ~1.5e-7 (linear in the ratio), so < 1e-6. The swing leg obeys Garcia's collision law."""
    cycle = garcia_limit[1e-8]
    theta, theta_dot = to_garcia(cycle)
    assert theta == pytest.approx(GARCIA_LONG[0], abs=1e-8)
    assert theta_dot == pytest.approx(GARCIA_LONG[1], abs=1e-8)
    np.testing.assert_allclose(np.r_[garcia_limit[1e-6].q, garcia_limit[1e-6].v],
                               np.r_[cycle.q, cycle.v], atol=1e-6)
    q, v = from_garcia(theta, theta_dot)
    np.testing.assert_allclose(cycle.q, q, atol=1e-12)
    np.testing.assert_allclose(cycle.v, v, atol=1e-8)  # phi_dot = theta_dot (1 - cos 2 theta), O(ratio)


def test_simplest_walker_multipliers_match_garcias_equations(garcia_limit):
    """The multipliers against an independent integration of Garcia's own equations of motion
    and collision law (garcia_step above): to 1e-5, the finite-difference accuracy of either side.
    Against the published -0.191 +- 0.556i, to 2e-3: the 1998 values are ~1e-3 off the converged
    ones (see the module docstring). Step period in Garcia's time units to 1e-8. The two
    remaining multipliers are structurally (near) zero: the flow direction, and the massless feet."""
    cycle = garcia_limit[1e-8]
    fixed, period, multipliers = garcia_fixed_point(GARCIA_LONG)
    assert fixed == pytest.approx(GARCIA_LONG, abs=1e-9)
    leading = cycle.floquet_multipliers[:2]
    assert leading[0] == pytest.approx(leading[1].conjugate(), abs=1e-12)
    assert upper(leading) == pytest.approx(upper(multipliers), abs=1e-5)
    assert abs(upper(leading).real - GARCIA_LONG_MULTIPLIERS.real) < 2e-3
    assert abs(upper(leading).imag - GARCIA_LONG_MULTIPLIERS.imag) < 2e-3
    assert np.abs(cycle.floquet_multipliers[2:]).max() < 1e-5
    assert cycle.period * math.sqrt(G) == pytest.approx(period, abs=1e-8)
    assert cycle.stable


def test_simplest_walker_short_period_gait_is_unstable():
    """Garcia's other period-one gait at 0.009: Newton finds it too (shooting does not care about
    stability) and the verdict is unstable, multipliers 4.000 and 0.459 to 5e-3 (their 1998
    digits carry the same ~1e-3 finite-difference error as the long-period ones)."""
    cycle = find_limit_cycle(simplest_walker(1e-8), *from_garcia(*GARCIA_SHORT))
    assert to_garcia(cycle) == pytest.approx(GARCIA_SHORT, abs=1e-8)
    assert not cycle.stable
    assert cycle.floquet_multipliers[:2].real == pytest.approx(GARCIA_SHORT_MULTIPLIERS, abs=5e-3)
    assert np.abs(cycle.floquet_multipliers[:2].imag).max() == 0


# --- API and errors ---------------------------------------------------------------------------

def test_floquet_multipliers_are_sorted_by_magnitude():
    values = floquet_multipliers(np.diag([0.1, -0.9, 0.5, 0.0]))
    np.testing.assert_array_equal(values, np.array([-0.9, 0.5, 0.1, 0.0], dtype=complex))


def test_poincare_jacobian_is_the_cycles(nominal_walker, nominal_cycle):
    jacobian = poincare_jacobian(nominal_walker, nominal_cycle.q, nominal_cycle.v)
    np.testing.assert_allclose(jacobian, nominal_cycle.jacobian, atol=1e-12)


def test_newton_that_does_not_converge_says_so(nominal_walker):
    q0, v0 = sim.seed_initial_state()
    with pytest.raises(SolverError, match="did not converge in 1 iterations"):
        find_limit_cycle(nominal_walker, q0, v0, max_iterations=1)


def test_guess_that_falls_says_so(nominal_walker):
    q0, _ = sim.seed_initial_state()
    with pytest.raises(SolverError, match="initial guess does not take a step.*fell"):
        find_limit_cycle(nominal_walker, q0, np.array([0.3, -0.3]))


@pytest.mark.parametrize("options, message", [
    ({"tolerance": 0.0}, "tolerance must be a positive number"),
    ({"max_iterations": 0}, "max_iterations must be a positive integer"),
    ({"finite_difference_step": 1.0}, "finite_difference_step must be between 0 and 0.1"),
])
def test_bad_options_are_refused(nominal_walker, options, message):
    with pytest.raises(ProblemError, match=message):
        find_limit_cycle(nominal_walker, *sim.seed_initial_state(), **options)
