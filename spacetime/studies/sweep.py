"""Parameter sweeps: one problem file solved over a grid of parameter values, with continuation.

    sweep("downhill-walk", {"slope": linspace(0.01, 0.06, 26)}, "results/slopes")

Every grid point (an *item*) is one solve of the problem file with `load_problem(file,
parameters={...})`; the names are those of `spacetime.problem_files.loader.problem_parameters`.

Continuation across workers. The items are put in order (a product of several parameters is
walked in a snake, so consecutive items differ in one value by one grid step) and cut into
`chains` contiguous runs of neighbours, by default one per worker. In a chain the first item is
solved as its problem file says (the multistart, if the file asks for it) and each next item is
warm-started from its neighbour's solution (`solve(..., x0=previous.x)`, every decision kept,
velocities included); if that warm solve fails or the decision vectors differ in size (a sweep
over `nodes`), the item is solved cold, as the file says. A warm solve that converges but misses
the objective's lower bound (`Problem.lower_bound`: a local minimum, where a sum of squares can
reach 0) is not taken: the item is solved by the certified multistart
(`spacetime.solvers.solve_multistart`), and its `start` says so. Its `certified` says whether the
item reached the objective's lower bound (a global optimum, however it was solved). Each item is one engine task that
depends on the previous one of its chain, so the chains run in parallel and an item starts as soon
as its neighbour is done.

Nothing finished is lost. Each task writes its item's results folder itself (atomically:
`spacetime.io.results.write_results`) under `OUT/items/`, and its decision vector under
`OUT/warm-starts/` just before, then returns; the table `OUT/sweep.csv` (one row per finished
item, rewritten atomically after each) is built from those folders. A task whose worker dies is
rerun by the scheduler; a task whose folder already exists returns it without solving. So an
interrupted sweep (Ctrl-C, a killed worker or client) is resumed by running it again into the same
folder: finished items are skipped, and the chains go on from the last finished neighbour.
`OUT/sweep.json` records the sweep (problem file, its sha256, the grid, fixed parameters) so that a
different sweep is not mixed into the folder.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import pathlib
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from spacetime._files import write_file
from spacetime.studies.engine import Engine
from spacetime.errors import ProblemError, ResultsError, SpacetimeError
from spacetime.limits import MAX_SWEEP_ITEMS, check_bound
from spacetime.progress import Progress
from spacetime.problem_files.loader import find_problem, load_problem

SWEEP_FORMAT = "spacetime-sweep"
COLUMNS = ("index", "chain", "start", "status", "success", "certified", "objective", "period_s", "step_length_m",
           "max_abs_torque", "iterations", "solve_time_s", "stable", "largest_multiplier",
           "max_constraint_violation", "folder", "error")


def parse_values(text: str, name: str = "parameter") -> list[float]:
    """Values of a parameter: `START:STOP:COUNT` (evenly spaced, both ends included) or `A,B,...`."""
    text = text.strip()
    if not text:
        raise ProblemError(f"{name}: no values; give START:STOP:COUNT (for example 0.01:0.06:26) or a "
                           "list A,B,C")
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise ProblemError(f"{name}: range '{text}' must be START:STOP:COUNT, for example 0.01:0.06:26")
        start, stop = (_number(p, name, text) for p in parts[:2])
        try:
            count = int(parts[2])
        except ValueError:
            raise ProblemError(f"{name}: range '{text}': COUNT must be an integer, got '{parts[2]}'") from None
        check_bound(f"{name}: range '{text}'", "COUNT", count, MAX_SWEEP_ITEMS)
        if count < 1 or (count == 1 and start != stop):
            raise ProblemError(f"{name}: range '{text}': COUNT must be at least 2 (1 only when START = STOP)")
        if start > stop:
            raise ProblemError(f"{name}: range '{text}' is reversed (START {start:g} > STOP {stop:g}); "
                               f"write {parts[1]}:{parts[0]}:{parts[2]}")
        return np.linspace(start, stop, count).tolist()
    values = [_number(part, name, text) for part in text.split(",")]
    return values


def _number(text: str, name: str, whole: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ProblemError(f"{name}: '{text}' in '{whole}' is not a number") from None
    if not math.isfinite(value):
        raise ProblemError(f"{name}: '{text}' in '{whole}' is not a finite number")
    return value


def parse_parameter(text: str) -> tuple[str, list[float]]:
    """`NAME=VALUES` (as `spacetime sweep --param` takes it) -> (name, values)."""
    name, equals, values = text.partition("=")
    name = name.strip()
    if not equals or not name:
        raise ProblemError(f"--param '{text}': expected NAME=VALUES, for example slope=0.01:0.06:26 or "
                           "slope=0.02,0.03")
    return name, parse_values(values, name)


def grid(parameters: Mapping[str, Sequence[float]]) -> list[dict[str, float]]:
    """The items of a product grid, in snake order: consecutive items are neighbours."""
    if not parameters:
        raise ProblemError("sweep: no parameter to sweep; give at least one, for example slope=0.01:0.06:26")
    names = list(parameters)
    for name in names:
        if len(parameters[name]) == 0:
            raise ProblemError(f"sweep: parameter '{name}' has no values")
    sizes = " x ".join(str(len(parameters[name])) for name in names)
    check_bound(f"sweep: the grid of {sizes} values", "items", math.prod(len(parameters[name]) for name in names),
                MAX_SWEEP_ITEMS)
    items: list[tuple[float, ...]] = [()]
    for name in names:
        values = [float(v) for v in parameters[name]]
        extended = []
        for position, item in enumerate(items):
            ordered = values if position % 2 == 0 else values[::-1]
            extended += [item + (value,) for value in ordered]
        items = extended
    return [dict(zip(names, item)) for item in items]


def chains_of(count: int, chains: int) -> list[range]:
    """`count` items cut into `chains` contiguous runs of (nearly) equal length."""
    chains = max(1, min(chains, count))
    bounds = np.linspace(0, count, chains + 1).round().astype(int)
    return [range(bounds[i], bounds[i + 1]) for i in range(chains)]


def item_label(parameters: Mapping[str, float]) -> str:
    return ",".join(f"{name}={value:.6g}" for name, value in parameters.items())


@dataclass(frozen=True)
class SweepResult:
    """A sweep's folder and table: `rows` are the finished items, in grid order."""

    folder: pathlib.Path
    rows: tuple[dict[str, Any], ...]
    total: int  # items in the grid
    interrupted: bool  # stopped by Ctrl-C before every item was done
    table: pathlib.Path  # sweep.csv

    @property
    def finished(self) -> int:
        return len(self.rows)

    def column(self, name: str) -> np.ndarray:
        """One column of the table as a float array (NaN where empty)."""
        return np.array([np.nan if row.get(name) in (None, "") else float(row[name]) for row in self.rows])


# --- the task a worker runs -----------------------------------------------------------------------
def _item_folder(out: pathlib.Path, index: int, parameters: Mapping[str, float]) -> pathlib.Path:
    return out / "items" / f"{index:04d}-{item_label(parameters)}"


def _warm_file(out: pathlib.Path, index: int) -> pathlib.Path:
    return out / "warm-starts" / f"{index:04d}.npy"


def run_item(item: dict[str, Any], previous: dict[str, Any] | None, settings: dict[str, Any]) -> dict[str, Any]:
    """Solve one grid point (warm from `previous` when it succeeded) and write its results folder.

    Returns {"row": the table row, "x": the decision vector or None}. Idempotent: a finished item
    (its folder exists) is read back instead of solved again, so a rerun task costs nothing.
    Never raises for a failed solve or a bad value: the row says what happened.
    """
    from spacetime.io.metadata import solution_results
    from spacetime.io.results import write_results
    from spacetime.solvers.ipopt import DEFAULT_IPOPT
    from spacetime.solvers.multistart import certifies
    from spacetime.solvers.single_phase import solve

    out = pathlib.Path(settings["out"])
    index, parameters = item["index"], item["parameters"]
    folder = _item_folder(out, index, parameters)
    if (folder / "result.json").is_file():
        return _finished(folder, out, index, skipped=True)
    start = "cold"
    try:
        loaded = load_problem(settings["problem"], parameters={**settings["fixed"], **parameters},
                              check=False)
        solution, bound = None, loaded.problem.lower_bound()
        if previous is not None and previous.get("x") is not None:
            try:
                warm = solve(loaded.problem, loaded.guess, loaded.ipopt, progress=False, x0=previous["x"])
            except SpacetimeError as exc:  # decision vectors of different sizes, for one
                start = f"cold (no warm start from item {previous['row']['index']}: {exc})"
            else:
                if warm.success and (bound is None or certifies(warm, bound)):
                    solution, start = warm, f"warm from item {previous['row']['index']}"
                elif warm.success:  # a local minimum that is not the optimum the bound certifies
                    start = (f"cold (the warm start from item {previous['row']['index']} ended at objective "
                             f"{warm.objective:.3g}, above the objective's lower bound {bound:g}: not certified; "
                             "solved by the certified multistart)")
                    solution = _certified_multistart(loaded)
                else:
                    start = f"cold (the warm start from item {previous['row']['index']} ended {warm.status})"
        if solution is None:
            solution = loaded.solve(progress=False)
        ipopt = {**DEFAULT_IPOPT, **loaded.ipopt}
        ipopt.pop("print_level", None)
        metadata, trajectory = solution_results(solution, loaded.problem.walker, problem_file=loaded.metadata,
                                                ipopt=ipopt, command=settings.get("command"),
                                                stability=settings["stability"], problem=loaded.problem)
    except SpacetimeError as exc:
        row = {"index": index, "chain": item["chain"], **parameters, "start": start, "status": "error",
               "success": False, "certified": False, "error": str(exc)}
        return {"row": row, "x": None, "skipped": False}
    # certified: the item reached the objective's lower bound, a global optimum however it was solved
    metadata["sweep"] = {"index": index, "chain": item["chain"], "parameters": dict(parameters), "start": start,
                         "certified": bound is not None and certifies(solution, bound), "fixed": dict(settings["fixed"])}
    write_file(_warm_file(out, index), lambda path: _save_array(path, solution.x))
    try:
        write_results(folder, metadata, trajectory)
    except ResultsError:
        if not (folder / "result.json").is_file():  # another run of this task finished first: fine
            raise
    return _finished(folder, out, index)


def _certified_multistart(loaded):
    """The item solved cold by the multistart, whatever the file's [solver] says (its solver,
    options and durations kept): where a warm start missed the objective's lower bound, the
    multistart's starts look for the start that reaches it."""
    from spacetime.solvers.multistart import solve_multistart

    settings = loaded.metadata["solver"]
    return solve_multistart(loaded.problem, loaded.guess, settings.get("durations"), loaded.ipopt, False,
                            solver=settings["name"], options=settings["options"])


def _save_array(path: pathlib.Path, array: np.ndarray) -> None:
    with path.open("wb") as stream:  # a file object: np.save would append .npy to a name
        np.save(stream, array)


def _finished(folder: pathlib.Path, out: pathlib.Path, index: int, skipped: bool = False) -> dict[str, Any]:
    from spacetime.io.results import load_results

    metadata = load_results(folder).metadata
    warm = _warm_file(out, index)
    x = np.load(warm) if warm.is_file() else None
    return {"row": _row(metadata, folder.relative_to(out)), "x": x, "skipped": skipped}


def _row(metadata: dict[str, Any], folder: pathlib.Path) -> dict[str, Any]:
    sweep = metadata["sweep"]
    multipliers = metadata.get("floquet_multipliers")
    largest = max(math.hypot(re, im) for re, im in multipliers) if multipliers else None
    return {"index": sweep["index"], "chain": sweep["chain"], **sweep["parameters"], "start": sweep["start"],
            "status": metadata["status"], "success": metadata["success"], "certified": sweep.get("certified"),
            "objective": metadata["objective"],
            "period_s": metadata.get("period_s"), "step_length_m": metadata.get("step_length_m"),
            "max_abs_torque": metadata["max_abs_torque"], "iterations": metadata["iterations"],
            "solve_time_s": metadata["solve_time_s"], "stable": metadata.get("stable"),
            "largest_multiplier": largest, "max_constraint_violation": metadata["max_constraint_violation"],
            "folder": str(folder), "error": None}


# --- the client side -----------------------------------------------------------------------------
def _definition(problem: pathlib.Path, parameters: Mapping[str, Sequence[float]],
                fixed: Mapping[str, Any]) -> dict[str, Any]:
    return {"format": SWEEP_FORMAT, "format_version": 1, "problem": str(problem.resolve()),
            "sha256": hashlib.sha256(problem.read_bytes()).hexdigest(),
            "parameters": {name: [float(v) for v in values] for name, values in parameters.items()},
            "fixed": dict(fixed)}


def _claim_folder(out: pathlib.Path, definition: dict[str, Any], check_only: bool = False) -> None:
    """Create OUT with its sweep.json, or check that OUT holds this same sweep (then it resumes)."""
    manifest = out / "sweep.json"
    if not os.path.isdir(out):  # before any stat of it: a name too long raises there
        from spacetime._files import check_destination
        check_destination(out)
    if manifest.is_file():
        try:
            found = json.loads(manifest.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise ResultsError(f"{manifest}: not readable ({exc})") from None
        if found != definition:
            differing = [key for key in definition if found.get(key) != definition[key]]
            raise ResultsError(f"{out}: holds a different sweep (its sweep.json differs in "
                               f"{', '.join(differing) or 'format'}); choose another folder, or resume it "
                               f"as it is with `spacetime sweep --resume {out}`")
        return
    if os.path.lexists(out) and (out.is_symlink() or not out.is_dir()):
        raise ResultsError(f"{out}: exists and is not a folder; choose another folder")
    if out.exists() and any(out.iterdir()):
        raise ResultsError(f"{out}: exists, is not empty and holds no sweep.json; choose another folder")
    if not out.exists():
        from spacetime._files import check_destination

        check_destination(out)  # under a file, a name too long, a read-only file system: one line
    if check_only:
        return
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResultsError(f"{out}: cannot be created ({exc.strerror or exc})") from None
    write_file(manifest, lambda path: path.write_text(json.dumps(definition, indent=2) + "\n", encoding="utf-8"))


def read_definition(out: str | pathlib.Path) -> dict[str, Any]:
    """The sweep recorded in OUT/sweep.json (to resume it without restating it)."""
    manifest = pathlib.Path(out) / "sweep.json"
    try:
        definition = json.loads(manifest.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ResultsError(f"{out}: no sweep to resume (no sweep.json)") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise ResultsError(f"{manifest}: not readable ({exc})") from None
    if not isinstance(definition, dict) or definition.get("format") != SWEEP_FORMAT:
        raise ResultsError(f"{manifest}: not a spacetime sweep")
    return definition


def _write_table(out: pathlib.Path, rows: list[dict[str, Any]], names: list[str]) -> pathlib.Path:
    columns = list(COLUMNS[:2]) + names + list(COLUMNS[2:])
    table = out / "sweep.csv"

    def write(path: pathlib.Path) -> None:
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for row in sorted(rows, key=lambda r: r["index"]):
            writer.writerow({key: table_cell(row.get(key)) for key in columns})
        path.write_text(text.getvalue(), encoding="utf-8")

    write_file(table, write)
    return table


def table_cell(value: Any) -> Any:
    """A value as a CSV cell: empty for None and non-finite numbers, floats by their repr (exact)."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return repr(value) if isinstance(value, float) else value


def _write_parquet(out: pathlib.Path, rows: list[dict[str, Any]]) -> None:
    """sweep.parquet beside sweep.csv, when pyarrow is installed (it is optional)."""
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        return
    table = pyarrow.Table.from_pylist(sorted(rows, key=lambda r: r["index"]))
    write_file(out / "sweep.parquet", lambda path: pyarrow.parquet.write_table(table, path))


def _progress_line(done: int, total: int, row: dict[str, Any], names: list[str], seconds: float) -> str:
    label = item_label({name: row[name] for name in names})
    if row.get("status") == "error":
        return f"[{done:{len(str(total))}d}/{total}] {label}: error: {row['error']}"
    stable = {True: ", stable", False: ", unstable", None: ""}[row.get("stable")]
    period = f", period {row['period_s']:.6f} s" if row.get("period_s") is not None else ""
    return (f"[{done:{len(str(total))}d}/{total}] {label}: {row['status']} ({row['start']}){period}, "
            f"max |torque| {row['max_abs_torque']:.3g} N m{stable} [{seconds:.0f} s]")


def sweep(problem: str | pathlib.Path, parameters: Mapping[str, Sequence[float]], out: str | pathlib.Path, *,
          fixed: Mapping[str, Any] | None = None, engine: Engine | None = None, chains: int | None = None,
          stability: bool = True, progress: bool = True, command: list[str] | None = None,
          on_item: Callable[[dict[str, Any]], None] | None = None) -> SweepResult:
    """Solve `problem` at every point of the product grid of `parameters` (name -> values, SI).

    `fixed` parameters apply to every item. `engine` says where (default: a local Dask cluster);
    `chains` how many continuation chains (default: one per worker). Returns the finished rows;
    on Ctrl-C, what finished (`interrupted` set) and every finished item stays on disk, so that the
    same call again resumes. `on_item(row)` is called in this process as each item finishes.
    With `stability`, each successful walker solve gets the passive limit cycle from its first
    node, and its Floquet multipliers (the `stable` and `largest_multiplier` columns).
    """
    path = find_problem(problem)
    fixed = dict(fixed or {})
    items = grid(parameters)
    names = list(parameters)
    # Every name and value is checked here, before anything is written or started.
    for item in (items[0], items[-1]):
        load_problem(path, parameters={**fixed, **item}, check=True)
    out = pathlib.Path(out)
    definition = _definition(path, parameters, fixed)
    _claim_folder(out, definition, check_only=True)
    engine = engine or Engine()
    settings = {"problem": str(path.resolve()), "fixed": fixed, "out": str(out.resolve()),
                "stability": stability, "command": command}
    say = print if progress else (lambda *_, **__: None)
    rows: dict[int, dict[str, Any]] = {}
    interrupted = False
    started = time.perf_counter()
    token = hashlib.sha256(f"{out.resolve()}{time.time_ns()}".encode()).hexdigest()[:10]
    with engine.connect() as runner:
        _claim_folder(out, definition)  # only once the engine answers: bad input writes nothing
        runs = chains_of(len(items), chains or runner.workers)
        say(f"spacetime: sweeping {path.stem} over {len(items)} items ({', '.join(names)}) in {len(runs)} "
            f"chain{'s' if len(runs) > 1 else ''} on {engine.description}; results in {out}", flush=True)
        handles = []
        for chain, run in enumerate(runs):
            previous = None
            for index in run:
                item = {"index": index, "chain": chain, "parameters": items[index]}
                previous = runner.submit(run_item, item, previous, settings, key=f"sweep-{token}-{index}")
                handles.append(previous)
        display = Progress(progress)  # a bar of the items done on a terminal; the lines either way
        display.begin("items", "items", total=len(items))
        try:
            for _, outcome in runner.as_completed(handles):
                row = outcome["row"]
                rows[row["index"]] = row
                _write_table(out, list(rows.values()), names)
                line = _progress_line(len(rows), len(items), row, names, time.perf_counter() - started)
                display.line(line + (" (finished earlier)" if outcome.get("skipped") else ""))
                display.advance("items", len(rows))
                if on_item is not None:
                    on_item(row)
        except KeyboardInterrupt:
            from spacetime import _interrupts

            _interrupts.acted_on()  # handled here: the table says what finished
            interrupted = True
            runner.cancel(handles)
        finally:
            display.close()
    # Finished folders (some may have finished after the interrupt) make the table.
    for folder in sorted((out / "items").glob("[0-9]*")) if (out / "items").is_dir() else []:
        if (folder / "result.json").is_file():
            index = int(folder.name.split("-", 1)[0])
            if index not in rows or rows[index].get("status") == "error":
                try:
                    rows[index] = _finished(folder, out, index)["row"]
                except SpacetimeError:
                    continue
    table = _write_table(out, list(rows.values()), names)
    _write_parquet(out, list(rows.values()))
    ordered = tuple(rows[i] for i in sorted(rows))
    if interrupted:
        say(f"spacetime: interrupted; {len(ordered)} of {len(items)} items finished and kept in {out}; run the "
            f"same sweep again (or `spacetime sweep --resume {out}`) to finish it", flush=True)
    return SweepResult(folder=out, rows=ordered, total=len(items), interrupted=interrupted, table=table)


def resume(out: str | pathlib.Path, **options) -> SweepResult:
    """Finish the sweep recorded in OUT/sweep.json (finished items are skipped)."""
    definition = read_definition(out)
    return sweep(definition["problem"], definition["parameters"], out, fixed=definition["fixed"], **options)


def load_sweep(out: str | pathlib.Path) -> list[dict[str, str]]:
    """The rows of OUT/sweep.csv as strings (empty cells for missing values)."""
    return read_table(out, "sweep.csv", "sweep")


def read_table(out: str | pathlib.Path, name: str, what: str) -> list[dict[str, str]]:
    """The rows of the CSV table OUT/NAME as strings; ResultsError naming `what` if it is missing."""
    table = pathlib.Path(out) / name
    try:
        with table.open(newline="", encoding="utf-8") as stream:
            return list(csv.DictReader(stream))
    except FileNotFoundError:
        raise ResultsError(f"{out}: no {what} table ({name})") from None

