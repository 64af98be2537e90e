"""The jump of Witkin & Kass (1988): a planar three-link body crouches, leaps and lands.

The body is a leg or a "Luxo" lamp: a flat foot (the base, on the ground by its heel and toe),
a shank on an ankle joint and a thigh on a knee joint, with the body's mass at the thigh's top.
Loaded with root="planar-xz" its coordinates are the foot's x, z and pitch (the sole's centre
below the ankle), then "ankle", "knee" and "toe_joint" (rotations about y; positive leans the upper link
forward along +x). Frames: "foot" (on the sole under the ankle), "heel", "toe", "hip" (the body).

The jump is one NLP of phases (`spacetime.problem.multiphase`); by default (take_off="toe",
touch_down="toe") five:
- stance: heel and toe in contact (unilateral forces in the friction cone), starting at rest in a
  given crouch; it ends when the heel is released (q and v continuous);
- push_off: the toe alone in contact, the heel above the ground, the foot rolling about the toe's
  tip (its pitch within max_roll); it ends at take-off, the toe released;
- flight: no contact, the foot above the ground; it ends with the toe on the ground where it will
  rest, the heel still up;
- heel_down: the toe's impact (`impact_transition(model, ["toe"])`) stops it, then the toe is
  held while the heel comes down onto the ground;
- landing: the heel's strike (the impact of heel and toe, the toe already at rest) stops the
  whole foot, then heel and toe hold it; it ends at rest.
With take_off="flat" stance ends at take-off, with touch_down="flat" the flight ends with the sole
flat on the ground at the asked distance and the impact of heel and toe stops it: the three-phase
jump, whose sole must leave and land flat, so that the body has to turn itself in the air.

The impact of heel and toe is regular: the toe segment's hinge
sits above the sole, so the four stopping conditions of heel and toe are independent (two points
of one rigid flat sole would give four conditions for three velocities, a singular KKT system).

`solve_jump` solves the jump and refines the flight's mesh until the flight is the motion its
torques produce (`spacetime.problem.flight` has its invariants; `spacetime.transcriptions.discretisation.reintegrate`
the check).
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from dataclasses import dataclass

import casadi
import numpy as np
import pinocchio as pin
from spacetime._lazy import lazy_module
yourdfpy = lazy_module("yourdfpy")  # imported when a URDF is written

from spacetime.model import urdf_writer as parts
from spacetime.problem.constraints import (Duration, FixedState, FrameAboveGround, FramePosition, JointVelocityRange, Rest,
                          SegmentAngleRange, UrdfJointLimits)
from spacetime.problem.contacts import Contact, impact_transition
from spacetime.errors import ModelError, ProblemError, SolverError
from spacetime.problem.guesses import guess_from_trajectory
from spacetime.solvers.mesh_refinement import MultiphaseMeshRefinement, refine_multiphase_mesh
from spacetime.model.model import Model
from spacetime.problem.modules import register
from spacetime.problem.multiphase import MultiphaseProblem, Phase
from spacetime.solvers.multiphase import solve_multiphase
from spacetime.problem.objectives import TorqueSquared, _Objective
from spacetime.problem.problem import Problem
from spacetime.transcriptions.transcription import Guess, HermiteSimpson

JOINTS = ("ankle", "knee")
# solve_jump builds with SX: solve_jump(leg, 0.3, 1e-3) took 26 s with SX against 51 s with MX (same
# optimum, 858.9; MX took more iterations, 178 + 193 + 69 + 61 against 118 + 61 + 50 + 56), on 2 loaded cores
SYMBOLS = casadi.SX
FEET = ("heel", "toe")


@dataclass(frozen=True)
class JumperParameters:
    """Masses (kg), lengths (m) and moments of inertia about each link's centre of mass (kg m^2)."""

    foot_mass: float = 1.0
    foot_inertia: float = 0.005
    heel: float = 0.08  # behind the ankle, on the sole
    ball: float = 0.1  # the toe joint, ahead of the ankle, at the ankle's height
    toe: float = 0.16  # the toe's tip, ahead of the ankle
    toe_mass: float = 0.3
    toe_inertia: float = 2e-3
    ankle_height: float = 0.05  # above the sole
    shank_mass: float = 1.0
    shank_inertia: float = 0.015  # about its middle (a 0.4 m rod: m l^2 / 12 = 0.013)
    shank_length: float = 0.4
    thigh_mass: float = 1.0
    thigh_inertia: float = 0.015
    thigh_length: float = 0.4
    body_mass: float = 4.0  # a point mass at the thigh's top (the lamp's head, the body on the hip)

    def check(self) -> None:
        for name in ("foot_mass", "shank_mass", "thigh_mass", "toe_mass", "heel", "ball", "shank_length",
                     "thigh_length", "ankle_height"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ModelError(f"jumper: {name} must be positive and finite, got {value}")
        for name in ("foot_inertia", "shank_inertia", "thigh_inertia", "toe_inertia", "body_mass"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ModelError(f"jumper: {name} must be non-negative and finite, got {value}")
        if not self.toe > self.ball:
            raise ModelError(f"jumper: the toe's tip ({self.toe} m) must be ahead of the ball ({self.ball} m)")


def jumper_urdf(parameters: JumperParameters = JumperParameters()) -> str:
    """URDF text of the three-link jumper with these parameters."""
    parameters.check()
    p = parameters
    colour, mass = parts.material("leg", (0.9, 0.6, 0.1)), parts.material("mass", (0.15, 0.15, 0.15))
    foot = yourdfpy.Link(name="foot", inertial=parts.inertial(p.foot_mass, p.ankle_height / 2, p.foot_inertia),
                         visuals=[parts.rod("foot_rod", 0.0, p.ankle_height, colour, radius=p.heel)])
    shank = yourdfpy.Link(name="shank", inertial=parts.inertial(p.shank_mass, p.shank_length / 2, p.shank_inertia),
                          visuals=[parts.rod("shank_rod", 0.0, p.shank_length, colour)])
    # The thigh carries the body: its centre of mass and inertia about it combine rod and point mass.
    thigh_total = p.thigh_mass + p.body_mass
    rod_com = p.thigh_length / 2
    com = (p.thigh_mass * rod_com + p.body_mass * p.thigh_length) / thigh_total
    inertia = p.thigh_inertia + p.thigh_mass * (rod_com - com) ** 2 + p.body_mass * (p.thigh_length - com) ** 2
    thigh = yourdfpy.Link(name="thigh", inertial=parts.inertial(thigh_total, com, inertia),
                          visuals=[parts.rod("thigh_rod", 0.0, p.thigh_length, colour),
                                   parts.ball("body_mass", max(p.body_mass, 1e-3), p.thigh_length, mass)])
    # The toe segment hinges on the foot at the ball, above the sole: two points of one rigid sole
    # would give four holding conditions (and impact conditions) for its three coordinates.
    toe = yourdfpy.Link(name="toe_segment", inertial=yourdfpy.Inertial(
        origin=_at((p.toe - p.ball) / 2, -p.ankle_height / 2), mass=p.toe_mass,
        inertia=np.diag([p.toe_inertia, p.toe_inertia, 0.0])))
    marks = [yourdfpy.Link(name=name) for name in ("heel", "toe", "hip")]
    joints = [yourdfpy.Joint(name="heel_mount", type="fixed", parent="foot", child="heel", origin=_at(-p.heel, 0.0)),
              parts.pitch_joint("ankle", "foot", "shank", p.ankle_height, -1.5, 1.5),
              parts.pitch_joint("knee", "shank", "thigh", p.shank_length, -2.8, 0.0),
              parts.fixed("hip_mount", "thigh", "hip", p.thigh_length),
              yourdfpy.Joint(name="toe_joint", type="revolute", parent="foot", child="toe_segment",
                             origin=_at(p.ball, p.ankle_height), axis=np.array([0.0, 1.0, 0.0]),
                             limit=yourdfpy.Limit(lower=-0.8, upper=0.8, effort=1000.0, velocity=100.0)),
              yourdfpy.Joint(name="toe_mount", type="fixed", parent="toe_segment", child="toe",
                             origin=_at(p.toe - p.ball, -p.ankle_height))]
    robot = yourdfpy.Robot(name="jumper", links=[foot, shank, thigh, toe, *marks], joints=joints,
                           materials=[colour, mass])
    return parts.urdf_text(robot, f"jumper_urdf({parameters})")


def _at(x: float, z: float) -> np.ndarray:
    transform = np.eye(4)
    transform[0, 3], transform[2, 3] = x, z
    return transform


def write_jumper(path: str | pathlib.Path, parameters: JumperParameters = JumperParameters()) -> pathlib.Path:
    """Write the jumper's URDF file and return its path."""
    path = pathlib.Path(path)
    path.write_text(jumper_urdf(parameters), encoding="utf-8")
    return path


@register
@dataclass(frozen=True)
class JointAccelerationSquared(_Objective):
    """weight * time integral of the joints' squared accelerations (rad^2 s^-3), the floating
    base's left out: a regularisation against motions the grid does not resolve (`jump_problem`)."""

    name = "joint_acceleration_squared"

    def add(self, problem, nodes, nlp):
        rows = [problem.model.velocity_index(joint) for joint in problem.actuated]
        squared = nodes.a[rows, list(nodes.dynamics_nodes)] ** 2
        nlp.minimize(self.name, self.weight * casadi.sum1(nodes.integral(squared)))


def crouch(model: Model, depth: float = 0.6, x: float = 0.0) -> np.ndarray:
    """A crouched posture with the sole flat on the ground at x: the shank leaning forward by
    `depth` (rad) and the knee bent by twice that, so that the hip is above the ankle."""
    q = np.zeros(model.nq)
    q[0] = x
    q[model.configuration_index("ankle")], q[model.configuration_index("knee")] = depth, -2 * depth
    return q


TAKE_OFFS = ("flat", "toe")  # the sole leaves the ground flat, or the heel first and the toe last
TOUCH_DOWNS = ("flat", "toe")  # the sole lands flat, or the toe first and the heel after it


def jump_problem(model: Model, distance: float = 0.3, nodes: tuple[int, ...] = (8, 11, 8),
                 mu: float = 0.8, start: np.ndarray | None = None,
                 durations: tuple[tuple[float, float], ...] = ((0.2, 0.8), (0.1, 0.5), (0.2, 0.8)),
                 smoothing: float = 1e-4, top_speed: float = 20.0,
                 transcription: type = HermiteSimpson, take_off: str = "toe", touch_down: str = "toe",
                 roll_nodes: int = 6, roll_durations: tuple[float, float] = (0.05, 0.4),
                 max_roll: float | None = 0.6,
                 phase_constraints: dict | None = None) -> tuple[MultiphaseProblem, list[Guess]]:
    """The jump of `distance` (m, forward along x) from rest in the crouch `start`
    (default `crouch(model)`) to rest in the same crouch at `distance`, least integral of squared
    joint torques; each phase's duration free within `durations` (s). Returns the problem and one
    guess per phase.

    Phases: stance (heel and toe held), with `take_off="toe"` a "push_off" on the toe alone (the
    heel lifted, the foot rolling about the toe's tip), flight, with `touch_down="toe"` a
    "heel_down" entered through the toe's impact (the toe held, the heel coming down onto the
    ground), and landing, entered through the impact of heel and toe (for a toe touch-down the toe
    is already at rest, so this is the heel's strike). `nodes` gives stance, flight and landing;
    the rolling phases have `roll_nodes` mesh points and durations within `roll_durations` (s),
    and with `max_roll` (rad; None: free) the foot's pitch stays within +-max_roll in them (0.6
    rad, 34 degrees, a heel rise a human foot allows; free, the 0.3 m jump's foot rolls up to
    1.36 rad onto the toe's tip).
    `phase_constraints`: {phase name: extra constraint modules}, e.g. a posture window at
    touchdown {"flight": [SegmentAngleRange("thigh", -0.3, 0.3, node="final")]}.

    Flight also minimizes `smoothing` times the integral of the joints' squared accelerations and
    keeps the joints below `top_speed` (rad/s). On this coarse grid the optimum is still not
    physical: the optimizer moves the joints between the nodes in ways the grid does not resolve
    and borrows momentum from the transcription's error. `solve_jump` refines the flight's mesh
    until re-integration with the solved torques agrees with the nodes.
    """
    if isinstance(distance, bool) or not isinstance(distance, (int, float)) or not math.isfinite(distance):
        raise ProblemError(f"jump: distance must be a finite number (m), got {distance!r}")
    if take_off not in TAKE_OFFS:
        raise ProblemError(f"jump: take_off must be one of {', '.join(TAKE_OFFS)}, got {take_off!r}")
    if touch_down not in TOUCH_DOWNS:
        raise ProblemError(f"jump: touch_down must be one of {', '.join(TOUCH_DOWNS)}, got {touch_down!r}")
    q0 = crouch(model) if start is None else np.asarray(start, dtype=float)
    q1 = q0 + np.eye(model.nq)[0] * distance
    feet = [Contact(frame, mu=mu) for frame in FEET]
    toe = [Contact("toe", mu=mu)]
    rolling = [] if max_roll is None else [SegmentAngleRange("foot", -max_roll, max_roll)]
    effort = [TorqueSquared(integral=True), JointAccelerationSquared(weight=smoothing)]
    joints = [joint for joint in model.joint_names if joint != "root_joint"]
    (stance_n, flight_n, landing_n), bounds = nodes, durations
    stance = Problem(model=model, transcription=transcription(nodes=stance_n), contacts=feet, name="stance",
                     constraints=[FixedState("initial", q=q0.tolist()), Rest("initial"), Duration(*bounds[0]),
                                  UrdfJointLimits()],
                     objectives=effort)
    if touch_down == "flat":
        arrival = [FramePosition("foot", "final", x=distance), *(FramePosition(frame, "final", z=0.0) for frame in FEET)]
        impact_frames = list(FEET)
    else:  # the toe lands where it will rest, the heel still in the air
        toe_rest = _frame_position(model, q1, "toe")
        arrival = [FramePosition("toe", "final", x=float(toe_rest[0]), z=0.0)]
        impact_frames = ["toe"]
    flight = Problem(model=model, transcription=transcription(nodes=flight_n), name="flight",
                     constraints=[*(FrameAboveGround(frame) for frame in FEET), Duration(*bounds[1]), *arrival,
                                  UrdfJointLimits(),
                                  *(JointVelocityRange(joint, -top_speed, top_speed) for joint in joints)],
                     objectives=effort)
    landing = Problem(model=model, transcription=transcription(nodes=landing_n), contacts=feet, name="landing",
                      constraints=[Rest("final"), FixedState("final", q=q1.tolist()), Duration(*bounds[2]),
                                   UrdfJointLimits()],
                      objectives=effort)
    phases = [Phase(stance, "identity")]
    if take_off == "toe":  # the heel leaves first: released from stance, q and v continuous
        push_off = Problem(model=model, transcription=transcription(nodes=roll_nodes), contacts=toe, name="push_off",
                           constraints=[FrameAboveGround("heel"), Duration(*roll_durations), UrdfJointLimits(),
                                        *rolling],
                           objectives=effort)
        phases.append(Phase(push_off, "identity"))
    phases.append(Phase(flight, impact_transition(model, impact_frames)))
    if touch_down == "toe":  # the toe held, the heel comes down and strikes (heel and toe stopped)
        heel_down = Problem(model=model, transcription=transcription(nodes=roll_nodes), contacts=toe, name="heel_down",
                            constraints=[FrameAboveGround("heel"), FramePosition("heel", "final", z=0.0),
                                         Duration(*roll_durations), UrdfJointLimits(), *rolling],
                            objectives=effort)
        phases.append(Phase(heel_down, impact_transition(model, list(FEET))))
    phases.append(Phase(landing, "identity"))
    extra = dict(phase_constraints or {})
    unknown = sorted(set(extra) - {phase.name for phase in phases})
    if unknown:
        raise ProblemError(f"jump: phase_constraints names phase '{unknown[0]}', the phases are "
                           f"{', '.join(phase.name for phase in phases)}")
    for phase in phases:
        if phase.name in extra:
            phase.problem = dataclasses.replace(phase.problem, constraints=[*phase.problem.constraints,
                                                                            *extra[phase.name]])
    styles = "" if (take_off, touch_down) == ("flat", "flat") else f" ({take_off} take-off, {touch_down} touch-down)"
    motion = MultiphaseProblem(phases, name=f"jump {distance} m{styles}")
    instants = tuple(_instants(phase.problem.transcription) for phase in motion.phases)
    if len(motion.phases) == 3:
        return motion, jump_guess(model, q0, distance, instants)
    return motion, _rolling_guess(model, q0, distance, [phase.name for phase in motion.phases], instants)


def _frame_position(model: Model, q: np.ndarray, frame: str) -> np.ndarray:
    data = model.pinocchio.createData()
    pin.framesForwardKinematics(model.pinocchio, data, q)
    return data.oMf[model.frame_id(frame)].translation.copy()


def _rolled(model: Model, q: np.ndarray, angle: float) -> np.ndarray:
    """q with the foot rolled forward by `angle` (rad) about the toe's tip: the heel raised, the
    toe segment flat (toe_joint -angle) and the shank's orientation kept (ankle -angle)."""
    out = np.array(q, dtype=float)
    out[2] += angle
    for joint in ("ankle", "toe_joint"):
        out[model.configuration_index(joint)] -= angle
    out[[0, 1]] += (_frame_position(model, q, "toe") - _frame_position(model, out, "toe"))[[0, 2]]
    return out


def _rolling_guess(model: Model, start: np.ndarray, distance: float, names: list[str], instants: tuple[int, ...],
                   roll: float = 0.4, durations: dict | None = None) -> list[Guess]:
    """A guess per phase of a jump with rolling phases: stance extends the leg, push_off rolls
    the foot by `roll` rad about the toe, the flight flies a ballistic parabola to the toe's
    touchdown (rolled), heel_down lowers the heel, landing holds the crouch at `distance`."""
    durations = {"stance": 0.3, "push_off": 0.1, "flight": 0.25, "heel_down": 0.1, "landing": 0.4,
                 **(durations or {})}
    extended = start.copy()
    for joint in ("ankle", "knee"):
        extended[model.configuration_index(joint)] /= 3
    landed = start + np.eye(model.nq)[0] * distance
    keys = {"stance": (start, extended)}
    leave = extended
    if "push_off" in names:
        leave = _rolled(model, extended, roll)
        keys["push_off"] = (extended, leave)
    arrive = landed
    if "heel_down" in names:
        arrive = _rolled(model, landed, roll)
        keys["heel_down"] = (arrive, landed)
    keys["flight"] = (leave, arrive)
    keys["landing"] = (landed, landed)
    guesses = []
    for name, n in zip(names, instants):
        a, b = keys[name]
        s = np.linspace(0.0, 1.0, n)
        q = a[:, None] + np.outer(b - a, s)
        if name == "flight":
            q += np.outer(np.eye(model.nq)[1] * 9.81 * durations[name] ** 2 / 8, 4 * s * (1 - s))
        guesses.append(Guess(q=q, dt=durations[name] / (n - 1)))
    return guesses


def _instants(transcription) -> int:
    """The number of instants of a transcription's phase (Hermite-Simpson adds the midpoints)."""
    fractions = getattr(transcription, "fractions", None)
    return np.size(fractions()) if callable(fractions) else transcription.nodes


def jump_guess(model: Model, start: np.ndarray, distance: float, instants: tuple[int, int, int],
               stance: float = 0.3, flight: float = 0.25, landing: float = 0.4) -> list[Guess]:
    """A guess per phase: the leg extends from the crouch `start` during stance, the foot flies a
    parabola of `flight` s (its height g flight^2 / 8, the ballistic one) while the leg folds
    back into the crouch, which it holds at `distance` during landing."""
    extended = start.copy()
    for joint in ("ankle", "knee"):
        extended[model.configuration_index(joint)] /= 3
    landed = start + np.eye(model.nq)[0] * distance
    up = np.eye(model.nq)[1] * 9.81 * flight ** 2 / 8
    s, f = (np.linspace(0.0, 1.0, n) for n in instants[:2])
    stance_q = start[:, None] + np.outer(extended - start, s)
    flight_q = extended[:, None] + np.outer(landed - extended, f) + np.outer(up, 4 * f * (1 - f))
    return [Guess(q=stance_q, dt=stance / (instants[0] - 1)), Guess(q=flight_q, dt=flight / (instants[1] - 1)),
            Guess(q=np.repeat(landed[:, None], instants[2], axis=1), dt=landing / (instants[2] - 1))]


def solve_jump(model: Model, distance: float = 0.3, tolerance: float = 1e-4, *, max_rounds: int = 4,
               start: MultiphaseMeshRefinement | None = None, ipopt: dict | None = None,
               **problem_options) -> MultiphaseMeshRefinement:
    """Solve the jump (`jump_problem(model, distance, **problem_options)`: `take_off` and
    `touch_down` "flat" or "toe") and refine
    its flight's mesh until the flight's discretisation error is at most `tolerance` (rad) on every
    interval, so that the flight is the motion the solved torques really produce (ballistic centre
    of mass, conserved angular momentum) and not one that lives in the transcription's error.

    From scratch, three stages, each warm-starting the next: the phases up to the flight's end
    alone (the flight ending on the ground at the distance), then the whole jump with the landing, then
    `refine_multiphase_mesh`. With `start`, a refined jump of another distance (continuation):
    its flight mesh and its motion, the flight's forward travel stretched and the landing moved
    to the new distance, are the guess, and refinement follows.
    """
    motion, guesses = jump_problem(model, distance, **problem_options)
    if start is not None:
        motion, warm = _continued(motion, start, distance)
    else:
        # the phases up to the flight's end, the flight ending on the ground without its impact
        k = [phase.name for phase in motion.phases].index("flight")
        before = [*motion.phases[:k], Phase(motion.phases[k].problem, "identity")]
        take_off = MultiphaseProblem(before, name=f"take-off {distance} m")
        first = solve_multiphase(take_off, guesses[:k + 1], progress=False, check_discretisation=False,
                                 symbols=SYMBOLS)
        if not first.success:
            raise SolverError(f"{take_off.name}: IPOPT did not converge ({first.status}, {first.iterations} "
                              "iterations)")
        warm = [Guess(q=p.q.T, v=p.v.T, dt=p.period / (p.q.shape[0] - 1)) for p in first.phases] + guesses[k + 1:]
    whole = solve_multiphase(motion, warm, progress=False, symbols=SYMBOLS)
    if not whole.success:
        raise SolverError(f"{motion.name}: IPOPT did not converge ({whole.status}, {whole.iterations} iterations)")
    return refine_multiphase_mesh(motion, whole, tolerance, max_rounds=max_rounds, ipopt=ipopt, symbols=SYMBOLS)


def _continued(motion: MultiphaseProblem, start: MultiphaseMeshRefinement,
               distance: float) -> tuple[MultiphaseProblem, list[Guess]]:
    """The jump `motion` on `start`'s flight mesh, and guesses from `start`'s solution moved to `distance`."""
    names = [phase.name for phase in motion.phases]
    if tuple(start.solution.phase_names) != tuple(names):
        raise ProblemError(f"{motion.name}: start has phases {', '.join(start.solution.phase_names)}, "
                           f"not {', '.join(names)}")
    flight = start.solution.phase("flight")
    origin = start.solution.phases[0].q[0][0]
    old_end, new_end = start.solution.phases[-1].q[-1][0], origin + distance
    take_off = flight.q[0][0]
    after = names.index("flight")
    stretch = (new_end - take_off) / (old_end - take_off)
    phases = list(motion.phases)
    phases[after] = dataclasses.replace(phases[after], problem=dataclasses.replace(
        phases[after].problem, transcription=start.problem.phase("flight").problem.transcription))
    motion = dataclasses.replace(motion, phases=phases)
    guesses = []
    for index, (phase, solution) in enumerate(zip(motion.phases, start.solution.phases)):
        q, v = solution.q.copy(), solution.v.copy()
        if phase.name == "flight":  # the foot's forward travel scaled to reach the new landing
            q[:, 0] = take_off + (q[:, 0] - take_off) * stretch
            v[:, 0] *= stretch
        elif index > after:  # the phases on the ground after the flight, moved
            q[:, 0] += new_end - old_end
        guesses.append(guess_from_trajectory(phase.problem, solution.t, q, v))
    return motion, guesses
