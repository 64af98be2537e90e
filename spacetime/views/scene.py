"""The meshcat scene of a motion: every visual element of the model (`spacetime.views.visuals`:
the URDF's boxes, cylinders, spheres and STL/OBJ/DAE meshes, `package://` paths resolved through
the model's folders, ROS_PACKAGE_PATH and example-robot-data, a missing mesh drawn as its link's
inertia box; a stick figure for a model without a URDF), animated with meshcat's controls; joint
torques as discs centred on each actuated revolute joint, in the plane the joint turns in (red
positive about the joint axis, on the child link; blue negative; radius proportional to |tau|,
`DISC_RADIUS` at the largest torque or at `DISC_TORQUE` N m when all are smaller, so numerical
noise stays invisible, and in proportion to the motion's height below `DISC_HEIGHT`); the slope
as a plank under a walk; the ground; contact forces as green arrows (`force_scale` N per m: the
largest force ARROW_LENGTH of the motion's height; a legend arrow of a round force, labelled)
and, where the friction coefficient is known, the friction cone at each contact frame (the
pyramid for a linearised one, a wedge in the x-z plane for a sagittal contact), its apex at the
contact point, so that an arrow that leaves its cone through the side violates friction; an
OpenSim model's muscles as polylines through their active path points, coloured by activation
(grey-blue at 0 to red at 1, `spacetime.views.muscles`), and its smooth contacts' spheres.
Coordinates: the motion's frame turned by its slope angle about y so that world z is up (a model
whose up axis is y, OpenSim's, turned about x first, its sagittal (x, y) plane to meshcat's x-z); the
camera looks at the sagittal (x, z) plane from -y (a free-flying body: from the front left and
above). `visual_model` and `meshcat_shapes` are Pinocchio's own view of the URDF's geometry, kept
for callers that want it; the scene is drawn from `spacetime.views.visuals`.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np

from spacetime.errors import ModelError, ProblemError, SpacetimeError
from spacetime.views.motion import FPS, Motion, motion

DISC_RADIUS = 0.15  # m, the torque disc at the largest torque
DISC_TORQUE = 1.0  # N m: torques are scaled to at least this, so that 1e-10 N m stays invisible
DISC_HEIGHT = 0.8  # m: a motion less tall than this has its discs smaller in proportion
ARROW_LENGTH = 0.5  # of the motion's height: the largest contact force's arrow
ARROW_RADIUS = 0.006  # m
ROOT = "spacetime"  # scene path of everything drawn, under meshcat's /meshcat
HEAD_LENGTH = 0.03  # m, a force arrow's head (shorter on an arrow shorter than 2.5 heads)
HEAD_RADIUS = 0.015  # m
ARROW_COLOR = 0x2ca02c
CONE_COLOR = 0x4c9be8
CONE_SEGMENTS = 32
CONE_HEIGHT = 0.4  # of the largest force's arrow: the cone shows the angle without hiding the body
OBLIQUE_CAMERA = (0.55, -0.75, 0.4)  # where a free-flying body is seen from (world axes, times a distance)
DEFAULT_MU = 0.7  # a problem file's contact without mu: spacetime.Contact's default
FRICTION = ("pyramid", "cone")  # friction models, as spacetime.Contact takes them
MUSCLE_RADIUS = 0.006  # m, a muscle's segments
SPHERE_COLOR = 0x8c564b  # a smooth contact's sphere


def visual_model(model):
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


def meshcat_shapes(geometry_object, source: str) -> list[tuple[object, np.ndarray]]:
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


def _upright(up_axis: int) -> np.ndarray:
    """The rotation that turns a model's up axis (`Model.up_axis`: y for OpenSim's) into meshcat's z."""
    if up_axis == 1:  # about x by +90 deg: y -> z, z -> -y
        return np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]])
    if up_axis == 0:  # about y by -90 deg: x -> z
        return _rotation_y(-math.pi / 2)
    return np.eye(4)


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


def draw(vis, results, model=None, *, steps: int | None = None, fps: float = FPS, play: bool = True,
         friction: dict | None = None) -> Motion:
    """Draw the scene into a meshcat Visualizer (live or recording) and set its animation.

    `friction` ({frame: mu, or (mu, "pyramid" | "cone")}) draws the friction cones of those contact
    frames; by default those of the contacts in the problem file the results record
    (`contact_friction`). The Motion returned carries the visual elements drawn, the force arrows'
    scale (`force_scale`, N per m) and the cones drawn (`friction`).
    """
    import meshcat.animation as ma
    import meshcat.geometry as mg

    from spacetime.io.models import results_model
    from spacetime.views.visuals import placements as visual_placements, visuals

    if model is None:
        model = results_model(results)
    played = motion(results, model, steps=steps, fps=fps)
    # The model whose configurations the motion holds: a system's drawing model (a walker's
    # floating one), a system's model, or the Model itself.
    drawing = getattr(model, "drawing_model", None) or getattr(model, "model", model)
    elements = visuals(drawing)
    root = vis[ROOT]
    root.delete()
    placements = visual_placements(played.model, elements, played.configurations)
    names = []
    for index, element in enumerate(elements):
        color, opacity = _color(element.color)
        material = mg.MeshLambertMaterial(color=color, opacity=opacity, transparent=opacity < 1)
        name = f"{index:02d}_{element.name}"
        names.append(name)
        for part, (shape, transform) in enumerate(visual_shapes(element)):
            node = root["body"][name][f"shape{part}"]
            node.set_object(shape, material)
            node.set_transform(transform)
        root["body"][name].set_transform(placements[0, index])
    points = placements[:, :, :3, 3].reshape(-1, 3)
    # World z up (an OpenSim model's y turned to it); the motion's centre at the world origin,
    # where meshcat's camera looks.
    turn = _upright(getattr(drawing, "up_axis", 2)) @ _rotation_y(played.slope)
    low, high = (turn[:3, :3] @ points.T).min(axis=1), (turn[:3, :3] @ points.T).max(axis=1)
    root.set_transform(_translation(-(low + high) / 2) @ turn)
    if played.step_length is not None:  # the slope: a plank under the walk, its top at z = 0
        start, end = min(points[:, 0].min(), 0.0) - 0.3, max(points[:, 0].max(), 0.0) + 0.3
        root["slope"].set_object(mg.Box([end - start, 0.4, 0.03]), mg.MeshLambertMaterial(color=0x6b8e5a))
        root["slope"].set_transform(_translation([(start + end) / 2, 0.0, -0.015]))
    height = float(high[2] - low[2])
    cones = {}
    if played.contact_points is not None:
        scale = force_scale(played, height)
        records = results.metadata.get("contact_forces") or {}
        frames = list(records)
        known = contact_friction(results) if friction is None else _friction_argument(friction)
        cones = {j: (*known[frame], len(records[frame].get("axes", "xyz"))) for j, frame in enumerate(frames)
                 if frame in known}
        _draw_ground(root, played, points)
        _draw_cones(root, cones, height)
        _draw_legend(root, played, points, scale)
        played = dataclasses.replace(played, force_scale=scale, friction={
            frames[j]: {"mu": mu, "model": kind if axes == 3 else "wedge"} for j, (mu, kind, axes) in cones.items()})
    played = dataclasses.replace(played, visuals=tuple(elements))
    overlay = element_overlay(results, drawing, played)
    _draw_overlay(root, overlay)
    played = dataclasses.replace(played, muscles=tuple(overlay["muscles"]),
                                 contact_spheres=tuple(name for name, _, _ in overlay["spheres"]))
    torque_scale = max(float(np.abs(played.tau).max(initial=0.0)), DISC_TORQUE)
    disc_radius = DISC_RADIUS * min(1.0, height / DISC_HEIGHT)  # a small robot's discs do not hide it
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
                radius = max(disc_radius * sign * played.tau[i, j] / torque_scale, 1e-6)
                matrix = _translation(played.joint_positions[i, j])
                matrix[:3, :3] = _disc_rotation(played.joint_axes[i, j])
                path = node.path.lower().split("/", 2)[2]  # drop the leading "/meshcat/"
                frame[path].set_transform(matrix)
                frame[path]["disc"].set_property("scale", "vector3", [radius, 1.0, radius])
            if played.contact_points is not None:
                set_force_arrows(frame, played, i, height)
                set_cones(frame, played, cones, i)
            set_overlay(frame, overlay, i)
    vis.set_animation(animation, play=play, repetitions=math.inf)
    _aim_camera(vis, high - low, oblique=_floating_in_space(played.model))
    return played


def element_overlay(results, model, played: Motion) -> dict:
    """What the scene draws of the force elements at each frame: each muscle's polyline
    (`spacetime.views.muscles`) with its activation (its state, else its excitation, else 0), and
    each smooth contact's sphere (the results' SmoothContacts elements, `spacetime.io.forces`)."""
    from spacetime.io.forces import results_forces
    from spacetime.views.motion import resample_linear
    from spacetime.views.muscles import max_points, muscle_frames, sphere_frames

    overlay = {"muscles": {}, "activation": {}, "segments": {}, "spheres": []}
    if not hasattr(model, "frame_id") or played.configurations.shape[1] != model.nq:
        return overlay  # a walker's floating drawing model: no muscles, no smooth contacts
    times = played.times + results.t[0]
    if getattr(model, "muscles", None) is not None and len(model.muscles):
        overlay["muscles"] = muscle_frames(model, played.configurations)
        overlay["segments"] = {name: count - 1 for name, count in max_points(model).items()}
        states, controls = results.trajectory.states, results.trajectory.controls
        for name in overlay["muscles"]:
            values = states.get(f"{name}/activation", controls.get(f"{name}/excitation"))
            overlay["activation"][name] = (np.zeros(len(times)) if values is None else
                                           resample_linear(results.t, np.asarray(values)[:, None], times)[:, 0])
    try:
        elements = results_forces(results)
    except SpacetimeError:
        elements = []
    for element in elements:
        if type(element).__name__ == "SmoothContacts":
            try:
                overlay["spheres"] += sphere_frames(model, element.contacts, played.configurations)
            except (ModelError, ProblemError, KeyError):
                continue
    return overlay


def _draw_overlay(root, overlay: dict) -> None:
    """The muscles' segments (a cylinder per segment and colour level, shown one at a time) and the
    contact spheres (see-through), at their first frame."""
    import meshcat.geometry as mg

    from spacetime.views.muscles import LEVELS, level_colors

    materials = [mg.MeshLambertMaterial(color=color) for color in level_colors()]
    for name, segments in overlay["segments"].items():
        for j in range(segments):
            for k in range(LEVELS):
                root["muscles"][name][f"{j:02d}"][str(k)]["segment"].set_object(
                    mg.Cylinder(1.0, MUSCLE_RADIUS), materials[k])
    sphere = mg.MeshLambertMaterial(color=SPHERE_COLOR, opacity=0.5, transparent=True)
    for name, radius, centres in overlay["spheres"]:
        root["spheres"][name].set_object(mg.Sphere(radius), sphere)
        root["spheres"][name].set_transform(_translation(centres[0]))
    set_overlay(root, overlay, 0, relative=True)


def set_overlay(frame, overlay: dict, i: int, relative: bool = False) -> None:
    """Frame i of the muscles and spheres: each segment between consecutive active points, in the
    colour of the muscle's activation, the others hidden (scaled to 1e-6); each sphere at its centre.
    `relative`: `frame` is the scene's root node (drawing the first frame), not an animation frame."""
    from spacetime.views.muscles import LEVELS, level

    def node(path: str):
        return frame[path] if not relative else _child(frame, path)

    def scale(target, value) -> None:  # a live node takes (property, value), an animation frame's a type too
        if relative:
            target.set_property("scale", value)
        else:
            target.set_property("scale", "vector3", value)

    for name, frames in overlay["muscles"].items():
        points = frames[i]
        shown = level(overlay["activation"][name][i])
        for j in range(overlay["segments"][name]):
            for k in range(LEVELS):
                path = f"muscles/{name}/{j:02d}/{k}"
                target = node(path if relative else f"{ROOT}/{path}")
                if j < len(points) - 1 and k == shown:
                    start, end = points[j], points[j + 1]
                    length = max(float(np.linalg.norm(end - start)), 1e-9)
                    matrix = _translation((start + end) / 2)
                    matrix[:3, :3] = _disc_rotation((end - start) / length)
                    target.set_transform(matrix)
                    scale(target["segment"], [1.0, length, 1.0])
                else:
                    scale(target["segment"], [1e-6, 1e-6, 1e-6])
    for name, _, centres in overlay["spheres"]:
        path = f"spheres/{name}"
        node(path if relative else f"{ROOT}/{path}").set_transform(_translation(centres[i]))


def _child(root, path: str):
    node = root
    for part in path.split("/"):
        node = node[part]
    return node


def visual_shapes(element) -> list[tuple[object, np.ndarray]]:
    """meshcat geometries of one `spacetime.views.visuals.Visual`, each with its transform in the
    element's frame (a mesh's scale; a cylinder turned from meshcat's y axis onto URDF's z)."""
    import meshcat.geometry as mg

    along_z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
    if element.shape == "sphere":
        return [(mg.Sphere(element.size[0]), np.eye(4))]
    if element.shape == "box":
        return [(mg.Box(list(element.size)), np.eye(4))]
    if element.shape == "cylinder":
        radius, length = element.size
        return [(mg.Cylinder(length, radius), along_z)]
    if element.shape == "capsule":
        radius, length = element.size
        ends = [_translation([0.0, 0.0, s * length / 2]) for s in (1, -1)]
        return [(mg.Cylinder(length, radius), along_z), *((mg.Sphere(radius), end) for end in ends)]
    return [(mesh_geometry(element.mesh), np.diag([*element.size, 1.0]))]


def mesh_geometry(mesh):
    """meshcat's indexed triangle geometry of a `spacetime.views.meshes.Mesh`, with the key (its
    file) by which a page embeds each file's triangles once (`spacetime.views.page`)."""
    import meshcat.geometry as mg

    geometry = mg.TriangularMeshGeometry(mesh.vertices, mesh.faces)
    geometry.spacetime_mesh = str(mesh.path)
    return geometry


def contact_friction(results) -> dict[str, tuple[float, str]]:
    """{frame: (mu, "pyramid" | "cone")} of the contacts the results record: result.json's
    `contacts` (the solved problem's, `spacetime.io.forces`), else those of the problem file it
    records (its [[contacts]] and each phase's): what the solve held its forces to. Empty for
    folders that record neither; `draw(friction=...)` gives them then."""
    record = results.metadata.get("problem_file") or {}
    tables = list(results.metadata.get("contacts") or []) + list(record.get("contacts") or [])
    for phase in record.get("phases") or []:
        if isinstance(phase, dict):
            tables += list(phase.get("contacts") or [])
    out = {}
    for table in tables:
        if not isinstance(table, dict) or not isinstance(table.get("frame"), str):
            continue
        mu = DEFAULT_MU if table.get("mu") is None else table["mu"]
        kind = table.get("friction") or "pyramid"
        if isinstance(mu, (int, float)) and not isinstance(mu, bool) and 0 < mu < math.inf and kind in FRICTION:
            out.setdefault(table["frame"], (float(mu), kind))
    return out


def _friction_argument(friction: dict) -> dict[str, tuple[float, str]]:
    out = {}
    for frame, value in friction.items():
        mu, kind = tuple(value) if isinstance(value, (tuple, list)) else (value, "cone")
        if isinstance(mu, bool) or not isinstance(mu, (int, float)) or not 0 < mu < math.inf:
            raise ProblemError(f"friction: {frame}: mu must be positive and finite, got {mu!r}")
        if kind not in FRICTION:
            raise ProblemError(f"friction: {frame}: the friction model must be one of {', '.join(FRICTION)}, "
                               f"got {kind!r}")
        out[frame] = (float(mu), kind)
    return out


def _floating_in_space(pin_model) -> bool:
    return pin_model.njoints > 1 and pin_model.joints[1].shortname() == "JointModelFreeFlyer"


def _draw_ground(root, played: Motion, points: np.ndarray) -> None:
    """The ground under a motion with contacts: a plank whose top is at the lowest contact point,
    and a green arrow (shaft and head) per contact frame for its force."""
    import meshcat.geometry as mg

    ground = float(np.nanmin(played.contact_points[:, :, 2]))
    start, end = points[:, 0].min() - 0.3, points[:, 0].max() + 0.3
    side = max(points[:, 1].max() - points[:, 1].min(), 0.0) + 0.4
    root["ground"].set_object(mg.Box([end - start, side, 0.03]), mg.MeshLambertMaterial(color=0x6b8e5a))
    root["ground"].set_transform(_translation([(start + end) / 2, (points[:, 1].max() + points[:, 1].min()) / 2,
                                               ground - 0.015]))
    material = mg.MeshLambertMaterial(color=ARROW_COLOR)
    for j in range(played.contact_points.shape[1]):
        root["forces"][f"{j:02d}"]["arrow"].set_object(mg.Cylinder(1.0, ARROW_RADIUS), material)
        root["forces"][f"{j:02d}"]["head"].set_object(
            mg.Cylinder(HEAD_LENGTH, radiusTop=0.0, radiusBottom=HEAD_RADIUS), material)


def force_scale(played: Motion, height: float) -> float:
    """N per m of the force arrows: the largest force of the motion is ARROW_LENGTH of the motion's
    height (at least 0.2 m) long."""
    magnitudes = np.linalg.norm(played.contact_forces, axis=2)
    largest = max(float(np.nanmax(magnitudes, initial=0.0)), 1e-9)
    return largest / (ARROW_LENGTH * max(height, 0.2))


def set_force_arrows(frame, played: Motion, i: int, height: float) -> None:
    """Frame i of the force arrows: from each contact point along its force, |f| / `force_scale`
    long (the largest force of the motion ARROW_LENGTH of the motion's height), the head at the
    tip; hidden where there is no contact."""
    scale = force_scale(played, height)
    for j, (point, force) in enumerate(zip(played.contact_points[i], played.contact_forces[i])):
        length = float(np.linalg.norm(force)) / scale
        if not np.isfinite(length) or length < 1e-6:
            length, force = 1e-6, np.array([0.0, 0.0, 1.0])
        direction = force / np.linalg.norm(force)
        matrix = _translation(point + direction * length / 2)
        matrix[:3, :3] = _disc_rotation(direction)  # takes the cylinder's y axis onto the force
        path = f"{ROOT}/forces/{j:02d}"
        frame[path].set_transform(matrix)
        frame[path]["arrow"].set_property("scale", "vector3", [1.0, length, 1.0])
        head = min(HEAD_LENGTH, 0.4 * length)  # a short arrow keeps a head in proportion
        frame[path]["head"].set_transform(_translation([0.0, length / 2 - head / 2, 0.0]))
        frame[path]["head"].set_property("scale", "vector3", [head / HEAD_LENGTH] * 3)


def cone_mesh(mu: float, kind: str, axes: int, height: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of the set of forces friction allows, up to a normal force drawn
    `height` long: the cone |f_t| <= mu f_z (CONE_SEGMENTS sides), the pyramid |f_x|, |f_y| <= mu f_z
    (a square, along the world axes), or for a sagittal contact (axes 2: x, z) the wedge
    |f_x| <= mu f_z in the x-z plane. The apex is at the origin, the contact point."""
    reach = mu * height
    if axes == 2:
        rim = np.array([[-reach, 0.0, height], [reach, 0.0, height]])
    elif kind == "pyramid":
        rim = np.array([[reach, reach, height], [-reach, reach, height], [-reach, -reach, height],
                        [reach, -reach, height]])
    else:
        angles = np.linspace(0.0, 2 * math.pi, CONE_SEGMENTS, endpoint=False)
        rim = np.column_stack([reach * np.cos(angles), reach * np.sin(angles), np.full(CONE_SEGMENTS, height)])
    vertices = np.vstack([[0.0, 0.0, 0.0], rim])
    n = len(rim)
    if n == 2:
        return vertices, np.array([[0, 1, 2]])
    sides = [[0, 1 + k, 1 + (k + 1) % n] for k in range(n)]
    cap = [[1, 1 + (k + 1) % n, 1 + k] for k in range(1, n - 1)]
    return vertices, np.array(sides + cap)


def _draw_cones(root, cones: dict, height: float) -> None:
    """A see-through cone per contact with a known friction coefficient, CONE_HEIGHT of the largest
    force's arrow tall: an arrow leaves its cone through the side only where friction is violated."""
    import meshcat.geometry as mg

    material = mg.MeshLambertMaterial(color=CONE_COLOR, opacity=0.25, transparent=True)
    for j, (mu, kind, axes) in cones.items():
        vertices, faces = cone_mesh(mu, kind, axes, CONE_HEIGHT * ARROW_LENGTH * max(height, 0.2))
        root["friction"][f"{j:02d}"]["cone"].set_object(mg.TriangularMeshGeometry(vertices, faces), material)


def set_cones(frame, played: Motion, cones: dict, i: int) -> None:
    """Frame i of the friction cones: each at its contact point, hidden where there is no contact."""
    for j in cones:
        held = bool(np.isfinite(played.contact_forces[i, j]).all())
        path = f"{ROOT}/friction/{j:02d}"
        frame[path].set_transform(_translation(played.contact_points[i, j]))
        frame[path]["cone"].set_property("scale", "vector3", [1.0] * 3 if held else [1e-6] * 3)


def reference_force(largest: float) -> float:
    """The legend's arrow: the largest 1, 2 or 5 times a power of ten not above `largest` N."""
    if not largest > 0:
        return 1.0
    power = 10.0 ** math.floor(math.log10(largest))
    return max(step * power for step in (1.0, 2.0, 5.0) if step * power <= largest * (1 + 1e-12))


def _draw_legend(root, played: Motion, points: np.ndarray, scale: float) -> None:
    """The force scale in the scene: a grey arrow of `reference_force` N, upright beside the ground's
    near corner, and a label "F N (S N/m)" above it."""
    import meshcat.geometry as mg

    largest = float(np.nanmax(np.linalg.norm(played.contact_forces, axis=2), initial=0.0))
    force = reference_force(largest)
    length = force / scale
    ground = float(np.nanmin(played.contact_points[:, :, 2]))
    corner = np.array([points[:, 0].min() - 0.15, points[:, 1].min() - 0.1, ground])
    legend = root["legend"]
    material = mg.MeshLambertMaterial(color=0x777777)
    up = np.eye(4)
    up[:3, :3] = _disc_rotation(np.array([0.0, 0.0, 1.0]))
    legend["arrow"].set_object(mg.Cylinder(max(length - HEAD_LENGTH, 1e-6), ARROW_RADIUS), material)
    legend["arrow"].set_transform(_translation(corner + [0, 0, max(length - HEAD_LENGTH, 1e-6) / 2]) @ up)
    legend["head"].set_object(mg.Cylinder(HEAD_LENGTH, radiusTop=0.0, radiusBottom=HEAD_RADIUS), material)
    legend["head"].set_transform(_translation(corner + [0, 0, max(length - HEAD_LENGTH / 2, HEAD_LENGTH / 2)]) @ up)
    text = mg.GenericTexture({"type": "_text", "text": legend_text(force, scale), "font_size": 40,
                              "font_face": "sans-serif"})
    size = 0.25
    label = mg.MeshBasicMaterial(map=text, transparent=True, side=0)  # front only: the back would show it mirrored
    legend["label"].set_object(mg.Box([size, size, 0.001]), label)
    # The box's +z face carries the text upright: turned to face the camera, its y axis up.
    toward = np.array(OBLIQUE_CAMERA[:2] if _floating_in_space(played.model) else (0.0, -1.0))
    toward /= np.linalg.norm(toward)
    facing = np.eye(4)
    facing[:3, :3] = np.column_stack([[-toward[1], toward[0], 0.0], [0.0, 0.0, 1.0], [toward[0], toward[1], 0.0]])
    legend["label"].set_transform(_translation(corner + [0, 0, length + size / 4]) @ facing)


def legend_text(force: float, scale: float) -> str:
    """The legend's label: "200 N (1760 N/m)", the scale to three significant digits."""
    return f"{force:g} N ({float(f'{scale:.3g}'):g} N/m)"


def _aim_camera(vis, extent: np.ndarray, oblique: bool = False) -> None:
    """Look at the origin from -y, level, far enough to frame `extent` (meshcat's camera: fov 75 deg);
    `oblique` (a body that moves in space): from the front left and above, so that depth shows."""
    width, height = extent[0] + 0.8, extent[2] + 0.8
    half_fov = math.tan(math.radians(75 / 2))
    distance = 1.15 * max(height / (2 * half_fov), width / (2 * half_fov * 1.8), 1.0)
    # The camera sits in meshcat's "rotated" frame (y up): (x, y, z) there is (x, -z, y) in the
    # world. Slightly above the motion, so that the slope shows as a surface.
    if oblique:
        distance = max(1.15 * (max(extent[0], extent[1], extent[2]) + 0.6) / (2 * half_fov), 0.8)
        x, y, z = (distance * c for c in OBLIQUE_CAMERA)
        vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])
    else:
        vis["/Cameras/default/rotated/<object>"].set_property("position", [0.0, 0.15 * distance, distance])
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
