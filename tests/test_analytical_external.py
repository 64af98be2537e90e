"""The analytical path's external functions (bridge/external.cpp): Pinocchio's numeric dynamics
and analytical derivatives evaluated by CasADi from C, with exact second derivatives.

Independent results:
- the bridge's traced functions (Pinocchio's same algorithms on casadi.SX, differentiated twice by
  CasADi): values, Jacobians and Hessians of lambda^T f agree to rounding; 1e-9 relative leaves
  room for the rounding of a 50-degree-of-freedom recursion and of a tensor contraction. With a
  free flyer the traced path reads the raw quaternion and the external one the normalised
  quaternion (spacetime.model.analytical): their Jacobians agree along the tangent space, and
  their Hessians only in the blocks that do not differentiate twice with respect to q;
- central finite differences of Pinocchio's own numeric first derivatives
  (computeRNEADerivatives) and of the external functions' gradient in q's own coordinates:
  with a step of 1e-5 the truncation error is of order 1e-10 and the rounding of order 1e-11,
  relative to entries of order one to a hundred: 1e-6 relative is far above both and far below
  any wrong index or sign (of the order of the entries themselves).
"""

from __future__ import annotations

import casadi
import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from spacetime.model import analytical
from spacetime.model.analytical import AnalyticalCheckedFunction, holds_externals
from spacetime.model.symbolic import has_external_functions

pytestmark = pytest.mark.skipif(not has_external_functions(), reason="the bridge has no external functions")

TOL = 1e-9
FD_TOL = 1e-6
STEP = 1e-5


def _relative(actual, expected) -> float:
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    return float(np.abs(actual - expected).max() / max(np.abs(expected).max(), 1.0))


def _model(name: str, derivatives: str) -> st.Model:
    root = "fixed" if name in ("xarm7", "double_pendulum") else "free-flyer"
    return st.Model.from_robot(name, root=root, derivatives=derivatives)


def _lagrangian_derivatives(function, q, v, x, weights):
    """(gradient, Hessian) of weights^T function(q, v, x) with respect to (q, v, x), by CasADi
    on an MX graph of the function (what an NLP's Hessian of the Lagrangian is made of)."""
    Q, V, X = (casadi.MX.sym(s, n) for s, n in (("q", q.size), ("v", v.size), ("x", x.size)))
    z = casadi.vertcat(Q, V, X)
    scalar = casadi.dot(casadi.DM(weights), function(Q, V, X))
    hessian, gradient = casadi.hessian(scalar, z)
    values = casadi.Function("h", [Q, V, X], [gradient, hessian])(q, v, x)
    return np.array(values[0]).ravel(), np.array(values[1])


def _state(model, rng):
    q, v = model.random_state(rng)
    return q, v, rng.uniform(-1, 1, model.nv), rng.uniform(-1, 1, model.nv)


@pytest.mark.parametrize("name", ["xarm7", "solo12", "human", "talos_full_v2"])
@pytest.mark.parametrize("function", ["inverse_dynamics", "forward_dynamics"])
def test_external_functions_are_the_dynamics_with_their_jacobians(name, function):
    """On the external backend inverse and forward dynamics are the bridge's external functions;
    values equal the traced function's and Jacobians (the forward and reverse sweeps CasADi
    builds an NLP's Jacobian from, and jacobian() itself) too, along the tangent space, to 1e-9."""
    symbolic, external = _model(name, "symbolic"), _model(name, "analytical")
    fast, traced = getattr(external, function), getattr(symbolic, function)
    assert isinstance(fast, AnalyticalCheckedFunction) and fast.callback is None
    rng = np.random.default_rng(11)
    q, v, x, _ = _state(symbolic, rng)
    assert _relative(fast(q, v, x), traced(q, v, x)) <= TOL
    T = np.array(casadi.Function("T", [qs := casadi.SX.sym("q", symbolic.nq), dv := casadi.SX.sym("dv", symbolic.nv)],
                                 [casadi.jacobian(symbolic.integrate(qs, dv), dv)])(q, np.zeros(symbolic.nv)))
    blocks = fast.jacobian()(q, v, x, fast(q, v, x))
    for mode in ("forward", "reverse"):
        inputs = [casadi.MX.sym(n, fast.size_in(i)) for i, n in enumerate(("q", "v", "x"))]
        jacobian_of = casadi.Function("J", inputs, [casadi.jacobian(fast(*inputs), casadi.vertcat(*inputs))],
                                      {"ad_weight": 0 if mode == "forward" else 1})
        expected = casadi.Function("J", inputs, [casadi.jacobian(traced(*inputs), casadi.vertcat(*inputs))])
        J, E = np.array(jacobian_of(q, v, x)), np.array(expected(q, v, x))
        nq = symbolic.nq
        assert _relative(J[:, :nq] @ T, E[:, :nq] @ T) <= TOL, f"{name} {function} {mode}: d/dq"
        assert _relative(J[:, nq:], E[:, nq:]) <= TOL, f"{name} {function} {mode}: d/d(v, x)"
        assert _relative(np.array(blocks[0]), J[:, :nq]) <= TOL and _relative(np.array(blocks[1]), J[:, nq:nq + symbolic.nv]) <= TOL


@pytest.mark.parametrize("function", ["inverse_dynamics", "forward_dynamics"])
def test_hessians_equal_the_traced_ones_on_a_fixed_base(function):
    """xArm7 (fixed base, nq = nv): the Hessian of lambda^T f with respect to (q, v, x), from
    the external functions' second derivatives, equals CasADi's second derivatives of the traced
    function to 1e-9, at random states and weights."""
    symbolic, external = _model("xarm7", "symbolic"), _model("xarm7", "analytical")
    rng = np.random.default_rng(2)
    for _ in range(3):
        q, v, x, weights = _state(symbolic, rng)
        g_fast, H_fast = _lagrangian_derivatives(getattr(external, function), q, v, x, weights)
        g_traced, H_traced = _lagrangian_derivatives(getattr(symbolic, function), q, v, x, weights)
        assert _relative(g_fast, g_traced) <= TOL
        assert _relative(H_fast, H_traced) <= TOL


@pytest.mark.parametrize("name", ["solo12", "human", "talos_full_v2"])
@pytest.mark.parametrize("function", ["inverse_dynamics", "forward_dynamics"])
def test_hessians_on_a_floating_base(name, function):
    """With a free flyer: the (v, x) rows of the Hessian of lambda^T f equal the traced path's to
    1e-9 (along the tangent space where they meet q); the whole Hessian, q's own coordinates
    included (the quaternion's chart), equals central differences of the external gradient; and
    it is symmetric."""
    symbolic, external = _model(name, "symbolic"), _model(name, "analytical")
    fast, traced = getattr(external, function), getattr(symbolic, function)
    rng = np.random.default_rng(5)
    q, v, x, weights = _state(symbolic, rng)
    g, H = _lagrangian_derivatives(fast, q, v, x, weights)
    _, H_traced = _lagrangian_derivatives(traced, q, v, x, weights)
    nq = symbolic.nq
    T = np.array(casadi.Function("T", [qs := casadi.SX.sym("q", nq), dv := casadi.SX.sym("dv", symbolic.nv)],
                                 [casadi.jacobian(symbolic.integrate(qs, dv), dv)])(q, np.zeros(symbolic.nv)))
    assert _relative(H[nq:, nq:], H_traced[nq:, nq:]) <= TOL
    assert _relative(H[nq:, :nq] @ T, H_traced[nq:, :nq] @ T) <= TOL
    assert _relative(H, H.T) <= TOL
    z = np.concatenate([q, v, x])
    gradient = casadi.Function("g", [Z := casadi.MX.sym("z", z.size)],
                               [casadi.gradient(casadi.dot(casadi.DM(weights),
                                                           fast(Z[:nq], Z[nq:nq + symbolic.nv], Z[nq + symbolic.nv:])), Z)])
    differences = np.column_stack([(np.array(gradient(z + STEP * e)) - np.array(gradient(z - STEP * e))).ravel() / (2 * STEP)
                                   for e in np.eye(z.size)])
    assert _relative(H, differences) <= FD_TOL


def test_second_derivatives_equal_finite_differences_of_pinocchio():
    """xArm7: the Hessian blocks of lambda^T tau (q, q), (q, v), (v, v), (q, a) equal central
    differences of lambda^T applied to Pinocchio's own computeRNEADerivatives (numeric, from
    Python) to 1e-6: an independent check of Pinocchio's second-order tensors as the external
    functions index and contract them."""
    external = _model("xarm7", "analytical")
    model, data = external.pinocchio, external.pinocchio.createData()
    rng = np.random.default_rng(9)
    q, v, a, weights = _state(external, rng)
    _, H = _lagrangian_derivatives(external.inverse_dynamics, q, v, a, weights)
    n = model.nv

    def first(qq, vv, aa):
        dq, dv, da = pin.computeRNEADerivatives(model, data, qq, vv, aa)
        da = np.triu(da) + np.triu(da, 1).T
        return weights @ dq, weights @ dv, weights @ da

    for k in range(n):
        e = np.zeros(n)
        e[k] = STEP
        plus, minus = first(q + e, v, a), first(q - e, v, a)
        column_q = [(p - m) / (2 * STEP) for p, m in zip(plus, minus)]  # d/dq_k of (g_q, g_v, g_a)
        plus, minus = first(q, v + e, a), first(q, v - e, a)
        column_v = [(p - m) / (2 * STEP) for p, m in zip(plus, minus)]
        assert _relative(H[:n, k], column_q[0]) <= FD_TOL
        assert _relative(H[n:2 * n, k], column_q[1]) <= FD_TOL
        assert _relative(H[2 * n:, k], column_q[2]) <= FD_TOL
        assert _relative(H[n:2 * n, n + k], column_v[1]) <= FD_TOL
        assert _relative(H[:n, n + k], column_v[0]) <= FD_TOL


def test_an_nlp_holds_externals_and_pickles():
    """A problem on the analytical path builds an NLP that calls the external functions (no
    Python callback); it pickles, and the copy builds an NLP with the same constraint values."""
    import pickle

    from test_analytical_derivatives import _pendulum_problem

    problem, guess = _pendulum_problem("analytical")
    nlp = problem.build(guess)[0]
    assert holds_externals(nlp.function()) and not nlp.holds_callbacks()
    copy = pickle.loads(pickle.dumps(problem))
    rebuilt = copy.build(guess)[0]
    values = [np.array(casadi.Function("g", [n.x], [n.g])(n.x0)) for n in (nlp, rebuilt)]
    np.testing.assert_array_equal(*values)


def test_the_pendulum_swing_solves_to_the_symbolic_optimum_with_an_exact_hessian():
    """The double pendulum's swing (fixed base, unique smooth optimum) on the external path, with
    IPOPT's exact Hessian, ends where the symbolic path ends: objectives to 1e-9 relative and q to
    1e-6 rad (two Newton runs on the same NLP to IPOPT's tolerance 1e-8), in the same number of
    iterations give or take a few (the two Hessians differ by rounding only)."""
    from test_analytical_derivatives import _pendulum_problem

    symbolic_problem, guess = _pendulum_problem("symbolic")
    problem, _ = _pendulum_problem("analytical")
    symbolic = st.solve(symbolic_problem, guess, progress=False)
    external = st.solve(problem, guess, progress=False)
    assert symbolic.success and external.success
    assert abs(external.objective - symbolic.objective) <= 1e-9 * abs(symbolic.objective)
    np.testing.assert_allclose(external.q, symbolic.q, atol=1e-6)
    assert abs(external.iterations - symbolic.iterations) <= 3


@pytest.mark.slow
def test_solo_squat_solves_to_the_symbolic_optimum(tmp_path):
    """Solo-12's squat (problems/solo-squat.toml: inverse dynamics, contacts and frames on a
    free flyer), its file with `derivatives = "analytical"`, on the external path with an exact
    Hessian reaches the symbolic path's optimum: objectives to 1e-6 relative (both stop at
    IPOPT's tolerance 1e-8 on an objective of order one; their Hessians differ off the unit
    sphere, where the quaternion is read as normalised, so their paths may differ slightly)."""
    import pathlib

    text = (pathlib.Path(__file__).resolve().parent.parent / "problems" / "solo-squat.toml").read_text()
    path = tmp_path / "squat.toml"
    path.write_text(text.replace('root = "free_flyer"', 'root = "free_flyer"\nderivatives = "analytical"'))
    symbolic, external = st.load_problem("solo-squat"), st.load_problem(path)
    assert external.problem.model.derivative_path == "analytical"
    results = [st.solve(loaded.problem, loaded.guess, ipopt=loaded.ipopt, progress=False) for loaded in (symbolic, external)]
    assert all(r.success for r in results)
    assert abs(results[1].objective - results[0].objective) <= 1e-6 * max(abs(results[0].objective), 1.0)


def test_the_callback_backend_stays_available(monkeypatch):
    """DEFAULT_BACKEND = "callback" gives the Python callbacks (first derivatives only), with the
    external functions' values."""
    monkeypatch.setattr(analytical, "DEFAULT_BACKEND", "callback")
    model = _model("solo12", "analytical")
    assert model.inverse_dynamics.callback is not None
    monkeypatch.setattr(analytical, "DEFAULT_BACKEND", "external")
    other = _model("solo12", "analytical")
    assert other.inverse_dynamics.callback is None
    q, v, a, _ = _state(model, np.random.default_rng(1))
    assert _relative(model.inverse_dynamics(q, v, a), other.inverse_dynamics(q, v, a)) <= 1e-12
