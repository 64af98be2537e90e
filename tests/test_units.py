"""The words and units the command line, the results files and the report print: a prismatic
joint's generalized force is a force in N, a revolute joint's a torque in N m; "period" only for a
periodic motion; the passive limit cycle searched only from a passive periodic gait; and the end
nodes of finite differences, where no dynamics is imposed, said for what they are."""

import csv
import json
import math

import numpy as np
import pytest

import spacetime as st
from spacetime.cli import main
from spacetime.io.results import load_results

CART_MASS, BOB_MASS, POLE = 1.0, 0.2, 0.5  # kg, kg, m


def cart_pole_urdf() -> str:
    """A cart on a rail (prismatic x) carrying a pole (revolute y) with a point-like bob at its end,
    hanging down (-z) at angle 0. The bob's inertia (1e-6 kg m^2) does not enter the rail's force."""
    inertia = 'ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"'
    return f"""<robot name="cart_pole">
  <link name="rail"/>
  <link name="cart"><inertial><mass value="{CART_MASS}"/><inertia {inertia}/></inertial></link>
  <link name="pole"><inertial><origin xyz="0 0 {-POLE}"/><mass value="{BOB_MASS}"/><inertia {inertia}/></inertial></link>
  <joint name="slider" type="prismatic"><parent link="rail"/><child link="cart"/><axis xyz="1 0 0"/>
    <limit lower="-5" upper="5" effort="100" velocity="10"/></joint>
  <joint name="hinge" type="revolute"><parent link="cart"/><child link="pole"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/></joint>
</robot>
"""


def cart_pole_problem(folder, actuated=("slider",), transcription="trapezoidal") -> str:
    """Move the cart 0.5 m in 1 s, at rest with the pole hanging at both ends, least squared force."""
    (folder / "cart_pole.urdf").write_text(cart_pole_urdf())
    path = folder / "cart-pole.toml"
    path.write_text(f"""name = "cart-pole"
[model]
urdf = "cart_pole.urdf"
root = "fixed"
actuated = {json.dumps(list(actuated))}
[transcription]
name = "{transcription}"
nodes = 21
[guess]
name = "linear-configuration"
initial = [0.0, 0.0]
final = [0.5, 0.0]
duration = 1.0
[[constraints]]
module = "duration"
lower = 1.0
upper = 1.0
[[constraints]]
module = "fixed_state"
node = "initial"
q = [0.0, 0.0]
v = [0.0, 0.0]
[[constraints]]
module = "fixed_state"
node = "final"
q = [0.5, 0.0]
v = [0.0, 0.0]
[[objectives]]
module = "torque_squared"
""")
    return str(path)


@pytest.fixture(scope="module")
def cart_pole(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cart_pole")
    out = folder / "solved"
    code = main(["solve", cart_pole_problem(folder), "--out", str(out), "--no-report"])
    assert code == 0
    return out


def test_a_cart_pole_force_is_printed_in_newtons(cart_pole, capsys, tmp_path):
    """The force on the cart is a force: printed as "max |force| ... N", written as N in the CSV
    header and result.json; q, v, a of the rail in m, m/s, m/s^2. Independent check that the
    column is that force: Newton's second law along the rail for the cart and the bob,
    F = (M + m) x'' - m l (theta'' cos theta - theta'^2 sin theta), at every node (the
    trapezoidal scheme imposes RNEA at every node, so to the solver's tolerance)."""
    results = load_results(cart_pole)
    x, theta = results.q.T
    _, omega = results.v.T
    ddx, ddtheta = results.a.T
    force = ((CART_MASS + BOB_MASS) * ddx
             - BOB_MASS * POLE * (ddtheta * np.cos(theta) - omega ** 2 * np.sin(theta)))
    np.testing.assert_allclose(results.tau[:, 0], force, atol=1e-8)
    m = results.metadata
    assert m["arrays"]["tau"]["column_units"] == ["N"] and m["units"]["tau"] == "N"
    assert m["units"]["max_abs_torque"] == "N"
    assert m["arrays"]["q"]["column_units"] == ["m", "rad"] and m["units"]["q"] == "m or rad"
    assert m["arrays"]["a"]["column_units"] == ["m/s^2", "rad/s^2"]
    with (cart_pole / "trajectory.csv").open() as stream:
        header = next(csv.reader(stream))
    assert header == ["t (s)", "q[slider] (m)", "q[hinge] (rad)", "v[slider] (m/s)", "v[hinge] (rad/s)",
                      "a[slider] (m/s^2)", "a[hinge] (rad/s^2)", "tau[slider] (N)"]
    # Read back: the trajectory knows its units.
    assert results.trajectory.column_units["tau"] == ["N"]


def test_the_summary_of_a_cart_pole_says_force_and_duration(tmp_path, capsys):
    """The printed summary of a non-periodic motion with a prismatic actuator: "duration", not
    "period"; "max |force| X N", no torque, no passive limit cycle (no walker)."""
    out = tmp_path / "solved"
    assert main(["solve", cart_pole_problem(tmp_path), "--out", str(out), "--no-report"]) == 0
    summary = capsys.readouterr().out.splitlines()
    line = next(text for text in summary if "objective" in text and "violation" in text)
    largest = float(np.abs(load_results(out).tau).max())
    assert line.startswith("  duration 1.000000 s, ") and "period" not in line
    assert f"max |force| {largest:.3g} N, objective" in line and "N m" not in line and "torque" not in line
    assert not any("limit cycle" in text for text in summary)
    m = load_results(out).metadata
    assert m["periodic"] is False and m["duration_s"] == pytest.approx(1.0)


def test_the_report_and_plots_of_a_cart_pole_say_force(cart_pole):
    """The report's summary row and the plots' axes: a force in N on the rail, the rail's
    coordinate a position in m (not an angle converted to degrees)."""
    from spacetime.views import plots
    from spacetime.views.report import summary_rows

    results = load_results(cart_pole)
    rows = dict(summary_rows(results))
    assert rows["max |force|"] == f"{float(np.abs(results.tau).max()):.3g} N"
    assert "max |torque|" not in rows and "duration" in rows and "period" not in rows
    figure = plots.torques(results)
    axes = figure.axes[0]
    assert axes.get_ylabel() == "force (N)" and axes.get_title() == "Joint forces"
    angles = plots.joint_angles(results).axes[0]
    assert angles.get_ylabel() == "position (m) / angle (deg)"
    assert [line.get_label() for line in angles.get_lines()] == ["slider (m)", "hinge (deg)"]
    np.testing.assert_allclose(angles.get_lines()[0].get_ydata(), results.q[:, 0])  # metres, not degrees
    np.testing.assert_allclose(angles.get_lines()[1].get_ydata(), np.degrees(results.q[:, 1]))
    portrait = plots.phase_portrait(results).axes[0]
    assert portrait.get_xlabel() == "position (m) / angle (deg)"
    assert portrait.get_ylabel() == "velocity (m/s) / angular velocity (deg/s)"
    np.testing.assert_allclose(portrait.get_lines()[0].get_xdata(), results.q[:, 0])


def test_a_motor_at_each_joint_gives_a_force_and_a_torque(tmp_path, capsys):
    """Both joints actuated: the summary gives the largest force (N) and the largest torque (N m)
    apart, the torque plot names each column's unit."""
    from spacetime.views import plots

    out = tmp_path / "both"
    assert main(["solve", cart_pole_problem(tmp_path, actuated=("slider", "hinge")), "--out", str(out),
                 "--no-report"]) == 0
    results = load_results(out)
    force, torque = np.abs(results.tau).max(axis=0)
    words = f"max |force| {force:.3g} N, max |torque| {torque:.3g} N m"
    assert words in capsys.readouterr().out
    assert results.metadata["units"]["tau"] == "N or N m"
    axes = plots.torques(results).axes[0]
    assert axes.get_ylabel() == "force (N) / torque (N m)"
    assert [line.get_label() for line in axes.get_lines()] == ["slider (N)", "hinge (N m)"]


def test_force_words():
    from spacetime.io.results import force_words

    tau = np.array([[1.0, -30.0], [-2.5, 4.0]])
    assert force_words(tau, ["N m", "N m"]) == "max |torque| 30 N m"
    assert force_words(tau, ["N", "N"]) == "max |force| 30 N"
    assert force_words(tau, ["N", "N m"]) == "max |force| 2.5 N, max |torque| 30 N m"
    assert force_words(np.zeros((3, 0)), []) == "no actuated joints"


def test_model_units_follow_the_joint_types():
    """Model.units against Pinocchio's joint kinds: planar-xz's x and z translate (m, N), its
    pitch turns (rad, N m); a free-flyer's position is in m, its quaternion unitless; revolute
    joints in rad and N m."""
    five = st.Model.from_urdf(st.model.five_link_biped_urdf(), root="planar-xz")
    units = five.units()
    assert units["q"] == ["m", "m", "rad"] + ["rad"] * (five.nq - 3)
    assert units["tau"] == ["N", "N", "N m"] + ["N m"] * (five.nv - 3)
    assert units["v"][:3] == ["m/s", "m/s", "rad/s"] and units["a"][:3] == ["m/s^2", "m/s^2", "rad/s^2"]
    solo = st.Model.from_robot("solo12")
    units = solo.units()
    assert units["q"][:7] == ["m"] * 3 + ["1"] * 4 and set(units["q"][7:]) == {"rad"}
    assert units["tau"][:6] == ["N"] * 3 + ["N m"] * 3 and len(units["tau"]) == solo.nv


# --- period and the passive limit cycle ----------------------------------------------------------
def test_an_actuated_five_link_walk_does_not_search_a_passive_cycle(tmp_path, capsys):
    """The five-link walk needs torques (54 N m): a passive limit cycle search from it cannot find
    its gait (the walker falls); it is not attempted, and result.json and the summary say why,
    not as a failure. Its step is periodic: "period"."""
    out = tmp_path / "five"
    assert main(["solve", "five-link-walk", "--out", str(out), "--no-report"]) == 0
    stdout = capsys.readouterr().out
    m = load_results(out).metadata
    cycle = m["limit_cycle"]
    assert cycle["searched"] is False and cycle["found"] is False
    assert cycle["reason"].startswith("not searched: the gait is actuated (max |torque| ")
    assert "fell" not in stdout and "searching the passive limit cycle" not in stdout
    assert f"passive limit cycle: {cycle['reason']}" in stdout
    assert "  period 0.700000 s, step length 0.500000 m, max |torque| " in stdout
    assert m["periodic"] is True and m["floquet_multipliers"] is None


# --- the end nodes of finite differences ----------------------------------------------------------
BOUNDARY_VALUE_PROBLEM = """name = "two-point"
[model]
urdf = "{urdf}"
[walker]
stance_foot = "stance_foot"
swing_foot = "swing_foot"
slope = 0.0525
[transcription]
name = "finite-differences"
nodes = 30
[guess]
name = "linear-configuration"
initial = [-0.2, 0.4]
final = [0.2, -0.4]
duration = 0.5
[[constraints]]
module = "duration"
lower = 0.5
upper = 0.5
[[constraints]]
module = "fixed_state"
node = "initial"
q = [-0.2, 0.4]
v = [0.0, 0.0]
[[constraints]]
module = "fixed_state"
node = "final"
q = [0.2, -0.4]
v = [0.0, 0.0]
[[objectives]]
module = "torque_squared"
"""


def test_the_two_point_problem_reports_the_torques_its_end_nodes_need(tmp_path, capsys):
    """README's two-point boundary value problem (finite differences, 30 nodes, rest to rest):
    the largest torque is at the last node, where no dynamics is imposed. The summary reports
    the largest over every node and says that the end nodes' values are extrapolated; independent
    check that they are what the motion needs there: inverse dynamics at the end nodes with the
    transcription's one-sided second-order accelerations agrees to 1% (both estimate the same
    torque to O(dt^2); measured 0.2%)."""
    import pathlib

    urdf = pathlib.Path(__file__).resolve().parent.parent / "models" / "compass_walker.urdf"  # the checkout's
    path = tmp_path / "two-point.toml"
    path.write_text(BOUNDARY_VALUE_PROBLEM.format(urdf=urdf))
    out = tmp_path / "solved"
    assert main(["solve", str(path), "--out", str(out), "--no-report"]) == 0
    stdout = capsys.readouterr().out
    results = load_results(out)
    model = st.walking.Walker.compass(slope=0.0525).model
    ends = [np.array(model.inverse_dynamics(results.q[k], results.v[k], results.a[k])).ravel() for k in (0, -1)]
    np.testing.assert_allclose(results.tau[[0, -1]], ends, rtol=1e-2)
    interior = float(np.abs(results.tau[1:-1]).max())
    largest = float(np.abs(results.tau).max())
    assert largest > 1.3 * interior  # 359 against 256 N m: the ends matter
    assert (f"max |torque| {largest:.3g} N m (at the end nodes, where no dynamics is imposed, extrapolated from "
            "their neighbours)") in stdout
    assert "  duration 0.500000 s" in stdout
    assert "passive limit cycle: not searched: the motion is not periodic" in stdout
