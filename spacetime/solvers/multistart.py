"""The multistart: one problem solved from its guess stretched to several durations, with two
IPOPT barrier strategies each, in the order that has worked (monotone barrier first); it stops at
the first start certified a global optimum (its objective at the problem's lower bound), can run
its starts in parallel worker processes with the serial answer, and checkpoints the starts it
finished.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import os

import numpy as np

from spacetime.errors import ResultsError, SolverError
from spacetime.limits import MAX_DURATION, check_bound
from spacetime.nlp.checkpoint import Checkpoint, CheckpointWriter, load_checkpoint
from spacetime.problem.problem import Problem
from spacetime.progress import Progress
from spacetime.solvers.dispatch import SolverRun, check_solver
from spacetime.solvers.ipopt import DEFAULT_IPOPT
from spacetime.solvers.single_phase import solve
from spacetime.solvers.solution import Solution, solution_at, with_discretisation_error
from spacetime.transcriptions import Guess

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
                     certify: bool = True, certificate_tolerance: float = CERTIFICATE_TOLERANCE,
                     executor: concurrent.futures.Executor | None = None) -> Solution:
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

    `executor`, a `concurrent.futures.Executor`, solves the starts wherever it runs its tasks
    instead: a `ProcessPoolExecutor` (any start method: the problem pickles), or a Dask cluster
    through `distributed.Client(address).get_executor()`. Every start is submitted at once, in
    order, as `solve_start` (the problem, the stretched guess and the options are sent to the
    worker); the answer is again the serial one, and the starts not needed once one certified
    are cancelled (those already running finish on their workers, unused). `workers` is then
    only recorded. No live progress from remote workers: a line per start as it is taken.

    Every start has the same NLP structure, so its derivatives are generated once (see `solve`,
    whose `compiled` this passes on) and each start costs its IPOPT iterations.

    `checkpoint`: a file recording the finished starts and the running start's latest iterate
    (with workers > 1 or an executor, the finished starts only); `resume_from`: such a file (possibly the same),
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
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise SolverError(f"{problem.name}: multistart executor must be a concurrent.futures.Executor (with "
                          f"submit), got {executor!r}")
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
    parallel = executor is not None or (workers > 1 and os.name == "posix" and not _daemonic())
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
    def arguments(index: int) -> tuple:  # what solve_start needs for start `index`, sent to the executor
        duration, _, barrier_options = plan[index]
        return (problem, stretched(duration), {**(ipopt or {}), **barrier_options}, compiled, solver, options,
                resumed if index == resumed_start else None)

    if executor is not None:
        pool = _Submitted(executor, arguments, display, label, short) if pending else None
    else:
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


def solve_start(problem: Problem, guess: Guess, ipopt: dict, compiled: bool | None, solver: str,
                options: dict | None, resume_from: Checkpoint | None = None) -> Solution:
    """One start of a multistart as an executor's worker solves it (`solve_multistart(...,
    executor=...)`): `solve` without output or discretisation check. A module-level function, so
    that it pickles by name."""
    return solve(problem, guess, ipopt, progress=False, check_discretisation=False, compiled=compiled, solver=solver,
                 options=options, resume_from=resume_from)


class _Submitted:
    """A multistart's starts submitted to a concurrent.futures.Executor, all at once and in order.

    `result(index, order)` submits the starts of `order` from `index` on that are not yet
    submitted and returns start `index`'s Solution (a worker's exception is raised again here);
    `close` cancels the starts not taken. The same interface as `_Workers`."""

    def __init__(self, executor: concurrent.futures.Executor, arguments, display: Progress, label, short):
        self.executor, self.arguments, self.display, self.label, self.short = executor, arguments, display, label, short
        self.futures: dict[int, concurrent.futures.Future] = {}

    def result(self, index: int, order: list[int]) -> Solution:
        for i in order[order.index(index):]:
            if i not in self.futures:
                self.futures[i] = self.executor.submit(solve_start, *self.arguments(i))
        self.display.begin(index, self.label(index), short=self.short(index))
        try:
            return self.futures.pop(index).result()
        finally:
            self.display.end(index)

    def close(self) -> None:
        for future in self.futures.values():
            future.cancel()
        self.futures.clear()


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
    run = SolverRun(x=x, status=summary["status"], success=True, iterations=summary["iterations"], solve_time_s=0.0,
                    build_time_s=0.0, solver=solver)
    return dataclasses.replace(solution_at(problem, nlp, nodes, run), starts=({"index": index},))
