"""spacetime against live OpenSim (the `[opensim]` extra, `pip install opensim`) at fresh random
states of 2D_gait.osim, and spacetime's table readers and writers against OpenSim's TimeSeriesTable.

The JSON references of tests/data/osim/ (test_osim.py, test_muscles.py, test_smooth_contact.py) stay:
they need no OpenSim. These tests ask OpenSim itself, at states drawn anew (the seed is
SPACETIME_OPENSIM_SEED, default 46), through tests/data/osim/opensim_live.py run in a child process:
OpenSim's wheel carries its own libcasadi (3.7), and `import opensim` and spacetime's casadi (3.8)
cannot share a process (either import order ends in an ImportError for an undefined symbol). The
child is `SPACETIME_OPENSIM_PYTHON`, else this Python when it has opensim; without either the tests
are skipped, saying so.

What is checked, and against what (each OpenSim's number at the same state):
- the mass matrix (Simbody's calcM) and the inverse dynamics with forces off: 1e-12 relative, double
  precision on a few dozen operations (as test_osim.py);
- each muscle's length, lengthening velocity, moment arms (GeometryPath::computeMomentArm) and tendon
  force at the drawn activation: 1e-9 relative (measured 3e-14 in test_muscles.py; the issue's bound);
- the foot contacts' generalized forces (inverse dynamics residual with and without them): 1e-9 of the
  larger of the force and the body weight's moment about 1 m (as test_smooth_contact.py);
- read_table of shipped .sto files and of the .sto and .mot that spacetime writes (muscle states under
  /forceset/<muscle>/activation) gives TimeSeriesTable's labels, times and values (to the printed digits).
"""

from __future__ import annotations

import functools
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import spacetime as st
from spacetime.model.smooth_contact import SmoothContactSet
from spacetime.tables import read_table

HERE = pathlib.Path(__file__).resolve().parent
SCRIPT = HERE / "data" / "osim" / "opensim_live.py"
OPENSIM = st.model.models_folder() / "opensim"
GAIT = OPENSIM / "2D_gait.osim"
STATES = 6
TIGHT = 1e-12
RELATIVE = 1e-9
WEIGHT_MOMENT = 62.0 * 9.80665 * 1.0  # N m: 2D_gait's weight about 1 m


@functools.cache
def opensim_python() -> str | None:
    """A Python that can import opensim: SPACETIME_OPENSIM_PYTHON, else this one; None if neither."""
    for candidate in (os.environ.get("SPACETIME_OPENSIM_PYTHON"), sys.executable):
        if not candidate:
            continue
        try:
            found = subprocess.run([candidate, "-c", "import opensim"], capture_output=True, timeout=120)
        except (OSError, subprocess.TimeoutExpired):
            continue
        if found.returncode == 0:
            return candidate
    return None


pytestmark = pytest.mark.skipif(opensim_python() is None, reason="OpenSim is not installed: `pip install opensim` "
                                "(the [opensim] extra), or SPACETIME_OPENSIM_PYTHON=a Python that has it")


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """A states .sto and a motion .mot written by spacetime from a muscle-driven trajectory (the muscle
    arm's, at made-up activations and excitations)."""
    from spacetime.io.export import write_opensim_motion, write_opensim_states
    from spacetime.io.results import Trajectory

    model = st.Model.from_osim(HERE / "data" / "osim" / "muscle_arm.osim")
    t = np.linspace(0.0, 0.5, 11)
    trajectory = Trajectory(t=t, q=np.sin(t)[:, None], v=np.cos(t)[:, None], a=-np.sin(t)[:, None],
                            tau=np.zeros((11, 0)), joint_names=["elbow_flexion"], actuated=[],
                            x=np.column_stack([0.1 + t, 0.2 + t / 2]), u=np.column_stack([0.3 + 0 * t, 0.4 + t]),
                            state_names=["flexor/activation", "extensor/activation"],
                            control_names=["flexor/excitation", "extensor/excitation"])
    folder = tmp_path_factory.mktemp("tables")
    return (write_opensim_states(folder / "states.sto", trajectory, model),
            write_opensim_motion(folder / "motion.mot", trajectory, model))


@pytest.fixture(scope="module")
def reference(written):
    seed = int(os.environ.get("SPACETIME_OPENSIM_SEED", "46"))
    tables = [OPENSIM / "referenceCoordinates.sto", OPENSIM / "referenceGRF.sto", *written]
    run = subprocess.run([opensim_python(), str(SCRIPT), str(seed), str(STATES), *map(str, tables)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout)


@pytest.fixture(scope="module")
def gait():
    return st.Model.from_osim(GAIT)


def vectors(model, names, entry, acceleration: bool = False):
    q, v, a = np.zeros(model.nq), np.zeros(model.nv), np.zeros(model.nv)
    for name in names:
        q[model.configuration_index(name)] = entry["q"][name]
        v[model.velocity_index(name)] = entry["u"][name]
        if acceleration:
            a[model.velocity_index(name)] = entry["udot"][name]
    return q, v, a


def test_the_child_is_opensim_4_6(reference):
    """The references come from OpenSim 4.6 (the version the JSON references and Moco's example use)."""
    assert reference["opensim"].startswith("4.6")
    assert len(reference["skeleton"]) == len(reference["states"]) == STATES


def test_mass_matrix_and_inverse_dynamics_match_opensim(reference, gait):
    """calcM and the inverse dynamics (gravity only) at OpenSim's random states: 1e-12 relative."""
    names = reference["coordinates"]
    rows = [gait.velocity_index(name) for name in names]
    for entry in reference["skeleton"]:
        q, v, a = vectors(gait, names, entry, acceleration=True)
        M = np.array(gait.mass_matrix(q))[np.ix_(rows, rows)]
        expected = np.array(entry["mass_matrix"])
        np.testing.assert_allclose(M, expected, rtol=0, atol=TIGHT * np.abs(expected).max())
        tau = np.array(gait.inverse_dynamics(q, v, a)).ravel()[rows]
        expected = np.array([entry["inverse_dynamics"][name] for name in names])
        np.testing.assert_allclose(tau, expected, rtol=0, atol=TIGHT * max(1.0, np.abs(expected).max()))


def test_muscles_match_opensim(reference, gait):
    """Lengths, lengthening velocities, moment arms and tendon forces of the 18 muscles: 1e-9 relative
    (moment arms and velocities against the largest of their kind: they cross zero)."""
    names, muscles = reference["coordinates"], gait.muscles
    assert list(muscles.names) == reference["muscles"]
    rows = [gait.velocity_index(name) for name in names]
    for entry in reference["states"]:
        q, v, _ = vectors(gait, names, entry)
        a = np.array([entry["activation"][m] for m in muscles.names])
        expected = {key: np.array([entry["muscles"][m][key] for m in muscles.names])
                    for key in ("length", "lengthening_velocity", "tendon_force")}
        np.testing.assert_allclose(np.array(muscles.lengths(q)).ravel(), expected["length"], rtol=RELATIVE)
        velocity = np.array(muscles.velocities(q, v)).ravel()
        np.testing.assert_allclose(velocity, expected["lengthening_velocity"], rtol=0,
                                   atol=RELATIVE * np.abs(expected["lengthening_velocity"]).max())
        arms = np.array(muscles.moment_arms(q))[:, rows]
        expected_arms = np.array([[entry["muscles"][m]["moment_arms"][c] for c in names] for m in muscles.names])
        np.testing.assert_allclose(arms, expected_arms, rtol=0, atol=RELATIVE * np.abs(expected_arms).max())
        np.testing.assert_allclose(np.array(muscles.forces(q, v, a)).ravel(), expected["tendon_force"],
                                   rtol=RELATIVE, atol=RELATIVE)


def test_contact_forces_match_opensim(reference, gait):
    """The four smooth contacts' generalized forces with the lowest sphere 0-2 cm into the floor:
    1e-9 of the larger of the force and the weight's moment; every state has a force (a foot down)."""
    names = reference["coordinates"]
    contacts = SmoothContactSet.from_osim(GAIT, gait)
    rows = [gait.velocity_index(name) for name in names]
    for entry in reference["states"]:
        q, v, _ = vectors(gait, names, entry)
        expected = np.array([entry["contact_generalized_force"][name] for name in names])
        actual = np.array(contacts.generalized_forces(q, v)).ravel()[rows]
        assert np.abs(expected).max() > 1.0  # in contact: OpenSim finds a force
        assert np.abs(actual - expected).max() <= RELATIVE * max(np.abs(expected).max(), WEIGHT_MOMENT)


def test_tables_read_as_opensims_time_series_table(reference, written):
    """read_table gives TimeSeriesTable's labels, times and values for Moco's reference files and for
    the files spacetime writes: the states .sto (its muscle activations under OpenSim's state names,
    /forceset/<muscle>/activation) and the .mot with the excitations (/forceset/<muscle>). Values to
    1e-9 relative: both parse the same printed digits."""
    states, motion = written
    tables = reference["tables"]
    for path, table in tables.items():
        mine = read_table(path)
        assert list(mine.labels) == table["labels"], path
        np.testing.assert_allclose(mine.times, table["times"], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(mine.values, np.array(table["values"]), rtol=1e-9, atol=1e-12)
    assert "/forceset/flexor/activation" in tables[str(states)]["labels"]
    assert "/jointset/elbow/elbow_flexion/value" in tables[str(states)]["labels"]
    assert {"/forceset/flexor/activation", "/forceset/flexor"} <= set(tables[str(motion)]["labels"])
