"""The compass walker's Pinocchio dynamics against the closed-form compass-gait equations.

The closed form is Goswami, Thuilot & Espiau's, in absolute leg angles from the vertical,
q_abs = (theta_swing, theta_stance):
    M(q_abs) q_abs'' + N(q_abs, q_abs') q_abs' + g(q_abs) = generalized forces,
written out here by hand. The URDF's coordinates are (theta_stance, hip angle) with
theta_swing = theta_stance + hip, so q_abs = T q with T below; the model's terms must equal
T^T M T, T^T N T q', T^T g. Tolerance 1e-12 relative: both sides are a few exact floating-point
operations on numbers of order one, so anything larger is a modelling error, not rounding.
"""

import numpy as np
import pytest

import spacetime as st

M_HIP, M_LEG, A, B, G = 10.0, 5.0, 0.5, 0.5, 9.81
L = A + B
T = np.array([[1.0, 1.0], [1.0, 0.0]])  # (theta_swing, theta_stance) = T @ (theta_stance, hip)


def goswami_terms(q_abs, v_abs, slope):
    """M, N q', g of the compass gait; angles from the true vertical, slope tilts the gravity."""
    th_ns, th_s = q_abs
    c, s = np.cos(th_s - th_ns), np.sin(th_s - th_ns)
    M = np.array([[M_LEG * B**2, -M_LEG * L * B * c],
                  [-M_LEG * L * B * c, (M_HIP + M_LEG) * L**2 + M_LEG * A**2]])
    N = np.array([[0.0, M_LEG * L * B * s * v_abs[1]],
                  [-M_LEG * L * B * s * v_abs[0], 0.0]])
    # In the slope frame the true vertical is turned by the slope: angle from vertical = angle + slope.
    g = np.array([M_LEG * B * G * np.sin(th_ns + slope),
                  -(M_HIP * L + M_LEG * A + M_LEG * L) * G * np.sin(th_s + slope)])
    return M, N @ v_abs, g


def states(count=25, seed=7):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-1.2, 1.2, 2), rng.uniform(-3, 3, 2)) for _ in range(count)]


@pytest.mark.parametrize("slope", [0.0, 0.0525])
def test_mass_coriolis_gravity_match_closed_form(compass_walker, slope):
    compass_walker.gravity = G * np.array([np.sin(slope), 0.0, -np.cos(slope)])
    M_fun, h_fun = compass_walker.mass_matrix, compass_walker.nonlinear_effects
    g_fun = compass_walker.generalized_gravity
    for q, v in states():
        M_abs, nv_abs, g_abs = goswami_terms(T @ q, T @ v, slope)
        np.testing.assert_allclose(np.array(M_fun(q)), T.T @ M_abs @ T, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(np.array(g_fun(q)).ravel(), T.T @ g_abs, rtol=1e-12, atol=1e-11)
        # nonlinear effects = Coriolis/centrifugal + gravity
        np.testing.assert_allclose(np.array(h_fun(q, v)).ravel(), T.T @ (nv_abs + g_abs),
                                   rtol=1e-12, atol=1e-11)
    compass_walker.gravity = [0.0, 0.0, -G]


def test_forward_dynamics_solves_closed_form(compass_walker):
    """ABA's acceleration satisfies the closed-form equations with the applied torques."""
    compass_walker.gravity = [0.0, 0.0, -G]
    for q, v in states(10, seed=3):
        tau = np.array([1.5, -0.7])
        a = np.array(compass_walker.forward_dynamics(q, v, tau)).ravel()
        M_abs, nv_abs, g_abs = goswami_terms(T @ q, T @ v, 0.0)
        residual = T.T @ (M_abs @ (T @ a) + nv_abs + g_abs) - tau
        assert np.abs(residual).max() < 1e-10


def test_frames_are_where_the_geometry_puts_them(compass_walker):
    """Hip at l(sin, cos) of the stance angle; swing foot a leg length below it along the swing leg."""
    q = np.array([0.3, -0.5])
    hip, _ = compass_walker.frame_placement("hip")(q)
    foot, _ = compass_walker.frame_placement("swing_foot")(q)
    stance = compass_walker.frame_placement("stance_foot")(q)[0]
    np.testing.assert_allclose(np.array(hip).ravel(), [L * np.sin(0.3), 0, L * np.cos(0.3)], atol=1e-14)
    swing = 0.3 - 0.5
    expected = np.array(hip).ravel() - L * np.array([np.sin(swing), 0, np.cos(swing)])
    np.testing.assert_allclose(np.array(foot).ravel(), expected, atol=1e-14)
    np.testing.assert_allclose(np.array(stance).ravel(), 0, atol=1e-15)


def test_energy_is_conserved_by_passive_motion(compass_walker):
    """Integrating ABA with zero torque keeps kinetic + potential energy constant (to RK4's error)."""
    compass_walker.gravity = [0.0, 0.0, -G]
    fd = compass_walker.forward_dynamics
    energy = lambda q, v: float(compass_walker.kinetic_energy(q, v)) + float(compass_walker.potential_energy(q))
    q, v = np.array([0.2, -0.4]), np.array([-1.0, 2.0])
    e0, h, zero = energy(q, v), 1e-3, np.zeros(2)
    f = lambda q, v: (v, np.array(fd(q, v, zero)).ravel())
    for _ in range(300):
        k1 = f(q, v)
        k2 = f(q + h / 2 * k1[0], v + h / 2 * k1[1])
        k3 = f(q + h / 2 * k2[0], v + h / 2 * k2[1])
        k4 = f(q + h * k3[0], v + h * k3[1])
        q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v = v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    # RK4 at h = 1 ms over 0.3 s: the energy drift is of order h^4 times the energy scale (~100 J).
    assert abs(energy(q, v) - e0) < 1e-8 * abs(e0)


def test_generator_writes_the_shipped_file_and_variants(tmp_path):
    """models/compass_walker.urdf is exactly the generator's nominal output; variants load."""
    from conftest import MODELS
    assert (MODELS / "compass_walker.urdf").read_text() == st.model.compass_walker_urdf()
    params = st.model.CompassWalkerParameters(hip_mass=12.0, leg_mass=4.0, swing_a=0.45, swing_b=0.5)
    path = st.model.write_compass_walker(tmp_path / "short_leg.urdf", params)
    model = st.Model.from_urdf(path, root="revolute-y")
    foot, _ = model.frame_placement("swing_foot")(np.zeros(2))
    np.testing.assert_allclose(np.array(foot).ravel(), [0, 0, 1.0 - 0.95], atol=1e-14)
    total = sum(inertia.mass for inertia in model.pinocchio.inertias)
    assert total == pytest.approx(12.0 + 2 * 4.0, rel=1e-14)


@pytest.mark.parametrize("field, value", [("hip_mass", 0.0), ("leg_mass", -1.0), ("a", float("nan")), ("a", -0.1),
                                          ("swing_b", -0.1)])
def test_generator_refuses_unphysical_parameters(field, value):
    with pytest.raises(st.ModelError, match=field.split("_")[-1]):
        st.model.compass_walker_urdf(st.model.CompassWalkerParameters(**{field: value}))
