"""The compass walker of the seed paper as URDF: written with yourdfpy, checked before it is returned.

A knee-less planar biped: a point mass `hip_mass` at the hip, a point mass `leg_mass` on each leg at
distance `b` below the hip (`a` above the foot), massless rods otherwise, point feet. The URDF is
rooted at the stance foot: loaded with root="revolute-y" the stance leg pivots about its foot
(joint "root_joint", q[0]: absolute angle, positive leaning forward along +x) and the joint
"hip_joint" turns the swing leg relative to the stance leg (q[1]). Frames: "stance_foot", "hip",
"swing_foot". The swing leg's absolute angle is q[0] + q[1].
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass

from spacetime._lazy import lazy_module
yourdfpy = lazy_module("yourdfpy")  # imported when a URDF is written

from spacetime.model import urdf_writer as parts
from spacetime.errors import ModelError


@dataclass(frozen=True)
class CompassWalkerParameters:
    """Masses (kg) and lengths (m); defaults are Goswami, Thuilot & Espiau's compass-gait biped.

    `stance_a`/`stance_b` and `swing_a`/`swing_b` may differ to model a leg-length discrepancy;
    `a` and `b` set both legs at once.
    """

    hip_mass: float = 10.0
    leg_mass: float = 5.0
    a: float = 0.5
    b: float = 0.5
    stance_a: float | None = None
    stance_b: float | None = None
    swing_a: float | None = None
    swing_b: float | None = None

    def leg(self, which: str) -> tuple[float, float]:
        """(a, b) of the "stance" or the "swing" leg."""
        a = getattr(self, f"{which}_a")
        b = getattr(self, f"{which}_b")
        return (self.a if a is None else a, self.b if b is None else b)

    def check(self) -> None:
        for field in ("hip_mass", "leg_mass"):
            value = getattr(self, field)
            if not (math.isfinite(value) and value > 0):
                raise ModelError(f"compass walker: {field} must be a positive mass in kg, got {value}")
        for which in ("stance", "swing"):
            # a = 0 puts the leg mass at the foot (Garcia's simplest walker); b = 0 would leave the
            # swing leg without inertia about the hip, and no forward dynamics.
            a, b = self.leg(which)
            if not (math.isfinite(a) and a >= 0):
                raise ModelError(f"compass walker: {which} leg a must be a length >= 0 in m, got {a}")
            if not (math.isfinite(b) and b > 0):
                raise ModelError(f"compass walker: {which} leg b must be a positive length in m, got {b}")


def compass_walker_urdf(parameters: CompassWalkerParameters = CompassWalkerParameters()) -> str:
    """URDF text of a compass walker with these parameters."""
    parameters.check()
    (sa, sb), (wa, wb) = parameters.leg("stance"), parameters.leg("swing")
    stance_length, swing_length = sa + sb, wa + wb
    leg_colour = parts.material("leg", (0.2, 0.4, 0.8))
    swing_colour = parts.material("swing_leg", (0.85, 0.35, 0.2))
    mass_colour = parts.material("mass", (0.15, 0.15, 0.15))
    links = [
        yourdfpy.Link(name="stance_leg", inertial=parts.inertial(parameters.leg_mass, sa),
                      visuals=[parts.rod("stance_rod", 0.0, stance_length, leg_colour),
                               parts.ball("stance_mass", parameters.leg_mass, sa, mass_colour)]),
        yourdfpy.Link(name="hip", inertial=parts.inertial(parameters.hip_mass, 0.0),
                      visuals=[parts.ball("hip_mass", parameters.hip_mass, 0.0, mass_colour)]),
        yourdfpy.Link(name="swing_leg", inertial=parts.inertial(parameters.leg_mass, -wb),
                      visuals=[parts.rod("swing_rod", -swing_length, 0.0, swing_colour),
                               parts.ball("swing_mass", parameters.leg_mass, -wb, mass_colour)]),
        yourdfpy.Link(name="stance_foot"),
        yourdfpy.Link(name="swing_foot"),
    ]
    joints = [
        parts.fixed("stance_foot_mount", "stance_leg", "stance_foot", 0.0),
        parts.fixed("hip_mount", "stance_leg", "hip", stance_length),
        parts.pitch_joint("hip_joint", "hip", "swing_leg", 0.0),
        parts.fixed("swing_foot_mount", "swing_leg", "swing_foot", -swing_length),
    ]
    robot = yourdfpy.Robot(name="compass_walker", links=links, joints=joints,
                           materials=[leg_colour, swing_colour, mass_colour])
    return parts.urdf_text(robot, f"compass_walker_urdf({parameters})")


def write_compass_walker(path: str | pathlib.Path,
                         parameters: CompassWalkerParameters = CompassWalkerParameters()) -> pathlib.Path:
    """Write a compass walker URDF file and return its path."""
    path = pathlib.Path(path)
    path.write_text(compass_walker_urdf(parameters), encoding="utf-8")
    return path
