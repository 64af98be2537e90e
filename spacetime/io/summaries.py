"""Words for people about a motion: its largest actuation, in N m at revolute joints and N at
prismatic ones (`Model.units`), for the command line and the report."""

from __future__ import annotations

import numpy as np

from spacetime.io.results import Trajectory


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
    finite differences) were had: when they are impacts (`impacts`: a walker's periodic step
    begins and ends at heel strikes), they are left out (Newton's laws do not hold across an impact); otherwise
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
