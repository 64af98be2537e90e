"""IPOPT, the Witkin-Kass two-step iteration and CasADi's sqpmethod on the seed's downhill walk,
and the B-spline transcription's number of control points.

    python benchmarks/solvers.py [--out benchmarks/solvers.json]

Prints two tables and writes their rows as JSON. Times are wall-clock seconds of the solver alone
(problem building excluded) on this machine; ratios are against IPOPT's time for the same start,
measured in the same run. The reference gait is the simulator's passive limit cycle.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import pathlib
import platform
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import spacetime as st  # noqa: E402

SLOPE = 0.0525
# The single cautious IPOPT start of the control-points table, as the README measured it (the
# multistart's own monotone start now begins at mu = 100: spacetime.solvers.multistart.CAREFUL_BARRIER).
MONOTONE_FROM_1 = {"mu_strategy": "monotone", "mu_init": 1.0}
GUESSES = {"+-1 deg": (1.0, 3.0), "+-30 deg": (30.0, 90.0)}
CONTROL_POINTS = (8, 10, 12, 16, 20, 30)
SEED = {"hessian": "objective", "inequalities": "active-set"}  # the seed's iteration


SHIPPED = st.load_problem("downhill-walk").problem  # the seed's problem, problems/downhill-walk.toml


def downhill_walk(walker, transcription):
    """The shipped problem with another transcription."""
    return dataclasses.replace(SHIPPED, system=walker, model=None, transcription=transcription)


def guess_for(problem, amplitude_deg, rate_deg_per_s):
    return st.walking.linear_walker_guess(problem, math.radians(amplitude_deg), math.radians(rate_deg_per_s))


def row(label, guess, solution, passive, seconds=None):
    passive_gait = bool(solution.success and solution.max_abs_torque < 1e-2
                        and abs(solution.period - passive.period) < 1e-3)
    return {"run": label, "guess": guess, "status": solution.status, "success": solution.success,
            "iterations": solution.iterations, "solve_time_s": solution.solve_time_s if seconds is None else seconds,
            "period_s": solution.period, "period_error_s": abs(solution.period - passive.period),
            "max_abs_torque": solution.max_abs_torque, "passive_gait": passive_gait,
            "q0_error_rad": float(np.abs(solution.q[0] - passive.q).max())}


def solvers_table(walker, passive) -> list[dict]:
    rows = []
    for name, (amplitude, rate) in GUESSES.items():
        problem = downhill_walk(walker, st.transcriptions.Trapezoidal(100))
        guess = guess_for(problem, amplitude, rate)
        wk = lambda options: (lambda: st.solve(problem, guess, progress=False, solver="witkin-kass",  # noqa: E731
                                               options=options))
        runs = [
            ("ipopt, one start", lambda: st.solve(problem, guess, progress=False)),
            ("ipopt, multistart (10)", lambda: st.solve_multistart(problem, guess, progress=False)),
            ("witkin-kass (lagrangian, barrier: default)", wk({})),
            ("witkin-kass (objective, barrier)", wk({"hessian": "objective"})),
            ("witkin-kass (lagrangian, active set)", wk({"inequalities": "active-set"})),
            ("witkin-kass (objective, active set: seed)", wk(SEED)),
            ("witkin-kass seed, b-spline(20) then trapezoidal", lambda: two_stage(walker, amplitude, rate)),
            # (osqp, regularised: diverged to a period of 1e12 s in 500 iterations before the MX
            # assembly; now one solve does not finish in 120 s, so it is left out)
            ("sqpmethod + piqp, 200 iterations", lambda: st.solve(
                problem, guess, progress=False, solver="sqpmethod",
                options={"qpsol": "piqp", "convexify_strategy": "regularize", "max_iter": 200,
                         "qpsol_options": {"error_on_fail": False}})),
            ("sqpmethod + qrqp, 2 iterations only", lambda: st.solve(
                problem, guess, progress=False, solver="sqpmethod", options={"max_iter": 2})),
        ]
        reference = None  # IPOPT's multistart gait: angles of every other run against it
        for label, run in runs:
            solution = run()
            reference = solution if label.startswith("ipopt, multistart") else reference
            r = row(label, name, solution, passive)
            r["q_vs_ipopt_multistart_rad"] = (float(np.abs(solution.q - reference.q).max())
                                              if reference is not None and np.all(np.isfinite(solution.q)) else None)
            rows.append(r)
            print(f"  {name:9s} {label:48s} {solution.status:28s} {solution.iterations:5d} it "
                  f"{solution.solve_time_s:7.2f} s  period {solution.period:.6g} s", flush=True)
        ipopt_time = {r["guess"]: r["solve_time_s"] for r in rows if r["run"] == "ipopt, multistart (10)"}
        for r in rows:
            r["time_vs_ipopt_multistart"] = r["solve_time_s"] / ipopt_time[r["guess"]] if r["guess"] in ipopt_time else None
    return rows


def two_stage(walker, amplitude, rate):
    """The seed's Witkin-Kass iteration on the reduced B-spline parameterisation, then on the
    full trapezoidal problem from that motion; iterations and times are the sums of both."""
    coarse = downhill_walk(walker, st.transcriptions.BSpline(nodes=100, control_points=20))
    first = st.solve(coarse, guess_for(coarse, amplitude, rate), progress=False, solver="witkin-kass", options=SEED)
    fine = downhill_walk(walker, st.transcriptions.Trapezoidal(100))
    second = st.solve(fine, st.Guess(q=first.q.T.copy(), dt=first.dt), progress=False, solver="witkin-kass",
                      options=SEED)
    return dataclasses.replace(second, iterations=first.iterations + second.iterations,
                               solve_time_s=first.solve_time_s + second.solve_time_s,
                               success=first.success and second.success)


def control_points_table(walker, passive) -> list[dict]:
    rows = []
    for m in CONTROL_POINTS:
        problem = downhill_walk(walker, st.transcriptions.BSpline(nodes=100, control_points=m))
        guess = guess_for(problem, 30, 90)
        for label, run in (("witkin-kass (seed)",
                            lambda: st.solve(problem, guess, progress=False, solver="witkin-kass", options=SEED)),
                           ("witkin-kass (default)", lambda: st.solve(problem, guess, progress=False, solver="witkin-kass")),
                           ("ipopt (monotone barrier)", lambda: st.solve(problem, guess, MONOTONE_FROM_1, progress=False)),
                           ("ipopt (default)", lambda: st.solve(problem, guess, progress=False))):
            solution = run()
            r = row(label, "+-30 deg", solution, passive)
            r["control_points"] = m
            rows.append(r)
            print(f"  {m:3d} control points, {label:25s} {solution.status:28s} {solution.iterations:5d} it "
                  f"{solution.solve_time_s:6.2f} s  period error {r['period_error_s']:.1e} s, "
                  f"max torque {solution.max_abs_torque:.2e} N m", flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "solvers.json"))
    args = parser.parse_args()
    walker = st.walking.Walker.compass(slope=SLOPE)
    passive = st.walking.find_limit_cycle(walker, [-0.27, 0.54], [1.09, -0.72])
    print(f"passive gait (simulator): period {passive.period:.6f} s, q+ {passive.q}")
    print("solvers on the seed's problem (trapezoidal, 100 nodes):")
    solvers = solvers_table(walker, passive)
    print("b-spline transcription, 100 collocation nodes, from the +-30 deg guess:")
    spline = control_points_table(walker, passive)
    print("\n| guess | run | status | iterations | time (s) | / IPOPT multistart | period (s) | max torque (N m) "
          "| angles vs IPOPT (rad) |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|")
    for r in solvers:
        q = r["q_vs_ipopt_multistart_rad"]
        print(f"| {r['guess']} | {r['run']} | {r['status']} | {r['iterations']} | {r['solve_time_s']:.2f} | "
              f"{r['time_vs_ipopt_multistart']:.2f} | {r['period_s']:.6g} | {r['max_abs_torque']:.2g} | "
              f"{'-' if q is None else f'{q:.1e}'} |")
    print("\n| control points | solver | status | iterations | time (s) | period error (s) | q+ error (rad) | max torque (N m) |")
    print("|---:|---|---|---:|---:|---:|---:|---:|")
    for r in spline:
        print(f"| {r['control_points']} | {r['run']} | {r['status']} | {r['iterations']} | {r['solve_time_s']:.2f} | "
              f"{r['period_error_s']:.1e} | {r['q0_error_rad']:.1e} | {r['max_abs_torque']:.2e} |")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    print(f"load average (1 min) at the end: {load}")
    payload = {"created": time.strftime("%Y-%m-%dT%H:%M:%S"), "machine": platform.platform(), "load_average": load,
               "python": platform.python_version(), "passive_period_s": passive.period,
               "solvers": solvers, "control_points": spline}
    pathlib.Path(args.out).write_text(json.dumps(payload, indent=2, default=float))
    print(f"\nwritten: {args.out}")


if __name__ == "__main__":
    main()
