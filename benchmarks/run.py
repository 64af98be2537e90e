"""Run every benchmark, print its table, and write all results as JSON.

    python benchmarks/run.py                     # everything, results in benchmarks/results.json
    python benchmarks/run.py downhill_walk       # one benchmark by name
    python benchmarks/run.py --json out.json --repeats 5 --nodes 40 100

(`python -m benchmarks` does the same, but from the project folder it imports the spacetime
source folder, which has the compiled bridge only in a development checkout; benchmarks/run.py
imports the installed spacetime.)

Benchmarks are modules of this folder with `run(...) -> dict` and `table(dict) -> str`:
downhill_walk.py (spacetime against the hand-written CasADi NLP), multistart.py (the main job as a
whole process against the hand-written one, worker processes, the progress display), model_size.py (symbolic and
compiled dynamics against Pinocchio's numeric algorithms), solvers.py when present (solver
comparison), import_time.py (start-up: `import spacetime`, `spacetime --help`, each dependency) and
scale.py (solves against degrees of freedom and nodes on the symbolic and analytical derivative paths;
long: minutes per case) and crocoddyl/ (Talos walking side by side with Crocoddyl, which runs in an
environment of its own; long: minutes).
Compiled code goes to the usual cache ($SPACETIME_CACHE or ~/.cache/spacetime): the first run
compiles, later ones load.
"""

from __future__ import annotations

import argparse
import importlib.util
import inspect
import json
import os
import pathlib
import platform
import runpy
import sys
import time

FOLDER = pathlib.Path(__file__).resolve().parent
BENCHMARKS = ("downhill_walk", "model_size", "solvers", "multistart", "import_time", "fatrop", "scale", "gait2d",
              "crocoddyl")


def _file(name: str) -> pathlib.Path:
    """A benchmark's module: NAME.py, or NAME/benchmark.py for one with files of its own."""
    single = FOLDER / f"{name}.py"
    return single if single.is_file() else FOLDER / name / "benchmark.py"


def available() -> list[str]:
    return [name for name in BENCHMARKS if _file(name).is_file()]


def conditions() -> dict:
    """What the numbers depend on: machine, load, versions."""
    import casadi
    import pinocchio

    return {"python": sys.version.split()[0], "casadi": casadi.__version__, "pinocchio": pinocchio.__version__,
            "machine": platform.machine(), "processor": platform.processor(), "cpus": os.cpu_count(),
            "load_average_1_5_15_min": list(os.getloadavg()), "date": time.strftime("%Y-%m-%d %H:%M:%S")}


def _load(name: str):
    """A benchmark module by file, so that `spacetime` is whichever one is installed."""
    spec = importlib.util.spec_from_file_location(f"spacetime_benchmark_{name}", _file(name))
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python benchmarks/run.py", description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help=f"benchmarks to run (default all: {', '.join(available())})")
    parser.add_argument("--json", default=str(FOLDER / "results.json"), help="where to write the results")
    parser.add_argument("--repeats", type=int, help="repeats per measurement (the minimum is kept)")
    parser.add_argument("--nodes", type=int, nargs="+", help="node counts (downhill_walk)")
    arguments = parser.parse_args(argv)
    names = arguments.names or available()
    unknown = [name for name in names if name not in available()]
    if unknown:
        parser.error(f"unknown benchmark {', '.join(unknown)}; available: {', '.join(available())}")
    results = {"conditions": conditions()}
    for name in names:
        module = _load(name)
        if not (callable(getattr(module, "run", None)) and callable(getattr(module, "table", None))):
            print(f"== {name} == (no run/table: run as a script)", flush=True)
            started = time.perf_counter()
            runpy.run_path(str(_file(name)), run_name="__main__")
            results[name] = {"wall_time_s": time.perf_counter() - started}
            continue
        accepted = inspect.signature(module.run).parameters
        options = {key: value for key, value in (("repeats", arguments.repeats), ("nodes", arguments.nodes))
                   if value is not None and key in accepted}
        print(f"== {name} ==", flush=True)
        started = time.perf_counter()
        result = module.run(**options)
        print(module.table(result), flush=True)
        results[name] = {**result, "wall_time_s": time.perf_counter() - started}
    results["conditions"]["load_average_after"] = list(os.getloadavg())
    pathlib.Path(arguments.json).write_text(json.dumps(results, indent=1, default=float))
    print(f"results written to {arguments.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
