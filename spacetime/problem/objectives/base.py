"""What several objective modules share: a smooth absolute value, a reference trajectory read
from a file and interpolated at the node times, least-squares tracking of it. Public, for modules
written outside spacetime too. The `Objective` base itself (weight, integrand, integration) and
the helpers every module may use (`check_weight`, `joint_rows`, `motion_integral`) are in
`spacetime.problem.modules`."""

from __future__ import annotations

import pathlib
from dataclasses import dataclass

import casadi
import numpy as np

from spacetime.errors import ProblemError, ResultsError
from spacetime.motion_files import read_opensim_motion
from spacetime.problem.modules import Objective, check_weight


def smooth_absolute(x, epsilon: float):
    """|x| ~ sqrt(x^2 + eps^2) - eps: differentiable at 0, exact there, within eps of |x|."""
    return casadi.sqrt(x**2 + epsilon**2) - epsilon


# --- tracking a reference trajectory ------------------------------------------------------------------
def read_reference(path: str | pathlib.Path, columns: list[str], where: str) -> tuple[np.ndarray, np.ndarray]:
    """(times (m,), values (m, len(columns))) from a CSV file (a header row naming a `time`
    column and the columns) or an OpenSim `.mot` or `.sto` table (`read_opensim_motion`; values
    in degrees when its header says inDegrees=yes, converted to radians: give joint angles only,
    or use `StateTracking`, which converts rotations alone)."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise ProblemError(f"{where}: no reference file {path}")
    degrees = False
    try:
        if path.suffix.lower() in (".mot", ".sto"):
            header, labels, table = read_opensim_motion(path)
            degrees = header.get("inDegrees", "no").strip().lower() == "yes"
        else:
            lines = [line for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
            labels = [label.strip() for label in lines[0].split(",")] if lines else []
            table = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    except (ResultsError, ValueError) as exc:
        raise ProblemError(f"{where}: {path} is not a table of numbers with a header row ({exc})") from None
    missing = [c for c in ["time", *columns] if c not in labels]
    if missing:
        raise ProblemError(f"{where}: {path} has no column {missing}; its columns: {', '.join(labels)}")
    if table.ndim != 2 or table.shape[1] != len(labels):
        raise ProblemError(f"{where}: {path}: every row needs {len(labels)} values, as many as the header")
    values = table[:, [labels.index(c) for c in columns]]
    return table[:, labels.index("time")], np.radians(values) if degrees else values


def check_reference(where: str, times, values, columns: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        times, values = np.asarray(times, dtype=float), np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ProblemError(f"{where}: times and values must be numbers") from None
    if values.ndim == 1 and columns == 1:
        values = values[:, None]
    if times.ndim != 1 or times.size < 2:
        raise ProblemError(f"{where}: times must be a list of at least two instants (s), got shape {times.shape}")
    if values.shape != (times.size, columns):
        raise ProblemError(f"{where}: values must have one row per time and one column per tracked coordinate, "
                           f"shape ({times.size}, {columns}); got {values.shape}")
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(values))):
        raise ProblemError(f"{where}: times and values must be finite")
    if np.any(np.diff(times) <= 0):
        raise ProblemError(f"{where}: times must increase strictly")
    return times, values


def piecewise_linear(times: np.ndarray, values: np.ndarray, t):
    """The reference (m samples, columns) interpolated linearly at instants t (1, n), which may
    be symbolic (the node times when the duration is a decision): (columns, n).

    y(t) = y_0 + sum_i s_i (clamp(t, t_i, t_i+1) - t_i), s_i the slope of segment i: exact
    piecewise-linear interpolation, holding the end values outside [t_0, t_m-1], built from
    fmin/fmax so it is valid for SX and MX (derivatives exist except at the samples' instants).
    """
    slopes = np.diff(values, axis=0) / np.diff(times)[:, None]  # (m-1, columns)
    n = t.shape[1]
    starts, ends = casadi.DM(times[:-1]), casadi.DM(times[1:])
    spans = casadi.fmin(casadi.fmax(casadi.repmat(t, len(times) - 1, 1), casadi.repmat(starts, 1, n)),
                        casadi.repmat(ends, 1, n)) - casadi.repmat(starts, 1, n)
    return casadi.repmat(casadi.DM(values[0]), 1, n) + casadi.mtimes(casadi.DM(slopes.T), spans)


@dataclass(frozen=True)
class ReferenceTracking(Objective):
    """Least squares against a reference: the time integral of the weighted squared differences
    between the motion and the reference interpolated at the node times (`piecewise_linear`;
    the motion's t = 0 is the reference's first time, and past its last time the reference holds
    its last value, so give a reference at least as long as the longest duration allowed). A
    subclass names the reference's columns (`columns`) and gives the motion (`motion`)."""

    times: list[float] | None = None
    values: list | None = None
    file: str = ""
    mx_ready = True
    integrand_nodes = "all"  # the motion is known at every node
    lower_bound = 0.0  # least squares: 0 when the motion can follow the reference exactly

    def __post_init__(self):
        self.reference()  # checks the weight too, naming the term as `label` does

    def columns(self) -> list[str]:  # pragma: no cover - interface
        """The reference's columns: the tracked coordinates' names."""
        raise NotImplementedError

    def motion(self, problem, nodes):  # pragma: no cover - interface
        """The tracked coordinates at every node, (columns, n)."""
        raise NotImplementedError

    def label(self) -> str:
        return self.name

    def reference(self) -> tuple[np.ndarray, np.ndarray]:
        """(times (m,), values (m, columns)) of the reference, checked."""
        check_weight(self.label(), self.weight)
        if bool(self.file) == (self.times is not None or self.values is not None):
            raise ProblemError(f"{self.label()}: give the reference either as times and values or as a file")
        if self.file:
            times, values = read_reference(self.file, self.columns(), self.label())
        else:
            if self.times is None or self.values is None:
                raise ProblemError(f"{self.label()}: give both times (s) and values")
            times, values = self.times, self.values
        return check_reference(self.label(), times, values, len(self.columns()))

    def integrand(self, problem, nodes):
        times, values = self.reference()
        error = self.motion(problem, nodes) - piecewise_linear(times, values, times[0] + nodes.time)
        return error**2
