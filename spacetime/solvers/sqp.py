"""CasADi's SQP method (`sqpmethod`) as a solver of spacetime's NLPs: its defaults and its
construction, quiet unless progress is asked for, with an iteration callback for checkpoints and
progress bars."""

from __future__ import annotations

import casadi

from spacetime.errors import SolverError
from spacetime.nlp.checkpoint import IterateRecorder
from spacetime.nlp.nlp import NLP

DEFAULT_SQPMETHOD = {
    "qpsol": "qrqp",  # CasADi's own active-set QP (dense: see the README's solver comparison)
    "hessian_approximation": "exact",
    "max_iter": 500,
    "tol_pr": 1e-10,
    "tol_du": 1e-10,
}
QUIET_QPSOL = {"qrqp": {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False},
               "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 20000,
                                 "polish": True}, "error_on_fail": False}}


def sqpmethod_solver(name: str, nlp: NLP, settings: dict, progress: bool,
                     recorder: IterateRecorder | None = None) -> casadi.Function:
    """An sqpmethod solver of `nlp` with `settings` (CasADi's sqpmethod options, DEFAULT_SQPMETHOD
    laid under them by the caller), printing its iterations when `progress`, calling `recorder` at
    each iteration; a SolverError naming `name` when CasADi refuses the settings."""
    options = {**settings, "print_time": False, "error_on_fail": False, "print_header": progress,
               "print_iteration": progress, "print_status": progress}
    if recorder is not None:
        options["iteration_callback"] = recorder
    options.setdefault("qpsol_options", QUIET_QPSOL.get(settings["qpsol"], {}))
    try:
        return casadi.nlpsol("spacetime", "sqpmethod", {"x": nlp.x, "f": nlp.f, "g": nlp.g}, options)
    except RuntimeError as exc:
        raise SolverError(f"{name}: sqpmethod could not be set up: {str(exc).splitlines()[-1]}") from None

