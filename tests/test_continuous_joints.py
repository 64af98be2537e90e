"""URDF `continuous` joints: loaded as revolute joints without position limits, one angle (rad)
each, so that q' = v and every transcription, guess and bound works on them.

Pinocchio's own parser makes a continuous joint an unbounded revolute joint with q = (cos, sin)
(nq = 2, nv = 1): Hermite-Simpson refused it and guesses asked for "3 numbers (one per joint)" for
two joints. Independent reference: Pinocchio's numerics on its own (cos, sin) model."""

import math

import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from spacetime.cli import main
from spacetime.io.results import load_results

ARM = 0.5  # m, from the wheel's axis to the arm's mass


def wheel_urdf(limit: bool = True) -> str:
    """A wheel on a continuous joint about y (with or without a <limit>), carrying an arm on a
    revolute elbow: a pendulum that can turn over and over."""
    inertia = 'ixx="0.01" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"'
    wheel_limit = '<limit effort="40" velocity="30"/>' if limit else ""
    return f"""<robot name="wheel">
  <link name="base"/>
  <link name="wheel"><inertial><origin xyz="0 0 {-ARM}"/><mass value="1.5"/><inertia {inertia}/></inertial></link>
  <link name="arm"><inertial><origin xyz="0 0 -0.3"/><mass value="0.5"/><inertia {inertia}/></inertial></link>
  <joint name="spin" type="continuous"><parent link="base"/><child link="wheel"/><axis xyz="0 1 0"/>
    {wheel_limit}<dynamics damping="0.1" friction="0.2"/></joint>
  <joint name="elbow" type="revolute"><parent link="wheel"/><child link="arm"/><origin xyz="0 0 {-ARM}"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="20" velocity="10"/></joint>
</robot>
"""


@pytest.mark.parametrize("limit", [True, False])
def test_a_continuous_joint_is_one_unbounded_angle_with_pinocchios_dynamics(limit):
    """nq = nv = 2; the wheel's angle has no position limit (Pinocchio's +-1.8e308, as a floating
    base's), its effort and velocity limits and friction are the URDF's; mass matrix, RNEA and ABA
    equal Pinocchio's on its (cos, sin) model at angle theta, and at theta + 2 pi (a full turn
    later, the same pose), to rounding (1e-12)."""
    model = st.Model.from_urdf(wheel_urdf(limit))
    reference = pin.buildModelFromXML(wheel_urdf(limit))
    assert reference.nq == 3 and reference.nv == 2  # Pinocchio's (cos, sin)
    assert (model.nq, model.nv) == (2, 2)
    assert model.lower_position_limit[0] < -1e300 and model.upper_position_limit[0] > 1e300
    assert model.lower_position_limit[1] == -2 and model.upper_position_limit[1] == 2
    np.testing.assert_array_equal(model.effort_limit, reference.effortLimit)
    np.testing.assert_array_equal(model.velocity_limit, reference.velocityLimit)
    np.testing.assert_array_equal(model.pinocchio.friction, reference.friction)
    data = reference.createData()
    rng = np.random.default_rng(7)
    for _ in range(5):
        theta, elbow = rng.uniform(-math.pi, math.pi, 2)
        v, a, tau = rng.uniform(-2, 2, (3, 2))
        q_reference = np.array([math.cos(theta), math.sin(theta), elbow])
        for turns in (0, 1, -2):
            q = np.array([theta + 2 * math.pi * turns, elbow])
            np.testing.assert_allclose(np.array(model.mass_matrix(q)), pin.crba(reference, data, q_reference),
                                       atol=1e-12)
            np.testing.assert_allclose(np.array(model.inverse_dynamics(q, v, a)).ravel(),
                                       pin.rnea(reference, data, q_reference, v, a), atol=1e-12)
            np.testing.assert_allclose(np.array(model.forward_dynamics(q, v, tau)).ravel(),
                                       pin.aba(reference, data, q_reference, v, tau), atol=1e-10)


PROBLEM = """name = "full-turn"
[model]
urdf = "wheel.urdf"
root = "fixed"
[transcription]
name = "{transcription}"
nodes = 15
[guess]
name = "linear-configuration"
initial = [0.0, 0.0]
final = [6.283185307179586, 0.0]
duration = 2.0
[[constraints]]
module = "duration"
lower = 2.0
upper = 2.0
[[constraints]]
module = "fixed_state"
node = "initial"
q = [0.0, 0.0]
v = [0.0, 0.0]
[[constraints]]
module = "fixed_state"
node = "final"
q = [6.283185307179586, 0.0]
v = [0.0, 0.0]
[[objectives]]
module = "torque_squared"
"""


@pytest.mark.parametrize("transcription", ["hermite-simpson", "trapezoidal", "multiple-shooting",
                                           "finite-differences"])
def test_every_transcription_turns_a_continuous_joint_over(tmp_path, capsys, transcription):
    """A full turn of the wheel, rest to rest, from a problem file: a motion that (cos, sin) could
    not tell from standing still. Every transcription solves it (Hermite-Simpson and multiple
    shooting refused nq != nv); the torques are Pinocchio's RNEA on its own (cos, sin) model at the
    nodes where Newton's laws hold (to 1e-6 N m: the solver's tolerance on the dynamics rows)."""
    (tmp_path / "wheel.urdf").write_text(wheel_urdf())
    path = tmp_path / "full-turn.toml"
    path.write_text(PROBLEM.format(transcription=transcription))
    out = tmp_path / "solved"
    assert main(["solve", str(path), "--out", str(out), "--no-report"]) == 0, capsys.readouterr().err
    results = load_results(out)
    assert results.q[-1, 0] == pytest.approx(2 * math.pi, abs=1e-8)
    assert results.metadata["arrays"]["q"]["column_units"] == ["rad", "rad"]
    reference = pin.buildModelFromXML(wheel_urdf())
    data = reference.createData()
    for k in results.metadata["dynamics_nodes"]:
        theta, elbow = results.q[k]
        tau = pin.rnea(reference, data, np.array([math.cos(theta), math.sin(theta), elbow]), results.v[k],
                       results.a[k])
        np.testing.assert_allclose(results.tau[k], tau, atol=1e-6)


def test_a_guess_of_the_wrong_size_counts_one_number_per_continuous_joint(tmp_path, capsys):
    (tmp_path / "wheel.urdf").write_text(wheel_urdf())
    path = tmp_path / "full-turn.toml"
    path.write_text(PROBLEM.format(transcription="trapezoidal").replace("initial = [0.0, 0.0]\nfinal",
                                                                        "initial = [1.0, 0.0, 0.0]\nfinal"))
    assert main(["solve", str(path), "--out", str(tmp_path / "never"), "--no-report"]) == 2
    assert "guess.initial: must be an array of 2 numbers" in capsys.readouterr().err
