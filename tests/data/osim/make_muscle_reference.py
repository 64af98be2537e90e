"""Reference numbers from OpenSim itself for tests/test_muscles.py (needs `pip install opensim`; the suite
does not run this script, it reads the JSON files it writes, named *.json but not *.reference.json, the
pattern by which tests/test_osim.py finds its skeleton references).

At 20 random states of 2D_gait.osim (every coordinate uniform within its range, speeds uniform in
[-3, 3] per second, activations and excitations uniform in [0.01, 1]) and at 8 states on either side of
the ConditionalPathPoints' ranges (hip_flexion at 0.785398 +- 0.01, knee_angle at -1.45997, -1.42 and
-0.785398 +- 0.01, both legs), each muscle's length, lengthening speed, moment arm about every coordinate
(GeometryPath::computeMomentArm), fibre length and velocity (and normalised), pennation angle, active
and passive force-length and force-velocity multipliers, active and passive fibre forces, tendon force,
and the activation's time derivative (2D_gait.muscles.json). Then, with every tendon made
compliant (ignore_tendon_compliance false, OpenSim's explicit mode), at 12 random states with normalised
tendon forces uniform in [0.05, 1.2]: tendon and fibre lengths, fibre velocity, pennation, multipliers,
tendon force, the normalised tendon force's time derivative, and the implicit form's equilibrium
residual (calcEquilibriumResidual) at a derivative uniform in [-3, 3] per second
(2D_gait.compliant_tendons.json).

    /work/venv-opensim/bin/python tests/data/osim/make_muscle_reference.py
"""

import json
import pathlib
import sys

import numpy as np
import opensim

HERE = pathlib.Path(__file__).resolve().parent
EXAMPLE = HERE.parents[2] / "models" / "opensim" / "2D_gait.osim"
RANDOM_STATES = 20
BOUNDARIES = (("hip_flexion", 0.785398), ("knee_angle", -1.45997), ("knee_angle", -1.42), ("knee_angle", -0.785398))
QUANTITIES = {
    "length": "getLength", "lengthening_velocity": "getLengtheningSpeed", "fiber_length": "getFiberLength",
    "fiber_velocity": "getFiberVelocity", "normalized_fiber_length": "getNormalizedFiberLength",
    "normalized_fiber_velocity": "getNormalizedFiberVelocity", "pennation_angle": "getPennationAngle",
    "active_force_length_multiplier": "getActiveForceLengthMultiplier",
    "passive_force_multiplier": "getPassiveForceMultiplier",
    "force_velocity_multiplier": "getForceVelocityMultiplier", "active_fiber_force": "getActiveFiberForce",
    "passive_fiber_force": "getPassiveFiberForce", "tendon_force": "getTendonForce",
}


def muscles_of(model) -> dict:
    """2D_gait.osim keeps its muscles among the model's components, where Model::getMuscles() (the
    ForceSet's) does not look."""
    muscles = {}
    for component in model.getComponentsList():
        muscle = opensim.DeGrooteFregly2016Muscle.safeDownCast(component)
        if muscle is not None:
            muscles[muscle.getName()] = muscle
    return muscles


COMPLIANT = {
    "tendon_length": "getTendonLength", "fiber_length": "getFiberLength", "fiber_velocity": "getFiberVelocity",
    "normalized_fiber_velocity": "getNormalizedFiberVelocity", "pennation_angle": "getPennationAngle",
    "active_force_length_multiplier": "getActiveForceLengthMultiplier",
    "passive_force_multiplier": "getPassiveForceMultiplier", "force_velocity_multiplier": "getForceVelocityMultiplier",
    "tendon_force": "getTendonForce", "fiber_force": "getFiberForce",
    "normalized_tendon_force_rate": "getNormalizedTendonForceDerivative",
}


def compliant() -> dict:
    rng = np.random.default_rng(2017)
    model = opensim.Model(str(EXAMPLE))
    for muscle in muscles_of(model).values():
        muscle.set_ignore_tendon_compliance(False)
    state = model.initSystem()
    muscles = muscles_of(model)
    coordinates = model.getCoordinateSet()
    names = [coordinates.get(i).getName() for i in range(coordinates.getSize())]
    states = []
    for _ in range(12):
        q = {n: float(rng.uniform(coordinates.get(n).getRangeMin(), coordinates.get(n).getRangeMax())) for n in names}
        u = {n: float(rng.uniform(-3, 3)) for n in names}
        activation = {n: float(rng.uniform(0.01, 1)) for n in muscles}
        force = {n: float(rng.uniform(0.05, 1.2)) for n in muscles}
        derivative = {n: float(rng.uniform(-3, 3)) for n in muscles}
        for n in names:
            coordinates.get(n).setValue(state, q[n], False)
            coordinates.get(n).setSpeedValue(state, u[n])
        for n, muscle in muscles.items():
            muscle.setActivation(state, activation[n])
            muscle.setNormalizedTendonForce(state, force[n])
        model.realizeAcceleration(state)
        entry = {"q": q, "u": u, "activation": activation, "normalized_tendon_force": force,
                 "normalized_tendon_force_derivative": derivative, "muscles": {}}
        for n, muscle in muscles.items():
            values = {key: getattr(muscle, getter)(state) for key, getter in COMPLIANT.items()}
            values["equilibrium_residual"] = muscle.calcEquilibriumResidual(
                muscle.getLength(state), muscle.getLengtheningSpeed(state), activation[n], force[n], derivative[n])
            entry["muscles"][n] = values
        states.append(entry)
    return {"model": EXAMPLE.name, "opensim": opensim.__version__, "coordinates": names, "muscles": list(muscles),
            "tendon_compliance_dynamics_mode": "explicit", "states": states}


def main() -> None:
    opensim.Logger.removeFileSink()  # no opensim.log beside the models
    rng = np.random.default_rng(2016)
    model = opensim.Model(str(EXAMPLE))
    state = model.initSystem()
    coordinates = model.getCoordinateSet()
    names = [coordinates.get(i).getName() for i in range(coordinates.getSize())]
    muscles = muscles_of(model)
    muscle_names = list(muscles)
    probes = [None] * RANDOM_STATES + [(coordinate, value + side) for coordinate, value in BOUNDARIES
                                       for side in (-0.01, 0.01)]
    states = []
    for probe in probes:
        q = {}
        for name in names:
            c = coordinates.get(name)
            q[name] = float(rng.uniform(c.getRangeMin(), c.getRangeMax()))
        if probe is not None:
            q[f"{probe[0]}_l"] = q[f"{probe[0]}_r"] = probe[1]
        u = {name: float(rng.uniform(-3, 3)) for name in names}
        activation = {name: float(rng.uniform(0.01, 1)) for name in muscle_names}
        excitation = {name: float(rng.uniform(0.01, 1)) for name in muscle_names}
        for name in names:
            coordinates.get(name).setValue(state, q[name], False)
            coordinates.get(name).setSpeedValue(state, u[name])
        for name in muscle_names:
            muscles[name].setActivation(state, activation[name])
        model.realizeVelocity(state)  # OpenSim marks the controls valid only from this stage on
        controls = model.updControls(state)
        for name in muscle_names:
            muscles[name].setControls(opensim.Vector(1, excitation[name]), controls)
        model.setControls(state, controls)
        model.realizeAcceleration(state)
        entry = {"q": q, "u": u, "activation": activation, "excitation": excitation,
                 "probe": None if probe is None else f"{probe[0]} = {probe[1]:.6f}", "muscles": {}}
        for name in muscle_names:
            muscle = muscles[name]
            values = {key: getattr(muscle, getter)(state) for key, getter in QUANTITIES.items()}
            values["activation_rate"] = muscle.getStateVariableDerivativeValue(state, "activation")
            values["moment_arms"] = {c: muscle.getGeometryPath().computeMomentArm(state, coordinates.get(c))
                                     for c in names}
            entry["muscles"][name] = values
        states.append(entry)
    data = {"model": EXAMPLE.name, "opensim": opensim.__version__, "coordinates": names, "muscles": muscle_names,
            "states": states}
    target = HERE / "2D_gait.muscles.json"
    target.write_text(json.dumps(data, separators=(",", ":")) + "\n")
    print(f"{target.name}: {len(states)} states, {len(muscle_names)} muscles", file=sys.stderr)
    data = compliant()
    target = HERE / "2D_gait.compliant_tendons.json"
    target.write_text(json.dumps(data, separators=(",", ":")) + "\n")
    print(f"{target.name}: {len(data['states'])} states, {len(data['muscles'])} muscles", file=sys.stderr)


if __name__ == "__main__":
    main()
