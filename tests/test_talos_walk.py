"""Talos walking (problems/talos-walk.toml) solved on a coarse mesh, its physics checked with
Pinocchio's numeric algorithms: Newton's law for the whole body at every node, the feet in contact
held and at rest, the centres of pressure inside the soles from wrenches recovered from RNEA, and
the impact at the right foot's landing against the momentum balance of a perfectly inelastic
impact of both flat feet."""

import pathlib

import casadi
import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from spacetime.problem import FlatContact
from spacetime.solvers import solve_multiphase

ROOT = pathlib.Path(__file__).resolve().parent.parent
WALK = ROOT / "problems" / "talos-walk.toml"
URDF = ROOT / "models" / "talos" / "talos_legs.urdf"
NODES = {"nodes = 11 }": "nodes = 4 }", "nodes = 19 }": "nodes = 6 }", "nodes = 18 }": "nodes = 6 }"}


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """The walking file on a mesh of 4 and 6 nodes per phase (0.1 s intervals), solved."""
    text = WALK.read_text().replace("../models/talos/talos_legs.urdf", str(URDF))
    for old, new in NODES.items():
        text = text.replace(old, new)
    path = tmp_path_factory.mktemp("talos") / "talos-walk-coarse.toml"
    path.write_text(text)
    loaded = st.load_problem(path, check=False)
    # Every node inlined (SX), not compiled: the exact Hessian evaluates fastest so (docs/guide/talos.md).
    solution = solve_multiphase(loaded.problem, loaded.guesses, loaded.ipopt, progress=False, symbols=casadi.SX,
                                compiled=False)
    return loaded, solution


def _frames(model, q):
    data = model.pinocchio.createData()
    pin.framesForwardKinematics(model.pinocchio, data, q)
    return data


pytestmark = pytest.mark.slow


def test_the_coarse_walk_solves(walk):
    """IPOPT converges; the right foot lands level 0.3 m ahead and the left 0.6 m ahead (the
    file's footsteps, to the solver's tolerance of 1e-6 m), the centre of mass ending each step
    where Crocoddyl's reference puts it (Pinocchio's centerOfMass)."""
    loaded, solution = walk
    assert solution.success, solution.status
    assert solution.period == pytest.approx(2.7)
    model = loaded.problem.phases[0].problem.model
    right = _frames(model, solution.phase("double-support-2").q[0]).oMf[model.frame_id("right_sole_link")]
    np.testing.assert_allclose(right.translation, [-0.008847 + 0.3, -0.085183, 0.0], atol=1e-6)
    np.testing.assert_allclose(right.rotation[:2, 2], 0.0, atol=1e-6)
    left = _frames(model, solution.phase("left-swing-down").q[-1]).oMf[model.frame_id("left_sole_link")]
    np.testing.assert_allclose(left.translation, [-0.008847 + 0.6, 0.084817, 0.0], atol=1e-6)
    for phase, x in (("right-swing-down", 0.141153), ("left-swing-down", 0.441153)):
        data = model.pinocchio.createData()
        assert pin.centerOfMass(model.pinocchio, data, solution.phase(phase).q[-1])[0] == pytest.approx(x, abs=1e-6)


def test_newton_for_the_whole_body(walk):
    """At every node the ground forces add up to m (a_com - g): the rate of change of the linear
    momentum, from Pinocchio's centre-of-mass acceleration at the node's (q, v, a), not from the
    NLP's inverse dynamics. Tolerance: IPOPT's constraint tolerance (1e-6) on equations of 500 N,
    scaled through the base rows (1e-3 N)."""
    loaded, solution = walk
    model = loaded.problem.phases[0].problem.model
    mass = pin.computeTotalMass(model.pinocchio)
    gravity = model.gravity
    for phase in solution.phases:
        data = model.pinocchio.createData()
        for k in range(len(phase.t)):
            pin.centerOfMass(model.pinocchio, data, phase.q[k], phase.v[k], phase.a[k])
            total = sum(force[k] for force in phase.forces.values())
            np.testing.assert_allclose(total, mass * (data.acom[0] - gravity), atol=1e-3)


def test_feet_in_contact_stay_put_and_centres_of_pressure_stay_in_the_soles(walk):
    """Each foot in contact keeps its placement (1e-7 m, rad); its twist at the nodes is that of
    the trapezoidal rule's discretisation error (the chord between nodes holds it: the average of
    two nodes' twists is within dt |v|^2 times a 1 m reach, second order), and the centre of pressure of the wrench that Newton's laws need
    there, recovered from Pinocchio's RNEA (`contact_wrenches`, independent of the NLP's moment
    decisions), lies in the 0.1 m by 0.05 m sole with the normal force positive (as moments:
    |m_y| <= l/2 f_z, |m_x| <= w/2 f_z, to 1e-4 N m)."""
    loaded, solution = walk
    for phase_problem, phase in zip((p.problem for p in loaded.problem.phases), solution.phases):
        model = phase_problem.model
        actuated = [model.velocity_index(joint) for joint in phase_problem.actuated]
        for contact in phase_problem.contacts:
            frame = model.frame_id(contact.frame)
            placements = [_frames(model, q).oMf[frame] for q in phase.q]
            for placement in placements[1:]:
                np.testing.assert_allclose(placement.translation, placements[0].translation, atol=1e-7)
                np.testing.assert_allclose(placement.rotation, placements[0].rotation, atol=1e-7)
            for k in range(len(phase.t) - 1):
                data = model.pinocchio.createData()
                twists = [pin.computeFrameJacobian(model.pinocchio, data, phase.q[j], frame, pin.LOCAL_WORLD_ALIGNED)
                          @ phase.v[j] for j in (k, k + 1)]
                # p(q) held at both nodes: J (v_k + v_k+1) / 2 is the chord's second-order error,
                # of order dt |v|^2 times the leg's reach (1 m).
                dt = phase.t[k + 1] - phase.t[k]
                bound = dt * max(np.abs(phase.v[k]).max(), np.abs(phase.v[k + 1]).max()) ** 2 * 1.0
                assert np.abs((twists[0] + twists[1]) / 2).max() <= bound
        for k in range(len(phase.t)):
            wrenches = st.problem.contact_wrenches(model, phase_problem.contacts, phase.q[k], phase.v[k], phase.a[k],
                                                   phase.tau[k], actuated)
            for contact, wrench in zip(phase_problem.contacts, wrenches):
                np.testing.assert_allclose(wrench[:3], phase.forces[contact.frame][k], atol=1e-3)
                rotation = _frames(model, phase.q[k]).oMf[model.frame_id(contact.frame)].rotation
                force, moment = rotation.T @ wrench[:3], rotation.T @ wrench[3:]
                # The centre of pressure (-m_y, m_x) / f_z in the rectangle, written as moments: a foot
                # about to lift off carries almost nothing, where dividing by f_z would amplify the
                # recovery's round-off (RNEA residuals of 1e-6 N through lever arms of 1 m: 1e-4 N m).
                assert force[2] > -1e-4
                assert abs(moment[1]) <= contact.length / 2 * force[2] + 1e-4, (phase_problem.name, k, force, moment)
                assert abs(moment[0]) <= contact.width / 2 * force[2] + 1e-4, (phase_problem.name, k, force, moment)


def test_the_landing_is_an_inelastic_impact_of_both_feet(walk):
    """Across the right foot's landing q is unchanged, both soles' twists are zero just after,
    and the jump in generalized momentum M(q) (v+ - v-) is the generalized impulse of the two
    flat feet, J^T P: its least-squares residual vanishes (Pinocchio's mass matrix and Jacobians;
    tolerance 1e-6 of momenta of order 10 N s). The impulse's vertical force is upward and the
    kinetic energy drops."""
    loaded, solution = walk
    model = loaded.problem.phases[0].problem.model
    before, after = solution.phase("right-swing-down"), solution.phase("double-support-2")
    q, v_minus, v_plus = before.q[-1], before.v[-1], after.v[0]
    np.testing.assert_allclose(after.q[0], q, atol=1e-9)
    data = model.pinocchio.createData()
    M = pin.crba(model.pinocchio, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    J = np.vstack([pin.computeFrameJacobian(model.pinocchio, data, q, model.frame_id(f), pin.LOCAL_WORLD_ALIGNED)
                   for f in ("left_sole_link", "right_sole_link")])
    np.testing.assert_allclose(J @ v_plus, 0.0, atol=1e-7)
    jump = M @ (v_plus - v_minus)
    impulse, *_ = np.linalg.lstsq(J.T, jump, rcond=None)
    np.testing.assert_allclose(J.T @ impulse, jump, atol=1e-6)
    assert impulse[2] + impulse[8] > 0
    assert v_plus @ M @ v_plus <= v_minus @ M @ v_minus + 1e-9
    function = np.array(st.problem.contact_impulse(model, [FlatContact("left_sole_link"),
                                                           FlatContact("right_sole_link")])(q, v_minus)).ravel()
    np.testing.assert_allclose(function, impulse, atol=1e-6)


def test_the_swing_foot_stays_above_the_ground(walk):
    """The file sets no ground condition on a swinging foot (it would be degenerate at lift-off and
    touchdown): the swinging sole's origin is above the ground at every node but where it lifts off
    and lands (Pinocchio's forward kinematics; 1e-6 m, the constraint tolerance)."""
    loaded, solution = walk
    model = loaded.problem.phases[0].problem.model
    for name, frame in (("right-swing-up", "right_sole_link"), ("right-swing-down", "right_sole_link"),
                        ("left-swing-up", "left_sole_link"), ("left-swing-down", "left_sole_link")):
        heights = [_frames(model, q).oMf[model.frame_id(frame)].translation[2] for q in solution.phase(name).q]
        assert min(heights[1:-1]) > -1e-6, (name, min(heights))
