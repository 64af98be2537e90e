"""Parameter sweeps: grids, continuation, the table and results folders, interruption and resume,
and the Dask engine, both the local cluster and a scheduler with workers started as processes.

The physics checked: along a slope sweep of the seed's downhill walk, every item is the passive
gait (torques ~0) and its period agrees with the simulator's own limit cycle at that slope, to the
discretisation error of 30 nodes; the period grows with the slope (Goswami et al.: longer, faster
steps on steeper slopes), and warm-started items take far fewer IPOPT iterations than the cold
multistart they replace.
"""

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import psutil
import pytest

import spacetime
from spacetime.cli import main
from spacetime.studies.engine import Engine
from spacetime.errors import ProblemError, ResultsError, SolverError
from spacetime.problem_files.loader import load_problem, problem_parameters
from spacetime.io.results import load_results
from spacetime.studies.sweep import chains_of, grid, load_sweep, parse_parameter, parse_values, sweep

NODES = 30
# The trapezoidal period error at 29 intervals is ~1e-3 s (README: 1.2e-3 s at 25 intervals, second
# order); the sweep's periods must match the simulator's limit cycle to within that.
PERIOD_TOLERANCE = 2e-3
PACKAGE_PARENT = str(pathlib.Path(spacetime.__file__).resolve().parent.parent)


def test_values_as_ranges_and_lists():
    assert parse_values("0.01:0.06:26") == pytest.approx(np.linspace(0.01, 0.06, 26))
    assert parse_values("0.02,0.03") == [0.02, 0.03]
    assert parse_values("3") == [3.0]
    assert parse_parameter("joint_range[hip_joint].upper_deg=20,25") == ("joint_range[hip_joint].upper_deg", [20, 25])


@pytest.mark.parametrize("text, message", [
    ("", r"slope: no values; give START:STOP:COUNT"),
    ("0.06:0.01:5", r"range '0.06:0.01:5' is reversed \(START 0.06 > STOP 0.01\); write 0.01:0.06:5"),
    ("0.01:0.06", r"must be START:STOP:COUNT"),
    ("0.01:0.06:1", r"COUNT must be at least 2"),
    ("0.01:0.06:x", r"COUNT must be an integer, got 'x'"),
    ("0.01,steep", r"'steep' in '0.01,steep' is not a number"),
    ("nan", r"not a finite number"),
])
def test_bad_values_are_one_line_errors(text, message):
    with pytest.raises(ProblemError, match=message):
        parse_values(text, "slope")


def test_grid_is_a_snake_and_chains_are_contiguous():
    items = grid({"a": [1, 2, 3], "b": [10, 20]})
    # the last parameter varies fastest, back and forth: consecutive items differ by one grid step
    assert [(i["a"], i["b"]) for i in items] == [(1, 10), (1, 20), (2, 20), (2, 10), (3, 10), (3, 20)]
    assert [list(r) for r in chains_of(7, 3)] == [[0, 1], [2, 3, 4], [5, 6]]
    assert [list(r) for r in chains_of(2, 5)] == [[0], [1]]  # never an empty chain


def test_parameters_are_the_files_values_and_an_unknown_one_lists_them():
    parameters = problem_parameters("downhill-walk")
    assert parameters["walker.slope"] == 0.0525 and parameters["transcription.nodes"] == 100
    assert parameters["joint_range[hip_joint].upper"] == pytest.approx(np.pi / 2)
    assert parameters["heel_strike.min_step_length"] == 0.05 and parameters["duration.upper"] == 1.0
    loaded = load_problem("downhill-walk", parameters={"slope_deg": 2, "nodes": 12.0, "duration.upper": 0.9,
                                                       "joint_range[hip_joint].upper_deg": 40})
    assert loaded.problem.walker.slope == pytest.approx(np.radians(2))
    assert loaded.problem.transcription.nodes == 12  # 12.0 from a grid is the file's integer
    assert loaded.problem.duration_bounds() == (0.1, 0.9)
    hip = [m for m in loaded.problem.constraints if getattr(m, "joint", None) == "hip_joint"][0]
    assert hip.upper == pytest.approx(np.radians(40))
    with pytest.raises(ProblemError, match=r"downhill-walk.toml: no parameter 'slop'; parameters: walker.slope, "
                                           r"transcription.nodes, .*duration.upper.*aliases: slope, nodes"):
        load_problem("downhill-walk", parameters={"slop": 0.1})


def test_a_serial_slope_sweep_follows_the_passive_gait(tmp_path):
    slopes = [0.03, 0.04, 0.05]
    result = sweep("downhill-walk", {"slope": slopes}, tmp_path / "s", fixed={"nodes": NODES},
                   engine=Engine(serial=True), chains=1, progress=False)
    assert result.finished == 3 and not result.interrupted
    assert [row["start"] for row in result.rows] == ["cold", "warm from item 0", "warm from item 1"]
    periods = result.column("period_s")
    assert np.all(np.diff(periods) > 0)
    for row, slope in zip(result.rows, slopes):
        results = load_results(result.folder / row["folder"])
        assert results["slope_rad"] == slope and results["sweep"]["parameters"] == {"slope": slope}
        assert row["success"] and row["max_abs_torque"] < 1e-8  # the passive gait
        # at the objective's lower bound (0, a sum of squares), warm or cold: a certified global optimum
        assert row["certified"] is True and results["sweep"]["certified"] is True
        assert results["limit_cycle"]["found"] and row["stable"]
        assert row["period_s"] == pytest.approx(results["limit_cycle"]["period_s"], abs=PERIOD_TOLERANCE)
    cold, *warm = result.column("iterations")
    # continuation: a few iterations (measured 18) where the cold multistart, stopped at its first
    # start by the certificate, took that start's and the polish's (measured 157)
    assert max(warm) < cold / 5
    table = load_sweep(result.folder)
    assert [float(r["slope"]) for r in table] == slopes
    assert [float(r["period_s"]) for r in table] == list(periods)  # the CSV is the rows, exactly
    assert [r["certified"] for r in table] == ["True"] * 3
    assert json.loads((result.folder / "sweep.json").read_text())["parameters"] == {"slope": slopes}


def test_an_interrupted_sweep_keeps_what_finished_and_resumes(tmp_path):
    out = tmp_path / "s"

    def interrupt(row):
        raise KeyboardInterrupt

    first = sweep("downhill-walk", {"slope": [0.03, 0.04, 0.05]}, out, fixed={"nodes": NODES},
                  engine=Engine(serial=True), chains=1, progress=False, on_item=interrupt)
    assert first.interrupted and first.finished == 1 and len(load_sweep(out)) == 1
    created = load_results(out / first.rows[0]["folder"])["created"]
    second = sweep("downhill-walk", {"slope": [0.03, 0.04, 0.05]}, out, fixed={"nodes": NODES},
                   engine=Engine(serial=True), chains=1, progress=False)
    assert second.finished == 3 and not second.interrupted
    assert load_results(out / second.rows[0]["folder"])["created"] == created  # not solved again
    assert second.rows[1]["start"] == "warm from item 0"  # the chain goes on from the kept item
    with pytest.raises(ResultsError, match=r"holds a different sweep \(its sweep.json differs in parameters\)"):
        sweep("downhill-walk", {"slope": [0.02]}, out, fixed={"nodes": NODES}, engine=Engine(serial=True))


def _listening_addresses(process: psutil.Process) -> list[str]:
    found = []
    for p in [process, *process.children(recursive=True)]:
        for connection in p.net_connections(kind="inet"):
            if connection.status == psutil.CONN_LISTEN:
                found.append(connection.laddr.ip)
    return found


@pytest.mark.slow
def test_the_local_cluster_listens_on_loopback_only(tmp_path):
    """Issue 9: a sweep's local cluster is not reachable from the network."""
    seen = []
    sweep("downhill-walk", {"slope": [0.03, 0.04]}, tmp_path / "s", fixed={"nodes": NODES},
          engine=Engine(workers=2), stability=False, progress=False,
          on_item=lambda row: seen.append(_listening_addresses(psutil.Process())))
    assert seen and seen[0] and set(seen[0]) == {"127.0.0.1"}


def _start(arguments: list[str], log: pathlib.Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": PACKAGE_PARENT + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.Popen([sys.executable, "-m", *arguments], env=env, stdout=log.open("w"),
                            stderr=subprocess.STDOUT, start_new_session=True)


@pytest.fixture
def dask_cluster(tmp_path):
    """A real `dask scheduler` and two `dask worker` processes on loopback, as a user starts them."""
    scheduler_file = tmp_path / "scheduler.json"
    processes = [_start(["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
                         "--dashboard-address", "127.0.0.1:0", "--scheduler-file", str(scheduler_file)],
                        tmp_path / "scheduler.log")]
    try:
        for _ in range(300):
            if scheduler_file.is_file() and scheduler_file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        workers = [_start(["distributed.cli.dask_worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                           "--no-nanny", "--no-dashboard", "--name", f"w{i}"], tmp_path / f"worker{i}.log")
                   for i in range(2)]
        processes += workers
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for process in reversed(processes):
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGTERM)
        for process in processes:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)


@pytest.mark.slow
def test_a_sweep_through_a_separate_scheduler_survives_a_killed_worker(tmp_path, dask_cluster):
    """Two chains on two worker processes; one worker is killed (SIGKILL) as the first item
    finishes. Its tasks are rerun on the other worker, the items it finished are read back from
    their folders, and every item ends in the table."""
    address, workers = dask_cluster
    slopes = [0.03, 0.035, 0.04, 0.045, 0.05, 0.055]
    killed = []

    def kill_one(row):
        if not killed:
            os.killpg(workers[0].pid, signal.SIGKILL)
            killed.append(row["index"])

    result = sweep("downhill-walk", {"slope": slopes}, tmp_path / "s", fixed={"nodes": NODES},
                   engine=Engine(scheduler=address), progress=False, stability=False, on_item=kill_one)
    assert killed and workers[0].wait(timeout=10) == -signal.SIGKILL
    assert result.finished == len(slopes) and all(row["success"] for row in result.rows)
    assert [row["slope"] for row in result.rows] == slopes
    assert sorted(row["chain"] for row in result.rows) == [0, 0, 0, 1, 1, 1]
    assert all(row["max_abs_torque"] < 1e-8 for row in result.rows)
    assert len(list((tmp_path / "s" / "items").iterdir())) == len(slopes)


def test_a_scheduler_that_does_not_answer_is_an_error_not_a_hang(tmp_path):
    """A free loopback port: nothing listens. The subprocess timeout is the no-hang check."""
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    env = {**os.environ, "PYTHONPATH": PACKAGE_PARENT}
    done = subprocess.run([sys.executable, "-m", "spacetime.cli", "sweep", "downhill-walk", "--param", "slope=0.03",
                           "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "1",
                           "--out", str(tmp_path / "s")], env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert f"spacetime: error: Dask scheduler tcp://127.0.0.1:{port}: no answer within 1 s" in done.stderr
    assert not (tmp_path / "s").exists()  # nothing written


def test_tls_settings_go_to_dask_security(tmp_path):
    files = {name: tmp_path / f"{name}.pem" for name in ("ca", "cert", "key")}
    for path in files.values():
        path.write_text("-----BEGIN CERTIFICATE-----\n")
    engine = Engine(scheduler="tls://cluster.example:8786", tls_ca_file=str(files["ca"]),
                    tls_cert=str(files["cert"]), tls_key=str(files["key"]))
    security = engine.security()
    assert security.require_encryption
    assert (security.tls_ca_file, security.tls_client_cert, security.tls_client_key) == tuple(
        str(files[n]) for n in ("ca", "cert", "key"))
    assert Engine(scheduler="tcp://x:1").security() is None  # Dask's own configuration applies
    with pytest.raises(ProblemError, match=r"TLS settings are for a remote scheduler"):
        Engine(tls_ca_file=str(files["ca"]))
    with pytest.raises(ProblemError, match=r"tls_key '.*nowhere.pem': no such file"):
        Engine(scheduler="tls://x:1", tls_key=str(tmp_path / "nowhere.pem"))


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("argv, message", [
    (["downhill-walk", "--param", "slop=0.01,0.02"], r"no parameter 'slop'; parameters: walker.slope"),
    (["downhill-walk", "--param", "slope=0.06:0.01:3"], r"is reversed"),
    (["downhill-walk", "--param", "slope="], r"slope: no values"),
    (["downhill-walk"], r"no --param NAME=VALUES"),
    (["downhill-walk", "--param", "slope=0.03", "--set", "nodes=20,30"], r"--set 'nodes=20,30': one value"),
    (["--resume", "NOWHERE"], r"NOWHERE: no sweep to resume \(no sweep.json\)"),
    (["downhill-walk", "--param", "slope=0.03", "--workers", "2", "--scheduler", "tcp://x:1"],
     r"not allowed with argument"),
])
def test_bad_sweep_input_is_one_line_and_writes_nothing(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, "sweep", *argv)
    assert code == 2 and out == ""
    assert err.startswith("spacetime: error: ") and err.count("\n") == 1
    assert __import__("re").search(message, err)
    assert list(tmp_path.iterdir()) == []


def test_the_sweep_command_writes_the_table(tmp_path, capsys):
    out = tmp_path / "s"
    code, stdout, _ = run(capsys, "sweep", "downhill-walk", "--param", "slope_deg=2,2.5", "--set", f"nodes={NODES}",
                          "--serial", "--no-stability", "--out", str(out))
    assert code == 0
    assert "[1/2] slope_deg=2: Solve_Succeeded (cold)" in stdout and "[2/2] slope_deg=2.5" in stdout
    rows = load_sweep(out)
    assert [load_results(out / r["folder"])["slope_rad"] for r in rows] == pytest.approx(np.radians([2, 2.5]))
    code, stdout, _ = run(capsys, "sweep", "--resume", str(out), "--serial", "--quiet")
    assert code == 0 and stdout == f"{out}\n"  # nothing left to do


def test_engine_arguments_are_checked():
    with pytest.raises(ProblemError, match=r"workers must be a positive integer, got 0"):
        Engine(workers=0)
    with pytest.raises(SolverError, match=r"no answer within"):
        with Engine(scheduler="tcp://127.0.0.1:9", connect_timeout=0.5).connect():
            pass
