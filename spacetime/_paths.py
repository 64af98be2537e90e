"""Where the package is: its folder (with the shipped `problems/` and `models/` in a wheel) and
the folder above it (a source checkout, whose `problems/`, `models/` and `pyproject.toml` sit there)."""

import pathlib

PACKAGE_FOLDER = pathlib.Path(__file__).resolve().parent
CHECKOUT_FOLDER = PACKAGE_FOLDER.parent  # the folder on sys.path that holds the package


def data_folder() -> pathlib.Path:
    """The folder holding the shipped problems/ and models/: the installed package (a wheel copies
    them in), or a source checkout's project folder."""
    for folder in (PACKAGE_FOLDER, CHECKOUT_FOLDER):
        if (folder / "problems").is_dir():
            return folder
    return PACKAGE_FOLDER


def models_folder() -> pathlib.Path:
    """The folder of the shipped models (URDF files, and OpenSim models under opensim/)."""
    return data_folder() / "models"
