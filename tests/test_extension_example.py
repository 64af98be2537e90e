"""examples/extension: an installable package outside spacetime with one constraint
(joint_displacement), one objective (jerk_squared) and one transcription (backward-euler), used by
the problem file examples/extension/problem.toml; run as a user would, from a folder outside the
source tree, with the example on PYTHONPATH (not pip-installed into the test environment).
"""

import math
import os
import subprocess
import sys
import tomllib

import numpy as np
import pytest
import scipy.special

import spacetime as st
from conftest import EXAMPLES, subprocess_environment
from spacetime.problem.modules import REGISTRY
from spacetime.transcriptions import TRANSCRIPTIONS

EXTENSION = EXAMPLES / "extension"
G = 9.81


@pytest.fixture
def example():
    """The example package, imported with its folder on sys.path; the names it registers on
    import are taken out of the registries afterwards, so that other tests see the built-ins only."""
    from conftest import import_example

    modules, transcriptions = dict(REGISTRY), dict(TRANSCRIPTIONS)
    yield import_example("extension", "spacetime_example")
    for registry, before in ((REGISTRY, modules), (TRANSCRIPTIONS, transcriptions)):
        registry.clear()
        registry.update(before)


def test_the_transcription_is_short():
    """The issue's bound: a new transcription is at most 40 lines outside the package."""
    lines = (EXTENSION / "spacetime_example" / "backward_euler.py").read_text().splitlines()
    assert len(lines) <= 40


PENDULUM_LENGTH, PENDULUM_MASS, PENDULUM_INERTIA = 1.0, 1.0, 1e-3  # m, kg, kg m^2 about the bob's centre
PENDULUM = f"""<?xml version="1.0"?>
<robot name="pendulum"><link name="base"/>
  <link name="bob"><inertial><origin xyz="0 0 {-PENDULUM_LENGTH}"/><mass value="{PENDULUM_MASS}"/>
    <inertia ixx="{PENDULUM_INERTIA}" ixy="0" ixz="0" iyy="{PENDULUM_INERTIA}" iyz="0" izz="{PENDULUM_INERTIA}"/>
  </inertial></link>
  <joint name="pivot" type="revolute"><parent link="base"/><child link="bob"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="100"/></joint>
</robot>"""


def pendulum_angle(theta0: float, t: np.ndarray) -> np.ndarray:
    """The pendulum released from rest at theta0, in closed form (Jacobi's elliptic sine):
    theta(t) = 2 arcsin(k sn(K(k) - omega t, k)), k = sin(theta0 / 2), omega^2 = m g L / I_pivot."""
    omega = math.sqrt(PENDULUM_MASS * G * PENDULUM_LENGTH / (PENDULUM_MASS * PENDULUM_LENGTH**2 + PENDULUM_INERTIA))
    k = math.sin(theta0 / 2)
    sn = scipy.special.ellipj(scipy.special.ellipk(k**2) - omega * t, k**2)[0]
    return 2 * np.arcsin(k * sn)


def pendulum_errors(scheme, node_counts, theta0=1.0, duration=1.0):
    """The largest |theta - closed form| over the nodes of the unactuated pendulum's swing from rest
    at theta0 (rad) for duration (s), transcribed by scheme(nodes) for each node count."""
    model = st.Model.from_urdf(PENDULUM, root="fixed")
    errors = []
    for n in node_counts:
        problem = st.Problem(model=model, transcription=scheme(n), actuated=[], name="pendulum",
                             constraints=[st.constraints.FixedState("initial", q=[theta0], v=[0.0]),
                                          st.constraints.Duration(duration, duration)],
                             objectives=[st.objectives.TorqueSquared()])
        guess = st.problem.linear_configuration_guess(problem, [theta0], [theta0], duration)
        solution = st.solve(problem, guess, progress=False, check_discretisation=False)
        assert solution.success, solution.status
        errors.append(np.abs(solution.q[:, 0] - pendulum_angle(theta0, solution.t)).max())
    return np.array(errors)


def test_backward_euler_is_first_order_against_the_pendulum_s_closed_form(example):
    """The unactuated pendulum swinging from rest at 1 rad (far from the linear regime) for 1 s,
    against its closed form: halving the step halves backward Euler's error (first order: the
    ratio tends to 2 from below, 1.96 and 1.98 measured at 40 -> 80 -> 160 intervals, as the
    O(h^2) term fades). The same harness on the trapezoidal rule gives 4 (second order), so it
    tells the orders apart."""
    errors = pendulum_errors(example.BackwardEuler, (41, 81, 161))
    np.testing.assert_array_less(errors, 0.11)  # 0.10 rad at 40 intervals: the first-order error is large
    ratios = errors[:-1] / errors[1:]
    assert np.all((1.9 < ratios) & (ratios < 2.05)), ratios
    trapezoidal = pendulum_errors(st.transcriptions.Trapezoidal, (41, 81))
    assert 3.9 < trapezoidal[0] / trapezoidal[1] < 4.1


def test_the_example_s_modules_refuse_bad_input(example):
    with pytest.raises(st.ProblemError, match=r"^joint_displacement: give the joint$"):
        example.JointDisplacement()
    with pytest.raises(st.ProblemError, match=r"^jerk_squared: weight must be a non-negative number, got -1.0$"):
        example.JerkSquared(weight=-1.0)
    with pytest.raises(st.ProblemError, match=r"^backward-euler: nodes must be an integer >= 2, got 1$"):
        example.BackwardEuler(1)


def minimum_jerk(t, distance, duration):
    """Flash & Hogan's minimum-jerk move from rest to rest: x = D (10 s^3 - 15 s^4 + 6 s^5), s = t / T."""
    s = t / duration
    return distance * (10 * s**3 - 15 * s**4 + 6 * s**5)


def test_the_problem_file_solves_from_the_command_line(tmp_path):
    """`spacetime solve examples/extension/problem.toml --allow-module spacetime_example`, in a
    fresh process started outside the source tree, with the example on PYTHONPATH: the cart's
    motion is Flash & Hogan's quintic and the cost 720 D^2 / T^5 = 64.8 m^2 s^-5, within the
    first-order error of backward Euler at 100 intervals (measured 5.6e-3 m and 0.05 %), and the
    peak force is m times the quintic's peak acceleration, 10 sqrt(3) D / (3 T^2) = 1.73 N."""
    out = tmp_path / "slider"
    environment = subprocess_environment()
    environment["PYTHONPATH"] += os.pathsep + str(EXTENSION)
    command = [sys.executable, "-m", "spacetime.cli", "solve", str(EXTENSION / "problem.toml"), "--allow-module",
               "spacetime_example", "--out", str(out), "--quiet", "--no-report"]
    run = subprocess.run(command, capture_output=True, text=True, timeout=300, env=environment, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    results = st.load_results(out)
    assert results["success"] and results["nodes"] == 101
    assert results["problem_file"]["transcription"]["name"] == "spacetime_example:BackwardEuler"
    assert [c["module"] for c in results["problem_file"]["constraints"]][2] == "spacetime_example:JointDisplacement"
    np.testing.assert_allclose(results.q[:, 0], minimum_jerk(results.t, 0.3, 1.0), atol=1e-2)
    assert results["objective"] == pytest.approx(720 * 0.3**2, rel=2e-3)
    assert np.abs(results.tau).max() == pytest.approx(10 * math.sqrt(3) * 0.3 / 3, rel=2e-2)

    refused = subprocess.run(command[:5] + ["--out", str(tmp_path / "refused")], capture_output=True, text=True,
                             timeout=300, env=environment, cwd=tmp_path)
    assert refused.returncode == 2 and refused.stderr.count("\n") == 1
    assert "transcription.name: transcription 'spacetime_example:BackwardEuler' would import 'spacetime_example'" \
        in refused.stderr


def test_the_entry_points_give_the_short_names(tmp_path):
    """Installed, the package's entry points (read here from its pyproject.toml into a .dist-info
    folder, as pip would write them) make "backward-euler", "joint_displacement" and
    "jerk_squared" usable in a problem file without --allow-module, and nothing of the package is
    imported until a file names it; the result is the one "package.module:Class" gives."""
    project = tomllib.loads((EXTENSION / "pyproject.toml").read_text())
    points = project["project"]["entry-points"]
    assert set(points) == {"spacetime.modules", "spacetime.transcriptions"}
    info = tmp_path / "site" / "spacetime_example-0.1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: spacetime-example\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text("".join(
        f"[{group}]\n" + "".join(f"{name} = {value}\n" for name, value in names.items()) for group, names in points.items()))
    text = (EXTENSION / "problem.toml").read_text()
    short = (text.replace('"spacetime_example:BackwardEuler"', '"backward-euler"')
             .replace('"spacetime_example:JointDisplacement"', '"joint_displacement"')
             .replace('"spacetime_example:JerkSquared"', '"jerk_squared"'))
    assert short.count("spacetime_example:") == text.count("spacetime_example:") - 3
    path = EXTENSION / "problem.toml"
    code = ("import sys, spacetime as st\n"
            "from spacetime.transcriptions.registry import REGISTRY\n"
            "assert 'backward-euler' in REGISTRY.names() and 'spacetime_example' not in sys.modules\n"
            f"loaded = st.load_problem({str(tmp_path / 'short.toml')!r}, check=False)\n"
            "assert 'spacetime_example' in sys.modules\n"
            f"full = st.load_problem({str(path)!r}, check=False)\n"
            "print(type(loaded.problem.transcription).__name__, type(loaded.problem.constraints[2]).__name__,\n"
            "      type(loaded.problem.objectives[0]).__name__, loaded.problem.transcription == full.problem.transcription,\n"
            "      loaded.problem.constraints == full.problem.constraints)\n")
    (tmp_path / "short.toml").write_text(short.replace('urdf = "slider.urdf"', f'urdf = "{EXTENSION / "slider.urdf"}"'))
    environment = subprocess_environment()
    environment["PYTHONPATH"] += os.pathsep + os.pathsep.join([str(tmp_path / "site"), str(EXTENSION)])
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=environment,
                         cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["BackwardEuler", "JointDisplacement", "JerkSquared", "True", "True"]
