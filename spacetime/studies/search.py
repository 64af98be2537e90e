"""Multi-start search: one problem file solved from many initial guesses, the distinct local optima
grouped, each with its objective and its stability, so a user sees whether a solution is the only one.

    search_optima("downhill-walk", starts=20, seed=1, out="results/search")

Starts. Each start is the file's own guess reshaped by two numbers: its joint angles scaled about
their mean over the motion by `amplitude_scale` (for the linear walker guess, whose mean is zero,
that is the amplitude), and its duration set to `duration_s` (the shape kept, so the rates change
with it). With design "random" both are drawn uniformly, the amplitude scale in AMPLITUDE_RANGE and
the duration in DURATION_RANGE times the guess's own, clipped to the problem's Duration bounds,
from `numpy.random.default_rng(seed)`: the seed is recorded, and the same seed gives the same starts.
With design "grid" they lie on an evenly spaced grid of the same ranges, as square as `starts`
allows (a prime number of starts: durations only, the decision that decides the basin most).
Scaling moves every start along the same two directions, so where optima differ in shape rather
than in size (a stoop against a squat lift) it finds one. A perturbation sigma (rad; `--perturbation-deg`
at the command line) adds independent N(0, sigma) angles to every joint at every node of each
start's guess, as in Kelly's (2017, "An introduction to trajectory optimization", SIAM Review)
multistart, drawn from `numpy.random.default_rng([seed, index])`: the same seed gives the same
guesses, whichever worker draws them. It adds to any design; design "perturbed" keeps the file's
amplitude and duration, so that only the perturbation differs.
Each start is ONE local IPOPT solve (not the file's multistart), one task on the engine
(`spacetime.studies.engine.Engine`: a local Dask cluster, a scheduler, or this process).

Grouping. The successful solves are grouped greedily, in start order: a solve joins the first
group whose first member has the same period, the same state just after heel strike (the first
node), the same joint angles at every node (the trajectory distance) and the same objective,
within GroupingTolerances; otherwise it starts a group. All solves
share one NLP (one discretisation), so the same optimum reached from different starts differs only
by what IPOPT's tolerances leave (tol = constr_viol_tol = 1e-10 by default): measured on the
compass walker at 30 nodes, repeats agree to 2e-9 s, 4e-9 rad(/s) and 1.3e-9 relative in the
objective (the passive gait's objective, ~1e-13, only absolutely); lift-box at 20 nodes (its file's
tol = 1e-8) repeats its angles to 7e-8 rad at every node; optima.csv reports each group's
spread. The default tolerances sit five orders above that and one to two orders
below both the discretisation error (the optimal period moves by ~1e-3 s from 30 to 100 nodes) and
the gaps between distinct optima (>= 0.02 s in period): two solves within them are the same
solution of this discretised problem.

Stability (walkers only), on the engine too, one task per optimum:
- an optimum whose largest torque is below PASSIVE_TORQUE is the passive gait: the Floquet
  multipliers of the passive limit cycle found by Newton shooting from its first node
  (`spacetime.walking.limit_cycle.find_limit_cycle`, no torque);
- an actuated optimum: the open-loop torque replay, the simulated walker driven by the solved
  torques as a function of the time since heel strike (linear between nodes, as trapezoidal
  collocation implies; held at the last value should the step last longer; see `torque_replay`,
  also for how much the interpolation matters). Its fixed point is
  found by the same Newton shooting from the optimum's first node, and its multipliers are those
  of that fixed point: no feedback, so an unstable replay says the gait needs control, not that
  it cannot be walked. When Newton finds no fixed point the table says why.

Files in OUT: `starts.csv` (one row per start), `optima.csv` (one row per optimum, lowest objective
first), `search.json` (the search: problem, seed, design, tolerances, timings) and `best/`, the
lowest optimum's results folder (`spacetime.io.results`).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import pathlib
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from spacetime.studies.engine import Engine
from spacetime.walking.limit_cycle import PASSIVE_TORQUE, REPLAY_TOLERANCE, STEP_TIME_FACTOR, torque_replay
from spacetime.errors import ProblemError, SpacetimeError
from spacetime.progress import Progress
from spacetime.problem_files.loader import find_problem, load_problem
from spacetime._files import write_file
from spacetime.studies.sweep import table_cell, read_table
from spacetime.transcriptions.base import Guess

SEARCH_FORMAT = "spacetime-search"
DESIGNS = ("random", "grid", "perturbed")
AMPLITUDE_RANGE = (0.5, 1.5)  # times the guess's angles about their mean
DURATION_RANGE = (0.5, 1.5)  # times the guess's own duration, then clipped to the Duration bounds
# The largest perturbation sigma (rad): pi, beyond which Gaussian angles say nothing more about a joint.
MAX_PERTURBATION = math.pi

START_COLUMNS = ("index", "amplitude_scale", "duration_s", "perturbation_rad", "status", "success", "certified",
                 "objective", "period_s", "max_abs_torque", "iterations", "optimum", "error")
OPTIMUM_COLUMNS = ("optimum", "count", "objective", "certified", "period_s", "step_length_m", "max_abs_torque",
                   "stability_of", "stable", "largest_multiplier", "floquet_multipliers", "fixed_point_distance",
                   "stability_note", "first_start", "starts", "spread_period_s", "spread_state",
                   "spread_trajectory", "spread_objective_relative")


@dataclass(frozen=True)
class GroupingTolerances:
    """When two solves are the same optimum (see the module docstring for why these values)."""

    period_s: float = 1e-4  # s
    state: float = 1e-3  # rad and rad/s, max over the state just after heel strike
    trajectory: float = 1e-3  # rad, max over every node and joint of the joint angles
    objective_relative: float = 1e-3
    objective_absolute: float = 1e-6  # objective units; the passive gait's objective is ~1e-13

    def same(self, a: dict[str, Any], b: dict[str, Any]) -> bool:
        if abs(a["period_s"] - b["period_s"]) > self.period_s:
            return False
        if float(np.abs(a["state"] - b["state"]).max()) > self.state:
            return False
        if "q" in a and "q" in b and (a["q"].shape != b["q"].shape or
                                      float(np.abs(a["q"] - b["q"]).max()) > self.trajectory):
            return False
        scale = max(abs(a["objective"]), abs(b["objective"]))
        return abs(a["objective"] - b["objective"]) <= self.objective_relative * scale + self.objective_absolute


@dataclass(frozen=True)
class SearchResult:
    """What a search found: every start's row, the optima (lowest objective first; each row's
    "solution" is its Solution, to write or inspect), the files."""

    folder: pathlib.Path
    starts: tuple[dict[str, Any], ...]
    optima: tuple[dict[str, Any], ...]
    best: pathlib.Path | None  # the lowest optimum's results folder (None: no start succeeded)

    @property
    def successful(self) -> int:
        return sum(1 for row in self.starts if row["success"])


def _check_seed(seed, what: str) -> None:
    if seed is None or isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ProblemError(f"search: {what} needs a seed, a non-negative integer; got {seed!r}")


def draw_starts(starts: int, seed: int | None, design: str, own_duration: float,
                duration_bounds: tuple[float, float], perturbation: float = 0.0) -> list[dict[str, Any]]:
    """The starts' (amplitude_scale, duration_s, perturbation_rad): `design` "random" (from
    `seed`), "grid", or "perturbed" (the file's own amplitude and duration, so that only the
    perturbation differs between starts). `perturbation` (rad, >= 0; > 0 for "perturbed") is the
    standard deviation sigma of the random angles added to the guess (`start_guess`), drawn from
    `seed` and the start's index."""
    if isinstance(starts, bool) or not isinstance(starts, (int, np.integer)) or starts < 1:
        raise ProblemError(f"search: starts must be a positive integer, got {starts!r}")
    if design not in DESIGNS:
        raise ProblemError(f"search: unknown design '{design}'; choices: {', '.join(DESIGNS)}")
    if isinstance(perturbation, bool) or not isinstance(perturbation, (int, float, np.floating, np.integer)) \
            or not (math.isfinite(perturbation) and 0 <= perturbation <= MAX_PERTURBATION):
        raise ProblemError(f"search: perturbation must be a standard deviation from 0 to {MAX_PERTURBATION:g} rad "
                           f"({math.degrees(MAX_PERTURBATION):g} deg), got {perturbation!r}")
    if design == "perturbed" and perturbation == 0:
        raise ProblemError("search: design 'perturbed' needs a perturbation above 0 (--perturbation-deg SIGMA)")
    if perturbation > 0:
        _check_seed(seed, "a random perturbation")
    lower, upper = max(duration_bounds[0], 1e-3), duration_bounds[1]
    durations = (float(np.clip(own_duration * DURATION_RANGE[0], lower, upper)),
                 float(np.clip(own_duration * DURATION_RANGE[1], lower, upper)))
    if design == "random":
        _check_seed(seed, "a random design")
        generator = np.random.default_rng(int(seed))
        draws = [(float(generator.uniform(*AMPLITUDE_RANGE)), float(generator.uniform(*durations)))
                 for _ in range(starts)]
    elif design == "perturbed":
        draws = [(1.0, float(np.clip(own_duration, lower, upper)))] * starts
    else:
        amplitudes = max(d for d in range(1, math.isqrt(starts) + 1) if starts % d == 0)
        draws = [(float(a), float(d)) for a in np.linspace(*AMPLITUDE_RANGE, amplitudes)
                 for d in np.linspace(*durations, starts // amplitudes)]
        if amplitudes == 1:  # one level: the file's own amplitude
            draws = [(1.0, d) for _, d in draws]
    extra = {"perturbation_rad": float(perturbation), "perturbation_seed": None if perturbation == 0 else int(seed)}
    return [{"index": i, "amplitude_scale": a, "duration_s": d, **extra} for i, (a, d) in enumerate(draws)]


def perturbation_generator(start: dict[str, Any]) -> np.random.Generator | None:
    """The random stream of one start's perturbation: from the search's seed and the start's index
    alone, so a start's guess does not depend on which worker draws it or in what order."""
    if not start.get("perturbation_rad"):
        return None
    return np.random.default_rng([int(start["perturbation_seed"]), int(start["index"])])


def start_guess(guess: Guess, amplitude_scale: float, duration: float, perturbation: float = 0.0,
                generator: np.random.Generator | None = None) -> Guess:
    """`guess` with its angles scaled about their mean by `amplitude_scale`, lasting `duration` (s),
    and, with `perturbation` sigma > 0 (rad), an independent N(0, sigma) added to every joint angle
    at every node (Kelly 2017's multistart: the guess plus Gaussian noise). The velocities are
    the scaled guess's (the noise is not differentiated: it would put rates of sigma / dt into
    the guess), or None as in `guess`."""
    own = guess.dt * (guess.q.shape[1] - 1)
    mean = guess.q.mean(axis=1, keepdims=True)
    q = mean + amplitude_scale * (guess.q - mean)
    if perturbation > 0:
        if generator is None:
            raise ProblemError("start_guess: a perturbation needs a random generator (perturbation_generator)")
        q = q + generator.normal(0.0, perturbation, size=q.shape)
    v = None if guess.v is None else guess.v * amplitude_scale * own / duration
    return Guess(q=q, dt=duration / (guess.q.shape[1] - 1), v=v)


# --- the tasks a worker runs ----------------------------------------------------------------------
_LOADED: dict[str, Any] = {}  # per process: the problem is read once, not once per start


def _loaded(settings: dict[str, Any]):
    key = json.dumps([settings["problem"], settings["parameters"]], sort_keys=True)
    if key not in _LOADED:
        _LOADED.clear()
        _LOADED[key] = load_problem(settings["problem"], parameters=settings["parameters"], check=False)
    return _LOADED[key]


def solve_start(start: dict[str, Any], settings: dict[str, Any]) -> dict[str, Any]:
    """One start: a single local IPOPT solve from the reshaped guess. Never raises for a failed
    solve: the row says what happened. Returns {"row", "solution"} (the Solution when it succeeded).
    The row's "certified": the start reached the objective's lower bound (`Problem.lower_bound`), so
    its optimum is a global one (`spacetime.solvers.multistart.certifies`)."""
    from spacetime.solvers.multistart import certifies
    from spacetime.solvers.single_phase import solve

    row = {**start, "status": "error", "success": False, "certified": False, "objective": None, "period_s": None,
           "max_abs_torque": None, "iterations": None, "optimum": None, "error": None}
    try:
        loaded = _loaded(settings)
        guess = start_guess(loaded.guess, start["amplitude_scale"], start["duration_s"],
                            start.get("perturbation_rad", 0.0), perturbation_generator(start))
        solution = solve(loaded.problem, guess, loaded.ipopt, progress=False, check_discretisation=False)
    except SpacetimeError as exc:
        return {"row": {**row, "error": str(exc)}, "solution": None}
    row.update(status=solution.status, success=solution.success,
               certified=certifies(solution, loaded.problem.lower_bound()), objective=solution.objective,
               period_s=solution.period, max_abs_torque=solution.max_abs_torque, iterations=solution.iterations)
    return {"row": row, "solution": solution if solution.success else None}


def optimum_stability(optimum: dict[str, Any], settings: dict[str, Any]) -> dict[str, Any]:
    """The stability columns of one optimum (see the module docstring); never raises."""
    from spacetime.walking.limit_cycle import find_limit_cycle

    loaded = _loaded(settings)
    walker = loaded.problem.walker
    none = {"stability_of": None, "stable": None, "largest_multiplier": None, "floquet_multipliers": None,
            "fixed_point_distance": None}
    if walker is None:
        return {**none, "stability_note": "no walker: no step-to-step map"}
    passive = optimum["max_abs_torque"] < PASSIVE_TORQUE
    kind = "passive limit cycle" if passive else "open-loop torque replay"
    torque = None if passive else torque_replay(walker, optimum["t"], optimum["tau"], optimum["actuated"])
    try:
        # A step lasting twice the solved one is not this gait: stop it there rather than at 5 s.
        cycle = find_limit_cycle(walker, optimum["q0"], optimum["v0"], torque,
                                 max_step_time=STEP_TIME_FACTOR * float(optimum["t"][-1]),
                                 **({} if passive else {"tolerance": REPLAY_TOLERANCE}))
    except SpacetimeError as exc:
        return {**none, "stability_of": kind, "stability_note": f"no fixed point: {exc}"}
    multipliers = cycle.floquet_multipliers
    distance = float(np.abs(np.concatenate([cycle.q - optimum["q0"], cycle.v - optimum["v0"]])).max())
    return {"stability_of": kind, "stable": cycle.stable, "largest_multiplier": float(np.abs(multipliers).max()),
            "floquet_multipliers": " ".join(f"{m.real:.6g}{m.imag:+.6g}j" for m in multipliers),
            "fixed_point_distance": distance, "stability_note": None}


# --- the client side -----------------------------------------------------------------------------
def group_optima(rows: list[dict[str, Any]], solutions: Mapping[int, Any],
                 tolerances: GroupingTolerances = GroupingTolerances()) -> list[dict[str, Any]]:
    """The distinct optima among the successful starts (greedy, in start order), lowest objective
    first; each row's "optimum" is set to its group's number (0: the lowest). An optimum is
    "certified" (a global optimum) when the start that represents it reached the objective's lower
    bound (its row's "certified")."""
    groups: list[dict[str, Any]] = []
    for row in sorted(rows, key=lambda r: r["index"]):
        solution = solutions.get(row["index"])
        if solution is None:
            continue
        member = {"period_s": solution.period, "objective": solution.objective,
                  "state": np.concatenate([solution.q[0], solution.v[0]]), "q": np.asarray(solution.q)}
        for group in groups:
            if tolerances.same(group["key"], member):
                group["starts"].append(row["index"])
                group["members"].append(member)
                break
        else:
            groups.append({"key": member, "starts": [row["index"]], "members": [member], "solution": solution})
    groups.sort(key=lambda g: (g["key"]["objective"], g["starts"][0]))
    by_index = {row["index"]: row for row in rows}
    optima = []
    for number, group in enumerate(groups):
        for index in group["starts"]:
            by_index[index]["optimum"] = number
        solution = group["solution"]
        optima.append({"optimum": number, "count": len(group["starts"]), "objective": solution.objective,
                       "certified": bool(by_index[group["starts"][0]].get("certified")),
                       "period_s": solution.period, "max_abs_torque": solution.max_abs_torque,
                       "first_start": group["starts"][0], "starts": " ".join(map(str, group["starts"])),
                       "solution": solution, **_spread(group["members"])})
    return optima


def _spread(members: list[dict[str, Any]]) -> dict[str, float]:
    """How far apart a group's members are: what the solver's tolerances leave between repeats."""
    periods = [m["period_s"] for m in members]
    states = np.array([m["state"] for m in members])
    objectives = [m["objective"] for m in members]
    scale = max(abs(o) for o in objectives)
    trajectories = np.array([m["q"] for m in members])
    return {"spread_period_s": max(periods) - min(periods),
            "spread_state": float((states.max(axis=0) - states.min(axis=0)).max()),
            "spread_trajectory": float((trajectories.max(axis=0) - trajectories.min(axis=0)).max()),
            "spread_objective_relative": (max(objectives) - min(objectives)) / scale if scale > 0 else 0.0}


def _write_csv(path: pathlib.Path, rows: list[dict[str, Any]], columns: tuple[str, ...]) -> None:
    def write(target: pathlib.Path) -> None:
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=list(columns), extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({key: table_cell(row.get(key)) for key in columns})
        target.write_text(text.getvalue(), encoding="utf-8")

    write_file(path, write)


def _start_line(done: int, total: int, row: dict[str, Any], seconds: float) -> str:
    noise = f", noise {math.degrees(row['perturbation_rad']):.3g} deg" if row.get("perturbation_rad") else ""
    head = (f"[{done:{len(str(total))}d}/{total}] start {row['index']} (amplitude x{row['amplitude_scale']:.3f}, "
            f"duration {row['duration_s']:.3f} s{noise})")
    if row["objective"] is None:
        return f"{head}: error: {row['error']} [{seconds:.0f} s]"
    return (f"{head}: {row['status']}, objective {row['objective']:.4g}, period {row['period_s']:.4f} s, "
            f"max |torque| {row['max_abs_torque']:.3g} N m [{seconds:.0f} s]")


def _verdict(optimum: dict[str, Any]) -> str:
    verdict = {True: "stable", False: "unstable", None: "stability unknown"}[optimum.get("stable")]
    largest = optimum.get("largest_multiplier")
    return (f"{optimum.get('stability_of') or 'no stability'}: {verdict}"
            + (f", largest |multiplier| {largest:.4f}" if largest is not None else ""))


def search_optima(problem: str | pathlib.Path, starts: int, out: str | pathlib.Path, *, seed: int | None = 0,
                  design: str = "random", perturbation: float = 0.0, parameters: Mapping[str, Any] | None = None,
                  engine: Engine | None = None, tolerances: GroupingTolerances = GroupingTolerances(),
                  stability: bool = True, progress: bool = True, command: list[str] | None = None) -> SearchResult:
    """Solve `problem` (a name or .toml file) from `starts` reshaped guesses on `engine` (default: a
    local Dask cluster), group the distinct optima and find each one's stability; write OUT.

    `parameters` override the file's values as in `load_problem` (for example {"nodes": 40}).
    `perturbation` (rad): the standard deviation of the Gaussian angles added to each start's guess
    at every node and joint (0: none; design "perturbed": only those).
    Bad input (starts < 1, an unknown problem or design, a non-empty OUT) is a one-line error
    before anything is solved or written.
    """
    from spacetime.io.folders import check_output_folder
    from spacetime.io.metadata import solution_results
    from spacetime.io.results import write_results

    path = find_problem(problem)
    parameters = dict(parameters or {})
    loaded = load_problem(path, parameters=parameters, check=True)
    own = loaded.guess.dt * (loaded.guess.q.shape[1] - 1)
    if loaded.problem.model.nq != loaded.problem.model.nv:
        raise ProblemError(f"{path}: search reshapes the guess's joint angles; this model has a floating base "
                           f"(nq = {loaded.problem.model.nq} != nv = {loaded.problem.model.nv})")
    drawn = draw_starts(starts, seed, design, own, loaded.problem.duration_bounds(), perturbation)
    out = pathlib.Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ProblemError(f"search: output folder {out} exists and is not empty; choose another with --out")
    engine = engine or Engine()
    settings = {"problem": str(path.resolve()), "parameters": parameters}
    say = print if progress else (lambda *_, **__: None)
    started = time.perf_counter()
    token = hashlib.sha256(f"{out.resolve()}{time.time_ns()}".encode()).hexdigest()[:10]
    rows: dict[int, dict[str, Any]] = {}
    solutions: dict[int, Any] = {}
    with engine.connect() as runner:
        out.mkdir(parents=True, exist_ok=True)
        noise = (f", each guess perturbed by N(0, {math.degrees(perturbation):.3g} deg) at every node and joint"
                 if perturbation > 0 else "")
        say(f"spacetime: searching {path.stem} from {len(drawn)} {design} starts"
            f"{f' (seed {seed})' if design == 'random' or perturbation > 0 else ''}{noise} on {engine.description}; "
            f"results in {out}", flush=True)
        handles = [runner.submit(solve_start, start, settings, key=f"search-{token}-{start['index']}")
                   for start in drawn]
        with Progress(progress) as display:  # a bar of the starts done on a terminal; the lines either way
            display.begin("starts", "starts", total=len(drawn))
            for _, outcome in runner.as_completed(handles):
                row = outcome["row"]
                rows[row["index"]] = row
                if outcome["solution"] is not None:
                    solutions[row["index"]] = outcome["solution"]
                display.line(_start_line(len(rows), len(drawn), row, time.perf_counter() - started))
                display.advance("starts", len(rows))
        ordered = [rows[i] for i in sorted(rows)]
        optima = group_optima(ordered, solutions, tolerances)
        walker = loaded.problem.walker
        for optimum in optima:
            solution = optimum["solution"]
            optimum["step_length_m"] = (None if walker is None else
                                        float(np.array(walker.swing_foot_position(solution.q[-1])).ravel()[0]))
        if stability:
            handles = {}
            for optimum in optima:
                solution = optimum["solution"]
                summary = {"q0": solution.q[0], "v0": solution.v[0], "t": solution.t, "tau": solution.tau,
                           "actuated": list(solution.actuated), "max_abs_torque": solution.max_abs_torque}
                handles[runner.submit(optimum_stability, summary, settings,
                                      key=f"search-{token}-stability-{optimum['optimum']}")] = optimum
            say(f"spacetime: {len(optima)} distinct optima among {len(solutions)} successful starts; finding "
                "their stability", flush=True)
            for done, (handle, found) in enumerate(runner.as_completed(list(handles)), 1):
                optimum = handles[handle]
                optimum.update(found)
                say(f"[{done:{len(str(len(optima)))}d}/{len(optima)}] optimum {optimum['optimum']}: "
                    f"{_verdict(optimum)} [{time.perf_counter() - started:.0f} s]", flush=True)
    for optimum in optima:
        say(f"optimum {optimum['optimum']}: {optimum['count']} of {len(solutions)} successful starts, objective "
            f"{optimum['objective']:.4g}, period {optimum['period_s']:.4f} s, max |torque| "
            f"{optimum['max_abs_torque']:.3g} N m{'; certified global optimum' if optimum['certified'] else ''}; "
            f"{_verdict(optimum)}", flush=True)
    _write_csv(out / "starts.csv", ordered, START_COLUMNS)
    _write_csv(out / "optima.csv", optima, OPTIMUM_COLUMNS)
    best = None
    if optima:
        from spacetime.solvers.ipopt import DEFAULT_IPOPT
        from spacetime.solvers.solution import with_discretisation_error

        solution = with_discretisation_error(loaded.problem, optima[0]["solution"])
        ipopt = {**DEFAULT_IPOPT, **loaded.ipopt}
        ipopt.pop("print_level", None)
        metadata, trajectory = solution_results(solution, walker, problem_file=loaded.metadata, ipopt=ipopt,
                                                command=command, stability=stability, problem=loaded.problem)
        metadata["search"] = {"optimum": 0, "count": optima[0]["count"], "starts": optima[0]["starts"],
                              "certified": optima[0]["certified"]}
        check_output_folder(out / "best", False)
        best = write_results(out / "best", metadata, trajectory)
    record = {"format": SEARCH_FORMAT, "format_version": 1, "problem": str(path.resolve()),
              "sha256": hashlib.sha256(path.read_bytes()).hexdigest(), "parameters": parameters,
              "starts": len(drawn), "seed": seed, "design": design, "perturbation_rad": perturbation,
              "perturbation_deg": math.degrees(perturbation), "amplitude_range": AMPLITUDE_RANGE,
              "duration_range": DURATION_RANGE, "tolerances": asdict(tolerances), "passive_torque": PASSIVE_TORQUE,
              "successful": len(solutions), "optima": len(optima), "lower_bound": loaded.problem.lower_bound(),
              "certified": bool(optima and optima[0]["certified"]), "engine": engine.description,
              "wall_time_s": time.perf_counter() - started, "command": command}
    write_file(out / "search.json", lambda target: target.write_text(json.dumps(record, indent=2) + "\n",
                                                                         encoding="utf-8"))
    say(f"spacetime: {len(solutions)} of {len(drawn)} starts succeeded, {len(optima)} distinct optima; "
        f"tables {out / 'optima.csv'} and {out / 'starts.csv'}", flush=True)
    return SearchResult(folder=out, starts=tuple(ordered),
                        optima=tuple(optima),
                        best=best)


def load_optima(out: str | pathlib.Path) -> list[dict[str, str]]:
    """The rows of OUT/optima.csv as strings (empty cells for missing values)."""
    return read_table(out, "optima.csv", "search")
