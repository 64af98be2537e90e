"""Smooth contacts as a force element in a transcribed problem (spacetime.problem.forces.SmoothContacts):
a ball dropped on the floor settles at the static indentation of the Hertz law, written here in closed
form, and the element's quantities and refusals."""

import math

import casadi
import numpy as np
import pytest
from scipy.optimize import brentq

import spacetime as st
from spacetime.model.smooth_contact import ContactHalfSpace, ContactSphere, SmoothContact, SmoothContactParameters
from spacetime.problem.forces import SmoothContacts
from spacetime.transcriptions import Trapezoidal

MASS, RADIUS, G = 2.0, 0.05, 9.81
# the ball on a vertical slider: q is the height of its centre above the floor
DROP = f"""<?xml version="1.0"?>
<robot name="drop"><link name="base"/>
  <link name="ball"><inertial><origin xyz="0 0 0"/><mass value="{MASS}"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <joint name="height" type="prismatic"><parent link="base"/><child link="ball"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="100" velocity="100"/></joint>
</robot>"""
# stiff enough that the smoothing's terms are small at the static indentation (about 3.3 mm):
# cf = 1e-10 m^2 changes d^2 by 1e-5 relative and tanh(3000 d) is one to 1e-8
STIFFNESS, DISSIPATION, CF, BD = 1e6, 2.0, 1e-10, 3000.0
PARAMETERS = SmoothContactParameters(stiffness=STIFFNESS, dissipation=DISSIPATION, static_friction=0.8,
                                     dynamic_friction=0.8, viscous_friction=0.5, transition_velocity=0.2,
                                     constant_contact_force=CF, hertz_smoothing=BD)


def element() -> SmoothContacts:
    sphere = ContactSphere("ball", "ball", RADIUS)
    return SmoothContacts("contacts", [SmoothContact("ball", sphere, ContactHalfSpace.floor(), PARAMETERS)])


def test_dropped_ball_settles_at_the_static_hertz_indentation():
    """Released at rest 5 mm above the floor, the ball falls, bounces (Hunt-Crossley dissipation,
    damping ratio about 0.2 at the equilibrium) and settles within the 1.5 s: its final indentation
    d solves m g = 4/3 E* sqrt(R) (d^2 + cf)^(3/4) (1 + tanh(bd d))/2, E* = E / 2^(3/2), the smoothed
    Hertz law written out here (root by brentq), to 1e-6 relative (the NLP's tolerance; the static
    state is a fixed point of the trapezoidal scheme, so no discretisation error), and Hertz's own
    closed form d = (3 m g / (4 E* sqrt(R)))^(2/3) to 1e-4 (the smoothing's size, see PARAMETERS).
    The element's force quantity at the end carries the weight."""
    model = st.Model.from_urdf(DROP, root="fixed")
    model.gravity = [0.0, 0.0, -G]
    duration, start = 1.5, RADIUS + 0.005
    problem = st.Problem(model=model, transcription=Trapezoidal(300), actuated=[], forces=[element()],
                         constraints=[st.constraints.Duration(duration, duration),
                                      st.constraints.FixedState("initial", q=[start], v=[0.0])],
                         objectives=[st.objectives.TorqueSquared()], name="drop")
    guess = st.problem.linear_configuration_guess(problem, [start], [RADIUS - 0.003], duration)
    solution = st.solvers.solve(problem, guess, progress=False, check_discretisation=False)
    assert solution.success
    effective = STIFFNESS / 2 ** 1.5
    smoothed = lambda d: 4 / 3 * effective * math.sqrt(RADIUS) * (d * d + CF) ** 0.75 * (1 + math.tanh(BD * d)) / 2
    static = brentq(lambda d: smoothed(d) - MASS * G, 1e-4, 0.02, xtol=1e-15, rtol=1e-15)
    hertz = (3 * MASS * G / (4 * effective * math.sqrt(RADIUS))) ** (2 / 3)
    final = RADIUS - solution.q[-1, 0]
    assert final == pytest.approx(static, rel=1e-6)
    assert final == pytest.approx(hertz, rel=1e-4)
    assert abs(solution.v[-1, 0]) < 1e-6
    assert solution.q[:, 0].min() < RADIUS - static  # it went deeper on the way in: it did bounce
    forces = dict(element().quantities(model))
    force = np.asarray(forces["ball/force"](solution.q[-1], solution.v[-1], np.zeros(0), np.zeros(0))).ravel()
    assert force == pytest.approx([0.0, 0.0, MASS * G], rel=1e-6, abs=1e-9)


def test_quantities_of_an_osim_model():
    """From 2D_gait.osim: the element has no states or controls, its tau is the contact set's
    generalized forces, and its quantities name each contact and each foot (checked at a state
    against SmoothContactSet's own Functions)."""
    path = st.model.models_folder() / "opensim" / "2D_gait.osim"
    contacts = SmoothContacts.from_osim(path)
    model = st.Model.from_osim(path)
    assert contacts.states(model) == [] and contacts.controls(model) == []
    quantities = contacts.quantities(model)
    assert {"contactHeel_r/force", "contactFront_l/indentation", "calcn_r/ground_reaction_force",
            "calcn_l/ground_reaction_moment", "calcn_r/center_of_pressure"} <= set(quantities)
    q = model.pinocchio.referenceConfigurations["default"].copy()
    q[model.configuration_index("pelvis_ty")] = -0.9
    v = np.linspace(-0.5, 0.5, model.nv)
    reference = st.model.SmoothContactSet.from_osim(path)
    xdot, tau = contacts.dynamics(model)(q, v, np.zeros(0), np.zeros(0))
    assert xdot.shape == (0, 1)
    np.testing.assert_array_equal(np.asarray(tau), np.asarray(reference.generalized_forces(q, v)))
    np.testing.assert_array_equal(np.asarray(quantities["calcn_r/ground_reaction_force"](q, v, [], [])),
                                  np.asarray(reference.body_force("calcn_r")(q, v)[0]))
    assert float(quantities["calcn_r/ground_reaction_force"](q, v, [], [])[1]) > 100  # the feet are in the floor


def test_refusals_name_the_element():
    with pytest.raises(st.errors.ProblemError, match=r"force element 'c': contacts must be a non-empty list of "
                       r"SmoothContact objects"):
        SmoothContacts("c", [])
    model = st.Model.from_urdf(DROP, root="fixed")
    wrong = SmoothContacts("c", [SmoothContact("s", ContactSphere("s", "foot", 0.1), ContactHalfSpace.floor())])
    with pytest.raises(st.errors.ProblemError, match=r"force element 'c': .*smooth contact 's': its sphere is on frame "
                       r"'foot', which the model does not have"):
        wrong.dynamics(model)


def test_the_gait_model_stands_on_its_contacts():
    """2D_gait.osim with its four smooth contacts and torques at its seven joints (the pelvis
    unactuated), held still at both ends of 0.5 s and minimizing the torques, finds a standing
    posture (it needs next to no torque: the segments balance over the feet). At every node Newton's
    laws with nothing moving say the floor carries the weight, sum of vertical contact forces = m g
    (to 1e-9 relative; the solver's tolerance) with no net horizontal force, and the centre of
    pressure of both feet is straight below the centre of mass (the contact wrench passes through it)."""
    path = st.model.models_folder() / "opensim" / "2D_gait.osim"
    gait = st.Model.from_osim(path)
    actuated = [name for name in gait.joint_names if not name.startswith("pelvis")]
    start = gait.pinocchio.referenceConfigurations["default"].copy()
    start[gait.configuration_index("pelvis_ty")] = -0.9
    still = np.zeros(gait.nv)
    problem = st.Problem(model=gait, transcription=Trapezoidal(10), forces=[SmoothContacts.from_osim(path)],
                         actuated=actuated,
                         constraints=[st.constraints.Duration(0.5, 0.5), st.constraints.FixedState("initial", v=still),
                                      st.constraints.FixedState("final", v=still)],
                         objectives=[st.objectives.TorqueSquared()], name="stand")
    guess = st.problem.linear_configuration_guess(problem, start, start, 0.5)
    solution = st.solvers.solve(problem, guess, progress=False, check_discretisation=False)
    assert solution.success
    contacts = st.model.SmoothContactSet.from_osim(path, gait)
    feet = contacts.group_force(contacts.names)
    weight = 62.0 * 9.80665  # the model's mass (tests/test_osim.py) and OpenSim's gravity
    for q, v in zip(solution.q, solution.v):
        force, _, centre = (np.asarray(x).ravel() for x in feet(q, v))
        assert force[1] == pytest.approx(weight, rel=1e-9)
        assert abs(force[0]) < 1e-9 * weight
        com = np.asarray(gait.center_of_mass(q, v)[0]).ravel()
        assert centre[0] == pytest.approx(com[0], abs=1e-9)
