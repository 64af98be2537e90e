"""`spacetime solve --scheduler ADDRESS`: a problem file's multistart solved on a Dask cluster.

The starts are sent to the cluster's workers (`Client.get_executor()`, the executor path of
`solve_multistart`, whose agreement with the serial run is checked in tests/test_multistart.py);
here the command line's part: the same results as a serial solve, and bad addresses or mixed
options refused in one line.
"""

from __future__ import annotations

import numpy as np
import pytest

from spacetime.cli import main


def test_a_multistart_on_a_dask_cluster_writes_the_serial_results(tmp_path, capsys):
    """Solved through a local two-worker cluster given by its address, as a remote one would be,
    the results folder holds the same motion as a serial solve's, to the last bit (the same IPOPT
    on the same NLP from the same start: the certificate takes the same start whoever solves it)."""
    distributed = pytest.importorskip("distributed")
    common = ["solve", "downhill-walk", "--set", "nodes=20", "--no-report", "--quiet"]
    assert main([*common, "--out", str(tmp_path / "serial")]) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        assert main([*common, "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "remote")]) == 0
    serial, remote = (np.load(tmp_path / name / "trajectory.npz") for name in ("serial", "remote"))
    assert set(serial.files) == set(remote.files)
    for key in serial.files:
        np.testing.assert_array_equal(remote[key], serial[key], err_msg=key)


def test_a_scheduler_that_does_not_answer_is_one_error_line(tmp_path, capsys):
    """Nothing listens at the address (a port nobody has): exit 2 and one line naming the address,
    within the connect timeout; no results folder."""
    pytest.importorskip("distributed")
    code = main(["solve", "downhill-walk", "--set", "nodes=20", "--quiet", "--scheduler", "tcp://127.0.0.1:9",
                 "--connect-timeout", "2", "--out", str(tmp_path / "out")])
    error = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in error and "Dask scheduler tcp://127.0.0.1:9" in error
    assert not (tmp_path / "out").exists()


def test_workers_and_a_scheduler_are_not_both_given(capsys):
    """--workers (local processes) and --scheduler (a cluster's own workers) exclude each other:
    a usage error, exit 2."""
    assert main(["solve", "downhill-walk", "--workers", "2", "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert "argument --scheduler: not allowed with argument --workers" in capsys.readouterr().err
