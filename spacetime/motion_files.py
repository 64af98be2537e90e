"""Reading OpenSim motion files (.mot): the format `spacetime.io.export` writes, read back by results
tools and by the tracking objectives' reference files (so it sits below every layer).
"""

from __future__ import annotations

import pathlib

import numpy as np

from spacetime.errors import ResultsError


def read_opensim_motion(path: str | pathlib.Path) -> tuple[dict[str, str], list[str], np.ndarray]:
    """(header entries, column labels, table) of a .mot file, angles as written (degrees)."""
    lines = pathlib.Path(path).read_text(encoding="utf-8").splitlines()
    try:
        end = lines.index("endheader")
    except ValueError:
        raise ResultsError(f"{path}: not an OpenSim motion file (no endheader line)") from None
    header = dict(line.split("=", 1) for line in lines[1:end] if "=" in line)
    header["name"] = lines[0]
    labels = lines[end + 1].split("\t")
    table = np.array([[float(x) for x in line.split("\t")] for line in lines[end + 2:] if line.strip()])
    return header, labels, table.reshape(-1, len(labels)) if table.size else np.zeros((0, len(labels)))
