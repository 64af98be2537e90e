"""The main job as a whole process, the multistart's worker processes, and the progress display's cost.

1. `spacetime solve downhill-walk` as a user runs it (a new process: imports, problem file,
   multistart, polish, limit cycle, results folder, report), and with --no-report, against the
   baseline process: benchmarks/hand_written_walker.py, the same NLP written by hand in CasADi
   and solved once by IPOPT from the same guess, in a process that imports no spacetime. From
   each of the seed's guesses (+-1 deg at 3 deg/s, +-30 deg at 90 deg/s). Target: at most 1.0.
   The baseline solves once with IPOPT's default (adaptive) barrier, which from these guesses
   ends in a local minimum at 100 nodes (its objective is reported); spacetime's answer is the
   certified passive gait. The fair comparison is therefore also measured: the same hand-written
   process with the settings of spacetime's first start (`careful`: the monotone barrier from
   mu = 100, the guess's duration times 0.8), one solve that reaches the passive gait; the
   ratios to it are `process_over_fair` and `cpu_over_fair`.
   The processes run with Python's bytecode cache written and used (PYTHONDONTWRITEBYTECODE
   unset, one unmeasured round first), as an installed package has it: without it every
   process compiles spacetime's modules from source again.
2. `solve_multistart` in this process with 2 worker processes against 1, certified (the first
   start that reaches the bound ends it) and with every start run (certify=False), from the
   +-30 deg guess; the answers are checked to be equal to the last bit.
3. One IPOPT solve with and without an `on_iteration` receiver (what the progress bar gets):
   at the default report interval (PROGRESS_EVERY_S) and at 0, where every iteration reads
   IPOPT's record; in CPU time of this process (the solve runs in it), the minimum of 2 x
   `repeats` rounds.

Each time is the minimum over `repeats` rounds, each round running every method once in turn
(the machine is shared: a load change then touches all methods alike). No timing is asserted.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import math
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

import spacetime as st

_multistart = importlib.import_module("spacetime.solvers.multistart")
_dispatch = importlib.import_module("spacetime.solvers.dispatch")
_ipopt = importlib.import_module("spacetime.solvers.ipopt")
FOLDER = pathlib.Path(__file__).resolve().parent
NODES = 100  # problems/downhill-walk.toml
BASELINE = "hand-written CasADi + IPOPT, one solve"
FAIR = "hand-written, the first start's settings"
GUESSES = {"+-1 deg": (1.0, 3.0), "+-30 deg": (30.0, 90.0)}


def _hand_written():
    spec = importlib.util.spec_from_file_location("spacetime_benchmark_hand_written_walker",
                                                  FOLDER / "hand_written_walker.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _environment() -> dict:
    """This process's environment, with spacetime importable from where this one was imported."""
    env = dict(os.environ, PYTHONSAFEPATH="1")
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # an installed package has its bytecode: so does this one
    package_parent = str(pathlib.Path(st.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join([package_parent] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def _timed(command: list[str]) -> tuple[float, float, str]:
    """(wall time, CPU time of the process and its children, stdout): on a shared machine the CPU
    time is the steadier measure of the work done."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, env=_environment(), capture_output=True, text=True, timeout=900)
    elapsed = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 1):
        raise RuntimeError(f"{' '.join(command)} exited {done.returncode}: {done.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return elapsed, cpu, done.stdout


def processes(repeats: int) -> list[dict]:
    """Section 1: whole processes, baseline and spacetime, from each seed guess."""
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for name, (amplitude, rate) in GUESSES.items():
            baseline = [sys.executable, "-P", str(FOLDER / "hand_written_walker.py"), str(NODES), str(amplitude),
                        str(rate)]
            solve = [sys.executable, "-P", "-m", "spacetime.cli", "solve", "downhill-walk", "--guess-amplitude-deg",
                     str(amplitude), "--guess-rate-deg-per-s", str(rate), "--quiet", "--overwrite"]
            methods = {BASELINE: baseline, FAIR: baseline + ["careful"],
                       "spacetime solve": solve + ["--out", f"{scratch}/walk"],
                       "spacetime solve --no-report": solve + ["--no-report", "--out", f"{scratch}/walk"]}
            times = {method: [] for method in methods}
            cpu = {method: [] for method in methods}
            outcome = {}
            for command in methods.values():  # unmeasured: the bytecode cache written
                _timed(command)
            for _ in range(repeats):
                for method, command in methods.items():
                    elapsed, used, stdout = _timed(command)
                    times[method].append(elapsed)
                    cpu[method].append(used)
                    if method in (BASELINE, FAIR):
                        outcome[method] = json.loads(stdout)
                    else:
                        metadata = json.loads((pathlib.Path(scratch) / "walk" / "result.json").read_text())
                        outcome[method] = {key: metadata.get(key) for key in ("iterations", "objective", "success",
                                                                          "certified_global_optimum")}
                        outcome[method]["starts_run"] = len(metadata["starts"])
            base, base_cpu = min(times[BASELINE]), min(cpu[BASELINE])
            fair, fair_cpu = min(times[FAIR]), min(cpu[FAIR])
            for method in methods:
                rows.append({"guess": name, "method": method, "process_s": min(times[method]),
                             "process_over_baseline": min(times[method]) / base, "cpu_s": min(cpu[method]),
                             "cpu_over_baseline": min(cpu[method]) / base_cpu,
                             "process_over_fair": min(times[method]) / fair, "cpu_over_fair": min(cpu[method]) / fair_cpu,
                             **outcome[method]})
    return rows


def parallel(repeats: int) -> list[dict]:
    """Section 2: the multistart in 1 and 2 worker processes, in this process."""
    loaded = st.load_problem("downhill-walk", guess_amplitude=math.radians(30), guess_rate=math.radians(90))
    loaded.solve(progress=False, workers=1)  # the solvers built once, as in any process after its first start
    rows = []
    for certify in (True, False):
        times, answers = {1: [], 2: []}, {}
        for _ in range(repeats):
            for workers in (1, 2):
                start = time.perf_counter()
                solution = loaded.solve(progress=False, workers=workers, certify=certify)
                times[workers].append(time.perf_counter() - start)
                answers[workers] = solution
        same = bool(np.array_equal(answers[1].x, answers[2].x) and answers[1].starts == answers[2].starts)
        if not same:
            raise AssertionError(f"certify={certify}: 2 workers did not give the serial answer")
        for workers in (1, 2):
            rows.append({"certify": certify, "workers": workers, "wall_s": min(times[workers]),
                         "over_serial": min(times[workers]) / min(times[1]), "starts_run": len(answers[workers].starts),
                         "iterations": answers[workers].iterations, "objective": answers[workers].objective,
                         "same_answer_as_serial": same})
    return rows


def progress_overhead(repeats: int) -> dict:
    """Section 3: one solve (the certified start from +-30 deg) with and without a receiver."""
    loaded = st.load_problem("downhill-walk", guess_amplitude=math.radians(30), guess_rate=math.radians(90))
    guess = st.Guess(q=loaded.guess.q, dt=loaded.guess.dt * _multistart.STRETCH_ORDER[0])
    options = {**loaded.ipopt, **_multistart.CAREFUL_BARRIER}
    every = _dispatch.PROGRESS_EVERY_S
    times = {"without": [], "with": [], "with, every iteration": []}
    try:
        for _ in range(2 * repeats):
            for mode in times:
                _dispatch.PROGRESS_EVERY_S = 0.0 if mode == "with, every iteration" else every
                received = []
                start = time.process_time()
                solution = st.solve(loaded.problem, guess, options, progress=False, check_discretisation=False,
                                    on_iteration=None if mode == "without" else received.append)
                times[mode].append(time.process_time() - start)
    finally:
        _dispatch.PROGRESS_EVERY_S = every
    base = min(times["without"])
    return {"iterations": solution.iterations, "interval_s": every, "solve_without_s": base,
            "solve_with_s": min(times["with"]), "with_over_without": min(times["with"]) / base,
            "solve_every_iteration_s": min(times["with, every iteration"]),
            "every_iteration_over_without": min(times["with, every iteration"]) / base,
            "per_iteration_s": (min(times["with, every iteration"]) - base) / max(solution.iterations, 1)}


def run(repeats: int = 3) -> dict:
    hand = _hand_written()
    expected = dict(_ipopt.DEFAULT_IPOPT, print_level=0)
    if hand.IPOPT != expected:
        raise AssertionError(f"hand_written_walker.IPOPT {hand.IPOPT} is not spacetime's DEFAULT_IPOPT {expected}")
    first = (_multistart.STRETCH_ORDER[0], _multistart.BARRIER_ORDER[0][1])
    if (hand.CAREFUL_STRETCH, hand.CAREFUL_BARRIER) != first:
        raise AssertionError(f"hand_written_walker's careful settings are not the multistart's first start {first}")
    return {"processes": processes(repeats), "parallel": parallel(repeats), "progress": progress_overhead(repeats),
            "cpus": os.cpu_count(), "load_average": list(os.getloadavg())}


def table(result: dict) -> str:
    lines = ["whole processes, 100 nodes (min over the repeats):",
             f"  {'guess':<9s} {'method':<40s} {'wall s':>7s} {'/base':>6s} {'CPU s':>6s} {'/base':>6s} {'/fair':>6s} {'CPU/f':>6s} "
             f"{'iter':>5s} {'starts':>6s}  objective"]
    for row in result["processes"]:
        lines.append(f"  {row['guess']:<9s} {row['method']:<40s} {row['process_s']:7.2f} "
                     f"{row['process_over_baseline']:6.2f} {row['cpu_s']:6.2f} {row['cpu_over_baseline']:6.2f} "
                     f"{row['process_over_fair']:6.2f} {row['cpu_over_fair']:6.2f} {row['iterations']:5d} {row.get('starts_run', 1):6d}  "
                     f"{row['objective']:.3g}" + ("  certified" if row.get("certified_global_optimum") else ""))
    lines.append("multistart in this process, +-30 deg, 1 and 2 worker processes:")
    for row in result["parallel"]:
        lines.append(f"  certify={str(row['certify']):<5s} workers={row['workers']}  {row['wall_s']:7.2f} s  "
                     f"x{row['over_serial']:.2f} of serial, {row['starts_run']} starts, {row['iterations']} iterations, "
                     f"same answer: {row['same_answer_as_serial']}")
    p = result["progress"]
    lines.append(f"progress receiver, {p['iterations']} iterations, CPU: {p['solve_without_s']:.3f} s without, "
                 f"{p['solve_with_s']:.3f} s reporting every {p['interval_s']:g} s (x{p['with_over_without']:.3f}), "
                 f"{p['solve_every_iteration_s']:.3f} s reporting every iteration (x{p['every_iteration_over_without']:.3f}, "
                 f"{1e3 * p['per_iteration_s']:.2f} ms per iteration)")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(run()))
