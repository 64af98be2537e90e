"""Solver options: a linear solver IPOPT cannot load is refused in one line (exit 2, no crash) from
the command line, a problem file and Python; no iteration count is recorded that IPOPT did not
report; a problem file sets only the allow-listed options, never one that names a file, and no
file appears; the allow-list is IPOPT's own declarations; an allowed option still acts.

The reference for what IPOPT declares is IPOPT itself: its documentation, printed by the
installed library (print_options_mode = doxygen) in a child process."""

import json
import pathlib
import re
import subprocess
import sys
import textwrap

import pytest

import spacetime as st
from spacetime.cli import main
from spacetime.problem_files.loader import load_problem
from spacetime.solvers.ipopt import reported_iterations
from spacetime.solvers.options import (FILE_OPTIONS, OTHER_IPOPT, PROBLEM_FILE_IPOPT, PROBLEM_FILE_SQPMETHOD,
                                      RUNTIME_LINEAR_SOLVERS, SQPMETHOD_CHOICES, ipopt_registry, loadable_linear_solvers,
                                      available_linear_solvers)

from conftest import subprocess_environment

ROOT = pathlib.Path(__file__).resolve().parent.parent
URDF = ROOT / "models" / "compass_walker.urdf"

# A small periodic walk: 10 finite-difference nodes solve in well under a second.
SMALL = textwrap.dedent(f"""
    name = "small"

    [model]
    urdf = "{URDF}"

    [walker]
    stance_foot = "stance_foot"
    swing_foot = "swing_foot"
    slope = 0.0525

    [transcription]
    name = "finite-differences"
    nodes = 10

    [guess]
    name = "linear"
    amplitude_deg = 30
    rate_deg_per_s = 90

    [[constraints]]
    module = "duration"
    lower = 0.1
    upper = 1.0

    [[constraints]]
    module = "periodicity"
    transition = "heel_strike"

    [[objectives]]
    module = "torque_squared"
""")
MULTISTART = "\n[solver]\nmultistart = true\n"

# A two-phase file (tests/test_multiphase_file.py's), for the same rules in [[phases]] files.
MULTIPHASE = textwrap.dedent(f"""
    name = "stride"
    periodic = true

    [walker]
    stance_foot = "stance_foot"
    swing_foot = "swing_foot"
    slope = 0.0525

    [transcription]
    name = "hermite-simpson"
    nodes = 6

    [guess]
    name = "linear"
    amplitude_deg = 20
    rate_deg_per_s = 60

    [[constraints]]
    module = "duration"
    lower = 0.1
    upper = 1.0

    [[objectives]]
    module = "torque_squared"

    [[phases]]
    name = "left"
    model = {{ urdf = "{ROOT / 'models' / 'leg_length_discrepancy_left_stance.urdf'}" }}

    [[phases]]
    name = "right"
    model = {{ urdf = "{ROOT / 'models' / 'leg_length_discrepancy_right_stance.urdf'}" }}
""")


def write(folder: pathlib.Path, text: str, name: str = "problem.toml") -> pathlib.Path:
    path = folder / name
    path.write_text(text)
    return path


def unavailable(folder: pathlib.Path, name: str = "ma97") -> dict[str, str]:
    """Options that make linear solver `name` (or "mc19") unavailable: none where this machine has
    no HSL library (the case of the casadi wheel), else an hsllib that does not exist."""
    return {"hsllib": str(folder / "no-libhsl.so")} if name in loadable_linear_solvers(None, None) else {}


def cli(*argv: str, cwd: pathlib.Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-P", "-m", "spacetime.cli", *argv], cwd=cwd, capture_output=True,
                          text=True, timeout=600, env=subprocess_environment())


# --- linear solvers IPOPT cannot load ----------------------------------------------------------------------
def test_an_unavailable_linear_solver_on_the_command_line_ends_in_one_line_not_a_segfault(tmp_path):
    """Before: the multistart's third start reused the first start's solver, whose MA97 had not
    loaded, and the process died of SIGSEGV (return code -11). Run in a child so a crash shows
    as its return code."""
    extra = [f"--solver-option={key}={value}" for key, value in unavailable(tmp_path).items()]
    out = tmp_path / "never"
    run = cli("solve", str(write(tmp_path, SMALL + MULTISTART)), "--solver-option", "linear_solver=ma97", *extra,
              "--quiet", "--no-report", "--out", str(out), cwd=tmp_path)
    assert run.returncode == 2, (run.returncode, run.stderr[-2000:])
    assert run.stderr.startswith("spacetime: error: ") and run.stderr.count("\n") == 1, run.stderr
    assert "ipopt.linear_solver (override): 'ma97' is not available here" in run.stderr
    assert "; available: mumps" in run.stderr
    assert not out.exists() and not out.with_name("never.checkpoint.npz").exists()


def test_an_unavailable_linear_solver_in_a_problem_file_is_refused_naming_the_file(tmp_path):
    options = unavailable(tmp_path)
    text = SMALL + '\n[ipopt]\nlinear_solver = "ma97"\n'
    with pytest.raises(st.ProblemError) as error:
        load_problem(write(tmp_path, text), ipopt=options)
    message = str(error.value)
    assert re.match(rf"{re.escape(str(tmp_path / 'problem.toml'))}: line \d+: ipopt.linear_solver: 'ma97' is not "
                    "available here", message)
    assert "available: mumps" in message and "\n" not in message
    with pytest.raises(st.ProblemError, match=r"stride.toml: line \d+: ipopt.linear_solver: 'ma97' is not available here"):
        load_problem(write(tmp_path, MULTIPHASE + '\n[ipopt]\nlinear_solver = "ma97"\n', "stride.toml"),
                     ipopt=options)


def test_an_unavailable_linear_solver_from_python_is_a_solver_error(tmp_path):
    """Before: `solve` returned an Invalid_Option solution with a garbage iteration count."""
    loaded = load_problem(write(tmp_path, SMALL))
    options = {"linear_solver": "ma97", **unavailable(tmp_path)}
    with pytest.raises(st.SolverError, match=r"^small: IPOPT option linear_solver: 'ma97' is not available here: "
                                             r".*; available: mumps"):
        st.solve(loaded.problem, loaded.guess, ipopt=options, progress=False)
    with pytest.raises(st.SolverError, match=r"IPOPT option linear_system_scaling: 'mc19' is not available here"):
        st.solve(loaded.problem, loaded.guess, ipopt={"linear_system_scaling": "mc19", **unavailable(tmp_path, "mc19")},
                 progress=False)


@pytest.mark.parametrize("name", ("mumps",) + RUNTIME_LINEAR_SOLVERS)
def test_every_available_linear_solver_solves_and_the_others_are_refused(tmp_path, name):
    """Whatever this machine has: an available solver (MUMPS always; SPRAL is in the wheel; HSL
    where a libhsl is installed) reaches the optimum that MUMPS reaches, to the solve's tolerance;
    an unavailable one is refused before IPOPT sees it."""
    loaded = load_problem(write(tmp_path, SMALL))
    ipopt = {"tol": 1e-10, "linear_solver": name}
    if name not in available_linear_solvers():
        with pytest.raises(st.SolverError, match=f"'{name}' is not available here"):
            st.solve(loaded.problem, loaded.guess, ipopt=ipopt, progress=False)
        return
    solution = st.solve(loaded.problem, loaded.guess, ipopt=ipopt, progress=False)
    reference = st.solve(loaded.problem, loaded.guess, ipopt={"tol": 1e-10}, progress=False)
    assert solution.success and reference.success
    assert solution.objective == pytest.approx(reference.objective, rel=1e-6, abs=1e-8)


# --- iteration counts --------------------------------------------------------------------------------------
CHILD = textwrap.dedent("""
    import json, os, casadi
    x = casadi.SX.sym("x", 2)
    solver = casadi.nlpsol("s", "ipopt", {"x": x, "f": (x[0] - 1) ** 2 + x[1] ** 2},
                           {"ipopt": {"print_level": 0, "sb": "yes", "linear_solver": "ma57", "hsllib": HSLLIB},
                            "print_time": False, "error_on_fail": False})
    solver(x0=[0, 0])
    stats = solver.stats()
    print(json.dumps({key: stats[key] for key in ("iter_count", "return_status") if key in stats}
                     | ({"iterations": stats["iterations"]} if "iterations" in stats else {})), flush=True)
    os._exit(0)  # a solver whose HSL library did not load may crash when freed
""")


def test_no_iteration_count_is_recorded_that_ipopt_did_not_report(tmp_path):
    """IPOPT stopped before its first iterate (a linear solver it could not load) leaves
    `iter_count` uninitialised (-2062072128 was recorded in a result.json); its intermediate
    callback, which CasADi keeps in stats["iterations"], saw no iterate: the count is 0. Where it
    did iterate, the count is IPOPT's."""
    code = CHILD.replace("HSLLIB", repr(str(tmp_path / "no-libhsl.so")))
    run = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, timeout=300)
    stats = json.loads(run.stdout.splitlines()[-1])
    assert stats["return_status"] == "Invalid_Option"
    assert reported_iterations(stats) == 0
    assert reported_iterations({"iter_count": -2062072128, "return_status": "Invalid_Option"}) == 0
    assert reported_iterations({"iter_count": 1887436544, "iterations": {"obj": [1.0, 0.5]}}) == 1
    loaded = load_problem(write(tmp_path, SMALL))
    solution = st.solve(loaded.problem, loaded.guess, ipopt={"max_iter": 4}, progress=False)
    assert solution.iterations == 4 and solution.status == "Maximum_Iterations_Exceeded"


# --- what a problem file may set ---------------------------------------------------------------------------
@pytest.mark.parametrize("key, value", [("output_file", "TARGET"), ("option_file_name", "TARGET"),
                                        ("hsllib", "TARGET"), ("pardisolib", "TARGET"),
                                        ("file_print_level", 5), ("file_append", "yes")])
@pytest.mark.parametrize("where", ["ipopt", "solver.options", "multiphase"])
def test_file_options_are_refused_in_problem_files_and_no_file_is_touched(tmp_path, monkeypatch, capsys, key, value,
                                                                          where):
    """Before: `output_file` in [ipopt] created (or truncated) any file the user can write, and
    `option_file_name` read one. The target exists with content: it must be left as it was, and
    no results folder, log or checkpoint may appear."""
    monkeypatch.chdir(tmp_path)
    target = tmp_path / "precious.txt"
    target.write_text("max_iter 1\n")  # as an options file, it would stop IPOPT after one iteration
    shown = json.dumps(str(target) if value == "TARGET" else value)
    section = "solver.options" if where == "solver.options" else "ipopt"
    base, name = (MULTIPHASE, "stride.toml") if where == "multiphase" else (SMALL, "problem.toml")
    path = write(tmp_path, base + f"\n[{section}]\n{key} = {shown}\n", name)
    before = sorted(p.name for p in tmp_path.iterdir())
    code = main(["solve", str(path), "--quiet", "--no-report", "--out", str(tmp_path / "out")])
    _, stderr = capsys.readouterr()
    assert code == 2
    assert stderr.startswith(f"spacetime: error: {path}: ") and stderr.count("\n") == 1, stderr
    assert f"{section}.{key}: " in stderr and "spacetime.solvers.options.PROBLEM_FILE_IPOPT" in stderr
    assert target.read_text() == "max_iter 1\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_sweep_and_search_parameters_of_ipopt_are_numbers(tmp_path):
    """`parameters` (sweep --param/--set, search --set) take numbers; a sweep's fixed ones come back
    from its sweep.json on resuming, so a string there could have named IPOPT's output file."""
    target = tmp_path / "precious.txt"
    with pytest.raises(st.ProblemError, match=r"parameter 'ipopt.output_file' must be a number, got a string"):
        load_problem(write(tmp_path, SMALL), parameters={"ipopt.output_file": str(target)})
    assert not target.exists()
    loaded = load_problem(write(tmp_path, SMALL), parameters={"ipopt.max_iter": 40.0})
    assert loaded.ipopt == {"max_iter": 40} and type(loaded.ipopt["max_iter"]) is int


def test_a_problem_file_sets_only_allowed_options_with_values_of_their_type(tmp_path):
    """Values are checked when the file is read, against IPOPT's declared type and range: before,
    a wrong value reached IPOPT, whose refusal named neither the file nor the option."""
    cases = [('max_iter = "many"', r"ipopt.max_iter: must be an integer >= 0, got str 'many'"),
             ("max_iter = 2.5", r"ipopt.max_iter: must be an integer >= 0, got 2.5"),
             ("tol = -1", r"ipopt.tol: must be a number > 0, got -1.0"),
             ('mu_strategy = "adaptve"', r"ipopt.mu_strategy: must be one of monotone, adaptive, got 'adaptve'"),
             ("max_iterations = 3", r"ipopt.max_iterations: not one of the options a problem file may set "
                                    r"\(did you mean max_iter\?\)"),
             ('derivative_test = "first-order"', r"ipopt.derivative_test: the derivative checker is for"),
             ('print_options_documentation = "yes"', r"ipopt.print_options_documentation: it prints IPOPT's whole")]
    for line, message in cases:
        with pytest.raises(st.ProblemError, match=message):
            load_problem(write(tmp_path, SMALL + f"\n[ipopt]\n{line}\n"))
    loaded = load_problem(write(tmp_path, SMALL + '\n[ipopt]\nmax_iter = 3.0\nmu_strategy = "Monotone"\n'))
    assert loaded.ipopt == {"max_iter": 3, "mu_strategy": "Monotone"} and type(loaded.ipopt["max_iter"]) is int


def test_sqpmethod_and_witkin_kass_options_of_a_problem_file_are_checked_when_it_is_read(tmp_path):
    """sqpmethod's `qpsol` names a plugin CasADi loads from disk, and CasADi's options include
    code generation and compilers (`jit`, `compiler`): a problem file picks among the QP
    solvers listed and sets only numbers and switches."""
    sqp = SMALL + '\n[solver]\nname = "sqpmethod"\n\n[solver.options]\n'
    cases = [(sqp + 'qpsol = "../../tmp/evil"\n', r"solver.options.qpsol: must be one of qrqp, osqp"),
             (sqp + "jit = true\n", r"solver.options.jit: not one of the sqpmethod options a problem file may set"),
             (sqp + 'max_iter = "x"\n', r"solver.options.max_iter: must be an integer, got str 'x'"),
             (sqp + "elastic_mode = 1\n", r"solver.options.elastic_mode: must be true or false, got int 1"),
             (SMALL + '\n[solver]\nname = "witkin-kass"\n\n[solver.options]\nmaxiter = 3\n',
              r"solver.options.maxiter: witkin-kass: unknown option 'maxiter'; accepted: max_iter"),
             (SMALL + '\n[solver.options]\noutput_file = "x.txt"\n', r"solver.options.output_file: names a file")]
    for text, message in cases:
        with pytest.raises(st.ProblemError, match=message):
            load_problem(write(tmp_path, text))
    loaded = load_problem(write(tmp_path, sqp + 'qpsol = "osqp"\nmax_iter = 4.0\n'))
    assert loaded.metadata["solver"]["options"] == {"qpsol": "osqp", "max_iter": 4}
    # The user's own command line still reaches every option (CasADi judges those).
    loaded = load_problem(write(tmp_path, sqp), solver_options={"print_iteration": True})
    assert loaded.metadata["solver"]["options"] == {"print_iteration": True}


def test_the_command_line_and_python_may_set_a_log_file(tmp_path, capsys):
    """The user's own flag is not a problem file: `--solver-option output_file=LOG` writes IPOPT's
    log there (and Python's ipopt= does the same). file_print_level defaults to print_level,
    which --quiet and progress=False make 0."""
    log = tmp_path / "ipopt.log"
    out = tmp_path / "out"
    code = main(["solve", str(write(tmp_path, SMALL)), "--quiet", "--no-report", "--out", str(out),
                 "--solver-option", f"output_file={log}", "--solver-option", "file_print_level=5",
                 "--solver-option", "max_iter=3"])
    capsys.readouterr()
    assert code == 1 and "Maximum Number of Iterations Exceeded" in log.read_text()
    loaded = load_problem(write(tmp_path, SMALL))
    other = tmp_path / "python.log"
    st.solve(loaded.problem, loaded.guess, ipopt={"output_file": str(other), "file_print_level": 5, "max_iter": 2},
             progress=False)
    assert "Maximum Number of Iterations Exceeded" in other.read_text()


def test_an_allowed_option_still_changes_the_solve(tmp_path):
    """The allow-list refuses, it does not filter: max_iter from the file stops IPOPT there, and a
    monotone barrier from the file takes another path than the default adaptive one."""
    loaded = load_problem(write(tmp_path, SMALL + "\n[ipopt]\nmax_iter = 3\n"))
    solution = loaded.solve(progress=False)
    assert solution.iterations == 3 and solution.status == "Maximum_Iterations_Exceeded"
    free = load_problem(write(tmp_path, SMALL)).solve(progress=False)
    monotone = load_problem(write(tmp_path, SMALL + '\n[ipopt]\nmu_strategy = "monotone"\n')).solve(progress=False)
    assert free.success and monotone.success and monotone.iterations != free.iterations


def test_an_ipopt_opt_in_the_current_folder_is_not_read(tmp_path, monkeypatch):
    """IPOPT reads ./ipopt.opt unless told otherwise: options nobody gave and result.json would not
    record, and an output_file there would be created. spacetime sets option_file_name = ""."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ipopt.opt").write_text("max_iter 1\noutput_file from-ipopt-opt.txt\n")
    loaded = load_problem(write(tmp_path, SMALL))
    solution = st.solve(loaded.problem, loaded.guess, progress=False)
    assert solution.success and solution.iterations > 1
    assert not (tmp_path / "from-ipopt-opt.txt").exists()


# --- the allow-list is IPOPT's own declarations ------------------------------------------------------------
def test_the_allow_list_states_ipopts_declared_types_ranges_and_choices():
    """Every allowed option, and every other one spacetime knows, is declared by the installed
    IPOPT exactly so (choices compared as sets; `sb`, which IPOPT does not document, aside); the
    file-valued options are exactly IPOPT's free-form string options, and none is allowed."""
    registry = ipopt_registry()
    assert len(registry) > 250  # the documentation was printed and parsed
    for name, spec in {**PROBLEM_FILE_IPOPT, **OTHER_IPOPT}.items():
        if name == "sb":
            continue
        live = registry[name]
        assert (spec.kind, spec.lower, spec.lower_strict, spec.upper, spec.upper_strict) == \
               (live.kind, live.lower, live.lower_strict, live.upper, live.upper_strict), name
        assert set(spec.choices) == set(live.choices), name
    free_form = {name for name, spec in registry.items() if spec.kind == "string" and not spec.choices}
    assert free_form == set(FILE_OPTIONS)
    assert not free_form & set(PROBLEM_FILE_IPOPT)
    import casadi
    for name in PROBLEM_FILE_SQPMETHOD:
        assert casadi.nlpsol_option_type("sqpmethod", name) in ("OT_INT", "OT_DOUBLE", "OT_BOOL", "OT_STRING"), name
    assert set(SQPMETHOD_CHOICES) <= set(PROBLEM_FILE_SQPMETHOD)
