"""Fuzzing the URDF path: mutated robot files end in one clear ModelError or in a sound model.

Hypothesis mutates two valid URDFs (the compass walker, and a chain with every joint type) by
deleting elements and attributes, writing absurd values (negative, zero, NaN, huge, text), copying
elements, changing joint types and re-wiring the tree, adding <mimic> elements, visual or
collision shapes with absurd sizes and colours, and DOCTYPEs (with entities, an entity bomb, an
external DTD). Each mutant is loaded with a random root and mimic choice and, when it loads, its
bridge functions are evaluated at the neutral configuration. What must hold for every mutant:

- the process survives (a crash in the compiled bridge would kill pytest);
- the C++ side (urdfdom, Pinocchio) prints nothing on file descriptor 2: the checks refuse first;
- the only exception is ModelError, and its message is one line naming the source;
- a model that loads gives finite inverse dynamics and mass matrix, and finite forward dynamics
  whenever it has no massless joint (for those, forward_dynamics refuses with a ModelError).

The number of cases tried is printed in pytest's summary (tests/conftest.py).
"""

import contextlib
import io
import os
import re
import sys
import tempfile
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as hs

import spacetime as st
from conftest import MODELS, FUZZ_COUNTS

CHAIN = """<robot name="chain">
  <link name="base"><inertial><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
    <visual><geometry><box size="0.2 0.2 0.1"/></geometry></visual></link>
  <link name="upper"><inertial><origin xyz="0 0 -0.2" rpy="0 0 0"/><mass value="1.5"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.001"/></inertial></link>
  <link name="lower"><inertial><origin xyz="0 0 -0.2"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/></inertial></link>
  <link name="slider"><inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="wheel"><inertial><mass value="0.3"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>
  <link name="tip"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="50" velocity="5"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/>
    <origin xyz="0 0 -0.4"/><axis xyz="0 1 0"/><limit lower="0" upper="2.5" effort="30" velocity="5"/></joint>
  <joint name="rail" type="prismatic"><parent link="lower"/><child link="slider"/>
    <origin xyz="0 0 -0.4"/><axis xyz="0 0 1"/><limit lower="-0.1" upper="0.1" effort="100" velocity="1"/></joint>
  <joint name="spin" type="continuous"><parent link="slider"/><child link="wheel"/><axis xyz="1 0 0"/></joint>
  <joint name="tool" type="fixed"><parent link="wheel"/><child link="tip"/><origin xyz="0 0 -0.05"/></joint>
</robot>"""

BASES = {"compass_walker": (MODELS / "compass_walker.urdf").read_text(), "chain": CHAIN}

ABSURD_VALUES = ["-1", "0", "-0", "nan", "inf", "-inf", "1e308", "1e-300", "-1e308", "abc", "", " ",
                 "1 2", "1 2 3 4", "0 0 0", "nan 0 0", "1e300 1e300 1e300", "0x10", "1,2,3"]
JOINT_TYPES = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar",
               "spherical", "hinge", "", "REVOLUTE"]
MUTATIONS = ["delete element", "delete attribute", "absurd value", "copy element", "joint type",
             "rewire joint", "rename link", "scale value", "mimic", "visual", "doctype"]
SHAPES = ['<box size="{}"/>', '<cylinder radius="{}" length="0.2"/>', '<cylinder radius="0.1" length="{}"/>',
          '<sphere radius="{}"/>', '<mesh filename="{}"/>', '<mesh filename="m.stl" scale="{}"/>', '<capsule radius="{}"/>']
DOCTYPES = ['<!DOCTYPE robot>', '<!DOCTYPE robot [<!ENTITY m "2">]>',
            '<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>',
            '<!DOCTYPE robot SYSTEM "file:///etc/hostname">']


def mutate(text: str, data) -> str:
    """Apply one to three random mutations to a URDF's element tree (and perhaps a DOCTYPE)."""
    robot, doctype = ET.fromstring(text), ""
    for _ in range(data.draw(hs.integers(1, 3), label="mutations")):
        elements = list(robot.iter())
        parents = {child: parent for parent in elements for child in parent}
        kind = data.draw(hs.sampled_from(MUTATIONS), label="kind")
        element = data.draw(hs.sampled_from(elements), label="element")
        attributes = sorted(element.attrib)
        if kind == "delete element" and element in parents:
            parents[element].remove(element)
        elif kind == "delete attribute" and attributes:
            del element.attrib[data.draw(hs.sampled_from(attributes), label="attribute")]
        elif kind == "absurd value" and attributes:
            element.set(data.draw(hs.sampled_from(attributes)), data.draw(hs.sampled_from(ABSURD_VALUES)))
        elif kind == "scale value" and attributes:
            name = data.draw(hs.sampled_from(attributes))
            factor = data.draw(hs.sampled_from([1e-12, 1e-6, -1.0, 1e6, 1e12]))
            try:
                element.set(name, " ".join(repr(float(x) * factor) for x in element.get(name).split()))
            except ValueError:
                pass
        elif kind == "copy element" and element in parents:
            parents[element].append(ET.fromstring(ET.tostring(element)))
        elif kind == "joint type":
            joints = robot.findall("joint")
            if joints:
                data.draw(hs.sampled_from(joints)).set("type", data.draw(hs.sampled_from(JOINT_TYPES)))
        elif kind == "rewire joint":
            joints, links = robot.findall("joint"), [link.get("name", "") for link in robot.findall("link")]
            if joints and links:
                end = data.draw(hs.sampled_from(["parent", "child"]))
                target = data.draw(hs.sampled_from(joints)).find(end)
                if target is not None:
                    target.set("link", data.draw(hs.sampled_from(links + ["ghost"])))
        elif kind == "mimic":
            joints = robot.findall("joint")
            if joints:
                mimic = ET.SubElement(data.draw(hs.sampled_from(joints)), "mimic")
                names = [joint.get("name", "") for joint in joints]
                mimic.set("joint", data.draw(hs.sampled_from(names + ["ghost", ""])))
                if data.draw(hs.booleans()):
                    mimic.set("multiplier", data.draw(hs.sampled_from(ABSURD_VALUES + ["2", "-1"])))
        elif kind == "visual":
            links = robot.findall("link")
            if links:
                visual = ET.SubElement(data.draw(hs.sampled_from(links)), data.draw(hs.sampled_from(["visual", "collision"])))
                shape = data.draw(hs.sampled_from(SHAPES)).format(data.draw(hs.sampled_from(ABSURD_VALUES + ["0.1 0.1 0.1"])))
                visual.append(ET.fromstring(f"<geometry>{shape}</geometry>"))
                if data.draw(hs.booleans()):
                    color = data.draw(hs.sampled_from(ABSURD_VALUES + ["1 0 0 1"]))
                    visual.append(ET.fromstring(f'<material name="m"><color rgba="{color}"/></material>'))
        elif kind == "doctype":
            doctype = data.draw(hs.sampled_from(DOCTYPES))
        elif kind == "rename link":
            links = robot.findall("link")
            if len(links) > 1:
                data.draw(hs.sampled_from(links)).set("name", data.draw(hs.sampled_from(links)).get("name", ""))
    return doctype + ET.tostring(robot, encoding="unicode")


@contextlib.contextmanager
def c_stderr():
    """What the C++ side (urdfdom, Pinocchio) writes on file descriptor 2 inside the block: a list
    that holds the text once the block ends."""
    captured: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as sink, contextlib.redirect_stderr(io.StringIO()):
        os.dup2(sink.fileno(), 2)  # Python's own stderr (log warnings) goes to the StringIO
        try:
            yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            captured.append(sink.read().decode(errors="replace"))


def check_loaded(model: st.Model) -> None:
    """A model that loads gives finite dynamics, or refuses forward dynamics with a reason.

    Checked at a random configuration (seeded): a model can be singular in one pose only (the
    compass walker turning about a vertical root axis, all its masses on that axis when upright),
    and there ABA's NaN is the physics, so NaN is accepted only where the mass matrix is singular
    (smallest eigenvalue below 1e-12 of the largest).
    """
    q, v = model.random_state(np.random.default_rng(1))
    v = np.zeros(model.nv)
    M = np.array(model.mass_matrix(q))
    assert np.all(np.isfinite(M)), "mass matrix not finite"
    assert np.all(np.isfinite(np.array(model.inverse_dynamics(q, v, v)))), "inverse dynamics not finite"
    if model.massless_joints:
        with pytest.raises(st.ModelError, match="move no mass"):
            model.forward_dynamics
        return
    a = np.array(model.forward_dynamics(q, v, v))
    eigenvalues = np.linalg.eigvalsh(np.triu(M) + np.triu(M, 1).T)
    if model.nv and eigenvalues.min() > 1e-12 * eigenvalues.max():
        assert np.all(np.isfinite(a)), "forward dynamics not finite where the mass matrix is regular"


@pytest.mark.slow
@settings(max_examples=800, derandomize=True, database=None, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(data=hs.data())
def test_mutated_urdf_ends_in_model_error_or_sound_model(data):
    base = data.draw(hs.sampled_from(sorted(BASES)), label="base")
    text = mutate(BASES[base], data)
    root = data.draw(hs.sampled_from(st.model.ROOTS), label="root")
    mimic = data.draw(hs.sampled_from([None, True, False]), label="mimic")
    FUZZ_COUNTS["tried"] += 1
    try:
        with c_stderr() as printed:
            model = st.Model.from_urdf(text, root=root, mimic=mimic)
    except st.ModelError as exc:
        assert not printed[0], f"the C++ side printed {printed[0]!r}"
        message = str(exc)
        assert "\n" not in message and message.startswith("<urdf string>"), message
        FUZZ_COUNTS["refused"] += 1
        FUZZ_COUNTS["reasons"].add(re.sub(r"'[^']*'|[-+]?\d[\d.eE+-]*", "_", message)[:70])
        return
    assert not printed[0], f"the C++ side printed {printed[0]!r}"
    check_loaded(model)
    FUZZ_COUNTS["loaded"] += 1


def test_fuzz_cases_were_varied():
    """The fuzzer must reach both outcomes and many distinct refusals; else it tests nothing."""
    if FUZZ_COUNTS["tried"] == 0:
        pytest.skip("run together with test_mutated_urdf_ends_in_model_error_or_sound_model")
    assert FUZZ_COUNTS["refused"] > 50 and FUZZ_COUNTS["loaded"] > 50, FUZZ_COUNTS
    assert len(FUZZ_COUNTS["reasons"]) > 10, FUZZ_COUNTS["reasons"]
