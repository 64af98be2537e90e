"""Write models/talos/talos_legs.urdf: PAL Robotics' Talos of example-robot-data (talos_reduced.urdf)
cut to its legs, the model that example-robot-data-loaders' "talos_legs" builds in code.

    python models/talos/make_talos_legs.py

The loader keeps the free flyer and the twelve leg joints with their bodies and drops the torso,
arms and head (not merged into the base: the legs' model weighs 48.7 kg). Here the same cut is
made in the URDF: every link under a movable joint of base_link other than the two hips is
removed (with its joints, transmissions and gazebo tags). The rotor inertias that the loader
reads from the SRDF (armature 0.1 kg m^2 per leg joint) are not in a URDF; the benchmark states
its comparison without them on both sides.
"""

from __future__ import annotations

import pathlib
import sys
import xml.etree.ElementTree as ET

HERE = pathlib.Path(__file__).resolve().parent
KEEP = ("leg_left_1_joint", "leg_right_1_joint")


def cut(text: str) -> str:
    root = ET.fromstring(text)
    children: dict[str, list[ET.Element]] = {}
    for joint in root.findall("joint"):
        children.setdefault(joint.find("parent").get("link"), []).append(joint)
    dropped_links, dropped_joints = set(), set()

    def drop(link: str) -> None:
        dropped_links.add(link)
        for joint in children.get(link, []):
            dropped_joints.add(joint.get("name"))
            drop(joint.find("child").get("link"))

    for joint in children.get("base_link", []):
        if joint.get("type") != "fixed" and joint.get("name") not in KEEP:
            dropped_joints.add(joint.get("name"))
            drop(joint.find("child").get("link"))
    for element in list(root):
        name = element.get("name")
        if element.tag == "link" and name in dropped_links:
            root.remove(element)
        elif element.tag == "joint" and name in dropped_joints:
            root.remove(element)
        elif element.tag == "transmission" and any(j.get("name") in dropped_joints for j in element.iter("joint")):
            root.remove(element)
        elif element.tag == "gazebo" and element.get("reference") in dropped_links | dropped_joints:
            root.remove(element)
    root.set("name", "talos_legs")
    return ET.tostring(root, encoding="unicode")


def main() -> int:
    from spacetime.model import robots

    source = robots.urdf_path("talos_reduced")
    header = (f"<!-- talos_legs: {source.name} of example-robot-data cut to its legs by "
              f"models/talos/make_talos_legs.py; see models/talos/README.md -->\n")
    (HERE / "talos_legs.urdf").write_text('<?xml version="1.0"?>\n' + header + cut(source.read_text()) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
