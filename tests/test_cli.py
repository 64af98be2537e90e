"""The command line: `spacetime solve` and `spacetime simulate` end to end, and every bad input
ending in one `spacetime: error:` line with exit code 2 and nothing written."""

import csv
import math
import re

import numpy as np
import pytest

from spacetime.cli import main
from spacetime.io.results import REQUIRED_KEYS, REQUIRED_SOLVE_KEYS, load_results
from spacetime.walking.results import REQUIRED_KEYS as WALKING_KEYS

# Passive gait of the nominal compass walker at slope 0.0525 rad (README, tests/test_limit_cycle.py).
PASSIVE_PERIOD = 0.73446  # s, to the 5 digits quoted; the simulator's fixed point is 0.734461


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_writes_a_consistent_results_folder(tmp_path, capsys):
    """Convergence is tested elsewhere; here the files must agree with each other and with
    geometry computed in the test."""
    out = tmp_path / "walk"
    code, stdout, stderr = run(capsys, "solve", "downhill-walk", "--nodes", "40", "--quiet", "--out", str(out))
    assert stdout == f"{out}\n" and stderr == ""  # --quiet: the folder, for scripts
    results = load_results(out)
    m, trajectory = results.metadata, results.trajectory
    assert set(REQUIRED_KEYS + REQUIRED_SOLVE_KEYS + WALKING_KEYS) <= set(m)  # a walker's: its fields too
    assert m["format_version"] == 2 and m["system"]["type"] == "spacetime.walking.walker.Walker"
    assert code == (0 if m["success"] else 1)
    assert m["nodes"] == 40 and trajectory.t.shape == (40,) and trajectory.q.shape == (40, 2)
    assert m["period_s"] == pytest.approx(39 * (trajectory.t[1] - trajectory.t[0]), rel=1e-12)
    assert m["period_s"] == pytest.approx(trajectory.t[-1], rel=1e-12)
    assert m["dt_s"] == pytest.approx(trajectory.t[1], rel=1e-12)
    assert m["initial_state"] == {"q": trajectory.q[0].tolist(), "v": trajectory.v[0].tolist()}
    # Step length from the geometry of the walker: legs of 1 m, swing foot x = sin(stance) - sin(swing).
    stance, hip = trajectory.q[-1]
    assert m["step_length_m"] == pytest.approx(math.sin(stance) - math.sin(stance + hip), abs=1e-12)
    assert m["dynamics_nodes"] == list(range(40))  # trapezoidal: Newton's laws at every node
    assert m["max_abs_torque"] == pytest.approx(np.abs(trajectory.tau).max(), rel=1e-12)
    # The problem file asks for the multistart (5 durations x 2 barriers), which stops at the first
    # start that reaches the objective's lower bound, 0: a certified global optimum
    assert len(m["multistart"]["order"]) == 10 and m["certified_global_optimum"]
    assert len(m["starts"]) == m["multistart"]["certified_start"] + 1
    assert m["slope_rad"] == 0.0525
    assert m["gravity"] == pytest.approx([9.81 * math.sin(0.0525), 0.0, -9.81 * math.cos(0.0525)], rel=1e-12)
    assert m["command"] == ["spacetime", "solve", "downhill-walk", "--nodes", "40", "--quiet", "--out", str(out)]
    assert m["problem_file"]["name"] == "downhill-walk"
    assert m["ipopt"]["hessian_approximation"] == "exact"
    # The multistart's best gait is passive (torques ~1e-11 N m): the search for its passive limit cycle fits
    assert m["max_abs_torque"] < 1e-3 and m["limit_cycle"]["searched"] is True and m["limit_cycle"]["found"] is True
    assert m["periodic"] is True and m["duration_s"] == m["period_s"]
    with (out / "trajectory.csv").open() as stream:
        rows = list(csv.reader(stream))
    assert len(rows) == 41
    np.testing.assert_array_equal(np.array(rows[1:], dtype=float)[:, 1:3], trajectory.q)


def test_a_failed_solve_still_writes_its_folder(tmp_path, capsys):
    out = tmp_path / "short"
    code, stdout, _ = run(capsys, "solve", "downhill-walk", "--nodes", "20", "--no-report", "--solver-option", "max_iter=3",
                          "--solver-option", "tol=1e-8", "--out", str(out))
    assert code == 1
    m = load_results(out).metadata
    # Every one of the multistart's 10 solves stops at 3 iterations; the totals are reported.
    assert m["success"] is False and m["status"] == "Maximum_Iterations_Exceeded" and m["iterations"] == 30
    assert m["violations"] and {"module", "node", "value"} <= set(m["violations"][0])
    assert m["floquet_multipliers"] is None and "did not succeed" in m["limit_cycle"]["reason"]
    assert m["ipopt"]["max_iter"] == 3 and m["ipopt"]["tol"] == 1e-8  # parsed as int and float
    assert "Maximum_Iterations_Exceeded after 30 iterations" in stdout and f"results: {out}" in stdout


def test_simulate_passive_walker_finds_the_passive_gait(tmp_path, capsys):
    """The limit cycle from 20 simulated steps is the passive gait; the Newton tolerance (1e-10 on
    the state) is far below the 1e-5 s the period is quoted to."""
    out = tmp_path / "passive"
    code, stdout, _ = run(capsys, "simulate", "passive-walker", "--steps", "20", "--out", str(out))
    assert code == 0
    assert "completed: 20 steps taken" in stdout  # the heel-strike report
    results = load_results(out)
    m, trajectory = results.metadata, results.trajectory
    assert set(REQUIRED_KEYS + WALKING_KEYS) <= set(m) and m["kind"] == "simulate"
    assert m["period_s"] == pytest.approx(PASSIVE_PERIOD, abs=1e-5)
    assert m["stable"] is True and m["status"] == "completed" and m["steps"] == 20
    assert len(m["heel_strikes"]) == 20
    assert m["period_s"] == pytest.approx(trajectory.t[-1], rel=1e-12) and trajectory.t[0] == 0
    assert m["initial_state"] == {"q": trajectory.q[0].tolist(), "v": trajectory.v[0].tolist()}
    assert m["simulation_initial_state"]["v"] == pytest.approx([math.radians(60), math.radians(-60)])
    assert max(abs(complex(*pair)) for pair in m["floquet_multipliers"]) == pytest.approx(0.580, abs=1e-3)
    assert trajectory.tau.shape == (m["nodes"], 0) and m["actuated"] == []


@pytest.mark.parametrize("argv, message", [
    (["solve", "downhill-wlak"], r"unknown problem 'downhill-wlak'; available: downhill-walk"),
    (["solve", "downhill-walk", "--nodes", "0"], r"transcription.nodes \(override\): must be an integer >= 4, got int 0"),
    (["solve", "downhill-walk", "--nodes", "many"], r"argument --nodes: invalid int value: 'many'"),
    (["solve", "downhill-walk", "--solver-option", "max_iter"], r"--solver-option 'max_iter': expected KEY=VALUE"),
    (["solve", "downhill-walk", "--solver-option", "=5"], r"--solver-option '=5': expected KEY=VALUE"),
    (["solve", "downhill-walk", "--solver-option", "max_itr=5"],
     r"ipopt.max_itr \(override\): IPOPT has no such option \(did you mean max_iter\?\)"),
    (["solve", "downhill-walk", "--solver", "snopt"],
     r"solver.name \(override\): unknown solver 'snopt'; choices: ipopt, witkin_kass, sqpmethod"),
    (["solve", "downhill-walk", "--nodes", "12", "--solver", "witkin-kass", "--solver-option", "maxiter=3"],
     r"witkin-kass: unknown option 'maxiter'; accepted: max_iter, "),
    (["solve", "downhill-walk", "--slope", "0.05", "--slope-deg", "3"],
     r"argument --slope-deg: not allowed with argument --slope"),
    (["solve", "downhill-walk", "--slope-deg", "120"], r"walker.slope \(override\): must be between -90 and 90 deg"),
    (["simulate", "compass"], r"argument walker: invalid choice: 'compass' \(choose from '?passive-walker'?\)"),
    (["simulate", "passive-walker", "--steps", "0"], r"steps must be a positive integer, got 0"),
    (["frobnicate"], r"argument command: invalid choice: 'frobnicate'"),
])
def test_bad_input_is_one_error_line_and_exit_code_2(tmp_path, capsys, argv, message):
    out = tmp_path / "never"
    code, stdout, stderr = run(capsys, *argv, *(["--out", str(out)] if argv[0] != "frobnicate" else []))
    assert code == 2
    assert stderr.startswith("spacetime: error: ") and stderr.count("\n") == 1
    assert __import__("re").search(message, stderr), stderr
    assert not out.exists()


def test_solve_with_the_witkin_kass_solver_records_it(tmp_path, capsys):
    """--solver reaches the solve and the results folder; with 3 iterations per start the
    multistart cannot converge, so the exit code is 1 and the folder says why."""
    out = tmp_path / "wk"
    code, stdout, _ = run(capsys, "solve", "downhill-walk", "--nodes", "12", "--solver", "witkin-kass",
                          "--solver-option", "max_iter=3", "--out", str(out))
    m = load_results(out).metadata
    assert code == 1 and m["solver"] == "witkin-kass" and not m["success"]
    assert m["status"] == "Maximum_Iterations_Exceeded" and m["iterations"] == 5 * 3  # five starts
    assert m["ipopt"] is None and m["problem_file"]["solver"]["options"] == {"max_iter": 3}
    assert "witkin-kass Maximum_Iterations_Exceeded" in stdout


def test_an_existing_output_folder_is_refused_before_solving(tmp_path, capsys):
    (tmp_path / "taken").mkdir()
    code, stdout, stderr = run(capsys, "solve", "downhill-walk", "--out", str(tmp_path / "taken"))
    assert code == 2 and "taken: already exists" in stderr and stdout == ""


def test_default_output_is_a_new_timestamped_folder_under_results(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, stdout, _ = run(capsys, "simulate", "passive-walker", "--steps", "3", "--quiet")
    folder = tmp_path / stdout.strip()
    assert folder.parent == tmp_path / "results" and folder.name.startswith("passive-walker-")
    assert load_results(folder)["steps_taken"] == 3


def test_problems_lists_the_shipped_files(capsys):
    code, stdout, _ = run(capsys, "problems")
    assert code == 0 and stdout.startswith("downhill-walk ") and "downhill-walk.toml" in stdout


def test_the_same_command_writes_the_same_numbers(tmp_path, capsys):
    """Determinism: two runs of one command give identical arrays (bit for bit: IPOPT with MUMPS
    runs single-threaded here, and nothing is random) and identical metadata except the fields
    that record when and how fast (created, times) and the folder named on the command line."""
    folders = [tmp_path / "first", tmp_path / "second"]
    for out in folders:
        assert run(capsys, "solve", "downhill-walk", "--nodes", "20", "--quiet", "--no-report", "--out", str(out))[0] == 0
    first, second = (load_results(out) for out in folders)
    for name in ("t", "q", "v", "a", "tau"):
        assert np.array_equal(getattr(first.trajectory, name), getattr(second.trajectory, name)), name
    varying = {"created", "solve_time_s", "build_time_s", "command"}
    assert {k: v for k, v in first.metadata.items() if k not in varying} == \
        {k: v for k, v in second.metadata.items() if k not in varying}
    assert (folders[0] / "trajectory.csv").read_text() == (folders[1] / "trajectory.csv").read_text()


@pytest.mark.parametrize("argv, message", [
    (["view", "nowhere", "--port", "-1"], r"argument --port: '-1' is not a port: give an integer from 1 to 65535 "
                                          r"\(0: any free port\)"),
    (["view", "nowhere", "--port", "70000"], r"argument --port: '70000' is not a port"),  # the system took 4464
    (["view", "nowhere", "--port", "http"], r"argument --port: 'http' is not a port"),
    (["view", "nowhere", "--zmq-url", "localhost:6000"],
     r"argument --zmq-url: 'localhost:6000' is not a ZeroMQ address: expected tcp://HOST:PORT"),
    (["view", "nowhere", "--zmq-url", "tcp://127.0.0.1:99999"], r"argument --zmq-url: 'tcp://127.0.0.1:99999' is not"),
    (["view", "nowhere", "--zmq-url", "tcp://127.0.0.1"], r"argument --zmq-url: 'tcp://127.0.0.1' is not"),
    (["demo", "--q", "abc"], r"argument --q: 'abc' is not a finite number"),
    (["demo", "--q", "10", "nan"], r"argument --q: 'nan' is not a finite number"),
    (["demo", "--v", "1", "inf"], r"argument --v: 'inf' is not a finite number"),
])
def test_bad_viewer_and_demo_arguments_are_one_error_line(capsys, argv, message):
    """A port outside 1..65535 (the server would serve another one than the printed URL names), a
    malformed ZeroMQ address (a ZMQError traceback) and a --q that is not numbers (a ValueError
    traceback) end in one line and exit code 2, before any folder is read or server started."""
    code, _, stderr = run(capsys, *argv)
    assert code == 2
    assert stderr.startswith("spacetime: error: ") and stderr.count("\n") == 1
    assert __import__("re").search(message, stderr), stderr


def test_demo_with_good_numbers_still_prints_the_dynamics(capsys):
    code, stdout, _ = run(capsys, "demo", "--q", "10", "-20", "--v", "0", "5")
    assert code == 0 and "mass matrix M(q)" in stdout


def test_demo_reads_and_prints_each_coordinate_in_its_unit(capsys):
    """A planar-xz root: x and z are metres (not degrees converted to radians), the pitch and the
    hip degrees; the generalized forces are N, N, N m, N m. Independent check: at rest the vertical
    generalized force is the weight, 20 kg x 9.81 m/s^2 = 196.2 N (two legs of 10 kg: the seed's)."""
    code, stdout, _ = run(capsys, "demo", "--root", "planar-xz", "--q", "0.1", "0.9", "10", "-20")
    assert code == 0
    assert "q = [ 0.1       0.9       0.174533 -0.349066] (m, m, rad, rad)" in stdout
    assert "v = [0. 0. 0. 0.] (m/s, m/s, rad/s, rad/s)" in stdout
    line = next(text for text in stdout.splitlines() if text.startswith("nonlinear effects"))
    assert line.endswith("(N, N, N m, N m)") and float(line.split("[")[1].split()[1]) == pytest.approx(196.2)
    assert "(m/s^2, m/s^2, rad/s^2, rad/s^2)" in stdout
    code, _, stderr = run(capsys, "demo", "--root", "planar-xz", "--q", "1")
    assert code == 2 and stderr == ("spacetime: error: --q needs 4 values (m, m, deg, deg) and --v 4 "
                                    "(m/s, m/s, deg/s, deg/s)\n")


@pytest.mark.parametrize("argv, message", [
    # an argument holding a line break: argparse quotes it into its message
    (["simulate", "passive-walker", "--steps", "3", "x\ny"], r"unrecognized arguments: x\ny"),
    (["problems", "a\r\nb"], r"unrecognized arguments: a\r\nb"),
])
def test_an_error_quoting_a_line_break_stays_one_line(capsys, argv, message):
    """Both found by the command-line fuzzer: the quoted argument split the error over two lines."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err == f"spacetime: error: {message}\n"


def test_a_sweep_out_with_a_name_too_long_is_one_line(tmp_path, capsys):
    """Found by the command-line fuzzer: sweep.json was looked up under the folder before its name
    was checked, and the file system's ENAMETOOLONG came out as a traceback."""
    out = tmp_path / ("a" * 300)
    assert main(["sweep", "passive-step", "--param", "slope=0.04,0.05", "--out", str(out), "--serial",
                 "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("spacetime: error: ") and err.count("\n") == 1 and "300 bytes long" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("problem, message", [
    ("/tmp/" + "a/" * 2100 + "x.toml", r"\.\.\.: cannot be a problem file \(File name too long\)"),
    ("bad\0name.toml", r"bad\0name.toml: no such problem file"),
])
def test_a_problem_path_the_system_cannot_look_up_is_one_line(capsys, problem, message):
    """Found by the command-line fuzzer: a 4200-character path raised OSError from the lookup."""
    assert main(["solve", problem]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(message, err), err


@pytest.mark.parametrize("argv", [["problems"], ["demo"], ["schema"]])
def test_a_reader_that_goes_away_ends_the_command_quietly(argv):
    # `spacetime problems | head -1`: the reader closes the pipe; the command stops as shell tools
    # do (status 141, SIGPIPE's), with no traceback. The read end is closed before the child writes,
    # so its first write fails whatever the timing.
    import subprocess
    import sys

    from conftest import subprocess_environment

    child = subprocess.Popen([sys.executable, "-P", "-m", "spacetime.cli", *argv], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, env=subprocess_environment())
    child.stdout.close()
    error = child.stderr.read().decode()
    assert child.wait(timeout=120) == 141, error
    assert error == ""
