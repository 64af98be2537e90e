"""Where the package is: its folder (with the shipped `problems/` and `models/` in a wheel) and
the folder above it (a source checkout, whose `problems/`, `models/` and `pyproject.toml` sit there)."""

import pathlib

PACKAGE_FOLDER = pathlib.Path(__file__).resolve().parent
CHECKOUT_FOLDER = PACKAGE_FOLDER.parent  # the folder on sys.path that holds the package
