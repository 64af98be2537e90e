"""Results format version 2: generic keys in every folder, a walker's fields only where a walker
made them (a Solo squat's folder has none), version 1 folders (spacetime 0.1) still read, and one
atomic writer for the whole package."""

import ast
import json
import math
import pathlib

import numpy as np
import pytest

import spacetime as st
from spacetime.cli import main
from spacetime.io.folders import PLOT_NAMES
from spacetime.io.models import results_model
from spacetime.io.results import REQUIRED_KEYS, REQUIRED_SOLVE_KEYS, load_results
from spacetime.views.motion import motion
from spacetime.views.plots import PLOTS, plots_for
from spacetime.views.report import summary_rows
from spacetime.walking.results import REQUIRED_KEYS as WALKING_KEYS

PACKAGE = pathlib.Path(st.__file__).resolve().parent
# Every walking key version 1 wrote in each folder, and those of a simulation and of a phase
WALKING = set(WALKING_KEYS) | {"heel_strikes", "steps_taken", "simulation_initial_state", "trajectory_source"}


def test_a_solo_squat_folder_holds_no_walking_field(tmp_path, capsys):
    """`spacetime solve solo-squat`: a free-flyer on four feet, nothing periodic and no walker. Its
    folder has the generic keys and none of a walker's; the command prints a duration, no period,
    no step length and no limit cycle."""
    out = tmp_path / "squat"
    code = main(["solve", "solo-squat", "--no-report", "--out", str(out)])
    stdout = capsys.readouterr().out
    assert code == 0
    m = load_results(out).metadata
    assert set(REQUIRED_KEYS + REQUIRED_SOLVE_KEYS) <= set(m)
    assert not WALKING & set(m), sorted(WALKING & set(m))
    assert "period_s" not in m and m["periodic"] is False and m["system"] is None
    assert m["duration_s"] == pytest.approx(1.0, abs=1e-12)  # the problem file's Duration(1, 1)
    assert "limit cycle" not in stdout and "step length" not in stdout and "period" not in stdout
    assert "duration 1.000000 s" in stdout


def version_1_folder(folder: pathlib.Path, rows: int = 5) -> pathlib.Path:
    """A results folder as spacetime 0.1 wrote it (format version 1): every walking key, the
    walker inside `model`, `period_s` for the duration."""
    from spacetime.model.generators.compass_walker import compass_walker_urdf

    folder.mkdir()
    t = np.linspace(0.0, 0.7, rows)
    q = np.c_[np.linspace(-0.2, 0.2, rows), np.linspace(0.4, -0.4, rows)]
    arrays = {"t": t, "q": q, "v": np.ones((rows, 2)), "a": np.zeros((rows, 2)), "tau": np.zeros((rows, 1))}
    np.savez(folder / "trajectory.npz", **arrays)
    (folder / "trajectory.csv").write_text("t (s)\n")
    metadata = {
        "format": "spacetime-results", "format_version": 1, "kind": "solve", "created": "2026-01-01T00:00:00+00:00",
        "status": "Solve_Succeeded", "success": True, "period_s": 0.7, "step_length_m": 0.4, "slope_rad": 0.0525,
        "gravity": [0.515, 0.0, -9.8], "nodes": rows, "initial_state": {"q": q[0].tolist(), "v": [1.0, 1.0]},
        "floquet_multipliers": [[0.5, 0.1], [0.5, -0.1]], "stable": True,
        "limit_cycle": {"found": True, "searched": True, "reason": None, "period_s": 0.7, "step_length_m": 0.4,
                        "distance_from_initial_state": 1e-9, "residual": 1e-12, "iterations": 3},
        "problem": "downhill-walk", "joint_names": ["root_joint", "hip_joint"], "actuated": ["hip_joint"],
        "units": {"t": "s"}, "arrays": None, "versions": {"spacetime": "0.1.0"}, "command": None,
        "iterations": 10, "solve_time_s": 1.0, "objective": 0.0, "max_abs_torque": 0.0,
        "max_constraint_violation": 1e-12, "violations": [], "problem_file": None, "ipopt": None,
        "model": {"urdf": compass_walker_urdf(), "source": "<urdf string>", "root": "revolute-y", "package_dirs": [],
                  "walker": {"stance_foot": "stance_foot", "swing_foot": "swing_foot", "slope_rad": 0.0525,
                             "relabel": [[0, 0, 1, 1], [0, 0, 0, -1]]}},
    }
    (folder / "result.json").write_text(json.dumps(metadata))
    return folder


def test_a_version_1_folder_is_read_with_its_walker(tmp_path):
    results = load_results(version_1_folder(tmp_path / "old"))
    assert results.version == 1 and results["period_s"] == 0.7
    np.testing.assert_array_equal(results.floquet_multipliers, [0.5 + 0.1j, 0.5 - 0.1j])
    walker = results_model(results)  # rebuilt from model.walker, 0.1's place for it
    assert isinstance(walker, st.walking.Walker) and walker.slope == 0.0525
    assert walker.relabel.tolist() == [[0, 0, 1, 1], [0, 0, 0, -1]]
    rows = dict(summary_rows(results))
    assert rows["period"] == "0.7 s" and rows["step length"] == "0.4 m" and "passive limit cycle" in rows


def test_a_version_1_folder_missing_a_walking_key_is_refused(tmp_path):
    folder = version_1_folder(tmp_path / "old")
    metadata = json.loads((folder / "result.json").read_text())
    del metadata["step_length_m"]  # every version 1 folder has it, null without a walker
    (folder / "result.json").write_text(json.dumps(metadata))
    with pytest.raises(st.ResultsError, match=r"old/result.json: incomplete, missing step_length_m"):
        load_results(folder)


def test_an_unknown_version_is_refused_naming_the_readable_ones(tmp_path):
    folder = version_1_folder(tmp_path / "old")
    metadata = json.loads((folder / "result.json").read_text())
    (folder / "result.json").write_text(json.dumps({**metadata, "format_version": 3}))
    with pytest.raises(st.ResultsError, match=r"format_version 3; this spacetime reads versions 1, 2"):
        load_results(folder)


def test_a_walker_is_recorded_as_a_system_and_rebuilt_from_it(tmp_path, walker):
    """Version 2 records the walker as `system` (its class and fields); the model record holds the
    URDF only. The rebuilt walker's heel strike is the original's (same URDF, same map)."""
    record = st.io.models.system_record(walker)
    assert record["type"] == "spacetime.walking.walker.Walker" and record["slope_rad"] == walker.slope
    assert "walker" not in st.io.models.model_record(system=walker)
    rebuilt = st.io.models.from_records(st.io.models.model_record(system=walker), json.loads(json.dumps(record)),
                                        "test")
    q, v = np.array([-0.2, 0.4]), np.array([1.0, -0.5])
    for a, b in zip(rebuilt.heel_strike(q, v), walker.heel_strike(q, v)):
        np.testing.assert_allclose(np.array(a), np.array(b), rtol=0, atol=1e-14)  # same functions: rounding only


def test_a_system_type_outside_spacetime_is_not_imported(tmp_path):
    with pytest.raises(st.ResultsError, match=r"its system is a evil.Module, from a module that is neither "
                                              r"spacetime's nor imported"):
        st.io.models.system_class("evil.Module", "run/result.json")


def test_the_plots_io_knows_are_the_plots_views_draw():
    assert set(PLOT_NAMES) == set(PLOTS)


def _calls(path: pathlib.Path) -> set[str]:
    """The dotted names of the functions a file calls (os.replace, tempfile.mkstemp, ...)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and isinstance(node.func.value, ast.Name):
            names.add(f"{node.func.value.id}.{node.func.attr}")
    return names


def test_one_atomic_writer_for_the_package():
    """Files are written under a temporary name and renamed in one place, spacetime._files (a
    results folder's own temporary folder is io/results.py's). nlp/codegen.py's compiled-code cache
    keeps its own, to be moved (it writes a shared library with exclusive creation)."""
    own = {"_files.py", "nlp/codegen.py"}
    writers = {str(path.relative_to(PACKAGE)): sorted(_calls(path) & {"os.replace", "tempfile.mkstemp",
                                                                     "tempfile.NamedTemporaryFile"})
               for path in PACKAGE.rglob("*.py") if str(path.relative_to(PACKAGE)) not in own}
    assert not {path: calls for path, calls in writers.items() if calls}


def test_a_folder_without_a_walker_shows_no_stability(tmp_path):
    """A v2 folder of a model alone: its report has no period, step length or limit cycle rows, and
    its plots no Floquet multipliers."""
    trajectory = st.io.Trajectory(t=np.linspace(0, 1, 4), q=np.zeros((4, 1)), v=np.zeros((4, 1)),
                                  a=np.zeros((4, 1)), tau=np.zeros((4, 1)), joint_names=["slider"], actuated=["slider"])
    metadata = {key: None for key in REQUIRED_KEYS}
    metadata.update({"kind": "simulate", "status": "completed", "success": True, "duration_s": 1.0,
                     "periodic": False})
    results = load_results(st.write_results(tmp_path / "run", metadata, trajectory))
    rows = dict(summary_rows(results))
    assert rows["duration"] == "1 s" and not {"period", "step length", "passive limit cycle"} & set(rows)
    assert "floquet_multipliers" not in plots_for(results)
    assert math.isclose(results["duration_s"], 1.0)


def _imports(path: pathlib.Path) -> set[str]:
    """Every module a file imports, at its top or inside functions."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


# The results format and the views: generic, a walker's parts reached through its hooks. (The
# problem-file loaders, io/problem_file.py and io/multiphase_file.py, still build walkers.)
GENERIC = ["_files.py", *(f"io/{name}.py" for name in ("results", "metadata", "models", "folders", "schema",
                                                      "summaries", "guesses", "export")),
           *(str(path.relative_to(PACKAGE)) for path in (PACKAGE / "views").glob("*.py"))]


@pytest.mark.parametrize("path", GENERIC)
def test_results_and_views_import_nothing_of_walking(path):
    assert not {m for m in _imports(PACKAGE / path) if m.split(".")[:2] == ["spacetime", "walking"]}


# A folder spacetime 0.1 wrote (`spacetime solve downhill-walk --nodes 20 --no-report`, format
# version 1, at the layout commit 204bd9e), kept as it was written
V1_FOLDER = pathlib.Path(__file__).resolve().parent / "data" / "results-v1" / "downhill-walk"


def test_a_folder_written_by_spacetime_0_1_is_read_drawn_and_reported(tmp_path, passive):
    import shutil

    folder = shutil.copytree(V1_FOLDER, tmp_path / "old")
    results = load_results(folder)
    assert results.version == 1 and results["nodes"] == 20 and results.q.shape == (20, 2)
    # its passive limit cycle is the simulator's (conftest's `passive`), to Newton's tolerance
    assert results["limit_cycle"]["period_s"] == pytest.approx(passive.period, abs=1e-9)
    walker = results_model(results)
    assert isinstance(walker, st.walking.Walker) and walker.slope == 0.0525
    played = motion(results, steps=2)  # a walker's walk: two steps down the slope
    assert played.steps == 2 and played.step_length == pytest.approx(results["step_length_m"], rel=1e-12)
    report = st.write_report(results)
    text = report.read_text()
    assert "passive limit cycle" in text and "Floquet" in text
    guess = st.io.guess_from_results(folder, st.load_problem("downhill-walk", nodes=20).problem)
    np.testing.assert_allclose(guess.q.T, results.q, atol=1e-12)  # the same 20 nodes: the same angles
