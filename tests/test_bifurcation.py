"""The bifurcation diagram of the passive compass walker against slope.

Independent checks: the slope where the period-one gait's Floquet multiplier crosses -1 (Newton
shooting and finite differences of the step-to-step map) is where the simulator's own long runs
switch from period one to period two; period four follows at a steeper slope; the optimizer's
zero-torque one-step gait is the period-one gait even where it is unstable (it agrees with the
simulator's unstable branch, not with the period-two gait the simulator settles in).
"""

import csv
import math

import numpy as np
import pytest

from spacetime.studies.bifurcation import (attractor, bifurcation_diagram, period_doubling_slope, period_one_branch,
                                   period_order)
from spacetime.cli import main
from spacetime.model.generators.compass_walker import CompassWalkerParameters
from spacetime.errors import ProblemError, SolverError
from spacetime.walking.limit_cycle import poincare_jacobian, poincare_map
from spacetime.walking.simulate import simulate
from spacetime.walking.walker import Walker
from test_limit_cycle import GARCIA_LONG, from_garcia, garcia_step

DEG = math.pi / 180
# No published onset slope is asserted: Goswami, Thuilot & Espiau (1998, IJRR 17(12)) describe the
# cascade for this walker, but their figure could not be retrieved here. The checks below are
# internal to the physics (multipliers against the simulator's own long runs).


def test_period_order_of_known_sequences():
    constant = np.ones((32, 4))
    two = np.array([[1.0], [2.0]] * 16)
    four = np.array([[1.0], [2.0], [3.0], [2.5]] * 8)
    rng = np.random.default_rng(0)
    assert period_order(constant) == 1 and period_order(two) == 2 and period_order(four) == 4
    assert period_order(rng.normal(size=(32, 4))) is None
    assert period_order(two + 1e-8 * rng.normal(size=two.shape)) == 2  # below the 1e-6 tolerance


@pytest.fixture(scope="module")
def doubling():
    return period_doubling_slope(4.0 * DEG, 4.6 * DEG)


@pytest.mark.slow
def test_the_flip_slope_is_where_the_simulator_starts_to_alternate(doubling):
    multipliers = doubling.floquet_multipliers
    smallest = min(z.real for z in multipliers if abs(z.imag) < 1e-9)
    # bisection to 1e-6 rad in slope, where the multiplier moves ~60 per rad: 1e-4, plus the
    # finite-difference Jacobian's ~1e-6
    assert smallest == pytest.approx(-1.0, abs=1e-3)
    below, above = period_one_branch([doubling.slope - 0.1 * DEG, doubling.slope + 0.1 * DEG],
                                     start=(doubling.q, doubling.v))
    assert below.stable and not above.stable
    settled_below = attractor(below.slope, below.q + 1e-4, below.v, transient=400)
    settled_above = attractor(above.slope, above.q + 1e-4, above.v, transient=400)
    assert settled_below.order == 1 and settled_above.order == 2
    # the period-two gait straddles the (unstable) period-one gait it was born from
    short, long = sorted(set(np.round(settled_above.periods, 9)))
    assert short < above.period < long


@pytest.mark.slow
def test_period_four_past_the_second_doubling():
    (point,) = period_one_branch([4.0 * DEG])
    (steeper,) = period_one_branch([5.0 * DEG], start=(point.q, point.v))
    settled = attractor(steeper.slope, steeper.q + 1e-4, steeper.v)
    assert settled.order == 4 and len(set(np.round(settled.periods, 9))) == 4


@pytest.mark.slow
def test_the_command_draws_the_diagram_and_the_optimizer_finds_the_unstable_gait(tmp_path, capsys):
    out = tmp_path / "diagram"
    code = main(["bifurcation", "--slopes-deg", "4.0,4.7", "--nodes", "30", "--serial", "--transient", "300",
                 "--out", str(out)])
    stdout = capsys.readouterr().out
    assert code == 0 and "period doubling (Floquet multiplier -1) at 4.3" in stdout
    assert (out / "bifurcation.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with (out / "bifurcation.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    at = [r for r in rows if abs(float(r["slope_deg"]) - 4.7) < 1e-9]
    branch = [float(r["period_s"]) for r in at if r["source"] == "simulator period-one branch"]
    alternating = sorted(float(r["period_s"]) for r in at if r["source"] == "simulator attractor")
    optimized = [float(r["period_s"]) for r in at if r["source"].startswith("optimizer")]
    assert len(branch) == 1 and len(alternating) == 2 and len(optimized) == 1
    # 30 nodes: the period is within ~2e-3 s of the continuous gait (tests/test_sweep.py)
    assert optimized[0] == pytest.approx(branch[0], abs=2e-3)
    assert min(abs(optimized[0] - p) for p in alternating) > 0.02


# --- the period-one branch on both sides of the period doubling, close to it ---------------------
CLOSE = (4.38 * DEG, 4.40 * DEG)  # 0.01 deg either side of the flip at 4.391 deg


@pytest.fixture(scope="module")
def close_branch():
    """4.38 and 4.40 deg, continued from 4.0 deg: the seed's forward run falls at both (the
    multiplier near -1 lets its alternation grow), so each slope restarted from it found nothing."""
    return period_one_branch([4.0 * DEG, *CLOSE])[1:]


@pytest.mark.slow
def test_the_command_gives_the_period_one_gait_on_both_sides_of_a_close_period_doubling(tmp_path, capsys):
    """Slopes 0.01 deg either side of the flip: the command once failed with 'no period-one gait'
    (the bisection restarted from the seed's start at 4.38 deg, whose forward run falls)."""
    out = tmp_path / "close"
    code = main(["bifurcation", "--slopes-deg", "4.0,4.38,4.40", "--no-optimizer", "--serial", "--transient", "20",
                 "--recorded", "4", "--out", str(out)])
    assert code == 0 and "period doubling (Floquet multiplier -1) at 4.39" in capsys.readouterr().out
    with (out / "bifurcation.csv").open() as stream:
        branch = [r for r in csv.DictReader(stream) if r["source"] == "simulator period-one branch"]
    assert [round(float(r["slope_deg"]), 6) for r in branch] == [4.0, 4.38, 4.40]
    assert [r["stable"] for r in branch] == ["True", "True", "False"]
    assert float(branch[1]["smallest_real_multiplier"]) > -1 > float(branch[2]["smallest_real_multiplier"])
    for row in branch:  # every multiplier written, the critical one among them; a true fixed point
        multipliers = [complex(z) for z in row["floquet_multipliers"].split()]
        assert len(multipliers) == 4  # 9 digits written
        assert min(abs(z.real - float(row["smallest_real_multiplier"])) for z in multipliers) < 1e-8
        assert float(row["residual"]) < 1e-10


@pytest.mark.slow
def test_the_continued_gait_is_a_fixed_point_whose_multiplier_the_simulator_confirms(close_branch):
    """Each continued gait is a fixed point of the simulator's step-to-step map (to 1e-10 rad,
    rad/s: Newton's tolerance over a map integrated to ~1e-11), and its critical multiplier is
    real, just above -1 at 4.38 deg and just below at 4.40 deg, moving at the rate the bisection's
    test implies (~60 per rad: 0.02 deg moves it by ~0.02). Independently of the finite-difference
    Jacobian, the simulator walks 30 steps from the gait pushed by 1e-6 along that multiplier's
    eigenvector: the push alternates in sign every step and shrinks (below) or grows (above) by
    the multiplier's magnitude per step, to 1e-3 (the other multipliers, |z| < 0.35, have died out
    by a factor 1e-13; at 1e-6 the map's quadratic terms are ~1e-12)."""
    lower, upper = close_branch
    critical = []
    for point in close_branch:
        walker = Walker.compass(slope=point.slope)
        assert point.residual < 1e-10
        q, v = poincare_map(walker, point.q, point.v)
        np.testing.assert_allclose(np.r_[q, v], np.r_[point.q, point.v], atol=1e-10)
        values, vectors = np.linalg.eig(poincare_jacobian(walker, point.q, point.v))
        k = int(np.argmin(np.abs(values + 1)))
        assert abs(values[k].imag) == 0
        critical.append(values[k].real)
        push = vectors[:, k].real * 1e-6
        x0 = np.r_[point.q, point.v]
        run = simulate(walker, point.q + push[:2], point.v + push[2:], 30, samples=2)
        assert run.completed
        along = np.array([(step.state_after_strike - x0) @ vectors[:, k].real for step in run.steps])
        assert np.all(np.sign(along[1:]) == -np.sign(along[:-1]))  # a flip: alternating
        rate = (abs(along[-1]) / abs(along[0])) ** (1 / (len(along) - 1))
        assert rate == pytest.approx(abs(values[k].real), abs=1e-3)
    assert -1 < critical[0] < -0.97 and -1.03 < critical[1] < -1
    assert lower.stable and not upper.stable
    assert (critical[1] - critical[0]) / (upper.slope - lower.slope) == pytest.approx(-60, rel=0.2)


# --- Garcia's simplest walker ------------------------------------------------------------------
# Garcia, Chatterjee, Ruina & Coleman (1998), abstract: the long-period gait "is stable when
# 0 < gamma < 0.015 rad", losing its stability to period two (a multiplier through -1). Its
# start is their published fixed point at 0.009 rad (tests/test_limit_cycle.py).
SIMPLEST = CompassWalkerParameters(hip_mass=1.0, leg_mass=1e-6, a=0.0, b=1.0)


def garcia_smallest_multiplier(guess, gamma):
    """Newton on Garcia's own 2-D stride map (garcia_step: his equations, not spacetime's) at slope
    gamma from guess (theta, theta_dot), and the most negative real part of its multipliers."""
    def jacobian(z):
        return np.column_stack([(np.array(garcia_step(*(z + dz), gamma)[0]) -
                                 np.array(garcia_step(*(z - dz), gamma)[0])) / 2e-6 for dz in 1e-6 * np.eye(2)])

    z = np.array(guess, float)
    for _ in range(4):
        z = z - np.linalg.solve(jacobian(z) - np.eye(2), np.array(garcia_step(*z, gamma)[0]) - z)
    return float(np.linalg.eigvals(jacobian(z)).real.min())


@pytest.mark.slow
def test_period_doubling_of_garcias_simplest_walker_from_a_given_start():
    """From Garcia's fixed point at 0.009 rad (the seed's start does not suit this walker), the
    flip lies at 0.01509 rad: the published 0.015 to its three decimals (5e-4), and between slopes
    where Garcia's own equations give a multiplier above and below -1, 2e-5 rad either side. That
    margin: the multiplier moves ~220 per rad there, 4e-3 over 2e-5 rad, against the 1e-5
    finite-difference accuracy of either map and the foot-mass ratio's ~1e-6 shift (1e-6 here;
    the fixed point moves by ~1.5e-7 from 1e-6 to 1e-8, tests/test_limit_cycle.py)."""
    doubling = period_doubling_slope(0.009, 0.016, SIMPLEST, tolerance=2e-6, start=from_garcia(*GARCIA_LONG))
    smallest = min(z.real for z in doubling.floquet_multipliers if abs(z.imag) < 1e-9)
    assert smallest == pytest.approx(-1, abs=2e-3)  # 2e-6 rad of bisection at ~220 per rad
    assert doubling.slope == pytest.approx(0.015, abs=5e-4)
    theta, theta_dot = -doubling.q[0], -doubling.v[0] / math.sqrt(9.81)
    below = garcia_smallest_multiplier((theta, theta_dot), doubling.slope - 2e-5)
    above = garcia_smallest_multiplier((theta, theta_dot), doubling.slope + 2e-5)
    assert -1 < below < -0.99 and -1.01 < above < -1


def test_period_doubling_slope_without_a_suitable_start_says_so(tmp_path):
    """Garcia's walker from the seed's start (the nominal compass gait's state): one line naming
    the slope and what to give; and bad slopes or tolerances."""
    with pytest.raises(SolverError, match=r"no period-one gait at slope 0.009 rad from the seed's start.*give "
                                          r"start=\(q, v\)"):
        period_doubling_slope(0.009, 0.016, SIMPLEST)
    with pytest.raises(ProblemError, match="need finite slopes lower < upper \\(rad\\), got 0.016 and 0.009"):
        period_doubling_slope(0.016, 0.009, SIMPLEST, start=from_garcia(*GARCIA_LONG))
    with pytest.raises(ProblemError, match="tolerance must be a positive number \\(rad\\), got 0"):
        period_doubling_slope(0.009, 0.016, SIMPLEST, tolerance=0.0, start=from_garcia(*GARCIA_LONG))
    # the diagram's optimizer solves downhill-walk, the nominal walker: not these parameters
    with pytest.raises(ProblemError, match="nominal parameters, not these; give optimizer_nodes=None"):
        bifurcation_diagram([0.009], tmp_path / "diagram", parameters=SIMPLEST, start=from_garcia(*GARCIA_LONG))
    assert not (tmp_path / "diagram").exists()
