"""The meshcat scene of a motion: every visual element of the URDF (Pinocchio's visual geometry
model: boxes, cylinders, spheres, capsules, STL/DAE/OBJ meshes, `package://` paths resolved with
the model's package folders), animated with meshcat's controls; joint torques as discs centred on
each actuated revolute joint, in the plane the joint turns in (red positive about the joint axis,
on the child link; blue negative; radius proportional to |tau|, `DISC_RADIUS` at the largest
torque or at `DISC_TORQUE` N m when all are smaller, so numerical noise stays invisible); the
slope as a plank under a walk; the ground and contact forces as arrows. Coordinates: the motion's
frame turned by its slope angle about y so that world z is up; the camera looks at the sagittal
(x, z) plane from -y.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

from spacetime.errors import ModelError
from spacetime.views.motion import FPS, Motion, motion

DISC_RADIUS = 0.15  # m, the torque disc at the largest torque
DISC_TORQUE = 1.0  # N m: torques are scaled to at least this, so that 1e-10 N m stays invisible
ARROW_LENGTH = 0.5  # of the motion's height: the largest contact force's arrow
ARROW_RADIUS = 0.006  # m
ROOT = "spacetime"  # scene path of everything drawn, under meshcat's /meshcat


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

    from spacetime.io.models import results_model

    if model is None:
        model = results_model(results)
    played = motion(results, model, steps=steps, fps=fps)
    # The model whose configurations the motion holds: a system's drawing model (a walker's
    # floating one), a system's model, or the Model itself.
    drawing = getattr(model, "drawing_model", None) or getattr(model, "model", model)
    geometry = visual_model(drawing)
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
        for part, (shape, transform) in enumerate(meshcat_shapes(element, drawing.source)):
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
                set_force_arrows(frame, played, i, high[2] - low[2])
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


def set_force_arrows(frame, played: Motion, i: int, height: float) -> None:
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
