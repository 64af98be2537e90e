"""The walker's model-derived heel strike against independent descriptions of the same impact.

`Walker.heel_strike` solves the floating-base impact M (v+ - v-) = J^T impulse, J v+ = 0 with
Pinocchio's mass matrix, in the next step's coordinates (landing foot as the root), then relabels
the legs. It is checked here against

- Goswami, Thuilot & Espiau's closed-form compass-gait transition (INRIA RR-2996, 1996; also
  "A study of the passive gait of a compass-like biped robot", Int. J. Robotics Research 17(12),
  1998): Q+(alpha) theta_dot+ = Q-(alpha) theta_dot-, theta = (theta_ns, theta_s) the absolute
  angles of the non-stance and stance legs, alpha half the angle between the legs,
      Q- = [[-m a b, -m a b + (m_H l^2 + 2 m a l) cos 2 alpha], [0, -m a b]],
      Q+ = [[m b (b - l cos 2 alpha), m l (l - b cos 2 alpha) + m a^2 + m_H l^2],
            [m b^2, -m b l cos 2 alpha]],
  with positions swapped (theta+ = (theta_s-, theta_ns-)), written out below;
- conservation of angular momentum through the impact, computed here from the point masses'
  positions and velocities: of the whole walker about the landing foot (the only impulse acts
  there), and of the trailing leg about the hip (it receives an impulse only at the hip);
- the geometry of the relabelling: every point mass stays where it was.

Tolerances: both sides are a handful of floating-point operations plus a 2 x 2 solve (the walker:
LDL^T of the stance mass matrix; Goswami's form: rows scaled by the leg mass) on numbers of order
one to ten, so 1e-12 relative is rounding with a wide margin; anything larger is a modelling error.
"""

import math

import numpy as np
import pytest

from spacetime.model.generators.compass_walker import CompassWalkerParameters, compass_walker_urdf
from spacetime.errors import ModelError
from spacetime.walking.walker import Walker

# (theta_ns, theta_s) = T @ (stance angle, hip angle): the swing leg's absolute angle is q0 + q1.
T = np.array([[1.0, 1.0], [1.0, 0.0]])

NOMINAL = CompassWalkerParameters()
UNEQUAL = [CompassWalkerParameters(hip_mass=12.0, leg_mass=3.0, a=0.4, b=0.6),
           CompassWalkerParameters(hip_mass=4.0, leg_mass=7.5, a=0.62, b=0.23),
           CompassWalkerParameters(hip_mass=1.0, leg_mass=0.1, a=0.0, b=1.0)]  # leg mass at the foot


def goswami_heel_strike(parameters: CompassWalkerParameters, q, v):
    """(q+, v+) by Goswami et al.'s closed-form transition, in the walker's coordinates.

    The second rows of Q+ and Q- carry a factor m; dividing it out before the solve keeps the
    2 x 2 system well conditioned however small the leg mass (Garcia's limit m -> 0).
    """
    m_h, m = parameters.hip_mass, parameters.leg_mass
    a, b = parameters.a, parameters.b
    l = a + b
    theta, theta_dot = T @ np.asarray(q, float), T @ np.asarray(v, float)
    c = math.cos(theta[0] - theta[1])  # cos 2 alpha: 2 alpha is the angle between the legs
    q_minus = np.array([[-m * a * b, -m * a * b + (m_h * l**2 + 2 * m * a * l) * c],
                        [0.0, -a * b]])
    q_plus = np.array([[m * b * (b - l * c), m * l * (l - b * c) + m * a**2 + m_h * l**2],
                       [b**2, -b * l * c]])
    theta_dot_after = np.linalg.solve(q_plus, q_minus @ theta_dot)
    theta_after = theta[::-1]  # the legs swap roles
    return np.linalg.solve(T, theta_after), np.linalg.solve(T, theta_dot_after)


def point_masses(parameters: CompassWalkerParameters, q, v):
    """[(mass, position, velocity)] in the slope frame (x, z), stance foot at the origin.

    Written from the geometry: hip at l (sin, cos) of the stance angle, leg masses a from the
    stance foot and b below the hip, the swing foot l below the hip along the swing leg.
    """
    a, b = parameters.a, parameters.b
    l = a + b
    stance, swing = q[0], q[0] + q[1]
    stance_rate, swing_rate = v[0], v[0] + v[1]
    along = lambda angle: np.array([math.sin(angle), math.cos(angle)])
    turning = lambda angle, rate: rate * np.array([math.cos(angle), -math.sin(angle)])
    hip, hip_velocity = l * along(stance), l * turning(stance, stance_rate)
    return [
        (parameters.leg_mass, a * along(stance), a * turning(stance, stance_rate)),
        (parameters.hip_mass, hip, hip_velocity),
        (parameters.leg_mass, hip - b * along(swing), hip_velocity - b * turning(swing, swing_rate)),
    ]


def swing_foot(parameters: CompassWalkerParameters, q, v):
    """(position, velocity) of the swing foot from the geometry, stance foot at the origin."""
    l = parameters.a + parameters.b
    swing, swing_rate = q[0] + q[1], v[0] + v[1]
    _, hip, hip_velocity = point_masses(parameters, q, v)[1]
    return (hip - l * np.array([math.sin(swing), math.cos(swing)]),
            hip_velocity - l * swing_rate * np.array([math.cos(swing), -math.sin(swing)]))


def angular_momentum(masses, point):
    """Angular momentum about the y axis through `point` (slope frame, x forward, z up)."""
    return sum(m * ((r[1] - point[1]) * u[0] - (r[0] - point[0]) * u[1]) for m, r, u in masses)


def pre_impact_states(parameters: CompassWalkerParameters, count: int, seed: int):
    """States just before heel strike: swing foot on the slope ahead of the stance foot, legs
    apart by 2 alpha, velocities of either sign (the impact law holds for any of them)."""
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(count):
        alpha = rng.uniform(0.05, 0.6)
        # Equal legs: the swing foot is on the slope when the legs are symmetric about the normal.
        states.append((np.array([alpha, -2 * alpha]), rng.uniform(-3.0, 3.0, 2)))
    return states


def evaluate(walker: Walker, q, v):
    return tuple(np.array(x).ravel() for x in walker.heel_strike(q, v))


def assert_matches_goswami(walker: Walker, parameters, q, v):
    """The package's heel strike equals Goswami's closed form to rounding."""
    q_after, v_after = evaluate(walker, q, v)
    q_expected, v_expected = goswami_heel_strike(parameters, q, v)
    np.testing.assert_allclose(q_after, q_expected, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(v_after, v_expected, rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def nominal_walker() -> Walker:
    return Walker.compass(NOMINAL)


@pytest.mark.parametrize("parameters", [NOMINAL, *UNEQUAL], ids=["nominal", "heavy-hip", "heavy-legs",
                                                                  "mass-at-foot"])
def test_heel_strike_equals_goswami_transition(parameters):
    walker = Walker.compass(parameters)
    for q, v in pre_impact_states(parameters, 8, seed=11):
        assert_matches_goswami(walker, parameters, q, v)


def test_transition_also_holds_off_the_slope(nominal_walker):
    """The impact law only needs the legs' angle, not the foot on the ground: Goswami's form,
    derived from momentum balances about the contact point and the hip, holds for any state."""
    rng = np.random.default_rng(5)
    for _ in range(6):
        q, v = rng.uniform(-0.8, 0.8, 2), rng.uniform(-3, 3, 2)
        assert_matches_goswami(nominal_walker, NOMINAL, q, v)


@pytest.mark.parametrize("parameters", [NOMINAL, *UNEQUAL], ids=["nominal", "heavy-hip", "heavy-legs",
                                                                  "mass-at-foot"])
def test_angular_momentum_is_conserved_through_the_impact(parameters):
    walker = Walker.compass(parameters)
    for q, v in pre_impact_states(parameters, 6, seed=3):
        q_after, v_after = evaluate(walker, q, v)
        before = point_masses(parameters, q, v)
        contact, _ = swing_foot(parameters, q, v)
        # After the impact the new stance foot (the contact point) is the new frame's origin.
        after = point_masses(parameters, q_after, v_after)
        scale = sum(m for m, _, _ in before) * (parameters.a + parameters.b) * float(np.abs(v).max())
        assert angular_momentum(after, (0.0, 0.0)) == pytest.approx(angular_momentum(before, contact),
                                                                    abs=1e-12 * scale)
        # The trailing leg (old stance leg mass before, new swing leg mass after) about the hip:
        # its only impulse acts at the hip, and the hip's own motion contributes no impulse.
        trailing_before = angular_momentum([before[0]], before[1][1])
        trailing_after = angular_momentum([after[2]], after[1][1])
        assert trailing_after == pytest.approx(trailing_before, abs=1e-12 * scale)


@pytest.mark.parametrize("parameters", [NOMINAL, UNEQUAL[0]], ids=["nominal", "heavy-hip"])
def test_relabelling_keeps_every_mass_in_place(parameters):
    walker = Walker.compass(parameters)
    for q, v in pre_impact_states(parameters, 5, seed=8):
        q_after, v_after = evaluate(walker, q, v)
        contact, _ = swing_foot(parameters, q, v)
        before = point_masses(parameters, q, v)
        after = point_masses(parameters, q_after, v_after)
        # old stance leg mass -> new swing leg mass (a above its foot: b below the hip), hip -> hip
        np.testing.assert_allclose(contact + after[2][1], before[0][1], atol=1e-14)
        np.testing.assert_allclose(contact + after[1][1], before[1][1], atol=1e-14)
        np.testing.assert_allclose(contact + after[0][1], before[2][1], atol=1e-14)
        # the new swing foot is the old stance foot, at the old origin, on the slope
        new_swing_foot = np.array(walker.swing_foot_position(q_after)).ravel()
        np.testing.assert_allclose(contact + new_swing_foot, [0.0, 0.0], atol=1e-14)
        # the new stance leg is the old swing leg
        assert q_after[0] == pytest.approx(q[0] + q[1], abs=1e-15)


def test_impact_stops_the_landing_foot_and_loses_kinetic_energy(nominal_walker):
    """Plastic impact: the new stance foot is at rest afterwards, and kinetic energy is lost
    (Carnot's theorem: the loss is the kinetic energy of the velocity jump, always >= 0)."""
    model = nominal_walker.model
    for q, v in pre_impact_states(NOMINAL, 6, seed=21):
        q_after, v_after = evaluate(nominal_walker, q, v)
        before = float(model.kinetic_energy(q, v))
        after = float(model.kinetic_energy(q_after, v_after))
        assert after < before
        # the floating-base velocity after impact leaves the landing foot still
        v_floating, _ = nominal_walker.impact(q, v)
        jacobian = np.array(nominal_walker.floating.frame_jacobian(nominal_walker.swing_foot)(
            np.r_[0.0, 0.0, q]))[[0, 2], :]
        np.testing.assert_allclose(jacobian @ np.array(v_floating).ravel(), 0.0, atol=1e-12)


def test_trailing_foot_velocity_is_the_new_swing_foot_velocity(nominal_walker):
    """trailing_foot_velocity is the old stance foot's velocity right after impact: from the
    geometry, the new swing foot's velocity at (q+, v+) with the new stance foot at rest."""
    for q, v in pre_impact_states(NOMINAL, 6, seed=4):
        q_after, v_after = evaluate(nominal_walker, q, v)
        _, expected = swing_foot(NOMINAL, q_after, v_after)
        computed = np.array(nominal_walker.trailing_foot_velocity(q, v)).ravel()
        np.testing.assert_allclose(computed, expected, rtol=1e-12, atol=1e-12)


# Leg mass ratios (leg mass / hip mass) from Garcia's limit to legs far heavier than the hip, with
# the leg masses at the feet (Garcia's geometry) and at mid-leg.
RATIOS = [1e-8, 1e-6, 1e-4, 1e-2, 1.0, 1e2, 1e3]


@pytest.mark.parametrize("a, b", [(0.0, 1.0), (0.5, 0.5)], ids=["mass-at-foot", "mid-leg"])
@pytest.mark.parametrize("ratio", RATIOS)
def test_heel_strike_is_accurate_for_any_leg_mass_ratio(ratio, a, b):
    """Garcia's simplest walker needs leg mass -> 0. Against Goswami's closed form (rows scaled by
    the leg mass, accurate to ~1e-16 relative at any ratio), to 2e-14 of the largest pre-impact
    rate: measured at most 3e-15 over these ratios (Goswami's form against exact rational
    arithmetic on the same inputs differs by < 1e-15). The scale is |v-| rather than |v+|: with
    heavy feet (ratio 1e3, a = 0) nearly all the mass stops and |v+| ~ 1e-3 |v-|, and the walker's
    error relative to |v+| grows to ~7e-12 (the heavy trailing foot, at rest, has its zero velocity
    computed as a sum of terms of size |v-| in the landing foot's coordinates).
    Before the walker solved the impact in those coordinates, a KKT solve in the old stance foot's
    coordinates was off by 3e-4 at ratio 1e-6 (CasADi's symbolic solve) or by 1e-7 at 1e-8 (any
    solver: the rounded mass matrix itself loses digits in proportion to hip mass / leg mass)."""
    parameters = CompassWalkerParameters(hip_mass=1.0, leg_mass=ratio, a=a, b=b)
    walker = Walker.compass(parameters, slope=0.009)
    states = pre_impact_states(parameters, 8, seed=17) + [(np.array([0.2, -0.4]), np.array([0.6, 0.3]))]
    for q, v in states:
        q_after, v_after = evaluate(walker, q, v)
        q_expected, v_expected = goswami_heel_strike(parameters, q, v)
        np.testing.assert_allclose(q_after, q_expected, rtol=0, atol=1e-15)
        np.testing.assert_allclose(v_after, v_expected, rtol=0, atol=2e-14 * np.abs(v).max())


@pytest.mark.parametrize("ratio", [1e-8, 1.0, 1e3])
def test_impulse_is_the_change_of_linear_momentum(ratio):
    """The only external impulse acts at the landing foot: it is the walker's change of linear
    momentum, computed here from the point masses, and in a heel strike of a forward-falling walker
    (hip moving forward and down onto the front leg) it pushes up. To 1e-12 of (total mass) x |v|."""
    parameters = CompassWalkerParameters(hip_mass=1.0, leg_mass=ratio, a=0.0, b=1.0)
    walker = Walker.compass(parameters, slope=0.009)
    for q, v in pre_impact_states(parameters, 6, seed=9):
        q_after, v_after = evaluate(walker, q, v)
        _, impulse = walker.impact(q, v)
        impulse = np.array(impulse).ravel()
        before = sum(m * u for m, _, u in point_masses(parameters, q, v))
        after = sum(m * u for m, _, u in point_masses(parameters, q_after, v_after))
        scale = (1.0 + 2 * ratio) * float(np.abs(v).max())
        np.testing.assert_allclose(impulse, after - before, rtol=0, atol=1e-12 * scale)
    # stance leg turning forward (hip moving forward and, past the normal, down), swing leg swinging
    # forward relative to it: the landing foot is pushed up by the ground
    q, v = np.array([0.2, -0.4]), np.array([0.6, 0.3])
    assert float(walker.impact(q, v)[1][1]) > 0


def test_relabel_map_that_depends_on_position_is_refused():
    relabel = np.array([[1.0, 0.0, 1.0, 1.0], [0.0, 0.0, 0.0, -1.0]])
    with pytest.raises(ModelError, match=r"first two columns \(the floating x, z\) must be zero"):
        Walker(compass_walker_urdf(), "stance_foot", "swing_foot", relabel)


def test_relabel_map_that_is_not_invertible_is_refused():
    relabel = np.array([[0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 1.0, 1.0]])
    with pytest.raises(ModelError, match=r"columns for \(pitch, joints\) must be invertible"):
        Walker(compass_walker_urdf(), "stance_foot", "swing_foot", relabel)


@pytest.mark.parametrize("legs", [dict(swing_a=0.45, swing_b=0.55), dict(swing_a=0.5, swing_b=0.45)],
                         ids=["mass-elsewhere", "shorter"])
def test_walker_with_unequal_legs_has_no_heel_strike(legs):
    """The impact is solved in the next step's coordinates of the same model: legs that are not
    interchangeable would give a wrong impact, so it is refused, with the reason."""
    walker = Walker.compass(CompassWalkerParameters(hip_mass=1.0, leg_mass=1e-8, **legs))
    with pytest.raises(ModelError, match="heel strike needs interchangeable legs.*one model per stance leg"):
        walker.heel_strike
