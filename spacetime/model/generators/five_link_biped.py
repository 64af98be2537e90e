"""A planar five-link biped (torso, two thighs, two shanks; knees, point feet) as URDF.

The defaults are the robot RABBIT (Westervelt, Grizzle & Koditschek 2003, "Hybrid zero dynamics
of planar biped walkers"), with the values Kelly uses in his five-link demo of OptimTraj ("An
Introduction to Trajectory Optimization", SIAM Review 2017): shank (tibia) 3.2 kg, 0.93 kg m^2,
0.4 m, centre of mass 0.128 m below the knee; thigh (femur) 6.8 kg, 1.08 kg m^2, 0.4 m, 0.163 m
below the hip; torso 20 kg, 2.22 kg m^2, 0.625 m, centre of mass 0.2 m below its top (0.425 m
above the hip).

The URDF is a chain rooted at the stance foot, like the compass walker: loaded with
root="revolute-y" the stance shank pivots about its foot (q[0] = "root_joint", its absolute angle,
positive leaning forward along +x), then the relative angles of "stance_knee", "stance_hip"
(torso against stance thigh), "swing_hip" (swing thigh against torso) and "swing_knee". Every
link's z axis points up the body (for the swing leg: from the foot towards the hip), so the
absolute angle of link k is q[0] + ... + q[k-1] and the heel strike swaps the links 1 <-> 5 and
2 <-> 4 (`HEEL_STRIKE_RELABEL`). Knee flexion is a negative stance-knee angle and a positive
swing-knee angle. Frames: "stance_foot", "hip", "swing_foot", "torso_top".
"""

from __future__ import annotations

import math
import pathlib
from dataclasses import dataclass

from spacetime._lazy import lazy_module
yourdfpy = lazy_module("yourdfpy")  # imported when a URDF is written

from spacetime.model import urdf_writer as parts
from spacetime.errors import ModelError

JOINTS = ("root_joint", "stance_knee", "stance_hip", "swing_hip", "swing_knee")

# Floating coordinates (x, z, pitch, stance knee, stance hip, swing hip, swing knee) -> the next
# stance coordinates: the new stance shank is the old swing shank (pitch + all four joints), and
# each new relative angle is minus the mirrored old one.
HEEL_STRIKE_RELABEL = (
    (0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0),
    (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0),
    (0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0),
    (0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0),
    (0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0),
)


@dataclass(frozen=True)
class FiveLinkBipedParameters:
    """Masses (kg), moments of inertia about each link's centre of mass (kg m^2), lengths (m) and
    distances of the centres of mass below the link's upper joint (m); defaults are RABBIT's."""

    shank_mass: float = 3.2
    shank_inertia: float = 0.93
    shank_length: float = 0.4
    shank_com: float = 0.128  # below the knee
    thigh_mass: float = 6.8
    thigh_inertia: float = 1.08
    thigh_length: float = 0.4
    thigh_com: float = 0.163  # below the hip
    torso_mass: float = 20.0
    torso_inertia: float = 2.22
    torso_length: float = 0.625
    torso_com: float = 0.2  # below the torso's top

    def check(self) -> None:
        for segment in ("shank", "thigh", "torso"):
            mass, inertia, length, com = (getattr(self, f"{segment}_{k}") for k in ("mass", "inertia", "length", "com"))
            if not (math.isfinite(mass) and mass > 0 and math.isfinite(inertia) and inertia >= 0):
                raise ModelError(f"five-link biped: the {segment} needs a positive mass and a non-negative "
                                 f"inertia, got {mass} kg and {inertia} kg m^2")
            if not (math.isfinite(length) and length > 0 and 0 <= com <= length):
                raise ModelError(f"five-link biped: the {segment}'s centre of mass must lie on it "
                                 f"(0 <= {segment}_com <= {segment}_length), got {com} m and {length} m")


def five_link_biped_urdf(parameters: FiveLinkBipedParameters = FiveLinkBipedParameters()) -> str:
    """URDF text of a five-link biped with these parameters."""
    parameters.check()
    p = parameters
    stance, swing = parts.material("stance_leg", (0.2, 0.4, 0.8)), parts.material("swing_leg", (0.85, 0.35, 0.2))
    body, mass = parts.material("torso", (0.3, 0.6, 0.3)), parts.material("mass", (0.15, 0.15, 0.15))

    def segment(name, colour, z_from, z_to, segment_mass, inertia, com):
        return yourdfpy.Link(name=name, inertial=parts.inertial(segment_mass, com, inertia),
                             visuals=[parts.rod(f"{name}_rod", z_from, z_to, colour),
                                      parts.ball(f"{name}_mass", segment_mass, com, mass, 0.02)])

    links = [
        segment("stance_shank", stance, 0.0, p.shank_length, p.shank_mass, p.shank_inertia,
                p.shank_length - p.shank_com),
        segment("stance_thigh", stance, 0.0, p.thigh_length, p.thigh_mass, p.thigh_inertia,
                p.thigh_length - p.thigh_com),
        segment("torso", body, 0.0, p.torso_length, p.torso_mass, p.torso_inertia, p.torso_length - p.torso_com),
        segment("swing_thigh", swing, -p.thigh_length, 0.0, p.thigh_mass, p.thigh_inertia, -p.thigh_com),
        segment("swing_shank", swing, -p.shank_length, 0.0, p.shank_mass, p.shank_inertia, -p.shank_com),
        yourdfpy.Link(name="stance_foot"), yourdfpy.Link(name="hip"), yourdfpy.Link(name="torso_top"),
        yourdfpy.Link(name="swing_foot"),
    ]
    joints = [
        parts.fixed("stance_foot_mount", "stance_shank", "stance_foot", 0.0),
        parts.pitch_joint("stance_knee", "stance_shank", "stance_thigh", p.shank_length),
        parts.pitch_joint("stance_hip", "stance_thigh", "torso", p.thigh_length),
        parts.fixed("hip_mount", "stance_thigh", "hip", p.thigh_length),
        parts.fixed("torso_top_mount", "torso", "torso_top", p.torso_length),
        parts.pitch_joint("swing_hip", "torso", "swing_thigh", 0.0),
        parts.pitch_joint("swing_knee", "swing_thigh", "swing_shank", -p.thigh_length),
        parts.fixed("swing_foot_mount", "swing_shank", "swing_foot", -p.shank_length),
    ]
    robot = yourdfpy.Robot(name="five_link_biped", links=links, joints=joints, materials=[stance, swing, body, mass])
    return parts.urdf_text(robot, f"five_link_biped_urdf({parameters})")


def write_five_link_biped(path: str | pathlib.Path,
                          parameters: FiveLinkBipedParameters = FiveLinkBipedParameters()) -> pathlib.Path:
    """Write a five-link biped URDF file and return its path."""
    path = pathlib.Path(path)
    path.write_text(five_link_biped_urdf(parameters), encoding="utf-8")
    return path
