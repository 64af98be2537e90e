"""A sagittal lifter as URDF: feet fixed, ankle-knee-hip-shoulder-elbow chain, a box at the hands.

The body of Chang et al.'s (2001) spacetime lifting study, with anthropometry from Winter
(Biomechanics and Motor Control of Human Movement, 4th ed., 2009, Table 4.1 and Fig. 4.1): segment
lengths as fractions of body height H, masses as fractions of body mass M, centres of mass as
fractions of segment length from the proximal joint, radii of gyration about the centre of mass.
Both legs and both arms move together (a symmetric lift), so each of those links carries both
sides' mass. The feet are the fixed root (`root="fixed"`); the box is a point mass `box_mass` in a
link welded at the grip point of the hands (frame "hands"), so the same generator with
`box_mass=0` is the unloaded body.

Joint angles (rotations about +y, x forward, z up; positive turns a link's far end forward):
`ankle` > 0 dorsiflexion (shank forward), `knee` < 0 flexion, `hip` > 0 flexion (trunk forward),
`shoulder` < 0 flexion (arm forward), `elbow` < 0 flexion. At zero the body stands upright, arms
hanging. Frames: `ankle`, `knee`, `hip`, `shoulder`, `elbow`, `hands`.
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass

import numpy as np
from spacetime._lazy import lazy_module
yourdfpy = lazy_module("yourdfpy")  # imported when a URDF is written

from spacetime.model import urdf_writer as parts
from spacetime.errors import ModelError


@dataclass(frozen=True)
class Segment:
    """One link of the chain: Winter's fractions, and how many sides it lumps."""

    name: str
    length: float  # fraction of body height
    mass: float  # fraction of body mass, one side
    com: float  # fraction of length from the proximal joint
    gyration: float  # radius of gyration about the centre of mass, fraction of length
    sides: int
    direction: int  # +1: the link points up from its proximal joint, -1: down


# Winter (2009), Table 4.1 (mass, centre of mass from proximal, radius of gyration about it) and
# Fig. 4.1 (lengths: ankle 0.039 H, knee 0.285 H, hip 0.530 H, shoulder 0.818 H; upper arm
# 0.186 H; forearm 0.146 H; hand 0.108 H). Shank and thigh have their proximal joint at the top
# (knee, hip): the centres are given here from the lower joint, 1 - 0.433 = 0.567 of the length.
# The trunk is Winter's "trunk head neck" (greater trochanter to glenohumeral joint).
SEGMENTS = (
    Segment("shank", 0.285 - 0.039, 0.0465, 1 - 0.433, 0.302, 2, +1),
    Segment("thigh", 0.530 - 0.285, 0.100, 1 - 0.433, 0.323, 2, +1),
    Segment("trunk", 0.818 - 0.530, 0.578, 0.66, 0.503, 1, +1),
    Segment("upper_arm", 0.186, 0.028, 0.436, 0.322, 2, -1),
    Segment("forearm", 0.146, 0.022, 0.682, 0.468, 2, -1),  # Winter's "forearm and hand"
)
ANKLE_HEIGHT = 0.039  # fraction of height: the ankle above the floor
FOOT_MASS = 0.0145  # one side; the feet are the fixed root, their mass holds nothing up
GRIP = 0.146 + 0.506 * 0.108  # elbow to the hand's centre of mass, where the box is held (fraction of H)
JOINTS = ("ankle", "knee", "hip", "shoulder", "elbow")
# Sagittal ranges of motion (deg), generous adult values; the problem file may narrow them.
RANGES_DEG = {"ankle": (-30.0, 30.0), "knee": (-150.0, 0.0), "hip": (-20.0, 125.0),
              "shoulder": (-180.0, 50.0), "elbow": (-150.0, 0.0)}


@dataclass(frozen=True)
class LifterParameters:
    """Body mass (kg), height (m) and the box's mass (kg), held at the hands."""

    body_mass: float = 70.0
    height: float = 1.75
    box_mass: float = 10.0

    def check(self) -> None:
        for name, value in (("body_mass", self.body_mass), ("height", self.height)):
            if not (math.isfinite(value) and value > 0):
                raise ModelError(f"lifter: {name} must be positive, got {value}")
        if not (math.isfinite(self.box_mass) and self.box_mass >= 0):
            raise ModelError(f"lifter: box_mass must be a mass >= 0 in kg, got {self.box_mass}")

    def segment_mass(self, segment: Segment) -> float:
        return segment.mass * segment.sides * self.body_mass

    def segment_length(self, segment: Segment) -> float:
        return segment.length * self.height


def lifter_urdf(parameters: LifterParameters = LifterParameters()) -> str:
    """URDF text of the lifter with these parameters."""
    parameters.check()
    H = parameters.height
    colour, box_colour = parts.material("body", (0.3, 0.5, 0.8)), parts.material("box", (0.7, 0.5, 0.2))
    feet_mass = FOOT_MASS * 2 * parameters.body_mass
    links = [yourdfpy.Link(name="feet", inertial=yourdfpy.Inertial(origin=parts.origin(0.0), mass=feet_mass,
                                                                   inertia=1e-3 * np.eye(3)))]
    joints = []
    parent, joint_at = "feet", ANKLE_HEIGHT * H
    for segment, joint in zip(SEGMENTS, JOINTS):
        length, mass = parameters.segment_length(segment), parameters.segment_mass(segment)
        moment = mass * (segment.gyration * length) ** 2
        inertial = yourdfpy.Inertial(origin=parts.origin(segment.direction * segment.com * length), mass=mass,
                                     inertia=np.diag([moment, moment, 1e-3 * moment]))
        rod = parts.rod(f"{segment.name}_rod", 0.0, segment.direction * length, colour, radius=0.03)
        links.append(yourdfpy.Link(name=segment.name, inertial=inertial, visuals=[rod]))
        lower, upper = (math.radians(x) for x in RANGES_DEG[joint])
        joints.append(parts.pitch_joint(joint, parent, segment.name, joint_at, lower, upper, velocity=20.0))
        parent, joint_at = segment.name, segment.direction * length
    box = yourdfpy.Visual(name="box_shape", origin=parts.origin(0.0),
                          geometry=yourdfpy.Geometry(box=yourdfpy.Box(size=np.array([0.3, 0.3, 0.25]))),
                          material=box_colour)
    grip = -(GRIP * H)
    if parameters.box_mass > 0:
        links.append(yourdfpy.Link(name="hands", inertial=yourdfpy.Inertial(origin=parts.origin(0.0),
                                   mass=parameters.box_mass, inertia=np.zeros((3, 3))), visuals=[box]))
    else:
        links.append(yourdfpy.Link(name="hands"))
    joints.append(parts.fixed("grip", "forearm", "hands", grip))
    robot = yourdfpy.Robot(name="lifter", links=links, joints=joints, materials=[colour, box_colour])
    return parts.urdf_text(robot, f"lifter_urdf({parameters})")


def write_lifter(path: str | pathlib.Path, parameters: LifterParameters = LifterParameters()) -> pathlib.Path:
    """Write a lifter URDF file and return its path."""
    path = pathlib.Path(path)
    path.write_text(lifter_urdf(parameters), encoding="utf-8")
    return path
