"""The compiled bridge's Python side: serialized CasADi functions become checked casadi.Function objects."""

from __future__ import annotations

import casadi
import numpy as np

from spacetime.errors import ModelError

try:
    from spacetime import _bridge
except ImportError as exc:  # the extension is built by `pip install`; say so rather than fail later
    raise ImportError(f"spacetime's compiled bridge is missing or broken ({exc}); "
                      "reinstall with `pip install .` from the project folder") from None


class CheckedFunction(casadi.Function):
    """A casadi.Function that refuses inputs of the wrong size with one clear line.

    It is a casadi.Function in every other respect (map, jacobian, symbolic calls, serialization).
    """

    def __init__(self, function: casadi.Function, label: str, source: str):
        super().__init__(function)
        self.label = label
        self.source = source

    def __reduce__(self):
        # casadi.Function pickles as its serialization and unpickles through __init__(function),
        # which this class's __init__ extends: rebuild it with its label and source (a Problem sent
        # to another process, a Dask worker's, carries its model's functions this way)
        return _restored, (self.serialize(), self.label, self.source)

    def __call__(self, *args, **kwargs):
        for i, arg in enumerate(args[: self.n_in()]):
            self._check(i, arg)
        for key, arg in kwargs.items():
            if key in self.name_in():
                self._check(self.index_in(key), arg)
        return super().__call__(*args, **kwargs)

    def _check(self, i: int, arg) -> None:
        expected = (self.size1_in(i), self.size2_in(i))
        if isinstance(arg, (casadi.SX, casadi.MX, casadi.DM)):
            shape = arg.shape
        else:
            try:
                shape = np.shape(arg)
            except Exception:  # ragged lists and the like
                shape = None
        column = expected[1] == 1
        accepted = {expected}
        if column:
            accepted |= {(expected[0],), (1, expected[0])}
        if expected == (1, 1):
            accepted |= {()}
        if shape not in accepted:
            raise ModelError(f"{self.label} of {self.source}: input '{self.name_in(i)}' has shape {shape}, "
                             f"expected {expected[0] if column else expected} entries")


def _restored(serialized: str, label: str, source: str) -> CheckedFunction:
    return CheckedFunction(casadi.Function.deserialize(serialized), label, source)


def build_function(archive: str, name: str, frame_id: int, reference: str, label: str,
                   source: str) -> CheckedFunction:
    """Ask the bridge for one function of a model given as Pinocchio's text archive."""
    if name not in _bridge.FUNCTIONS:
        raise ModelError(f"unknown function '{name}'; the bridge builds {', '.join(_bridge.FUNCTIONS)}")
    try:
        blob = _bridge.build(archive, name, frame_id, reference)
    except (ValueError, IndexError, RuntimeError) as exc:
        raise ModelError(f"{label} of {source}: the bridge failed: {exc}") from None
    return CheckedFunction(casadi.Function.deserialize(blob), label, source)


# The name of the external function in slot k of the bridge is EXTERNAL_PREFIX + str(k)
# (bridge/external.cpp)
EXTERNAL_PREFIX = "spacetime_ext"


def has_external_functions() -> bool:
    """Whether the compiled bridge exports external functions (a bridge built before them has not)."""
    return hasattr(_bridge, "register_external")


def external_function(archive: str, name: str, label: str, source: str) -> casadi.Function:
    """The bridge's external function `name` (inverse_dynamics, forward_dynamics) of a model given
    as Pinocchio's text archive: a casadi.Function that CasADi evaluates, and differentiates twice,
    in C (bridge/external.cpp). Each call takes one of the bridge's slots for the process's life.
    Raises ModelError for a model the external functions do not handle (a joint whose
    configuration is neither its velocity's integral nor a quaternion) or when the slots are used up."""
    try:
        slot = _bridge.register_external(archive, name)
    except (ValueError, RuntimeError) as exc:
        raise ModelError(f"{label} of {source}: no external function: {exc}") from None
    return casadi.external(f"{EXTERNAL_PREFIX}{slot}", _bridge.__file__)


def bridge_versions() -> dict[str, str]:
    """The Pinocchio and CasADi versions the bridge was compiled against."""
    return {"pinocchio": _bridge.PINOCCHIO_VERSION, "casadi": _bridge.CASADI_VERSION}
