"""The discretisation error of a solved motion: how far the nodes are from the true dynamics.

Each interval of the solved motion is re-integrated from its first node's state with the solved
torques, varying between the nodes as the transcription assumes (linearly over two nodes,
quadratically over Hermite-Simpson's three), by a tight ODE integrator (scipy's DOP853 at 1e-12
over Pinocchio's numeric forward dynamics, as `spacetime.walking.simulate`), and compared with the
solved state at the interval's other nodes. This is the local error of one interval (it does not
accumulate along the motion); it shrinks as h^(order + 1) for a transcription of `order`, h the
interval's length. Force elements' states (`Problem.forces`) are integrated alongside, with their
controls varying between the nodes as the torques do, and their generalized forces added to the
motor torques. On the periodic walker the torques are ~1e-10 N m, so each re-integration is
essentially a passive simulation of one interval.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from spacetime.errors import ProblemError
from spacetime.model.model import has_mimic_joints, numeric_forward_dynamics

logger = logging.getLogger(__name__)

RTOL = 1e-12
ATOL = 1e-12  # rad and rad/s, far below the error of any transcription at a useful node count


@dataclass(frozen=True, eq=False)  # eq=False: array fields
class DiscretisationError:
    """Per interval: the largest |re-integrated - solved| over the interval's nodes after its first."""

    intervals: tuple[tuple[int, ...], ...]  # the nodes of each interval, first to last
    q: np.ndarray  # (intervals,) rad, largest over the configuration entries
    v: np.ndarray  # (intervals,) rad/s
    x: np.ndarray | None = None  # (intervals,) force elements' states, in their units; None without them

    @property
    def max_q(self) -> float:
        return float(self.q.max()) if self.q.size else 0.0

    @property
    def max_v(self) -> float:
        return float(self.v.max()) if self.v.size else 0.0

    @property
    def max_x(self) -> float | None:
        """The largest error of the force elements' states (None without them)."""
        return None if self.x is None else (float(self.x.max()) if self.x.size else 0.0)

    def as_dict(self) -> dict:
        """For result.json: per-interval errors, their maxima and each interval's first and last node
        (with force elements also max_x and x, the states' errors)."""
        found = {"max_q_rad": self.max_q, "max_v_rad_s": self.max_v, "q_rad": self.q.tolist(),
                 "v_rad_s": self.v.tolist(), "intervals": [[nodes[0], nodes[-1]] for nodes in self.intervals]}
        if self.x is not None:
            found.update(max_x=self.max_x, x=self.x.tolist())
        return found


def _lagrange(times: np.ndarray, values: np.ndarray):
    """t -> the polynomial through (times[j], values[j]) (values: (len(times), size))."""
    # Each basis polynomial's other nodes and denominators, found once for the integrator's many calls
    others = [np.delete(times, j) for j in range(len(times))]
    denominators = [tj - rest for tj, rest in zip(times, others)]
    basis = list(zip(values, others, denominators))

    def at(t: float) -> np.ndarray:
        total = np.zeros(values.shape[1])
        for value, rest, denominator in basis:
            total += value * np.prod((t - rest) / denominator)
        return total
    return at


def _interval_runs(problem, solution, rtol: float, atol: float, accumulate: bool):
    """Yield (interval nodes, the re-integrated states (nv * 2, len(nodes) - 1) or None) for each
    interval, each started from its first solved node or, with `accumulate`, from where the
    previous interval's re-integration ended."""
    from scipy.integrate import solve_ivp  # SciPy imported where used: `import spacetime` stays fast

    model = problem.model
    if model.nq != model.nv:
        raise ProblemError(f"{problem.name}: the discretisation error needs q' = v (nq = nv); "
                           f"this model has nq = {model.nq}, nv = {model.nv}")
    if getattr(problem, "contacts", None):
        raise ProblemError(f"{problem.name}: the discretisation error does not yet include contact forces")
    pinocchio_model = model.pinocchio
    data = pinocchio_model.createData()
    mimic = has_mimic_joints(pinocchio_model)  # once, not at each of the integrator's calls
    n, nv = len(solution.t), model.nv
    tau = np.zeros((n, nv))
    tau[:, [model.velocity_index(joint) for joint in solution.actuated]] = solution.tau
    forces = problem.force_dynamics() if getattr(problem, "forces", None) else None
    states, controls = _element_arrays(solution, forces, n)
    k = states.shape[1]
    y = np.concatenate([solution.q[0], solution.v[0], states[0]])
    for index, nodes in enumerate(problem.transcription.intervals()):  # Hermite-Simpson: (mesh point, midpoint, mesh point)
        nodes = list(nodes)
        times = solution.t[nodes]
        torque = _lagrange(times, tau[nodes])
        control = _lagrange(times, controls[nodes])

        def rate(t, y, torque=torque, control=control):
            q, v, x = y[:nv], y[nv:2 * nv], y[2 * nv:]
            if forces is None:
                return np.concatenate([v, numeric_forward_dynamics(pinocchio_model, data, q, v, torque(t), mimic=mimic)])
            xdot, element_tau = (np.array(value).ravel() for value in forces.dynamics(q, v, x, control(t)))
            acceleration = numeric_forward_dynamics(pinocchio_model, data, q, v, torque(t) + element_tau, mimic=mimic)
            return np.concatenate([v, acceleration, xdot])

        y0 = y if accumulate else np.concatenate([solution.q[nodes[0]], solution.v[nodes[0]], states[nodes[0]]])
        run = solve_ivp(rate, (times[0], times[-1]), y0, method="DOP853", t_eval=times[1:], rtol=rtol, atol=atol)
        if not run.success or run.y.shape[1] != len(times) - 1:
            logger.warning("%s: re-integrating interval %d failed: %s", problem.name, index, run.message)
            yield nodes, None
            if accumulate:
                return
            continue
        y = run.y[:, -1]
        yield nodes, run.y


def _element_arrays(solution, forces, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The force elements' states and controls at the nodes, (n, states) and (n, controls)."""
    if forces is None:
        return np.zeros((n, 0)), np.zeros((n, 0))
    states = np.column_stack([solution.states[name] for name in forces.states]) if forces.states else np.zeros((n, 0))
    controls = (np.column_stack([solution.controls[name] for name in forces.controls]) if forces.controls
                else np.zeros((n, 0)))
    return states, controls


def discretisation_error(problem, solution, rtol: float = RTOL, atol: float = ATOL) -> DiscretisationError:
    """Re-integrate every interval of `solution` (a `Solution` of `problem`) and compare with its nodes."""
    nv = problem.model.nv
    has_elements = bool(getattr(problem, "forces", None))
    states_solved = _element_arrays(solution, problem.force_dynamics() if has_elements else None, len(solution.t))[0]
    found, errors_q, errors_v, errors_x = [], [], [], []
    for nodes, states in _interval_runs(problem, solution, rtol, atol, accumulate=False):
        found.append(tuple(nodes))
        if states is None:
            errors_q.append(np.nan)
            errors_v.append(np.nan)
            errors_x.append(np.nan)
            continue
        errors_q.append(np.abs(states[:nv].T - solution.q[nodes[1:]]).max())
        errors_v.append(np.abs(states[nv:2 * nv].T - solution.v[nodes[1:]]).max())
        errors_x.append(np.abs(states[2 * nv:].T - states_solved[nodes[1:]]).max(initial=0.0))
    return DiscretisationError(intervals=tuple(found), q=np.array(errors_q), v=np.array(errors_v),
                               x=np.array(errors_x) if has_elements else None)


def reintegrate(problem, solution, rtol: float = RTOL, atol: float = ATOL) -> tuple[np.ndarray, np.ndarray]:
    """The whole phase re-integrated from its first solved state with its solved torques (varying
    between the nodes as the transcription assumes): q (n, nq) and v (n, nv) at its nodes, the
    motion those torques really produce; its distance from the solved nodes accumulates the
    intervals' errors (NaN after an interval whose integration failed)."""
    n, nv = len(solution.t), problem.model.nv
    q, v = np.full((n, nv), np.nan), np.full((n, nv), np.nan)
    q[0], v[0] = solution.q[0], solution.v[0]
    for nodes, states in _interval_runs(problem, solution, rtol, atol, accumulate=True):
        if states is None:
            break
        q[nodes[1:]], v[nodes[1:]] = states[:nv].T, states[nv:2 * nv].T
    return q, v
