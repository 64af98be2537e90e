"""The jumper of Witkin & Kass (1988): a planar three-link body that crouches, leaps and lands.

The body is a leg or a "Luxo" lamp: a flat foot (the base, on the ground by its heel and toe),
a shank on an ankle joint and a thigh on a knee joint, with the body's mass at the thigh's top,
and a toe segment hinged on the foot at the ball. Loaded with root="planar-xz" its coordinates are
the foot's x, z and pitch (the sole's centre below the ankle), then "ankle", "knee" and
"toe_joint" (rotations about y; positive leans the upper link forward along +x). Frames: "foot"
(on the sole under the ankle), "heel", "toe", "hip" (the body). `models/jumper.urdf` is
`jumper_urdf()`; the jump itself is an example (examples/jump/jump.py).

The impact of heel and toe is regular: the toe segment's hinge sits above the sole, so the four
stopping conditions of heel and toe are independent (two points of one rigid flat sole would
give four conditions for three velocities, a singular KKT system).
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass

import numpy as np

from spacetime._lazy import lazy_module
from spacetime.errors import ModelError
from spacetime.model import urdf_writer as parts

yourdfpy = lazy_module("yourdfpy")  # imported when a URDF is written


@dataclass(frozen=True)
class JumperParameters:
    """Masses (kg), lengths (m) and moments of inertia about each link's centre of mass (kg m^2)."""

    foot_mass: float = 1.0
    foot_inertia: float = 0.005
    heel: float = 0.08  # behind the ankle, on the sole
    ball: float = 0.1  # the toe joint, ahead of the ankle, at the ankle's height
    toe: float = 0.16  # the toe's tip, ahead of the ankle
    toe_mass: float = 0.3
    toe_inertia: float = 2e-3
    ankle_height: float = 0.05  # above the sole
    shank_mass: float = 1.0
    shank_inertia: float = 0.015  # about its middle (a 0.4 m rod: m l^2 / 12 = 0.013)
    shank_length: float = 0.4
    thigh_mass: float = 1.0
    thigh_inertia: float = 0.015
    thigh_length: float = 0.4
    body_mass: float = 4.0  # a point mass at the thigh's top (the lamp's head, the body on the hip)

    def check(self) -> None:
        for name in ("foot_mass", "shank_mass", "thigh_mass", "toe_mass", "heel", "ball", "shank_length",
                     "thigh_length", "ankle_height"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ModelError(f"jumper: {name} must be positive and finite, got {value}")
        for name in ("foot_inertia", "shank_inertia", "thigh_inertia", "toe_inertia", "body_mass"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ModelError(f"jumper: {name} must be non-negative and finite, got {value}")
        if not self.toe > self.ball:
            raise ModelError(f"jumper: the toe's tip ({self.toe} m) must be ahead of the ball ({self.ball} m)")


def jumper_urdf(parameters: JumperParameters = JumperParameters()) -> str:
    """URDF text of the three-link jumper with these parameters."""
    parameters.check()
    p = parameters
    colour, mass = parts.material("leg", (0.9, 0.6, 0.1)), parts.material("mass", (0.15, 0.15, 0.15))
    foot = yourdfpy.Link(name="foot", inertial=parts.inertial(p.foot_mass, p.ankle_height / 2, p.foot_inertia),
                         visuals=[parts.rod("foot_rod", 0.0, p.ankle_height, colour, radius=p.heel)])
    shank = yourdfpy.Link(name="shank", inertial=parts.inertial(p.shank_mass, p.shank_length / 2, p.shank_inertia),
                          visuals=[parts.rod("shank_rod", 0.0, p.shank_length, colour)])
    # The thigh carries the body: its centre of mass and inertia about it combine rod and point mass.
    thigh_total = p.thigh_mass + p.body_mass
    rod_com = p.thigh_length / 2
    com = (p.thigh_mass * rod_com + p.body_mass * p.thigh_length) / thigh_total
    inertia = p.thigh_inertia + p.thigh_mass * (rod_com - com) ** 2 + p.body_mass * (p.thigh_length - com) ** 2
    thigh = yourdfpy.Link(name="thigh", inertial=parts.inertial(thigh_total, com, inertia),
                          visuals=[parts.rod("thigh_rod", 0.0, p.thigh_length, colour),
                                   parts.ball("body_mass", max(p.body_mass, 1e-3), p.thigh_length, mass)])
    # The toe segment hinges on the foot at the ball, above the sole: two points of one rigid sole
    # would give four holding conditions (and impact conditions) for its three coordinates.
    toe = yourdfpy.Link(name="toe_segment", inertial=yourdfpy.Inertial(
        origin=_at((p.toe - p.ball) / 2, -p.ankle_height / 2), mass=p.toe_mass,
        inertia=np.diag([p.toe_inertia, p.toe_inertia, 0.0])))
    marks = [yourdfpy.Link(name=name) for name in ("heel", "toe", "hip")]
    joints = [yourdfpy.Joint(name="heel_mount", type="fixed", parent="foot", child="heel", origin=_at(-p.heel, 0.0)),
              parts.pitch_joint("ankle", "foot", "shank", p.ankle_height, -1.5, 1.5),
              parts.pitch_joint("knee", "shank", "thigh", p.shank_length, -2.8, 0.0),
              parts.fixed("hip_mount", "thigh", "hip", p.thigh_length),
              yourdfpy.Joint(name="toe_joint", type="revolute", parent="foot", child="toe_segment",
                             origin=_at(p.ball, p.ankle_height), axis=np.array([0.0, 1.0, 0.0]),
                             limit=yourdfpy.Limit(lower=-0.8, upper=0.8, effort=1000.0, velocity=100.0)),
              yourdfpy.Joint(name="toe_mount", type="fixed", parent="toe_segment", child="toe",
                             origin=_at(p.toe - p.ball, -p.ankle_height))]
    robot = yourdfpy.Robot(name="jumper", links=[foot, shank, thigh, toe, *marks], joints=joints,
                           materials=[colour, mass])
    return parts.urdf_text(robot, f"jumper_urdf({parameters})")


def _at(x: float, z: float) -> np.ndarray:
    transform = np.eye(4)
    transform[0, 3], transform[2, 3] = x, z
    return transform


def write_jumper(path: str | pathlib.Path, parameters: JumperParameters = JumperParameters()) -> pathlib.Path:
    """Write the jumper's URDF file and return its path."""
    path = pathlib.Path(path)
    path.write_text(jumper_urdf(parameters), encoding="utf-8")
    return path


def crouch(model, depth: float = 0.6, x: float = 0.0) -> np.ndarray:
    """A crouched posture of the jumper (a Model loaded with root="planar-xz") with the sole flat on
    the ground at x: the shank leaning forward by `depth` (rad) and the knee bent by twice that, so
    that the hip is above the ankle."""
    q = np.zeros(model.nq)
    q[0] = x
    q[model.configuration_index("ankle")], q[model.configuration_index("knee")] = depth, -2 * depth
    return q
