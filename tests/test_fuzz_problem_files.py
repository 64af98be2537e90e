"""Fuzzing problem files: every mutant of a shipped problem file loads, or is refused in one line.

Hypothesis mutates the files of problems/*.toml (read as TOML, changed as data, written back; a
few mutants are damaged as text instead): keys and sections deleted, duplicated and renamed, values
of the wrong type (string, integer, float, boolean, array, table, date, deep nesting, NaN spelled as
a string), module names swapped (another module, one of the other kind, unknown, empty,
`package.module:Class` forms that import, that do not, that name no Module, relative), numbers out
of range (0, 1, negative, 10**9, 2**70, scaled by 1e6), an angle given twice (`lower` with
`lower_deg`), solver options (unknown, absurd, file-valued: IPOPT's output_file pointing at a
user's file or into the working folder), sections moved between single-phase and multiphase files.

Each mutant is loaded by `load_problem` (which builds the NLP once) in a worker process bounded in
memory and time (tests/fuzz_harness.py); one mutant in SOLVE_EVERY is also solved by `spacetime
solve` with two iterations, and so is passive-step.toml with each solver option of the lists below. Every case must end accepted or refused with one SpacetimeError line:
no traceback, no hang, no crash, and no file created, changed or deleted outside the asked results
folder (a sentinel folder of user files, the case's working folder, the shipped problems/ and
models/). The counts are printed at the end of pytest (tests/conftest.py); each failure class is
listed with its smallest mutant. Hypothesis is derandomized: the same cases every run.

SPACETIME_FUZZ_CASES=10 runs ten times as many cases (locally; CI keeps the default).
"""

from __future__ import annotations

import copy
import datetime
import json
import math
import pathlib
import re
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings, strategies as hs

import fuzz_harness as fh
from conftest import FUZZ_REPORTS

CASES = fh.scaled_count(1000)  # mutants per run (CI); SPACETIME_FUZZ_CASES scales it
SOLVE_EVERY = 100  # one mutant in SOLVE_EVERY is solved too (two iterations), the others only loaded
LOAD_SECONDS = 20.0  # time limit of one load (a normal one takes 0.02-1 s, 5 times that on a loaded machine)
SOLVE_SECONDS = 60.0  # time limit of one load + two-iteration solve + results folder
NOT_SOLVED = ("solo-squat",)  # its NLP takes 20 s to build for IPOPT: loaded, never solved here

PROBLEMS = fh.ROOT / "problems"
BASES = {path.stem: path.read_text(encoding="utf-8") for path in sorted(PROBLEMS.glob("*.toml"))}
DATA = {name: tomllib.loads(text) for name, text in BASES.items()}


# --- writing TOML (the standard library only reads it) ---------------------------------------------
_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def toml_key(key: str) -> str:
    return key if _BARE.match(key) else toml_string(key)


def toml_string(text: str) -> str:
    out = []
    for char in text:
        if char in '"\\':
            out.append("\\" + char)
        elif ord(char) < 0x20 or ord(char) == 0x7F:
            out.append(f"\\u{ord(char):04x}")
        else:
            out.append(char)
    return '"' + "".join(out) + '"'


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, (datetime.datetime, datetime.date, datetime.time)):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(type(value))


def dumps(data: dict) -> str:
    """A TOML document of `data`: every top-level key as `key = value`, an array of tables one table a line."""
    lines = []
    for key, value in data.items():
        if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            lines.append(f"{toml_key(key)} = [")
            lines.extend(f"  {toml_value(v)}," for v in value)
            lines.append("]")
        else:
            lines.append(f"{toml_key(key)} = {toml_value(value)}")
    return "\n".join(lines) + "\n"


# --- what mutations write -------------------------------------------------------------------------
def deep_list(depth: int):
    value = [1]
    for _ in range(depth):
        value = [value]
    return value


def deep_table(depth: int):
    value = {"x": 1}
    for _ in range(depth):
        value = {"x": value}
    return value


VALUES = [
    "", "abc", "nan", "NaN", "inf", "-inf", "1e3", "-1", "0", "true", " ", "x" * 5000, "é\u202e", "../../etc/passwd",
    "{sentinel}/precious.txt", "{sentinel}", "/dev/null", "/proc/self/status",
    0, 1, -1, 2, 3, 10**9, 2**63 - 1, -(2**63), 2**70, -(2**70),
    0.0, -0.0, 0.5, -1.5, 1e-300, 5e-324, 1e308, -1e308, math.inf, -math.inf, math.nan,
    True, False,
    [], [1], [0, 0], [1.0, 2.0, 3.0], ["a"], [[1, 2], [3, 4]], [math.nan, 1.0], [True], [{"a": 1}], [1, "a"],
    {}, {"a": 1}, {"module": "duration"}, {"name": "linear"},
    datetime.datetime(1979, 5, 27, 7, 32, tzinfo=datetime.timezone.utc), datetime.date(2020, 1, 1), datetime.time(7, 32),
    deep_list(60), deep_table(60), deep_list(400),
]
NUMBERS = [0, 1, -1, 2, 3, 10**9, 2**70, -(2**70), 0.0, -0.0, 1e-300, 1e308, -1e308, math.inf, -math.inf, math.nan]
SCALES = [-1.0, 1e-9, 1e6, 1e12, 0.0]
MODULE_NAMES = [
    "joint_range", "duration", "periodicity", "heel_strike", "swing_foot_clearance", "torque_range", "rest",
    "frame_position", "fixed_state", "mirror_symmetric", "segment_angle_range", "center_of_mass_position",
    "urdf_joint_limits", "frame_orientation", "frame_above_ground", "lengthening_velocity_limit",
    "joint_velocity_range", "segment_angular_velocity_range",
    "torque_squared", "mechanical_work", "torque_rate", "minimum_time", "center_of_mass", "tracking", "frame_tracking",
    "no_such_module", "", " ", "Duration", "joint_range ", "joint-range",
    "spacetime.problem.objectives:TorqueSquared", "spacetime.problem.constraints:Duration", "spacetime.problem.modules:Module",
    "spacetime.problem.problem:Problem", "spacetime.problem.modules:REGISTRY", "spacetime.problem.modules:", ":Duration", "spacetime:",
    "json:loads", "os.path:join", "no_such_package.module:Class", ".constraints:Duration", "..x:Y", "spacetime..x:Y",
    "spacetime.problem.constraints:Duration:extra", "spacetime/constraints:Duration", "a" * 300 + ":B",
]
KEY_RENAMES = ["x", "", " ", "Name", "module", "lower_deg", "upper_deg", "lower", "upper", "nodes", "name", "a.b",
               "joint", "value_deg", "_deg", "slope_deg_per_s", "urdf", "robot", "ümlaut", "k" * 300]
IPOPT_OPTIONS = [
    ("no_such_option", 1), ("max_iter", -1), ("max_iter", 2**70), ("max_iter", 0), ("max_iter", 1.5),
    ("max_iter", "many"), ("tol", math.nan), ("tol", -1.0), ("tol", 0.0), ("print_level", 12), ("print_level", -3),
    ("linear_solver", "ma57"), ("linear_solver", "ma97"), ("linear_solver", "ma77"), ("linear_solver", "spral"),
    ("linear_solver", "wsmp"), ("linear_solver", "pardiso"), ("linear_solver", "no-such-solver"),
    ("hessian_approximation", "bogus"), ("mu_strategy", ""), ("output_file", "{sentinel}/precious.txt"),
    ("output_file", "ipopt.out"), ("output_file", "{sentinel}/new.out"), ("option_file_name", "{sentinel}/precious.txt"),
    ("file_print_level", 12), ("print_user_options", "yes"), ("max_cpu_time", -1.0), ("max_wall_time", 0.0),
    ("acceptable_iter", 10**9), ("nlp_scaling_method", "gradient-based"), ("bound_push", math.inf),
]
SOLVER_TABLES = [
    {"name": "witkin-kass"}, {"name": "sqpmethod"}, {"name": "no-such"}, {"name": ""}, {"multistart": "yes"},
    {"multistart": True, "durations": []}, {"multistart": True, "durations": [0.0]}, {"multistart": True,
    "durations": [math.nan]}, {"multistart": True, "durations": [1e308]}, {"durations": [0.5]},
    {"options": {"max_iter": 2**70}}, {"options": {"output_file": "{sentinel}/precious.txt"}},
    {"name": "witkin-kass", "options": {"max_iter": -1}}, {"name": "witkin-kass", "options": {"no_such": 1}},
    {"name": "sqpmethod", "options": {"qpsol": "no-such"}}, {"options": {"linear_solver": "ma27"}},
    {"name": "witkin-kass", "options": {"hessian": "bogus"}}, {"options": 3},
]
SECTION_INSERTS = [
    ("phases", [{"name": "a"}]), ("phases", [{"name": "a"}, {"name": "a"}]), ("phases", []), ("periodic", True),
    ("periodic", "yes"), ("walker", {"stance_foot": "stance_foot", "swing_foot": "swing_foot", "slope": 0.05}),
    ("walker", {"stance_foot": "nope", "swing_foot": "nope", "slope_deg": 89.9999}),
    ("contacts", [{"frame": "stance_foot"}]), ("contacts", [{"frame": "no_such_frame", "mu": -1}]),
    ("contacts", [{"frame": "stance_foot", "friction": "ice", "point": [1, 2]}]),
    ("guess", {"name": "results", "path": "{sentinel}"}), ("guess", {"name": "results", "path": "{sentinel}/old-results"}),
    ("guess", {"name": "simulation", "steps": 2**70}), ("guess", {"name": "simulation", "steps": 0}),
    ("guess", {"name": "simulation", "q": [0.0, 0.0], "v": [0.0, 0.0]}),
    ("guess", {"name": "simulation", "q_deg": [90.0, -180.0], "v_deg_per_s": [1e6, -1e6]}),
    ("guess", {"name": "solution", "problem": "{self}"}), ("guess", {"name": "solution", "problem": "leg-length-discrepancy"}),
    ("guess", {"name": "solution", "problem": "/dev/null"}), ("guess", {"name": "linear", "amplitude_deg": 1e308}),
    ("guess", {"name": "linear-configuration", "initial": [0, 0], "final": [0, 0], "duration": 1e-300}),
    ("model", {"robot": "solo12"}), ("model", {"robot": "no-such-robot"}), ("model", {"urdf": "/dev/null"}),
    ("model", {"urdf": "{sentinel}/precious.txt"}), ("model", {"urdf": "/proc/self/status"}), ("model", {"urdf": ""}),
    ("model", {"urdf": "models/compass_walker.urdf", "root": "free-flyer"}),
    ("model", {"urdf": "models/compass_walker.urdf", "root": "no-such-root"}),
    ("transcription", {"name": "multiple-shooting", "nodes": 5, "substeps": 2**70}),
    ("transcription", {"name": "multiple-shooting", "nodes": 5, "substeps": 0}),
    ("transcription", {"name": "trapezoidal", "nodes": 5, "mesh": [0.0, 0.5, 0.25, 1.0, 1.0]}),
    ("transcription", {"name": "hermite-simpson", "nodes": 4, "mesh": [0.0, math.nan, 0.5, 1.0]}),
    ("transcription", {"name": "finite-differences", "nodes": 10**9}),
    ("objectives", [{"module": "tracking", "joints": ["hip_joint"], "file": "{sentinel}/precious.txt"}]),
    ("objectives", [{"module": "tracking", "joints": ["hip_joint"], "file": "/dev/null"}]),
    ("objectives", [{"module": "tracking", "joints": ["hip_joint"], "times": [0, 1], "values_deg": [[0], [1e308]]}]),
    ("objectives", [{"module": "frame_tracking", "frame": "swing_foot", "axes": "xx"}]),
    ("objectives", [{"module": "minimum_time"}, {"module": "minimum_time"}]), ("objectives", []),
    ("constraints", [{"module": "mirror_symmetric"}]), ("constraints", [{"module": "frame_above_ground", "frame": "hip"}]),
]
TEXT_DAMAGE = ["truncate", "insert byte", "duplicate line", "invalid utf-8", "nul byte", "bom", "crlf"]
MUTATIONS = ["delete", "duplicate entry", "duplicate key", "rename key", "change type", "module", "number",
             "unit twin", "solver option", "solver table", "insert section", "delete phase key", "swap values"]


def pick(draw, choices):
    """One of `choices` (a sequence), drawn by index: cheaper than building a sampled_from strategy each time."""
    choices = choices if isinstance(choices, (list, tuple)) else list(choices)
    return choices[draw(hs.integers(0, len(choices) - 1))]


def leaves(value, path=()):
    """Every (path, value) inside a parsed file, tables and arrays included (not the root)."""
    found = []
    if isinstance(value, dict):
        for key, item in value.items():
            found.append((path + (key,), item))
            found.extend(leaves(item, path + (key,)))
    elif isinstance(value, list) and len(value) < 50:
        for index, item in enumerate(value):
            found.append((path + (index,), item))
            found.extend(leaves(item, path + (index,)))
    return found


def parent_of(data, path):
    node = data
    for step in path[:-1]:
        node = node[step]
    return node


def label(path) -> str:
    return "".join(f"[{p}]" if isinstance(p, int) else (f".{p}" if i else str(p)) for i, p in enumerate(path))


def short(value) -> str:
    text = toml_value(value)
    return text if len(text) <= 120 else text[:100] + f"...({len(text)} characters)"


def mutate(data: dict, draw) -> list[str]:
    """Apply one mutation to `data` in place; what was done, in words."""
    kind = pick(draw, MUTATIONS)
    everything = leaves(data)
    if kind == "delete" and everything:
        path, _ = pick(draw, everything)
        parent = parent_of(data, path)
        del parent[path[-1]]
        return [f"delete {label(path)}"]
    if kind == "duplicate entry":
        arrays = [(p, v) for p, v in everything if isinstance(v, list) and v]
        if arrays:
            path, array = pick(draw, arrays)
            index = draw(hs.integers(0, len(array) - 1))
            array.append(copy.deepcopy(array[index]))
            return [f"duplicate {label(path)}[{index}]"]
    if kind in ("duplicate key", "rename key", "unit twin"):
        keyed = [(p, v) for p, v in everything if isinstance(p[-1], str)]
        if keyed:
            path, value = pick(draw, keyed)
            parent, key = parent_of(data, path), path[-1]
            if kind == "unit twin":
                twin = key[:-4] if key.endswith("_deg") else key + "_deg"
                parent[twin] = copy.deepcopy(value) if draw(hs.booleans()) else pick(draw, NUMBERS)
                return [f"{label(path)} given twice: also {twin} = {short(parent[twin])}"]
            new = pick(draw, KEY_RENAMES + [key + "x", key.upper(), key + "_deg", key + "_deg_per_s"])
            if kind == "rename key":
                del parent[key]
            parent[new] = copy.deepcopy(value)
            return [f"{kind} {label(path)} as {new!r}"]
    if kind == "change type" and everything:
        path, _ = pick(draw, everything)
        value = pick(draw, VALUES)
        parent_of(data, path)[path[-1]] = copy.deepcopy(value)
        return [f"{label(path)} = {short(value)}"]
    if kind == "module":
        entries = [(p, v) for p, v in everything if p[-1] == "module"]
        if entries:
            path, _ = pick(draw, entries)
            name = pick(draw, MODULE_NAMES)
            parent_of(data, path)["module"] = name
            return [f"{label(path)} = {name!r}"]
    if kind == "number":
        numbers = [(p, v) for p, v in everything if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if numbers:
            path, value = pick(draw, numbers)
            if draw(hs.booleans()):
                new = pick(draw, NUMBERS)
            else:
                new = value * pick(draw, SCALES)
                new = int(new) if isinstance(value, int) and math.isfinite(new) else new
            parent_of(data, path)[path[-1]] = new
            return [f"{label(path)} = {short(new)} (was {short(value)})"]
    if kind == "solver option":
        key, value = pick(draw, IPOPT_OPTIONS)
        section = pick(draw, ["ipopt", "solver.options"])
        if section == "ipopt":
            table = data.setdefault("ipopt", {})
        else:
            solver = data.setdefault("solver", {})
            table = solver.setdefault("options", {}) if isinstance(solver, dict) else {}
        if isinstance(table, dict):
            table[key] = value
            return [f"{section}.{key} = {short(value)}"]
    if kind == "solver table":
        table = copy.deepcopy(pick(draw, SOLVER_TABLES))
        data["solver"] = table
        return [f"solver = {short(table)}"]
    if kind == "insert section":
        key, value = pick(draw, SECTION_INSERTS)
        data[key] = copy.deepcopy(value)
        return [f"{key} = {short(value)}"]
    if kind == "delete phase key" and isinstance(data.get("phases"), list) and data["phases"]:
        phase = draw(hs.integers(0, len(data["phases"]) - 1))
        table = data["phases"][phase]
        if isinstance(table, dict) and table:
            key = pick(draw, sorted(table))
            del table[key]
            return [f"delete phases[{phase}].{key}"]
    if kind == "swap values":
        scalars = [(p, v) for p, v in everything if isinstance(v, (str, int, float))]
        if len(scalars) >= 2:
            (first, a), (second, b) = pick(draw, scalars), pick(draw, scalars)
            parent_of(data, first)[first[-1]], parent_of(data, second)[second[-1]] = b, a
            return [f"swap {label(first)} and {label(second)}"]
    return []


def damage(text: str, draw) -> tuple[bytes, str]:
    """The file's text damaged as bytes: cut short, a stray byte, a repeated line, bad encodings."""
    kind = pick(draw, TEXT_DAMAGE)
    data = text.encode()
    where = draw(hs.integers(0, max(0, len(data) - 1)))
    if kind == "truncate":
        return data[:where], f"cut after byte {where}"
    if kind == "insert byte":
        byte = pick(draw, [b"[", b"]", b"=", b'"', b"\\", b"\n", b"{", b",", b"'''", b"#"])
        return data[:where] + byte + data[where:], f"insert {byte!r} at byte {where}"
    if kind == "duplicate line":
        lines = text.splitlines(keepends=True)
        index = draw(hs.integers(0, len(lines) - 1))
        return "".join(lines[:index + 1] + lines[index:]).encode(), f"line {index + 1} repeated: {lines[index].strip()[:60]!r}"
    if kind == "invalid utf-8":
        return data[:where] + b"\xff\xfe" + data[where:], f"invalid UTF-8 at byte {where}"
    if kind == "nul byte":
        return data[:where] + b"\x00" + data[where:], f"NUL at byte {where}"
    if kind == "bom":
        return b"\xef\xbb\xbf" + data, "UTF-8 byte-order mark"
    return data.replace(b"\n", b"\r\n"), "CRLF line ends"


def generate_mutants() -> list[tuple[str, list[str], bytes, bool]]:
    """The run's mutants: (base name, mutations in words, the file's bytes, whether to solve)."""
    generated = []

    @settings(max_examples=CASES + CASES // 2, derandomize=True, database=None, deadline=None,
              suppress_health_check=list(HealthCheck))
    @given(data=hs.data())
    def generate(data):
        base = data.draw(hs.sampled_from(sorted(BASES)), label="base")
        if data.draw(hs.integers(0, 9), label="damage as text") == 0:
            content, what = damage(BASES[base], data.draw)
            generated.append((base, [f"text: {what}"], content))
            return
        tree = copy.deepcopy(DATA[base])
        done = []
        for _ in range(data.draw(hs.integers(1, 3), label="mutations")):
            done += mutate(tree, data.draw)
        generated.append((base, done, dumps(tree).encode()))

    generate()
    seen, unique = set(), []
    for base, done, content in generated:  # hypothesis may draw one mutant twice
        if content not in seen:
            seen.add(content)
            unique.append((base, done, content))
    return [(base, done, content, index % SOLVE_EVERY == 0 and base not in NOT_SOLVED)
            for index, (base, done, content) in enumerate(unique[:CASES])] + solver_option_mutants()


def solver_option_mutants() -> list[tuple[str, list[str], bytes, bool | str]]:
    """Every solver option and [solver] table of the lists above, each in passive-step.toml without
    its multistart (one solve, about a second), each solved: a solver option does its harm only when
    the solver runs (a linear solver the wheel lacks, an output_file over a user's file). The file
    itself bounds the iterations (max_iter = 2, unless that is the option tried), so these are
    solved "bounded": without the command line's --solver-option max_iter=2 over them."""
    base = {key: value for key, value in DATA["passive-step"].items() if key != "solver"}
    base["ipopt"] = {"max_iter": 2}
    found = []
    for key, value in IPOPT_OPTIONS:
        # [solver.options] reaches IPOPT by its own path: the options that name files or libraries there too
        for section in ("ipopt", "solver.options") if key in ("output_file", "option_file_name", "linear_solver") \
                else ("ipopt",):
            tree = copy.deepcopy(base)
            table = tree["ipopt"] if section == "ipopt" else tree.setdefault("solver", {}).setdefault("options", {})
            table[key] = value
            found.append(("passive-step", ["delete solver", "ipopt.max_iter = 2", f"{section}.{key} = {short(value)}"],
                          dumps(tree).encode(), "bounded"))
    for table in SOLVER_TABLES:
        table = copy.deepcopy(table)
        if isinstance(table.get("options", {}), dict):
            table["options"] = {"max_iter": 2, **table.get("options", {})}  # witkin-kass, sqpmethod: theirs
        tree = {**copy.deepcopy(base), "solver": table}
        found.append(("passive-step", ["ipopt.max_iter = 2", f"solver = {short(table)}"], dumps(tree).encode(), "bounded"))
    return found


@pytest.fixture(scope="module")
def mutants():
    return generate_mutants()


def prepare(case, work: pathlib.Path, places: dict):
    base, _, content, solve = case
    path = work / f"{base}.toml"  # the shipped name, so that default names and messages read as usual
    content = (content.replace(b"{sentinel}", str(places["sentinel"]).encode())
               .replace(b"{self}", str(path).encode()))
    path.write_bytes(content)
    if not solve:
        return {"kind": "load", "path": str(path), "seconds": LOAD_SECONDS}, []
    out = work / "out"
    bound = [] if solve == "bounded" else ["--solver-option", "max_iter=2"]
    argv = ["solve", str(path), "--out", str(out), *bound, "--no-report", "--quiet"]
    return ({"kind": "cli", "argv": argv, "seconds": SOLVE_SECONDS, "fresh": True},  # a forked child: its exit too
            [out, out.with_name("out.checkpoint.npz")])


def describe(case) -> str:
    base, done, content, solve = case
    how = {False: "loaded", True: "loaded and solved (`spacetime solve FILE --solver-option max_iter=2 --no-report`)",
           "bounded": "loaded and solved (`spacetime solve FILE --no-report`)"}[solve]
    lines = [f"  problems/{base}.toml, {how}; mutations: {'; '.join(done) or 'none'}"]
    try:
        text = content.decode("utf-8")
    except UnicodeDecodeError:
        return lines[0] + "\n    (not UTF-8)"
    shipped = BASES[base] if done and done[0].startswith("text: ") else dumps(DATA[base])
    return lines[0] + "\n" + fh.text_diff(shipped, text)


def size(case) -> tuple:
    return (bool(case[3]), len(case[1]), len(case[2]))


@pytest.mark.slow
def test_mutated_problem_files_are_loaded_or_refused_in_one_line(mutants, tmp_path_factory):
    pool = fh.Pool(tmp_path_factory.mktemp("fuzz-problems"), warm=("leg-length-discrepancy",))
    outcomes = pool.run(mutants, prepare)
    counts = fh.tally(outcomes)
    counts["solved"] = sum(1 for o in outcomes if o.case[3])  # the others only loaded
    counts["worker seconds"] = round(sum(o.seconds for o in outcomes))
    counts["data folder changed"] = len(pool.data_changes())
    failures = fh.distinct_failures(outcomes, describe, size)
    FUZZ_REPORTS["problem files"] = {**counts, "failure classes": len(failures)}
    report = "\n".join(failures)
    if failures:
        print(f"\nProblem-file fuzz: {len(failures)} failure classes\n{report}")
    assert counts["tried"] == CASES + len(solver_option_mutants()), counts
    assert counts["accepted"] > 0.05 * counts["tried"] and counts["refused"] > 0.3 * counts["tried"], counts
    assert not pool.data_changes(), pool.data_changes()
    assert not failures, f"{len(failures)} failure classes ({json.dumps(counts)}):\n{report}"
