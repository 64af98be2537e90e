"""OpenSim models read into Pinocchio (Model.from_osim): dynamics against closed forms written here and
against OpenSim 4.6 itself (numbers stored by tests/data/osim/make_reference.py), ranges and defaults
as written in the files, and every refusal in one line naming the file, the line and the element."""

import json
import logging
import math
import pathlib

import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from spacetime.model.osim import read_osim, unsupported_elements

DATA = pathlib.Path(__file__).resolve().parent / "data" / "osim"
GAIT = pathlib.Path(__file__).resolve().parent.parent / "models" / "opensim" / "2D_gait.osim"
G = 9.81  # the hand-written files' gravity
# Double precision on a few dozen operations: results agree to a few units of 1e-16 relative; 1e-12
# leaves room for the order of summation and still catches any wrong term (those are O(1e-2) or more).
TIGHT = 1e-12


def mass_matrix(model: pin.Model, q: np.ndarray) -> np.ndarray:
    data = model.createData()
    M = pin.crba(model, data, q)
    return np.triu(M) + np.triu(M, 1).T  # Pinocchio fills the upper triangle


def rotation(axis: str, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def body_fixed_xyz(angles) -> np.ndarray:
    return rotation("x", angles[0]) @ rotation("y", angles[1]) @ rotation("z", angles[2])


# --- closed forms -----------------------------------------------------------------------------------
def test_pendulum_mass_matrix_and_gravity_torque():
    """A 2 kg link, centre of mass l = 0.8 m below the pin, I_zz = 0.05 kg m^2 about it: M = I_zz + m l^2
    (parallel axes) and the torque that holds it against gravity is m g l sin(q), through the symbolic
    functions the rest of spacetime uses."""
    model = st.Model.from_osim(DATA / "pendulum.osim")
    m, l, izz = 2.0, 0.8, 0.05
    assert model.joint_names == ["angle"]
    for q in (-2.0, -0.3, 0.0, 0.7, 2.9):
        assert float(model.mass_matrix(np.array([q]))) == pytest.approx(izz + m * l ** 2, rel=TIGHT)
        assert float(model.generalized_gravity(np.array([q]))) == pytest.approx(m * G * l * math.sin(q), abs=TIGHT)


def test_double_pendulum_mass_matrix_closed_form():
    """Links m1 = 1.5 kg (centre c1 = 0.3 m, I1 = 0.04), pin spacing l1 = 0.6 m, m2 = 1 kg (c2 = 0.25 m,
    I2 = 0.03), relative angles: M11 = I1 + m1 c1^2 + I2 + m2 (l1^2 + c2^2 + 2 l1 c2 cos q2),
    M12 = I2 + m2 (c2^2 + l1 c2 cos q2), M22 = I2 + m2 c2^2."""
    model = read_osim(DATA / "double_pendulum.osim").pinocchio
    m1, c1, i1, l1, m2, c2, i2 = 1.5, 0.3, 0.04, 0.6, 1.0, 0.25, 0.03
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(-2.5, 2.5, 2)
        cos2 = math.cos(q[1])
        expected = np.array([
            [i1 + m1 * c1 ** 2 + i2 + m2 * (l1 ** 2 + c2 ** 2 + 2 * l1 * c2 * cos2), i2 + m2 * (c2 ** 2 + l1 * c2 * cos2)],
            [i2 + m2 * (c2 ** 2 + l1 * c2 * cos2), i2 + m2 * c2 ** 2]])
        np.testing.assert_allclose(mass_matrix(model, q), expected, rtol=TIGHT, atol=TIGHT)


def test_weld_joint_merges_the_child_into_its_parent():
    """weld_chain.osim welds `lower` to `upper`: one Pinocchio joint carrying the merged rigid body, whose
    mass is the sum, centre of mass the mass-weighted mean and inertia the sum of both inertias moved to
    the common centre by the parallel-axis theorem, with the lower body placed at the weld's parent
    offset times the inverse of its child offset (orientations body-fixed X-Y-Z)."""
    model = read_osim(DATA / "weld_chain.osim").pinocchio
    assert model.njoints == 2 and {"upper", "lower"} <= {frame.name for frame in model.frames}
    m_u, c_u = 2.0, np.array([0.01, -0.2, 0.0])
    I_u = np.array([[0.03, 0.001, 0], [0.001, 0.02, 0.002], [0, 0.002, 0.04]])
    m_l, c_l = 1.2, np.array([0.05, -0.1, 0.02])
    I_l = np.array([[0.011, 0.002, -0.001], [0.002, 0.009, 0.003], [-0.001, 0.003, 0.014]])
    # lower's frame in upper's: X_parent_offset * X_child_offset^-1
    R_p, p_p = body_fixed_xyz((0.3, -0.2, 0.5)), np.array([0.1, -0.5, 0.05])
    R_c, p_c = body_fixed_xyz((0, 0, 0.4)), np.array([0.02, 0.03, 0.0])
    R = R_p @ R_c.T
    p = p_p - R @ p_c
    c_l_in_u, I_l_in_u = p + R @ c_l, R @ I_l @ R.T
    mass = m_u + m_l
    com = (m_u * c_u + m_l * c_l_in_u) / mass

    def shifted(inertia, m, d):  # parallel axes: about a point at -d from the body's centre
        return inertia + m * (d @ d * np.eye(3) - np.outer(d, d))

    inertia = shifted(I_u, m_u, c_u - com) + shifted(I_l_in_u, m_l, c_l_in_u - com)
    merged = model.inertias[1]
    assert merged.mass == pytest.approx(mass, rel=TIGHT)
    np.testing.assert_allclose(merged.lever, com, atol=TIGHT)
    np.testing.assert_allclose(merged.inertia, inertia, atol=TIGHT)


def test_planar_joint_body_falls_freely():
    """A body on a PlanarJoint, centre of mass at its origin, no torques: at any state its origin
    accelerates at g (translations are in the ground's axes) and it does not spin up (ABA)."""
    reading = read_osim(DATA / "planar.osim")
    model, data = reading.pinocchio, reading.pinocchio.createData()
    index = {c.name: c.index for c in reading.coordinates}
    rng = np.random.default_rng(2)
    for _ in range(5):
        q, v = rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)
        a = pin.aba(model, data, q, v, np.zeros(3))
        assert [a[index["tx"]], a[index["ty"]], a[index["rz"]]] == pytest.approx([0, -G, 0], abs=TIGHT)


def test_free_joint_body_falls_freely():
    """A body on a FreeJoint (rotations, then translations in the ground's axes), centre of mass at its
    origin: its translations accelerate at g whatever its attitude and speeds, and with no angular
    velocity its Euler angles do not accelerate."""
    reading = read_osim(DATA / "free.osim")
    model, data = reading.pinocchio, reading.pinocchio.createData()
    index = {c.name: c.index for c in reading.coordinates}
    rng = np.random.default_rng(3)
    for spinning in (True, False):
        q, v = rng.uniform(-1, 1, 6), rng.uniform(-2, 2, 6)
        if not spinning:
            v[[index["rx"], index["ry"], index["rz"]]] = 0
        a = pin.aba(model, data, q, v, np.zeros(6))
        assert [a[index[n]] for n in ("x", "y", "z")] == pytest.approx([0, -G, 0], abs=TIGHT)
        if not spinning:
            assert [a[index[n]] for n in ("rx", "ry", "rz")] == pytest.approx([0, 0, 0], abs=TIGHT)


def test_slider_joint_moves_along_its_turned_axis():
    """slider_ball.osim's rail is the x axis of a frame turned 0.5 rad about z: holding the carriage and
    the pendulum it carries (3 kg in all) takes (m1 + m2) g sin(0.5) along the rail, whatever the
    pendulum's angles."""
    reading = read_osim(DATA / "slider_ball.osim")
    model, data = reading.pinocchio, reading.pinocchio.createData()
    rng = np.random.default_rng(4)
    for _ in range(3):
        q = rng.uniform(-1, 1, 4)
        gravity = pin.computeGeneralizedGravity(model, data, q)
        assert gravity[reading.coordinate("slide").index] == pytest.approx(3.0 * G * math.sin(0.5), rel=TIGHT)


def test_custom_joint_with_a_linear_rotation_equals_the_pin_joint():
    """custom_pendulum.osim is pendulum.osim with its PinJoint written as a CustomJoint (rotation about z
    the identity of the coordinate, every other axis constant zero): same mass matrix and gravity."""
    pin_model = read_osim(DATA / "pendulum.osim").pinocchio
    custom = read_osim(DATA / "custom_pendulum.osim").pinocchio
    for q in np.linspace(-3, 3, 7):
        q = np.array([q])
        np.testing.assert_allclose(mass_matrix(custom, q), mass_matrix(pin_model, q), rtol=TIGHT)
        np.testing.assert_allclose(pin.computeGeneralizedGravity(custom, custom.createData(), q),
                                   pin.computeGeneralizedGravity(pin_model, pin_model.createData(), q), atol=TIGHT)


# --- against OpenSim itself -------------------------------------------------------------------------
REFERENCES = sorted(DATA.glob("*.reference.json"))


@pytest.mark.parametrize("reference", REFERENCES, ids=[path.name.split(".")[0] for path in REFERENCES])
def test_agrees_with_opensim(reference):
    """At OpenSim's own random states: every body's origin and orientation in the ground, the mass matrix
    and the inverse dynamics (gravity only, forces off) equal OpenSim 4.6's. On BallJoint and FreeJoint
    models Simbody's speeds u are angular velocities, not the coordinates' rates (qdot = N u, N stored
    too): there the mass matrix compares as N^-T M N^-1, and the inverse dynamics, which would need
    dN/dt, is left to the other models. Both are double precision: TIGHT."""
    data = json.loads(reference.read_text())
    path = DATA / data["model"] if (DATA / data["model"]).exists() else GAIT
    reading = read_osim(path)
    model, pdata = reading.pinocchio, reading.pinocchio.createData()
    names = data["coordinates"]
    assert sorted(names) == sorted(c.name for c in reading.coordinates)
    np.testing.assert_allclose(model.gravity.linear, data["gravity"], rtol=TIGHT)
    index = [reading.coordinate(name).index for name in names]
    for state in data["states"]:
        q, v, a = np.zeros(model.nq), np.zeros(model.nv), np.zeros(model.nv)
        for name in names:
            i = reading.coordinate(name).index
            q[i], v[i], a[i] = state["q"][name], state["u"][name], state["udot"][name]
        pin.framesForwardKinematics(model, pdata, q)
        for body, placement in state["bodies"].items():
            frame = pdata.oMf[model.getFrameId(body, pin.FrameType.BODY)]
            np.testing.assert_allclose(frame.translation, placement["position"], atol=TIGHT)
            np.testing.assert_allclose(frame.rotation, placement["rotation"], atol=TIGHT)
        N = np.array(state["qdot_per_u"])
        inverse = np.linalg.inv(N)
        expected = inverse.T @ np.array(state["mass_matrix"]) @ inverse
        np.testing.assert_allclose(mass_matrix(model, q)[np.ix_(index, index)], expected,
                                   atol=TIGHT * np.abs(expected).max())
        if np.array_equal(N, np.eye(len(names))):
            tau = pin.rnea(model, pdata, q, v, a)[index]
            expected = np.array(state["inverse_dynamics"])
            np.testing.assert_allclose(tau, expected, atol=TIGHT * max(1.0, np.abs(expected).max()))


# --- what is read as given --------------------------------------------------------------------------
def test_ranges_defaults_and_flags_read_as_given():
    """Ranges (rad, m) become the position limits, defaults the "default" reference configuration, at
    each coordinate's own index; no range: no limit; no default: 0."""
    pendulum = read_osim(DATA / "pendulum.osim")
    angle = pendulum.coordinate("angle")
    assert (angle.range, angle.default, angle.clamped, angle.locked, angle.motion) == ((-3.0, 3.0), 0.2, True, False,
                                                                                       "rotational")
    assert list(pendulum.pinocchio.lowerPositionLimit) == [-3.0] and list(pendulum.pinocchio.upperPositionLimit) == [3.0]
    planar = read_osim(DATA / "planar.osim")
    q = np.array(planar.pinocchio.referenceConfigurations["default"])
    expected = {"rz": (0.1, (-3, 3), "rotational"), "tx": (0.5, (-10, 10), "translational"),
                "ty": (1.0, (-2, 2), "translational")}
    for name, (default, (lower, upper), motion) in expected.items():
        c = planar.coordinate(name)
        assert (q[c.index], c.motion) == (default, motion)
        assert (planar.pinocchio.lowerPositionLimit[c.index], planar.pinocchio.upperPositionLimit[c.index]) == (lower, upper)
    free = read_osim(DATA / "free.osim")
    assert np.all(np.isinf(free.pinocchio.lowerPositionLimit)) and np.all(np.isinf(free.pinocchio.upperPositionLimit))
    assert not np.any(free.pinocchio.referenceConfigurations["default"])


def test_example_walking_model_reads_whole(caplog):
    """2D_gait.osim: ten coordinates with the file's ranges, 62 kg in all (the sum of its bodies' masses),
    OpenSim's gravity, its 18 muscles read (tests/test_muscles.py checks them) and its smooth contacts
    (tests/test_smooth_contact.py), its actuator skipped in one logged line, nothing unsupported."""
    with caplog.at_level(logging.INFO, logger="spacetime.model.osim"):
        model = st.Model.from_osim(GAIT)
    assert model.nq == model.nv == 10
    assert sorted(model.joint_names) == sorted([
        "pelvis_tilt", "pelvis_tx", "pelvis_ty", "hip_flexion_l", "hip_flexion_r", "knee_angle_l",
        "knee_angle_r", "ankle_angle_l", "ankle_angle_r", "lumbar"])
    i = model.configuration_index("knee_angle_r")
    assert (model.lower_position_limit[i], model.upper_position_limit[i]) == (-2.094395102393195, 0.174532925199433)
    assert pin.computeTotalMass(model.pinocchio) == pytest.approx(62.0, rel=1e-12)
    assert list(model.gravity) == [0.0, -9.80665, 0.0]
    skipped = [r.getMessage() for r in caplog.records if "not read" in r.getMessage()]
    assert len(skipped) == 1 and "DeGrooteFregly2016Muscle" not in skipped[0] and "1 CoordinateActuator" in skipped[0]
    assert len(model.muscles) == 18
    assert unsupported_elements(GAIT) == []


def test_gravity_defaults_to_opensims(tmp_path):
    path = tmp_path / "no_gravity.osim"
    path.write_text((DATA / "pendulum.osim").read_text().replace("<gravity>0 -9.81 0</gravity>", ""))
    assert list(read_osim(path).pinocchio.gravity.linear) == [0.0, -9.80665, 0.0]


# --- refusals, each in one line ---------------------------------------------------------------------
PENDULUM = (DATA / "pendulum.osim").read_text()
CUSTOM = (DATA / "custom_pendulum.osim").read_text()
DOUBLE = (DATA / "double_pendulum.osim").read_text()
SPLINE = """<SimmSpline name="function">
								<x> -2 0 2</x>
								<y> 0 0.01 0</y>
							</SimmSpline>"""
LINEAR_TRANSLATION = """<TransformAxis name="translation1">
							<coordinates></coordinates>
							<axis>1 0 0</axis>
							<Constant name="function">
								<value>0</value>
							</Constant>"""


def edited(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize("text, message", [
    ("<OpenSimDocument Version=\"40000\">\n<Model name=\"m\">\n</Modle>", r"malformed XML at line 3, column 3: mismatched tag"),
    ("<robot/>", r":1: not an OpenSim model: the root element is <robot>"),
    ('<!DOCTYPE m [<!ENTITY a "b">]>\n<OpenSimDocument Version="40000"/>', r":1: a <!DOCTYPE> declaration is not accepted"),
    ("", r"malformed XML at line 1, column 1: no element found"),
    (PENDULUM.replace('Version="40000"', 'Version="30000"'), r":3: OpenSimDocument Version '30000' is not the OpenSim 4 format"),
    (edited(PENDULUM, "PinJoint name=\"pin\"", "UniversalJoint name=\"pin\"").replace("</PinJoint>", "</UniversalJoint>"),
     r":17: UniversalJoint 'pin' \(/jointset/pin\) is not supported \(joint types: PinJoint, "),
    (edited(PENDULUM, "<socket_parent_frame>ground_offset", "<socket_parent_frame>nowhere"),
     r":18: PinJoint 'pin' \(/jointset/pin\) socket_parent_frame 'nowhere' is not a frame of the joint, the ground or a body"),
    (edited(PENDULUM, "<socket_parent>/bodyset/link", "<socket_parent>/bodyset/arm"),
     r":\d+: PhysicalOffsetFrame 'link_offset' of PinJoint 'pin' \(/jointset/pin\) socket_parent '/bodyset/arm' is not a "
     r"frame of the joint, the ground or a body; frames: ground_offset, link_offset; bodies: link"),
    (edited(CUSTOM, LINEAR_TRANSLATION, "<TransformAxis name=\"translation1\"><coordinates>angle</coordinates>\n<axis>1 0 0</axis>\n" + SPLINE),
     r":\d+: CustomJoint 'pin' \(/jointset/pin\) coordinate function SimmSpline of angle on translation axis 1 is not "
     r"supported \(only linear and constant functions\)"),
    (edited(CUSTOM, LINEAR_TRANSLATION, "<TransformAxis name=\"translation1\"><coordinates>angle</coordinates>\n<axis>1 0 0</axis>"),
     r"CustomJoint 'pin' \(/jointset/pin\) coordinate angle drives 2 axes; a coordinate may drive only one"),
    (edited(CUSTOM, "<coefficients> 1 0</coefficients>", "<coefficients> 0.5 0</coefficients>"),
     r"rotation axis 1: LinearFunction of angle with slope 0.5 is not supported on a rotation axis"),
    (edited(PENDULUM, "</JointSet>", "</JointSet>\n<ConstraintSet><objects><CoordinateCouplerConstraint name=\"c\"/>"
                                     "</objects></ConstraintSet>"),
     r":\d+: CoordinateCouplerConstraint 'c' \(/constraintset/c\) is not supported \(no constraints yet\)"),
    (edited(PENDULUM, "<mass>2</mass>", "<mass>2</mass><WrapObjectSet><objects><WrapCylinder name=\"w\"/></objects>"
                                        "</WrapObjectSet>"),
     r":\d+: WrapCylinder 'w' on Body 'link' \(/bodyset/link\) is not supported \(no wrapping surfaces yet\)"),
    (edited(PENDULUM, "<mass>2</mass>", "<mass>two</mass>"),
     r":\d+: Body 'link' \(/bodyset/link\) <mass> must be 1 finite number, got 'two'"),
    (edited(PENDULUM, "<inertia>0.02 0.01 0.05", "<inertia>0.02 -0.01 0.05"),
     r"Body 'link' \(/bodyset/link\) inertia is not physical"),
    (edited(DOUBLE, '<Coordinate name="q2">', '<Coordinate name="q1">'),
     r":\d+: PinJoint 'elbow' \(/jointset/elbow\): coordinate 'q1' needs a name of its own"),
    (edited(DOUBLE, '<Body name="link2">', '<Body name="link1">'),
     r":\d+: Body 'link1' \(/bodyset/link1\): a body needs a name of its own"),
    (edited(PENDULUM, "<range>-3 3</range>", "<range>3 -3</range>"),
     r"Coordinate 'angle' of PinJoint 'pin' range 3.0 -3.0 has its lower end above its upper end"),
])
def test_bad_input_is_refused_in_one_line(tmp_path, text, message):
    path = tmp_path / "bad.osim"
    path.write_text(text)
    with pytest.raises(st.ModelError, match=message) as caught:
        st.Model.from_osim(path)
    assert str(caught.value).startswith(str(path)) and "\n" not in str(caught.value)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(st.ModelError, match=r"nowhere.osim: no such OpenSim model file$"):
        st.Model.from_osim(tmp_path / "nowhere.osim")


def test_every_unsupported_element_listed_at_once(tmp_path):
    """unsupported_elements reads on past the first refusal: a spline axis, a constraint and a wrapping
    surface are three lines."""
    text = edited(CUSTOM, LINEAR_TRANSLATION, "<TransformAxis name=\"translation1\"><coordinates>angle</coordinates>\n<axis>1 0 0</axis>\n" + SPLINE)
    text = edited(text, "</JointSet>", "</JointSet>\n<ConstraintSet><objects><WeldConstraint name=\"c\"/></objects>"
                                       "</ConstraintSet>")
    text = edited(text, "<mass>2</mass>", "<mass>2</mass><WrapObjectSet><objects><WrapSphere name=\"w\"/></objects>"
                                          "</WrapObjectSet>")
    path = tmp_path / "several.osim"
    path.write_text(text)
    problems = unsupported_elements(path)
    assert len(problems) == 3
    assert ["SimmSpline" in problems[2], "WeldConstraint" in problems[0], "WrapSphere" in problems[1]] == [True] * 3


def test_locked_coordinates_are_said_to_be_free(tmp_path, caplog):
    path = tmp_path / "locked.osim"
    path.write_text(edited(PENDULUM, "<locked>false</locked>", "<locked>true</locked>"))
    with caplog.at_level(logging.WARNING, logger="spacetime.model.osim"):
        reading = read_osim(path)
    assert reading.coordinate("angle").locked
    assert any("coordinates angle are locked in the file but free in this model" in r.getMessage() for r in caplog.records)


def test_a_solve_on_an_osim_model_tosses_the_planar_block():
    """The whole pipeline on a model read from .osim: the PlanarJoint block thrown at (1, 3) m/s and
    spinning at 2 rad/s, least squared torques over 0.6 s. The optimum is no torque at all: a parabola
    and a constant spin, which the trapezoidal rule integrates exactly (constant acceleration), so the
    nodes equal the closed form to the solver's tolerance (1e-8 on the constraints, hence 1e-7)."""
    model = st.Model.from_osim(DATA / "planar.osim")
    index = {name: model.configuration_index(name) for name in ("tx", "ty", "rz")}
    q0, v0 = np.zeros(3), np.zeros(3)
    v0[index["tx"]], v0[index["ty"]], v0[index["rz"]] = 1.0, 3.0, 2.0
    duration, n = 0.6, 7
    problem = st.Problem(model=model, transcription=st.transcriptions.Trapezoidal(nodes=n),
                         objectives=[st.objectives.TorqueSquared()],
                         constraints=[st.constraints.FixedState("initial", q=q0.tolist(), v=v0.tolist()),
                                      st.constraints.Duration(duration, duration)], name="toss")
    guess = st.Guess(q=np.zeros((3, n)), dt=duration / (n - 1))
    solution = st.solve(problem, guess, progress=False, compiled=False, check_discretisation=False)
    assert solution.success
    t = solution.t
    np.testing.assert_allclose(solution.q[:, index["tx"]], t, atol=1e-7)
    np.testing.assert_allclose(solution.q[:, index["ty"]], 3.0 * t - G * t ** 2 / 2, atol=1e-7)
    np.testing.assert_allclose(solution.q[:, index["rz"]], 2.0 * t, atol=1e-7)
