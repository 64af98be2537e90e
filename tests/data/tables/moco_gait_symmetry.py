"""Moco's optimum of a half-stride problem with example2DWalking's symmetry goal, for
tests/test_gait_goals.py: MocoPeriodicityGoal with left and right swapped (pelvis_tx's value left out,
every speed in) and MocoAverageSpeedGoal compare with spacetime's Periodicity("mirror",
exclude=["pelvis_tx"]) and AverageSpeed (needs `pip install opensim`; the suite reads the JSON).

tests/data/tables/legs.osim (a pelvis on a horizontal slider, two legs on hips mirrored across the
x-y plane) with an ideal coordinate actuator of optimal force 1 on each coordinate, over 0.5 s:
MocoStateTrackingGoal of `legs_reference.sto` (written here; weights pelvis_tx 0.5, hip_flexion_l 1,
hip_flexion_r 2), 0.01 times the integral of squared controls, the symmetry pairs built as
example2DWalking.py builds them, an average speed of 1 m/s. Hermite-Simpson on 20 intervals with free
midpoint controls, tolerances 1e-10.

    /work/venv-opensim/bin/python tests/data/tables/moco_gait_symmetry.py
"""

import json
import pathlib
import re

import numpy as np
import opensim

HERE = pathlib.Path(__file__).resolve().parent
MODEL = HERE / "legs.osim"
REFERENCE = HERE / "legs_reference.sto"
INTERVALS = 20
DURATION = 0.5
SPEED = 1.0


def write_reference():
    t = np.linspace(0.0, DURATION, 26)
    tx = 1.1 * t + 0.05 * np.sin(4 * np.pi * t)
    left = 0.4 * np.cos(np.pi * t / DURATION)
    right = -0.35 * np.cos(np.pi * t / DURATION) + 0.05 * np.sin(np.pi * t / DURATION)
    lines = ["legs_reference", "version=1", f"nRows={t.size}", "nColumns=4", "inDegrees=no", "endheader",
             "time\t/jointset/groundPelvis/pelvis_tx/value\t/jointset/hip_l/hip_flexion_l/value\t"
             "/jointset/hip_r/hip_flexion_r/value"]
    lines += ["\t".join(f"{x:.17g}" for x in row) for row in np.column_stack([t, tx, left, right])]
    REFERENCE.write_text("\n".join(lines) + "\n")


def main():
    opensim.Logger.setLevelString("error")
    write_reference()
    model = opensim.Model(str(MODEL))
    coordinates = ["pelvis_tx", "hip_flexion_l", "hip_flexion_r"]
    for coordinate in coordinates:
        actuator = opensim.CoordinateActuator(coordinate)
        actuator.setName(f"tau_{coordinate}")
        actuator.setOptimalForce(1.0)
        actuator.setMinControl(-1000)
        actuator.setMaxControl(1000)
        model.addForce(actuator)
    model.finalizeConnections()
    model.initSystem()

    study = opensim.MocoStudy()
    problem = study.updProblem()
    problem.setModelAsCopy(model)
    problem.setTimeBounds(0.0, DURATION)
    tracking = opensim.MocoStateTrackingGoal("tracking", 1.0)
    tracking.setReference(opensim.TableProcessor(str(REFERENCE)))
    for path, weight in (("/jointset/groundPelvis/pelvis_tx/value", 0.5), ("/jointset/hip_l/hip_flexion_l/value", 1.0),
                         ("/jointset/hip_r/hip_flexion_r/value", 2.0)):
        tracking.setWeightForState(path, weight)
    problem.addGoal(tracking)
    problem.addGoal(opensim.MocoControlGoal("effort", 0.01))
    symmetry = opensim.MocoPeriodicityGoal("symmetryGoal")
    problem.addGoal(symmetry)
    names = [model.getStateVariableNames().getitem(i) for i in range(model.getNumStateVariables())]
    for name in names:  # as example2DWalking.py
        if "_r" in name:
            symmetry.addStatePair(opensim.MocoPeriodicityGoalPair(name, re.sub(r"_r", "_l", name)))
        if "_l" in name:
            symmetry.addStatePair(opensim.MocoPeriodicityGoalPair(name, re.sub(r"_l", "_r", name)))
        if not ("_r" in name or "_l" in name or "pelvis_tx/value" in name):
            symmetry.addStatePair(opensim.MocoPeriodicityGoalPair(name))
    speed = opensim.MocoAverageSpeedGoal("speed")
    speed.set_desired_average_speed(SPEED)
    problem.addGoal(speed)

    solver = study.initCasADiSolver()
    solver.set_num_mesh_intervals(INTERVALS)
    solver.set_transcription_scheme("hermite-simpson")
    solver.set_interpolate_control_mesh_interior_points(False)
    solver.set_optim_convergence_tolerance(1e-10)
    solver.set_optim_constraint_tolerance(1e-10)
    solver.set_optim_max_iterations(5000)
    solution = study.solve()
    if not solution.success():
        solution.unseal()
    out = {"opensim": opensim.GetVersionAndDate(), "intervals": INTERVALS, "duration": DURATION, "speed": SPEED,
           "success": solution.success(), "status": solution.getStatus(), "objective": solution.getObjective(),
           "pairs": names, "terms": {name: solution.getObjectiveTerm(name) for name in solution.getObjectiveTermNames()},
           "times": np.array(solution.getTimeMat()).tolist(), "q": {}, "v": {}}
    paths = {"pelvis_tx": "/jointset/groundPelvis/pelvis_tx", "hip_flexion_l": "/jointset/hip_l/hip_flexion_l",
             "hip_flexion_r": "/jointset/hip_r/hip_flexion_r"}
    for coordinate, path in paths.items():
        out["q"][coordinate] = np.array(solution.getStateMat(path + "/value")).ravel().tolist()
        out["v"][coordinate] = np.array(solution.getStateMat(path + "/speed")).ravel().tolist()
    (HERE / "moco_gait_symmetry.reference.json").write_text(json.dumps(out, indent=1) + "\n")
    print(out["success"], out["status"], out["objective"], out["terms"])


if __name__ == "__main__":
    main()
