"""The lifting task (Chang et al. 2001): a sagittal body lifts a box from the floor to waist height.

Checked by hand, independently of Pinocchio: the model's masses and lengths are Winter's table;
at the start and the end the body is at rest, so each joint's torque is the static one, minus the
sum of the moments of the segment weights and the box weight beyond that joint about it,
tau_j = -g sum_i m_i (x_i - x_j), with every position computed here from the joint angles and
the segment geometry; and the hands are on the handles and at waist height.
"""

import math
import pathlib

import numpy as np
import pytest

import spacetime as st
from spacetime.errors import ModelError, ProblemError
from spacetime.model.generators.lifter import ANKLE_HEIGHT, GRIP, SEGMENTS, LifterParameters, lifter_urdf
from spacetime.problem.modules import create
from spacetime.problem_files.loader import load_problem

G = 9.81


def hand_geometry(q, parameters=LifterParameters()):
    """Joint positions, segment centres of mass (with masses) and the grip, from the angles:
    each link's direction is the sum of the angles up to it (rotations about y turn +z to +x)."""
    H, M = parameters.height, parameters.body_mass
    point = np.array([0.0, ANKLE_HEIGHT * H])  # (x, z) of the ankle; the feet are the origin
    angle, joints, masses = 0.0, [], []
    for segment, qi in zip(SEGMENTS, q):
        angle += qi
        axis = segment.direction * np.array([math.sin(angle), math.cos(angle)])
        joints.append(point.copy())
        length = segment.length * H
        masses.append((segment.mass * segment.sides * M, point + segment.com * length * axis))
        end = point + length * axis
        point = end
    grip = joints[-1] + GRIP * H * axis
    masses.append((parameters.box_mass, grip))
    return joints, masses, grip


def static_torques(q, parameters=LifterParameters()):
    joints, masses, _ = hand_geometry(q, parameters)
    # mass i lies beyond joint j when its link is j's or further along the chain (the box last)
    return np.array([-G * sum(m * (r[0] - joints[j][0]) for i, (m, r) in enumerate(masses) if i >= j)
                     for j in range(len(joints))])


def test_the_model_is_winters_body_with_the_box():
    model = st.Model.from_urdf(lifter_urdf(), root="fixed")
    assert model.joint_names == ["ankle", "knee", "hip", "shoulder", "elbow"]
    # Winter's fractions of the lumped segments, plus the feet, add up to the whole body
    total = sum(inertia.mass for inertia in model.pinocchio.inertias)
    assert total == pytest.approx(70.0 + 10.0, rel=1e-12)
    q = np.radians([10.0, -60.0, 70.0, -40.0, -30.0])
    _, _, grip = hand_geometry(q)
    position = np.array(model.frame_placement("hands")(q)[0]).ravel()
    np.testing.assert_allclose(position[[0, 2]], grip, atol=1e-12)
    np.testing.assert_allclose(np.array(model.generalized_gravity(q)).ravel(), static_torques(q), atol=1e-9)


def test_bad_lifter_parameters_are_refused():
    with pytest.raises(ModelError, match=r"lifter: box_mass must be a mass >= 0 in kg, got -1"):
        lifter_urdf(LifterParameters(box_mass=-1))
    with pytest.raises(ProblemError, match=r"frame_position\(hands\): give x, y or z"):
        create({"module": "frame_position", "frame": "hands"}, "constraint")
    with pytest.raises(ProblemError, match=r"rest: node must be 'initial' or 'final', got 'middle'"):
        create({"module": "rest", "node": "middle"}, "constraint")


@pytest.mark.slow
def test_the_lift_solves_with_static_torques_at_both_ends():
    loaded = load_problem("lift-box")
    solution = loaded.solve(progress=False)
    assert solution.success, solution.status
    for k, target in ((0, (0.40, 0.182)), (-1, (0.30, 0.932))):
        _, _, grip = hand_geometry(solution.q[k])
        np.testing.assert_allclose(grip, target, atol=1e-8)  # the hands on the handles, then at the waist
        np.testing.assert_allclose(solution.v[k], 0.0, atol=1e-9)
        # at rest: the torques are the static moments of the weights, computed by hand
        np.testing.assert_allclose(solution.tau[k], static_torques(solution.q[k]), rtol=1e-7, atol=1e-6)
    lower = np.radians([-30, -140, -15, -150, -145]) - 1e-8
    upper = np.radians([30, 0, 120, 30, 0]) + 1e-8
    assert np.all(solution.q >= lower) and np.all(solution.q <= upper)
    # the weights of the trunk, arms and box ahead of the hip at the start need an extensor torque
    assert solution.tau[0, 2] < -100


def test_the_shipped_model_is_the_generators_nominal_output():
    shipped = (pathlib.Path(__file__).resolve().parent.parent / "models" / "lifter.urdf").read_text()
    assert shipped == lifter_urdf()  # regenerate with st.model.write_lifter("models/lifter.urdf")
