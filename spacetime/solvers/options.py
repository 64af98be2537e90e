"""Solver options, checked in one place before any solver is built.

Where options come from decides what they may set:

- A problem file (`[ipopt]`, `[solver.options]`) is data that may come from anyone, so it sets only
  options that change how the solver iterates: IPOPT's of `PROBLEM_FILE_IPOPT` (tolerances, limits,
  barrier, line search, scaling, warm start, Hessian, linear solver and its pivoting, console
  output), sqpmethod's of `PROBLEM_FILE_SQPMETHOD`, witkin-kass's `WitkinKassOptions`. Options that
  name files (`output_file`, `option_file_name`, `hsllib`, `pardisolib`: IPOPT would create,
  truncate, read or load them), the output file's companions, the derivative checker, the
  documentation dump and MA77 (out-of-core: temporary files in the current folder) are refused.
- The user's own command line (`--solver-option`, the keyword overrides of `load_problem`) and
  Python calls (`spacetime.solve(..., ipopt=..., options=...)`) may set any option IPOPT declares,
  a log file included; a file IPOPT would truncate is the user's choice there.

Everywhere, values are checked against IPOPT's declared type, range and choices, and a linear
solver (or HSL's MC19 scaling) that IPOPT cannot load on this machine is refused naming the ones
it can: the HSL solvers and Pardiso are loaded at run time from a shared library (`hsllib`,
default libhsl.so; `pardisolib`, default libpardiso.so) that the casadi wheel does not ship, and
IPOPT, on finding it missing, stops with Invalid_Option, an uninitialised iteration count, and a
solver that crashes the process when it is used again or freed. Availability is therefore probed
once per process in a child process (`available_linear_solvers`), never in this one.
"""

from __future__ import annotations

import difflib
import functools
import json
import math
import re
import subprocess
import sys
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from spacetime.errors import SolverError

Value = int | float | str


@dataclass(frozen=True)
class OptionSpec:
    """An option's declared type: "integer", "real" or "string", with a range or choices."""

    kind: str
    lower: float | None = None
    lower_strict: bool = False
    upper: float | None = None
    upper_strict: bool = False
    choices: tuple[str, ...] = ()  # strings: the accepted values (IPOPT compares them ignoring case)

    def describe(self) -> str:
        if self.kind == "string":
            return f"one of {', '.join(self.choices)}" if self.choices else "a string"
        bounds = [f"{'>' if self.lower_strict else '>='} {_number(self.lower)}"] if self.lower is not None else []
        bounds += [f"{'<' if self.upper_strict else '<='} {_number(self.upper)}"] if self.upper is not None else []
        return ("an integer" if self.kind == "integer" else "a number") + (f" {' and '.join(bounds)}" if bounds else "")

    def check(self, value) -> Value:
        """`value` as IPOPT takes it (an integral float becomes an int for an integer option);
        ValueError saying what is accepted otherwise."""
        if self.kind == "string":
            if not isinstance(value, str):
                hint = ' (IPOPT takes "yes" or "no")' if isinstance(value, bool) and "yes" in self.choices else ""
                raise ValueError(f"must be {self.describe()}, got {_shown(value)}{hint}")
            if self.choices and value.lower() not in self.choices:
                raise ValueError(f"must be {self.describe()}, got {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"must be {self.describe()}, got {_shown(value)}")
        if self.kind == "integer":
            if value != int(value):
                raise ValueError(f"must be {self.describe()}, got {value!r}")
            value = int(value)
        else:
            value = float(value)
        low_ok = self.lower is None or (value > self.lower if self.lower_strict else value >= self.lower)
        high_ok = self.upper is None or (value < self.upper if self.upper_strict else value <= self.upper)
        if not (low_ok and high_ok):
            raise ValueError(f"must be {self.describe()}, got {value!r}")
        return value


def _number(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else f"{x:g}"


def _shown(value) -> str:
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    return f"{type(value).__name__} {value!r}"


def _spec(text: str) -> OptionSpec:
    """An OptionSpec from "integer >= 0", "real > 0, <= 0.5", "real" or "yes|no"."""
    kind, _, bounds = text.partition(" ")
    if kind not in ("integer", "real"):
        return OptionSpec("string", choices=tuple(text.split("|")))
    spec = {}
    for bound in filter(None, (b.strip() for b in bounds.split(","))):
        operator, number = bound.split()
        side = "lower" if operator.startswith(">") else "upper"
        spec[side], spec[f"{side}_strict"] = float(number), len(operator) == 1
    return OptionSpec(kind, **spec)


# IPOPT 3.14's declarations (casadi 3.8.2) of the options a problem file may set, as its own
# documentation gives them (print_options_mode = doxygen); tests/test_solver_options.py compares
# every entry with the documentation of the IPOPT that is installed.
YES_NO = "yes|no"
PROBLEM_FILE_IPOPT = {name: _spec(text) for name, text in {
    # termination
    "tol": "real > 0", "s_max": "real > 0", "max_iter": "integer >= 0", "max_wall_time": "real > 0",
    "max_cpu_time": "real > 0", "dual_inf_tol": "real > 0", "constr_viol_tol": "real > 0",
    "compl_inf_tol": "real > 0", "acceptable_tol": "real > 0", "acceptable_iter": "integer >= 0",
    "acceptable_dual_inf_tol": "real > 0", "acceptable_constr_viol_tol": "real > 0",
    "acceptable_compl_inf_tol": "real > 0", "acceptable_obj_change_tol": "real >= 0",
    "diverging_iterates_tol": "real > 0", "mu_target": "real >= 0",
    # console output (the console only: never a file)
    "print_level": "integer >= 0, <= 12", "print_frequency_iter": "integer >= 1",
    "print_frequency_time": "real >= 0", "print_user_options": YES_NO, "print_timing_statistics": YES_NO,
    "print_info_string": YES_NO, "inf_pr_output": "original|internal", "timing_statistics": YES_NO,
    "sb": YES_NO,  # undocumented: no banner
    # the NLP and its scaling
    "nlp_lower_bound_inf": "real", "nlp_upper_bound_inf": "real",
    "fixed_variable_treatment": "make_parameter|make_parameter_nodual|make_constraint|relax_bounds",
    "bound_relax_factor": "real >= 0", "honor_original_bounds": YES_NO, "check_derivatives_for_naninf": YES_NO,
    "kappa_d": "real >= 0", "nlp_scaling_method": "none|user-scaling|gradient-based|equilibration-based",
    "obj_scaling_factor": "real", "nlp_scaling_max_gradient": "real > 0",
    "nlp_scaling_obj_target_gradient": "real >= 0", "nlp_scaling_constr_target_gradient": "real >= 0",
    "nlp_scaling_min_value": "real >= 0",
    # initialization and warm start
    "bound_push": "real > 0", "bound_frac": "real > 0, <= 0.5", "slack_bound_push": "real > 0",
    "slack_bound_frac": "real > 0, <= 0.5", "constr_mult_init_max": "real >= 0", "bound_mult_init_val": "real > 0",
    "bound_mult_init_method": "constant|mu-based", "least_square_init_primal": YES_NO,
    "least_square_init_duals": YES_NO, "warm_start_init_point": YES_NO, "warm_start_same_structure": YES_NO,
    "warm_start_bound_push": "real > 0", "warm_start_bound_frac": "real > 0, <= 0.5",
    "warm_start_slack_bound_push": "real > 0", "warm_start_slack_bound_frac": "real > 0, <= 0.5",
    "warm_start_mult_bound_push": "real > 0", "warm_start_mult_init_max": "real",
    "warm_start_entire_iterate": YES_NO, "warm_start_target_mu": "real",
    # barrier parameter
    "mu_strategy": "monotone|adaptive", "mu_oracle": "probing|loqo|quality-function",
    "fixed_mu_oracle": "probing|loqo|quality-function|average_compl", "mu_init": "real > 0",
    "mu_max": "real > 0", "mu_max_fact": "real > 0", "mu_min": "real > 0",
    "adaptive_mu_globalization": "kkt-error|obj-constr-filter|never-monotone-mode",
    "mu_linear_decrease_factor": "real > 0, < 1", "mu_superlinear_decrease_power": "real > 1, < 2",
    "barrier_tol_factor": "real > 0", "tau_min": "real > 0, < 1", "sigma_max": "real > 0", "sigma_min": "real >= 0",
    # line search
    "line_search_method": "filter|cg-penalty|penalty", "alpha_red_factor": "real > 0, < 1",
    "accept_every_trial_step": YES_NO, "accept_after_max_steps": "integer >= -1", "alpha_for_y":
    "primal|bound-mult|min|max|full|min-dual-infeas|safer-min-dual-infeas|primal-and-full|dual-and-full|acceptor",
    "tiny_step_tol": "real >= 0", "watchdog_shortened_iter_trigger": "integer >= 0",
    "watchdog_trial_iter_max": "integer >= 1", "max_soc": "integer >= 0", "obj_max_inc": "real > 1",
    "max_filter_resets": "integer >= 0", "corrector_type": "none|affine|primal-dual", "recalc_y": YES_NO,
    # linear solver (availability checked: see check_ipopt)
    "linear_solver": "ma27|ma57|ma77|ma86|ma97|pardiso|spral|mumps|custom",
    "linear_system_scaling": "none|mc19|slack-based", "linear_scaling_on_demand": YES_NO,
    "mumps_pivtol": "real >= 0, <= 1", "mumps_pivtolmax": "real >= 0, <= 1", "mumps_mem_percent": "integer >= 0",
    "mumps_permuting_scaling": "integer >= 0, <= 7", "mumps_pivot_order": "integer >= 0, <= 7",
    "mumps_scaling": "integer >= -2, <= 77", "ma27_pivtol": "real > 0, < 1", "ma27_pivtolmax": "real > 0, < 1",
    "ma57_pivtol": "real > 0, < 1", "ma57_pivtolmax": "real > 0, < 1", "ma57_automatic_scaling": YES_NO,
    "ma57_pivot_order": "integer >= 0, <= 5", "spral_order": "metis|matching",
    # step computation and restoration
    "mehrotra_algorithm": YES_NO, "min_refinement_steps": "integer >= 0", "max_refinement_steps": "integer >= 0",
    "max_hessian_perturbation": "real > 0", "min_hessian_perturbation": "real >= 0",
    "first_hessian_perturbation": "real > 0", "perturb_always_cd": YES_NO, "jacobian_regularization_value": "real >= 0",
    "expect_infeasible_problem": YES_NO, "start_with_resto": YES_NO, "max_resto_iter": "integer >= 0",
    "max_soft_resto_iters": "integer >= 0", "required_infeasibility_reduction": "real >= 0, < 1",
    "bound_mult_reset_threshold": "real >= 0", "constr_mult_reset_threshold": "real >= 0",
    # Hessian
    "hessian_approximation": "exact|limited-memory", "hessian_approximation_space": "nonlinear-variables|all-variables",
    "limited_memory_max_history": "integer >= 0", "limited_memory_update_type": "bfgs|sr1",
    "limited_memory_initialization": "scalar1|scalar2|scalar3|scalar4|constant",
    "limited_memory_init_val": "real > 0",
}.items()}

# IPOPT's options that name files: each is a path it writes (output_file, truncated unless
# file_append), reads (option_file_name) or loads as code (hsllib, pardisolib). The command line
# and Python may set them; a problem file never.
FILE_OPTIONS = {"output_file": "a file IPOPT creates or truncates", "option_file_name": "a file IPOPT reads options from",
                "hsllib": "a shared library IPOPT loads and runs", "pardisolib": "a shared library IPOPT loads and runs"}
# Declared like the allowed ones, for the options spacetime or a user's command line set that a
# problem file may not: known here without asking IPOPT (see ipopt_registry).
OTHER_IPOPT = {**{name: OptionSpec("string") for name in FILE_OPTIONS}, **{name: _spec(text) for name, text in {
    "file_print_level": "integer >= 0, <= 12", "file_append": YES_NO, "print_options_documentation": YES_NO,
    "derivative_test": "none|first-order|second-order|only-second-order",
}.items()}}
NOT_IN_FILES = {
    "file_print_level": "it concerns IPOPT's output file", "file_append": "it concerns IPOPT's output file",
    "print_options_documentation": "it prints IPOPT's whole documentation",
    "derivative_test": "the derivative checker is for the command line or Python",
}

# Linear solvers IPOPT loads at run time (from hsllib or pardisolib); MUMPS is linked in.
RUNTIME_LINEAR_SOLVERS = ("ma27", "ma57", "ma77", "ma86", "ma97", "pardiso", "spral")
MA77_IN_FILES = "MA77 is out-of-core: it writes temporary files in the current folder"

# CasADi's sqpmethod options a problem file may set (types from casadi.nlpsol_option_type); the
# rest (functions, qpsol_options, the print switches spacetime sets) only from Python or the
# command line. QP solvers: those of the casadi wheel that solve a general QP here.
PROBLEM_FILE_SQPMETHOD = ("max_iter", "min_iter", "tol_pr", "tol_du", "min_step_size", "max_iter_ls", "beta", "c1",
                          "merit_memory", "lbfgs_memory", "hessian_approximation", "convexify_strategy",
                          "convexify_margin", "max_iter_eig", "elastic_mode", "gamma_0", "gamma_1_min", "gamma_max",
                          "init_feasible", "second_order_corrections", "qpsol")
SQPMETHOD_CHOICES = {"hessian_approximation": ("exact", "limited-memory"),
                     "convexify_strategy": ("NONE", "regularize", "eigen-reflect", "eigen-clip"),
                     "qpsol": ("qrqp", "osqp", "piqp", "qpoases", "daqp", "highs", "proxqp", "ipqp", "hpipm")}
# FATROP's options (those its CasADi interface passes on: others it refuses when solving) and
# spacetime's `structure` (spacetime.solvers.fatrop): name -> "number", "integer" or choices.
FATROP_OPTIONS = {"tol": "number", "constr_viol_tol": "number", "max_iter": "integer", "mu_init": "number",
                  "bound_push": "number", "bound_frac": "number", "print_level": "integer",
                  "structure": ("manual", "auto")}


def check_ipopt(options: Mapping[str, Value], where: str, from_file: Callable[[str], bool] = lambda key: False,
                error: Callable[[str, str], Exception] | None = None) -> dict[str, Value]:
    """IPOPT `options` checked and as IPOPT takes them; one error naming the option otherwise.

    `from_file(key)` says which keys a problem file gave (held to PROBLEM_FILE_IPOPT); the others
    are the user's own (any option IPOPT declares). `error(key, message)` makes the exception
    (a problem file's reader names the file); by default a SolverError starting with `where`."""
    error = error or (lambda key, message: SolverError(f"{where}: IPOPT option {key}: {message}"))
    checked = {}
    for key, value in options.items():
        spec = PROBLEM_FILE_IPOPT.get(key)
        if from_file(key):
            if spec is None:
                raise error(key, _refused_in_files(key))
            if key == "linear_solver" and str(value).lower() == "ma77":
                raise error(key, f"{MA77_IN_FILES}; a problem file may not choose it (the command line may)")
        elif spec is None:
            spec = OTHER_IPOPT.get(key) or ipopt_registry().get(key)
            if spec is None:
                if ipopt_registry():  # known to be unknown (not just unknowable)
                    raise error(key, f"IPOPT has no such option{_close(key, ipopt_registry())}")
                checked[key] = value
                continue
        try:
            checked[key] = spec.check(value)
        except ValueError as exc:
            raise error(key, str(exc)) from None
    _check_loadable(checked, error)
    return checked


def _refused_in_files(key: str) -> str:
    if key in FILE_OPTIONS:
        reason = f"names {FILE_OPTIONS[key]}"
    elif key in NOT_IN_FILES:
        reason = NOT_IN_FILES[key]
    else:
        reason = "not one of the options a problem file may set" + _close(key, PROBLEM_FILE_IPOPT)
    return (f"{reason}; a problem file may set the {len(PROBLEM_FILE_IPOPT)} options of "
            "spacetime.solvers.options.PROBLEM_FILE_IPOPT (tolerances, limits, barrier, line search, scaling, "
            "warm start, Hessian, linear solver, console output); give others with --solver-option KEY=VALUE "
            "or in Python")


def _close(key: str, names) -> str:
    found = difflib.get_close_matches(key, list(names), n=1)
    return f" (did you mean {found[0]}?)" if found else ""


def _check_loadable(options: Mapping[str, Value], error: Callable[[str, str], Exception]) -> None:
    """Refuse a linear solver or MC19 scaling that IPOPT cannot load here, before IPOPT tries."""
    wanted = [(key, str(options[key]).lower()) for key in ("linear_solver", "linear_system_scaling") if key in options]
    wanted = [(key, value) for key, value in wanted if value in RUNTIME_LINEAR_SOLVERS + ("mc19", "custom")]
    if not wanted:
        return
    hsllib, pardisolib = options.get("hsllib"), options.get("pardisolib")
    for key, value in wanted:
        if value == "custom":
            raise error(key, "'custom' needs a linear solver object that spacetime does not give IPOPT; "
                             f"available: {', '.join(available_linear_solvers(hsllib, pardisolib))}")
        available = available_linear_solvers(hsllib, pardisolib)
        if value == "mc19" and "mc19" not in loadable_linear_solvers(hsllib, pardisolib):
            raise error(key, f"'mc19' is not available here: {_why(value, hsllib, pardisolib)}; "
                             "available: none, slack-based")
        if key == "linear_solver" and value not in available:
            raise error(key, f"'{value}' is not available here: {_why(value, hsllib, pardisolib)}; "
                             f"available: {', '.join(available)}")


def _why(value: str, hsllib, pardisolib) -> str:
    """Why IPOPT cannot use linear solver (or scaling) `value`."""
    if value == "pardiso":
        return f"IPOPT loads it from the library {pardisolib or 'libpardiso.so'} (option pardisolib), which could not be loaded"
    if value == "spral":
        return "this IPOPT could not solve with SPRAL"
    return (f"IPOPT loads it from the HSL library {hsllib or 'libhsl.so'} (option hsllib), which could not be "
            "loaded or lacks it")


def available_linear_solvers(hsllib: str | None = None, pardisolib: str | None = None) -> tuple[str, ...]:
    """The linear solvers IPOPT can use here (MUMPS always), with these hsllib and pardisolib."""
    found = loadable_linear_solvers(hsllib, pardisolib)
    return ("mumps",) + tuple(name for name in RUNTIME_LINEAR_SOLVERS if name in found)


# The child process of loadable_linear_solvers: one small NLP per candidate, each solver kept alive and the process
# left with os._exit, because IPOPT's interfaces to a library that failed to load crash when freed.
_PROBE = r"""
import json, os, sys
import casadi
x = casadi.SX.sym("x", 2)
nlp = {"x": x, "f": (x[0] - 1) ** 2 + (x[1] - 2) ** 2, "g": x[0] + x[1]}
kept = []
for name, options in json.loads(sys.argv[1]):
    solver = casadi.nlpsol("probe", "ipopt", nlp, {"ipopt": {"print_level": 0, "sb": "yes", "option_file_name": "",
                                                             **options}, "print_time": False, "error_on_fail": False})
    kept.append(solver)
    solver(x0=[0, 0], lbg=-1, ubg=1)
    print("spacetime-probe " + json.dumps([name, solver.stats()["return_status"]]), flush=True)
sys.stdout.flush()
os._exit(0)
"""


@functools.cache
def loadable_linear_solvers(hsllib: str | None, pardisolib: str | None) -> frozenset[str]:
    """Which of RUNTIME_LINEAR_SOLVERS and "mc19" solve a small NLP, asked of a child process
    (restarted after the candidate it died on, if it dies), in a temporary folder."""
    libraries = {key: value for key, value in (("hsllib", hsllib), ("pardisolib", pardisolib)) if value}
    candidates = [(name, {"linear_solver": name, **libraries}) for name in RUNTIME_LINEAR_SOLVERS]
    candidates.append(("mc19", {"linear_system_scaling": "mc19", **libraries}))
    works = set()
    with tempfile.TemporaryDirectory(prefix="spacetime-probe-") as folder:
        while candidates:
            try:
                run = subprocess.run([sys.executable, "-P", "-c", _PROBE, json.dumps(candidates)], cwd=folder,
                                     stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=120)
                output = run.stdout
            except subprocess.TimeoutExpired as exc:
                output = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
            reported = [json.loads(line.removeprefix("spacetime-probe ")) for line in output.splitlines()
                        if line.startswith("spacetime-probe ")]
            works.update(name for name, status in reported if status == "Solve_Succeeded")
            # Go on after the last one reported; a candidate that stops a fresh child at once is out.
            candidates = candidates[len(reported) or 1:]
    return frozenset(works)


@functools.cache
def ipopt_registry() -> dict[str, OptionSpec]:
    """Every option IPOPT declares, from its documentation (printed by a child process); empty
    when that cannot be had (then IPOPT alone judges the options it does not know)."""
    code = (r"import casadi; x = casadi.SX.sym('x'); casadi.nlpsol('doc', 'ipopt', {'x': x, 'f': x**2}, "
            r"{'ipopt': {'print_options_documentation': 'yes', 'print_advanced_options': 'yes', "
            r"'print_options_mode': 'doxygen', 'max_iter': 0, 'option_file_name': '', 'sb': 'yes'}, "
            r"'print_time': False, 'error_on_fail': False})(x0=1)")
    try:
        with tempfile.TemporaryDirectory(prefix="spacetime-probe-") as folder:
            run = subprocess.run([sys.executable, "-P", "-c", code], cwd=folder, stdin=subprocess.DEVNULL,
                                 capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.SubprocessError):
        return {}
    return parse_ipopt_documentation(run.stdout)


def parse_ipopt_documentation(text: str) -> dict[str, OptionSpec]:
    """Option name -> OptionSpec from IPOPT's documentation in its doxygen form."""
    specs = {}
    for block in text.split("\\anchor OPT_")[1:]:
        name = block.split(None, 1)[0]
        found = re.search(r"this (integer|real|string) option", block)
        if found is None:
            continue
        kind = found.group(1)
        if kind == "string":
            listed = re.search(r"Possible values: (.+)", block)
            choices = [c.strip() for c in listed.group(1).split(",")] if listed else \
                re.findall(r"^ - ([^:]+):", block, re.MULTILINE)
            specs[name] = OptionSpec("string", choices=() if "*" in choices else tuple(c.lower() for c in choices))
            continue
        valid = re.search(r"valid range for this \w+ option is (.+?) and its default", block, re.DOTALL)
        specs[name] = _range(kind, name, valid.group(1) if valid else "unrestricted")
    return specs


def _range(kind: str, name: str, text: str) -> OptionSpec:
    """"0 &le; max_iter", "1 < power < 2", "unrestricted" ... as an OptionSpec."""
    text = re.sub(r"10<sup>([+-]?\d+)</sup>", r"1e\1", text).replace("&le;", "<=")
    lower, _, rest = text.partition(name) if name in text else ("", "", "")
    spec = {}
    left = re.fullmatch(r"\s*(\S+)\s*(<=|<)\s*", lower)
    if left:
        spec.update(lower=float(left.group(1)), lower_strict=left.group(2) == "<")
    right = re.fullmatch(r"\s*(<=|<)\s*(\S+)\s*", rest)
    if right:
        spec.update(upper=float(right.group(2)), upper_strict=right.group(1) == "<")
    return OptionSpec(kind, **spec)


def check_sqpmethod(options: Mapping[str, Value], from_file: Callable[[str], bool],
                    error: Callable[[str, str], Exception]) -> dict[str, Value]:
    """A problem file's sqpmethod options: the keys it gave held to PROBLEM_FILE_SQPMETHOD and
    typed as CasADi declares them; the user's own left to CasADi, which names what it refuses."""
    import casadi

    checked = dict(options)
    for key, value in options.items():
        if not from_file(key):
            continue
        if key not in PROBLEM_FILE_SQPMETHOD:
            raise error(key, "not one of the sqpmethod options a problem file may set"
                             f"{_close(key, PROBLEM_FILE_SQPMETHOD)}; accepted: {', '.join(PROBLEM_FILE_SQPMETHOD)} "
                             "(others from --solver-option KEY=VALUE or in Python)")
        kind = casadi.nlpsol_option_type("sqpmethod", key)
        if key in SQPMETHOD_CHOICES:
            if value not in SQPMETHOD_CHOICES[key]:
                raise error(key, f"must be one of {', '.join(SQPMETHOD_CHOICES[key])}, got {_shown(value)}")
        elif kind == "OT_BOOL":
            if not isinstance(value, bool):
                raise error(key, f"must be true or false, got {_shown(value)}")
        elif kind == "OT_INT":
            if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value):
                raise error(key, f"must be an integer, got {_shown(value)}")
            checked[key] = int(value)
        elif isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise error(key, f"must be a number, got {_shown(value)}")
    return checked


def check_fatrop(options: Mapping[str, Value], error: Callable[[str, str], Exception]) -> dict[str, Value]:
    """FATROP's options (a problem file's or the command line's): names of FATROP_OPTIONS, values
    of their kinds; `error(key, message)` makes the error naming where they came from."""
    checked = dict(options)
    for key, value in options.items():
        kind = FATROP_OPTIONS.get(key)
        if kind is None:
            raise error(key, f"not an option of fatrop{_close(key, tuple(FATROP_OPTIONS))}; accepted: "
                             f"{', '.join(FATROP_OPTIONS)}")
        if isinstance(kind, tuple):
            if value not in kind:
                raise error(key, f"must be one of {', '.join(kind)}, got {_shown(value)}")
        elif isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise error(key, f"must be a number, got {_shown(value)}")
        elif kind == "integer":
            if value != int(value):
                raise error(key, f"must be an integer, got {_shown(value)}")
            checked[key] = int(value)
    return checked


def check_problem_file(solver: str, options: Mapping[str, Value], section: str, overrides: Mapping[str, Value],
                       error: Callable[[str, str], Exception]) -> dict[str, Value]:
    """A problem file's options for `solver` (its [ipopt] table, or [solver.options] of that
    solver), checked as the module docstring says: the keys `section.KEY` of `overrides` are the
    user's own, the others the file's; `error(dotted key, message)` makes the error naming the file."""
    def from_file(key: str) -> bool:
        return f"{section}.{key}" not in overrides

    def located(key: str, message: str) -> Exception:
        return error(f"{section}.{key}", message)

    if solver == "ipopt":
        return check_ipopt(options, "", from_file, located)
    if solver == "sqpmethod":
        return check_sqpmethod(options, from_file, located)
    if solver == "fatrop":
        return check_fatrop(options, located)
    from spacetime.solvers.witkin_kass import WitkinKassOptions

    try:
        WitkinKassOptions.from_dict(dict(options), where=solver)
    except SolverError as exc:
        key = re.search(r"option '([^']+)'", str(exc))
        raise located(key.group(1) if key else "", str(exc)) from None
    return dict(options)
