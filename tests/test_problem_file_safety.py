"""Problem files that import code, give values of the wrong type or in two units, or are shaped to
break the reader: each ends in one ProblemError line naming the file and the key (exit status 2
from the CLI), or in the correct result; nothing is imported that the user did not allow."""

import math
import re
import sys
import textwrap

import pytest

import spacetime as st
from spacetime.problem import modules
from spacetime.cli import main
from spacetime.problem_files.loader import load_problem, problem_parameters

from test_problem_file import BASE, write

# A module whose import leaves a mark: the proof that a refused name imported nothing.
SIDE_EFFECT = textwrap.dedent("""
    import pathlib
    from dataclasses import dataclass
    from spacetime.problem.objectives import TorqueSquared

    pathlib.Path(__file__).with_name("{marker}").write_text("imported")

    @dataclass(frozen=True)
    class Effort(TorqueSquared):
        name = "{name}"

    @dataclass(frozen=True)
    class Pointed(TorqueSquared):
        name = "{name}_pointed"
        point: tuple[float, float, float] = (0.0, 0.0, 0.0)
""")


def user_module(tmp_path, monkeypatch, module: str, name: str = "effort") -> "pathlib.Path":
    """A module file `module`.py on sys.path that writes `module`.imported when imported."""
    marker = tmp_path / f"{module}.imported"
    (tmp_path / f"{module}.py").write_text(SIDE_EFFECT.format(marker=marker.name, name=name))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, module, raising=False)
    return marker


def with_objective(module: str, extra: str = "") -> str:
    return BASE.replace('module = "torque_squared"', f'module = "{module}"{extra}')


# --- 4. imports -----------------------------------------------------------------------------------
def test_a_file_alone_imports_nothing(tmp_path, monkeypatch):
    """'package.module:Class' is refused before any import unless allowed: the module's import
    would write a file, and no file appears (not even through problem_parameters)."""
    marker = user_module(tmp_path, monkeypatch, "side_effect_a")
    path = write(tmp_path, with_objective("side_effect_a:Effort"))
    with pytest.raises(st.ProblemError, match=r"objectives\[0\]: module 'side_effect_a:Effort' would import "
                                              r"'side_effect_a', .*--allow-module side_effect_a.*"
                                              r"allow_modules=\['side_effect_a'\].*registered modules: .*torque_squared"):
        load_problem(path)
    problem_parameters(path)
    assert not marker.exists() and "side_effect_a" not in sys.modules
    # a name that only starts like the allowed package is not inside it
    with pytest.raises(st.ProblemError, match="would import 'side_effect_a'"):
        load_problem(path, allow_modules=["side_effect"])
    assert not marker.exists()


def test_a_stdlib_module_with_import_time_effects_is_not_imported(tmp_path):
    """`this` prints the Zen of Python when imported; a file naming it imports nothing."""
    if "this" in sys.modules:
        pytest.skip("`this` was imported by something else in this process")
    path = write(tmp_path, with_objective("this:Effort"))
    with pytest.raises(st.ProblemError, match="would import 'this'"):
        load_problem(path)
    assert "this" not in sys.modules


def test_an_allowed_module_is_imported(tmp_path, monkeypatch):
    """The explicit opt-in in Python: the module (or a package's submodule) is imported and used."""
    marker = user_module(tmp_path, monkeypatch, "side_effect_b")
    problem, *_ = load_problem(write(tmp_path, with_objective("side_effect_b:Effort")),
                               allow_modules=["side_effect_b"], check=False)
    assert type(problem.objectives[0]).__name__ == "Effort" and marker.exists()


def test_cli_solve_allow_module(tmp_path, monkeypatch, capsys):
    """`spacetime solve FILE` refuses the import with exit status 2 and says how to allow it;
    with --allow-module the module is imported and the file solves."""
    marker = user_module(tmp_path, monkeypatch, "side_effect_c")
    path = write(tmp_path, with_objective("side_effect_c:Effort"))
    assert main(["solve", str(path), "--out", str(tmp_path / "refused"), "--quiet"]) == 2
    error = capsys.readouterr().err
    assert re.match(rf"spacetime: error: {re.escape(str(path))}: line \d+: objectives\[0\]: module 'side_effect_c:Effort' "
                    "would import", error)
    assert "--allow-module side_effect_c" in error and error.count("\n") == 1
    assert not marker.exists() and not (tmp_path / "refused").exists()
    status = main(["solve", str(path), "--out", str(tmp_path / "allowed"), "--quiet", "--no-report",
                   "--allow-module", "side_effect_c"])
    assert status in (0, 1) and marker.exists() and (tmp_path / "allowed" / "result.json").is_file()


def installed_distribution(tmp_path, monkeypatch, module: str, entry: str) -> "pathlib.Path":
    """An installed distribution, as importlib.metadata sees one: a .dist-info folder with a
    `spacetime.problem.modules` entry point `entry` = module:Effort, on sys.path beside the module."""
    marker = user_module(tmp_path, monkeypatch, module, name=entry)
    info = tmp_path / f"{module}_dist-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {module}-dist\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[spacetime.modules]\n{entry} = {module}:Effort\n")
    return marker


def test_entry_point_modules_are_named_in_files(tmp_path, monkeypatch):
    """An installed package's `spacetime.problem.modules` entry point: usable by its name (and by its
    'module:Class' value) without an opt-in, listed among the known modules, and loaded only when
    a file names it."""
    marker = installed_distribution(tmp_path, monkeypatch, "side_effect_d", "installed_effort")
    load_problem(write(tmp_path, BASE), check=False)
    with pytest.raises(st.ProblemError, match="unknown module 'instaled_effort'; known modules: .*installed_effort"):
        load_problem(write(tmp_path, with_objective("instaled_effort")), check=False)
    assert not marker.exists()
    problem, *_ = load_problem(write(tmp_path, with_objective("installed_effort")), check=False)
    assert type(problem.objectives[0]).__name__ == "Effort" and marker.exists()
    problem, *_ = load_problem(write(tmp_path, with_objective("side_effect_d:Effort")), check=False)
    assert type(problem.objectives[0]).__name__ == "Effort"
    with pytest.raises(st.ProblemError, match="would import 'side_effect_d'"):  # only the entry point's object
        load_problem(write(tmp_path, with_objective("side_effect_d:Pointed")), check=False)


def test_a_broken_entry_point_is_one_line(tmp_path, monkeypatch):
    info = tmp_path / "broken_dist-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-dist\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[spacetime.modules]\nbroken_effort = no_such_module_xyz:Effort\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(st.ProblemError, match=r"objectives\[0\]: module 'broken_effort': the entry point broken_effort "
                                              r"= 'no_such_module_xyz:Effort' \(spacetime.modules\) cannot be loaded: "
                                              "ModuleNotFoundError"):
        load_problem(write(tmp_path, with_objective("broken_effort")), check=False)


# --- 6. module names that used to end in tracebacks ------------------------------------------------
@pytest.mark.parametrize("name, allowed, message", [
    ("3", (), r"a module name must be a non-empty string, got int 3; known modules: "),
    ('""', (), r"a module name must be a non-empty string, got ''"),
    ("[1]", (), r"a module name must be a non-empty string, got an array of 1"),
    ('".relative:Effort"', ["relative"], r"module '.relative:Effort': expected 'package.module:Class', an absolute"),
    ('"pkg:"', ["pkg"], r"module 'pkg:': expected 'package.module:Class'"),
    ('"spacetime.problem.modules:Module"', (), r"would import 'spacetime.problem.modules'"),
    ('"spacetime.problem.modules:Module"', ["spacetime"], r"'spacetime.problem.modules:Module' is not a usable module: a module is a "
                                                  r"dataclass subclass of spacetime.Constraint or spacetime.Objective with a name"),
    ('"spacetime.problem.constraints.base:JointQuantityRange"', ["spacetime"], r"is not a usable module"),
    ('"os:path"', ["os"], r"'os:path' is not a spacetime Module subclass"),
    ('"no_such_module_xyz:Effort"', ["no_such_module_xyz"], r"cannot be imported: ModuleNotFoundError"),
    ('"broken_syntax_xyz:Effort"', ["broken_syntax_xyz"], r"cannot be imported: SyntaxError: "),
])
def test_bad_module_names_are_one_line(tmp_path, monkeypatch, name, allowed, message):
    (tmp_path / "broken_syntax_xyz.py").write_text("def broken(:\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    path = write(tmp_path, BASE.replace('module = "torque_squared"', f"module = {name}"))
    with pytest.raises(st.ProblemError, match=message) as caught:
        load_problem(path, allow_modules=allowed, check=False)
    assert re.match(rf"{re.escape(str(path))}: line \d+: objectives\[0\]: ", str(caught.value))
    assert "\n" not in str(caught.value)


# --- 5. types and units -----------------------------------------------------------------------------
@pytest.mark.parametrize("old, new, message", [
    ('module = "torque_squared"', 'module = "torque_squared"\nintegral = "false"',
     r"objectives\[0\].integral: must be true or false \(torque_squared.integral\), got a string \('false'\)"),
    ('module = "torque_squared"', 'module = "torque_squared"\nintegral = 0',
     r"objectives\[0\].integral: must be true or false .*got int 0"),
    ('module = "torque_squared"', 'module = "torque_squared"\nweight = true',
     r"objectives\[0\].weight: must be a finite number \(torque_squared.weight\), got a boolean \(true\)"),
    ('module = "torque_squared"', 'module = "torque_squared"\nweight = nan',
     r"objectives\[0\].weight: must be a finite number .*got float nan"),
    ('module = "torque_squared"', 'module = "torque_squared"\nweights = { hip_joint = "2" }',
     r"objectives\[0\].weights: must be a table of finite numbers \(torque_squared.weights\), got a table "
     r"\(torque_squared.weights\['hip_joint'\]: input should be a valid number\)"),
    ("upper = 1.0", "upper = inf", r"constraints\[0\].upper: must be a finite number \(duration.upper\), got float inf"),
    ("lower = 0.1", 'lower = "0.1"', r"constraints\[0\].lower: must be a finite number \(duration.lower\), got a string"),
    ("lower = 0.1", "lower = 0.1\nlower_deg = 5",
     r"constraints\[0\]: duration.lower is given twice, as 'lower' and 'lower_deg'; give one"),
    ("lower = 0.1", "lower_deg_per_s = 5\nlower_deg = 5",
     r"constraints\[0\]: duration.lower is given twice, as 'lower_deg_per_s' and 'lower_deg'"),
    ("[ipopt]", '[[constraints]]\nmodule = "fixed_state"\nq = [0.1, "a"]\n\n[ipopt]',
     r"constraints\[1\].q: must be an array of finite numbers \(fixed_state.q\), got an array of 2 "
     r"\(fixed_state.q\[1\]: input should be a valid number\)"),
    ("[ipopt]", '[[constraints]]\nmodule = "fixed_state"\nv = "fast"\n\n[ipopt]',
     r"constraints\[1\].v: must be an array of finite numbers \(fixed_state.v\), got a string"),
    ("[ipopt]", '[[constraints]]\nmodule = "joint_range"\njoint_deg = 3\n\n[ipopt]',
     r"constraints\[1\]: module 'joint_range' has no parameter 'joint_deg'; parameters: joint, lower, upper"),
    ("[ipopt]", '[[constraints]]\nmodule = "joint_range"\njoint = 3\n\n[ipopt]',
     r"constraints\[1\].joint: must be a string \(joint_range.joint\), got int 3"),
    ("[ipopt]", '[[constraints]]\nmodule = "lengthening_velocity_limit"\njoint = "hip_joint"\n'
                'threshold = 1.0\nthreshold_deg_per_s = 60\n\n[ipopt]',
     r"lengthening_velocity_limit.threshold is given twice, as 'threshold' and 'threshold_deg_per_s'"),
    ('name = "finite_differences"\nnodes = 10', 'name = "trapezoidal"\nnodes = 10\nmesh = "even"',
     r"transcription.mesh: must be an array of finite numbers \(trapezoidal.mesh\), got a string"),
    ("[ipopt]", '[[contacts]]\nframe = "swing_foot"\npoint = [0, "x", 0]\n\n[ipopt]',
     r"contacts\[0\].point: must be an array of finite numbers, got an array of 3"),
])
def test_parameters_are_checked_against_their_declared_types(tmp_path, old, new, message):
    path = write(tmp_path, BASE.replace(old, new, 1))
    with pytest.raises(st.ProblemError, match=message) as caught:
        load_problem(path, check=False)
    assert str(caught.value).startswith(f"{path}: ") and "\n" not in str(caught.value)


def test_well_typed_values_give_the_declared_types(tmp_path):
    """The correct result: true is True, an integer where a float is declared is that float, a
    degree value is converted once."""
    text = BASE.replace('module = "torque_squared"', 'module = "torque_squared"\nintegral = true\nweight = 2') \
        .replace("lower = 0.1", "lower = 0").replace("nodes = 10", "nodes = 10\n")
    problem, *_ = load_problem(write(tmp_path, text), check=False)
    effort, duration = problem.objectives[0], problem.constraints[0]
    assert effort.integral is True and effort.weight == 2.0 and type(effort.weight) is float
    assert duration.lower == 0.0 and type(duration.lower) is float
    assert modules.create({"module": "joint_range", "joint": "hip_joint", "lower_deg": -90}, "constraint").lower \
        == pytest.approx(-math.pi / 2, rel=1e-15)


def test_declared_array_lengths_are_checked(tmp_path, monkeypatch):
    """A parameter declared tuple[float, float, float] takes an array of three numbers."""
    user_module(tmp_path, monkeypatch, "side_effect_e")
    path = write(tmp_path, with_objective("side_effect_e:Pointed", "\npoint = [1.0, 2.0]"))
    with pytest.raises(st.ProblemError, match=r"objectives\[0\].point: must be an array of 3 finite numbers "
                                              r"\(effort_pointed.point\), got an array of 2"):
        load_problem(path, allow_modules=["side_effect_e"], check=False)
    path = write(tmp_path, with_objective("side_effect_e:Pointed", "\npoint = [1, 2.0, 3]"))
    problem, *_ = load_problem(path, allow_modules=["side_effect_e"], check=False)
    assert problem.objectives[0].point == (1.0, 2.0, 3.0)


def test_every_registered_parameter_has_a_checked_type():
    """Generic, not per module: every init field of every registered module (and transcription,
    and Contact) resolves to a declared type that a strict validator checks; a field whose hint
    did not resolve would be silently unchecked."""
    from spacetime.problem.contacts import Contact
    from spacetime.transcriptions.registry import TRANSCRIPTIONS

    classes = [*modules.REGISTRY.values(), *TRANSCRIPTIONS.values(), Contact]
    for cls in classes:
        for field, hint in modules.field_types(cls).items():
            assert hint is not modules.Any, f"{cls.__name__}.{field} has no resolvable type"
            assert modules._adapter(hint) is not None, f"{cls.__name__}.{field}: {hint} has no validator"


# --- 6. shapes and sizes that used to end in tracebacks ------------------------------------------
@pytest.mark.parametrize("old, new, message", [
    ("slope = 0.0525", "slope = 0.0525\nrelabel = [[0, 0, 1, 1], [0, 0, 0]]",
     r"walker.relabel: must be a matrix: an array of rows of equal length.*\(row lengths 4, 3\)"),
    ("slope = 0.0525", "slope = 0.0525\nrelabel = [[0, 0, 1, 1], 5]", r"walker.relabel: must be a matrix"),
    ("slope = 0.0525", "slope = 0.0525\nrelabel = [[], []]", r"walker.relabel: must be a matrix"),
    ("slope = 0.0525", "slope = 0.0525\nrelabel = [[0, 0, 1, nan], [0, 0, 0, -1]]", r"walker.relabel: must be a matrix"),
    ("upper = 1.0", "upper = 1" + "0" * 400,
     r"constraints\[0\].upper: an integer of 401 digits is beyond TOML's 64-bit integers"),
    ("amplitude_deg = 30", "amplitude_deg = 9223372036854775808",
     r"guess.amplitude_deg: an integer of 19 digits is beyond TOML's 64-bit integers"),
    ("nodes = 10", "nodes = 100000000000000000000000000", r"transcription.nodes: an integer of 27 digits"),
    ("max_iter = 100", "max_iter = -9223372036854775809", r"ipopt.max_iter: an integer of 19 digits"),
    ("[ipopt]", "deep = " + "[" * 5000 + "]" * 5000 + "\n[ipopt]", r"nested too deeply to read"),
    ("[ipopt]", "deep = " + "[" * 40 + "]" * 40 + "\n[ipopt]",
     r"deep\[0\]\[0\].*: tables and arrays nested more than 16 deep"),
])
def test_shapes_and_sizes_are_one_line(tmp_path, old, new, message):
    path = write(tmp_path, BASE.replace(old, new, 1))
    with pytest.raises(st.ProblemError, match=message) as caught:
        load_problem(path, check=False)
    assert str(caught.value).startswith(f"{path}: ") and "\n" not in str(caught.value)


def test_cli_exit_status_2_for_a_traceback_case(tmp_path, capsys):
    path = write(tmp_path, BASE.replace("slope = 0.0525", "slope = 0.0525\nrelabel = [[0, 0, 1], [0]]"))
    assert main(["solve", str(path), "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err
    assert error.startswith(f"spacetime: error: {path}: line 11: walker.relabel: must be a matrix")
    assert error.count("\n") == 1


def test_an_unresolvable_annotation_leaves_the_other_fields_checked(tmp_path, monkeypatch):
    """A user module whose one annotation names something undefined: that field is left to the
    module, the others are still checked against their types."""
    (tmp_path / "side_effect_f.py").write_text(textwrap.dedent("""
        from __future__ import annotations
        from dataclasses import dataclass
        from spacetime.problem.objectives import TorqueSquared

        @dataclass(frozen=True)
        class Odd(TorqueSquared):
            name = "odd_effort"
            shape: Undefined | None = None
            gain: float = 1.0
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    types = modules.field_types(modules._resolve("side_effect_f:Odd", ["side_effect_f"]))
    assert types["shape"] is modules.Any and types["gain"] is float and types["integral"] is bool
    path = write(tmp_path, with_objective("side_effect_f:Odd", '\ngain = "high"'))
    with pytest.raises(st.ProblemError, match=r"objectives\[0\].gain: must be a finite number \(odd_effort.gain\)"):
        load_problem(path, allow_modules=["side_effect_f"], check=False)
