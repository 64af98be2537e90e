"""Results folders: what a solve or a simulation found, in files that outlive the Python session.
This module is the format (its keys, versions, reading and writing); `spacetime.io.metadata` fills
result.json from a Solution, `spacetime.io.models` rebuilds the model, `spacetime.io.folders`
says where a folder may be written, `spacetime.walking.results` adds a walker's fields.

A results folder holds three files, written together or not at all:

- `result.json`: the metadata, format version 2. Generic keys, in every folder (`kind` is
  "solve", "multiphase" or "simulate"): `format` ("spacetime-results"), `format_version` (2),
  `kind`, `created` (ISO 8601, UTC), `status` (IPOPT's return status, or the simulation's:
  "completed", "fell", ...), `success`, `duration_s` (the motion's duration), `periodic`
  (whether a periodicity constraint closes the motion onto its start), `period_s` (the duration,
  present only when `periodic`), `gravity` (m/s^2, the model's frame), `nodes` (rows of the
  trajectory), `initial_state` {q (rad), v (rad/s)} (the first row of the trajectory),
  `problem`, `joint_names`, `actuated` (joints with a motor: the columns of tau), `units`,
  `arrays` (name -> shape, unit and columns of each array of trajectory.npz), `versions`
  (spacetime, pinocchio, casadi, numpy, python, and the bridge's compile-time pinocchio and
  casadi), `command` (the command line, or null), `model` (what the motion was computed with, so
  that views can rebuild it: `urdf` (the URDF text), `source` (its file, or "<urdf string>"),
  `root`, `package_dirs` (where `package://` meshes are looked up), `mimic`) and `system` (the
  problem's system, `spacetime.problem.system`, as it records itself: {type (its class), ...},
  or null without one; `results_model` rebuilds it).
  A solve adds `iterations`, `solve_time_s`, `build_time_s`, `objective`, `max_abs_torque` (the
  largest |tau| at the nodes where Newton's laws hold: N m, N when every actuated joint is
  prismatic, see `units`), `max_constraint_violation`, `violations` (the first ones,
  each {module, node, row, value, lower, upper}), `dt_s` (the time increment; on an uneven mesh
  the mean one, duration / (nodes - 1)), `dynamics_nodes`, `discretisation_error` (each interval
  re-integrated from its first node with the solved torques, see `spacetime.transcriptions.discretisation`:
  {max_q_rad, max_v_rad_s, q_rad and v_rad_s per interval, intervals [first node, last node]},
  or null when not computed), `ipopt` (the options in effect) and `problem_file` (path, sha256,
  text and overrides of the file it came from, or null), `contact_forces` (per contact frame:
  axes "xz" or "xyz" and N, one row per node; empty without contacts).
  A multiphase solve (`kind` "multiphase", `multiphase_results`) has the solve's keys for the
  whole motion (`objective` the sum, `duration_s` the total duration, `initial_state` the first
  phase's), `periodic`, and `phases`: per phase {name, rows [first, end) of the trajectory,
  start_s, duration_s, objective, max_abs_torque, max_constraint_violation, violations, dt_s,
  dynamics_nodes (within the phase), discretisation_error, model and system (the phase's, as
  above; `phase_models` rebuilds them)}; `contact_forces` over all phases, null where a frame is
  not held. Its trajectory is the phases' nodes one after the other, t continuing from phase to
  phase (a phase's last row and the next one's first are the instants just before and after a
  transition, at the same t); `Results.phase(name)` gives one phase's rows.
  A walker's fields, only in folders of a problem whose system is a `spacetime.walking.Walker`
  (and in every simulation), are listed in `spacetime.walking.results`: `step_length_m`,
  `slope_rad`, `floquet_multipliers`, `stable`, `limit_cycle`, per phase `step_length_m` and
  `slope_rad`, and a simulation's `steps`, `heel_strikes`, ....
  Non-finite numbers are written as null.
- `trajectory.npz` (numpy, no pickles): `t` (n,) s from the first node; `q` (n, nq) rad;
  `v` (n, nv) rad/s; `a` (n, nv) rad/s^2; `tau` (n, len(actuated)) N m; a translation's columns
  in m, m/s, m/s^2 and N, a quaternion's unitless ("1"): `arrays.NAME.column_units` gives each
  column's unit, `arrays.NAME.unit` and `units.NAME` the array's ("N or N m" for a mix). Rows are the nodes (a
  solve) or the samples of one step (a simulation). In a solve's first and last rows (where no
  dynamics is imposed) tau is extrapolated from its neighbours.
  With force elements (`Problem.forces`) a solve's folder also has `x` (n, states), the elements'
  states, and `u` (n, controls), their controls, each column named by its state or control
  (`arrays.x.columns`: "motor/activation", ...), unit "1" (activations and excitations are
  unitless); folders without elements have neither, and readers take their absence as none.
- `trajectory.csv`: the same numbers, one row per node, a header naming each column with its
  unit (`t (s)`, `q[hip_joint] (rad)`, `tau[hip_joint] (N m)`, `tau[slider] (N)`, ...,
  `x[motor/activation] (1)`, `u[motor/excitation] (1)`).

Version 1 folders (spacetime 0.1) are read as they are: they hold every walking key (null
without a walker), `period_s` for the duration, and the walker inside `model` (`model.walker`).

Writes are atomic: the files go into a hidden temporary sibling folder, which is renamed into
place once complete, so a folder under the final name is always whole. An existing folder is
refused unless `overwrite=True`, and even then only an empty folder or a spacetime results folder
(`spacetime.io.folders`) is replaced.
"""

from __future__ import annotations

import csv
import importlib
import json
import math
import pathlib
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from spacetime import _deprecated, _files
from spacetime.errors import ResultsError
from spacetime.io.folders import FILES, FORMAT, check_output_folder
from spacetime.io.schema import check_types

FORMAT_VERSION = 2
READABLE_VERSIONS = (1, 2)
ARRAYS = {"t": "s", "q": "rad", "v": "rad/s", "a": "rad/s^2", "tau": "N m"}
ELEMENT_ARRAYS = {"x": "1", "u": "1"}  # force elements' states and controls, only in folders that have them
# The units of result.json's generic numbers; a system adds its own (spacetime.walking.results.UNITS).
UNITS = {"t": "s", "q": "rad", "v": "rad/s", "a": "rad/s^2", "tau": "N m", "duration_s": "s", "period_s": "s",
         "gravity": "m/s^2", "max_abs_torque": "N m", "solve_time_s": "s", "build_time_s": "s", "dt_s": "s"}
# Every folder of version 2; a walker's keys (spacetime.walking.results.REQUIRED_KEYS) only in its folders.
REQUIRED_KEYS = ("format", "format_version", "kind", "status", "success", "duration_s", "periodic", "nodes",
                 "initial_state", "problem", "joint_names", "actuated", "units", "arrays", "versions", "command",
                 "model", "system")
REQUIRED_SOLVE_KEYS = ("iterations", "solve_time_s", "objective", "max_abs_torque",
                       "max_constraint_violation", "violations", "problem_file", "ipopt")
# What spacetime 0.1 wrote (format version 1), walking keys in every folder.
REQUIRED_KEYS_V1 = ("format", "format_version", "kind", "status", "success", "period_s", "step_length_m",
                    "slope_rad", "gravity", "nodes", "initial_state", "floquet_multipliers", "stable",
                    "limit_cycle", "problem", "joint_names", "actuated", "units", "arrays", "versions",
                    "command")


@dataclass(frozen=True, eq=False)  # eq=False: array fields
class Trajectory:
    """A motion on its time grid; rows are instants. Units as in `ARRAYS`."""

    t: np.ndarray  # (n,)
    q: np.ndarray  # (n, nq)
    v: np.ndarray  # (n, nv)
    a: np.ndarray  # (n, nv)
    tau: np.ndarray  # (n, len(actuated))
    joint_names: list[str]
    actuated: list[str]
    # The unit of each column of q, v, a and tau (`column_units`, from `Model.units`); None: those
    # of ARRAYS, for folders written before the units followed the joint types.
    units: dict[str, list[str]] | None = None
    # Force elements' states (n, len(state_names)) and controls (n, len(control_names)); None without
    x: np.ndarray | None = None
    u: np.ndarray | None = None
    state_names: list[str] = field(default_factory=list)
    control_names: list[str] = field(default_factory=list)

    def __post_init__(self):
        n = np.shape(self.t)[0] if np.ndim(self.t) == 1 else None
        for name in ARRAYS:
            value = getattr(self, name)
            if n is None or np.ndim(value) != (1 if name == "t" else 2) or np.shape(value)[0] != n:
                raise ResultsError(f"trajectory: {name} has shape {np.shape(value)}; t must be (n,) and "
                                   "q, v, a, tau (n, columns)")
        if self.tau.shape[1] != len(self.actuated):
            raise ResultsError(f"trajectory: tau has {self.tau.shape[1]} columns for {len(self.actuated)} "
                               "actuated joints")
        for name, names in (("x", self.state_names), ("u", self.control_names)):
            value = getattr(self, name)
            if value is not None and np.shape(value) != (n, len(names)):
                raise ResultsError(f"trajectory: {name} has shape {np.shape(value)}, expected ({n}, {len(names)}): "
                                   f"one column per force-element {'state' if name == 'x' else 'control'}")

    @property
    def elements(self) -> dict[str, np.ndarray]:
        """The force elements' arrays this trajectory has: x and u, or none."""
        return {name: getattr(self, name) for name in ELEMENT_ARRAYS if getattr(self, name) is not None}

    @property
    def states(self) -> dict[str, np.ndarray]:
        """Each force-element state by name, (n,); empty without elements."""
        return {} if self.x is None else {name: self.x[:, i] for i, name in enumerate(self.state_names)}

    @property
    def controls(self) -> dict[str, np.ndarray]:
        """Each force-element control by name, (n,); empty without elements."""
        return {} if self.u is None else {name: self.u[:, i] for i, name in enumerate(self.control_names)}

    @property
    def columns(self) -> dict[str, list[str]]:
        """The column names of each two-dimensional array. A floating base's several entries (a
        free-flyer's 7 in q and 6 in v, planar-xz's 3) are its joint's name with an index:
        root_joint[0], root_joint[1], ..."""
        joints = list(self.joint_names)

        def entries(width: int) -> list[str]:
            extra = width - len(joints)
            if extra <= 0 or not joints:
                return joints
            return [f"{joints[0]}[{i}]" for i in range(extra + 1)] + joints[1:]

        return {"q": entries(self.q.shape[1]), "v": entries(self.v.shape[1]), "a": entries(self.a.shape[1]),
                "tau": list(self.actuated)}

    @property
    def column_units(self) -> dict[str, list[str]]:
        """The unit of each column of q, v, a and tau: a prismatic joint's in m, m/s, m/s^2 and N, a
        revolute joint's in rad, rad/s, rad/s^2 and N m (see `Model.units`)."""
        widths = {name: getattr(self, name).shape[1] for name in ("q", "v", "a", "tau")}
        given = self.units or {}
        return {name: (list(given[name]) if name in given and len(given[name]) == width else [ARRAYS[name]] * width)
                for name, width in widths.items()}


@dataclass(frozen=True, eq=False)
class Results:
    """A results folder read back: `metadata` is result.json, `trajectory` the arrays."""

    folder: pathlib.Path
    metadata: dict[str, Any]
    trajectory: Trajectory

    def __getitem__(self, key: str) -> Any:
        return self.metadata[key]

    def phase(self, name: str) -> Trajectory:
        """The rows of one phase of a multiphase results folder."""
        phases = self.metadata.get("phases") or []
        for phase in phases:
            if phase["name"] == name:
                first, end = phase["rows"]
                rows = slice(first, end)
                whole = self.trajectory
                return Trajectory(t=whole.t[rows], q=whole.q[rows], v=whole.v[rows],
                                  a=whole.a[rows], tau=whole.tau[rows],
                                  joint_names=whole.joint_names, actuated=whole.actuated,
                                  units=whole.units, x=None if whole.x is None else whole.x[rows],
                                  u=None if whole.u is None else whole.u[rows], state_names=whole.state_names,
                                  control_names=whole.control_names)
        raise ResultsError(f"{self.folder}: no phase '{name}'; phases: "
                           f"{', '.join(p['name'] for p in phases) or 'none (not a multiphase result)'}")

    t = property(lambda self: self.trajectory.t, doc="(n,) s")
    q = property(lambda self: self.trajectory.q, doc="(n, nq) rad")
    v = property(lambda self: self.trajectory.v, doc="(n, nv) rad/s")
    a = property(lambda self: self.trajectory.a, doc="(n, nv) rad/s^2")
    tau = property(lambda self: self.trajectory.tau, doc="(n, len(actuated)) N m")
    states = property(lambda self: self.trajectory.states, doc="force-element states by name, (n,) each")
    controls = property(lambda self: self.trajectory.controls, doc="force-element controls by name, (n,) each")

    @property
    def version(self) -> int:
        """The format version the folder was written in (1: spacetime 0.1)."""
        return self.metadata["format_version"]

    @property
    def floquet_multipliers(self) -> np.ndarray | None:
        """A walker's Floquet multipliers as complex numbers, largest magnitude first (None without
        a limit cycle, and in folders of problems without a walker)."""
        pairs = self.metadata.get("floquet_multipliers")
        return None if pairs is None else np.array([complex(re, im) for re, im in pairs])


# --- writing ------------------------------------------------------------------------------------
def write_results(folder: str | pathlib.Path, metadata: dict[str, Any], trajectory: Trajectory, *,
                  overwrite: bool = False) -> pathlib.Path:
    """Write a results folder atomically and return its path; see the module docstring for the format."""
    folder = pathlib.Path(folder)
    check_output_folder(folder, overwrite)
    metadata = dict(metadata)
    metadata["format"], metadata["format_version"] = FORMAT, FORMAT_VERSION
    metadata["nodes"] = int(trajectory.t.shape[0])
    metadata["joint_names"] = list(trajectory.joint_names)
    metadata["actuated"] = list(trajectory.actuated)
    units = trajectory.column_units
    metadata["arrays"] = {name: {"shape": list(getattr(trajectory, name).shape), "unit": array_unit(name, units),
                                 **({"columns": trajectory.columns[name], "column_units": units[name]}
                                    if name != "t" else {})}
                          for name in ARRAYS}
    for name, names in (("x", trajectory.state_names), ("u", trajectory.control_names)):
        if getattr(trajectory, name) is not None:
            metadata["arrays"][name] = {"shape": list(getattr(trajectory, name).shape), "unit": ELEMENT_ARRAYS[name],
                                        "columns": list(names), "column_units": [ELEMENT_ARRAYS[name]] * len(names)}
    if metadata.get("units") is None:
        metadata["units"] = units_of(metadata)
    metadata["units"] = {**metadata["units"], **{name: array_unit(name, units) for name in ("q", "v", "a", "tau")}}
    if "max_abs_torque" in metadata["units"]:
        metadata["units"]["max_abs_torque"] = array_unit("tau", units)
    text = json.dumps(json_ready(metadata), indent=2, allow_nan=False) + "\n"
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        temporary = pathlib.Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=_files.PARTIAL_SUFFIX,
                                                  dir=folder.parent))
    except OSError as exc:
        raise ResultsError(f"{folder}: cannot create the results folder ({exc})") from None
    try:
        np.savez(temporary / "trajectory.npz", **{name: np.asarray(getattr(trajectory, name), dtype=float)
                                                  for name in ARRAYS},
                 **{name: np.asarray(value, dtype=float) for name, value in trajectory.elements.items()})
        write_csv(temporary / "trajectory.csv", trajectory)
        (temporary / "result.json").write_text(text, encoding="utf-8")  # last: the folder is whole
        _files.ordinary_permissions(temporary, folder=True)
        for name in FILES:
            _files.flush_to_disk(temporary / name)
        check_output_folder(folder, overwrite)
        if folder.exists():
            _files.replace_folder(folder, temporary)
        else:
            temporary.rename(folder)
        _files.flush_to_disk(folder.parent)
    except OSError as exc:
        raise ResultsError(f"{folder}: writing the results failed ({exc}); nothing was written") from None
    finally:
        if temporary.exists():
            shutil.rmtree(temporary, ignore_errors=True)
    return folder


def units_of(metadata: dict[str, Any], units: dict[str, str] = UNITS) -> dict[str, str]:
    """result.json's `units`: those of the arrays, and of the keys of `units` that `metadata` has."""
    return {key: unit for key, unit in units.items() if key in metadata or key in ARRAYS}


def write_file(path: str | pathlib.Path, content: bytes | str) -> pathlib.Path:
    """Write one file of a results folder atomically (`spacetime._files.write_file`)."""
    return _files.write_file(path, content)


def write_csv(path: pathlib.Path, trajectory: Trajectory) -> None:
    """trajectory.csv: one row per instant, a header naming each column with its unit."""
    header = ["t (s)"]
    blocks = [np.asarray(trajectory.t, dtype=float)[:, None]]
    units = trajectory.column_units
    for name in ("q", "v", "a", "tau"):
        header += [f"{name}[{column}] ({unit})" for column, unit in zip(trajectory.columns[name], units[name])]
        blocks.append(np.asarray(getattr(trajectory, name), dtype=float))
    for name, names in (("x", trajectory.state_names), ("u", trajectory.control_names)):
        if getattr(trajectory, name) is not None:
            header += [f"{name}[{column}] ({ELEMENT_ARRAYS[name]})" for column in names]
            blocks.append(np.asarray(getattr(trajectory, name), dtype=float))
    table = np.hstack(blocks)
    with path.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        writer.writerows([repr(float(x)) for x in row] for row in table)


def array_unit(name: str, units: dict[str, list[str]]) -> str:
    """The unit of a whole array: its columns' when they share one, else each distinct one, as
    "N or N m" (a prismatic and a revolute joint; `column_units` says which is which)."""
    if name == "t":
        return ARRAYS["t"]
    distinct = sorted(set(units[name]))
    return distinct[0] if len(distinct) == 1 else (ARRAYS[name] if not distinct else " or ".join(distinct))


def stored_units(metadata: dict[str, Any]) -> dict[str, list[str]] | None:
    """The column units result.json records (None for folders written before it did)."""
    arrays = metadata.get("arrays")
    if not isinstance(arrays, dict):
        return None
    units = {name: record.get("column_units") for name, record in arrays.items()
             if name in ("q", "v", "a", "tau") and isinstance(record, dict)}
    if not all(isinstance(value, list) and all(isinstance(u, str) for u in value) for value in units.values()):
        return None
    return units or None


def json_ready(value: Any) -> Any:
    """Plain JSON types; numpy scalars and arrays converted, non-finite floats as null."""
    if isinstance(value, dict):
        return {str(key): json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(item) for item in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, complex):
        return [json_ready(value.real), json_ready(value.imag)]
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, pathlib.Path):
        return str(value)
    return str(value)


# --- reading ------------------------------------------------------------------------------------
def load_results(folder: str | pathlib.Path) -> Results:
    """Read a results folder; ResultsError if it is missing, incomplete or not of this format."""
    folder = pathlib.Path(folder)
    if not folder.is_dir():
        retired = sorted(folder.parent.glob(f".{folder.name}.*.old")) if folder.parent.is_dir() else []
        if retired:
            raise ResultsError(f"{folder}: no such results folder; a replacement of it was interrupted, and the "
                               f"earlier results are in {retired[-1]}")
        raise ResultsError(f"{folder}: no such results folder")
    missing = [name for name in FILES if not (folder / name).is_file()]
    if missing:
        raise ResultsError(f"{folder}: incomplete results folder, missing {', '.join(missing)} "
                           f"(a results folder has {', '.join(FILES)})")
    try:
        metadata = json.loads((folder / "result.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultsError(f"{folder}/result.json: not readable JSON ({exc})") from None
    if not isinstance(metadata, dict) or metadata.get("format") != FORMAT:
        raise ResultsError(f"{folder}/result.json: not a spacetime results file (format "
                           f"{metadata.get('format') if isinstance(metadata, dict) else None!r}, "
                           f"expected {FORMAT!r})")
    version = metadata.get("format_version")
    if version not in READABLE_VERSIONS or isinstance(version, bool):
        raise ResultsError(f"{folder}/result.json: format_version {version!r}; this spacetime reads versions "
                           f"{', '.join(map(str, READABLE_VERSIONS))}")
    required = ((REQUIRED_KEYS_V1 if version == 1 else REQUIRED_KEYS)
                + {"solve": REQUIRED_SOLVE_KEYS,
                   "multiphase": REQUIRED_SOLVE_KEYS + ("phases", "periodic")}.get(metadata.get("kind"), ()))
    absent = [key for key in required if key not in metadata]
    if absent:
        raise ResultsError(f"{folder}/result.json: incomplete, missing {', '.join(absent)}")
    check_types(metadata, where=f"{folder}/result.json")
    try:
        with np.load(folder / "trajectory.npz", allow_pickle=False) as stored:
            arrays = {name: stored[name] for name in ARRAYS}
            arrays.update({name: stored[name] for name in ELEMENT_ARRAYS if name in stored.files})
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise ResultsError(f"{folder}/trajectory.npz: incomplete or unreadable ({exc}); it needs "
                           f"arrays {', '.join(ARRAYS)}") from None
    element_names = {}
    for name, key in (("x", "state_names"), ("u", "control_names")):
        if name in arrays:
            record = (metadata.get("arrays") or {}).get(name)
            columns = record.get("columns") if isinstance(record, dict) else None
            if not (isinstance(columns, list) and all(isinstance(c, str) for c in columns)):
                raise ResultsError(f"{folder}/result.json: arrays.{name}.columns must list the force elements' "
                                   f"{'states' if name == 'x' else 'controls'} of trajectory.npz's {name}")
            element_names[key] = columns
    try:
        trajectory = Trajectory(**arrays, joint_names=list(metadata["joint_names"]),
                                actuated=list(metadata["actuated"]), units=stored_units(metadata), **element_names)
    except ResultsError as exc:
        raise ResultsError(f"{folder}/trajectory.npz: {exc}") from None
    if trajectory.t.shape[0] != metadata["nodes"]:
        raise ResultsError(f"{folder}: trajectory.npz has {trajectory.t.shape[0]} rows but result.json says "
                           f"nodes = {metadata['nodes']}")
    return Results(folder=folder, metadata=metadata, trajectory=trajectory)

# Names this module had before the format was split into io/ files, one job each; read from their
# new modules (not imported here: those modules import this one).
MOVED = {
    "spacetime.io.metadata": ("VIOLATIONS_KEPT", "column_units", "multiphase_results", "solution_results",
                              "spacetime_version", "versions"),
    "spacetime.io.summaries": ("actuation_summary", "force_words"),
    "spacetime.io.models": ("model_record", "phase_models", "results_model"),
    "spacetime.io.folders": ("PLOTS_FOLDER", "PRODUCTS", "foreign_files"),
    "spacetime.io.schema": ("METADATA_TYPES",),
    "spacetime._files": ("NAME_RESERVE", "check_destination"),
}
_HOME = {name: module for module, names in MOVED.items() for name in names}


def __getattr__(name: str):
    home = _HOME.get(name)
    if home is None:
        moved = _deprecated.moved_out(__name__, name)  # a walker's, in spacetime.walking.results now
        if moved is None:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        return moved
    return getattr(importlib.import_module(home), name)
