"""Problem files: a motion problem declared in TOML, checked completely before anything is solved.

A problem file names a model, a transcription, an initial guess, constraint and objective modules
and solver options. Every key is checked: an unknown section or key, a value of the wrong type, an
unknown module, transcription or guess, or a missing URDF file ends in one `ProblemError` line
naming the file, the key and what would be accepted. Reading a file never runs code from it:
modules come from the registry or from installed packages' `spacetime.problem.modules` entry points; a
module named "package.module:Class" is imported only when its module is allowed explicitly
(`load_problem(..., allow_modules=["package.module"])`, `spacetime solve FILE --allow-module
package.module`). Module, transcription and contact parameters are checked against their declared
types (`spacetime.problem.modules.check_value`); TOML integers are 64-bit, and tables and arrays nest at
most MAX_DEPTH levels.

    name = "downhill-walk"                    # optional; default: the file's stem
    description = "..."                       # optional

    [model]
    urdf = "models/compass_walker.urdf"       # relative: beside this file, else in the data folder
    # robot = "solo12"                        # instead of urdf: a robot of example-robot-data
    root = "revolute-y"                       # optional (default revolute-y; a walker needs it)
    actuated = ["root_joint", "hip_joint"]    # optional; default: every one-DoF joint

    [walker]                                  # optional: a biped on a slope (spacetime.walking.Walker)
    stance_foot = "stance_foot"
    swing_foot = "swing_foot"
    slope = 0.0525                            # rad, or slope_deg; > 0 is downhill; |slope| < 90 deg
    relabel = [[0, 0, 1, 1], [0, 0, 0, -1]]   # optional for two-angle walkers: the legs swap

    [transcription]
    name = "finite-differences"               # a key of spacetime.transcriptions.registry.TRANSCRIPTIONS:
                                              # finite-differences, trapezoidal, hermite-simpson,
                                              # multiple-shooting
    nodes = 100                               # the other keys are the transcription's parameters
    # mesh = [0, 0.1, ..., 1]                 # optional (not finite-differences): node instants
                                              # as fractions of the duration, one per node
    # substeps = 2                            # multiple-shooting: RK4 steps per interval

    [guess]
    name = "linear"                           # spacetime.problem.problem.linear_walker_guess
    amplitude_deg = 30                        # or amplitude (rad)
    rate_deg_per_s = 90                       # or rate (rad/s)
    # name = "simulation"                     # a passive forward simulation's last step
    # q_deg = [-15, 30]                       #   (spacetime.walking.simulate.simulate) from this state
    # v_deg_per_s = [60, -60]                 #   (or q, v in rad, rad/s; default the seed's
    # steps = 1                               #   state), after `steps` steps (default 1)
    # name = "results"                        # the trajectory of a results folder
    # path = "results/walk"                   #   (relative: beside this file, else the current folder)
    # name = "solution"                       # the solution of another (single-phase) problem file,
    # problem = "passive-step"                #   a name or a path (beside this file first), solved
                                              #   as its [solver] says when this file is read

    [[constraints]]                           # one table per module, as spacetime.problem.modules.create
    module = "joint_range"                    # takes them; _deg and _deg_per_s suffixes convert
    joint = "hip_joint"
    lower_deg = -90
    upper_deg = 90

    [[objectives]]
    module = "torque_squared"

    [[contacts]]                              # optional: frames held on the ground (spacetime.Contact)
    frame = "FL_FOOT"
    mu = 0.8                                  # optional: friction coefficient (default 0.7)
    friction = "pyramid"                      # optional: "pyramid" (linearised) or "cone" (exact)
    # point = [0.2, 0.1, 0.0]                 # optional: where (m); default its first-node position

    [solver]                                  # optional
    name = "ipopt"                            # or "witkin-kass", "sqpmethod" (spacetime.solvers.dispatch.SOLVERS)
    multistart = true                         # spacetime.solvers.solve_multistart; default false
    durations = [0.4, 0.6, 0.8]               # optional: its start durations (s)

    [solver.options]                          # optional: the chosen solver's options (for IPOPT,
    max_iter = 300                            # laid over [ipopt])

    [ipopt]                                   # options over spacetime.solvers.ipopt.DEFAULT_IPOPT, those of
                                              # spacetime.solvers.options.PROBLEM_FILE_IPOPT
    max_iter = 1000

Parameters. `problem_parameters(file)` lists the values of a file that `load_problem(file,
parameters={...})` (and `spacetime sweep --param NAME=...`) may replace, by dotted name, in SI units:
`walker.slope` (alias `slope`), `transcription.nodes` (alias `nodes`), the guess's numbers
(`guess.amplitude`, ...), any numeric parameter of a module, named `module.key` when the module
appears once in the file, `module[joint].key` when its entries differ by joint, else
`module[i].key` (i counting that module's entries from 0), and `ipopt.OPTION`. A name ending in
`_deg` (or `_deg_per_s`) takes degrees for the angle of the same name without the suffix.

A file with `[[phases]]` tables is a multiphase motion: see `spacetime.io.multiphase_file`.

The data folder holds `problems/` and `models/`: the project folder in a source checkout, the
installed package after `pip install` (the same files, copied into the wheel).
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import math
import pathlib
import tomllib
from collections.abc import Collection, Mapping
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from spacetime.problem import modules
from spacetime.errors import ProblemError, SpacetimeError
from spacetime.limits import HOW_TO_LIFT, MAX_DURATION, lifted as limits_lifted
from spacetime.model import robots
from spacetime.problem.contacts import Contact
from spacetime.model.model import Model
from spacetime.problem.guesses import guess_from_results, guess_from_simulation
from spacetime.problem.problem import Problem, linear_configuration_guess, linear_walker_guess
from spacetime.solvers.options import check_problem_file
from spacetime._paths import PACKAGE_FOLDER  # shipped problems and models are found from it
from spacetime.transcriptions.registry import TRANSCRIPTIONS
from spacetime.transcriptions.transcription import Guess
from spacetime.walking.walker import LEGS_SWAP, Walker

if TYPE_CHECKING:
    from spacetime.io.multiphase_file import LoadedMultiphase

DEGREE = math.pi / 180

SECTIONS = {
    "name": "a string",
    "description": "a string",
    "model": "a table ([model])",
    "walker": "a table ([walker])",
    "transcription": "a table ([transcription])",
    "guess": "a table ([guess])",
    "constraints": "an array of tables ([[constraints]])",
    "objectives": "an array of tables ([[objectives]])",
    "solver": "a table ([solver])",
    "ipopt": "a table ([ipopt])",
    "contacts": "an array of tables ([[contacts]])",
}
REQUIRED_SECTIONS = ("model", "transcription", "guess", "objectives")
MODEL_KEYS = ("urdf", "robot", "root", "actuated")
CONTACT_KEYS = ("frame", "mu", "friction", "point")
WALKER_KEYS = ("stance_foot", "swing_foot", "slope", "slope_deg", "relabel")
SOLVER_KEYS = ("name", "multistart", "durations", "options")
GUESSES = {"linear": ("amplitude", "amplitude_deg", "rate", "rate_deg_per_s"),
           "simulation": ("q", "q_deg", "v", "v_deg_per_s", "steps"),
           "results": ("path",),
           "linear-configuration": ("initial", "initial_deg", "final", "final_deg", "duration"),
           "solution": ("problem",)}


class LoadedProblem(NamedTuple):
    """What a problem file gives: unpack as `problem, guess, ipopt, metadata = load_problem(...)`."""

    problem: Problem
    guess: Guess
    ipopt: dict[str, int | float | str]  # the file's options with the overrides (DEFAULT_IPOPT not merged)
    metadata: dict[str, Any]  # JSON-ready: the file (path, sha256, text), overrides, settings in SI

    def solve(self, progress: bool = True, compiled: bool | None = None, checkpoint: str | pathlib.Path | None = None,
              resume_from: str | pathlib.Path | None = None, workers: int = 1, certify: bool = True):
        """Solve as the file's [solver] section says (one solve, or the multistart);
        `compiled`, `checkpoint` and `resume_from` as in `spacetime.solvers.solve`, `workers` (the
        multistart's worker processes) and `certify` (stop at a certified global optimum) as in
        `spacetime.solvers.solve_multistart`."""
        from spacetime.solvers.multistart import solve_multistart
        from spacetime.solvers.single_phase import solve

        settings = self.metadata["solver"]
        chosen = {"solver": settings["name"], "options": settings["options"], "checkpoint": checkpoint,
                  "resume_from": resume_from}
        if settings["multistart"]:
            return solve_multistart(self.problem, self.guess, settings["durations"], self.ipopt, progress,
                                    compiled=compiled, workers=workers, certify=certify,
                                    **chosen)
        return solve(self.problem, self.guess, self.ipopt, progress, compiled=compiled, **chosen)


def data_folder() -> pathlib.Path:
    """The folder holding problems/ and models/: the installed package, or a checkout's project folder."""
    for folder in (PACKAGE_FOLDER, PACKAGE_FOLDER.parent):
        if (folder / "problems").is_dir():
            return folder
    return PACKAGE_FOLDER


def problems_folder() -> pathlib.Path:
    return data_folder() / "problems"


def available_problems() -> list[str]:
    """Names of the problem files that ship with spacetime (usable as `spacetime solve NAME`)."""
    return sorted(path.stem for path in problems_folder().glob("*.toml"))


def _is_file(path: pathlib.Path) -> bool:
    """Whether path is a file; a path the system cannot look up (too long, a NUL byte) is refused
    here in one line rather than raised as OSError or ValueError."""
    try:
        return path.is_file()
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ProblemError(f"{str(path)[:200]}{'...' if len(str(path)) > 200 else ''}: cannot be a problem "
                           f"file ({reason})") from None


def find_problem(path_or_name: str | pathlib.Path) -> pathlib.Path:
    """The file of a problem given by name (one of `available_problems()`) or by path."""
    text = str(path_or_name)
    if isinstance(path_or_name, pathlib.Path) or text.endswith(".toml") or "/" in text or "\\" in text:
        path = pathlib.Path(path_or_name)
        if not _is_file(path):
            raise ProblemError(f"{path}: no such problem file")
        return path
    path = problems_folder() / f"{text}.toml"
    if _is_file(path):
        return path
    names = available_problems()
    raise ProblemError(f"unknown problem '{text}'; available: {', '.join(names) or 'none'} "
                       f"(in {problems_folder()}), or give the path of a .toml file")


def load_problem(path_or_name: str | pathlib.Path, *, slope: float | None = None, nodes: int | None = None,
                 guess_amplitude: float | None = None, guess_rate: float | None = None,
                 ipopt: dict[str, int | float | str] | None = None, transcription: str | None = None,
                 solver: str | None = None, solver_options: dict[str, int | float | str] | None = None,
                 parameters: Mapping[str, Any] | None = None, check: bool = True,
                 allow_modules: Collection[str] = ()) -> LoadedProblem | LoadedMultiphase:
    """Read and check a problem file; overrides (SI units: rad, rad/s) replace the file's values.

    `slope` replaces walker.slope, `nodes` transcription.nodes, `transcription` transcription.name,
    `guess_amplitude` and `guess_rate` the guess's, and `ipopt` entries are laid over the file's
    [ipopt] table; `solver` replaces solver.name and `solver_options` go to the chosen solver
    (over [ipopt] for IPOPT, over [solver.options] for the others). `parameters` maps any of
    `problem_parameters(path_or_name)` (or their aliases and _deg forms; see the module docstring)
    to a value, and wins over the keyword overrides (single-phase files only). A file with
    [[phases]] gives a `LoadedMultiphase` (`spacetime.io.multiphase_file`). With `check`, the NLP
    is built once, so that an error only the model can detect (an unknown joint or frame in a
    module) is reported here, with the file's name, rather than when solving. `allow_modules`:
    the module paths (a package allows its submodules) that "package.module:Class" module names
    may import (`spacetime.problem.modules`); nothing else is imported while the file is read.
    """
    path = find_problem(path_or_name)
    text = _read_text(path)
    data = _parse(path, text)
    overrides = {key: value for key, value in (("walker.slope", slope), ("transcription.name", transcription),
                                               ("transcription.nodes", nodes),
                                               ("guess.amplitude", guess_amplitude),
                                               ("guess.rate", guess_rate)) if value is not None}
    if ipopt:
        overrides.update({f"ipopt.{key}": value for key, value in ipopt.items()})
    if solver is not None:
        overrides["solver.name"] = solver
    if solver_options:
        chosen = solver or (data.get("solver") or {}).get("name", "ipopt")
        overrides.update({(f"ipopt.{key}" if chosen == "ipopt" else f"solver.options.{key}"): value
                          for key, value in solver_options.items()})
    if parameters is not None and "phases" in data:  # sweeps and searches always pass them
        raise ProblemError(f"{path}: parameters (sweep, search) are for single-phase problems; this file has "
                           "[[phases]] (the keyword overrides apply to every phase)")
    if parameters:
        overrides.update(_resolve_parameters(path, data, parameters, allow_modules))
    outermost = _GUESS_SOLUTIONS.depth == 0
    _GUESS_SOLUTIONS.depth += 1
    try:
        if "phases" in data:
            from spacetime.io.multiphase_file import load_multiphase

            return load_multiphase(path, text, data, overrides, check, allow_modules=allow_modules)
        return _Reader(path, text, data, overrides, allow_modules=allow_modules).load(check)
    finally:
        _GUESS_SOLUTIONS.depth -= 1
        if outermost:
            _GUESS_SOLUTIONS.solved.clear()


def problem_parameters(path_or_name: str | pathlib.Path, allow_modules: Collection[str] = ()) -> dict[str, Any]:
    """The values of a problem file that `load_problem(..., parameters=)` may replace, by name (SI).

    A module parameter the file leaves at its default is listed with that default. IPOPT options
    (`ipopt.OPTION`) are accepted too but not listed, since IPOPT has hundreds.
    """
    path = find_problem(path_or_name)
    data = _parse(path, _read_text(path))
    if "phases" in data:
        raise ProblemError(f"{path}: parameters (sweep, search) are for single-phase problems; this file has [[phases]]")
    return {name: value for name, (_, value) in _parameter_table(path, data, allow_modules).items()}


MAX_DEPTH = 16  # tables and arrays inside each other; a tracking reference in a phase needs 7
INT64 = (-2**63, 2**63 - 1)  # TOML's integers


def _parse(path: pathlib.Path, text: str) -> dict:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProblemError(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ProblemError(f"{path}: not valid for spacetime: arrays or tables nested too deeply to read "
                           f"(a problem file nests at most {MAX_DEPTH} levels)") from None
    _check_values(path, data)
    return data


def _check_values(path: pathlib.Path, data: dict) -> None:
    """Refuse values no part of spacetime can take, before anything reads them: tables and arrays
    nested more than MAX_DEPTH deep, integers beyond 64 bits (TOML's own limit). Iterative, so that
    no depth of nesting can exhaust the stack."""
    pending: list[tuple[str, Any, int]] = [("", data, 0)]
    while pending:
        key, value, depth = pending.pop()
        if isinstance(value, (dict, list)):
            if depth >= MAX_DEPTH:
                raise ProblemError(f"{path}: {key}: tables and arrays nested more than {MAX_DEPTH} deep; "
                                   f"a problem file nests at most {MAX_DEPTH} levels")
            items = value.items() if isinstance(value, dict) else enumerate(value)
            for entry, inner in items:
                name = (f"{key}.{entry}" if key else str(entry)) if isinstance(value, dict) else f"{key}[{entry}]"
                pending.append((name, inner, depth + 1))
        elif isinstance(value, int) and not isinstance(value, bool) and not INT64[0] <= value <= INT64[1]:
            raise ProblemError(f"{path}: {key}: an integer of {len(str(abs(value)))} digits is beyond TOML's "
                               f"64-bit integers ({INT64[0]} to {INT64[1]}); write a float (1e30) for a large number")


ALIASES = {"slope": "walker.slope", "nodes": "transcription.nodes"}
_ANGLE_SUFFIXES = (("_deg_per_s", DEGREE), ("_deg", DEGREE))


def _numeric(value: Any) -> bool:
    return _is_number(value) or (isinstance(value, list) and bool(value) and all(_is_number(x) for x in value))


def _parameter_table(path: pathlib.Path, data: dict, allow_modules: Collection[str] = ()) -> dict[str, tuple[str, Any]]:
    """name -> (the reader's override key, the file's value in SI, or the default)."""
    table: dict[str, tuple[str, Any]] = {}

    def section_entries(section: str, keys: dict[str, Any]) -> None:
        for key, value in keys.items():
            for suffix, factor in _ANGLE_SUFFIXES:
                if key.endswith(suffix):
                    key, value = key[: -len(suffix)], _scaled_angle(value, factor)
                    break
            if _numeric(value):
                table[f"{section}.{key}"] = (f"{section}.{key}", value)

    walker = data.get("walker")
    if isinstance(walker, dict):
        section_entries("walker", {k: v for k, v in walker.items() if k in ("slope", "slope_deg")})
    transcription = data.get("transcription")
    if isinstance(transcription, dict):
        cls = TRANSCRIPTIONS.get(transcription.get("name"))
        defaults = _defaults(cls) if cls is not None else {}
        section_entries("transcription", {**defaults, **{k: v for k, v in transcription.items() if k != "name"}})
    guess = data.get("guess")
    if isinstance(guess, dict):
        section_entries("guess", {k: v for k, v in guess.items() if k != "name"})
    for key in ("constraints", "objectives"):
        entries = data.get(key, [])
        if not isinstance(entries, list):
            continue
        entries = [(i, e) for i, e in enumerate(entries) if isinstance(e, dict) and isinstance(e.get("module"), str)]
        for index, spec in entries:
            name = spec["module"]
            same = [(i, e) for i, e in entries if e["module"] == name]
            joints = [e.get("joint") for _, e in same]
            if len(same) == 1:
                label = name
            elif all(isinstance(j, str) for j in joints) and len(set(joints)) == len(joints):
                label = f"{name}[{spec['joint']}]"
            else:
                label = f"{name}[{[i for i, _ in same].index(index)}]"
            try:
                defaults = _defaults(modules._resolve(name, allow_modules))
            except ProblemError:
                defaults = {}
            values = dict(defaults)
            for entry, value in spec.items():
                base, factor = entry, 1.0
                for suffix, scale in _ANGLE_SUFFIXES:
                    if entry.endswith(suffix) and entry[: -len(suffix)] in defaults:
                        base, factor = entry[: -len(suffix)], scale
                        break
                values[base] = _scaled_angle(value, factor)
            for entry, value in values.items():
                if entry != "module" and _numeric(value):
                    table[f"{label}.{entry}"] = (f"{key}[{index}].{entry}", value)
    return table


def _scaled_angle(value: Any, factor: float) -> Any:
    if factor == 1.0 or not _numeric(value):
        return value
    return [float(x) * factor for x in value] if isinstance(value, list) else float(value) * factor


def _defaults(cls: type) -> dict[str, Any]:
    """The default values of a dataclass's init fields (fields without a default are left out)."""
    if not dataclasses.is_dataclass(cls):
        return {}
    found = {}
    for f in dataclasses.fields(cls):
        if f.init and f.default is not dataclasses.MISSING:
            found[f.name] = f.default
    return found


def _resolve_parameters(path: pathlib.Path, data: dict, parameters: Mapping[str, Any],
                        allow_modules: Collection[str] = ()) -> dict[str, Any]:
    """The reader's override keys for user parameter names; ProblemError naming the accepted ones."""
    table = _parameter_table(path, data, allow_modules)
    resolved = {}
    for given, value in parameters.items():
        name, factor = ALIASES.get(given, given), 1.0
        if name not in table and not name.startswith("ipopt."):
            for suffix, scale in _ANGLE_SUFFIXES:
                base = ALIASES.get(given[: -len(suffix)], given[: -len(suffix)]) if given.endswith(suffix) else None
                if base in table:
                    name, factor = base, scale
                    break
        if name.startswith("ipopt.") and len(name) > len("ipopt."):
            if not _numeric(value):  # as every parameter; a sweep.json's fixed ones come back from disk
                raise ProblemError(f"{path}: parameter '{given}' must be a number, got {_kind(value)}")
            resolved[name] = value
            continue
        if name not in table:
            raise ProblemError(f"{path}: no parameter '{given}'; parameters: {', '.join(table) or 'none'} "
                               f"(aliases: {', '.join(ALIASES)}; a _deg suffix takes degrees; ipopt.OPTION)")
        key, current = table[name]
        if not _numeric(value):
            raise ProblemError(f"{path}: parameter '{given}' must be a number, got {_kind(value)}")
        value = _scaled_angle(value, factor)
        if isinstance(current, int) and not isinstance(current, bool) and isinstance(value, float) \
                and value.is_integer():
            value = int(value)  # 40.0 from a grid is the integer 40 the file has
        resolved[key] = value
    return resolved


def _read_text(path: pathlib.Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ProblemError(f"{path}: cannot be read as UTF-8 text ({exc})") from None


_kind = modules._kind  # a TOML value's type, in TOML's words, for error messages


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class _GuessSolutions:
    """The solutions of guess problems, solved once per `load_problem` call (phases may share one),
    and the files being solved for a guess (a file whose guess comes from itself is refused)."""

    def __init__(self):
        self.solved: dict[pathlib.Path, Any] = {}
        self.loading: set[pathlib.Path] = set()
        self.depth = 0  # nested load_problem calls; the outermost one forgets the solutions when it ends


_GUESS_SOLUTIONS = _GuessSolutions()


class _Reader:
    """One problem file being checked: every message starts with the file and the key."""

    def __init__(self, path: pathlib.Path, text: str, data: dict, overrides: dict[str, Any], where: str | None = None,
                 labels: dict[str, list[str]] | None = None, allow_modules: Collection[str] = ()):
        self.path, self.text, self.data, self.overrides = path, text, data, overrides
        self.allow_modules = tuple(allow_modules)  # module paths "package.module:Class" names may import
        self.where = str(path) if where is None else where  # what every message starts with: the file (, the phase)
        self.labels = labels or {}  # key -> how each entry of an array of tables is named in messages

    def error(self, key: str, message: str) -> ProblemError:
        return ProblemError(f"{self.at(key)}: {message}")

    def at(self, key: str) -> str:
        """Where a key is, for messages: the file (and phase), the key, whether it is an override."""
        origin = " (override)" if key in self.overrides else ""
        return f"{self.where}: {key}{origin}"

    def located(self, exc: SpacetimeError) -> ProblemError:
        """The error of a model, walker or module, as a ProblemError that names this file."""
        message = str(exc)
        return ProblemError(message if message.startswith(str(self.path)) else f"{self.where}: {message}")

    # --- value checks ------------------------------------------------------------------------
    def string(self, table: dict, section: str, key: str, default: str | None = None) -> str:
        value = table.get(key, default)
        if value is None:
            raise self.error(f"{section}.{key}" if section else key, "missing (a string is required)")
        if not isinstance(value, str):
            raise self.error(f"{section}.{key}" if section else key, f"must be a string, got {_kind(value)}")
        return value

    def table(self, key: str, accepted: tuple[str, ...] | None) -> dict:
        value = self.data.get(key, {})
        if not isinstance(value, dict):
            raise self.error(key, f"must be {SECTIONS[key]}, got {_kind(value)}")
        value = dict(value)
        for name in list(self.overrides):
            section, _, entry = name.partition(".")
            if section == key and "." not in entry:  # deeper keys (solver.options.x) are the section's own
                value[entry] = self.overrides[name]
        if accepted is not None:
            for entry in value:
                if entry not in accepted:
                    raise self.error(f"{key}.{entry}", f"unknown key; accepted: {', '.join(accepted)}")
        return value

    def angle(self, table: dict, section: str, key: str, suffix: str, unit: str,
              required: bool = True) -> float | None:
        """An angle (or rate) given as `key` in SI or `key + suffix` in degrees; the override wins."""
        if f"{section}.{key}" in self.overrides:
            table.pop(key + suffix, None)
        if key in table and key + suffix in table:
            raise self.error(f"{section}.{key}", f"give {key} ({unit}) or {key}{suffix}, not both")
        name, factor = (key, 1.0) if key in table else (key + suffix, DEGREE)
        if name not in table:
            if required:
                raise self.error(f"{section}.{key}", f"missing; give {key} ({unit}) or {key}{suffix}")
            return None
        value = table[name]
        if not _is_number(value) or not math.isfinite(value):
            raise self.error(f"{section}.{name}", f"must be a number, got {_kind(value)}")
        return float(value) * factor

    # --- sections ----------------------------------------------------------------------------
    def load(self, check: bool) -> LoadedProblem:
        for key in self.data:
            if key == "periodic":
                raise self.error(key, "a key of multiphase files, and this file has no [[phases]] "
                                      "(a single phase is periodic by its periodicity constraint)")
            if key not in SECTIONS:
                raise self.error(key, f"unknown key or section; accepted: {', '.join(SECTIONS)}")
        for key in REQUIRED_SECTIONS:
            if key not in self.data:
                raise ProblemError(f"{self.path}: missing section [{key}] (required: "
                                   f"{', '.join(REQUIRED_SECTIONS)})")
        name = self.string(self.data, "", "name", default=self.path.stem)
        description = self.string(self.data, "", "description", default="")
        ipopt = self.ipopt()
        solver = self.solver()
        problem, settings = self.problem(name)
        try:
            guess, settings["guess"] = self.guess(problem)
            if check:
                problem.build(guess)
        except SpacetimeError as exc:
            raise self.located(exc) from None
        metadata = {
            "name": name, "description": description,
            "path": str(self.path.resolve()), "sha256": hashlib.sha256(self.text.encode()).hexdigest(),
            "text": self.text, "overrides": dict(self.overrides), **settings, "solver": solver,
        }
        return LoadedProblem(problem, guess, ipopt, metadata)

    def model_table(self) -> tuple[dict, pathlib.Path]:
        """[model] and its URDF file."""
        table = self.table("model", MODEL_KEYS)
        return table, self.urdf(table)

    def problem(self, name: str, landing: pathlib.Path | None = None) -> tuple[Problem, dict[str, Any]]:
        """The Problem of [model], [walker], [transcription], the modules and contacts (no guess),
        and its settings for the metadata. `landing`: the URDF the walker's heel strike lands on
        (the next phase's model), when it is not the walker's own."""
        model_table, urdf = self.model_table()
        root = self.string(model_table, "model", "root", default="revolute-y")
        actuated = model_table.get("actuated")
        if actuated is not None and not (isinstance(actuated, list) and all(isinstance(j, str) for j in actuated)):
            raise self.error("model.actuated", f"must be an array of joint names, got {_kind(actuated)}")
        walker_table = self.table("walker", WALKER_KEYS) if "walker" in self.data else None
        if walker_table is None and "walker.slope" in self.overrides:
            raise self.error("walker.slope", "this problem has no [walker] section, so it has no slope")
        transcription, transcription_settings = self.transcription()
        constraints = self.modules("constraints", "constraint")
        objectives = self.modules("objectives", "objective")
        contacts = self.contacts()
        try:
            if walker_table is not None:
                walker, walker_settings = self.walker(walker_table, urdf, root, landing)
                model = None
            else:
                walker, walker_settings = None, None
                package_dirs = robots.package_dirs() if "robot" in model_table else ()
                model = Model.from_urdf(urdf, root=root, package_dirs=package_dirs)
            problem = Problem(constraints=constraints, objectives=objectives, transcription=transcription,
                              walker=walker, model=model, actuated=actuated, name=name, contacts=contacts)
        except SpacetimeError as exc:
            raise self.located(exc) from None
        return problem, {
            "model": {"urdf": str(urdf), "root": root, "actuated": list(problem.actuated)},
            "walker": walker_settings, "transcription": transcription_settings,
            "constraints": list(self.data.get("constraints", [])),
            "objectives": list(self.data.get("objectives", [])),
            "contacts": list(self.data.get("contacts", [])),
        }

    def urdf(self, table: dict) -> pathlib.Path:
        if "robot" in table:
            if "urdf" in table:
                raise self.error("model.robot", "give urdf or robot, not both")
            try:
                return robots.urdf_path(self.string(table, "model", "robot"))
            except SpacetimeError as exc:
                raise self.error("model.robot", str(exc)) from None
        given = self.string(table, "model", "urdf")
        path = pathlib.Path(given).expanduser()
        candidates = [path] if path.is_absolute() else [self.path.parent / path, data_folder() / path]
        for candidate in candidates:
            if candidate.is_file():
                return candidate.resolve()
        raise self.error("model.urdf", f"no such URDF file '{given}' (looked for "
                                       f"{' and '.join(str(c) for c in candidates)})")

    def walker(self, table: dict, urdf: pathlib.Path, root: str,
               landing: pathlib.Path | None = None) -> tuple[Walker, dict]:
        if root != "revolute-y":
            raise self.error("model.root", f"a walker is rooted at its stance foot: root must be "
                                           f"'revolute-y' (or left out), got {root!r}")
        feet = [self.string(table, "walker", key) for key in ("stance_foot", "swing_foot")]
        slope = self.angle(table, "walker", "slope", "_deg", "rad")
        if not abs(slope) < math.pi / 2:
            raise self.error("walker.slope", f"must be between -90 and 90 deg (> 0: downhill), "
                                             f"got {slope} rad = {slope / DEGREE:.6g} deg")
        relabel = table.get("relabel")
        if relabel is None:
            nv = Model.from_urdf(urdf, root=root).nv
            if nv != 2:
                raise self.error("walker.relabel", f"missing: the legs-swap default is for two-angle walkers, "
                                                   f"this model has {nv} joints; give the {nv} x {nv + 2} map "
                                                   "from floating (x, z, pitch, joints) to stance coordinates")
            relabel = [list(row) for row in LEGS_SWAP]
        elif not (isinstance(relabel, list) and relabel and all(
                isinstance(row, list) and row and all(_is_number(x) and math.isfinite(x) for x in row)
                for row in relabel) and len({len(row) for row in relabel}) == 1):
            rows = ", ".join(str(len(row)) if isinstance(row, list) else _kind(row) for row in relabel) \
                if isinstance(relabel, list) else ""
            raise self.error("walker.relabel", f"must be a matrix: an array of rows of equal length, each an array "
                                               f"of finite numbers, got {_kind(relabel)}"
                                               + (f" (row lengths {rows})" if rows else ""))
        walker = Walker(str(urdf), feet[0], feet[1], np.array(relabel, dtype=float), slope,
                        landing_urdf=None if landing is None else str(landing))
        return walker, {"stance_foot": feet[0], "swing_foot": feet[1], "slope_rad": slope,
                        "relabel": np.asarray(relabel, dtype=float).tolist(),
                        "landing_urdf": None if landing is None else str(landing)}

    def transcription(self):
        table = self.table("transcription", None)
        name = self.string(table, "transcription", "name")
        if name not in TRANSCRIPTIONS:
            raise self.error("transcription.name", f"unknown transcription '{name}'; known: "
                                                   f"{', '.join(sorted(TRANSCRIPTIONS))}")
        cls = TRANSCRIPTIONS[name]
        parameters = {key: value for key, value in table.items() if key != "name"}
        accepted = _parameters(cls)
        types = modules.field_types(cls) if dataclasses.is_dataclass(cls) else {}
        for key in parameters:
            if key not in accepted:
                raise self.error(f"transcription.{key}", f"'{name}' has no parameter '{key}'; "
                                                         f"parameters: {', '.join(accepted) or 'none'}")
            if key in types and key != "nodes":  # nodes: its own message below
                parameters[key] = modules.check_value(types[key], parameters[key], self.at(f"transcription.{key}"),
                                                      f"{name}.{key}")
        if "nodes" in parameters:
            nodes = parameters["nodes"]
            if isinstance(nodes, bool) or not isinstance(nodes, int) or nodes < 4:
                raise self.error("transcription.nodes", f"must be an integer >= 4, got {_kind(nodes)}")
        try:
            transcription = cls(**parameters)
        except (SpacetimeError, TypeError) as exc:
            raise self.error("transcription", str(exc)) from None
        return transcription, {"name": name, **parameters}

    def modules(self, key: str, kind: str) -> list[modules.Module]:
        entries = self.data.get(key, [])
        if not isinstance(entries, list) or not all(isinstance(entry, dict) for entry in entries):
            raise self.error(key, f"must be {SECTIONS[key]}, got {_kind(entries)}")
        created = []
        labels = self.labels.get(key) or [f"{key}[{index}]" for index in range(len(entries))]
        for index, spec in enumerate(entries):
            where = f"{self.where}: {labels[index]}"
            spec = self.overridden(spec, f"{key}[{index}].")
            if isinstance(spec.get("file"), str) and (self.path.parent / spec["file"]).is_file():
                spec = {**spec, "file": str(self.path.parent / spec["file"])}  # a reference beside this file
            try:
                created.append(modules.create(spec, kind, where=where, allow_modules=self.allow_modules))
            except ProblemError as exc:
                message = str(exc)
                raise ProblemError(message if message.startswith(where) else f"{where}: {message}") from None
        if kind == "objective" and not created:
            raise self.error(key, "no objective; add one, for example [[objectives]] module = \"torque_squared\"")
        return created

    def contacts(self) -> list[Contact]:
        entries = self.data.get("contacts", [])
        if not isinstance(entries, list) or not all(isinstance(entry, dict) for entry in entries):
            raise self.error("contacts", f"must be {SECTIONS['contacts']}, got {_kind(entries)}")
        created = []
        for index, spec in enumerate(entries):
            for key in spec:
                if key not in CONTACT_KEYS:
                    raise self.error(f"contacts[{index}].{key}", f"unknown key; accepted: {', '.join(CONTACT_KEYS)}")
            if "frame" not in spec:
                raise self.error(f"contacts[{index}]", "missing frame (the name of the frame held on the ground)")
            types = modules.field_types(Contact)
            spec = {key: modules.check_value(types[key], value, self.at(f"contacts[{index}].{key}"), f"contact.{key}")
                    for key, value in spec.items()}
            try:
                created.append(Contact(**spec))
            except ProblemError as exc:
                raise self.error(f"contacts[{index}]", str(exc)) from None
        return created

    def overridden(self, spec: dict, prefix: str) -> dict:
        """A module's table with the parameters overridden; an override replaces a _deg form."""
        spec = dict(spec)
        for name, value in self.overrides.items():
            if name.startswith(prefix):
                entry = name[len(prefix):]
                for suffix, _ in _ANGLE_SUFFIXES:
                    spec.pop(entry + suffix, None)
                spec[entry] = value
        return spec

    def guess(self, problem: Problem) -> tuple[Guess, dict]:
        table = self.table("guess", None)
        name = self.string(table, "guess", "name", default="linear")
        if name not in GUESSES:
            raise self.error("guess.name", f"unknown guess '{name}'; known: {', '.join(GUESSES)}")
        for key in table:
            if key != "name" and key not in GUESSES[name]:
                raise self.error(f"guess.{key}", f"unknown key for the '{name}' guess; accepted: "
                                                 f"name, {', '.join(GUESSES[name])}")
        if name == "simulation":
            return self.simulation_guess(table, problem)
        if name == "results":
            return self.results_guess(table, problem)
        if name == "linear-configuration":
            return self.configuration_guess(problem, table)
        if name == "solution":
            return self.solution_guess(table, problem)
        amplitude = self.angle(table, "guess", "amplitude", "_deg", "rad")
        rate = self.angle(table, "guess", "rate", "_deg_per_s", "rad/s")
        for key, value in (("amplitude", amplitude), ("rate", rate)):
            if not value > 0:
                raise self.error(f"guess.{key}", f"must be positive, got {value}")
        try:
            guess = linear_walker_guess(problem, amplitude, rate)
        except SpacetimeError as exc:
            raise self.error("guess", str(exc)) from None
        return guess, {"name": name, "amplitude_rad": amplitude, "rate_rad_s": rate}

    def vector(self, table: dict, key: str, suffix: str, unit: str, size: int) -> np.ndarray | None:
        """A vector of `size` angles (or rates) in [guess], as `key` (SI) or `key + suffix` (degrees)."""
        if key in table and key + suffix in table:
            raise self.error(f"guess.{key}", f"give {key} ({unit}) or {key}{suffix}, not both")
        name, factor = (key, 1.0) if key in table else (key + suffix, DEGREE)
        if name not in table:
            return None
        value = table[name]
        if not (isinstance(value, list) and len(value) == size and all(
                _is_number(x) and math.isfinite(x) for x in value)):
            raise self.error(f"guess.{name}", f"must be an array of {size} numbers (one per joint), got {_kind(value)}")
        return np.array(value, dtype=float) * factor

    def simulation_guess(self, table: dict, problem: Problem) -> tuple[Guess, dict]:
        from spacetime.walking.simulate import seed_initial_state, simulate

        if problem.walker is None:
            raise self.error("guess.name", "the 'simulation' guess simulates a walker; this problem has no [walker]")
        model = problem.model
        seed_q, seed_v = seed_initial_state()
        q = self.vector(table, "q", "_deg", "rad", model.nq)
        v = self.vector(table, "v", "_deg_per_s", "rad/s", model.nv)
        if (q is None or v is None) and model.nq != seed_q.size:
            raise self.error("guess.q", f"missing: the default state is the compass walker's; give q and v "
                                        f"({model.nq} values each)")
        q, v = (seed_q if q is None else q), (seed_v if v is None else v)
        steps = table.get("steps", 1)
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise self.error("guess.steps", f"must be a positive integer, got {_kind(steps)}")
        simulation = simulate(problem.walker, q, v, steps)
        if not simulation.completed:
            raise self.error("guess", f"the simulation for the guess failed: {simulation.message}")
        guess = guess_from_simulation(simulation, problem)
        return guess, {"name": "simulation", "q_rad": q.tolist(), "v_rad_s": v.tolist(), "steps": steps}

    def results_guess(self, table: dict, problem: Problem) -> tuple[Guess, dict]:
        given = self.string(table, "guess", "path")
        path = pathlib.Path(given).expanduser()
        candidates = [path] if path.is_absolute() else [self.path.parent / path, pathlib.Path.cwd() / path]
        found = next((c for c in candidates if c.is_dir()), None)
        if found is None:
            raise self.error("guess.path", f"no such results folder '{given}' (looked for "
                                           f"{' and '.join(str(c) for c in candidates)})")
        try:
            guess = guess_from_results(found, problem)
        except SpacetimeError as exc:
            raise self.error("guess.path", str(exc)) from None
        return guess, {"name": "results", "path": str(found.resolve())}

    def solution_guess(self, table: dict, problem: Problem) -> tuple[Guess, dict]:
        """[guess] name = "solution": the solution of another (single-phase) problem file, solved
        as its [solver] says when this file is read, resampled onto this problem's nodes."""
        from spacetime.problem.guesses import guess_from_trajectory

        given = self.string(table, "guess", "problem")
        beside = self.path.parent / given
        try:
            path = find_problem(beside if beside.is_file() else given).resolve()
        except ProblemError as exc:
            raise self.error("guess.problem", str(exc)) from None
        if path in _GUESS_SOLUTIONS.loading or path == self.path.resolve():
            raise self.error("guess.problem", f"{path} takes its guess, in the end, from this file's own solution")
        if path not in _GUESS_SOLUTIONS.solved:
            _GUESS_SOLUTIONS.loading.add(path)
            try:
                loaded = load_problem(path, allow_modules=self.allow_modules)
                if not isinstance(loaded, LoadedProblem):
                    raise self.error("guess.problem", f"{path} is a multiphase problem; the guess needs a single phase")
                solved = loaded.solve(progress=False)
            except SpacetimeError as exc:
                raise self.error("guess.problem", f"solving {path} for the guess: {exc}") from None
            finally:
                _GUESS_SOLUTIONS.loading.discard(path)
            if not solved.success:
                raise self.error("guess.problem", f"the solve of {path} for the guess did not succeed ({solved.status})")
            _GUESS_SOLUTIONS.solved[path] = solved
        solved = _GUESS_SOLUTIONS.solved[path]
        try:
            guess = guess_from_trajectory(problem, solved.t, solved.q, solved.v, solved.a, source=f"the solution of {path}")
        except SpacetimeError as exc:
            raise self.error("guess.problem", str(exc)) from None
        return guess, {"name": "solution", "problem": str(path), "period_s": solved.period,
                       "objective": solved.objective}

    def configuration_guess(self, problem: Problem, table: dict) -> tuple[Guess, dict]:
        """[guess] name = "linear-configuration": initial(_deg), final(_deg) postures, duration (s)."""
        postures = {}
        for key in ("initial", "final"):
            if f"guess.{key}" in self.overrides:
                table.pop(key + "_deg", None)
            posture = self.vector(table, key, "_deg", "rad", problem.model.nq)
            if posture is None:
                raise self.error(f"guess.{key}", f"missing; give {key} (rad) or {key}_deg")
            postures[key] = posture.tolist()
        duration = table.get("duration")
        if not (_is_number(duration) and duration > 0):
            raise self.error("guess.duration", f"must be a positive number (s), got {_kind(duration)}")
        try:
            guess = linear_configuration_guess(problem, postures["initial"], postures["final"], float(duration))
        except SpacetimeError as exc:
            raise self.error("guess", str(exc)) from None
        return guess, {"name": "linear-configuration", "initial_rad": postures["initial"],
                       "final_rad": postures["final"], "duration_s": float(duration)}

    def solver(self) -> dict[str, Any]:
        from spacetime.solvers.dispatch import SOLVERS

        table = self.table("solver", SOLVER_KEYS)
        name = self.string(table, "solver", "name", default="ipopt")
        if name not in SOLVERS:
            raise self.error("solver.name", f"unknown solver '{name}'; choices: {', '.join(SOLVERS)}")
        multistart = table.get("multistart", False)
        if not isinstance(multistart, bool):
            raise self.error("solver.multistart", f"must be true or false, got {_kind(multistart)}")
        durations = table.get("durations")
        if durations is not None and not (isinstance(durations, list) and durations and all(
                _is_number(d) and math.isfinite(d) and d > 0 for d in durations)):
            raise self.error("solver.durations", f"must be an array of positive numbers (s), got {_kind(durations)}")
        if durations is not None and max(durations) > MAX_DURATION and not limits_lifted():
            raise self.error("solver.durations", f"{max(durations):g} s is beyond the bound of {MAX_DURATION:g} s; "
                             f"{HOW_TO_LIFT}")
        if durations is not None and not multistart:
            raise self.error("solver.durations", "start durations need multistart = true")
        options = table.get("options", {})
        if not isinstance(options, dict):
            raise self.error("solver.options", f"must be a table ([solver.options]), got {_kind(options)}")
        options = dict(options)
        for key, value in self.overrides.items():
            if key.startswith("solver.options."):
                options[key.removeprefix("solver.options.")] = value
        for key, value in options.items():
            if not (_is_number(value) or isinstance(value, (str, bool))):
                raise self.error(f"solver.options.{key}", f"must be a number, a string or a boolean, got {_kind(value)}")
        options = check_problem_file(name, options, "solver.options", self.overrides, self.error)
        return {"name": name, "multistart": multistart,
                "durations": None if durations is None else [float(d) for d in durations], "options": options}

    def ipopt(self) -> dict[str, int | float | str]:
        table = self.table("ipopt", None)
        for key, value in table.items():
            if not (_is_number(value) or isinstance(value, str)):
                hint = " (IPOPT takes \"yes\" or \"no\")" if isinstance(value, bool) else ""
                raise self.error(f"ipopt.{key}", f"must be a number or a string, got {_kind(value)}{hint}")
        return check_problem_file("ipopt", table, "ipopt", self.overrides, self.error)


def _parameters(cls: type) -> list[str]:
    """The keyword parameters a transcription class accepts."""
    if dataclasses.is_dataclass(cls):
        return [field.name for field in dataclasses.fields(cls) if field.init]
    return [name for name in inspect.signature(cls).parameters if name != "self"]
