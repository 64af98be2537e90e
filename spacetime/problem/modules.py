"""Constraint and objective modules: small objects with one job each, registered by name.

A module is a dataclass with `add(problem, nodes, nlp)`, which reads node-wise quantities and adds
constraint blocks or objective terms to the NLP. Problem files name modules by their registered
name. Reading a file imports no code of its own accord: a module from outside spacetime comes
from an installed distribution's `spacetime.problem.modules` entry point (its entry-point name is the
module's name in files; "package.module:Class" naming the entry point's object works too), or is
named "package.module:Class" and its module allowed explicitly (`create(..., allow_modules=)`,
`load_problem(..., allow_modules=)`, `spacetime solve --allow-module`). User code may also
`@register` its own modules before reading a file; a registered name wins over an entry point's.

Every parameter a file gives is checked against the type its module declares (the dataclass
field's annotation), strictly: a boolean is true or false, a number is finite and not a boolean,
an integer is not a float, an array has the declared length; an angle may be given once, in SI
(`lower`) or with a unit suffix (`lower_deg`), not both.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import sys
import typing
from collections.abc import Collection
from typing import Any, ClassVar

from spacetime.errors import ProblemError

REGISTRY: dict[str, type[Module]] = {}

# Unit suffixes accepted in problem files, converted once here into SI and radians.
UNIT_SUFFIXES = {"_deg": math.pi / 180, "_deg_per_s": math.pi / 180}

ENTRY_POINT_GROUP = "spacetime.modules"  # installed distributions' modules, usable by name in files
KINDS = ("constraint", "objective")


class Module:
    """Base of constraint and objective modules."""

    name: ClassVar[str] = ""
    kind: ClassVar[str] = ""  # "constraint" or "objective"
    # True when `add` works on casadi.MX node quantities as well as SX (no casadi.SX(...)
    # constructors, no derivatives with respect to slices of decisions, sparse constant matrices):
    # then the problem can be built with MX, whose per-node functions are differentiated once.
    mx_ready: ClassVar[bool] = False
    # An objective's least value (unweighted), where it is known: a number, or a method
    # `lower_bound(problem)` that returns one or None. A multistart stops at the first start that
    # reaches the problem's bound (`Problem.lower_bound`, `spacetime.solvers.solve_multistart`): a
    # certified global optimum. None (the default): unknown, and every start runs.
    lower_bound: ClassVar = None

    def add(self, problem, nodes, nlp) -> None:  # pragma: no cover - interface
        raise NotImplementedError


class Constraint(Module):
    """Base of constraint modules: `add` puts constraint blocks (equalities or bounds) into the NLP."""

    kind: ClassVar[str] = "constraint"


class Objective(Module):
    """Base of objective modules: `add` puts weighted terms into the NLP's objective."""

    kind: ClassVar[str] = "objective"


def register(cls: type[Module]) -> type[Module]:
    """Class decorator: make a module available by its `name` in problem files."""
    if not cls.name or cls.kind not in KINDS:
        raise ProblemError(f"module class {cls.__name__} needs a name and kind 'constraint' or 'objective'")
    REGISTRY[cls.name] = cls
    return cls


def _entry_points() -> dict[str, Any]:
    """name -> entry point of the installed distributions' `spacetime.problem.modules` group (not loaded)."""
    from importlib.metadata import entry_points

    return {point.name: point for point in entry_points(group=ENTRY_POINT_GROUP)}


def _known() -> str:
    names = sorted(set(REGISTRY) | set(_entry_points()))
    return ", ".join(names)


def _dotted(text: str) -> bool:
    return bool(text) and all(part.isidentifier() for part in text.split("."))


def _allowed(module_path: str, allow_modules: Collection[str]) -> bool:
    """Whether `module_path` is one of the allowed modules or inside an allowed package."""
    if isinstance(allow_modules, str):  # one module given as a plain string, not its letters
        allow_modules = (allow_modules,)
    return any(module_path == allowed or module_path.startswith(allowed + ".") for allowed in allow_modules)


def _resolve(name: Any, allow_modules: Collection[str] = ()) -> type[Module]:
    """The module class a problem file names: registered, an entry point, or an allowed import.

    Nothing is imported unless the name is an installed entry point's or its module is allowed;
    the check comes before any import."""
    if not isinstance(name, str) or not name.strip():
        raise ProblemError(f"a module name must be a non-empty string, got "
                           f"{_kind(name) if not isinstance(name, str) else repr(name[:40])}; known modules: {_known()}")
    if name in REGISTRY:
        return REGISTRY[name]
    points = _entry_points()
    if ":" not in name:
        if name in points:
            return _checked(name, _load_entry_point(name, points[name]))
        raise ProblemError(f"unknown module '{name}'; known modules: {_known()} (a module of your own: "
                           "a `spacetime.problem.modules` entry point of an installed package, or "
                           "'package.module:Class' with its module allowed)")
    module_path, _, attribute = name.partition(":")
    module_path, attribute = module_path.strip(), attribute.strip()
    if not _dotted(module_path) or not attribute.isidentifier():
        raise ProblemError(f"module '{name}': expected 'package.module:Class', an absolute module path "
                           "(no leading dot), a colon and a class name")
    point = next((p for p in points.values() if f"{p.module}:{p.attr}" == f"{module_path}:{attribute}"), None)
    if point is not None:
        return _checked(name, _load_entry_point(name, point))
    if not _allowed(module_path, allow_modules):
        raise ProblemError(f"module '{name}' would import '{module_path}', and a problem file imports code only "
                           f"when allowed: install it as a `{ENTRY_POINT_GROUP}` entry point of a package, or allow "
                           f"it (`spacetime solve FILE --allow-module {module_path}`, in Python "
                           f"load_problem(..., allow_modules=['{module_path}'])); registered modules: {_known()}")
    try:
        cls = getattr(importlib.import_module(module_path), attribute)
    except ProblemError:
        raise
    except Exception as exc:  # the user's module, allowed: any failure of its import is reported
        raise ProblemError(f"module '{name}' cannot be imported: {type(exc).__name__}: {_one_line(exc)}") from None
    return _checked(name, cls)


def _load_entry_point(name: str, point) -> Any:
    try:
        return point.load()
    except ProblemError:
        raise
    except Exception as exc:
        raise ProblemError(f"module '{name}': the entry point {point.name} = {point.value!r} "
                           f"({ENTRY_POINT_GROUP}) cannot be loaded: {type(exc).__name__}: {_one_line(exc)}") from None


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line (a user module's import error may span several)."""
    return " ".join(str(exc).split())


def _checked(name: str, cls: Any) -> type[Module]:
    """A usable module class: a Module dataclass with a name and a kind (not the base class)."""
    if not (isinstance(cls, type) and issubclass(cls, Module)):
        raise ProblemError(f"'{name}' is not a spacetime Module subclass")
    if not cls.name or cls.kind not in KINDS or not dataclasses.is_dataclass(cls):
        raise ProblemError(f"'{name}' is not a usable module: a module is a dataclass subclass of "
                           f"spacetime.Module with a name and kind 'constraint' or 'objective' (got "
                           f"name {cls.name!r}, kind {cls.kind!r}); known modules: {_known()}")
    return cls


def create(spec: dict, kind: str, where: str = "problem", allow_modules: Collection[str] = ()) -> Module:
    """A module from a problem-file table: {"module": name, parameter: value, ...}.

    `allow_modules`: module paths (a package allows its submodules) that "package.module:Class"
    names may import; see the module docstring."""
    spec = dict(spec)
    if "module" not in spec:
        raise ProblemError(f"{where}: a {kind} entry has no 'module' key")
    name = spec.pop("module")
    try:
        cls = _resolve(name, allow_modules)
    except ProblemError as exc:
        raise ProblemError(f"{where}: {exc}") from None
    if cls.kind != kind:
        article = "an" if cls.kind[0] in "aeiou" else "a"
        raise ProblemError(f"{where}: '{name}' is {article} {cls.kind} module, listed among {kind}s")
    types = field_types(cls)
    arguments, given_as = {}, {}
    for key, value in spec.items():
        if not isinstance(key, str):
            raise ProblemError(f"{where}: parameter names are strings, got {key!r}")
        base, factor = key, 1.0
        for suffix, scale in sorted(UNIT_SUFFIXES.items(), key=lambda item: -len(item[0])):
            if key.endswith(suffix) and _numeric(types.get(key[: -len(suffix)])):
                base, factor = key[: -len(suffix)], scale
                break
        if base not in types:
            raise ProblemError(f"{where}: module '{name}' has no parameter '{key}'; parameters: "
                               f"{', '.join(sorted(types)) or 'none'} (angles may take a _deg suffix)")
        if base in given_as:
            raise ProblemError(f"{where}: {name}.{base} is given twice, as '{given_as[base]}' and '{key}'; "
                               f"give one: {base} (SI) or {base} with a unit suffix "
                               f"({', '.join(base + s for s in UNIT_SUFFIXES)})")
        given_as[base] = key
        scaled = _scaled(value, factor, f"{where}.{key}")
        arguments[base] = check_value(types[base], scaled, f"{where}.{key}", f"{cls.name}.{base}")
    try:
        return cls(**arguments)
    except TypeError as exc:
        raise ProblemError(f"{where}: module '{name}': {exc}") from None


def _numeric(hint: Any) -> bool:
    """Whether a declared type holds numbers (a unit suffix converts only those)."""
    if hint is None:
        return False
    if hint in (float, int, Any, list, tuple):
        return True
    return any(_numeric(arg) for arg in typing.get_args(hint) if arg is not type(None) and arg is not Ellipsis)


def _scaled(value, factor: float, where: str):
    if factor == 1.0:
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float, list)):
        raise ProblemError(f"{where}: must be a number or an array of numbers (with a unit suffix), "
                           f"got {_kind(value)}")
    if isinstance(value, list):
        return [_scaled(v, factor, where) for v in value]
    try:
        return float(value) * factor
    except OverflowError:
        raise ProblemError(f"{where}: must be a finite number, got {_kind(value)}") from None


# --- declared parameter types ----------------------------------------------------------------------
_TYPES: dict[type, dict[str, Any]] = {}


def field_types(cls: type) -> dict[str, Any]:
    """name -> the declared type of each init parameter of a dataclass (typing.Any where a type
    hint cannot be resolved, for example a user module's forward reference)."""
    if cls not in _TYPES:
        try:
            hints = typing.get_type_hints(cls)
        except Exception:  # an unresolvable annotation: resolve the others one field at a time
            hints = {f.name: _one_hint(cls, f) for f in dataclasses.fields(cls)}
        _TYPES[cls] = {f.name: hints.get(f.name, Any) for f in dataclasses.fields(cls) if f.init}
    return _TYPES[cls]


def _one_hint(cls: type, field: dataclasses.Field) -> Any:
    if not isinstance(field.type, str):
        return field.type
    owner = next((c for c in cls.__mro__ if field.name in getattr(c, "__annotations__", {})), cls)
    try:
        return eval(field.type, vars(sys.modules[owner.__module__]), dict(vars(owner)))  # as get_type_hints does
    except Exception:
        return Any


_ADAPTERS: dict[Any, Any] = {}


def _adapter(hint: Any):
    """A strict pydantic validator of one declared type (None if pydantic cannot validate it:
    an arbitrary class the module checks itself). Strict: no string to number or boolean, no
    boolean to number; int to float is allowed; numbers finite."""
    try:
        return _ADAPTERS[hint]
    except KeyError:
        pass
    except TypeError:  # an unhashable annotation
        return None
    from pydantic import ConfigDict, TypeAdapter

    try:
        adapter = TypeAdapter(_from_toml(hint), config=ConfigDict(strict=True, allow_inf_nan=False))
    except Exception:  # pydantic has no schema for it
        adapter = None
    _ADAPTERS[hint] = adapter
    return adapter


def _from_toml(hint: Any) -> Any:
    """The type a TOML value is checked as: TOML has arrays and no tuples, so a tuple is read from
    an array (of the tuple's length when it has one)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is tuple:
        from typing import Annotated

        from pydantic import BeforeValidator

        inner = tuple[tuple(_from_toml(a) if a is not Ellipsis else a for a in args)] if args else tuple
        return Annotated[inner, BeforeValidator(lambda v: tuple(v) if isinstance(v, list) else v)]
    if origin in (list, dict) and args:
        return origin[tuple(_from_toml(a) for a in args)] if origin is dict else list[_from_toml(args[0])]
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)) and args:
        return typing.Union[tuple(_from_toml(a) for a in args)]
    return hint


def check_value(hint: Any, value: Any, where: str, parameter: str) -> Any:
    """`value` checked against the declared type `hint` (and converted: int to float where the
    type is float, arrays to tuples); ProblemError at `where` naming what is accepted."""
    adapter = _adapter(hint)
    if adapter is None:
        return value
    from pydantic import ValidationError

    try:
        return adapter.validate_python(value)
    except ValidationError as exc:
        error = exc.errors()[0]
        at = "".join(f"[{p!r}]" for p in error["loc"] if isinstance(p, (int, str)) and not _internal(p))
        shape = error["type"] in ("missing", "too_long", "too_short")  # the type's text says the length
        detail = f" ({parameter}{at}: {error['msg'][0].lower()}{error['msg'][1:]})" if at and not shape else ""
        raise ProblemError(f"{where}: must be {describe(hint)} ({parameter}), got {_kind(value)}{detail}") from None
    except (OverflowError, RecursionError) as exc:
        raise ProblemError(f"{where}: must be {describe(hint)} ({parameter}), got a value it cannot hold "
                           f"({type(exc).__name__})") from None


def _internal(location: Any) -> bool:
    """pydantic's names of union members and validators in an error's location, not keys."""
    return isinstance(location, str) and (location.startswith(("function-", "list[", "tuple[", "dict[", "union["))
                                          or location in ("float", "int", "str", "bool", "none", "list", "tuple"))


_NAMES = {bool: ("true or false", "booleans"), int: ("an integer", "integers"),
          float: ("a finite number", "finite numbers"), str: ("a string", "strings")}


def describe(hint: Any, plural: bool = False) -> str:
    """A declared type in a problem file's words: 'a finite number', 'an array of 3 finite numbers'."""
    if hint in _NAMES:
        return _NAMES[hint][plural]
    origin, args = typing.get_origin(hint), [a for a in typing.get_args(hint) if a is not type(None)]
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        return " or ".join(describe(a, plural) for a in args)
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(hint))
    if origin in (list, tuple, set, frozenset) or hint in (list, tuple):
        if origin is tuple and args and Ellipsis not in args:
            if len(set(args)) == 1:
                text = f"an array of {len(args)} {describe(args[0], True)}"
            else:
                text = f"an array of {len(args)} values ({', '.join(describe(a) for a in args)})"
            return text.replace("an array", "arrays") if plural else text
        text = f"an array of {describe(args[0], True)}" if args else "an array"
        return text.replace("an array", "arrays") if plural else text
    if origin is dict or hint is dict:
        text = f"a table of {describe(args[1], True)}" if len(args) == 2 else "a table"
        return text.replace("a table", "tables") if plural else text
    return "values" if plural else "a value"


def _kind(value: Any) -> str:
    """A TOML value's type, in TOML's words, for error messages."""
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
