"""Muscles of OpenSim models (spacetime.model.muscles): paths, DeGroote-Fregly 2016 curves and forces, against
OpenSim 4.6 itself (numbers stored by tests/data/osim/make_muscle_reference.py), against closed forms of
the curves written here, against Pinocchio's numeric frame placements and finite differences, and every
refusal in one line naming the file, the muscle and the element."""

import json
import logging
import math
import pathlib

import casadi
import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from spacetime.errors import ModelError
from spacetime.model.muscles import QUANTITIES, DeGrooteFregly2016Muscle, MuscleSet, SimmSpline
from spacetime.model.muscles.paths import ConditionalPathPoint
from spacetime.model.osim import read_osim

DATA = pathlib.Path(__file__).resolve().parent / "data" / "osim"
GAIT = pathlib.Path(__file__).resolve().parent.parent / "models" / "opensim" / "2D_gait.osim"
REFERENCE = json.loads((DATA / "2D_gait.muscles.json").read_text())


@pytest.fixture(scope="module")
def gait():
    return st.Model.from_osim(GAIT)


def state_of(model, entry):
    q, v = np.zeros(model.nq), np.zeros(model.nv)
    for name in REFERENCE["coordinates"]:
        q[model.configuration_index(name)] = entry["q"][name]
        v[model.velocity_index(name)] = entry["u"][name]
    return q, v


def relative_error(mine, reference, floor):
    """|mine - reference| / max(|reference|, floor): relative where the value is not tiny."""
    mine, reference = np.asarray(mine, float), np.asarray(reference, float)
    return np.abs(mine - reference) / np.maximum(np.abs(reference), floor)


# --- against OpenSim ---------------------------------------------------------------------------------
# (name in the reference, name in MuscleSet.quantities, floor below which the error is absolute)
COMPARED = [
    ("length", "muscle_tendon_length", 1e-3), ("lengthening_velocity", "lengthening_velocity", 1e-3),
    ("fiber_length", "fiber_length", 1e-3), ("fiber_velocity", "fiber_velocity", 1e-3),
    ("normalized_fiber_length", "normalized_fiber_length", 1e-3),
    ("normalized_fiber_velocity", "normalized_fiber_velocity", 1e-3), ("pennation_angle", "pennation_angle", 1e-3),
    ("active_force_length_multiplier", "active_force_length_multiplier", 1e-6),
    ("passive_force_multiplier", "passive_force_multiplier", 1e-6),
    ("force_velocity_multiplier", "force_velocity_multiplier", 1e-6),
    ("active_fiber_force", "active_fiber_force", 1e-3), ("tendon_force", "tendon_force", 1e-3),
]


def test_muscles_agree_with_opensim(gait):
    """At 28 states of 2D_gait.osim (20 random within the coordinates' ranges, 8 on either side of the
    conditional path points' ranges), every muscle's length, lengthening velocity, fibre length and
    velocity (and normalised), pennation, the three force multipliers, active and passive fibre force
    and tendon force equal OpenSim 4.6's to 1e-9 relative (absolute below the floor: values that
    cancel to near zero). Both compute the same double-precision operations, so agreement is at
    rounding level (measured: lengths bit for bit, velocities to 2e-12 where they nearly cancel, the
    rest to 3e-14); 1e-9 leaves the margin and still catches any wrong constant or sign."""
    muscles = gait.muscles
    assert list(muscles.names) == REFERENCE["muscles"]
    for entry in REFERENCE["states"]:
        q, v = state_of(gait, entry)
        a = np.array([entry["activation"][name] for name in muscles.names])
        values = dict(zip(muscles.quantities.name_out(), (np.array(x).ravel() for x in muscles.quantities(q, v, a))))
        for reference_name, name, floor in COMPARED:
            reference = [entry["muscles"][m][reference_name] for m in muscles.names]
            assert relative_error(values[name], reference, floor).max() < 1e-9, (reference_name, entry["probe"])
        passive = [entry["muscles"][m]["passive_fiber_force"] for m in muscles.names]
        mine = values["passive_fiber_elastic_force"] + values["passive_fiber_damping_force"]
        assert relative_error(mine, passive, 1e-3).max() < 1e-9
        forces = np.array(muscles.forces(q, v, a)).ravel()
        np.testing.assert_array_equal(forces, values["tendon_force"])


def test_moment_arms_agree_with_opensim(gait):
    """Moment arms about every coordinate equal OpenSim's GeometryPath::computeMomentArm to 1e-12 m.
    OpenSim's is not a finite difference: it applies a unit tension along the path, maps the point
    forces to generalized forces through the system Jacobian and adds each MovingPathPoint's
    dp/dq term, which is -dl/dq exactly; measured agreement 8e-16 m (moment arms here are up to 0.06 m)."""
    muscles = gait.muscles
    columns = [gait.velocity_index(c) for c in REFERENCE["coordinates"]]
    for entry in REFERENCE["states"]:
        q, _ = state_of(gait, entry)
        arms = np.array(muscles.moment_arms(q))[:, columns]
        reference = np.array([[entry["muscles"][m]["moment_arms"][c] for c in REFERENCE["coordinates"]]
                              for m in muscles.names])
        np.testing.assert_allclose(arms, reference, rtol=0, atol=1e-12)


COMPLIANT_REFERENCE = json.loads((DATA / "2D_gait.compliant_tendons.json").read_text())


def test_compliant_tendons_agree_with_opensim(gait):
    """With every tendon compliant (OpenSim's explicit mode) at 12 random states and normalised tendon
    forces: tendon and fibre lengths, fibre velocity, pennation, multipliers, fibre and tendon forces and
    dF~T/dt equal OpenSim's (explicit_tendon), and the implicit form's equilibrium residual at a given
    dF~T/dt equals OpenSim's calcEquilibriumResidual (implicit_tendon), to 1e-9 relative (measured 5e-14).
    Where OpenSim's explicit form overflows (sinh of a force-velocity multiplier far out of range, when a
    f_L is small), ours gives the same infinity."""
    muscles = gait.muscles
    assert list(muscles.names) == COMPLIANT_REFERENCE["muscles"]
    compared = 0
    for entry in COMPLIANT_REFERENCE["states"]:
        q, v = state_of(gait, entry)
        a, force, derivative = (np.array([entry[key][m] for m in muscles.names])
                                for key in ("activation", "normalized_tendon_force", "normalized_tendon_force_derivative"))
        explicit = dict(zip(muscles.explicit_tendon.name_out(),
                            (np.array(x).ravel() for x in muscles.explicit_tendon(q, v, a, force))))
        implicit = dict(zip(muscles.implicit_tendon.name_out(),
                            (np.array(x).ravel() for x in muscles.implicit_tendon(q, v, a, force, derivative))))
        for key in entry["muscles"][muscles.names[0]]:
            mine = implicit[key] if key == "equilibrium_residual" else explicit[key]
            reference = np.array([entry["muscles"][m][key] for m in muscles.names])
            finite = np.isfinite(reference)
            np.testing.assert_array_equal(mine[~finite], reference[~finite])
            assert relative_error(mine[finite], reference[finite], 1e-3).max() < 1e-9, key
            compared += finite.sum()
    assert compared > 2000


def test_implicit_and_explicit_tendons_agree_without_damping():
    """Without fibre damping the explicit form balances the tendon exactly, so the implicit form's
    residual vanishes at the explicit form's dF~T/dt and gives back its fibre velocity (1e-12), and
    a rigid tendon is the compliant one at the tendon slack length (F~T where l~T = 1 is zero)."""
    muscle = DeGrooteFregly2016Muscle("m", max_isometric_force=800.0, optimal_fiber_length=0.09,
                                      tendon_slack_length=0.3, pennation_angle_at_optimal=0.2)
    value = lambda x: float(casadi.DM(x))  # noqa: E731
    for lmt, vmt, a, force in ((0.39, 0.1, 0.5, 0.4), (0.4, -0.3, 0.8, 0.9), (0.38, 0.05, 0.2, 0.1)):
        explicit = muscle.compliant_tendon(lmt, vmt, a, force)
        implicit = muscle.compliant_tendon(lmt, vmt, a, force, explicit["normalized_tendon_force_rate"])
        assert abs(value(implicit["equilibrium_residual"])) < 1e-12
        assert value(implicit["fiber_velocity"]) == pytest.approx(value(explicit["fiber_velocity"]), rel=1e-12)
    assert value(muscle.tendon_force_length_inverse(0.0)) == pytest.approx(1.0, abs=1e-15)


def test_activation_rate_agrees_with_opensim(gait):
    """da/dt at the stored activations and excitations equals OpenSim's state derivative to 1e-12
    relative (a handful of operations; measured 4e-16)."""
    muscles = gait.muscles
    for entry in REFERENCE["states"]:
        a = np.array([entry["activation"][m] for m in muscles.names])
        e = np.array([entry["excitation"][m] for m in muscles.names])
        rate = np.array(muscles.activation_rate(e, a)).ravel()
        reference = [entry["muscles"][m]["activation_rate"] for m in muscles.names]
        assert relative_error(rate, reference, 1e-6).max() < 1e-12


def test_reference_states_cover_both_sides_of_every_conditional_range(gait):
    """The stored states put each conditional point's coordinate inside and outside its range (so the
    comparison with OpenSim checks both branches), for every conditional point of the model."""
    for muscle in gait.muscles.definitions:
        for point in muscle.path.points:
            if isinstance(point, ConditionalPathPoint):
                low, high = point.range
                values = [entry["q"][point.coordinate] for entry in REFERENCE["states"]]
                inside = [low - 1e-5 <= x <= high + 1e-5 for x in values]
                assert any(inside) and not all(inside), (muscle.name, point.name)


# --- path kinematics against Pinocchio and finite differences -----------------------------------------
def world_point(model, data, body, location):
    frame = model.pinocchio.getFrameId(body)
    placement = data.oMf[frame]
    return placement.translation + placement.rotation @ np.array(location)


def test_conditional_point_switches_discretely_at_its_range(gait):
    """rect_fem_r passes through rect_fem_r-P2 (on the femur) only while knee_angle_r is within
    [-2.61799, -1.45997] (+- 1e-5, OpenSim's margin). On either side of -1.45997 the length equals the
    sum of the straight segments through the active points, computed here from Pinocchio's numeric
    frame placements (P3 is a MovingPathPoint: its location comes from the path's own splines), to 1e-15 m;
    inside, the length is longer than the straight segment that skips P2 (the point is off the line)."""
    muscles = gait.muscles
    i = muscles.index("rect_fem_r")
    p1, p2, p3 = muscles.definitions[i].path.points
    knee = gait.configuration_index("knee_angle_r")
    data = gait.pinocchio.createData()
    for side, knee_angle in (("inside", -1.45997 - 1e-3), ("outside", -1.45997 + 1e-3),
                             ("inside, within the margin", -1.45997 + 0.9e-5), ("outside the margin", -1.45997 + 1.1e-5)):
        q = gait.pinocchio.referenceConfigurations["default"].copy()
        q[knee] = knee_angle
        pin.framesForwardKinematics(gait.pinocchio, data, q)
        moving = [float(f(casadi.DM(knee_angle))) for f in p3.functions]
        a, b, c = (world_point(gait, data, p1.body, p1.location), world_point(gait, data, p2.body, p2.location),
                   world_point(gait, data, p3.body, moving))
        through, skipping = np.linalg.norm(b - a) + np.linalg.norm(c - b), np.linalg.norm(c - a)
        length = float(muscles.lengths(q)[i])
        expected = through if side.startswith("inside") else skipping
        assert length == pytest.approx(expected, abs=1e-15), side
        assert through - skipping > 1e-4  # the two branches differ measurably


def test_moving_point_is_clamped_to_its_coordinate_range(gait):
    """A MovingPathPoint's location is its splines at the coordinate clamped to the coordinate's range
    (OpenSim's MovingPathPoint::getLocation): with knee_angle_r 0.2 rad beyond its upper end 0.174533,
    rect_fem_r's length is the distance to P3 placed by the tibia's pose at 0.374533 rad and the splines
    at 0.174533 (1e-15 m from Pinocchio's numeric placements), not the splines' linear extrapolation."""
    muscles = gait.muscles
    i = muscles.index("rect_fem_r")
    p1, _, p3 = muscles.definitions[i].path.points
    knee = gait.configuration_index("knee_angle_r")
    upper = gait.upper_position_limit[knee]
    q = gait.pinocchio.referenceConfigurations["default"].copy()
    q[knee] = upper + 0.2
    data = gait.pinocchio.createData()
    pin.framesForwardKinematics(gait.pinocchio, data, q)
    clamped = [float(f(casadi.DM(upper))) for f in p3.functions]
    extrapolated = [float(f(casadi.DM(upper + 0.2))) for f in p3.functions]
    start = world_point(gait, data, p1.body, p1.location)
    length = float(muscles.lengths(q)[i])
    assert length == pytest.approx(np.linalg.norm(world_point(gait, data, p3.body, clamped) - start), abs=1e-15)
    assert abs(length - np.linalg.norm(world_point(gait, data, p3.body, extrapolated) - start)) > 1e-4


def random_states(model, rng, count):
    """Configurations uniform within the ranges, 0.02 rad away from every conditional switch (so that a
    central difference of step 1e-6 never straddles one), and velocities uniform in [-3, 3]."""
    switches = [(p.coordinate, bound) for m in model.muscles.definitions for p in m.path.points
                if isinstance(p, ConditionalPathPoint) for bound in p.range]
    states = []
    while len(states) < count:
        low, high = model.lower_position_limit, model.upper_position_limit
        q = rng.uniform(low, high)
        if all(abs(q[model.configuration_index(c)] - b) > 0.02 for c, b in switches):
            states.append((q, rng.uniform(-3, 3, model.nv)))
    return states


def test_moment_arms_are_minus_the_length_gradient_by_central_differences(gait):
    """moment_arms(q) = -dl/dq: central differences of lengths(q) with step h = 1e-6 agree to 1e-8 m
    (truncation h^2 l''' / 6 ~ 1e-13, rounding eps l / h ~ 1e-10)."""
    muscles = gait.muscles
    h = 1e-6
    for q, _ in random_states(gait, np.random.default_rng(3), 5):
        arms = np.array(muscles.moment_arms(q))
        for k in range(gait.nv):
            step = np.zeros(gait.nq)
            step[k] = h
            derivative = (np.array(muscles.lengths(q + step)) - np.array(muscles.lengths(q - step))).ravel() / (2 * h)
            np.testing.assert_allclose(-arms[:, k], derivative, rtol=0, atol=1e-8)


def test_lengthening_velocities_are_the_time_derivative_of_lengths(gait):
    """velocities(q, v) = d/dt lengths(q + t v) at t = 0 (q' = v): central difference in t with step 1e-6,
    to 1e-8 m/s for the same reasons as the moment arms."""
    muscles = gait.muscles
    h = 1e-6
    for q, v in random_states(gait, np.random.default_rng(4), 5):
        derivative = (np.array(muscles.lengths(q + h * v)) - np.array(muscles.lengths(q - h * v))).ravel() / (2 * h)
        np.testing.assert_allclose(np.array(muscles.velocities(q, v)).ravel(), derivative, rtol=0, atol=1e-8)


def test_generalized_forces_are_moment_arms_transposed_times_tendon_forces(gait):
    """generalized_forces = R(q)^T F: the muscles' joint torques are their moments, checked against the
    product computed here with numpy (1e-12 relative: one matrix product)."""
    muscles = gait.muscles
    rng = np.random.default_rng(5)
    for q, v in random_states(gait, rng, 3):
        a = rng.uniform(0.01, 1, len(muscles))
        tau = np.array(muscles.generalized_forces(q, v, a)).ravel()
        expected = np.array(muscles.moment_arms(q)).T @ np.array(muscles.forces(q, v, a)).ravel()
        np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-12)
        assert np.all(tau[:3] == 0) or np.allclose(tau[:3], 0, atol=1e-12)  # the pelvis's free coordinates


def test_muscle_functions_take_symbols(gait):
    """The functions are casadi Functions: called on symbols, they give expressions whose Jacobians exist
    (what a transcription does with them), and the excitations' bounds are the file's min/max_control."""
    muscles = gait.muscles
    q, v, a = casadi.SX.sym("q", gait.nq), casadi.SX.sym("v", gait.nv), casadi.SX.sym("a", len(muscles))
    tau = muscles.generalized_forces(q, v, a)
    assert casadi.jacobian(tau, a).shape == (gait.nv, len(muscles))
    np.testing.assert_array_equal(muscles.parameter("min_control"), 0.01)
    np.testing.assert_array_equal(muscles.parameter("max_control"), 1.0)


def test_models_not_read_from_osim_have_no_muscles():
    """A URDF model has no muscle set (model.muscles is None); an .osim file without muscles has an empty one."""
    urdf = pathlib.Path(__file__).resolve().parent.parent / "models" / "compass_walker.urdf"
    assert st.Model.from_urdf(urdf, root="planar-xz").muscles is None
    assert len(st.Model.from_osim(DATA / "pendulum.osim").muscles) == 0


# --- the curves against their closed forms ---------------------------------------------------------------
def test_curves_pass_through_their_defining_points():
    """OpenSim's constants make the active force-length curve 1 at l~ = 1, the force-velocity curve 1 at
    v~ = 0 and 0 at v~ = -1, the passive curve 0 at l~ = 0.2 and 1 at l~ = 1 + e0, the tendon curve 0 at
    slack length and 1 at strain eT (to 1e-6: the constants were fitted to ten digits)."""
    muscle = DeGrooteFregly2016Muscle("m", passive_fiber_strain_at_one_norm_force=0.5, tendon_strain_at_one_norm_force=0.04)
    value = lambda expression: float(casadi.DM(expression))  # noqa: E731
    assert value(muscle.active_force_length_multiplier(1.0)) == pytest.approx(1.0, abs=1e-6)
    assert value(muscle.force_velocity_multiplier(0.0)) == pytest.approx(1.0, abs=1e-6)
    assert value(muscle.force_velocity_multiplier(-1.0)) == pytest.approx(0.0, abs=1e-6)
    assert value(muscle.passive_force_multiplier(0.2)) == pytest.approx(0.0, abs=1e-15)
    assert value(muscle.passive_force_multiplier(1.5)) == pytest.approx(1.0, abs=1e-15)
    assert value(muscle.tendon_force_multiplier(1.0)) == pytest.approx(0.0, abs=1e-15)
    assert value(muscle.tendon_force_multiplier(1.04)) == pytest.approx(1.0, abs=1e-14)
    for v in (-0.9, -0.3, 0.0, 0.4, 1.2):
        assert value(muscle.force_velocity_inverse(muscle.force_velocity_multiplier(v))) == pytest.approx(v, abs=1e-12)
    for f in (0.0, 0.7, 2.0):
        assert value(muscle.tendon_force_multiplier(muscle.tendon_force_length_inverse(f))) == pytest.approx(f, abs=1e-12)
    wide = DeGrooteFregly2016Muscle("w", active_force_width_scale=2.0)
    # width scale w maps l~ to (l~ - 1) / w + 1: twice as wide about the optimum
    assert value(wide.active_force_length_multiplier(1.4)) == pytest.approx(value(muscle.active_force_length_multiplier(1.2)), rel=1e-15)
    assert value(DeGrooteFregly2016Muscle("p", ignore_passive_fiber_force=True).passive_force_multiplier(1.5)) == 0


def test_rigid_tendon_force_closed_form():
    """A pennate muscle (alpha_opt = 0.3 rad) with a rigid tendon at l_MT = l_T + 0.9 l_opt cos(0.25),
    lengthening at 0.2 m/s: fibre length sqrt((l_MT - l_T)^2 + (l_opt sin 0.3)^2), cos(alpha) from the
    same triangle, fibre velocity 0.2 cos(alpha), and tendon force (a f_L f_V + f_PE + d v~) cos(alpha) F_max
    with the curves evaluated here from their formulas (1e-13 relative)."""
    F, lopt, lts, alpha0, vmax, damping, a = 1500.0, 0.12, 0.25, 0.3, 10.0, 0.01, 0.6
    muscle = DeGrooteFregly2016Muscle("m", max_isometric_force=F, optimal_fiber_length=lopt, tendon_slack_length=lts,
                                      pennation_angle_at_optimal=alpha0, max_contraction_velocity=vmax,
                                      fiber_damping=damping)
    lmt = lts + 0.9 * lopt * math.cos(0.25)
    values = {k: float(casadi.DM(x)) for k, x in muscle.rigid_tendon(lmt, 0.2, a).items()}
    h = lopt * math.sin(alpha0)
    fiber = math.hypot(lmt - lts, h)
    cos_alpha = (lmt - lts) / fiber
    vn = 0.2 * cos_alpha / (vmax * lopt)
    x = fiber / lopt
    fl = sum(b1 * math.exp(-0.5 * (x - b2) ** 2 / (b3 + b4 * x) ** 2) for b1, b2, b3, b4 in (
        (0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
        (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
        (0.1, 1.0, 0.353553390593274, 0.0)))
    fpe = (math.exp(4 * (x - 1) / 0.6) - math.exp(4 * (0.2 - 1) / 0.6)) / (math.exp(4) - math.exp(4 * (0.2 - 1) / 0.6))
    fv = -0.3211346127989808 * math.asinh(-8.149 * vn - 0.374) + 0.8825327733249912
    assert values["fiber_length"] == pytest.approx(fiber, rel=1e-15)
    assert values["pennation_angle"] == pytest.approx(math.asin(h / fiber), rel=1e-14)
    assert values["normalized_fiber_velocity"] == pytest.approx(vn, rel=1e-14)
    assert values["tendon_force"] == pytest.approx((a * fl * fv + fpe + damping * vn) * cos_alpha * F, rel=1e-13)


def test_activation_rate_closed_form():
    """da/dt = [(f + 1/2) / (tau_a z) + (1/2 - f) z / tau_d] (e - a), f = tanh(b (e - a)) / 2, z = 1/2 + 3a/2:
    zero at e = a; with a steep blend (b = 1e4) it is (e - a) / (tau_a z) when rising and (e - a) z / tau_d
    when falling (to 1e-12 relative: tanh is 1 to that precision at b (e - a) = 2e3)."""
    muscle = DeGrooteFregly2016Muscle("m", activation_time_constant=0.02, deactivation_time_constant=0.05,
                                      activation_dynamics_smoothing=1e4)
    value = lambda e, a: float(casadi.DM(muscle.activation_rate(e, a)))  # noqa: E731
    assert value(0.4, 0.4) == 0
    assert value(0.9, 0.3) == pytest.approx(0.6 / (0.02 * (0.5 + 0.45)), rel=1e-12)
    assert value(0.1, 0.5) == pytest.approx(-0.4 * (0.5 + 0.75) / 0.05, rel=1e-12)


# --- OpenSim's spline ---------------------------------------------------------------------------------
def test_simm_spline_interpolates_and_reproduces_cubics():
    """SIMM's end conditions (end third derivatives from divided differences over four knots) make the
    spline exact for a cubic polynomial: through uneven knots of p(x) = 1 - 2x + 0.5x^2 + 0.3x^3 it
    equals p between the knots and p' there (1e-12); outside it continues linearly with the end slope,
    as OpenSim extrapolates; at each knot it takes the knot's value (1e-15)."""
    p = lambda x: 1 - 2 * x + 0.5 * x ** 2 + 0.3 * x ** 3  # noqa: E731
    dp = lambda x: -2 + x + 0.9 * x ** 2  # noqa: E731
    knots = (-1.0, -0.4, 0.1, 0.35, 0.9, 1.6, 2.0)
    spline = SimmSpline(knots, tuple(p(x) for x in knots))
    x = casadi.SX.sym("x")
    f = casadi.Function("f", [x], [spline(x), casadi.jacobian(spline(x), x)])
    for point in knots:
        assert float(f(point)[0]) == pytest.approx(p(point), abs=1e-15)
    for point in np.linspace(-1, 2, 31):
        value, slope = (float(w) for w in f(point))
        assert value == pytest.approx(p(point), abs=1e-12)
        assert slope == pytest.approx(dp(point), abs=1e-11)
    assert float(f(3.0)[0]) == pytest.approx(p(2.0) + dp(2.0), abs=1e-11)
    assert float(f(-1.5)[0]) == pytest.approx(p(-1.0) - 0.5 * dp(-1.0), abs=1e-11)
    line = SimmSpline((0.0, 2.0), (1.0, 5.0))  # two knots: the line through them
    assert float(casadi.DM(line(casadi.DM(0.5)))) == pytest.approx(2.0, rel=1e-15)


# --- refusals ---------------------------------------------------------------------------------------
def edited(tmp_path, old, new, count=1):
    text = GAIT.read_text()
    assert old in text
    path = tmp_path / "edited.osim"
    path.write_text(text.replace(old, new, count))
    return path


def one_line(excinfo):
    message = str(excinfo.value)
    assert "\n" not in message
    return message


def test_a_path_point_on_an_unknown_body_is_refused(tmp_path):
    path = edited(tmp_path, """<PathPoint name="bifemlh_r-P2">
                                <location> -0.0290986 -0.0348024 0.0284509</location>
                                <socket_parent_frame>/bodyset/tibia_r</socket_parent_frame>""",
                  """<PathPoint name="bifemlh_r-P2">
                                <location> -0.0290986 -0.0348024 0.0284509</location>
                                <socket_parent_frame>/bodyset/shin_r</socket_parent_frame>""")
    with pytest.raises(ModelError) as excinfo:
        read_osim(path)
    message = one_line(excinfo)
    assert str(path) in message and "hamstrings_r" in message and "bifemlh_r-P2" in message and "shin_r" in message


def test_a_conditional_point_on_an_unknown_coordinate_is_refused(tmp_path):
    path = edited(tmp_path, "<socket_coordinate>/jointset/knee_r/knee_angle_r</socket_coordinate>",
                  "<socket_coordinate>/jointset/knee_r/knee_flexion_r</socket_coordinate>")
    with pytest.raises(ModelError) as excinfo:
        read_osim(path)
    message = one_line(excinfo)
    assert "ConditionalPathPoint 'rect_fem_r-P2'" in message and "knee_flexion_r" in message and str(path) in message


def test_a_malformed_spline_is_refused(tmp_path):
    path = edited(tmp_path, "<x> -2.0944 0.1745</x>", "<x> -2.0944 0.1745 0.3</x>")
    with pytest.raises(ModelError) as excinfo:
        read_osim(path)
    message = one_line(excinfo)
    assert "MovingPathPoint 'rect_fem_r-P3'" in message and "z_location SimmSpline" in message and "3 x, 2 y" in message
    path = edited(tmp_path, "<x> -2.0944 0.1745</x>", "<x> 0.1745 -2.0944</x>")
    with pytest.raises(ModelError, match="x must increase strictly"):
        read_osim(path)


def test_wrapping_on_a_path_and_other_path_points_are_refused(tmp_path):
    path = edited(tmp_path, "<PathWrapSet>\n                        <objects />",
                  "<PathWrapSet>\n                        <objects><PathWrap name=\"knee_wrap\" /></objects>")
    with pytest.raises(ModelError) as excinfo:
        read_osim(path)
    assert "PathWrap 'knee_wrap' on the path of DeGrooteFregly2016Muscle 'hamstrings_r'" in one_line(excinfo)
    path = edited(tmp_path, '<PathPoint name="bifemlh_r-P1">', '<ViaPoint name="bifemlh_r-P1">')
    path.write_text(path.read_text().replace("</PathPoint>", "</ViaPoint>", 1))
    with pytest.raises(ModelError, match="ViaPoint 'bifemlh_r-P1' of DeGrooteFregly2016Muscle 'hamstrings_r' is not supported"):
        read_osim(path)


def test_other_muscle_types_are_skipped_and_said_so(tmp_path, caplog):
    """A Thelen2003Muscle is not read: the model loads without it and the one 'not read' line names it."""
    path = edited(tmp_path, '<DeGrooteFregly2016Muscle name="tib_ant_l">', '<Thelen2003Muscle name="tib_ant_l">')
    text = path.read_text()
    last = text.rfind("</DeGrooteFregly2016Muscle>")
    path.write_text(text[:last] + "</Thelen2003Muscle>" + text[last + len("</DeGrooteFregly2016Muscle>"):])
    with caplog.at_level(logging.INFO, logger="spacetime.model.osim"):
        model = st.Model.from_osim(path)
    assert "tib_ant_l" not in model.muscles.names and len(model.muscles) == 17
    assert any("1 Thelen2003Muscle" in r.getMessage() for r in caplog.records)


def test_compliant_tendons_are_refused_until_made_rigid(tmp_path):
    """A muscle whose file asks for a compliant tendon: path kinematics work, forces are refused in one
    line naming it, and with_rigid_tendons() gives the rigid-tendon forces (those of the original file)."""
    path = edited(tmp_path, "<ignore_tendon_compliance>true</ignore_tendon_compliance>",
                  "<ignore_tendon_compliance>false</ignore_tendon_compliance>")
    model = st.Model.from_osim(path)
    q = model.pinocchio.referenceConfigurations["default"]
    assert np.array(model.muscles.lengths(q)).size == 18
    with pytest.raises(ModelError) as excinfo:
        model.muscles.forces  # noqa: B018
    assert "hamstrings_r" in one_line(excinfo) and "with_rigid_tendons" in str(excinfo.value)
    rigid = model.muscles.with_rigid_tendons()
    a = np.full(18, 0.3)
    original = st.Model.from_osim(GAIT).muscles
    np.testing.assert_array_equal(np.array(rigid.forces(q, np.zeros(10), a)), np.array(original.forces(q, np.zeros(10), a)))


def test_muscle_set_from_osim_on_a_model_and_unknown_names(gait):
    """MuscleSet.from_osim reads the same muscles onto a model built separately; an unknown muscle or
    parameter name is refused with the accepted ones."""
    muscles = MuscleSet.from_osim(GAIT, gait)
    assert muscles.names == gait.muscles.names
    with pytest.raises(ModelError, match="no muscle 'biceps'; muscles: hamstrings_r"):
        muscles.index("biceps")
    with pytest.raises(ModelError, match="no muscle parameter 'strength'"):
        muscles.parameter("strength")


# --- muscle-driven problems (spacetime.problem.forces.Muscles) ---------------------------------------
ARM = DATA / "muscle_arm.osim"
EXCITATIONS = {"flexor": 0.6, "extensor": 0.1}


@pytest.fixture(scope="module")
def arm():
    return st.Model.from_osim(ARM)


def arm_release(model, transcription):
    """The forearm from rest at 0 rad with both activations at 0.05, the excitations held at
    EXCITATIONS for 0.4 s: every decision is fixed by the dynamics (a simulation stated as an NLP)."""
    from spacetime.problem.forces import Muscles

    constraints = [st.constraints.Duration(0.4, 0.4), st.constraints.FixedState("initial", q=[0.0], v=[0.0]),
                   st.constraints.StateBounds(".*/activation", 0.05, 0.05, node="initial")]
    constraints += [st.constraints.ControlBounds(f"{name}/excitation", e, e) for name, e in EXCITATIONS.items()]
    problem = st.Problem(model=model, transcription=transcription, actuated=[], forces=[Muscles("muscles")],
                         constraints=constraints, objectives=[st.objectives.ControlSquared()], name="arm release")
    guess = st.problem.linear_configuration_guess(problem, [0.0], [0.3], 0.4)
    return st.solvers.solve(problem, guess, progress=False, check_discretisation=False)


def arm_reference(model):
    """scipy's solve_ivp (DOP853, 1e-12) of the same motion: a' = activation_rate(e, a) and
    q'' = ABA(q, v, R(q)^T F(q, v, a)) with Pinocchio's numeric ABA."""
    from scipy.integrate import solve_ivp

    muscles = model.muscles
    e = np.array([EXCITATIONS[name] for name in muscles.names])
    data = model.pinocchio.createData()

    def rate(t, y):
        q, v, a = y[:1], y[1:2], y[2:]
        tau = np.array(muscles.generalized_forces(q, v, a)).ravel()
        acceleration = pin.aba(model.pinocchio, data, q, v, tau)
        return np.concatenate([v, acceleration, np.array(muscles.activation_rate(e, a)).ravel()])

    return solve_ivp(rate, (0.0, 0.4), [0.0, 0.0, 0.05, 0.05], method="DOP853", rtol=1e-12, atol=1e-12,
                     dense_output=True)


def test_muscle_driven_motion_matches_solve_ivp(arm):
    """The Muscles force element in a Hermite-Simpson problem: on the mesh, the transcribed angle and
    activations are solve_ivp's of the muscle-driven ODE to O(h^4): from 40 to 80 intervals the error
    falls by more than 2^4 / 1.5 (measured 11.6 for the angle, 15.7 for the activations: the
    activations' time constant, about 10 ms, is close to the 5-10 ms steps, so the angle's ratio is
    still approaching 16) and is below 1e-5 at 80 (measured 7.6e-6 rad). It checks the wiring
    (activations integrated by OpenSim's dynamics, muscle moments added to Newton's laws with their
    sign) against a simulation written here from the MuscleSet's numeric functions and Pinocchio's ABA."""
    from spacetime.transcriptions import HermiteSimpson

    reference = arm_reference(arm)
    errors = []
    for intervals in (40, 80):
        solution = arm_release(arm, HermiteSimpson(2 * intervals + 1))
        assert solution.success, solution.status
        mesh = slice(0, None, 2)  # Hermite-Simpson's nodes alternate mesh points and midpoints
        expected = reference.sol(solution.t[mesh])
        errors.append(max(np.abs(solution.q[mesh, 0] - expected[0]).max(),
                          np.abs(solution.state("flexor/activation")[mesh] - expected[2]).max(),
                          np.abs(solution.state("extensor/activation")[mesh] - expected[3]).max()))
    assert reference.sol(0.4)[0] > 0.2  # the flexor wins: the forearm turns measurably
    assert errors[0] / errors[1] > 2 ** 4 / 1.5, errors
    assert errors[1] < 1e-5, errors


def test_muscle_driven_reach_uses_the_agonist(arm):
    """From rest at 0 to rest at 0.5 rad in 0.5 s with the least squared excitation: the solve converges,
    excitations stay within the file's [min_control, max_control] = [0.02, 1], the flexor (the agonist,
    positive moment arm) is excited more than the extensor, and the problem's quantities for modules
    are the MuscleSet's (tendon force at the solution's nodes, 1e-9 relative)."""
    from spacetime.problem.forces import Muscles
    from spacetime.transcriptions import Trapezoidal

    problem = st.Problem(model=arm, transcription=Trapezoidal(21), actuated=[], forces=[Muscles("muscles")],
                         constraints=[st.constraints.Duration(0.5, 0.5),
                                      st.constraints.FixedState("initial", q=[0.0], v=[0.0]),
                                      st.constraints.FixedState("final", q=[0.5], v=[0.0])],
                         objectives=[st.objectives.ControlSquared()], name="arm reach")
    guess = st.problem.linear_configuration_guess(problem, [0.0], [0.5], 0.5)
    solution = st.solvers.solve(problem, guess, progress=False, check_discretisation=False)
    assert solution.success, solution.status
    flexor, extensor = solution.control("flexor/excitation"), solution.control("extensor/excitation")
    for e in (flexor, extensor):
        assert e.min() >= 0.02 - 1e-8 and e.max() <= 1 + 1e-8
    assert flexor.mean() > extensor.mean()
    activations = np.column_stack([solution.state("flexor/activation"), solution.state("extensor/activation")])
    for k in range(solution.t.size):
        forces = np.array(arm.muscles.forces(solution.q[k], solution.v[k], activations[k])).ravel()
        value = np.array(problem.forces[0].quantities(arm)["flexor/tendon_force"](
            solution.q[k], solution.v[k], activations[k], np.zeros(2))).ravel()
        assert value[0] == pytest.approx(forces[0], rel=1e-9)


def test_muscles_element_refuses_a_model_without_muscles(tmp_path):
    """A model without muscles is refused in one line naming the element; a file with compliant
    tendons gives each muscle the normalised tendon force as a state (tests/test_tendons.py checks
    its dynamics), and ignore_tendon_compliance=True makes the tendons rigid (no such state)."""
    from spacetime.problem.forces import Muscles

    model = st.Model.from_osim(DATA / "pendulum.osim")
    with pytest.raises(st.errors.ProblemError, match="force element 'muscles': model .* has no muscles"):
        Muscles("muscles").states(model)
    path = tmp_path / "compliant_arm.osim"
    path.write_text(ARM.read_text().replace("<ignore_tendon_compliance>true", "<ignore_tendon_compliance>false"))
    compliant = st.Model.from_osim(path)
    assert Muscles("muscles").states(compliant) == ["flexor/activation", "flexor/normalized_tendon_force",
                                                    "extensor/activation", "extensor/normalized_tendon_force"]
    rigid = Muscles("muscles", ignore_tendon_compliance=True)
    assert rigid.states(compliant) == ["flexor/activation", "extensor/activation"]
    assert rigid.dynamics(compliant).numel_out(1) == compliant.nv


def test_a_module_bounds_a_muscle_quantity_like_a_spasticity_limit(arm):
    """A constraint written here reads the quantity "extensor/normalized_fiber_velocity" at the nodes
    (as a spasticity limit on the antagonist's lengthening would) and bounds it by 0.03. In the reach of
    test_muscle_driven_reach_uses_the_agonist the extensor, lengthening, peaks above that without the
    limit (measured 0.042); with it the peak is at the limit (recomputed from the solution's states by the MuscleSet
    itself, to 1e-6: IPOPT's tolerance) and the cost is higher (a constraint that binds)."""
    from dataclasses import dataclass

    from spacetime.problem.forces import Muscles
    from spacetime.problem.modules import Constraint
    from spacetime.transcriptions import Trapezoidal

    @dataclass(frozen=True)
    class LengtheningLimit(Constraint):
        muscle: str = "extensor"
        upper: float = 0.03
        name = "lengthening_limit"

        def add(self, problem, nodes, nlp):
            nlp.constrain(f"{self.name}({self.muscle})", nodes.quantity(f"{self.muscle}/normalized_fiber_velocity"),
                          -math.inf, self.upper, nodes=list(range(nodes.n)))

    def reach(extra):
        problem = st.Problem(model=arm, transcription=Trapezoidal(21), actuated=[], forces=[Muscles("muscles")],
                             constraints=[st.constraints.Duration(0.5, 0.5),
                                          st.constraints.FixedState("initial", q=[0.0], v=[0.0]),
                                          st.constraints.FixedState("final", q=[0.5], v=[0.0]), *extra],
                             objectives=[st.objectives.ControlSquared()], name="arm reach")
        solution = st.solvers.solve(problem, st.problem.linear_configuration_guess(problem, [0.0], [0.5], 0.5),
                                    progress=False, check_discretisation=False)
        assert solution.success, solution.status
        a = np.column_stack([solution.state("flexor/activation"), solution.state("extensor/activation")])
        velocity = [float(dict(zip(QUANTITIES, arm.muscles.quantities(solution.q[k], solution.v[k], a[k])))
                          ["normalized_fiber_velocity"][1]) for k in range(solution.t.size)]
        return solution, max(velocity)

    free, free_peak = reach([])
    limited, limited_peak = reach([LengtheningLimit()])
    assert free_peak > 0.03 + 1e-3
    assert limited_peak == pytest.approx(0.03, abs=1e-6)
    assert limited.objective > free.objective
