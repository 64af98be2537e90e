"""Gait goals on OpenSim's 2D_gait.osim: state tracking of a table (Moco's MocoStateTrackingGoal),
torque effort with an exponent and per distance (Moco's MocoControlGoal), average speed, periodicity
with left and right swapped and pelvis_tx left out (Moco's symmetry goal of example2DWalking), and
the problem-file keys of these terms.

Values at known motions are computed by handing a module numeric node quantities (a `Nodes` of
numbers) and evaluating what it adds, against closed forms written here: the tables hold
quadratics in time, which the interpolating natural quintic spline reproduces exactly (their third
and fourth derivatives vanish, the spline's end conditions), so reference and speeds are known.
"""

import json
import math
import pathlib

import casadi
import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from spacetime.nlp.nlp import NLP
from spacetime.tables import Table, read_table, write_table
from spacetime.transcriptions import Nodes

OPENSIM = pathlib.Path(__file__).resolve().parent.parent / "models" / "opensim"
GAIT = OPENSIM / "2D_gait.osim"
COORDINATES = OPENSIM / "referenceCoordinates.sto"
DATA = pathlib.Path(__file__).resolve().parent / "data" / "tables"
DURATION = 0.470089  # Moco's example: the tracked half stride


@pytest.fixture(scope="module")
def gait():
    return st.Model.from_osim(GAIT)


@pytest.fixture(scope="module")
def problem(gait):
    return st.Problem(model=gait, objectives=[st.objectives.TorqueSquared()])


def numeric_nodes(q, v, tau, duration, dt_symbol=None):
    n = q.shape[1]
    dt = casadi.DM(duration / (n - 1)) if dt_symbol is None else dt_symbol
    return Nodes(q=casadi.DM(q), v=casadi.DM(v), a=casadi.DM.zeros(*v.shape), tau=casadi.DM(tau), dt=dt, n=n,
                 dynamics_nodes=tuple(range(n)))


def term(module, problem, nodes):
    nlp = NLP()
    module.add(problem, nodes, nlp)
    (_, expression), = nlp.objective_terms
    return float(casadi.evalf(expression))


def constraint(module, problem, nodes):
    nlp = NLP()
    module.add(problem, nodes, nlp)
    return np.array(casadi.evalf(casadi.vertcat(*[c[0] for c in nlp.constraints]))).ravel()


# Quadratic references: r_i(t) = a_i + b_i t + c_i t^2 for three coordinates.
QUADRATICS = {"pelvis_tilt": (-0.2, 0.1, 0.5), "hip_flexion_r": (0.4, -1.5, 2.0), "pelvis_tx": (0.0, 1.2, 0.3)}


def quadratic_table(tmp_path, degrees=False, speeds=()):
    """A table of the QUADRATICS at 21 uneven instants of [0, 0.5] s (plus the speed columns
    named), by state path, with an unused muscle column; rotations in degrees when asked."""
    times = np.sort(np.concatenate([[0.0, 0.5], np.random.default_rng(1).uniform(0.0, 0.5, 19)]))
    labels, columns = [], []
    for name, (a, b, c) in QUADRATICS.items():
        scale = 180 / math.pi if degrees and name != "pelvis_tx" else 1.0
        joint = {"pelvis_tilt": "groundPelvis", "pelvis_tx": "groundPelvis", "hip_flexion_r": "hip_r"}[name]
        labels.append(f"/jointset/{joint}/{name}/value")
        columns.append(scale * (a + b * times + c * times**2))
        if name in speeds:
            labels.append(f"/jointset/{joint}/{name}/speed")
            columns.append(scale * (b + 2 * c * times))
    labels.append("/forceset/soleus_r/activation")
    columns.append(np.full(times.size, 0.3))
    return write_table(tmp_path / "quadratic.sto", Table(times, labels, np.column_stack(columns),
                                                         {"inDegrees": "yes" if degrees else "no"}))


def quadratic_motion(gait, n=17, duration=0.4, shift=None, speed_shift=None):
    """q and v of the QUADRATICS at n nodes over [0, duration], shifted by constants per coordinate."""
    t = np.linspace(0.0, duration, n)
    q, v = np.zeros((gait.nq, n)), np.zeros((gait.nv, n))
    for name, (a, b, c) in QUADRATICS.items():
        q[gait.configuration_index(name)] = a + b * t + c * t**2 + (shift or {}).get(name, 0.0)
        v[gait.velocity_index(name)] = b + 2 * c * t + (speed_shift or {}).get(name, 0.0)
    return q, v


# --- state tracking -------------------------------------------------------------------------------
def test_state_tracking_of_the_reference_itself_is_zero(tmp_path, gait, problem):
    """Positions and the speeds the table has, or the derivatives of its positions: zero at the
    reference (to rounding: the spline reproduces quadratics to ~1e-15)."""
    q, v = quadratic_motion(gait)
    nodes = numeric_nodes(q, v, np.zeros_like(v), 0.4)
    for speeds, columns in (("table", ("pelvis_tilt",)), ("derivative", ()), ("none", ())):
        module = st.objectives.StateTracking(file=str(quadratic_table(tmp_path, speeds=columns)), speeds=speeds,
                                             allow_unused=True)
        assert term(module, problem, nodes) == pytest.approx(0.0, abs=1e-20)


def test_state_tracking_of_a_shifted_copy_is_the_weighted_squared_shift_times_duration(tmp_path, gait, problem):
    """Motion = reference + s_i (positions) and + u_i (speeds): the integrand is constant, so
    J = weight * T * sum_i (w_i s_i^2 + w'_i u_i^2) exactly, with any quadrature; the table's own
    degrees give the same value as radians; divide_by_duration divides by T."""
    shift = {"pelvis_tilt": 0.02, "hip_flexion_r": -0.05, "pelvis_tx": 0.1}
    speed_shift = {"pelvis_tilt": 0.3, "hip_flexion_r": 0.2, "pelvis_tx": -0.4}
    q, v = quadratic_motion(gait, shift=shift, speed_shift=speed_shift)
    nodes = numeric_nodes(q, v, np.zeros_like(v), 0.4)
    weights = {"/jointset/hip_r/hip_flexion_r/value": 3.0, "pelvis_tx/speed": 0.5, "pelvis_tilt_u": 2.0,
               "pelvis_tx/value": 1.0}
    expected = 0.4 * (shift["pelvis_tilt"] ** 2 + 3.0 * shift["hip_flexion_r"] ** 2 + shift["pelvis_tx"] ** 2
                      + 2.0 * speed_shift["pelvis_tilt"] ** 2 + speed_shift["hip_flexion_r"] ** 2
                      + 0.5 * speed_shift["pelvis_tx"] ** 2)
    for degrees in (False, True):
        file = str(quadratic_table(tmp_path, degrees=degrees))
        module = st.objectives.StateTracking(file=file, speeds="derivative", weights=weights, allow_unused=True,
                                             weight=7.0)
        assert term(module, problem, nodes) == pytest.approx(7.0 * expected, rel=1e-12)
    divided = st.objectives.StateTracking(file=file, speeds="derivative", weights=weights, allow_unused=True,
                                          weight=7.0, divide_by_duration=True)
    assert term(divided, problem, nodes) == pytest.approx(7.0 * expected / 0.4, rel=1e-12)
    file = str(quadratic_table(tmp_path))  # in radians, as Moco takes the ranges after converting
    positions = st.objectives.StateTracking(file=file, speeds="none", allow_unused=True,
                                            scale_weights_with_range=True)
    samples = read_table(file)  # Moco's range: of the reference column's samples
    spans = {name: np.ptp(samples.column(label)) for name in QUADRATICS
             for label in samples.labels if label.endswith(f"/{name}/value")}
    assert term(positions, problem, nodes) == pytest.approx(
        0.4 * sum(shift[name] ** 2 / spans[name] for name in QUADRATICS), rel=1e-9)


def test_state_tracking_at_symbolic_node_times(tmp_path, gait, problem):
    """With the duration a decision the node times are symbols: evaluated at several durations the
    term equals the trapezoidal integral of the squared deviation from the quadratics (the
    reference's own closed form), written here."""
    n = 21
    dt = casadi.SX.sym("dt")
    q = np.zeros((gait.nq, n))
    q[gait.configuration_index("hip_flexion_r")] = np.linspace(0.3, -0.2, n)
    nodes = numeric_nodes(q, np.zeros((gait.nv, n)), np.zeros((gait.nv, n)), None, dt_symbol=dt)
    nlp = NLP()
    module = st.objectives.StateTracking(file=str(quadratic_table(tmp_path)), speeds="none", allow_unused=True,
                                         weights={"pelvis_tilt": 0, "pelvis_tx": 0})
    module.add(problem, nodes, nlp)
    value = casadi.Function("f", [dt], [nlp.objective_terms[0][1]])
    a, b, c = QUADRATICS["hip_flexion_r"]
    for duration in (0.3, 0.45):
        t = np.linspace(0, duration, n)
        expected = np.trapezoid((q[gait.configuration_index("hip_flexion_r")] - (a + b * t + c * t**2)) ** 2, t)
        assert float(value(duration / (n - 1))) == pytest.approx(expected, rel=1e-11)


def test_state_tracking_references_are_mocotracks(gait):
    """example2DWalking's MocoTrack (TabOpLowPassFilter(6), track_reference_position_derivatives):
    the states it tracks (positions and the derivatives of their splines, at the table's times) and
    its goal's splines (GCVSplineSet) at a 24-interval mesh with midpoints equal StateTracking's
    references, recorded from OpenSim 4.6 by tests/data/tables/make_reference.py. 1e-9 absolute on
    radians and rad/s of order 1-10 (found: ~1e-12, the rounding of two spline solves)."""
    reference = json.loads((DATA / "tables.reference.json").read_text())
    start, tracked = st.objectives.StateTracking(file=str(COORDINATES), lowpass=6, speeds="derivative").references(gait)
    assert start == 0.0
    splines = {(f"{name}/{kind}"): spline for name, kind, _, spline in tracked}
    for key, times_key in (("moco_tracked_states", "times"), ("moco_reference_at_mesh", "times")):
        entry = reference[key]
        times = np.array(entry[times_key])
        for j, label in enumerate(entry["labels"]):
            name, kind = label.split("/")[-2:]
            found = splines.pop(f"{name}/{kind}") if key == "moco_reference_at_mesh" else splines[f"{name}/{kind}"]
            expected = np.array(entry["values"])[:, j]
            np.testing.assert_allclose(found(times)[:, 0], expected, rtol=0, atol=1e-9, err_msg=f"{key} {label}")
    assert not splines  # every state Moco tracks, and no other


def pendulum_tracking(effort):
    """The double pendulum's tracking problem of tests/data/tables/moco_tracking.py, with `effort`."""
    model = st.Model.from_osim(pathlib.Path(__file__).resolve().parent / "data" / "osim" / "double_pendulum.osim")
    n = MOCO["intervals"] + 1
    return st.Problem(
        model=model, transcription=st.transcriptions.HermiteSimpson(nodes=n),
        constraints=[st.constraints.Duration(1.0, 1.0)],
        objectives=[st.objectives.StateTracking(file=str(DATA / "pendulum_reference.sto"),
                                                weights={"q1": 2.0, "q2": 1.0, "q2/speed": 0.1}), effort])


MOCO = json.loads((DATA / "moco_tracking.reference.json").read_text())


def same_optimum(solution, reference):
    """Objective to 1e-10 relative (found: ~1e-15; Moco's and IPOPT's tolerances 1e-10), states to
    1e-6 (the tolerance's effect on the states)."""
    assert solution.success, solution.status
    assert solution.objective == pytest.approx(reference["objective"], rel=1e-10)
    np.testing.assert_allclose(solution.t, np.ravel(reference["times"]), atol=1e-14)
    for column, key in ((0, "q1"), (1, "q2")):
        np.testing.assert_allclose(solution.q[:, column], np.ravel(reference[key]), atol=1e-6)
    for column, key in ((0, "u1"), (1, "u2")):
        np.testing.assert_allclose(solution.v[:, column], np.ravel(reference[key]), atol=1e-6)


def test_tracking_and_effort_reach_mocos_optimum_with_the_same_objective():
    """A double pendulum (tests/data/osim/double_pendulum.osim, a torque per joint) tracks a table
    of q1, q2 and q2's speed (weights 2, 1, 0.1) with 0.01 times the integral of squared torques,
    Hermite-Simpson on 20 intervals with free midpoint torques, over 1 s, solved by Moco
    (MocoStateTrackingGoal + MocoControlGoal, tests/data/tables/moco_tracking.py, OpenSim 4.6)
    and here from a zero guess: the same optimum and objective, so the objectives are one
    definition (the same unnormalised integral of the same spline of the table, by the same
    quadrature). Then, from that optimum in both tools, the effort |tau|^3 divided by the center
    of mass's displacement (MocoControlGoal exponent 3, divide_by_displacement): the same again."""
    problem = pendulum_tracking(st.objectives.TorqueSquared(integral=True, weight=0.01))
    nodes = 2 * MOCO["intervals"] + 1
    guess = st.Guess(q=np.zeros((2, nodes)), dt=1.0 / (nodes - 1))
    first = st.solve(problem, guess, {"tol": 1e-12}, progress=False, compiled=False, check_discretisation=False)
    same_optimum(first, MOCO)
    problem = pendulum_tracking(st.objectives.TorqueEffort(exponent=3, divide_by_displacement=True, weight=0.01))
    guess = st.Guess(q=first.q.T, v=first.v.T, dt=1.0 / (nodes - 1))
    second = st.solve(problem, guess, {"tol": 1e-12}, progress=False, compiled=False, check_discretisation=False)
    same_optimum(second, MOCO["effort_exponent"])


def test_state_tracking_refusals_are_one_line(tmp_path, gait, problem):
    file = str(quadratic_table(tmp_path))
    q, v = quadratic_motion(gait)
    nodes = numeric_nodes(q, v, np.zeros_like(v), 0.4)
    with pytest.raises(st.ProblemError, match=r"^state_tracking: .*quadratic\.sto: columns "
                                              r"/forceset/soleus_r/activation name no coordinate of .*allow_unused"):
        term(st.objectives.StateTracking(file=file), problem, nodes)
    with pytest.raises(st.ProblemError, match=r"^state_tracking: weight for 'knee_angle_r', which is not a tracked "
                                              r"state; tracked: pelvis_tilt, hip_flexion_r, pelvis_tx$"):
        term(st.objectives.StateTracking(file=file, allow_unused=True, weights={"knee_angle_r": 1}), problem, nodes)
    with pytest.raises(st.ProblemError, match=r"^state_tracking: speeds must be one of table, derivative, none, "
                                              r"got 'both'$"):
        st.objectives.StateTracking(file=file, speeds="both")
    with pytest.raises(st.ProblemError, match=r"^state_tracking: give the reference table as file"):
        st.objectives.StateTracking()
    with pytest.raises(st.ProblemError, match=r"^state_tracking: lowpass must be a cutoff frequency >= 0"):
        st.objectives.StateTracking(file=file, lowpass=-6)
    with pytest.raises(st.ProblemError, match=r"^state_tracking: .*missing\.sto: no such file$"):
        term(st.objectives.StateTracking(file=str(tmp_path / "missing.sto")), problem, nodes)


def test_joint_tracking_reads_sto_tables_too(tmp_path, gait, problem):
    """The older `tracking` objective reads .sto tables as .mot ones (columns named as joints): a
    reference of hip_flexion_r at even times tracks itself to 0, and shifted by c costs c^2 T."""
    times = np.linspace(0.0, 0.4, 9)
    path = write_table(tmp_path / "hip.sto", Table(times, ("hip_flexion_r",), np.sin(times)[:, None]))
    q = np.zeros((gait.nq, times.size))
    q[gait.configuration_index("hip_flexion_r")] = np.sin(times)
    nodes = numeric_nodes(q, np.zeros_like(q), np.zeros_like(q), 0.4)
    tracking = st.objectives.Tracking(joints=["hip_flexion_r"], file=str(path))
    assert term(tracking, problem, nodes) == pytest.approx(0.0, abs=1e-20)
    q[gait.configuration_index("hip_flexion_r")] += 0.1
    assert term(tracking, problem, numeric_nodes(q, 0 * q, 0 * q, 0.4)) == pytest.approx(0.1**2 * 0.4, rel=1e-12)


# --- effort and speed -----------------------------------------------------------------------------
def test_torque_effort_with_an_exponent_and_per_distance(gait, problem):
    """Constant torques c_j over T: int sum_j w_j |c_j|^p dt = T sum_j w_j |c_j|^p (odd p: the
    absolute value); a pure translation of the body by d along x moves the center of mass by d,
    so divide_by_displacement divides by d; divide_by_duration by T."""
    n, duration, d = 11, 0.5, 0.6
    q = np.zeros((gait.nq, n))
    q[gait.configuration_index("pelvis_tx")] = np.linspace(0.0, d, n)
    q[gait.configuration_index("pelvis_ty")] = 0.9
    tau = np.zeros((gait.nv, n))
    tau[gait.velocity_index("hip_flexion_r")] = -2.0
    tau[gait.velocity_index("lumbar")] = 1.5
    nodes = numeric_nodes(q, np.zeros_like(tau), tau, duration)
    for p in (2, 3, 4):
        plain = duration * (4.0 * 2.0**p + 1.5**p)
        module = st.objectives.TorqueEffort(exponent=p, weights={"hip_flexion_r": 4.0}, weight=0.5)
        assert term(module, problem, nodes) == pytest.approx(0.5 * plain, rel=1e-12)
        per_distance = st.objectives.TorqueEffort(exponent=p, weights={"hip_flexion_r": 4.0},
                                                  divide_by_displacement=True, divide_by_duration=True)
        assert term(per_distance, problem, nodes) == pytest.approx(plain / d / duration, rel=1e-12)
    with pytest.raises(st.ProblemError, match=r"^torque_effort: exponent must be an integer >= 2, got 1\.5$"):
        st.objectives.TorqueEffort(exponent=1.5)


def test_average_speed_of_the_center_of_mass_and_of_a_coordinate(gait, problem):
    """A translation by d in T: the center of mass and pelvis_tx both advance by d, so the
    residual d - speed T (zero at speed d / T) for the distance (Moco's measure), the x advance and
    the coordinate; with the knee bent at the end the center of mass moves by an amount
    Pinocchio gives: its distance |com(T) - com(0)| and its x advance then differ, pelvis_tx not."""
    n, duration, d = 9, 0.5, 0.6
    q = np.zeros((gait.nq, n))
    q[gait.configuration_index("pelvis_tx")] = np.linspace(0.0, d, n)
    zeros = np.zeros((gait.nv, n))
    nodes = numeric_nodes(q, zeros, zeros, duration)
    for module in (st.constraints.AverageSpeed(speed=1.2), st.constraints.AverageSpeed(speed=1.2, axis="x"),
                   st.constraints.AverageSpeed(speed=1.2, joint="pelvis_tx")):
        assert constraint(module, problem, nodes) == pytest.approx([d - 1.2 * duration], abs=1e-14)
    q[gait.configuration_index("knee_angle_r"), -1] = -0.8
    nodes = numeric_nodes(q, zeros, zeros, duration)
    data = gait.pinocchio.createData()  # the center of mass by Pinocchio's numeric algorithm
    moved = pin.centerOfMass(gait.pinocchio, data, q[:, -1]) - pin.centerOfMass(gait.pinocchio, data, q[:, 0])
    assert abs(moved[1]) > 1e-3  # the bent knee lifts the center of mass: distance and x advance differ
    assert constraint(st.constraints.AverageSpeed(speed=1.2), problem, nodes) == pytest.approx(
        [np.linalg.norm(moved) - 1.2 * duration], abs=1e-14)
    assert constraint(st.constraints.AverageSpeed(speed=1.2, axis="x"), problem, nodes) == pytest.approx(
        [moved[0] - 1.2 * duration], abs=1e-14)
    assert constraint(st.constraints.AverageSpeed(speed=1.2, joint="pelvis_tx"), problem, nodes) == pytest.approx(
        [d - 1.2 * duration], abs=1e-14)
    with pytest.raises(st.ProblemError, match=r"^average_speed: axis must be one of distance, x, y, z, got 'w'$"):
        st.constraints.AverageSpeed(speed=1.0, axis="w")


# --- mirror periodicity ---------------------------------------------------------------------------
def test_the_mirror_map_of_2d_gait_swaps_the_legs_in_the_xy_plane(gait):
    """OpenSim models have y up: the sagittal plane is x-y (gravity in it), the legs' coordinates
    pair by their _l/_r names with sign +1 (rotations about z map to rotations about z), the pelvis
    and lumbar map to themselves."""
    mirror = st.model.mirror_map(gait)
    assert mirror.plane == "xy"
    assert mirror.joint_pairs == (("ankle_angle_l", "ankle_angle_r"), ("hip_flexion_l", "hip_flexion_r"),
                                  ("knee_angle_l", "knee_angle_r"))
    assert set(mirror.q_sign) == {1.0} and mirror.forward_index == gait.configuration_index("pelvis_tx")


def test_a_solved_mirror_periodic_half_stride_maps_its_end_onto_its_start(gait):
    """Torque-driven 2D_gait (every coordinate actuated, as Moco's residuals would be) tracking the
    filtered reference coordinates and their derivatives, with Periodicity("mirror", exclude =
    pelvis_tx): at the solution each leg ends where the other began, by name (hip, knee, ankle),
    the pelvis's tilt and height and the lumbar end where they began, every speed too (pelvis_tx's
    included), while pelvis_tx itself advances (about 0.6 m). IPOPT's tol 1e-8 on states of order 1:
    1e-7."""
    n = 13
    problem = st.Problem(
        model=gait, transcription=st.transcriptions.Trapezoidal(nodes=n), name="gait2d torque tracking",
        constraints=[st.constraints.Duration(DURATION, DURATION),
                     st.constraints.Periodicity("mirror", exclude=["pelvis_tx"])],
        objectives=[st.objectives.StateTracking(file=str(COORDINATES), lowpass=6, speeds="derivative", weight=10.0),
                    st.objectives.TorqueEffort(exponent=2, weight=1e-4)])
    from spacetime.tables import model_columns, natural_spline

    data = model_columns(read_table(COORDINATES), gait)
    guess_q = natural_spline(data.times, np.column_stack([data.q[j] for j in gait.joint_names]),
                             np.linspace(0, DURATION, n)).T
    solution = st.solve(problem, st.Guess(q=guess_q, dt=DURATION / (n - 1)), {"tol": 1e-8}, progress=False,
                        compiled=False, check_discretisation=False)
    assert solution.success, solution.status
    first, last, v0, v1 = solution.q[0], solution.q[-1], solution.v[0], solution.v[-1]
    index = gait.configuration_index
    for left, right in (("hip_flexion_l", "hip_flexion_r"), ("knee_angle_l", "knee_angle_r"),
                        ("ankle_angle_l", "ankle_angle_r")):
        assert last[index(left)] == pytest.approx(first[index(right)], abs=1e-7)
        assert last[index(right)] == pytest.approx(first[index(left)], abs=1e-7)
        assert v1[index(left)] == pytest.approx(v0[index(right)], abs=1e-7)
    for same in ("pelvis_tilt", "pelvis_ty", "lumbar", "pelvis_tx"):
        assert v1[index(same)] == pytest.approx(v0[index(same)], abs=1e-7)
        if same != "pelvis_tx":
            assert last[index(same)] == pytest.approx(first[index(same)], abs=1e-7)
    assert 0.4 < last[index("pelvis_tx")] - first[index("pelvis_tx")] < 0.8


def test_the_half_stride_symmetry_and_average_speed_reach_mocos_optimum():
    """tests/data/tables/legs.osim (a pelvis on a horizontal slider, legs on hips mirrored across
    x-y), a torque per coordinate, over 0.5 s: tracking a table (weights 0.5, 1, 2), 0.01 times the
    integral of squared torques, example2DWalking's symmetry pairs (MocoPeriodicityGoal: each _r
    state starts where its _l partner ends and the reverse, pelvis_tx's value left out, its speed
    in) and MocoAverageSpeedGoal at 1 m/s, Hermite-Simpson on 20 intervals with free midpoint
    torques, solved by Moco 4.6 (tests/data/tables/moco_gait_symmetry.py) and here with
    Periodicity("mirror", exclude=["pelvis_tx"]) and AverageSpeed(1.0) from a standing guess:
    the same optimum, objective to 1e-10 relative (found: ~1e-14) and states to 1e-6 (found:
    ~2e-8, the tolerances)."""
    reference = json.loads((DATA / "moco_gait_symmetry.reference.json").read_text())
    model = st.Model.from_osim(DATA / "legs.osim")
    n, duration = reference["intervals"] + 1, reference["duration"]
    problem = st.Problem(
        model=model, transcription=st.transcriptions.HermiteSimpson(nodes=n),
        constraints=[st.constraints.Duration(duration, duration),
                     st.constraints.Periodicity("mirror", exclude=["pelvis_tx"]),
                     st.constraints.AverageSpeed(speed=reference["speed"])],
        objectives=[st.objectives.StateTracking(file=str(DATA / "legs_reference.sto"),
                                                weights={"pelvis_tx": 0.5, "hip_flexion_r": 2.0}),
                    st.objectives.TorqueSquared(integral=True, weight=0.01)])
    nodes = 2 * n - 1
    q = np.zeros((model.nq, nodes))
    q[model.configuration_index("pelvis_tx")] = np.linspace(0.0, 0.5, nodes)
    solution = st.solve(problem, st.Guess(q=q, dt=duration / (nodes - 1)), {"tol": 1e-12}, progress=False,
                        compiled=False, check_discretisation=False)
    assert solution.success, solution.status
    assert solution.objective == pytest.approx(reference["objective"], rel=1e-10)
    for name in model.joint_names:
        np.testing.assert_allclose(solution.q[:, model.configuration_index(name)], reference["q"][name], atol=1e-6)
        np.testing.assert_allclose(solution.v[:, model.velocity_index(name)], reference["v"][name], atol=1e-6)


def test_periodicity_exclude_names_joints(gait):
    problem = st.Problem(model=gait, transcription=st.transcriptions.Trapezoidal(nodes=5),
                         constraints=[st.constraints.Periodicity("mirror", exclude=["pelvis_x"])],
                         objectives=[st.objectives.TorqueSquared()])
    with pytest.raises(st.ProblemError, match=r"periodicity: exclude names \['pelvis_x'\], not joints of .*2D_gait\.osim; "
                                              r"joints: pelvis_tx, pelvis_ty"):
        problem.build(st.Guess(q=np.zeros((gait.nq, 5)), dt=0.1))
    with pytest.raises(st.ProblemError, match=r"^periodicity: exclude must be a list of joint names, got 'pelvis_tx'$"):
        st.constraints.Periodicity("mirror", exclude="pelvis_tx")


# --- problem files --------------------------------------------------------------------------------
def test_the_gait_terms_from_problem_file_tables_and_in_the_schema():
    """Problem files name the terms by table ([[objectives]] module = "state_tracking", ...); the
    JSON Schema (`spacetime schema`) lists their keys."""
    import spacetime.problem.constraints  # noqa: F401  (registers the modules, as a problem file's loader does)
    import spacetime.problem.objectives  # noqa: F401
    from spacetime.problem.modules import create
    from spacetime.problem_files.json_schema import problem_file_schema

    tracking = create({"module": "state_tracking", "file": "x.sto", "lowpass": 6.0, "speeds": "derivative",
                       "allow_unused": True, "weights": {"pelvis_tx": 0.5}}, "objective")
    assert (tracking.lowpass, tracking.speeds, tracking.weights) == (6.0, "derivative", {"pelvis_tx": 0.5})
    effort = create({"module": "torque_effort", "exponent": 3, "divide_by_displacement": True}, "objective")
    assert (effort.exponent, effort.divide_by_displacement) == (3, True)
    speed = create({"module": "average_speed", "speed": 1.2}, "constraint")
    assert speed.speed == 1.2
    periodicity = create({"module": "periodicity", "transition": "mirror", "exclude": ["pelvis_tx"]}, "constraint")
    assert periodicity.exclude == ["pelvis_tx"]
    with pytest.raises(st.ProblemError, match=r"torque_effort.*exponent"):
        create({"module": "torque_effort", "exponent": "3"}, "objective")
    text = str(problem_file_schema())
    for key in ("state_tracking", "torque_effort", "average_speed", "divide_by_displacement", "allow_unused",
                "exclude", "scale_weights_with_range"):
        assert f"'{key}'" in text, key


def test_a_problem_file_with_the_gait_terms_is_the_python_problem(tmp_path):
    """A problem file naming state_tracking (its table beside the file, by a relative path),
    torque_effort, average_speed and periodicity with exclude builds the same NLP as the Python
    modules: the same objective and constraints at the guess (1e-12, the same expressions)."""
    from spacetime.problem_files.loader import load_problem

    urdf = pathlib.Path(__file__).resolve().parent.parent / "models" / "compass_walker.urdf"
    times = np.linspace(0.0, 0.6, 13)
    write_table(tmp_path / "reference.sto", Table(times, ("root_joint", "hip_joint"),
                                                   np.column_stack([0.2 - 0.5 * times, np.sin(3 * times)])))
    (tmp_path / "problem.toml").write_text(f"""
name = "gait terms"

[model]
urdf = "{urdf}"
root = "revolute-y"

[transcription]
name = "trapezoidal"
nodes = 9

[guess]
name = "linear_configuration"
initial = [0.2, -0.4]
final = [-0.2, 0.4]
duration = 0.5

[[constraints]]
module = "duration"
lower = 0.5
upper = 0.5

[[constraints]]
module = "periodicity"
exclude = ["root_joint"]

[[constraints]]
module = "average_speed"
joint = "root_joint"
speed = -0.8

[[objectives]]
module = "state_tracking"
file = "reference.sto"
speeds = "derivative"
weights = {{ hip_joint = 2.0 }}

[[objectives]]
module = "torque_effort"
exponent = 3
divide_by_duration = true
""")
    problem, guess, _, _ = load_problem(tmp_path / "problem.toml")
    python = st.Problem(
        model=st.Model.from_urdf(urdf, root="revolute-y"), transcription=st.transcriptions.Trapezoidal(9),
        constraints=[st.constraints.Duration(0.5, 0.5), st.constraints.Periodicity(exclude=["root_joint"]),
                     st.constraints.AverageSpeed(joint="root_joint", speed=-0.8)],
        objectives=[st.objectives.StateTracking(file=str(tmp_path / "reference.sto"), speeds="derivative",
                                                weights={"hip_joint": 2.0}),
                    st.objectives.TorqueEffort(exponent=3, divide_by_duration=True)])
    values = []
    for p in (problem, python):
        nlp, _ = p.build(guess)
        f, g = casadi.Function("at_guess", [nlp.x], [nlp.f, nlp.g])(nlp.x0)
        values.append((float(f), np.array(g).ravel(), [(b.module, b.rows) for b in nlp.blocks]))
    assert values[0][2] == values[1][2]
    assert values[0][0] == pytest.approx(values[1][0], rel=1e-12) and values[0][0] > 0
    np.testing.assert_allclose(values[0][1], values[1][1], rtol=1e-12, atol=1e-12)
    assert any(module.startswith("average_speed") for module, _ in values[0][2])
