"""Reports and animations of motions with a floating base and contacts: the example-robot-data
squat (free-flyer, four feet held) and the jump's take-off and flight (planar-xz, a multiphase
motion whose feet leave the ground).

What is checked, and against what:
- `spacetime solve solo-squat` writes its whole report from the command line (it used to fail
  drawing a phase portrait of a quaternion), with the base's motion and the contact forces;
- the plotted base orientation is the quaternion's, converted independently here (a rotation
  matrix from Pinocchio);
- the animation's contact points are the held frames' positions, from Pinocchio's kinematics on
  the solved nodes, and its force arrows start at the point and lie along the recorded force;
- a multiphase folder records each frame's force in the phases where it is held and NaN in flight.
"""

from __future__ import annotations

import pathlib

import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from spacetime.views import plots
from spacetime.views import scene, view
from spacetime.cli import main
from conftest import import_example
from spacetime.views.report import summary_rows

MUSCLE_PLOTS = ("muscle_activations", "muscle_forces", "ground_reaction_forces")  # force elements' pages
JUMPER = pathlib.Path(__file__).resolve().parent.parent / "models" / "jumper.urdf"


@pytest.fixture(scope="module")
def squat(tmp_path_factory):
    folder = tmp_path_factory.mktemp("squat") / "solo"
    assert main(["solve", "solo-squat", "--quiet", "--out", str(folder)]) == 0
    return st.load_results(folder)


@pytest.fixture(scope="module")
def take_off(tmp_path_factory):
    """The README's stance + flight of the jumper, written as one multiphase results folder."""
    leg = st.Model.from_urdf(JUMPER, root="planar-xz")
    motion, guesses = import_example("jump", "jump").jump_problem(leg, 0.3, take_off="flat", touch_down="flat")
    problem = st.MultiphaseProblem([motion.phases[0], st.Phase(motion.phases[1].problem, "identity")])
    solution = st.solve_multiphase(problem, guesses[:2], progress=False, check_discretisation=False)
    assert solution.success, solution.status
    metadata, trajectory = st.io.multiphase_results(solution)
    metadata["model"] = st.io.results.model_record(leg)
    folder = tmp_path_factory.mktemp("jump") / "take-off"
    st.write_results(folder, metadata, trajectory)
    return solution, st.load_results(folder), leg


@pytest.mark.slow
def test_the_squat_report_is_written_from_the_command_line(squat):
    """Every plot the folder has data for is in the report and in plots/, the base and contact
    plots among them; the phase portrait (per one-coordinate joint) skips the quaternion."""
    names = plots.plots_for(squat)
    assert {"base_motion", "contact_forces", "phase_portrait"} <= set(names)
    page = (squat.folder / "report.html").read_text()
    for name in names:
        assert (squat.folder / "plots" / f"{name}.png").stat().st_size > 10_000
        assert f'id="plot-{name}"' in page
    assert "No 3-D animation" not in page
    joints = [name for name, _, _ in plots._joints(squat)]
    assert joints == squat.trajectory.actuated  # the 12 leg joints; the base is not a joint here


@pytest.mark.slow
def test_the_plotted_base_orientation_is_the_quaternions(squat):
    """Roll, pitch, yaw of the plot rebuild the base's rotation matrix (Pinocchio's, from the
    quaternion) to rounding: 1e-12."""
    figure = plots.base_motion(squat)
    angles = np.radians(np.column_stack([line.get_ydata() for line in figure.axes[1].get_lines()[:3]]))
    for q, (roll, pitch, yaw) in zip(squat.q, angles):
        expected = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()  # (w, x, y, z)
        built = pin.utils.rotate("z", yaw) @ pin.utils.rotate("y", pitch) @ pin.utils.rotate("x", roll)
        np.testing.assert_allclose(built, expected, atol=1e-12)


@pytest.mark.slow
def test_the_squat_animation_holds_the_feet_and_draws_their_forces(squat):
    """The animation's contact points are the feet, from Pinocchio's kinematics on the solved
    nodes: at every frame that falls on a node, to 1e-9 m. Between nodes the animation interpolates
    q on the Lie group, and the feet wander by that interpolation's error (measured 0.28 mm at 11
    nodes; accepted 1 mm), not by the height of the squat (8 cm). The forces at the first and last
    frames are the recorded ones."""
    model = st.io.results.results_model(squat)
    played = view.motion(squat, model)
    data = model.pinocchio.createData()
    frames = list(squat.metadata["contact_forces"])
    on_nodes = 0
    for k, t in enumerate(squat.t):
        row = np.flatnonzero(np.abs(played.times - (t - squat.t[0])) < 1e-9)
        if row.size:
            pin.framesForwardKinematics(model.pinocchio, data, squat.q[k])
            feet = np.array([data.oMf[model.frame_id(f)].translation for f in frames])
            np.testing.assert_allclose(played.contact_points[row[0]], feet, atol=1e-9)
            on_nodes += 1
    assert on_nodes == len(squat.t)  # 60 frames per second, a node every 0.1 s
    assert np.ptp(played.contact_points, axis=0).max() < 1e-3
    recorded = np.stack([np.asarray(squat.metadata["contact_forces"][f]["N"]) for f in frames], axis=1)
    np.testing.assert_allclose(played.contact_forces[0], recorded[0], atol=1e-9)
    np.testing.assert_allclose(played.contact_forces[-1], recorded[-1], atol=1e-9)


class _Frame(dict):
    """A stand-in for meshcat's animation frame: records each path's transform and scale."""

    def __getitem__(self, path):
        return self.setdefault(path, _Node())


class _Node:
    def __init__(self):
        self.children, self.transform, self.scale = {}, None, None

    def __getitem__(self, name):
        return self.children.setdefault(name, _Node())

    def set_transform(self, matrix):
        self.transform = matrix

    def set_property(self, key, kind, value):
        self.scale = value


def test_a_force_arrow_starts_at_its_contact_and_lies_along_its_force():
    """The drawn cylinder (meshcat's: axis y, length 1, centred) after its transform and scale
    runs from the contact point to point + L f/|f|, L = ARROW_LENGTH * height for the largest
    force and in proportion for the others; a frame out of contact (NaN) is shrunk to nothing."""
    points = np.array([[[0.1, 0.2, 0.0], [0.5, -0.1, 0.0], [0.0, 0.0, 0.0]]])
    forces = np.array([[[3.0, -4.0, 12.0], [0.0, 0.0, 6.5], [np.nan, np.nan, np.nan]]])
    played = view.Motion(np.zeros(1), np.zeros((1, 1)), None, np.zeros((1, 0, 3)), np.zeros((1, 0, 3)),
                         np.zeros((1, 0)), 1, None, 0.0, "", points, forces)
    frame = _Frame()
    height = 0.8
    scene.set_force_arrows(frame, played, 0, height)
    for j, (point, force) in enumerate(zip(points[0], forces[0])):
        node = frame[f"{scene.ROOT}/forces/{j:02d}"]
        length = node["arrow"].scale[1]
        ends = [node.transform @ np.r_[0.0, s * length / 2, 0.0, 1.0] for s in (-1, 1)]
        if j == 2:
            assert length < 1e-5
            continue
        expected = scene.ARROW_LENGTH * height * np.linalg.norm(force) / 13.0
        assert length == pytest.approx(expected, rel=1e-12)
        np.testing.assert_allclose(ends[0][:3], point, atol=1e-12)
        np.testing.assert_allclose(ends[1][:3], point + expected * force / np.linalg.norm(force), atol=1e-12)


@pytest.mark.slow
def test_a_multiphase_folder_records_the_forces_of_the_held_phases_only(take_off):
    """Stance rows carry the stance phase's solved forces exactly; flight rows are NaN (written as
    JSON null, read back as NaN), and the contact plot and the phase boundary are drawn."""
    solution, results, leg = take_off
    stance, flight = solution.phases
    for frame in ("heel", "toe"):
        force = np.asarray(results.metadata["contact_forces"][frame]["N"], dtype=float)
        assert force.shape == (stance.nodes + flight.nodes, 2)
        np.testing.assert_allclose(force[:stance.nodes], stance.forces[frame], atol=1e-12)
        assert np.isnan(force[stance.nodes:]).all()
    # planar-xz base and contacts, no walker, no force elements: every plot but the Floquet
    # multipliers (no limit cycle) and the element states, muscles and smooth-contact forces (none)
    assert plots.plots_for(results) == [name for name in plots.PLOTS
                                        if name not in ("floquet_multipliers", "element_states", *MUSCLE_PLOTS)]
    figure = plots.contact_forces(results)
    boundaries = [line.get_xdata()[0] for line in figure.axes[0].get_lines() if line.get_linestyle() == ":"]
    assert boundaries == [pytest.approx(stance.period)]
    played = view.motion(results, leg)
    in_flight, in_stance = played.times > stance.period + 1e-9, played.times < stance.period - 1e-9
    assert np.isnan(played.contact_forces[in_flight]).all() and np.isfinite(played.contact_forces[in_stance]).all()


@pytest.mark.slow
def test_the_multiphase_summary_lists_its_phases(take_off):
    solution, results, _ = take_off
    rows = dict(summary_rows(results))
    assert rows["iterations"] == str(solution.iterations)
    assert rows["duration"].startswith(f"{solution.period:.6g}")
    assert rows["phase stance"].startswith(f"from 0 s for {solution.phases[0].period:.4g} s")
    assert "phase flight" in rows
