"""Start-up time: `import spacetime`, `spacetime --help`, the imports a solve needs, and each heavy
dependency alone, every one in a fresh interpreter.

Each measurement is a new `python -c ...` process (the spacetime this benchmark imports, `-P`), timed
by wall clock and by CPU time (user + system, from `resource.getrusage(RUSAGE_CHILDREN)`): on a shared,
loaded machine the wall time grows with the load and the CPU time much less, so both are kept. The
minimum over repeats is reported, and the ratio to an empty interpreter (`python -c pass`) measured in
the same run, the floor no import can go under. Targets (issue 17): `import spacetime` under 0.4 s,
`spacetime --help` under 0.3 s.
"""

from __future__ import annotations

import os
import pathlib
import resource
import subprocess
import sys
import time

import spacetime

PACKAGE_PARENT = str(pathlib.Path(spacetime.__file__).resolve().parent.parent)
HELP = "import sys\nfrom spacetime.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass"
CASES = (
    ("python -c pass (floor)", "pass"),
    ("import spacetime", "import spacetime"),
    ("spacetime --help", HELP),
    ("solve stack (problem_file, solve, results)", "import spacetime.problem_files.loader, spacetime.solvers.multistart, spacetime.io.results"),
    ("numpy", "import numpy"),
    ("casadi", "import casadi"),
    ("pinocchio", "import pinocchio"),
    ("scipy.integrate", "import scipy.integrate"),
    ("yourdfpy (with trimesh)", "import yourdfpy"),
    ("matplotlib.figure", "import matplotlib.figure"),
    ("meshcat", "import meshcat"),
    ("dask.distributed", "import dask.distributed"),
)


def _time(code: str) -> tuple[float, float]:
    """(wall s, CPU s) of one fresh interpreter running `code`."""
    environment = {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (PACKAGE_PARENT, os.environ.get("PYTHONPATH")) if p)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run([sys.executable, "-P", "-c", code], check=True, env=environment, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def run(repeats: int = 7) -> dict:
    rows = []
    for label, code in CASES:
        times = [_time(code) for _ in range(repeats)]
        rows.append({"what": label, "wall_s": min(t[0] for t in times), "cpu_s": min(t[1] for t in times)})
    floor = rows[0]
    for row in rows:
        row["wall_over_floor"] = row["wall_s"] / floor["wall_s"]
        row["cpu_over_floor"] = row["cpu_s"] / floor["cpu_s"]
    return {"rows": rows, "repeats": repeats, "spacetime": PACKAGE_PARENT}


def table(result: dict) -> str:
    lines = [f"{'what':<44s} {'wall s':>7s} {'CPU s':>7s} {'wall/floor':>10s} {'CPU/floor':>9s}"]
    for r in result["rows"]:
        lines.append(f"{r['what']:<44s} {r['wall_s']:>7.3f} {r['cpu_s']:>7.3f} {r['wall_over_floor']:>10.1f} "
                     f"{r['cpu_over_floor']:>9.1f}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(run()))
