"""A module imported when first used: `yourdfpy = lazy_module("yourdfpy")` at the top of a file keeps
`yourdfpy.Link(...)` in its functions while `import spacetime...` does not import yourdfpy (and trimesh,
SciPy and networkx behind it) until a URDF is written."""

from __future__ import annotations

import importlib
import sys
import types


class LazyModule:
    """Stands for the module `name`; the first attribute read imports it."""

    def __init__(self, name: str):
        self._name = name
        self._module: types.ModuleType | None = None

    def __getattr__(self, attribute: str):
        if self._module is None:
            self._module = importlib.import_module(self._name)
        return getattr(self._module, attribute)

    def __repr__(self) -> str:
        state = "imported" if self._module is not None else "not imported yet"
        return f"<lazy module {self._name!r}, {state}>"


def lazy_module(name: str) -> LazyModule:
    return LazyModule(name)


def lazy_exports(package: str, public: dict[str, tuple[str, ...]]):
    """`__getattr__`, `__dir__` and `__all__` for a package whose public names live in its modules.

    `public` maps a module (absolute, `spacetime.walking.walker`) to the names it defines. A name is
    imported from its module when first read, so that importing the package costs nothing."""
    module_of = {name: module for module, names in public.items() for name in names}
    namespace = sys.modules[package]

    def __getattr__(name: str):
        module = module_of.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        setattr(namespace, name, value)  # later look-ups are plain attribute reads
        return value

    def __dir__() -> list[str]:
        return sorted({*vars(namespace), *module_of})

    return __getattr__, __dir__, sorted(module_of)
