"""Hybrid forward simulation: the seed paper's passive run, conservation laws, events, failures.

Sources of truth: the seed paper's own statement about its forward run (Brogan, Granata & Sheth,
section 3.1: from leg angles of +-15 deg, stance leg 60 deg/s, swing leg 0 deg/s, 100 steps, the
passive walker "quickly converges within four decimal places" to its steady gait); conservation
of mechanical energy in a passive continuous phase and the work-energy theorem under a torque;
the geometry of a heel strike on a slope.
"""

import math

import numpy as np
import pytest

import spacetime.walking.simulate as sim
from spacetime.errors import ModelError, ProblemError, SolverError
from spacetime.walking.walker import Walker

NOMINAL_SLOPE = 0.0525  # rad, about 3 deg: the Walker default, and the slope of the seed run


@pytest.fixture(scope="module")
def walker() -> Walker:
    return Walker.compass(slope=NOMINAL_SLOPE)


@pytest.fixture(scope="module")
def seed_run(walker) -> sim.Simulation:
    return sim.seed_forward_run(walker)


def energy(walker: Walker, q, v) -> float:
    """Kinetic + potential energy (J), gravity tilted into the slope frame by the walker."""
    return float(walker.model.kinetic_energy(q, v)) + float(walker.model.potential_energy(q))


def test_seed_initial_state_is_the_papers():
    """Leg angles +-15 deg from the slope normal, stance leg 60 deg/s, swing leg at rest."""
    q, v = sim.seed_initial_state()
    stance, swing = np.degrees(q[0]), np.degrees(q[0] + q[1])
    assert (stance, swing) == pytest.approx((-15.0, 15.0), abs=1e-12)
    assert (np.degrees(v[0]), np.degrees(v[0] + v[1])) == pytest.approx((60.0, 0.0), abs=1e-12)


def test_seed_forward_run_settles_on_a_steady_gait(seed_run):
    """The seed's claim: after a transient, the state after heel strike repeats "within four
    decimal places". The transient is real (the first strike moves the state by ~0.3), and the
    last ten strikes agree to 1e-4 rad and rad/s; on a stable limit cycle they agree far better
    (the deviation shrinks by ~0.58 per step), so 1e-4 is the seed's own digits, not a margin."""
    assert seed_run.status is sim.Status.COMPLETED, seed_run.message
    assert len(seed_run.steps) == sim.SEED_STEPS == 100
    states = seed_run.states_after_strike()
    assert np.abs(states[0] - np.r_[seed_run.q0, seed_run.v0]).max() > 1e-2
    assert np.abs(np.diff(states[-10:], axis=0)).max() < 1e-4
    periods = [step.period for step in seed_run.steps[-10:]]
    assert max(periods) - min(periods) < 1e-4


def test_heel_strike_report_shows_every_step(seed_run):
    report = sim.heel_strike_report(seed_run).splitlines()
    assert len(report) == 1 + 100 + 1  # header, one line per strike, status
    assert report[0].split()[:3] == ["step", "period", "s"]
    assert report[1].split()[0] == "1" and report[-2].split()[0] == "100"
    assert report[-1] == "completed: 100 steps taken"


def test_energy_is_conserved_within_each_passive_step(walker, seed_run):
    """No torque, no impact inside a continuous phase: kinetic + potential energy is constant.
    DOP853 at rtol = atol = 1e-12 over a few hundred steps, read through its dense output, keeps
    it to ~1e-12 relative; 1e-10 of the ~150 J leaves room without hiding a modelling error (a
    gravity not tilted like the potential, a wrong sign, would show at 1e-2)."""
    for step in seed_run.steps[:5] + seed_run.steps[-2:]:
        energies = np.array([energy(walker, q, v) for q, v in zip(step.q, step.v)])
        assert np.ptp(energies) < 1e-10 * abs(energies[0])


def test_heel_strike_loses_energy(walker, seed_run):
    """Each strike is a plastic impact: kinetic energy drops (positions do not change)."""
    for step in seed_run.steps[:5]:
        before = float(walker.model.kinetic_energy(step.q_before_strike, step.v_before_strike))
        after = float(walker.model.kinetic_energy(step.q_after_strike, step.v_after_strike))
        assert after < before


def test_constant_hip_torque_does_the_expected_work(walker):
    """Work-energy theorem: with a constant hip torque tau_h, E(t) - E(0) = tau_h (q1(t) - q1(0)),
    exact for any motion; integration error as above (1e-10 of the energy)."""
    tau_h = 0.8  # N m
    q0, v0 = sim.seed_initial_state()
    step = sim.simulate_step(walker, q0, v0, lambda t, q, v: np.array([0.0, tau_h]))
    energies = np.array([energy(walker, q, v) for q, v in zip(step.q, step.v)])
    work = tau_h * (step.q[:, 1] - step.q[0, 1])
    np.testing.assert_allclose(energies - energies[0], work, atol=1e-10 * abs(energies[0]))
    # and the torque changed the motion: a passive step from the same state differs
    passive = sim.simulate_step(walker, q0, v0)
    assert abs(passive.period - step.period) > 1e-3


def test_torque_law_gets_time_since_the_step_began(walker):
    """tau(t, q, v) sees t from 0 at each step's start, so the step map is autonomous. (The
    integrator may sample a little past the strike inside its last step, hence the 0.05 s.)"""
    seen = []

    def torque(t, q, v):
        seen.append(t)
        return np.zeros(2)

    q0, v0 = sim.seed_initial_state()
    run = sim.simulate(walker, q0, v0, 2, torque)
    assert run.completed
    assert min(seen) == 0.0 and max(seen) < max(step.period for step in run.steps) + 0.05
    assert sum(step.period for step in run.steps) > 1.4  # absolute times would have reached this


def test_heel_strike_geometry(walker, seed_run):
    """At each strike the swing foot is on the slope, ahead of the stance foot by the step length,
    and for equal legs 2 alpha apart that is the chord 2 l sin(alpha) (l = 1 m). Event location
    on the dense output is at rounding level; 1e-12 m leaves a margin."""
    for step in seed_run.steps[:10]:
        x, z = np.array(walker.swing_foot_position(step.q_before_strike)).ravel()
        assert abs(z) < 1e-12
        assert x == pytest.approx(step.step_length, abs=1e-15) and x > 0
        alpha = -step.q_before_strike[1] / 2
        assert step.step_length == pytest.approx(2 * math.sin(alpha), abs=1e-12)
        np.testing.assert_allclose(step.q[-1], step.q_before_strike, atol=0)


def test_scuffing_near_mid_stance_is_ignored(walker, seed_run):
    """The swing foot dips below the slope while it swings past the stance foot (no knees); that
    is not a heel strike (ground clearance assumed, as in the seed paper): the step goes on to
    land ahead of the stance foot."""
    step = seed_run.steps[-1]
    heights = np.array([np.array(walker.swing_foot_position(q)).ravel() for q in step.q])
    assert heights[:, 1].min() < -1e-3  # a real dip, millimetres below the slope
    assert heights[-1, 0] > 0.5  # and a full step in the end


def test_steps_are_sampled_on_an_even_grid_and_chained(seed_run):
    first, second = seed_run.steps[:2]
    assert first.t.shape == (sim.SAMPLES_PER_STEP,) and first.q.shape == (sim.SAMPLES_PER_STEP, 2)
    np.testing.assert_allclose(np.diff(first.t), first.period / (sim.SAMPLES_PER_STEP - 1), rtol=1e-12)
    np.testing.assert_allclose(first.q[0], seed_run.q0, atol=0)
    assert second.start_time == pytest.approx(first.period, abs=1e-15)
    np.testing.assert_allclose(second.q[0], first.q_after_strike, atol=1e-15)
    np.testing.assert_allclose(second.v[0], first.v_after_strike, atol=1e-15)


# --- failures: each ends with a status and a message that says what happened, never a hang ---

def test_slow_walker_falls_with_a_clear_status(walker):
    """Too little speed to vault over the stance leg: it falls back (swing leg past 90 deg)."""
    q0, _ = sim.seed_initial_state()
    run = sim.simulate(walker, q0, np.array([0.3, -0.3]), 10)
    assert run.status is sim.Status.FELL and not run.completed
    assert run.steps == ()
    assert "step 1 of 10" in run.message and "fell" in run.message and "90 deg" in run.message
    with pytest.raises(SolverError, match="fell"):
        run.raise_for_status()


def test_fast_walker_falls_forward(walker):
    q0, _ = sim.seed_initial_state()
    run = sim.simulate(walker, q0, np.array([3.0, -3.0]), 10)
    assert run.status is sim.Status.FELL
    assert "stance leg reached 90 deg" in run.message


@pytest.mark.parametrize("shift", [0.0, 1e-15, -1e-15, 3e-15, 1e-14, -1e-14, 1e-13])
def test_legs_closing_backwards_is_not_a_heel_strike(shift):
    """Thrown backwards from double support, the legs close: at hip angle 0 the swing foot is at
    the stance foot, so its height and its x along the slope reach 0 at the same instant. That is
    the feet passing, not a heel strike (the swing foot is not ahead); the walker goes on falling
    backwards. Which of the two coincident roots the integrator locates first is rounding, so a
    shift of the start in its last digits used to flip the outcome (a heel strike at 78 deg with
    the legs together, or the fall); the shifts here span that range, every one must fall."""
    walker = Walker.compass()
    stance = 0.1 + shift
    q0, v0 = np.array([stance, -2 * stance]), np.array([-3.0, 0.0])  # both feet on the slope
    run = sim.simulate(walker, q0, v0, 1)
    assert run.status is sim.Status.FELL and run.steps == ()
    assert "stance leg reached 90 deg" in run.message


def test_no_heel_strike_within_the_time_limit(walker):
    q0, v0 = sim.seed_initial_state()
    run = sim.simulate(walker, q0, v0, 3, max_step_time=0.2)
    assert run.status is sim.Status.NO_HEEL_STRIKE
    assert "max_step_time = 0.2 s" in run.message
    with pytest.raises(SolverError, match="no heel strike"):
        sim.simulate_step(walker, q0, v0, max_step_time=0.2)


def test_no_lift_off_is_reported(walker):
    """A strike with the swing leg swinging back hard would push the trailing foot into the slope:
    the walker would need double support, which the model does not have."""
    q0, v0 = np.array([0.268, -0.539]), np.array([0.5234999, 5.22086909])
    run = sim.simulate(walker, q0, v0, 2)
    assert run.status is sim.Status.NO_LIFT_OFF
    assert "double support" in run.message and "not away from it" in run.message


@pytest.mark.parametrize("q0, v0, steps, options, error, message", [
    ([0.1], [0.0, 0.0], 1, {}, ModelError, "q needs 2 values"),
    ([0.1, 0.2], [0.0, np.nan], 1, {}, ModelError, "finite"),
    ([-0.26, 0.52], [1.0, -1.0], 0, {}, ProblemError, "steps must be a positive integer"),
    ([-0.26, 0.52], [1.0, -1.0], 1, {"max_step_time": -1.0}, ProblemError, "max_step_time"),
    ([-0.26, 0.52], [1.0, -1.0], 1, {"samples": 1}, ProblemError, "samples"),
    ([-0.26, 0.52], [1.0, -1.0], 1, {"rtol": 0.0}, ProblemError, "rtol"),
    ([-0.26, 0.52], [1.0, -1.0], 1, {"torque": lambda t, q, v: np.zeros(3)}, ProblemError,
     "must return 2 finite joint torques"),
])
def test_bad_input_is_refused(walker, q0, v0, steps, options, error, message):
    with pytest.raises(error, match=message):
        sim.simulate(walker, q0, v0, steps, **options)


def test_the_step_to_step_map_ends_where_the_sampled_step_does(walker, seed_run):
    """The step-to-step map of the limit-cycle search (`state_after_step`: no samples, no dense
    output kept) ends each step in the state after heel strike that a sampled step (`step_from`)
    ends in, to the last bit: the integrator takes the same steps and locates the same events
    either way (it interpolates the step where an event fires in both), so the arithmetic is the
    same and equality is exact. Checked from the seed run's first state, from a state after one of
    its heel strikes and under a hip torque (another step length and duration)."""
    dynamics = sim.StanceDynamics(walker, None)
    pushed = sim.StanceDynamics(walker, lambda t, q, v: np.array([0.0, 0.3]))
    q0, v0 = sim.seed_initial_state()
    later = seed_run.steps[3]
    for prepared, q, v in ((dynamics, q0, v0), (dynamics, later.q_after_strike, later.v_after_strike),
                           (pushed, q0, v0)):
        sampled = sim.step_from(prepared, q, v, sim.MAX_STEP_TIME, sim.SAMPLES_PER_STEP, 0.0, sim.RTOL, sim.ATOL)
        fast = sim.state_after_step(prepared, q, v, sim.MAX_STEP_TIME, sim.RTOL, sim.ATOL)
        np.testing.assert_array_equal(fast, sampled.state_after_strike)
