"""result.json's metadata of a solve: the generic keys from a `Solution` (or a multiphase one), and
the fields the problem's system adds through its `result_fields` hook (a walker's step length and
limit cycle, `spacetime.walking.results`), ready for `spacetime.io.results.write_results`."""

from __future__ import annotations

import datetime
import platform
from typing import Any

import numpy as np

from spacetime.errors import ResultsError
from spacetime.io.forces import contacts_record, forces_record, modules_record
from spacetime.io.models import model_record, system_record
from spacetime.io.results import FORMAT, FORMAT_VERSION, Trajectory, units_of
from spacetime.problem.contacts import contact_axes

VIOLATIONS_KEPT = 20
# A phase's record in a multiphase folder: these of its solve's keys
PHASE_KEYS = ("duration_s", "objective", "max_abs_torque", "max_constraint_violation", "violations", "dt_s",
              "dynamics_nodes", "discretisation_error", "model", "system")


def versions() -> dict[str, str]:
    """Versions of spacetime and of what it ran on, for reproducing a result."""
    import casadi
    import pinocchio

    from spacetime.model.symbolic import bridge_versions

    bridge = bridge_versions()
    return {"spacetime": spacetime_version(), "pinocchio": pinocchio.__version__,
            "casadi": casadi.__version__, "numpy": np.__version__, "python": platform.python_version(),
            "bridge_pinocchio": bridge["pinocchio"], "bridge_casadi": bridge["casadi"]}


def spacetime_version() -> str:
    from importlib import metadata

    try:
        return metadata.version("spacetime")
    except metadata.PackageNotFoundError:  # a source checkout on PYTHONPATH: read pyproject.toml
        import tomllib

        from spacetime._paths import CHECKOUT_FOLDER

        pyproject = CHECKOUT_FOLDER / "pyproject.toml"
        try:
            return tomllib.loads(pyproject.read_text())["project"]["version"] + "+source"
        except (OSError, KeyError, tomllib.TOMLDecodeError):
            return "unknown"


def state(q, v) -> dict[str, list[float]]:
    """A state {q, v} as result.json records it (lists of floats)."""
    return {"q": np.asarray(q, dtype=float).ravel().tolist(), "v": np.asarray(v, dtype=float).ravel().tolist()}


def now() -> str:
    """The time of writing, ISO 8601 in UTC to the second."""
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def column_units(model, actuated) -> dict[str, list[str]] | None:
    """Trajectory.units for a motion of `model` (a Model, or a system with a `model`) with `actuated` joints."""
    if model is None:
        return None
    model = getattr(model, "model", model)
    units = model.units()
    units["tau"] = [units["tau"][model.velocity_index(joint)] for joint in actuated]
    return units


def _system_fields(system, solution, **options) -> dict[str, Any]:
    """What the system adds to a solve's metadata (its `result_fields` hook; nothing without one)."""
    hook = getattr(system, "result_fields", None)
    return dict(hook(solution, **options)) if callable(hook) else {}


def solution_results(solution, system=None, *, problem_file: dict[str, Any] | None = None,
                     ipopt: dict[str, Any] | None = None, command: list[str] | None = None,
                     stability: bool = True, model=None, periodic: bool | None = None,
                     problem=None) -> tuple[dict[str, Any], Trajectory]:
    """result.json's metadata and the trajectory of a `Solution`, ready for `write_results`.

    `system` is the problem's (`Problem.system`; 0.1 passed the walker here): it is recorded
    (`system_record`) and adds its fields through its `result_fields(solution, periodic=...,
    stability=..., model=...)` hook, when it has one. A Walker adds the step length, the slope
    and, when the solve succeeded, `stability` is set and the gait is periodic and passive, the
    passive limit cycle found from the solution's first node (`spacetime.walking.results`).
    `model` (or the system's) is recorded for views, see `model_record`. `periodic` (the
    problem's, `Problem.periodic`; None: periodic when there is a system, as 0.1 took a walker's
    step) says whether the duration is a period. `problem_file` is `load_problem`'s metadata;
    `ipopt` the options in effect. `problem` (the solved Problem) records its force elements
    (`forces`) and its contacts' friction (`contacts`), so that views rebuild the elements'
    quantities and draw friction cones (`spacetime.io.forces`).
    """
    periodic = system is not None if periodic is None else bool(periodic)
    model = model if model is not None else getattr(system, "model", None)
    metadata = {
        "format": FORMAT, "format_version": FORMAT_VERSION, "kind": "solve", "created": now(),
        "problem": solution.problem, "solver": solution.solver, "status": solution.status,
        "success": solution.success, "iterations": solution.iterations, "solve_time_s": solution.solve_time_s,
        "build_time_s": solution.build_time_s, "objective": solution.objective,
        "max_abs_torque": solution.max_abs_torque,
        "max_constraint_violation": solution.max_constraint_violation,
        "violations": solution.violations[:VIOLATIONS_KEPT],
        "duration_s": solution.period, "periodic": periodic, **({"period_s": solution.period} if periodic else {}),
        "dt_s": solution.dt, "gravity": None if model is None else np.asarray(model.gravity, dtype=float),
        "initial_state": state(solution.q[0], solution.v[0]),
        "dynamics_nodes": list(solution.dynamics_nodes), "ipopt": ipopt,
        "discretisation_error": (None if getattr(solution, "discretisation_error", None) is None
                                 else solution.discretisation_error.as_dict()),
        "starts": [dict(start) for start in solution.starts],
        # A multistart's order of starts ([duration_s, barrier]), the objective's lower bound, and the
        # index (into order and starts) of the start that reached it: a certified global optimum
        "multistart": dict(getattr(solution, "multistart", {}) or {}) or None,
        "certified_global_optimum": (getattr(solution, "multistart", {}) or {}).get("certified_start") is not None,
        # Contact forces (N) at each held frame's origin, world axes x, z (sagittal), x, y (an OpenSim
        # model's sagittal plane) or x, y, z
        "contact_forces": {frame: {"axes": force_axes(model, frame, f.shape[1]), "N": f}
                           for frame, f in getattr(solution, "forces", {}).items()},
        # The problem's force elements ({type, name, parameters}) and held frames ({frame, mu, friction, point})
        "forces": forces_record(problem), "contacts": contacts_record(problem), "modules": modules_record(problem),
        "problem_file": problem_file, "command": command, "versions": versions(),
        "model": model_record(model, system=system), "system": system_record(system),
        # How the model's functions were differentiated (Model.derivatives): the choice and the path taken
        "derivatives": None if model is None else {"choice": getattr(model, "derivatives", "auto"),
                                                   "path": model.derivative_path},
    }
    fields = _system_fields(system, solution, periodic=periodic, stability=stability, model=model)
    units = {**units_of(metadata), **fields.pop("units", {})}
    metadata.update(fields)
    metadata["units"] = units
    trajectory = Trajectory(t=solution.t, q=solution.q, v=solution.v, a=solution.a, tau=solution.tau,
                            joint_names=list(solution.joint_names), actuated=list(solution.actuated),
                            units=column_units(model, solution.actuated), **element_columns(solution))
    return metadata, trajectory


def element_columns(solution) -> dict[str, Any]:
    """A Solution's force-element states and controls as Trajectory fields (x, u and their names);
    none without elements."""
    if getattr(solution, "element_tau", None) is None:
        return {}
    n = len(solution.t)
    states, controls = dict(solution.states), dict(solution.controls)
    return {"x": np.column_stack(list(states.values())) if states else np.zeros((n, 0)),
            "u": np.column_stack(list(controls.values())) if controls else np.zeros((n, 0)),
            "state_names": list(states), "control_names": list(controls)}


def multiphase_results(solution, systems=None, *, ipopt: dict[str, Any] | None = None,
                       command: list[str] | None = None, problem_file: dict[str, Any] | None = None,
                       stability=True, model=None, problem=None) -> tuple[dict[str, Any], Trajectory]:
    """result.json's metadata and the phase-concatenated trajectory of a `MultiphaseSolution`,
    ready for `write_results`. `systems`: one per phase (or None; 0.1's walkers), recorded per
    phase, each adding its per-phase fields (`result_fields(..., phase=True)`: a walker's step
    length and slope); the first with a `stride_fields(solution, systems, stability)` hook adds the
    whole motion's (a walker's: the stride's Floquet multipliers; `stability` True computes them,
    False skips them, or it is their StrideStability already computed). `problem_file`: the
    multiphase file's metadata (`load_problem`). `model`: the phases' Model, recorded for views
    when there are no systems (`model_record`). `problem`: the MultiphaseProblem, whose phases'
    force elements and contacts are recorded per phase (and the first phase's elements, with
    every phase's contacts, for the whole motion)."""
    phases = solution.phases
    phase_problems = [p.problem for p in problem.phases] if problem is not None else [None] * len(phases)
    systems = list(systems) if systems is not None else [None] * len(phases)
    if len(systems) != len(phases):
        raise ResultsError(f"{solution.problem}: {len(systems)} systems for {len(phases)} phases")
    for phase in phases[1:]:
        if (phase.joint_names, phase.actuated) != (phases[0].joint_names, phases[0].actuated):
            raise ResultsError(f"{solution.problem}: phase '{phase.problem}' has other joints or actuated joints than "
                               f"'{phases[0].problem}'; one results folder needs the same columns in every phase")
    records, first, start, units = [], 0, 0.0, {}
    for phase, system, phase_problem in zip(phases, systems, phase_problems):
        metadata, _ = solution_results(phase, system, ipopt=ipopt, stability=False, periodic=False,
                                       problem=phase_problem)
        fields = _system_fields(system, phase, periodic=False, stability=False, model=system and system.model,
                                phase=True)
        units.update(fields.pop("units", {}))
        records.append({"name": phase.problem, "rows": [first, first + phase.nodes], "start_s": start,
                        **{key: metadata[key] for key in PHASE_KEYS}, "forces": metadata["forces"],
                        "contacts": metadata["contacts"], **fields})
        first, start = first + phase.nodes, start + phase.period
    provider = next((s for s in systems if callable(getattr(s, "stride_fields", None))), None)
    stride = {} if provider is None else dict(provider.stride_fields(solution, systems, stability))
    units.update(stride.pop("units", {}))
    first_system = systems[0]
    metadata, _ = solution_results(phases[0], None, ipopt=ipopt, command=command, stability=False,
                                   problem_file=problem_file, model=model if model is not None else
                                   getattr(first_system, "model", None), periodic=solution.periodic)
    metadata.update({
        "kind": "multiphase", "problem": solution.problem, "status": solution.status, "success": solution.success,
        "iterations": solution.iterations, "solve_time_s": solution.solve_time_s,
        "build_time_s": solution.build_time_s, "objective": solution.objective,
        "max_abs_torque": solution.max_abs_torque, "max_constraint_violation": solution.max_constraint_violation,
        "violations": solution.violations[:VIOLATIONS_KEPT], "duration_s": solution.period,
        "dt_s": None, "dynamics_nodes": None, "discretisation_error": None, "starts": [],
        "periodic": solution.periodic, "phases": records, "system": system_record(first_system),
        "contact_forces": phase_contact_forces(phases, model if model is not None else
                                               getattr(first_system, "model", None)),
        "forces": records[0]["forces"],
        "contacts": list({c["frame"]: c for record in reversed(records) for c in record["contacts"]}.values()),
        **stride})
    if solution.periodic:
        metadata["period_s"] = solution.period
    if first_system is not None and model is None:
        metadata["model"] = model_record(system=first_system)
    metadata["units"] = {**metadata["units"], **units}
    offsets = np.concatenate([[0.0], np.cumsum([p.period for p in phases])[:-1]])
    unit_model = model if model is not None else next((s.model for s in systems if s is not None), None)
    trajectory = Trajectory(t=np.concatenate([p.t + offset for p, offset in zip(phases, offsets)]),
                            **{name: np.concatenate([getattr(p, name) for p in phases]) for name in ("q", "v", "a", "tau")},
                            joint_names=list(phases[0].joint_names), actuated=list(phases[0].actuated),
                            units=column_units(unit_model, phases[0].actuated), **phase_element_columns(phases))
    return metadata, trajectory


def phase_element_columns(phases) -> dict[str, Any]:
    """The phases' force-element states and controls stacked like q (`element_columns`), when
    every phase has the same names; none otherwise (a folder has one set of columns)."""
    columns = [element_columns(phase) for phase in phases]
    if not columns[0] or any(not c or (c["state_names"], c["control_names"]) !=
                             (columns[0]["state_names"], columns[0]["control_names"]) for c in columns):
        return {}
    return {"x": np.concatenate([c["x"] for c in columns]), "u": np.concatenate([c["u"] for c in columns]),
            "state_names": columns[0]["state_names"], "control_names": columns[0]["control_names"]}


def force_axes(model, frame: str, width: int) -> str:
    """The world axes of a contact force's columns ("xz", "xy", "xyz"): the contact's own
    (`spacetime.problem.contacts.contact_axes`) when the model is known, else from the width."""
    if model is not None and frame in model.frame_names:
        axes = "".join("xyz"[i] for i in contact_axes(model, frame))
        if len(axes) == width:
            return axes
    return "xz" if width == 2 else "xyz"


def phase_contact_forces(phases, model=None) -> dict[str, dict[str, Any]]:
    """result.json's contact_forces over the phases one after the other: every frame in contact in
    any phase, its force NaN in the phases where it is not (flight, say)."""
    frames: dict[str, int] = {}
    for phase in phases:
        for frame, force in getattr(phase, "forces", {}).items():
            frames.setdefault(frame, force.shape[1])
    return {frame: {"axes": force_axes(model, frame, width),
                    "N": np.concatenate([getattr(p, "forces", {}).get(frame, np.full((p.nodes, width), np.nan))
                                         for p in phases])}
            for frame, width in frames.items()}
