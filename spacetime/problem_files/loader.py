"""Problem files: a motion problem declared in TOML, checked completely before anything is solved.

A problem file names a model, a transcription, an initial guess, constraint and objective modules
and solver options. Every key is checked: an unknown section or key, a value of the wrong type, an
unknown module, transcription or guess, or a missing URDF file ends in one `ProblemError` line
naming the file, the line where the key is written, the key path and what would be accepted
("FILE: line 27: constraints[2].lower: must be a finite number (duration.lower), got a string
('short')"). The format is declared once, as strict pydantic models (`spacetime.problem_files.schema`);
`spacetime schema` writes it as a JSON Schema for editors (`spacetime.problem_files.json_schema`). Reading a file never runs code from it:
modules come from the registry or from installed packages' `spacetime.problem.modules` entry points; a
module named "package.module:Class" is imported only when its module is allowed explicitly
(`load_problem(..., allow_modules=["package.module"])`, `spacetime solve FILE --allow-module
package.module`), a [[forces]] type likewise (`spacetime.forces` entry points). Module,
transcription, contact and force-element parameters are checked against their declared
types (`spacetime.problem.modules.check_value`); TOML integers are 64-bit, and tables and arrays nest at
most MAX_DEPTH levels.

Registry names (modules, transcriptions, guesses, solvers, roots, transitions) are written in
snake_case, like the keys beside them; the kebab-case spelling (`hermite-simpson`, `joint-range`)
is accepted as an alias. Problem names are file names and stay kebab-case (`downhill-walk`).

    name = "downhill-walk"                    # optional; default: the file's stem
    description = "..."                       # optional

    [model]
    urdf = "models/compass_walker.urdf"       # relative: beside this file, else in the data folder
    # robot = "solo12"                        # instead of urdf: a robot of example-robot-data
    root = "revolute_y"                       # optional: fixed, revolute_x/y/z, planar_xz, free_flyer
                                              # (default: revolute_y with a [walker], else fixed)
    actuated = ["root_joint", "hip_joint"]    # optional; default: every one-DoF joint

    [walker]                                  # optional: a biped on a slope (spacetime.walking.Walker)
    stance_foot = "stance_foot"
    swing_foot = "swing_foot"
    slope = 0.0525                            # rad, or slope_deg; > 0 is downhill; |slope| < 90 deg
    relabel = [[0, 0, 1, 1], [0, 0, 0, -1]]   # optional for two-angle walkers: the legs swap

    [transcription]
    name = "finite_differences"               # a key of spacetime.transcriptions.registry.TRANSCRIPTIONS:
                                              # finite_differences, trapezoidal, hermite_simpson,
                                              # multiple_shooting, b_spline
    nodes = 100                               # the other keys are the transcription's parameters
    # mesh = [0, 0.1, ..., 1]                 # optional (not finite_differences): node instants
                                              # as fractions of the duration, one per node
    # substeps = 2                            # multiple-shooting: RK4 steps per interval

    [guess]
    name = "linear"                           # spacetime.problem.problem.linear_walker_guess (the
                                              # default with a [walker]; without one, name the guess)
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

    [[forces]]                                # optional: force elements (spacetime.problem.forces), by
    type = "muscles"                          # type (spacetime.problem.forces.registry.FORCES):
    name = "muscles"                          #   optional, unique; default: the type
    ignore_tendon_compliance = true           #   and the element's parameters, typed (SI)
    # type = "smooth_contacts"                # the [model] osim file's SmoothSphereHalfSpaceForces
    # file = "models/opensim/2D_gait.osim"    #   (or those of another .osim file)
    # type = "first_order_torque"             # a motor with activation dynamics: joint, peak (N m),
    # joint = "knee_angle_r"                  #   time_constant (s), lower, upper
    # type = "joint_spring"                   # a spring-damper: joint, stiffness, rest, damping

    [solver]                                  # optional
    name = "ipopt"                            # or "witkin_kass", "sqpmethod", "fatrop" (spacetime.solvers.dispatch.SOLVERS)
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
`module[i].key` (i counting that module's entries from 0), a force element's numbers as
`name.key` (its [[forces]] name, default its type: `motor.peak`, `joint_spring.stiffness`), and
`ipopt.OPTION`. A name ending in
`_deg` (or `_deg_per_s`) takes degrees for the angle of the same name without the suffix.

A file with `[[phases]]` tables is a multiphase motion: see `spacetime.problem_files.multiphase`;
its shared [[forces]] go to every phase, a phase's own [[phases.forces]] to that phase.

The data folder holds `problems/` and `models/`: the project folder in a source checkout, the
installed package after `pip install` (the same files, copied into the wheel).
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from collections.abc import Collection, Mapping
from typing import Any

from spacetime.errors import ProblemError
from spacetime.problem_files.multiphase import LoadedMultiphase, load_multiphase
from spacetime.problem_files.guesses import SOLUTIONS
from spacetime.problem_files.paths import available_problems, data_folder, find_problem, problems_folder
from spacetime.problem_files.reader import LoadedProblem, Reader, parse, read_text
from spacetime.problem_files.schema import kind, registry_key
from spacetime.problem import modules
from spacetime.transcriptions.registry import TRANSCRIPTIONS

__all__ = ["LoadedMultiphase", "LoadedProblem", "available_problems", "data_folder", "find_problem",
           "load_problem", "problem_parameters", "problems_folder"]

DEGREE = math.pi / 180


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
    [[phases]] gives a `LoadedMultiphase` (`spacetime.problem_files.multiphase`). With `check`, the NLP
    is built once, so that an error only the model can detect (an unknown joint or frame in a
    module) is reported here, with the file's name, rather than when solving. `allow_modules`:
    the module paths (a package allows its submodules) that "package.module:Class" module names
    may import (`spacetime.problem.modules`); nothing else is imported while the file is read.
    """
    path = find_problem(path_or_name)
    text = read_text(path)
    data = parse(path, text)
    overrides = {key: value for key, value in (("walker.slope", slope), ("transcription.name", transcription),
                                               ("transcription.nodes", nodes),
                                               ("guess.amplitude", guess_amplitude),
                                               ("guess.rate", guess_rate)) if value is not None}
    if ipopt:
        overrides.update({f"ipopt.{key}": value for key, value in ipopt.items()})
    if solver is not None:
        overrides["solver.name"] = solver
    if solver_options:
        table = data.get("solver")
        chosen = solver or (table.get("name", "ipopt") if isinstance(table, dict) else "ipopt")
        overrides.update({(f"ipopt.{key}" if chosen == "ipopt" else f"solver.options.{key}"): value
                          for key, value in solver_options.items()})
    if parameters is not None and "phases" in data:  # sweeps and searches always pass them
        raise ProblemError(f"{path}: parameters (sweep, search) are for single-phase problems; this file has "
                           "[[phases]] (the keyword overrides apply to every phase)")
    if parameters:
        named = data
        if transcription is not None and isinstance(data.get("transcription"), dict):  # its parameters, not the file's
            named = {**data, "transcription": {"name": transcription}}
        overrides.update(_resolve_parameters(path, named, parameters, allow_modules))
    outermost = SOLUTIONS.depth == 0
    SOLUTIONS.depth += 1
    try:
        if "phases" in data:
            return load_multiphase(path, text, data, overrides, check, allow_modules=allow_modules, load=load_problem)
        return Reader(path, text, data, overrides, allow_modules=allow_modules, load=load_problem).load_file(check)
    finally:
        SOLUTIONS.depth -= 1
        if outermost:
            SOLUTIONS.solved.clear()


def problem_parameters(path_or_name: str | pathlib.Path, allow_modules: Collection[str] = ()) -> dict[str, Any]:
    """The values of a problem file that `load_problem(..., parameters=)` may replace, by name (SI).

    A module parameter the file leaves at its default is listed with that default. IPOPT options
    (`ipopt.OPTION`) are accepted too but not listed, since IPOPT has hundreds.
    """
    path = find_problem(path_or_name)
    data = parse(path, read_text(path))
    if "phases" in data:
        raise ProblemError(f"{path}: parameters (sweep, search) are for single-phase problems; this file has [[phases]]")
    return {name: value for name, (_, value) in _parameter_table(path, data, allow_modules).items()}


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
        given = transcription.get("name")
        cls = TRANSCRIPTIONS.get(registry_key(given, TRANSCRIPTIONS)) if isinstance(given, str) else None
        defaults = _defaults(cls) if cls is not None else {}
        section_entries("transcription", {**defaults, **{k: v for k, v in transcription.items() if k != "name"}})
    guess = data.get("guess")
    if isinstance(guess, dict):
        section_entries("guess", {k: v for k, v in guess.items() if k != "name"})
    forces = data.get("forces", [])
    if isinstance(forces, list):  # force elements' numbers: "<name>.<key>" (the element's name, default its type)
        from spacetime.problem.forces.registry import FORCES, NO_DEFAULT, table_parameters

        for index, spec in enumerate(forces):
            if not isinstance(spec, dict) or not isinstance(spec.get("type"), str):
                continue
            given = spec["type"]
            label = spec.get("name") if isinstance(spec.get("name"), str) else (
                given.rpartition(":")[2] if ":" in given else given.replace("-", "_"))
            try:
                accepted = table_parameters(FORCES.resolve(given, allow_modules))
            except ProblemError:
                accepted = {}
            values = {k: d for k, (_, d) in accepted.items() if d is not NO_DEFAULT}
            values.update({k: v for k, v in spec.items() if k not in ("type", "name")})
            for entry, value in values.items():
                if _numeric(value):
                    table[f"{label}.{entry}"] = (f"forces[{index}].{entry}", value)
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
                defaults = _defaults(modules.MODULES.resolve(name, allow_modules))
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
                raise ProblemError(f"{path}: parameter '{given}' must be a number, got {kind(value)}")
            resolved[name] = value
            continue
        if name not in table:
            raise ProblemError(f"{path}: no parameter '{given}'; parameters: {', '.join(table) or 'none'} "
                               f"(aliases: {', '.join(ALIASES)}; a _deg suffix takes degrees; ipopt.OPTION)")
        key, current = table[name]
        if not _numeric(value):
            raise ProblemError(f"{path}: parameter '{given}' must be a number, got {kind(value)}")
        value = _scaled_angle(value, factor)
        if isinstance(current, int) and not isinstance(current, bool) and isinstance(value, float) \
                and value.is_integer():
            value = int(value)  # 40.0 from a grid is the integer 40 the file has
        resolved[key] = value
    return resolved


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)
