"""Named classes that problem files refer to (constraint and objective modules, transcriptions),
found one way for every family: registered in code, an installed distribution's entry point, or
imported from a module the user allowed.

A name a file gives is looked up in this order:
1. the registry (built-ins and whatever user code registered before reading the file);
2. an entry point of the family's group (`spacetime.modules`, `spacetime.transcriptions`) of an
   installed distribution, by its entry-point name or by its "package.module:Class" value;
3. "package.module:Class" whose module the user allowed (`allow_modules`, `--allow-module`).
Reading a file imports no code of its own accord: nothing is imported unless the name is an
installed entry point's or its module is allowed, and that check comes before any import.

This is a foundation module (it imports only `spacetime.errors`): the problem and transcription
layers each keep one `Registry` of their family.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Collection
from typing import Any

from spacetime.errors import ProblemError


class Registry:
    """The classes of one family by the names files give them, and how to find one from outside.

    `entries`: the dict the family's classes are registered in (name -> class), shared with code
    that reads it. `kind`: the family in messages ("module", "transcription"). `group`: the
    entry-point group of installed distributions. `check(name, obj)`: the class if `obj` is a
    usable member of the family, else a ProblemError naming what a member is. `known_label`:
    the words before the list of known names in messages.
    """

    def __init__(self, entries: dict[str, type], kind: str, group: str, check: Callable[[str, Any], type],
                 known_label: str | None = None):
        self.entries = entries
        self.kind = kind
        self.group = group
        self.check = check
        self.known_label = known_label if known_label is not None else f"known {kind}s"

    def register(self, name: str, cls: type) -> type:
        """Make `cls` available by `name` (a later registration of the name replaces the earlier)."""
        self.entries[name] = cls
        return cls

    def entry_points(self) -> dict[str, Any]:
        """name -> entry point of the installed distributions' group (not loaded)."""
        from importlib.metadata import entry_points

        return {point.name: point for point in entry_points(group=self.group)}

    def names(self) -> list[str]:
        """Every name usable without an opt-in: registered and installed, sorted."""
        return sorted(set(self.entries) | set(self.entry_points()))

    def known(self) -> str:
        """The names for messages, as problem files write them (snake_case)."""
        return ", ".join(sorted({name.replace("-", "_") for name in self.names()}))

    def resolve(self, name: Any, allow_modules: Collection[str] = ()) -> type:
        """The class a problem file names: registered, an entry point, or an allowed import.

        `allow_modules`: module paths (a package allows its submodules) that "package.module:Class"
        names may import."""
        kind = self.kind
        if not isinstance(name, str) or not name.strip():
            got = describe_value(name) if not isinstance(name, str) else repr(name[:40])
            raise ProblemError(f"a {kind} name must be a non-empty string, got {got}; {self.known_label}: {self.known()}")
        if ":" not in name:  # files write snake_case; the other spelling (kebab-case) is an alias
            name = next((key for key in self.entries if same_name(key, name)), name)
        if name in self.entries:
            return self.entries[name]
        points = self.entry_points()
        if ":" not in name:
            name = next((key for key in points if same_name(key, name)), name)
            if name in points:
                return self.check(name, self._load(name, points[name]))
            raise ProblemError(f"unknown {kind} '{name}'; {self.known_label}: {self.known()} (a {kind} of your own: "
                               f"a `{self.group}` entry point of an installed package, or 'package.module:Class' "
                               "with its module allowed)")
        module_path, _, attribute = name.partition(":")
        module_path, attribute = module_path.strip(), attribute.strip()
        if not dotted(module_path) or not attribute.isidentifier():
            raise ProblemError(f"{kind} '{name}': expected 'package.module:Class', an absolute module path "
                               "(no leading dot), a colon and a class name")
        point = next((p for p in points.values() if f"{p.module}:{p.attr}" == f"{module_path}:{attribute}"), None)
        if point is not None:
            return self.check(name, self._load(name, point))
        if not allowed(module_path, allow_modules):
            raise ProblemError(f"{kind} '{name}' would import '{module_path}', and a problem file imports code only "
                               f"when allowed: install it as a `{self.group}` entry point of a package, or allow "
                               f"it (`spacetime solve FILE --allow-module {module_path}`, in Python "
                               f"load_problem(..., allow_modules=['{module_path}'])); registered {kind}s: "
                               f"{self.known()}")
        try:
            cls = getattr(importlib.import_module(module_path), attribute)
        except ProblemError:
            raise
        except Exception as exc:  # the user's module, allowed: any failure of its import is reported
            raise ProblemError(f"{kind} '{name}' cannot be imported: {type(exc).__name__}: {one_line(exc)}") from None
        return self.check(name, cls)

    def _load(self, name: str, point) -> Any:
        try:
            return point.load()
        except ProblemError:
            raise
        except Exception as exc:
            raise ProblemError(f"{self.kind} '{name}': the entry point {point.name} = {point.value!r} "
                               f"({self.group}) cannot be loaded: {type(exc).__name__}: {one_line(exc)}") from None


def same_name(key: str, name: str) -> bool:
    """Whether a problem file's `name` names the registry key `key`: snake_case and kebab-case
    spellings of one name are the same name (hermite_simpson, hermite-simpson)."""
    return key.replace("-", "_") == name.replace("-", "_")


def dotted(text: str) -> bool:
    """Whether `text` is an absolute dotted module path (`package.module`)."""
    return bool(text) and all(part.isidentifier() for part in text.split("."))


def allowed(module_path: str, allow_modules: Collection[str]) -> bool:
    """Whether `module_path` is one of the allowed modules or inside an allowed package."""
    if isinstance(allow_modules, str):  # one module given as a plain string, not its letters
        allow_modules = (allow_modules,)
    return any(module_path == allowed or module_path.startswith(allowed + ".") for allowed in allow_modules)


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (a user module's import error may span several)."""
    return " ".join(str(exc).split())


def describe_value(value: Any) -> str:
    """A TOML value's type, in TOML's words, for error messages: 'a boolean (true)', 'int 3'."""
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    if isinstance(value, str):
        return f"a string ({value!r})"
    if isinstance(value, int) and abs(value) >= 10**20:
        return f"an integer of {len(str(abs(value)))} digits"
    if isinstance(value, (int, float)):
        return f"{type(value).__name__} {value!r}"
    return type(value).__name__
