"""FATROP with compiled functions against IPOPT + MUMPS as spacetime runs it, and each part alone.

The problem: the seed's downhill walk (problems/downhill-walk.toml, trapezoidal collocation) at
100, 200, 400 and 800 nodes. IPOPT first solves it from the seed's +-1 deg guess (a local
minimum at these sizes, `reference_objective`); every timed solve then starts from that solution
perturbed by 3% (one fixed perturbation), so that all methods solve the same problem from the
same start (where each ends is reported: the walker has many minima, the passive gait, objective
0, the lowest):

- ipopt: IPOPT + MUMPS as `spacetime.solve` runs it today (casadi.MX, CasADi's virtual machine:
  a two-degree-of-freedom model is below the size that compiles by default);
- ipopt compiled: the same with compiled functions (`compiled=True`): compiled evaluation alone;
- fatrop: FATROP on the stage-wise layout, functions not compiled: the structure alone;
- fatrop compiled: both (the default of `--solver fatrop` when the C is small enough).

Times are inside the solver (`Solution.solve_time_s`, wall clock) and the CPU time of this
process over the whole `solve` call (`cpu_s`: the solve runs in this process, and CPU time is the
steadier figure on a shared machine; from the second round on it excludes the layout and
compiling, which are cached), each the minimum over `repeats` rounds (each round runs every
method once in turn); the build of each method's solver (layout, derivatives, and the first time,
compiling) is reported apart, from its first round. The optimum (objective, and the largest angle difference from IPOPT's) says whether the
methods agree. No timing is asserted anywhere.

Where they do not (at 400 nodes, from that start, IPOPT and FATROP end in different minima), the
same measurement is made again from a start both return to (`same_optimum` in the JSON): the
passive gait, the certified multistart's answer at that node count, perturbed by 3% the same way.
"""

from __future__ import annotations

import math
import time

import numpy as np

from spacetime.problem_files.loader import load_problem
from spacetime.solvers import solve

NODES = (100, 200, 400, 800)
SAME_OPTIMUM_NODES = (400,)
METHODS = {"ipopt": ("ipopt", None), "ipopt compiled": ("ipopt", True),
           "fatrop": ("fatrop", False), "fatrop compiled": ("fatrop", True)}
DEGREE = math.pi / 180


# Where the timed solves start: IPOPT's one solve from +-1 deg (a local minimum), or the passive
# gait (the certified multistart's answer, objective 0), each perturbed by 3%. From the first,
# FATROP and IPOPT may end in different minima (at 400 nodes they do); from the second both
# return to the passive gait, so their times compare the same solve.
STARTS = {"reference": "IPOPT's optimum from +-1 deg perturbed by 3%",
          "passive": "the passive gait (the certified multistart from +-1 deg) perturbed by 3%"}


def _start(nodes: int, start: str = "reference"):
    loaded = load_problem("downhill-walk", nodes=nodes, transcription="trapezoidal",
                          guess_amplitude=1 * DEGREE, guess_rate=3 * DEGREE)
    problem, guess, ipopt, _ = loaded
    if start == "passive":
        reference = loaded.solve(progress=False)
    else:
        reference = solve(problem, guess, ipopt, progress=False, check_discretisation=False)
    noise = np.random.default_rng(0).standard_normal(reference.x.size)
    return problem, guess, ipopt, reference, reference.x * (1 + 0.03 * noise) + 0.03 * noise


def run(nodes=NODES, repeats: int = 2, start: str = "reference") -> dict:
    rows = []
    for n in nodes:
        problem, guess, ipopt, reference, start_x = _start(n, start)
        found = {name: {"solve_s": math.inf} for name in METHODS}
        for round_ in range(repeats):
            for name, (solver, compiled) in METHODS.items():
                started, cpu = time.perf_counter(), time.process_time()
                solution = solve(problem, guess, ipopt if solver == "ipopt" else None, progress=False, x0=start_x,
                                 solver=solver, compiled=compiled, check_discretisation=False)
                whole, cpu = time.perf_counter() - started, time.process_time() - cpu
                entry = found[name]
                if round_ == 0:
                    entry.update(first_build_s=solution.build_time_s, first_call_s=whole)
                entry.update(status=solution.status, iterations=solution.iterations,
                             objective=solution.objective, solve_s=min(entry["solve_s"], solution.solve_time_s),
                             cpu_s=min(entry.get("cpu_s", math.inf), cpu),
                             build_s=solution.build_time_s,
                             max_angle_difference_rad=float(np.abs(solution.q - reference.q).max()))
        baseline, baseline_cpu = found["ipopt"]["solve_s"], found["ipopt"]["cpu_s"]
        for entry in found.values():
            entry["time_ratio_to_ipopt"] = entry["solve_s"] / baseline
            entry["cpu_ratio_to_ipopt"] = entry["cpu_s"] / baseline_cpu
        rows.append({"nodes": n, "reference_objective": reference.objective, "methods": found})
    return {"problem": f"downhill-walk (trapezoidal), start: {STARTS[start]}", "repeats": repeats, "rows": rows}


def flat(result: dict) -> list[dict]:
    """One row per node count and method (what the documentation's table reads), with the time
    per iteration."""
    return [{"nodes": row["nodes"], "method": name, **entry,
             "per_iteration_s": entry["solve_s"] / max(entry["iterations"], 1),
             "cpu_per_iteration_s": entry["cpu_s"] / max(entry["iterations"], 1)}
            for row in result["rows"] for name, entry in row["methods"].items()]


def table(result: dict) -> str:
    lines = [f"{'nodes':>5} {'method':<16} {'status':<20} {'iter':>5} {'objective':>10} {'solve s':>9} "
             f"{'ratio':>6} {'cpu s':>8} {'ratio':>6} {'build s':>8} {'1st build s':>11}"]
    for row in result["rows"]:
        for name, entry in row["methods"].items():
            lines.append(f"{row['nodes']:>5} {name:<16} {entry['status']:<20} {entry['iterations']:>5} "
                         f"{entry['objective']:>10.2e} {entry['solve_s']:>9.3f} {entry['time_ratio_to_ipopt']:>6.2f} "
                         f"{entry['cpu_s']:>8.3f} {entry['cpu_ratio_to_ipopt']:>6.2f} "
                         f"{entry['build_s']:>8.2f} {entry['first_build_s']:>11.2f}")
    return "\n".join(lines)


if __name__ == "__main__":
    import json
    import pathlib
    import sys

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))  # python -P adds no script folder
    from run import conditions  # benchmarks/run.py

    output = pathlib.Path(__file__).resolve().parent / "measured-fatrop.json"
    measured = None
    for count in NODES:  # written after each node count: a long run leaves what it measured
        part = run(nodes=(count,))
        measured = part if measured is None else {**measured, "rows": measured["rows"] + part["rows"]}
        output.write_text(json.dumps({"conditions": conditions(), **measured, "table": flat(measured)}, indent=1))
        print(table(part), flush=True)
    # The same optimum from both: the node count where the methods parted, from the passive gait
    same = run(nodes=SAME_OPTIMUM_NODES, start="passive")
    measured = {**measured, "same_optimum": {"problem": same["problem"], "rows": same["rows"],
                                             "table": flat(same)}}
    output.write_text(json.dumps({"conditions": conditions(), **measured, "table": flat(measured)}, indent=1))
    print(table(same), flush=True)
