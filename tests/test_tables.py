"""OpenSim tables (spacetime.tables, spacetime.external_loads): the example's .sto files read as OpenSim
4.6 reads them, Moco's TabOpLowPassFilter(6) reproduced, the ground reaction forces as OpenSim's
ExternalLoads give them, files spacetime writes read back by OpenSim, and every refusal in one line
naming the file and the line. The OpenSim numbers are stored by tests/data/tables/make_reference.py.

    python tests/test_tables.py   # rewrites tests/data/tables/written.sto and written.mot
"""

import json
import math
import pathlib

import numpy as np
import pytest

import spacetime as st
from spacetime.errors import ResultsError
from spacetime.external_loads import loads_by_body, read_external_loads
from spacetime.tables import (Table, butterworth_lowpass, coordinate_of, model_columns, model_coordinates,
                              natural_spline, natural_spline_of, pad, parse_table, read_table, table_text,
                              uniform_step, write_table)

HERE = pathlib.Path(__file__).resolve().parent
DATA = HERE / "data" / "tables"
OPENSIM = HERE.parent / "models" / "opensim"
GAIT = OPENSIM / "2D_gait.osim"
COORDINATES = OPENSIM / "referenceCoordinates.sto"
REFERENCE = json.loads((DATA / "tables.reference.json").read_text())


class Motion:
    """A bare trajectory: what the export reads (t and q)."""

    def __init__(self, t, q, v=None):
        self.t, self.q = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
        self.v = None if v is None else np.asarray(v, dtype=float)


def gait_model():
    return st.Model.from_osim(GAIT)


def written_files() -> dict[str, str]:
    """What spacetime writes for OpenSim to read (the reference script records what OpenSim reads):
    a table with state paths and a muscle column in radians, and the export of the reference
    coordinates as a motion of 2D_gait.osim (rotations in degrees)."""
    table = read_table(COORDINATES)
    extra = np.linspace(0.0, 1.0, table.times.size)[:, None]
    sto = Table(table.times, table.labels + ("/forceset/soleus_r/activation",), np.hstack([table.values, extra]),
                {"name": "written"})
    model = gait_model()
    data = model_columns(table, model)
    q = np.column_stack([data.q[name] for name in model.pinocchio.names[1:]])
    mot = st.io.opensim_motion(Motion(table.times, q), model, name="written")
    spline = natural_spline_of(data.times, q)
    states = st.io.opensim_states(Motion(table.times, q, spline(data.times, derivative=1)), model, name="written")
    return {"written.sto": table_text(sto), "written.mot": mot, "written_states.sto": table_text(states)}


def as_arrays(entry):
    return np.array(entry["times"]), np.array(entry["values"]), tuple(entry["labels"])


# --- reading --------------------------------------------------------------------------------------
def test_the_examples_tables_read_as_opensim_reads_them():
    """referenceCoordinates.sto and referenceGRF.sto: labels, times and values equal OpenSim 4.6's
    TimeSeriesTable exactly (both parse the same decimal text to the nearest double)."""
    for path, key in ((COORDINATES, "coordinates"), (OPENSIM / "referenceGRF.sto", "grf_table")):
        table = read_table(path)
        times, values, labels = as_arrays(REFERENCE[key])
        assert table.labels == labels
        np.testing.assert_array_equal(table.times, times)
        np.testing.assert_array_equal(table.values, values)
        assert table.metadata["inDegrees"] == "no" and not table.in_degrees


def test_a_table_opensim_wrote_reads_back():
    """opensim_written.sto (OpenSim's STOFileAdapter: an empty first line, version=3, OpenSimVersion
    and DataType headers) is the filtered table OpenSim held, to the 16 significant digits it
    writes (2e-15 relative)."""
    table = read_table(DATA / "opensim_written.sto")
    times, values, labels = as_arrays(REFERENCE["coordinates_filtered"])
    assert table.labels == labels and table.metadata["version"] == "3" and table.metadata["DataType"] == "double"
    np.testing.assert_allclose(table.times, times, rtol=2e-15)
    np.testing.assert_allclose(table.values, values, rtol=2e-15, atol=1e-300)


def test_column_labels_name_coordinates_by_path_or_plain_name():
    """State paths and OpenSim 3 names give (coordinate, value or speed); other columns give None."""
    assert coordinate_of("/jointset/hip_r/hip_flexion_r/value") == ("hip_flexion_r", "value")
    assert coordinate_of("/jointset/hip_r/hip_flexion_r/speed") == ("hip_flexion_r", "speed")
    assert coordinate_of("hip_flexion_r") == ("hip_flexion_r", "value")
    assert coordinate_of("hip_flexion_r_u") == ("hip_flexion_r", "speed")
    assert coordinate_of("/forceset/soleus_r/activation") is None


def test_degrees_convert_on_rotational_coordinates_only():
    """inDegrees=yes: the model's rotations (pelvis_tilt, a speed too) go to radians, pelvis_tx
    (a translation) stays in metres, whitespace-separated columns read as tab-separated ones."""
    text = ("motion\nversion=1\nnRows=2\nnColumns=5\ninDegrees=yes\nendheader\n"
            "time pelvis_tilt pelvis_tx /jointset/hip_r/hip_flexion_r/speed /forceset/soleus_r/activation\n"
            "0 90 0.5 180 0.25\n0.1 -45 0.75 -90 0.5\n")
    data = model_columns(parse_table(text, "motion.mot"), gait_model(), allow_unused=True)
    np.testing.assert_allclose(data.q["pelvis_tilt"], [math.pi / 2, -math.pi / 4], rtol=1e-15)
    np.testing.assert_array_equal(data.q["pelvis_tx"], [0.5, 0.75])
    np.testing.assert_allclose(data.v["hip_flexion_r"], [math.pi, -math.pi / 2], rtol=1e-15)
    assert data.unused == ("/forceset/soleus_r/activation",)
    assert model_coordinates(gait_model())["pelvis_ty"] == "translational"


def test_columns_that_name_no_coordinate_are_refused_unless_allowed():
    table = parse_table("x\nendheader\ntime\thip_flexion_r\tsomething_else\n0\t1\t2\n", "x.sto")
    with pytest.raises(ResultsError, match=r"^x\.sto: columns something_else name no coordinate of .*allow_unused"):
        model_columns(table, gait_model())
    assert model_columns(table, gait_model(), allow_unused=True).unused == ("something_else",)


@pytest.mark.parametrize("text, message", [
    ("version=1\ntime\ta\n0\t1\n", r"^bad\.sto: not an OpenSim table \(no 'endheader' line\)$"),
    ("name\nversion=1\noops\nendheader\ntime\ta\n", r"^bad\.sto:3: a header line must be key=value, got 'oops'$"),
    ("inDegrees=maybe\nendheader\ntime\ta\n", r"^bad\.sto: inDegrees must be yes or no, got 'maybe'$"),
    ("endheader\n", r"^bad\.sto: no column labels after 'endheader'$"),
    ("endheader\nt\ta\n", r"^bad\.sto:2: the first column must be 'time', got \['t'\]$"),
    ("endheader\ntime\ta\n0\t1\n0.1\n", r"^bad\.sto:4: 1 values, the labels name 2 columns$"),
    ("endheader\ntime\ta\n0\tx1\n", r"^bad\.sto:3: 'x1' is not a number$"),
    ("nRows=3\nendheader\ntime\ta\n0\t1\n", r"^bad\.sto: the header says nRows=3, the file has 1 rows$"),
    ("endheader\ntime\ta\n0.1\t1\n0\t1\n", r"^bad\.sto: time goes back at row 2 \(0\.0 after 0\.1\)$"),
    ("endheader\ntime\ta\ta\n0\t1\t2\n", r"^bad\.sto: column labels repeat: a$"),
])
def test_a_malformed_table_is_refused_in_one_line_naming_file_and_line(text, message):
    with pytest.raises(ResultsError, match=message):
        parse_table(text, "bad.sto")


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(ResultsError, match=r"nothing\.sto: no such file$"):
        read_table(tmp_path / "nothing.sto")


# --- writing --------------------------------------------------------------------------------------
def test_written_tables_read_back_identically(tmp_path):
    """17 significant digits: the doubles read back are the doubles written; the write is atomic
    (spacetime._files.write_file: no temporary file left)."""
    table = read_table(COORDINATES).filtered(6)
    path = write_table(tmp_path / "filtered.sto", table, name="filtered")
    back = read_table(path)
    assert back.labels == table.labels and back.metadata["name"] == "filtered"
    np.testing.assert_array_equal(back.times, table.times)
    np.testing.assert_array_equal(back.values, table.values)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["filtered.sto"]


def test_the_files_spacetime_writes_are_the_ones_opensim_read():
    """The committed files (tests/data/tables/written.*) are what spacetime writes today, so the
    reference script's record of what OpenSim reads from them is about the current writers."""
    for name, text in written_files().items():
        assert (DATA / name).read_text() == text, f"{name}: run `python tests/test_tables.py` and the reference script"


def test_opensim_reads_spacetimes_tables_and_motions():
    """OpenSim's TimeSeriesTable reads written.sto to the same labels and doubles; the exported
    motion (written.mot, degrees, 12 significant digits) converted by OpenSim's
    processAndConvertToRadians gives back the reference coordinates to 1e-11 relative (the
    digits written) and pelvis_tx/ty in metres unchanged."""
    times, values, labels = as_arrays(REFERENCE["written.sto"])
    table = read_table(DATA / "written.sto")
    assert labels == table.labels
    np.testing.assert_array_equal(times, table.times)
    np.testing.assert_array_equal(values, table.values)
    times, values, labels = as_arrays(REFERENCE["written.mot:radians"])
    original = read_table(COORDINATES)
    np.testing.assert_allclose(times, original.times, rtol=1e-11)
    for label, column in zip(labels, values.T):
        name = label.split("/")[-2] if label.startswith("/") else label
        expected = original.column(next(x for x in original.labels if coordinate_of(x)[0] == name))
        np.testing.assert_allclose(column, expected, rtol=1e-11, atol=1e-13, err_msg=label)


def test_opensim_takes_spacetimes_states_table_as_the_models_states():
    """written_states.sto (opensim_states of 2D_gait: state paths with OpenSim's joint names, q and
    v in SI units): OpenSim's StatesTrajectory.createFromStatesTable accepts it for 2D_gait.osim
    (muscle states missing) and its coordinates' values and speeds at each state are the columns,
    to the last bit."""
    table = read_table(DATA / "written_states.sto")
    assert table.labels[0] == "/jointset/groundPelvis/pelvis_tx/value"
    assert table.labels[10] == "/jointset/groundPelvis/pelvis_tx/speed"
    recorded = REFERENCE["written_states.sto:states"]
    for name, values in recorded["values"].items():
        path = next(label for label in table.labels if label.endswith(f"/{name}/value"))
        np.testing.assert_array_equal(values, table.column(path), err_msg=name)
    for name, speeds in recorded["speeds"].items():
        path = next(label for label in table.labels if label.endswith(f"/{name}/speed"))
        np.testing.assert_array_equal(speeds, table.column(path), err_msg=name)
    assert sorted(recorded["values"]) == sorted(gait_model().joint_names)


def test_states_of_a_urdf_model_use_opensim_3_names():
    """A model not read from an .osim file has no OpenSim joints: coordinate names and `_u`."""
    model = st.Model.from_urdf(HERE.parent / "models" / "compass_walker.urdf", root="revolute-y")
    states = st.io.opensim_states(Motion([0.0, 0.1], [[0.1, 0.2], [0.3, 0.4]], [[1.0, 2.0], [3.0, 4.0]]), model)
    assert states.labels == ("root_joint", "hip_joint", "root_joint_u", "hip_joint_u")
    np.testing.assert_array_equal(states.values, [[0.1, 0.2, 1.0, 2.0], [0.3, 0.4, 3.0, 4.0]])


# --- filtering ------------------------------------------------------------------------------------
def test_the_lowpass_filter_equals_mocos_on_the_reference_coordinates():
    """TabOpLowPassFilter(6) on referenceCoordinates.sto (not uniform: OpenSim resamples it at its
    smallest step with a quintic spline): the same 50 times exactly and values within 1e-9 (found:
    about 1e-14, the rounding of the spline solve and of 200 filter steps)."""
    filtered = read_table(COORDINATES).filtered(6)
    times, values, labels = as_arrays(REFERENCE["coordinates_filtered"])
    assert filtered.labels == labels
    np.testing.assert_array_equal(filtered.times, times)
    np.testing.assert_allclose(filtered.values, values, rtol=0, atol=1e-9)
    assert np.abs(filtered.values - values).max() < 1e-12  # what is found, for the record


def test_the_filter_of_a_uniform_table_equals_opensims_padded_output():
    """TableUtilities::filterLowpass(table, 10, pad=True) on a uniform table: the padded times and
    the filtered values equal OpenSim's to the last bit (the same operations in the same order)."""
    filtered = read_table(DATA / "uniform.sto").filtered(10.0, trim=False)
    times, values, _ = as_arrays(REFERENCE["uniform_filtered_padded"])
    np.testing.assert_allclose(filtered.times, times, rtol=0, atol=1e-15)
    np.testing.assert_allclose(filtered.values, values, rtol=0, atol=1e-13)


def test_the_filter_passes_a_slow_sine_and_removes_a_fast_one():
    """A third-order Butterworth run twice: gain |H|^2 = 1 / (1 + (f/fc)^6) per pass, so 1/2 at the
    cutoff after both passes; a sine at fc/4 keeps 1 - 2.4e-4 of its amplitude, one at 8 fc keeps
    3.8e-6. Checked in the middle of a long padded record, 1e-3 for the warping and the ends."""
    step, cutoff = 0.001, 6.0
    t = np.arange(4000) * step
    middle = slice(1500, 2500)
    for f, gain in ((cutoff / 4, 1 / (1 + (1 / 4) ** 6)), (cutoff, 0.5), (8 * cutoff, 1 / (1 + 8.0**6))):
        x = np.sin(2 * math.pi * f * t)
        y = butterworth_lowpass(step, cutoff, pad(x, 2000))[2000:6000]
        assert np.abs(y[middle]).max() == pytest.approx(gain, abs=1e-3)


def test_padding_reflects_and_negates_about_the_ends():
    """Signal::Pad: 2 x_0 - x_j before, 2 x_end - x_(end-j) after: a straight line stays straight."""
    np.testing.assert_array_equal(pad(np.array([0.0, 1.0, 3.0, 4.0]), 2), [-3.0, -1.0, 0.0, 1.0, 3.0, 4.0, 5.0, 7.0])
    line = np.arange(10.0)
    np.testing.assert_array_equal(pad(line, 5), np.arange(-5.0, 15.0))


def test_uniform_sampling_is_judged_as_opensim_judges_it():
    assert uniform_step(np.arange(10) * 0.1) == (True, pytest.approx(0.1))
    assert uniform_step(np.array(REFERENCE["coordinates"]["times"]))[0] is False


def test_a_bad_cutoff_or_a_short_table_is_refused():
    table = read_table(COORDINATES)
    with pytest.raises(ResultsError, match=r"referenceCoordinates\.sto: the low-pass cutoff frequency must be a "
                                           r"positive number \(Hz\), got -6$"):
        table.filtered(-6)
    short = Table(table.times[:3], table.labels, table.values[:3], source="short.sto")
    with pytest.raises(ResultsError, match=r"^short\.sto: filtering needs at least 4 rows, the table has 3$"):
        short.filtered(6)


# --- the spline -----------------------------------------------------------------------------------
def test_the_natural_spline_reproduces_quadratics_and_interpolates():
    """An interpolating natural quintic spline is exact on polynomials of degree <= 2 (they satisfy
    the end conditions s''' = s'''' = 0) and passes through its samples; its symbolic evaluation
    (casadi) equals the numeric one."""
    import casadi

    times = np.sort(np.random.default_rng(3).uniform(0, 1, 12))
    values = np.column_stack([1 + 2 * times - 3 * times**2, np.sin(5 * times)])
    at = np.linspace(times[0], times[-1], 37)
    np.testing.assert_allclose(natural_spline(times, values, at)[:, 0], 1 + 2 * at - 3 * at**2, atol=1e-12)
    np.testing.assert_allclose(natural_spline(times, values, times), values, atol=1e-12)
    spline = natural_spline_of(times, values)
    t = casadi.SX.sym("t", 1, at.size)
    symbolic = casadi.Function("s", [t], [spline(t), spline(t, derivative=1)])(at.reshape(1, -1))
    np.testing.assert_allclose(np.array(symbolic[0]).T, spline(at), atol=1e-13)
    np.testing.assert_allclose(np.array(symbolic[1])[0], 2 - 6 * at, atol=1e-9)


# --- ground reaction forces -----------------------------------------------------------------------
def test_ground_reaction_forces_equal_opensims_external_loads():
    """referenceGRF.xml with referenceGRF.sto: per ExternalForce the body, the frames and the force,
    point and torque at every sample time equal what OpenSim's ExternalForce gives (its cubic
    GCVSpline through the samples, evaluated at them: 1e-9 relative to the largest force, OpenSim's
    spline returns its samples to rounding)."""
    loads = read_external_loads(OPENSIM / "referenceGRF.xml")
    assert sorted(loads) == sorted(REFERENCE["external_loads"])
    for name, expected in REFERENCE["external_loads"].items():
        load = loads[name]
        assert (load.body, load.force_frame, load.point_frame) == (expected["body"], expected["force_frame"],
                                                                    expected["point_frame"])
        for part in ("force", "point", "torque"):
            np.testing.assert_allclose(getattr(load, part), expected[part], rtol=0, atol=1e-9 * 1500, err_msg=part)
    right = loads["Right_GRF"]
    assert loads_by_body(loads) == {"calcn_r": [right], "calcn_l": [loads["Left_GRF"]]}
    assert right.columns[:3] == ("ground_force_r_vx", "ground_force_r_vy", "ground_force_r_vz")


def test_external_loads_errors_name_file_and_force(tmp_path):
    xml = (OPENSIM / "referenceGRF.xml").read_text()
    bad = tmp_path / "grf.xml"
    bad.write_text(xml.replace("ground_force_r_v<", "ground_force_<"))
    with pytest.raises(ResultsError, match=r"grf\.xml: ExternalForce 'Right_GRF': identifier 'ground_force_' matches "
                                           r"12 columns of .*referenceGRF\.sto .*it must match three"):
        read_external_loads(bad, OPENSIM / "referenceGRF.sto")
    bad.write_text(xml.replace("<datafile>referenceGRF.sto</datafile>", ""))
    with pytest.raises(ResultsError, match=r"grf\.xml: ExternalLoads has no <datafile>; give the data file$"):
        read_external_loads(bad)
    bad.write_text("<OpenSimDocument><Model/></OpenSimDocument>")
    with pytest.raises(ResultsError, match=r"grf\.xml: no ExternalLoads element \(root <OpenSimDocument>\)$"):
        read_external_loads(bad)
    bad.write_text("<Open")
    with pytest.raises(ResultsError, match=r"grf\.xml: not an XML file"):
        read_external_loads(bad)


if __name__ == "__main__":
    for file_name, content in written_files().items():
        (DATA / file_name).write_text(content)
