"""OpenSim models in problem files (`[model] osim = "..."`) and in results folders.

A problem file may name an .osim file instead of a URDF; the problem is then built on
`Model.from_osim` (whose agreement with OpenSim itself is checked in tests/test_osim.py), and its
results folder records the .osim text, so that `spacetime view`/`report` rebuild the same model.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import spacetime as st
from spacetime.cli import main
from spacetime.errors import ProblemError
from spacetime.io.models import results_model

OSIM = "models/opensim/2D_gait.osim"  # found in the data folder (the checkout's or the installed one)

# 2D_gait's q: pelvis_tx, pelvis_ty, pelvis_tilt, hip/knee/ankle left, hip/knee/ankle right, lumbar.
# Standing (OpenSim's defaults are zero) to a posture 0.3 rad into each hip and knee over 0.4 s:
# every coordinate carries a torque (the pelvis's three are residual actuators, as in Moco's
# torque-driven studies), so any motion is feasible and the least-effort one is smooth.
START = [0.0, 0.95, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
END = [0.0, 0.95, 0.0, 0.3, -0.3, 0.0, 0.3, -0.3, 0.0, 0.0]


def problem_text(model_lines: str, extra: str = "") -> str:
    return f"""
name = "gait2d-bend"
description = "2D_gait bends both hips and knees in 0.4 s"

[model]
{model_lines}

[transcription]
name = "trapezoidal"
nodes = 8

[guess]
name = "linear_configuration"
initial = {START}
final = {END}
duration = 0.4

[[constraints]]
module = "fixed_state"
node = "initial"
q = {START}
v = {[0.0] * 10}

[[constraints]]
module = "fixed_state"
node = "final"
q = {END}
v = {[0.0] * 10}

[[constraints]]
module = "duration"
lower = 0.4
upper = 0.4

[[objectives]]
module = "torque_squared"
integral = true
{extra}
"""


def write(tmp_path, text: str):
    path = tmp_path / "gait2d.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_problem_file_builds_its_model_from_the_osim_file(tmp_path):
    """[model] osim builds the problem on Model.from_osim of that file: the same coordinates, the
    same inverse dynamics at a random state (the same Pinocchio model: equal to rounding, 1e-12),
    and every coordinate actuated by default (one-DoF joints)."""
    loaded = st.load_problem(write(tmp_path, problem_text(f'osim = "{OSIM}"')))
    model = loaded.problem.model
    direct = st.Model.from_osim(st.model.models_folder() / "opensim" / "2D_gait.osim")
    assert model.joint_names == direct.joint_names
    rng = np.random.default_rng(3)
    q, v = direct.random_state(rng)
    a = rng.normal(size=direct.nv)
    np.testing.assert_allclose(np.asarray(model.inverse_dynamics(q, v, a)).ravel(),
                               np.asarray(direct.inverse_dynamics(q, v, a)).ravel(), rtol=1e-12, atol=1e-12)
    assert loaded.problem.actuated == direct.joint_names
    assert loaded.metadata["model"]["osim"].endswith("2D_gait.osim")


@pytest.mark.parametrize("lines, key, words", [
    (f'osim = "{OSIM}"\nroot = "fixed"', "model.root", "does not go with osim"),
    (f'osim = "{OSIM}"\nurdf = "models/compass_walker.urdf"', "model.urdf", "does not go with osim"),
    ('osim = "no/such/model.osim"', "model.osim", "no such OpenSim model file 'no/such/model.osim'"),
])
def test_bad_osim_model_tables_are_refused_in_one_line(tmp_path, lines, key, words):
    """An .osim model with a root or a URDF besides, or a file that is not there, is one
    ProblemError line naming the file, the key and what is wrong."""
    path = write(tmp_path, problem_text(lines))
    with pytest.raises(ProblemError) as caught:
        st.load_problem(path)
    message = str(caught.value)
    assert "\n" not in message and str(path) in message and key in message and words in message


def test_a_walker_cannot_stand_on_an_osim_model(tmp_path):
    """A [walker] is built from a URDF; with [model] osim it is refused, naming [walker]."""
    walker = '\n[walker]\nstance_foot = "calcn_r"\nswing_foot = "calcn_l"\n'
    path = write(tmp_path, problem_text(f'osim = "{OSIM}"') + walker)
    with pytest.raises(ProblemError, match="walker.*needs a URDF model"):
        st.load_problem(path)


def test_an_osim_problem_solves_and_its_results_folder_rebuilds_the_model(tmp_path):
    """Solved from the command line, the results folder records the .osim text (not a URDF), and
    the model rebuilt from it is the same model: same names and inverse dynamics (1e-12, rounding),
    so views draw what was solved. The solve itself must converge (exit 0): with every coordinate
    actuated the problem is feasible."""
    out = tmp_path / "out"
    assert main(["solve", str(write(tmp_path, problem_text(f'osim = "{OSIM}"'))), "--no-report", "--quiet",
                 "--out", str(out)]) == 0
    record = json.loads((out / "result.json").read_text())["model"]
    assert set(record) == {"osim", "source", "derivatives"} and record["osim"].lstrip().startswith("<?xml")
    rebuilt = results_model(st.load_results(out))
    direct = st.Model.from_osim(st.model.models_folder() / "opensim" / "2D_gait.osim")
    assert rebuilt.joint_names == direct.joint_names and rebuilt.osim == direct.osim
    q, v = direct.random_state(np.random.default_rng(5))
    a = np.linspace(-1, 1, direct.nv)
    np.testing.assert_allclose(np.asarray(rebuilt.inverse_dynamics(q, v, a)).ravel(),
                               np.asarray(direct.inverse_dynamics(q, v, a)).ravel(), rtol=1e-12, atol=1e-12)
