"""The transcriptions by the name problem files give them, and `register_transcription` to add one.

A `[transcription] name = "..."` in a problem file is found as a module name is
(`spacetime.registry.Registry`): a registered name (the built-ins below, or a class user code
registered before reading the file), an installed distribution's `spacetime.transcriptions` entry
point (by its entry-point name or its "package.module:Class" value), or "package.module:Class"
with its module allowed (`load_problem(..., allow_modules=[...])`, `spacetime solve --allow-module`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Collection
from typing import Any

from spacetime.errors import ProblemError
from spacetime.registry import Registry
from spacetime.transcriptions.base import Transcription
from spacetime.transcriptions.bspline import BSpline
from spacetime.transcriptions.finite_differences import FiniteDifferences
from spacetime.transcriptions.hermite_simpson import HermiteSimpson
from spacetime.transcriptions.multiple_shooting import MultipleShooting
from spacetime.transcriptions.trapezoidal import Trapezoidal

ENTRY_POINT_GROUP = "spacetime.transcriptions"  # installed distributions' transcriptions, usable by name in files

TRANSCRIPTIONS: dict[str, type[Transcription]] = {}


def _usable(name: str, cls: Any) -> type[Transcription]:
    """A usable transcription class: a dataclass subclass of Transcription with a name."""
    if not (isinstance(cls, type) and issubclass(cls, Transcription)) or not dataclasses.is_dataclass(cls) \
            or not isinstance(cls.name, str) or not cls.name:
        raise ProblemError(f"'{name}' is not a usable transcription: a transcription is a dataclass subclass of "
                           "spacetime.transcriptions.Transcription with a name; known transcriptions: "
                           f"{REGISTRY.known()}")
    return cls


REGISTRY = Registry(TRANSCRIPTIONS, "transcription", ENTRY_POINT_GROUP, _usable, known_label="known")


def register_transcription(cls: type[Transcription]) -> type[Transcription]:
    """Class decorator: make a transcription available by its `name` in problem files (and on the
    command line's `--transcription`); a registered name replaces a built-in one."""
    _usable(getattr(cls, "__name__", repr(cls)), cls)
    return REGISTRY.register(cls.name, cls)


def resolve_transcription(name: Any, allow_modules: Collection[str] = ()) -> type[Transcription]:
    """The transcription class a problem file names: registered, an entry point, or an allowed
    "package.module:Class" (see the module docstring)."""
    return REGISTRY.resolve(name, allow_modules)


for _builtin in (FiniteDifferences, Trapezoidal, HermiteSimpson, MultipleShooting, BSpline):
    register_transcription(_builtin)
