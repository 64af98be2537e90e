"""The passive compass walker's bifurcation diagram against slope: period one, two, four, chaos.

Three sources, each independent of the others:

- the period-one branch from the simulator: the fixed point of the step-to-step map
  (`find_limit_cycle`, Newton shooting) continued from slope to slope (each slope's Newton started
  from its neighbours' fixed points, see `period_one_branch`), with its Floquet multipliers. It
  exists beyond the first period doubling, but unstable there;
- the attractor from the simulator: from a state near the period-one gait, `transient` steps are
  walked and the next `recorded` ones kept; the smallest p in 1, 2, 4, 8, 16 with every recorded
  step equal to the one p steps later (to `ORDER_TOLERANCE`) is the gait's period (None: no
  period found, chaos or a transient that has not died out; "fell": the walker fell);
- the optimizer: a sweep of a one-step periodic problem (`downhill-walk`, least squared torques),
  whose zero-torque optimum is the period-one gait, stable or not. Period-two gaits from the
  optimizer need a two-step periodic problem, i.e. two phases, which spacetime does not have yet.

`period_doubling_slope` finds where a period-one multiplier crosses -1 (the flip bifurcation) by
bisection along the branch. Both take the compass walker's parameters and a start, so that other
walkers (Garcia et al.'s simplest walker: `CompassWalkerParameters(hip_mass=1, leg_mass=1e-6, a=0,
b=1)` from their published fixed point) are studied the same way.
"""

from __future__ import annotations

import csv
import io
import logging
import math
import os
import pathlib
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from spacetime._files import write_file
from spacetime.model.generators.compass_walker import CompassWalkerParameters
from spacetime.studies.engine import Connected, Engine
from spacetime.errors import ProblemError, ResultsError, SolverError, SpacetimeError
from spacetime.walking.limit_cycle import MAX_ITERATIONS, find_limit_cycle
from spacetime.walking.simulate import seed_forward_run, seed_initial_state, simulate
from spacetime.walking.walker import Walker

log = logging.getLogger(__name__)

ORDER_TOLERANCE = 1e-6  # rad, rad/s: recorded states this close count as the same step
ORDERS = (1, 2, 4, 8, 16)
# The attractor's steps: tolerances looser than the limit cycle's (1e-12), still far below the
# 1e-6 at which steps count as equal, so that 300 steps take about 2 s.
SIMULATION_TOLERANCE = 1e-10


@dataclass(frozen=True, eq=False)
class BranchPoint:
    """The period-one gait at one slope, from the simulator."""

    slope: float  # rad
    period: float  # s
    step_length: float  # m
    inter_leg_angle: float  # rad, between the legs at heel strike
    floquet_multipliers: np.ndarray  # complex, largest magnitude first
    stable: bool
    q: np.ndarray  # just after heel strike
    v: np.ndarray
    residual: float = math.nan  # max |P(x) - x| at the fixed point (rad, rad/s)


@dataclass(frozen=True, eq=False)
class Attractor:
    """Where the passive walker settles at one slope: the periods and angles of `recorded` steps."""

    slope: float
    order: int | str | None  # 1, 2, 4, ...; None (no period found); "fell"
    periods: np.ndarray  # s, the recorded steps
    inter_leg_angles: np.ndarray  # rad, at each recorded heel strike
    message: str


def _walker(slope: float, parameters: CompassWalkerParameters) -> Walker:
    return Walker.compass(parameters, slope=slope)


# Continuation: a slope that Newton shooting does not reach from the predicted state is approached
# through slopes halfway to it, at most this many times halved (a step of 1/64 the grid's).
MAX_HALVINGS = 6
# Newton from a continuation predictor converges in 2-5 iterations where it converges at all; a
# predictor that has not converged in this many is abandoned for a shorter step.
CONTINUATION_ITERATIONS = 12
# A continuation step is accepted when Newton's correction to the predictor is at most this share
# of the predicted move (plus Newton's own accuracy, 1e-10, with room): a smooth branch's secant error
# is second order in the step and its move first order, so a larger correction means the step is too
# long for the secant or Newton has jumped to another gait; either way the step is halved.
CORRECTION_RATIO = 0.25
CORRECTION_FLOOR = 1e-8


def _seed_start(slope: float, parameters: CompassWalkerParameters) -> BranchPoint:
    """The period-one gait at `slope` from the seed's start: Newton from the last heel strike of
    the seed's forward run (50 steps) when it walks them all, else from the seed's initial state
    itself (near the period doubling, at 4.36 to 4.5 deg, the seed's forward run falls: measured)."""
    walker = _walker(slope, parameters)
    candidates = []
    run = seed_forward_run(walker, steps=50)
    if run.completed:
        candidates.append((run.steps[-1].q_after_strike, run.steps[-1].v_after_strike))
    candidates.append(seed_initial_state())
    failures = [] if run.completed else [f"the seed's forward run falls ({run.message})"]
    for q, v in candidates:
        try:
            return _cycle(slope, parameters, q, v)
        except SpacetimeError as exc:
            failures.append(str(exc))
    raise SolverError(f"period_one_branch: no period-one gait at slope {slope} rad from the seed's start "
                      f"({'; '.join(failures)}); give start=(q, v), a state just after a heel strike near the "
                      "gait (the seed's start suits the nominal compass walker)")


def _cycle(slope: float, parameters: CompassWalkerParameters, q: np.ndarray, v: np.ndarray,
           max_iterations: int = MAX_ITERATIONS) -> BranchPoint:
    cycle = find_limit_cycle(_walker(slope, parameters), q, v, max_iterations=max_iterations)
    return BranchPoint(slope=slope, period=cycle.period, step_length=cycle.step_length,
                       inter_leg_angle=abs(float(cycle.step.q_before_strike[1])),
                       floquet_multipliers=cycle.floquet_multipliers, stable=cycle.stable, q=cycle.q, v=cycle.v,
                       residual=cycle.residual)


def _state(point: BranchPoint) -> np.ndarray:
    return np.concatenate([point.q, point.v])


def _distance(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max())


def _continue(slope: float, history: list[BranchPoint], parameters: CompassWalkerParameters,
              halvings: int = MAX_HALVINGS) -> BranchPoint:
    """The period-one gait at `slope` by Newton shooting continued from the last point of `history`
    (natural-parameter continuation).

    With two points the predictor is the secant through them, and Newton's result is accepted
    only if its correction to the predictor is at most CORRECTION_RATIO of the predicted move
    (plus CORRECTION_FLOOR): a smooth branch's secant error shrinks with the step squared, its move
    with the step, so a larger correction means the step is too long or Newton has jumped to
    another gait (for Garcia's walker the short-period gait lies 0.006 rad from the long one).
    With one point, the step is checked by step doubling: the gait at `slope` must be where the
    secant through the last point and the gait halfway predicts it, by the same test. A rejected
    or failed step is taken in two halves, the halfway point joining `history`, at most
    `halvings` times. SolverError otherwise.
    """
    last = history[-1]
    n = last.q.size
    failure = "no fixed point"

    def attempt(at: float, x: np.ndarray) -> BranchPoint | None:
        nonlocal failure
        try:
            return _cycle(at, parameters, x[:n], x[n:], CONTINUATION_ITERATIONS)
        except SpacetimeError as exc:
            failure = str(exc)
            return None

    if len(history) >= 2 and history[-2].slope != last.slope:
        before = history[-2]
        ratio = (slope - last.slope) / (last.slope - before.slope)
        predictor = _state(last) + ratio * (_state(last) - _state(before))
        for x in (predictor, _state(last)):
            point = attempt(slope, x)
            if point is None:
                continue
            correction, move = _distance(_state(point), predictor), _distance(predictor, _state(last))
            if correction <= CORRECTION_RATIO * move + CORRECTION_FLOOR:
                return point
            failure = (f"Newton's correction to the secant predictor ({correction:.3g}) is more than "
                       f"{CORRECTION_RATIO:g} of the predicted move ({move:.3g}): too long a step, or another gait")
    else:
        point = attempt(slope, _state(last))
        middle = None if point is None else attempt((last.slope + slope) / 2, _state(last))
        if middle is not None:
            predictor = 2 * _state(middle) - _state(last)
            correction, move = _distance(_state(point), predictor), _distance(_state(middle), _state(last))
            if correction <= CORRECTION_RATIO * move + CORRECTION_FLOOR:
                history.append(middle)
                return point
            failure = (f"step doubling: the gait found is {correction:.3g} from where the gait halfway predicts it, "
                       f"more than {CORRECTION_RATIO:g} of the move to halfway ({move:.3g}): too long a step, "
                       "or another gait")
    if halvings == 0:
        raise SolverError(f"period_one_branch: Newton shooting did not continue the period-one gait from slope "
                          f"{last.slope} to {slope} rad, even in steps of 1/{2**MAX_HALVINGS} ({failure})")
    history.append(_continue((last.slope + slope) / 2, history, parameters, halvings - 1))
    return _continue(slope, history, parameters, halvings - 1)


def period_one_branch(slopes: Sequence[float], parameters: CompassWalkerParameters = CompassWalkerParameters(),
                      start: tuple[np.ndarray, np.ndarray] | None = None) -> list[BranchPoint]:
    """The period-one gait at each slope (rad, in the order given), stable or not, by continuation.

    The first slope's gait is found by Newton shooting from `start` (q, v after a heel strike) or,
    without one, from the seed's start (`_seed_start`); SolverError if it is not found. Each next
    slope starts from its neighbour's fixed point, moved by the secant through the two previous
    points, with the slope step halved where Newton does not converge (`_continue`); so the branch
    is followed past the period doubling, where it is unstable. A slope that cannot be reached so
    ends the branch (the points found so far are returned).
    """
    slopes = [float(s) for s in slopes]
    if not slopes:
        raise ProblemError("period_one_branch: no slopes")
    if start is None:
        first = _seed_start(slopes[0], parameters)
    else:
        try:
            first = _cycle(slopes[0], parameters, *start)
        except SpacetimeError as exc:
            raise SolverError(f"period_one_branch: no period-one gait at slope {slopes[0]} rad from the given "
                              f"start ({exc})") from None
    branch, history = [first], [first]
    for slope in slopes[1:]:
        try:
            point = _continue(slope, history, parameters)
        except SpacetimeError as exc:
            log.info("%s", exc)
            break
        history.append(point)
        branch.append(point)
    return branch


def _flip_margin(point: BranchPoint) -> float:
    """Most negative real part among the (nearly) real multipliers, plus 1: < 0 past the flip."""
    real = [z.real for z in point.floquet_multipliers if abs(z.imag) < 1e-9]
    return (min(real) if real else 0.0) + 1.0


def period_doubling_slope(lower: float, upper: float,
                          parameters: CompassWalkerParameters = CompassWalkerParameters(),
                          tolerance: float = 1e-6,
                          start: tuple[np.ndarray, np.ndarray] | None = None) -> BranchPoint:
    """The period-one gait where a Floquet multiplier crosses -1, between slopes lower and upper (rad).

    The two ends come from `period_one_branch([lower, upper], parameters, start)`: `start` (q, v
    just after a heel strike, near the gait at `lower`) for walkers the seed's start does not suit,
    such as Garcia's simplest walker. Then bisection along the branch to `tolerance` rad in slope,
    each trial's Newton shooting started from the straight line between the two ends (their fixed
    points interpolated at its slope, `_continue`). ProblemError unless the
    multiplier is above -1 at `lower` and below at `upper`; SolverError when the branch does not
    reach `upper`.
    """
    if not (math.isfinite(lower) and math.isfinite(upper) and lower < upper):
        raise ProblemError(f"period_doubling_slope: need finite slopes lower < upper (rad), got {lower} and {upper}")
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise ProblemError(f"period_doubling_slope: tolerance must be a positive number (rad), got {tolerance}")
    ends = period_one_branch([lower, upper], parameters, start=start)
    if len(ends) < 2:
        raise SolverError(f"period_doubling_slope: the period-one gait found at slope {lower} rad does not continue "
                          f"to {upper} rad (Newton shooting from its neighbours failed; see the log)")
    low, high = ends
    if not (_flip_margin(low) > 0 > _flip_margin(high)):
        raise ProblemError(f"period_doubling_slope: no multiplier crosses -1 between slopes {lower} and {upper} "
                           f"rad (smallest real multipliers {_flip_margin(low) - 1:.4g} and "
                           f"{_flip_margin(high) - 1:.4g})")
    while high.slope - low.slope > tolerance:
        # history [high, low]: the secant predictor at the midpoint is the two ends' mean
        middle = _continue((low.slope + high.slope) / 2, [high, low], parameters)
        if _flip_margin(middle) > 0:
            low = middle
        else:
            high = middle
    return low if abs(_flip_margin(low)) < abs(_flip_margin(high)) else high


def period_order(states: np.ndarray, tolerance: float = ORDER_TOLERANCE) -> int | None:
    """The smallest p in ORDERS with states[k + p] == states[k] (to `tolerance`) for every k."""
    states = np.asarray(states, dtype=float)
    for p in ORDERS:
        if 2 * p > len(states):
            break
        if np.abs(states[p:] - states[:-p]).max() < tolerance:
            return p
    return None


def attractor(slope: float, q0: np.ndarray, v0: np.ndarray, parameters: CompassWalkerParameters = CompassWalkerParameters(),
              transient: int = 300, recorded: int = 32) -> Attractor:
    """Walk `transient` steps from (q0, v0), then record `recorded` steps and their period."""
    walker = _walker(slope, parameters)
    simulation = simulate(walker, q0, v0, transient + recorded, samples=2, rtol=SIMULATION_TOLERANCE,
                          atol=SIMULATION_TOLERANCE)
    if not simulation.completed:
        return Attractor(slope, "fell", np.zeros(0), np.zeros(0), simulation.message)
    steps = simulation.steps[transient:]
    states = np.array([step.state_after_strike for step in steps])
    order = period_order(states)
    return Attractor(slope=slope, order=order, periods=np.array([s.period for s in steps]),
                     inter_leg_angles=np.array([abs(float(s.q_before_strike[1])) for s in steps]),
                     message=f"period {order}" if order else "no period up to 16 among the recorded steps")


def _attractor_task(slope, q0, v0, parameters, transient, recorded) -> Attractor:
    return attractor(slope, q0, v0, parameters, transient, recorded)


# A small push off the period-one gait, so that an unstable gait is left for the attractor.
PERTURBATION = 1e-4


def attractors(branch: Sequence[BranchPoint], parameters: CompassWalkerParameters = CompassWalkerParameters(),
               engine: Engine | None = None, transient: int = 300, recorded: int = 32) -> list[Attractor]:
    """The attractor at each slope of the branch, from its period-one gait pushed by PERTURBATION;
    one engine task per slope (they are independent)."""
    engine = engine or Engine(serial=True)
    token = time.time_ns()
    with engine.connect() as runner:
        handles = [runner.submit(_attractor_task, point.slope, point.q + PERTURBATION, point.v, parameters,
                                 transient, recorded, key=f"attractor-{token}-{index}")
                   for index, point in enumerate(branch)]
        found = {id(handle): result for handle, result in runner.as_completed(handles)}
    return [found[id(handle)] for handle in handles]


# --- the diagram -------------------------------------------------------------------------------------
CSV_COLUMNS = ("source", "slope_rad", "slope_deg", "period_s", "inter_leg_angle_rad", "order", "stable",
               "smallest_real_multiplier", "floquet_multipliers", "residual")


def diagram_rows(branch: Sequence[BranchPoint], found: Sequence[Attractor],
                 optimizer: Sequence[dict] = ()) -> list[dict]:
    """One row per point of the diagram: the branch, each recorded attractor step, each optimizer gait."""
    rows = []
    for point in branch:
        rows.append({"source": "simulator period-one branch", "slope_rad": point.slope, "period_s": point.period,
                     "inter_leg_angle_rad": point.inter_leg_angle, "order": 1, "stable": point.stable,
                     "smallest_real_multiplier": _flip_margin(point) - 1,
                     "floquet_multipliers": " ".join(f"{z.real:.9g}{z.imag:+.9g}j" for z in point.floquet_multipliers),
                     "residual": point.residual})
    for item in found:
        if item.order == "fell":
            rows.append({"source": "simulator attractor", "slope_rad": item.slope, "order": "fell"})
            continue
        distinct = sorted({(round(p, 9), round(a, 9)) for p, a in zip(item.periods, item.inter_leg_angles)})
        for period, angle in distinct:
            rows.append({"source": "simulator attractor", "slope_rad": item.slope, "period_s": period,
                         "inter_leg_angle_rad": angle, "order": item.order if item.order else "none"})
    for row in optimizer:
        rows.append({"source": "optimizer (one-step periodic problem)", **row})
    for row in rows:
        row["slope_deg"] = math.degrees(row["slope_rad"])
    return rows


def write_csv(path: pathlib.Path, rows: Sequence[dict]) -> None:
    """The diagram's rows as CSV (CSV_COLUMNS), written atomically (`spacetime._files.write_file`)."""
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=CSV_COLUMNS, extrasaction="ignore", lineterminator="\r\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({key: ("" if row.get(key) is None else row.get(key)) for key in CSV_COLUMNS})
    write_file(path, text.getvalue())


def plot(path: pathlib.Path, rows: Sequence[dict], doubling: BranchPoint | None = None) -> None:
    """Step period and inter-leg angle against slope (deg), PNG by matplotlib's Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    figure = Figure(figsize=(8, 7), constrained_layout=True)
    axes = figure.subplots(2, 1, sharex=True)
    for axis, key, label, scale in ((axes[0], "period_s", "step period (s)", 1.0),
                                    (axes[1], "inter_leg_angle_rad", "inter-leg angle at heel strike (deg)",
                                     180 / math.pi)):
        branch = [r for r in rows if r["source"].startswith("simulator period-one")]
        for stable, style, name in ((True, "-", "period one, stable (simulator)"),
                                    (False, "--", "period one, unstable (simulator)")):
            points = [(r["slope_deg"], r[key] * scale if stable == r["stable"] else np.nan) for r in branch]
            if any(np.isfinite(y) for _, y in points):
                axis.plot(*zip(*points), style, color="tab:blue", label=name)
        cloud = [r for r in rows if r["source"] == "simulator attractor" and r.get(key) is not None]
        axis.plot([r["slope_deg"] for r in cloud], [r[key] * scale for r in cloud], ".", color="black",
                  markersize=3, label="attractor after transients (simulator)")
        optimized = [r for r in rows if r["source"].startswith("optimizer") and r.get(key) is not None]
        if optimized:
            axis.plot([r["slope_deg"] for r in optimized], [r[key] * scale for r in optimized], "o",
                      markerfacecolor="none", color="tab:red", label="period one (optimizer, least torque)")
        if doubling is not None:
            axis.axvline(math.degrees(doubling.slope), color="grey", linewidth=0.8, linestyle=":",
                         label=f"Floquet multiplier -1 at {math.degrees(doubling.slope):.3f} deg")
        axis.set_ylabel(label)
        axis.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper left")
    axes[1].set_xlabel("slope (deg)")
    axes[0].set_title("Passive compass walker: period doubling against slope")
    picture = io.BytesIO()
    figure.savefig(picture, format="png", dpi=120)
    write_file(path, picture.getvalue())


def optimizer_rows(result) -> list[dict]:
    """Diagram rows from a slope sweep (`spacetime.studies.sweep.sweep` result) of a one-step periodic problem."""
    from spacetime.io.results import load_results

    rows = []
    for row in result.rows:
        if not row["success"]:
            continue
        results = load_results(result.folder / row["folder"])
        rows.append({"slope_rad": results["slope_rad"], "period_s": results["period_s"],
                     "inter_leg_angle_rad": abs(float(results.q[-1][1])), "order": 1, "stable": results["stable"]})
    return rows


BIFURCATION_FILES = ("bifurcation.csv", "bifurcation.png", "optimizer")  # what a diagram's folder holds


def _claim_folder(out: pathlib.Path) -> None:
    """Create OUT, or accept it if it is empty or holds only an earlier diagram's files (replaced;
    its optimizer sweep resumes); anything else is refused in one line naming what is not ours."""
    from spacetime._files import check_destination, named

    if not os.path.lexists(out):
        check_destination(out)
    elif out.is_symlink() or not out.is_dir():
        raise ResultsError(f"{out}: exists and is not a folder; choose another --out")
    else:
        foreign = sorted(p.name for p in out.iterdir() if p.name not in BIFURCATION_FILES)
        if foreign:
            raise ResultsError(f"{out}: holds files that are not a bifurcation diagram's: {named(foreign)}; "
                               "choose another --out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResultsError(f"{out}: cannot be created ({exc.strerror or exc})") from None


def bifurcation_diagram(slopes: Sequence[float], out: str | pathlib.Path, *, optimizer_nodes: int | None = 40,
                        engine: Engine | None = None, transient: int = 300, recorded: int = 32,
                        parameters: CompassWalkerParameters = CompassWalkerParameters(),
                        start: tuple[np.ndarray, np.ndarray] | None = None, progress: bool = True) -> dict:
    """Compute the diagram over `slopes` (rad, increasing) and write OUT/bifurcation.csv and .png.

    With `optimizer_nodes`, the optimizer's period-one gaits come from a sweep of `downhill-walk`
    at that many nodes into OUT/optimizer (resumable like any sweep); None leaves them out. That
    file's walker is the nominal one, so other `parameters` need optimizer_nodes=None. `start`
    (q, v after a heel strike near the gait at the first slope) as for `period_one_branch`.
    Returns {"branch", "attractors", "doubling" (the flip point, or None), "optimizer", "rows"}.
    """
    if optimizer_nodes is not None and parameters != CompassWalkerParameters():
        raise ProblemError("bifurcation_diagram: the optimizer's sweep solves downhill-walk, whose walker has the "
                           "nominal parameters, not these; give optimizer_nodes=None for other parameters")
    slopes = sorted(float(s) for s in slopes)
    out = pathlib.Path(out)
    _claim_folder(out)
    say = print if progress else (lambda *_, **__: None)
    engine = engine or Engine()
    with engine.connect() as runner:  # one cluster for the attractors and the optimizer's sweep
        return _diagram(slopes, out, optimizer_nodes, Connected(runner, engine.description),
                        transient, recorded, parameters, start, say)


def _diagram(slopes, out, optimizer_nodes, engine, transient, recorded, parameters, start, say) -> dict:
    from spacetime.studies.sweep import sweep

    say(f"spacetime: period-one branch at {len(slopes)} slopes (simulator, Newton shooting)", flush=True)
    branch = period_one_branch(slopes, parameters, start=start)
    if len(branch) < len(slopes):
        say(f"spacetime: the period-one branch ends at slope {branch[-1].slope:.6f} rad "
            f"({math.degrees(branch[-1].slope):.4f} deg): Newton shooting does not continue it to "
            f"{math.degrees(slopes[len(branch)]):.4f} deg", flush=True)
    doubling = None
    for low, high in zip(branch, branch[1:]):
        if _flip_margin(low) > 0 > _flip_margin(high):
            doubling = period_doubling_slope(low.slope, high.slope, parameters, start=(low.q, low.v))
            say(f"spacetime: a Floquet multiplier crosses -1 at slope {doubling.slope:.6f} rad "
                f"({math.degrees(doubling.slope):.4f} deg): period doubling", flush=True)
            break
    say(f"spacetime: attractors ({transient} transient + {recorded} recorded steps each) on {engine.description}",
        flush=True)
    found = attractors(branch, parameters, engine, transient, recorded)
    for item in found:
        say(f"  slope {math.degrees(item.slope):.3f} deg: {item.message}", flush=True)
    optimizer = []
    if optimizer_nodes is not None:
        result = sweep("downhill-walk", {"slope": slopes}, out / "optimizer", fixed={"nodes": optimizer_nodes},
                       engine=engine, progress=say is print)
        optimizer = optimizer_rows(result)
    rows = diagram_rows(branch, found, optimizer)
    write_csv(out / "bifurcation.csv", rows)
    plot(out / "bifurcation.png", rows, doubling)
    return {"branch": branch, "attractors": found, "doubling": doubling, "optimizer": optimizer, "rows": rows}
