"""The fast paths compute what the plain path computes: MX assembly, reused solvers, compiled code.

The reference for each is the path it replaces, run in the same test: the SX-assembled NLP (the
original construction, every operation inlined), a solver built from nothing, CasADi's virtual
machine. Compiled C evaluates the same operations in the same order (gcc without fast-math), so
compiled and plain agree to a few rounding errors; the tolerances say how many. No timings here:
speed is measured in benchmarks/.
"""

import importlib
import json
import math
import subprocess
import sys
import textwrap

import casadi
import numpy as np
import pytest

import spacetime as st
from spacetime.nlp import codegen
from spacetime.model import model as model_module
from spacetime.nlp.nlp import NLP

from conftest import subprocess_environment

ipopt_module = importlib.import_module("spacetime.solvers.ipopt")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private, empty compiled-code cache for the test."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("SPACETIME_CACHE", str(folder))
    return folder


@pytest.fixture
def fresh_solvers(monkeypatch):
    """No solver or derivative from earlier tests."""
    monkeypatch.setattr(ipopt_module, "CACHE", ipopt_module.SolverCache())
    return ipopt_module.CACHE


def downhill_walk(transcription):
    """problems/downhill-walk.toml's problem."""
    return st.Problem(
        system=st.walking.Walker.compass(slope=0.0525), transcription=transcription, name="downhill-walk",
        constraints=[st.constraints.JointRange("root_joint", -math.pi / 2, math.pi / 2),
                     st.constraints.JointRange("hip_joint", -math.pi / 2, math.pi / 2),
                     st.constraints.Duration(0.1, 1.0), st.constraints.Periodicity("heel_strike"), st.walking.HeelStrike(0.05),
                     st.walking.SwingFootClearance()],
        objectives=[st.objectives.TorqueSquared()])


def guess(problem):
    return st.walking.linear_walker_guess(problem, math.radians(30), math.radians(90))


def lagrangian_derivatives(nlp: NLP):
    """x, lambda -> (f, g, dg/dx, Hessian of f + lambda.g), by CasADi's symbolic derivatives."""
    x, f, g = nlp.x, nlp.f, nlp.g
    lam = nlp.symbols.sym("lam", g.numel())
    hessian, _ = casadi.hessian(f + casadi.dot(lam, g), x)
    return casadi.Function("derivatives", [x, lam], [f, g, casadi.jacobian(g, x), hessian])


@pytest.mark.parametrize("transcription", [st.transcriptions.Trapezoidal(12), st.transcriptions.FiniteDifferences(12), st.transcriptions.HermiteSimpson(7)],
                         ids=lambda t: t.name)
def test_mx_assembly_is_the_sx_nlp(transcription):
    """The built-in transcription and modules are MX-ready, so problems build with MX by default;
    the NLP is the one the SX construction gives: same variables, bounds, guess and constraint
    blocks, and f, g, the constraint Jacobian and the Lagrangian's Hessian equal at a random point
    to 1e-12 relative (the same operations, summed in another order)."""
    problem = downhill_walk(transcription)
    assert problem.symbols() is casadi.MX
    built = {symbols: problem.build(guess(problem), symbols)[0] for symbols in (casadi.SX, casadi.MX)}
    sx, mx = built[casadi.SX], built[casadi.MX]
    for a, b in ((sx.lbx, mx.lbx), (sx.ubx, mx.ubx), (sx.x0, mx.x0), (sx.lbg, mx.lbg), (sx.ubg, mx.ubg)):
        np.testing.assert_array_equal(a, b)
    assert sx.blocks == mx.blocks
    rng = np.random.default_rng(3)
    x = sx.x0 + 0.05 * rng.standard_normal(sx.x0.size)
    lam = rng.standard_normal(sx.lbg.size)
    for a, b in zip(lagrangian_derivatives(sx)(x, lam), lagrangian_derivatives(mx)(x, lam)):
        a, b = np.array(casadi.densify(a)), np.array(casadi.densify(b))
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(a).max()))


def test_a_module_that_is_not_mx_ready_gets_sx(fresh_solvers):
    """Old modules (written for SX, `mx_ready` not set) keep working: the problem is built with SX."""

    class OldTorqueSquared(st.objectives.TorqueSquared):
        mx_ready = False

        def add(self, problem, nodes, nlp):
            nlp.minimize(self.name, casadi.SX(0) + casadi.sumsqr(nodes.tau))  # SX only

    problem = st.Problem(system=st.walking.Walker.compass(), transcription=st.transcriptions.Trapezoidal(10),
                         constraints=[st.constraints.Duration(0.5, 0.5)], objectives=[OldTorqueSquared()])
    assert problem.symbols() is casadi.SX
    nlp, _ = problem.build(guess(problem))
    assert isinstance(nlp.x, casadi.SX)


def test_an_expression_of_the_other_symbol_type_is_refused():
    nlp = NLP(symbols=casadi.SX)
    with pytest.raises(TypeError, match="my_module: a casadi.MX expression in an NLP of casadi.SX symbols"):
        nlp.constrain("my_module", casadi.MX.sym("x"))


def test_a_repeated_structure_reuses_its_derivatives(fresh_solvers):
    """A second solve of the same problem and another IPOPT option set share the derivative
    functions of the first (one entry), with one solver per option set; and they give the numbers a
    solver built from nothing gives (the same IPOPT run: equal iterations, x to 1e-12)."""
    problem = downhill_walk(st.transcriptions.Trapezoidal(20))
    first = st.solve(problem, guess(problem), progress=False, compiled=False)
    again = st.solve(problem, guess(problem), progress=False, compiled=False)
    monotone = st.solve(problem, guess(problem), {"mu_strategy": "monotone"}, progress=False, compiled=False)
    assert len(fresh_solvers.derivatives) == 1 and len(fresh_solvers.solvers) == 2
    for solution, options in ((again, {}), (monotone, {"mu_strategy": "monotone"})):
        ipopt_module.CACHE, kept = ipopt_module.SolverCache(), ipopt_module.CACHE
        try:
            alone = st.solve(problem, guess(problem), options, progress=False, compiled=False)
        finally:
            ipopt_module.CACHE = kept
        assert solution.iterations == alone.iterations
        np.testing.assert_allclose(solution.x, alone.x, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(first.x, again.x)


def test_model_functions_are_shared_by_models_of_the_same_content():
    """Two models from the same URDF build their inverse dynamics once; a change of gravity is a
    new model content and gets its own function (so the Model's promise still holds): at rest,
    the torques scale with gravity (to 1e-12, rounding)."""
    model_module._BUILT.clear()
    urdf = st.model.compass_walker_urdf(st.model.CompassWalkerParameters())
    first, second = (st.Model.from_urdf(urdf, root="revolute-y") for _ in range(2))
    assert first is not second
    first.inverse_dynamics, second.inverse_dynamics
    assert len(model_module._BUILT) == 1
    second.gravity = [0.0, 0.0, -1.62]
    q, v, a = np.array([0.2, -0.4]), np.zeros(2), np.zeros(2)
    assert len(model_module._BUILT) == 1
    moon = np.array(second.inverse_dynamics(q, v, a)).ravel()
    earth = np.array(first.inverse_dynamics(q, v, a)).ravel()
    assert len(model_module._BUILT) == 2
    np.testing.assert_allclose(moon, earth * 1.62 / 9.81, rtol=1e-12)  # static torques scale with g


def test_compiled_function_equals_the_plain_one(cache):
    """The compass walker's inverse dynamics compiled: the same torques as CasADi's virtual machine
    to 1e-13 N m at random states, and the second request loads the library instead of compiling."""
    walker = st.walking.Walker.compass()
    plain = walker.model.inverse_dynamics
    compiled = codegen.compile_function(plain)
    rng = np.random.default_rng(0)
    for _ in range(10):
        q, v, a = rng.uniform(-2, 2, (3, 2))
        np.testing.assert_allclose(np.array(compiled(q, v, a)), np.array(plain(q, v, a)), rtol=0, atol=1e-13)
    libraries = list(cache.glob("*.so"))
    assert len(libraries) == 1
    again = codegen.compile_function(plain)
    assert list(cache.glob("*.so")) == libraries
    np.testing.assert_array_equal(np.array(again(q, v, a)), np.array(compiled(q, v, a)))


def small_function():
    x = casadi.SX.sym("x", 3)
    return casadi.Function("spacetime_test_function", [x], [casadi.sin(x) * x[0] + 2])


def test_a_tampered_library_is_refused_and_rebuilt(cache, caplog):
    """A library whose bytes changed after spacetime built it is never loaded: its hash no longer
    matches the record. `compiled` logs the refusal and rebuilds it; the numbers are right."""
    function = small_function()
    codegen.compile_function(function)
    (library,) = cache.glob("*.so")
    library.chmod(0o700)
    content = bytearray(library.read_bytes())
    content[len(content) // 2] ^= 0xFF
    library.write_bytes(bytes(content))
    entry = codegen.entry_key(function.name(), [function.name()], function.serialize(), codegen.compiler())
    with pytest.raises(st.CompileError, match="do not match the hash recorded when spacetime built it; not loaded"):
        codegen.load_library(cache, function.name(), entry, [function.name()])
    rebuilt = codegen.compile_function(function)
    assert "rebuilding it" in caplog.text
    np.testing.assert_allclose(np.array(rebuilt([1.0, 2.0, 3.0])).ravel(),
                               np.sin([1.0, 2.0, 3.0]) * 1.0 + 2, rtol=1e-15)


def test_a_library_swapped_in_with_a_matching_hash_is_refused(cache):
    """Replacing the library by another valid one and writing its hash into the record is not
    enough: the record is signed with this user's key, which the forger does not have."""
    function = small_function()
    codegen.compile_function(function)
    other = casadi.Function("spacetime_test_function", [casadi.SX.sym("x", 3)], [casadi.DM.ones(3) * 7])
    codegen.compiled("decoy", ["spacetime_test_function"], "decoy", lambda: [other])
    (library,) = cache.glob("spacetime_test_function-*.so")
    (decoy,) = cache.glob("decoy-*.so")
    library.chmod(0o700)
    library.write_bytes(decoy.read_bytes())
    record = library.with_suffix(".json")
    saved = json.loads(record.read_text())
    saved["sha256"] = json.loads(decoy.with_suffix(".json").read_text())["sha256"]
    record.write_text(json.dumps(saved))
    entry = codegen.entry_key(function.name(), [function.name()], function.serialize(), codegen.compiler())
    with pytest.raises(st.CompileError, match="not loaded"):
        codegen.load_library(cache, function.name(), entry, [function.name()])


def test_a_cache_folder_others_can_write_is_refused(cache):
    cache.mkdir(mode=0o700)
    cache.chmod(0o777)
    with pytest.raises(st.CompileError, match=r"cache .*writable by others; choose a private folder with SPACETIME_CACHE"):
        codegen.compile_function(small_function())


def test_a_missing_compiler_is_a_clear_error(cache, monkeypatch, fresh_solvers, caplog):
    """compiled=True says why it cannot compile; compiled=None solves without compiled code."""
    monkeypatch.setenv("CC", "/nonexistent/cc")
    with pytest.raises(st.CompileError, match="compiling spacetime_test_function failed"):
        codegen.compile_function(small_function())
    problem = downhill_walk(st.transcriptions.Trapezoidal(10))
    with pytest.raises(st.SolverError, match="downhill-walk: compiled functions unavailable: compiling nlp failed"):
        st.solve(problem, guess(problem), progress=False, compiled=True)
    solution = st.solve(problem, guess(problem), progress=False, compiled=None)
    assert solution.iterations > 0


@pytest.mark.slow
def test_compiled_solve_gives_the_plain_solution(cache, fresh_solvers, monkeypatch):
    """The downhill walk at 30 nodes with compiled NLP functions: the same IPOPT run as plain
    CasADi (equal iterations, objective to 1e-12 relative, x to 1e-9: IPOPT's 1e-10 tolerance
    amplifies rounding differences by at most ~10 over 20 iterations). Then, with every
    in-process cache emptied, a new solve loads the library from disk instead of compiling."""
    problem = downhill_walk(st.transcriptions.Trapezoidal(30))
    plain = st.solve(problem, guess(problem), progress=False, compiled=False)
    compiled = st.solve(problem, guess(problem), progress=False, compiled=True)
    assert compiled.iterations == plain.iterations
    assert compiled.objective == pytest.approx(plain.objective, rel=1e-12, abs=1e-15)
    np.testing.assert_allclose(compiled.x, plain.x, rtol=0, atol=1e-9)
    assert len(list(cache.glob("nlp-*.so"))) == 1

    monkeypatch.setattr(ipopt_module, "CACHE", ipopt_module.SolverCache())
    monkeypatch.setattr(codegen, "build_library", lambda *args: pytest.fail("compiled again despite the cache"))
    loaded = st.solve(problem, guess(problem), progress=False, compiled=None)  # auto: the cache has it
    np.testing.assert_array_equal(loaded.x, compiled.x)


@pytest.mark.slow
def test_two_processes_compiling_the_same_function(cache):
    """Two processes asking for the same library at once: one compiles, the other waits for it;
    both get the right numbers, and the cache holds one library and no temporary files."""
    script = textwrap.dedent("""
        import casadi, numpy as np
        from spacetime.nlp import codegen
        x = casadi.SX.sym("x", 3)
        f = codegen.compile_function(casadi.Function("shared", [x], [casadi.cos(x) * 3]))
        print(float(np.abs(np.array(f([0.1, 0.2, 0.3])).ravel() - 3 * np.cos([0.1, 0.2, 0.3])).max()))
    """)
    environment = subprocess_environment(SPACETIME_CACHE=str(cache))
    runs = [subprocess.Popen([sys.executable, "-c", script], env=environment, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True) for _ in range(2)]
    for run in runs:
        out, err = run.communicate(timeout=300)
        assert run.returncode == 0, err
        assert float(out) < 1e-15
    assert len(list(cache.glob("*.so"))) == 1
    assert not list(cache.glob(".build-*")) and not list(cache.glob(".load-*"))
