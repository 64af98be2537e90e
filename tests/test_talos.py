"""Flat-foot contacts (spacetime.problem.FlatContact) and the Talos walking problem file: impacts of
flat feet against the momentum balances from Pinocchio's numeric algorithms, contact wrenches
recovered from Pinocchio's RNEA, the errors a user can reach, and problems/talos-walk.toml built."""

import math
import pathlib

import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from spacetime.problem import FlatContact

ROOT = pathlib.Path(__file__).resolve().parent.parent
TALOS_LEGS = ROOT / "models" / "talos" / "talos_legs.urdf"
WALK = ROOT / "problems" / "talos-walk.toml"
FEET = ("left_sole_link", "right_sole_link")
HALF_SITTING = np.array([0.0, 0.0, 1.01927, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -0.411354, 0.859395, -0.448041, -0.001708,
                         0.0, 0.0, -0.411354, 0.859395, -0.448041, -0.001708])


@pytest.fixture(scope="module")
def talos() -> st.Model:
    return st.Model.from_urdf(TALOS_LEGS, root="free-flyer")


def _jacobian(model, q, frame):
    data = model.pinocchio.createData()
    return pin.computeFrameJacobian(model.pinocchio, data, q, model.frame_id(frame), pin.LOCAL_WORLD_ALIGNED)


def _placement(model, q, frame):
    data = model.pinocchio.createData()
    pin.framesForwardKinematics(model.pinocchio, data, q)
    return data.oMf[model.frame_id(frame)]


def test_the_legs_model_is_talos_legs(talos):
    """models/talos/talos_legs.urdf is example-robot-data-loaders' talos_legs: a free flyer and the
    twelve leg joints, 48.69 kg (the loader's model weighs 48.707 kg with pinocchio 4.0 and
    example-robot-data 5.0; the 0.02 kg is the data releases' difference, written down in
    models/talos/README.md), both soles at the ground (z = 0 to 3e-6 m) in the half-sitting posture."""
    assert (talos.nq, talos.nv) == (19, 18)
    assert talos.joint_names[1:] == [f"leg_{side}_{i}_joint" for side in ("left", "right") for i in range(1, 7)]
    assert pin.computeTotalMass(talos.pinocchio) == pytest.approx(48.69, abs=0.01)
    for frame in FEET:
        assert abs(_placement(talos, HALF_SITTING, frame).translation[2]) < 3e-6


@pytest.mark.parametrize("landing", [["left_sole_link"], ["left_sole_link", "right_sole_link"], ["mixed"]])
def test_flat_impact_stops_the_sole_and_changes_momentum_by_the_impulse(talos, landing):
    """A flat foot's impact stops its sole's whole twist (velocity and angular velocity, six rows),
    a point contact's only its velocity. At random states, the linear momentum changes by the sum
    of the impulsive forces and the angular momentum about the world origin by their moments plus
    the impulsive moments (Pinocchio's centroidal momentum, not the mass matrix the impact used);
    the kinetic energy does not increase. Tolerance: round-off in a KKT solve on momenta of order
    10 N s (1e-8)."""
    if landing == ["mixed"]:
        frames = [FlatContact("left_sole_link"), "right_sole_link"]
    else:
        frames = [FlatContact(frame) for frame in landing]
    rng = np.random.default_rng(7)
    model = talos.pinocchio
    mass = pin.computeTotalMass(model)
    for _ in range(3):
        q, v = talos.random_state(rng, scale=0.5)
        v_plus = np.array(st.problem.impact(talos, frames)(q, v)).ravel()
        impulse = np.array(st.problem.contact_impulse(talos, frames)(q, v)).ravel()
        momenta = []
        for w in (v, v_plus):
            data = model.createData()
            pin.centerOfMass(model, data, q, w)
            centroidal = pin.computeCentroidalMomentum(model, data, q, w)
            linear = mass * data.vcom[0]
            momenta.append((linear, centroidal.angular + np.cross(data.com[0], linear)))
        force, moment, start = np.zeros(3), np.zeros(3), 0
        for frame in frames:
            name = frame.frame if isinstance(frame, FlatContact) else frame
            point = _placement(talos, q, name).translation
            J = _jacobian(talos, q, name)
            if isinstance(frame, FlatContact):
                P, M = impulse[start:start + 3], impulse[start + 3:start + 6]
                np.testing.assert_allclose(J @ v_plus, 0, atol=1e-9)
                start += 6
            else:
                P, M = impulse[start:start + 3], np.zeros(3)
                np.testing.assert_allclose(J[:3] @ v_plus, 0, atol=1e-9)
                assert np.abs(J[3:] @ v_plus).max() > 1e-6  # a point foot may still turn
                start += 3
            force += P
            moment += np.cross(point, P) + M
        np.testing.assert_allclose(momenta[1][0] - momenta[0][0], force, atol=1e-8)
        np.testing.assert_allclose(momenta[1][1] - momenta[0][1], moment, atol=1e-8)
        data = model.createData()
        energy = [0.5 * w @ pin.crba(model, data, q) @ w for w in (v, v_plus)]
        assert energy[1] <= energy[0] + 1e-9


def test_contact_wrenches_recover_the_wrenches_of_a_standing_robot(talos):
    """Standing still in half-sitting, with a left-foot wrench chosen here and the right-foot
    wrench that balances the free-flyer's six rows (solved here from its Jacobian), the torques are
    tau = g(q) - J^T w on the legs; `contact_wrenches` gets both wrenches back from Pinocchio's
    RNEA, and their forces add up to the weight m g (Newton for the whole body at rest).
    Tolerance: least squares on well-conditioned Jacobians, forces of order 500 N (1e-8 N)."""
    q = HALF_SITTING
    zero = np.zeros(talos.nv)
    data = talos.pinocchio.createData()
    gravity = pin.rnea(talos.pinocchio, data, q, zero, zero).copy()
    J_left, J_right = (_jacobian(talos, q, frame) for frame in FEET)
    w_left = np.array([3.0, -12.0, 250.0, 4.0, -6.0, 0.5])
    w_right = np.linalg.solve(J_right[:, :6].T, gravity[:6] - J_left[:, :6].T @ w_left)
    tau = (gravity - J_left.T @ w_left - J_right.T @ w_right)[6:]
    recovered = st.problem.contact_wrenches(talos, [FlatContact(f) for f in FEET], q, zero, zero, tau,
                                            list(range(6, 18)))
    np.testing.assert_allclose(recovered[0], w_left, atol=1e-8)
    np.testing.assert_allclose(recovered[1], w_right, atol=1e-8)
    weight = pin.computeTotalMass(talos.pinocchio) * 9.81
    np.testing.assert_allclose(recovered[0][:3] + recovered[1][:3], [0, 0, weight], atol=1e-6)


@pytest.mark.parametrize("arguments, message", [
    ({"length": 0.0}, r"contact\(left_sole_link\): the sole's length must be positive and finite \(m\), got 0.0"),
    ({"width": math.inf}, r"the sole's width must be positive and finite \(m\), got inf"),
    ({"width": "wide"}, r"the sole's width must be positive and finite \(m\), got 'wide'"),
    ({"level": 1}, r"contact\(left_sole_link\): level must be true or false, got 1"),
    ({"mu": 0}, r"friction coefficient mu must be positive and finite, got 0"),
])
def test_flat_contact_refuses_bad_settings(arguments, message):
    with pytest.raises(st.ProblemError, match=message):
        FlatContact("left_sole_link", **arguments)


def test_a_flat_contact_needs_a_frame_that_moves_in_space():
    """A planar (x, z) model's foot cannot be held flat with a 3-D wrench: refused before a solve."""
    model = st.Model.from_urdf(ROOT / "models" / "five_link_biped.urdf", root="planar-xz")
    frame = next(name for name in model.frame_names if "foot" in name)
    with pytest.raises(st.ProblemError, match=rf"contact\({frame}\): a flat contact needs a z-up model whose frame "
                                              r"moves in space \(x, y, z\); this frame moves along xz, up is z"):
        st.Problem(model=model, transcription=st.transcriptions.Trapezoidal(5), contacts=[FlatContact(frame)],
                   objectives=[st.objectives.TorqueSquared()])


WALK_TEXT = WALK.read_text()


@pytest.mark.parametrize("old, new, message", [
    ('sole = [0.1, 0.05]', 'sole = [0.1]', r"contact\(left_sole_link\): sole must be two numbers, length and width "
                                           r"\(m\), got \[0.1\]"),
    ('sole = [0.1, 0.05]', 'sole = [-0.1, 0.05]', r"the sole's length must be positive and finite \(m\), got -0.1"),
    ('mu = 0.4949747\nsole = [0.1, 0.05]', 'mu = 0.4949747\nlevel = true',
     r"contact\(left_sole_link\): level goes with a flat foot: give sole = \[length, width\] \(m\)"),
    ('transition = "impact"', 'transition = "impacts"', r"unknown transition 'impacts'; accepted: .*impact"),
])
def test_bad_flat_contacts_in_the_walking_file(tmp_path, old, new, message):
    """Each error names the file and the phase's contact or key."""
    path = tmp_path / "walk.toml"
    path.write_text(WALK_TEXT.replace("../models/talos/talos_legs.urdf", str(TALOS_LEGS)).replace(old, new, 1))
    with pytest.raises(st.ProblemError, match=f"{path}: .*{message}"):
        st.load_problem(path, check=False)


def test_an_impact_onto_a_phase_without_contacts_is_refused(talos):
    """transition = "impact" lands on the next phase's contacts; with none it says so."""
    def phase(name, contacts):
        return st.Problem(model=talos, name=name, transcription=st.transcriptions.Trapezoidal(4), contacts=contacts,
                          objectives=[st.objectives.TorqueSquared()])
    with pytest.raises(st.ProblemError, match=r"hop: transition 'stand' -> 'fly' \(impact\): phase 'fly' has no "
                                              "contacts to land on"):
        st.MultiphaseProblem([st.Phase(phase("stand", [FlatContact(FEET[0])]), "impact"),
                              st.Phase(phase("fly", []), "identity")], name="hop")


def test_the_walking_file_states_crocoddyls_sequence_and_timing():
    """problems/talos-walk.toml builds: six phases, 2.7 s in all as Crocoddyl's 90 knots of 0.03 s
    (its impulse knot takes no time), nodes 0.03 s apart, flat feet with Crocoddyl's sole (0.1 m by
    0.05 m) and friction pyramid (0.7 / sqrt 2), single support with the other foot, an impact
    where the right foot lands, that foot landing level 0.3 m ahead."""
    loaded = st.load_problem(WALK)
    phases = loaded.problem.phases
    assert [p.name for p in phases] == ["double-support-1", "right-swing-up", "right-swing-down", "double-support-2",
                                        "left-swing-up", "left-swing-down"]
    assert [p.transition for p in phases[:-1]] == ["identity", "identity", "impact", "identity", "identity"]
    durations = [p.problem.duration_bounds() for p in phases]
    assert all(lower == upper for lower, upper in durations)
    assert sum(lower for lower, _ in durations) == pytest.approx(2.7)
    for phase, (lower, _) in zip(phases, durations):
        assert lower / (phase.problem.transcription.nodes - 1) == pytest.approx(0.03)
        for contact in phase.problem.contacts:
            assert isinstance(contact, FlatContact)
            assert (contact.length, contact.width, contact.mu) == (0.1, 0.05, pytest.approx(0.7 / math.sqrt(2)))
    stance = [sorted(c.frame for c in p.problem.contacts) for p in phases]
    assert stance == [list(FEET), ["left_sole_link"], ["left_sole_link"], list(FEET), ["right_sole_link"],
                      ["right_sole_link"]]
    landed = next(c for c in phases[3].problem.contacts if c.frame == "right_sole_link")
    assert landed.level and landed.point[0] == pytest.approx(-0.008847 + 0.3)
