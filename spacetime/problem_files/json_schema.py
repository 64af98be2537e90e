"""The JSON Schema (draft 2020-12) of problem files, for editors and checks (`spacetime schema`).

Made from the declared format (`spacetime.problem_files.schema`): the sections' models, with the open
tables filled in from the registries: each transcription's parameters, each guess's keys, each
registered module's parameters from its declared field types (angles also with their `_deg` and
`_deg_per_s` spellings, one of the two at a time). Registry names are enumerated in the spelling
files use (snake_case) and in the other one, accepted as an alias. A file with [[phases]] is
checked as a multiphase file, any other as a single-phase one.

Editors that read JSON Schema complete and check TOML with it: Taplo and Even Better TOML take a
`#:schema ./problem.schema.json` comment at the top of a file, or a `[[rule]]` of `.taplo.toml`
(`schema.path`) for `problems/*.toml`.
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Any

from pydantic import TypeAdapter
from pydantic.json_schema import GenerateJsonSchema

from spacetime.problem_files import schema as declared

DIALECT = "https://json-schema.org/draft/2020-12/schema"
_OURS = ("accepts", "values", "boolean", "rows")  # the loader's message phrases: not schema keywords


class _TomlSchema(GenerateJsonSchema):
    """TOML has no null: an optional key is one that may be left out, so its schema is its type's."""

    def nullable_schema(self, schema):
        return self.generate_inner(schema["schema"])

    def default_schema(self, schema):
        generated = super().default_schema(schema)
        if generated.get("default", 0) is None:
            generated.pop("default")
        return generated


def _model(model) -> dict:
    return model.model_json_schema(schema_generator=_TomlSchema, ref_template="#/$defs/{model}")


def _clean(node: Any) -> Any:
    if isinstance(node, dict):
        return {key: _clean(value) for key, value in node.items() if key not in _OURS}
    if isinstance(node, list):
        return [_clean(value) for value in node]
    return node


def names(keys) -> list[str]:
    """A registry's names as files write them, then their other spelling (an accepted alias)."""
    chosen = [declared.spelling(key) for key in keys]
    return chosen + [key.replace("_", "-") for key in chosen if "_" in key]


def _hint_schema(hint: Any) -> dict:
    try:
        return _clean(TypeAdapter(hint).json_schema(schema_generator=_TomlSchema))
    except Exception:  # a type pydantic cannot describe (a module checks it itself): any value
        return {}


def _numeric(schema: dict) -> bool:
    text = repr(schema)
    return "'number'" in text or "'integer'" in text


def _parameters(cls: type, skip: tuple[str, ...] = ()) -> tuple[dict, list[dict], dict]:
    """(properties, one-of-the-spellings requirements, exclusions) of a dataclass's init fields."""
    from spacetime.problem.modules import UNIT_SUFFIXES, field_types

    properties, required, exclusive = {}, [], {}
    fields = {f.name: f for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else {}
    for name, hint in field_types(cls).items():
        if name in skip:
            continue
        schema = _hint_schema(hint)
        properties[name] = schema
        spellings = [name]
        if _numeric(schema) or schema == {}:
            for suffix in UNIT_SUFFIXES:
                properties[name + suffix] = copy.deepcopy(schema)
                spellings.append(name + suffix)
            exclusive.update({spelled: {"not": {"anyOf": [{"required": [other]} for other in spellings
                                                          if other != spelled]}} for spelled in spellings})
        field = fields.get(name)
        if field is not None and field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
            required.append({"anyOf": [{"required": [s]} for s in spellings]} if len(spellings) > 1
                            else {"required": spellings})
    return properties, required, exclusive


def _table(properties: dict, required: list[dict], exclusive: dict, description: str = "") -> dict:
    table: dict[str, Any] = {"type": "object", "properties": properties, "additionalProperties": False}
    if description:
        table["description"] = description
    if required:
        table["allOf"] = required
    if exclusive:
        table["dependentSchemas"] = exclusive
    return table


def module_schemas(kind: str) -> list[dict]:
    """One table schema per registered module of `kind`, and one for "package.module:Class" names."""
    from spacetime.problem import modules

    tables = []
    for name, cls in sorted(modules.REGISTRY.items()):
        if cls.kind != kind:
            continue
        properties, required, exclusive = _parameters(cls)
        properties = {"module": {"enum": names([name])}, **properties}
        doc = (cls.__doc__ or "").strip().splitlines()
        tables.append(_table(properties, [{"required": ["module"]}, *required], exclusive, doc[0] if doc else name))
    tables.append({"type": "object", "description": "a module of your own, 'package.module:Class'",
                   "properties": {"module": {"type": "string", "pattern": "^[A-Za-z_][A-Za-z0-9_.]*:[A-Za-z_][A-Za-z0-9_]*$"}},
                   "required": ["module"]})
    return tables


def force_schemas() -> list[dict]:
    """One table schema per registered force element type ([[forces]]), and one for
    "package.module:Class" types: `type`, an optional `name`, the element's parameters (SI, no unit
    suffixes: a spring's stiffness per degree would be another number)."""
    from spacetime.problem.forces.registry import FORCE_ELEMENTS, NO_DEFAULT, table_parameters

    tables = []
    for name, cls in sorted(FORCE_ELEMENTS.items()):
        parameters = table_parameters(cls)
        properties = {"type": {"enum": names([name])},
                      "name": {"type": "string", "description": "unique in the problem; default: the type"},
                      **{key: _hint_schema(hint) for key, (hint, _) in parameters.items()}}
        required = [{"required": ["type"]}] + [{"required": [key]} for key, (_, default) in parameters.items()
                                               if default is NO_DEFAULT]
        doc = (cls.__doc__ or "").strip().splitlines()
        tables.append(_table(properties, required, {}, doc[0] if doc else name))
    tables.append({"type": "object", "description": "a force element of your own, 'package.module:Class'",
                   "properties": {"type": {"type": "string",
                                           "pattern": "^[A-Za-z_][A-Za-z0-9_.]*:[A-Za-z_][A-Za-z0-9_]*$"}},
                   "required": ["type"]})
    return tables


def transcription_schemas() -> list[dict]:
    from spacetime.transcriptions.registry import TRANSCRIPTIONS

    tables = []
    for name, cls in sorted(TRANSCRIPTIONS.items()):
        properties, required, exclusive = _parameters(cls)
        if "nodes" in properties:
            properties["nodes"] = {"type": "integer", "minimum": 4, "description": "number of nodes (>= 4)"}
        properties = {"name": {"enum": names([name])}, **{k: v for k, v in properties.items()
                                                           if not k.startswith("nodes_")}}
        exclusive = {k: v for k, v in exclusive.items() if not k.startswith("nodes")}
        doc = (cls.__doc__ or "").strip().splitlines()
        tables.append(_table(properties, [{"required": ["name"]}, *required], exclusive, doc[0] if doc else name))
    return tables


def guess_schemas() -> list[dict]:
    tables = []
    for name, model in declared.GUESSES.items():
        schema = _clean(_model(model))
        schema.pop("title", None)
        schema["properties"]["name"] = {"enum": names([name])}
        if name != "linear":  # a walker's default guess: its name may be left out
            schema.setdefault("required", []).append("name")
        tables.append(schema)
    return tables


def problem_file_schema() -> dict:
    """The JSON Schema of problem files (single-phase and multiphase), as a dict."""
    import spacetime.problem.constraints  # noqa: F401  (the registry's modules, registered on import)
    import spacetime.problem.flight  # noqa: F401
    import spacetime.problem.objectives  # noqa: F401
    from spacetime.model.model import ROOTS
    from spacetime.problem.multiphase import TRANSITIONS
    from spacetime.solvers.dispatch import SOLVERS

    single, multiple = _clean(_model(declared.ProblemFile)), _clean(_model(declared.MultiphaseFile))
    definitions = {**single.pop("$defs"), **multiple.pop("$defs")}
    definitions["TranscriptionSection"] = {"description": definitions["TranscriptionSection"].get("description", ""),
                                           "anyOf": transcription_schemas()}
    definitions["GuessSection"] = {"description": definitions["GuessSection"].get("description", ""),
                                   "anyOf": guess_schemas()}
    definitions["Constraint"] = {"anyOf": module_schemas("constraint")}
    definitions["Objective"] = {"anyOf": module_schemas("objective")}
    definitions["ModelSection"]["properties"]["root"] = {"enum": names(ROOTS),
                                                         "description": "how the root link is attached"}
    definitions["SolverSection"]["properties"]["name"] = {"enum": names(SOLVERS), "default": "ipopt"}
    definitions["PhaseTable"]["properties"]["transition"] = {"enum": names(TRANSITIONS)}
    definitions["Force"] = {"anyOf": force_schemas()}
    definitions.pop("ModuleTable", None)
    definitions.pop("ForceTable", None)
    for schema in (single, multiple, definitions["PhaseTable"]):
        for key, ref in (("constraints", "Constraint"), ("objectives", "Objective"), ("forces", "Force")):
            schema["properties"][key]["items"] = {"$ref": f"#/$defs/{ref}"}
    single["properties"]["objectives"]["minItems"] = 1
    return {
        "$schema": DIALECT,
        "title": "spacetime problem file",
        "description": "A motion problem declared in TOML (spacetime.problem_files.loader); with [[phases]], a "
                       "multiphase motion (spacetime.problem_files.multiphase).",
        "$defs": {**definitions, "ProblemFile": single, "MultiphaseFile": multiple},
        "if": {"type": "object", "required": ["phases"]},
        "then": {"$ref": "#/$defs/MultiphaseFile"},
        "else": {"$ref": "#/$defs/ProblemFile"},
    }


def schema_text() -> str:
    """The schema as JSON text, two-space indented, ending in a newline."""
    import json

    return json.dumps(problem_file_schema(), indent=2) + "\n"


def write_schema(path) -> None:
    """Write the schema to `path` atomically (a temporary file renamed: never half-written)."""
    from spacetime._files import write_file

    write_file(path, schema_text())

