"""Force elements in problem files (`[[forces]]` tables), and the gait modules named in files.

What is checked, and against what:
- each built-in type builds the element the Python API builds with the same parameters (equal
  dataclasses: the same muscles, the same contact spheres read by SmoothContacts.from_osim);
- a bad table (unknown type, unknown key, wrong value, missing parameter, repeated name) is one
  ProblemError line naming the file, the line, the table's index, the key and the choices;
- Moco's example2DWalking goals and constraints (state tracking, control effort with exponent and
  displacement, torque effort, average speed, mirror periodicity, state and control bounds) are
  nameable with their parameters: tests/data/problems/gait2d-modules.toml builds on 2D_gait with its
  muscles and contacts, and each module holds the file's values;
- the JSON schema (`spacetime schema`) accepts the shipped test files and refuses what the loader refuses;
- a multiphase file takes shared and per-phase [[forces]];
- `spacetime solve FILE` of tests/data/problems/muscle-arm-reach.toml solves from the command line,
  the flexor (the agonist) doing the work, and the folder records the element.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

import spacetime as st
from spacetime.cli import main
from spacetime.errors import ProblemError
from spacetime.problem.forces import FirstOrderTorque, JointSpring, Muscles, SmoothContacts

DATA = pathlib.Path(__file__).resolve().parent / "data"
PROBLEMS = DATA / "problems"
ARM_FILE = PROBLEMS / "muscle-arm-reach.toml"
GAIT_FILE = PROBLEMS / "gait2d-modules.toml"
GAIT = st.model.models_folder() / "opensim" / "2D_gait.osim"


def write(tmp_path, text: str, name: str = "forces.toml") -> pathlib.Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def arm_text(forces: str) -> str:
    """The muscle arm's reach with these [[forces]] tables (the arm file's own replaced)."""
    text = ARM_FILE.read_text()
    start = text.index("[[forces]]")
    end = text.index("[transcription]")
    osim = (DATA / "osim" / "muscle_arm.osim").as_posix()
    return text[:start].replace('"../osim/muscle_arm.osim"', f'"{osim}"') + forces + "\n" + text[end:]


def test_each_built_in_type_builds_the_element_of_the_python_api(tmp_path):
    """[[forces]] of each type gives the dataclass the Python API gives for the same parameters:
    Muscles, SmoothContacts.from_osim of the [model]'s file (every sphere and parameter equal),
    FirstOrderTorque and JointSpring with their keys; a table without a name is named after its type."""
    loaded = st.load_problem(GAIT_FILE, check=False)
    muscles, contacts = loaded.problem.forces
    assert muscles == Muscles("muscles", ignore_tendon_compliance=True)
    assert contacts == SmoothContacts.from_osim(GAIT, name="contacts")
    assert len(contacts.contacts) == 4
    forces = """
[[forces]]
type = "first_order_torque"
name = "motor"
joint = "elbow_flexion"
peak = 12.5
time_constant = 0.03
lower = -1.0
upper = 1.0

[[forces]]
type = "joint_spring"
joint = "elbow_flexion"
stiffness = 3.0
rest = 0.2
damping = 0.1
"""
    elements = st.load_problem(write(tmp_path, arm_text(forces))).problem.forces
    assert elements == [FirstOrderTorque("motor", joint="elbow_flexion", peak=12.5, time_constant=0.03, lower=-1.0, upper=1.0),
                        JointSpring("joint_spring", joint="elbow_flexion", stiffness=3.0, rest=0.2, damping=0.1)]


@pytest.mark.parametrize("forces, key, words", [
    ('type = "musles"', "forces[0].type", "unknown force element type 'musles'; force element types: "
                                          "coordinate_actuator, first_order_torque, joint_spring, muscles, smooth_contacts"),
    ('type = 3', "forces[0].type", "must be a string, got int 3"),
    ('type = "muscles"\nstrength = 2', "forces[0].strength",
     "'muscles' has no parameter 'strength'; parameters: ignore_tendon_compliance"),
    ('type = "muscles"\nignore_tendon_compliance = "yes"', "forces[0].ignore_tendon_compliance",
     "must be true or false (muscles.ignore_tendon_compliance), got a string ('yes')"),
    ('type = "first_order_torque"\njoint = "elbow_flexion"\npeak = "big"', "forces[0].peak",
     "must be a finite number (first_order_torque.peak), got a string ('big')"),
    ('type = "first_order_torque"\njoint = "elbow_flexion"\ntime_constant = -1.0', "forces[0]",
     "time_constant must be positive"),
    ('type = "smooth_contacts"\nfile = "no/such.osim"', "forces[0].file", "no such file 'no/such.osim'"),
    ('type = "muscles"\n\n[[forces]]\ntype = "muscles"', "forces[1]",
     "'muscles' is also the name of forces[0]; force element names are unique"),
    ('type = "package.module:Element"', "forces[0].type", "would import 'package.module'"),
])
def test_bad_force_tables_are_refused_in_one_line(tmp_path, forces, key, words):
    """Each mistake is one ProblemError line: the file, the line of the table, the table's index
    and key, what is wrong and what is accepted."""
    path = write(tmp_path, arm_text(f"[[forces]]\n{forces}\n"))
    with pytest.raises(ProblemError) as caught:
        st.load_problem(path)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{path}: line ") and f"{key}" in message, message
    assert words in message, message


def test_an_element_the_model_cannot_take_is_refused_naming_the_file(tmp_path):
    """Muscles on a URDF model (which has none): the element's own message, with the file's name."""
    text = (pathlib.Path(__file__).resolve().parent.parent / "problems" / "restricted-hip.toml").read_text()
    urdf = st.model.models_folder() / "compass_walker.urdf"
    text = text.replace('urdf = "models/compass_walker.urdf"', f'urdf = "{urdf.as_posix()}"')
    path = write(tmp_path, text + '\n[[forces]]\ntype = "muscles"\n')
    with pytest.raises(ProblemError) as caught:
        st.load_problem(path)
    message = str(caught.value)
    assert "\n" not in message and str(path) in message and "has no muscles" in message


def test_moco_gait_modules_are_nameable_with_their_parameters():
    """gait2d-modules.toml builds (its NLP too: check=True) on 2D_gait with muscles and contacts,
    and each module holds the values the file gives (weights, exponents, patterns, the reference
    file found in the data folder, the speed's joint)."""
    loaded = st.load_problem(GAIT_FILE)
    constraints = {type(c).__name__: c for c in loaded.problem.constraints}
    objectives = {type(o).__name__: o for o in loaded.problem.objectives}
    assert constraints["Periodicity"].transition == "mirror" and constraints["Periodicity"].exclude == ["pelvis_tx"]
    assert constraints["StatePeriodicity"].mirror is True
    assert (constraints["AverageSpeed"].speed, constraints["AverageSpeed"].joint) == (1.2, "pelvis_tx")
    assert (constraints["StateBounds"].pattern, constraints["StateBounds"].lower) == (".*/activation", 0.02)
    assert (constraints["ControlBounds"].upper, constraints["ControlBounds"].node) == (0.9, "all")
    tracking = objectives["StateTracking"]
    assert pathlib.Path(tracking.file) == st.model.models_folder() / "opensim" / "referenceCoordinates.sto"
    assert (tracking.lowpass, tracking.speeds, tracking.weights) == (6.0, "derivative", {"pelvis_tx": 0.0})
    effort = objectives["ControlSquared"]
    assert (effort.weight, effort.exponent, effort.divide_by_displacement) == (10.0, 3, "pelvis_tx")
    torque = objectives["TorqueEffort"]
    assert (torque.weight, torque.exponent, torque.divide_by_displacement) == (0.1, 2, True)
    assert loaded.problem.actuated == ["lumbar"]
    assert loaded.metadata["forces"] == [{"type": "muscles", "ignore_tendon_compliance": True},
                                         {"type": "smooth_contacts", "name": "contacts"}]


def test_the_json_schema_takes_force_tables_as_the_loader_does():
    """`spacetime schema` validates both test problem files, and refuses an unknown key of a
    [[forces]] table and an unknown type, as the loader does."""
    import tomllib

    jsonschema = pytest.importorskip("jsonschema")
    from spacetime.problem_files.json_schema import problem_file_schema

    validator = jsonschema.Draft202012Validator(problem_file_schema())
    for path in (ARM_FILE, GAIT_FILE):
        data = tomllib.loads(path.read_text())
        assert list(validator.iter_errors(data)) == [], path
    data = tomllib.loads(ARM_FILE.read_text())
    data["forces"][0]["strength"] = 1.0
    assert list(validator.iter_errors(data))
    data["forces"][0] = {"type": "musles"}
    assert list(validator.iter_errors(data))


def test_a_multiphase_file_takes_shared_and_phase_forces(tmp_path):
    """Shared [[forces]] go to every phase, a phase's own [[phases.forces]] to that phase only; a
    phase's bad table names the phase and its own index."""
    text = f"""
name = "arm-two-phases"
[model]
osim = "{(DATA / 'osim' / 'muscle_arm.osim').as_posix()}"
actuated = []

[[forces]]
type = "muscles"

[transcription]
name = "trapezoidal"
nodes = 6

[[objectives]]
module = "control_squared"

[[phases]]
name = "first"
transition = "identity"
[phases.guess]
name = "linear_configuration"
initial = [0.0]
final = [0.2]
duration = 0.2
[[phases.constraints]]
module = "duration"
lower = 0.2
upper = 0.2

[[phases]]
name = "second"
[phases.guess]
name = "linear_configuration"
initial = [0.2]
final = [0.4]
duration = 0.2
[[phases.constraints]]
module = "duration"
lower = 0.2
upper = 0.2
[[phases.forces]]
type = "joint_spring"
name = "spring"
joint = "elbow_flexion"
stiffness = 2.0
"""
    loaded = st.load_problem(write(tmp_path, text, "phases.toml"))
    first, second = (phase.problem for phase in loaded.problem.phases)
    assert first.forces == [Muscles("muscles")]
    assert second.forces == [Muscles("muscles"), JointSpring("spring", joint="elbow_flexion", stiffness=2.0)]
    bad = write(tmp_path, text.replace("stiffness = 2.0", "stiffness = true"), "bad.toml")
    with pytest.raises(ProblemError) as caught:
        st.load_problem(bad)
    message = str(caught.value)
    assert "\n" not in message and "phases[1] 'second'" in message and "forces[0].stiffness" in message
    assert "must be a finite number (joint_spring.stiffness), got a boolean (true)" in message


def test_the_muscle_arm_solves_from_the_command_line(tmp_path):
    """`spacetime solve` of the test file: converged (exit 0), no joint torque (actuated = []), the
    flexor (positive moment arm about the elbow: the agonist of a reach to +0.5 rad) excited more
    than the extensor, the excitations within the file's [0.02, 1]; result.json records the
    element with its states and controls."""
    out = tmp_path / "arm"
    assert main(["solve", str(ARM_FILE), "--quiet", "--no-report", "--out", str(out)]) == 0
    results = st.load_results(out)
    assert results.trajectory.actuated == [] and results.tau.shape[1] == 0
    flexor, extensor = results.trajectory.controls["flexor/excitation"], results.trajectory.controls["extensor/excitation"]
    assert flexor.mean() > extensor.mean()
    assert min(flexor.min(), extensor.min()) >= 0.02 - 1e-8 and max(flexor.max(), extensor.max()) <= 1 + 1e-8
    assert np.isclose(results.q[-1, 0], 0.5, atol=1e-8)
    record = json.loads((out / "result.json").read_text())["forces"]
    assert record == [{"type": "muscles", "name": "muscles", "parameters": {"ignore_tendon_compliance": True},
                       "states": ["flexor/activation", "extensor/activation"],
                       "controls": ["flexor/excitation", "extensor/excitation"]}]


def test_force_parameters_are_parameters_of_sweeps(tmp_path):
    """A force element's numbers are problem parameters named `<name>.<key>` (its name, default its
    type), defaults included; `parameters=` replaces them in the element (SI, a _deg form in
    degrees converted once: 10 deg = 0.17453292519943295 rad)."""
    from spacetime.problem_files.loader import problem_parameters

    path = write(tmp_path, arm_text('[[forces]]\ntype = "muscles"\n\n[[forces]]\ntype = "joint_spring"\n'
                                    'joint = "elbow_flexion"\nstiffness = 2.0\n'))
    found = problem_parameters(path)
    assert {key: found[key] for key in found if key.startswith("joint_spring.")} == {
        "joint_spring.stiffness": 2.0, "joint_spring.rest": 0.0, "joint_spring.damping": 0.0}
    loaded = st.load_problem(path, parameters={"joint_spring.stiffness": 5.0, "joint_spring.rest_deg": 10.0})
    assert loaded.problem.forces[1] == JointSpring("joint_spring", joint="elbow_flexion", stiffness=5.0,
                                                   rest=np.radians(10.0))
    with pytest.raises(ProblemError, match="no parameter 'joint_spring.strength'"):
        st.load_problem(path, parameters={"joint_spring.strength": 1.0})
