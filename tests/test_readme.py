"""The README and the documentation say what the code does: their commands are the ones CI runs, and
every Python example in them runs, as written, from a folder outside the source tree."""

import pathlib
import re
import warnings

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"
README_LINES = 150  # issue 16: the README is a front page; the rest lives in docs/
SLOW = "<!-- docs-test: slow -->"  # a page whose examples take more than a few seconds
# fences of code that is not run: shell sessions, output, file formats
NOT_RUN = {"bash", "console", "text", "toml", "json", "ini", ""}
FENCE = re.compile(r"^(`{3,})([^`\n]*)\n(.*?)^\1[ \t]*$", re.S | re.M)


def pages() -> list[pathlib.Path]:
    return [README, *sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)]


def fences(page: pathlib.Path) -> list[tuple[int, str, str]]:
    """(line, language, code) of every fenced block of a page, in order."""
    text = page.read_text(encoding="utf-8")
    return [(text.count("\n", 0, m.start(3)) + 1, m.group(2).strip(), m.group(3)) for m in FENCE.finditer(text)]


def python_blocks(page: pathlib.Path) -> list[tuple[int, str]]:
    return [(line, code) for line, language, code in fences(page) if language == "python"]


def bash_blocks(section: str) -> list[str]:
    readme = README.read_text()
    body = readme.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```bash\n(.*?)\n```", body, re.S)


def test_ci_runs_the_readme_test_command():
    (command,) = bash_blocks("Tests")
    assert command in (ROOT / ".ci" / "run").read_text().splitlines()


def test_the_readme_is_a_front_page():
    """At most 150 lines: what spacetime is, how to install it and run the main job, the tests, and
    links to the documentation, whose pages must exist."""
    text = README.read_text()
    assert len(text.splitlines()) <= README_LINES
    links = re.findall(r"\]\((docs/[^)#]+)(?:#[^)]*)?\)", text)
    assert len(links) >= 10
    for link in links:
        assert (ROOT / link).is_file(), link


def _page_id(page: pathlib.Path) -> str:
    return str(page.relative_to(ROOT))


def _page_params():
    params = []
    for page in pages():
        if python_blocks(page):
            marks = [pytest.mark.slow] if SLOW in page.read_text() else []
            params.append(pytest.param(page, marks=marks, id=_page_id(page)))
    return params


def test_the_examples_are_found():
    """The collector sees the pages' examples (a renamed folder or fence would silently run none)."""
    ids = {p.id for p in _page_params()}
    assert {"README.md", "docs/guide/problems.md", "docs/walking.md"} <= ids
    assert sum(len(python_blocks(p)) for p in pages()) >= 10


@pytest.mark.parametrize("page", pages(), ids=_page_id)
def test_every_code_fence_says_whether_it_runs(page):
    """A Python example is fenced ```python, and then it runs; everything else is marked as what it is
    (```bash, ```text, ```toml, ...) or is a documentation directive, so no example is skipped by a
    fence spelled ```py or left without a language."""
    for line, language, _ in fences(page):
        assert language == "python" or language in NOT_RUN - {""} or language.startswith("{"), \
            f"{_page_id(page)}:{line}: fence language {language!r}"


@pytest.mark.parametrize("page", pages(), ids=_page_id)
def test_examples_use_the_public_names_only(page):
    """Examples reach spacetime as a user does, `import spacetime as st` and `st.Name` (or a public
    namespace's `st.namespace.Name`), never by a module path, which may change."""
    import spacetime as st

    namespaces = set(getattr(st, "NAMESPACES", ()))  # `st.walking.Walker`, where the package has them
    for line, code in python_blocks(page):
        assert not re.search(r"\b(from|import)\s+spacetime\.", code), f"{_page_id(page)}:{line}"
        for path in re.findall(r"\b(?:st|spacetime)\.([a-z_]+)\.", code):
            assert path in namespaces, f"{_page_id(page)}:{line}: st.{path}. is a module path"
        assert not re.search(r"[\"'](\.\./)*(models|problems)/", code), \
            f"{_page_id(page)}:{line}: a path into the source tree; use a shipped name or a generator"


@pytest.mark.parametrize("page", _page_params())
def test_page_examples_run_as_written(page, tmp_path, monkeypatch):
    """Every ```python block of a page runs, in order, in one namespace per page, from an empty folder
    outside the source tree (so that an example reaches models and problems as an installed
    package's user would)."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace = {"__name__": "docs_example"}
    with warnings.catch_warnings():
        # the documentation teaches the current names: one spacetime keeps for a release, with a
        # DeprecationWarning, fails here
        warnings.filterwarnings("error", message=r".*\bspacetime\b.*\bdeprecated\b", category=DeprecationWarning)
        for line, code in python_blocks(page):
            source = "\n" * (line - 1) + code  # tracebacks point at the page's own lines
            exec(compile(source, str(page), "exec"), namespace)


@pytest.mark.parametrize("name, generator", [("compass_walker", "compass_walker_urdf"),
                                             ("five_link_biped", "five_link_biped_urdf"),
                                             ("jumper", "jumper_urdf"), ("lifter", "lifter_urdf")])
def test_the_examples_generators_write_the_shipped_models(name, generator):
    """The examples load a model from its generator's text where a user has no checkout; the pages
    say that this is the shipped URDF, so it must be, byte for byte."""
    import spacetime as st

    assert getattr(st, generator)() == (ROOT / "models" / f"{name}.urdf").read_text(encoding="utf-8")
