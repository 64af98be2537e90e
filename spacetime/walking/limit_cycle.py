"""Period-one gaits of a walker: the step-to-step (Poincare) map, its fixed point, its stability.

The map P takes the state x = (q, v) just after a heel strike to the state just after the next one
(`spacetime.walking.simulate` integrates the step). A period-one gait (a limit cycle of the hybrid
dynamics) is a fixed point x* = P(x*); it is found by Newton shooting on P(x) - x, with the
Jacobian of P by central finite differences. The eigenvalues of that Jacobian at x* are the gait's
Floquet multipliers: small deviations from the gait shrink by these factors per step, so the gait
is (locally, orbitally) stable when they all lie inside the unit circle.

Structurally zero multipliers. P is written on the full state space R^(2n), not on the impact
surface itself, which costs some multipliers that are zero whatever the walker:

- one for the direction of the flow f(x*): starting a little later along the same orbit lands on
  the same next heel strike, so DP f(x*) = 0. Equivalently, the image of P lies on the impact
  surface (the swing foot on the slope), a hypersurface, so DP has rank at most 2n - 1. The other
  2n - 1 multipliers are those of the map restricted to that surface.
- one more when the feet carry no mass (Garcia et al.'s simplest walker, leg mass -> 0 at a = 0):
  the impact then fixes the new swing leg's velocity from the stance leg's, so the velocity after
  impact spans one dimension instead of two. With a small but finite foot mass this multiplier is
  small rather than exactly zero.

They sit at |lambda| ~ 0 (to the finite-difference error), below the unit circle, so they never
change the stable/unstable verdict; `floquet_multipliers` lists all 2n, largest magnitude first,
so the structurally zero ones come last.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi
import numpy as np
from numpy.typing import ArrayLike

from spacetime.errors import ProblemError, SolverError, SpacetimeError
from spacetime.walking.simulate import (ATOL, MAX_STEP_TIME, RTOL, SAMPLES_PER_STEP, Step, TorqueLaw, check_settings,
                       check_state, StanceDynamics, state_after_step, step_from)
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: Walker's result hooks import this module, so no import back
    from spacetime.walking.walker import Walker

log = logging.getLogger(__name__)

# Central differences: the truncation error is O(h^2) and the integrator's error (~1e-12 at the
# default tolerances) is divided by h; h = 1e-5 balances the two near 1e-8 in the Jacobian's entries.
FINITE_DIFFERENCE_STEP = 1e-5
TOLERANCE = 1e-10  # largest |P(x) - x| (rad, rad/s) accepted as a fixed point
MAX_ITERATIONS = 30
# The stability of a solved gait (`stride_stability`, `spacetime.studies.search`). Largest torque (N m) of a
# passive optimum: IPOPT leaves the passive gait with ~1e-7 N m (measured, 30-100 nodes); the
# actuated optima of the compass walker need 0.1 N m or more.
PASSIVE_TORQUE = 1e-3
# Newton tolerance of a replay's fixed point (rad, rad/s): the replayed torques have a kink at every
# node, where the integrator loses digits; Newton stalls at 2-6e-10 (measured) where the passive gait
# reaches 1e-10. A fixed point to 1e-8 moves the multipliers by ~5e-7.
REPLAY_TOLERANCE = 1e-8
STEP_TIME_FACTOR = 2.0  # a simulated step longer than this many solved periods ends the shooting
# A solved heel strike whose swing foot meets the slope slower than this (m/s, normal to the slope)
# grazes it: the simulator's strike event (the foot crossing the slope downward) then appears or
# vanishes under small perturbations, and the step-to-step map has no derivative there.
GRAZING_SPEED = 1e-3


@dataclass(frozen=True, eq=False)  # eq=False: array fields; identity is the useful equality
class LimitCycle:
    """A period-one gait: the state just after heel strike that the next step reproduces."""

    q: np.ndarray  # rad, just after heel strike
    v: np.ndarray  # rad/s, just after heel strike
    period: float  # s, heel strike to heel strike
    step_length: float  # m along the slope, stance foot to the landing swing foot
    floquet_multipliers: np.ndarray  # complex, (2n,), largest magnitude first
    stable: bool  # every multiplier strictly inside the unit circle
    step: Step  # the gait's one step, sampled
    jacobian: np.ndarray  # (2n, 2n) Jacobian of the step-to-step map at (q, v)
    residual: float  # max |P(x) - x| at the fixed point (rad, rad/s)
    iterations: int  # Newton iterations taken

    @property
    def speed(self) -> float:
        """Mean walking speed along the slope (m/s)."""
        return self.step_length / self.period


class _StepToStepMap:
    """P(x) for one walker and torque law, with the settings of every step it takes."""

    def __init__(self, walker: Walker, torque: TorqueLaw | None, max_step_time: float, samples: int,
                 rtol: float, atol: float):
        self.dynamics = StanceDynamics(walker, torque)
        self.n = self.dynamics.n
        self.settings = (max_step_time, samples, 0.0, rtol, atol)

    def step(self, x: np.ndarray) -> Step:
        return step_from(self.dynamics, x[: self.n], x[self.n:], *self.settings)

    def __call__(self, x: np.ndarray) -> np.ndarray:  # the step's end only: Newton and the Jacobian need no samples
        max_step_time, _, _, rtol, atol = self.settings
        return state_after_step(self.dynamics, x[: self.n], x[self.n:], max_step_time, rtol, atol)

    def jacobian(self, x: np.ndarray, h: float) -> np.ndarray:
        return _central_differences(self, x, h)


class _StrideMap:
    """The return map of a stride: each phase's step (its walker, its torque law) in turn, the
    heel strike of each landing in the next walker's coordinates."""

    def __init__(self, walkers: list[Walker], torques: list[TorqueLaw | None], max_step_times: list[float],
                 samples: int, rtol: float, atol: float):
        self.maps = [_StepToStepMap(walker, torque, limit, samples, rtol, atol)
                     for walker, torque, limit in zip(walkers, torques, max_step_times)]
        self.n = self.maps[0].n

    def steps(self, x: np.ndarray) -> list[Step]:
        taken = []
        for step_map in self.maps:
            taken.append(step_map.step(x))
            x = taken[-1].state_after_strike
        return taken

    def __call__(self, x: np.ndarray) -> np.ndarray:
        for step_map in self.maps:
            x = step_map(x)
        return x

    def jacobian(self, x: np.ndarray, h: float) -> np.ndarray:
        return _central_differences(self, x, h)


def _central_differences(function, x: np.ndarray, h: float) -> np.ndarray:
    """Jacobian of function(x) by central differences, entry i perturbed by h * max(1, |x_i|)."""
    columns = []
    for i in range(x.size):
        dx = np.zeros(x.size)
        dx[i] = h * max(1.0, abs(x[i]))
        columns.append((function(x + dx) - function(x - dx)) / (2 * dx[i]))
    return np.column_stack(columns)


def _check_difference_step(finite_difference_step: float) -> None:
    if not (math.isfinite(finite_difference_step) and 0 < finite_difference_step < 0.1):
        raise ProblemError(f"finite_difference_step must be between 0 and 0.1 (relative), got "
                           f"{finite_difference_step}")


def _check_newton(tolerance: float, max_iterations: int) -> None:
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise ProblemError(f"tolerance must be a positive number (rad, rad/s), got {tolerance}")
    if int(max_iterations) != max_iterations or max_iterations < 1:
        raise ProblemError(f"max_iterations must be a positive integer, got {max_iterations}")


def poincare_map(walker: Walker, q: ArrayLike, v: ArrayLike, torque: TorqueLaw | None = None, *,
                 max_step_time: float = MAX_STEP_TIME, rtol: float = RTOL,
                 atol: float = ATOL) -> tuple[np.ndarray, np.ndarray]:
    """The state just after the next heel strike, from (q, v); SolverError if the step fails."""
    q, v = check_state(walker, q, v)
    check_settings(max_step_time, 2, rtol, atol)
    x = _StepToStepMap(walker, torque, max_step_time, 2, rtol, atol)(np.concatenate([q, v]))
    return x[: q.size], x[q.size:]


def poincare_jacobian(walker: Walker, q: ArrayLike, v: ArrayLike, torque: TorqueLaw | None = None, *,
                      finite_difference_step: float = FINITE_DIFFERENCE_STEP,
                      max_step_time: float = MAX_STEP_TIME, rtol: float = RTOL,
                      atol: float = ATOL) -> np.ndarray:
    """(2n, 2n) Jacobian of the step-to-step map at (q, v), by central differences.

    Entry i is perturbed by finite_difference_step * max(1, |x_i|).
    """
    q, v = check_state(walker, q, v)
    check_settings(max_step_time, 2, rtol, atol)
    _check_difference_step(finite_difference_step)
    step_map = _StepToStepMap(walker, torque, max_step_time, 2, rtol, atol)
    return step_map.jacobian(np.concatenate([q, v]), finite_difference_step)


def floquet_multipliers(jacobian: np.ndarray) -> np.ndarray:
    """Eigenvalues of a step-to-step Jacobian, as complex numbers, largest magnitude first."""
    eigenvalues = np.linalg.eigvals(np.asarray(jacobian, dtype=float)).astype(complex)
    return eigenvalues[np.argsort(-np.abs(eigenvalues), kind="stable")]


def find_limit_cycle(walker: Walker, q0: ArrayLike, v0: ArrayLike, torque: TorqueLaw | None = None, *,
                     tolerance: float = TOLERANCE, max_iterations: int = MAX_ITERATIONS,
                     finite_difference_step: float = FINITE_DIFFERENCE_STEP,
                     max_step_time: float = MAX_STEP_TIME, samples: int = SAMPLES_PER_STEP,
                     rtol: float = RTOL, atol: float = ATOL) -> LimitCycle:
    """The period-one gait nearest the guess (q0, v0), a state just after heel strike.

    Newton shooting on P(x) - x with a finite-difference Jacobian; a step that would fall or
    raise the residual is halved (up to six times). SolverError when the guess cannot take a step
    or Newton does not reach `tolerance` within `max_iterations`.
    """
    q0, v0 = check_state(walker, q0, v0)
    check_settings(max_step_time, samples, rtol, atol)
    step_map = _StepToStepMap(walker, torque, max_step_time, int(samples), rtol, atol)
    x, residual, iterations, jacobian, multipliers = _shoot(
        step_map, np.concatenate([q0, v0]), tolerance, max_iterations, finite_difference_step,
        "find_limit_cycle", "period-one gait")
    step = step_map.step(x)
    n = step_map.n
    return LimitCycle(q=x[:n].copy(), v=x[n:].copy(), period=step.period, step_length=step.step_length,
                      floquet_multipliers=multipliers, stable=bool(np.all(np.abs(multipliers) < 1.0)),
                      step=step, jacobian=jacobian, residual=residual, iterations=iterations)



@dataclass(frozen=True, eq=False)
class StrideCycle:
    """A periodic stride of several steps, each of its own walker (and torque law): the state at
    the start of the first step that the stride reproduces."""

    q: np.ndarray  # rad, just after the heel strike that starts the stride (the first walker's coordinates)
    v: np.ndarray  # rad/s
    periods: tuple[float, ...]  # s, each step
    step_lengths: tuple[float, ...]  # m, each step
    floquet_multipliers: np.ndarray  # complex, (2n,), of the whole stride's return map, largest magnitude first
    stable: bool
    steps: tuple[Step, ...]
    jacobian: np.ndarray  # (2n, 2n) Jacobian of the stride's return map at (q, v)
    residual: float
    iterations: int

    @property
    def period(self) -> float:
        return float(sum(self.periods))


def find_stride_cycle(walkers: Sequence[Walker], q0: ArrayLike, v0: ArrayLike,
                      torques: Sequence[TorqueLaw | None] | None = None, *, tolerance: float = TOLERANCE,
                      max_iterations: int = MAX_ITERATIONS, finite_difference_step: float = FINITE_DIFFERENCE_STEP,
                      max_step_time: float | Sequence[float] = MAX_STEP_TIME, samples: int = SAMPLES_PER_STEP,
                      rtol: float = RTOL, atol: float = ATOL) -> StrideCycle:
    """The periodic stride nearest (q0, v0) of the steps of `walkers` taken in turn (each walker's
    heel strike lands in the next one's coordinates: `Walker.compass_pair`), with `torques` (one
    law per step, t since that step's heel strike; None: passive). Its return map is the
    composition of the steps' maps; the fixed point is found by Newton shooting, the Jacobian by
    central differences, as `find_limit_cycle` does for one step. With one walker it is that."""
    walkers = list(walkers)
    if not walkers:
        raise ProblemError("find_stride_cycle: no walkers")
    torques = [None] * len(walkers) if torques is None else list(torques)
    limits = [max_step_time] * len(walkers) if np.ndim(max_step_time) == 0 else list(max_step_time)
    if len(torques) != len(walkers) or len(limits) != len(walkers):
        raise ProblemError(f"find_stride_cycle: {len(walkers)} walkers, {len(torques)} torque laws and "
                           f"{len(limits)} max_step_time values; give one of each per step")
    sizes = {(w.model.nq, w.model.nv) for w in walkers}
    if len(sizes) != 1:
        raise ProblemError(f"find_stride_cycle: the walkers' states differ in size ({sorted(sizes)}); the heel "
                           "strike of each must land in the next one's coordinates")
    q0, v0 = check_state(walkers[0], q0, v0)
    for limit in limits:
        check_settings(limit, samples, rtol, atol)
    stride_map = _StrideMap(walkers, torques, limits, int(samples), rtol, atol)
    x, residual, iterations, jacobian, multipliers = _shoot(
        stride_map, np.concatenate([q0, v0]), tolerance, max_iterations, finite_difference_step,
        "find_stride_cycle", "periodic stride")
    steps = tuple(stride_map.steps(x))
    n = stride_map.n
    return StrideCycle(q=x[:n].copy(), v=x[n:].copy(), periods=tuple(s.period for s in steps),
                       step_lengths=tuple(s.step_length for s in steps), floquet_multipliers=multipliers,
                       stable=bool(np.all(np.abs(multipliers) < 1.0)), steps=steps, jacobian=jacobian,
                       residual=residual, iterations=iterations)


def torque_replay(walker: Walker, t: np.ndarray, tau: np.ndarray, actuated: list[str]) -> TorqueLaw:
    """The torque law tau(time since heel strike) of a solution: linear between its nodal torques,
    held at the end values outside them; the unactuated joints get none.

    Linear, as trapezoidal collocation implies (its rule is exact for accelerations linear in
    time). A cubic spline through the same nodal torques was tried: it is 3-5 times faster to
    integrate (no kink at every node) but moved the replayed fixed point of the 7-10 N m gaits
    100 times farther from the solved state (3e-3 against 4e-5 rad(/s) at 100 nodes) and their
    largest multipliers by up to 0.2. So the replay's multipliers of large-torque gaits carry
    that uncertainty, and a verdict from a multiplier near 1 is not robust."""
    t, tau = np.asarray(t, dtype=float), np.asarray(tau, dtype=float)
    columns = [walker.model.velocity_index(joint) for joint in actuated]
    n = walker.model.nv

    def law(time_since_strike: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        torques = np.zeros(n)
        for k, column in enumerate(columns):
            torques[column] = np.interp(time_since_strike, t, tau[:, k])
        return torques

    return law


@dataclass(frozen=True, eq=False)
class StrideStability:
    """The Floquet multipliers of a solved periodic stride, or why there are none.

    `kind`: "passive" (every step's torques below PASSIVE_TORQUE: the passive walkers' stride) or
    "open-loop torque replay" (each step driven by its solved torques as a function of the time
    since its heel strike, `torque_replay`, with no feedback: an unstable replay says the gait
    needs control, not that it cannot be walked)."""

    kind: str
    cycle: StrideCycle | None
    reason: str | None  # why no cycle, or None
    distance_from_solution: float | None  # max |x* - x0| (rad, rad/s), x0 the solution's first node

    @property
    def floquet_multipliers(self) -> np.ndarray | None:
        return None if self.cycle is None else self.cycle.floquet_multipliers

    @property
    def stable(self) -> bool | None:
        return None if self.cycle is None else self.cycle.stable

    def as_dict(self) -> dict[str, Any]:
        """result.json's record (without the multipliers, which go beside it)."""
        cycle = self.cycle
        record = {"found": cycle is not None, "reason": self.reason, "kind": self.kind,
                  "distance_from_initial_state": self.distance_from_solution}
        if cycle is not None:
            record.update(period_s=cycle.period, periods_s=list(cycle.periods), step_lengths_m=list(cycle.step_lengths),
                          step_length_m=float(sum(cycle.step_lengths)),
                          initial_state={"q": cycle.q.tolist(), "v": cycle.v.tolist()},
                          residual=cycle.residual, iterations=cycle.iterations)
        return record


def stride_stability(solution, walkers: Sequence[Walker | None]) -> StrideStability:
    """The Floquet multipliers of a solved periodic multiphase motion (`MultiphaseSolution`) whose
    phases are walker steps joined by heel strikes: the fixed point of the stride's return map
    (`find_stride_cycle`) found from the solution's first node, with each phase's torques replayed
    by time (or none when the stride is passive, see `StrideStability`); `walkers`: one per
    phase. Never raises for a stride without one: `reason` says why."""
    phases, walkers = list(solution.phases), list(walkers)
    if len(walkers) != len(phases):
        raise ProblemError(f"{solution.problem}: {len(walkers)} walkers for {len(phases)} phases; give one per phase")
    passive = max(p.max_abs_torque for p in phases) < PASSIVE_TORQUE
    kind = "passive" if passive else "open-loop torque replay"
    missing = None
    if not solution.periodic:
        missing = "the motion is not periodic"
    elif any(w is None for w in walkers):
        missing = "a phase has no walker"
    elif any(t != "heel_strike" for t in solution.transitions):
        missing = "not every transition is a heel strike"
    elif not solution.success:
        missing = f"not searched: the solve did not succeed ({solution.status})"
    else:
        for walker, phase, name in zip(walkers, phases, solution.phase_names):
            speed = _swing_foot_normal_speed(walker, phase.q[-1], phase.v[-1])
            if speed > -GRAZING_SPEED:
                missing = (f"phase '{name}' ends in a grazing heel strike (the swing foot meets the slope at "
                           f"{speed:.2g} m/s normal to it): the step-to-step map has no derivative there")
                break
    if missing is not None:
        return StrideStability(kind, None, missing, None)
    torques = [None if passive else torque_replay(w, p.t, p.tau, list(p.actuated)) for w, p in zip(walkers, phases)]
    x0 = np.concatenate([phases[0].q[0], phases[0].v[0]])
    try:
        cycle = find_stride_cycle(walkers, phases[0].q[0], phases[0].v[0], torques,
                                  max_step_time=[STEP_TIME_FACTOR * p.period for p in phases],
                                  **({} if passive else {"tolerance": REPLAY_TOLERANCE}))
    except SpacetimeError as exc:
        return StrideStability(kind, None, f"no fixed point: {exc}", None)
    distance = float(np.abs(np.concatenate([cycle.q, cycle.v]) - x0).max())
    return StrideStability(kind, cycle, None, distance)


def _swing_foot_normal_speed(walker: Walker, q: np.ndarray, v: np.ndarray) -> float:
    """The swing foot's velocity normal to the slope (m/s, < 0: coming down) at (q, v)."""
    symbol = casadi.SX.sym("q", walker.nq)
    height = walker.swing_foot_position(symbol)[1]
    rate = casadi.Function("swing_foot_normal_speed", [symbol], [casadi.jacobian(height, symbol)])
    return float(np.array(rate(q)).ravel() @ np.asarray(v, dtype=float))


def _shoot(step_map, x: np.ndarray, tolerance: float, max_iterations: int, finite_difference_step: float,
           who: str, gait: str) -> tuple[np.ndarray, float, int, np.ndarray, np.ndarray]:
    """The fixed point of step_map nearest x (`_fixed_point`), its residual and iterations, and
    the map's Jacobian and Floquet multipliers there."""
    _check_newton(tolerance, max_iterations)
    _check_difference_step(finite_difference_step)
    x, residual, iterations = _fixed_point(step_map, x, tolerance, max_iterations, finite_difference_step, who, gait)
    jacobian = step_map.jacobian(x, finite_difference_step)
    return x, residual, iterations, jacobian, floquet_multipliers(jacobian)


def _fixed_point(step_map, x: np.ndarray, tolerance: float, max_iterations: int, finite_difference_step: float,
                 who: str, gait: str) -> tuple[np.ndarray, float, int]:
    """Newton shooting on step_map(x) - x from x: (fixed point, residual, iterations); SolverError
    naming `who` when it cannot take a step or does not converge. A Newton step that would fall or
    raise the residual is halved (up to six times)."""
    try:
        residual_vector = step_map(x) - x
    except SolverError as failure:
        raise SolverError(f"{who}: the initial guess does not take a step ({failure}); "
                          "start from a state just after a heel strike nearer the gait, for "
                          "example one from a forward simulation") from None
    residual = float(np.abs(residual_vector).max())
    iterations = 0
    identity = np.eye(x.size)
    while residual > tolerance:
        if iterations == max_iterations:
            raise SolverError(f"{who}: Newton shooting did not converge in {max_iterations} "
                              f"iterations: |P(x) - x| = {residual:.3g} > tolerance {tolerance:g} "
                              f"(x = {x}); try a guess nearer the gait, more iterations, or a "
                              "looser tolerance")
        iterations += 1
        jacobian = step_map.jacobian(x, finite_difference_step)
        try:
            newton = np.linalg.solve(jacobian - identity, -residual_vector)
        except np.linalg.LinAlgError:
            raise SolverError(f"{who}: the step-to-step Jacobian has a multiplier at 1 "
                              f"(singular Newton matrix) at x = {x}; the gait is at a bifurcation "
                              f"or the guess is far from any {gait}") from None
        for halving in range(7):
            trial = x + newton / 2**halving
            try:
                trial_residual_vector = step_map(trial) - trial
            except SolverError:
                continue
            trial_residual = float(np.abs(trial_residual_vector).max())
            if trial_residual < residual:
                break
        else:
            raise SolverError(f"{who}: Newton shooting stalled at |P(x) - x| = {residual:.3g} "
                              f"after {iterations} iterations (x = {x}): no step along the Newton "
                              "direction reduced it; the guess may be far from a gait or the tolerance "
                              "below the integrator's accuracy")
        x, residual_vector, residual = trial, trial_residual_vector, trial_residual
        log.debug("%s: iteration %d, |P(x) - x| = %.3g (step halved %d times)",
                  who, iterations, residual, halving)

    return x, residual, iterations
