"""The types of result.json's values, checked when a results folder is read: a value of the wrong
type is a ResultsError naming the file, the key path and what was expected, not a TypeError later
in a view. Every key that views, reports and loaders read is listed; others are not read."""

from __future__ import annotations

import json

from spacetime.errors import ResultsError


class _Type:
    """A JSON type to check: `what` says it in a message, `check(value, key, where)` raises."""

    def __init__(self, what: str, test=None, items: _Type | None = None, fields: dict | None = None,
                 required: tuple[str, ...] = ()):
        self.what, self.test, self.items, self.fields, self.required = what, test, items, fields, required

    def check(self, value, key: str, where: str) -> None:
        if self.test is not None and not self.test(value):
            shown = json.dumps(value)
            shown = shown if len(shown) <= 40 else shown[:37] + "..."
            raise ResultsError(f"{where}: {key} is {shown}; expected {self.what}")
        if self.items is not None and isinstance(value, list):
            for i, item in enumerate(value):
                self.items.check(item, f"{key}[{i}]", where)
        if self.items is not None and isinstance(value, dict) and self.fields is None:
            for name, item in value.items():
                self.items.check(item, f"{key}.{name}", where)
        if self.fields is not None and isinstance(value, dict):
            absent = [name for name in self.required if name not in value]
            if absent:
                raise ResultsError(f"{where}: {key} has no {', '.join(absent)}")
            check_types(value, self.fields, where, prefix=f"{key}.")


def _optional(kind: _Type) -> _Type:
    test = kind.test
    return _Type(f"{kind.what} or null", lambda v: v is None or test(v), kind.items, kind.fields, kind.required)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


_NUMBER = _Type("a number or null", lambda v: v is None or _is_number(v))  # non-finite numbers are null
_INT = _Type("an integer", lambda v: isinstance(v, int) and not isinstance(v, bool))
_BOOL = _Type("true or false", lambda v: isinstance(v, bool))
_STR = _Type("a string", lambda v: isinstance(v, str))
_DICT = _Type("an object", lambda v: isinstance(v, dict))


def _list(items: _Type, what: str = "a list") -> _Type:
    return _Type(what, lambda v: isinstance(v, list), items)


def _record(what: str, required: tuple[str, ...] = (), **fields: _Type) -> _Type:
    return _Type(what, lambda v: isinstance(v, dict), fields=fields, required=required)


_NUMBERS = _list(_NUMBER, "a list of numbers")
_PAIR = _Type("a [real, imaginary] pair", lambda v: isinstance(v, list) and len(v) == 2, _NUMBER)
_STATE = _record("an object {q, v}", q=_NUMBERS, v=_NUMBERS)
# Every key that views, reports and loaders read; keys not listed are not read by spacetime.
METADATA_TYPES: dict[str, _Type] = {
    "kind": _Type("'solve', 'simulate' or 'multiphase'", lambda v: v in ("solve", "simulate", "multiphase")),
    "created": _STR, "status": _optional(_STR), "success": _optional(_BOOL), "message": _optional(_STR),
    "period_s": _NUMBER, "duration_s": _NUMBER, "step_length_m": _NUMBER, "slope_rad": _NUMBER, "dt_s": _NUMBER,
    "gravity": _optional(_NUMBERS), "nodes": _INT, "initial_state": _optional(_STATE),
    "simulation_initial_state": _optional(_STATE),
    "floquet_multipliers": _optional(_list(_PAIR, "a list of [real, imaginary] pairs")),
    "stable": _optional(_BOOL),
    "limit_cycle": _optional(_record("an object", found=_BOOL, reason=_optional(_STR), kind=_optional(_STR),
                                     period_s=_NUMBER, step_length_m=_NUMBER, distance_from_initial_state=_NUMBER,
                                     residual=_NUMBER, iterations=_optional(_INT), initial_state=_optional(_STATE),
                                     periods_s=_optional(_NUMBERS), step_lengths_m=_optional(_NUMBERS))),
    "problem": _optional(_STR), "solver": _optional(_STR),
    "joint_names": _list(_STR, "a list of names"), "actuated": _list(_STR, "a list of names"),
    "units": _optional(_Type("an object of unit names", lambda v: isinstance(v, dict), _STR)),
    "arrays": _optional(_DICT), "versions": _optional(_Type("an object of strings", lambda v: isinstance(v, dict), _STR)),
    "command": _optional(_list(_STR, "a list of words")),
    "iterations": _optional(_INT), "solve_time_s": _NUMBER, "build_time_s": _NUMBER, "objective": _NUMBER,
    "max_abs_torque": _NUMBER, "max_constraint_violation": _NUMBER,
    "violations": _optional(_list(_DICT, "a list of objects")), "problem_file": _optional(_DICT),
    "ipopt": _optional(_DICT), "model": _optional(_DICT), "discretisation_error": _optional(_DICT),
    "system": _optional(_record("an object {type, ...}", ("type",), type=_STR)),
    "dynamics_nodes": _optional(_list(_INT, "a list of node indices")),
    "starts": _optional(_list(_DICT, "a list of objects")), "periodic": _optional(_BOOL),
    "steps": _optional(_INT), "steps_taken": _optional(_INT), "trajectory_source": _optional(_STR),
    "heel_strikes": _optional(_list(_record("an object", period_s=_NUMBER, step_length_m=_NUMBER, q=_NUMBERS,
                                            v=_NUMBERS), "a list of objects")),
    "contact_forces": _optional(_Type("an object of frames", lambda v: isinstance(v, dict), _record(
        "an object {axes, N}", axes=_Type("'xz', 'xy' or 'xyz'", lambda v: v in ("xz", "xy", "xyz")),
        N=_list(_NUMBERS, "a list of rows of numbers")))),
    "forces": _optional(_list(_record("an object {type, name, parameters}", ("type", "name"), type=_STR, name=_STR,
                                      parameters=_optional(_DICT)), "a list of force elements")),
    "contacts": _optional(_list(_record("an object {frame, mu, friction}", ("frame",), frame=_STR, mu=_NUMBER,
                                        friction=_optional(_STR)), "a list of contacts")),
    "modules": _optional(_record("an object {constraints, objectives}",
                                 constraints=_list(_DICT, "a list of objects"),
                                 objectives=_list(_DICT, "a list of objects"))),
    "phases": _optional(_list(_record(
        "an object", ("name", "rows"), name=_STR, rows=_Type("[first, end] row indices", lambda v: isinstance(v, list) and len(v) == 2
                                           and all(isinstance(i, int) and not isinstance(i, bool) for i in v)),
        start_s=_NUMBER, period_s=_NUMBER, step_length_m=_NUMBER, objective=_NUMBER, max_abs_torque=_NUMBER,
        max_constraint_violation=_NUMBER, dt_s=_NUMBER, slope_rad=_NUMBER, model=_optional(_DICT),
        system=_optional(_record("an object {type, ...}", ("type",), type=_STR)),
        violations=_optional(_list(_DICT, "a list of objects")), discretisation_error=_optional(_DICT),
        dynamics_nodes=_optional(_list(_INT, "a list of node indices"))), "a list of phases")),
}


def check_types(values: dict, types: dict[str, _Type] = METADATA_TYPES, where: str = "result.json",
                prefix: str = "") -> None:
    """ResultsError naming the file and the key of the first value in `values` of the wrong type."""
    for key, kind in types.items():
        if key in values:
            kind.check(values[key], prefix + key, where)
