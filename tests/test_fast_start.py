"""A fast start: `import spacetime` and `spacetime --help` import none of the heavy stack, and every public
name still resolves (issue 17, item 4).

These are facts about which modules a fresh interpreter has loaded (`sys.modules`), checked in a subprocess
so that the modules this test session has already imported do not hide an eager import. The times they
buy are measured by `python -m benchmarks import_time`, never asserted here.
"""

import importlib
import math
import json
import subprocess
import sys

import pytest

import spacetime as st
from conftest import subprocess_environment

# What `import spacetime` imported when the package imported every module at its top (1.8 s, of which
# yourdfpy/trimesh 1.3 s; benchmarks/import_time.py measures each).
HEAVY = ("numpy", "scipy", "casadi", "pinocchio", "yourdfpy", "trimesh", "networkx", "matplotlib", "meshcat",
         "dask", "distributed", "h5py")
# what a solve needs, besides the heavy numerical core
SOLVE_NEEDS = ("numpy", "casadi", "pinocchio")


def loaded_after(code: str) -> list[str]:
    """The top-level packages of HEAVY that a fresh interpreter has imported after running `code`."""
    probe = (f"{code}\nimport json, sys\n"
             f"print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}} & set({list(HEAVY)!r}))))")
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120,
                         env=subprocess_environment())
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout.splitlines()[-1])


def test_import_spacetime_imports_none_of_the_heavy_stack():
    assert loaded_after("import spacetime") == []


def test_help_builds_the_parser_without_the_heavy_stack():
    # the parser's defaults (the seed paper's run) come from spacetime._seed, not from the simulator
    code = ("import contextlib, io\nfrom spacetime.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    for argv in (['--help'], ['solve', '--help'], ['simulate', '--help'], ['sweep', '--help']):\n"
            "        try:\n            main(argv)\n        except SystemExit:\n            pass\n")
    assert loaded_after(code) == []


def test_the_solve_stack_imports_only_numpy_casadi_and_pinocchio():
    # yourdfpy/trimesh (URDF writing), SciPy (simulation, splines), matplotlib, meshcat and Dask are
    # imported by the functions that use them
    assert loaded_after("import spacetime.problem_files.loader, spacetime.solvers.multistart, spacetime.io.results, spacetime.cli.commands") \
        == sorted(SOLVE_NEEDS)


def test_writing_a_urdf_still_imports_yourdfpy_when_used():
    # the lazy module is the real one once used: a generated URDF is what yourdfpy writes
    code = "import spacetime as st\ntext = st.model.compass_walker_urdf()\nassert '<robot' in text"
    assert "yourdfpy" in loaded_after(code)


def test_every_public_name_resolves_to_the_object_its_module_defines():
    # the top level and every namespace (spacetime.walking, ...): each name of its __all__ is the
    # object of the module that defines it, and `from ... import name` gives the same object
    code = ("import importlib, spacetime as st\n"
            "spaces = [st] + [importlib.import_module(m) for m in set(st.NAMESPACES.values())]\n"
            "for space in spaces:\n"
            "    table = getattr(space, '_PUBLIC', None)\n"
            "    if table is None:\n"
            "        continue\n"
            "    for module, names in table.items():\n"
            "        for name in names:\n"
            "            assert getattr(space, name) is getattr(importlib.import_module(module), name), name\n"
            "            exec(f'from {space.__name__} import {name}')\n"
            "    assert set(space.__all__) <= set(dir(space)), space\n"
            "for name in st.ERRORS:\n"
            "    assert getattr(st, name) is getattr(importlib.import_module('spacetime.errors'), name)\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env=subprocess_environment())
    assert run.returncode == 0, run.stderr
    assert len(st.__all__) == len(set(st.__all__))


def test_solve_stays_the_function_after_a_module_of_that_name_is_imported():
    # 0.1's module path `spacetime.solve` (kept for one release) binds the package's attribute `solve`
    # when imported: the public function must stay what `spacetime.solve` is
    code = ("import warnings\nwarnings.simplefilter('ignore', DeprecationWarning)\n"
            "import spacetime.solve\nimport spacetime.solvers.single_phase\nimport spacetime as st\n"
            "import sys\nassert st.solve is sys.modules['spacetime.solvers.single_phase'].solve, st.solve\n"
            "from spacetime import solve\nassert callable(solve)\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env=subprocess_environment())
    assert run.returncode == 0, run.stderr


def test_submodules_are_attributes_and_unknown_names_are_attribute_errors():
    # `st.walking.walker.STANDARD_GRAVITY` worked when every module was imported eagerly; it still does
    assert st.walking.walker.STANDARD_GRAVITY == importlib.import_module("spacetime.walking.walker").STANDARD_GRAVITY
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        st.no_such_name  # noqa: B018
    assert not hasattr(st, "__no_such_dunder__")


def test_the_parsers_seed_defaults_are_the_simulators_seed_state():
    # the parser reads the seed paper's state as plain degrees (spacetime._seed); the simulator's
    # seed_initial_state is the same state in rad, rad/s in its own coordinates (stance, hip = swing - stance)
    from spacetime.cli.commands import build_parser
    from spacetime.walking.simulate import SEED_STEPS, seed_initial_state

    args = build_parser().parse_args(["simulate", "passive-walker"])
    q, v = seed_initial_state()
    stance, swing = math.radians(args.stance_deg), math.radians(args.swing_deg)
    stance_rate, swing_rate = math.radians(args.stance_rate_deg_per_s), math.radians(args.swing_rate_deg_per_s)
    assert [stance, swing - stance] == pytest.approx(q, abs=1e-15)  # the same floats, up to one rounding
    assert [stance_rate, swing_rate - stance_rate] == pytest.approx(v, abs=1e-15)
    assert args.steps == SEED_STEPS == 100
