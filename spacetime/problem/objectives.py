"""Objective modules: terms of the cost, summed with weights."""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass, field

import casadi
import numpy as np
import pinocchio as pin

from spacetime.errors import ProblemError, ResultsError
from spacetime.io.export import read_opensim_motion
from spacetime.problem.modules import Module, register
from spacetime.transcriptions.helpers import node_shares


@register
@dataclass(frozen=True)
class TorqueSquared(Module):
    """Effort: weighted squared actuation torques summed over the nodes, sum_k sum_j w_j tau_jk^2.

    This is the seed's objective. With `integral = true` it is the time integral of squared
    torques by the transcription's quadrature (`Nodes.integral`: the trapezoidal rule over the
    nodes where Newton's laws hold, on even and uneven meshes; Simpson's for Hermite-Simpson);
    that form favours short motions. Without it every node where Newton's laws hold counts once,
    Hermite-Simpson's midpoints included. `weights` maps joint names to weights (default 1 for
    every actuated joint); `weight` scales the whole term.
    """

    weights: dict[str, float] = field(default_factory=dict)
    weight: float = 1.0
    integral: bool = False
    name = "torque_squared"
    kind = "objective"
    mx_ready = True
    lower_bound = 0.0  # a sum of squares (weights >= 0): a zero-torque motion is a global optimum

    def __post_init__(self):
        if not isinstance(self.weights, dict) or any(
                not isinstance(w, (int, float)) or w < 0 for w in self.weights.values()):
            raise ProblemError(f"{self.name}: weights must map joint names to non-negative numbers")
        _check_weight(self.name, self.weight)

    def add(self, problem, nodes, nlp):
        total = 0  # a plain number: the sum takes the symbols' type (SX or MX) from the torques
        for joint in problem.actuated:
            w = self.weights.get(joint, 1.0)
            i = problem.model.velocity_index(joint)
            squared = nodes.tau[i, :] ** 2
            total += w * (nodes.integral(squared) if self.integral else casadi.sum2(squared))
        unknown = set(self.weights) - set(problem.actuated)
        if unknown:
            raise ProblemError(f"{self.name}: weights for joints that are not actuated: {sorted(unknown)}; "
                               f"actuated: {problem.actuated}")
        nlp.minimize(self.name, self.weight * total)


# --- shared checks and quadratures ------------------------------------------------------------------
def _check_weight(name: str, weight) -> None:
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight >= 0 or not math.isfinite(weight):
        raise ProblemError(f"{name}: weight must be a non-negative number, got {weight!r}")


def _joint_rows(name: str, problem, joints, of: str = "actuated") -> list[int]:
    """Velocity indices of the named joints (default: every actuated one), refusing others."""
    choices = list(problem.actuated) if of == "actuated" else [
        j for j in problem.model.joint_names if problem.model.pinocchio.joints[problem.model.joint_id(j)].nv == 1]
    chosen = list(choices if joints is None else joints)
    unknown = [j for j in chosen if j not in choices]
    if unknown:
        which = "actuated joints" if of == "actuated" else "one-DoF joints of the model"
        raise ProblemError(f"{name}: {unknown} are not {which}; choose among {', '.join(choices)}")
    return [problem.model.velocity_index(j) for j in chosen]


def _over_motion(nodes, values):
    """The time integral of a quantity known at every node, (rows, n) -> (rows, 1): the
    transcription's own quadrature when Newton's laws hold at every node (Simpson's for
    Hermite-Simpson), else the trapezoidal rule over all the nodes (finite differences, whose
    dynamics nodes leave out the two ends)."""
    if len(nodes.dynamics_nodes) == nodes.n:
        return nodes.integral(values)
    return nodes.duration * casadi.mtimes(values, casadi.DM(node_shares(nodes.fractions)))


def _smooth_absolute(x, epsilon: float):
    """|x| ~ sqrt(x^2 + eps^2) - eps: differentiable at 0, exact there, within eps of |x|."""
    return casadi.sqrt(x**2 + epsilon**2) - epsilon


@dataclass(frozen=True)
class _Objective(Module):
    """An objective term with a non-negative `weight` (keyword-only, after each module's own
    parameters, so that positional arguments stay the module's)."""

    weight: float = field(default=1.0, kw_only=True)
    kind = "objective"
    mx_ready = True
    # The least value the term (unweighted) can take, if known: a float, or a method of the problem
    # (see spacetime.problem.problem.Problem.lower_bound); None: unknown.
    lower_bound = None

    def __post_init__(self):
        _check_weight(self.name, self.weight)


# --- mechanical work and cost of transport ----------------------------------------------------------
WORK_KINDS = ("absolute", "positive", "cost_of_transport")


@register
@dataclass(frozen=True)
class MechanicalWork(_Objective):
    """Mechanical work of the joints: the time integral of the joint powers P_j = tau_j qdot_j.

    (`work` names the measure; `kind`, on every module, says it is an objective.)
    `work = "absolute"` integrates |P_j| (total work done, positive and negative), `"positive"`
    only max(P_j, 0) (the work motors must supply; braking is free), `"cost_of_transport"` the
    positive work divided by body weight times the distance walked (dimensionless; walkers only:
    the distance is the step length, the swing foot's x along the slope at the last node).
    |.| and max(., 0) are not differentiable at zero power, where a passive motion sits, so they
    are smoothed: |P| ~ sqrt(P^2 + eps^2) - eps (exact at P = 0, within eps of |P|) and
    max(P, 0) ~ (P + that) / 2; `epsilon` is in watts, per joint, so the integral is within
    epsilon * duration (J) of the exact one per joint. The smoothed positive power tends to
    -eps/2 for strongly negative power, so braking is even slightly rewarded: alone, positive
    work does not single out one gait among those that do no positive work; add effort. The powers are taken at the dynamics nodes
    and integrated by the transcription's quadrature (`Nodes.integral`). `joints`: default every
    actuated joint.
    """

    work: str = "positive"
    joints: list[str] | None = None
    epsilon: float = 1e-2
    name = "mechanical_work"

    def lower_bound(self, problem) -> float | None:
        # sqrt(P^2 + eps^2) - eps >= 0; the smoothed positive power goes down to -eps/2 (braking)
        return 0.0 if self.work == "absolute" else None

    def __post_init__(self):
        if self.work not in WORK_KINDS:
            raise ProblemError(f"{self.name}: unknown work {self.work!r}; choose one of {', '.join(WORK_KINDS)}")
        if isinstance(self.epsilon, bool) or not isinstance(self.epsilon, (int, float)) or not self.epsilon > 0:
            raise ProblemError(f"{self.name}: epsilon must be a positive power (W), got {self.epsilon!r}")
        super().__post_init__()

    def power(self, problem, nodes):
        """Joint powers tau_j qdot_j (W), (joints, dynamics nodes)."""
        rows = _joint_rows(self.name, problem, self.joints)
        return nodes.tau[rows, :] * nodes.v[rows, list(nodes.dynamics_nodes)]

    def add(self, problem, nodes, nlp):
        power = self.power(problem, nodes)
        if self.work == "absolute":
            work = _smooth_absolute(power, self.epsilon)
        else:
            work = (power + _smooth_absolute(power, self.epsilon)) / 2
        total = casadi.sum1(nodes.integral(work))
        if self.work == "cost_of_transport":
            if problem.walker is None:
                raise ProblemError(f"{problem.name}: {self.name} work 'cost_of_transport' needs a walker (the "
                                   "distance is its step length); use work 'positive' for other motions")
            distance = problem.walker.swing_foot_position(nodes.q[:, nodes.n - 1])[0]
            weight_n = pin.computeTotalMass(problem.model.pinocchio) * float(np.linalg.norm(problem.model.gravity))
            total = total / (weight_n * distance)
        nlp.minimize(f"{self.name}({self.work})", self.weight * total)


# --- torque rate, duration, center of mass ------------------------------------------------------------
@register
@dataclass(frozen=True)
class TorqueRate(_Objective):
    """Smoothness of actuation: the time integral of squared torque rates, sum_j int (dtau_j/dt)^2 dt.

    The rate on each interval between consecutive dynamics nodes is the finite difference
    (tau_j(k+1) - tau_j(k)) / h_k, h_k the interval's duration (a decision when the duration is
    free), and the integral sums rate^2 h_k: exact for torques varying linearly between the nodes,
    so a torque of constant slope s gives s^2 times the span of the dynamics nodes (the whole
    duration, except for finite differences, whose dynamics nodes leave out the two ends).
    `joints`: default every actuated joint.
    """

    joints: list[str] | None = None
    name = "torque_rate"
    lower_bound = 0.0  # squared rates

    def add(self, problem, nodes, nlp):
        rows = _joint_rows(self.name, problem, self.joints)
        instants = nodes.fractions[list(nodes.dynamics_nodes)]
        h = casadi.DM(np.diff(instants)).T * nodes.duration  # (1, intervals)
        change = casadi.diff(nodes.tau[rows, :], 1, 1)  # along the nodes (columns)
        squared_rate = change**2 / casadi.repmat(h, len(rows), 1)  # (rate^2) h = change^2 / h
        nlp.minimize(self.name, self.weight * casadi.sum2(casadi.sum1(squared_rate)))


@register
@dataclass(frozen=True)
class MinimumTime(_Objective):
    """The duration of the motion (s), weighted: the fastest motion the constraints allow, or
    with other terms a trade-off between speed and effort."""

    name = "minimum_time"

    def lower_bound(self, problem) -> float:
        return problem.duration_bounds()[0]

    def add(self, problem, nodes, nlp):
        nlp.minimize(self.name, self.weight * nodes.duration)


CENTER_OF_MASS_TERMS = ("velocity", "height")


@register
@dataclass(frozen=True)
class CenterOfMass(_Objective):
    """Center-of-mass terms (`model.center_of_mass`), integrated over the motion:
    `term = "velocity"`: the squared speed of the whole body's center of mass (m^2/s^2 times s),
    which favours a steady body; `"height"`: the squared deviation of its height z from `height`
    (m; m^2 s), which holds the body at a level (a squat's depth, a walker's bobbing)."""

    term: str = "velocity"
    height: float = 0.0
    name = "center_of_mass"
    lower_bound = 0.0  # squares

    def __post_init__(self):
        if self.term not in CENTER_OF_MASS_TERMS:
            raise ProblemError(f"{self.name}: unknown term {self.term!r}; choose one of "
                               f"{', '.join(CENTER_OF_MASS_TERMS)}")
        if isinstance(self.height, bool) or not isinstance(self.height, (int, float)) or not math.isfinite(self.height):
            raise ProblemError(f"{self.name}: height must be a number (m), got {self.height!r}")
        super().__post_init__()

    def add(self, problem, nodes, nlp):
        model = problem.model
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        position, velocity = model.center_of_mass(q, v)
        value = casadi.sumsqr(velocity) if self.term == "velocity" else (position[2] - self.height) ** 2
        per_node = casadi.Function(f"center_of_mass_{self.term}", [q, v], [value]).map(nodes.n)
        nlp.minimize(f"{self.name}({self.term})", self.weight * _over_motion(nodes, per_node(nodes.q, nodes.v)))


# --- tracking a reference trajectory ------------------------------------------------------------------
def read_reference(path: str | pathlib.Path, columns: list[str], where: str) -> tuple[np.ndarray, np.ndarray]:
    """(times (m,), values (m, len(columns))) from a CSV file (a header row naming a `time`
    column and the columns) or an OpenSim `.mot` file (`read_opensim_motion`; angles in degrees
    when its header says inDegrees=yes, converted to radians)."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise ProblemError(f"{where}: no reference file {path}")
    degrees = False
    try:
        if path.suffix.lower() == ".mot":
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


def _check_reference(where: str, times, values, columns: int) -> tuple[np.ndarray, np.ndarray]:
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
class _Tracking(Module):
    """Least squares against a reference: the time integral of the weighted squared differences
    between the motion and the reference interpolated at the node times (`piecewise_linear`;
    the motion's t = 0 is the reference's first time, and past its last time the reference holds
    its last value, so give a reference at least as long as the longest duration allowed)."""

    times: list[float] | None = None
    values: list | None = None
    file: str = ""
    weight: float = 1.0
    kind = "objective"
    mx_ready = True
    lower_bound = 0.0  # least squares: 0 when the motion can follow the reference exactly

    def _columns(self) -> list[str]:  # pragma: no cover - interface
        raise NotImplementedError

    def _where(self) -> str:
        return self.name

    def reference(self) -> tuple[np.ndarray, np.ndarray]:
        """(times (m,), values (m, columns)) of the reference, checked."""
        _check_weight(self._where(), self.weight)
        if bool(self.file) == (self.times is not None or self.values is not None):
            raise ProblemError(f"{self._where()}: give the reference either as times and values or as a file")
        if self.file:
            times, values = read_reference(self.file, self._columns(), self._where())
        else:
            if self.times is None or self.values is None:
                raise ProblemError(f"{self._where()}: give both times (s) and values")
            times, values = self.times, self.values
        return _check_reference(self._where(), times, values, len(self._columns()))

    def _minimize(self, nlp, nodes, motion) -> None:
        times, values = self.reference()
        error = motion - piecewise_linear(times, values, times[0] + nodes.time)
        nlp.minimize(self._where(), self.weight * casadi.sum1(_over_motion(nodes, error**2)))


@register
@dataclass(frozen=True)
class Tracking(_Tracking):
    """Joint-angle tracking, for example of motion capture: sum_j int (q_j(t) - q_ref_j(t))^2 dt
    (rad^2 s) over the one-DoF `joints`. The reference is `times` (s) and `values` (rad; in a
    problem file `values_deg` for degrees), one row per time and one column per joint, or `file`,
    a CSV file with a `time` column and a column per joint, or an OpenSim `.mot` file."""

    joints: list[str] = field(default_factory=list)
    name = "tracking"

    def __post_init__(self):
        if not self.joints or not all(isinstance(j, str) for j in self.joints):
            raise ProblemError(f"{self.name}: give the joints to track, a list of joint names")
        self.reference()

    def _columns(self) -> list[str]:
        return list(self.joints)

    def add(self, problem, nodes, nlp):
        _joint_rows(self.name, problem, self.joints, of="model")
        rows = [problem.model.configuration_index(j) for j in self.joints]
        self._minimize(nlp, nodes, nodes.q[rows, :])


@register
@dataclass(frozen=True)
class FrameTracking(_Tracking):
    """A frame's path: sum over `axes` of int (p_i(t) - p_ref_i(t))^2 dt (m^2 s), p the frame's
    origin in world axes: a marker, a hand, a foot. The reference is `times` (s) and `values` (m),
    one column per axis, or `file`, a CSV file with a `time` column and one per axis (x, y, z)."""

    frame: str = ""
    axes: str = "xyz"
    name = "frame_tracking"

    def __post_init__(self):
        if not self.frame:
            raise ProblemError(f"{self.name}: give the frame to track")
        if not self.axes or any(a not in "xyz" for a in self.axes) or len(set(self.axes)) != len(self.axes):
            raise ProblemError(f"{self.name}({self.frame}): axes must be distinct letters among x, y, z, "
                               f"got {self.axes!r}")
        self.reference()

    def _where(self) -> str:
        return f"{self.name}({self.frame})"

    def _columns(self) -> list[str]:
        return list(self.axes)

    def add(self, problem, nodes, nlp):
        q = casadi.SX.sym("q", problem.model.nq)
        position, _ = problem.model.frame_placement(self.frame)(q)
        rows = ["xyz".index(a) for a in self.axes]
        path = casadi.Function("frame_path", [q], [position[rows]]).map(nodes.n)
        self._minimize(nlp, nodes, path(nodes.q))


# The joint-acceleration regularisation lives in a file of its own (registered on import).
from spacetime.problem.joint_acceleration_squared import JointAccelerationSquared  # noqa: E402,F401
