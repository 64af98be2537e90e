"""Sphinx directives that generate spacetime's reference pages from the package and the measurements.

Nothing here is written out by hand: the API reference walks `spacetime._PUBLIC`, the problem-file
modules come from the module registry, the command line from its argparse parser, and the tables
of measured figures from the JSON files the benchmarks write. So a page cannot drift from the code
or from the last measurement: a name, key or column that no longer exists stops the build.

Directives (MyST: ```{name} argument):
- `spacetime-api`: one autodoc entry per public name, grouped by the module that defines it, then
  the names of each public namespace (`st.walking`, ...) where the package has them.
- `spacetime-modules` (`:kind:` constraint or objective): every registered module, its parameters,
  their types in a problem file's words and their defaults.
- `spacetime-transcriptions`: the same for the transcriptions a problem file names.
- `spacetime-solver-options`: the solver options a problem file may set.
- `spacetime-docstring` NAME: the docstring of the module that defines the public NAME (plain
  paragraphs; indented blocks as TOML).
- `argparse-cli` ARGUMENT: every subcommand of an argparse parser and its options; ARGUMENT is
  `package.module:function` returning the parser, or `script:NAME` for the console script NAME of
  pyproject.toml (its module's `build_parser`, or the function given by `:parser:`).
- `measured-table` FILE: rows of a JSON file under benchmarks/ as a table (`:rows:` a path in the
  file, the content one `key | header | format` column per line, `:where:` key=value filters).
Role `measured`: one value of such a file, `FILE#path/to/value|format`.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import inspect
import json
import pathlib
import re
import tomllib
from typing import Any

from docutils import nodes
from docutils.parsers.rst import directives
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective, SphinxRole

ROOT = pathlib.Path(__file__).resolve().parents[2]
BENCHMARKS = ROOT / "benchmarks"


def _module_path(key: str) -> str:
    """`_PUBLIC`'s keys are module paths relative to the package ("model") or absolute ("spacetime.model.model")."""
    return key if key.startswith("spacetime.") or key == "spacetime" else f"spacetime.{key}"


def _namespaces(package) -> dict[str, str]:
    """attribute -> module path of the package's namespaces (`st.walking`, `st.constraints`), if it has any."""
    return dict(getattr(package, "NAMESPACES", {}))


def _namespace_names(path: str) -> tuple[str, ...]:
    """The public names of a namespace: its `__all__`, else what its module defines without a leading _."""
    module = importlib.import_module(path)
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n, v in vars(module).items() if not n.startswith("_") and not inspect.ismodule(v)
                 and getattr(v, "__module__", None) == path]
    return tuple(names)


def _public() -> tuple[Any, dict[str, tuple[str, ...]]]:
    """The package and the names of its top level by defining module (the exceptions under 'errors')."""
    import spacetime

    groups = {_module_path(k): tuple(v) for k, v in spacetime._PUBLIC.items()}
    listed = {name for names in groups.values() for name in names} | set(_namespaces(spacetime))
    others = tuple(name for name in spacetime.__all__ if name not in listed)
    if others:
        groups = {"spacetime.errors": others, **groups}
    return spacetime, groups


def _import_everything(package) -> None:
    """Import every module of the package, so that every registry (modules, transcriptions) is full."""
    import pkgutil

    for info in pkgutil.walk_packages(package.__path__, "spacetime."):
        if not info.name.endswith("__main__"):  # `python -m` entry points run the command when imported
            importlib.import_module(info.name)


def _resolve(name: str) -> tuple[str, Any]:
    """(how a user writes it, object) for a public name: `st.Name` at the top level, else `st.namespace.Name`."""
    package, _ = _public()
    if name in package.__all__:
        return f"st.{name}", getattr(package, name)
    for attribute, path in _namespaces(package).items():
        if name in _namespace_names(path):
            return f"st.{attribute}.{name}", getattr(importlib.import_module(path), name)
    raise ValueError(f"{name} is not a public name of spacetime")


def _user_path(obj: Any) -> str | None:
    """How a user reaches a class or function (`st.JointRange`, `st.constraints.JointRange`), or None."""
    package, _ = _public()
    for name in package.__all__:
        if name not in _namespaces(package) and getattr(package, name) is obj:
            return f"st.{name}"
    for attribute, path in _namespaces(package).items():
        module = importlib.import_module(path)
        for name in _namespace_names(path):
            if getattr(module, name, None) is obj:
                return f"st.{attribute}.{name}"
    return None


def _section(directive: SphinxDirective, title: str, key: str) -> nodes.section:
    section = nodes.section(ids=[nodes.make_id(f"{directive.env.docname}-{key}")])
    section += nodes.title(text=title)
    return section


def _parse(directive: SphinxDirective, lines: list[str], into: nodes.Element) -> None:
    """Parse generated reStructuredText into `into`, on a Markdown (MyST) page as on an .rst one."""
    source = directive.get_source_info()[0]
    _generated(directive.env).add(directive.env.docname)
    if type(directive.state).__module__.startswith("myst_parser"):
        lines = ["`````{eval-rst}", *lines, "`````"]
    directive.state.nested_parse(StringList(lines, source=source), directive.content_offset, into)


def _literal(text: str) -> str:
    """Inline literal in reStructuredText (whatever the text holds)."""
    text = " ".join(str(text).split())
    return f":code:`{text.replace('`', chr(39))}`" if text else ""


def _text(text: str) -> str:
    """Plain words safe in reStructuredText: markup characters escaped, `code` spans literal."""
    parts = re.split(r"(`[^`]+`)", " ".join(str(text).split()))
    out = []
    for part in parts:
        if part.startswith("`") and part.endswith("`") and len(part) > 2:
            out.append(_literal(part[1:-1]))
        else:
            out.append(re.sub(r"([\\*|_`\[\]<>])", r"\\\1", part))
    return "".join(out)


def _first_line(obj: Any) -> str:
    doc = inspect.getdoc(obj) or ""
    return doc.strip().split("\n\n", 1)[0].replace("\n", " ")


def _list_table(header: list[str], rows: list[list[str]], widths: str | None = None) -> list[str]:
    lines = [".. list-table::", "   :header-rows: 1"]
    if widths:
        lines.append(f"   :widths: {widths}")
    lines.append("")
    for row in [header, *rows]:
        for i, cell in enumerate(row):
            lines.append(("   * - " if i == 0 else "     - ") + (cell or ""))
    lines.append("")
    return lines


def _autodoc(target: str, obj: Any) -> list[str]:
    if inspect.isclass(obj) and issubclass(obj, BaseException):
        return [f".. autoexception:: {target}", ""]
    if inspect.isclass(obj):
        return [f".. autoclass:: {target}", "   :members:", ""]
    if callable(obj):
        return [f".. autofunction:: {target}", ""]
    return [f".. autodata:: {target}", "   :no-value:", ""]


class PublicApi(SphinxDirective):
    """One autodoc entry per public name: the top level's, grouped by the module that defines each,
    then each namespace's (`st.walking`, `st.constraints`, ...) where the package has namespaces."""

    def run(self):
        package, groups = _public()
        out, documented = [], {}  # id of an object -> where it is documented (one entry per object)
        for module, names in groups.items():
            title = module.removeprefix("spacetime.").replace("_", " ").replace(".", ": ")
            section = _section(self, title, f"api-{module}")
            lines = []
            for name in names:
                obj = getattr(package, name)
                lines += _autodoc(f"spacetime.{name}", obj)
                documented.setdefault(id(obj), f"st.{name}")
            _parse(self, lines, section)
            out.append(section)
        for attribute, path in _namespaces(package).items():
            module = importlib.import_module(path)
            section = _section(self, f"st.{attribute}", f"api-namespace-{attribute}")
            lines, also = [_text(_first_line(module)), ""], []
            for name in _namespace_names(path):
                obj = getattr(module, name)
                if id(obj) in documented and (inspect.isclass(obj) or inspect.isfunction(obj)):
                    also.append(f"{_literal(name)} ({_literal(documented[id(obj)])})")
                    continue
                lines += _autodoc(f"{path}.{name}", obj)
                documented.setdefault(id(obj), f"st.{attribute}.{name}")
            if also:
                lines += ["Also here, documented above: " + ", ".join(also) + ".", ""]
            _parse(self, lines, section)
            out.append(section)
        return out


def _modules_module():
    """The module registry's module, wherever the package keeps it (it defines the public `register`)."""
    package, _ = _public()
    _import_everything(package)
    return importlib.import_module(_module_path(package._MODULE_OF["register"]))


def _parameter_rows(registry, cls) -> list[list[str]]:
    """parameter, its type in a problem file's words, its default: one row per dataclass field."""
    types = registry.field_types(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else {}
    rows = []
    for parameter, hint in types.items():
        field = fields.get(parameter)
        if field is None or (field.default is dataclasses.MISSING
                             and field.default_factory is dataclasses.MISSING):
            default = "required"
        elif field.default is not dataclasses.MISSING:
            default = _literal(repr(field.default))
        else:
            default = _literal(repr(field.default_factory()))
        words = _text(registry.describe(hint))
        rows.append([_literal(parameter), words, default])
    return rows


def _package_attribute(name: str) -> tuple[Any, Any]:
    """(module, value) of the one loaded spacetime module that defines `name` at its top level."""
    import sys

    package, _ = _public()
    _import_everything(package)
    found = [(m, getattr(m, name)) for key, m in sorted(sys.modules.items())
             if key.startswith("spacetime.") and m is not None and name in vars(m)
             and not inspect.ismodule(getattr(m, name))]
    owners = [(m, v) for m, v in found if getattr(v, "__module__", m.__name__) == m.__name__] or found
    if not owners:
        raise ValueError(f"no spacetime module defines {name}")
    return owners[0]


def _code(lines: list[str], language: str) -> list[str]:
    return [f".. code-block:: {language}", "", *["   " + line if line else "" for line in lines], ""]


def _docstring_lines(doc: str, language: str = "toml") -> list[str]:
    """A plain-text docstring as reStructuredText: paragraphs as words, indented blocks as code."""
    out = []
    for block in re.split(r"\n\s*\n", inspect.cleandoc(doc)):
        lines = block.split("\n")
        if all(line.startswith("    ") or not line.strip() for line in lines):
            out += _code([line[4:] for line in lines], language)
        else:
            out += [_text(" ".join(line.strip() for line in lines)), ""]
    return out


class ModuleDocstring(SphinxDirective):
    """The docstring of the module that defines a public name (`load_problem`: the problem files)."""

    required_arguments = 1
    option_spec = {"language": directives.unchanged, "skip-first": directives.flag}

    def run(self):
        _, obj = _resolve(self.arguments[0])
        module = importlib.import_module(obj.__module__)
        doc = inspect.getdoc(module) or ""
        if "skip-first" in self.options:
            doc = doc.split("\n\n", 1)[-1]
        container = nodes.container()
        _parse(self, _docstring_lines(doc, self.options.get("language", "toml")), container)
        return container.children


class TranscriptionTables(SphinxDirective):
    """Every transcription a problem file names, with its parameters."""

    def run(self):
        registry = _modules_module()
        _, transcriptions = _package_attribute("TRANSCRIPTIONS")
        out = []
        for name, cls in transcriptions.items():
            section = _section(self, name, f"transcription-{name}")
            rows = _parameter_rows(registry, cls)
            user = _user_path(cls)
            python = f" ({_literal(user)} in Python)" if user else ""
            lines = [f"{_literal(name)}{python}: {_text(_first_line(cls))}", ""]
            lines += _list_table(["parameter", "value", "default"], rows, "25 50 25")
            _parse(self, lines, section)
            out.append(section)
        return out


def _option_words(spec) -> str:
    if getattr(spec, "choices", None):
        return "one of " + ", ".join(_literal(c) for c in spec.choices)
    words = {"integer": "an integer", "real": "a number"}.get(spec.kind, spec.kind)
    for side, sign in (("lower", ">"), ("upper", "<")):
        bound = getattr(spec, side, None)
        if bound is not None:
            strict = getattr(spec, f"{side}_strict", False)
            words += f" {sign}{'' if strict else '='} {bound:g}"
    return _text(words)


class SolverOptionTables(SphinxDirective):
    """The solver options a problem file may set (the allow-lists the loader checks)."""

    def run(self):
        _, ipopt = _package_attribute("PROBLEM_FILE_IPOPT")
        _, sqp = _package_attribute("PROBLEM_FILE_SQPMETHOD")
        _, choices = _package_attribute("SQPMETHOD_CHOICES")
        lines = ["IPOPT (``[ipopt]``, or ``[solver.options]`` with ``name = \"ipopt\"``):", ""]
        lines += _list_table(["option", "value"], [[_literal(k), _option_words(v)] for k, v in ipopt.items()],
                             "40 60")
        lines += ["CasADi's sqpmethod (``[solver.options]`` with ``name = \"sqpmethod\"``):", ""]
        lines += _list_table(["option", "value"],
                             [[_literal(k), "one of " + ", ".join(_literal(c) for c in choices[k])
                               if k in choices else "its CasADi type"] for k in sqp], "40 60")
        container = nodes.container()
        _parse(self, lines, container)
        return container.children


class ModuleTables(SphinxDirective):
    """Every registered constraint and objective module: its first docstring line and parameters."""

    option_spec = {"kind": directives.unchanged}

    def run(self):
        registry = _modules_module()  # every module of the package imported: the registry is full
        kinds = [self.options["kind"]] if "kind" in self.options else list(registry.KINDS)
        out = []
        for kind in kinds:
            for name, cls in sorted(registry.REGISTRY.items()):
                if cls.kind != kind:
                    continue
                section = _section(self, name, f"module-{name}")
                rows = _parameter_rows(registry, cls)
                user = _user_path(cls)
                python = f" ({_literal(user)} in Python)" if user else ""
                lines = [f"{_text(kind.capitalize())} {_literal(name)}{python}: {_text(_first_line(cls))}", ""]
                lines += _list_table(["parameter", "value", "default"], rows, "25 50 25") if rows else \
                    ["No parameters.", ""]
                _parse(self, lines, section)
                out.append(section)
        if not out:
            return [self.state.document.reporter.error("spacetime-modules: the registry is empty",
                                                       line=self.lineno)]
        return out


def _parser_factory(argument: str, function: str):
    """The function that builds the parser, from `module:function` or `script:NAME` (pyproject.toml)."""
    kind, _, name = argument.partition(":")
    if kind == "script":
        scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
        target_module, _, target = scripts[name].partition(":")
        entry = getattr(importlib.import_module(target_module), target)
        return getattr(importlib.import_module(entry.__module__), function)
    return getattr(importlib.import_module(kind), name)


def _help(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    if not action.help or action.help == argparse.SUPPRESS:
        return ""
    return parser._get_formatter()._expand_help(action)


class ArgparseCli(SphinxDirective):
    """Every subcommand of an argparse parser: its help, usage and options, from the parser itself."""

    required_arguments = 1
    option_spec = {"parser": directives.unchanged, "prog": directives.unchanged}

    def run(self):
        build = _parser_factory(self.arguments[0], self.options.get("parser", "build_parser"))
        parser = build()
        subcommands = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        out = []
        top = _section(self, parser.prog, f"cli-{parser.prog}")
        _parse(self, ["::", "", *["   " + line for line in parser.format_usage().rstrip().splitlines()], ""], top)
        out.append(top)
        for group in subcommands:
            helps = {choice.dest: choice.help for choice in group._choices_actions}
            for name, command in group.choices.items():
                section = _section(self, f"{parser.prog} {name}", f"cli-{name}")
                lines = [_text(helps.get(name) or command.description or ""), "", "::", ""]
                lines += ["   " + line for line in command.format_usage().rstrip().splitlines()]
                lines.append("")
                rows = []
                for action in command._actions:
                    if isinstance(action, argparse._HelpAction):
                        continue
                    if action.option_strings:
                        words = ", ".join(action.option_strings)
                        if action.nargs != 0:
                            metavar = action.metavar or (("{" + ",".join(map(str, action.choices)) + "}")
                                                         if action.choices else action.dest.upper())
                            words += " " + (" ".join(metavar) if isinstance(metavar, tuple) else metavar)
                            if action.nargs in ("+", "*"):
                                words += " ..."
                    else:
                        words = action.metavar or action.dest
                        if action.choices:
                            words += " {" + ",".join(map(str, action.choices)) + "}"
                    repeat = " (repeatable)" if isinstance(action, argparse._AppendAction) \
                        and "repeatable" not in (action.help or "") else ""
                    default = ""
                    if action.default not in (None, False, [], argparse.SUPPRESS) and action.nargs != 0:
                        default = _literal(repr(action.default))
                    rows.append([_literal(words), _text(_help(command, action)) + repeat, default])
                if rows:
                    lines += _list_table(["argument", "meaning", "default"], rows, "30 55 15")
                _parse(self, lines, section)
                out.append(section)
        return out


def _measured(file: str) -> Any:
    path = BENCHMARKS / file
    return json.loads(path.read_text())


def _select(value: Any, path: str, where: str) -> Any:
    """Walk `a/b/0/key=value&key2=value2/c` through a JSON value (a filter picks the one matching item)."""
    for segment in [s for s in path.split("/") if s]:
        if isinstance(value, list) and "=" in segment:
            tests = [t.split("=", 1) for t in segment.split("&")]
            found = [item for item in value if all(str(item.get(k)) == v for k, v in tests)]
            if len(found) != 1:
                raise ValueError(f"{where}: {segment!r} matches {len(found)} rows, not one")
            value = found[0]
        elif isinstance(value, list):
            value = value[int(segment)]
        else:
            if segment not in value:
                raise ValueError(f"{where}: no key {segment!r}; keys: {', '.join(value)}")
            value = value[segment]
    return value


def _format(value: Any, spec: str) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, list):
        return ", ".join(_format(v, spec) for v in value)
    if spec and isinstance(value, (int, float)):
        return format(value, spec)
    return str(value)


class MeasuredTable(SphinxDirective):
    """Rows of a benchmarks/*.json file as a table: the figures are the file's, never retyped."""

    required_arguments = 1
    has_content = True  # the columns, one `key | header | format` per line
    option_spec = {"rows": directives.unchanged_required, "where": directives.unchanged}

    def run(self):
        file = self.arguments[0]
        try:
            data = _measured(file)
            rows = _select(data, self.options["rows"], file)
            if "where" in self.options:
                tests = [t.split("=", 1) for t in self.options["where"].split("&")]
                rows = [r for r in rows if all(str(r.get(k)) == v for k, v in tests)]
            columns = []
            for line in [line for line in self.content if line.strip()]:
                key, header, *spec = [p.strip() for p in line.split("|")]
                columns.append((key, header, spec[0] if spec else ""))
            for key, _, _ in columns:  # a column no row has is a renamed key, not a gap
                if not any(isinstance(row, dict) and key in row for row in rows):
                    raise ValueError(f"no row has the key {key!r}")
            body = [[_text(_format(row.get(key), spec)) for key, _, spec in columns] for row in rows]
        except (OSError, ValueError, KeyError, IndexError, TypeError) as exc:
            _generated(self.env).add(self.env.docname)
            return [self.state.document.reporter.error(f"measured-table {file}: {exc}", line=self.lineno)]
        container = nodes.container()
        _parse(self, _list_table([_text(h) for _, h, _ in columns], body), container)
        return container.children


class MeasuredValue(SphinxRole):
    """`FILE#path|format`: one value of a benchmarks/*.json file."""

    def run(self):
        target, _, spec = self.text.partition("|")
        file, _, path = target.partition("#")
        _generated(self.env).add(self.env.docname)
        try:
            text = _format(_select(_measured(file.strip()), path.strip(), file), spec.strip())
        except (OSError, ValueError, KeyError, IndexError, TypeError) as exc:
            message = self.inliner.reporter.error(f"measured {self.text}: {exc}", line=self.lineno)
            return [self.inliner.problematic(self.rawtext, self.rawtext, message)], [message]
        return [nodes.Text(text)], []


def _docstring(app, what, name, obj, options, lines):
    """Docstrings are written in plain words with `code` spans (the package's convention, read in a
    terminal): make them valid reStructuredText without changing a word."""
    text, out, fenced = lines[:], [], False
    for line in text:
        stripped = line.strip()
        if stripped.startswith(("..", ":param", ":return", ":raises")):
            out.append(line)
            continue
        indent = line[: len(line) - len(line.lstrip())]
        out.append(indent + _text(stripped) if stripped else "")
    # an indented line right after a paragraph line is a continuation, not a block quote
    joined = []
    for line in out:
        if joined and joined[-1].strip() and line.startswith(" ") and not joined[-1].startswith(" ") \
                and not joined[-1].rstrip().endswith("::"):
            joined[-1] = joined[-1] + " " + line.strip()
        else:
            joined.append(line)
    lines[:] = joined


def _generated(env) -> set[str]:
    """Pages with generated content: always read again, since what they show lives outside them."""
    if not hasattr(env, "spacetime_generated"):
        env.spacetime_generated = set()
    return env.spacetime_generated


def _outdated(app, env, added, changed, removed):
    return sorted(_generated(env) - set(removed))


def _purge(app, env, docname):
    _generated(env).discard(docname)


def setup(app):
    app.connect("env-get-outdated", _outdated)
    app.connect("env-purge-doc", _purge)
    app.add_directive("spacetime-api", PublicApi)
    app.add_directive("spacetime-modules", ModuleTables)
    app.add_directive("argparse-cli", ArgparseCli)
    app.add_directive("spacetime-docstring", ModuleDocstring)
    app.add_directive("spacetime-transcriptions", TranscriptionTables)
    app.add_directive("spacetime-solver-options", SolverOptionTables)
    app.add_directive("measured-table", MeasuredTable)
    app.add_role("measured", MeasuredValue())
    app.connect("autodoc-process-docstring", _docstring)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
