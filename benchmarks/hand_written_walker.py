"""The seed's downhill walk written by hand in CasADi, without spacetime: the baseline process.

What a careful CasADi user would write for problems/downhill-walk.toml: the compass gait's
closed-form equations (Goswami, Thuilot & Espiau; the same ones tests/ check the model against),
a Python loop over the nodes, SX symbols, `nlpsol` with IPOPT; the same NLP as the problem file
(benchmarks/downhill_walk.py checks that both reach the same objective). It imports casadi and
numpy only, so that run as a script it is the whole process a user without spacetime would run:

    python benchmarks/hand_written_walker.py NODES AMPLITUDE_DEG RATE_DEG_PER_S [careful]

solves once from the linear guess (leg angles from -A to +A at the given rate) and prints one
JSON line: build and solve times, iterations, objective, success. With `careful`, the settings
of spacetime's first multistart start instead of IPOPT's defaults: the guess's duration times
CAREFUL_STRETCH and the monotone barrier from mu = 100 (CAREFUL_BARRIER), which from both of the
seed's guesses reach the passive gait where the defaults end in a local minimum.
"""

from __future__ import annotations

import json
import math
import sys
import time

import casadi
import numpy as np

SLOPE = 0.0525
M_HIP, M_LEG, A, B, G = 10.0, 5.0, 0.5, 0.5, 9.81  # Goswami's compass gait, as models/compass_walker.urdf
L = A + B
MIN_TIME_STEP = 1e-5
# spacetime.solvers.ipopt.DEFAULT_IPOPT, written out (benchmarks/multistart.py checks that they agree)
IPOPT = {"tol": 1e-10, "constr_viol_tol": 1e-10, "max_iter": 1000, "hessian_approximation": "exact",
         "mu_strategy": "adaptive", "sb": "yes", "option_file_name": "", "print_level": 0}
# spacetime.solvers.multistart's first start, written out (benchmarks/multistart.py checks them)
CAREFUL_BARRIER = {"mu_strategy": "monotone", "mu_init": 100.0}
CAREFUL_STRETCH = 0.8


def closed_form():
    """Inverse dynamics, heel strike and swing-foot position of the compass walker, written out.

    Walker coordinates q = (stance angle from the slope normal, hip angle); the swing leg is at
    q0 + q1. Goswami's equations are in absolute angles (swing, stance) = T q from the vertical,
    which on the slope is turned by the slope angle.
    """
    q, v, a = (casadi.SX.sym(name, 2) for name in "qva")
    T = casadi.DM([[1, 1], [1, 0]])
    th, dth, ddth = T @ q, T @ v, T @ a
    c, s = casadi.cos(th[1] - th[0]), casadi.sin(th[1] - th[0])
    M = casadi.vertcat(casadi.horzcat(M_LEG * B**2, -M_LEG * L * B * c),
                       casadi.horzcat(-M_LEG * L * B * c, (M_HIP + M_LEG) * L**2 + M_LEG * A**2))
    N = casadi.vertcat(casadi.horzcat(0, M_LEG * L * B * s * dth[1]), casadi.horzcat(-M_LEG * L * B * s * dth[0], 0))
    g = casadi.vertcat(M_LEG * B * G * casadi.sin(th[0] + SLOPE),
                       -(M_HIP * L + M_LEG * A + M_LEG * L) * G * casadi.sin(th[1] + SLOPE))
    tau = T.T @ (M @ ddth + N @ dth + g)
    inverse_dynamics = casadi.Function("rnea", [q, v, a], [tau])

    foot = casadi.vertcat(L * casadi.sin(q[0]) - L * casadi.sin(q[0] + q[1]),
                          L * casadi.cos(q[0]) - L * casadi.cos(q[0] + q[1]))
    swing_foot = casadi.Function("swing_foot", [q], [foot])
    foot_rate = casadi.Function("swing_foot_rate", [q, v], [casadi.jtimes(foot, q, v)])

    c2 = casadi.cos(th[0] - th[1])
    q_minus = casadi.vertcat(casadi.horzcat(-M_LEG * A * B, -M_LEG * A * B + (M_HIP * L**2 + 2 * M_LEG * A * L) * c2),
                             casadi.horzcat(0, -A * B))
    q_plus = casadi.vertcat(casadi.horzcat(M_LEG * B * (B - L * c2), M_LEG * L * (L - B * c2) + M_LEG * A**2 + M_HIP * L**2),
                            casadi.horzcat(B**2, -B * L * c2))
    Ti = casadi.DM(np.linalg.inv(np.array([[1, 1], [1, 0]])))
    v_after = Ti @ casadi.solve(q_plus, q_minus @ dth)
    q_after = Ti @ th[::-1]
    heel_strike = casadi.Function("heel_strike", [q, v], [q_after, v_after])
    return inverse_dynamics, swing_foot, foot_rate, heel_strike


def build(n: int, amplitude: float, rate: float, ipopt: dict | None = None, stretch: float = 1.0):
    """The NLP of problems/downhill-walk.toml by hand, from the linear guess of `amplitude` (rad)
    and `rate` (rad/s), its duration times `stretch`; returns (solver, arguments)."""
    rnea, swing_foot, foot_rate, heel_strike = closed_form()
    duration = casadi.SX.sym("duration")
    q, v, a = casadi.SX.sym("q", 2, n), casadi.SX.sym("v", 2, n), casadi.SX.sym("a", 2, n)
    dt = duration / (n - 1)
    g, lbg, ubg = [], [], []

    def constrain(expression, lower=0.0, upper=0.0):
        g.append(casadi.vec(expression))
        lbg.extend([lower] * expression.numel())
        ubg.extend([upper] * expression.numel())

    constrain(casadi.horzcat(*[q[:, k + 1] - q[:, k] - dt / 2 * (v[:, k] + v[:, k + 1]) for k in range(n - 1)]))
    constrain(casadi.horzcat(*[v[:, k + 1] - v[:, k] - dt / 2 * (a[:, k] + a[:, k + 1]) for k in range(n - 1)]))
    for joint in range(2):
        constrain(q[joint, :], -math.pi / 2, math.pi / 2)
    constrain(duration, 0.1, 1.0)
    q_after, v_after = heel_strike(q[:, -1], v[:, -1])
    constrain(casadi.vertcat(q_after - q[:, 0], v_after - v[:, 0]))
    foot = swing_foot(q[:, -1])
    constrain(foot[1])
    constrain(foot[0], 0.05, math.inf)
    constrain(foot_rate(q[:, -1], v[:, -1])[1], -math.inf, 0.0)
    constrain(foot_rate(q_after, v_after)[1], 0.0, math.inf)  # the trailing foot is the new swing foot
    clearance = []
    for k in range(1, n - 1):
        xz = swing_foot(q[:, k])
        clearance.append(casadi.fmax(xz[0], 0) * xz[1])
    constrain(casadi.horzcat(*clearance), 0.0, math.inf)
    f = sum(casadi.sumsqr(rnea(q[:, k], v[:, k], a[:, k])) for k in range(n))

    x = casadi.vertcat(duration, casadi.vec(q), casadi.vec(v), casadi.vec(a))
    options = dict(IPOPT if ipopt is None else ipopt)
    solver = casadi.nlpsol("baseline", "ipopt", {"x": x, "f": f, "g": casadi.vertcat(*g)},
                           {"ipopt": options, "print_time": False, "error_on_fail": False})
    guess_q = np.vstack([np.linspace(-amplitude, amplitude, n), np.linspace(2 * amplitude, -2 * amplitude, n)])
    guess_dt = stretch * 2 * amplitude / rate / (n - 1)
    guess_v = np.gradient(guess_q, guess_dt, axis=1)
    guess_a = np.gradient(guess_v, guess_dt, axis=1)
    x0 = np.concatenate([[guess_dt * (n - 1)], guess_q.ravel("F"), guess_v.ravel("F"), guess_a.ravel("F")])
    lbx = np.concatenate([[MIN_TIME_STEP * (n - 1)], np.full(6 * n, -np.inf)])
    arguments = {"x0": x0, "lbx": lbx, "ubx": np.full(x.numel(), np.inf), "lbg": lbg, "ubg": ubg}
    return solver, arguments


def solve_once(n: int, amplitude: float, rate: float, careful: bool = False) -> dict:
    start = time.perf_counter()
    solver, arguments = (build(n, amplitude, rate, {**IPOPT, **CAREFUL_BARRIER}, CAREFUL_STRETCH) if careful
                         else build(n, amplitude, rate))
    built = time.perf_counter()
    result = solver(**arguments)
    solved = time.perf_counter()
    return {"build_s": built - start, "solve_s": solved - built, "iterations": solver.stats()["iter_count"],
            "objective": float(result["f"]), "success": bool(solver.stats()["success"])}


if __name__ == "__main__":
    nodes, amplitude_deg, rate_deg = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
    careful = sys.argv[4:] == ["careful"]
    print(json.dumps(solve_once(nodes, math.radians(amplitude_deg), math.radians(rate_deg), careful)))
