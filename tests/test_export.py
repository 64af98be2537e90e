"""OpenSim motion files: the header OpenSim's Storage reader expects, and coordinates in degrees
(rotations) or metres (translations), checked against rotations built in the test."""

import math
import pathlib

import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from spacetime.io.export import MOTION_FILE

MODELS = pathlib.Path(__file__).resolve().parent.parent / "models"


class Motion:
    """A bare trajectory: what the export reads (t and q)."""

    def __init__(self, t, q):
        self.t, self.q = np.asarray(t, dtype=float), np.asarray(q, dtype=float)


def test_a_compass_walker_motion_file_has_opensims_header_and_degrees(tmp_path):
    t = np.linspace(0.0, 0.7, 8)
    q = np.column_stack([np.linspace(-0.27, 0.27, 8), np.linspace(0.54, -0.54, 8)])
    model = st.Model.from_urdf(MODELS / "compass_walker.urdf", root="revolute-y")
    path = st.io.write_opensim_motion(tmp_path / MOTION_FILE, Motion(t, q), model)
    lines = path.read_text().splitlines()
    assert lines[:7] == ["trajectory", "version=1", "nRows=8", "nColumns=3", "inDegrees=yes", "endheader",
                         "time\troot_joint\thip_joint"]
    table = np.array([[float(x) for x in line.split("\t")] for line in lines[7:]])
    np.testing.assert_allclose(table[:, 0], t, rtol=1e-11)
    np.testing.assert_allclose(table[:, 1:], q * 180 / math.pi, rtol=1e-11)  # 12 significant digits written
    header, labels, read = st.io.read_opensim_motion(path)
    assert header["inDegrees"] == "yes" and labels[0] == "time" and read.shape == (8, 3)


def body_fixed_xyz(rx, ry, rz):
    """R = Rx(rx) Ry(ry) Rz(rz): rotations about the body's x, then its new y, then its new z."""
    c, s = np.cos([rx, ry, rz]), np.sin([rx, ry, rz])
    x = np.array([[1, 0, 0], [0, c[0], -s[0]], [0, s[0], c[0]]])
    y = np.array([[c[1], 0, s[1]], [0, 1, 0], [-s[1], 0, c[1]]])
    z = np.array([[c[2], -s[2], 0], [s[2], c[2], 0], [0, 0, 1]])
    return x @ y @ z


def test_a_free_flyer_root_becomes_euler_angles_and_translations():
    """OpenSim's FreeJoint: body-fixed X-Y-Z angles then x, y, z. The angles written must give back
    the orientation of Pinocchio's quaternion, and the translations its position."""
    model = st.Model.from_urdf(MODELS / "compass_walker.urdf", root="free-flyer")
    rng = np.random.default_rng(1)
    q = np.array([pin.integrate(model.pinocchio, pin.neutral(model.pinocchio), rng.normal(size=model.nv))
                  for _ in range(5)])
    _, labels, table = read(st.io.opensim_motion(Motion(np.arange(5.0), q), model))
    assert labels == ["time", "root_joint_rx", "root_joint_ry", "root_joint_rz", "root_joint_tx", "root_joint_ty",
                      "root_joint_tz", "hip_joint"]
    for row, configuration in zip(table, q):
        rotation = pin.Quaternion(configuration[6], *configuration[3:6]).toRotationMatrix()  # (w, x, y, z)
        np.testing.assert_allclose(body_fixed_xyz(*np.radians(row[1:4])), rotation, atol=1e-10)
        np.testing.assert_allclose(row[4:7], configuration[:3], rtol=1e-11)
        assert row[7] == pytest.approx(math.degrees(configuration[7]), rel=1e-11)


def read(text: str):
    lines = text.splitlines()
    end = lines.index("endheader")
    return lines[:end], lines[end + 1].split("\t"), np.array([[float(x) for x in l.split("\t")] for l in lines[end + 2:]])


def test_a_sagittal_root_gets_translations_in_metres_and_the_pitch_in_degrees():
    model = st.Model.from_urdf(MODELS / "compass_walker.urdf", root="planar-xz")
    q = np.array([[0.1, 0.2, 0.3, -0.4]])
    _, labels, table = read(st.io.opensim_motion(Motion([0.0], q), model))
    assert labels == ["time", "root_joint_tx", "root_joint_tz", "root_joint_ry", "hip_joint"]
    np.testing.assert_allclose(table[0, 1:], [0.1, 0.2, math.degrees(0.3), math.degrees(-0.4)], rtol=1e-11)


def test_a_joint_opensim_cannot_take_is_refused_by_name():
    model = st.Model.from_pinocchio(pin.buildModelFromXML(
        (MODELS / "compass_walker.urdf").read_text(), pin.JointModelPlanar()))  # (x, y, cos, sin)
    with pytest.raises(st.ResultsError, match=r"joint 'root_joint': no OpenSim coordinates for a JointModelPlanar"):
        st.io.opensim_motion(Motion([0.0], [pin.neutral(model.pinocchio)]), model)


def test_a_trajectory_that_does_not_fit_the_model_is_refused():
    model = st.Model.from_urdf(MODELS / "compass_walker.urdf", root="revolute-y")
    with pytest.raises(st.ResultsError, match=r"OpenSim export: q has shape \(1, 3\), the model .* has nq = 2"):
        st.io.opensim_motion(Motion([0.0], [[0.0, 0.0, 0.0]]), model)
