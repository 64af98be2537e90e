"""Results folders: what a solve or a simulation found, in files that outlive the Python session.

A results folder holds three files, written together or not at all:

- `result.json`: the metadata. Common to both kinds (`kind` is "solve" or "simulate"):
  `format` ("spacetime-results"), `format_version` (1), `kind`, `created` (ISO 8601, UTC),
  `status` (IPOPT's return status, or the simulation's: "completed", "fell", ...), `success`,
  `period_s` (heel strike to heel strike), `step_length_m` (along the slope, stance foot to the
  landing swing foot), `slope_rad`, `gravity` (m/s^2, slope frame: x down the slope, z normal),
  `duration_s` (the motion's duration; `period_s` is the same number, a period only when
  `periodic`, which says whether a periodicity constraint closes the motion),
  `nodes` (rows of the trajectory), `initial_state` {q (rad), v (rad/s)} just after heel strike
  (the first row of the trajectory), `floquet_multipliers` (of the passive limit cycle found by
  Newton shooting from `initial_state`: [real, imag] pairs, largest magnitude first; null when no
  cycle was found), `stable` (all multipliers inside the unit circle; null without a cycle),
  `limit_cycle` {found, searched (false when the search did not fit: no walker, a failed solve,
  a motion that is not periodic, or an actuated gait, whose torques are PASSIVE_TORQUE or more;
  `reason` says which), reason (why not, or null), period_s, step_length_m, initial_state,
  distance_from_initial_state (max |x* - x0|, rad and rad/s: how far the passive gait is from
  this one), residual, iterations}, `problem`, `joint_names`, `actuated` (joints with a motor: the
  columns of tau), `units`, `arrays` (name -> shape, unit and columns of each array of
  trajectory.npz), `versions` (spacetime, pinocchio, casadi, numpy, python, and the bridge's
  compile-time pinocchio and casadi), `command` (the command line, or null), `model` (what the
  motion was computed with, so that views can rebuild it: `urdf` (the URDF text), `source` (its
  file, or "<urdf string>"), `root`, `package_dirs` (where `package://` meshes are looked up),
  `walker` ({stance_foot, swing_foot, slope_rad, relabel}, or null); `results_model` rebuilds it).
  A solve adds `iterations`, `solve_time_s`, `build_time_s`, `objective`, `max_abs_torque` (the
  largest |tau| at the nodes where Newton's laws hold: N m, N when every actuated joint is
  prismatic, see `units`), `max_constraint_violation`, `violations` (the first ones,
  each {module, node, row, value, lower, upper}), `dt_s` (the time increment; on an uneven mesh
  the mean one, duration / (nodes - 1)), `dynamics_nodes`, `discretisation_error` (each interval
  re-integrated from its first node with the solved torques, see `spacetime.transcriptions.discretisation`:
  {max_q_rad, max_v_rad_s, q_rad and v_rad_s per interval, intervals [first node, last node]},
  or null when not computed), `ipopt` (the options in effect) and `problem_file` (path, sha256,
  text and overrides of the file it came from, or null), `contact_forces` (per contact frame:
  axes "xz" or "xyz" and N, one row per node; empty without contacts). A simulation adds `steps`
  (asked for), `steps_taken`, `message`, `simulation_initial_state`,
  `heel_strikes` (per step: period_s, step_length_m, q and v just after the strike) and
  `trajectory_source` (which step the trajectory is). Non-finite numbers are written as null.
  A multiphase solve (`kind` "multiphase", `multiphase_results`) has the solve's keys for the
  whole motion (`objective` the sum, `period_s` the total duration, `step_length_m` the sum of the
  steps, or null without walkers; `initial_state` the first phase's; `floquet_multipliers` and
  `stable` those of the periodic stride's return map, `limit_cycle` its record with `kind`
  "passive" or "open-loop torque replay", `periods_s` and `step_lengths_m` per step, or the
  reason there is none; see `spacetime.walking.limit_cycle.stride_stability`), `periodic`, and `phases`: per phase {name, rows
  [first, end) of the trajectory, start_s, period_s, step_length_m, objective, max_abs_torque,
  max_constraint_violation, violations, dt_s, dynamics_nodes (within the phase),
  discretisation_error, slope_rad, model (the phase's walker, as `model`; null without one:
  `phase_models` rebuilds them)}; `contact_forces` over all phases, null where a frame is not held. Its trajectory is the phases' nodes one after the other, t
  continuing from phase to phase (a phase's last row and the next one's first are the instants
  just before and after a transition, at the same t); `Results.phase(name)` gives one phase's rows.
- `trajectory.npz` (numpy, no pickles): `t` (n,) s from the first heel strike; `q` (n, nq) rad;
  `v` (n, nv) rad/s; `a` (n, nv) rad/s^2; `tau` (n, len(actuated)) N m; a translation's columns
  in m, m/s, m/s^2 and N, a quaternion's unitless ("1"): `arrays.NAME.column_units` gives each
  column's unit, `arrays.NAME.unit` and `units.NAME` the array's ("N or N m" for a mix). Rows are the nodes (a
  solve) or the samples of one step (a simulation). In a solve's first and last rows (the impact
  instants, where no dynamics is imposed) tau is extrapolated from its neighbours.
- `trajectory.csv`: the same numbers, one row per node, a header naming each column with its
  unit (`t (s)`, `q[hip_joint] (rad)`, `tau[hip_joint] (N m)`, `tau[slider] (N)`, ...).

Writes are atomic: the files go into a hidden temporary sibling folder, which is renamed into
place once complete, so a folder under the final name is always whole. An existing folder is
refused unless `overwrite=True`, and even then only an empty folder or a spacetime results folder
(its result.json has the format and a version, and it holds only what spacetime writes: FILES,
PRODUCTS and plots/, see `foreign_files`) is replaced; anything else is refused, naming the files
that are not spacetime's.
"""

from __future__ import annotations

import contextlib
import csv
import ctypes
import datetime
import errno
import json
import math
import os
import pathlib
import platform
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from typing import Any

import numpy as np

from spacetime.errors import ResultsError, SpacetimeError

FORMAT = "spacetime-results"
FORMAT_VERSION = 1
FILES = ("result.json", "trajectory.npz", "trajectory.csv")
ARRAYS = {"t": "s", "q": "rad", "v": "rad/s", "a": "rad/s^2", "tau": "N m"}
UNITS = {"t": "s", "q": "rad", "v": "rad/s", "a": "rad/s^2", "tau": "N m", "period_s": "s",
         "step_length_m": "m", "slope_rad": "rad", "gravity": "m/s^2",
         "max_abs_torque": "N m", "solve_time_s": "s", "build_time_s": "s", "dt_s": "s"}
REQUIRED_KEYS = ("format", "format_version", "kind", "status", "success", "period_s", "step_length_m",
                 "slope_rad", "gravity", "nodes", "initial_state", "floquet_multipliers", "stable",
                 "limit_cycle", "problem", "joint_names", "actuated", "units", "arrays", "versions",
                 "command")
REQUIRED_SOLVE_KEYS = ("iterations", "solve_time_s", "objective", "max_abs_torque",
                       "max_constraint_violation", "violations", "problem_file", "ipopt")
VIOLATIONS_KEPT = 20
CYCLE_SAMPLES = 201  # samples of a simulated step written as the trajectory: 3.7 ms apart at 0.73 s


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
                return Trajectory(t=self.trajectory.t[rows], q=self.trajectory.q[rows], v=self.trajectory.v[rows],
                                  a=self.trajectory.a[rows], tau=self.trajectory.tau[rows],
                                  joint_names=self.trajectory.joint_names, actuated=self.trajectory.actuated,
                                  units=self.trajectory.units)
        raise ResultsError(f"{self.folder}: no phase '{name}'; phases: "
                           f"{', '.join(p['name'] for p in phases) or 'none (not a multiphase result)'}")

    t = property(lambda self: self.trajectory.t, doc="(n,) s")
    q = property(lambda self: self.trajectory.q, doc="(n, nq) rad")
    v = property(lambda self: self.trajectory.v, doc="(n, nv) rad/s")
    a = property(lambda self: self.trajectory.a, doc="(n, nv) rad/s^2")
    tau = property(lambda self: self.trajectory.tau, doc="(n, len(actuated)) N m")

    @property
    def floquet_multipliers(self) -> np.ndarray | None:
        """The multipliers as complex numbers, largest magnitude first (None without a limit cycle)."""
        pairs = self.metadata["floquet_multipliers"]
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
    metadata["arrays"] = {name: {"shape": list(getattr(trajectory, name).shape), "unit": _array_unit(name, units),
                                 **({"columns": trajectory.columns[name], "column_units": units[name]}
                                    if name != "t" else {})}
                          for name in ARRAYS}
    if metadata.get("units") is None:
        metadata["units"] = UNITS
    metadata["units"] = {**metadata["units"], **{name: _array_unit(name, units) for name in ("q", "v", "a", "tau")}}
    if "max_abs_torque" in metadata["units"]:
        metadata["units"]["max_abs_torque"] = _array_unit("tau", units)
    text = json.dumps(_json_ready(metadata), indent=2, allow_nan=False) + "\n"
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        temporary = pathlib.Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".partial",
                                                  dir=folder.parent))
    except OSError as exc:
        raise ResultsError(f"{folder}: cannot create the results folder ({exc})") from None
    try:
        np.savez(temporary / "trajectory.npz", **{name: np.asarray(getattr(trajectory, name), dtype=float)
                                                  for name in ARRAYS})
        _write_csv(temporary / "trajectory.csv", trajectory)
        (temporary / "result.json").write_text(text, encoding="utf-8")  # last: the folder is whole
        umask = os.umask(0)
        os.umask(umask)
        temporary.chmod(0o777 & ~umask)  # mkdtemp makes it private; results are ordinary files
        for name in FILES:
            _flush_to_disk(temporary / name)
        check_output_folder(folder, overwrite)
        if folder.exists():
            _replace_folder(folder, temporary)
        else:
            temporary.rename(folder)
        _flush_to_disk(folder.parent)
    except OSError as exc:
        raise ResultsError(f"{folder}: writing the results failed ({exc}); nothing was written") from None
    finally:
        if temporary.exists():
            shutil.rmtree(temporary, ignore_errors=True)
    return folder


def _flush_to_disk(path: pathlib.Path) -> None:
    """fsync a file or folder, so that a crash of the machine (not only of the process) after the
    rename cannot leave a complete-looking folder with empty files."""
    descriptor = os.open(path, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def _exchange(a: pathlib.Path, b: pathlib.Path) -> bool:
    """Swap two paths in one atomic step (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_cwd, rename_exchange = -100, 2
    if renameat2(at_cwd, os.fsencode(a), at_cwd, os.fsencode(b), rename_exchange) == 0:
        return True
    if ctypes.get_errno() in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False  # this file system cannot exchange
    raise OSError(ctypes.get_errno(), os.strerror(ctypes.get_errno()), str(a))


def _replace_folder(folder: pathlib.Path, replacement: pathlib.Path) -> None:
    """Put `replacement` in the place of the existing `folder`, removing the old one.

    With an atomic exchange, a process killed at any instant leaves the old complete folder or the
    new complete one under the name. Without it, there is an instant between two renames when the
    name is free and the old results wait under a hidden `.NAME.*.old` name (load_results says so).
    """
    if _exchange(replacement, folder):
        shutil.rmtree(replacement, ignore_errors=True)
        return
    retired = folder.with_name(f".{folder.name}.{replacement.name}.old")
    folder.rename(retired)
    try:
        replacement.rename(folder)
    except OSError:
        retired.rename(folder)  # put the earlier results back
        raise
    shutil.rmtree(retired, ignore_errors=True)


def write_file(path: str | pathlib.Path, content: bytes | str) -> pathlib.Path:
    """Write one file of a results folder under a temporary name, then rename it: never half-written."""
    path = pathlib.Path(path)
    data = content.encode("utf-8") if isinstance(content, str) else content
    try:
        descriptor, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    except OSError as exc:
        raise ResultsError(f"{path}: cannot be written ({exc})") from None
    try:
        with os.fdopen(descriptor, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())  # as the results files: whole on disk before the rename
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # mkstemp makes it private; results are ordinary files
        os.replace(temporary, path)
    except OSError as exc:
        raise ResultsError(f"{path}: writing failed ({exc}); nothing was written") from None
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
    return path


# What spacetime writes into a results folder: FILES (write_results), then the products made from
# them (spacetime.io.export.MOTION_FILE, spacetime.views.report.REPORT, plots/NAME.png for NAME in
# spacetime.views.plots.PLOTS), and, if a write was cut short, write_file's hidden `.NAME.*.partial`.
PRODUCTS = ("trajectory.mot", "report.html")
PLOTS_FOLDER = "plots"
# The longest names spacetime makes beside a results folder NAME are its checkpoint's temporary
# file `.NAME.checkpoint.npz.XXXXXXXX.tmp` (29 bytes more) and its own `.NAME.XXXXXXXX.partial` (18).
NAME_RESERVE = 29


def _partial(name: str) -> bool:
    return name.startswith(".") and name.endswith(".partial")


def foreign_files(folder: str | pathlib.Path) -> list[str]:
    """What in `folder` spacetime did not write (names relative to it; a folder ends in "/"):
    everything that is not one of FILES, PRODUCTS, plots/NAME.png of spacetime.views.plots.PLOTS, or a
    hidden partial file of an interrupted write; without a spacetime result.json, everything but
    those. Symbolic links are never spacetime's."""
    from spacetime.views.plots import PLOTS

    def ours(entry: pathlib.Path, names) -> bool:
        return not entry.is_symlink() and entry.is_file() and (entry.name in names or _partial(entry.name))

    folder = pathlib.Path(folder)
    own = FILES + PRODUCTS if _results_header_problem(folder / "result.json") is None else ()
    foreign = []
    for entry in sorted(folder.iterdir()):
        if ours(entry, own):
            continue
        if entry.name == PLOTS_FOLDER and entry.is_dir() and not entry.is_symlink():
            foreign += [f"{PLOTS_FOLDER}/{plot.name}" + ("/" if plot.is_dir() else "")
                        for plot in sorted(entry.iterdir()) if not ours(plot, [f"{name}.png" for name in PLOTS])]
            continue
        foreign.append(entry.name + ("/" if entry.is_dir() and not entry.is_symlink() else ""))
    return foreign


def _named(names: list[str], most: int = 5) -> str:
    shown = ", ".join(names[:most])
    return shown + (f" and {len(names) - most} more" if len(names) > most else "")


def check_output_folder(folder: str | pathlib.Path, overwrite: bool = False) -> None:
    """ResultsError unless `write_results(folder, overwrite=overwrite)` could write there: the
    folder can be created (its parent is a folder or can be made in one, the names fit the file
    system, it is writable), and an existing folder is replaced only with `overwrite` and only if
    it is empty or a spacetime results folder (its result.json has the format and a version, and
    it holds nothing that spacetime does not write: `foreign_files`)."""
    folder = pathlib.Path(folder)
    if not os.path.lexists(folder):  # False too for a name too long or a path under a file
        check_destination(folder)
        return
    if not overwrite:
        raise ResultsError(f"{folder}: already exists; choose another folder, or overwrite it "
                           "(--overwrite, overwrite=True)")
    if folder.is_symlink() or not folder.is_dir():
        raise ResultsError(f"{folder}: exists and is not a folder; refusing to replace it")
    try:
        if not any(folder.iterdir()):
            return
        reason = _results_header_problem(folder / "result.json")
        if reason is not None:
            raise ResultsError(f"{folder}: is not a spacetime results folder ({reason}); refusing to replace it "
                               f"and delete what it holds: {_named(foreign_files(folder))}")
        foreign = foreign_files(folder)
    except OSError as exc:
        raise ResultsError(f"{folder}: cannot be read ({exc.strerror or exc}); refusing to replace it") from None
    if foreign:
        raise ResultsError(f"{folder}: holds files that spacetime did not write: {_named(foreign)}; refusing "
                           "to replace it and delete them (move them out, or choose another folder)")


def _results_header_problem(path: pathlib.Path) -> str | None:
    """Why `path` is not a spacetime result.json (None if it is one: the format and an integer
    version). Only the header is checked: a folder of an older version is still spacetime's."""
    if path.is_symlink() or not path.is_file():
        return "no result.json"
    try:
        metadata = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return "its result.json is not JSON"
    if not isinstance(metadata, dict) or metadata.get("format") != FORMAT:
        return f"its result.json has no format {FORMAT!r}"
    version = metadata.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool):
        return "its result.json has no format_version"
    return None


def check_destination(path: str | pathlib.Path, reserve: int = NAME_RESERVE) -> None:
    """ResultsError unless a new file or folder `path` (and `reserve` bytes more in its name, for
    the temporary names beside it) can be created: the nearest existing ancestor is a writable
    folder, and every name to create fits the file system. Nothing is left behind."""
    path = pathlib.Path(path)
    absolute = pathlib.Path(os.path.abspath(path))
    ancestor, to_create = absolute.parent, [absolute.name]
    while not os.path.lexists(ancestor):
        ancestor, to_create = ancestor.parent, [ancestor.name, *to_create]
    if not ancestor.is_dir():
        raise ResultsError(f"{path}: cannot be created: {ancestor} is {'a file' if ancestor.is_file() else 'not a folder'}")
    try:
        name_max = os.pathconf(ancestor, "PC_NAME_MAX")
        path_max = os.pathconf(ancestor, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    for i, name in enumerate(to_create):
        limit = name_max - (reserve if i == len(to_create) - 1 else 0)
        if len(os.fsencode(name)) > limit:
            raise ResultsError(f"{path}: the name {name[:20]}... is {len(os.fsencode(name))} bytes long; this file "
                               f"system takes at most {limit} here ({name_max} per name, less {reserve} kept for "
                               "the temporary names beside it)" if i == len(to_create) - 1 else
                               f"{path}: the name {name[:20]}... is {len(os.fsencode(name))} bytes long; this "
                               f"file system takes at most {name_max}")
    if len(os.fsencode(str(absolute))) + reserve >= path_max:
        raise ResultsError(f"{path}: the path is {len(os.fsencode(str(absolute)))} bytes long; this file system "
                           f"takes at most {path_max - 1 - reserve} here")
    try:  # the one reliable test of writability (read-only mounts, /proc, permissions, quotas)
        probe = tempfile.mkdtemp(prefix=f".{absolute.name[:40]}.", suffix=".probe", dir=ancestor)
        os.rmdir(probe)
    except OSError as exc:
        raise ResultsError(f"{path}: cannot be created in {ancestor} ({exc.strerror or exc})") from None


def _write_csv(path: pathlib.Path, trajectory: Trajectory) -> None:
    header = ["t (s)"]
    blocks = [np.asarray(trajectory.t, dtype=float)[:, None]]
    units = trajectory.column_units
    for name in ("q", "v", "a", "tau"):
        header += [f"{name}[{column}] ({unit})" for column, unit in zip(trajectory.columns[name], units[name])]
        blocks.append(np.asarray(getattr(trajectory, name), dtype=float))
    table = np.hstack(blocks)
    with path.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        writer.writerows([repr(float(x)) for x in row] for row in table)


def _array_unit(name: str, units: dict[str, list[str]]) -> str:
    """The unit of a whole array: its columns' when they share one, else each distinct one, as
    "N or N m" (a prismatic and a revolute joint; `column_units` says which is which)."""
    if name == "t":
        return ARRAYS["t"]
    distinct = sorted(set(units[name]))
    return distinct[0] if len(distinct) == 1 else (ARRAYS[name] if not distinct else " or ".join(distinct))


def _stored_units(metadata: dict[str, Any]) -> dict[str, list[str]] | None:
    """The column units result.json records (None for folders written before it did)."""
    arrays = metadata.get("arrays")
    if not isinstance(arrays, dict):
        return None
    units = {name: record.get("column_units") for name, record in arrays.items()
             if name in ("q", "v", "a", "tau") and isinstance(record, dict)}
    if not all(isinstance(value, list) and all(isinstance(u, str) for u in value) for value in units.values()):
        return None
    return units or None


def column_units(model, actuated) -> dict[str, list[str]] | None:
    """Trajectory.units for a motion of `model` (a Model or a Walker) with `actuated` joints."""
    if model is None:
        return None
    model = getattr(model, "model", model)
    units = model.units()
    units["tau"] = [units["tau"][model.velocity_index(joint)] for joint in actuated]
    return units


def force_words(tau: np.ndarray, units: list[str], digits: int = 3) -> str:
    """The largest actuation over the columns of tau, by kind: "max |torque| 3.2 N m" (revolute
    joints), "max |force| 12 N" (prismatic), both for a mix; "no actuated joints" without columns."""
    tau = np.asarray(tau, dtype=float).reshape(-1, len(units)) if len(units) else np.zeros((0, 0))
    if not len(units):
        return "no actuated joints"
    words = []
    for unit, name in (("N", "force"), ("N m", "torque")):
        columns = [i for i, u in enumerate(units) if u == unit]
        if columns:
            largest = float(np.abs(tau[:, columns]).max()) if tau.shape[0] else 0.0
            words.append(f"max |{name}| {largest:.{digits}g} {unit}")
    return ", ".join(words)


def actuation_summary(trajectory: Trajectory, dynamics_nodes=None, impacts: bool = False) -> str:
    """The largest actuation the motion needs (`force_words`: N m at revolute joints, N at prismatic
    ones), over every node, saying how the values at nodes without dynamics (the two end nodes of
    finite differences) were had: when they are the impacts of a walker's periodic step
    (`impacts`), they are left out (Newton's laws do not hold across an impact); otherwise
    they are the files' values, extrapolated linearly from the two neighbouring nodes."""
    n = trajectory.t.shape[0]
    nodes = list(range(n)) if dynamics_nodes is None else [int(k) for k in dynamics_nodes]
    ends = [k for k in range(n) if k not in nodes]
    units = trajectory.column_units["tau"]
    if not ends or not units:
        return force_words(trajectory.tau, units)
    if impacts:
        return force_words(trajectory.tau[nodes], units) + " (where Newton's laws hold; the end nodes are impacts)"
    return (force_words(trajectory.tau, units) + " (at the end nodes, where no dynamics is imposed, extrapolated "
            "from their neighbours)")


def _json_ready(value: Any) -> Any:
    """Plain JSON types; numpy scalars and arrays converted, non-finite floats as null."""
    if isinstance(value, dict):
        return {str(key): _json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(item) for item in value]
    if isinstance(value, np.ndarray):
        return _json_ready(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, complex):
        return [_json_ready(value.real), _json_ready(value.imag)]
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, pathlib.Path):
        return str(value)
    return str(value)


# --- the types of result.json's values, checked when it is read ----------------------------------
class _Type:
    """A JSON type to check: `what` says it in a message, `check(value, key, where)` raises."""

    def __init__(self, what: str, test=None, items: _Type | None = None, fields: dict | None = None,
                 required: tuple[str, ...] = ()):
        self.what, self.test, self.items, self.fields, self.required = what, test, items, fields, required

    def check(self, value, key: str, where: str) -> None:
        if self.test is not None and not self.test(value):
            shown = json.dumps(value)
            shown = shown if len(shown) <= 40 else shown[:37] + "..."
            raise ResultsError(f"{where}: {key} is {shown}; expected {self.what}")
        if self.items is not None and isinstance(value, list):
            for i, item in enumerate(value):
                self.items.check(item, f"{key}[{i}]", where)
        if self.items is not None and isinstance(value, dict) and self.fields is None:
            for name, item in value.items():
                self.items.check(item, f"{key}.{name}", where)
        if self.fields is not None and isinstance(value, dict):
            absent = [name for name in self.required if name not in value]
            if absent:
                raise ResultsError(f"{where}: {key} has no {', '.join(absent)}")
            _check_types(value, self.fields, where, prefix=f"{key}.")


def _optional(kind: _Type) -> _Type:
    test = kind.test
    return _Type(f"{kind.what} or null", lambda v: v is None or test(v), kind.items, kind.fields, kind.required)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


_NUMBER = _Type("a number or null", lambda v: v is None or _is_number(v))  # non-finite numbers are null
_INT = _Type("an integer", lambda v: isinstance(v, int) and not isinstance(v, bool))
_BOOL = _Type("true or false", lambda v: isinstance(v, bool))
_STR = _Type("a string", lambda v: isinstance(v, str))
_DICT = _Type("an object", lambda v: isinstance(v, dict))


def _list(items: _Type, what: str = "a list") -> _Type:
    return _Type(what, lambda v: isinstance(v, list), items)


def _record(what: str, required: tuple[str, ...] = (), **fields: _Type) -> _Type:
    return _Type(what, lambda v: isinstance(v, dict), fields=fields, required=required)


_NUMBERS = _list(_NUMBER, "a list of numbers")
_PAIR = _Type("a [real, imaginary] pair", lambda v: isinstance(v, list) and len(v) == 2, _NUMBER)
_STATE = _record("an object {q, v}", q=_NUMBERS, v=_NUMBERS)
# Every key that views, reports and loaders read; keys not listed are not read by spacetime.
METADATA_TYPES: dict[str, _Type] = {
    "kind": _Type("'solve', 'simulate' or 'multiphase'", lambda v: v in ("solve", "simulate", "multiphase")),
    "created": _STR, "status": _optional(_STR), "success": _optional(_BOOL), "message": _optional(_STR),
    "period_s": _NUMBER, "step_length_m": _NUMBER, "slope_rad": _NUMBER, "dt_s": _NUMBER,
    "gravity": _optional(_NUMBERS), "nodes": _INT, "initial_state": _optional(_STATE),
    "simulation_initial_state": _optional(_STATE),
    "floquet_multipliers": _optional(_list(_PAIR, "a list of [real, imaginary] pairs")),
    "stable": _optional(_BOOL),
    "limit_cycle": _optional(_record("an object", found=_BOOL, reason=_optional(_STR), kind=_optional(_STR),
                                     period_s=_NUMBER, step_length_m=_NUMBER, distance_from_initial_state=_NUMBER,
                                     residual=_NUMBER, iterations=_optional(_INT), initial_state=_optional(_STATE),
                                     periods_s=_optional(_NUMBERS), step_lengths_m=_optional(_NUMBERS))),
    "problem": _optional(_STR), "solver": _optional(_STR),
    "joint_names": _list(_STR, "a list of names"), "actuated": _list(_STR, "a list of names"),
    "units": _optional(_Type("an object of unit names", lambda v: isinstance(v, dict), _STR)),
    "arrays": _optional(_DICT), "versions": _optional(_Type("an object of strings", lambda v: isinstance(v, dict), _STR)),
    "command": _optional(_list(_STR, "a list of words")),
    "iterations": _optional(_INT), "solve_time_s": _NUMBER, "build_time_s": _NUMBER, "objective": _NUMBER,
    "max_abs_torque": _NUMBER, "max_constraint_violation": _NUMBER,
    "violations": _optional(_list(_DICT, "a list of objects")), "problem_file": _optional(_DICT),
    "ipopt": _optional(_DICT), "model": _optional(_DICT), "discretisation_error": _optional(_DICT),
    "dynamics_nodes": _optional(_list(_INT, "a list of node indices")),
    "starts": _optional(_list(_DICT, "a list of objects")), "periodic": _optional(_BOOL),
    "steps": _optional(_INT), "steps_taken": _optional(_INT), "trajectory_source": _optional(_STR),
    "heel_strikes": _optional(_list(_record("an object", period_s=_NUMBER, step_length_m=_NUMBER, q=_NUMBERS,
                                            v=_NUMBERS), "a list of objects")),
    "contact_forces": _optional(_Type("an object of frames", lambda v: isinstance(v, dict), _record(
        "an object {axes, N}", axes=_Type("'xz' or 'xyz'", lambda v: v in ("xz", "xyz")),
        N=_list(_NUMBERS, "a list of rows of numbers")))),
    "phases": _optional(_list(_record(
        "an object", ("name", "rows"), name=_STR, rows=_Type("[first, end] row indices", lambda v: isinstance(v, list) and len(v) == 2
                                           and all(isinstance(i, int) and not isinstance(i, bool) for i in v)),
        start_s=_NUMBER, period_s=_NUMBER, step_length_m=_NUMBER, objective=_NUMBER, max_abs_torque=_NUMBER,
        max_constraint_violation=_NUMBER, dt_s=_NUMBER, slope_rad=_NUMBER, model=_optional(_DICT),
        violations=_optional(_list(_DICT, "a list of objects")), discretisation_error=_optional(_DICT),
        dynamics_nodes=_optional(_list(_INT, "a list of node indices"))), "a list of phases")),
}


def _check_types(values: dict, types: dict[str, _Type], where: str, prefix: str = "") -> None:
    """ResultsError naming the file and the key of the first value in `values` of the wrong type."""
    for key, kind in types.items():
        if key in values:
            kind.check(values[key], prefix + key, where)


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
    if metadata.get("format_version") != FORMAT_VERSION:
        raise ResultsError(f"{folder}/result.json: format_version {metadata.get('format_version')!r}; this "
                           f"spacetime reads version {FORMAT_VERSION}")
    required = REQUIRED_KEYS + {"solve": REQUIRED_SOLVE_KEYS,
                                "multiphase": REQUIRED_SOLVE_KEYS + ("phases", "periodic")}.get(metadata.get("kind"), ())
    absent = [key for key in required if key not in metadata]
    if absent:
        raise ResultsError(f"{folder}/result.json: incomplete, missing {', '.join(absent)}")
    _check_types(metadata, METADATA_TYPES, f"{folder}/result.json")
    try:
        with np.load(folder / "trajectory.npz", allow_pickle=False) as stored:
            arrays = {name: stored[name] for name in ARRAYS}
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise ResultsError(f"{folder}/trajectory.npz: incomplete or unreadable ({exc}); it needs "
                           f"arrays {', '.join(ARRAYS)}") from None
    try:
        trajectory = Trajectory(**arrays, joint_names=list(metadata["joint_names"]),
                                actuated=list(metadata["actuated"]), units=_stored_units(metadata))
    except ResultsError as exc:
        raise ResultsError(f"{folder}/trajectory.npz: {exc}") from None
    if trajectory.t.shape[0] != metadata["nodes"]:
        raise ResultsError(f"{folder}: trajectory.npz has {trajectory.t.shape[0]} rows but result.json says "
                           f"nodes = {metadata['nodes']}")
    return Results(folder=folder, metadata=metadata, trajectory=trajectory)


# --- what goes into a folder ---------------------------------------------------------------------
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


def _state(q, v) -> dict[str, list[float]]:
    return {"q": np.asarray(q, dtype=float).ravel().tolist(), "v": np.asarray(v, dtype=float).ravel().tolist()}


def _multipliers(values: np.ndarray) -> list[list[float]]:
    return [[float(z.real), float(z.imag)] for z in np.asarray(values, dtype=complex)]


def limit_cycle_summary(walker, q0, v0) -> dict[str, Any]:
    """The passive limit cycle nearest (q0, v0), or why there is none, as result.json records it."""
    from spacetime.walking.limit_cycle import find_limit_cycle

    try:
        cycle = find_limit_cycle(walker, q0, v0)
    except SpacetimeError as exc:
        return {"found": False, "reason": str(exc), "cycle": None}
    x0 = np.concatenate([np.ravel(q0), np.ravel(v0)])
    distance = float(np.abs(np.concatenate([cycle.q, cycle.v]) - x0).max())
    return {"found": True, "reason": None, "period_s": cycle.period, "step_length_m": cycle.step_length,
            "initial_state": _state(cycle.q, cycle.v), "distance_from_initial_state": distance,
            "residual": cycle.residual, "iterations": cycle.iterations,
            "floquet_multipliers": _multipliers(cycle.floquet_multipliers), "stable": cycle.stable,
            "cycle": cycle}


def _cycle_fields(summary: dict[str, Any]) -> dict[str, Any]:
    """floquet_multipliers, stable and limit_cycle for result.json, from `limit_cycle_summary`."""
    record = {key: value for key, value in summary.items() if key not in ("cycle", "floquet_multipliers", "stable")}
    return {"floquet_multipliers": summary.get("floquet_multipliers"), "stable": summary.get("stable"),
            "limit_cycle": record}


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def model_record(model=None, walker=None) -> dict[str, Any] | None:
    """result.json's `model`: enough to rebuild the Model or Walker (`results_model`)."""
    if walker is not None:
        model = walker.model
    if model is None or model.urdf is None:
        return None
    record = {"urdf": model.urdf, "source": model.source, "root": _root_name(model),
              "package_dirs": [str(folder) for folder in model.package_dirs], "walker": None,
              "mimic": bool(model.mimic_joints)}  # whether its mimic joints follow (Model.from_urdf)
    if walker is not None:
        record["walker"] = {"stance_foot": walker.stance_foot, "swing_foot": walker.swing_foot,
                            "slope_rad": walker.slope, "relabel": np.asarray(walker.relabel).tolist()}
    return record


def _root_name(model) -> str:
    """The `root` choice (spacetime.model.model.ROOTS) a Model was loaded with, from its first joint."""
    if "root_joint" not in model.joint_names:
        return "fixed"
    kind = model.pinocchio.joints[model.joint_id("root_joint")].shortname()
    return {"JointModelRX": "revolute-x", "JointModelRY": "revolute-y", "JointModelRZ": "revolute-z",
            "JointModelComposite": "planar-xz", "JointModelFreeFlyer": "free-flyer"}.get(kind, "fixed")


def results_model(results: Results):
    """The Walker (or Model) a results folder was computed with, rebuilt from its result.json.

    Folders written before result.json had `model`: a solve's problem file record is used, and
    a simulation is the nominal compass walker (`spacetime simulate passive-walker`).
    """
    from spacetime.model.model import Model
    from spacetime.walking.walker import Walker

    metadata, folder = results.metadata, results.folder
    record = metadata.get("model")
    with _rebuilding(f"{folder}/result.json"):
        if record is not None:
            return _from_record(record)
        problem_file = metadata.get("problem_file") or {}
        if problem_file.get("model"):
            urdf, walker = problem_file["model"]["urdf"], problem_file.get("walker")
            if walker is None:
                return Model.from_urdf(urdf, root=problem_file["model"]["root"])
            return Walker(urdf, walker["stance_foot"], walker["swing_foot"], np.array(walker["relabel"]),
                          walker["slope_rad"])
        if metadata.get("kind") == "simulate":
            return Walker.compass(slope=metadata["slope_rad"])
    raise ResultsError(f"{folder}/result.json: records no model to draw the motion with; pass one "
                       "(model=... in Python)")


@contextlib.contextmanager
def _rebuilding(where: str):
    """Rebuilding a model from result.json: a record with keys missing or of the wrong type, or a
    model that no longer loads, ends in one ResultsError line starting with `where`."""
    try:
        yield
    except (KeyError, TypeError) as exc:
        raise ResultsError(f"{where}: its model record is incomplete ({exc!r} missing or wrong)") from None
    except SpacetimeError as exc:
        raise ResultsError(f"{where}: its model cannot be rebuilt: {exc}") from None


def _from_record(record: dict[str, Any]):
    """The Model or Walker of a `model_record`."""
    from spacetime.model.model import Model
    from spacetime.walking.walker import Walker

    walker = record.get("walker")
    if walker is None:
        return Model.from_urdf(record["urdf"], root=record["root"], package_dirs=record["package_dirs"],
                               mimic=bool(record.get("mimic", False)))
    built = Walker(record["urdf"], walker["stance_foot"], walker["swing_foot"],
                   np.array(walker["relabel"], dtype=float), walker["slope_rad"])
    built.model.package_dirs = built.floating.package_dirs = tuple(record["package_dirs"])
    return built


def phase_models(results: Results) -> list:
    """The Walker (or Model) of each phase of a multiphase results folder, rebuilt from the phases'
    records (None for a phase recorded without one); a model used by several phases is built once."""
    built: dict[str, Any] = {}
    models = []
    for phase in results.metadata.get("phases") or []:
        record = phase.get("model")
        if record is None:
            models.append(None)
            continue
        key = json.dumps(record, sort_keys=True)
        if key not in built:
            with _rebuilding(f"{results.folder}/result.json: phase '{phase['name']}'"):
                built[key] = _from_record(record)
        models.append(built[key])
    return models


def solution_results(solution, walker=None, *, problem_file: dict[str, Any] | None = None,
                     ipopt: dict[str, Any] | None = None, command: list[str] | None = None,
                     stability: bool = True, model=None,
                     periodic: bool | None = None) -> tuple[dict[str, Any], Trajectory]:
    """result.json's metadata and the trajectory of a `Solution`, ready for `write_results`.

    `model` (or the walker's) is recorded for views, see `model_record`.
    With a walker: the step length, the slope and, when the solve succeeded and `stability` is
    set, the passive limit cycle found from the solution's first node and its Floquet multipliers;
    searched only for a passive periodic gait (every torque below `limit_cycle.PASSIVE_TORQUE`):
    from an actuated gait or a motion that is not periodic, the record says why it was not
    searched (`searched` false). `periodic` (the problem's, `Problem.periodic`; None: a walker's
    motion is taken as periodic) says whether the duration is a period.
    `problem_file` is `load_problem`'s metadata; `ipopt` the options in effect.
    """
    from spacetime.walking.limit_cycle import PASSIVE_TORQUE

    q0, v0 = solution.q[0], solution.v[0]
    periodic = walker is not None if periodic is None else bool(periodic)
    if walker is None:
        step_length, slope, gravity = None, None, None
        cycle = {"found": False, "searched": False, "reason": "the problem has no walker", "cycle": None}
    else:
        step_length = float(np.array(walker.swing_foot_position(solution.q[-1])).ravel()[0])
        slope, gravity = walker.slope, np.asarray(walker.model.gravity, dtype=float)
        torque = solution.max_abs_torque
        if not solution.success:
            reason = f"not searched: the solve did not succeed ({solution.status})"
        elif not stability:
            reason = "not searched (stability analysis off)"
        elif not periodic:
            reason = "not searched: the motion is not periodic (no periodicity constraint)"
        elif torque >= PASSIVE_TORQUE:
            units = column_units(model or walker, solution.actuated)
            largest = force_words(solution.tau[list(solution.dynamics_nodes)], units["tau"])
            reason = (f"not searched: the gait is actuated ({largest}; passive below {PASSIVE_TORQUE:g}), and a "
                      "passive limit cycle is a gait without torques")
        else:
            reason = None
        cycle = ({"found": False, "searched": False, "cycle": None, "reason": reason} if reason is not None
                 else {"searched": True, **limit_cycle_summary(walker, q0, v0)})
    metadata = {
        "format": FORMAT, "format_version": FORMAT_VERSION, "kind": "solve", "created": _now(),
        "problem": solution.problem, "solver": solution.solver, "status": solution.status,
        "success": solution.success, "iterations": solution.iterations, "solve_time_s": solution.solve_time_s,
        "build_time_s": solution.build_time_s, "objective": solution.objective,
        "max_abs_torque": solution.max_abs_torque,
        "max_constraint_violation": solution.max_constraint_violation,
        "violations": solution.violations[:VIOLATIONS_KEPT],
        "period_s": solution.period, "duration_s": solution.period, "periodic": periodic,
        "step_length_m": step_length, "dt_s": solution.dt, "slope_rad": slope, "gravity": gravity,
        "initial_state": _state(q0, v0),
        **_cycle_fields(cycle),
        "dynamics_nodes": list(solution.dynamics_nodes), "ipopt": ipopt,
        "discretisation_error": (None if getattr(solution, "discretisation_error", None) is None
                                 else solution.discretisation_error.as_dict()),
        "starts": [dict(start) for start in solution.starts],
        # A multistart's order of starts ([duration_s, barrier]), the objective's lower bound, and the
        # index (into order and starts) of the start that reached it: a certified global optimum
        "multistart": dict(getattr(solution, "multistart", {}) or {}) or None,
        "certified_global_optimum": (getattr(solution, "multistart", {}) or {}).get("certified_start") is not None,
        # Contact forces (N) at each held frame's origin, world axes x, z (sagittal) or x, y, z
        "contact_forces": {frame: {"axes": "xz" if f.shape[1] == 2 else "xyz", "N": f}
                           for frame, f in getattr(solution, "forces", {}).items()},
        "problem_file": problem_file, "command": command, "units": UNITS, "versions": versions(),
        "model": model_record(model, walker),
    }
    trajectory = Trajectory(t=solution.t, q=solution.q, v=solution.v, a=solution.a, tau=solution.tau,
                            joint_names=list(solution.joint_names), actuated=list(solution.actuated),
                            units=column_units(model or walker, solution.actuated))
    return metadata, trajectory


def multiphase_results(solution, walkers=None, *, ipopt: dict[str, Any] | None = None,
                       command: list[str] | None = None, problem_file: dict[str, Any] | None = None,
                       stability=True, model=None) -> tuple[dict[str, Any], Trajectory]:
    """result.json's metadata and the phase-concatenated trajectory of a `MultiphaseSolution`,
    ready for `write_results`. `walkers`: one per phase (or None), for step lengths and slopes.
    `stability`: True computes the stride's Floquet multipliers (`limit_cycle.stride_stability`:
    passive, or the open-loop torque replay), False skips them, or a StrideStability already
    computed. `problem_file`: the multiphase file's metadata (`load_problem`). `model`: the phases'
    Model, recorded for views when there are no walkers (`model_record`)."""
    from spacetime.walking.limit_cycle import StrideStability, stride_stability

    phases = solution.phases
    walkers = list(walkers) if walkers is not None else [None] * len(phases)
    if len(walkers) != len(phases):
        raise ResultsError(f"{solution.problem}: {len(walkers)} walkers for {len(phases)} phases")
    for phase in phases[1:]:
        if (phase.joint_names, phase.actuated) != (phases[0].joint_names, phases[0].actuated):
            raise ResultsError(f"{solution.problem}: phase '{phase.problem}' has other joints or actuated joints than "
                               f"'{phases[0].problem}'; one results folder needs the same columns in every phase")
    records, first, start = [], 0, 0.0
    for phase, walker in zip(phases, walkers):
        metadata, _ = solution_results(phase, walker, ipopt=ipopt, stability=False)
        records.append({"name": phase.problem, "rows": [first, first + phase.nodes], "start_s": start,
                        **{key: metadata[key] for key in (
                            "period_s", "step_length_m", "objective", "max_abs_torque", "max_constraint_violation",
                            "violations", "dt_s", "dynamics_nodes", "discretisation_error", "slope_rad", "model")}})
        first, start = first + phase.nodes, start + phase.period
    steps = [record["step_length_m"] for record in records]
    if stability is True:
        stability = stride_stability(solution, walkers)
    if isinstance(stability, StrideStability):
        cycle = {"floquet_multipliers": None if stability.cycle is None else _multipliers(stability.floquet_multipliers),
                 "stable": stability.stable, "limit_cycle": stability.as_dict()}
    else:
        cycle = _cycle_fields({"found": False, "reason": "not searched (stability analysis off)", "cycle": None})
    metadata, _ = solution_results(phases[0], walkers[0], ipopt=ipopt, command=command, stability=False,
                                   problem_file=problem_file, model=model)
    metadata.update({
        "kind": "multiphase", "problem": solution.problem, "status": solution.status, "success": solution.success,
        "iterations": solution.iterations, "solve_time_s": solution.solve_time_s,
        "build_time_s": solution.build_time_s, "objective": solution.objective,
        "max_abs_torque": solution.max_abs_torque, "max_constraint_violation": solution.max_constraint_violation,
        "violations": solution.violations[:VIOLATIONS_KEPT], "period_s": solution.period,
        "duration_s": solution.period, "step_length_m": None if None in steps else float(sum(steps)),
        "dt_s": None, "dynamics_nodes": None,
        "discretisation_error": None, "starts": [], "periodic": solution.periodic, "phases": records,
        "contact_forces": _phase_contact_forces(phases), **cycle})
    offsets = np.concatenate([[0.0], np.cumsum([p.period for p in phases])[:-1]])
    trajectory = Trajectory(t=np.concatenate([p.t + offset for p, offset in zip(phases, offsets)]),
                            **{name: np.concatenate([getattr(p, name) for p in phases]) for name in ("q", "v", "a", "tau")},
                            joint_names=list(phases[0].joint_names), actuated=list(phases[0].actuated),
                            units=column_units(model or next((w for w in walkers if w is not None), None),
                                               phases[0].actuated))
    return metadata, trajectory


def _phase_contact_forces(phases) -> dict[str, dict[str, Any]]:
    """result.json's contact_forces over the phases one after the other: every frame in contact in
    any phase, its force NaN in the phases where it is not (flight, say)."""
    frames: dict[str, int] = {}
    for phase in phases:
        for frame, force in getattr(phase, "forces", {}).items():
            frames.setdefault(frame, force.shape[1])
    return {frame: {"axes": "xz" if width == 2 else "xyz",
                    "N": np.concatenate([getattr(p, "forces", {}).get(frame, np.full((p.nodes, width), np.nan))
                                         for p in phases])}
            for frame, width in frames.items()}


def simulation_results(simulation, walker, *, steps: int | None = None, command: list[str] | None = None,
                       samples: int = CYCLE_SAMPLES) -> tuple[dict[str, Any], Trajectory]:
    """result.json's metadata and a trajectory for a passive forward simulation.

    The limit cycle is searched from the state after the last heel strike. The trajectory is the
    limit cycle's step, `samples` instants from heel strike to heel strike; without a cycle, the
    last simulated step (time shifted to start at 0); without any step, empty.
    """
    from spacetime.walking.simulate import simulate_step

    last = simulation.steps[-1] if simulation.steps else None
    if last is None:
        cycle = {"found": False, "cycle": None, "reason": f"no step was completed ({simulation.message})"}
    else:
        cycle = limit_cycle_summary(walker, last.q_after_strike, last.v_after_strike)
    if cycle["found"]:
        found = cycle["cycle"]
        step = simulate_step(walker, found.q, found.v, samples=samples)
        source = "the limit cycle's step (found by Newton shooting from the last heel strike)"
        period, step_length, initial = found.period, found.step_length, _state(found.q, found.v)
    elif last is not None:
        start = simulation.steps[-2] if len(simulation.steps) > 1 else None
        q_start, v_start = ((start.q_after_strike, start.v_after_strike) if start is not None
                            else (simulation.q0, simulation.v0))
        step = simulate_step(walker, q_start, v_start, samples=samples)
        source = "the last simulated step (no limit cycle was found)"
        period, step_length, initial = last.period, last.step_length, _state(q_start, v_start)
    else:
        step, source, period, step_length, initial = None, "none (no step was completed)", None, None, None
    model = walker.model
    if step is not None:
        t, q, v = step.t - step.t[0], step.q, step.v
        forward = model.forward_dynamics  # once: each access checks the model and looks up its function
        a = np.array([np.array(forward(qk, vk, np.zeros(model.nv))).ravel()
                      for qk, vk in zip(q, v)]).reshape(len(t), model.nv)
    else:
        t, q, v, a = np.zeros(0), np.zeros((0, model.nq)), np.zeros((0, model.nv)), np.zeros((0, model.nv))
    trajectory = Trajectory(t=t, q=q, v=v, a=a, tau=np.zeros((len(t), 0)),
                            joint_names=list(model.joint_names), actuated=[], units=column_units(model, []))
    metadata = {
        "format": FORMAT, "format_version": FORMAT_VERSION, "kind": "simulate", "created": _now(),
        "problem": "passive-walker", "status": simulation.status.value,
        "success": bool(simulation.completed and cycle["found"]), "message": simulation.message,
        "steps": steps if steps is not None else len(simulation.steps), "steps_taken": len(simulation.steps),
        "period_s": period, "step_length_m": step_length, "slope_rad": walker.slope,
        "gravity": np.asarray(model.gravity, dtype=float), "initial_state": initial,
        **_cycle_fields(cycle), "trajectory_source": source,
        "simulation_initial_state": _state(simulation.q0, simulation.v0),
        "heel_strikes": [{"period_s": s.period, "step_length_m": s.step_length,
                          **_state(s.q_after_strike, s.v_after_strike)} for s in simulation.steps],
        "max_abs_torque": 0.0, "command": command, "units": UNITS, "versions": versions(),
        "model": model_record(walker=walker),
    }
    return metadata, trajectory
