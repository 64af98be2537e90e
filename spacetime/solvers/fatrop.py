"""FATROP as a solver of spacetime's NLPs: the structure-exploiting interior-point method that
CasADi ships, on the stage-wise layout of the NLP (`spacetime.nlp.stagewise`), with the exact
Hessian and compiled evaluations (`spacetime.nlp.codegen`).

FATROP factorises the KKT system stage by stage (a Riccati recursion) instead of as one sparse
matrix: its linear algebra grows linearly with the node count with a small constant. That pays
only when the function evaluations are fast too, so its functions are compiled to C by default.
The same layout serves CasADi's `sqpmethod` with the structure-exploiting QP solver HPIPM
(`hpipm_qpsol_options`).

`stage_nodes` says which node each decision belongs to; `fatrop_solver` lays the NLP out and
builds (or takes from `CACHE`) its solver; `spacetime.solvers.dispatch` runs it and maps the
answer back onto the NLP's own decisions.
"""

from __future__ import annotations

import hashlib
import json
import logging
from collections import OrderedDict

import casadi
import numpy as np

from spacetime.errors import CompileError, ProblemError, SolverError
from spacetime.nlp import codegen
from spacetime.nlp.nlp import NLP
from spacetime.nlp.stagewise import StageLayout, check_structure, stagewise
from spacetime.solvers.ipopt import COMPILE_AT_MOST_BYTES
from spacetime.solvers.options import check_fatrop

log = logging.getLogger(__name__)

# FATROP's own options (its "fatrop" dictionary in CasADi). Its convergence test is on unscaled
# residuals: the 1e-10 of spacetime's IPOPT default stalls at the dual infeasibility's rounding
# floor (1e-8..1e-7 on the walkers) and ends with StopAtTinyStep.
DEFAULT_FATROP = {
    "tol": 1e-8,
    "constr_viol_tol": 1e-10,  # as IPOPT's (spacetime.solvers.ipopt.DEFAULT_IPOPT)
    "max_iter": 1000,
}
# Starting from a known solution (a warm start to polish or compare): a small barrier parameter and
# no push off the bounds, so that the iterate is not moved far from where it starts.
WARM_FATROP = {"mu_init": 1e-9, "bound_push": 1e-12, "bound_frac": 1e-12}
# FATROP's return flags (fatrop::IpSolverReturnFlag), by value; the first and the acceptable
# point are successes, as IPOPT's Solve_Succeeded and Solved_To_Acceptable_Level are.
RETURN_FLAGS = ("Success", "MaxIterExceeded", "StopAtTinyStep", "StopAtAcceptablePoint", "LocalInfeasibility",
                "FeasiblePointFound", "DivergingIterates", "ErrorInStepComputation", "InvalidOption",
                "InternalError", "Unknown")
SUCCESS_FLAGS = ("Success", "StopAtAcceptablePoint")
# The functions FATROP calls, as nlpsol names them; compiled together into one library.
DERIVATIVES = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
# HPIPM's residual tolerances (its defaults, 1e-8, stall sqpmethod's 1e-10 tests a step earlier)
HPIPM_TOLERANCES = {"res_g_max": 1e-12, "res_b_max": 1e-12, "res_d_max": 1e-12, "res_m_max": 1e-12}


def stage_nodes(nlp: NLP, nodes) -> tuple[dict, int]:
    """The node of each column of each of `nlp`'s variable blocks (None: a global block, the
    duration), for `spacetime.nlp.stagewise.stagewise`, and the node count; from the phase's
    `Nodes`: a block with one column per node or per dynamics node, or a single column."""
    found = {}
    for name, block, *_ in nlp.variables:
        columns = block.shape[1]
        if columns == nodes.n:
            found[name] = tuple(range(nodes.n))
        elif columns == len(nodes.dynamics_nodes):
            found[name] = tuple(nodes.dynamics_nodes)
        elif columns == 1:
            found[name] = None
        else:
            raise ProblemError(f"stage-wise layout: the decisions '{name}' ({columns} columns) are not per node "
                               f"({nodes.n} nodes), as a B-spline's control points or Hermite-Simpson's controls "
                               "with interpolate_controls (at the mesh points only) are not: solve with ipopt")
    return found, nodes.n


def layout_fingerprint(layout: StageLayout) -> str:
    """What decides a stage-wise NLP's solver: its functions and its structure."""
    digest = hashlib.sha256(casadi.Function("stagewise", [layout.x], [layout.f, layout.g]).serialize().encode())
    digest.update(json.dumps(layout.structure()).encode())
    return digest.hexdigest()


class FatropCache:
    """Stage-wise layouts by NLP fingerprint, and FATROP solvers by layout and options: a
    multistart or a sweep lays out and compiles a structure once."""

    def __init__(self, size: int = 8):
        self.size = size
        self.layouts: OrderedDict[str, tuple[StageLayout, str]] = OrderedDict()
        self.solvers: OrderedDict[tuple, casadi.Function] = OrderedDict()
        self.compiled: dict[str, dict[str, casadi.Function]] = {}

    def _keep(self, table: OrderedDict, key, value):
        table[key] = value
        table.move_to_end(key)
        while len(table) > self.size:
            table.popitem(last=False)
        return value

    def layout(self, name: str, nlp: NLP, stages: tuple[dict, int]) -> tuple[StageLayout, str]:
        fingerprint = nlp.fingerprint()
        if fingerprint in self.layouts:
            self.layouts.move_to_end(fingerprint)
            return self.layouts[fingerprint]
        layout = stagewise(nlp, stages[0], stages[1], where=f"{name}: fatrop")
        return self._keep(self.layouts, fingerprint, (layout, layout_fingerprint(layout)))

    def solver(self, name: str, layout: StageLayout, fingerprint: str, options: dict, structure: str,
               compiled: bool | None) -> tuple[casadi.Function, bool]:
        """The FATROP solver of `layout` with FATROP `options`, and whether it runs compiled code.
        compiled: True compiles (a SolverError when it cannot), None compiles unless the C is
        too large (`spacetime.solvers.ipopt.COMPILE_AT_MOST_BYTES`) or there is no compiler,
        False never."""
        key = (fingerprint, structure, compiled is not False, json.dumps(options, sort_keys=True, default=str))
        if key in self.solvers:
            self.solvers.move_to_end(key)
            return self.solvers[key], key[2] and fingerprint in self.compiled
        functions = None
        if compiled is not False:
            functions = self._compiled(name, layout, fingerprint, options, structure, required=compiled is True)
        solver = _nlpsol(name, layout, options, structure, functions)
        return self._keep(self.solvers, key, solver), functions is not None

    def _compiled(self, name, layout, fingerprint, options, structure, required: bool):
        if fingerprint in self.compiled:
            return self.compiled[fingerprint]

        def generate():
            plain = _nlpsol(name, layout, options, structure, None)
            return [plain.get_function(f) for f in DERIVATIVES]
        try:
            functions = codegen.compiled("fatrop", DERIVATIVES, fingerprint, generate,
                                         None if required else COMPILE_AT_MOST_BYTES)
        except CompileError as exc:
            if required:
                raise SolverError(f"{name}: fatrop: compiled functions unavailable: {exc}") from None
            log.warning("%s: fatrop without compiled functions: %s", name, exc)
            return None
        self.compiled[fingerprint] = functions
        return functions


def _nlpsol(name: str, layout: StageLayout, options: dict, structure: str, functions: dict | None) -> casadi.Function:
    settings = {"fatrop": options, "print_time": False, "error_on_fail": False, "structure_detection": structure}
    if structure == "manual":
        settings.update(layout.structure())
    else:
        settings["equality"] = [bool(lo == up) for lo, up in zip(layout.lbg, layout.ubg)]
    if functions:
        settings["cache"] = functions
    try:
        solver = casadi.nlpsol("spacetime", "fatrop", {"x": layout.x, "f": layout.f, "g": layout.g}, settings)
    except RuntimeError as exc:
        message = " ".join(str(exc).split())
        raise SolverError(f"{name}: fatrop could not be set up ({structure} structure): {message[-300:]}") from None
    check_structure(layout, solver.get_function("nlp_hess_l").sparsity_out(1), f"{name}: fatrop")
    return solver


CACHE = FatropCache()


def fatrop_settings(options: dict | None, progress: bool) -> tuple[dict, str]:
    """FATROP's options over DEFAULT_FATROP (print_level 0 unless `progress`), checked
    (`spacetime.solvers.options.check_fatrop`), and the structure: "manual" (the layout's own,
    the default) or "auto" (CasADi's detection from the Jacobian's sparsity), spacetime's option."""
    given = check_fatrop(options or {}, lambda key, message: SolverError(f"fatrop: option '{key}': {message}"))
    settings = {**DEFAULT_FATROP, "print_level": 5 if progress else 0, **given}
    return settings, settings.pop("structure", "manual")


def fatrop_solver(name: str, nlp: NLP, stages: tuple[dict, int], options: dict | None = None,
                  progress: bool = True, compiled: bool | None = None
                  ) -> tuple[casadi.Function, StageLayout, bool]:
    """The FATROP solver of `nlp` (casadi.SX symbols) on its stage-wise layout, the layout (whose
    `to_stagewise` and `to_original` map decision vectors) and whether it runs compiled code;
    `stages` as `stage_nodes` gives them, `options` FATROP's (`fatrop_settings`)."""
    settings, structure = fatrop_settings(options, progress)
    layout, fingerprint = CACHE.layout(name, nlp, stages)
    nlpsol, is_compiled = CACHE.solver(name, layout, fingerprint, settings, structure, compiled)
    return nlpsol, layout, is_compiled


def fatrop_status(stats: dict) -> tuple[str, bool, int]:
    """(status, success, iterations) of a FATROP solve's stats: its return flag by name."""
    flag = stats.get("fatrop", {}).get("return_flag", len(RETURN_FLAGS) - 1)
    status = RETURN_FLAGS[flag] if 0 <= flag < len(RETURN_FLAGS) else f"return flag {flag}"
    count = stats.get("iter_count", 0)
    iterations = int(count) if isinstance(count, (int, np.integer)) and count >= 0 else 0
    return status, status in SUCCESS_FLAGS, iterations


def hpipm_qpsol_options(layout: StageLayout, given: dict | None = None) -> dict:
    """sqpmethod's qpsol_options for HPIPM on `layout`: its stage structure, quiet, over `given`."""
    return {**layout.structure(), "error_on_fail": False, "hpipm": dict(HPIPM_TOLERANCES), **(given or {})}
