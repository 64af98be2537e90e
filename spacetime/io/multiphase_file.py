"""Multiphase problem files: a motion of several phases declared in TOML, checked before any solve.

A file with `[[phases]]` tables describes a `MultiphaseProblem`. The top-level sections are those
of a single-phase file (`spacetime.io.problem_file`) and are shared by every phase; each phase is a
table with its own name, transition and, optionally, its own sections:

    name = "leg-length-discrepancy"
    periodic = true                       # the last phase's transition carries its end onto the first's start

    [walker]                              # shared: every phase that gives no [walker] of its own
    stance_foot = "stance_foot"
    swing_foot = "swing_foot"
    slope = 0.0525

    [transcription]                       # shared, and so are [guess], [model], [solver], [ipopt]
    name = "hermite-simpson"
    nodes = 15

    [[constraints]]                       # shared constraints, objectives and contacts apply to every
    module = "duration"                   # phase; a phase's own are added to them
    lower = 0.1
    upper = 1.0

    [[phases]]
    name = "left"                         # required, unique
    transition = "heel_strike"            # default; one of spacetime.problem.multiphase.TRANSITIONS
    model = { urdf = "models/leg_length_discrepancy_left_stance.urdf" }

    [[phases.constraints]]                # this phase's own, added to the shared ones
    module = "swing_foot_clearance"
    retraction = 0.03

    [[phases]]
    name = "right"
    model = { urdf = "models/leg_length_discrepancy_right_stance.urdf" }

Rules. A section a phase gives (model, walker, transcription, guess) replaces the shared one for
that phase, whole; constraints, objectives and contacts are added to the shared ones. Each phase
needs a model, a transcription, a guess and an objective, its own or shared. A phase's transition
maps its end onto the next phase's start (the next [[phases]] table; from the last one onto the
first when `periodic`): "heel_strike" lands on the next phase's model, so a walker with unequal
legs is two models, one per stance leg (the heel strike of each is solved in the other's
coordinates, `Walker.landing_urdf`). Solved by IPOPT in one NLP (`spacetime.solve_multiphase`):
[solver] takes name = "ipopt" and [solver.options] only (no multistart). The keyword overrides of
`load_problem` (slope, nodes, transcription, guess amplitude and rate, IPOPT options) apply to
every phase; named parameters (sweeps, searches) are single-phase only.

Messages name the file, the phase and the key: "FILE: phases[0] 'left': transcription.nodes:
must be an integer >= 4, got ..."; a shared module is "shared constraints[1]", a phase's own
"constraints[0]". Transitions that do not fit the next phase, conflicting durations and repeated
names are refused before any guess is computed or anything solved.
"""

from __future__ import annotations

import hashlib
import pathlib
from collections.abc import Collection
from typing import Any, NamedTuple

from spacetime.errors import ProblemError, SpacetimeError
from spacetime.problem.multiphase import TRANSITIONS, MultiphaseProblem, Phase
from spacetime.solvers.solution import MultiphaseSolution
from spacetime.io.problem_file import REQUIRED_SECTIONS, SECTIONS, _kind, _Reader
from spacetime.transcriptions.transcription import Guess

MULTIPHASE_SECTIONS = {**SECTIONS, "periodic": "true or false", "phases": "an array of tables ([[phases]])"}
PHASE_TABLES = ("model", "walker", "transcription", "guess")  # a phase's own replaces the shared one
PHASE_ARRAYS = ("constraints", "objectives", "contacts")  # a phase's own are added to the shared ones
PHASE_KEYS = ("name", "transition", *PHASE_TABLES, *PHASE_ARRAYS)


class LoadedMultiphase(NamedTuple):
    """What a multiphase problem file gives: `problem, guesses, ipopt, metadata = load_problem(...)`."""

    problem: MultiphaseProblem
    guesses: list[Guess]  # one per phase
    ipopt: dict[str, int | float | str]  # the file's [ipopt] with [solver.options] and the overrides laid over
    metadata: dict[str, Any]  # JSON-ready: the file (path, sha256, text), overrides, each phase's settings

    def solve(self, progress: bool = True, compiled: bool | None = None) -> MultiphaseSolution:
        """One IPOPT solve of the whole motion (`spacetime.solve_multiphase`)."""
        from spacetime.solvers.multiphase import solve_multiphase

        return solve_multiphase(self.problem, self.guesses, self.ipopt, progress, compiled=compiled)

    @property
    def walkers(self) -> list:
        """Each phase's walker (None for a phase without one)."""
        return [phase.problem.walker for phase in self.problem.phases]


def load_multiphase(path: pathlib.Path, text: str, data: dict, overrides: dict[str, Any],
                    check: bool, allow_modules: Collection[str] = ()) -> LoadedMultiphase:
    """Read and check a multiphase file (`spacetime.io.problem_file.load_problem` calls this for a
    file with [[phases]]); see the module docstring. `allow_modules` as in `load_problem`."""
    top = _Reader(path, text, data, overrides, allow_modules=allow_modules)
    for key in data:
        if key not in MULTIPHASE_SECTIONS:
            raise top.error(key, f"unknown key or section; accepted: {', '.join(MULTIPHASE_SECTIONS)}")
    name = top.string(data, "", "name", default=path.stem)
    description = top.string(data, "", "description", default="")
    periodic = data.get("periodic", False)
    if not isinstance(periodic, bool):
        raise top.error("periodic", f"must be true or false, got {_kind(periodic)}")
    tables = data["phases"]
    if not (isinstance(tables, list) and tables and all(isinstance(t, dict) for t in tables)):
        raise top.error("phases", f"must be a non-empty array of tables ([[phases]]), got {_kind(tables)}")
    ipopt, solver = top.ipopt(), _solver(top)

    readers, names, transitions = [], [], []
    for index, table in enumerate(tables):
        where = f"phases[{index}]"
        for key in table:
            if key not in PHASE_KEYS:
                raise top.error(f"{where}.{key}", f"unknown key of a phase; accepted: {', '.join(PHASE_KEYS)}")
        phase_name = top.string(table, where, "name")
        if phase_name in names:
            raise top.error(f"{where}.name", f"'{phase_name}' is the name of phases[{names.index(phase_name)}] too; "
                                             "phase names must be unique")
        last = index == len(tables) - 1
        if last and not periodic and "transition" in table:
            raise top.error(f"{where}.transition", "the last phase has no next phase unless periodic = true")
        transition = top.string(table, where, "transition", default="heel_strike")
        if transition not in TRANSITIONS:
            raise top.error(f"{where}.transition", f"unknown transition '{transition}'; accepted: "
                                                   f"{', '.join(TRANSITIONS)} (the map from this phase's end to "
                                                   "the next phase's start)")
        names.append(phase_name)
        transitions.append(transition)
        readers.append(_phase_reader(top, index, phase_name, table))

    # Heel strikes land on the next phase's model: read every phase's URDF first.
    urdfs = [reader.model_table()[1] for reader in readers]
    following = [i + 1 for i in range(len(tables) - 1)] + ([0] if periodic else [None])
    phases, settings = [], []
    for reader, phase_name, transition, urdf, after in zip(readers, names, transitions, urdfs, following):
        landing = urdfs[after] if transition == "heel_strike" and after is not None else None
        problem, phase_settings = reader.problem(phase_name, None if landing == urdf else landing)
        phases.append(Phase(problem, transition, name=phase_name))
        settings.append({"name": phase_name, "transition": transition, **phase_settings})
    try:
        motion = MultiphaseProblem(phases, periodic=periodic, name=name)
    except SpacetimeError as exc:
        raise top.located(exc) from None

    guesses = []
    for reader, phase, phase_settings in zip(readers, phases, settings):
        try:
            guess, phase_settings["guess"] = reader.guess(phase.problem)
        except SpacetimeError as exc:
            raise reader.located(exc) from None
        guesses.append(guess)
    if check:
        try:
            motion.build(guesses)
        except SpacetimeError as exc:
            raise top.located(exc) from None
    metadata = {
        "kind": "multiphase", "name": name, "description": description, "path": str(path.resolve()),
        "sha256": hashlib.sha256(text.encode()).hexdigest(), "text": text, "overrides": dict(overrides),
        "periodic": periodic, "phases": settings, "solver": solver,
    }
    return LoadedMultiphase(motion, guesses, {**ipopt, **solver["options"]}, metadata)


def _phase_reader(top: _Reader, index: int, name: str, table: dict) -> _Reader:
    """A reader of one phase: the shared sections with the phase's own laid over them, its
    messages starting with the file and the phase."""
    where = f"{top.where}: phases[{index}] '{name}'"
    merged: dict[str, Any] = {}
    labels: dict[str, list[str]] = {}
    for key in PHASE_TABLES:
        if key in table:
            if not isinstance(table[key], dict):
                raise top.error(f"phases[{index}].{key}", f"must be {SECTIONS[key]}, got {_kind(table[key])}")
            merged[key] = table[key]
        elif key in top.data:
            merged[key] = top.data[key]
    for key in PHASE_ARRAYS:
        shared, own = top.data.get(key, []), table.get(key, [])
        for where_given, entries in ((key, shared), (f"phases[{index}].{key}", own)):
            if not isinstance(entries, list) or not all(isinstance(entry, dict) for entry in entries):
                raise top.error(where_given, f"must be {SECTIONS[key]}, got {_kind(entries)}")
        if shared or own:
            merged[key] = [*shared, *own]
            labels[key] = [f"shared {key}[{i}]" for i in range(len(shared))] + [f"{key}[{j}]" for j in range(len(own))]
    for key in REQUIRED_SECTIONS:
        if key not in merged:
            raise ProblemError(f"{where}: missing section [{key}] (give it at the top level, shared by every "
                               f"phase, or in the phase; required: {', '.join(REQUIRED_SECTIONS)})")
    return _Reader(top.path, top.text, merged, top.overrides, where=where, labels=labels,
                   allow_modules=top.allow_modules)


def _solver(top: _Reader) -> dict[str, Any]:
    """[solver] of a multiphase file: IPOPT, one solve."""
    solver = top.solver()
    if solver["name"] != "ipopt":
        raise top.error("solver.name", f"a multiphase motion is solved by IPOPT (spacetime.solve_multiphase); "
                                       f"got '{solver['name']}'; accepted: ipopt")
    if solver["multistart"]:
        raise top.error("solver.multistart", "a multiphase motion takes one solve (the multistart is "
                                             "single-phase); give each phase's guess instead")
    return solver
