"""Moco's optimum of example2DWalking's tracking problem made torque-driven, for tests/test_gait_goals.py:
the half-stride symmetry (left and right swapped, pelvis_tx free, every speed periodic) and the state
tracking compare with spacetime's Periodicity("mirror", exclude=["pelvis_tx"]) and StateTracking
(needs `pip install opensim`; the suite reads the JSON).

2D_gait.osim with its muscles and contacts removed and an ideal coordinate actuator (optimal force 1)
on every coordinate, as residuals; MocoTrack of referenceCoordinates.sto filtered at 6 Hz with the
speeds from its spline (weight 10), control effort 1e-4, time 0 to 0.470089 s, the example's
symmetry goal on coordinates and speeds (no muscle states here, no lumbar control pair); trapezoidal
transcription on 12 intervals, implicit multibody dynamics, tolerances 1e-8.

    /work/venv-opensim/bin/python tests/data/tables/moco_gait_symmetry.py
"""

import json
import os
import pathlib
import re
import tempfile

import numpy as np
import opensim

HERE = pathlib.Path(__file__).resolve().parent
DATA = HERE.parents[2] / "models" / "opensim"
INTERVALS = 12
DURATION = 0.470089


def torque_driven_model() -> opensim.Model:
    model = opensim.Model(str(DATA / "2D_gait.osim"))
    forces = model.updForceSet()
    for i in reversed(range(forces.getSize())):
        forces.remove(i)
    coordinates = model.getCoordinateSet()
    for i in range(coordinates.getSize()):
        name = coordinates.get(i).getName()
        actuator = opensim.CoordinateActuator(name)
        actuator.setName(f"tau_{name}")
        actuator.setOptimalForce(1.0)
        actuator.setMinControl(-10000)
        actuator.setMaxControl(10000)
        model.addForce(actuator)
    model.finalizeConnections()
    return model


def main():
    opensim.Logger.setLevelString("error")
    with tempfile.TemporaryDirectory() as folder:
        here = os.getcwd()
        os.chdir(folder)
        try:
            model = torque_driven_model()
            track = opensim.MocoTrack()
            track.setName("torqueTracking")
            processor = opensim.TableProcessor(str(DATA / "referenceCoordinates.sto"))
            processor.append(opensim.TabOpLowPassFilter(6))
            track.setModel(opensim.ModelProcessor(model))
            track.setStatesReference(processor)
            track.set_states_global_tracking_weight(10.0)
            track.set_allow_unused_references(True)
            track.set_track_reference_position_derivatives(True)
            track.set_control_effort_weight(1e-4)
            track.set_initial_time(0.0)
            track.set_final_time(DURATION)
            study = track.initialize()
            problem = study.updProblem()
            symmetry = opensim.MocoPeriodicityGoal("symmetryGoal")
            problem.addGoal(symmetry)
            model.initSystem()
            names = list(model.getStateVariableNames().getitem(i) for i in range(model.getNumStateVariables()))
            for name in names:  # as example2DWalking.py
                if "_r" in name:
                    symmetry.addStatePair(opensim.MocoPeriodicityGoalPair(name, re.sub(r"_r", "_l", name)))
                if "_l" in name:
                    symmetry.addStatePair(opensim.MocoPeriodicityGoalPair(name, re.sub(r"_l", "_r", name)))
                if not ("_r" in name or "_l" in name or "pelvis_tx/value" in name):
                    symmetry.addStatePair(opensim.MocoPeriodicityGoalPair(name))
            solver = study.initCasADiSolver()
            solver.set_num_mesh_intervals(INTERVALS)
            solver.set_transcription_scheme("trapezoidal")
            # implicit dynamics (accelerations as variables, as spacetime's): the same optimum, and
            # L-BFGS converges from the tracked states where the explicit form diverged
            solver.set_multibody_dynamics_mode("implicit")
            solver.set_optim_convergence_tolerance(1e-8)
            solver.set_optim_constraint_tolerance(1e-8)
            solver.set_optim_max_iterations(5000)
            # the tracked states as the guess (MocoTrack's own guess predates the implicit mode)
            guess = solver.createGuess()
            guess.insertStatesTrajectory(opensim.TimeSeriesTable("torqueTracking_tracked_states.sto"), True)
            solver.setGuess(guess)
            solution = study.solve()
            if not solution.success():
                solution.unseal()
        finally:
            os.chdir(here)
    coordinates = model.getCoordinateSet()
    out = {"opensim": opensim.GetVersionAndDate(), "intervals": INTERVALS, "duration": DURATION,
           "success": solution.success(), "status": solution.getStatus(), "objective": solution.getObjective(),
           "terms": {name: solution.getObjectiveTerm(name) for name in solution.getObjectiveTermNames()},
           "times": np.array(solution.getTimeMat()).tolist(), "q": {}, "v": {}, "tau": {}}
    for i in range(coordinates.getSize()):
        coordinate = coordinates.get(i)
        path = coordinate.getAbsolutePathString()
        out["q"][coordinate.getName()] = np.array(solution.getStateMat(path + "/value")).tolist()
        out["v"][coordinate.getName()] = np.array(solution.getStateMat(path + "/speed")).tolist()
        out["tau"][coordinate.getName()] = np.array(solution.getControlMat(f"/forceset/tau_{coordinate.getName()}")).tolist()
    (HERE / "moco_gait_symmetry.reference.json").write_text(json.dumps(out, indent=1) + "\n")
    print(out["success"], out["status"], out["objective"], out["terms"])


if __name__ == "__main__":
    main()
