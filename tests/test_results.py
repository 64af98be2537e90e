"""Results folders: round trip, atomic writes, refusal of incomplete folders, limit-cycle failures
recorded rather than raised."""

import csv
import json
import os
import re

import numpy as np
import pytest

import spacetime as st
from spacetime.io import results
from spacetime.problem_files.loader import load_problem
from spacetime.io.metadata import solution_results
from spacetime.io.results import Trajectory, load_results, write_results
from spacetime.walking.results import limit_cycle_summary
from spacetime.solvers.single_phase import solve


def synthetic(n: int = 7) -> tuple[dict, Trajectory]:
    """Arrays with awkward values (tiny, huge, negative zero) that a lossy format would change."""
    rng = np.random.default_rng(3)
    trajectory = Trajectory(t=np.linspace(0, 0.7, n), q=rng.normal(size=(n, 2)), v=rng.normal(size=(n, 2)) * 1e-17,
                            a=rng.normal(size=(n, 2)) * 1e12, tau=np.c_[rng.normal(size=n), np.full(n, -0.0)],
                            joint_names=["root_joint", "hip_joint"], actuated=["root_joint", "hip_joint"])
    metadata = {key: None for key in results.REQUIRED_KEYS}
    metadata.update({"kind": "simulate", "status": "completed", "success": True, "period_s": 0.7,
                     "objective": float("nan"), "gravity": np.array([0.5, 0.0, -9.8]),
                     "floquet_multipliers": [[-0.2, 0.5], [-0.2, -0.5]], "stable": True,
                     "initial_state": {"q": [0.1, 0.2], "v": [0.3, 0.4]}})
    return metadata, trajectory


def test_round_trip_keeps_arrays_exactly(tmp_path):
    metadata, trajectory = synthetic()
    folder = write_results(tmp_path / "run", metadata, trajectory)
    loaded = load_results(folder)
    for name in ("t", "q", "v", "a", "tau"):
        np.testing.assert_array_equal(getattr(loaded.trajectory, name), getattr(trajectory, name))
        assert loaded.metadata["arrays"][name]["shape"] == list(getattr(trajectory, name).shape)
    assert loaded["nodes"] == 7 and loaded["actuated"] == ["root_joint", "hip_joint"]
    assert loaded["objective"] is None  # non-finite numbers are written as null
    assert loaded["gravity"] == [0.5, 0.0, -9.8]
    np.testing.assert_array_equal(loaded.floquet_multipliers, [-0.2 + 0.5j, -0.2 - 0.5j])
    assert loaded.q is loaded.trajectory.q
    # The CSV carries the same numbers (repr round-trips a float exactly), one row per node.
    with (folder / "trajectory.csv").open() as stream:
        rows = list(csv.reader(stream))
    assert rows[0] == ["t (s)", "q[root_joint] (rad)", "q[hip_joint] (rad)", "v[root_joint] (rad/s)",
                       "v[hip_joint] (rad/s)", "a[root_joint] (rad/s^2)", "a[hip_joint] (rad/s^2)",
                       "tau[root_joint] (N m)", "tau[hip_joint] (N m)"]
    table = np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(table, np.hstack([trajectory.t[:, None], trajectory.q, trajectory.v,
                                                    trajectory.a, trajectory.tau]))


def test_an_existing_folder_is_refused_unless_overwrite(tmp_path):
    metadata, trajectory = synthetic()
    folder = write_results(tmp_path / "run", metadata, trajectory)
    with pytest.raises(st.ResultsError, match=r"run: already exists; choose another folder, or overwrite it"):
        write_results(folder, metadata, trajectory)
    metadata["status"] = "replaced"
    write_results(folder, metadata, trajectory, overwrite=True)
    assert load_results(folder)["status"] == "replaced"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no temporary or retired folder left


def snapshot(folder) -> dict:
    """Every path under `folder` with its bytes (None for a folder): what must not change."""
    return {str(p.relative_to(folder)): (None if p.is_dir() else p.read_bytes()) for p in sorted(folder.rglob("*"))}


def folder_with(tmp_path, kind: str):
    """A folder named `home` as a user might have it, and the files in it that are not spacetime's."""
    home = tmp_path / "home"
    if kind in ("results + thesis", "results + own plot", "results + subfolder", "results + link"):
        write_results(home, *synthetic())
    else:
        home.mkdir()
    if kind == "empty result.json + thesis":  # the case: a file named result.json holding {}
        (home / "result.json").write_text("{}")
    if kind == "other format result.json":
        (home / "result.json").write_text('{"format": "spacetime-results"}')  # no version: not written by us
        return home, ["result.json"]
    if kind == "results + own plot":
        (home / "plots").mkdir()
        (home / "plots" / "joint_angles.png").write_bytes(b"spacetime's")
        (home / "plots" / "figure3.png").write_bytes(b"the user's")
        return home, ["plots/figure3.png"]
    if kind == "results + subfolder":
        (home / "data").mkdir()
        (home / "data" / "raw.csv").write_text("1,2")
        return home, ["data/"]
    if kind == "results + link":
        (home / "notes.txt").symlink_to(tmp_path / "elsewhere.txt")
        return home, ["notes.txt"]
    (home / "thesis.tex").write_text("years of work")
    return home, ["thesis.tex"]


@pytest.mark.parametrize("kind", ["thesis alone", "empty result.json + thesis", "other format result.json",
                                  "results + thesis", "results + own plot", "results + subfolder", "results + link"])
def test_overwrite_replaces_only_what_spacetime_wrote(tmp_path, kind):
    """--overwrite / overwrite=True replaces a folder only if it is a spacetime results folder (its
    result.json has our format and a version) holding nothing but what spacetime writes; any other
    folder is refused, naming the files that are not spacetime's, and is left exactly as it was."""
    home, foreign = folder_with(tmp_path, kind)
    (tmp_path / "elsewhere.txt").write_text("outside")
    before, around = snapshot(home), sorted(p.name for p in tmp_path.iterdir())
    assert results.foreign_files(home) == (foreign if kind.startswith("results") else sorted(
        p.name for p in home.iterdir()))
    with pytest.raises(st.ResultsError, match=r"home: (is not a spacetime results folder \(.+\); refusing to replace "
                                              r"it and delete what it holds|holds files that spacetime did not "
                                              r"write): .*" + re.escape(foreign[0])):
        write_results(home, *synthetic(), overwrite=True)
    assert snapshot(home) == before and sorted(p.name for p in tmp_path.iterdir()) == around


def test_overwrite_replaces_a_results_folder_with_its_report_plots_and_motion(tmp_path):
    """What spacetime itself writes into a results folder (the three files, trajectory.mot,
    report.html, plots/NAME.png, a partial file of an interrupted write) does not stop a replacement."""
    from spacetime.io import export
    from spacetime.views import plots
    from spacetime.views import report

    assert results.PRODUCTS == (export.MOTION_FILE, report.REPORT)
    metadata, trajectory = synthetic()
    folder = write_results(tmp_path / "run", metadata, trajectory)
    for name in results.PRODUCTS:
        (folder / name).write_text("made from the results")
    (folder / "plots").mkdir()
    for name in plots.PLOTS:
        (folder / "plots" / f"{name}.png").write_bytes(b"png")
    (folder / ".report.html.a1b2c3.partial").write_text("half")
    assert results.foreign_files(folder) == []
    write_results(folder, {**metadata, "status": "replaced"}, trajectory, overwrite=True)
    assert load_results(folder)["status"] == "replaced"
    assert sorted(p.name for p in folder.iterdir()) == sorted(results.FILES)


def test_the_cli_refuses_to_overwrite_a_folder_that_is_not_results_before_solving(tmp_path, capsys):
    from spacetime.cli import main

    home = tmp_path / "home"
    home.mkdir()
    (home / "result.json").write_text("{}")
    (home / "thesis.tex").write_text("years of work")
    assert main(["solve", "downhill-walk", "--nodes", "20", "--out", str(home), "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"spacetime: error: {home}: is not a spacetime results folder") and "thesis.tex" in err
    assert err.count("\n") == 1 and (home / "thesis.tex").read_text() == "years of work"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["home"]  # no checkpoint, nothing beside it


def read_only_place(tmp_path) -> str:
    """A folder in which nothing can be created. Root ignores permission bits, so as root a
    special file system stands in: /proc takes no new entries from anyone."""
    if os.geteuid() == 0:
        return "/proc"
    place = tmp_path / "read-only"
    place.mkdir()
    place.chmod(0o555)
    return str(place)


@pytest.mark.parametrize("where", ["under a file", "name too long", "read-only", "deeper under a file"])
@pytest.mark.parametrize("command", ["solve", "simulate", "sweep", "bifurcation"])
def test_an_out_that_cannot_be_created_is_one_line_before_any_work(tmp_path, capsys, where, command):
    """--out under a file, with a name longer than the file system takes, or where nothing can be
    created: one line naming the path, exit status 2, before building or solving, and no
    checkpoint or anything else is left anywhere."""
    from spacetime.cli import main

    (tmp_path / "notes.txt").write_text("a file")
    out = {"under a file": str(tmp_path / "notes.txt" / "out"),
           "deeper under a file": str(tmp_path / "notes.txt" / "a" / "b"),
           "name too long": str(tmp_path / ("x" * 250)), "read-only": read_only_place(tmp_path) + "/out"}[where]
    reason = {"under a file": r"cannot be created: .*notes\.txt is a file",
              "deeper under a file": r"cannot be created: .*notes\.txt is a file",
              "name too long": r"the name x+\.\.\. is 250 bytes long; this file system takes at most \d+ here "
                               r"\(\d+ per name, less \d+ kept for the temporary names beside it\)",
              "read-only": r"cannot be created in .*\(.+\)"}[where]
    argv = {"solve": ["solve", "downhill-walk", "--nodes", "20"], "simulate": ["simulate", "passive-walker"],
            "sweep": ["sweep", "downhill-walk", "--param", "slope=0.05,0.06", "--serial"],
            "bifurcation": ["bifurcation", "--slopes-deg", "3,4", "--serial", "--no-optimizer"]}[command]
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main([*argv, "--out", out]) == 2
    err = capsys.readouterr().err
    assert re.fullmatch(rf"spacetime: error: {re.escape(out)}: {reason}\n", err), err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.parametrize("command", ["sweep", "bifurcation"])
def test_sweep_and_bifurcation_out_naming_a_file_is_one_line(tmp_path, capsys, command):
    from spacetime.cli import main

    out = tmp_path / "table.csv"
    out.write_text("the user's table")
    argv = {"sweep": ["sweep", "downhill-walk", "--param", "slope=0.05,0.06", "--serial"],
            "bifurcation": ["bifurcation", "--slopes-deg", "3,4", "--serial", "--no-optimizer"]}[command]
    assert main([*argv, "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"spacetime: error: {out}: exists and is not a folder; choose another " + (
        "folder\n" if command == "sweep" else "--out\n")
    assert out.read_text() == "the user's table"


def test_no_temporary_folder_is_left_after_success(tmp_path):
    write_results(tmp_path / "a" / "b", *synthetic())
    assert [p.name for p in (tmp_path / "a").iterdir()] == ["b"]
    assert sorted(p.name for p in (tmp_path / "a" / "b").iterdir()) == sorted(results.FILES)


@pytest.mark.parametrize("overwrite", [False, True])
def test_a_failure_mid_write_leaves_no_complete_looking_folder(tmp_path, monkeypatch, overwrite):
    """The CSV writer fails after the npz is written: nothing appears under the final name (or the
    earlier results stay as they were), and the temporary folder is gone."""
    metadata, trajectory = synthetic()
    if overwrite:
        write_results(tmp_path / "run", {**metadata, "status": "earlier"}, trajectory)

    def failing(path, trajectory):
        path.write_text("t (s),q[root_joint]")  # half a file
        raise OSError("disk full")

    monkeypatch.setattr(results, "write_csv", failing)
    with pytest.raises(st.ResultsError, match=r"run: writing the results failed \(disk full\); nothing was written"):
        write_results(tmp_path / "run", metadata, trajectory, overwrite=overwrite)
    if overwrite:
        assert load_results(tmp_path / "run")["status"] == "earlier"
    else:
        assert not (tmp_path / "run").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == (["run"] if overwrite else [])


def test_an_interrupted_write_cleans_up_too(tmp_path, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(results.np, "savez", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_results(tmp_path / "run", *synthetic())
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("damage, message", [
    (lambda f: (f / "trajectory.csv").unlink(), r"incomplete results folder, missing trajectory.csv"),
    (lambda f: (f / "result.json").unlink(), r"incomplete results folder, missing result.json"),
    (lambda f: (f / "result.json").write_text("{"), r"result.json: not readable JSON"),
    (lambda f: (f / "result.json").write_text('{"format": "other"}'), r"not a spacetime results file"),
    (lambda f: (f / "result.json").write_text(json.dumps(
        {k: v for k, v in json.loads((f / "result.json").read_text()).items() if k != "duration_s"})),
     r"result.json: incomplete, missing duration_s"),
    (lambda f: np.savez(f / "trajectory.npz", t=np.zeros(3)), r"trajectory.npz: incomplete or unreadable"),
    (lambda f: (f / "trajectory.npz").write_bytes(b"PK\x03\x04 truncated"), r"trajectory.npz: incomplete or unreadable"),
])
def test_incomplete_folders_are_refused(tmp_path, damage, message):
    folder = write_results(tmp_path / "run", *synthetic())
    damage(folder)
    with pytest.raises(st.ResultsError, match=message):
        load_results(folder)


def test_missing_folder_is_named(tmp_path):
    with pytest.raises(st.ResultsError, match=r"nowhere: no such results folder"):
        load_results(tmp_path / "nowhere")


def test_solved_gait_fields_have_the_right_types(tmp_path):
    """A real (small) solve: every field result.json promises, with its JSON type."""
    problem, guess, ipopt, source = load_problem("downhill-walk", nodes=20)
    solution = solve(problem, guess, ipopt=ipopt, progress=False)
    folder = write_results(tmp_path / "run", *solution_results(solution, problem.system, problem_file=source,
                                                               ipopt=ipopt, command=["test"],
                                                               periodic=problem.periodic))
    loaded = load_results(folder)
    m = loaded.metadata
    types = {"status": str, "success": bool, "iterations": int, "solve_time_s": float, "objective": float,
             "max_abs_torque": float, "max_constraint_violation": float, "violations": list,
             "period_s": float, "step_length_m": float, "slope_rad": float, "nodes": int, "gravity": list,
             "initial_state": dict, "stable": (bool, type(None)), "problem": str, "joint_names": list,
             "actuated": list, "units": dict, "versions": dict, "command": list, "problem_file": dict,
             "limit_cycle": dict, "floquet_multipliers": (list, type(None)), "duration_s": float,
             "periodic": bool, "system": dict, "model": dict}
    for key, kind in types.items():
        assert isinstance(m[key], kind), (key, m[key])
    assert set(m["versions"]) >= {"spacetime", "pinocchio", "casadi"}
    assert m["problem_file"]["overrides"] == {"transcription.nodes": 20}
    np.testing.assert_array_equal(loaded.trajectory.q[0], m["initial_state"]["q"])
    if m["floquet_multipliers"] is not None:
        magnitudes = [abs(complex(*pair)) for pair in m["floquet_multipliers"]]
        assert magnitudes == sorted(magnitudes, reverse=True) and len(magnitudes) == 4
        assert m["stable"] == (max(magnitudes) < 1)
    else:
        assert isinstance(m["limit_cycle"]["reason"], str)


def test_a_failed_limit_cycle_search_is_recorded_not_raised():
    """A walker thrown backwards never takes a step: no cycle, and the reason, instead of an error."""
    summary = limit_cycle_summary(st.walking.Walker.compass(), [0.1, -0.2], [-3.0, 0.0])
    assert summary["found"] is False
    assert "does not take a step" in summary["reason"] and "fell" in summary["reason"]


@pytest.mark.parametrize("key, value, named", [
    ("period_s", "0.7", r"period_s is \"0.7\"; expected a number or null"),
    ("nodes", 7.5, r"nodes is 7.5; expected an integer"),
    ("success", "yes", r"success is \"yes\"; expected true or false or null"),
    ("joint_names", "hip_joint", r"joint_names is \"hip_joint\"; expected a list of names"),
    ("floquet_multipliers", [[0.5]], r"floquet_multipliers\[0\] is \[0.5\]; expected a \[real, imaginary\] pair"),
    ("limit_cycle", {"found": True, "period_s": [0.7]}, r"limit_cycle.period_s is \[0.7\]; expected a number or null"),
    ("initial_state", {"q": ["a"], "v": []}, r"initial_state.q\[0\] is \"a\"; expected a number or null"),
    ("phases", [{"name": "stance", "rows": [0, "7"]}], r"phases\[0\].rows is \[0, \"7\"\]; expected \[first, end\]"),
    ("phases", [{"rows": [0, 7]}], r"phases\[0\] has no name"),
    ("contact_forces", {"foot": {"axes": "xz", "N": [[1.0, "x"]]}}, r"contact_forces.foot.N\[0\]\[1\] is \"x\""),
    ("kind", "sweep", r"kind is \"sweep\"; expected 'solve', 'simulate' or 'multiphase'"),
])
@pytest.mark.parametrize("command", ["report", "view"])
def test_wrong_typed_values_in_result_json_are_one_line_naming_file_and_key(tmp_path, capsys, key, value, named,
                                                                            command):
    """report and view read result.json: a value of the wrong type (hand-edited, another tool's)
    is refused on load with one ResultsError line naming the file and the key, not a traceback."""
    from spacetime.cli import main

    folder = write_results(tmp_path / "run", *synthetic())
    metadata = json.loads((folder / "result.json").read_text())
    metadata[key] = value
    (folder / "result.json").write_text(json.dumps(metadata))
    with pytest.raises(st.ResultsError, match=rf"run/result.json: {named}"):
        load_results(folder)
    assert main([command, str(folder), *(["--no-browser"] if command == "view" else [])]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"spacetime: error: {folder}/result.json: {key}") and err.count("\n") == 1
