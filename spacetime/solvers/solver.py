"""Solving a problem with IPOPT (exact Hessian by default), the Witkin-Kass iteration or CasADi's
SQP, and the Solution they give."""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import sys
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi
import numpy as np

from spacetime.nlp import codegen
from spacetime import _interrupts as interrupts
from spacetime.nlp.checkpoint import Checkpoint, CheckpointWriter, IterateRecorder, load_checkpoint
from spacetime.transcriptions.discretisation import DiscretisationError, discretisation_error
from spacetime.errors import CompileError, ResultsError, SolverError, SpacetimeError
from spacetime.limits import MAX_DURATION, check_bound
from spacetime.nlp.nlp import NLP
from spacetime.problem.problem import Problem
from spacetime.solvers.options import check_ipopt
from spacetime.progress import Progress
from spacetime.transcriptions.base import Guess

log = logging.getLogger(__name__)

DEFAULT_IPOPT = {
    "tol": 1e-10,
    "constr_viol_tol": 1e-10,
    "max_iter": 1000,
    "hessian_approximation": "exact",  # quasi-Newton finds far more local minima on walkers
    "mu_strategy": "adaptive",
    "sb": "yes",
    "option_file_name": "",  # never ./ipopt.opt: the options in effect are those given, and recorded
}


@dataclass(frozen=True)
class Solution:
    """A solved motion on its time grid; arrays are (n, size), one row per node."""

    problem: str
    status: str
    success: bool
    iterations: int
    solve_time_s: float
    build_time_s: float
    objective: float
    max_constraint_violation: float
    violations: list[dict]
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray  # actuation torques; see dynamics_nodes
    dt: float
    joint_names: list[str]
    actuated: list[str]
    dynamics_nodes: tuple[int, ...]  # where Newton's laws hold; tau elsewhere is extrapolated
    x: np.ndarray = field(repr=False)  # the raw decision vector, for warm starts
    starts: tuple[dict, ...] = ()  # with solve_multistart: every start tried, and how it ended
    # Each interval re-integrated with the solved torques, against the nodes (None: not computed)
    discretisation_error: DiscretisationError | None = None
    solver: str = "ipopt"  # one of SOLVERS
    log: tuple[dict, ...] = field(default=(), repr=False)  # witkin-kass: one entry per iteration
    # Contact forces (N, world axes at the frame's origin) by frame, (n, axes), on the grid like tau
    forces: dict[str, np.ndarray] = field(default_factory=dict)
    # with solve_multistart: the starts' order, the objective's lower bound and which start certified
    multistart: dict = field(default_factory=dict)

    @property
    def period(self) -> float:
        return float(self.t[-1])

    @property
    def nodes(self) -> int:
        return len(self.t)

    @property
    def max_abs_torque(self) -> float:
        """Largest actuation magnitude at the nodes where Newton's laws hold (N m at revolute joints, N at
        prismatic ones; `results.force_words` keeps them apart)."""
        return float(np.abs(self.tau[list(self.dynamics_nodes)]).max()) if self.tau.size else 0.0


# The functions IPOPT calls, as nlpsol names them; built once per NLP structure and shared by
# every solver of that structure, whatever its options.
DERIVATIVES = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l", "nlp_grad")
# compiled=None compiles a problem not yet in the disk cache when its model has this many degrees
# of freedom: compiling takes seconds to minutes once, and plain CasADi's evaluation of a large
# model's per-node derivatives then dominates every iteration (benchmarks/model_size.py).
COMPILE_FROM_DOF = 12
# ... unless its C is larger than this: gcc takes about a minute per 5 MB (a 30-DoF humanoid's
# per-node Hessian is tens of MB); compiled=True compiles whatever the size.
COMPILE_AT_MOST_BYTES = 5_000_000


class _Solvers:
    """IPOPT solvers by NLP fingerprint and options, and each structure's derivative functions.

    Multistarts, polishing and sweeps solve NLPs of one structure again and again with another
    guess or option: the derivatives (the Hessian above all) are generated once, and each option
    set costs one cheap nlpsol built around them.
    """

    def __init__(self, size: int = 8):
        self.size = size
        self.derivatives: OrderedDict[tuple, dict[str, casadi.Function]] = OrderedDict()
        self.solvers: OrderedDict[tuple, casadi.Function] = OrderedDict()
        self.not_compiled: set[str] = set()  # fingerprints that failed to compile: not tried again unasked
        # The iteration callbacks of checkpointed solves, by NLP size; kept alive as long as their solvers
        self.recorders: dict[tuple[int, int], IterateRecorder] = {}
        # Solvers whose options IPOPT refused when solving: never called again, never freed (IPOPT's
        # interface to a linear solver it could not load crashes when freed)
        self.refused: list[casadi.Function] = []

    def recorder(self, nlp: NLP) -> IterateRecorder:
        """The iteration callback that solvers built with `record` call, for NLPs of this size."""
        size = (nlp.x.numel(), nlp.g.numel())
        if size not in self.recorders:
            self.recorders[size] = IterateRecorder(*size)
        return self.recorders[size]

    @staticmethod
    def _remember(table: OrderedDict, key, value, size: int):
        table[key] = value
        table.move_to_end(key)
        while len(table) > size:
            table.popitem(last=False)
        return value

    def solver(self, name: str, nlp: NLP, options: dict, compiled: bool | None,
               worth_compiling: bool = False, record: bool = False) -> tuple[casadi.Function, bool]:
        """The solver of `nlp` with IPOPT `options`, and whether its functions are compiled.

        compiled: True compiles (or loads from the disk cache), False never; None loads from the
        cache, and compiles when `worth_compiling`. `record`: a solver (its own cache entry) that
        calls `self.recorder(nlp)` at every iteration. The options are checked first
        (`spacetime.solvers.options.check_ipopt`): a SolverError names a bad one."""
        options = check_ipopt(options, name)
        fingerprint = nlp.fingerprint()
        for use_compiled in ((True, False) if compiled in (True, None) else (False,)):
            key = (fingerprint, use_compiled, json.dumps(options, sort_keys=True, default=str)) + (("record",) if record else ())
            if key in self.solvers:
                self.solvers.move_to_end(key)
                return self.solvers[key], use_compiled
            functions = self.derivatives.get((fingerprint, use_compiled))
            if use_compiled and functions is None:
                functions = self._compiled(name, nlp, fingerprint, options, compiled is True, worth_compiling)
                if functions is None:
                    continue
            solver = self._nlpsol(name, nlp, options, functions, self.recorder(nlp) if record else None)
            if functions is None:
                functions = {f: solver.get_function(f) for f in DERIVATIVES if solver.has_function(f)}
            self._remember(self.derivatives, (fingerprint, use_compiled), functions, self.size)
            return self._remember(self.solvers, key, solver, 2 * self.size), use_compiled
        raise AssertionError("unreachable: the plain solver is always tried")  # pragma: no cover

    def refuse(self, solver: casadi.Function) -> None:
        """Take a solver whose options IPOPT refused out of use, keeping it alive (see `refused`)."""
        self.refused.append(solver)
        for key in [key for key, cached in self.solvers.items() if cached is solver]:
            del self.solvers[key]

    def _compiled(self, name: str, nlp: NLP, fingerprint: str, options: dict, required: bool,
                  worth_compiling: bool):
        """The compiled derivatives of `nlp` from the disk cache, built there when `required` or
        `worth_compiling`; None when not cached and not worth it, or when compiling fails."""
        def generate():
            plain = self.derivatives.get((fingerprint, False))
            if plain is None:
                solver = self._nlpsol(name, nlp, options, None)
                plain = {f: solver.get_function(f) for f in DERIVATIVES if solver.has_function(f)}
                self._remember(self.derivatives, (fingerprint, False), plain, self.size)
            return [plain[f] for f in DERIVATIVES]

        if options.get("hessian_approximation", "exact") != "exact":
            if required:
                raise SolverError(f"{name}: compiled functions need hessian_approximation = exact")
            return None
        try:
            if not required and (fingerprint in self.not_compiled or not (
                    worth_compiling or codegen.is_cached("nlp", DERIVATIVES, fingerprint))):
                return None
            return codegen.compiled("nlp", DERIVATIVES, fingerprint, generate,
                                    None if required else COMPILE_AT_MOST_BYTES)
        except CompileError as exc:
            if required:
                raise SolverError(f"{name}: compiled functions unavailable: {exc}") from None
            log.warning("%s: solving without compiled functions: %s", name, exc)
            self.not_compiled.add(fingerprint)
            return None

    @staticmethod
    def _nlpsol(name: str, nlp: NLP, options: dict, functions: dict | None,
                recorder: IterateRecorder | None = None) -> casadi.Function:
        settings = {"ipopt": options, "print_time": False, "error_on_fail": False}
        if functions:
            settings["cache"] = functions
        if recorder is not None:
            settings["iteration_callback"] = recorder
        try:
            return casadi.nlpsol("spacetime", "ipopt", {"x": nlp.x, "f": nlp.f, "g": nlp.g}, settings)
        except RuntimeError as exc:
            raise SolverError(f"{name}: IPOPT could not be set up: {str(exc).splitlines()[-1]}") from None


_SOLVERS = _Solvers()

# Resuming from a checkpoint: IPOPT starts from the saved multipliers too, and leaves the iterate
# where it was (the default pushes, 1e-3, move it off the bounds as from a cold guess). Measured on
# the 20-node downhill walk (31 iterations cold): resumed from any iterate of its second half it
# ends at the same minimum in fewer iterations; from an early one it may end in another, as any
# warm start may. IPOPT's other state (barrier parameter, filter) is not saved.
RESUME_IPOPT = {"warm_start_init_point": "yes", "warm_start_bound_push": 1e-9, "warm_start_mult_bound_push": 1e-9,
                "warm_start_slack_bound_push": 1e-9}

SOLVERS = ("ipopt", "witkin-kass", "sqpmethod")
CHECKPOINT_SOLVERS = ("ipopt", "sqpmethod")  # those with CasADi's iteration_callback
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


def check_solver(name: str, where: str = "solver") -> str:
    """`name` if it is one of SOLVERS, else a SolverError listing them."""
    if name not in SOLVERS:
        raise SolverError(f"{where}: unknown solver '{name}'; choices: {', '.join(SOLVERS)}")
    return name


def solve(problem: Problem, guess: Guess, ipopt: dict | None = None, progress: bool = True,
          violation_tolerance: float = 1e-6, x0: np.ndarray | None = None,
          check_discretisation: bool = True, compiled: bool | None = None, *, solver: str = "ipopt",
          options: dict | None = None, checkpoint: str | os.PathLike | CheckpointWriter | None = None,
          resume_from: str | os.PathLike | Checkpoint | None = None,
          on_iteration: Callable[[dict], None] | None = None) -> Solution:
    """Solve `problem` from `guess` with `solver`: "ipopt" (default), "witkin-kass" (the two-step
    iteration of spacetime.solvers.witkin_kass) or "sqpmethod" (CasADi's SQP).

    `ipopt` holds IPOPT's options over DEFAULT_IPOPT; `options` those of the chosen solver (for
    IPOPT, laid over `ipopt`; for witkin-kass the fields of WitkinKassOptions; for sqpmethod
    CasADi's sqpmethod options over DEFAULT_SQPMETHOD).
    `x0`, a decision vector of the same problem (a previous Solution's x), replaces the guess as
    the starting point: a warm start that keeps every decision, velocities included. With
    `check_discretisation`, the solution's `discretisation_error` re-integrates every interval
    (`spacetime.transcriptions.discretisation`).
    `compiled` (IPOPT): evaluate the NLP's functions with compiled C (True), with CasADi's virtual
    machine (False), or (None, the default) with compiled code when the disk cache has it or
    the model has at least COMPILE_FROM_DOF degrees of freedom, so that compiling pays off
    (`spacetime.nlp.codegen`; compiling is once per problem structure, ever). Same numbers.
    `checkpoint` (ipopt, sqpmethod): a file that holds the latest iterate while the solver runs
    (`spacetime.nlp.checkpoint`); `resume_from`: such a file, whose iterate and multipliers replace
    the guess (a ResultsError if it is unreadable or of another problem). The two may be the
    same file: a solve that saves its progress and continues from it when run again.
    `on_iteration` (ipopt, sqpmethod): called with {iteration, objective, constraint_violation,
    barrier, elapsed_s} (the solver's own record of the iteration) at most every
    PROGRESS_EVERY_S while the solver runs: what progress bars show (`spacetime.progress`).
    """
    check_solver(solver)
    start = time.perf_counter()
    nlp, nodes = problem.build(guess)
    if (checkpoint is not None or resume_from is not None) and solver not in CHECKPOINT_SOLVERS:
        raise SolverError(f"{problem.name}: checkpoints are for {' and '.join(CHECKPOINT_SOLVERS)}, not {solver}")
    warm = None
    if resume_from is not None:
        if x0 is not None:
            raise SolverError(f"{problem.name}: give x0 or resume_from, not both")
        warm = resume_from if isinstance(resume_from, Checkpoint) else (
            load_checkpoint(resume_from).check(problem.name, nlp.fingerprint(), "solve"))
        x0 = warm.x
    writer = checkpoint if isinstance(checkpoint, CheckpointWriter) or checkpoint is None else (
        CheckpointWriter(checkpoint, problem.name, nlp.fingerprint()))
    if x0 is not None and np.shape(x0) != np.shape(nlp.x0):
        raise SolverError(f"{problem.name}: warm start x0 has {np.size(x0)} values, the problem {np.size(nlp.x0)}")
    start_point = nlp.x0 if x0 is None else np.asarray(x0, dtype=float)
    if solver == "witkin-kass":
        from spacetime.solvers.witkin_kass import WitkinKassOptions, minimize

        settings = WitkinKassOptions.from_dict(options, where=f"{problem.name}: witkin-kass")
        build_time = time.perf_counter() - start
        start = time.perf_counter()
        result = minimize(nlp, start_point, settings, progress=progress)
        solution = _solution(problem, nlp, nodes, result.x, result.status, result.success, result.iterations,
                             time.perf_counter() - start, build_time, violation_tolerance, solver, result.log)
        return with_discretisation_error(problem, solution) if check_discretisation else solution
    recording = writer is not None or on_iteration is not None
    recorder = _SOLVERS.recorder(nlp) if recording else None
    if solver == "ipopt":
        settings = {**DEFAULT_IPOPT, "print_level": 5 if progress else 0, **(ipopt or {}), **(options or {})}
        if warm is not None:
            settings.update(RESUME_IPOPT)
        nlpsol, _ = _SOLVERS.solver(problem.name, nlp, settings, compiled,
                                    worth_compiling=problem.model.nv >= COMPILE_FROM_DOF, record=recording)
    else:
        nlpsol = _sqpmethod(problem.name, nlp, {**DEFAULT_SQPMETHOD, **(options or {})}, progress, recorder)
    multipliers = {} if warm is None else {"lam_x0": warm.lam_x, "lam_g0": warm.lam_g}
    build_time = time.perf_counter() - start
    record = None if writer is None else writer.record
    if on_iteration is not None:
        record = _reporting(record, on_iteration, nlpsol)
    result, solve_time = run_nlpsol(f"{problem.name}: {solver}", nlpsol, nlp, start_point, multipliers,
                                    recorder, record)
    stats = nlpsol.stats()
    if solver == "ipopt":
        refused_options(f"{problem.name}: ipopt", nlpsol, stats)
    iterations = reported_iterations(stats, solver)
    if writer is not None:
        writer.record(result["x"], result["lam_x"], result["lam_g"], iterations, force=True)
    solution = _solution(problem, nlp, nodes, np.array(result["x"]).ravel(), stats["return_status"],
                         bool(stats["success"]), iterations, solve_time, build_time,
                         violation_tolerance, solver, ())
    return with_discretisation_error(problem, solution) if check_discretisation else solution


PROGRESS_EVERY_S = 0.1  # s between two progress reports of a running solve


def _reporting(record, on_iteration: Callable[[dict], None], nlpsol: casadi.Function):
    """The iteration callback's target: `record` (a checkpoint's), then, at most every
    PROGRESS_EVERY_S, `on_iteration` with the solver's own record of the latest iteration (read
    from its stats while it runs: IPOPT's unscaled objective and constraint violation, and its
    barrier parameter; the decision vector is not looked at)."""
    started, last = time.perf_counter(), [-math.inf]

    def target(x, lam_x, lam_g, iteration):
        if record is not None:
            record(x, lam_x, lam_g, iteration)
        now = time.perf_counter()
        if now - last[0] < PROGRESS_EVERY_S:
            return
        last[0] = now
        iterations = nlpsol.stats().get("iterations", {})

        def latest(key):
            values = iterations.get(key)
            return float(values[-1]) if isinstance(values, list) and values else None
        on_iteration({"iteration": int(iteration), "objective": latest("obj"), "constraint_violation": latest("inf_pr"),
                      "barrier": latest("mu"), "elapsed_s": now - started})
    return target


def run_nlpsol(where: str, nlpsol: casadi.Function, nlp: NLP, x0: np.ndarray, multipliers: dict | None = None,
               recorder: IterateRecorder | None = None, record=None) -> tuple[dict, float]:
    """Call a CasADi solver on `nlp` from x0: (its result, the time it took). A failure inside
    the solver is a SolverError naming `where`; Ctrl-C stays a KeyboardInterrupt; `recorder`
    passes each iterate to `record` while it runs."""
    start = time.perf_counter()
    try:
        if recorder is not None:
            recorder.start(record)
        with interrupts.solver_call(deferred=recorder is not None):  # Ctrl-C is never swallowed by CasADi
            result = nlpsol(x0=x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg, **(multipliers or {}))
    except RuntimeError as exc:
        if "KeyboardInterrupt" in str(exc):  # Ctrl-C inside compiled code: CasADi reports it as an error
            raise KeyboardInterrupt from None
        raise SolverError(f"{where} failed: {str(exc).splitlines()[-1]}") from None
    finally:
        sys.stdout.flush()
        if recorder is not None:
            recorder.stop()
    return result, time.perf_counter() - start


def reported_iterations(stats: dict, solver: str = "ipopt") -> int:
    """The iteration count of a CasADi solver's `stats`, as far as the solver reported it.

    IPOPT's count is read from uninitialised memory when it stops before its first iterate
    (Invalid_Option: a linear solver it could not load gave -2062072128 and the like): it is
    trusted only within the iterates IPOPT passed to its intermediate callback (`iterations`,
    one entry per iterate from the start, and one more per return from the restoration phase),
    and is 0 when there were none."""
    count = stats.get("iter_count")
    if solver != "ipopt":
        return int(count) if isinstance(count, (int, np.integer)) and count >= 0 else 0
    record = stats.get("iterations")
    seen = max(len(record.get("obj", ())) - 1, 0) if isinstance(record, dict) else 0
    return int(count) if isinstance(count, (int, np.integer)) and 0 <= count <= seen else seen


def refused_options(where: str, nlpsol: casadi.Function, stats: dict) -> None:
    """A SolverError when IPOPT refused its options only when asked to solve (a library named by
    them that it could not load); the solver is then never used again."""
    if stats.get("return_status") == "Invalid_Option":
        _SOLVERS.refuse(nlpsol)
        raise SolverError(f"{where}: IPOPT refused its options when solving (Invalid_Option: a library they name, "
                          "hsllib or pardisolib, could not be loaded, or a choice this IPOPT lacks); "
                          "spacetime.solvers.options.available_linear_solvers() lists the linear solvers here")


def _sqpmethod(name: str, nlp: NLP, settings: dict, progress: bool,
               recorder: IterateRecorder | None = None) -> casadi.Function:
    options = {**settings, "print_time": False, "error_on_fail": False, "print_header": progress,
               "print_iteration": progress, "print_status": progress}
    if recorder is not None:
        options["iteration_callback"] = recorder
    options.setdefault("qpsol_options", QUIET_QPSOL.get(settings["qpsol"], {}))
    try:
        return casadi.nlpsol("spacetime", "sqpmethod", {"x": nlp.x, "f": nlp.f, "g": nlp.g}, options)
    except RuntimeError as exc:
        raise SolverError(f"{name}: sqpmethod could not be set up: {str(exc).splitlines()[-1]}") from None


def _solution(problem: Problem, nlp: NLP, nodes, x: np.ndarray, status: str, success: bool, iterations: int,
              solve_time: float, build_time: float, violation_tolerance: float, solver: str,
              log: tuple[dict, ...]) -> Solution:
    """The Solution of every solver: objective, violations and node-wise quantities at x."""
    evaluate = casadi.Function("nodes", [nlp.x], [nodes.q, nodes.v, nodes.a, nodes.tau, nodes.dt, nodes.time])
    q, v, a, tau, dt, t = (np.array(value) for value in evaluate(x))
    actuated = [problem.model.velocity_index(j) for j in problem.actuated]
    dt = float(dt.item())
    tau = _on_grid(tau[actuated, :].T, nodes.dynamics_nodes, nodes.n)
    forces = {frame: _on_grid(np.array(casadi.Function("force", [nlp.x], [f])(x)).T, nodes.dynamics_nodes, nodes.n)
              for frame, f in nodes.forces.items()}
    return Solution(
        problem=problem.name, status=status, success=success,
        iterations=iterations, solve_time_s=solve_time, build_time_s=build_time,
        **objective_and_violations(nlp, x, violation_tolerance), t=t.ravel(), q=q.T, v=v.T, a=a.T, tau=tau, dt=dt,
        joint_names=problem.model.joint_names, actuated=list(problem.actuated),
        dynamics_nodes=nodes.dynamics_nodes, x=x, solver=solver, log=log, forces=forces)


def objective_and_violations(nlp: NLP, x: np.ndarray, tolerance: float) -> dict:
    """objective, max_constraint_violation and violations (the largest first) of `nlp` at x.

    f and g are recomputed at x: when IPOPT stops before its first iterate (an invalid number at
    the start) it returns f = 0 and g = 0, which would look like a perfect solution.
    """
    f, g = casadi.Function("f_g", [nlp.x], [nlp.f, nlp.g])(x)
    g = np.array(g).ravel()
    excess = np.concatenate([[0.0], nlp.lbg - g, g - nlp.ubg, nlp.lbx - x, x - nlp.ubx])
    return {"objective": float(f), "max_constraint_violation": float(np.nan_to_num(excess, nan=np.inf).max()),
            "violations": _worst(nlp.violations(g, x, tolerance))}


def with_discretisation_error(problem: Problem, solution: Solution) -> Solution:
    """The solution with its `discretisation_error`; None (and a warning) where it cannot be had."""
    if not np.all(np.isfinite(solution.q)) or not np.all(np.isfinite(solution.v)):
        return solution
    try:
        error = discretisation_error(problem, solution)
    except SpacetimeError as exc:
        logging.getLogger(__name__).warning("%s: no discretisation error: %s", problem.name, exc)
        return solution
    return dataclasses.replace(solution, discretisation_error=error)


# The second barrier strategy of each multistart duration: a monotone barrier from a large mu
# takes shorter first steps than the adaptive one and so often ends in a different basin. The
# barrier is a homotopy on every inequality at once: while mu is large the iterates stay deep
# inside them (a swing foot well above the slope), so a contact touched in the first steps is not
# held on the way to the optimum. IPOPT's mu is in its scaled units (objective divided by its
# initial gradient); from mu = 100 on the compass walker, 1-5 of the ten starts reach the passive
# gait from either seed guess with either transcription, where mu = 1 failed the seed's finite
# differences from +-1 deg (0 of 10) and 1000 mostly ends at the duration bound (README, Solvers).
CAREFUL_BARRIER = {"mu_strategy": "monotone", "mu_init": 100.0}
DURATION_STRETCH = (0.6, 0.8, 1.0, 1.25, 1.5)
# The order the starts run in, by what has worked: on the seed's walker (100 trapezoidal nodes)
# the monotone barrier reached the passive gait from 4 of the 5 stretches from either seed guess
# and the adaptive one from none, and the 0.8 stretch was the quickest from both guesses (38
# iterations from +-1 deg, 217 from +-30 deg), then 1.0 (133, 222) and 1.25; 0.6 failed from
# +-30 deg after 560 iterations. With a certificate the multistart stops at the first start that
# reaches the objective's lower bound, so the order decides the cost, never the answer's quality.
STRETCH_ORDER = (0.8, 1.0, 1.25, 0.6, 1.5)
BARRIER_ORDER = (("monotone", CAREFUL_BARRIER), ("adaptive", {}))
# A start is a certified global optimum when it converged and its objective is within this of the
# problem's lower bound (absolute, in the objective's units). IPOPT's tol (1e-10) is on the scaled
# problem, whose objective its gradient-based scaling divides by about its largest initial
# gradient (about 1e4 on the seed's walker): 1e-10 x 1e4 = 1e-6 is what converged means in the
# objective's own units. The passive gait ends at 1e-15 to 1e-20 (N m)^2; the walker's other
# minima lie at 1.9 and above.
CERTIFICATE_TOLERANCE = 1e-6


def certifies(solution: Solution, lower_bound: float | None, tolerance: float = CERTIFICATE_TOLERANCE,
              violation_tolerance: float = 1e-6) -> bool:
    """Whether `solution` is a certified global optimum: the solver converged, it is feasible (its
    largest constraint violation within `violation_tolerance`) and its objective is within
    `tolerance` of `lower_bound` (`Problem.lower_bound`; None, unknown: never)."""
    return (lower_bound is not None and solution.success
            and solution.max_constraint_violation <= violation_tolerance
            and solution.objective <= lower_bound + tolerance)


def certificate_text(multistart: dict) -> str | None:
    """'certified global optimum: ...' for a multistart whose start certified, else None."""
    index = multistart.get("certified_start")
    if index is None:
        return None
    return (f"certified global optimum: start {index + 1} of {len(multistart['order'])} reached the objective's "
            f"lower bound {multistart['lower_bound']:g} within {multistart['tolerance']:g}")


def solve_multistart(problem: Problem, guess: Guess, durations: list[float] | None = None,
                     ipopt: dict | None = None, progress: bool = True, compiled: bool | None = None, *,
                     solver: str = "ipopt", options: dict | None = None,
                     checkpoint: str | os.PathLike | None = None,
                     resume_from: str | os.PathLike | None = None, workers: int = 1,
                     certify: bool = True, certificate_tolerance: float = CERTIFICATE_TOLERANCE) -> Solution:
    """Solve from `guess` stretched to several durations, with two barrier strategies each; stop at
    the first start that is a certified global optimum, else keep the lowest objective among the
    successful solves; then polish it.

    With another `solver` (see `solve`), one start per duration with its `options`, no polish
    (the barrier strategies and the scaling are IPOPT's).

    The Solution returned is the polished best one; its iterations and times are the totals of
    every solve, `starts` lists each start that ran and how it ended, and `multistart` records
    the order of the starts, the objective's lower bound and the start that certified (if any).

    Why: periodic gait problems have local minima that one local solve cannot escape (on the
    compass walker: a gait whose swing foot grazes the slope, standing still with tiny steps, or
    a slow step at the duration bound), and which basin IPOPT ends in depends on its first steps.
    The duration is the decision that decides the basin most, so the guess is stretched in time
    (its shape kept) to `durations` (default: the guess's own duration times 0.8, 1, 1.25, 0.6
    and 1.5, in that order, clipped to the Duration bounds). The starts run monotone barrier
    first (STRETCH_ORDER, BARRIER_ORDER). The polish re-solves from the best point without
    IPOPT's gradient-based scaling, so that the objective is converged in its own units (with
    the scaling, tol applies to an objective divided by its initial gradient, often 1e4-1e6).

    Certificate (`certify`): when every objective term declares a lower bound
    (`Problem.lower_bound`; a sum of squares: 0), a start that converges to within
    `certificate_tolerance` of it is a global optimum (`certifies`): no other start can do
    better, and the remaining ones are not run. Without a bound every start runs.

    `workers` > 1 solves the starts in that many worker processes at once (forked from this one,
    so the problem and the solvers already built are theirs without rebuilding; POSIX only). The
    answer is the serial one whatever the number: starts are taken in order, a later start's
    result waits for the earlier ones, and the first certified start in the order wins (the
    others still running are stopped), so `starts` and the Solution are those of `workers = 1`.

    Every start has the same NLP structure, so its derivatives are generated once (see `solve`,
    whose `compiled` this passes on) and each start costs its IPOPT iterations.

    `checkpoint`: a file recording the finished starts and the running start's latest iterate
    (with workers > 1, the finished starts only); `resume_from`: such a file (possibly the same),
    whose finished starts are not solved again and whose interrupted start goes on from its
    iterate (`spacetime.nlp.checkpoint`).
    """
    lower, upper = problem.duration_bounds()
    n = guess.q.shape[1]
    if durations is None:
        own = guess.dt * (n - 1)
        durations = list(dict.fromkeys(float(np.clip(own * s, max(lower, 1e-3), upper)) for s in STRETCH_ORDER))
    if not durations or any(not (d > 0) for d in durations):
        raise SolverError(f"{problem.name}: multistart durations must be positive, got {durations!r}")
    # A start stretched to an absurd duration is not refused by the duration constraint until
    # IPOPT has moved it there; a stopped solve would then re-integrate ages (the error check).
    check_bound(problem.name, "multistart durations", np.asarray(durations, dtype=float), MAX_DURATION, "s",
                error=SolverError)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SolverError(f"{problem.name}: multistart workers must be a positive integer, got {workers!r}")
    if not (isinstance(certificate_tolerance, (int, float)) and certificate_tolerance >= 0):
        raise SolverError(f"{problem.name}: certificate_tolerance must be a non-negative number, got "
                          f"{certificate_tolerance!r}")
    check_solver(solver)
    variants = BARRIER_ORDER if solver == "ipopt" else (("-", {}),)
    plan = [(duration, barrier, barrier_options) for barrier, barrier_options in variants for duration in durations]
    bound = problem.lower_bound() if certify else None
    record = {"order": [[d, b] for d, b, _ in plan], "lower_bound": bound,
              "tolerance": None if bound is None else float(certificate_tolerance), "certified_start": None,
              "workers": workers}
    starts, best, totals = [], None, [0, 0.0, 0.0]  # iterations, solve and build time of all solves

    def stretched(duration: float) -> Guess:  # the same shape, slower or faster
        return Guess(q=guess.q, dt=duration / (n - 1),
                     v=None if guess.v is None else guess.v * (guess.dt * (n - 1) / duration))

    writer, resumed = _multistart_checkpoint(problem, stretched(durations[0]), plan, checkpoint, resume_from)
    if resumed is not None:  # the finished starts as they ended, the best one's solution rebuilt from its x
        starts, totals = list(resumed.multistart["starts"]), list(resumed.multistart["totals"])
        if resumed.multistart["best"] is not None:
            index = resumed.multistart["best"]
            best = _solution_at(problem, stretched(starts[index]["duration_s"]), resumed.best_x, starts[index],
                                index, solver)
            record["certified_start"] = resumed.multistart.get("certified")
    max_iter = int({**DEFAULT_IPOPT, **(ipopt or {}), **(options or {})}.get("max_iter", 1000))
    display = Progress(progress, total=max_iter)
    # Forked workers need POSIX, and a process that may have children (not a daemonic pool worker)
    parallel = workers > 1 and os.name == "posix" and not _daemonic()
    resumed_start = None if resumed is None or resumed.x is None else resumed.multistart["start"]

    def run(index: int, on_iteration) -> Solution:  # one start, here or in a worker process
        duration, _, barrier_options = plan[index]
        return solve(problem, stretched(duration), {**(ipopt or {}), **barrier_options}, progress=False,
                     check_discretisation=False, compiled=compiled, solver=solver, options=options,
                     checkpoint=None if parallel else writer, resume_from=resumed if index == resumed_start else None,
                     on_iteration=on_iteration)

    def label(index: int) -> str:
        duration, barrier, _ = plan[index]
        return f"start {index + 1:2d}: duration {duration:.3f} s, {barrier:8s} barrier"

    def short(index: int) -> str:  # a bar's name
        duration, barrier, _ = plan[index]
        return f"start {index + 1:2d} {duration:.2f} s {barrier[:4]}"

    pending = [index for index in range(len(plan))
               if not (index < len(starts) and (best is not None or index < len(plan) - 1))]
    if record["certified_start"] is not None:
        pending = []  # certified before the checkpoint: nothing left to run
    pool = _Workers(workers, run, display, label, short) if parallel and len(pending) > 1 else None
    solution = None
    try:
        for index in pending:
            del starts[index:]
            if writer is not None:
                writer.multistart = {"plan": [[d, b] for d, b, _ in plan], "starts": starts, "start": index,
                                     "best": None if best is None else _start_of(best), "totals": totals,
                                     "certified": None}
            if pool is not None:
                solution = pool.result(index, pending)
            else:
                display.begin(index, label(index), short=short(index))
                solution = run(index, (lambda info, index=index: display.update(index, info)) if display.mode != "quiet"
                               else None)
                display.end(index)
            duration, barrier, _ = plan[index]
            totals = [t + x for t, x in zip(totals, (solution.iterations, solution.solve_time_s, solution.build_time_s))]
            starts.append({"duration_s": duration, "barrier": barrier, "status": solution.status,
                           "iterations": solution.iterations, "objective": solution.objective,
                           "period_s": solution.period, "max_abs_torque": solution.max_abs_torque})
            certified = certifies(solution, bound, certificate_tolerance)
            display.line(f"{label(index)} -> {solution.status}, {solution.iterations} iterations, objective "
                         f"{solution.objective:.4g}, period {solution.period:.4f} s"
                         + (" (certified: the objective's lower bound)" if certified else ""))
            if solution.success and (certified or best is None or solution.objective < best.objective):
                best = dataclasses.replace(solution, starts=({"index": index},))  # which start, for the checkpoint
            if certified:
                record["certified_start"] = index
            if writer is not None:  # this start is finished: it is not solved again on resuming
                writer.best_x = None if best is None else best.x
                writer.multistart = {**writer.multistart, "starts": starts, "start": index + 1,
                                     "best": None if best is None else _start_of(best), "totals": totals,
                                     "certified": record["certified_start"]}
                writer.record(None, None, None, 0, force=True)
            if certified:
                break
    finally:
        if pool is not None:
            pool.close()
        display.close()
    if record["certified_start"] is not None and progress:
        skipped = len(plan) - len(starts)
        print(f"{certificate_text(record)}; {skipped} of {len(plan)} starts not needed", flush=True)
    if best is None or solver != "ipopt":
        return with_discretisation_error(problem, dataclasses.replace(
            best or solution, starts=tuple(starts), iterations=totals[0], solve_time_s=totals[1], build_time_s=totals[2],
            multistart=record))
    polish = {**(ipopt or {}), "nlp_scaling_method": "none"}
    polished = solve(problem, Guess(q=best.q.T.copy(), dt=best.dt), polish, progress=False, x0=best.x,
                     check_discretisation=False, compiled=compiled)
    if not polished.success or polished.objective > best.objective:
        polished = dataclasses.replace(best, iterations=0, solve_time_s=0.0, build_time_s=0.0)  # keep the best start
    if progress:
        print(f"best of {len(starts)} starts: objective {polished.objective:.4g}, period {polished.period:.6f} s, "
              f"largest torque {polished.max_abs_torque:.3g} N m", flush=True)
    return with_discretisation_error(problem, dataclasses.replace(
        polished, starts=tuple(starts), iterations=totals[0] + polished.iterations,
        solve_time_s=totals[1] + polished.solve_time_s, build_time_s=totals[2] + polished.build_time_s,
        multistart=record))


def _daemonic() -> bool:
    import multiprocessing

    return bool(multiprocessing.current_process().daemon)


class _Workers:
    """A multistart's starts solved in forked worker processes, at most `workers` at once.

    `result(index, order)` returns start `index`'s Solution, keeping the workers busy with the
    next starts of `order` meanwhile; their progress reaches `display`. A worker's exception is
    raised again here. `close` stops the workers still running (a start that is not needed)."""

    def __init__(self, workers: int, run, display: Progress, label, short):
        import multiprocessing

        self.context = multiprocessing.get_context("fork")
        self.workers, self.run, self.display, self.label, self.short = workers, run, display, label, short
        self.running: dict[int, tuple] = {}  # index -> (process, connection)
        self.done: dict[int, tuple[str, object]] = {}

    def _child(self, index: int, connection) -> None:
        import signal

        signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle: it stops us
        try:
            quiet = self.display.mode == "quiet"
            solution = self.run(index, None if quiet else (lambda info: connection.send(("progress", info))))
            connection.send(("done", solution))
        except BaseException as exc:  # noqa: B036 - sent to the parent, which raises it
            try:
                connection.send(("error", exc))
            except Exception:  # noqa: BLE001 - an exception that does not pickle
                connection.send(("error", SolverError(f"start {index + 1}: {type(exc).__name__}: {exc}")))
        finally:
            connection.close()
            os._exit(0)  # no cleanup of the parent's state copied into this process

    def _fill(self, order: list[int]) -> None:
        for index in order:
            if len(self.running) >= self.workers:
                return
            if index in self.running or index in self.done:
                continue
            receiving, sending = self.context.Pipe(duplex=False)
            process = self.context.Process(target=self._child, args=(index, sending), daemon=True)
            process.start()
            sending.close()
            self.running[index] = (process, receiving)
            self.display.begin(index, self.label(index), short=self.short(index))

    def result(self, index: int, order: list[int]) -> Solution:
        from multiprocessing.connection import wait

        while index not in self.done:
            self._fill(order[order.index(index):])
            by_connection = {connection: i for i, (_, connection) in self.running.items()}
            for connection in wait(list(by_connection)):
                i = by_connection[connection]
                try:
                    kind, value = connection.recv()
                except EOFError:  # the worker died without a word (killed, out of memory)
                    kind, value = "error", SolverError(f"start {i + 1}: its worker process ended without a result")
                if kind == "progress":
                    self.display.update(i, value)
                    continue
                process, _ = self.running.pop(i)
                connection.close()
                process.join()
                self.display.end(i)
                self.done[i] = (kind, value)
        kind, value = self.done.pop(index)
        if kind == "error":
            raise value
        return value

    def close(self) -> None:
        for index, (process, connection) in self.running.items():
            process.terminate()
            process.join()
            connection.close()
            self.display.end(index)
        self.running.clear()


def _start_of(best: Solution) -> int:
    return best.starts[0]["index"]


def _multistart_checkpoint(problem: Problem, guess: Guess, plan: list, checkpoint, resume_from
                           ) -> tuple[CheckpointWriter | None, Checkpoint | None]:
    """The writer of a multistart's checkpoint, and the checkpoint it resumes from (checked)."""
    if checkpoint is None and resume_from is None:
        return None, None
    fingerprint = problem.build(guess)[0].fingerprint()
    writer = None if checkpoint is None else CheckpointWriter(checkpoint, problem.name, fingerprint, "multistart")
    if resume_from is None:
        return writer, None
    resumed = load_checkpoint(resume_from).check(problem.name, fingerprint, "multistart")
    if resumed.multistart.get("plan") != [[d, b] for d, b, _ in plan]:
        raise ResultsError(f"{resumed.path}: checkpoint of a multistart with other starts (durations or "
                           "solver); resume with the same settings, or delete the checkpoint")
    if writer is not None:
        writer.best_x = resumed.best_x
    return writer, resumed


def _solution_at(problem: Problem, guess: Guess, x: np.ndarray, summary: dict, index: int, solver: str) -> Solution:
    """The Solution at a finished start's x, as its summary says it ended (a resumed multistart)."""
    nlp, nodes = problem.build(guess)
    solution = _solution(problem, nlp, nodes, x, summary["status"], True, summary["iterations"], 0.0, 0.0,
                         1e-6, solver, ())
    return dataclasses.replace(solution, starts=({"index": index},))


def _worst(violations: list[dict], count: int = 50) -> list[dict]:
    """The `count` largest violations, largest first: what a user must fix first."""
    def excess(v: dict) -> float:
        return max(v["lower"] - v["value"], v["value"] - v["upper"])
    return sorted(violations, key=excess, reverse=True)[:count]


def _on_grid(values: np.ndarray, at: tuple[int, ...], n: int) -> np.ndarray:
    """Values known at nodes `at`, on the whole grid: linear extrapolation to the missing ends.

    Only for display and files: at the end nodes of a finite-difference phase no dynamics is
    imposed (they are impact instants), so there is no torque to report there.
    """
    full = np.empty((n, values.shape[1]))
    full[list(at)] = values
    for k in range(n):
        if k not in at:
            i, j = (at[0], at[1]) if k < at[0] else (at[-1], at[-2])
            full[k] = values[at.index(i)] + (k - i) / (j - i) * (values[at.index(j)] - values[at.index(i)])
    return full
