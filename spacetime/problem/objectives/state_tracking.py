"""State tracking of an OpenSim table, as Moco's MocoStateTrackingGoal (with MocoTrack's options)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi
import numpy as np

from spacetime.errors import ProblemError, ResultsError
from spacetime.problem.modules import Objective, motion_integral, register
from spacetime.tables import Table, coordinate_of, model_columns, natural_spline_of, read_table

SPEED_SOURCES = ("table", "derivative", "none")


@register
@dataclass(frozen=True)
class StateTracking(Objective):
    """Coordinates and speeds tracked against an OpenSim table (.sto, .mot), as MocoStateTrackingGoal.

        J = weight * int_0^T sum_i w_i (x_i(t) - r_i(t))^2 dt        (divided by T with divide_by_duration)

    over the table's columns that name the model's coordinates (`/jointset/<joint>/<coordinate>/value`
    or `.../speed`, or plain names; other columns are an error unless `allow_unused`, as Moco's
    allow_unused_references). The reference r_i is the interpolating natural quintic spline of
    the column (Moco's GCVSplineSet, degree 5, no smoothing), evaluated at the node times, the
    motion's t = 0 at the table's first time; rotations are converted to radians when the table is
    in degrees. The integral is the transcription's quadrature over all nodes, as Moco's own.

    `weights`: per state, by path, coordinate name or `<name>/value` (a speed as its path,
    `<name>/speed` or `<name>_u`), default 1; 0 leaves a column out. The reference should cover
    the motion's duration (beyond its last time the end piece's polynomial carries on).
    `scale_weights_with_range`: each weight divided by the range of its column's samples (Moco's
    option). `speeds`: "table" tracks the speed columns
    the table has; "derivative" also the derivatives of position columns without one (the spline's
    derivative at the table's times, splined again: MocoTrack's track_reference_position_derivatives);
    "none" tracks positions only. `lowpass`: a cutoff (Hz) to filter the table with first, as
    Moco's TabOpLowPassFilter (spacetime.tables), 0 for none."""

    file: str = ""
    weights: dict[str, float] = field(default_factory=dict)
    speeds: str = "table"
    lowpass: float = 0.0
    allow_unused: bool = False
    scale_weights_with_range: bool = False
    divide_by_duration: bool = False
    name = "state_tracking"
    mx_ready = True
    integrand_nodes = "all"
    lower_bound = 0.0

    def __post_init__(self):
        if not isinstance(self.file, str) or not self.file:
            raise ProblemError(f"{self.name}: give the reference table as file = \"....sto\" (or .mot)")
        if self.speeds not in SPEED_SOURCES:
            raise ProblemError(f"{self.name}: speeds must be one of {', '.join(SPEED_SOURCES)}, got {self.speeds!r}")
        if isinstance(self.lowpass, bool) or not isinstance(self.lowpass, (int, float)) or not (
                self.lowpass >= 0 and math.isfinite(self.lowpass)):
            raise ProblemError(f"{self.name}: lowpass must be a cutoff frequency >= 0 (Hz; 0 for none), "
                               f"got {self.lowpass!r}")
        for flag in ("allow_unused", "scale_weights_with_range", "divide_by_duration"):
            if not isinstance(getattr(self, flag), bool):
                raise ProblemError(f"{self.name}: {flag} must be true or false, got {getattr(self, flag)!r}")
        if not isinstance(self.weights, dict) or any(
                isinstance(w, bool) or not isinstance(w, (int, float)) or not (w >= 0 and math.isfinite(w))
                for w in self.weights.values()):
            raise ProblemError(f"{self.name}: weights must map states to non-negative numbers")
        super().__post_init__()

    def load(self) -> Table:
        """The reference table, filtered when asked."""
        try:
            table: Table = read_table(self.file)
            return table.filtered(self.lowpass) if self.lowpass else table
        except ResultsError as exc:
            raise ProblemError(f"{self.name}: {exc}") from None

    def references(self, model) -> tuple[float, list[tuple[str, str, float, object]]]:
        """(the table's first time, [(coordinate, "value" or "speed", weight, spline) per tracked
        state, in the table's order, derived speeds after the columns])."""
        table = self.load()
        try:
            data = model_columns(table, model, allow_unused=self.allow_unused)
        except ResultsError as exc:
            raise ProblemError(f"{self.name}: {exc}") from None
        weights = {}
        for key, weight in self.weights.items():
            found = coordinate_of(key)
            name, _, kind = key.rpartition("/")
            if kind in ("value", "speed") and name and "/" not in name:  # "<coordinate>/speed"
                found = (name, kind)
            if found is None or found[0] not in data.q and found[0] not in data.v and not (
                    found[1] == "speed" and self.speeds == "derivative" and found[0] in data.q):
                raise ProblemError(f"{self.name}: weight for '{key}', which is not a tracked state; tracked: "
                                   f"{', '.join(list(data.q) + [f'{n}/speed' for n in data.v])}")
            weights[found] = float(weight)
        columns = [(name, "value", values) for name, values in data.q.items()]
        if self.speeds != "none":
            columns += [(name, "speed", values) for name, values in data.v.items()]
        if self.speeds == "derivative":
            for name, values in data.q.items():
                if name not in data.v:
                    derivative = natural_spline_of(data.times, values)(data.times, derivative=1)[:, 0]
                    columns.append((name, "speed", derivative))
        tracked = []
        for name, kind, values in columns:
            weight = weights.get((name, kind), 1.0)
            if self.scale_weights_with_range:
                spread = float(np.max(values) - np.min(values))
                if spread == 0:
                    raise ProblemError(f"{self.name}: the reference of {name} ({kind}) is constant: its range "
                                       "cannot scale its weight")
                weight /= spread
            if weight:
                tracked.append((name, kind, weight, natural_spline_of(data.times, values)))
        if not tracked:
            raise ProblemError(f"{self.name}: no state left to track in {self.file}")
        return float(data.times[0]), tracked

    def label(self) -> str:
        return self.name

    def integrand(self, problem, nodes):
        """w_i (x_i - r_i)^2 per tracked state, at every node."""
        model = problem.model
        start, tracked = self.references(model)
        rows = []
        for name, kind, weight, spline in tracked:
            motion = nodes.q[model.configuration_index(name), :] if kind == "value" else \
                nodes.v[model.velocity_index(name), :]
            rows.append(weight * (motion - spline(start + nodes.time)) ** 2)
        return casadi.vertcat(*rows)

    def add(self, problem, nodes, nlp):
        integral = casadi.sum1(motion_integral(nodes, self.integrand(problem, nodes)))
        if self.divide_by_duration:
            integral = integral / nodes.duration
        nlp.minimize(self.label(), self.weight * integral)
