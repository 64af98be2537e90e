"""Reference numbers from OpenSim itself for tests/test_osim.py (needs `pip install opensim`; the suite
does not run this script, it reads the JSON files it writes).

For each model: at a few random states (coordinates by name, within their ranges), OpenSim's mass matrix
(Simbody's calcM), its inverse dynamics with every force but gravity switched off (InverseDynamicsSolver),
each body's origin and orientation in the ground, and the matrix N with qdot = N u (Simbody's generalized
speeds u are angular velocities, not Euler-angle rates, on a BallJoint and a FreeJoint).

    /work/venv-opensim/bin/python tests/data/osim/make_reference.py
"""

import json
import pathlib
import sys

import numpy as np
import opensim

HERE = pathlib.Path(__file__).resolve().parent
MODELS = [HERE / name for name in ("pendulum.osim", "double_pendulum.osim", "weld_chain.osim", "planar.osim",
                                   "free.osim", "slider_ball.osim", "custom.osim")]
EXAMPLE = HERE.parents[2] / "models" / "opensim" / "2D_gait.osim"
STATES = 3


def vector(values):
    out = opensim.Vector(len(values), 0.0)
    for i, value in enumerate(values):
        out.set(i, float(value))
    return out


def reference(path: pathlib.Path, rng: np.random.Generator) -> dict:
    model = opensim.Model(str(path))
    for component in model.getComponentsList():
        force = opensim.Force.safeDownCast(component)
        if force is not None:
            force.set_appliesForce(False)
    state = model.initSystem()
    coordinates = model.getCoordinateSet()
    names = [coordinates.get(i).getName() for i in range(coordinates.getSize())]
    # each coordinate's index among Simbody's u and q
    u_index, q_index = {}, {}
    for name in names:
        state.setU(vector(np.zeros(state.getNU())))
        coordinates.get(name).setSpeedValue(state, 1.0)
        u_index[name] = int(np.argmax(np.abs([state.getU().get(i) for i in range(state.getNU())])))
        before = np.array([state.getQ().get(i) for i in range(state.getNQ())])
        coordinates.get(name).setValue(state, coordinates.get(name).getValue(state) + 0.25, False)
        after = np.array([state.getQ().get(i) for i in range(state.getNQ())])
        q_index[name] = int(np.argmax(np.abs(after - before)))
    states = []
    for _ in range(STATES):
        q = {}
        for name in names:
            c = coordinates.get(name)
            low, high = max(c.getRangeMin(), -1.0), min(c.getRangeMax(), 1.0)
            q[name] = float(rng.uniform(low, high))
            c.setValue(state, q[name], False)
        u = {name: float(rng.uniform(-1, 1)) for name in names}
        udot = {name: float(rng.uniform(-1, 1)) for name in names}
        for name in names:
            coordinates.get(name).setSpeedValue(state, u[name])
        model.realizeVelocity(state)
        matter = model.getMatterSubsystem()
        M = opensim.Matrix()
        matter.calcM(state, M)
        M = np.array([[M.get(u_index[a], u_index[b]) for b in names] for a in names])
        udot_vector = np.zeros(state.getNU())
        for name in names:
            udot_vector[u_index[name]] = udot[name]
        tau = opensim.InverseDynamicsSolver(model).solve(state, vector(udot_vector))
        tau = [tau.get(u_index[name]) for name in names]
        N = np.zeros((len(names), len(names)))
        saved = state.getU()
        for j, b in enumerate(names):
            unit = np.zeros(state.getNU())
            unit[u_index[b]] = 1.0
            state.setU(vector(unit))
            model.realizeVelocity(state)
            qdot = state.getQDot()
            N[:, j] = [qdot.get(q_index[a]) for a in names]
        state.setU(saved)
        model.realizePosition(state)
        bodies = {}
        for i in range(model.getBodySet().getSize()):
            body = model.getBodySet().get(i)
            transform = body.getTransformInGround(state)
            p, R = transform.p(), transform.R()
            bodies[body.getName()] = {"position": [p.get(k) for k in range(3)],
                                      "rotation": [[R.get(r, c) for c in range(3)] for r in range(3)]}
        states.append({"q": q, "u": u, "udot": udot, "mass_matrix": M.tolist(), "inverse_dynamics": tau,
                       "qdot_per_u": N.tolist(), "bodies": bodies})
    gravity = model.getGravity()
    return {"model": path.name, "opensim": opensim.__version__, "coordinates": names,
            "gravity": [gravity.get(k) for k in range(3)], "states": states}


def main() -> None:
    opensim.Logger.removeFileSink()  # no opensim.log beside the models
    rng = np.random.default_rng(18)
    for path in [*MODELS, EXAMPLE]:
        data = reference(path, rng)
        target = HERE / f"{path.stem}.reference.json"
        target.write_text(json.dumps(data, indent=1) + "\n")
        print(f"{target.name}: {len(data['states'])} states, {len(data['coordinates'])} coordinates", file=sys.stderr)


if __name__ == "__main__":
    main()
