"""The Transcription base and its registry: what every registered scheme declares and gives
(generic over the registry, so a new scheme is covered), `register_transcription`, and problem files
finding a transcription as they find a module (registered, an installed entry point, an allowed
"package.module:Class")."""

import dataclasses
import textwrap

import casadi
import numpy as np
import pytest

import spacetime as st
from conftest import EXAMPLES
from spacetime.transcriptions import TRANSCRIPTIONS, register_transcription

SCHEMES = sorted(TRANSCRIPTIONS)
SLIDER = EXAMPLES / "extension" / "slider.urdf"  # a 1 kg cart on a rail: small, fast problems


def small(cls):
    """A small instance of a registered scheme (its defaults, fewer nodes where it allows)."""
    return cls(nodes=9) if cls.name != "b-spline" else cls(nodes=9, control_points=8)


@pytest.mark.parametrize("name", SCHEMES)
def test_every_scheme_declares_its_capabilities(name):
    """Declared class attributes, not hooks found by getattr: a name (its registry key), an
    order, and booleans for MX, contacts and the Lie group; a frozen dataclass with `nodes`."""
    cls = TRANSCRIPTIONS[name]
    assert issubclass(cls, st.transcriptions.Transcription) and dataclasses.is_dataclass(cls)
    assert cls.name == name
    assert isinstance(cls.order, int) and cls.order >= 1
    for flag in ("mx_ready", "supports_contacts", "lie_group"):
        assert isinstance(getattr(cls, flag), bool), flag
    assert "nodes" in {field.name for field in dataclasses.fields(cls)}
    with pytest.raises(dataclasses.FrozenInstanceError):
        small(cls).nodes = 3


@pytest.mark.parametrize("name", SCHEMES)
def test_the_default_hooks_describe_one_grid(name):
    """fractions, dynamics nodes, intervals and quadrature agree with each other: instants from 0
    to 1, increasing; intervals chaining every node from the first to the last; quadrature
    weights (fractions of the duration) at the dynamics nodes that integrate 1 and t over the
    phase exactly (the trapezoidal rule and Simpson's both do), except the finite differences',
    which weigh each interior node dt (the seed's sum, which leaves out the two end nodes)."""
    scheme = small(TRANSCRIPTIONS[name])
    t = scheme.fractions()
    assert t[0] == 0.0 and t[-1] == 1.0 and np.all(np.diff(t) > 0)
    intervals = scheme.intervals()
    assert intervals[0][0] == 0 and intervals[-1][-1] == t.size - 1
    assert all(a[-1] == b[0] for a, b in zip(intervals, intervals[1:]))
    assert all(list(nodes) == list(range(nodes[0], nodes[-1] + 1)) for nodes in intervals)
    dynamics = list(scheme.dynamics_nodes())
    weights = scheme.quadrature()
    assert weights.shape == (len(dynamics),) and np.all(weights > 0)
    if name == "finite-differences":
        np.testing.assert_allclose(weights, 1 / (t.size - 1), rtol=1e-15)
        assert dynamics == list(range(1, t.size - 1))
    else:
        assert weights.sum() == pytest.approx(1.0, abs=1e-15)
        assert weights @ t[dynamics] == pytest.approx(0.5, abs=1e-15)


def test_quadratures_are_exact_where_their_rules_are():
    """Nodes.integral with each scheme's weights on an uneven mesh, against closed forms:
    Simpson's rule integrates t^3 exactly (T^4 / 4), the trapezoidal rule t exactly (T^2 / 2) and
    t^2 with its known error, sum over the intervals of h^3 / 6. Tolerance: round-off."""
    mesh = (0.0, 0.15, 0.5, 0.6, 1.0)
    T = 2.0
    simpson = st.transcriptions.HermiteSimpson(5, mesh=mesh)
    trapezoidal = st.transcriptions.Trapezoidal(5, mesh=mesh)
    for scheme, power, exact in ((simpson, 3, T**4 / 4), (trapezoidal, 1, T**2 / 2)):
        t = scheme.fractions() * T
        nodes = scheme.assemble(*(casadi.DM.zeros(1, t.size),) * 4, casadi.DM(T / (t.size - 1)))
        assert float(nodes.integral(casadi.DM(t**power).T)) == pytest.approx(exact, rel=1e-14)
    h = np.diff(np.asarray(mesh)) * T  # the trapezoidal rule's error on t^2: sum h^3 / 6, the closed form
    t = trapezoidal.fractions() * T
    nodes = trapezoidal.assemble(*(casadi.DM.zeros(1, t.size),) * 4, casadi.DM(T / (t.size - 1)))
    assert float(nodes.integral(casadi.DM(t**2).T)) == pytest.approx(T**3 / 3 + np.sum(h**3) / 6, rel=1e-14)


@pytest.mark.parametrize("name", [n for n in SCHEMES if not TRANSCRIPTIONS[n].lie_group])
def test_a_free_flyer_is_refused_by_every_scheme_without_the_lie_group(name):
    """nq != nv: one ProblemError naming the scheme (finite differences and the B-spline ended in
    a CasADi shape error before)."""
    model = st.Model.from_urdf(st.model.compass_walker_urdf(), root="free-flyer")
    scheme = small(TRANSCRIPTIONS[name])
    problem = st.Problem(model=model, transcription=scheme, objectives=[st.objectives.TorqueSquared()])
    guess = st.Guess(q=np.tile(model.neutral()[:, None], (1, scheme.fractions().size)), dt=0.1)
    with pytest.raises(st.ProblemError, match=rf"^{name}: the model has nq = 8 .* and nv = 7 .*needs q. = v"):
        problem.build(guess)


def test_contacts_need_a_scheme_that_declares_them(monkeypatch):
    """A scheme declaring supports_contacts = False (multiple shooting, or one of the user's) is
    refused with contacts, and the message lists the registered schemes that take them."""
    @dataclasses.dataclass(frozen=True)
    class Controls(st.transcriptions.Trapezoidal):
        name = "controls"
        supports_contacts = False

    model = st.Model.from_urdf(st.model.compass_walker_urdf(), root="planar-xz")
    foot = "stance_foot"
    for scheme in (Controls(5), st.transcriptions.MultipleShooting(5)):
        with pytest.raises(st.ProblemError, match=r"contacts need a transcription with inverse dynamics \(b-spline, "
                                                  rf"finite-differences, hermite-simpson, trapezoidal\), not {scheme.name}"):
            st.Problem(model=model, transcription=scheme, contacts=[st.Contact(foot)],
                       objectives=[st.objectives.TorqueSquared()])


def test_a_problem_refuses_what_is_not_a_transcription():
    """0.1 found a transcription's hooks by getattr; an object that is not a Transcription is now
    refused where the problem is made, in one line, not deep in the build."""
    model = st.Model.from_urdf(SLIDER, root="fixed")
    with pytest.raises(st.ProblemError, match=r"^problem: 'trapezoidal' is not a transcription \(a subclass of "
                                              r"spacetime.transcriptions.Transcription\)$"):
        st.Problem(model=model, transcription="trapezoidal", objectives=[st.objectives.TorqueSquared()])


@pytest.mark.parametrize("make, message", [
    (lambda: type("Plain", (), {"name": "plain"}), r"^'Plain' is not a usable transcription: a transcription is a "
                                                   r"dataclass subclass of spacetime.transcriptions.Transcription "
                                                   r"with a name; known transcriptions: b_spline, finite_differences"),
    (lambda: dataclasses.dataclass(frozen=True)(type("Nameless", (st.transcriptions.Trapezoidal,), {"name": ""})),
     r"^'Nameless' is not a usable transcription"),
    (lambda: st.transcriptions.Trapezoidal(5), r"^'Trapezoidal\(nodes=5, mesh=None\)' is not a usable transcription"),
])
def test_register_transcription_refuses_what_is_not_a_scheme(make, message):
    with pytest.raises(st.ProblemError, match=message):
        register_transcription(make())
    assert sorted(TRANSCRIPTIONS) == SCHEMES


def test_a_registered_scheme_is_named_in_problem_files(tmp_path):
    """`register_transcription` (also `st.register_transcription`) makes a scheme a file's
    `[transcription] name`, with its own parameters checked as the built-ins' are."""
    assert st.register_transcription is register_transcription

    @register_transcription
    @dataclasses.dataclass(frozen=True)
    class Coarse(st.transcriptions.Trapezoidal):
        nodes: int = 7
        name = "coarse-trapezoidal"

    try:
        path = _walk_file(tmp_path, 'name = "coarse-trapezoidal"\nnodes = 9')
        loaded = st.load_problem(path, check=False)
        assert type(loaded.problem.transcription) is Coarse and loaded.problem.transcription.nodes == 9
        with pytest.raises(st.ProblemError, match=r"transcription.nodes: must be an integer >= 4, got float 9.5"):
            st.load_problem(_walk_file(tmp_path, 'name = "coarse-trapezoidal"\nnodes = 9.5'), check=False)
    finally:
        TRANSCRIPTIONS.pop("coarse-trapezoidal")


def _walk_file(tmp_path, transcription: str):
    """A small problem file (the cart moved 0.3 m in 1 s, at rest at both ends, least squared force)
    whose [transcription] table is `transcription`."""
    path = tmp_path / "move.toml"
    path.write_text(f"""name = "move"
[model]
urdf = "{SLIDER}"
root = "fixed"
[transcription]
{transcription}
[guess]
name = "linear-configuration"
initial = [0.0]
final = [0.3]
duration = 1.0
[[constraints]]
module = "duration"
lower = 1.0
upper = 1.0
[[constraints]]
module = "fixed_state"
node = "initial"
q = [0.0]
v = [0.0]
[[constraints]]
module = "fixed_state"
node = "final"
q = [0.3]
v = [0.0]
[[objectives]]
module = "torque_squared"
integral = true
""")
    return path


def _user_scheme(tmp_path, monkeypatch, module: str):
    """A module of the user's on sys.path holding a scheme; importing it leaves a marker file."""
    marker = tmp_path / f"{module}.imported"
    (tmp_path / f"{module}.py").write_text(textwrap.dedent(f"""
        import dataclasses, pathlib
        import spacetime as st
        pathlib.Path({str(marker)!r}).write_text("imported")

        @dataclasses.dataclass(frozen=True)
        class Scheme(st.transcriptions.Trapezoidal):
            name = "user-scheme"
        """))
    monkeypatch.syspath_prepend(str(tmp_path))
    return marker


def test_a_module_path_scheme_is_imported_only_when_allowed(tmp_path, monkeypatch):
    """"package.module:Class" as a transcription name: refused, before any import, unless its
    module is allowed (as modules are: `--allow-module`); allowed, it is used."""
    marker = _user_scheme(tmp_path, monkeypatch, "scheme_a")
    path = _walk_file(tmp_path, 'name = "scheme_a:Scheme"\nnodes = 9')
    with pytest.raises(st.ProblemError, match=r"transcription.name: transcription 'scheme_a:Scheme' would import "
                                              r"'scheme_a', and a problem file imports code only when allowed"):
        st.load_problem(path, check=False)
    assert not marker.exists()
    loaded = st.load_problem(path, allow_modules=["scheme_a"], check=False)
    assert type(loaded.problem.transcription).__name__ == "Scheme" and marker.exists()
    with pytest.raises(st.ProblemError, match=r"transcription.name: transcription 'scheme_a:Nothing' cannot be "
                                              r"imported: AttributeError: module 'scheme_a' has no attribute 'Nothing'"):
        st.load_problem(_walk_file(tmp_path, 'name = "scheme_a:Nothing"\nnodes = 9'), allow_modules=["scheme_a"],
                        check=False)
    with pytest.raises(st.ProblemError, match=r"transcription.name: 'scheme_a:pathlib' is not a usable transcription"):
        st.load_problem(_walk_file(tmp_path, 'name = "scheme_a:pathlib"\nnodes = 9'), allow_modules=["scheme_a"],
                        check=False)


def test_an_entry_point_scheme_is_named_without_an_opt_in(tmp_path, monkeypatch):
    """An installed distribution's `spacetime.transcriptions` entry point: usable by its name,
    listed among the known ones, loaded only when a file names it."""
    marker = _user_scheme(tmp_path, monkeypatch, "scheme_b")
    info = tmp_path / "scheme_b_dist-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: scheme-b-dist\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[spacetime.transcriptions]\ninstalled-scheme = scheme_b:Scheme\n")
    with pytest.raises(st.ProblemError, match=r"unknown transcription 'instaled-scheme'; known: .*installed_scheme"):
        st.load_problem(_walk_file(tmp_path, 'name = "instaled-scheme"\nnodes = 9'), check=False)
    assert not marker.exists()
    loaded = st.load_problem(_walk_file(tmp_path, 'name = "installed-scheme"\nnodes = 9'), check=False)
    assert type(loaded.problem.transcription).__name__ == "Scheme" and marker.exists()


def test_the_command_line_takes_a_scheme_of_the_user_s(tmp_path, monkeypatch, capsys):
    """`spacetime solve --transcription package.module:Class --allow-module package`; without the
    opt-in, one error line and exit 2. Solved (the user's scheme is the trapezoidal rule), the
    cart's least squared-force move is the closed form's cubic: force 6 m D / T^2 (1 - 2 t / T),
    1.8 N at the start, and cost 12 m^2 D^2 / T^3."""
    from spacetime.cli import main

    _user_scheme(tmp_path, monkeypatch, "scheme_c")
    out = tmp_path / "no"
    problem = _walk_file(tmp_path, 'name = "trapezoidal"\nnodes = 41')
    assert main(["solve", str(problem), "--transcription", "scheme_c:Scheme", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "transcription.name (override): transcription 'scheme_c:Scheme' would import" in err
    assert not out.exists()
    code = main(["solve", str(problem), "--transcription", "scheme_c:Scheme", "--quiet",
                 "--no-report", "--allow-module", "scheme_c", "--out", str(tmp_path / "yes")])
    results = st.load_results(tmp_path / "yes")
    assert code == 0 and results["nodes"] == 41
    assert results["problem_file"]["transcription"]["name"] == "scheme_c:Scheme"
    # 40 intervals: measured 0.041 N (at the end nodes, where the discrete optimum differs at O(h))
    # and 0.25 % of the cost 12 D^2 / T^3 = 1.08 N^2 s
    np.testing.assert_allclose(results.tau[:, 0], 1.8 * (1 - 2 * results.t), atol=0.06)
    assert results["objective"] == pytest.approx(1.08, rel=5e-3)
