"""The Witkin & Kass jump of a planar three-link leg (examples/jump/jump.py, on the jumper of
spacetime.model.generators.jumper), checked with Pinocchio's numeric algorithms and closed-form
ballistics written here."""

import math
import pathlib
from types import SimpleNamespace

import casadi
import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from conftest import import_example

jump = import_example("jump", "jump")  # examples/jump/jump.py: an example outside the package

MODELS = pathlib.Path(__file__).resolve().parent.parent / "models"
G = 9.81
DISTANCE = 0.3
MU = 0.8
JUMPS = (0.3, 0.2)  # m: 0.3 from scratch, 0.2 continued from it (from scratch it does not converge; README)
FLIGHT_TOLERANCE = 1e-3  # rad, each flight interval's re-integration error after refinement
FLAT = {"take_off": "flat", "touch_down": "flat"}  # the sole leaves and lands flat (three phases)


@pytest.fixture(scope="module")
def leg() -> st.Model:
    return st.Model.from_urdf(MODELS / "jumper.urdf", root="planar-xz")


def _frame(model, q, frame):
    data = model.pinocchio.createData()
    pin.framesForwardKinematics(model.pinocchio, data, q)
    return data.oMf[model.frame_id(frame)].translation.copy()


def test_model_file_is_the_generator_and_its_geometry(leg):
    """models/jumper.urdf is what jumper_urdf() writes; its total mass is the parameters' sum;
    standing straight the heel, toe and hip are where the parameters put them (exact numbers)."""
    assert (MODELS / "jumper.urdf").read_text(encoding="utf-8") == st.model.jumper_urdf()
    p = st.model.JumperParameters()
    total = p.foot_mass + p.toe_mass + p.shank_mass + p.thigh_mass + p.body_mass
    assert pin.computeTotalMass(leg.pinocchio) == pytest.approx(total, abs=1e-12)
    q = np.zeros(leg.nq)
    assert _frame(leg, q, "heel") == pytest.approx([-p.heel, 0, 0], abs=1e-12)
    assert _frame(leg, q, "toe") == pytest.approx([p.toe, 0, 0], abs=1e-12)
    assert _frame(leg, q, "hip") == pytest.approx([0, 0, p.ankle_height + p.shank_length + p.thigh_length], abs=1e-12)
    # the crouch keeps the sole flat and the hip above the ankle
    crouch = jump.crouch(leg)
    assert _frame(leg, crouch, "hip")[0] == pytest.approx(0, abs=1e-12)
    # the example's jumper() needs no file of the source tree: the generator's text, the same body
    generated = jump.jumper()
    assert (generated.nq, generated.nv, generated.joint_names) == (leg.nq, leg.nv, leg.joint_names)
    for frame in ("heel", "toe", "hip"):
        assert _frame(generated, crouch, frame) == pytest.approx(_frame(leg, crouch, frame), abs=1e-15)


def test_flat_landing_impact_is_regular_and_stops_heel_and_toe(leg):
    """Landing flat on heel and toe: the toe segment's hinge sits above the sole, so the four
    stopping conditions are independent (a single rigid sole would make the two x rows equal and
    the KKT system singular). At a random pre-impact velocity the impact stops both points
    (Pinocchio's Jacobians) and the kinetic energy does not grow. Tolerance: round-off."""
    q = jump.crouch(leg, x=DISTANCE)
    data = leg.pinocchio.createData()
    J = np.vstack([pin.computeFrameJacobian(leg.pinocchio, data, q, leg.frame_id(f), pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
                   for f in jump.FEET])
    assert np.linalg.matrix_rank(J) == 4
    v = np.random.default_rng(5).normal(size=leg.nv)
    q_plus, v_plus = (np.array(x).ravel() for x in st.problem.impact_transition(leg, list(jump.FEET))(q, v))
    assert q_plus == pytest.approx(q, abs=0)
    np.testing.assert_allclose(J @ v_plus, 0, atol=1e-10)
    M = pin.crba(leg.pinocchio, data, q)
    assert v_plus @ M @ v_plus <= v @ M @ v


def _take_off_and_flight(leg):
    """Stance and flight of the jump (the flight ending with the sole on the ground at DISTANCE)."""
    motion, guesses = jump.jump_problem(leg, DISTANCE, mu=MU, **FLAT)
    stance, flight = motion.phases[0], motion.phases[1]
    two = st.MultiphaseProblem([stance, st.Phase(flight.problem, "identity")], name="take-off")
    return st.solve_multiphase(two, guesses[:2], progress=False, check_discretisation=False), motion, guesses


def _check_contact_forces(solution, weight, at_rest):
    """Non-negative normal forces inside the pyramid; at a resting node they carry the weight."""
    for frame, f in solution.forces.items():
        assert np.all(f[:, 1] >= -1e-8), frame
        assert np.all(np.abs(f[:, 0]) <= MU * f[:, 1] + 1e-8), frame
    if at_rest is None:
        return
    k = 0 if at_rest == "initial" else -1
    assert sum(f[k][1] for f in solution.forces.values()) == pytest.approx(weight, rel=1e-8)
    assert sum(f[k][0] for f in solution.forces.values()) == pytest.approx(0, abs=1e-7)


@pytest.mark.slow
def test_take_off_and_ballistic_flight_land_at_the_distance(leg):
    """Crouch, push off and fly (Hermite-Simpson, 8 + 11 mesh points), the sole landing flat at
    0.3 m. Independent checks with Pinocchio's numeric centre of mass and centroidal momentum:
    - at every flight node the centre of mass accelerates at exactly (0, -g) (Newton's laws hold
      there with no contact; IPOPT's tolerance, 1e-8);
    - the angular momentum about the centre of mass stays what it was at take-off (to 1 %: the
      transcription's error between nodes, measured 0.2 %);
    - the ballistic range equations x1 - x0 = vx T and z1 - z0 = vz T - g T^2 / 2 from the
      take-off velocity of the centre of mass and the flight time T (to 3 cm: the same
      discretisation error, measured 0.7 and 0.8 cm);
    - the sole is flat on the ground at the distance; the stance forces are in the friction
      pyramid and, at rest at the start, equal the weight."""
    solution, _, _ = _take_off_and_flight(leg)
    assert solution.success, solution.status
    stance, flight = solution.phases
    model, data = leg.pinocchio, leg.pinocchio.createData()
    for q, v, a in zip(flight.q, flight.v, flight.a):
        pin.centerOfMass(model, data, q, v, a)
        np.testing.assert_allclose(data.acom[0], [0, 0, -G], atol=1e-8)
    momentum = [pin.computeCentroidalMomentum(model, data, q, v).angular[1] for q, v in zip(flight.q, flight.v)]
    assert np.ptp(momentum) <= 0.01 * abs(momentum[0])
    start = pin.centerOfMass(model, data, flight.q[0], flight.v[0]).copy()
    velocity = data.vcom[0].copy()
    end = pin.centerOfMass(model, data, flight.q[-1]).copy()
    T = flight.period
    assert end[0] - start[0] == pytest.approx(velocity[0] * T, abs=0.03)
    assert end[2] - start[2] == pytest.approx(velocity[2] * T - G * T**2 / 2, abs=0.03)
    for frame in jump.FEET:
        assert _frame(leg, flight.q[-1], frame)[2] == pytest.approx(0, abs=1e-8)
    assert flight.q[-1][0] == pytest.approx(DISTANCE, abs=1e-8)
    _check_contact_forces(stance, pin.computeTotalMass(model) * G, "initial")


@pytest.fixture(scope="module")
def first_jump(leg):
    """The whole jump of JUMPS[0] from scratch, its flight mesh refined to FLIGHT_TOLERANCE."""
    return jump.solve_jump(leg, JUMPS[0], tolerance=FLIGHT_TOLERANCE, **FLAT)


@pytest.fixture(scope="module", params=JUMPS)
def jump_solution(request, leg, first_jump):
    """The jump of each distance: the first from scratch, the others continued from it."""
    if request.param == JUMPS[0]:
        return request.param, first_jump
    return request.param, jump.solve_jump(leg, request.param, tolerance=FLIGHT_TOLERANCE, start=first_jump, **FLAT)


def _check_flight(leg, refinement):
    """A refined jump's flight against Pinocchio's numerics (the tolerances are the tests')."""
    flight = refinement.solution.phase("flight")
    model, data = leg.pinocchio, leg.pinocchio.createData()
    for q, v, a in zip(flight.q, flight.v, flight.a):
        pin.centerOfMass(model, data, q, v, a)
        np.testing.assert_allclose(data.acom[0], [0, 0, -G], atol=1e-8)
    com, velocity, momentum = st.problem.flight.pinocchio_flight_invariants(leg, flight.q, flight.v)
    t = flight.t - flight.t[0]
    gravity = np.array([0, 0, -G])
    np.testing.assert_allclose(com, com[0] + np.outer(t, velocity[0]) + np.outer(t ** 2 / 2, gravity), atol=2e-3)
    np.testing.assert_allclose(velocity, velocity[0] + np.outer(t, gravity), atol=2e-2)
    np.testing.assert_allclose(momentum[:, 1], momentum[0, 1], atol=5e-3)
    q, v = st.transcriptions.reintegrate(refinement.problem.phase("flight").problem, flight)
    np.testing.assert_allclose(q[-1], flight.q[-1], atol=1e-2)
    np.testing.assert_allclose(v[-1], flight.v[-1], atol=0.1)


@pytest.mark.slow
def test_three_phase_jump_flight_is_ballistic_and_really_produced_by_its_torques(leg, jump_solution):
    """The flight of the whole jump, after its mesh is refined until every interval's
    re-integration is within FLIGHT_TOLERANCE of the nodes, checked independently:
    - Pinocchio's centre of mass accelerates at exactly (0, -g) at every node (IPOPT, 1e-8) and
      follows the closed-form parabola from its take-off position and velocity, position and
      velocity, at every node (2 mm, 2 cm/s: the transcription's remaining error, measured
      0.44 / 0.23 mm and 2.7 / 3.4 mm/s at 0.3 / 0.2 m);
    - Pinocchio's angular momentum about the centre of mass stays its take-off value (to
      5e-3 kg m^2/s, measured 1.3e-3 / 1.5e-3, under 2 % of it; on the coarse grid it went
      from 0.51 to -0.32);
    - re-integrating the whole flight from take-off with the solved torques (DOP853 over
      Pinocchio's ABA, `st.transcriptions.reintegrate`) lands in the solved state: the motion is the one
      those torques produce (1e-2 rad and 0.1 rad/s: the intervals' errors, each below
      FLIGHT_TOLERANCE, accumulated over the flight; measured 2.3e-3 / 0.8e-3 rad and
      0.041 / 0.017 rad/s)."""
    _, refinement = jump_solution
    assert refinement.converged and refinement.solution.success, refinement.rounds
    _check_flight(leg, refinement)


@pytest.mark.slow
def test_three_phase_jump_lands_at_the_distance_and_comes_to_rest(leg, jump_solution):
    """The same jumps' landing: the sole lands flat at the asked distance (the foot's x at the
    flight's end) and stays there; the impact stops heel and toe (Pinocchio's Jacobians at the
    landing's first node); it ends at rest in the crouch at the distance with the contact forces
    carrying the weight; all forces in the friction pyramid with non-negative normals; durations
    within their bounds. Tolerances: IPOPT's (1e-8)."""
    distance, refinement = jump_solution
    stance, flight, landing = refinement.solution.phases
    model, data = leg.pinocchio, leg.pinocchio.createData()
    weight = pin.computeTotalMass(model) * G
    assert flight.q[-1][0] == pytest.approx(distance, abs=1e-8)
    for frame in jump.FEET:
        J = pin.computeFrameJacobian(model, data, landing.q[0], leg.frame_id(frame), pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
        np.testing.assert_allclose(J @ landing.v[0], 0, atol=1e-8)
        assert np.linalg.norm(J @ flight.v[-1]) > 0.1  # there was an impact to absorb
        for q in landing.q:
            assert _frame(leg, q, frame)[2] == pytest.approx(0, abs=1e-8)
    assert landing.q[-1] == pytest.approx(jump.crouch(leg, x=distance), abs=1e-8)
    np.testing.assert_allclose(landing.v[-1], 0, atol=1e-8)
    _check_contact_forces(stance, weight, "initial")
    _check_contact_forces(landing, weight, "final")
    for (lower, upper), phase in zip(((0.2, 0.8), (0.1, 0.5), (0.2, 0.8)), refinement.solution.phases):
        assert lower - 1e-6 <= phase.period <= upper + 1e-6


def test_errors_before_solving(leg):
    """Bad input is named with what is accepted."""
    with pytest.raises(st.ProblemError, match="distance must be a finite number"):
        jump.jump_problem(leg, math.nan)
    with pytest.raises(st.ModelError, match="jumper: shank_length must be positive"):
        st.model.jumper_urdf(st.model.JumperParameters(shank_length=0.0))
    with pytest.raises(st.ModelError, match="toe's tip"):
        st.model.jumper_urdf(st.model.JumperParameters(ball=0.2, toe=0.1))
    with pytest.raises(st.ProblemError, match="frame_above_ground: give the frame"):
        st.constraints.FrameAboveGround()
    with pytest.raises(st.ProblemError, match="joint_acceleration_squared: weight must be a non-negative"):
        st.objectives.JointAccelerationSquared(weight=-1.0)
    motion, _ = jump.jump_problem(leg, 0.2, **FLAT)
    with pytest.raises(st.ProblemError, match="mesh refinement: tolerance must be a positive number \\(rad\\), got 0"):
        st.solvers.refine_multiphase_mesh(motion, None, tolerance=0)
    unchecked = SimpleNamespace(phase_names=("stance",), phases=(SimpleNamespace(discretisation_error=None),))
    with pytest.raises(st.ProblemError, match="jump 0.2 m: mesh refinement needs the discretisation error of at "
                                              "least one phase"):
        st.solvers.refine_multiphase_mesh(motion, unchecked)
    with pytest.raises(st.ProblemError, match="jump: take_off must be one of flat, toe, got 'heel'"):
        jump.jump_problem(leg, 0.2, take_off="heel")
    with pytest.raises(st.ProblemError, match="jump: touch_down must be one of flat, toe, got 'knee'"):
        jump.jump_problem(leg, 0.2, touch_down="knee")
    with pytest.raises(st.ProblemError, match="jump: phase_constraints names phase 'push_off', the phases are "
                                              "stance, flight, landing"):
        jump.jump_problem(leg, 0.2, phase_constraints={"push_off": []}, **FLAT)
    with pytest.raises(st.ProblemError, match="segment_angle_range: node must be 'initial' or 'final', got 'middle'"):
        st.constraints.SegmentAngleRange("thigh", -1, 1, node="middle")
    other = SimpleNamespace(solution=SimpleNamespace(phase_names=("left", "right")))
    with pytest.raises(st.ProblemError, match="jump 0.2 m: start has phases left, right, not stance, flight, landing"):
        jump.solve_jump(leg, 0.2, start=other, **FLAT)


def test_jump_results_folder_names_its_phases_and_its_model(tmp_path, leg, jump_solution):
    """A jump's results folder (`multiphase_results` with the model) holds the three phases' rows
    one after the other, records the model for the views (`spacetime report DIR` animates it),
    and the report's summary names each phase's span."""
    from spacetime.views.report import summary_rows
    from spacetime.io.results import results_model

    _, refinement = jump_solution
    solution = refinement.solution
    metadata, trajectory = st.io.multiphase_results(solution, model=leg)
    loaded = st.load_results(st.write_results(tmp_path / "jump", metadata, trajectory))
    assert [p["name"] for p in loaded["phases"]] == ["stance", "flight", "landing"]
    np.testing.assert_array_equal(loaded.phase("landing").q, solution.phase("landing").q)
    assert results_model(loaded).nq == leg.nq
    assert dict(summary_rows(loaded))["phase flight"].startswith(f"from {solution.phases[0].period:.4g} s")


# The toe jump (the default): stance, push_off on the toe alone, flight, heel_down on the toe
# after the toe's impact, landing after the heel's strike. Both distances from scratch.
TOE_JUMPS = (0.3, 0.2)
ROLL = 0.6  # rad, jump_problem's default max_roll: the foot's pitch bound on the toe


@pytest.fixture(scope="module")
def first_toe_jump(leg):
    """The toe jump of TOE_JUMPS[0] (the flat jump's distance), from scratch."""
    return jump.solve_jump(leg, TOE_JUMPS[0], tolerance=FLIGHT_TOLERANCE)


@pytest.fixture(scope="module", params=TOE_JUMPS)
def toe_jump(request, leg, first_toe_jump):
    if request.param == TOE_JUMPS[0]:
        return request.param, first_toe_jump
    return request.param, jump.solve_jump(leg, request.param, tolerance=FLIGHT_TOLERANCE)


def _velocity_of(leg, q, v, frame):
    data = leg.pinocchio.createData()
    J = pin.computeFrameJacobian(leg.pinocchio, data, q, leg.frame_id(frame), pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
    return J @ v


def _kinetic_energy(leg, q, v):
    return 0.5 * v @ pin.crba(leg.pinocchio, leg.pinocchio.createData(), q) @ v


@pytest.mark.slow
def test_toe_jump_rolls_on_the_toe_flies_ballistically_and_lands_toe_first(leg, toe_jump):
    """The toe jump of each distance, solved from scratch, checked with Pinocchio's numerics:
    - push-off: the toe's tip stays where it stood (1e-8 m, IPOPT's tolerance) while the heel
      rises off the ground (above it at every node, at least 5 cm up at take-off: a 0.24 m
      heel-to-toe rolled by up to ROLL), the foot's pitch within ROLL;
    - flight: the centre of mass accelerates at -g at every node (1e-8) and follows the
      closed-form parabola from take-off (2 mm, 2 cm/s); the angular momentum about it stays its
      take-off value (5e-3 kg m^2/s: the transcription's error, measured 1.4e-4 / 4.6e-5, of
      -0.93 / -0.63 kg m^2/s); re-integrating the flight with its torques (DOP853 over ABA) lands on
      the solved state (1e-2 rad, 0.1 rad/s: the intervals' errors, each under FLIGHT_TOLERANCE,
      accumulated);
    - touchdown: the toe lands first, where it will rest (the crouch's toe at the distance), the
      heel still above the ground; the impact stops the toe (1e-8) and takes kinetic energy
      away; the toe stays put while the heel comes down onto the ground; the heel's strike stops
      heel and toe and takes energy away;
    - landing: at rest in the crouch at the distance, the forces carrying the weight; every
      contact force in the friction pyramid with a non-negative normal."""
    distance, refinement = toe_jump
    assert refinement.converged and refinement.solution.success, refinement.rounds
    solution = refinement.solution
    assert solution.phase_names == ("stance", "push_off", "flight", "heel_down", "landing")
    stance, push_off, flight, heel_down, landing = solution.phases
    weight = pin.computeTotalMass(leg.pinocchio) * G
    toe_start = _frame(leg, stance.q[0], "toe")
    for q in push_off.q:
        np.testing.assert_allclose(_frame(leg, q, "toe"), toe_start, atol=1e-8)
        assert _frame(leg, q, "heel")[2] >= -1e-8
    assert _frame(leg, flight.q[0], "heel")[2] > 0.05
    assert np.all(np.abs(push_off.q[:, 2]) <= ROLL + 1e-8)
    _check_flight(leg, refinement)
    toe_rest = _frame(leg, jump.crouch(leg, x=distance), "toe")
    np.testing.assert_allclose(_frame(leg, flight.q[-1], "toe"), toe_rest, atol=1e-8)
    assert _frame(leg, flight.q[-1], "heel")[2] > 0.01
    assert np.linalg.norm(_velocity_of(leg, flight.q[-1], flight.v[-1], "toe")) > 0.1  # an impact to absorb
    np.testing.assert_allclose(_velocity_of(leg, heel_down.q[0], heel_down.v[0], "toe"), 0, atol=1e-8)
    assert _kinetic_energy(leg, heel_down.q[0], heel_down.v[0]) < _kinetic_energy(leg, flight.q[-1], flight.v[-1])
    for q in heel_down.q:
        np.testing.assert_allclose(_frame(leg, q, "toe"), toe_rest, atol=1e-8)
    assert _frame(leg, heel_down.q[-1], "heel")[2] == pytest.approx(0, abs=1e-8)
    for frame in jump.FEET:
        np.testing.assert_allclose(_velocity_of(leg, landing.q[0], landing.v[0], frame), 0, atol=1e-8)
    assert _kinetic_energy(leg, landing.q[0], landing.v[0]) < _kinetic_energy(leg, heel_down.q[-1], heel_down.v[-1])
    assert landing.q[-1] == pytest.approx(jump.crouch(leg, x=distance), abs=1e-8)
    np.testing.assert_allclose(landing.v[-1], 0, atol=1e-8)
    _check_contact_forces(stance, weight, "initial")
    _check_contact_forces(push_off, weight, None)
    _check_contact_forces(heel_down, weight, None)
    _check_contact_forces(landing, weight, "final")


@pytest.mark.slow
def test_toe_take_off_is_a_lower_cheaper_hop_than_the_flat_one(leg, first_jump, first_toe_jump):
    """At 0.3 m the toe jump against the flat-footed one (both refined to FLIGHT_TOLERANCE), the
    comparison the README reports: the sole leaving and landing pitched, the body need not turn
    itself in the air, so the take-off is slower (vertical centre-of-mass speed measured 0.72
    against 2.87 m/s), the flight shorter (0.16 against 0.50 s), the torques smaller (largest
    16 against 66 N m) and the cost about an eighth (103 against 859). Asserted with margins."""
    assert TOE_JUMPS[0] == JUMPS[0]
    model, data = leg.pinocchio, leg.pinocchio.createData()

    def take_off_speed(solution):
        flight = solution.phase("flight")
        pin.centerOfMass(model, data, flight.q[0], flight.v[0])
        return data.vcom[0][2]

    flat, toe = first_jump.solution, first_toe_jump.solution
    assert take_off_speed(toe) < 0.5 * take_off_speed(flat)
    assert toe.phase("flight").period < 0.6 * flat.phase("flight").period
    assert toe.max_abs_torque < 0.5 * flat.max_abs_torque
    assert toe.objective < 0.25 * flat.objective


def test_a_touchdown_posture_window_constrains_the_flight_s_last_node_only(leg):
    """`SegmentAngleRange(link, lower, upper, node="final")` through `phase_constraints`: one
    row, at the flight's last node, whose value at the guess is the thigh's pitch there as
    Pinocchio's placement gives it (atan2 of the rotation's x-z entries; round-off)."""
    window = st.constraints.SegmentAngleRange("thigh", -0.3, 0.3, node="final")
    motion, guesses = jump.jump_problem(leg, 0.3, phase_constraints={"flight": [window]})
    nlp, _, nodes = motion.build(guesses, jump.SYMBOLS)
    k = [p.name for p in motion.phases].index("flight")
    [block] = [b for b in nlp.blocks if b.module == "flight: segment_angle_range(thigh final)"]
    assert (block.rows, block.nodes) == (1, (nodes[k].n - 1,))
    g = np.array(casadi.Function("g", [nlp.x], [nlp.g])(nlp.x0)).ravel()
    data = leg.pinocchio.createData()
    pin.framesForwardKinematics(leg.pinocchio, data, guesses[k].q[:, -1])
    R = data.oMf[leg.frame_id("thigh")].rotation
    assert g[block.start] == pytest.approx(math.atan2(R[0, 2], R[2, 2]), abs=1e-12)
    assert (nlp.lbg[block.start], nlp.ubg[block.start]) == (-0.3, 0.3)
