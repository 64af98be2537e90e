"""OpenSim's numbers at fresh random states of 2D_gait.osim, for tests/test_opensim_live.py, which runs
this script in a child process of a Python that has the opensim package (`pip install opensim`; the
`[opensim]` extra). OpenSim's wheel carries its own libcasadi (3.7): `import opensim` and `import
casadi` (3.8, spacetime's) cannot share one process (each makes the other's import fail with an
undefined symbol), so the comparison crosses a process boundary as JSON.

    python tests/data/osim/opensim_live.py SEED STATES [TABLE ...] > out.json

At STATES states drawn from SEED (coordinates uniform within their ranges (at most +-1.2), speeds
uniform in [-2, 2] per second for the skeleton and as make_contact_reference.py draws them for the
muscle and contact states, whose pelvis height puts the lowest contact sphere 0 to 2 cm into the
floor, activations uniform in [0.01, 1]):
- `skeleton`: the mass matrix (Simbody's calcM) and the inverse dynamics at random accelerations with
  every force switched off (gravity only), by coordinate name;
- `muscles`: each muscle's length, lengthening speed, moment arm about every coordinate
  (GeometryPath::computeMomentArm) and tendon force at the drawn activation;
- `contacts`: the generalized forces of all SmoothSphereHalfSpaceForces together (inverse dynamics
  residual with them off minus with them on, at zero acceleration);
and per TABLE, OpenSim's TimeSeriesTable of the file: its labels, times and values.
"""

import json
import pathlib
import sys

import numpy as np
import opensim

HERE = pathlib.Path(__file__).resolve().parent
EXAMPLE = HERE.parents[2] / "models" / "opensim" / "2D_gait.osim"


def vector(values):
    out = opensim.Vector(len(values), 0.0)
    for i, value in enumerate(values):
        out.set(i, float(value))
    return out


def speed_indices(model, state, names):
    """Each coordinate's index among Simbody's generalized speeds u."""
    coordinates = model.getCoordinateSet()
    index = {}
    for name in names:
        state.setU(vector(np.zeros(state.getNU())))
        coordinates.get(name).setSpeedValue(state, 1.0)
        index[name] = int(np.argmax(np.abs([state.getU().get(i) for i in range(state.getNU())])))
    return index


# Speeds of the contact states (rad/s, m/s), as make_contact_reference.py draws them: a foot leaving
# the floor faster than 1 / (1.5 c) = 0.33 m/s (Hunt-Crossley, c = 2 s/m) has no contact force at all
CONTACT_SPEEDS = {"pelvis_tx": (-0.8, 0.8), "pelvis_ty": (-0.15, 0.15)}  # the others: (-0.6, 0.6)


def draw_state(model, state, rng, names, muscles=(), speeds=None):
    """A random state set into `state`: (q, u, activation) by name; speeds in [-2, 2] per second, or
    by `speeds` (name -> range, default (-0.6, 0.6))."""
    coordinates = model.getCoordinateSet()
    q = {}
    for name in names:
        c = coordinates.get(name)
        q[name] = float(rng.uniform(max(c.getRangeMin(), -1.2), min(c.getRangeMax(), 1.2)))
    u = {name: float(rng.uniform(-2, 2) if speeds is None else rng.uniform(*speeds.get(name, (-0.6, 0.6))))
         for name in names}
    activation = {name: float(rng.uniform(0.01, 1)) for name in muscles}
    for name in names:
        coordinates.get(name).setValue(state, q[name], False)
        coordinates.get(name).setSpeedValue(state, u[name])
    return q, u, activation


def skeleton(rng, count):
    model = opensim.Model(str(EXAMPLE))
    for component in model.getComponentsList():
        force = opensim.Force.safeDownCast(component)
        if force is not None:
            force.set_appliesForce(False)
    state = model.initSystem()
    coordinates = model.getCoordinateSet()
    names = [coordinates.get(i).getName() for i in range(coordinates.getSize())]
    index = speed_indices(model, state, names)
    out = []
    for _ in range(count):
        q, u, _ = draw_state(model, state, rng, names)
        udot = {name: float(rng.uniform(-3, 3)) for name in names}
        model.realizeVelocity(state)
        M = opensim.Matrix()
        model.getMatterSubsystem().calcM(state, M)
        udot_vector = np.zeros(state.getNU())
        for name in names:
            udot_vector[index[name]] = udot[name]
        tau = opensim.InverseDynamicsSolver(model).solve(state, vector(udot_vector))
        out.append({"q": q, "u": u, "udot": udot,
                    "mass_matrix": [[M.get(index[a], index[b]) for b in names] for a in names],
                    "inverse_dynamics": {name: tau.get(index[name]) for name in names}})
    return names, out


def muscles_and_contacts(rng, count):
    model = opensim.Model(str(EXAMPLE))
    state = model.initSystem()
    # the contacts' residuals on a copy whose other forces are off (set before initSystem, as
    # make_contact_reference.py does: OpenSim's inverse dynamics then sees only gravity and contacts)
    alone = opensim.Model(str(EXAMPLE))
    for component in alone.getComponentsList():
        smooth = opensim.SmoothSphereHalfSpaceForce.safeDownCast(component)  # cast first, as
        force = opensim.Force.safeDownCast(component)  # make_contact_reference.py does
        if smooth is None and force is not None:
            force.set_appliesForce(False)
    alone_state = alone.initSystem()
    coordinates = model.getCoordinateSet()
    names = [coordinates.get(i).getName() for i in range(coordinates.getSize())]
    index = speed_indices(alone, alone_state, names)
    muscles, contacts = {}, {}
    for component in model.getComponentsList():
        muscle = opensim.DeGrooteFregly2016Muscle.safeDownCast(component)
        if muscle is not None:
            muscles[muscle.getName()] = muscle
    for component in alone.getComponentsList():
        smooth = opensim.SmoothSphereHalfSpaceForce.safeDownCast(component)
        if smooth is not None:  # by path: the list's proxies do not toggle the model's own elements
            contacts[smooth.getName()] = opensim.SmoothSphereHalfSpaceForce.safeDownCast(
                alone.getComponent(smooth.getAbsolutePathString()))
    spheres = [opensim.ContactSphere.safeDownCast(alone.getComponent(
        f"/contactgeometryset/{force.getConnectee('sphere').getName()}")) for force in contacts.values()]
    solver = opensim.InverseDynamicsSolver(alone)
    out = []
    for _ in range(count):
        q, u, activation = draw_state(alone, alone_state, rng, names, muscles, CONTACT_SPEEDS)
        alone.realizePosition(alone_state)

        def height(sphere):
            return sphere.getFrame().findStationLocationInGround(alone_state, sphere.get_location()).get(1) - \
                sphere.getRadius()

        q["pelvis_ty"] -= min(height(sphere) for sphere in spheres) + float(rng.uniform(0.0, 0.02))
        for name in names:
            coordinates.get(name).setValue(state, q[name], False)
            coordinates.get(name).setSpeedValue(state, u[name])
            alone.getCoordinateSet().get(name).setValue(alone_state, q[name], False)
        for name, a in activation.items():
            muscles[name].setActivation(state, a)
        model.realizeDynamics(state)
        entry = {"q": q, "u": u, "activation": activation, "muscles": {}}
        for name, muscle in muscles.items():
            entry["muscles"][name] = {
                "length": muscle.getLength(state), "lengthening_velocity": muscle.getLengtheningSpeed(state),
                "tendon_force": muscle.getTendonForce(state),
                "moment_arms": {c: muscle.getGeometryPath().computeMomentArm(state, coordinates.get(c))
                                for c in names}}

        def residual():
            alone.realizeDynamics(alone_state)  # the solver reads the forces of a realized state
            tau = solver.solve(alone_state, vector(np.zeros(alone_state.getNU())))
            return np.array([tau.get(index[name]) for name in names])

        with_contacts = residual()
        for force in contacts.values():
            force.setAppliesForce(alone_state, False)
        without = residual()
        for force in contacts.values():
            force.setAppliesForce(alone_state, True)
        entry["contact_generalized_force"] = dict(zip(names, (without - with_contacts).tolist()))
        out.append(entry)
    return list(muscles), out


def table(path):
    data = opensim.TimeSeriesTable(str(path))
    labels = list(data.getColumnLabels())
    times = list(data.getIndependentColumn())
    values = data.getMatrix().to_numpy().tolist()
    return {"labels": labels, "times": times, "values": values}


def main() -> None:
    opensim.Logger.removeFileSink()
    opensim.Logger.setLevelString("error")
    seed, count, tables = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3:]
    rng = np.random.default_rng(seed)
    names, skeleton_states = skeleton(rng, count)
    muscle_names, states = muscles_and_contacts(rng, count)
    json.dump({"opensim": opensim.__version__, "coordinates": names, "muscles": muscle_names,
               "skeleton": skeleton_states, "states": states,
               "tables": {path: table(path) for path in tables}}, sys.stdout)


if __name__ == "__main__":
    main()
