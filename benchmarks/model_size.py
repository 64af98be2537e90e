"""Model size: the symbolic dynamics against Pinocchio's numeric algorithms, plain and compiled.

For each model: the time to build its symbolic functions (the compiled bridge turning Pinocchio's
algorithms into CasADi functions), the time to compile them (spacetime.nlp.codegen; zero when the
disk cache has them already), and one evaluation of
- forward dynamics (ABA) and inverse dynamics (RNEA) and
- their derivatives (d a / d(q, v, tau) and d tau / d(q, v, a)),
by Pinocchio's numeric algorithms (aba, rnea, computeABADerivatives, computeRNEADerivatives)
and by the CasADi functions: plain (CasADi's virtual machine) and compiled, each called from
Python. Compiled functions are called through `casadi.Function.buffer` (inputs and outputs bound
to NumPy arrays once), so that the time is the computation's, not the Python conversion of the
arguments, as Pinocchio's bindings pass NumPy arrays straight through; the plain function is called
as a user would, `f(q, v, tau)`. Each time is the minimum over repeats of the mean of many calls.
The numbers of every evaluation are checked against Pinocchio's before they are timed.
"""

from __future__ import annotations

import time
import timeit

import casadi
import numpy as np
import pinocchio as pin

import spacetime as st
from spacetime.nlp import codegen
from spacetime.model import model as _model

ROBOTS = (("compass walker", None), ("talos_full_v2", "free-flyer"))
# Talos's ABA and RNEA Jacobians are ~1e6 and ~1e5 operations, 39 and 4 MB of C that gcc -O2 takes
# tens of minutes and gigabytes to compile (measured): such derivatives are timed plain only.
COMPILE_AT_MOST = 50_000


def _models():
    for name, root in ROBOTS:
        if root is None:
            yield name, st.walking.Walker.compass().model
        else:
            yield name, st.Model.from_robot(name, root=root)


def _per_call(function, number: int, repeats: int = 5) -> float:
    return min(timeit.repeat(function, number=number, repeat=repeats)) / number


def _buffered(function: casadi.Function, inputs, outputs):
    """A zero-argument call of `function` on NumPy arrays bound once (outputs written in place)."""
    buffer, evaluate = function.buffer()
    for i, value in enumerate(inputs):
        buffer.set_arg(i, memoryview(value))
    for i, value in enumerate(outputs):
        buffer.set_res(i, memoryview(value))

    def call():
        evaluate()
        return buffer  # the buffer must outlive every call: `evaluate` does not keep it alive

    return call


def _jacobian(function: casadi.Function, name: str) -> casadi.Function:
    """inputs -> the Jacobian of the single output with respect to all inputs stacked, dense."""
    inputs = [casadi.SX.sym(function.name_in(i), function.sparsity_in(i)) for i in range(function.n_in())]
    out = function(*inputs)
    return casadi.Function(name, inputs, [casadi.densify(casadi.jacobian(out, casadi.vertcat(*inputs)))])


def measure(label: str, model: st.Model, number: int) -> list[dict]:
    rng = np.random.default_rng(0)
    q, v = model.random_state(rng)
    u = rng.uniform(-1.0, 1.0, model.nv)
    nv = model.nv
    pinocchio, data = model.pinocchio, model.pinocchio.createData()
    _model._BUILT.clear()
    rows = []
    for kind, pin_value, pin_derivative in (
            ("forward_dynamics", lambda: pin.aba(pinocchio, data, q, v, u),
             lambda: pin.computeABADerivatives(pinocchio, data, q, v, u)),
            ("inverse_dynamics", lambda: pin.rnea(pinocchio, data, q, v, u),
             lambda: pin.computeRNEADerivatives(pinocchio, data, q, v, u))):
        start = time.perf_counter()
        function = getattr(model, kind)
        build = time.perf_counter() - start
        jacobian = _jacobian(function, f"{kind}_jacobian")
        start = time.perf_counter()
        compiled = codegen.compile_function(casadi.Function(function))
        small = jacobian.n_instructions() <= COMPILE_AT_MOST
        compiled_jacobian = codegen.compile_function(jacobian) if small else jacobian
        compile_time = time.perf_counter() - start

        value = np.zeros(nv)
        derivative = np.zeros(nv * (model.nq + 2 * nv))
        call_value = _buffered(compiled, (q, v, u), (value,))
        call_derivative = _buffered(compiled_jacobian, (q, v, u), (derivative,))
        call_value()
        call_derivative()
        reference = pin_value()
        pin_derivative()
        # Pinocchio's derivatives are with respect to the tangent space (dq in v), the symbolic
        # Jacobian's with respect to q's entries: compare where they coincide (no free flyer).
        scale = max(1.0, float(np.abs(reference).max()))
        for got in (value, np.array(function(q, v, u)).ravel()):
            if np.abs(got - reference).max() > 1e-8 * scale:
                raise AssertionError(f"{label} {kind}: symbolic and numeric values differ")
        if model.nq == model.nv:
            rates = data.ddq_dq if kind == "forward_dynamics" else data.dtau_dq
            dense = derivative.reshape((nv, -1), order="F")
            if np.abs(dense[:, :nv] - rates).max() > 1e-6 * max(1.0, float(np.abs(rates).max())):
                raise AssertionError(f"{label} {kind}: symbolic and numeric derivatives differ")
        rows.append({
            "model": label, "nv": nv, "function": kind, "build_s": build, "compile_s": compile_time,
            "pinocchio_s": _per_call(pin_value, number), "plain_s": _per_call(lambda: function(q, v, u), number // 10 + 1),
            "compiled_s": _per_call(call_value, number),
            "pinocchio_derivative_s": _per_call(pin_derivative, number // 4 + 1),
            "plain_derivative_s": _per_call(lambda: jacobian(q, v, u), number // 50 + 1),
            "compiled_derivative_s": _per_call(call_derivative, number // 4 + 1) if small else None,
            "derivative_operations": jacobian.n_instructions(),
        })
        row = rows[-1]
        row["compiled_over_pinocchio"] = row["compiled_s"] / row["pinocchio_s"]
        row["compiled_derivative_over_pinocchio"] = (row["compiled_derivative_s"] / row["pinocchio_derivative_s"]
                                                     if small else None)
    return rows


def run(number: int = 2000) -> dict:
    rows = []
    for label, model in _models():
        rows.extend(measure(label, model, number))
    return {"rows": rows}


def table(result: dict) -> str:
    us = 1e6
    lines = [f"{'model':<15s} {'nv':>3s} {'function':<17s} {'build s':>8s} {'compile s':>9s} "
             f"{'pin us':>8s} {'plain us':>9s} {'comp us':>8s} {'comp/pin':>8s} | derivatives: "
             f"{'pin us':>8s} {'plain us':>9s} {'comp us':>8s} {'comp/pin':>8s}"]
    for r in result["rows"]:
        lines.append(f"{r['model']:<15s} {r['nv']:>3d} {r['function']:<17s} {r['build_s']:>8.3f} {r['compile_s']:>9.2f} "
                     f"{r['pinocchio_s'] * us:>8.2f} {r['plain_s'] * us:>9.1f} {r['compiled_s'] * us:>8.2f} "
                     f"{r['compiled_over_pinocchio']:>8.2f} |              "
                     f"{r['pinocchio_derivative_s'] * us:>8.2f} {r['plain_derivative_s'] * us:>9.1f} "
                     + (f"{r['compiled_derivative_s'] * us:>8.2f} {r['compiled_derivative_over_pinocchio']:>8.2f}"
                        if r["compiled_derivative_s"] is not None
                        else f"  not compiled ({r['derivative_operations']:.2g} operations)"))
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(run()))
