"""Smooth sphere-floor contact (spacetime.model.smooth_contact, OpenSim's SmoothSphereHalfSpaceForce):
forces, torques and generalized forces against OpenSim 4.6 itself at 20 states of 2D_gait.osim (numbers
stored by tests/data/osim/make_contact_reference.py), the force law against closed forms written here
(Hertz, Coulomb plus viscous friction, nothing above the floor), and every refusal in one line."""

import json
import math
import pathlib

import casadi
import numpy as np
import pytest

import spacetime as st
from spacetime.model.osim import read_osim, unsupported_elements
from spacetime.model.smooth_contact import (
    ContactHalfSpace, ContactSphere, SmoothContact, SmoothContactParameters, SmoothContactSet, contact_force_law,
)

DATA = pathlib.Path(__file__).resolve().parent / "data" / "osim"
GAIT = pathlib.Path(__file__).resolve().parent.parent / "models" / "opensim" / "2D_gait.osim"
REFERENCE = json.loads((DATA / "2D_gait.contact_reference.json").read_text())
# Each force is a few dozen double-precision operations on the same inputs as OpenSim's: the two agree
# to a few units of 1e-16 relative (measured: 3e-14 at worst); 1e-9 relative leaves room and still
# catches any wrong term, smoothing or sign (those change the force by percent or more).
RELATIVE = 1e-9
# OpenSim's generalized forces are a difference of two inverse-dynamics residuals, each of the size of
# the weight's moments (62 kg * 9.81 m/s^2 * about 1 m): their rounding, about 1e-13, is absolute, so
# the tolerance is 1e-9 relative to the larger of the reference and that size.
WEIGHT_MOMENT = 62.0 * 9.80665 * 1.0


@pytest.fixture(scope="module")
def gait() -> SmoothContactSet:
    return SmoothContactSet.from_osim(GAIT)


def state_vectors(state: dict) -> tuple[np.ndarray, np.ndarray]:
    """q and v in the Pinocchio model's order from the reference's coordinates by name."""
    index = {c.name: c.index for c in read_osim(GAIT).coordinates}
    q, v = np.zeros(len(index)), np.zeros(len(index))
    for name, i in index.items():
        q[i], v[i] = state["q"][name], state["u"][name]
    return q, v


def by_index(values: dict) -> np.ndarray:
    index = {c.name: c.index for c in read_osim(GAIT).coordinates}
    out = np.zeros(len(index))
    for name, i in index.items():
        out[i] = values[name]
    return out


def close(actual, expected, floor: float = 1e-12) -> bool:
    actual, expected = np.asarray(actual, dtype=float).ravel(), np.asarray(expected, dtype=float).ravel()
    return bool(np.abs(actual - expected).max() <= RELATIVE * np.abs(expected).max() + floor)


# --- reading ----------------------------------------------------------------------------------------
def test_osim_contacts_are_read_as_written():
    """2D_gait.osim's four SmoothSphereHalfSpaceForce elements with the file's radii, locations, bodies
    (the calcn bodies, welded to the talus in the Pinocchio model but kept as frames) and parameters;
    constant_contact_force is OpenSim's default, since OpenSim 4.6 ignores the file's older
    <derivative_smoothing>; no contact element is listed as skipped any more."""
    osim = read_osim(GAIT)
    assert [c.name for c in osim.contacts] == ["contactHeel_r", "contactHeel_l", "contactFront_r", "contactFront_l"]
    heel, front_l = osim.contacts[0], osim.contacts[3]
    assert (heel.sphere.name, heel.sphere.body, heel.sphere.radius) == ("heel_r", "calcn_r", 0.035000000000000003)
    assert heel.sphere.location == (0.031307527581931796, 0.010435842527310599, 0.0)
    assert front_l.sphere.location == (0.17740932296428019, -0.015653763790965898, -0.0052179212636552993)
    assert (heel.half_space.name, heel.half_space.body) == ("floor", "ground")
    assert heel.half_space.orientation == (0.0, 0.0, -1.5707963267948966)
    assert heel.parameters == {"stiffness": 3067776.0, "dissipation": 2.0, "static_friction": 0.8,
                               "dynamic_friction": 0.8, "viscous_friction": 0.5, "transition_velocity": 0.2,
                               "constant_contact_force": 1e-5, "hertz_smoothing": 300.0,
                               "hunt_crossley_smoothing": 50.0}
    assert heel.applies_force and heel.where.endswith(":6")
    assert not any(kind in entry for entry in osim.skipped
                   for kind in ("ContactSphere", "ContactHalfSpace", "SmoothSphereHalfSpaceForce"))
    assert "calcn_r" in st.Model.from_osim(GAIT).frame_names


def test_osim_floor_is_y_up():
    """The floor's ContactHalfSpace is turned -90 degrees about z: its solid side (+x of its frame)
    is the ground's -y, so its outward normal is +y, OpenSim's up."""
    floor = SmoothContactSet.from_osim(GAIT).contacts[0].half_space
    np.testing.assert_allclose(floor.normal, [0.0, 1.0, 0.0], atol=1e-15)


# --- against OpenSim --------------------------------------------------------------------------------
def test_reference_states_cover_the_contact_regimes(gait):
    """The reference states are the ones the brief asks for: the lowest sphere indented 0 to 2 cm or
    just above the floor, and, among spheres in contact (more than 1 N), slip speeds on both sides
    of the 0.2 m/s transition velocity (computed here from the sphere centres' velocities that
    OpenSim stored: the slip is their horizontal part plus the spin's, within a few cm/s)."""
    depths = [state["depth"] for state in REFERENCE["states"]]
    assert min(depths) < 0 < max(depths) <= 0.02 and len(depths) == 20
    slips = []
    for state in REFERENCE["states"]:
        for element in state["elements"].values():
            if np.linalg.norm(element["record"][:3]) > 1.0:
                velocity = element["sphere_velocity"]
                slips.append(math.hypot(velocity[0], velocity[2]))
    assert min(slips) < 0.1 and max(slips) > 0.4 and len(slips) >= 20


def test_forces_and_torques_match_opensim(gait):
    """At each of 20 states, each element's force and torque on the sphere's body (about the body's
    origin) and on the floor (about the ground's origin), ground axes, as OpenSim's getRecordValues
    gives them, and the sphere centre's position, equal spacetime's to 1e-9 relative (see RELATIVE);
    spheres far above the floor give exactly zero in OpenSim (the tanh rounds to one) and below
    1e-12 N here."""
    placement = {}
    for state in REFERENCE["states"]:
        q, v = state_vectors(state)
        for name, element in state["elements"].items():
            force, point, torque, indentation, _ = gait.contact_function(name)(q, v)
            record = np.array(element["record"])
            assert close(force, record[:3]), (name, force, record[:3])
            assert close(torque, record[3:6]), (name, torque, record[3:6])
            assert close(-force, record[6:9]), (name, -force, record[6:9])
            assert close(casadi.cross(point, -force), record[9:12]), (name, record[9:12])
            frame = gait.contact(name).sphere.frame
            if frame not in placement:
                placement[frame] = gait.model.frame_placement(frame)
            position, rotation = placement[frame](q)
            centre = position + rotation @ casadi.DM(gait.contact(name).sphere.location)
            assert close(centre, element["sphere_centre"], 1e-15)


def test_generalized_forces_match_opensim(gait):
    """Each element's generalized forces and their sum equal those OpenSim's inverse dynamics finds
    for the element (residual with it off minus residual with it on), to 1e-9 of the larger of the
    reference and the weight's moment (see WEIGHT_MOMENT)."""
    for state in REFERENCE["states"]:
        q, v = state_vectors(state)
        for name, element in state["elements"].items():
            expected = by_index(element["generalized_force"])
            actual = np.asarray(gait.contact_function(name)(q, v)[4]).ravel()
            assert np.abs(actual - expected).max() <= RELATIVE * max(np.abs(expected).max(), WEIGHT_MOMENT)
        expected = by_index(state["generalized_force"])
        actual = np.asarray(gait.generalized_forces(q, v)).ravel()
        assert np.abs(actual - expected).max() <= RELATIVE * max(np.abs(expected).max(), WEIGHT_MOMENT)


def test_body_force_is_the_feet_ground_reaction(gait):
    """Per foot, the force is the sum of its spheres' forces, the moment about the world origin the
    sum of point x force, and the centre of pressure lies on the floor (y = 0) with the moment about
    it along the floor's normal (no tilting moment) for a loaded foot, from the same reference states."""
    state = max(REFERENCE["states"], key=lambda s: abs(s["generalized_force"]["pelvis_ty"]))
    q, v = state_vectors(state)
    loaded = []
    for body, names in (("calcn_r", ("contactHeel_r", "contactFront_r")),
                        ("calcn_l", ("contactHeel_l", "contactFront_l"))):
        force, moment, centre = (np.asarray(x).ravel() for x in gait.body_force(body)(q, v))
        expected = sum(np.array(state["elements"][name]["record"][:3]) for name in names)
        assert close(force, expected)
        expected_moment = sum(np.cross(np.asarray(gait.contact_function(name)(q, v)[1]).ravel(),
                                       state["elements"][name]["record"][:3]) for name in names)
        assert close(moment, expected_moment)
        assert abs(centre[1]) < 1e-12
        if force[1] > 1e-9:
            about_centre = moment - np.cross(centre, force)
            assert np.abs(about_centre[[0, 2]]).max() <= 1e-9 * max(np.abs(moment).max(), 1.0)
            loaded.append(body)
        else:  # a foot off the floor: no centre of pressure, but a finite point all the same
            assert np.all(np.isfinite(centre))
    assert loaded and gait.bodies == ["calcn_r", "calcn_l"]
    # a group of contacts as Moco's contact tracking names them: the same sums
    both = gait.group_force(["contactHeel_r", "contactFront_r", "contactHeel_l", "contactFront_l"])(q, v)[0]
    assert close(both, sum(np.array(element["record"][:3]) for element in state["elements"].values()))


# --- closed forms on a URDF ball ----------------------------------------------------------------------
BALL = """<robot name="ball"><link name="ball"><inertial><mass value="2"/><origin xyz="0 0 0"/>
<inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"""
RADIUS = 0.05
GAIT_PARAMETERS = SmoothContactParameters(stiffness=3067776.0, dissipation=2.0, static_friction=0.8,
                                          dynamic_friction=0.8, viscous_friction=0.5, transition_velocity=0.2)


def ball(parameters: SmoothContactParameters = GAIT_PARAMETERS) -> SmoothContactSet:
    """A ball (planar-xz root: q = x, z, pitch) of radius 5 cm on a z-up floor."""
    model = st.Model.from_urdf(BALL, root="planar-xz")
    contact = SmoothContact("ball", ContactSphere("ball", "ball", RADIUS), ContactHalfSpace.floor(), parameters)
    return SmoothContactSet(model, [contact])


def hertz(stiffness: float, radius: float, depth: float) -> float:
    """Hertz's sphere on a flat of the same material: F = 4/3 E* sqrt(R) d^(3/2), with the two bodies'
    effective modulus E* = E / 2^(3/2) for plane-strain moduli E combined as Simbody does (k = E^(2/3)/2
    per pair, F = 4/3 k^(3/2) sqrt(R) d^(3/2); Sherman et al. 2011)."""
    return 4.0 / 3.0 * stiffness / 2 ** 1.5 * math.sqrt(radius) * depth ** 1.5


def test_normal_force_is_hertz_at_rest():
    """At rest, indented d: with the smoothing made negligible (cf = 1e-14, bd = 1e5) the force is
    Hertz's law to 1e-7 (the cf term changes it by 3/4 cf/d^2); with the file's smoothing it is the
    smoothed law written out, (d^2 + cf)^(3/4) (1 + tanh(bd d))/2 in place of d^(3/2), to 1e-12;
    straight up, with no friction (no slip)."""
    sharp = ball(SmoothContactParameters(stiffness=1e6, constant_contact_force=1e-14, hertz_smoothing=1e5))
    smooth = ball()
    for depth in (0.001, 0.005, 0.02):
        q = np.array([0.3, RADIUS - depth, 0.7])
        force = np.asarray(sharp.contact_function("ball")(q, np.zeros(3))[0]).ravel()
        assert force[2] == pytest.approx(hertz(1e6, RADIUS, depth), rel=1e-7)
        assert force[0] == force[1] == 0.0
        cf, bd = 1e-5, 300.0
        expected = hertz(3067776.0, RADIUS, 1.0) * (depth ** 2 + cf) ** 0.75 * (1 + math.tanh(bd * depth)) / 2
        assert float(smooth.contact_function("ball")(q, np.zeros(3))[0][2]) == pytest.approx(expected, rel=1e-12)
        assert float(smooth.contact_function("ball")(q, np.zeros(3))[3]) == pytest.approx(depth, abs=1e-15)


def test_hunt_crossley_dissipation():
    """Going in at speed vn the normal force is the Hertz force times (1 + 3/2 c vn) (the cut-off
    factor is 1 to 1e-9 at these speeds); coming out faster than 2/(3c) it vanishes."""
    contacts = ball()
    q = np.array([0.0, RADIUS - 0.01, 0.0])
    at_rest = float(contacts.contact_function("ball")(q, np.zeros(3))[0][2])
    for vn in (0.05, 0.2, -0.1):
        factor = (1 + 1.5 * 2.0 * vn) * (1 + math.tanh(50 * (vn + 2 / (3 * 2.0)))) / 2
        force = float(contacts.contact_function("ball")(q, np.array([0.0, -vn, 0.0]))[0][2])
        assert force == pytest.approx(at_rest * factor, rel=1e-12)
        assert abs(factor - (1 + 3 * vn)) < 1e-9
    assert float(contacts.contact_function("ball")(q, np.array([0.0, 1.0, 0.0]))[0][2]) < 1e-12 * at_rest


@pytest.mark.parametrize("slip", [0.05, 0.2, 1.5])
def test_friction_opposes_sliding(slip):
    """Sliding along x at speed s (rolling excluded: the ball does not spin, and the contact point
    is at its bottom): the friction force is -fn (min(s'/vt, 1) (ud + 2 (us - ud)/(1 + (s'/vt)^2))
    + uv s') along x, s' = sqrt(s^2 + cf), opposite to the slip; below, at and above the
    transition velocity vt = 0.2 m/s; with us = 1.0 > ud = 0.8 the static peak shows."""
    parameters = SmoothContactParameters(stiffness=3067776.0, dissipation=2.0, static_friction=1.0,
                                         dynamic_friction=0.8, viscous_friction=0.5, transition_velocity=0.2)
    contacts = ball(parameters)
    q = np.array([0.0, RADIUS - 0.008, 0.0])
    force = np.asarray(contacts.contact_function("ball")(q, np.array([slip, 0.0, 0.0]))[0]).ravel()
    s = math.sqrt(slip ** 2 + 1e-5)
    ratio = s / 0.2
    mu = min(ratio, 1.0) * (0.8 + 2 * (1.0 - 0.8) / (1 + ratio ** 2)) + 0.5 * s
    assert force[0] == pytest.approx(-force[2] * mu * slip / s, rel=1e-12)
    assert force[0] < 0 and force[1] == 0.0


def test_friction_opposes_oblique_slip_in_3d():
    """The law alone, slipping along an arbitrary horizontal direction: the friction vector is
    antiparallel to the slip (cross product zero, dot product negative)."""
    slip = casadi.DM([0.3, -0.4, 0.0])
    normal, friction = contact_force_law(GAIT_PARAMETERS, RADIUS, 0.01, 0.0, slip)
    friction = np.asarray(friction).ravel()
    assert float(normal) > 0
    assert np.linalg.norm(np.cross(friction, np.asarray(slip).ravel())) < 1e-12 * np.linalg.norm(friction)
    assert float(np.dot(friction, np.asarray(slip).ravel())) < 0


def test_no_force_above_the_floor():
    """Above the floor the force is only the smoothing's: (d^2 + cf)^(3/4) (1 - tanh(bd h))/2 times the
    Hertz constant at height h = -d: below 0.03 N at 2 cm (a 62 kg model weighs 600 N) and below 1e-9 N
    from 5 cm up, at rest or moving (going in at 0.2 m/s multiplies it by 1.6)."""
    contacts = ball()
    for height, bound in ((0.02, 0.03), (0.05, 1e-9), (0.3, 1e-9)):
        q = np.array([0.0, RADIUS + height, 0.0])
        for v in (np.zeros(3), np.array([1.0, -0.2, 3.0])):
            force = np.asarray(contacts.contact_function("ball")(q, v)[0]).ravel()
            assert np.linalg.norm(force) < bound
        expected = hertz(3067776.0, RADIUS, 1.0) * (height ** 2 + 1e-5) ** 0.75 * (1 - math.tanh(300 * height)) / 2
        at_rest = float(contacts.contact_function("ball")(q, np.zeros(3))[0][2])
        assert at_rest == pytest.approx(expected, rel=1e-9, abs=1e-300)


def test_generalized_forces_of_the_ball_are_the_force_and_its_moment():
    """On the ball's (x, z, pitch) the generalized forces are the force's x and z components and its
    moment about the centre along y (the pitch axis), arm x F with the contact point's arm straight
    below the centre, R - d/2 long; a spinning ball slips at its bottom point (rolling without
    sliding when vx = omega r, up to the indentation's shift of the contact point)."""
    contacts = ball()
    depth = 0.01
    q = np.array([0.0, RADIUS - depth, 0.0])
    v = np.array([0.1, 0.0, 2.0])
    force, point, torque, _, generalized = (np.asarray(x).ravel() for x in contacts.contact_function("ball")(q, v))
    arm = point - np.array([0.0, 0.0, RADIUS - depth])
    np.testing.assert_allclose(arm, [0.0, 0.0, -(RADIUS - depth / 2)], atol=1e-15)
    np.testing.assert_allclose(generalized, [force[0], force[2], np.cross(arm, force)[1]], rtol=1e-12, atol=1e-12)
    # spin omega about y moves the bottom point at -omega (R - d/2) along x: with vx cancelling it, no slip
    omega = 2.0
    rolling = np.array([omega * (RADIUS - depth / 2), 0.0, omega])
    force = np.asarray(contacts.contact_function("ball")(q, rolling)[0]).ravel()
    assert abs(force[0]) < 1e-9 * force[2]


def test_half_space_on_a_moving_body_takes_the_opposite_force():
    """A sphere fixed in the world and the floor on the ball's frame: the force on the half-space's
    body is minus the sphere's force, so the ball's generalized x and z forces are -F."""
    model = st.Model.from_urdf(BALL, root="planar-xz")
    contact = SmoothContact("fixed", ContactSphere("fixed", "universe", 0.02, (0.0, 0.0, 0.015)),
                            ContactHalfSpace.floor(frame="ball"), GAIT_PARAMETERS)
    contacts = SmoothContactSet(model, [contact])
    q, v = np.array([0.0, 0.0, 0.0]), np.array([0.3, 0.0, 0.0])  # floor (the ball's z = 0) slides under it
    force, _, _, indentation, generalized = (np.asarray(x).ravel() for x in contacts.contact_function("fixed")(q, v))
    assert indentation[0] == pytest.approx(0.005, abs=1e-15)
    assert force[2] > 0 and force[0] > 0  # pushed up, and dragged along by the floor moving +x
    np.testing.assert_allclose(generalized[:2], [-force[0], -force[2]], rtol=1e-12)


# --- refusals ---------------------------------------------------------------------------------------
TEXT = GAIT.read_text()


def edited(old: str, new: str) -> str:
    assert old in TEXT
    return TEXT.replace(old, new, 1)


@pytest.mark.parametrize("old, new, message", [
    ("<socket_sphere>/contactgeometryset/heel_r</socket_sphere>", "<socket_sphere>/contactgeometryset/heal_r"
     "</socket_sphere>", r"2D_gait\.osim:6: SmoothSphereHalfSpaceForce 'contactHeel_r' \(/contactHeel_r\) socket_sphere "
     r"'/contactgeometryset/heal_r' names no ContactSphere or ContactHalfSpace of the ContactGeometrySet; contact "
     r"geometry: heel_r, heel_l, front_r, front_l, floor$"),
    ("<socket_half_space>/contactgeometryset/floor</socket_half_space>", "<socket_half_space>/contactgeometryset/"
     "heel_l</socket_half_space>", r":6: SmoothSphereHalfSpaceForce 'contactHeel_r' \(/contactHeel_r\) "
     r"socket_half_space '/contactgeometryset/heel_l' is a ContactSphere, not a ContactHalfSpace$"),
    ("<socket_half_space>/contactgeometryset/floor</socket_half_space>", "<socket_half_space>/contactgeometryset/"
     "ground</socket_half_space>", r":6: SmoothSphereHalfSpaceForce 'contactHeel_r' \(/contactHeel_r\) "
     r"socket_half_space '/contactgeometryset/ground' names no ContactSphere or ContactHalfSpace"),
    ("<socket_sphere>/contactgeometryset/heel_r</socket_sphere>", "<socket_sphere>/bodyset/calcn_r/heel_r"
     "</socket_sphere>", r":6: SmoothSphereHalfSpaceForce 'contactHeel_r' \(/contactHeel_r\) socket_sphere "
     r"'/bodyset/calcn_r/heel_r' names no ContactSphere or ContactHalfSpace of the ContactGeometrySet"),
    ("<socket_sphere>/contactgeometryset/heel_r</socket_sphere>", "",
     r":6: SmoothSphereHalfSpaceForce 'contactHeel_r' \(/contactHeel_r\) has no <socket_sphere> \(the "
     r"ContactSphere it acts on\)$"),
    ("<socket_frame>/ground</socket_frame>", "<socket_frame>/jointset/ground_pelvis/ground_offset</socket_frame>",
     r":2835: ContactHalfSpace 'floor' \(/contactgeometryset/floor\) socket_frame "
     r"'/jointset/ground_pelvis/ground_offset' is not the ground or a body"),
    ("<hertz_smoothing>300</hertz_smoothing>", "<hertz_smoothing>0</hertz_smoothing>",
     r":6: SmoothSphereHalfSpaceForce 'contactHeel_r' \(/contactHeel_r\): smooth contact parameter hertz_smoothing "
     r"must be a positive finite number, got 0.0$"),
    ("<socket_frame>/bodyset/calcn_r</socket_frame>", "<socket_frame>/bodyset/calcaneus_r</socket_frame>",
     r":2815: ContactSphere 'heel_r' \(/contactgeometryset/heel_r\) socket_frame '/bodyset/calcaneus_r' is not the "
     r"ground or a body \(/ground or /bodyset/NAME\); bodies: pelvis, femur_l, .*, torso$"),
    ("<radius>0.035000000000000003</radius>", "<radius>-0.035</radius>",
     r":6: SmoothSphereHalfSpaceForce 'contactHeel_r' \(/contactHeel_r\): ContactSphere 'heel_r': radius must be a "
     r"positive finite number \(m\), got -0.035$"),
    ("<stiffness>3067776</stiffness>", "<stiffness>-3067776</stiffness>",
     r":6: SmoothSphereHalfSpaceForce 'contactHeel_r' \(/contactHeel_r\): smooth contact parameter stiffness must be "
     r"a positive finite number, got -3067776.0$"),
    ("<transition_velocity>0.20000000000000001</transition_velocity>", "<transition_velocity>fast</transition_velocity>",
     r":20: SmoothSphereHalfSpaceForce 'contactHeel_r' \(/contactHeel_r\) <transition_velocity> must be 1 finite "
     r"number, got 'fast'$"),
])
def test_osim_contact_refusals_in_one_line(tmp_path, old, new, message):
    """Unknown sphere or half-space, a socket naming the wrong kind of geometry, a sphere on an unknown
    body and nonsense parameters: one line naming the file and line, the element and the socket."""
    path = tmp_path / "2D_gait.osim"
    path.write_text(edited(old, new))
    with pytest.raises(st.errors.ModelError, match=message) as caught:
        SmoothContactSet.from_osim(path)
    assert "\n" not in str(caught.value)


def test_unsupported_elements_lists_contact_problems(tmp_path):
    path = tmp_path / "2D_gait.osim"
    path.write_text(edited("<socket_sphere>/contactgeometryset/heel_l</socket_sphere>",
                           "<socket_sphere>/contactgeometryset/nothing</socket_sphere>"))
    problems = unsupported_elements(path)
    assert len(problems) == 1 and "'contactHeel_l'" in problems[0] and "socket_sphere" in problems[0]


def test_relative_socket_paths_are_read(tmp_path):
    """OpenSim resolves a socket relative to the force's place too: '../contactgeometryset/heel_r'
    from the model's components names the same sphere."""
    path = tmp_path / "2D_gait.osim"
    path.write_text(edited("<socket_sphere>/contactgeometryset/heel_r</socket_sphere>",
                           "<socket_sphere>../contactgeometryset/heel_r</socket_sphere>"))
    relative, absolute = read_osim(path).contacts[0], read_osim(GAIT).contacts[0]
    assert (relative.sphere.name, relative.sphere.location, relative.sphere.radius) == \
        (absolute.sphere.name, absolute.sphere.location, absolute.sphere.radius)


def test_a_force_switched_off_is_left_out(tmp_path):
    """<appliesForce>false</appliesForce> on an element: read, but not in the contact set."""
    path = tmp_path / "2D_gait.osim"
    path.write_text(edited("<socket_sphere>/contactgeometryset/heel_l</socket_sphere>",
                           "<socket_sphere>/contactgeometryset/heel_l</socket_sphere><appliesForce>false</appliesForce>"))
    assert [c.applies_force for c in read_osim(path).contacts] == [True, False, True, True]
    assert SmoothContactSet.from_osim(path).names == ["contactHeel_r", "contactFront_r", "contactFront_l"]


@pytest.mark.parametrize("build, message", [
    (lambda: SmoothContactParameters(dissipation=-1), r"smooth contact parameter dissipation must be a non-negative "
     r"finite number, got -1$"),
    (lambda: SmoothContactParameters(transition_velocity=0), r"transition_velocity must be a positive finite number"),
    (lambda: SmoothContactParameters(constant_contact_force=math.nan), r"constant_contact_force must be a positive"),
    (lambda: ContactSphere("s", "ball", 0.0), r"ContactSphere 's': radius must be a positive finite number \(m\), got 0.0"),
    (lambda: ContactSphere("s", "ball", 0.1, (0, 1)), r"ContactSphere 's' location must be 3 finite numbers"),
    (lambda: ContactSphere("s", "ball", "big"), r"ContactSphere 's': radius must be a positive finite number \(m\), "
     r"got 'big'$"),
    (lambda: SmoothContact("c", ContactSphere("s", "ball", 0.1), "floor"), r"SmoothContact 'c': half_space must be a "
     r"ContactHalfSpace, got str$"),
    (lambda: ContactHalfSpace("h", rotation=((1, 0, 0), (0, 1, 0), (0, 0, -1))), r"ContactHalfSpace 'h' rotation is "
     r"not a rotation matrix"),
    (lambda: ContactHalfSpace.floor(up=(0, 0, 0)), r"ContactHalfSpace 'floor': up must not be zero"),
    (lambda: SmoothContactSet(st.Model.from_urdf(BALL, root="planar-xz"), [SmoothContact(
        "c", ContactSphere("s", "foot", 0.1), ContactHalfSpace.floor())]), r"smooth contact 'c': its sphere is on frame "
     r"'foot', which the model does not have; frames: universe, root_joint, ball$"),
    (lambda: ball().contact("other"), r"no smooth contact 'other'; contacts: ball$"),
    (lambda: ball().body_force("universe"), r"no smooth contact has its sphere on 'universe'; bodies with spheres: ball$"),
    (lambda: ball().group_force(["ball", "ball"]), r"a contact group needs one or more distinct contacts, got "
     r"\['ball', 'ball'\]$"),
    (lambda: ball().group_force(["ball", "toe"]), r"no smooth contact 'toe'; contacts: ball$"),
])
def test_python_refusals_in_one_line(build, message):
    with pytest.raises(st.errors.ModelError, match=message) as caught:
        build()
    assert "\n" not in str(caught.value)


def test_derivatives_exist_everywhere_and_match_finite_differences():
    """The point of the smoothing: the force is differentiable in (q, v) everywhere, at rest (no 0/0
    in the slip direction), in contact and above the floor (where the derivative is small but not
    zero, so a gradient-based solver sees the floor coming). CasADi's exact Jacobian equals central
    differences (step 1e-7; their error is O(step^2) times the third derivative, and rounding
    1e-16/step relative: 1e-5 relative covers both) at states in each regime."""
    contacts = ball()
    function = contacts.contact_function("ball")
    q, v = casadi.SX.sym("q", 3), casadi.SX.sym("v", 3)
    force = function(q, v)[0]
    jacobian = casadi.Function("j", [q, v], [casadi.jacobian(force, casadi.vertcat(q, v)), force])
    for height, velocity in ((-0.01, (0.0, 0.0, 0.0)), (-0.005, (0.3, -0.1, 2.0)), (0.02, (0.0, 0.0, 0.0)),
                             (-0.002, (0.19, 0.05, 0.0))):
        x = np.array([0.1, RADIUS + height, 0.2, *velocity])
        exact = np.asarray(jacobian(x[:3], x[3:])[0])
        assert np.all(np.isfinite(exact))
        assert np.abs(exact[2, 1]) > 0  # d(normal force)/d(height): never flat
        step = 1e-7
        numeric = np.column_stack([
            (np.asarray(function(*np.split(x + step * e, 2))[0]) - np.asarray(function(*np.split(x - step * e, 2))[0]))
            .ravel() / (2 * step) for e in np.eye(6)])
        assert np.abs(exact - numeric).max() <= 1e-5 * np.abs(exact).max()


def read_sto(path: pathlib.Path) -> dict[str, np.ndarray]:
    """An OpenSim table (header ending at 'endheader', then tab-separated labels and rows) by column."""
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip() == "endheader") + 1
    labels = lines[start].split("\t")
    rows = np.array([[float(word) for word in line.split("\t")] for line in lines[start + 1:] if line.strip()])
    return {label: rows[:, j] for j, label in enumerate(labels)}


def test_ground_reaction_forces_at_the_reference_walk(gait):
    """Moco's example2DWalking data: at its reference coordinates (half a gait cycle from the
    predictive simulation of Falisse et al. 2019, which used this contact model), the feet's contact
    forces reproduce its reference ground reaction forces. The speeds come from a cubic spline
    through the 50 samples, not from the simulation itself, so the forces differ where they change
    fastest (heel strike): measured RMS differences are 2.8 N (right) and 1.3 N (left) vertically,
    tested below 1% of the body weight (6 N), with a correlation above 0.999; the horizontal force
    is friction, which below the 0.2 m/s transition velocity is proportional to the slip speed and
    so more sensitive to the estimated speeds (measured 37 N and 2 N RMS, tested below 10% of the
    weight)."""
    from scipy.interpolate import CubicSpline

    data = DATA / "example2DWalking"
    coordinates, reference = read_sto(data / "referenceCoordinates.sto"), read_sto(data / "referenceGRF.sto")
    model = gait.model
    time = coordinates["time"]
    q, v = np.zeros((len(time), model.nq)), np.zeros((len(time), model.nv))
    for label, values in coordinates.items():
        if label != "time":
            index = model.configuration_index(label.split("/")[-2])
            spline = CubicSpline(time, values)
            q[:, index], v[:, index] = spline(time), spline(time, 1)
    weight = 62.0 * 9.80665
    for side in ("r", "l"):
        force = np.array([np.asarray(gait.body_force(f"calcn_{side}")(a, b)[0]).ravel() for a, b in zip(q, v)])
        vertical, horizontal = reference[f"ground_force_{side}_vy"], reference[f"ground_force_{side}_vx"]
        assert np.sqrt(np.mean((force[:, 1] - vertical) ** 2)) < 0.01 * weight
        assert np.corrcoef(force[:, 1], vertical)[0, 1] > 0.999
        assert np.sqrt(np.mean((force[:, 0] - horizontal) ** 2)) < 0.1 * weight
