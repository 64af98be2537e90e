"""The spacetime-constraints iteration of Witkin & Kass (1988), on the NLP a problem assembles.

Each iteration, from the motion S (the decision vector), with R the objective, H the Hessian of
its quadratic model and C, J the constraint violations and their Jacobian:

1. the objective step: a Newton step on the model alone, H s_a = -dR/dS;
2. the projection step: the least-norm s_b that puts the combined step on the constraints'
   linearisation, J (s_a + s_b) + C = 0;

then S <- S + alpha (s_a + s_b), alpha from a line search on an exact-penalty merit function. It
stops when the constraints hold and the projection undoes the objective step (s_a + s_b = 0):
lowering the objective further would require violating the constraints.

Two options decide what H is and how inequalities enter; the defaults were chosen by
measurement on the seed's downhill walk (README, "Solvers"):
- `hessian="lagrangian"` (default): H is the Hessian of R + y^T C, y the multipliers of the
  previous projection, so the constraints' curvature is in the model and the iteration converges
  quadratically (it is then Newton's method on the optimality conditions, an SQP step written as
  the two steps). `hessian="objective"` is the seed's: R's Hessian alone. Its fixed points are
  the same, but with curved constraints (the periodicity through the heel strike, the
  trapezoidal rule's dt (v_k + v_k+1)) and their multipliers of 1e3-1e5, the missing curvature
  makes it converge only linearly, ending next to, not at, a minimum.
- `inequalities="barrier"` (default): each inequality row (bounded variables too) becomes an
  equality on a slack inside a log barrier whose weight mu falls from 1 to 1e-11
  (`_interior`), so every step stays strictly inside the inequalities, IPOPT-fashion.
  `inequalities="active-set"`: rows are added when a step would violate them and dropped when
  their multipliers pull away. Held by an active set, a swing foot that touches the slope in the
  first steps stays there, and the iteration ends in the grazing-foot local minimum (0.59 s);
  with the barrier, from either seed guess, it ends in the passive gait.

Choices, and why:
- The least norm of s_b is measured with H (made positive definite where the step needs it),
  not the plain Euclidean norm: the projection then spoils the objective as little as possible,
  and S + s_a + s_b is the minimiser of the quadratic model on the linearised constraints. With
  the Euclidean norm the fixed points of the iteration are not optima unless H is a multiple of
  the identity.
- C and J are evaluated at S, the point the whole step starts from, so J (s_a + s_b) + C = 0
  predicts that the constraints hold after the step. The seed paper (Brogan, Granata & Sheth)
  writes that they are evaluated after step 1; with that reading the linearisation predicts a
  violation -J s_a after the step and the iteration's fixed points violate curved constraints.
- s_b is the solution of a sparse KKT system; the same matrix gives s_a + s_b directly, which is
  what is solved: where H is singular (angles and velocities on which the torques depend only
  through the constraints) s_a and s_b are each of order 1/regularisation and cancel.
- H is regularised by adding delta I. The objective's Hessian is made positive definite (its
  inertia from a sparse LU with diagonal pivots); the Lagrangian's, indefinite in the full space
  wherever the multipliers are large, only on the constraints' tangent space: delta is the
  smallest that gives the KKT matrix n positive eigenvalues (IPOPT's inertia correction).
  delta is lowered again (by 3 per iteration) when it is not needed.
- The active set's KKT system has a small -eps I block with the previous multipliers on the
  right (a proximal step on the multipliers): near-dependent active rows (a swing foot grazing
  the slope at neighbouring nodes) then get bounded multipliers; the fixed points are unchanged.
  With slacks every row has its own -1 in J, so the barrier's system is solved with eps = 0.
- Merit: R + rho * (sum of constraint violations), backtracking from the full step (in the
  barrier, from the largest step that keeps 1% of each slack's distance to its bound), with one
  second-order correction (a projection of the violation at the trial point) before the first
  halving, against the curvature of the constraints. Active set: rho at least 1.1 times the
  largest multiplier; barrier: rho from the step's predicted decrease (Nocedal & Wright 18.36),
  since the slacks' multipliers mu / gap grow huge near their bounds; in the barrier, while the
  violation is below 1e-4 of the first, a descent step is also accepted on the objective's own
  Armijo test if the violation stays that small (IPOPT's switching condition; without it the
  penalty rejects full steps whose violation grows as alpha^2 and the B-spline walker crawls
  at 3 N m for 1000 iterations). After a failed line
  search the iteration is retried with a 10x larger delta (shorter, more gradient-like steps),
  up to `max_line_search_failures` times in a row; in the barrier a step the line search cut
  below a tenth also starts the next with a 10x larger delta (Levenberg-Marquardt damping).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import casadi
import numpy as np
from spacetime._lazy import lazy_module
sparse = lazy_module("scipy.sparse")  # SciPy imported when the solver runs
sparse_linalg = lazy_module("scipy.sparse.linalg")

from spacetime.errors import SolverError
from spacetime.nlp.nlp import NLP


BOUND_RELAXATION = 1e-8
CHOICES = {"hessian": ("lagrangian", "objective"), "inequalities": ("barrier", "active-set")}


@dataclass(frozen=True)
class WitkinKassOptions:
    """Settings of the iteration; `spacetime.solvers.solve(..., options={...})` takes these keys."""

    max_iter: int = 1000
    constr_viol_tol: float = 1e-10    # largest constraint violation at convergence
    step_tol: float = 1e-9            # |s_a + s_b|_inf / (1 + |S|_inf) at convergence
    max_active_set_changes: int = 30  # re-solves per iteration while the active set settles
    armijo: float = 1e-4              # sufficient decrease of the merit function
    min_alpha: float = 1e-12          # below this the line search has failed
    second_order_correction: bool = True
    initial_regularization: float = 1e-12  # first delta, times the largest |H_ii|
    max_line_search_failures: int = 8  # in a row, each retried with a 10x larger delta
    dual_regularization: float = 1e-6  # eps of the KKT system, times the largest |H_ii|
    hessian: str = "lagrangian"       # or "objective": the seed's H, the objective's alone
    inequalities: str = "barrier"     # or "active-set"
    barrier_init: float = 1.0         # mu of the log barrier on the inequalities' slacks, first
    barrier_final: float = 1e-11      # ... and last

    @classmethod
    def from_dict(cls, options: dict | None, where: str = "witkin-kass") -> "WitkinKassOptions":
        accepted = [f.name for f in dataclasses.fields(cls)]
        options = dict(options or {})
        for key, value in options.items():
            if key not in accepted:
                raise SolverError(f"{where}: unknown option '{key}'; accepted: {', '.join(accepted)}")
            default = getattr(cls, key)
            if key in CHOICES:
                if value not in CHOICES[key]:
                    raise SolverError(f"{where}: option '{key}' must be one of {', '.join(CHOICES[key])}, got {value!r}")
            elif isinstance(default, bool):
                if not isinstance(value, bool):
                    raise SolverError(f"{where}: option '{key}' must be true or false, got {value!r}")
            elif isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise SolverError(f"{where}: option '{key}' must be a positive number, got {value!r}")
            elif isinstance(default, int) and int(value) != value:
                raise SolverError(f"{where}: option '{key}' must be an integer, got {value!r}")
        return cls(**{k: (int(v) if isinstance(getattr(cls, k), int) and not isinstance(v, (bool, str)) else v)
                      for k, v in options.items()})


@dataclass(frozen=True)
class WitkinKassResult:
    """How the iteration ended; `log` has one entry per iteration (see `minimize`)."""

    x: np.ndarray
    status: str
    success: bool
    iterations: int
    log: tuple[dict, ...]


class _Csc:
    """A casadi sparse output as a scipy CSC matrix (the pattern is fixed, the values change)."""

    def __init__(self, pattern: casadi.Sparsity):
        colind, row = pattern.get_ccs()
        self.shape, self.indptr, self.indices = pattern.shape, np.array(colind), np.array(row)

    def __call__(self, value: casadi.DM) -> sparse.csc_matrix:
        return sparse.csc_matrix((np.array(value.nonzeros(), dtype=float), self.indices, self.indptr),
                                 shape=self.shape)


class _Rows:
    """Every row with a finite bound: the constraints g, then the bounded variables.

    Equality rows (lower == upper) are always in the step's linearisation; the others are
    inequalities that the active set adds and drops.
    """

    def __init__(self, nlp: NLP):
        lbg, ubg, lbx, ubx = nlp.lbg, nlp.ubg, nlp.lbx, nlp.ubx
        self.m = len(lbg)
        bounded = np.flatnonzero(np.isfinite(lbx) | np.isfinite(ubx))
        self.variables = bounded
        self.lower = np.concatenate([lbg, lbx[bounded]])
        self.upper = np.concatenate([ubg, ubx[bounded]])
        kept = np.isfinite(self.lower) | np.isfinite(self.upper)
        self.equality = np.flatnonzero(kept & (self.lower == self.upper))
        self.inequality = np.flatnonzero(kept & (self.lower != self.upper))
        self.is_inequality = np.zeros(len(self.lower), dtype=bool)
        self.is_inequality[self.inequality] = True
        self._selector = sparse.csc_matrix((np.ones(len(bounded)), (np.arange(len(bounded)), bounded)),
                                           shape=(len(bounded), len(lbx)))

    def values(self, g: np.ndarray, x: np.ndarray) -> np.ndarray:
        return np.concatenate([g, x[self.variables]])

    def jacobian(self, jg: sparse.csc_matrix) -> sparse.csr_matrix:
        return sparse.vstack([jg, self._selector]).tocsr()

    def excess(self, c: np.ndarray) -> np.ndarray:
        """How far each row is outside its bounds (0 inside)."""
        with np.errstate(invalid="ignore"):
            return np.maximum(0.0, np.maximum(self.lower - c, c - self.upper))


def _regularised(H: sparse.csc_matrix, previous: float, minimum: float = 0.0,
                 scale: float | None = None) -> tuple[sparse.csc_matrix, float]:
    """H + delta I, positive definite, with the smallest delta tried (after IPOPT's rule).

    Positive definiteness is read from the pivots of a sparse LU with diagonal pivoting
    (symmetric mode): for a symmetric matrix they are the D of L D L^T, whose signs are its
    inertia (Sylvester)."""
    n = H.shape[0]
    identity = sparse.identity(n, format="csc")
    scale = scale or max(1.0, float(np.abs(H.diagonal()).max(initial=0.0)))
    smallest = 1e-12 * scale
    delta = 0.0 if previous == 0.0 else max(smallest, previous / 3)
    delta = max(delta, minimum)
    while True:
        candidate = (H + delta * identity).tocsc()
        if _positive_definite(candidate):
            return candidate, delta
        delta = smallest * 100 if delta == 0.0 else delta * 8
        if delta > 1e20 * scale:
            raise SolverError("witkin-kass: the objective's Hessian could not be made positive definite")


def _positive_definite(A: sparse.csc_matrix) -> bool:
    return _positive_pivots(A) == A.shape[0]


def _positive_pivots(A: sparse.csc_matrix) -> int:
    """How many eigenvalues of the symmetric A are positive (-1: unknown, a zero or off-diagonal
    pivot), read from the pivots of a sparse LU with diagonal pivoting (Sylvester's law of inertia)."""
    try:
        lu = sparse_linalg.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                options={"SymmetricMode": True})
    except RuntimeError:  # an exactly zero pivot: singular
        return -1
    if not np.array_equal(lu.perm_r, lu.perm_c):
        return -1
    return int(np.count_nonzero(lu.U.diagonal() > 0))


def _kkt_solve(H: sparse.csc_matrix, J: sparse.csr_matrix, rhs_x: np.ndarray, rhs_c: np.ndarray,
               eps: float, y_previous: np.ndarray, inertia: bool = False, exact: bool = False):
    """Solve [H J^T; J -eps I] [d; y] = [rhs_x; rhs_c - eps y_previous] by sparse LU.

    The -eps I block with the previous multipliers on the right (a proximal step on the
    multipliers) keeps the system solvable and the multipliers bounded when active rows are
    nearly dependent (a swing foot grazing the slope at neighbouring nodes), and changes no
    fixed point: at d = 0 with y = y_previous the rows hold exactly. Rows of J that are zero (a
    clearance condition behind the stance foot, where it cannot bind) are left out, y = 0.
    With `exact`, the system is solved with eps = 0 when that is not singular (the rows then
    hold exactly in the linearisation; eps still serves the inertia test).
    Returns d, y and a function that solves for d with other right-hand sides."""
    n, m = H.shape[0], J.shape[0]
    nonzero = np.flatnonzero(np.diff(J.indptr) > 0)
    Jn = J[nonzero]
    K = sparse.bmat([[H, Jn.T], [Jn, -eps * sparse.identity(len(nonzero))]], format="csc")
    if inertia and _positive_pivots(K) != n:
        return None
    lu = None
    if exact:
        try:
            lu = sparse_linalg.splu(sparse.bmat([[H, Jn.T], [Jn, None]], format="csc"))
            eps = 0.0
        except RuntimeError:
            pass
    try:
        lu = lu or sparse_linalg.splu(K)
    except RuntimeError:
        raise SolverError("witkin-kass: the linearised constraints could not be solved (singular system)") from None

    def solve(a: np.ndarray, b: np.ndarray, shift: np.ndarray):
        solution = lu.solve(np.concatenate([a, b[nonzero] - eps * shift[nonzero]]))
        y = np.zeros(m)
        y[nonzero] = solution[n:]
        return solution[:n], y

    d, y = solve(rhs_x, rhs_c, y_previous)
    return d, y, lambda a, b: solve(a, b, np.zeros(m))[0]


def minimize(nlp: NLP, x0: np.ndarray | None = None, options: WitkinKassOptions | dict | None = None,
             progress: bool = False) -> WitkinKassResult:
    """Run the Witkin-Kass iteration on `nlp` from `x0` (default: the NLP's guess).

    The log has, per iteration: `iteration`, `objective`, `violation` (largest constraint
    violation, bounds included), `objective_step` (|s_a|_inf, the Newton step on R alone),
    `projection_step` (|s_b|_inf), `step` (|s_a + s_b|_inf), `alpha` (the line search's
    fraction), `regularisation` (delta added to H), `active` (inequality rows in the active set;
    barrier: rows within 1e-6 of a bound), `penalty` (rho of the merit function) and `time_s`
    since the start; with the barrier also `barrier` (mu) and `barrier_error` (the barrier
    problem's optimality error, mu is lowered when it is below 10 mu).
    """
    settings = options if isinstance(options, WitkinKassOptions) else WitkinKassOptions.from_dict(options)
    if settings.inequalities == "barrier" and len(_Rows(nlp).inequality):
        return _interior(nlp, nlp.x0 if x0 is None else x0, settings, progress)
    x_sym = nlp.x
    f_sym, g_sym = nlp.f, nlp.g
    # The curvature of the step's quadratic model: the objective's (the seed's), or the Lagrangian's
    # f + y^T g with the multipliers y of the previous projection (the constraints' curvature too).
    y_sym = nlp.symbols.sym("y", g_sym.numel())
    lagrangian = f_sym + (casadi.dot(y_sym, g_sym) if settings.hessian == "lagrangian" else 0)
    H_sym = casadi.hessian(lagrangian, x_sym)[0]
    grad_sym = casadi.gradient(f_sym, x_sym)
    J_sym = casadi.jacobian(g_sym, x_sym)
    derivatives = casadi.Function("wk_derivatives", [x_sym, y_sym], [f_sym, grad_sym, H_sym, g_sym, J_sym])
    values = casadi.Function("wk_values", [x_sym], [f_sym, g_sym])
    hessian, jacobian = _Csc(derivatives.sparsity_out(2)), _Csc(derivatives.sparsity_out(4))
    rows = _Rows(nlp)

    def merit_terms(x):
        f, g = values(x)
        return float(f), rows.excess(rows.values(np.array(g).ravel(), x))

    x = np.array(nlp.x0 if x0 is None else x0, dtype=float).ravel()
    x = np.clip(x, nlp.lbx, nlp.ubx)
    active: dict[int, float] = {}  # inequality row -> the bound it is held at
    delta, rho, log, start = 0.0, 0.0, [], time.perf_counter()
    multipliers = np.zeros(len(rows.lower))
    boost, failures = 0.0, 0  # after a failed line search: a larger delta, shorter steps
    status, success = "Maximum_Iterations_Exceeded", False
    if progress:
        print(f"witkin-kass: {x.size} variables, {len(rows.equality)} equality and "
              f"{len(rows.inequality)} inequality rows (bounds included)")
        print(" iter    objective    violation   |s_a|      |s_b|      |step|     alpha     delta    active")
    for iteration in range(settings.max_iter + 1):
        f, grad, H, g, Jg = derivatives(x, multipliers[:rows.m])
        f, grad, g = float(f), np.array(grad).ravel(), np.array(g).ravel()
        c = rows.values(g, x)
        excess = rows.excess(c)
        if not (math.isfinite(f) and np.all(np.isfinite(grad)) and np.all(np.isfinite(c))):
            status = "Non_Finite_Values"
            break
        violation = float(excess.max(initial=0.0))
        if iteration == settings.max_iter:
            break
        J = rows.jacobian(jacobian(Jg))
        H = hessian(H)
        if iteration == 0:  # a cautious start: delta decays by 3 per iteration from this
            delta = settings.initial_regularization * max(1.0, float(np.abs(H.diagonal()).max(initial=0.0)))
        for row in np.flatnonzero((excess > 0) & rows.is_inequality):
            active[int(row)] = rows.lower[row] if c[row] < rows.lower[row] else rows.upper[row]
        try:
            if settings.hessian == "objective":
                H, delta = _regularised(H, delta, boost)
                eps = settings.dual_regularization / max(1.0, float(np.abs(H.diagonal()).max(initial=0.0)))
                # Step 2: the least-H-norm projection onto the linearised active rows, J (s_a + s_b) + C = 0.
                step, y, working, resolve = _active_set_step(H, J, grad, c, rows, active, multipliers, eps, settings)
            else:
                H, delta, (step, y, working, resolve) = _convexified_step(H, J, grad, c, rows, active, multipliers,
                                                                          delta, boost, settings)
        except SolverError:  # a singular KKT system or no usable delta: the iteration cannot go on
            status = "Step_Failed"
            break
        # Step 1 (logged): the Newton step on the model's curvature alone, H s_a = -dR/dS.
        s_a = _newton_step(H, grad)
        s_b = step - s_a
        multipliers = np.zeros(len(c))
        multipliers[working] = y

        # Merit R + rho |violation|_1: rho large enough that the step is a descent direction.
        violation_1 = float(excess.sum())
        rho = max(rho, 1.1 * np.abs(y).max(initial=0))
        slope = float(grad @ step) + rho * (rows.excess(c + J @ step).sum() - violation_1)
        scale = 1.0 + np.abs(x).max()
        record = {"iteration": iteration, "objective": f, "violation": violation,
                  "objective_step": float(np.abs(s_a).max(initial=0)), "projection_step": float(np.abs(s_b).max(initial=0)),
                  "step": float(np.abs(step).max(initial=0)), "regularisation": delta, "active": len(active),
                  "penalty": rho}
        if violation <= settings.constr_viol_tol and record["step"] <= settings.step_tol * scale:
            # The last step too, if it keeps the constraints: near a solution it is the most exact.
            alpha = 1.0 if merit_terms(x + step)[1].max(initial=0.0) <= settings.constr_viol_tol else 0.0
            x = x + alpha * step
            _append(log, record, progress, start, alpha=alpha)
            status, success = "Solve_Succeeded", True
            break
        merit = f + rho * violation_1
        alpha, trial = 1.0, None
        while alpha >= settings.min_alpha:
            candidate = x + alpha * step
            f_new, excess_new = merit_terms(candidate)
            if f_new + rho * excess_new.sum() <= merit + settings.armijo * alpha * min(slope, 0.0):
                trial = candidate
                break
            if alpha == 1.0 and settings.second_order_correction and working.size:
                corrected = _second_order_correction(candidate, rows, working, active, resolve, values)
                f_soc, excess_soc = merit_terms(corrected)
                if f_soc + rho * excess_soc.sum() <= merit + settings.armijo * min(slope, 0.0):
                    trial = corrected
                    break
            alpha /= 2
        _append(log, record, progress, start, alpha=alpha if trial is not None else 0.0)
        if trial is None:
            failures += 1
            if failures > settings.max_line_search_failures:
                status = "Line_Search_Failed"
                break
            boost = max(10 * delta, 1e-6 * max(1.0, float(np.abs(H.diagonal()).max())))
            continue
        x, boost, failures = trial, 0.0, 0
    return WitkinKassResult(x=x, status=status, success=success, iterations=len(log), log=tuple(log))


def _newton_step(H: sparse.csc_matrix, grad: np.ndarray) -> np.ndarray:
    """H s_a = -grad; NaN where H + delta I is singular (the Lagrangian's, positive definite only
    on the constraints' tangent space, may be)."""
    try:
        return sparse_linalg.splu(H).solve(-grad)
    except RuntimeError:
        return np.full(grad.size, np.nan)


def _convexified_step(H, J, grad, c, rows: _Rows, active: dict[int, float], multipliers: np.ndarray,
                      previous: float, boost: float, settings: WitkinKassOptions):
    """The step with the Lagrangian's Hessian H + delta I, delta the smallest tried for which
    every KKT system of the active-set loop has the inertia of a minimum: n positive and m
    negative eigenvalues, i.e. H + delta I positive definite on the tangent space of the working
    rows (IPOPT's inertia correction). H itself need not be: the dynamics constraints' curvature
    weighted by large multipliers makes it strongly indefinite in the full space, and making it
    positive definite there takes a delta that shrinks every step to a gradient step."""
    eps = settings.dual_regularization / max(1.0, float(np.abs(H.diagonal()).max(initial=0.0)))
    saved = dict(active)

    def solve(candidate):
        active.clear()
        active.update(saved)
        return _active_set_step(candidate, J, grad, c, rows, active, multipliers, eps, settings, inertia=True)

    return _inertia_corrected(H, previous, boost, solve)


def _inertia_corrected(H, previous: float, boost: float, solve, scale: float | None = None):
    """H + delta I and solve(H + delta I), delta the smallest tried (from previous / 3, at least
    boost) for which solve does not return None (a KKT system without a minimum's inertia)."""
    n = H.shape[0]
    identity = sparse.identity(n, format="csc")
    scale = scale or max(1.0, float(np.abs(H.diagonal()).max(initial=0.0)))
    smallest = 1e-12 * scale
    delta = max(0.0 if previous == 0.0 else max(smallest, previous / 3), boost)
    while True:
        candidate = (H + delta * identity).tocsc()
        result = solve(candidate)
        if result is not None:
            return candidate, delta, result
        delta = smallest * 100 if delta == 0.0 else delta * 8
        if delta > 1e20 * scale:
            raise SolverError("witkin-kass: the Lagrangian's Hessian could not be made positive definite "
                              "on the constraints' tangent space")


def _active_set_step(H, J, grad, c, rows: _Rows, active: dict[int, float], multipliers: np.ndarray,
                     eps: float, settings: WitkinKassOptions, inertia: bool = False):
    """The step s_a + s_b on the equality rows and the active inequality rows, the active set
    updated in place until the step violates no inactive row's linearisation and every active
    row's multiplier pushes towards the feasible side (a primal-dual active-set loop)."""
    inequality = rows.inequality
    seen = set()
    for change in range(settings.max_active_set_changes):
        held = np.array(sorted(active), dtype=int)
        working = np.concatenate([rows.equality, held]).astype(int)
        target = np.concatenate([rows.lower[rows.equality], [active[i] for i in held]])
        Jw = J[working]
        solved = _kkt_solve(H, Jw, -grad, target - c[working], eps, multipliers[working], inertia)
        if solved is None:  # not a minimum's inertia: the caller raises delta
            return None
        step, y, resolve = solved
        # Multiplier signs: H d + grad = -Jw^T y, so a row held at its lower bound pushes up when y <= 0.
        y_held = y[len(rows.equality):]
        at_lower = np.array([active[i] == rows.lower[i] for i in held], dtype=bool)
        tolerance = 1e-10 * (1.0 + np.abs(y).max(initial=0))
        wrong = held[(at_lower & (y_held > tolerance)) | (~at_lower & (y_held < -tolerance))]
        linear = c[inequality] + J[inequality] @ step
        lower, upper = rows.lower[inequality], rows.upper[inequality]
        reach = 1e-10 * (1.0 + np.abs(c[inequality]))
        below, above = linear < lower - reach, linear > upper + reach
        free = ~np.isin(inequality, held)
        added = {int(i): rows.lower[i] for i in inequality[below & free]}
        added.update({int(i): rows.upper[i] for i in inequality[above & free]})
        key = (frozenset(active.items()))
        if (not added and not wrong.size) or key in seen or change == settings.max_active_set_changes - 1:
            break  # (on the last pass the set is left as the step was computed with)
        seen.add(key)
        for i in wrong:
            del active[int(i)]
        active.update(added)
    return step, y, working, resolve


def _second_order_correction(candidate, rows: _Rows, working, active, resolve, values):
    """The trial point moved back onto the working rows: the least-H-norm p with
    J p = -(C(trial) - target), J and its factorisation from the step (Maratos effect)."""
    _, g = values(candidate)
    c = rows.values(np.array(g).ravel(), candidate)
    target = np.array([active[int(i)] if rows.is_inequality[i] else rows.lower[i] for i in working])
    return candidate + resolve(np.zeros(candidate.size), target - c[working])


def _append(log: list, record: dict, progress: bool, start: float, **fields) -> None:
    """The iteration's record, completed with `fields` and the time since `start`, logged and printed."""
    record.update(fields, time_s=time.perf_counter() - start)
    log.append(record)
    _print(progress, record)


def _print(progress: bool, record: dict) -> None:
    if progress:
        print(f"{record['iteration']:5d} {record['objective']:12.6e} {record['violation']:10.3e} "
              f"{record['objective_step']:10.3e} {record['projection_step']:10.3e} {record['step']:10.3e} "
              f"{record['alpha']:8.2e} {record['regularisation']:8.1e} "
              + (f"{record['barrier']:8.1e}" if "barrier" in record else f"{record['active']:6d}"), flush=True)


def _interior(nlp: NLP, x0: np.ndarray, settings: WitkinKassOptions, progress: bool) -> WitkinKassResult:
    """The iteration with every inequality row as an equality on a slack inside a log barrier.

    Each inequality row c_i(S) (a bounded variable too) gets a slack t_i, c_i(S) - t_i = 0, and
    the objective becomes R - mu sum(log(t_i - lower_i) + log(upper_i - t_i)): the two steps are
    then taken on this barrier objective with equality constraints only, each step cut to stay
    inside the bounds (fraction to the boundary 0.99), and mu is lowered monotonically, by 5 (or
    to mu^1.5) each time the barrier problem is solved to 10 mu, from `barrier_init` to
    `barrier_final`. After IPOPT (Waechter & Biegler 2006), whose monotone barrier (started at mu = 100
    there) is also what finds the passive gait in its multistart: the barrier's curvature is the
    primal-dual Sigma = z / gap with the bounds' multipliers z stepped alongside (the primal
    mu / gap^2 is badly conditioned), the bounds are relaxed by 1e-8, and the objective is
    scaled so that its largest gradient at the start is at most 100 (mu is then measured against
    the objective's slopes whatever their units). Why a barrier: held by an active set, a swing
    foot that touches the slope early on stays there (the grazing-foot local minimum); the
    barrier keeps every inequality strictly inside while the motion is far from optimal.
    """
    rows = _Rows(nlp)
    equality, inequality = rows.equality, rows.inequality
    k = len(inequality)
    # The bounds relaxed by 1e-8 (IPOPT's bound_relax_factor): a row that is identically at its
    # bound (the clearance behind the stance foot is 0 by construction) has no strict interior.
    lower, upper = rows.lower[inequality], rows.upper[inequality]
    with np.errstate(invalid="ignore"):
        lower = lower - BOUND_RELAXATION * np.maximum(1.0, np.abs(lower))
        upper = upper + BOUND_RELAXATION * np.maximum(1.0, np.abs(upper))
    has_lower, has_upper = np.isfinite(lower), np.isfinite(upper)
    x_sym = nlp.x
    n = x_sym.numel()
    t_sym, mu_sym = nlp.symbols.sym("t", k), nlp.symbols.sym("mu")
    z_sym = casadi.vertcat(x_sym, t_sym)
    c_sym = casadi.vertcat(nlp.g, x_sym[rows.variables.tolist()]) if rows.variables.size else nlp.g
    residual = casadi.vertcat(c_sym[equality.tolist()] - rows.lower[equality], c_sym[inequality.tolist()] - t_sym)
    low_rows, up_rows = np.flatnonzero(has_lower), np.flatnonzero(has_upper)
    logs = ([casadi.sum1(casadi.log(t_sym[low_rows.tolist()] - casadi.DM(lower[low_rows])))] if low_rows.size else []) + (
        [casadi.sum1(casadi.log(casadi.DM(upper[up_rows]) - t_sym[up_rows.tolist()]))] if up_rows.size else [])
    barrier = -mu_sym * sum(logs)
    # The objective in IPOPT's gradient-based scaling (largest gradient at the start at most 100):
    # mu is then measured against the objective's slopes whatever its units.
    x_start = np.clip(np.array(x0, dtype=float).ravel(), nlp.lbx, nlp.ubx)
    gradient0 = np.array(casadi.Function("grad_f", [x_sym], [casadi.gradient(nlp.f, x_sym)])(x_start)).ravel()
    f_scale = min(1.0, 100.0 / max(float(np.abs(gradient0).max(initial=0.0)), 1e-300))
    scaled = f_scale * nlp.f
    f_sym = scaled + barrier
    y_sym = nlp.symbols.sym("y", residual.numel())
    # The barrier's curvature is added below as the primal-dual Sigma, not differentiated here.
    lagrangian = scaled + (casadi.dot(y_sym, residual) if settings.hessian == "lagrangian" else 0)
    derivatives = casadi.Function("wk_barrier", [z_sym, y_sym, mu_sym],
                                  [f_sym, casadi.gradient(f_sym, z_sym), casadi.hessian(lagrangian, z_sym)[0],
                                   residual, casadi.jacobian(residual, z_sym), nlp.f])
    values = casadi.Function("wk_barrier_values", [z_sym, mu_sym], [f_sym, residual, nlp.f])
    hessian, jacobian = _Csc(derivatives.sparsity_out(2)), _Csc(derivatives.sparsity_out(4))

    x = x_start
    c0 = np.array(casadi.Function("c", [x_sym], [c_sym])(x)).ravel()[inequality]
    t = _pushed_inside(c0, lower, upper)
    z = np.concatenate([x, t])
    mu = settings.barrier_init
    gap_low = lambda t: np.where(has_lower, t - lower, 1.0)  # noqa: E731
    gap_up = lambda t: np.where(has_upper, upper - t, 1.0)  # noqa: E731
    z_low = np.where(has_lower, mu / gap_low(t), 0.0)  # the bounds' multipliers (IPOPT's z_L, z_U)
    z_up = np.where(has_upper, mu / gap_up(t), 0.0)
    m = len(equality) + k
    multipliers, delta, rho, boost, failures = np.zeros(m), 0.0, 0.0, 0.0, 0
    log, start = [], time.perf_counter()
    status, success = "Maximum_Iterations_Exceeded", False
    if progress:
        print(f"witkin-kass (barrier): {n} variables, {len(equality)} equality rows, {k} inequality rows on slacks")
        print(" iter    objective    violation   |s_a|      |s_b|      |step|     alpha     delta    barrier")
    for iteration in range(settings.max_iter + 1):
        f, grad, H, c, Jc, objective = derivatives(z, multipliers, mu)
        f, grad, c = float(f), np.array(grad).ravel(), np.array(c).ravel()
        if not (math.isfinite(f) and np.all(np.isfinite(grad)) and np.all(np.isfinite(c))):
            status = "Non_Finite_Values"
            break
        violation = float(np.abs(c).max(initial=0.0))  # the slacks are inside their bounds
        if iteration == 0:  # IPOPT's theta_min: 1e-4 of the first violation
            small_violation = 1e-4 * max(1.0, violation)
        if iteration == settings.max_iter:
            break
        H, J = hessian(H), jacobian(Jc).tocsr()
        scale_h = max(1.0, float(np.abs(H.diagonal()).max(initial=0.0)))  # the motion's curvature, not the barrier's
        if iteration == 0:
            delta = settings.initial_regularization * scale_h
        t = z[n:]
        sigma = np.where(has_lower, z_low / gap_low(t), 0.0) + np.where(has_upper, z_up / gap_up(t), 0.0)
        H = (H + sparse.diags(np.concatenate([np.zeros(n), sigma]))).tocsc()
        eps = settings.dual_regularization / scale_h
        try:
            if settings.hessian == "objective":
                H, delta = _regularised(H, delta, boost, scale=scale_h)
                step, y, resolve = _kkt_solve(H, J, -grad, -c, eps, multipliers, exact=True)
            else:
                H, delta, (step, y, resolve) = _inertia_corrected(
                    H, delta, boost, lambda A: _kkt_solve(A, J, -grad, -c, eps, multipliers, True, exact=True),
                    scale=scale_h)
        except SolverError:  # a singular KKT system or no usable delta: the iteration cannot go on
            status = "Step_Failed"
            break
        dt = step[n:]
        dz_low = np.where(has_lower, mu / gap_low(t) - z_low - z_low / gap_low(t) * dt, 0.0)
        dz_up = np.where(has_upper, mu / gap_up(t) - z_up + z_up / gap_up(t) * dt, 0.0)
        s_a = _newton_step(H, grad)
        # Barrier subproblem solved (its KKT conditions to 10 mu): lower mu, and step again.
        # grad here is the barrier objective's, mu / gap in place of z: its KKT error, with complementarity
        dual = float(np.abs(grad + J.T @ y).max(initial=0.0)) / max(1.0, np.abs(y).mean() / 100) if y.size else 0.0
        dual = max(dual, float(np.abs(np.where(has_lower, gap_low(t) * z_low - mu, 0.0)).max(initial=0.0)),
                   float(np.abs(np.where(has_upper, gap_up(t) * z_up - mu, 0.0)).max(initial=0.0)))
        scale = 1.0 + np.abs(z).max()
        record = {"iteration": iteration, "objective": float(objective), "violation": violation,
                  "objective_step": float(np.abs(s_a).max(initial=0)), "projection_step": float(np.abs(step - s_a).max(initial=0)),
                  "step": float(np.abs(step).max(initial=0)), "regularisation": delta,
                  "active": int(np.count_nonzero(np.minimum(np.where(has_lower, z[n:] - lower, np.inf),
                                                            np.where(has_upper, upper - z[n:], np.inf)) < 1e-6)),
                  "barrier": mu, "barrier_error": dual}
        if mu <= settings.barrier_final and violation <= settings.constr_viol_tol and record["step"] <= settings.step_tol * scale:
            _append(log, record, progress, start, alpha=0.0, penalty=rho)
            status, success = "Solve_Succeeded", True
            break
        if mu > settings.barrier_final and max(violation, dual, record["step"]) <= 10 * mu:
            mu = max(settings.barrier_final, min(mu / 5, mu ** 1.5))
            rho, boost, failures = 0.0, 0.0, 0
            _append(log, record, progress, start, alpha=0.0, penalty=rho)
            continue
        multipliers = y
        # rho from the step's predicted decrease (Nocedal & Wright 18.36), not from |y|: the slacks'
        # multipliers mu / gap become huge near their bounds, and such a rho rejects every step that
        # trades a tiny violation for a lower objective.
        violation_1 = float(np.abs(c).sum())
        if violation > settings.constr_viol_tol:  # (below it, rounding would drive rho to infinity)
            rho = max(rho, (float(grad @ step) + 0.5 * max(float(step @ (H @ step)), 0.0)) / (0.9 * violation_1))
        slope = float(grad @ step) - rho * violation_1
        merit = f + rho * violation_1
        nearly_feasible = violation <= small_violation
        tau = max(0.99, 1 - mu)
        alpha = _to_the_boundary(z[n:], step[n:], lower, upper, has_lower, has_upper, tau)
        alpha_z = min(_to_the_boundary(z_low, dz_low, 0.0, np.inf, has_lower, False, tau),
                      _to_the_boundary(z_up, dz_up, 0.0, np.inf, has_upper, False, tau))
        first, trial = alpha, None
        while alpha >= settings.min_alpha:
            candidate = z + alpha * step
            f_new, c_new, _ = values(candidate, mu)
            c_new = np.array(c_new).ravel()
            if float(f_new) + rho * np.abs(c_new).sum() <= merit + settings.armijo * alpha * min(slope, 0.0):
                trial = candidate
                break
            # Nearly feasible, a descent step for the barrier objective is taken on its own Armijo
            # test while the violation stays small (IPOPT's switching condition): the constraints'
            # curvature makes the violation grow as alpha^2 (1e-7 after a full step from 1e-11 on
            # the B-spline walker), times rho (set while the motion was far from feasible) that
            # outweighs a decrease of the objective of 1e-6 and the iteration crawls (Maratos).
            if (nearly_feasible and float(grad @ step) < 0 and np.abs(c_new).max(initial=0.0) <= small_violation
                    and float(f_new) <= f + settings.armijo * alpha * float(grad @ step)):
                trial = candidate
                break
            if alpha == first and settings.second_order_correction:
                corrected = candidate + resolve(np.zeros(z.size), -c_new)
                if _inside(corrected[n:], lower, upper, has_lower, has_upper):
                    f_soc, c_soc, _ = values(corrected, mu)
                    if float(f_soc) + rho * np.abs(np.array(c_soc).ravel()).sum() <= merit + settings.armijo * alpha * min(slope, 0.0):
                        trial = corrected
                        break
            alpha /= 2
        _append(log, record, progress, start, alpha=alpha if trial is not None else 0.0, penalty=rho)
        if trial is None:
            failures += 1
            if failures > settings.max_line_search_failures:
                status = "Line_Search_Failed"
                break
            boost = max(10 * delta, 1e-6 * scale_h)
            continue
        z, failures = trial, 0
        # A step cut short by the line search (not by the bounds): the quadratic model is trusted too
        # far, so the next one starts with a 10x larger delta (Levenberg-Marquardt's damping).
        boost = max(10 * delta, 1e-6 * scale_h) if alpha < 0.1 * first else 0.0
        # The bounds' multipliers: their own step, kept within 1e10 of mu / gap (IPOPT's safeguard)
        t = z[n:]
        z_low = np.where(has_lower, np.clip(z_low + alpha_z * dz_low, mu / (1e10 * gap_low(t)), 1e10 * mu / gap_low(t)), 0.0)
        z_up = np.where(has_upper, np.clip(z_up + alpha_z * dz_up, mu / (1e10 * gap_up(t)), 1e10 * mu / gap_up(t)), 0.0)
    return WitkinKassResult(x=z[:n], status=status, success=success, iterations=len(log), log=tuple(log))


def _pushed_inside(c: np.ndarray, lower: np.ndarray, upper: np.ndarray, push: float = 1e-2) -> np.ndarray:
    """Slacks at the rows' values, moved strictly inside their bounds (IPOPT's bound push)."""
    with np.errstate(invalid="ignore"):
        width = np.where(np.isfinite(lower) & np.isfinite(upper), upper - lower, np.inf)
        low = lower + np.minimum(push * np.maximum(1.0, np.abs(lower)), push * width)
        high = upper - np.minimum(push * np.maximum(1.0, np.abs(upper)), push * width)
    low, high = np.where(np.isfinite(lower), low, -np.inf), np.where(np.isfinite(upper), high, np.inf)
    return np.clip(c, low, high)


def _to_the_boundary(t, dt, lower, upper, has_lower, has_upper, tau: float) -> float:
    """The largest alpha <= 1 with t + alpha dt no nearer its bounds than (1 - tau) of the way."""
    alpha = 1.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        towards_lower = has_lower & (dt < 0)
        if towards_lower.any():
            alpha = min(alpha, float(np.min(-tau * (t - lower)[towards_lower] / dt[towards_lower])))
        towards_upper = has_upper & (dt > 0)
        if towards_upper.any():
            alpha = min(alpha, float(np.min(tau * (upper - t)[towards_upper] / dt[towards_upper])))
    return alpha


def _inside(t, lower, upper, has_lower, has_upper) -> bool:
    return bool(np.all(~has_lower | (t > lower)) and np.all(~has_upper | (t < upper)))
