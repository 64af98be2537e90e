"""Shared fixtures: models are built once per session, since their symbolic functions cost seconds."""

import importlib
import os
import pathlib
import signal
import sys

import pytest

import spacetime as st

MODELS = pathlib.Path(__file__).resolve().parent.parent / "models"
EXAMPLES = pathlib.Path(__file__).resolve().parent.parent / "examples"  # outside the package: not in a wheel

# Python processes the tests start (solves killed mid-way, Dask schedulers and workers, meshcat
# servers) import the spacetime under test, not the source folder they happen to start in: the
# source has no compiled bridge in CI, and `python -c`/`-m` would put the working folder first.
os.environ["PYTHONSAFEPATH"] = "1"

# A suite started in the background by a non-interactive shell (`.ci/run &`) runs with SIGINT
# ignored, and processes it starts inherit that: the Ctrl-C tests would then see no Ctrl-C at all.
# A handler here is reset to the default in every child that Python or a shell starts.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
PACKAGE_PARENT = str(pathlib.Path(st.__file__).resolve().parent.parent)


def import_example(folder: str, module: str):
    """A module of examples/<folder>, imported as a user would: with that folder on sys.path."""
    path = str(EXAMPLES / folder)
    if path not in sys.path:
        sys.path.insert(0, path)
    return importlib.import_module(module)


def subprocess_environment(**extra: str) -> dict[str, str]:
    """The environment for a Python subprocess that must import the spacetime under test."""
    path = os.pathsep.join(p for p in (PACKAGE_PARENT, os.environ.get("PYTHONPATH")) if p)
    return {**os.environ, "PYTHONPATH": path, **extra}


@pytest.fixture(scope="session")
def compass_walker() -> st.Model:
    return st.Model.from_urdf(MODELS / "compass_walker.urdf", root="revolute-y")


# Filled by tests/test_fuzz_urdf.py; printed at the end of the run so the count of cases shows in CI.
FUZZ_COUNTS = {"tried": 0, "refused": 0, "loaded": 0, "reasons": set()}
# Filled by tests/test_fuzz_problem_files.py and tests/test_fuzz_cli.py: fuzzer name -> counts
# (tried, accepted, refused, bad-message, traceback, hang, crash, files), printed the same way.
FUZZ_REPORTS: dict[str, dict[str, int]] = {}


def pytest_terminal_summary(terminalreporter):
    if FUZZ_COUNTS["tried"]:
        terminalreporter.write_line(
            f"URDF fuzz: {FUZZ_COUNTS['tried']} mutated files tried, {FUZZ_COUNTS['refused']} refused with "
            f"ModelError ({len(FUZZ_COUNTS['reasons'])} distinct messages), {FUZZ_COUNTS['loaded']} loaded "
            f"and evaluated")
    for name, counts in FUZZ_REPORTS.items():
        terminalreporter.write_line(f"{name} fuzz: " + ", ".join(f"{counts[key]} {key}" for key in counts))


@pytest.fixture(scope="session")
def walker() -> st.walking.Walker:
    """The seed's compass walker on its 0.0525 rad slope."""
    return st.walking.Walker.compass(slope=0.0525)


@pytest.fixture(scope="session")
def passive(walker) -> st.walking.LimitCycle:
    """The simulator's passive limit cycle on that slope (T = 0.7344606 s), the reference gait."""
    return st.walking.find_limit_cycle(walker, [-0.27, 0.54], [1.09, -0.72])


@pytest.fixture(scope="session")
def small_walk(walker):
    """transcription -> the periodic downhill walk with the fewest modules that pin the gait down."""
    def build(transcription) -> st.Problem:
        return st.Problem(system=walker, transcription=transcription, name="walk",
                          constraints=[st.constraints.Duration(0.1, 1.0), st.constraints.Periodicity("heel_strike"), st.walking.HeelStrike(),
                                       st.walking.SwingFootClearance()],
                          objectives=[st.objectives.TorqueSquared()])
    return build
