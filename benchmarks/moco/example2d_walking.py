"""OpenSim Moco's own 2-D walking problems (example2DWalking), solved by Moco, for the gait2d benchmark.

Run with a Python that has `opensim` (4.6, with Moco), not spacetime's:

    /path/to/opensim-venv/bin/python benchmarks/moco/example2d_walking.py --data DIR --out OUT [--problem track]

DIR holds 2D_gait.osim, referenceCoordinates.sto, referenceGRF.sto and referenceGRF.xml (Moco's
example data, Apache 2.0: /work/shared/data/opensim-example2DWalking on the development machine).
The problems are stated as Moco's example script states them (its weights, bounds, mesh,
duration, periodicity and tolerances), written here from its description:

- track: MocoTrack of the coordinates (low-pass filtered at 6 Hz, speeds from their derivatives,
  global weight 1), control effort weight 10, contact tracking of both feet's GRF weight 1 (plane
  projection, normal z), half-stride periodicity with left and right swapped (pelvis_tx excluded
  from the positions, activations and the lumbar control swapped alike), duration 0.470089 s,
  MocoTrack's default mesh (0.02 s intervals) and solver settings.
- predict: effort (exponent 3, divided by displacement, weight 10), average speed 1.2 m/s, the
  same periodicity, duration free in [0.4, 0.6] s, 50 mesh intervals, tolerance 1e-4 (convergence
  and constraints), at most 1000 iterations, started from the tracking solution.

Writes OUT/moco-<problem>.json (objective and its terms, iterations, Moco's solver time, wall
time, status) and OUT/moco-<problem>.sto (the solution). The wall time includes Moco's set-up.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import re
import time

import opensim as osim

DEG = math.pi / 180
BOUNDS = {  # the example's bounds on coordinate values (rad, m)
    "/jointset/groundPelvis/pelvis_tilt/value": (-20 * DEG, -10 * DEG),
    "/jointset/groundPelvis/pelvis_tx/value": (0.0, 1.0),
    "/jointset/groundPelvis/pelvis_ty/value": (0.75, 1.25),
    "/jointset/hip_l/hip_flexion_l/value": (-10 * DEG, 60 * DEG),
    "/jointset/hip_r/hip_flexion_r/value": (-10 * DEG, 60 * DEG),
    "/jointset/knee_l/knee_angle_l/value": (-50 * DEG, 0.0),
    "/jointset/knee_r/knee_angle_r/value": (-50 * DEG, 0.0),
    "/jointset/ankle_l/ankle_angle_l/value": (-15 * DEG, 25 * DEG),
    "/jointset/ankle_r/ankle_angle_r/value": (-15 * DEG, 25 * DEG),
    "/jointset/lumbar/lumbar/value": (0.0, 20 * DEG),
}
# The example's 0.47008941 s lies 7e-8 s beyond the end of the filtered data in OpenSim 4.6, which
# MocoTrack refuses; 0.470089 s is inside it.
TRACKED_DURATION = 0.470089
FEET = {"Right_GRF": ("contactHeel_r", "contactFront_r"), "Left_GRF": ("contactHeel_l", "contactFront_l")}


def swapped(name: str) -> str:
    """The other side's name of a state: _r and _l exchanged."""
    return re.sub(r"_([rl])(?=/|$)", lambda m: "_l" if m.group(1) == "r" else "_r", name)


def add_symmetry(problem, model) -> None:
    """Half-stride periodicity: each sided state ends where its other side started; unsided joint
    states end where they started, but pelvis_tx's value; the lumbar control likewise."""
    goal = osim.MocoPeriodicityGoal("symmetryGoal")
    problem.addGoal(goal)
    names = model.getStateVariableNames()
    for i in range(names.getSize()):
        name = names.get(i)
        sided = "_r" in name or "_l" in name
        if name.startswith("/jointset") or name.endswith("/activation"):
            if sided:
                goal.addStatePair(osim.MocoPeriodicityGoalPair(name, swapped(name)))
            elif name.startswith("/jointset") and "pelvis_tx/value" not in name:
                goal.addStatePair(osim.MocoPeriodicityGoalPair(name))
    goal.addControlPair(osim.MocoPeriodicityGoalPair("/lumbarAct"))


def set_bounds(problem) -> None:
    for path, (low, high) in BOUNDS.items():
        problem.setStateInfo(path, [low, high])


def track(data: pathlib.Path):
    study_setup = osim.MocoTrack()
    study_setup.setName("gaitTracking")
    model_processor = osim.ModelProcessor(str(data / "2D_gait.osim"))
    study_setup.setModel(model_processor)
    reference = osim.TableProcessor(str(data / "referenceCoordinates.sto"))
    reference.append(osim.TabOpLowPassFilter(6))
    study_setup.setStatesReference(reference)
    study_setup.set_states_global_tracking_weight(1)
    study_setup.set_allow_unused_references(True)
    study_setup.set_track_reference_position_derivatives(True)
    study_setup.set_apply_tracked_states_to_guess(True)
    study_setup.set_initial_time(0.0)
    study_setup.set_final_time(TRACKED_DURATION)
    study = study_setup.initialize()
    problem = study.updProblem()
    model = model_processor.process()
    model.initSystem()
    add_symmetry(problem, model)
    osim.MocoControlGoal.safeDownCast(problem.updGoal("control_effort")).setWeight(10)
    contact = osim.MocoContactTrackingGoal("contact", 1)
    contact.setExternalLoadsFile(str(data / "referenceGRF.xml"))
    for group, forces in FEET.items():
        names = osim.StdVectorString()
        for force in forces:
            names.append(force)
        contact.addContactGroup(names, group)
    contact.setProjection("plane")
    contact.setProjectionVector(osim.Vec3(0, 0, 1))
    problem.addGoal(contact)
    set_bounds(problem)
    return study


def predict(data: pathlib.Path, guess):
    study = osim.MocoStudy()
    study.setName("gaitPrediction")
    problem = study.updProblem()
    model_processor = osim.ModelProcessor(str(data / "2D_gait.osim"))
    problem.setModelProcessor(model_processor)
    model = model_processor.process()
    model.initSystem()
    add_symmetry(problem, model)
    speed = osim.MocoAverageSpeedGoal("speed")
    speed.set_desired_average_speed(1.2)
    problem.addGoal(speed)
    effort = osim.MocoControlGoal("effort", 10)
    effort.setExponent(3)
    effort.setDivideByDisplacement(True)
    problem.addGoal(effort)
    problem.setTimeBounds(0, [0.4, 0.6])
    set_bounds(problem)
    solver = study.initCasADiSolver()
    solver.set_num_mesh_intervals(50)
    solver.set_optim_solver("ipopt")
    solver.set_optim_convergence_tolerance(1e-4)
    solver.set_optim_constraint_tolerance(1e-4)
    solver.set_optim_max_iterations(1000)
    solver.setGuess(guess)
    return study


def record(name: str, solution, wall_s: float, out: pathlib.Path) -> dict:
    terms = {solution.getObjectiveTermNames()[i]: solution.getObjectiveTermByIndex(i)
             for i in range(solution.getNumObjectiveTerms())}
    result = {"problem": name, "tool": f"OpenSim Moco {osim.__version__}", "success": bool(solution.success()),
              "status": solution.getStatus(), "objective": solution.getObjective(), "terms": terms,
              "iterations": solution.getNumIterations(), "solver_s": solution.getSolverDuration(),
              "wall_s": wall_s, "mesh_points": solution.getNumTimes(),
              "duration_s": solution.getFinalTime() - solution.getInitialTime()}
    solution.unseal().write(str(out / f"moco-{name}.sto"))
    (out / f"moco-{name}.json").write_text(json.dumps(result, indent=1), encoding="utf-8")
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=pathlib.Path, required=True)
    parser.add_argument("--out", type=pathlib.Path, required=True)
    parser.add_argument("--problem", choices=("track", "both"), default="both")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    tracked = track(args.data.resolve()).solve()
    print(json.dumps(record("track", tracked, time.perf_counter() - started, args.out)))
    if args.problem == "both":
        started = time.perf_counter()
        predicted = predict(args.data.resolve(), tracked).solve()
        print(json.dumps(record("predict", predicted, time.perf_counter() - started, args.out)))


if __name__ == "__main__":
    main()
