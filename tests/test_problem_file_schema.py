"""The problem-file format as a JSON Schema (`spacetime schema`), registry names in either spelling,
errors that say the line, and the walker's defaults only where a file declares a walker.

The schema and the loader come from the same declared models (spacetime.problem_files.schema): every
shipped file must pass both, and each malformed file below must be refused by both, so that an
editor checking a file with the schema and `spacetime solve` agree."""

import copy
import json
import pathlib
import textwrap
import tomllib

import numpy as np
import pytest

import spacetime as st
from spacetime.cli import main
from spacetime.problem_files.loader import load_problem

jsonschema = pytest.importorskip("jsonschema")  # the `test` extra of pyproject.toml

ROOT = pathlib.Path(__file__).resolve().parent.parent
SHIPPED = sorted((ROOT / "problems").glob("*.toml"))
URDF = ROOT / "models" / "compass_walker.urdf"
LIFTER = ROOT / "models" / "lifter.urdf"


@pytest.fixture(scope="module")
def validator(tmp_path_factory):
    """The schema as `spacetime schema -o FILE` writes it, checked as a draft 2020-12 schema."""
    path = tmp_path_factory.mktemp("schema") / "problem.schema.json"
    assert main(["schema", "-o", str(path)]) == 0
    schema = json.loads(path.read_text())
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_the_schema_on_stdout_is_the_one_written_to_a_file(tmp_path, capsys):
    assert main(["schema", "-o", str(tmp_path / "s.json")]) == 0
    assert main(["schema"]) == 0
    assert capsys.readouterr().out == (tmp_path / "s.json").read_text()


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_every_shipped_problem_file_passes_the_schema(validator, path):
    """problems/*.toml, the multiphase leg-length-discrepancy.toml among them."""
    errors = [f"{list(e.absolute_path)}: {e.message}" for e in validator.iter_errors(tomllib.loads(path.read_text()))]
    assert errors == []


def test_the_multiphase_files_of_the_tests_pass_the_schema(validator):
    from test_multiphase_file import BASE as STRIDE

    assert not list(validator.iter_errors(tomllib.loads(STRIDE)))


# Each change breaks the shipped downhill walk one way; the schema and the loader refuse it.
MALFORMED = [
    ("unknown section", lambda d: d.update(method="ipopt"), r"method: unknown key or section"),
    ("nodes below 4", lambda d: d["transcription"].update(nodes=3), r"transcription.nodes: must be an integer >= 4"),
    ("nodes a fraction", lambda d: d["transcription"].update(nodes=10.5), r"transcription.nodes: must be an integer"),
    ("multistart a string", lambda d: d["solver"].update(multistart="yes"), r"solver.multistart: must be true or false"),
    ("unknown module parameter", lambda d: d["constraints"][0].update(uper=1.0),
     r"module 'joint_range' has no parameter 'uper'"),
    ("an angle in two units", lambda d: d["constraints"][0].update(lower=-1.0), r"joint_range.lower is given twice"),
    ("unknown module", lambda d: d["constraints"][0].update(module="durration"), r"unknown module 'durration'"),
    ("an objective among constraints", lambda d: d["constraints"].append({"module": "torque_squared"}),
     r"'torque_squared' is an objective module, listed among constraints"),
    ("unknown transcription", lambda d: d["transcription"].update(name="collocation"),
     r"unknown transcription 'collocation'"),
    ("slope a string", lambda d: d["walker"].update(slope="steep"), r"walker.slope: must be a number"),
    ("boolean IPOPT option", lambda d: d["ipopt"].update(warm_start_init_point=True),
     r"ipopt.warm_start_init_point: must be a number or a string"),
    ("no objective", lambda d: d.update(objectives=[]), r"objectives: no objective"),
    ("unknown guess key", lambda d: d["guess"].update(steps=3), r"guess.steps: unknown key for the 'linear' guess"),
]


@pytest.mark.parametrize("change, message", [c[1:] for c in MALFORMED], ids=[c[0] for c in MALFORMED])
def test_malformed_files_are_refused_by_the_schema_and_by_the_loader(validator, tmp_path, change, message):
    from test_fuzz_problem_files import dumps

    data = tomllib.loads((ROOT / "problems" / "downhill-walk.toml").read_text())
    data["model"]["urdf"] = str(URDF)
    change(data)
    assert list(validator.iter_errors(data)), "the schema accepts it"
    path = tmp_path / "broken.toml"
    path.write_text(dumps(data))
    with pytest.raises(st.ProblemError, match=message) as caught:
        load_problem(path, nodes=None)
    assert str(caught.value).startswith(f"{path}: ") and "\n" not in str(caught.value)


def test_a_phase_with_an_unknown_key_is_refused_by_both(validator, tmp_path):
    from test_multiphase_file import BASE as STRIDE

    data = tomllib.loads(STRIDE)
    data["phases"][0]["speed"] = 1
    assert list(validator.iter_errors(data))
    path = tmp_path / "stride.toml"
    path.write_text(STRIDE.replace('name = "left"\n', 'name = "left"\nspeed = 1\n', 1))
    with pytest.raises(st.ProblemError, match=r"phases\[0\].speed: unknown key of a phase"):
        load_problem(path)


# --- one spelling for registry names, the other accepted -------------------------------------------------
ALIASES = [  # (written as files write it, the alias)
    ('name = "hermite_simpson"', 'name = "hermite-simpson"'),
    ('module = "joint_range"', 'module = "joint-range"'),
    ('module = "swing_foot_clearance"', 'module = "swing-foot-clearance"'),
    ('[[objectives]]\nmodule = "torque_squared"', '[[objectives]]\nmodule = "torque-squared"'),
]
WALK = textwrap.dedent(f"""
    [model]
    urdf = "{URDF}"
    root = "revolute_y"

    [walker]
    stance_foot = "stance_foot"
    swing_foot = "swing_foot"
    slope = 0.0525

    [transcription]
    name = "hermite_simpson"
    nodes = 8

    [guess]
    amplitude_deg = 30
    rate_deg_per_s = 90

    [[constraints]]
    module = "joint_range"
    joint = "hip_joint"
    lower_deg = -90

    [[constraints]]
    module = "swing_foot_clearance"

    [[objectives]]
    module = "torque_squared"

    [solver]
    name = "ipopt"
""")


def _nlp(path):
    problem, guess, _, metadata = load_problem(path)
    nlp, _ = problem.build(guess)
    return nlp, metadata


@pytest.mark.parametrize("chosen, alias", ALIASES, ids=[a for _, a in ALIASES])
def test_the_other_spelling_is_an_alias_for_the_schema_and_the_loader(validator, tmp_path, chosen, alias):
    """The same file in either spelling is the same NLP (same variables, bounds and blocks)."""
    assert chosen in WALK
    (tmp_path / "chosen.toml").write_text(WALK)
    (tmp_path / "alias.toml").write_text(WALK.replace(chosen, alias))
    assert not list(validator.iter_errors(tomllib.loads(WALK.replace(chosen, alias))))
    (first, meta_first), (second, meta_second) = _nlp(tmp_path / "chosen.toml"), _nlp(tmp_path / "alias.toml")
    assert [(b.module, b.rows, b.nodes) for b in first.blocks] == [(b.module, b.rows, b.nodes) for b in second.blocks]
    for key in ("x0", "lbx", "ubx", "lbg", "ubg"):
        np.testing.assert_array_equal(getattr(first, key), getattr(second, key))
    assert meta_first["transcription"] == meta_second["transcription"]


@pytest.mark.parametrize("text, alias", [('root = "revolute_y"', 'root = "revolute-y"'),
                                         ('name = "ipopt"', 'name = "witkin-kass"')])
def test_roots_and_solvers_take_either_spelling(validator, tmp_path, text, alias):
    path = tmp_path / "walk.toml"
    path.write_text(WALK.replace(text, alias))
    assert not list(validator.iter_errors(tomllib.loads(path.read_text())))
    _, _, _, metadata = load_problem(path, check=False)
    assert metadata["model"]["root"] == "revolute-y"  # the model's own name for it
    assert metadata["solver"]["name"] in ("ipopt", "witkin-kass")


def test_shipped_files_write_registry_names_in_snake_case():
    """Modules, transcriptions, guesses, solvers and roots; problem names are file names (kebab-case)."""
    for path in SHIPPED:
        data = tomllib.loads(path.read_text())
        sections = [data, *data.get("phases", [])]
        names = [section.get(key, {}).get("name") for section in sections for key in ("transcription", "guess", "solver")]
        names += [section.get("model", {}).get("root") for section in sections]
        names += [entry.get("module") for section in sections for key in ("constraints", "objectives")
                  for entry in section.get(key, [])]
        assert all("-" not in name for name in names if isinstance(name, str)), path.name


# --- lines -----------------------------------------------------------------------------------------
def test_an_error_names_the_line_of_the_key(tmp_path):
    """The third [[constraints]] table's bad key, counted in the text (tomllib gives no positions)."""
    text = WALK.replace('[[objectives]]', '[[constraints]]\nmodule = "duration"\nlower = "short"\n\n[[objectives]]')
    path = tmp_path / "walk.toml"
    path.write_text(text)
    line = text.splitlines().index('lower = "short"') + 1
    with pytest.raises(st.ProblemError, match=rf"walk.toml: line {line}: constraints\[2\].lower: must be "):
        load_problem(path)
    phase = text.replace("nodes = 8", "nodes = 8\norder = 3")
    path.write_text(phase)
    with pytest.raises(st.ProblemError, match=rf"line {phase.splitlines().index('order = 3') + 1}: transcription.order"):
        load_problem(path)


def test_an_override_has_no_line_but_says_it_is_one():
    with pytest.raises(st.ProblemError, match=r"downhill-walk.toml: transcription.nodes \(override\): must be"):
        load_problem("downhill-walk", nodes=2)


# --- a walker's defaults only with a [walker] ------------------------------------------------------
PLAIN = textwrap.dedent(f"""
    [model]
    urdf = "{LIFTER}"

    [transcription]
    name = "trapezoidal"
    nodes = 6

    [guess]
    name = "linear_configuration"
    initial_deg = [25, -110, 100, -40, -10]
    final_deg = [0, 0, 0, -30, -70]
    duration = 1.5

    [[objectives]]
    module = "torque_squared"
""")


def test_a_plain_model_gets_generic_defaults(tmp_path):
    """No [walker]: the root link is welded to the world (Model.from_urdf's default), not a
    walker's revolute stance foot, and the guess must be named."""
    path = tmp_path / "lift.toml"
    path.write_text(PLAIN)
    problem, _, _, metadata = load_problem(path)
    assert metadata["model"]["root"] == "fixed" and problem.walker is None
    assert problem.model.nq == st.Model.from_urdf(LIFTER).nq == 5
    path.write_text(PLAIN.replace('name = "linear_configuration"\n', ""))
    with pytest.raises(st.ProblemError, match=r"guess.name: missing: give the guess's name, one of linear, "):
        load_problem(path)


def test_a_walker_gets_the_walker_defaults(tmp_path):
    path = tmp_path / "walk.toml"
    path.write_text(WALK.replace('root = "revolute_y"\n', ""))
    problem, guess, _, metadata = load_problem(path)
    assert metadata["model"]["root"] == "revolute-y" and metadata["guess"]["name"] == "linear"
    assert problem.walker is not None
