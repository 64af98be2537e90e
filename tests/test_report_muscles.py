"""Results folders, reports and animations of problems with force elements: muscles and smooth foot
contacts (`spacetime.io.forces`, `spacetime.views.plots`, `spacetime.views.muscles`, `spacetime.views.scene`).

What is checked, and against what:
- result.json records the force elements and the held frames' friction; the elements rebuilt from it
  equal the problem's (the dataclasses, every contact sphere and parameter, through JSON);
- the quantities the report plots are the model's: muscle tendon forces equal `MuscleSet.forces` at
  the nodes, each foot's ground reaction force the sum of its spheres' forces (`SmoothContactSet`);
- the reference GRF readers (.xml ExternalLoads, the .sto alone) give the file's own columns (read
  here with numpy), and the tracked file is found from the problem's contact_force_tracking goal;
- the report's muscle and foot-force figures plot those numbers, say the 2D_gait gastrocnemius note,
  and leave muscles out of the generic element-states figure;
- a muscle's drawn polyline has the muscle-tendon length OpenSim computes (2D_gait.muscles.json, 28
  states, conditional points on both sides of their ranges), to 1e-9 relative (OpenSim's own
  reference agrees with spacetime's path lengths to 3e-14; the polyline adds only rounding);
- the animation draws every muscle and every contact sphere, the sphere at its frame's position.

The gait folder is written from Moco's reference coordinates (not a solve: no NLP needed to check
what is drawn of a motion), with activations and excitations set here.
"""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

import spacetime as st
from spacetime.cli import main
from spacetime.io.forces import contacts_record, element_quantities, results_forces
from spacetime.io.metadata import solution_results
from spacetime.problem.forces import Muscles, SmoothContacts
from spacetime.solvers.solution import Solution
from spacetime.tables import model_columns, read_table
from spacetime.views import plots

DATA = pathlib.Path(__file__).resolve().parent / "data"
OPENSIM = st.model.models_folder() / "opensim"
GAIT = OPENSIM / "2D_gait.osim"
ARM_FILE = DATA / "problems" / "muscle-arm-reach.toml"


@pytest.fixture(scope="module")
def gait_model():
    return st.Model.from_osim(GAIT)


@pytest.fixture(scope="module")
def gait(tmp_path_factory, gait_model):
    """A results folder of 2D_gait walking Moco's reference coordinates over 0.47 s (25 nodes), with
    its muscles (activations and excitations set here: sines of different phases) and foot contacts."""
    model = gait_model
    data = model_columns(read_table(OPENSIM / "referenceCoordinates.sto"), model, allow_unused=True)
    t = np.linspace(0.0, 0.47, 25)
    q = np.column_stack([np.interp(t, data.times, data.q[name]) for name in model.joint_names])
    v = np.gradient(q, t, axis=0)
    a = np.gradient(v, t, axis=0)
    problem = st.Problem(model=model, transcription=st.transcriptions.Trapezoidal(25), actuated=["lumbar"],
                         forces=[Muscles("muscles", ignore_tendon_compliance=True), SmoothContacts.from_osim(GAIT)],
                         contacts=[], objectives=[st.objectives.ControlSquared()], name="gait-reference")
    names = model.muscles.names
    activation = {f"{n}/activation": 0.5 + 0.4 * np.sin(2 * np.pi * t / 0.47 + i) for i, n in enumerate(names)}
    excitation = {f"{n}/excitation": 0.5 + 0.45 * np.sin(2 * np.pi * t / 0.47 + i + 0.3) for i, n in enumerate(names)}
    solution = Solution(problem="gait-reference", status="Solve_Succeeded", success=True, iterations=0,
                        solve_time_s=0.0, build_time_s=0.0, objective=0.0, max_constraint_violation=0.0,
                        violations=[], t=t, q=q, v=v, a=a, tau=np.zeros((25, 1)), dt=t[1], joint_names=model.joint_names,
                        actuated=["lumbar"], dynamics_nodes=tuple(range(25)), x=np.zeros(0), states=activation,
                        controls=excitation, element_tau=np.zeros((25, model.nv)))
    metadata, trajectory = solution_results(solution, None, model=model, problem=problem)
    folder = tmp_path_factory.mktemp("gait") / "reference"
    st.write_results(folder, metadata, trajectory)
    return st.load_results(folder), problem


def test_result_json_records_the_force_elements_and_rebuilds_them(gait):
    """`forces` holds each element's type, name, parameters and its columns of x and u; through
    JSON the rebuilt elements equal the problem's (every sphere, half-space and force-law number:
    JSON keeps floats exactly)."""
    results, problem = gait
    records = results.metadata["forces"]
    assert [(r["type"], r["name"]) for r in records] == [("muscles", "muscles"), ("smooth_contacts", "contacts")]
    assert records[0]["states"] == [f"{n}/activation" for n in problem.model.muscles.names]
    assert records[1]["states"] == [] and len(records[1]["parameters"]["contacts"]) == 4
    assert results_forces(results) == list(problem.forces)


def test_held_frames_friction_is_recorded_and_read_by_the_views(tmp_path):
    """A problem's contacts go into result.json's `contacts`; the views' friction cones read them
    (before, only a problem file's [[contacts]] were known)."""
    from spacetime.views.scene import contact_friction

    model = st.Model.from_osim(DATA / "osim" / "muscle_arm.osim")
    problem = st.Problem(model=model, transcription=st.transcriptions.Trapezoidal(5),
                         contacts=[st.Contact("forearm", mu=0.45, friction="cone")],
                         objectives=[st.objectives.TorqueSquared()])
    record = contacts_record(problem)
    assert record == [{"frame": "forearm", "mu": 0.45, "friction": "cone", "point": None}]

    class Folder:  # what contact_friction reads of a results folder
        metadata = {"contacts": record, "problem_file": None}

    assert contact_friction(Folder()) == {"forearm": (0.45, "cone")}


def test_plotted_quantities_are_the_models(gait):
    """Muscle tendon forces from the rebuilt element equal MuscleSet.forces(q, v, a) at every node
    (1e-9 relative: two evaluations of one expression), and each foot's ground reaction force the sum
    of its spheres' forces from SmoothContactSet's per-contact functions (1e-9 N)."""
    results, problem = gait
    model = problem.model
    names = [f"{n}/tendon_force" for n in model.muscles.names] + ["calcn_r/ground_reaction_force",
                                                                    "calcn_l/ground_reaction_force"]
    values = element_quantities(results, model, names)
    states = results.trajectory.states
    contact_set = problem.forces[1].contact_set(model)
    for k in range(len(results.t)):
        a = np.array([states[f"{n}/activation"][k] for n in model.muscles.names])
        forces = np.array(model.muscles.forces(results.q[k], results.v[k], a)).ravel()
        mine = np.array([values[f"{n}/tendon_force"][k, 0] for n in model.muscles.names])
        np.testing.assert_allclose(mine, forces, rtol=1e-9, atol=1e-9)
        for body in ("calcn_r", "calcn_l"):
            total = sum(np.array(contact_set.contact_function(c.name)(results.q[k], results.v[k])[0]).ravel()
                        for c in problem.forces[1].contacts if c.sphere.frame == body)
            np.testing.assert_allclose(values[f"{body}/ground_reaction_force"][k], total, atol=1e-9)
    vertical = values["calcn_r/ground_reaction_force"][:, 1]
    assert vertical.max() > 100  # the reference gait stands on its right foot: the contacts carry weight


def test_reference_grf_files_give_their_columns():
    """reference_grf of the .xml (ExternalLoads, by applied_to_body) and of the .sto alone (columns
    matched to the feet by side) give referenceGRF.sto's force columns, read here with numpy."""
    columns = (OPENSIM / "referenceGRF.sto").read_text().splitlines()
    header = next(i for i, line in enumerate(columns) if line.strip() == "endheader")
    labels = columns[header + 1].split()
    table = np.loadtxt(OPENSIM / "referenceGRF.sto", skiprows=header + 2)
    for path in (OPENSIM / "referenceGRF.xml", OPENSIM / "referenceGRF.sto"):
        found = plots.reference_grf(path, ["calcn_r", "calcn_l"])
        for body, side in (("calcn_r", "r"), ("calcn_l", "l")):
            times, force = found[body]
            expected = table[:, [labels.index(f"ground_force_{side}_v{axis}") for axis in "xyz"]]
            np.testing.assert_allclose(times, table[:, 0], rtol=0, atol=1e-12)
            np.testing.assert_allclose(force, expected, rtol=0, atol=1e-9)
    with pytest.raises(st.errors.ResultsError, match="no such file"):
        plots.reference_grf(OPENSIM / "none.xml", ["calcn_r"])


def test_the_tracked_grf_file_is_found_from_the_goal(gait, tmp_path):
    """The reference drawn by default is the `file` of the problem's contact_force_tracking goal,
    relative to the problem file (as the loader resolved it) or in the data folder."""
    results, _ = gait
    problem_file = {"path": str(tmp_path / "gait2d-track.toml"),
                    "objectives": [{"module": "state_tracking", "file": "x.sto"},
                                   {"module": "contact_force_tracking", "file": "models/opensim/referenceGRF.xml"}]}
    tracked = st.io.results.Results(results.folder, {**results.metadata, "problem_file": problem_file},
                                    results.trajectory)
    assert plots.grf_reference_file(tracked) == st.model.models_folder() / "opensim" / "referenceGRF.xml"
    assert plots.grf_reference_file(results) is None
    # a problem solved from Python: result.json's own `modules` record, each goal with its parameters
    assert [m["module"] for m in results.metadata["modules"]["objectives"]] == ["control_squared"]
    goal = {"module": "contact_force_tracking", "parameters": {"file": str(OPENSIM / "referenceGRF.xml"),
                                                              "groups": {"Right_GRF": ["contactHeel_r"]}}}
    recorded = st.io.results.Results(results.folder, {**results.metadata, "modules": {
        "constraints": [], "objectives": [goal]}}, results.trajectory)
    assert plots.grf_reference_file(recorded) == OPENSIM / "referenceGRF.xml"


def test_the_report_plots_muscles_and_foot_forces(gait):
    """The folder has the muscle and foot-force figures and no generic element-states figure (its
    only elements' columns are the muscles'); the activation panels plot the trajectory's states
    (solid) and controls (dashed), right and left in one panel; the muscle figures carry 2D_gait's
    gastrocnemius note; the foot figure's solid lines are the contact forces and its dashed lines
    the reference file's."""
    results, problem = gait
    names = plots.plots_for(results)
    assert {"muscle_activations", "muscle_forces", "ground_reaction_forces"} <= set(names)
    assert "element_states" not in names
    figure = plots.muscle_activations(results)
    assert "gastrocnemius path does not cross the knee" in figure.get_suptitle()
    panel = next(ax for ax in figure.axes if ax.get_title() == "soleus")
    lines = panel.get_lines()
    states, controls = results.trajectory.states, results.trajectory.controls
    drawn = [line.get_ydata() for line in lines]
    for name in ("soleus_r/activation", "soleus_r/excitation", "soleus_l/activation", "soleus_l/excitation"):
        values = states.get(name, controls.get(name))
        assert any(np.array_equal(d, values) for d in drawn), name
    forces = plots.muscle_forces(results)
    expected = element_quantities(results, problem.model, ["vasti_l/tendon_force"])["vasti_l/tendon_force"][:, 0]
    panel = next(ax for ax in forces.axes if ax.get_title() == "vasti")
    assert any(np.allclose(line.get_ydata(), expected, rtol=1e-12) for line in panel.get_lines())
    grf = plots.ground_reaction_forces(results, OPENSIM / "referenceGRF.xml")
    right = next(ax for ax in grf.axes if ax.get_title() == "calcn_r")
    times, reference = plots.reference_grf(OPENSIM / "referenceGRF.xml", ["calcn_r"])["calcn_r"]
    dashed = [line for line in right.get_lines() if line.get_linestyle() == "--"]
    assert any(len(line.get_xdata()) > 40 and np.allclose(line.get_ydata(), np.interp(line.get_xdata(), times,
                                                                                      reference[:, 1]))
               for line in dashed)  # the vertical reference, at its own samples within the motion
    assert "referenceGRF.xml" in grf.get_suptitle() and right.get_ylabel() == "force (N)"


@pytest.mark.slow
def test_the_arm_report_from_the_command_line_has_its_muscle_pages(tmp_path):
    """`spacetime solve` writes the report with the muscle figures (files and page), and without
    2D_gait's note (another model); `spacetime report DIR --grf` of a missing file is one line, exit 2."""
    out = tmp_path / "arm"
    assert main(["solve", str(ARM_FILE), "--quiet", "--out", str(out)]) == 0
    page = (out / "report.html").read_text()
    for name in ("muscle_activations", "muscle_forces"):
        assert (out / "plots" / f"{name}.png").stat().st_size > 10_000 and f'id="plot-{name}"' in page
    assert "gastrocnemius" not in page and "ground_reaction_forces" not in page
    assert main(["report", str(out), "--grf", str(tmp_path / "none.xml")]) == 2


def test_muscle_polylines_have_opensims_lengths(gait_model):
    """At the 28 states of 2D_gait.muscles.json (OpenSim's GeometryPath lengths; 8 of them on either
    side of the conditional points' ranges) the drawn polyline of each muscle is as long as OpenSim's
    path (1e-9 relative), and conditional points switch: some states draw fewer points than others."""
    from spacetime.views.muscles import muscle_polylines, polyline_length

    model = gait_model
    reference = json.loads((DATA / "osim" / "2D_gait.muscles.json").read_text())
    counts = set()
    for entry in reference["states"]:
        q = np.zeros(model.nq)
        for name, value in entry["q"].items():
            q[model.configuration_index(name)] = value
        lines = muscle_polylines(model, q)
        for name, values in entry["muscles"].items():
            assert polyline_length(lines[name]) == pytest.approx(values["length"], rel=1e-9), name
        counts.add(tuple(len(lines[name]) for name in model.muscles.names))
    assert len(counts) > 1


def test_the_animation_draws_every_muscle_and_contact_sphere(gait):
    """The animation page draws the 18 muscles and the 4 spheres; at the first frame each sphere's
    centre is its frame's point (Pinocchio's kinematics, computed here), and each muscle's segments
    are the polyline of `muscle_polylines` at the first configuration."""
    import pinocchio as pin

    from spacetime.views.muscles import muscle_polylines
    from spacetime.views.page import animation_page
    from spacetime.views.scene import element_overlay

    results, problem = gait
    page, played = animation_page(results)
    assert set(played.muscles) == set(problem.model.muscles.names)
    assert set(played.contact_spheres) == {c.name for c in problem.forces[1].contacts}
    overlay = element_overlay(results, problem.model, played)
    model = problem.model
    data = model.pinocchio.createData()
    pin.framesForwardKinematics(model.pinocchio, data, played.configurations[0])
    for (name, radius, centres), contact in zip(overlay["spheres"], problem.forces[1].contacts):
        placement = data.oMf[model.frame_id(contact.sphere.frame)]
        expected = placement.translation + placement.rotation @ np.array(contact.sphere.location)
        np.testing.assert_allclose(centres[0], expected, atol=1e-12)
        assert radius == contact.sphere.radius
    lines = muscle_polylines(model, played.configurations[0])
    for name, frames in overlay["muscles"].items():
        np.testing.assert_allclose(frames[0], lines[name], atol=1e-12)
