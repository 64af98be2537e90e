"""Hybrid forward simulation of a walker: single-stance dynamics, heel strikes, and falls.

A step starts just after a heel strike (or at a given state) and ends at the next one:

1. the stance dynamics M(q) a + h(q, v) = tau are integrated (scipy's DOP853, tight tolerances)
   until the swing foot passes the stance foot (its x along the slope crosses 0 going forward): the
   legs have split. Before that the swing foot may dip through the slope near mid-stance; that foot
   scuffing is ignored, as in the seed paper and in Garcia et al. (ground clearance is assumed);
2. then until the swing foot comes down onto the slope (its height crosses 0 going down): the heel
   strike. Should the swing foot fall back behind the stance foot first, stage 1 resumes;
3. `walker.heel_strike` maps the state through the inelastic impact and swaps the legs.

A step fails, and the simulation stops with a status saying why, when a leg turns beyond 90 degrees
from the slope normal (the walker fell or whirled: the stance leg's angle is the root joint's, the
swing leg's the pitch of the swing foot's frame, which for point feet is the swing leg's own), when
no heel strike comes within `max_step_time`, or when the trailing foot would not leave the ground
after the impact (double support, which this model does not describe).

Everything is generic over `Walker`: the dynamics come from its Pinocchio model (numeric ABA, a few
microseconds a call, rather than the CasADi functions), the events from its swing-foot frame.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from spacetime._seed import (SEED_STANCE_DEG, SEED_STANCE_RATE_DEG_PER_S, SEED_STEPS, SEED_SWING_DEG,  # noqa: F401
                    SEED_SWING_RATE_DEG_PER_S)
from spacetime.errors import ModelError, ProblemError, SolverError
from spacetime.limits import MAX_ANGLE, MAX_RATE, MAX_SIMULATION_STEPS, check_bound, check_memory
from spacetime.model.model import has_mimic_joints, numeric_forward_dynamics
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: Walker's result hooks import this module, so no import back
    from spacetime.walking.walker import Walker

TorqueLaw = Callable[[float, np.ndarray, np.ndarray], np.ndarray]
"""tau = torque(t, q, v), with t the time since the step began (s): the map from one heel strike to
the next then does not depend on when the step happens, so limit cycles are fixed points."""

RTOL = 1e-12
ATOL = 1e-12  # rad and rad/s: states are of order one, so this is also about 1e-12 relative
MAX_STEP_TIME = 5.0  # s; a compass-gait step lasts under a second
SAMPLES_PER_STEP = 101

# Events that start exactly on their surface (the swing foot passes the stance foot at ground
# height when the legs are equal) are judged by the state this much later (s), so rounding in the
# located root cannot fake a crossing at the very start of the next stage.
_NUDGE_TIME = 1e-7
_ON_SURFACE = 1e-9  # m or rad: values this small at a stage's start count as "on the surface"
_MAX_STAGES = 50  # swing foot passing the stance foot back and forth this often is chatter, not walking


class Status(enum.Enum):
    """How a simulation ended."""

    COMPLETED = "completed"  # every requested step ended in a heel strike
    FELL = "fell"  # a leg turned beyond 90 degrees from the slope normal
    NO_HEEL_STRIKE = "no heel strike"  # the swing foot did not land within max_step_time
    NO_LIFT_OFF = "no lift-off"  # after an impact the trailing foot would not leave the ground
    INTEGRATION_FAILED = "integration failed"  # the ODE solver gave up


# eq=False: the fields are arrays, whose == is elementwise; identity is the useful equality here.
@dataclass(frozen=True, eq=False)
class Step:
    """One step, from just after a heel strike (or the initial state) to just after the next one.

    `t`, `q`, `v` sample the continuous phase on an even grid, both ends included; `t` is the time
    since the start of the simulation (s). The last sample is the state just before the impact.
    """

    t: np.ndarray  # (samples,)
    q: np.ndarray  # (samples, nq)
    v: np.ndarray  # (samples, nv)
    q_before_strike: np.ndarray
    v_before_strike: np.ndarray
    q_after_strike: np.ndarray  # relabelled: the next step's stance leg is this step's swing leg
    v_after_strike: np.ndarray
    period: float  # s, from the start of the step to the heel strike
    step_length: float  # m, along the slope: x of the swing foot at the heel strike

    @property
    def start_time(self) -> float:
        return float(self.t[0])

    @property
    def state_after_strike(self) -> np.ndarray:
        """(q, v) just after the heel strike, as one vector."""
        return np.concatenate([self.q_after_strike, self.v_after_strike])


@dataclass(frozen=True, eq=False)
class Simulation:
    """A forward simulation: the steps taken, and how and why it ended."""

    q0: np.ndarray
    v0: np.ndarray
    steps: tuple[Step, ...]
    status: Status
    message: str  # what happened, in words; for a failure: where, and what to try

    @property
    def completed(self) -> bool:
        return self.status is Status.COMPLETED

    def states_after_strike(self) -> np.ndarray:
        """(number of steps, nq + nv): the state (q, v) just after each heel strike."""
        if not self.steps:
            return np.empty((0, self.q0.size + self.v0.size))
        return np.array([step.state_after_strike for step in self.steps])

    def raise_for_status(self) -> Simulation:
        """Return self if every step was taken; otherwise raise SolverError with the message."""
        if not self.completed:
            raise SolverError(self.message)
        return self


class _StepFailed(SolverError):
    """A step that could not be completed; `status` says how it ended."""

    def __init__(self, status: Status, message: str):
        super().__init__(message)
        self.status = status


class StanceDynamics:
    """Numeric single-stance dynamics and the kinematics the events need, for one walker."""

    def __init__(self, walker: Walker, torque: TorqueLaw | None):
        self.walker = walker
        self.model = walker.model.pinocchio
        self.data = self.model.createData()
        if self.model.nq != self.model.nv:
            raise ModelError(f"{walker.model.source}: simulate needs one configuration entry per degree "
                             f"of freedom (revolute joints); this model has nq = {self.model.nq}, "
                             f"nv = {self.model.nv}")
        self.n = self.model.nv
        self.swing_foot_id = walker.model.frame_id(walker.swing_foot)
        self.torque = torque
        self.zero_torque = np.zeros(self.n)
        self.mimic = has_mimic_joints(self.model)  # once, not at each of the integrator's calls

    def tau(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        if self.torque is None:
            return self.zero_torque
        tau = np.asarray(self.torque(t, q, v), dtype=float)
        if tau.shape != (self.n,) or not np.all(np.isfinite(tau)):
            raise ProblemError(f"torque law returned {tau!r} at t = {t:.6g} s; it must return {self.n} "
                               f"finite joint torques (N m), one per degree of freedom")
        return tau

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        q, v = y[: self.n], y[self.n:]
        a = numeric_forward_dynamics(self.model, self.data, q, v, self.tau(t, q, v), mimic=self.mimic)
        return np.concatenate([v, a])

    def swing_foot(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x, z) position of the swing foot in the slope frame, and its rotation matrix."""
        pin.forwardKinematics(self.model, self.data, q)
        placement = pin.updateFramePlacement(self.model, self.data, self.swing_foot_id)
        return placement.translation[[0, 2]], placement.rotation

    # Event functions of the state y = (q, v).
    def swing_foot_x(self, y: np.ndarray) -> float:
        return float(self.swing_foot(y[: self.n])[0][0])

    def swing_foot_height(self, y: np.ndarray) -> float:
        return float(self.swing_foot(y[: self.n])[0][1])

    def stance_leg_margin(self, y: np.ndarray) -> float:
        """pi/2 - |stance leg angle from the slope normal| (the root joint's angle)."""
        return math.pi / 2 - abs(float(y[0]))

    def swing_leg_margin(self, y: np.ndarray) -> float:
        """pi/2 - |pitch of the swing foot's frame|: the swing leg's angle from the slope normal."""
        rotation = self.swing_foot(y[: self.n])[1]
        return math.pi / 2 - abs(math.atan2(rotation[0, 2], rotation[2, 2]))


def _event(function: Callable[[np.ndarray], float], direction: float, t0: float, y0: np.ndarray,
           f0: np.ndarray) -> Callable[[float, np.ndarray], float]:
    value0 = function(y0)
    if abs(value0) < _ON_SURFACE:
        value0 = function(y0 + _NUDGE_TIME * f0)

    def event(t: float, y: np.ndarray) -> float:
        return value0 if t == t0 else function(y)

    event.terminal = True
    event.direction = direction
    return event


def check_state(walker: Walker, q: ArrayLike, v: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) as flat float arrays of the walker's sizes, finite and within bounds; ProblemError if not."""
    q = np.asarray(q, dtype=float).ravel()
    v = np.asarray(v, dtype=float).ravel()
    if q.shape != (walker.model.nq,) or v.shape != (walker.model.nv,):
        raise ModelError(f"walker state: q needs {walker.model.nq} values (rad) and v {walker.model.nv} "
                         f"(rad/s), got {q.size} and {v.size}")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        raise ModelError(f"walker state must be finite, got q = {q}, v = {v}")
    check_bound("walker state", "q", q, MAX_ANGLE, "rad", error=ModelError)
    check_bound("walker state", "v", v, MAX_RATE, "rad/s", error=ModelError)
    return q, v


def _whole(value) -> bool:
    """Whether value is a whole number (an int, or a float without fraction; not inf or NaN)."""
    try:
        return not isinstance(value, bool) and int(value) == value
    except (OverflowError, ValueError, TypeError):
        return False


def check_settings(max_step_time: float, samples: int, rtol: float, atol: float) -> None:
    """Refuse integration settings that cannot work (a non-positive duration or tolerance, < 2 samples)."""
    if not (math.isfinite(max_step_time) and max_step_time > 0):
        raise ProblemError(f"max_step_time must be a positive duration in s, got {max_step_time}")
    if not _whole(samples) or samples < 2:
        raise ProblemError(f"samples per step must be an integer >= 2, got {samples}")
    for name, value in (("rtol", rtol), ("atol", atol)):
        if not (math.isfinite(value) and 0 < value < 1):
            raise ProblemError(f"{name} must be a tolerance between 0 and 1, got {value}")


def _degrees(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.3f}" for x in np.degrees(values)) + "]"


def _integrate_step(dynamics: StanceDynamics, q: np.ndarray, v: np.ndarray, max_step_time: float,
                    rtol: float, atol: float, dense: bool = True):
    """Integrate from (q, v) to the next heel strike; returns (segments, strike time, pre-impact y).

    Without `dense` the segments carry no dense output (None): the same integration, steps and
    located events (the integrator interpolates the step where an event fires either way),
    without an interpolant kept for every step, for a caller that needs the strike only."""
    from scipy.integrate import solve_ivp  # SciPy imported where used: `import spacetime` stays fast

    n = dynamics.n
    t, y = 0.0, np.concatenate([q, v])
    segments = []  # (t_start, t_end, dense output) of each stage
    f = dynamics.rhs(t, y)
    x0 = dynamics.swing_foot_x(y)
    if abs(x0) < _ON_SURFACE:
        x0 = dynamics.swing_foot_x(y + _NUDGE_TIME * f)
    legs_split = x0 > 0
    for _ in range(_MAX_STAGES):
        if t >= max_step_time:
            missing = "did not come down onto the slope" if legs_split else "did not pass the stance foot"
            raise _StepFailed(Status.NO_HEEL_STRIKE, f"no heel strike within max_step_time = "
                              f"{max_step_time:g} s: the swing foot {missing} (q = {_degrees(y[:n])} deg); "
                              "raise max_step_time for a slower gait")
        f = dynamics.rhs(t, y)
        events = [_event(dynamics.stance_leg_margin, -1, t, y, f),
                  _event(dynamics.swing_leg_margin, -1, t, y, f)]
        if legs_split:
            events += [_event(dynamics.swing_foot_height, -1, t, y, f),  # heel strike
                       _event(dynamics.swing_foot_x, -1, t, y, f)]  # back behind the stance foot
        else:
            events += [_event(dynamics.swing_foot_x, +1, t, y, f)]  # the legs split
        solution = solve_ivp(dynamics.rhs, (t, max_step_time), y, method="DOP853", rtol=rtol, atol=atol,
                             events=events, dense_output=dense)
        if solution.status == -1:
            raise _StepFailed(Status.INTEGRATION_FAILED, f"the integrator failed at t = "
                              f"{solution.t[-1]:.6g} s into the step: {solution.message}")
        segments.append((solution.t[0], solution.t[-1], solution.sol))
        fired = [i for i, times in enumerate(solution.t_events) if len(times)]
        if solution.status == 0 or not fired:
            t, y = max_step_time, solution.y[:, -1]
            continue  # reported as no heel strike at the top of the loop
        which = fired[0]
        t, y = float(solution.t_events[which][0]), solution.y_events[which][0]
        if which < 2:
            leg = "stance" if which == 0 else "swing"
            raise _StepFailed(Status.FELL, f"the walker fell: its {leg} leg reached 90 deg from the slope "
                              f"normal {t:.4f} s into the step (q = {_degrees(y[:n])} deg); a passive "
                              "walker falls when it starts outside the basin of attraction of its gait")
        # With equal legs the swing foot's height and x reach 0 at the same instant when the legs
        # close (hip angle 0: the swing foot is at the stance foot). Which root the integrator finds
        # first is then decided by rounding in the last digits of the start, so the
        # geometry decides instead: a heel strike needs the swing foot ahead of the stance foot.
        if legs_split and which == 2 and dynamics.swing_foot_x(y) > _ON_SURFACE:
            return segments, t, y
        legs_split = not legs_split
    raise _StepFailed(Status.INTEGRATION_FAILED, f"the swing foot crossed the stance foot {_MAX_STAGES} "
                      f"times without a heel strike, by t = {t:.6g} s into the step "
                      f"(q = {_degrees(y[:n])} deg)")


def simulate_step(walker: Walker, q: ArrayLike, v: ArrayLike, torque: TorqueLaw | None = None, *,
                  max_step_time: float = MAX_STEP_TIME, samples: int = SAMPLES_PER_STEP,
                  start_time: float = 0.0, rtol: float = RTOL, atol: float = ATOL) -> Step:
    """Take one step from (q, v) to just after the next heel strike; SolverError if it fails.

    The error message says how (a fall, no heel strike within `max_step_time`, no lift-off of the
    trailing foot, or the integrator giving up) and where.
    """
    q, v = check_state(walker, q, v)
    check_settings(max_step_time, samples, rtol, atol)
    return step_from(StanceDynamics(walker, torque), q, v, max_step_time, int(samples), start_time, rtol, atol)


def _strike(dynamics: StanceDynamics, y_strike: np.ndarray, period: float) -> tuple[np.ndarray, ...]:
    """(q, v before, q, v after) the heel strike at the pre-impact state `y_strike`; _StepFailed
    when the trailing foot does not lift off."""
    n = dynamics.n
    q_before, v_before = y_strike[:n].copy(), y_strike[n:].copy()
    walker = dynamics.walker
    lift_off = float(np.array(walker.trailing_foot_velocity(q_before, v_before)).ravel()[1])
    if not lift_off > 0:
        raise _StepFailed(Status.NO_LIFT_OFF, f"no lift-off at the heel strike {period:.4f} s into the step: "
                          f"after the impact the trailing foot moves at {lift_off:.3g} m/s normal to the "
                          f"slope, not away from it, so the walker would enter double support "
                          f"(q = {_degrees(q_before)} deg)")
    q_after, v_after = (np.array(value).ravel() for value in walker.heel_strike(q_before, v_before))
    return q_before, v_before, q_after, v_after


def state_after_step(dynamics: StanceDynamics, q: np.ndarray, v: np.ndarray, max_step_time: float,
                     rtol: float, atol: float) -> np.ndarray:
    """The state (q, v) just after the next heel strike from checked (q, v): `step_from`'s
    `state_after_strike`, to the last bit, without sampling the step (the step-to-step map)."""
    _, period, y_strike = _integrate_step(dynamics, q, v, max_step_time, rtol, atol, dense=False)
    _, _, q_after, v_after = _strike(dynamics, y_strike, period)
    return np.concatenate([q_after, v_after])


def step_from(dynamics: StanceDynamics, q: np.ndarray, v: np.ndarray, max_step_time: float, samples: int,
              start_time: float, rtol: float, atol: float) -> Step:
    """One step of checked (q, v) under prepared dynamics (`simulate_step` checks and prepares them)."""
    n = dynamics.n
    segments, period, y_strike = _integrate_step(dynamics, q, v, max_step_time, rtol, atol)
    q_before, v_before, q_after, v_after = _strike(dynamics, y_strike, period)
    step_length = float(dynamics.swing_foot(q_before)[0][0])

    grid = np.linspace(0.0, period, samples)
    states = np.empty((samples, 2 * n))
    for start, end, dense in segments:
        inside = (grid >= start) & (grid <= end)
        if np.any(inside):
            states[inside] = dense(grid[inside]).T
    states[-1] = y_strike  # exactly the located event, not its interpolation
    return Step(t=start_time + grid, q=states[:, :n], v=states[:, n:], q_before_strike=q_before,
                v_before_strike=v_before, q_after_strike=q_after, v_after_strike=v_after,
                period=period, step_length=step_length)


def simulate(walker: Walker, q0: ArrayLike, v0: ArrayLike, steps: int, torque: TorqueLaw | None = None, *,
             max_step_time: float = MAX_STEP_TIME, samples: int = SAMPLES_PER_STEP,
             rtol: float = RTOL, atol: float = ATOL) -> Simulation:
    """Walk `steps` steps from (q0, v0); a failing step ends the simulation with its status.

    q0, v0 are in the walker's stance coordinates (rad, rad/s). `torque(t, q, v)` gives the joint
    torques (N m), t being the time since the step began; None: a passive walker. The result never
    raises for a fall: check `status` (or call `raise_for_status()`).
    """
    q0, v0 = check_state(walker, q0, v0)
    if not _whole(steps) or steps < 1:
        raise ProblemError(f"steps must be a positive integer, got {steps}")
    check_bound("simulate", "steps", steps, MAX_SIMULATION_STEPS)
    check_settings(max_step_time, samples, rtol, atol)
    # Each step keeps its samples of t, q and v (and the dense output while it is integrated).
    check_memory("simulate", f"{int(steps)} steps of {int(samples)} samples",
                 4 * 8.0 * int(steps) * int(samples) * (1 + 2 * walker.model.nv))
    dynamics = StanceDynamics(walker, torque)
    taken: list[Step] = []
    q, v, t = q0, v0, 0.0
    status, message = Status.COMPLETED, f"{int(steps)} steps taken"
    for index in range(int(steps)):
        try:
            step = step_from(dynamics, q, v, max_step_time, int(samples), t, rtol, atol)
        except _StepFailed as failure:
            status, message = failure.status, f"step {index + 1} of {int(steps)}: {failure}"
            break
        taken.append(step)
        q, v, t = step.q_after_strike, step.v_after_strike, t + step.period
    return Simulation(q0=q0, v0=v0, steps=tuple(taken), status=status, message=message)


def heel_strike_report(simulation: Simulation) -> str:
    """A table of the state just after each heel strike, in degrees, to watch a transient die out.

    The last column is the largest change of (q, v) from the previous strike (rad, rad/s): on a
    stable limit cycle it shrinks geometrically, by about the largest Floquet multiplier per step.
    """
    lines = [f"{'step':>4} {'period s':>9} {'length m':>9}  {'q after strike (deg)':>26}  "
             f"{'v after strike (deg/s)':>26}  {'change':>9}"]
    previous = np.concatenate([simulation.q0, simulation.v0])
    for index, step in enumerate(simulation.steps, start=1):
        state = step.state_after_strike
        change = float(np.abs(state - previous).max())
        lines.append(f"{index:4d} {step.period:9.5f} {step.step_length:9.5f}  "
                     f"{_degrees(step.q_after_strike):>26}  {_degrees(step.v_after_strike):>26}  "
                     f"{change:9.2e}")
        previous = state
    lines.append(f"{simulation.status.value}: {simulation.message}")
    return "\n".join(lines)


def seed_initial_state() -> tuple[np.ndarray, np.ndarray]:
    """The seed paper's initial state for the compass walker: (q, v) in rad and rad/s (spacetime/_seed.py
    says how the paper's words are read)."""
    stance, swing = math.radians(SEED_STANCE_DEG), math.radians(SEED_SWING_DEG)
    stance_rate, swing_rate = math.radians(SEED_STANCE_RATE_DEG_PER_S), math.radians(SEED_SWING_RATE_DEG_PER_S)
    return np.array([stance, swing - stance]), np.array([stance_rate, swing_rate - stance_rate])


def seed_forward_run(walker: Walker, steps: int = SEED_STEPS, **options) -> Simulation:
    """The seed paper's passive forward run: `steps` steps from `seed_initial_state()`."""
    q0, v0 = seed_initial_state()
    return simulate(walker, q0, v0, steps, **options)
