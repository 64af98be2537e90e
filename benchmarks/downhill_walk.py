"""The seed's downhill walk: spacetime against the same NLP written directly in CasADi.

The baseline is what a careful CasADi user would write by hand for this problem: the compass
gait's closed-form equations (Goswami, Thuilot & Espiau; the same ones tests/ check the model
against), a Python loop over the nodes, SX symbols, `nlpsol` with IPOPT. It is the NLP of
problems/downhill-walk.toml exactly: trapezoidal collocation with the duration, q, v and a as
decisions in the same order, the same constraints in the same order and with the same bounds
(range of motion, duration, periodicity through the heel strike, the heel-strike conditions,
swing-foot clearance), the sum of squared torques, the same initial guess (+-30 deg, 90 deg/s)
and the same IPOPT options (spacetime.solvers.ipopt.DEFAULT_IPOPT: exact Hessian, MUMPS). Both therefore
take the same IPOPT iterations; the test at the end of `run` checks that they reach the same
objective.

Measured for each node count, each the minimum over `repeats` rounds, each round running every
method once in turn (the machine is shared: a load change then touches all methods alike): build
(from the problem's definition to a solver ready to run: graph, derivatives, IPOPT set-up), solve
(IPOPT alone), iterations. spacetime is measured three ways: plain (CasADi's virtual machine,
every solver and derivative built in the process forgotten before each run), compiled with a
warm disk cache (the library compiled in an earlier run, loaded and checked), and a solve of a
structure already solved in the process (what each start of a multistart or a sweep gets). The
walker model is built once, as models are reused across problems (its own build time is
reported apart, `model_s`).
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import pathlib
import time

import numpy as np

import spacetime as st
from spacetime.model import model as _model

_ipopt = importlib.import_module("spacetime.solvers.ipopt")

NODES = (40, 100, 200, 400, 800)
SLOPE = 0.0525
AMPLITUDE, RATE = math.radians(30), math.radians(90)


# --- the hand-written baseline (benchmarks/hand_written_walker.py, which imports no spacetime) -----
def _hand_written():
    path = pathlib.Path(__file__).resolve().with_name("hand_written_walker.py")
    spec = importlib.util.spec_from_file_location("spacetime_benchmark_hand_written_walker", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_HAND = _hand_written()
_closed_form = _HAND.closed_form


def baseline_build(n: int):
    """The NLP of problems/downhill-walk.toml by hand; returns (solver, arguments)."""
    return _HAND.build(n, AMPLITUDE, RATE, dict(_ipopt.DEFAULT_IPOPT, print_level=0))


def baseline(n: int) -> dict:
    start = time.perf_counter()
    solver, arguments = baseline_build(n)
    built = time.perf_counter()
    result = solver(**arguments)
    solved = time.perf_counter()
    return {"build_s": built - start, "solve_s": solved - built, "iterations": solver.stats()["iter_count"],
            "objective": float(result["f"]), "success": bool(solver.stats()["success"])}


# --- spacetime ----------------------------------------------------------------------------------
_WALKER: list[st.walking.Walker] = []


def walker() -> st.walking.Walker:
    if not _WALKER:
        _WALKER.append(st.walking.Walker.compass(slope=SLOPE))
    return _WALKER[0]


def model_build_time() -> float:
    """The compass walker from its URDF, every function the problem needs built, nothing cached."""
    _model._BUILT.clear()
    start = time.perf_counter()
    fresh = st.walking.Walker.compass(slope=SLOPE)
    fresh.model.inverse_dynamics, fresh.heel_strike, fresh.swing_foot_position, fresh.trailing_foot_velocity
    return time.perf_counter() - start


def problem(n: int) -> st.Problem:
    """problems/downhill-walk.toml, from Python."""
    return st.Problem(
        system=walker(), transcription=st.transcriptions.Trapezoidal(n), name="downhill-walk",
        constraints=[st.constraints.JointRange("root_joint", -math.pi / 2, math.pi / 2),
                     st.constraints.JointRange("hip_joint", -math.pi / 2, math.pi / 2),
                     st.constraints.Duration(0.1, 1.0), st.constraints.Periodicity("heel_strike"), st.walking.HeelStrike(0.05),
                     st.walking.SwingFootClearance()],
        objectives=[st.objectives.TorqueSquared()])


def forget_in_process_caches() -> None:
    """Every solver and derivative built so far in this process."""
    _ipopt.CACHE = _ipopt.SolverCache()


def spacetime_run(n: int, compiled: bool, keep_caches: bool = False) -> dict:
    if not keep_caches:
        forget_in_process_caches()
    start = time.perf_counter()
    p = problem(n)
    guess = st.walking.linear_walker_guess(p, AMPLITUDE, RATE)
    solution = st.solve(p, guess, progress=False, compiled=compiled)
    total = time.perf_counter() - start
    return {"build_s": total - solution.solve_time_s, "solve_s": solution.solve_time_s,
            "iterations": solution.iterations, "objective": solution.objective, "success": solution.success}


def _best(runs: list[dict]) -> dict:
    """The minimum of each time over the repeats; iterations and objective of the first run."""
    best = dict(runs[0])
    for key in ("build_s", "solve_s"):
        best[key] = min(run[key] for run in runs)
    best["total_s"] = min(run["build_s"] + run["solve_s"] for run in runs)
    return best


def run(repeats: int = 3, nodes=NODES) -> dict:
    """Every row of the comparison, as JSON-ready dicts, plus the solve-time growth exponent."""
    rows = []
    model_s = min(model_build_time() for _ in range(repeats))
    methods = {"baseline": baseline,
               "spacetime": lambda n: spacetime_run(n, compiled=False),
               "spacetime compiled": lambda n: spacetime_run(n, compiled=True),
               "spacetime again": lambda n: (spacetime_run(n, compiled=True), spacetime_run(n, True, True))[1]}
    for n in nodes:
        spacetime_run(n, compiled=True)  # fills the disk cache (compiling, the first time ever)
        runs = {name: [] for name in methods}
        for _ in range(repeats):
            for name, method in methods.items():
                runs[name].append(method(n))
        measured = {name: _best(found) for name, found in runs.items()}
        for name, row in measured.items():
            if not math.isclose(row["objective"], measured["baseline"]["objective"], rel_tol=1e-6, abs_tol=1e-9):
                raise AssertionError(f"{name} at {n} nodes: objective {row['objective']} differs from the "
                                     f"baseline's {measured['baseline']['objective']}: not the same NLP")
            rows.append({"nodes": n, "method": name, **row,
                         "solve_per_iteration_s": row["solve_s"] / max(row["iterations"], 1),
                         "total_over_baseline": row["total_s"] / measured["baseline"]["total_s"],
                         "solve_over_baseline": row["solve_s"] / measured["baseline"]["solve_s"]})
    growth = {}
    for method in {row["method"] for row in rows}:
        mine = [row for row in rows if row["method"] == method]
        if len(mine) > 1:
            log_n = np.log([row["nodes"] for row in mine])
            growth[method] = {
                "solve_s": float(np.polyfit(log_n, np.log([row["solve_s"] for row in mine]), 1)[0]),
                "solve_per_iteration_s": float(np.polyfit(
                    log_n, np.log([row["solve_per_iteration_s"] for row in mine]), 1)[0])}
    return {"rows": rows, "growth_exponent": growth, "model_s": model_s}


COLUMNS = (("nodes", "{:>5d}"), ("method", "{:<19s}"), ("build_s", "{:>8.3f}"), ("solve_s", "{:>8.3f}"),
           ("total_s", "{:>8.3f}"), ("iterations", "{:>5d}"), ("solve_per_iteration_s", "{:>9.4f}"),
           ("total_over_baseline", "{:>7.2f}"), ("solve_over_baseline", "{:>7.2f}"))
HEADERS = ("nodes", "method", "build s", "solve s", "total s", "iter", "s/iter", "total/b", "solve/b")


def table(result: dict) -> str:
    lines = ["  ".join(f"{h:>{len(fmt.format(0 if 'd' in fmt or 'f' in fmt else ''))}}" for h, (_, fmt)
                       in zip(HEADERS, COLUMNS))]
    for row in result["rows"]:
        lines.append("  ".join(fmt.format(row[key]) for key, fmt in COLUMNS))
    lines.append(f"(the walker model itself, built once and reused: {result['model_s']:.3f} s)")
    lines.append("growth of solve time with nodes, exponent p in t ~ n^p (1 = linear):")
    for method, growth in sorted(result["growth_exponent"].items()):
        lines.append(f"  {method:<19s} solve {growth['solve_s']:.2f}, per iteration {growth['solve_per_iteration_s']:.2f}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(run()))
