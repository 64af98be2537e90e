"""Contacts, impacts and the free-flyer trapezoidal transcription, checked against Pinocchio's
numeric algorithms, conservation laws and closed-form motions written here."""

import math
import pathlib

import numpy as np
import pinocchio as pin
import pytest

import spacetime as st

MODELS = pathlib.Path(__file__).resolve().parent.parent / "models"
SOLO_FEET = ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]


@pytest.fixture(scope="module")
def solo() -> st.Model:
    return st.Model.from_robot("solo12")


@pytest.fixture(scope="module")
def five_link() -> st.Model:
    return st.Model.from_urdf(MODELS / "five_link_biped.urdf", root="planar-xz")


def _momenta(model: st.Model, q, v, about=np.zeros(3)):
    """Linear momentum m v_com and angular momentum about the world point `about` (numeric Pinocchio)."""
    data = model.pinocchio.createData()
    mass = pin.computeTotalMass(model.pinocchio)
    pin.centerOfMass(model.pinocchio, data, q, v)
    centroidal = pin.computeCentroidalMomentum(model.pinocchio, data, q, v)
    linear = mass * data.vcom[0]
    return linear, centroidal.angular + np.cross(data.com[0] - about, linear)


def _frame_position(model, q, frame):
    data = model.pinocchio.createData()
    pin.framesForwardKinematics(model.pinocchio, data, q)
    return data.oMf[model.frame_id(frame)].translation.copy()


@pytest.mark.parametrize("frames", [["FL_FOOT"], ["FL_FOOT", "HR_FOOT"]])
def test_impact_conserves_momentum_and_stops_the_contact(solo, frames):
    """At a random state of the quadruped, the impact's velocity change is the impulse's: the linear
    momentum changes by the sum of the impulses and the angular momentum about the world origin by
    the sum of their moments (Pinocchio's centroidal momentum, not the mass matrix the impact used);
    the landing feet stop and the kinetic energy does not increase. Tolerance: the KKT solve is
    exact up to round-off on momenta of order 1 (1e-9)."""
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, v = solo.random_state(rng)
        v_plus = np.array(st.problem.impact(solo, frames)(q, v)).ravel()
        impulse = np.array(st.problem.contact_impulse(solo, frames)(q, v)).reshape(len(frames), 3)
        linear_before, angular_before = _momenta(solo, q, v)
        linear_after, angular_after = _momenta(solo, q, v_plus)
        points = [_frame_position(solo, q, frame) for frame in frames]
        np.testing.assert_allclose(linear_after - linear_before, impulse.sum(axis=0), atol=1e-9)
        moment = sum(np.cross(p, P) for p, P in zip(points, impulse))
        np.testing.assert_allclose(angular_after - angular_before, moment, atol=1e-9)
        data = solo.pinocchio.createData()
        for frame in frames:
            J = pin.computeFrameJacobian(solo.pinocchio, data, q, solo.frame_id(frame), pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(J[:3] @ v_plus, 0, atol=1e-9)
        energy = [0.5 * w @ pin.crba(solo.pinocchio, data, q) @ w for w in (v, v_plus)]
        assert energy[1] <= energy[0] + 1e-12


def test_planar_impact_acts_in_the_sagittal_plane(five_link):
    """On a planar-xz model the contact has two force axes (x, z); the swing foot's impact stops
    it, conserves the angular momentum about the landing point (about y: the impulse passes
    through it) and dissipates energy."""
    assert st.problem.contact_axes(five_link, "swing_foot") == (0, 2)
    rng = np.random.default_rng(4)
    q, v = five_link.random_state(rng)
    v_plus = np.array(st.problem.impact(five_link, "swing_foot")(q, v)).ravel()
    point = _frame_position(five_link, q, "swing_foot")
    _, before = _momenta(five_link, q, v, about=point)
    _, after = _momenta(five_link, q, v_plus, about=point)
    assert after[1] == pytest.approx(before[1], abs=1e-9)
    data = five_link.pinocchio.createData()
    J = pin.computeFrameJacobian(five_link.pinocchio, data, q, five_link.frame_id("swing_foot"), pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(J[[0, 2]] @ v_plus, 0, atol=1e-9)
    M = pin.crba(five_link.pinocchio, data, q)
    assert v_plus @ M @ v_plus <= v @ M @ v


BOX = """<robot name="box"><link name="box"><inertial><origin xyz="0 0 0"/><mass value="2"/>
<inertia ixx="0.1" iyy="0.2" izz="0.3" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"""


def test_free_flyer_trapezoidal_is_exact_for_a_spinning_toss():
    """A free rigid body (no joint, no motor: all six base rows unactuated) tossed straight up
    while spinning about its vertical principal axis: z = z0 + w t - g t^2 / 2 and yaw = omega t.
    That screw motion has a body-frame velocity linear in time, which the trapezoidal rule on the
    Lie group (Pinocchio's difference) integrates exactly, so the nodes match the closed form to
    the solver's tolerance; a q link that treated the quaternion as a vector would not, and the
    quaternions stay unit."""
    model = st.Model.from_urdf(BOX, root="free-flyer")
    g, w, omega, duration, n = 9.81, 3.0, 2.0, 0.6, 7
    q0 = model.neutral()
    v0 = np.array([0, 0, w, 0, 0, omega])
    problem = st.Problem(model=model, transcription=st.transcriptions.Trapezoidal(nodes=n), objectives=[st.objectives.TorqueSquared()],
                         constraints=[st.constraints.FixedState("initial", q=q0.tolist(), v=v0.tolist()),
                                      st.constraints.Duration(duration, duration)], name="toss")
    guess = st.Guess(q=np.repeat(q0[:, None], n, axis=1), dt=duration / (n - 1))
    solution = st.solve(problem, guess, progress=False, compiled=False, check_discretisation=False)
    assert solution.success
    t = solution.t
    np.testing.assert_allclose(solution.q[:, 2], w * t - g * t**2 / 2, atol=1e-9)
    yaw = [pin.rpy.matrixToRpy(pin.Quaternion(*q[[6, 3, 4, 5]]).toRotationMatrix())[2] for q in solution.q]
    np.testing.assert_allclose(yaw, omega * t, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(solution.q[:, 3:7], axis=1), 1, atol=1e-12)


def _solo_standing(solo):
    """Knees bent, feet on the ground (z = 0) under the hips."""
    q = solo.neutral()
    for leg, sign in (("FL", 1), ("FR", 1), ("HL", -1), ("HR", -1)):
        q[solo.configuration_index(f"{leg}_HFE")] = 0.8 * sign
        q[solo.configuration_index(f"{leg}_KFE")] = -1.6 * sign
    q[2] -= min(_frame_position(solo, q, foot)[2] for foot in SOLO_FEET)
    return q


def solo_squat(solo, depth=0.08, duration=1.0, nodes=11):
    """The quadruped Solo-12 on its four feet lowers its center of mass by `depth` (m) at mid-time
    and comes back over its start, at rest at both ends, least integral of squared torques."""
    q0 = _solo_standing(solo)
    com = pin.centerOfMass(solo.pinocchio, solo.pinocchio.createData(), q0)
    problem = st.Problem(
        model=solo, transcription=st.transcriptions.Trapezoidal(nodes=nodes), name="solo squat",
        contacts=[st.Contact(foot, mu=0.8) for foot in SOLO_FEET],
        constraints=[st.constraints.FixedState("initial", q=q0.tolist()), st.constraints.Rest("initial"), st.constraints.Rest("final"),
                     st.constraints.Duration(duration, duration), st.constraints.CenterOfMassPosition(at=0.5, z=com[2] - depth),
                     st.constraints.CenterOfMassPosition(at=1.0, x=com[0], y=com[1], z=com[2]),
                     st.constraints.FrameOrientation("base_link"), st.constraints.UrdfJointLimits()],
        objectives=[st.objectives.TorqueSquared(integral=True)])
    guess = st.Guess(q=np.repeat(q0[:, None], nodes, axis=1), dt=duration / (nodes - 1))
    return problem, guess, q0, com


def test_solo_squat_file_matches_the_python_problem(solo):
    """problems/solo-squat.toml writes out numbers: its posture puts the four feet on the ground
    (z = 0 to 1e-9 m, the file's 9 digits) and its center-of-mass heights are the start's and 8 cm
    below it (Pinocchio's centerOfMass, to the file's 6 digits)."""
    loaded = st.load_problem("solo-squat")
    q0 = np.array(loaded.problem.constraints[0].q)
    for foot in SOLO_FEET:
        assert _frame_position(solo, q0, foot)[2] == pytest.approx(0.0, abs=1e-9)
    com = pin.centerOfMass(solo.pinocchio, solo.pinocchio.createData(), q0)
    heights = [m.z for m in loaded.problem.constraints if isinstance(m, st.constraints.CenterOfMassPosition)]
    assert heights == pytest.approx([com[2] - 0.08, com[2]], abs=1e-6)
    assert [c.frame for c in loaded.problem.contacts] == SOLO_FEET


@pytest.mark.slow
def test_solo_squat_physics(solo):
    """Solo-12 (example-robot-data, free-flyer, 18 DoF) squats 8 cm on its four feet, solved from
    problems/solo-squat.toml. Checked with Pinocchio's numerics, independently of the problem's
    symbolic functions: at the static ends the vertical contact forces sum to m g and the torques
    are the static RNEA torques minus J^T f (base rows zero); the center of mass reaches the asked
    heights; the feet stay where they started; the forces are inside the friction pyramid; the
    squat is left-right symmetric (the problem is). Tolerances: IPOPT's tol 1e-9 on forces of
    order 10 N (1e-6)."""
    loaded = st.load_problem("solo-squat")
    solution = st.solve(loaded.problem, loaded.guess, loaded.ipopt, progress=False, compiled=False,
                        check_discretisation=False)
    assert solution.success, solution.status
    q0 = loaded.guess.q[:, 0]
    com = pin.centerOfMass(solo.pinocchio, solo.pinocchio.createData(), q0)
    model, data = solo.pinocchio, solo.pinocchio.createData()
    weight = pin.computeTotalMass(model) * 9.81
    actuated = [solo.velocity_index(j) for j in solution.actuated]
    assert len(actuated) == 12
    for k in (0, solution.nodes - 1):
        q = solution.q[k]
        np.testing.assert_allclose(solution.v[k], 0, atol=1e-9)
        assert sum(solution.forces[foot][k][2] for foot in SOLO_FEET) == pytest.approx(weight, rel=1e-6)
        static = pin.rnea(model, data, q, np.zeros(solo.nv), np.zeros(solo.nv))
        for foot in SOLO_FEET:
            J = pin.computeFrameJacobian(model, data, q, solo.frame_id(foot), pin.LOCAL_WORLD_ALIGNED)
            static = static - J[:3].T @ solution.forces[foot][k]
        np.testing.assert_allclose(static[:6], 0, atol=1e-6)
        np.testing.assert_allclose(static[actuated], solution.tau[k], atol=1e-6)
    middle = solution.nodes // 2
    assert pin.centerOfMass(model, data, solution.q[middle])[2] == pytest.approx(com[2] - 0.08, abs=1e-6)
    np.testing.assert_allclose(pin.centerOfMass(model, data, solution.q[-1]), com, atol=1e-6)
    left, right = (solution.q[:, [solo.configuration_index(f"{leg}_{j}") for j in ("HFE", "KFE")]]
                   for leg in ("FL", "FR"))
    np.testing.assert_allclose(left, right, atol=1e-6)
    for foot in SOLO_FEET:
        start = _frame_position(solo, q0, foot)
        for q in solution.q:
            np.testing.assert_allclose(_frame_position(solo, q, foot), start, atol=1e-8)
        f = solution.forces[foot]
        assert np.all(f[:, 2] >= -1e-8)
        assert np.all(np.abs(f[:, :2]) <= 0.8 * f[:, 2:3] + 1e-8)


def test_five_link_on_both_feet_holds_its_weight_at_rest(five_link, tmp_path):
    """The planar five-link biped (planar-xz base) starts at rest on both feet and then moves as it
    likes for 0.2 s (least squared torques), feet held. At the first node (v = a = 0) it is a
    statics problem: the vertical contact forces carry exactly its weight, and Pinocchio's numeric
    RNEA minus J^T f gives the actuated torques and zero base rows. The exact friction cone holds
    at every node. Tolerance: IPOPT's tol on forces of order 100 N (1e-6)."""
    model = five_link
    feet = ["stance_foot", "swing_foot"]
    # Knees bent by 0.3 rad (straight legs would be a singular closed chain), the legs split
    # symmetrically, torso upright: both feet on the ground (z = 0), 0.54 m apart.
    q0 = model.neutral()
    q0[2] = 0.2
    for joint, angle in (("stance_knee", 0.3), ("stance_hip", -0.5), ("swing_hip", -0.5), ("swing_knee", 0.3)):
        q0[model.configuration_index(joint)] = angle
    assert _frame_position(model, q0, "swing_foot")[[0, 2]] == pytest.approx([0.542, 0.0], abs=1e-3)
    n = 9
    problem = st.Problem(model=model, transcription=st.transcriptions.Trapezoidal(nodes=n), name="five-link stand",
                         contacts=[st.Contact(foot, mu=0.5, friction="cone") for foot in feet],
                         constraints=[st.constraints.FixedState("initial", q=q0.tolist()), st.constraints.Rest("initial"),
                                      st.constraints.Duration(0.2, 0.2)],
                         objectives=[st.objectives.TorqueSquared()])
    guess = st.Guess(q=np.repeat(q0[:, None], n, axis=1), dt=0.2 / (n - 1))
    solution = st.solve(problem, guess, progress=False, check_discretisation=False)
    assert solution.success, solution.status
    pin_model, data = model.pinocchio, model.pinocchio.createData()
    weight = pin.computeTotalMass(pin_model) * 9.81
    assert sum(solution.forces[foot][0][1] for foot in feet) == pytest.approx(weight, rel=1e-6)
    for foot in feet:
        f = solution.forces[foot]
        assert np.all(np.abs(f[:, 0]) <= 0.5 * f[:, 1] + 1e-8)
        for q in solution.q:
            np.testing.assert_allclose(_frame_position(model, q, foot), _frame_position(model, q0, foot), atol=1e-8)
    static = pin.rnea(pin_model, data, solution.q[0], np.zeros(model.nv), np.zeros(model.nv))
    for foot in feet:
        J = pin.computeFrameJacobian(pin_model, data, solution.q[0], model.frame_id(foot), pin.LOCAL_WORLD_ALIGNED)
        static = static - J[[0, 2]].T @ solution.forces[foot][0]
    np.testing.assert_allclose(static[:3], 0, atol=1e-6)
    np.testing.assert_allclose(static[[model.velocity_index(j) for j in solution.actuated]], solution.tau[0],
                               atol=1e-6)
    # The results folder keeps the forces (result.json) and names every column of the planar base
    st.write_results(tmp_path / "stand", *st.io.solution_results(solution))
    results = st.load_results(tmp_path / "stand")
    assert results["contact_forces"]["swing_foot"]["axes"] == "xz"
    from spacetime.walking.results import REQUIRED_KEYS as WALKING_KEYS

    assert not set(WALKING_KEYS) & set(results.metadata) and results["system"] is None  # no walker, no walking fields
    np.testing.assert_allclose(results["contact_forces"]["swing_foot"]["N"], solution.forces["swing_foot"])
    with open(tmp_path / "stand" / "trajectory.csv") as stream:
        header, first = stream.readline().split(","), stream.readline().split(",")
    assert len(header) == len(first) == 1 + 3 * model.nv + len(solution.actuated)
    assert header[1:4] == ["q[root_joint[0]] (rad)", "q[root_joint[1]] (rad)", "q[root_joint[2]] (rad)"]


# --- bad input ---------------------------------------------------------------------------------
@pytest.mark.parametrize("mu", [0, -0.5, math.inf, math.nan, True, "0.5"])
def test_friction_coefficient_out_of_range(mu):
    with pytest.raises(st.ProblemError, match=r"contact\(FL_FOOT\): friction coefficient mu must be positive "
                                              "and finite"):
        st.Contact("FL_FOOT", mu=mu)


def test_contact_bad_friction_model_and_point():
    with pytest.raises(st.ProblemError, match="friction must be one of pyramid, cone, got 'square'"):
        st.Contact("FL_FOOT", friction="square")
    with pytest.raises(st.ProblemError, match="point must be three finite numbers"):
        st.Contact("FL_FOOT", point=(0, 0))


def test_unknown_contact_frame_lists_the_frames(solo):
    with pytest.raises(st.ProblemError, match="contact: .*no frame 'left_toe'; frames: universe, .*FL_FOOT"):
        st.Problem(model=solo, contacts=[st.Contact("left_toe")], objectives=[st.objectives.TorqueSquared()])


def test_contact_frame_twice_and_multiple_shooting_refused(solo):
    with pytest.raises(st.ProblemError, match="contact frame 'FL_FOOT' is listed twice"):
        st.Problem(model=solo, contacts=[st.Contact("FL_FOOT"), st.Contact("FL_FOOT")],
                   objectives=[st.objectives.TorqueSquared()])
    with pytest.raises(st.ProblemError, match="contacts need a transcription with inverse dynamics"):
        st.Problem(model=solo, contacts=[st.Contact("FL_FOOT")], transcription=st.transcriptions.MultipleShooting(nodes=5),
                   objectives=[st.objectives.TorqueSquared()])


def test_center_of_mass_position_errors(solo):
    with pytest.raises(st.ProblemError, match="at must be a fraction of the duration in"):
        st.constraints.CenterOfMassPosition(at=1.5, z=0.2)
    with pytest.raises(st.ProblemError, match="give x, y or z"):
        st.constraints.CenterOfMassPosition(at=0.5)
    problem, guess, _, _ = solo_squat(solo, nodes=10)  # 10 nodes: none at half the duration
    with pytest.raises(st.ProblemError, match="no node at fraction 0.5 of the duration; the nodes are at 0, "):
        problem.build(guess)


def test_impact_needs_a_frame(solo):
    with pytest.raises(st.ProblemError, match="impact: give at least one contact frame"):
        st.problem.impact(solo, [])


SQUAT_FILE = (pathlib.Path(__file__).resolve().parent.parent / "problems" / "solo-squat.toml").read_text()


@pytest.mark.parametrize("old, new, message", [
    ('frame = "FL_FOOT"\nmu = 0.8', 'frame = "FL_FOOT"\nmu = -1', r"contacts\[0\]: contact\(FL_FOOT\): friction "
                                                                   "coefficient mu must be positive and finite"),
    ('frame = "FL_FOOT"\nmu = 0.8', 'frame = "FL_FOOT"\nmu = 0.8\nstiffness = 3',
     r"contacts\[0\].stiffness: unknown key; accepted: frame, mu, friction, point"),
    ('frame = "FL_FOOT"\nmu = 0.8', 'mu = 0.8', r"contacts\[0\].frame: missing \(a string is required\)"),
    ('frame = "FL_FOOT"', 'frame = "FL_TOE"', r"contact: .*no frame 'FL_TOE'; frames: universe, "),
    ('robot = "solo12"', 'robot = "solo13"', r"model.robot: example-robot-data has no robot 'solo13'"),
    ('robot = "solo12"', 'robot = "solo12"\nurdf = "models/lifter.urdf"', "model.robot: give urdf or robot, not both"),
])
def test_bad_contacts_in_a_problem_file(tmp_path, old, new, message):
    """Each error names the file and the key; an unknown frame lists the model's frames."""
    path = tmp_path / "squat.toml"
    path.write_text(SQUAT_FILE.replace(old, new, 1))
    with pytest.raises(st.ProblemError, match=f"{path}: .*{message}" if "contact: " in message
                       else f"{path}: line \\d+: {message}"):
        st.load_problem(path)


ROD = """<robot name="rod"><link name="rod"><inertial><origin xyz="0 0 0.5"/><mass value="1"/>
<inertia ixx="0.08" iyy="0.08" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
<link name="foot"/><joint name="foot_mount" type="fixed"><parent link="rod"/><child link="foot"/>
<origin xyz="0 0 0"/></joint></robot>"""


def test_a_falling_rod_lands_through_the_impact_transition():
    """Two phases joined by `impact_transition`: a 1 m rod (1 kg, I = 0.08 kg m^2 about its
    center) tilted by 0.1 rad falls from 0.2 m without turning, lands on its end (foot), and
    pivots on it. Phase 1 is ballistic, which the trapezoidal rule integrates exactly, so the foot
    reaches the ground at t = sqrt(2 h / g). At the impact the angular momentum about the foot is
    conserved (the impulse passes through it), so the rod turns at
    omega+ = m c_x g t / (I + m l_c^2) (c_x = 0.5 sin 0.1 m the center's lead), and the foot
    stops; phase 2 holds the foot with a contact whose normal force is positive. No motors: the
    torque objective is zero and the motion is fixed by the physics alone. Tolerance: IPOPT's."""
    model = st.Model.from_urdf(ROD, root="planar-xz")
    g, height, tilt = 9.81, 0.2, 0.1
    fall = math.sqrt(2 * height / g)
    falling = st.Problem(model=model, transcription=st.transcriptions.Trapezoidal(nodes=6), objectives=[st.objectives.TorqueSquared()],
                         constraints=[st.constraints.FixedState("initial", q=[0, height, tilt], v=[0, 0, 0]),
                                      st.constraints.Duration(fall, fall)], name="fall")
    pivoting = st.Problem(model=model, transcription=st.transcriptions.Trapezoidal(nodes=6), objectives=[st.objectives.TorqueSquared()],
                          contacts=[st.Contact("foot", mu=1.0)], constraints=[st.constraints.Duration(0.1, 0.1)], name="pivot")
    motion = st.MultiphaseProblem([st.Phase(falling, transition=st.problem.impact_transition(model, "foot")),
                                   st.Phase(pivoting, transition="identity")], name="rod landing")
    guesses = [st.Guess(q=np.repeat(np.array([[0], [height / 2], [tilt]]), 6, axis=1), dt=fall / 5),
               st.Guess(q=np.repeat(np.array([[0], [0], [tilt]]), 6, axis=1), dt=0.02)]
    solution = st.solve_multiphase(motion, guesses, progress=False, check_discretisation=False)
    assert solution.success, solution.status
    before, after = solution.phases
    assert before.q[-1] == pytest.approx([0, 0, tilt], abs=1e-9)
    assert before.v[-1] == pytest.approx([0, -g * fall, 0], abs=1e-9)
    inertia_about_foot = 0.08 + 1 * 0.5**2
    omega = 1 * 0.5 * math.sin(tilt) * g * fall / inertia_about_foot
    assert after.v[0] == pytest.approx([0, 0, omega], abs=1e-9)
    assert after.forces["foot"][0][1] > 0
    for q in after.q:
        assert _frame_position(model, q, "foot")[[0, 2]] == pytest.approx([0, 0], abs=1e-9)


def test_an_opensim_model_stands_on_its_feet_with_y_up():
    """OpenSim models have y up (gravity along -y): a contact's normal is then y, and a frame of the
    sagittal (x, y) plane gets an (x, y) force. 2D_gait held at rest on its heels and toes
    (calcn and toes frames) for 0.3 s: it stands still, so at every node the vertical forces carry
    the whole weight, m |g| (Newton's second law with a = 0: exact up to IPOPT's tolerance, 1e-6
    relative), the horizontal ones cancel, and every normal force pushes (>= 0). Before, "up" was
    z for every model: the friction cone bounded nothing along y, a silently wrong force."""
    model = st.Model.from_osim(st.model.models_folder() / "opensim" / "2D_gait.osim")
    assert model.up_axis == 1
    assert st.problem.contact_axes(model, "calcn_r") == (0, 1)
    q0 = np.array(model.pinocchio.referenceConfigurations["default"])
    problem = st.Problem(
        model=model, transcription=st.transcriptions.Trapezoidal(6),
        actuated=[j for j in model.joint_names if not j.startswith("pelvis")],
        contacts=[st.Contact(f"{part}_{side}", mu=1.0) for part in ("calcn", "toes") for side in "rl"],
        constraints=[st.constraints.Rest(node="initial"), st.constraints.Rest(node="final"),
                     st.constraints.Duration(0.3, 0.3)],
        objectives=[st.objectives.TorqueSquared()])
    solution = st.solve(problem, st.Guess(q=np.tile(q0[:, None], 6), dt=0.06), progress=False)
    assert solution.success
    weight = pin.computeTotalMass(model.pinocchio) * 9.80665
    total = sum(solution.forces.values())  # (n, axes x y)
    np.testing.assert_allclose(total[:, 1], weight, rtol=1e-6)
    np.testing.assert_allclose(total[:, 0], 0.0, atol=1e-6 * weight)
    assert min(force[:, 1].min() for force in solution.forces.values()) >= -1e-6 * weight
    # result.json names the columns' axes, which views draw the arrows along: x and y here, not x and z
    from spacetime.io.metadata import solution_results

    records = solution_results(solution, model=model)[0]["contact_forces"]
    assert {record["axes"] for record in records.values()} == {"xy"}


def test_the_up_axis_is_the_model_s_choice(five_link):
    """Up is a model's declaration, not gravity's direction: a walker's slope tilts gravity while
    the ground stays z = 0. A planar (x, z) model told that y is up gets (x, y) contact axes, the
    vertical always among them; a bad axis is one line."""
    assert five_link.up_axis == 2 and st.problem.contact_axes(five_link, "swing_foot") == (0, 2)
    sideways = st.Model(five_link.pinocchio, up_axis=1)
    assert st.problem.contact_axes(sideways, "swing_foot") == (0, 1, 2)
    with pytest.raises(st.ModelError, match=r"up_axis must be 0, 1 or 2 \(the world x, y or z axis\), got 3"):
        st.Model(five_link.pinocchio, up_axis=3)
