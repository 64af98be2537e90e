"""Where a results folder may be written: a new folder that can be created, or, with overwrite,
an empty folder or an earlier spacetime results folder that holds nothing spacetime did not
write (`foreign_files`), so that a mistyped --out never deletes someone's files."""

from __future__ import annotations

import json
import os
import pathlib

from spacetime._files import check_destination, is_partial, named
from spacetime.errors import ResultsError

FORMAT = "spacetime-results"
FILES = ("result.json", "trajectory.npz", "trajectory.csv")
# What spacetime writes into a results folder: FILES (write_results), then the products made from
# them (spacetime.io.export.MOTION_FILE, spacetime.views.report.REPORT, plots/NAME.png for NAME in
# PLOT_NAMES), and, if a write was cut short, write_file's hidden `.NAME.*.partial`.
PRODUCTS = ("trajectory.mot", "report.html")
PLOTS_FOLDER = "plots"
# spacetime.views.plots.PLOTS, named here since io does not import views (tests/test_results.py
# keeps the two equal)
PLOT_NAMES = ("joint_angles", "angular_velocities", "torques", "phase_portrait", "floquet_multipliers",
              "base_motion", "contact_forces", "element_states", "muscle_activations", "muscle_forces",
              "ground_reaction_forces")


def foreign_files(folder: str | pathlib.Path) -> list[str]:
    """What in `folder` spacetime did not write (names relative to it; a folder ends in "/"):
    everything that is not one of FILES, PRODUCTS, plots/NAME.png of PLOT_NAMES, or a
    hidden partial file of an interrupted write; without a spacetime result.json, everything but
    those. Symbolic links are never spacetime's."""
    def ours(entry: pathlib.Path, names) -> bool:
        return not entry.is_symlink() and entry.is_file() and (entry.name in names or is_partial(entry.name))

    folder = pathlib.Path(folder)
    own = FILES + PRODUCTS if results_header_problem(folder / "result.json") is None else ()
    foreign = []
    for entry in sorted(folder.iterdir()):
        if ours(entry, own):
            continue
        if entry.name == PLOTS_FOLDER and entry.is_dir() and not entry.is_symlink():
            foreign += [f"{PLOTS_FOLDER}/{plot.name}" + ("/" if plot.is_dir() else "")
                        for plot in sorted(entry.iterdir()) if not ours(plot, [f"{name}.png" for name in PLOT_NAMES])]
            continue
        foreign.append(entry.name + ("/" if entry.is_dir() and not entry.is_symlink() else ""))
    return foreign


def check_output_folder(folder: str | pathlib.Path, overwrite: bool = False) -> None:
    """ResultsError unless `write_results(folder, overwrite=overwrite)` could write there: the
    folder can be created (its parent is a folder or can be made in one, the names fit the file
    system, it is writable), and an existing folder is replaced only with `overwrite` and only if
    it is empty or a spacetime results folder (its result.json has the format and a version, and
    it holds nothing that spacetime does not write: `foreign_files`)."""
    folder = pathlib.Path(folder)
    if not os.path.lexists(folder):  # False too for a name too long or a path under a file
        check_destination(folder)
        return
    if not overwrite:
        raise ResultsError(f"{folder}: already exists; choose another folder, or overwrite it "
                           "(--overwrite, overwrite=True)")
    if folder.is_symlink() or not folder.is_dir():
        raise ResultsError(f"{folder}: exists and is not a folder; refusing to replace it")
    try:
        if not any(folder.iterdir()):
            return
        reason = results_header_problem(folder / "result.json")
        if reason is not None:
            raise ResultsError(f"{folder}: is not a spacetime results folder ({reason}); refusing to replace it "
                               f"and delete what it holds: {named(foreign_files(folder))}")
        foreign = foreign_files(folder)
    except OSError as exc:
        raise ResultsError(f"{folder}: cannot be read ({exc.strerror or exc}); refusing to replace it") from None
    if foreign:
        raise ResultsError(f"{folder}: holds files that spacetime did not write: {named(foreign)}; refusing "
                           "to replace it and delete them (move them out, or choose another folder)")


def results_header_problem(path: pathlib.Path) -> str | None:
    """Why `path` is not a spacetime result.json (None if it is one: the format and an integer
    version). Only the header is checked: a folder of an older version is still spacetime's."""
    if path.is_symlink() or not path.is_file():
        return "no result.json"
    try:
        metadata = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return "its result.json is not JSON"
    if not isinstance(metadata, dict) or metadata.get("format") != FORMAT:
        return f"its result.json has no format {FORMAT!r}"
    version = metadata.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool):
        return "its result.json has no format_version"
    return None
