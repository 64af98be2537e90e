"""Reference numbers from OpenSim itself for tests/test_smooth_contact.py (needs `pip install opensim`;
the suite does not run this script, it reads the JSON file it writes).

2D_gait.osim at random states with its feet near and in the floor: joint angles drawn in a walking
range, then the pelvis height set so that the lowest contact sphere is indented by a drawn depth
(0 to 2 cm, a few states just above the floor), and random speeds (the pelvis's forward speed up to
0.8 m/s, so that the spheres' slip speeds fall on both sides of the 0.2 m/s transition velocity).
At each state, per SmoothSphereHalfSpaceForce: OpenSim's getRecordValues (force and torque on the
sphere's body and on the half-space, ground axes, torque about each body's origin), the sphere
centre's position and velocity in the ground, and the generalized forces the element applies,
found with OpenSim's InverseDynamicsSolver as the difference of the residual forces with the element
switched off and on (every other force is off, so gravity and the velocity terms cancel).

    /work/venv-opensim/bin/python tests/data/osim/make_contact_reference.py
"""

import json
import pathlib
import sys

import numpy as np
import opensim

HERE = pathlib.Path(__file__).resolve().parent
EXAMPLE = HERE.parents[2] / "models" / "opensim" / "2D_gait.osim"
TARGET = HERE / "2D_gait.contact_reference.json"
STATES = 20
# drawing ranges (rad, m, rad/s, m/s) for the coordinates and their speeds
ANGLES = {"pelvis_tilt": (-0.3, 0.3), "pelvis_tx": (-1.0, 1.0), "hip_flexion_l": (-0.5, 0.8),
          "hip_flexion_r": (-0.5, 0.8), "knee_angle_l": (-1.2, 0.0), "knee_angle_r": (-1.2, 0.0),
          "ankle_angle_l": (-0.5, 0.4), "ankle_angle_r": (-0.5, 0.4), "lumbar": (-0.3, 0.3)}
SPEEDS = {"pelvis_tx": (-0.8, 0.8), "pelvis_ty": (-0.15, 0.15)}  # the others: (-0.6, 0.6)


def vector(values):
    out = opensim.Vector(len(values), 0.0)
    for i, value in enumerate(values):
        out.set(i, float(value))
    return out


def vec3(value):
    return [value.get(k) for k in range(3)]


def main() -> None:
    opensim.Logger.removeFileSink()
    opensim.Logger.setLevelString("error")
    rng = np.random.default_rng(183)
    model = opensim.Model(str(EXAMPLE))
    contacts = []
    for component in model.getComponentsList():
        force = opensim.Force.safeDownCast(component)
        if force is None:
            continue
        smooth = opensim.SmoothSphereHalfSpaceForce.safeDownCast(component)
        if smooth is None:
            force.set_appliesForce(False)
        else:
            contacts.append(smooth.getName())
    state = model.initSystem()
    coordinates = model.getCoordinateSet()
    names = [coordinates.get(i).getName() for i in range(coordinates.getSize())]
    u_index = {}
    for name in names:
        state.setU(vector(np.zeros(state.getNU())))
        coordinates.get(name).setSpeedValue(state, 1.0)
        u_index[name] = int(np.argmax(np.abs([state.getU().get(i) for i in range(state.getNU())])))
    forces = {name: opensim.SmoothSphereHalfSpaceForce.safeDownCast(model.getComponent(f"/{name}")) for name in contacts}
    spheres = {name: opensim.ContactSphere.safeDownCast(model.getComponent(
        f"/contactgeometryset/{forces[name].getConnectee('sphere').getName()}")) for name in contacts}
    solver = opensim.InverseDynamicsSolver(model)

    def residual(udot):
        tau = solver.solve(state, vector(udot))
        return np.array([tau.get(u_index[name]) for name in names])

    states = []
    for number in range(STATES):
        q = {name: float(rng.uniform(*ANGLES[name])) if name in ANGLES else 0.0 for name in names}
        for name in names:
            coordinates.get(name).setValue(state, q[name], False)
        model.realizePosition(state)
        heights = {name: spheres[name].getFrame().findStationLocationInGround(state, spheres[name].get_location()).get(1)
                   - spheres[name].getRadius() for name in contacts}
        lowest = min(heights, key=heights.get)
        depth = float(rng.uniform(-0.005, 0.0)) if number % 5 == 4 else float(rng.uniform(0.0, 0.02))
        q["pelvis_ty"] = -heights[lowest] - depth
        coordinates.get("pelvis_ty").setValue(state, q["pelvis_ty"], False)
        u = {name: float(rng.uniform(*SPEEDS.get(name, (-0.6, 0.6)))) for name in names}
        for name in names:
            coordinates.get(name).setSpeedValue(state, u[name])
        model.realizeDynamics(state)
        elements = {}
        for name in contacts:
            record = forces[name].getRecordValues(state)
            sphere = spheres[name]
            centre = sphere.getFrame().findStationLocationInGround(state, sphere.get_location())
            velocity = sphere.getFrame().findStationVelocityInGround(state, sphere.get_location())
            elements[name] = {"record": [record.get(i) for i in range(record.getSize())],
                              "sphere_centre": vec3(centre), "sphere_velocity": vec3(velocity)}
        udot = np.zeros(state.getNU())
        total_on = residual(udot)
        for name in contacts:
            forces[name].setAppliesForce(state, False)
        total_off = residual(udot)
        for name in contacts:
            forces[name].setAppliesForce(state, True)
            on = residual(udot)
            forces[name].setAppliesForce(state, False)
            elements[name]["generalized_force"] = dict(zip(names, (total_off - on).tolist()))
        for name in contacts:
            forces[name].setAppliesForce(state, True)
        states.append({"q": q, "u": u, "lowest": lowest, "depth": depth, "elements": elements,
                       "generalized_force": dict(zip(names, (total_off - total_on).tolist()))})
    labels = {name: [forces[name].getRecordLabels().get(i) for i in range(forces[name].getRecordLabels().getSize())]
              for name in contacts}  # the names of each element's record values
    data = {"model": EXAMPLE.name, "opensim": opensim.__version__, "coordinates": names, "contacts": contacts,
            "record_labels": labels, "states": states}
    TARGET.write_text(json.dumps(data, indent=1) + "\n")
    print(f"{TARGET.name}: {len(states)} states, {len(contacts)} contacts", file=sys.stderr)


if __name__ == "__main__":
    main()
