"""The motion in 3-D: the model's URDF visuals played along a results trajectory with meshcat.

Two ways to see it, one scene:
- `live_view(results)`: a live meshcat viewer. It starts a meshcat server listening on 127.0.0.1 only
  (`spacetime.views.meshcat_server`; the first free port from `port` up) or attaches to a running one
  (`zmq_url`), draws the scene and returns a `LiveView` whose `url` is the page to open.
- `animation_html(results)`: one standalone HTML page, meshcat's viewer script inlined and the
  scene's commands embedded, that plays without a server or a network.

The scene: every visual element of the URDF (Pinocchio's visual geometry model: boxes,
cylinders, spheres, capsules, STL/DAE/OBJ meshes, `package://` paths resolved with the model's
package folders), animated in real time with meshcat's controls (Open Controls > Animations:
play, pause, reset, time scrubber, time scale). Joint torques are discs centred on each actuated
revolute joint, in the plane the joint turns in: red for a positive torque (about the joint axis,
on the child link), blue for a negative one, radius proportional to |tau| (`DISC_RADIUS` at the
largest torque, or at `DISC_TORQUE` N m when all torques are smaller, so numerical noise stays
invisible). A walker walks down its slope (drawn as a plank) for `steps` consecutive steps of its
periodic gait: at each heel strike the legs swap roles through the walker's relabel map, and the
new stance foot, at the landing point, stays pinned until the next strike. Coordinates: the slope
frame (x down the slope, z normal to it), turned by the slope angle about y so that world z is up.
The camera looks at the sagittal (x, z) plane from -y.
"""

from __future__ import annotations

import base64
import math
import os
import pathlib
import selectors
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

import numpy as np

from spacetime.errors import ModelError, ProblemError, ResultsError, SpacetimeError
from spacetime.limits import MAX_ANIMATED_STEPS, check_bound, check_memory

FPS = 60  # animation frames per second of motion; playback is in real time
WALKER_STEPS = 4
DISC_RADIUS = 0.15  # m, the torque disc at the largest torque
DISC_TORQUE = 1.0  # N m: torques are scaled to at least this, so that 1e-10 N m stays invisible
PERIODICITY_TOLERANCE = 1e-3  # rad: a step that does not repeat itself to this is shown alone
ARROW_LENGTH = 0.5  # of the motion's height: the largest contact force's arrow
ARROW_RADIUS = 0.006  # m
ROOT = "spacetime"  # scene path of everything drawn, under meshcat's /meshcat


# --- the motion ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Motion:
    """What the scene plays: frame times and, per frame, the drawing model's configuration.

    `model` is a Pinocchio model: the walker's floating (planar-xz) model, rooted at the first
    stance leg, or the results' own model. `joints` (per frame, for the torque discs): world
    placement (position, rotation) of each actuated joint, and `tau` its torque.
    """

    times: np.ndarray  # (m,) s
    configurations: np.ndarray  # (m, model.nq)
    model: object  # pinocchio.Model
    joint_positions: np.ndarray  # (m, len(actuated), 3) m
    joint_axes: np.ndarray  # (m, len(actuated), 3) unit vectors
    tau: np.ndarray  # (m, len(actuated)) N m
    steps: int
    step_length: float | None  # m, along the slope
    slope: float  # rad
    note: str  # why fewer steps than asked, or ""
    contact_points: np.ndarray | None = None  # (m, contacts, 3) m, world positions of the contact frames
    contact_forces: np.ndarray | None = None  # (m, contacts, 3) N, world axes; NaN where not in contact


def _resample(pin_model, t: np.ndarray, q: np.ndarray, times: np.ndarray) -> np.ndarray:
    """q at `times` (within [t0, t_end]), interpolated on the configuration manifold."""
    import pinocchio as pin

    index = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
    span = np.where(t[index + 1] > t[index], t[index + 1] - t[index], 1.0)
    u = np.clip((times - t[index]) / span, 0.0, 1.0)
    return np.array([pin.interpolate(pin_model, q[i], q[i + 1], float(s)) for i, s in zip(index, u)])


def _resample_linear(t: np.ndarray, values: np.ndarray, times: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(times, t, column) for column in values.T]) if values.shape[1] else \
        np.zeros((len(times), 0))


def _revolute_axis(joint) -> np.ndarray | None:
    """The local axis of a revolute joint, None for any other kind (no torque disc)."""
    name = joint.shortname()
    if name in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return np.eye(3)["XYZ".index(name[-1])]
    if name == "JointModelRevoluteUnaligned":
        return np.asarray(joint.axis, dtype=float)
    return None


def _joint_frames(model, results, stance_q: np.ndarray, offset: np.ndarray):
    """World positions and axes of the actuated joints, for configurations of `model` (a Model)."""
    import pinocchio as pin

    data = model.pinocchio.createData()
    ids = [model.joint_id(name) for name in results.trajectory.actuated]
    positions = np.zeros((len(stance_q), len(ids), 3))
    axes = np.zeros_like(positions)
    for k, q in enumerate(stance_q):
        pin.forwardKinematics(model.pinocchio, data, q)
        for j, joint in enumerate(ids):
            axis = _revolute_axis(model.pinocchio.joints[joint])
            placement = data.oMi[joint]
            positions[k, j] = placement.translation + offset[k]
            axes[k, j] = placement.rotation @ (axis if axis is not None else np.zeros(3))
    return positions, axes


def _frame_times(duration: float, fps: float) -> np.ndarray:
    return np.linspace(0.0, duration, max(2, int(round(duration * fps)) + 1))


def check_steps(steps) -> int:
    """The number of walker steps to animate, refused in one line unless a whole number within the bound."""
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)):
        raise ProblemError(f"animation: steps must be a whole number of walker steps, got {steps!r}")
    check_bound("animation", "steps", int(steps), MAX_ANIMATED_STEPS)
    return int(steps)


def motion(results, model=None, *, steps: int | None = None, fps: float = FPS) -> Motion:
    """The frames to play: a walker's `steps` consecutive steps (default 4), any other model's trajectory.

    `model` is a `Walker` or a `Model`; by default the one the results record (`results_model`).
    """
    from spacetime.io.results import results_model
    from spacetime.walking.walker import Walker

    if model is None:
        model = results_model(results)
    t, q, tau = results.t, results.q, results.tau
    if len(t) < 2 or not t[-1] > t[0]:
        raise ResultsError(f"{results.folder}: the trajectory has {len(t)} instants over "
                           f"{t[-1] - t[0] if len(t) else 0:g} s; there is no motion to show")
    if isinstance(model, Walker):
        return _walking_motion(results, model, check_steps(steps if steps is not None else WALKER_STEPS), fps)
    if q.shape[1] != model.nq:
        raise ResultsError(f"{results.folder}: q has {q.shape[1]} columns, the model {model.source} has nq = "
                           f"{model.nq}")
    times = _frame_times(t[-1] - t[0], fps)
    configurations = _resample(model.pinocchio, t, q, times + t[0])
    positions, axes = _joint_frames(model, results, configurations, np.zeros((len(times), 3)))
    points, forces = _contacts(model, results, configurations, times + t[0])
    return Motion(times, configurations, model.pinocchio, positions, axes,
                  _resample_linear(t, tau, times + t[0]), 1, None, 0.0, "", points, forces)


def _contacts(model, results, configurations: np.ndarray, times: np.ndarray):
    """World positions of the contact frames and their forces (3-D, NaN where a frame is not in
    contact) at the animation's frames; (None, None) for a motion without contacts."""
    import pinocchio as pin

    records = results.metadata.get("contact_forces") or {}
    if not records:
        return None, None
    data = model.pinocchio.createData()
    ids = [model.frame_id(frame) for frame in records]
    points = np.zeros((len(configurations), len(ids), 3))
    for k, q in enumerate(configurations):
        pin.framesForwardKinematics(model.pinocchio, data, q)
        points[k] = [data.oMf[i].translation for i in ids]
    forces = np.zeros_like(points)
    for j, record in enumerate(records.values()):
        columns = ["xyz".index(axis) for axis in record["axes"]]
        nodes = np.asarray(record["N"], dtype=float)
        forces[:, j, columns] = _resample_linear(results.t, nodes, times)
    forces[np.isnan(forces).any(axis=2)] = np.nan  # out of contact: no force at all, not a zero y
    return points, forces


@dataclass(frozen=True)
class _Step:
    """One step of a walk: its rows of the results, its time from its heel strike, its walker,
    step length and the swing foot's height at its end."""

    @property
    def relabel(self) -> np.ndarray:
        """The (pitch, joints) block of the walker's relabel map."""
        return self.walker.relabel[:, 2:]

    rows: slice
    t: np.ndarray  # (rows,) s from the step's start
    walker: object  # spacetime.walking.Walker
    step_length: float  # m
    landing_height: float  # m, of the swing foot at the step's end


def _steps_of(results, walker) -> list[_Step]:
    """The steps a results folder holds: one, or one per phase of a multiphase walk, each with its
    own walker (`phase_models`)."""
    from spacetime.io.results import phase_models
    from spacetime.walking.walker import Walker

    phases = results.metadata.get("phases") or []
    if not phases:
        parts = [(None, slice(0, len(results.t)), walker)]
    else:
        parts = [(phase["name"], slice(*phase["rows"]), each) for phase, each in zip(phases, phase_models(results))]
    steps = []
    for name, rows, each in parts:
        if not isinstance(each, Walker) or each.nq != walker.nq:
            raise ResultsError(f"{results.folder}: phase '{name}' is not a step of a walker like the first "
                               "phase's; a multiphase motion is drawn as a walk only when every phase is")
        length, height = (float(x) for x in np.array(each.swing_foot_position(results.q[rows][-1])).ravel())
        steps.append(_Step(rows, results.t[rows] - results.t[rows][0], each, length, height))
    return steps


def _walking_motion(results, walker, steps: int, fps: float) -> Motion:
    """Consecutive steps of a walker's gait in the floating model of its first stance leg.

    Step k plays the k-th step's trajectory (the one step a single-phase folder holds, or the
    phases of a multiphase walk in turn) relabelled back into the first step's labels: the
    floating pitch and joints are A_0^-1 ... A_(k-1)^-1 q(t), A_j the relabel map's (pitch, joints)
    block of step j (the legs swap at each strike: for a biped A^2 = I), and the floating x, z put
    the step's stance foot (the first stance foot on even steps, the first swing foot on odd ones)
    where the previous steps have brought it down the slope. For the walkers of
    `Walker.compass_pair` this draws each phase with the first walker's legs, which are the same
    physical legs relabelled.
    """
    import pinocchio as pin

    if steps < 1:
        raise SpacetimeError(f"steps must be at least 1, got {steps}")
    q = results.q
    if q.shape[1] != walker.nq:
        raise ResultsError(f"{results.folder}: q has {q.shape[1]} columns, the walker {walker.model.source} "
                           f"has nq = {walker.nq}")
    cycle = _steps_of(results, walker)
    back = [np.linalg.inv(step.relabel) for step in cycle]  # each step's labels -> the previous step's
    mismatch = max(float(np.abs(step.relabel @ q[step.rows][-1] - q[cycle[(j + 1) % len(cycle)].rows][0]).max())
                   for j, step in enumerate(cycle))
    landing = max(abs(step.landing_height) for step in cycle)
    note, identity = "", np.eye(len(back[0]))
    # One floating model draws every step, its stance foot pinned on even steps and its swing foot
    # on odd ones: so any two consecutive steps must swap the legs back.
    swap_back = all(np.allclose(back[j] @ back[(j + 1) % len(back)], identity, atol=1e-12) for j in range(len(back)))
    if steps > 1 and not swap_back:
        note = "one step shown: the relabel maps do not swap the legs back after two steps"
        cycle = cycle[:1]
    elif steps > len(cycle) and (mismatch > PERIODICITY_TOLERANCE or landing > PERIODICITY_TOLERANCE):
        note = (f"{'one step' if len(cycle) == 1 else 'the phases once'} shown: the motion does not repeat itself "
                f"(a heel strike's configuration is {mismatch:.2g} rad from the next step's first node, a swing "
                f"foot lands {landing:.2g} m above the slope)")
    if note:
        steps = len(cycle)
    played = [cycle[k % len(cycle)] for k in range(steps)]
    starts = np.concatenate([[0.0], np.cumsum([step.t[-1] for step in played])])
    # Each frame holds the floating configuration and every joint's position and axis, and the
    # report writes them as text (about 20 bytes a number, several copies on the way).
    frames = float(starts[-1]) * fps + 1
    check_memory("animation", f"{steps} steps ({frames:.0f} frames at {fps:g} frames/s)",
                 frames * (walker.floating.nq + 7 * results.tau.shape[1]) * 8 * 50)
    times = _frame_times(float(starts[-1]), fps)
    k = np.minimum(np.searchsorted(starts, times, side="right") - 1, steps - 1)
    floating = walker.floating
    data = floating.pinocchio.createData()
    feet = [floating.frame_id(walker.stance_foot), floating.frame_id(walker.swing_foot)]
    to_first, advance = [identity], np.concatenate([[0.0], np.cumsum([step.step_length for step in played])])
    for j in range(1, steps):
        to_first.append(to_first[-1] @ back[(j - 1) % len(cycle)])
    configurations = np.zeros((len(times), floating.nq))
    stance_q = np.zeros((len(times), walker.nq))
    tau = np.zeros((len(times), results.tau.shape[1]))
    positions = np.zeros((len(times), results.tau.shape[1], 3))
    axes = np.zeros_like(positions)
    for j, step in enumerate(played):
        here = k == j
        local = times[here] - starts[j]
        stance_q[here] = _resample(step.walker.model.pinocchio, step.t, q[step.rows], local)
        tau[here] = _resample_linear(step.t, results.tau[step.rows], local)
        offset = np.tile([advance[j], 0.0, 0.0], (int(here.sum()), 1))  # the step's stance foot, on the slope
        positions[here], axes[here] = _joint_frames(step.walker.model, results, stance_q[here], offset)
    for i, (j, qs) in enumerate(zip(k, stance_q)):
        joints = to_first[j] @ qs
        configuration = np.r_[0.0, 0.0, joints]
        pin.framesForwardKinematics(floating.pinocchio, data, configuration)
        foot = data.oMf[feet[j % 2]].translation
        configurations[i] = np.r_[advance[j] - foot[0], -foot[2], joints]
    return Motion(times, configurations, floating.pinocchio, positions, axes, tau, steps,
                  float(advance[-1] / steps), walker.slope, note)


# --- the scene ----------------------------------------------------------------------------------
def _visual_model(model):
    """Pinocchio's visual geometry of a Model built from URDF text (ModelError if it cannot load)."""
    import pinocchio as pin

    if model.urdf is None:
        raise ModelError(f"{model.source}: the model was not built from a URDF, so it has no visual geometry")
    try:
        return pin.buildGeomFromUrdfString(model.pinocchio, model.urdf, pin.GeometryType.VISUAL,
                                           package_dirs=[str(d) for d in model.package_dirs])
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{model.source}: Pinocchio could not load the visual geometry: "
                         f"{str(exc).strip().splitlines()[0]}") from None


def _color(rgba) -> tuple[int, float]:
    r, g, b, a = (float(x) for x in rgba)
    return (int(round(r * 255)) << 16) + (int(round(g * 255)) << 8) + int(round(b * 255)), a


def _meshcat_shapes(geometry_object, source: str) -> list[tuple[object, np.ndarray]]:
    """meshcat geometries of one visual element, each with its transform in the element's frame."""
    import coal
    import meshcat.geometry as mg

    shape = geometry_object.geometry
    # meshcat's cylinders lie along y, URDF's (and coal's) along z.
    along_z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
    if isinstance(shape, coal.Sphere):
        return [(mg.Sphere(shape.radius), np.eye(4))]
    if isinstance(shape, coal.Box):
        return [(mg.Box(2 * np.asarray(shape.halfSide)), np.eye(4))]
    if isinstance(shape, coal.Cylinder):
        return [(mg.Cylinder(2 * shape.halfLength, shape.radius), along_z)]
    if isinstance(shape, coal.Capsule):
        ends = [np.eye(4), np.eye(4)]
        ends[0][2, 3], ends[1][2, 3] = shape.halfLength, -shape.halfLength
        return [(mg.Cylinder(2 * shape.halfLength, shape.radius), along_z),
                *((mg.Sphere(shape.radius), end) for end in ends)]
    path = pathlib.Path(geometry_object.meshPath)
    loaders = {".stl": mg.StlMeshGeometry, ".dae": mg.DaeMeshGeometry, ".obj": mg.ObjMeshGeometry}
    if path.suffix.lower() in loaders and path.is_file():
        scale = np.diag([*np.asarray(geometry_object.meshScale, dtype=float), 1.0])
        return [(loaders[path.suffix.lower()].from_file(str(path)), scale)]
    raise ModelError(f"{source}: visual '{geometry_object.name}': cannot draw {type(shape).__name__} "
                     f"{geometry_object.meshPath!r}; drawn are spheres, boxes, cylinders, capsules and "
                     f"{', '.join(loaders)} meshes")


def _rotation_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])


def _translation(p) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, 3] = p
    return matrix


def _disc_rotation(axis: np.ndarray) -> np.ndarray:
    """A rotation taking y (a meshcat cylinder's axis) to `axis`."""
    y = np.array([0.0, 1.0, 0.0])
    cross, cosine = np.cross(y, axis), float(np.dot(y, axis))
    if np.linalg.norm(cross) < 1e-12:
        return np.eye(3) if cosine > 0 else np.diag([1.0, -1.0, -1.0])
    skew = np.array([[0, -cross[2], cross[1]], [cross[2], 0, -cross[0]], [-cross[1], cross[0], 0]])
    return np.eye(3) + skew + skew @ skew / (1 + cosine)


def draw(vis, results, model=None, *, steps: int | None = None, fps: float = FPS, play: bool = True) -> Motion:
    """Draw the scene into a meshcat Visualizer (live or recording) and set its animation."""
    import meshcat.animation as ma
    import meshcat.geometry as mg
    import pinocchio as pin

    from spacetime.io.results import results_model
    from spacetime.walking.walker import Walker

    if model is None:
        model = results_model(results)
    played = motion(results, model, steps=steps, fps=fps)
    drawing = model.floating if isinstance(model, Walker) else model
    geometry = _visual_model(drawing)
    root = vis[ROOT]
    root.delete()
    data, geometry_data = played.model.createData(), geometry.createData()
    placements = np.zeros((len(played.times), len(geometry.geometryObjects), 4, 4))
    for i, configuration in enumerate(played.configurations):
        pin.updateGeometryPlacements(played.model, data, geometry, geometry_data, configuration)
        placements[i] = [placement.homogeneous for placement in geometry_data.oMg]
    names = []
    for index, element in enumerate(geometry.geometryObjects):
        color, opacity = _color(element.meshColor)
        material = mg.MeshLambertMaterial(color=color, opacity=opacity, transparent=opacity < 1)
        name = f"{index:02d}_{element.name}"
        names.append(name)
        for part, (shape, transform) in enumerate(_meshcat_shapes(element, drawing.source)):
            node = root["body"][name][f"shape{part}"]
            node.set_object(shape, material)
            node.set_transform(transform)
        root["body"][name].set_transform(placements[0, index])
    points = placements[:, :, :3, 3].reshape(-1, 3)
    # World z up; the motion's centre at the world origin, where meshcat's camera looks.
    turn = _rotation_y(played.slope)
    low, high = (turn[:3, :3] @ points.T).min(axis=1), (turn[:3, :3] @ points.T).max(axis=1)
    root.set_transform(_translation(-(low + high) / 2) @ turn)
    if played.step_length is not None:  # the slope: a plank under the walk, its top at z = 0
        start, end = min(points[:, 0].min(), 0.0) - 0.3, max(points[:, 0].max(), 0.0) + 0.3
        root["slope"].set_object(mg.Box([end - start, 0.4, 0.03]), mg.MeshLambertMaterial(color=0x6b8e5a))
        root["slope"].set_transform(_translation([(start + end) / 2, 0.0, -0.015]))
    if played.contact_points is not None:
        _draw_ground(root, played, points)
    torque_scale = max(float(np.abs(played.tau).max(initial=0.0)), DISC_TORQUE)
    actuated = list(results.trajectory.actuated)
    discs = []
    for j, joint in enumerate(actuated):
        if not np.any(played.joint_axes[:, j]):
            continue
        for sign, color in ((1, 0xd62728), (-1, 0x1f77b4)):
            node = root["torques"][joint]["positive" if sign > 0 else "negative"]
            node["disc"].set_object(mg.Cylinder(0.004, 1.0), mg.MeshLambertMaterial(
                color=color, opacity=0.6, transparent=True))
            discs.append((node, j, sign))
    animation = ma.Animation(default_framerate=(len(played.times) - 1) / played.times[-1])
    for i in range(len(played.times)):
        with animation.at_frame(vis, i) as frame:
            for index, name in enumerate(names):
                frame[ROOT]["body"][name].set_transform(placements[i, index])
            for node, j, sign in discs:
                radius = max(DISC_RADIUS * sign * played.tau[i, j] / torque_scale, 1e-6)
                matrix = _translation(played.joint_positions[i, j])
                matrix[:3, :3] = _disc_rotation(played.joint_axes[i, j])
                path = node.path.lower().split("/", 2)[2]  # drop the leading "/meshcat/"
                frame[path].set_transform(matrix)
                frame[path]["disc"].set_property("scale", "vector3", [radius, 1.0, radius])
            if played.contact_points is not None:
                _set_force_arrows(frame, played, i, high[2] - low[2])
    vis.set_animation(animation, play=play, repetitions=math.inf)
    _aim_camera(vis, high - low)
    return played


def _draw_ground(root, played: Motion, points: np.ndarray) -> None:
    """The ground under a motion with contacts: a plank whose top is at the lowest contact point,
    and a green arrow per contact frame for its force."""
    import meshcat.geometry as mg

    ground = float(np.nanmin(played.contact_points[:, :, 2]))
    start, end = points[:, 0].min() - 0.3, points[:, 0].max() + 0.3
    side = max(points[:, 1].max() - points[:, 1].min(), 0.0) + 0.4
    root["ground"].set_object(mg.Box([end - start, side, 0.03]), mg.MeshLambertMaterial(color=0x6b8e5a))
    root["ground"].set_transform(_translation([(start + end) / 2, (points[:, 1].max() + points[:, 1].min()) / 2,
                                               ground - 0.015]))
    for j in range(played.contact_points.shape[1]):
        root["forces"][f"{j:02d}"]["arrow"].set_object(mg.Cylinder(1.0, ARROW_RADIUS),
                                                       mg.MeshLambertMaterial(color=0x2ca02c))


def _set_force_arrows(frame, played: Motion, i: int, height: float) -> None:
    """Frame i of the force arrows: from each contact point along its force, the largest force of
    the motion drawn ARROW_LENGTH of the motion's height long; hidden where there is no contact."""
    magnitudes = np.linalg.norm(played.contact_forces, axis=2)
    largest = max(float(np.nanmax(magnitudes, initial=0.0)), 1e-9)
    for j, (point, force) in enumerate(zip(played.contact_points[i], played.contact_forces[i])):
        length = ARROW_LENGTH * max(height, 0.2) * float(np.linalg.norm(force)) / largest
        if not np.isfinite(length) or length < 1e-6:
            length, force = 1e-6, np.array([0.0, 0.0, 1.0])
        direction = force / np.linalg.norm(force)
        matrix = _translation(point + direction * length / 2)
        matrix[:3, :3] = _disc_rotation(direction)  # takes the cylinder's y axis onto the force
        path = f"{ROOT}/forces/{j:02d}"
        frame[path].set_transform(matrix)
        frame[path]["arrow"].set_property("scale", "vector3", [1.0, length, 1.0])


def _aim_camera(vis, extent: np.ndarray) -> None:
    """Look at the origin from -y, level, far enough to frame `extent` (meshcat's camera: fov 75 deg)."""
    width, height = extent[0] + 0.8, extent[2] + 0.8
    half_fov = math.tan(math.radians(75 / 2))
    distance = 1.15 * max(height / (2 * half_fov), width / (2 * half_fov * 1.8), 1.0)
    # The camera sits in meshcat's "rotated" frame (y up): (x, y, z) there is (x, -z, y) in the
    # world. Slightly above the motion, so that the slope shows as a surface.
    vis["/Cameras/default/rotated/<object>"].set_property("position", [0.0, 0.15 * distance, distance])
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)


# --- a standalone page ---------------------------------------------------------------------------
class _Recorder:
    """A meshcat 'window' that keeps the commands instead of sending them to a server."""

    def __init__(self):
        self.commands: list[bytes] = []

    def send(self, command) -> None:
        import umsgpack

        self.commands.append(umsgpack.packb(command.lower()))


def animation_html(results, model=None, *, steps: int | None = None, fps: float = FPS,
                   title: str = "spacetime") -> str:
    """A standalone HTML page playing the motion: no server, no network (the viewer script inlined)."""
    return animation_page(results, model, steps=steps, fps=fps, title=title)[0]


def animation_page(results, model=None, *, steps: int | None = None, fps: float = FPS,
                   title: str = "spacetime") -> tuple[str, Motion]:
    """`animation_html` and the `Motion` it plays."""
    from meshcat.visualizer import Visualizer

    recorder = _Recorder()
    played = draw(Visualizer(window=recorder), results, model, steps=steps, fps=fps)
    script = _viewer_script().replace("</script", "<\\/script")
    commands = "\n".join(f'run("{base64.b64encode(c).decode()}");' for c in recorder.commands)
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{_escape(title)}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}</style>
</head><body><div id="meshcat-pane"></div>
<script>{script}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
function run(text) {{  // decoded here, in order: no fetch, not even of data: URLs
  var bytes = atob(text), buffer = new Uint8Array(bytes.length);
  for (var i = 0; i < bytes.length; i++) buffer[i] = bytes.charCodeAt(i);
  viewer.handle_command_bytearray(buffer);
}}
{commands}
viewer.gui.open();  // the animation controls in sight, the rest of meshcat's menu out of the way
for (var name of ["Scene", "Save / Load / Capture"]) viewer.gui.__folders[name].domElement.parentElement.style.display = "none";
</script></body></html>
""", played


def _viewer_script() -> str:
    """meshcat's viewer (three.js and its controls), one minified script of about 850 kB."""
    import meshcat

    return (pathlib.Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")


# --- a live viewer -------------------------------------------------------------------------------
class LiveView:
    """A meshcat viewer showing a motion; `url` is the page. `close()` stops a server it started."""

    def __init__(self, window, server: subprocess.Popen | None, motion: Motion):
        self.window, self.server, self.motion = window, server, motion

    url = property(lambda self: self.window.web_url, doc="the viewer's web page (http://127.0.0.1:PORT/static/)")
    zmq_url = property(lambda self: self.window.zmq_url, doc="where more commands can be sent (attach here)")

    def close(self) -> None:
        self.window.zmq_socket.close(linger=0)
        if self.server is not None and self.server.poll() is None:
            self.server.terminate()
            try:
                self.server.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.server.kill()
                self.server.wait()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


SERVER_START_TIMEOUT = 30.0  # s, for the server to print its URLs
SERVER_REPLY_TIMEOUT = 10.0  # s, for a server to answer one command


def _window(zmq_url: str, web_url: str | None = None):
    """meshcat's ViewerWindow on a server at zmq_url, with timeouts instead of waiting forever."""
    import zmq
    from meshcat.visualizer import ViewerWindow

    window = ViewerWindow.__new__(ViewerWindow)  # its __init__ prints and has no timeouts
    window.server_proc, window.zmq_url = None, zmq_url
    window.zmq_socket = ViewerWindow.context.socket(zmq.REQ)
    for option, value in ((zmq.RCVTIMEO, int(SERVER_REPLY_TIMEOUT * 1000)),
                          (zmq.SNDTIMEO, int(SERVER_REPLY_TIMEOUT * 1000)), (zmq.LINGER, 0)):
        window.zmq_socket.setsockopt(option, value)
    try:
        window.zmq_socket.connect(zmq_url)
    except zmq.ZMQError as exc:
        window.zmq_socket.close(linger=0)
        raise SpacetimeError(f"cannot connect to a meshcat server at {zmq_url!r} ({zmq.strerror(exc.errno)}); "
                             "expected an address such as tcp://127.0.0.1:6000") from None
    try:
        window.web_url = web_url or window.request_web_url()
    except zmq.Again:
        window.zmq_socket.close(linger=0)
        raise SpacetimeError(f"no meshcat server answers at {zmq_url} (waited {SERVER_REPLY_TIMEOUT:g} s); "
                             "start one with `meshcat-server`, or leave --zmq-url out to start one") from None
    return window


def start_server(port: int = 7000, zmq_port: int = 6000) -> tuple[subprocess.Popen, str, str]:
    """Start a loopback meshcat server (first free ports from `port`, `zmq_port`; `port` 0: any free
    web port): (process, zmq_url, web_url), web_url naming the port the server listens on.
    It ends when this process ends, even killed by SIGKILL (`spacetime.views.meshcat_server --parent-pid`)."""
    for name, value, lowest in (("port", port, 0), ("zmq_port", zmq_port, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or not lowest <= value <= 65535:
            raise SpacetimeError(f"meshcat server: {name} must be an integer from {lowest} to 65535, got {value!r}")
    # -P: not the working folder first on the path, which may hold a spacetime source tree
    process = subprocess.Popen([sys.executable, "-P", "-m", "spacetime.views.meshcat_server", "--web-port", str(port),
                                "--zmq-port", str(zmq_port), "--parent-pid", str(os.getpid())],
                               stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, start_new_session=True,
                               env=_server_environment())
    output, values = b"", {}
    deadline = time.monotonic() + SERVER_START_TIMEOUT
    with selectors.DefaultSelector() as selector:  # raw reads: a buffered readline would hide lines from select
        selector.register(process.stdout, selectors.EVENT_READ)
        while len(values) < 2 and time.monotonic() < deadline and process.poll() is None:
            if selector.select(timeout=0.2):
                output += os.read(process.stdout.fileno(), 4096)
                values = dict(line.split("=", 1) for line in output.decode("utf-8", "replace").splitlines()
                              if line.startswith(("zmq_url=", "web_url=")))
    if len(values) < 2:
        process.kill()
        process.wait()
        raise SpacetimeError(f"the meshcat server did not start within {SERVER_START_TIMEOUT:g} s "
                             f"(exit code {process.returncode})")
    # Keep reading its output, so that a full pipe never blocks it.
    threading.Thread(target=lambda: [None for _ in process.stdout], daemon=True).start()
    return process, values["zmq_url"], values["web_url"]


def _server_environment() -> dict[str, str]:
    environment = dict(os.environ)
    from spacetime._paths import CHECKOUT_FOLDER

    package_parent = str(CHECKOUT_FOLDER)
    environment["PYTHONPATH"] = os.pathsep.join(p for p in (package_parent, environment.get("PYTHONPATH")) if p)
    return environment


def live_view(results, model=None, *, zmq_url: str | None = None, port: int = 7000, steps: int | None = None,
         fps: float = FPS, open_browser: bool = False) -> LiveView:
    """Show a motion in a live meshcat viewer: a new loopback server, or the one at `zmq_url`."""
    from meshcat.visualizer import Visualizer

    if zmq_url is None:
        server, zmq_url, web_url = start_server(port)
    else:
        server, web_url = None, None
    try:
        window = _window(zmq_url, web_url)
        live = LiveView(window, server, None)
        live.motion = draw(Visualizer(window=window), results, model, steps=steps, fps=fps)
    except BaseException:
        if server is not None:
            server.kill()
            server.wait()
        raise
    if open_browser:
        open_in_browser(live.url)
    return live


def open_in_browser(url: str) -> bool:
    """Open a page in the user's web browser; False (and nothing raised) when there is none."""
    import webbrowser

    try:
        return bool(webbrowser.get().open(url, new=2))
    except webbrowser.Error:
        return False
