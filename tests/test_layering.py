"""The layout's layering rule, checked over the import graph of the package's source (every import
statement, also those inside functions): the core never imports the applications, nothing imports
upwards, there are no import circles, and no module imports another module's private names.

The layers, lowest first (RANKS): a module may import its own layer and lower ones. The core is
model, nlp, transcriptions, problem and solvers (the issue's rule: it never imports walking,
studies, views, io or cli); io and views know only solutions and models (a walker reaches them
through its hooks); walking is an application on them; problem files sit above walking because a
file may name a walker; studies run many solves of problem files; cli is on top. The foundation
modules (errors, limits, the registry, ...) are below every layer. Imports under `if
TYPE_CHECKING:` are for annotations only and do not count.

This test found, when written, 21 upward imports, 6 private names across modules and 2 circles.
"""

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "spacetime"

FOUNDATION = {"errors", "limits", "progress", "registry", "motion_files", "tables", "external_loads", "_interrupts", "_lazy", "_paths", "_seed",
              "_files", "_bridge", "_deprecated", "__init__"}
# layer -> rank; a module may import modules of the same or a lower rank
RANKS = {"model": 1, "nlp": 1, "transcriptions": 2, "problem": 3, "solvers": 4, "io": 5, "views": 6,
         "walking": 7, "problem_files": 8, "studies": 9, "cli": 10}
CORE = {"model", "problem", "transcriptions", "nlp", "solvers"}
APPLICATIONS = {"walking", "problem_files", "studies", "views", "io", "cli"}


def module_name(path: pathlib.Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def runtime_nodes(tree: ast.AST):
    """Every node of a module except those under `if TYPE_CHECKING:` (imports for annotations only)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                stack.extend(child.orelse)
            else:
                stack.append(child)


def imports(path: pathlib.Path):
    """(imported module, imported names, line) for every import of a spacetime module in a file,
    also inside functions (an import there is a dependency all the same), not those for annotations."""
    tree = ast.parse(path.read_text(), str(path))
    for node in runtime_nodes(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "spacetime":
                    yield alias.name, [], node.lineno
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").split(".")[0] == "spacetime":
            yield node.module, [a.name for a in node.names], node.lineno


def layer(module: str) -> str | None:
    parts = module.split(".")
    if len(parts) < 2 or parts[1] in FOUNDATION or parts[1] not in RANKS:
        return None
    return parts[1]


FILES = sorted(PACKAGE.rglob("*.py"))


def test_the_package_has_the_layout():
    layers = {path.relative_to(PACKAGE).parts[0] for path in FILES if len(path.relative_to(PACKAGE).parts) > 1}
    assert layers == set(RANKS), layers ^ set(RANKS)
    flat = {path.stem for path in FILES if path.parent == PACKAGE}
    assert flat <= FOUNDATION, f"modules outside the layers: {sorted(flat - FOUNDATION)}"


def test_no_module_imports_a_higher_layer():
    wrong = []
    for path in FILES:
        here = layer(module_name(path))
        if here is None:
            continue
        for target, _, line in imports(path):
            there = layer(target)
            if there is not None and RANKS[there] > RANKS[here]:
                wrong.append(f"{path.relative_to(PACKAGE)}:{line} ({here}) imports {target} ({there})")
    assert not wrong, "\n".join(wrong)


def test_the_core_never_imports_an_application():
    wrong = [f"{path.relative_to(PACKAGE)}:{line} imports {target}"
             for path in FILES if layer(module_name(path)) in CORE
             for target, _, line in imports(path) if layer(target) in APPLICATIONS]
    assert not wrong, "\n".join(wrong)


def test_no_private_names_across_modules():
    wrong = []
    for path in FILES:
        for target, names, line in imports(path):
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            leaf = target.split(".")[-1]
            if leaf.startswith("_") and target.split(".")[1] not in FOUNDATION:
                private.append(target)
            if private and target != "spacetime":  # `from spacetime import _interrupts` is a foundation module
                wrong.append(f"{path.relative_to(PACKAGE)}:{line} imports {', '.join(private)} from {target}")
    assert not wrong, "\n".join(wrong)


def test_no_import_circles():
    graph: dict[str, set[str]] = {}
    known = {module_name(path) for path in FILES}
    for path in FILES:
        here = module_name(path)
        for target, names, _ in imports(path):
            graph.setdefault(here, set())
            candidates = [f"{target}.{n}" for n in names if f"{target}.{n}" in known] or [target]
            graph[here].update(c for c in candidates if c in known and c != here and not c == "spacetime")
    # Tarjan's strongly connected components: a component of more than one module is a circle
    index, low, stack, on, circles, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not circles, circles
