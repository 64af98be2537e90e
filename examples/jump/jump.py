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
torques produce (`spacetime.problem.flight` has its invariants; `spacetime.transcriptions.reintegrate`
the check).

An example built on spacetime's public API, not part of the package: import it with this folder on
sys.path (`sys.path.insert(0, "examples/jump")`, then `import jump`), or run it,
`python examples/jump/jump.py [DISTANCE] [--out FOLDER]`, to solve the three-phase jump and write
its results folder (`spacetime report FOLDER` animates it). The jumper itself (its URDF, its
parameters, the crouch) is `spacetime.model.generators.jumper`.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib

import casadi
import numpy as np
import pinocchio as pin

import spacetime as st
from spacetime import (Contact, Guess, Model, MultiphaseProblem, Phase, Problem, ProblemError, SolverError,
                       solve_multiphase)
from spacetime.constraints import (Duration, FixedState, FrameAboveGround, FramePosition, JointVelocityRange, Rest,
                                   SegmentAngleRange, UrdfJointLimits)
from spacetime.model.generators.jumper import crouch
from spacetime.objectives import JointAccelerationSquared, TorqueSquared
from spacetime.problem import guess_from_trajectory, impact_transition
from spacetime.solvers import MultiphaseMeshRefinement, refine_multiphase_mesh
from spacetime.transcriptions import HermiteSimpson, Transcription

# solve_jump builds with SX: solve_jump(leg, 0.3, 1e-3) took 26 s with SX against 51 s with MX (same
# optimum, 858.9; MX took more iterations, 178 + 193 + 69 + 61 against 118 + 61 + 50 + 56), on 2 loaded cores
SYMBOLS = casadi.SX
FEET = ("heel", "toe")


def jumper() -> Model:
    """The jumper of `spacetime.model.jumper_urdf()` (the file models/jumper.urdf holds), planar in x-z."""
    return Model.from_urdf(st.model.jumper_urdf(), root="planar-xz")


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


def _instants(transcription: Transcription) -> int:
    """The number of instants of a transcription's phase (Hermite-Simpson adds the midpoints)."""
    return int(transcription.fractions().size)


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


def main(argv: list[str] | None = None) -> int:
    """Solve the three-phase jump (the sole leaves and lands flat) and write its results folder."""
    parser = argparse.ArgumentParser(description="the Witkin & Kass jump of a planar three-link leg")
    parser.add_argument("distance", nargs="?", type=float, default=0.3, help="forward distance (m)")
    parser.add_argument("--out", default="jump", help="the results folder to write (default: jump)")
    parser.add_argument("--tolerance", type=float, default=1e-3,
                        help="the flight's largest discretisation error after mesh refinement (rad)")
    args = parser.parse_args(argv)
    leg = jumper()
    refined = solve_jump(leg, args.distance, args.tolerance, take_off="flat", touch_down="flat")
    metadata, trajectory = st.io.multiphase_results(refined.solution, model=leg)
    folder = st.write_results(pathlib.Path(args.out), metadata, trajectory)
    phases = ", ".join(f"{name} {phase.period:.3f} s" for name, phase in zip(refined.solution.phase_names,
                                                                           refined.solution.phases))
    print(f"{refined.problem.name}: {phases}; cost {refined.solution.objective:.4g}; written to {folder}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
