"""One view of a URDF file: what the checker accepts is what Pinocchio builds, and nothing else.

- DTDs are refused: Python's XML parser expands internal entities that urdfdom (TinyXML2) does
  not, so with a DTD the checks and Pinocchio would read two different robots (and an entity
  bomb or an external entity never gets expanded).
- Visual and collision geometry is checked (one shape, finite positive sizes, a mesh file name,
  colours of four numbers in [0, 1]) so that urdfdom never prints its C++ error lines: the only
  output of a refused file is the ModelError, checked on file descriptor 2.
- Mimic joints are followed on request (`mimic=True`), with dynamics checked against the
  closed-form Lagrangian of a two-link chain whose second joint turns twice as fast as the
  first; by default they stay independent, with a warning that names them.
- A chain of hundreds of links is refused with its memory estimate before Pinocchio allocates
  its data (which holds nv x nv x nv tensors).
"""

import math

import numpy as np
import pytest

import spacetime as st
from spacetime import limits
from spacetime.model.model import numeric_forward_dynamics
from test_fuzz_urdf import c_stderr

LINK = ('<link name="{n}"><inertial><origin xyz="0 0 {z}"/><mass value="{m}"/>'
        '<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial>{visual}</link>')


def robot(visual: str = "", doctype: str = "", mass: str = "1") -> str:
    return (f'{doctype}<robot name="r">{LINK.format(n="a", z=0, m=mass, i=1, visual=visual)}</robot>')


def load_quietly(text: str, **options):
    """Model.from_urdf, asserting that the C++ side printed nothing whatever the outcome."""
    try:
        with c_stderr() as printed:
            return st.Model.from_urdf(text, **options)
    finally:
        assert not printed[0], f"the C++ side printed {printed[0]!r}"


# --- DTDs -------------------------------------------------------------------------------------------
BOMB = ('<!DOCTYPE robot [<!ENTITY a "1111111111"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
        '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;"><!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">]>')


@pytest.mark.parametrize("doctype, mass", [
    ('<!DOCTYPE robot [<!ENTITY m "2">]>', "&m;"),  # Python would read 2 kg, urdfdom the text "&m;"
    ("<!DOCTYPE robot>", "1"),
    (BOMB, "&d;"),
    ('<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/hostname">]>', "&x;"),
    ('<!DOCTYPE robot SYSTEM "robot.dtd">', "1"),
])
def test_dtds_and_entities_are_refused_in_one_line(doctype, mass):
    with pytest.raises(st.ModelError, match=r"^<urdf string>: line 1 has an? <!(DOCTYPE|ENTITY)> declaration; "
                                            r"URDF files must not declare a DTD") as refused:
        load_quietly(robot(doctype=doctype, mass=mass))
    assert "\n" not in str(refused.value)


# --- visual and collision geometry --------------------------------------------------------------------
@pytest.mark.parametrize("visual, message", [
    ('<visual><geometry><box size="nan 1 1"/></geometry></visual>', "is not three finite numbers"),
    ('<visual><geometry><box size="abc"/></geometry></visual>', "is not three numbers"),
    ('<collision><geometry><box size="1 1"/></geometry></collision>', "is not three finite numbers"),
    ('<visual><geometry><box size="1 -1 1"/></geometry></visual>', "needs three positive lengths"),
    ('<visual><geometry><cylinder radius="abc" length="1"/></geometry></visual>', "is not a number"),
    ('<visual><geometry><cylinder radius="1"/></geometry></visual>', "<cylinder> has no length"),
    ('<visual><geometry><sphere radius="-1"/></geometry></visual>', "must be positive"),
    ('<visual><geometry><sphere radius="nan"/></geometry></visual>', "is not finite"),
    ('<visual><geometry><sphere radius="1e300"/></geometry></visual>', "beyond 1e\\+09"),
    ('<visual><geometry><mesh/></geometry></visual>', "<mesh> needs a filename"),
    ('<visual><geometry><mesh filename="x.stl" scale="a b c"/></geometry></visual>', "is not three numbers"),
    ('<visual><geometry><capsule radius="1" length="1"/></geometry></visual>', "found <capsule>"),
    ('<visual><geometry></geometry></visual>', "found nothing"),
    ('<visual></visual>', "no <geometry>"),
    ('<visual><origin xyz="nan 0 0"/><geometry><box size="1 1 1"/></geometry></visual>', "not three finite"),
    ('<visual><geometry><box size="1 1 1"/></geometry><material/></visual>', "<material> has no name"),
    ('<visual><geometry><box size="1 1 1"/></geometry><material name="m"><color rgba="x"/></material></visual>',
     "is not four numbers from 0 to 1"),
    ('<visual><geometry><box size="1 1 1"/></geometry><material name="m"><color rgba="2 0 0 1"/></material></visual>',
     "is not four numbers from 0 to 1"),
])
def test_bad_geometry_is_refused_before_urdfdom_prints(visual, message):
    """Each of these loaded on main while urdfdom printed `Error: ...` lines on stderr."""
    with pytest.raises(st.ModelError, match=r"^<urdf string>: link 'a' <(visual|collision)>: .*" + message):
        load_quietly(robot(visual))


def test_good_geometry_loads_silently():
    visual = ('<visual><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.1" length="0.5"/></geometry>'
              '<material name=""><color rgba="0.1 0.2 0.3 1"/></material></visual>'
              '<collision><geometry><mesh filename="package://x/y.stl" scale="1 1 -1"/></geometry></collision>')
    assert load_quietly(robot(visual)).nv == 0


@pytest.mark.parametrize("body, message", [
    ('<robot>' + LINK.format(n="a", z=0, m=1, i=1, visual="") + '</robot>', "<robot> has no name"),
    (robot().replace("</robot>", '<material name="m"/></robot>'), "material 'm' defines no <color"),
    (robot().replace("</robot>", '<material name="m"><color rgba="1 0 0 1"/></material>' * 2 + "</robot>"),
     "material 'm' is declared twice"),
    (robot().replace("</robot>", LINK.format(n="b", z=0, m=1, i=1, visual="") + '<joint name="j" type="revolute">'
                     '<parent link="a"/><child link="b"/><axis xyz="0 1 0"/></joint></robot>'),
     "a revolute joint needs <limit"),
    (robot().replace("</robot>", LINK.format(n="b", z=0, m=1, i=1, visual="") + '<joint name="j" type="prismatic">'
                     '<parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="0" upper="1" '
                     'velocity="1"/></joint></robot>'),
     "<limit> has no effort"),
    (robot(mass="1e308"), "beyond 1e\\+09"),
])
def test_what_urdfdom_rejects_is_refused_first(body, message):
    with pytest.raises(st.ModelError, match=message):
        load_quietly(body)


# --- mimic joints -----------------------------------------------------------------------------------
MULTIPLIER, OFFSET, L1, C2, M2, I1, I2, G = 2.0, 0.1, 0.5, 0.3, 1.5, 0.1, 0.05, 9.81


def mimic_chain(mimic: str = f'<mimic joint="j1" multiplier="{MULTIPLIER}" offset="{OFFSET}"/>',
                j2_type: str = "revolute") -> str:
    """Link a turns about y at the origin (its centre of mass on the axis); link b hangs L1 below
    it on joint j2, which mimics j1, its centre of mass C2 further along its own axis."""
    limit = '<limit lower="-3" upper="3" effort="10" velocity="10"/>'
    return ('<robot name="mimic"><link name="base"/>' + LINK.format(n="a", z=0, m=1, i=I1, visual="")
            + LINK.format(n="b", z=-C2, m=M2, i=I2, visual="")
            + f'<joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 1 0"/>{limit}</joint>'
            + f'<joint name="j2" type="{j2_type}"><parent link="a"/><child link="b"/><origin xyz="0 0 -{L1}"/>'
            + f'<axis xyz="0 1 0"/>{limit if j2_type != "continuous" else ""}{mimic}</joint></robot>')


def closed_form(theta: float, rate: float, tau: float) -> tuple[float, float, float]:
    """Mass matrix, h and acceleration of the chain with j2 = MULTIPLIER j1 + OFFSET, by Lagrange.

    b's angle is phi = theta + (MULTIPLIER theta + OFFSET) = 3 theta + 0.1 from the vertical; its
    centre of mass is at -L1 (sin, cos)(theta) - C2 (sin, cos)(phi) in (x, z). With k = 1 + MULTIPLIER:
    M = I1 + k^2 I2 + M2 (L1^2 + k^2 C2^2 + 2 k L1 C2 cos(phi - theta)),
    V = -M2 G (L1 cos theta + C2 cos phi), and M a + M'/2 rate^2 + V' = tau.
    """
    k = 1 + MULTIPLIER
    phi = k * theta + OFFSET
    M = I1 + k**2 * I2 + M2 * (L1**2 + k**2 * C2**2 + 2 * k * L1 * C2 * math.cos(phi - theta))
    dM = -M2 * 2 * k * L1 * C2 * math.sin(phi - theta) * (k - 1)
    dV = M2 * G * (L1 * math.sin(theta) + C2 * k * math.sin(phi))
    h = dM / 2 * rate**2 + dV
    return M, h, (tau - h) / M


def test_followed_mimic_joint_has_the_closed_form_dynamics():
    """Tolerance 1e-12 relative: the same quantities by two exact routes, rounding only."""
    model = load_quietly(mimic_chain(), mimic=True)
    assert (model.nq, model.nv, model.mimic_joints) == (1, 1, ["j2"])
    for theta, rate, tau in [(0.3, 0.5, 1.0), (-1.2, 2.0, -0.4), (2.5, -3.0, 0.0)]:
        M, h, a = closed_form(theta, rate, tau)
        q, v = np.array([theta]), np.array([rate])
        assert float(model.mass_matrix(q)) == pytest.approx(M, rel=1e-12)
        assert float(model.nonlinear_effects(q, v)) == pytest.approx(h, rel=1e-12, abs=1e-12)
        assert float(model.forward_dynamics(q, v, [tau])) == pytest.approx(a, rel=1e-12, abs=1e-12)
        assert float(model.inverse_dynamics(q, v, [a])) == pytest.approx(tau, rel=1e-12, abs=1e-12)
        data = model.pinocchio.createData()  # the numeric path of simulate and the discretisation error
        assert numeric_forward_dynamics(model.pinocchio, data, q, v, np.array([tau]))[0] == pytest.approx(a, rel=1e-12)


def test_mimic_joints_by_default_are_independent_and_named(caplog):
    """On main the mimic was dropped without a word; now the warning names the joint and the fix."""
    model = st.Model.from_urdf(mimic_chain())
    assert (model.nq, model.nv, model.mimic_joints) == (2, 2, [])
    assert "mimic joints made independent degrees of freedom: j2 (mimics j1); load with mimic=True" in caplog.text


def test_panda_finger_follows_its_twin():
    """example-robot-data's panda has one mimic finger: followed, it loses one degree of freedom."""
    free, followed = st.Model.from_robot("panda", root="fixed", mimic=False), st.Model.from_robot("panda", root="fixed", mimic=True)
    assert (free.nv, followed.nv, followed.mimic_joints) == (9, 8, ["panda_finger_joint2"])


@pytest.mark.parametrize("text, message", [
    (mimic_chain('<mimic joint="ghost"/>'), "j2'?: <mimic joint='ghost'> must name another joint of the robot; joints: j1"),
    (mimic_chain('<mimic joint="j2"/>'), "must name another joint"),
    (mimic_chain('<mimic/>'), "<mimic> names no joint"),
    (mimic_chain('<mimic joint="j1" multiplier="nan"/>'), "multiplier='nan'> is not finite"),
    (mimic_chain('<mimic joint="j1"/>', j2_type="continuous"), "joint 'j2' is continuous; mimic joints and the joints "
                                                                "they follow must be revolute or prismatic"),
])
def test_mimic_joints_that_cannot_be_followed_are_refused(text, message):
    with pytest.raises(st.ModelError, match=message):
        load_quietly(text, mimic=True)


def test_a_mimic_of_a_mimic_is_refused_with_the_fix():
    text = mimic_chain().replace("</robot>", LINK.format(n="c", z=0, m=1, i=0.1, visual="")
                                 + '<joint name="j3" type="revolute"><parent link="b"/><child link="c"/>'
                                 '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
                                 '<mimic joint="j2"/></joint></robot>')
    with pytest.raises(st.ModelError, match="joint 'j3' mimics 'j2', which mimics 'j1'.*make 'j3' mimic 'j1'"):
        load_quietly(text, mimic=True)


# --- huge chains ----------------------------------------------------------------------------------------
def chain(links: int) -> str:
    body = ['<link name="l0"/>']
    for i in range(1, links + 1):
        body.append(LINK.format(n=f"l{i}", z=-0.1, m=1, i=0.01, visual=""))
        body.append(f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
                    '<origin xyz="0 0 -0.2"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')
    return '<robot name="chain">' + "".join(body) + "</robot>"


@pytest.mark.parametrize("links", [500, 3000])
def test_huge_chain_is_refused_with_its_memory_estimate(links):
    """The estimate grows as nv^3 (Pinocchio's data and the bridge's symbolic functions); a
    500-link chain exhausted memory on main. The refusal must come before any allocation."""
    estimate = (limits.BYTES_PER_NV3_DATA + limits.BYTES_PER_NV3_FUNCTION) * links**3
    available = limits.available_memory()
    if available is None or available > estimate:
        pytest.skip(f"this machine has {available} bytes available, more than the estimate {estimate}")
    with pytest.raises(st.ModelError, match=rf"^<urdf string>: a model with nv = {links} .* needs about [\d.]+ GB of "
                                            rf"memory and the machine has [\d.]+ GB available; .*SPACETIME_NO_LIMITS=1"):
        st.Model.from_urdf(chain(links))


def test_moderate_chain_loads():
    assert st.Model.from_urdf(chain(30)).nv == 30


def test_followed_mimic_survives_results_and_transcriptions():
    """A results folder rebuilds the model as it was loaded (followed mimic: nv = 1), and multiple
    shooting (which integrates forward dynamics) gives the closed-form accelerations at its nodes."""
    import casadi

    from spacetime.io.models import from_records, model_record
    from spacetime.transcriptions import Guess

    model = load_quietly(mimic_chain(), mimic=True)
    assert from_records(model_record(model), None, "test").nv == 1
    assert from_records(model_record(st.Model.from_urdf(mimic_chain(), mimic=False)), None, "test").nv == 2
    problem = st.Problem(model=model, transcription=st.transcriptions.MultipleShooting(nodes=5), objectives=[st.objectives.TorqueSquared()])
    nlp, nodes = problem.build(Guess(q=np.linspace(-0.4, 0.8, 5)[None, :], dt=0.1))
    q, v, tau, a = (np.array(x).ravel() for x in casadi.Function("at", [nlp.x], [nodes.q, nodes.v, nodes.tau, nodes.a])(nlp.x0))
    expected = [closed_form(*state)[2] for state in zip(q, v, tau)]
    np.testing.assert_allclose(a, expected, rtol=1e-12, atol=1e-12)
