"""Crocoddyl's own Talos walking problem (SimpleBipedGaitProblem, talos_legs), solved by FDDP,
for the crocoddyl benchmark.

Run with a Python that has crocoddyl 3.2.1 (pin 4.0.0, example-robot-data-loaders 5.0.0), not
spacetime's:

    /work/venv-croc/bin/python benchmarks/crocoddyl/biped_walk.py --out OUT.json [--repeats 3]

The problem is the first walking phase of Crocoddyl's examples/bipedal_walk*.py, as its
`SimpleBipedGaitProblem.createWalkingProblem(x0, 0.6, 0.1, 0.03, 35, 10)` builds it: from the
robot's "half_sitting" state at rest, 10 knots of double support, 35 knots in which the right
foot swings 0.3 m forward (half a step: the first step), an impulse as it lands, 10 knots of
double support, 35 knots in which the left foot swings 0.6 m, an impulse as it lands; 0.03 s
knots, flat 6-D foot contacts, friction 0.7. Solved as the example solves it: FDDP from the
initial state repeated and quasi-static controls, at most 100 iterations, not feasible at start,
initial regularisation 0.1.

Writes the solver's cost, iterations, solve wall time (the best of --repeats, each from the same
start), the contact sequence, its timing, the cost terms and weights of each kind of knot, and the
solution (states, torques, contact wrenches per knot) so that spacetime's side of the benchmark
can evaluate one cost on both solutions.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import crocoddyl
import example_robot_data
import numpy as np
import pinocchio
from crocoddyl.utils.biped import SimpleBipedGaitProblem

STEP_LENGTH, STEP_HEIGHT, TIME_STEP, STEP_KNOTS, SUPPORT_KNOTS = 0.6, 0.1, 0.03, 35, 10
FEET = {"right": "right_sole_link", "left": "left_sole_link"}


def build(urdf: str | None = None):
    """The walking problem on example-robot-data's talos_legs, or (`urdf`) on the same legs read
    from a URDF: no rotor inertia (armature), the loader's posture "half_sitting"."""
    robot = example_robot_data.load("talos_legs")
    if urdf is not None:
        model = pinocchio.buildModelFromUrdf(urdf, pinocchio.JointModelFreeFlyer())
        model.referenceConfigurations["half_sitting"] = robot.model.referenceConfigurations["half_sitting"].copy()
        robot.model = model
    q0 = robot.model.referenceConfigurations["half_sitting"].copy()
    x0 = np.concatenate([q0, np.zeros(robot.model.nv)])
    gait = SimpleBipedGaitProblem(robot.model, FEET["right"], FEET["left"])
    problem = gait.createWalkingProblem(x0, STEP_LENGTH, STEP_HEIGHT, TIME_STEP, STEP_KNOTS, SUPPORT_KNOTS)
    return robot, x0, problem


def solve(problem, x0):
    solver = crocoddyl.SolverFDDP(problem)
    xs = [x0] * (problem.T + 1)
    us = problem.quasiStatic([x0] * problem.T)
    started = time.perf_counter()
    converged = solver.solve(xs, us, 100, False, 0.1)
    return solver, time.perf_counter() - started, bool(converged)


def knot_kind(model) -> dict:
    """The contacts, the cost terms and weights, and the time step of one knot's action model."""
    if hasattr(model, "differential"):
        differential = model.differential
        contacts = list(differential.contacts.contacts.todict().keys())
        costs = differential.costs.costs.todict()
        kind = "running"
        return {"kind": kind, "dt": model.dt, "contacts": contacts,
                "costs": {name: item.weight for name, item in costs.items()}}
    impulses = list(model.impulses.impulses.todict().keys())
    return {"kind": "impulse", "dt": 0.0, "impulses": impulses,
            "costs": {name: item.weight for name, item in model.costs.costs.todict().items()}}


def wrenches(model, data) -> dict:
    """Contact wrench (force, moment; Crocoddyl's LOCAL_WORLD_ALIGNED at the sole) per contact."""
    if not hasattr(model, "differential"):
        return {name: np.asarray(item.f.vector).tolist() for name, item in data.multibody.impulses.impulses.todict().items()}
    return {name: np.asarray(item.f.vector).tolist()
            for name, item in data.differential.multibody.contacts.contacts.todict().items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--urdf", help="the legs' URDF (spacetime's models/talos/talos_legs.urdf): also solve "
                                       "the problem on that model, without rotor inertia, as spacetime states it")
    arguments = parser.parse_args(argv)
    results = {"shipped": measure(None, arguments.repeats)}
    if arguments.urdf:
        results["same_model"] = measure(arguments.urdf, arguments.repeats)
    pathlib.Path(arguments.out).write_text(json.dumps(results, indent=1))
    return 0


def measure(urdf: str | None, repeats: int) -> dict:
    times, solver = [], None
    for _ in range(max(1, repeats)):
        started = time.perf_counter()
        robot, x0, problem = build(urdf)
        build_time = time.perf_counter() - started
        solver, solve_time, converged = solve(problem, x0)
        times.append((solve_time, build_time))
    models = list(problem.runningModels)
    datas = list(problem.runningDatas)
    kinds = [knot_kind(m) for m in models]
    # The sequence as runs of equal knots.
    sequence = []
    for kind in kinds:
        key = (kind["kind"], tuple(kind.get("contacts", kind.get("impulses", ()))), tuple(sorted(kind["costs"])))
        if sequence and sequence[-1]["key"] == key:
            sequence[-1]["knots"] += 1
        else:
            sequence.append({"key": key, "knots": 1, **kind})
    for item in sequence:
        item.pop("key")
    # Torques: running knots carry the 12 joint torques (zero-order hold over dt); impulses none.
    torques = [np.asarray(u).tolist() for u in solver.us]
    dts = [getattr(m, "dt", 0.0) for m in models]
    torque_squared = float(sum(float(np.dot(u, u)) * dt for u, dt in zip(solver.us, dts) if len(u)))
    mass = float(pinocchio.computeTotalMass(robot.model))
    result = {
        "tool": "crocoddyl", "crocoddyl": crocoddyl.__version__, "pinocchio": pinocchio.__version__,
        "robot": "talos_legs", "model": urdf or "example-robot-data talos_legs (armature 0.1 kg m^2 per leg joint)",
        "armature": np.asarray(robot.model.armature).tolist(), "nq": robot.model.nq, "nv": robot.model.nv, "mass_kg": mass,
        "step_length_m": STEP_LENGTH, "step_height_m": STEP_HEIGHT, "time_step_s": TIME_STEP,
        "step_knots": STEP_KNOTS, "support_knots": SUPPORT_KNOTS,
        "running_knots": problem.T, "duration_s": float(sum(dts)),
        "solver": "FDDP", "converged": converged, "iterations": int(solver.iter), "cost": float(solver.cost),
        "stop": float(solver.stop),
        "solve_wall_time_s": min(t for t, _ in times), "solve_wall_times_s": [t for t, _ in times],
        "build_wall_time_s": min(b for _, b in times),
        "torque_squared_integral": torque_squared,
        "sequence": sequence,
        "x0": x0.tolist(), "xs": [np.asarray(x).tolist() for x in solver.xs], "us": torques, "dt": dts,
        "wrenches": [wrenches(m, d) for m, d in zip(models, datas)],
        "feet": FEET,
    }
    print(f"crocoddyl FDDP ({'URDF legs' if urdf else 'talos_legs'}): cost {solver.cost:.6g}, {solver.iter} iterations, solve {min(t for t, _ in times):.3f} s, "
          f"integral of squared torques {torque_squared:.6g} N^2 m^2 s", flush=True)
    return result


if __name__ == "__main__":
    raise SystemExit(main())
