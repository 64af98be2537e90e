"""Sphinx configuration of spacetime's documentation.

Build (warnings are errors): sphinx-build -W --keep-going -b html docs docs/_build/html
The reference pages (API, problem-file modules, command line) and the measured figures are
generated at build time by docs/_ext/spacetime_docs.py from the package and benchmarks/*.json.
"""

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent / "_ext"))

project = "spacetime"
author = "the spacetime authors"
copyright = "the spacetime authors, BSD-3-Clause"

extensions = ["myst_parser", "sphinx.ext.autodoc", "spacetime_docs"]
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build", "_ext", "Thumbs.db", ".DS_Store"]
myst_enable_extensions = ["colon_fence", "deflist"]
myst_heading_anchors = 3
html_theme = "furo"
html_title = "spacetime"
smartquotes = False
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_default_options = {"undoc-members": False}
