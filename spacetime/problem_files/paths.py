"""Where problem files are: the shipped ones by name (problems/*.toml), others by path."""

from __future__ import annotations

import pathlib

from spacetime.errors import ProblemError
from spacetime._paths import data_folder  # noqa: F401  (the shipped problems and models; imported from here too)


def problems_folder() -> pathlib.Path:
    """The folder of the shipped problem files."""
    return data_folder() / "problems"


def available_problems() -> list[str]:
    """Names of the problem files that ship with spacetime (usable as `spacetime solve NAME`)."""
    return sorted(path.stem for path in problems_folder().glob("*.toml"))


def is_file(path: pathlib.Path) -> bool:
    """Whether path is a file; a path the system cannot look up (too long, a NUL byte) is refused
    here in one line rather than raised as OSError or ValueError."""
    try:
        return path.is_file()
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ProblemError(f"{str(path)[:200]}{'...' if len(str(path)) > 200 else ''}: cannot be a problem "
                           f"file ({reason})") from None


def find_problem(path_or_name: str | pathlib.Path) -> pathlib.Path:
    """The file of a problem given by name (one of `available_problems()`) or by path."""
    text = str(path_or_name)
    if isinstance(path_or_name, pathlib.Path) or text.endswith(".toml") or "/" in text or "\\" in text:
        path = pathlib.Path(path_or_name)
        if not is_file(path):
            raise ProblemError(f"{path}: no such problem file")
        return path
    path = problems_folder() / f"{text}.toml"
    if is_file(path):
        return path
    names = available_problems()
    raise ProblemError(f"unknown problem '{text}'; available: {', '.join(names) or 'none'} "
                       f"(in {problems_folder()}), or give the path of a .toml file")
