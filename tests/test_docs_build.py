"""The documentation builds with warnings as errors: every page is in the table of contents, every
link and cross-reference resolves, every docstring of the public API is valid reStructuredText, and
the generated reference pages (API, problem-file modules, command line) and the measured tables
(benchmarks/*.json) find what they read."""

import importlib.util
import importlib
import os
import pathlib
import subprocess
import sys

import pytest

from conftest import subprocess_environment

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _sphinx_or_skip() -> None:
    if importlib.util.find_spec("sphinx") is None or importlib.util.find_spec("myst_parser") is None:
        if os.environ.get("CI"):
            pytest.fail("Sphinx and myst-parser are not installed; CI installs them with the test extra")
        pytest.skip("Sphinx or myst-parser not installed (pip install '.[docs]')")


@pytest.mark.slow
def test_the_documentation_builds_without_warnings(tmp_path):
    _sphinx_or_skip()
    out = tmp_path / "html"
    result = subprocess.run(
        [sys.executable, "-P", "-m", "sphinx", "-W", "--keep-going", "-q", "-E", "-b", "html",
         str(ROOT / "docs"), str(out), "-d", str(tmp_path / "doctrees")],
        cwd=tmp_path, env=subprocess_environment(MPLBACKEND="Agg"), capture_output=True, text=True,
        timeout=600)
    assert result.returncode == 0, result.stderr[-4000:]
    assert not result.stderr.strip(), result.stderr[-4000:]  # -q leaves only warnings and errors
    api = (out / "reference" / "api.html").read_text(encoding="utf-8")
    import spacetime as st

    missing = [name for name in st.__all__ if name not in st.NAMESPACES and f'id="spacetime.{name}"' not in api]
    assert not missing, f"public names without an API entry: {missing}"
    # each namespace has its section, and each name a namespace package exports has its entry (the
    # names also at the top level are documented there once)
    sections = [space for space in st.NAMESPACES
                if f'id="reference-api-api-namespace-{space.replace("_", "-")}"' not in api]
    assert not sections, f"namespaces without an API section: {sections}"
    entries = []
    for space, path in st.NAMESPACES.items():
        namespace = importlib.import_module(path)
        if hasattr(namespace, "_PUBLIC"):  # a namespace package (constraints and objectives: modules, listed whole)
            entries += [f"{space}.{name}" for name in namespace.__all__
                        if name not in st.__all__ and f'id="{path}.{name}"' not in api]
    assert not entries, f"namespace names without an API entry: {entries}"
    cli = (out / "reference" / "cli.html").read_text(encoding="utf-8")
    for command in ("solve", "simulate", "sweep", "search", "bifurcation", "report", "view"):
        assert f"spacetime {command}" in cli
    modules = (out / "reference" / "problem-files.html").read_text(encoding="utf-8")
    for module in ("joint_range", "torque_squared", "heel_strike", "mechanical_work"):
        assert f'id="reference-problem-files-module-{module.replace("_", "-")}"' in modules, module
