"""What a solve returns: the motion on its time grid (`Solution`, one per phase in a
`MultiphaseSolution`), read off the NLP's decision vector where the solver stopped, with its
objective, its violations (the largest first, named by module and node) and the discretisation
error of its intervals."""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field

import casadi
import numpy as np

from spacetime.errors import ProblemError, SpacetimeError
from spacetime.nlp.nlp import NLP
from spacetime.problem.problem import Problem
from spacetime.solvers.dispatch import SolverRun
from spacetime.transcriptions.discretisation import DiscretisationError, discretisation_error
from spacetime.transcriptions import Nodes

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Solution:
    """A solved motion on its time grid; arrays are (n, size), one row per node."""

    problem: str
    status: str
    success: bool
    iterations: int
    solve_time_s: float
    build_time_s: float
    objective: float
    max_constraint_violation: float
    violations: list[dict]
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray  # actuation torques; see dynamics_nodes
    dt: float
    joint_names: list[str]
    actuated: list[str]
    dynamics_nodes: tuple[int, ...]  # where Newton's laws hold; tau elsewhere is extrapolated
    x: np.ndarray = field(repr=False)  # the raw decision vector, for warm starts
    starts: tuple[dict, ...] = ()  # with solve_multistart: every start tried, and how it ended
    # Each interval re-integrated with the solved torques, against the nodes (None: not computed)
    discretisation_error: DiscretisationError | None = None
    solver: str = "ipopt"  # one of spacetime.solvers.dispatch.SOLVERS
    log: tuple[dict, ...] = field(default=(), repr=False)  # witkin-kass: one entry per iteration
    # Contact forces (N, world axes at the frame's origin) by frame, (n, axes), on the grid like tau
    forces: dict[str, np.ndarray] = field(default_factory=dict)
    # with solve_multistart: the starts' order, the objective's lower bound and which start certified
    multistart: dict = field(default_factory=dict)
    # Force elements (spacetime.problem.forces): each state and control by name, (n,) at every node,
    # and the generalized forces they apply, (n, nv) on the grid like tau; empty without elements
    states: dict[str, np.ndarray] = field(default_factory=dict)
    controls: dict[str, np.ndarray] = field(default_factory=dict)
    element_tau: np.ndarray | None = None

    def state(self, name: str) -> np.ndarray:
        """A force element's state at every node, (n,), by its name."""
        if name not in self.states:
            raise ProblemError(f"{self.problem}: no force-element state '{name}'; states: "
                               f"{', '.join(self.states) or 'none'}")
        return self.states[name]

    def control(self, name: str) -> np.ndarray:
        """A force element's control at every node, (n,), by its name."""
        if name not in self.controls:
            raise ProblemError(f"{self.problem}: no force-element control '{name}'; controls: "
                               f"{', '.join(self.controls) or 'none'}")
        return self.controls[name]

    @property
    def period(self) -> float:
        return float(self.t[-1])

    @property
    def nodes(self) -> int:
        return len(self.t)

    @property
    def max_abs_torque(self) -> float:
        """Largest actuation magnitude at the nodes where Newton's laws hold (N m at revolute joints, N at
        prismatic ones; `results.force_words` keeps them apart)."""
        return float(np.abs(self.tau[list(self.dynamics_nodes)]).max()) if self.tau.size else 0.0


@dataclass(frozen=True)
class MultiphaseSolution:
    """A solved multiphase motion: one `Solution` per phase (each on its own time grid from 0;
    status, iterations and times are the whole solve's) and the totals."""

    problem: str
    status: str
    success: bool
    iterations: int
    solve_time_s: float
    build_time_s: float
    objective: float  # the sum of the phases' objectives
    max_constraint_violation: float
    violations: list[dict]  # module names prefixed with the phase's name; transitions as "transition(a -> b)"
    phases: tuple[Solution, ...]
    phase_names: tuple[str, ...]
    periodic: bool
    x: np.ndarray = field(repr=False)
    transitions: tuple[str, ...] = ()  # each phase's transition by name ("function" for a casadi.Function)

    @property
    def period(self) -> float:
        """The whole motion's duration (s): the stride, when periodic."""
        return float(sum(p.period for p in self.phases))

    @property
    def max_abs_torque(self) -> float:
        return max(p.max_abs_torque for p in self.phases)

    def phase(self, name: str) -> Solution:
        if name not in self.phase_names:
            raise ProblemError(f"{self.problem}: no phase '{name}'; phases: {', '.join(self.phase_names)}")
        return self.phases[self.phase_names.index(name)]



def solution_at(problem: Problem, nlp: NLP, nodes: Nodes, run: SolverRun, violation_tolerance: float = 1e-6,
                x: np.ndarray | None = None) -> Solution:
    """The Solution of `problem` where a solver's `run` ended: its objective and violations and the
    node-wise quantities (`nodes`, in terms of `nlp`'s variables) at `x` (default `run.x`; a phase's
    own slice of a multiphase run's x, `nlp` then being that phase's part). Every solver's
    answer becomes a Solution here."""
    x = run.x if x is None else x
    evaluate = casadi.Function("nodes", [nlp.x], [nodes.q, nodes.v, nodes.a, nodes.tau, nodes.dt, nodes.time])
    q, v, a, tau, dt, t = (np.array(value) for value in evaluate(x))
    actuated = [problem.model.velocity_index(j) for j in problem.actuated]
    dt = float(dt.item())
    tau = _on_grid(tau[actuated, :].T, nodes.dynamics_nodes, nodes.n)
    forces = {frame: _on_grid(np.array(casadi.Function("force", [nlp.x], [f])(x)).T, nodes.dynamics_nodes, nodes.n)
              for frame, f in nodes.forces.items()}
    elements = {}
    if nodes.x is not None:
        states, controls, element_tau = (np.array(value) for value in casadi.Function(
            "elements", [nlp.x], [nodes.x, nodes.u, nodes.element_tau])(x))
        elements = {"states": {name: states[i].copy() for i, name in enumerate(nodes.state_names)},
                    "controls": {name: controls[i].copy() for i, name in enumerate(nodes.control_names)},
                    "element_tau": _on_grid(element_tau.T, nodes.dynamics_nodes, nodes.n)}
    return Solution(
        problem=problem.name, status=run.status, success=run.success,
        iterations=run.iterations, solve_time_s=run.solve_time_s, build_time_s=run.build_time_s,
        **objective_and_violations(nlp, x, violation_tolerance), t=t.ravel(), q=q.T, v=v.T, a=a.T, tau=tau, dt=dt,
        joint_names=problem.model.joint_names, actuated=list(problem.actuated),
        dynamics_nodes=nodes.dynamics_nodes, x=x, solver=run.solver, log=run.log, forces=forces, **elements)


def objective_and_violations(nlp: NLP, x: np.ndarray, tolerance: float) -> dict:
    """objective, max_constraint_violation and violations (the largest first) of `nlp` at x.

    f and g are recomputed at x: when IPOPT stops before its first iterate (an invalid number at
    the start) it returns f = 0 and g = 0, which would look like a perfect solution.
    """
    f, g = casadi.Function("f_g", [nlp.x], [nlp.f, nlp.g])(x)
    g = np.array(g).ravel()
    excess = np.concatenate([[0.0], nlp.lbg - g, g - nlp.ubg, nlp.lbx - x, x - nlp.ubx])
    return {"objective": float(f), "max_constraint_violation": float(np.nan_to_num(excess, nan=np.inf).max()),
            "violations": _worst(nlp.violations(g, x, tolerance))}


def with_discretisation_error(problem: Problem, solution: Solution) -> Solution:
    """The solution with its `discretisation_error`; None (and a warning) where it cannot be had."""
    if not np.all(np.isfinite(solution.q)) or not np.all(np.isfinite(solution.v)):
        return solution
    try:
        error = discretisation_error(problem, solution)
    except SpacetimeError as exc:
        log.warning("%s: no discretisation error: %s", problem.name, exc)
        return solution
    return dataclasses.replace(solution, discretisation_error=error)


def _worst(violations: list[dict], count: int = 50) -> list[dict]:
    """The `count` largest violations, largest first: what a user must fix first."""
    def excess(v: dict) -> float:
        return max(v["lower"] - v["value"], v["value"] - v["upper"])
    return sorted(violations, key=excess, reverse=True)[:count]


def _on_grid(values: np.ndarray, at: tuple[int, ...], n: int) -> np.ndarray:
    """Values known at nodes `at`, on the whole grid: linear extrapolation to the missing ends.

    Only for display and files: at the end nodes of a finite-difference phase no dynamics is
    imposed (they are impact instants), so there is no torque to report there.
    """
    full = np.empty((n, values.shape[1]))
    full[list(at)] = values
    for k in range(n):
        if k not in at:
            i, j = (at[0], at[1]) if k < at[0] else (at[-1], at[-2])
            full[k] = values[at.index(i)] + (k - i) / (j - i) * (values[at.index(j)] - values[at.index(i)])
    return full
