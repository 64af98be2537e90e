"""The robots that example-robot-data ships, found in its data folder (its wheel has no Python module)."""

from __future__ import annotations

import functools
import pathlib
import sys

from spacetime.errors import ModelError

_DATA = pathlib.Path("cmeel.prefix", "share", "example-robot-data")


@functools.cache
def _data_folder() -> pathlib.Path:
    for entry in sys.path:
        folder = pathlib.Path(entry) / _DATA
        if (folder / "robots").is_dir():
            return folder
    raise ModelError("example-robot-data is not installed (pip install example-robot-data==6.0.0)")


def package_dirs() -> list[str]:
    """Folders that resolve the robots' package:// mesh paths."""
    return [str(_data_folder() / "robots"), str(_data_folder()), str(_data_folder().parent)]


@functools.cache
def available() -> dict[str, pathlib.Path]:
    """Every shipped URDF by name: its file stem, or "package/stem" where a stem is not unique."""
    files = sorted((_data_folder() / "robots").glob("*/*/*.urdf"))
    stems = [f.stem for f in files]
    names = {}
    for f in files:
        names[f.stem if stems.count(f.stem) == 1 else f"{f.parts[-3]}/{f.stem}"] = f
    return names


def urdf_path(name: str) -> pathlib.Path:
    """The URDF file of a robot, or ModelError listing the robots."""
    robots = available()
    if name in robots:
        return robots[name]
    close = [n for n in robots if n.endswith("/" + name)]
    hint = f"; did you mean {' or '.join(close)}?" if close else f"; robots: {', '.join(robots)}"
    raise ModelError(f"example-robot-data has no robot '{name}'{hint}")
