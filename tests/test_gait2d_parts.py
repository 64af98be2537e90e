"""The parts that Moco's example2DWalking problems need beyond muscles and contacts: contact-force
tracking (Moco's MocoContactTrackingGoal), a control-driven coordinate actuator (OpenSim's
CoordinateActuator), periodicity of controls, and Hermite-Simpson with controls interpolated at the
midpoints (Moco's default).

Values at known motions are computed by handing a module numeric node quantities and evaluating
what it adds, against closed forms written here: the reference forces are linear in time, which
the interpolating natural quintic spline reproduces exactly (its third and fourth derivatives vanish
at the ends, as a line's do), and Simpson's rule integrates their squares (quadratics) exactly.
"""

import math
import pathlib

import casadi
import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from spacetime.errors import ProblemError
from spacetime.model.smooth_contact import SmoothContactSet
from spacetime.nlp.nlp import NLP
from spacetime.problem.forces import CoordinateActuator, SmoothContacts
from spacetime.transcriptions import Nodes
from spacetime.transcriptions.hermite_simpson import simpson_weights

OPENSIM = pathlib.Path(__file__).resolve().parent.parent / "models" / "opensim"
GAIT = OPENSIM / "2D_gait.osim"
FEET = {"Right_GRF": ["contactHeel_r", "contactFront_r"], "Left_GRF": ["contactHeel_l", "contactFront_l"]}
G = 9.80665  # OpenSim's default gravity, 2D_gait's
MASS = 62.0  # 2D_gait's total mass (kg), the sum of its bodies' masses in the file


@pytest.fixture(scope="module")
def gait():
    return st.Model.from_osim(GAIT)


@pytest.fixture(scope="module")
def contacts():
    return SmoothContacts.from_osim(GAIT)


def loads_file(folder: pathlib.Path, times, right, left, body_r="calcn_r", frame="ground") -> pathlib.Path:
    """An ExternalLoads .xml with its .sto: forces (n, 3) per foot at `times`."""
    labels = ["time"] + [f"ground_force_{side}_v{axis}" for side in "rl" for axis in "xyz"]
    rows = np.column_stack([times, right, left])
    lines = ["version=1", f"nRows={rows.shape[0]}", f"nColumns={rows.shape[1]}", "inDegrees=no", "endheader",
             "\t".join(labels)] + ["\t".join(f"{x:.17g}" for x in row) for row in rows]
    (folder / "grf.sto").write_text("\n".join(lines) + "\n", encoding="utf-8")
    forces = "".join(f"""<ExternalForce name="{name}"><applied_to_body>{body}</applied_to_body>
        <force_expressed_in_body>{frame}</force_expressed_in_body><point_expressed_in_body>ground</point_expressed_in_body>
        <force_identifier>ground_force_{side}_v</force_identifier></ExternalForce>"""
                     for name, body, side in (("Right_GRF", body_r, "r"), ("Left_GRF", "calcn_l", "l")))
    xml = folder / "grf.xml"
    xml.write_text(f"""<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="30000"><ExternalLoads name="grf"><objects>{forces}</objects>
<datafile>grf.sto</datafile></ExternalLoads></OpenSimDocument>""", encoding="utf-8")
    return xml


def problem_with(gait, contacts, objective):
    return st.Problem(model=gait, forces=[contacts], actuated=[], objectives=[objective],
                      transcription=st.transcriptions.HermiteSimpson(5))


def hermite_simpson_nodes(gait, contacts, q, duration):
    """Numeric Nodes of a still pose q (nq,) over `duration`: 5 mesh points, 9 nodes, Simpson's weights."""
    n = 9
    Q, V = np.repeat(q[:, None], n, axis=1), np.zeros((gait.nv, n))
    quantities = contacts.quantities(gait)
    return Nodes(q=casadi.DM(Q), v=casadi.DM(V), a=casadi.DM.zeros(gait.nv, n), tau=casadi.DM.zeros(gait.nv, n),
                 dt=casadi.DM(duration / (n - 1)), n=n, dynamics_nodes=tuple(range(n)),
                 weights=tuple(simpson_weights(np.linspace(0, 1, 5))), x=casadi.DM(0, n), u=casadi.DM(0, n),
                 quantities=quantities)


def term(module, problem, nodes):
    nlp = NLP()
    module.add(problem, nodes, nlp)
    (_, expression), = nlp.objective_terms
    return float(casadi.evalf(expression))


def pose(gait, height):
    q = np.zeros(gait.nq)
    q[gait.configuration_index("pelvis_ty")] = height
    return q


def test_contact_tracking_of_linear_forces_off_the_ground_is_their_integral_over_m_g(tmp_path, gait, contacts):
    """Feet in the air (pelvis at 2 m): the model's force is zero, so the term is the integral of
    the reference's projected squared norm over m g. Reference forces a + b t, linear: the spline
    reproduces them and Simpson's rule integrates their squares exactly, so the closed form
    int_0^T |a + b t|^2 dt = |a|^2 T + a.b T^2 + |b|^2 T^3 / 3 holds to rounding (1e-12 relative)."""
    T = 0.4
    times = np.linspace(0, 0.5, 11)
    a_r, b_r, a_l, b_l = np.array([30., 500., 7.]), np.array([-100., 800., 3.]), np.array([-20., 300., 2.]), \
        np.array([60., -400., -5.])
    xml = loads_file(tmp_path, times, a_r + np.outer(times, b_r), a_l + np.outer(times, b_l))
    nodes = hermite_simpson_nodes(gait, contacts, pose(gait, 2.0), T)

    def closed(a, b, keep):
        a, b = a * keep, b * keep
        return a @ a * T + a @ b * T**2 + b @ b * T**3 / 3

    for projection, vector, keep in (("none", None, np.ones(3)), ("plane", [0, 0, 1], np.array([1., 1., 0.])),
                                     ("vector", [0, 2, 0], np.array([0., 1., 0.]))):
        module = st.objectives.ContactForceTracking(file=str(xml), groups=FEET, projection=projection,
                                                   projection_vector=vector, weight=2.0)
        expected = 2.0 * (closed(a_r, b_r, keep) + closed(a_l, b_l, keep)) / (MASS * G)
        assert term(module, problem_with(gait, contacts, module), nodes) == pytest.approx(expected, rel=1e-12)


def test_contact_tracking_in_contact_compares_the_summed_sphere_forces(tmp_path, gait, contacts):
    """Feet pressed into the floor (pelvis low, still): the model force of a group is the sum of
    its spheres' forces from the contact law itself (SmoothContactSet.contact_function), and a
    constant reference c gives |P (F - c)|^2 T / (m g) per group; with the ExternalForce applied
    to "ground" (the half-space's body) the force compared is the one on the floor, -F."""
    T = 0.3
    q = pose(gait, 0.92)
    contact_set = SmoothContactSet.from_osim(GAIT, gait)
    force = {name: np.array(contact_set.contact_function(name)(q, np.zeros(gait.nv))[0]).ravel()
             for name in contact_set.names}
    F = {group: sum(force[name] for name in names) for group, names in FEET.items()}
    assert F["Right_GRF"][1] > 10 and F["Left_GRF"][1] > 10  # both feet loaded: the check is not of zeros
    c_r, c_l = np.array([20., 400., 0.]), np.array([-10., 350., 0.])
    times = np.linspace(0, 0.5, 6)
    nodes = hermite_simpson_nodes(gait, contacts, q, T)
    keep = np.array([1., 1., 0.])
    for body, sign in (("calcn_r", 1.0), ("ground", -1.0)):
        folder = tmp_path / body
        folder.mkdir()
        xml = loads_file(folder, times, np.tile(c_r, (6, 1)), np.tile(c_l, (6, 1)), body_r=body)
        module = st.objectives.ContactForceTracking(file=str(xml), groups=FEET, projection="plane",
                                                   projection_vector=[0, 0, 1])
        expected = (np.sum(((sign * F["Right_GRF"] - c_r) * keep) ** 2)
                    + np.sum(((F["Left_GRF"] - c_l) * keep) ** 2)) * T / (MASS * G)
        assert term(module, problem_with(gait, contacts, module), nodes) == pytest.approx(expected, rel=1e-10)


def test_total_mass_and_gravity_of_2d_gait_are_the_files(gait):
    """The denominator m g: 2D_gait's bodies sum to 62 kg and OpenSim's default gravity is 9.80665
    m/s^2 (the denominator the module uses comes from Pinocchio's model)."""
    module = st.objectives.ContactForceTracking(file=str(OPENSIM / "referenceGRF.xml"), groups=FEET)
    problem = st.Problem(model=gait, objectives=[module])
    assert module.weight_of_model(problem) == pytest.approx(MASS * G, rel=1e-12)
    assert pin.computeTotalMass(gait.pinocchio) == pytest.approx(MASS, rel=1e-12)


def test_contact_tracking_refusals_are_one_line(tmp_path, gait, contacts):
    """Each mistake a user can make is refused in one line naming the key and the choices."""
    xml = str(OPENSIM / "referenceGRF.xml")
    cases = [
        (dict(file="", groups=FEET), "give the ExternalLoads file"),
        (dict(file=xml, groups={}), "groups must map ExternalForce names"),
        (dict(file=xml, groups={"Right_GRF": []}), "groups must map ExternalForce names"),
        (dict(file=xml, groups=FEET, projection="sideways"), "projection must be one of none, vector, plane"),
        (dict(file=xml, groups=FEET, projection="plane"), "needs projection_vector"),
        (dict(file=xml, groups=FEET, projection="plane", projection_vector=[0, 0, 0]), "needs projection_vector"),
    ]
    for parameters, words in cases:
        with pytest.raises(ProblemError, match=words) as raised:
            st.objectives.ContactForceTracking(**parameters)
        assert "\n" not in str(raised.value)
    nodes = hermite_simpson_nodes(gait, contacts, pose(gait, 2.0), 0.4)
    for groups, words in (({"Middle_GRF": ["contactHeel_r"]}, "has no ExternalForce 'Middle_GRF'; it has Right_GRF, Left_GRF"),
                          ({"Right_GRF": ["contactToe_r"]}, "'contactToe_r', which is not a smooth contact"),
                          ({"Right_GRF": ["contactHeel_l"]}, "applied to 'calcn_r', but contact 'contactHeel_l' has "
                                                              "its sphere on 'calcn_l'")):
        module = st.objectives.ContactForceTracking(file=xml, groups=groups)
        with pytest.raises(ProblemError, match=words) as raised:
            term(module, problem_with(gait, contacts, module), nodes)
        assert "\n" not in str(raised.value)
    module = st.objectives.ContactForceTracking(file=xml, groups=FEET)
    with pytest.raises(ProblemError, match="no smooth contacts"):
        term(module, st.Problem(model=gait, objectives=[module]), nodes)
    rotated = loads_file(tmp_path, np.linspace(0, 1, 4), np.zeros((4, 3)), np.zeros((4, 3)), frame="pelvis")
    module = st.objectives.ContactForceTracking(file=str(rotated), groups=FEET)
    with pytest.raises(ProblemError, match="expressed in 'pelvis'; only forces expressed in ground"):
        term(module, problem_with(gait, contacts, module), nodes)
    assert st.problem.modules.MODULES.resolve("contact_force_tracking") is st.objectives.ContactForceTracking


def test_a_coordinate_actuator_applies_optimal_force_times_its_control(gait):
    """tau = optimal_force * u on its joint's row and zero elsewhere; its control is bounded as
    given and guessed at the bounds' middle; bad parameters are refused in one line."""
    actuator = CoordinateActuator("lumbarAct", joint="lumbar", optimal_force=3.0, min_control=-150, max_control=50)
    q, v = np.zeros(gait.nq), np.zeros(gait.nv)
    xdot, tau = actuator.dynamics(gait)(q, v, casadi.DM(0, 1), 2.5)
    expected = np.zeros(gait.nv)
    expected[gait.velocity_index("lumbar")] = 7.5
    assert xdot.numel() == 0 and np.array(tau).ravel().tolist() == expected.tolist()
    assert actuator.controls(gait) == ["lumbarAct/control"]
    assert [b.tolist() for b in actuator.control_bounds(gait)] == [[-150.0], [50.0]]
    assert actuator.control_guess(gait).tolist() == [-50.0]
    assert float(actuator.quantities(gait)["lumbarAct/torque"](q, v, casadi.DM(0, 1), 2.0)) == 6.0
    for parameters, words in ((dict(optimal_force=0.0), "optimal_force must be a positive"),
                              (dict(min_control=1.0, max_control=0.0), "min_control 1.0 is above max_control"),
                              (dict(optimal_force=True), "optimal_force must be a number")):
        with pytest.raises(ProblemError, match=words):
            CoordinateActuator("a", joint="lumbar", **parameters)
    with pytest.raises(ProblemError, match="joint 'spine' is not a one-DoF joint"):
        CoordinateActuator("a", joint="spine").dynamics(gait)


def test_control_periodicity_and_interpolated_midpoint_controls(gait):
    """On a Hermite-Simpson problem with interpolate_controls, the controls are decisions at the
    mesh points only and each midpoint's is the mean of its interval's ends (the node-wise u the
    modules read); ControlPeriodicity holds u(end) = u(start). Evaluated at random mesh controls:
    exact to rounding."""
    actuator = CoordinateActuator("lumbarAct", joint="lumbar", min_control=-150, max_control=150)
    hip = CoordinateActuator("hipAct", joint="hip_flexion_r")
    mesh = 4
    n = 2 * mesh - 1
    problem = st.Problem(model=gait, forces=[actuator, hip], actuated=[],
                         transcription=st.transcriptions.HermiteSimpson(mesh, interpolate_controls=True),
                         constraints=[st.constraints.Duration(0.3, 0.3),
                                      st.constraints.ControlPeriodicity(pattern="lumbarAct/control")],
                         objectives=[st.objectives.ControlSquared()])
    rng = np.random.default_rng(3)
    u = rng.uniform(-1, 1, (2, n))
    guess = st.Guess(q=np.zeros((gait.nq, n)), dt=0.3 / (n - 1), u=u)
    nlp, nodes = problem.build(guess)
    (shape,) = [variable.shape for name, variable, *_ in nlp.variables if name == "u"]
    assert shape == (2, mesh)  # decisions at the mesh points only
    at_nodes = np.array(casadi.Function("u", [nlp.x], [nodes.u])(nlp.x0))
    assert np.array_equal(at_nodes[:, 0::2], u[:, 0::2])  # the guess's mesh-point controls
    assert np.allclose(at_nodes[:, 1::2], (u[:, 0:-1:2] + u[:, 2::2]) / 2, rtol=0, atol=1e-15)
    g = np.array(casadi.Function("g", [nlp.x], [nlp.g])(nlp.x0)).ravel()
    (block,) = [b for b in nlp.blocks if b.module == "control_periodicity(lumbarAct/control)"]
    assert g[block.start] == pytest.approx(u[0, -1] - u[0, 0], abs=1e-15)
    plain = st.Problem(model=gait, forces=[actuator], actuated=[], transcription=st.transcriptions.HermiteSimpson(mesh),
                       objectives=[st.objectives.ControlSquared()])
    plain_nlp, _ = plain.build(guess_for(gait, n))
    assert [v.shape for name, v, *_ in plain_nlp.variables if name == "u"] == [(1, n)]  # free midpoints
    with pytest.raises(ProblemError, match="interpolate_controls must be true or false"):
        st.transcriptions.HermiteSimpson(4, interpolate_controls="yes")
    with pytest.raises(ProblemError, match="pattern 'x' matches no force-element control"):
        st.Problem(model=gait, forces=[actuator], actuated=[], objectives=[st.objectives.ControlSquared()],
                   constraints=[st.constraints.ControlPeriodicity(pattern="x")]).build(guess_for(gait, 100))


def guess_for(gait, n):
    return st.Guess(q=np.zeros((gait.nq, n)), dt=0.3 / (n - 1))


def test_the_new_modules_from_problem_file_tables():
    """Problem files name the modules and give typed parameters: groups as a table of arrays of
    strings, projection_vector as three numbers; a wrong type is one line naming the key."""
    from spacetime.problem.modules import create

    xml = str(OPENSIM / "referenceGRF.xml")
    made = create({"module": "contact_force_tracking", "file": xml, "groups": FEET, "projection": "plane",
                   "projection_vector": [0, 0, 1], "weight": 2.0}, "objective")
    assert made == st.objectives.ContactForceTracking(file=xml, groups=FEET, projection="plane",
                                                      projection_vector=[0.0, 0.0, 1.0], weight=2.0)
    with pytest.raises(ProblemError, match=r"groups: must be a table of arrays of strings") as raised:
        create({"module": "contact_force_tracking", "file": xml, "groups": {"Right_GRF": "contactHeel_r"}}, "objective")
    assert "\n" not in str(raised.value)
    assert create({"module": "control_periodicity", "pattern": "lumbarAct/control"}, "constraint") == \
        st.constraints.ControlPeriodicity(pattern="lumbarAct/control")
