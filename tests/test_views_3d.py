"""3-D views of robots with meshes and contacts: the Solo-12 squat's page and live view, Talos's
and the human's visual placements, mesh files, missing meshes, friction cones, the report.

What is checked, and against what:
- the page draws one element per `<visual>` of the URDF (read here with ElementTree), each mesh
  file embedded once, its triangles those of the STL file (read here from the binary records);
- every element sits where Pinocchio's own URDF geometry loader puts it (`buildGeomFromUrdfString`,
  `updateGeometryPlacements`), at random configurations;
- the force arrows' lengths in the page's animation are |f| / scale, f interpolated here from
  result.json's nodes, the scale read from the page's scene data; each lies along its force and
  inside its friction pyramid, whose opening is the problem file's mu;
- a missing mesh is one warning naming the file and the link, and the link is the box of its
  inertia (closed form for a box, written here);
- STL (binary, ASCII), OBJ, DAE readers against triangles written here; simplification keeps a
  sphere's volume (closed form 4/3 pi r^3);
- the live view receives the same objects as the page (a real loopback meshcat server);
- in Chromium, the page's scene holds the meshes and renders.
"""

from __future__ import annotations

import base64
import json
import logging
import math
import os
import pathlib
import re
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

import spacetime as st
from spacetime.cli import main
from spacetime.io.results import Results, Trajectory
from spacetime.model import robots
from spacetime.views import meshes, scene, view, visuals
from spacetime.views.page import scene_data


@pytest.fixture(scope="module")
def squat(tmp_path_factory):
    """`spacetime solve solo-squat` at 7 nodes (the fewest with a node at mid-time, where the file's
    center-of-mass constraint is): a free-flyer held by four feet, friction pyramids of mu 0.8."""
    folder = tmp_path_factory.mktemp("views3d") / "solo"
    assert main(["solve", "solo-squat", "--nodes", "7", "--quiet", "--no-report", "--out", str(folder)]) == 0
    results = st.load_results(folder)
    assert results["success"]
    return results


@pytest.fixture(scope="module")
def squat_page(squat):
    return view.animation_page(squat)


def page_statements(page: str) -> list[tuple[str, dict]]:
    """The page's commands in order: ("run", meshcat message) or ("mesh", set_object with a
    reference to the page's MESHES)."""
    out = []
    for kind, text in re.findall(r'^(run|mesh)\((.*)\);$', page, flags=re.M):
        if kind == "run":
            out.append((kind, umsgpack.unpackb(base64.b64decode(json.loads(text)))))
        else:
            out.append((kind, json.loads(text.replace("<\\/", "</"))))
    return out


def page_meshes(page: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The page's embedded mesh table, decoded: name -> (vertices (n, 3), faces (m, 3))."""
    table = json.loads(re.search(r"var MESHES = (\{.*?\}), decoded", page, flags=re.S).group(1))
    return {name: (np.frombuffer(base64.b64decode(p), dtype="<f4").reshape(-1, 3),
                   np.frombuffer(base64.b64decode(i), dtype="<u2" if kind == "Uint16Array" else "<u4").reshape(-1, 3))
            for name, (p, i, kind) in table.items()}


def stl_triangles(path: pathlib.Path) -> np.ndarray:
    """A binary STL's triangles (m, 3, 3), read from its 50-byte records."""
    data = path.read_bytes()
    count = int.from_bytes(data[80:84], "little")
    assert len(data) == 84 + 50 * count
    records = np.frombuffer(data[84:], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    return records["v"]


def animation_tracks(page: str) -> dict[str, dict[str, tuple[np.ndarray, list]]]:
    """path -> track name -> (frame numbers, values), and the clip's fps under "fps"."""
    (animation,) = [c for kind, c in page_statements(page) if kind == "run" and c["type"] == "set_animation"]
    out = {}
    for entry in animation["animations"]:
        clip = entry["clip"]
        out[entry["path"]] = {track["name"].lstrip("."): (np.array([k["time"] for k in track["keys"]]),
                                                          [k["value"] for k in track["keys"]])
                              for track in clip["tracks"]}
        out[entry["path"]]["fps"] = clip["fps"]
    return out


def test_the_squat_page_draws_each_urdf_visual_with_its_mesh_file_embedded_once(squat, squat_page):
    """One element per <visual> of solo12.urdf (17), each a mesh whose file is embedded once (10
    files); each embedded mesh has exactly the distinct corners and the triangles of its STL file
    (none of Solo's files is above the simplification budget, so nothing is lost: float32 exact)."""
    page, played = squat_page
    model = st.io.results_model(squat)
    robot = ET.fromstring(model.urdf)
    urdf_meshes = [(link.get("name"), k, v.find("geometry/mesh").get("filename"))
                   for link in robot.findall("link") for k, v in enumerate(link.findall("visual"))]
    assert len(urdf_meshes) == 17
    statements = page_statements(page)
    drawn = {c["path"]: c for kind, c in statements if kind == "mesh"}
    expected_paths = {f"/meshcat/spacetime/body/{i:02d}_{link}_{k}/shape0" for i, (link, k, _) in enumerate(urdf_meshes)}
    assert set(drawn) == expected_paths
    table = page_meshes(page)
    assert len(table) == len({filename for _, _, filename in urdf_meshes}) == 10
    folders = meshes.search_folders(model.package_dirs)
    for i, (link, k, filename) in enumerate(urdf_meshes):
        command = drawn[f"/meshcat/spacetime/body/{i:02d}_{link}_{k}/shape0"]
        (geometry,) = command["object"]["geometries"]
        vertices, faces = table[geometry["data"]["spacetime_mesh"]]
        triangles = stl_triangles(meshes.resolve(filename, folders))
        proper = [t for t in triangles if len({tuple(c) for c in t}) == 3]  # a file's degenerate ones are dropped
        assert len(faces) == len({tuple(sorted(map(tuple, t))) for t in proper})
        np.testing.assert_array_equal(np.unique(vertices, axis=0), np.unique(np.vstack(proper), axis=0))
        drawn_triangles = {tuple(sorted(map(tuple, vertices[f]))) for f in faces}
        assert drawn_triangles == {tuple(sorted(map(tuple, t))) for t in proper}
    data = scene_data(page)
    assert data["visuals"] == 17 and data["missing_meshes"] == []
    assert sum(entry["uses"] for entry in data["meshes"].values()) == 17


@pytest.mark.parametrize("robot", ["solo12", "talos_reduced"])
def test_each_visual_sits_where_pinocchios_geometry_loader_puts_it(robot):
    """At random configurations (around neutral, through `integrate`: see GUIDE's NaN pitfall),
    every element's world placement equals Pinocchio's own (its URDF geometry loader and
    updateGeometryPlacements) to 1e-12, a mesh's scale is Pinocchio's meshScale and a cylinder's
    radius and length and a box's sides are coal's. Talos has rotated visual origins, cylinders, boxes and links merged
    through fixed joints."""
    import coal

    model = st.Model.from_robot(robot, root="free-flyer")
    elements = visuals.visuals(model)
    geometry = pin.buildGeomFromUrdfString(model.pinocchio, model.urdf, pin.GeometryType.VISUAL,
                                           package_dirs=list(model.package_dirs))
    assert [v.name for v in elements] == [g.name for g in geometry.geometryObjects]
    rng = np.random.default_rng(7)
    configurations = [pin.integrate(model.pinocchio, pin.neutral(model.pinocchio), rng.normal(size=model.nv))
                      for _ in range(3)]
    placements = visuals.placements(model.pinocchio, elements, np.array(configurations))
    data, geometry_data = model.pinocchio.createData(), geometry.createData()
    for q, drawn in zip(configurations, placements):
        pin.updateGeometryPlacements(model.pinocchio, data, geometry, geometry_data, q)
        for placement, element, reference in zip(drawn, elements, geometry_data.oMg):
            np.testing.assert_allclose(placement, reference.homogeneous, atol=1e-12)
    for element, reference in zip(elements, geometry.geometryObjects):
        if isinstance(reference.geometry, coal.Cylinder):
            assert element.shape == "cylinder"
            assert element.size == pytest.approx((reference.geometry.radius, 2 * reference.geometry.halfLength), abs=1e-15)
        elif isinstance(reference.geometry, coal.Box):
            assert element.shape == "box"
            assert element.size == pytest.approx(tuple(2 * np.asarray(reference.geometry.halfSide)), abs=1e-15)
        else:
            assert element.shape == "mesh"
            np.testing.assert_array_equal(element.size, reference.meshScale)


PRIMITIVES_URDF = """<robot name="primitives">
  <material name="red"><color rgba="0.8 0.1 0.1 1"/></material>
  <link name="base">
    <visual><origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.5 1.1"/><geometry><box size="0.1 0.2 0.3"/></geometry>
      <material name="red"/></visual>
    <visual><origin xyz="0 0 0.5" rpy="1.2 0.1 -0.4"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></visual>
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="arm">
    <visual><origin xyz="0.2 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.03" length="0.4"/></geometry>
      <material name="blue"><color rgba="0.1 0.2 0.9 0.5"/></material></visual>
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="hand"><visual><origin xyz="0.05 0.01 0" rpy="-0.7 0.2 2.9"/><geometry><sphere radius="0.05"/></geometry></visual></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0.1 0.6" rpy="0.2 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="10"/></joint>
  <joint name="wrist" type="fixed"><parent link="arm"/><child link="hand"/><origin xyz="0.4 0 0" rpy="0 0.4 0"/></joint>
</robot>"""


def test_primitive_shapes_and_rotated_origins_are_pinocchios(tmp_path):
    """Boxes, cylinders and spheres with rotated origins, a link merged by a fixed joint:
    the same placements (1e-12), sizes and colours as Pinocchio's geometry loader reads (coal
    shapes: half sides, half lengths; a material named at the robot's top level)."""
    import coal

    urdf = tmp_path / "primitives.urdf"
    urdf.write_text(PRIMITIVES_URDF)
    model = st.Model.from_urdf(urdf, root="free-flyer")
    elements = visuals.visuals(model)
    geometry = pin.buildGeomFromUrdfString(model.pinocchio, model.urdf, pin.GeometryType.VISUAL)
    assert [v.shape for v in elements] == ["box", "cylinder", "cylinder", "sphere"]
    q = pin.integrate(model.pinocchio, pin.neutral(model.pinocchio), np.random.default_rng(1).normal(size=model.nv))
    (drawn,) = visuals.placements(model.pinocchio, elements, q[None])
    data, geometry_data = model.pinocchio.createData(), geometry.createData()
    pin.updateGeometryPlacements(model.pinocchio, data, geometry, geometry_data, q)
    for placement, element, reference, placed in zip(drawn, elements, geometry.geometryObjects, geometry_data.oMg):
        assert element.name == reference.name
        np.testing.assert_allclose(placement, placed.homogeneous, atol=1e-12)
        np.testing.assert_allclose(element.color, reference.meshColor, atol=1e-12)
        shape = reference.geometry
        size = {coal.Box: lambda: tuple(2 * np.asarray(shape.halfSide)), coal.Sphere: lambda: (shape.radius,),
                coal.Cylinder: lambda: (shape.radius, 2 * shape.halfLength),
                coal.Capsule: lambda: (shape.radius, 2 * shape.halfLength)}[type(shape)]()
        assert element.size == pytest.approx(size, abs=1e-15)
    # A capsule (Pinocchio's extension, which spacetime's URDF checks refuse in a file) is drawn
    # as a cylinder and two balls at its ends.
    parts = scene.visual_shapes(visuals.Visual("c", "base", 1, np.eye(4), "capsule", (0.04, 0.3), (1, 1, 1, 1)))
    assert [type(p).__name__ for p, _ in parts] == ["Cylinder", "Sphere", "Sphere"]
    assert [t[2, 3] for _, t in parts[1:]] == [0.15, -0.15]


def test_force_arrows_are_force_over_scale_along_the_force_and_inside_the_pyramid(squat, squat_page):
    """For each foot and every tenth frame: the arrow's length in the page is |f(t)| / scale (f
    linearly interpolated here from result.json's nodes; scale from the page's scene data) to
    1e-9 relative (the page keeps float64), it points along f (the node's rotation takes the
    cylinder's y axis onto f / |f|, 1e-9), and it lies inside the friction pyramid |f_x|, |f_y| <=
    mu f_z with the problem file's mu (0.8), whose drawn rim opens at mu exactly."""
    page, played = squat_page
    data = scene_data(page)
    scale = data["force_scale_N_per_m"]
    assert scale == pytest.approx(played.force_scale, rel=1e-15) and scale > 0
    tracks = animation_tracks(page)
    t = squat.t - squat.t[0]
    records = squat["contact_forces"]
    assert list(records) == ["FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"]
    for j, (frame, record) in enumerate(records.items()):
        force_at_nodes = np.asarray(record["N"], dtype=float)
        arrow = tracks[f"/meshcat/spacetime/forces/{j:02d}/arrow"]
        node = tracks[f"/meshcat/spacetime/forces/{j:02d}"]
        frames, lengths = arrow["scale"]
        fps = arrow["fps"]
        for index in range(0, len(frames), 10):
            time = frames[index] / fps
            force = np.array([np.interp(time, t, force_at_nodes[:, axis]) for axis in range(3)])
            assert lengths[index][1] == pytest.approx(np.linalg.norm(force) / scale, rel=1e-9)
            x, y, z, w = node["quaternion"][1][index]
            rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
            np.testing.assert_allclose(rotation[:, 1], force / np.linalg.norm(force), atol=1e-9)
            assert max(abs(force[0]), abs(force[1])) <= 0.8 * force[2] * (1 + 1e-6)
        assert data["friction"][frame] == {"mu": 0.8, "model": "pyramid"}
    cones = {c["path"]: c for kind, c in page_statements(page)
             if kind == "run" and c["type"] == "set_object" and "/friction/" in c["path"]}
    assert len(cones) == 4
    for command in cones.values():
        (geometry,) = command["object"]["geometries"]
        rim = np.frombuffer(geometry["data"]["attributes"]["position"]["array"].data, dtype="<f4").reshape(-1, 3)
        np.testing.assert_allclose(rim[0], 0.0)  # the apex, at the contact point
        np.testing.assert_allclose(np.abs(rim[1:, :2]) / rim[1:, 2:], 0.8, rtol=1e-6)  # float32 corners


def test_the_legend_arrow_is_a_round_force_at_the_same_scale(squat, squat_page):
    """The legend's grey arrow (shaft + head) is reference_force / scale long, the reference force
    the largest 1, 2 or 5 x 10^k N not above the largest force, and the label says both numbers."""
    page, played = squat_page
    data = scene_data(page)
    largest = max(np.linalg.norm(np.asarray(r["N"], dtype=float), axis=1).max() for r in squat["contact_forces"].values())
    reference = data["reference_force_N"]
    mantissa = reference / 10 ** math.floor(math.log10(reference))
    assert mantissa in (1.0, 2.0, 5.0)
    assert reference <= largest < reference * {1.0: 2.0, 2.0: 2.5, 5.0: 2.0}[mantissa]  # the next round force
    objects = {c["path"]: c for kind, c in page_statements(page) if kind == "run" and c["type"] == "set_object"}
    shaft = objects["/meshcat/spacetime/legend/arrow"]["object"]["geometries"][0]["height"]
    head = objects["/meshcat/spacetime/legend/head"]["object"]["geometries"][0]["height"]
    assert shaft + head == pytest.approx(reference / data["force_scale_N_per_m"], rel=1e-12)
    label = objects["/meshcat/spacetime/legend/label"]["object"]["textures"][0]["text"]
    assert label == scene.legend_text(reference, data["force_scale_N_per_m"])
    assert re.fullmatch(rf"{reference:g} N \([0-9.]+ N/m\)", label)
    assert f'id="legend">Contact forces' in page


def test_cone_meshes_open_at_mu():
    """The drawn sets: a cone of CONE_SEGMENTS sides whose rim is at radius mu h, a pyramid whose
    corners are at (+-mu h, +-mu h), a sagittal wedge at x = +-mu h; all with the apex at 0."""
    for kind, axes, check in (
            ("cone", 3, lambda rim: np.testing.assert_allclose(np.hypot(rim[:, 0], rim[:, 1]), 0.6 * 0.3)),
            ("pyramid", 3, lambda rim: np.testing.assert_allclose(np.abs(rim[:, :2]), 0.6 * 0.3)),
            ("cone", 2, lambda rim: np.testing.assert_allclose(rim[:, 0], [-0.18, 0.18]))):
        vertices, faces = scene.cone_mesh(0.6, kind, axes, 0.3)
        np.testing.assert_array_equal(vertices[0], 0.0)
        np.testing.assert_allclose(vertices[1:, 2], 0.3)
        check(vertices[1:])
        assert faces.min() == 0 and faces.max() == len(vertices) - 1


def test_the_friction_coefficients_come_from_the_problem_file_or_the_caller(squat):
    assert scene.contact_friction(squat) == {f: (0.8, "pyramid") for f in ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT")}
    # result.json's own record of the problem's contacts (written since it recorded them) says the same
    assert scene.contact_friction(Results(squat.folder, {**squat.metadata, "problem_file": None},
                                          squat.trajectory)) == scene.contact_friction(squat)
    without = Results(squat.folder, {**squat.metadata, "problem_file": None, "contacts": None}, squat.trajectory)
    assert scene.contact_friction(without) == {}
    played = view.animation_page(without, friction={"FL_FOOT": (0.5, "cone")})[1]
    assert played.friction == {"FL_FOOT": {"mu": 0.5, "model": "cone"}}
    with pytest.raises(st.SpacetimeError, match=r"friction: FL_FOOT: mu must be positive and finite, got -1"):
        view.animation_html(without, friction={"FL_FOOT": -1})
    with pytest.raises(st.SpacetimeError, match=r"friction: FL_FOOT: the friction model must be one of pyramid, "
                                                r"cone, got 'disc'"):
        view.animation_html(without, friction={"FL_FOOT": (0.5, "disc")})


def test_a_sagittal_contact_gets_a_wedge_in_the_x_z_plane(tmp_path):
    """The jumper (planar-xz, forces recorded on axes x, z): its toe's friction set is the wedge
    |f_x| <= mu f_z in the x-z plane (corners at y = 0, x = +-mu z), and the heel, out of contact
    (NaN) for the second half, has its arrow and cone shrunk to nothing there."""
    model = st.Model.from_urdf(pathlib.Path(__file__).resolve().parent.parent / "models" / "jumper.urdf",
                               root="planar-xz")
    heel = np.column_stack([np.full(5, 1.0), np.full(5, 20.0)])
    heel[3:] = np.nan
    contacts = {"toe": {"axes": "xz", "N": np.column_stack([np.linspace(-2, 2, 5), np.full(5, 30.0)])},
                "heel": {"axes": "xz", "N": heel}}
    page, played = view.animation_page(synthetic_results(model, tmp_path, contacts), model,
                                       friction={"toe": 0.5, "heel": (0.5, "pyramid")})
    assert played.friction == {"toe": {"mu": 0.5, "model": "wedge"}, "heel": {"mu": 0.5, "model": "wedge"}}
    (cone,) = [c for kind, c in page_statements(page) if kind == "run" and c["type"] == "set_object"
               and c["path"] == "/meshcat/spacetime/friction/00/cone"]
    corners = np.frombuffer(cone["object"]["geometries"][0]["data"]["attributes"]["position"]["array"].data,
                            dtype="<f4").reshape(-1, 3)
    assert len(corners) == 3
    np.testing.assert_array_equal(corners[:, 1], 0.0)
    np.testing.assert_allclose(np.abs(corners[1:, 0]) / corners[1:, 2], 0.5, rtol=1e-6)
    tracks = animation_tracks(page)
    frames, scales = tracks["/meshcat/spacetime/friction/01/cone"]["scale"]
    times = frames / tracks["/meshcat/spacetime/friction/01/cone"]["fps"]
    held = np.array([s[0] for s in scales]) == 1.0
    # Out of contact from the first instant the interpolated force is NaN (between nodes 2 and 3).
    np.testing.assert_array_equal(held, times <= 0.5 + 1e-12)
    lengths = np.array([s[1] for s in tracks["/meshcat/spacetime/forces/01/arrow"]["scale"][1]])
    assert (lengths[~held] <= 1e-6).all() and (lengths[held] > 0.01).all()


# --- mesh files ---------------------------------------------------------------------------------
def box_inertia(mass: float, sides) -> tuple[float, float, float]:
    a, b, c = sides
    return mass * (b * b + c * c) / 12, mass * (a * a + c * c) / 12, mass * (a * a + b * b) / 12


TETRAHEDRON = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
TETRAHEDRON_FACES = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def write_binary_stl(path: pathlib.Path, triangles: np.ndarray) -> None:
    records = np.zeros(len(triangles), dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    records["v"] = triangles
    path.write_bytes(b"solid but binary".ljust(80, b" ") + len(triangles).to_bytes(4, "little") + records.tobytes())


def write_ascii_stl(path: pathlib.Path, triangles: np.ndarray) -> None:
    facets = "".join("facet normal 0 0 0\n outer loop\n" + "".join(f"  vertex {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in t)
                     + " endloop\nendfacet\n" for t in triangles)
    path.write_text(f"solid tetra\n{facets}endsolid tetra\n")


def write_dae(path: pathlib.Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    positions = " ".join(repr(float(x)) for x in vertices.ravel())
    indices = " ".join(str(int(i)) for i in faces.ravel())
    path.write_text(f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
 <asset><unit meter="1"/><up_axis>Z_UP</up_axis></asset>
 <library_geometries><geometry id="g"><mesh>
  <source id="p"><float_array id="pa" count="{vertices.size}">{positions}</float_array>
   <technique_common><accessor source="#pa" count="{len(vertices)}" stride="3">
    <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
   </accessor></technique_common></source>
  <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
  <triangles count="{len(faces)}"><input semantic="VERTEX" source="#v" offset="0"/><p>{indices}</p></triangles>
 </mesh></geometry></library_geometries>
 <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#g"/></node></visual_scene>
 </library_visual_scenes><scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
""")


def same_triangles(mesh, vertices, faces) -> bool:
    drawn = {tuple(sorted(map(tuple, np.round(mesh.vertices[f], 6)))) for f in mesh.faces}
    return drawn == {tuple(sorted(map(tuple, np.round(vertices[f], 6)))) for f in faces}


def test_stl_obj_and_dae_files_read_back_their_triangles(tmp_path):
    """A tetrahedron written as binary STL (whose header starts with "solid", as some do), ASCII
    STL, OBJ (a quad face fanned, negative indices) and DAE: each reads back as its 4 corners and 4
    triangles."""
    triangles = TETRAHEDRON[TETRAHEDRON_FACES]
    write_binary_stl(tmp_path / "binary.stl", triangles)
    write_ascii_stl(tmp_path / "ascii.STL", triangles)
    write_dae(tmp_path / "tetra.dae", TETRAHEDRON, TETRAHEDRON_FACES)
    (tmp_path / "tetra.obj").write_text("# a tetrahedron\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
                                        "f 1/1 3/1 2/1\nf 1//1 2//1 4//1\nf -4 -1 -2\nf 2 3 4\n")
    for name in ("binary.stl", "ascii.STL", "tetra.dae", "tetra.obj"):
        mesh = meshes.load(tmp_path / name)
        assert len(mesh.vertices) == 4 and mesh.triangles == mesh.file_triangles == 4, name
        assert same_triangles(mesh, TETRAHEDRON, TETRAHEDRON_FACES), name
    # A quad: two triangles.
    (tmp_path / "quad.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    assert meshes.load(tmp_path / "quad.obj").triangles == 2
    (tmp_path / "broken.stl").write_bytes(b"\x00" * 90)
    with pytest.raises(st.ModelError, match=r"broken.stl: not a readable STL mesh"):
        meshes.load(tmp_path / "broken.stl")


@pytest.mark.slow  # trimesh takes a while over Go1's large Collada files
def test_dae_meshes_have_the_extent_pinocchios_own_loader_gives():
    """Go1's Collada meshes (example-robot-data), read through trimesh: each one's bounding box is
    the one of the triangles Pinocchio's geometry loader (coal, through assimp) reads from the same
    file, to 1e-6 m (float32 corners of parts up to 0.3 m), for every file not simplified (a
    simplified one's merged vertices sit inside the original box)."""
    model = st.Model.from_robot("go1", root="free-flyer")
    geometry = pin.buildGeomFromUrdfString(model.pinocchio, model.urdf, pin.GeometryType.VISUAL,
                                           package_dirs=list(model.package_dirs))
    reference = {g.name: g for g in geometry.geometryObjects}
    checked = 0
    for element in visuals.visuals(model):
        if element.mesh is None or element.mesh.path.suffix.lower() != ".dae":
            continue
        corners = np.asarray(reference[element.name].geometry.vertices())
        low, high = element.mesh.vertices.min(axis=0), element.mesh.vertices.max(axis=0)
        if element.mesh.triangles < element.mesh.file_triangles:
            assert (low >= corners.min(axis=0) - 1e-6).all() and (high <= corners.max(axis=0) + 1e-6).all()
            continue
        np.testing.assert_allclose(low, corners.min(axis=0), atol=1e-6)
        np.testing.assert_allclose(high, corners.max(axis=0), atol=1e-6)
        checked += 1
    assert checked >= 8  # of its 21 Collada visuals, the others simplified


def test_a_fine_mesh_is_simplified_within_budget_keeping_its_shape():
    """A sphere of 81920 triangles (radius 0.1 m) simplified to at most 8000: its vertices stay
    within one grid cell of the sphere (the cell is at most a few % of the radius at that budget:
    2 mm accepted), and its volume (divergence theorem over the triangles) stays within 3% of
    4/3 pi r^3 (vertex clustering cuts corners: it shrinks slightly)."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=6, radius=0.1)
    assert len(sphere.faces) == 81920
    vertices, faces = meshes.simplify(np.asarray(sphere.vertices), np.asarray(sphere.faces), 8000)
    assert 4000 < len(faces) <= 8000
    assert np.abs(np.linalg.norm(vertices, axis=1) - 0.1).max() < 2e-3
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6
    assert volume == pytest.approx(4 / 3 * math.pi * 0.1 ** 3, rel=0.03)


def test_package_paths_resolve_through_the_model_ros_package_path_and_example_robot_data(tmp_path, monkeypatch):
    package = tmp_path / "ros" / "my_robot"
    (package / "meshes").mkdir(parents=True)
    write_binary_stl(package / "meshes" / "part.stl", TETRAHEDRON[TETRAHEDRON_FACES])
    assert meshes.resolve("package://my_robot/meshes/part.stl", meshes.search_folders()) is None
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ros"))
    assert meshes.resolve("package://my_robot/meshes/part.stl", meshes.search_folders()) == package / "meshes" / "part.stl"
    # A folder that is the package itself, named by its package.xml.
    renamed = tmp_path / "checkout"
    package.rename(renamed)
    (renamed / "package.xml").write_text("<package><name>my_robot</name></package>")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(renamed))
    assert meshes.resolve("package://my_robot/meshes/part.stl", meshes.search_folders()) == renamed / "meshes" / "part.stl"
    # example-robot-data's own names resolve without being told where it is.
    solo = "package://example-robot-data/robots/solo_description/meshes/stl/solo12/solo_12_base.stl"
    assert meshes.resolve(solo, meshes.search_folders()).is_file()
    assert meshes.resolve(f"file://{renamed}/meshes/part.stl", []) == renamed / "meshes" / "part.stl"


LINK_MASS, LINK_BOX = 2.0, (0.3, 0.1, 0.05)


def mesh_robot_urdf(mesh_filename: str) -> str:
    ixx, iyy, izz = box_inertia(LINK_MASS, LINK_BOX)
    return f"""<robot name="mesh_robot">
  <link name="base"><visual><geometry><mesh filename="meshes/tetra.stl" scale="2 2 2"/></geometry></visual>
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="arm"><visual><origin xyz="0.1 0 0"/><geometry><mesh filename="{mesh_filename}"/></geometry></visual>
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0.5"/><mass value="{LINK_MASS}"/>
      <inertia ixx="{ixx!r}" iyy="{iyy!r}" izz="{izz!r}" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="10"/></joint>
</robot>"""


def synthetic_results(model, folder: pathlib.Path, contacts: dict | None = None) -> Results:
    """A 1 s motion of the model (its first joint swinging), as a results folder would hold it."""
    t = np.linspace(0.0, 1.0, 5)
    q = np.array([pin.integrate(model.pinocchio, pin.neutral(model.pinocchio),
                                np.full(model.nv, 0.3 * s)) for s in t])
    trajectory = Trajectory(t, q, np.zeros((5, model.nv)), np.zeros((5, model.nv)), np.zeros((5, 0)),
                            list(model.joint_names), [])
    return Results(folder, {"kind": "solve", "contact_forces": contacts or {}}, trajectory)


def test_a_missing_mesh_is_one_warning_and_its_link_is_drawn_as_its_inertia_box(tmp_path, caplog):
    """The arm's mesh file does not exist: one warning line naming the file and the link; the page
    is made, and the arm is drawn as the box of uniform density with its mass and inertia (sides
    0.3, 0.1, 0.05 m recovered from the closed form I = m (b^2 + c^2) / 12 ..., to 1e-12), at its
    centre of mass, along its principal axes. The base's mesh (relative path, scale 2) is drawn."""
    (tmp_path / "meshes").mkdir()
    write_ascii_stl(tmp_path / "meshes" / "tetra.stl", TETRAHEDRON[TETRAHEDRON_FACES])
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(mesh_robot_urdf("package://nowhere/meshes/arm.stl"))
    model = st.Model.from_urdf(urdf, root="fixed")
    with caplog.at_level(logging.WARNING):
        page, played = view.animation_page(synthetic_results(model, tmp_path), model)
    warnings = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert warnings == [f"{urdf}: link 'arm': mesh package://nowhere/meshes/arm.stl not found; drawn as a simple shape"]
    base, arm = played.visuals
    assert base.shape == "mesh" and base.size == (2.0, 2.0, 2.0) and base.mesh.triangles == 4
    assert arm.shape == "box" and arm.missing == "package://nowhere/meshes/arm.stl"
    assert sorted(arm.size) == pytest.approx(sorted(LINK_BOX), abs=1e-12)
    np.testing.assert_allclose(arm.placement[:3, 3], [0.15, 0, 0], atol=1e-12)  # the arm's frame is its joint's
    long_axis = arm.placement[:3, int(np.argmax(arm.size))]
    np.testing.assert_allclose(abs(long_axis @ [math.cos(0.5), math.sin(0.5), 0.0]), 1.0, atol=1e-12)
    assert scene_data(page)["missing_meshes"] == [{"link": "arm", "file": "package://nowhere/meshes/arm.stl"}]
    boxes = [c for kind, c in page_statements(page) if kind == "run" and c["type"] == "set_object"
             and c["path"] == "/meshcat/spacetime/body/01_arm_0/shape0"]
    assert boxes and boxes[0]["object"]["geometries"][0]["type"] == "BoxGeometry"


def test_an_unreadable_mesh_is_a_missing_one(tmp_path, caplog):
    (tmp_path / "meshes").mkdir()
    write_ascii_stl(tmp_path / "meshes" / "tetra.stl", TETRAHEDRON[TETRAHEDRON_FACES])
    (tmp_path / "meshes" / "arm.stl").write_bytes(b"garbage")
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(mesh_robot_urdf("meshes/arm.stl"))
    model = st.Model.from_urdf(urdf, root="fixed")
    with caplog.at_level(logging.WARNING):
        elements = visuals.visuals(model)
    (warning,) = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert warning.startswith(f"{urdf}: link 'arm': mesh meshes/arm.stl unreadable: ")
    assert elements[1].shape == "box"


def test_a_model_without_a_urdf_is_drawn_as_a_stick_figure():
    """The OpenSim gait model (no mesh files shipped): a ball at each rotational joint, and a
    segment from each joint to each child joint whose ends are the two joints' positions
    (Pinocchio's forward kinematics, 1e-12 m) at a random configuration."""
    model = st.Model.from_osim(st.model.models_folder() / "opensim" / "2D_gait.osim")
    elements = visuals.visuals(model)
    q = pin.integrate(model.pinocchio, pin.neutral(model.pinocchio), np.random.default_rng(3).normal(size=model.nv))
    (placements,) = visuals.placements(model.pinocchio, elements, q[None])
    data = model.pinocchio.createData()
    pin.forwardKinematics(model.pinocchio, data, q)
    joints = {model.pinocchio.names[j]: data.oMi[j].translation for j in range(1, model.pinocchio.njoints)}
    segments = 0
    for element, placement in zip(elements, placements):
        if element.shape == "sphere":
            np.testing.assert_allclose(placement[:3, 3], joints[element.link], atol=1e-12)
            continue
        radius, length = element.size
        ends = [placement[:3, 3] + s * length / 2 * placement[:3, 2] for s in (-1, 1)]
        np.testing.assert_allclose(ends[0], joints[element.link], atol=1e-12)
        children = [data.oMi[c].translation for c in range(1, model.pinocchio.njoints)
                    if model.pinocchio.parents[c] == model.joint_id(element.link)]
        if children:
            assert min(np.linalg.norm(ends[1] - c) for c in children) < 1e-12
            segments += 1
    assert segments == sum(1 for j in range(2, model.pinocchio.njoints)
                           if np.linalg.norm(model.pinocchio.jointPlacements[j].translation) > 1e-6)


# --- the live view and the report ---------------------------------------------------------------
def scene_of_live_server(live) -> list[dict]:
    """The commands a meshcat server keeps for new pages (its scene), decoded."""
    text = live.window.get_scene()
    return [umsgpack.unpackb(base64.b64decode(b))
            for b in re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', text)]


@pytest.mark.slow
def test_the_live_view_gets_the_same_objects_as_the_page(squat, squat_page):
    """A real loopback meshcat server: the objects it holds are the page's, path for path, and each
    mesh's vertices and triangles are those the page embeds (byte for byte)."""
    page, _ = squat_page
    table = page_meshes(page)
    expected = {}
    for kind, command in page_statements(page):
        if command.get("type") == "set_object":
            geometry = command["object"]["geometries"][0] if command["object"].get("geometries") else {}
            name = (geometry.get("data") or {}).get("spacetime_mesh")
            expected[command["path"]] = table[name] if name else None
    with view.live_view(squat, port=0) as live:
        commands = scene_of_live_server(live)
    received = {}
    for command in commands:
        if command.get("type") == "set_object":
            geometry = (command["object"].get("geometries") or [{}])[0]
            data = geometry.get("data")
            mesh = None
            if geometry.get("type") == "BufferGeometry" and "/body/" in command["path"]:
                position, index = data["attributes"]["position"], data["index"]
                mesh = (np.frombuffer(position["array"].data, dtype="<f4").reshape(-1, 3),
                        np.frombuffer(index["array"].data, dtype="<u4").reshape(-1, 3))
            received[command["path"]] = mesh
    assert set(received) >= set(expected)
    for path, mesh in expected.items():
        if mesh is not None:
            np.testing.assert_array_equal(received[path][0], mesh[0])
            np.testing.assert_array_equal(received[path][1], mesh[1])


def test_the_squat_report_shows_the_3d_animation_with_forces_and_cones(squat):
    """`spacetime report` on the squat folder: the report embeds the page (meshes, arrows, cones)
    and its caption gives the force scale and the friction coefficients."""
    assert main(["report", str(squat.folder)]) == 0
    report = (squat.folder / "report.html").read_text()
    assert "No 3-D animation" not in report
    import html

    frame = html.unescape(re.search(r'srcdoc="([^"]*)"', report).group(1))
    data = scene_data(frame)
    assert data["visuals"] == 17 and len(data["meshes"]) == 10 and len(data["friction"]) == 4
    assert "Contact forces: green arrows from the contact frames, the grey arrow" in report
    assert "Friction cones (blue, apex at the contact): mu 0.8 (pyramid) at FL_FOOT, FR_FOOT, HL_FOOT, HR_FOOT;" in report


def test_a_talos_page_embeds_each_mesh_file_once(tmp_path):
    """Talos (reduced: 52 visuals, 47 of them meshes from 25 files, some drawn up to 6 times): each
    file is in the page once, and none above the MAX_TRIANGLES budget."""
    model = st.Model.from_robot("talos_reduced", root="free-flyer")
    page = view.animation_html(synthetic_results(model, tmp_path), model)
    data = scene_data(page)
    assert data["visuals"] == 52 and len(data["meshes"]) == len(page_meshes(page)) == 25
    assert max(entry["triangles"] for entry in data["meshes"].values()) <= meshes.MAX_TRIANGLES
    assert sum(entry["uses"] for entry in data["meshes"].values()) == 47


# --- in a browser -------------------------------------------------------------------------------
@pytest.mark.slow
def test_the_squat_page_renders_its_meshes_in_chromium(squat, squat_page, tmp_path):
    """Headless Chromium: the page's scene has the 17 bodies as three.js meshes whose triangle
    counts are the embedded ones, the four cones and the legend; the canvas is not blank, and the
    body moves between two instants of the squat."""
    from chromium import Chromium, find_chromium

    path = find_chromium()
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed; CI must run the browser tests")
        pytest.skip("chromium is not installed (Debian: apt-get install chromium)")
    page, _ = squat_page
    table = page_meshes(page)
    expected = sorted(len(table[c["object"]["geometries"][0]["data"]["spacetime_mesh"]][1])
                      for kind, c in page_statements(page) if kind == "mesh")
    file = tmp_path / "squat.html"
    file.write_text(page)
    with Chromium(path, 900, 600) as browser:
        browser.navigate(file.as_uri())
        browser.wait_until("(() => { try { return viewer.animator.duration > 0 } catch (e) { return false } })()")
        counts = browser.evaluate("""(() => { const out = [];
            viewer.scene_tree.find(['meshcat', 'spacetime', 'body']).object.traverse(m => {
                if (m.geometry && m.geometry.index) out.push(m.geometry.index.count / 3) });
            return out })()""")
        assert sorted(counts) == expected
        tree = "viewer.scene_tree.find(['meshcat', 'spacetime'])"
        assert browser.evaluate(f"Object.keys({tree}.children['friction'].children).length") == 4
        assert browser.evaluate(f"Object.keys({tree}.children['legend'].children).sort().join()") == "arrow,head,label"
        shots = []
        for instant in (0.0, 0.5):
            browser.evaluate(f"viewer.animator.pause(); viewer.animator.seek({instant}); "
                             "new Promise(done => requestAnimationFrame(() => requestAnimationFrame(done)))")
            shots.append(browser.screenshot().astype(int))
        assert shots[0].std() > 10
        assert (np.abs(shots[1] - shots[0]).sum(axis=2) > 30).sum() > 200


def test_an_opensim_model_stands_upright_in_the_scene():
    """OpenSim's up is y; meshcat's is z. The scene turns y to z (a proper rotation, det +1), so
    2D_gait standing in its default pose has its torso above its heels and its sagittal (x, y)
    plane in meshcat's x-z plane, where the camera looks from -y; URDF models are not turned."""
    from spacetime.views import scene

    model = st.Model.from_osim(st.model.models_folder() / "opensim" / "2D_gait.osim")
    turn = scene._upright(model.up_axis)[:3, :3]
    np.testing.assert_allclose(np.linalg.det(turn), 1.0)
    np.testing.assert_allclose(turn @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], atol=1e-15)
    data = model.pinocchio.createData()
    pin.framesForwardKinematics(model.pinocchio, data, np.array(model.pinocchio.referenceConfigurations["default"]))
    drawn = {name: turn @ data.oMf[model.frame_id(name)].translation for name in ("torso", "calcn_r", "calcn_l")}
    assert drawn["torso"][2] > max(drawn["calcn_r"][2], drawn["calcn_l"][2]) + 0.5
    assert all(abs(point[1]) < 0.2 for point in drawn.values())  # out of the sagittal plane only by the hips' width
    np.testing.assert_array_equal(scene._upright(2), np.eye(4))


BARE_PENDULUM = """<robot name="pend">
  <link name="base"/>
  <link name="arm"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    <limit lower="-4" upper="4" effort="100" velocity="20"/></joint>
</robot>"""


def test_a_urdf_without_visuals_is_drawn_as_a_stick_figure_and_reported(tmp_path):
    """A URDF with no <visual> at all (a bare pendulum) would draw nothing, and its report used to
    end in a ValueError traceback: it is drawn as a stick figure (a ball at the hinge, a rod to
    twice the centre of mass, 1 m), and the report is written."""
    from spacetime.io.metadata import solution_results

    model = st.Model.from_urdf(BARE_PENDULUM)
    elements = visuals.visuals(model)
    assert [e.shape for e in elements] == ["sphere", "cylinder"]
    assert elements[1].size[1] == pytest.approx(1.0, abs=1e-12)
    problem = st.Problem(model=model, transcription=st.transcriptions.Trapezoidal(7), objectives=[st.objectives.TorqueSquared()],
                         constraints=[st.constraints.FixedState(node="initial", q=[0.0], v=[0.0]),
                                      st.constraints.FixedState(node="final", q=[1.0], v=[0.0]),
                                      st.constraints.Duration(1.0, 1.0)])
    solution = st.solve(problem, st.problem.linear_configuration_guess(problem, [0.0], [1.0], 1.0), progress=False)
    metadata, trajectory = solution_results(solution, model=model)
    folder = st.write_results(tmp_path / "out", metadata, trajectory)
    assert st.write_report(st.load_results(folder)).is_file()
