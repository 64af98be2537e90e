"""Writing sagittal-plane URDF models with yourdfpy: links along z, revolute joints about y.

The model generators (`compass_walker`, `five_link_biped`) build their links from these parts and
finish with `urdf_text`, which validates with yourdfpy and with spacetime's own URDF checks.
"""

from __future__ import annotations

import math

import numpy as np
from spacetime._lazy import lazy_module
yourdfpy = lazy_module("yourdfpy")  # imported when a URDF is written
from lxml import etree

from spacetime.errors import ModelError
from spacetime.model.urdf import check_urdf

ROD_RADIUS = 0.015  # drawing only


def origin(z: float) -> np.ndarray:
    """A transform that moves by z along the link's axis."""
    transform = np.eye(4)
    transform[2, 3] = z
    return transform


def inertial(mass: float, z: float, inertia_y: float = 0.0) -> yourdfpy.Inertial:
    """Mass `mass` at height z on the link, with moment of inertia `inertia_y` about the sagittal
    axis (y) through it; the same about x (a link is slender along z), none about z."""
    return yourdfpy.Inertial(origin=origin(z), mass=mass,
                             inertia=np.diag([inertia_y, inertia_y, 0.0]))


def material(name: str, rgb: tuple[float, float, float]) -> yourdfpy.Material:
    return yourdfpy.Material(name=name, color=yourdfpy.Color(rgba=np.array([*rgb, 1.0])))


def rod(name: str, z_from: float, z_to: float, colour: yourdfpy.Material,
        radius: float = ROD_RADIUS) -> yourdfpy.Visual:
    """A cylinder from z_from to z_to along the link."""
    cylinder = yourdfpy.Cylinder(radius=radius, length=abs(z_to - z_from))
    return yourdfpy.Visual(name=name, origin=origin((z_from + z_to) / 2),
                           geometry=yourdfpy.Geometry(cylinder=cylinder), material=colour)


def ball(name: str, mass: float, z: float, colour: yourdfpy.Material,
         density_radius: float = 0.03) -> yourdfpy.Visual:
    """A sphere at z whose drawn size grows with the mass it stands for."""
    radius = density_radius * mass ** (1 / 3)
    return yourdfpy.Visual(name=name, origin=origin(z),
                           geometry=yourdfpy.Geometry(sphere=yourdfpy.Sphere(radius=radius)), material=colour)


def fixed(name: str, parent: str, child: str, z: float) -> yourdfpy.Joint:
    return yourdfpy.Joint(name=name, type="fixed", parent=parent, child=child, origin=origin(z))


def pitch_joint(name: str, parent: str, child: str, z: float, lower: float = -math.pi,
                upper: float = math.pi, effort: float = 1000.0, velocity: float = 100.0) -> yourdfpy.Joint:
    """A revolute joint about y at height z on the parent link."""
    return yourdfpy.Joint(name=name, type="revolute", parent=parent, child=child, origin=origin(z),
                          axis=np.array([0.0, 1.0, 0.0]),
                          limit=yourdfpy.Limit(lower=lower, upper=upper, effort=effort, velocity=velocity))


def urdf_text(robot: yourdfpy.Robot, made_by: str) -> str:
    """The robot as URDF text, validated by yourdfpy and by spacetime's checks, with a header
    saying which call wrote it."""
    urdf = yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)
    if not urdf.validate():
        raise ModelError(f"{robot.name}: yourdfpy rejects the generated URDF: {urdf.errors}")
    text = etree.tostring(urdf.write_xml(), pretty_print=True, xml_declaration=True, encoding="utf-8").decode()
    header = f"<!-- Written by spacetime.{made_by}; regenerate rather than edit. -->\n"
    text = text.replace("?>\n", "?>\n" + header, 1) if text.startswith("<?xml") else header + text
    check_urdf(text, robot.name.replace("_", " "))
    return text
