"""The flight invariants (spacetime.problem.flight) against Pinocchio's numerics and a rigid body's free
flight written here in closed form."""

import pathlib
from types import SimpleNamespace

import casadi
import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from spacetime.model.generators.jumper import crouch
from spacetime.problem import flight
from spacetime.problem.modules import create
from spacetime.nlp.nlp import NLP
from spacetime.transcriptions import Nodes

MODELS = pathlib.Path(__file__).resolve().parent.parent / "models"
G = 9.81


@pytest.fixture(scope="module")
def leg() -> st.Model:
    return st.Model.from_urdf(MODELS / "jumper.urdf", root="planar-xz")


@pytest.mark.parametrize("root", ["planar-xz", "free-flyer"])
def test_centroidal_angular_momentum_is_pinocchios(root):
    """The symbolic angular momentum about the centre of mass equals
    pinocchio.computeCentroidalMomentum's angular part at random states, in the plane and in space
    (round-off: 1e-10)."""
    model = st.Model.from_urdf(MODELS / "jumper.urdf", root=root)
    momentum = flight.centroidal_angular_momentum(model)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, v = model.random_state(rng, scale=2.0)
        _, _, expected = flight.pinocchio_flight_invariants(model, q[None], v[None])
        np.testing.assert_allclose(np.array(momentum(q, v)).ravel(), expected[0], atol=1e-10)


def _rigid_flight(leg, t, com0, com_velocity0, theta0, omega, alpha=0.0, g=G):
    """q, v of the leg flying with its joints locked in the crouch: the centre of mass on the
    parabola of gravity g from (com0, com_velocity0), the body turning at omega + alpha t about it.
    The base's position is the centre of mass minus its offset from the foot, read from Pinocchio."""
    model, data = leg.pinocchio, leg.pinocchio.createData()
    qs, vs = [], []
    for tk in t:
        q = crouch(leg)
        q[0] = q[1] = 0.0
        q[2] = theta0 + omega * tk + alpha * tk ** 2 / 2
        offset = pin.centerOfMass(model, data, q).copy()
        rate = omega + alpha * tk
        turning = pin.jacobianCenterOfMass(model, data, q)[:, 2] * rate  # the offset's rate from the turn
        com = com0 + com_velocity0 * tk + np.array([0, 0, -g]) * tk ** 2 / 2
        q[0], q[1] = (com - offset)[[0, 2]]
        v = np.zeros(leg.nv)
        v[0], v[1] = (com_velocity0 + np.array([0, 0, -g]) * tk - turning)[[0, 2]]
        v[2] = rate
        qs.append(q)
        vs.append(v)
    return np.array(qs).T, np.array(vs).T


def _residual(leg, module, q, v, duration):
    """The module's constraint rows evaluated at nodes q, v (n evenly spaced instants)."""
    n = q.shape[1]
    Q, V, dt = casadi.SX.sym("q", leg.nq, n), casadi.SX.sym("v", leg.nv, n), casadi.SX.sym("dt")
    zeros = casadi.SX.zeros(leg.nv, n)
    nodes = Nodes(q=Q, v=V, a=zeros, tau=zeros, dt=dt, n=n, dynamics_nodes=tuple(range(n)))
    nlp = NLP()
    module.add(SimpleNamespace(model=leg, contacts=[], name="flight"), nodes, nlp)
    rows = casadi.vertcat(*[expression for expression, _, _ in nlp.constraints])
    return np.array(casadi.Function("rows", [Q, V, dt], [rows])(q, v, duration / (n - 1))).ravel()


def test_invariants_hold_on_a_rigid_free_flight_and_measure_departures(leg):
    """On the closed-form free flight of the locked body (parabola, constant spin) both modules'
    rows vanish (round-off, 1e-9). With gravity 0.9 g in the trajectory the ballistic rows are
    exactly the departure 0.1 g t^2 / 2 and 0.1 g t; with an angular acceleration alpha the
    momentum rows are I_c alpha t, I_c the body's moment of inertia about its centre of mass
    (Pinocchio's centroidal composite inertia)."""
    n, duration = 6, 0.4
    t = np.linspace(0, duration, n)
    start = (np.array([0.1, 0.0, 0.6]), np.array([1.2, 0.0, 2.0]), 0.3, -1.5)
    q, v = _rigid_flight(leg, t, *start)
    assert np.abs(_residual(leg, st.constraints.BallisticCenterOfMass(), q, v, duration)).max() < 1e-9
    assert np.abs(_residual(leg, st.constraints.ConservedAngularMomentum(), q, v, duration)).max() < 1e-9

    q, v = _rigid_flight(leg, t, *start, g=0.9 * G)
    rows = _residual(leg, st.constraints.BallisticCenterOfMass(), q, v, duration).reshape(n - 1, 4)  # x, z, x', z'
    np.testing.assert_allclose(rows[:, 1], 0.1 * G * t[1:] ** 2 / 2, atol=1e-9)
    np.testing.assert_allclose(rows[:, 3], 0.1 * G * t[1:], atol=1e-9)
    np.testing.assert_allclose(rows[:, [0, 2]], 0, atol=1e-9)

    alpha = 4.0
    q, v = _rigid_flight(leg, t, *start, alpha=alpha)
    data = leg.pinocchio.createData()
    inertia = pin.ccrba(leg.pinocchio, data, q[:, 0], np.zeros(leg.nv))[4, 2]  # about y, per unit pitch rate
    rows = _residual(leg, st.constraints.ConservedAngularMomentum(), q, v, duration)
    np.testing.assert_allclose(rows, inertia * alpha * t[1:], rtol=1e-9)


def test_modules_are_registered_and_refuse_contact_phases(leg):
    """Both modules are named in problem files; in a phase with contacts they say why not."""
    assert isinstance(create({"module": "ballistic_center_of_mass"}, "constraint"), st.constraints.BallisticCenterOfMass)
    assert isinstance(create({"module": "conserved_angular_momentum"}, "constraint"), st.constraints.ConservedAngularMomentum)
    problem = st.Problem(model=leg, transcription=st.transcriptions.HermiteSimpson(nodes=4), contacts=[st.Contact("heel")],
                         constraints=[st.constraints.ConservedAngularMomentum()], objectives=[st.objectives.TorqueSquared()],
                         name="stance")
    guess = st.Guess(q=np.repeat(crouch(leg)[:, None], 7, axis=1), dt=0.05)
    with pytest.raises(st.ProblemError, match="conserved_angular_momentum holds only in flight, and this phase has "
                                              "contacts \\(heel\\)"):
        problem.build(guess)


def test_reintegrate_reproduces_a_spinning_rigid_flight(leg):
    """`reintegrate` of the locked body's closed-form spinning flight, with the constant joint
    torques that keep it locked (spinning at constant rate in free fall, the internal loads are
    steady in the body), lands where the closed form says, and agrees with the nodes all along
    (DOP853 at 1e-12: 1e-8). With the torques 10 % off, the joints move and it does not."""
    mesh_points, duration = 5, 0.4
    transcription = st.transcriptions.HermiteSimpson(nodes=mesh_points)
    t = duration * transcription.fractions()
    q, v = _rigid_flight(leg, t, np.array([0.1, 0.0, 0.6]), np.array([1.2, 0.0, 2.0]), 0.3, -1.5)
    model, data = leg.pinocchio, leg.pinocchio.createData()
    M, h = pin.crba(model, data, q[:, 0]), pin.nonLinearEffects(model, data, q[:, 0], v[:, 0])
    base_acceleration = -np.linalg.solve(M[:3, :3], h[:3])  # joints locked: their acceleration zero
    tau = M[3:, :3] @ base_acceleration + h[3:]
    joints = [j for j in leg.joint_names if j != "root_joint"]
    problem = SimpleNamespace(model=leg, contacts=[], name="flight", transcription=transcription)
    solution = SimpleNamespace(t=t, q=q.T, v=v.T, tau=np.repeat(tau[None], t.size, axis=0), actuated=joints)
    q_again, v_again = st.transcriptions.reintegrate(problem, solution)
    np.testing.assert_allclose(q_again, q.T, atol=1e-8)
    np.testing.assert_allclose(v_again, v.T, atol=1e-8)
    solution.tau = 1.1 * solution.tau
    q_off, _ = st.transcriptions.reintegrate(problem, solution)
    assert np.abs(q_off[-1, 3:] - q[3:, -1]).max() > 1e-3
