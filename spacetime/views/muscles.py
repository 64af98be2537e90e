"""What a view draws of a model's muscles and foot contacts: each muscle's path as the polyline
through its active points, and each smooth contact's sphere, in world coordinates per frame.

A muscle's path (`spacetime.model.muscles.paths`) runs through its points in order: a
`ConditionalPathPoint` only while its coordinate is within its range (widened by OpenSim's 1e-5,
switched as the physics switches it, `paths.is_active`), a `MovingPathPoint` where its functions
of the coordinate put it (`paths.local_location`, clamped as OpenSim clamps). The polyline's length
is therefore the muscle-tendon length the problem used (`MuscleSet.lengths`). The scene
(`spacetime.views.scene`) draws each segment as a thin cylinder coloured by the muscle's
activation at that frame (`LEVELS` colours from grey-blue at 0 to red at 1).
"""

from __future__ import annotations

import casadi
import numpy as np

from spacetime.model.muscles.paths import is_active, local_location

LEVELS = 5  # colours of a muscle by activation: [0, 0.2), [0.2, 0.4), ... [0.8, 1]
LOW, HIGH = np.array([0.55, 0.6, 0.7]), np.array([0.84, 0.15, 0.16])


def level_colors() -> list[int]:
    """The LEVELS colours (0xRRGGBB) from inactive to fully active."""
    out = []
    for k in range(LEVELS):
        r, g, b = LOW + (HIGH - LOW) * k / (LEVELS - 1)
        out.append((int(round(r * 255)) << 16) + (int(round(g * 255)) << 8) + int(round(b * 255)))
    return out


def level(activation: float) -> int:
    """The colour index of an activation in [0, 1] (clipped)."""
    return int(min(LEVELS - 1, max(0, np.floor(float(activation) * LEVELS))))


_FUNCTIONS: dict[int, tuple] = {}


def path_function(model) -> casadi.Function:
    """q -> (positions (3, points), active (points,)) of every path point of every muscle, in the
    muscles' order then the points' (a point that is not conditional is always active): the
    symbolic path of `MuscleSet.length_expressions`, evaluated numerically. Built once per model."""
    key = id(model)
    if key in _FUNCTIONS and _FUNCTIONS[key][0] is model:
        return _FUNCTIONS[key][1]
    muscles = model.muscles
    q = casadi.SX.sym("q", model.nq)
    placements = {}

    def coordinate(name: str):
        return q[muscles.coordinates[name]]

    positions, active = [], []
    for muscle in muscles.definitions:
        for point in muscle.path.points:
            if point.body not in placements:
                placements[point.body] = (casadi.SX.zeros(3), casadi.SX.eye(3)) if point.body == "ground" else \
                    model.frame_placement(point.body)(q)
            p, R = placements[point.body]
            positions.append(p + casadi.mtimes(R, local_location(point, coordinate)))
            flag = is_active(point, coordinate)
            active.append(casadi.SX(1.0) if flag is None else casadi.if_else(flag, 1.0, 0.0))
    function = casadi.Function("muscle_path_points", [q], [casadi.horzcat(*positions), casadi.vertcat(*active)],
                               ["q"], ["positions", "active"])
    _FUNCTIONS[key] = (model, function)
    return function


def muscle_polylines(model, q: np.ndarray) -> dict[str, np.ndarray]:
    """Each muscle's path at configuration q: (points, 3) world positions (m) of its active points,
    in the model's frame (an OpenSim model's y up)."""
    muscles = getattr(model, "muscles", None)
    if muscles is None or len(muscles) == 0:
        return {}
    positions, active = path_function(model)(np.asarray(q, dtype=float).ravel())
    positions, active = np.array(positions, dtype=float), np.array(active, dtype=float).ravel() > 0.5
    out, first = {}, 0
    for muscle in muscles.definitions:
        count = len(muscle.path.points)
        chosen = active[first:first + count]
        out[muscle.name] = positions[:, first:first + count][:, chosen].T.copy()
        first += count
    return out


def polyline_length(points: np.ndarray) -> float:
    """The length of a polyline (points, 3): the sum of its segments."""
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum()) if len(points) > 1 else 0.0


def muscle_frames(model, configurations: np.ndarray) -> dict[str, list[np.ndarray]]:
    """Each muscle's polyline at each configuration (a list over frames: the number of points
    changes where a conditional point switches)."""
    out: dict[str, list[np.ndarray]] = {}
    for q in configurations:
        for name, points in muscle_polylines(model, q).items():
            out.setdefault(name, []).append(points)
    return out


def max_points(model) -> dict[str, int]:
    """The most points each muscle's path can have (all of them active)."""
    muscles = getattr(model, "muscles", None)
    return {} if muscles is None else {m.name: len(m.path.points) for m in muscles.definitions}


def sphere_frames(model, contacts, configurations: np.ndarray) -> list[tuple[str, float, np.ndarray]]:
    """(name, radius (m), centres (frames, 3) world) of each smooth contact's sphere (`SmoothContact`)."""
    import pinocchio as pin

    data = model.pinocchio.createData()
    out = []
    centres = np.zeros((len(contacts), len(configurations), 3))
    for k, q in enumerate(configurations):
        pin.framesForwardKinematics(model.pinocchio, data, q)
        for j, contact in enumerate(contacts):
            sphere = contact.sphere
            placement = data.oMf[model.frame_id(sphere.frame)]
            centres[j, k] = placement.translation + placement.rotation @ np.asarray(sphere.location, dtype=float)
    for j, contact in enumerate(contacts):
        out.append((contact.name, float(contact.sphere.radius), centres[j]))
    return out
