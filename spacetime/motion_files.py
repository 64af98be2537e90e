"""Reading OpenSim motion files (.mot): the format `spacetime.io.export` writes, read back by results
tools and by the tracking objectives' reference files (so it sits below every layer). The reader is
`spacetime.tables`' (tab- or whitespace-separated, one-line errors naming the file and line); this
is its older interface of (header, labels, table)."""

from __future__ import annotations

import pathlib

import numpy as np

from spacetime.tables import read_table


def read_opensim_motion(path: str | pathlib.Path) -> tuple[dict[str, str], list[str], np.ndarray]:
    """(header entries, column labels, table) of a .mot file, angles as written (degrees); the
    header's `name` is the file's first line, the labels and the table start with time."""
    table = read_table(path)
    header = dict(table.metadata)
    if "name" not in header:
        first = pathlib.Path(path).read_text(encoding="utf-8").splitlines()[0]
        header["name"] = first
    return header, ["time", *table.labels], np.column_stack([table.times, table.values]).reshape(
        table.times.size, len(table.labels) + 1)
