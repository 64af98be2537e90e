"""Killed processes lose nothing: a results folder is whole, or absent, or the earlier one.

Each test runs a real process and kills it with SIGKILL (no Python cleanup runs, as when a job
scheduler or the OOM killer ends a run). What must hold afterwards, for every kill point:

- under the results folder's name there is either nothing, the earlier complete results, or the
  new complete results, and whatever `load_results` accepts has every array at full length;
- when the folder name is free because a replacement was cut short, `load_results` says where
  the earlier results wait.
"""

import math
import signal
import subprocess
import sys
import textwrap
import time

import pytest

import spacetime as st
from conftest import subprocess_environment

# A child process writes folder A (4 rows), then writes B (new) or rewrites A (overwrite) with 6
# rows, and kills itself at the chosen point inside write_results.
CHILD = textwrap.dedent("""
    import os, pathlib, signal, sys
    import numpy as np
    from spacetime import _files
    from spacetime.io import results
    folder, point, target = pathlib.Path(sys.argv[1]), sys.argv[2], sys.argv[3]

    def trajectory(n):
        return results.Trajectory(t=np.linspace(0, 1, n), q=np.ones((n, 2)), v=np.zeros((n, 2)),
                                  a=np.zeros((n, 2)), tau=np.zeros((n, 1)),
                                  joint_names=["root_joint", "hip_joint"], actuated=["hip_joint"])

    metadata = {**{key: None for key in results.REQUIRED_KEYS},
                "kind": "simulate", "status": "completed", "success": True, "problem": "kill test"}
    results.write_results(folder / "A", metadata, trajectory(4))

    def die(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGKILL)

    calls = {"n": 0}
    def counted(original, at):
        def wrapper(*args, **kwargs):
            calls["n"] += 1
            if calls["n"] == at:
                die()
            return original(*args, **kwargs)
        return wrapper

    if point == "half-written npz":
        def half(path, **arrays):
            with open(path, "wb") as f:
                f.write(b"PK\\x03\\x04" + b"\\0" * 100)
            die()
        np.savez = half
    elif point.startswith("fsync"):
        _files.flush_to_disk = counted(_files.flush_to_disk, int(point.split()[1]))
    elif point == "before exchange":
        _files.exchange = die
    elif point == "between renames":
        _files.exchange = lambda a, b: False  # file systems without an atomic exchange
        pathlib.Path.rename = counted(pathlib.Path.rename, 2)
    results.write_results(folder / target, metadata, trajectory(6), overwrite=True)
    print("finished")
""")

POINTS = ["half-written npz", "fsync 1", "fsync 3", "fsync 4", "before exchange", "between renames"]


def run_child(tmp_path, point, target):
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    return subprocess.run([sys.executable, str(script), str(tmp_path), point, target], env=subprocess_environment(),
                          capture_output=True, text=True, timeout=120)


def rows(folder) -> int:
    loaded = st.load_results(folder)
    assert all(len(getattr(loaded.trajectory, name)) == len(loaded.trajectory.t) for name in ("q", "v", "a", "tau"))
    return len(loaded.trajectory.t)


@pytest.mark.parametrize("point", POINTS)
@pytest.mark.parametrize("target", ["A", "B"], ids=["overwrite", "new folder"])
def test_a_kill_inside_write_results_leaves_old_or_nothing(tmp_path, point, target):
    done = run_child(tmp_path, point, target)
    killed = done.returncode == -signal.SIGKILL
    if target == "B" and point in ("before exchange", "between renames"):
        assert not killed and "finished" in done.stdout  # a new folder needs no exchange, only one rename
    else:
        assert killed, (point, done.returncode, done.stderr[-500:])
    new_rows = 6
    if target == "B":
        assert rows(tmp_path / "A") == 4
        assert not (tmp_path / "B").exists() or rows(tmp_path / "B") == new_rows
        return
    # Overwrite: the name holds the earlier (4 rows) or the new (6 rows) results, never a mixture.
    if (tmp_path / "A").exists():
        assert rows(tmp_path / "A") in (4, new_rows)
    else:
        assert point == "between renames"
        with pytest.raises(st.ResultsError, match=r"A: no such results folder; a replacement of it was "
                                                  r"interrupted, and the earlier results are in .*\.A\..*\.old"):
            st.load_results(tmp_path / "A")
    leftovers = [p for p in tmp_path.iterdir() if p.name.startswith(".A.")]
    if point == "half-written npz":
        for partial in leftovers:  # the hidden work folder is never taken for results
            with pytest.raises(st.ResultsError):
                st.load_results(partial)


@pytest.mark.slow
def test_a_solve_killed_at_any_time_leaves_a_whole_folder_or_none(tmp_path):
    """`spacetime solve` killed at moments spread over the end of its run, where it writes.

    The kills are timed from the progress line printed just before the limit-cycle search that
    precedes the writing, so they land around the write whatever the machine's load; one kill
    lands in the middle of the solve.
    """
    command = [sys.executable, "-c", "import sys; from spacetime.cli import main; sys.exit(main())",
               "solve", "downhill-walk", "--nodes", "20", "--all-starts"]
    env = subprocess_environment()
    outcomes = []
    for i, delay in enumerate([None, 0.0, 0.15, 0.4, math.inf]):
        folder = tmp_path / f"run{i}"
        process = subprocess.Popen(command + ["--out", str(folder)], env=env, stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True)
        try:
            for line in process.stdout:
                if delay is None and line.startswith("start  3"):
                    break  # in the middle of the multistart
                if "searching the passive limit cycle" in line and delay is not None and delay < math.inf:
                    time.sleep(delay)
                    break
            if delay == math.inf:
                process.wait(timeout=300)  # not killed: the control case
            else:
                process.send_signal(signal.SIGKILL)
                process.wait(timeout=60)
        finally:
            process.kill()
            process.stdout.close()
        outcomes.append(folder.exists())
        if folder.exists():
            assert rows(folder) == 20
        assert not [p for p in tmp_path.iterdir() if p.name.startswith(f".run{i}.") and p.suffix == ".old"]
    assert not outcomes[0] and outcomes[-1], outcomes  # killed mid-solve: nothing; killed long after: whole


# The `spacetime` console command as pip writes it (a script named spacetime that imports
# spacetime.cli:main): Ctrl-C must be handled from the first line of the package's import on.
CONSOLE_SCRIPT = textwrap.dedent("""
    import os
    import re
    import sys
    from spacetime.cli import main
    if os.environ.get("SLOW_SEARCH"):  # a limit-cycle search of 30 s, to be interrupted
        import time
        import spacetime.walking.limit_cycle as limit_cycle
        search = limit_cycle.find_limit_cycle
        def slow_search(*a, **k):
            print("slow search: started", flush=True)
            time.sleep(30)
            return search(*a, **k)
        limit_cycle.find_limit_cycle = slow_search
    if __name__ == "__main__":
        sys.argv[0] = re.sub(r"(-script\\.pyw|\\.exe)?$", "", sys.argv[0])
        sys.exit(main())
""")


def interrupt_solve(tmp_path, when: str):
    """Run `spacetime solve downhill-walk --out DIR` and press Ctrl-C (SIGINT) when `when` is
    seen: the module imported after spacetime's first one (Python's -X importtime lines on stderr,
    one per module as it finishes), or a progress line on stdout. Returns (exit status, stderr after the signal, checkpoint path, out)."""
    script = tmp_path / "spacetime"
    script.write_text(CONSOLE_SCRIPT)
    out = tmp_path / "walk"
    # -X importtime only when its lines are read: unread, they would fill the pipe and block the child
    command = [sys.executable, *(["-X", "importtime"] if when == "importing" else []), str(script), "solve",
               "downhill-walk", "--nodes", "20", "--out", str(out), "--no-report", "--all-starts"]
    # The search after the solve takes a fraction of a second, shorter than this loaded machine may
    # take to read the line and send the signal: the child stretches it (see SLOW_SEARCH).
    extra = {"SLOW_SEARCH": "1"} if when == "spacetime: searching the passive limit cycle" else {}
    process = subprocess.Popen(command, env=subprocess_environment(**extra), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        stream = process.stderr if when == "importing" else process.stdout
        first = False  # the line after spacetime._interrupts' own: the next module of the package's import
        # between the search's announcement and the search the summary is built in CasADi, which can
        # swallow a Ctrl-C (tested apart): the signal waits for the stretched search itself
        trigger = "slow search: started" if extra else when
        for line in stream:
            if (when == "importing" and first) or (when != "importing" and line.startswith(trigger)):
                process.send_signal(signal.SIGINT)
                break
            first = "spacetime._interrupts" in line
        else:
            pytest.fail(f"{when!r} never seen")
        _, err = process.communicate(timeout=120)
    finally:
        process.kill()
        process.wait()
    err = "\n".join(line for line in err.splitlines() if not line.startswith("import time:"))
    return process.returncode, err, out.with_name("walk.checkpoint.npz"), out


@pytest.mark.slow
@pytest.mark.parametrize("when", ["importing", "spacetime: solving", "start  2",
                                  "spacetime: searching the passive limit cycle"])
def test_ctrl_c_at_any_point_of_a_solve_exits_130_in_one_line(tmp_path, when):
    """Ctrl-C while the package imports (trimesh's optional imports catch BaseException), while
    the problem is built, inside IPOPT (CasADi catches the KeyboardInterrupt in its callbacks and
    used to go on to the next start), or in the limit-cycle search after the solve: always exit
    status 130, no traceback, no death by signal, no results folder; the exact resume command
    whenever the checkpoint is there, and the command resumes."""
    status, err, checkpoint, out = interrupt_solve(tmp_path, when)
    assert status == 130, (status, err[-2000:])
    assert "Traceback" not in err and not out.exists()
    if checkpoint.exists():
        resume = (f"spacetime: interrupted; the solve's progress is in {checkpoint}; continue it with: "
                  f"spacetime solve downhill-walk --nodes 20 --out {out} --no-report --all-starts --resume")
        assert err.strip().splitlines()[-1] == resume
    else:
        assert err.strip().splitlines()[-1] == "spacetime: interrupted"
    if when in ("importing",):
        assert not checkpoint.exists()
    if when in ("start  2", "spacetime: searching the passive limit cycle"):
        assert checkpoint.exists()  # mid-solve and after it, the progress is kept
        from spacetime.cli import main

        assert main(["solve", "downhill-walk", "--nodes", "20", "--out", str(out), "--no-report", "--all-starts",
                     "--resume"]) == 0
        assert st.load_results(out)["success"] and not checkpoint.exists()




def main_with_problems_as(monkeypatch, command) -> int:
    """`spacetime problems` with its command replaced by `command` (which presses Ctrl-C through the
    handler main installs); SIGINT's handler is restored afterwards."""
    import signal

    from spacetime.cli import commands as cli

    previous = signal.getsignal(signal.SIGINT)
    try:
        with monkeypatch.context() as patch:
            patch.setattr(cli, "_problems", command)
            return cli.main(["problems"])
    finally:
        signal.signal(signal.SIGINT, previous)


def test_an_interrupt_handled_by_one_command_does_not_end_the_next(tmp_path, capsys, monkeypatch):
    """Found by the command-line fuzzer, whose workers call `main` many times: Ctrl-C that ended
    one command (exit 130) stayed recorded, and the next command's solve raised it again at once
    ("spacetime: interrupted", exit 130, with no Ctrl-C)."""
    import signal

    from spacetime.cli import main

    def pressed(args):
        signal.raise_signal(signal.SIGINT)

    assert main_with_problems_as(monkeypatch, pressed) == 130
    assert main(["solve", "downhill-walk", "--nodes", "20", "--quiet", "--no-report",
                 "--out", str(tmp_path / "walk")]) == 0
    assert st.load_results(tmp_path / "walk")["success"]


def test_an_interrupt_that_compiled_code_turned_into_another_error_is_an_interrupt(capsys, monkeypatch):
    """Seen in CI: Ctrl-C landing inside CasADi's DM-to-NumPy conversion came out as SystemError
    ("returned a result with an exception set"), a traceback and exit status 1. Any error raised
    while a Ctrl-C is pending is that Ctrl-C: exit 130 in one line."""
    import signal

    def pressed(args):
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt as exc:  # what the compiled wrapper does with it
            raise SystemError("<function DM.__array__> returned a result with an exception set") from exc

    assert main_with_problems_as(monkeypatch, pressed) == 130
    assert capsys.readouterr().err == "spacetime: interrupted\n"


def test_an_interrupt_that_compiled_code_swallowed_still_ends_the_command(capsys, monkeypatch):
    """Seen in CI: Ctrl-C landing in CasADi while the summary was built was swallowed there, and
    the solve wrote its folder and exited 0. A command that returns with a Ctrl-C pending exits
    130 (and `solve` checks before it writes its results folder)."""
    import signal

    def swallowed(args):
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:  # what compiled code may do with it
            pass
        return 0

    assert main_with_problems_as(monkeypatch, swallowed) == 130
    assert capsys.readouterr().err == "spacetime: interrupted\n"
