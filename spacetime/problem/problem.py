"""A motion problem: a model, a transcription, constraint modules and objective modules."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi
import numpy as np

from spacetime.problem import constraints as _constraints  # noqa: F401  (registers the built-in modules)
from spacetime.problem import objectives as _objectives  # noqa: F401
from spacetime.problem.contacts import Contact, add_contacts, check_contacts
from spacetime.errors import ProblemError
from spacetime.limits import MAX_ANGLE, MAX_DISTANCE, MAX_DURATION, MAX_RATE, check_bound
from spacetime.model.model import Model
from spacetime.problem.modules import Constraint, Module, Objective
from spacetime.nlp.nlp import NLP
from spacetime.transcriptions.bspline import BSpline
from spacetime.transcriptions.transcription import (FiniteDifferences, Guess, HermiteSimpson, MultipleShooting, Nodes,
                            Trapezoidal, node_fractions)
from spacetime.walking.walker import Walker

# dt is positive; a step is not a fraction of a millisecond. Upper bounds come from modules.
MIN_TIME_STEP = 1e-5


@dataclass
class Problem:
    """What to solve. `model` may be omitted when `walker` is given (its stance model is used)."""

    constraints: list[Module] = field(default_factory=list)
    objectives: list[Module] = field(default_factory=list)
    transcription: FiniteDifferences | Trapezoidal | HermiteSimpson | MultipleShooting | BSpline = field(
        default_factory=FiniteDifferences)
    walker: Walker | None = None
    model: Model | None = None
    actuated: list[str] | None = None  # one-DoF joints with a motor; default all of them
    name: str = "problem"
    contacts: list[Contact] = field(default_factory=list)  # frames held on the ground (spacetime.problem.contacts)

    def __post_init__(self):
        if self.model is None:
            if self.walker is None:
                raise ProblemError(f"{self.name}: give a model or a walker")
            self.model = self.walker.model
        one_dof = [j for j in self.model.joint_names if self.model.pinocchio.joints[self.model.joint_id(j)].nv == 1]
        if self.actuated is None:
            self.actuated = one_dof
        for joint in self.actuated:
            if joint not in one_dof:
                raise ProblemError(f"{self.name}: actuated joint '{joint}' is not a one-DoF joint of the "
                                   f"model; joints: {', '.join(one_dof)}")
        for module, base in [(m, Constraint) for m in self.constraints] + [(m, Objective) for m in self.objectives]:
            if not isinstance(module, base):
                raise ProblemError(f"{self.name}: {module!r} is not a {base.__name__.lower()} module "
                                   f"(a spacetime.{base.__name__})")
        check_contacts(self)
        if not self.objectives:
            raise ProblemError(f"{self.name}: no objective; add one, for example TorqueSquared()")

    @property
    def periodic(self) -> bool:
        """Whether a Periodicity constraint closes the motion onto its start: its duration is a period."""
        return any(isinstance(m, _constraints.Periodicity) for m in self.constraints)

    def require_walker(self, module: str) -> Walker:
        if self.walker is None:
            raise ProblemError(f"{self.name}: module '{module}' needs a walker (ground, feet, heel strike)")
        return self.walker

    def duration_bounds(self) -> tuple[float, float]:
        """The tightest bounds the Duration modules put on the motion's duration (s)."""
        bounds = [(m.lower, m.upper) for m in self.constraints if isinstance(m, _constraints.Duration)]
        return (max([lo for lo, _ in bounds], default=0.0), min([hi for _, hi in bounds], default=math.inf))

    def lower_bound(self) -> float | None:
        """The least value the objective can take: the sum over its terms of weight times each
        term's declared `lower_bound` (`spacetime.problem.modules.Module`), or None when a term declares
        none (or has a negative weight). A solution that reaches it is a global optimum."""
        total = 0.0
        for objective in self.objectives:
            declared = getattr(objective, "lower_bound", None)
            value = declared(self) if callable(declared) else declared
            if value is None:
                return None
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ProblemError(f"{self.name}: objective '{objective.name}' declares lower_bound {value!r}; "
                                   "it must be a finite number or None")
            weight = getattr(objective, "weight", 1.0)
            if not weight >= 0:
                return None
            total += weight * float(value)
        return total

    def symbols(self) -> type:
        """casadi.MX when the transcription and every module work on MX (`mx_ready`), else SX.

        With MX a per-node function (inverse dynamics, a foot position) mapped over the nodes is
        one call node: its derivatives are generated once, and the NLP builds in a time that
        hardly grows with the node count. With SX every node's operations are inlined.
        """
        ready = [getattr(self.transcription, "mx_ready", False)]
        ready += [module.mx_ready for module in self.constraints + self.objectives]
        return casadi.MX if all(ready) else casadi.SX

    def build(self, guess: Guess, symbols: type | None = None) -> tuple[NLP, Nodes]:
        """The NLP of this problem, with its node-wise quantities (casadi.SX or MX symbols,
        by default `self.symbols()`; the same NLP either way)."""
        nlp = NLP(symbols=self.symbols() if symbols is None else symbols)
        nodes = self.transcription.transcribe(self.model, nlp, guess, (MIN_TIME_STEP, math.inf))
        if self.contacts:
            nodes = add_contacts(self, nodes, nlp)
        unactuated = [i for i in range(self.model.nv)
                      if i not in {self.model.velocity_index(j) for j in self.actuated}]
        if unactuated:
            nlp.constrain("unactuated", nodes.tau[unactuated, :], nodes=nodes.dynamics_nodes)
        for module in self.constraints + self.objectives:
            module.add(self, nodes, nlp)
        return nlp, nodes


def linear_walker_guess(problem: Problem, amplitude: float, rate: float) -> Guess:
    """The seed's guess: leg angles varying linearly between the extremes over the step.

    The stance leg goes from -amplitude to +amplitude and the swing leg the other way, so both
    turn at `rate` (rad/s) and the step lasts 2 amplitude / rate. The angles are given at the
    instants of the transcription's nodes (`node_fractions`), whatever their spacing.
    """
    if not (amplitude > 0 and rate > 0):
        raise ProblemError(f"guess amplitude and rate must be positive, got {amplitude} rad and {rate} rad/s")
    check_bound("linear guess", "amplitude", amplitude, MAX_ANGLE, "rad")
    check_bound("linear guess", "rate", rate, MAX_RATE, "rad/s")
    check_bound("linear guess", "duration 2 amplitude / rate", 2 * amplitude / rate, MAX_DURATION, "s")
    walker = problem.require_walker("linear guess")
    if walker.nq != 2:
        raise ProblemError("the linear leg-angle guess is for two-angle walkers (stance, hip)")
    fractions = node_fractions(problem.transcription)
    n = fractions.size
    stance = amplitude * (2 * fractions - 1)
    swing = -stance
    q = np.vstack([stance, swing - stance])
    return Guess(q=q, dt=2 * amplitude / rate / (n - 1))


def linear_configuration_guess(problem: Problem, q_initial, q_final, duration: float) -> Guess:
    """A guess for a motion between two postures: q varying linearly from q_initial to q_final
    (rad, one value per configuration entry) over `duration` (s). Walker-free: any fixed-base model."""
    q_initial, q_final = (np.asarray(q, dtype=float).ravel() for q in (q_initial, q_final))
    nq = problem.model.nq
    if q_initial.shape != (nq,) or q_final.shape != (nq,):
        raise ProblemError(f"linear configuration guess: initial and final need {nq} values each (rad), got "
                           f"{q_initial.size} and {q_final.size}")
    if not (math.isfinite(duration) and duration > 0):
        raise ProblemError(f"linear configuration guess: duration must be positive (s), got {duration}")
    angles = [joint.idx_q for joint in problem.model.pinocchio.joints[1:]
              if joint.shortname().startswith("JointModelR") and joint.nq == 1]
    others = [i for i in range(nq) if i not in angles]
    for key, q in (("initial", q_initial), ("final", q_final)):
        check_bound("linear configuration guess", f"{key} angle", q[angles], MAX_ANGLE, "rad")
        check_bound("linear configuration guess", f"{key} position", q[others], MAX_DISTANCE, "m")
    check_bound("linear configuration guess", "duration", duration, MAX_DURATION, "s")
    fractions = node_fractions(problem.transcription)  # Hermite-Simpson's midpoints included
    q = q_initial[:, None] + np.outer(q_final - q_initial, fractions)
    return Guess(q=q, dt=duration / (fractions.size - 1))  # the increment between those nodes
