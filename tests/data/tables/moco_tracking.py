"""Moco's optimum of a small tracking problem, for tests/test_gait_goals.py: the objective values of
MocoStateTrackingGoal and MocoControlGoal compare with spacetime's StateTracking and TorqueSquared
when both solve the same problem the same way (needs `pip install opensim`; the suite reads the JSON).

The double pendulum of tests/data/osim (q1 shoulder, q2 elbow, gravity 9.81 along -y) with an ideal
coordinate actuator of optimal force 1 on each coordinate, over 1 s, tracks `pendulum_reference.sto`
(q1, q2 and q2's speed, written here: smooth closed forms) with state weights q1: 2, q2: 1,
q2 speed: 0.1, plus 0.01 times the integral of squared controls. Hermite-Simpson on 20 intervals
with free midpoint controls (set_interpolate_control_mesh_interior_points(False), as spacetime's
midpoint torques), tolerances 1e-10. Then the same with the effort's exponent 3, divided by the
center of mass's displacement (`effort_exponent`).

    /work/venv-opensim/bin/python tests/data/tables/moco_tracking.py
"""

import json
import pathlib

import numpy as np
import opensim

HERE = pathlib.Path(__file__).resolve().parent
MODEL = HERE.parent / "osim" / "double_pendulum.osim"
REFERENCE = HERE / "pendulum_reference.sto"
INTERVALS = 20


def write_reference():
    t = np.linspace(0.0, 1.0, 41)
    q1 = 0.6 * np.sin(2 * np.pi * t) - 0.2
    q2 = 0.4 * np.cos(np.pi * t) + 0.3 * t
    u2 = -0.4 * np.pi * np.sin(np.pi * t) + 0.3
    lines = ["pendulum_reference", "version=1", f"nRows={t.size}", "nColumns=4", "inDegrees=no", "DataType=double",
             "endheader", "time\t/jointset/shoulder/q1/value\t/jointset/elbow/q2/value\t/jointset/elbow/q2/speed"]
    lines += ["\t".join(f"{x:.17g}" for x in row) for row in np.column_stack([t, q1, q2, u2])]
    REFERENCE.write_text("\n".join(lines) + "\n")


def solve(exponent: int, divide_by_displacement: bool, guess=None):
    model = opensim.Model(str(MODEL))
    for coordinate in ("q1", "q2"):
        actuator = opensim.CoordinateActuator(coordinate)
        actuator.setName(f"tau_{coordinate}")
        actuator.setOptimalForce(1.0)
        actuator.setMinControl(-1000)
        actuator.setMaxControl(1000)
        model.addForce(actuator)
    model.finalizeConnections()

    study = opensim.MocoStudy()
    problem = study.updProblem()
    problem.setModelAsCopy(model)
    problem.setTimeBounds(0.0, 1.0)
    for path, bound in (("/jointset/shoulder/q1/value", 3.0), ("/jointset/elbow/q2/value", 2.5),
                        ("/jointset/shoulder/q1/speed", 50.0), ("/jointset/elbow/q2/speed", 50.0)):
        problem.setStateInfo(path, [-bound, bound])
    tracking = opensim.MocoStateTrackingGoal("tracking", 1.0)
    tracking.setReference(opensim.TableProcessor(str(REFERENCE)))
    tracking.setWeightForState("/jointset/shoulder/q1/value", 2.0)
    tracking.setWeightForState("/jointset/elbow/q2/value", 1.0)
    tracking.setWeightForState("/jointset/elbow/q2/speed", 0.1)
    problem.addGoal(tracking)
    effort = opensim.MocoControlGoal("effort", 0.01)
    effort.setExponent(exponent)
    effort.setDivideByDisplacement(divide_by_displacement)
    problem.addGoal(effort)

    solver = study.initCasADiSolver()
    solver.set_num_mesh_intervals(INTERVALS)
    solver.set_transcription_scheme("hermite-simpson")
    solver.set_interpolate_control_mesh_interior_points(False)
    solver.set_optim_convergence_tolerance(1e-10)
    solver.set_optim_constraint_tolerance(1e-10)
    solver.set_parallel(0)
    solver.set_optim_max_iterations(5000)
    if guess is not None:
        solver.setGuess(guess)
        # L-BFGS stops with Error_In_Step_Computation near this optimum; Moco's exact Hessian converges
        solver.set_optim_hessian_approximation("exact")
    solution = study.solve()
    if not solution.success():
        solution.unseal()
        print("Moco:", solution.getStatus(), solution.getNumIterations())
    times = np.array(solution.getTimeMat())
    out = {
        "intervals": INTERVALS, "success": solution.success(), "exponent": exponent,
        "divide_by_displacement": divide_by_displacement,
        "objective": solution.getObjective(),
        "terms": {name: solution.getObjectiveTerm(name) for name in solution.getObjectiveTermNames()},
        "times": times.tolist(),
        "q1": np.array(solution.getStateMat("/jointset/shoulder/q1/value")).tolist(),
        "q2": np.array(solution.getStateMat("/jointset/elbow/q2/value")).tolist(),
        "u1": np.array(solution.getStateMat("/jointset/shoulder/q1/speed")).tolist(),
        "u2": np.array(solution.getStateMat("/jointset/elbow/q2/speed")).tolist(),
        "tau1": np.array(solution.getControlMat("/forceset/tau_q1")).tolist(),
        "tau2": np.array(solution.getControlMat("/forceset/tau_q2")).tolist(),
    }
    print(out["success"], out["objective"], out["terms"])
    return out, solution


def main():
    opensim.Logger.setLevelString("error")
    write_reference()
    out, first = solve(2, False)
    out["opensim"] = opensim.GetVersionAndDate()
    out["effort_exponent"] = solve(3, True, guess=first)[0]  # from the first optimum (zero displacement: NaN)
    (HERE / "moco_tracking.reference.json").write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
