"""A long solve saves its progress and resumes: `solve(..., checkpoint=, resume_from=)`, the same for
the multistart, and `spacetime solve --out DIR --resume`.

The problem is the seed's downhill walk on 20 nodes: one IPOPT solve from the file's guess takes
31 iterations; it is interrupted at iteration 18. What is checked is what a user
relies on: the file a killed process leaves loads and fits the NLP; going on from it ends at the
solution an uninterrupted solve reaches, in fewer iterations than starting again; files that do
not belong to the problem, or are not checkpoints, are refused with a message naming them.
"""

import importlib
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import spacetime as st
from conftest import subprocess_environment
from spacetime.nlp.checkpoint import load_checkpoint
from spacetime.cli import main
from spacetime.problem_files.loader import load_problem

ipopt_module = importlib.import_module("spacetime.solvers.ipopt")
multistart_module = importlib.import_module("spacetime.solvers.multistart")
checkpoint_module = importlib.import_module("spacetime.nlp.checkpoint")

# The child saves every iterate and kills itself (SIGKILL: no Python cleanup runs) just after the
# file of iteration 18 is in place, or between writing iteration 19's and renaming it over 18's.
CHILD = textwrap.dedent("""
    import os, signal, sys
    from spacetime.nlp import checkpoint
    from spacetime.problem_files.loader import load_problem
    from spacetime.solvers.single_phase import solve
    path, point = sys.argv[1], sys.argv[2]
    checkpoint.SAVE_EVERY_S = 0.0
    save, replace = checkpoint.save_arrays, os.replace

    def saving(path, meta, arrays):
        save(path, meta, arrays)
        if point == "after save" and meta["iteration"] == 18:
            os.kill(os.getpid(), signal.SIGKILL)

    def renaming(source, target):
        if point == "before rename" and checkpoint.np.load(source)["meta"].item().count('"iteration": 19,'):
            os.kill(os.getpid(), signal.SIGKILL)
        replace(source, target)

    checkpoint.save_arrays = saving
    checkpoint.os.replace = renaming
    loaded = load_problem("downhill-walk", nodes=20)
    solve(loaded.problem, loaded.guess, progress=False, checkpoint=path)
    print("finished")
""")


@pytest.fixture(scope="module")
def walk():
    loaded = load_problem("downhill-walk", nodes=20)
    cold = st.solve(loaded.problem, loaded.guess, progress=False, check_discretisation=False)
    assert cold.success
    return loaded, cold


@pytest.mark.slow
@pytest.mark.parametrize("point", ["after save", "before rename"])
def test_a_killed_solve_leaves_a_checkpoint_that_resumes_to_the_same_solution(tmp_path, walk, point):
    loaded, cold = walk
    path = tmp_path / "walk.checkpoint.npz"
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    done = subprocess.run([sys.executable, str(script), str(path), point], env=subprocess_environment(),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == -signal.SIGKILL, (done.returncode, done.stderr[-1000:])
    # Killed between writing and renaming, the previous iterate's file is still whole.
    saved = load_checkpoint(path)
    nlp, _ = loaded.problem.build(loaded.guess)
    assert saved.iteration == 18 and saved.problem == "downhill-walk"
    assert saved.x.shape == nlp.x0.shape and saved.lam_g.shape == (nlp.g.numel(),)
    assert saved.fingerprint == nlp.fingerprint()

    resumed = st.solve(loaded.problem, loaded.guess, progress=False, check_discretisation=False, resume_from=path)
    assert resumed.success
    # The same local minimum: IPOPT's tol is 1e-10 on the scaled KKT error, which leaves the
    # objective (6.7e-4 N^2 m^2 s) to a few 1e-9 and x to about 1e-7 (rad, rad/s, s) between two
    # runs that approach it from different iterates.
    assert abs(resumed.objective - cold.objective) < 1e-8
    np.testing.assert_allclose(resumed.x, cold.x, atol=1e-6)
    assert resumed.iterations < cold.iterations, (resumed.iterations, cold.iterations)


def test_the_checkpoint_of_a_finished_solve_holds_its_solution(tmp_path, walk):
    """The last save is forced at the end, whatever the interval: its x is the returned x exactly.
    (sqpmethod stopped after 2 iterations: its whole solve of this problem takes minutes with qrqp.)"""
    loaded, cold = walk
    for solver, options in (("ipopt", {}), ("sqpmethod", {"max_iter": 2})):
        path = tmp_path / f"{solver}.npz"
        solution = st.solve(loaded.problem, loaded.guess, progress=False, check_discretisation=False,
                            solver=solver, options=options, checkpoint=path)
        saved = load_checkpoint(path)
        assert saved.iteration == solution.iterations
        np.testing.assert_array_equal(saved.x, solution.x)


def test_checkpointed_solves_have_their_own_cache_entry(tmp_path, walk, monkeypatch):
    """A solve without checkpoint gets the very solver it got before a checkpointed one ran."""
    loaded, _ = walk
    monkeypatch.setattr(ipopt_module, "CACHE", ipopt_module.SolverCache())
    st.solve(loaded.problem, loaded.guess, progress=False, check_discretisation=False)
    plain = dict(ipopt_module.CACHE.solvers)
    st.solve(loaded.problem, loaded.guess, progress=False, check_discretisation=False, checkpoint=tmp_path / "c.npz")
    st.solve(loaded.problem, loaded.guess, progress=False, check_discretisation=False)
    recorded = [key for key in ipopt_module.CACHE.solvers if key[-1] == "record"]
    assert len(recorded) == 1 and all(ipopt_module.CACHE.solvers[key] is plain[key] for key in plain)


def test_a_checkpoint_of_another_problem_is_refused(tmp_path, walk):
    loaded, _ = walk
    path = tmp_path / "walk.npz"
    st.solve(loaded.problem, loaded.guess, progress=False, check_discretisation=False, checkpoint=path,
             ipopt={"max_iter": 3})
    other = load_problem("downhill-walk", nodes=21)
    with pytest.raises(st.ResultsError, match=r"walk\.npz: checkpoint of problem 'downhill-walk' \(NLP fingerprint "
                                              r"\w{12}\), not of 'downhill-walk' as built now \(\w{12}\); resume with "
                                              r"the same problem and settings, or delete the checkpoint"):
        st.solve(other.problem, other.guess, progress=False, resume_from=path)
    with pytest.raises(st.ResultsError, match=r"walk\.npz: a solve checkpoint; resume it with solve$"):
        st.solve_multistart(loaded.problem, loaded.guess, progress=False, resume_from=path)
    with pytest.raises(st.SolverError, match="downhill-walk: checkpoints are for ipopt and sqpmethod, not witkin-kass"):
        st.solve(loaded.problem, loaded.guess, progress=False, solver="witkin-kass", resume_from=path)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "not ours", "missing"])
def test_a_corrupt_checkpoint_is_refused_with_its_name(tmp_path, walk, damage):
    loaded, _ = walk
    path = tmp_path / "walk.npz"
    st.solve(loaded.problem, loaded.guess, progress=False, check_discretisation=False, checkpoint=path,
             ipopt={"max_iter": 3})
    content = path.read_bytes()
    if damage == "garbage":
        path.write_bytes(b"\x00not a checkpoint" * 10)
    elif damage == "truncated":
        path.write_bytes(content[: len(content) // 2])
    elif damage == "not ours":
        np.savez(path, x=np.zeros(3))
    else:
        path.unlink()
    message = "no checkpoint to resume from" if damage == "missing" else (
        r"not a readable spacetime checkpoint \(.+\); delete it to start afresh")
    with pytest.raises(st.ResultsError, match=rf"walk\.npz: {message}$"):
        st.solve(loaded.problem, loaded.guess, progress=False, resume_from=path)


def test_a_resumed_multistart_skips_the_finished_starts(tmp_path, walk, monkeypatch):
    """Interrupted (Ctrl-C, raised from inside IPOPT's iteration callback) in the 4th of 10 starts:
    resuming solves starts 4 to 10 and the polish, 8 solves instead of 11, and ends as the
    uninterrupted multistart does (same best objective, same starts' summaries). Every start runs
    (certify=False): with the certificate the first start already ends the multistart here."""
    loaded, _ = walk
    whole = st.solve_multistart(loaded.problem, loaded.guess, progress=False, certify=False)
    path = tmp_path / "multistart.npz"
    monkeypatch.setattr(checkpoint_module, "SAVE_EVERY_S", 0.0)
    save = checkpoint_module.save_arrays

    def interrupting(where, meta, arrays):
        save(where, meta, arrays)
        if meta["multistart"]["start"] == 3 and "x" in arrays and meta["iteration"] == 5:
            raise KeyboardInterrupt

    monkeypatch.setattr(checkpoint_module, "save_arrays", interrupting)
    with pytest.raises(KeyboardInterrupt):
        st.solve_multistart(loaded.problem, loaded.guess, progress=False, checkpoint=path, certify=False)
    monkeypatch.setattr(checkpoint_module, "save_arrays", save)
    saved = load_checkpoint(path)
    assert saved.kind == "multistart" and len(saved.multistart["starts"]) == 3 and saved.multistart["start"] == 3
    assert saved.iteration == 5 and saved.x is not None

    solved, solve = [], multistart_module.solve
    monkeypatch.setattr(multistart_module, "solve", lambda *a, **k: solved.append(k.get("resume_from")) or solve(*a, **k))
    resumed = st.solve_multistart(loaded.problem, loaded.guess, progress=False, checkpoint=path, resume_from=path,
                                  certify=False)
    assert len(solved) == len(whole.starts) - 3 + 1
    assert solved[0] is not None and all(warm is None for warm in solved[1:])  # start 4 goes on from its iterate
    assert [s["objective"] for s in resumed.starts[:3]] == [s["objective"] for s in whole.starts[:3]]
    assert len(resumed.starts) == len(whole.starts)
    assert abs(resumed.objective - whole.objective) < 1e-12  # both ~1e-21: the passive gait, torque-free


@pytest.mark.slow
def test_ctrl_c_leaves_a_checkpoint_and_resume_finishes_the_solve(tmp_path, capsys):
    out = tmp_path / "walk"
    command = ["solve", "downhill-walk", "--nodes", "20", "--all-starts", "--out", str(out), "--no-report"]
    process = subprocess.Popen([sys.executable, "-c", "import sys; from spacetime.cli import main; sys.exit(main())",
                                *command], env=subprocess_environment(), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        for line in process.stdout:
            if line.startswith("start  3"):
                process.send_signal(signal.SIGINT)
                break
        _, stderr = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 130, stderr
    assert f"spacetime: interrupted; the solve's progress is in {out}.checkpoint.npz; continue it with: " in stderr
    assert stderr.strip().endswith("--resume")
    checkpoint = tmp_path / "walk.checkpoint.npz"
    assert load_checkpoint(checkpoint).kind == "multistart" and not out.exists()

    assert main(command) == 2  # a fresh solve would discard the progress: refused
    assert "an interrupted solve's checkpoint; continue it with --resume, or replace it with --overwrite" in (
        capsys.readouterr().err)
    assert main(command + ["--resume"]) == 0
    assert st.load_results(out).metadata["success"] and not checkpoint.exists()
    assert main(command[:-3] + ["--out", str(tmp_path / "other"), "--resume"]) == 2
    assert "--resume: no checkpoint" in capsys.readouterr().err


def test_resume_with_a_solver_that_keeps_no_checkpoint_is_refused(tmp_path, capsys):
    """The Witkin-Kass iteration is plain Python with no iteration callback: it solves without a
    checkpoint, and --resume says which solvers keep one."""
    assert main(["solve", "downhill-walk", "--solver", "witkin-kass", "--out", str(tmp_path / "w"), "--resume"]) == 2
    assert capsys.readouterr().err == ("spacetime: error: --resume: witkin-kass keeps no checkpoint; choices: "
                                       "ipopt, sqpmethod\n")


@pytest.mark.parametrize("flags", [[], ["--overwrite"], ["--resume"]])
def test_a_file_named_like_the_checkpoint_that_is_not_one_is_never_replaced(tmp_path, capsys, flags):
    """DIR.checkpoint.npz is written beside --out DIR while solving: a user's file of that name
    that is not a spacetime checkpoint is refused (with --overwrite too) before solving, unchanged."""
    out = tmp_path / "walk"
    mine = tmp_path / "walk.checkpoint.npz"
    np.savez(mine, data=np.arange(3.0))  # an .npz, but not a checkpoint
    before = mine.read_bytes()
    assert main(["solve", "downhill-walk", "--nodes", "20", "--out", str(out), "--no-report", *flags]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"spacetime: error: {mine}: ") and err.count("\n") == 1
    if flags != ["--resume"]:
        assert err == (f"spacetime: error: {mine}: exists and is not a spacetime checkpoint; refusing to replace it "
                       "(move it, or choose another name)\n")
    assert mine.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["walk.checkpoint.npz"]


def test_solve_with_a_checkpoint_path_that_is_a_users_file_refuses(tmp_path, walk):
    loaded, _ = walk
    mine = tmp_path / "notes.npz"
    mine.write_text("not a checkpoint")
    with pytest.raises(st.ResultsError, match=r"notes\.npz: exists and is not a spacetime checkpoint; refusing"):
        st.solve(loaded.problem, loaded.guess, progress=False, checkpoint=mine)
    with pytest.raises(st.ResultsError, match=r"notes\.npz: exists and is not a spacetime checkpoint; refusing"):
        st.solve_multistart(loaded.problem, loaded.guess, progress=False, checkpoint=mine)
    assert mine.read_text() == "not a checkpoint"
