"""Clinical constraint problems: a reduced range of motion, a spastic velocity threshold, weakness.

Each problem solves, its constraint is active at the optimum, the gait pays torque for it (the
passive gait costs ~1e-20), and the KKT conditions hold with the right signs, computed here
independently of IPOPT: the multipliers solving grad f + J_active^T lambda = 0 by least squares
(J the constraint Jacobian's active rows at the solution) leave a residual ~1e-13 of |grad f|, and
the rows of the clinical bound have lambda >= 0 where an upper bound is active and <= 0 where a
lower one is (CasADi's sign convention), i.e. loosening the bound lowers the cost at the rate
dJ/d bound = -lambda (envelope theorem). The passive gait (no clinical bound) is the reference.
"""

import math

import casadi
import numpy as np
import pytest

from spacetime.errors import ProblemError
from spacetime.problem.modules import create
from spacetime.problem_files.loader import load_problem
from spacetime.transcriptions import Guess
from spacetime.solvers.single_phase import solve

NODES = 40
ACTIVE = 1e-7  # IPOPT tol 1e-10 and constraint tolerance 1e-10: an active bound is met to far better


def solved(name, **parameters):
    loaded = load_problem(name, nodes=NODES, parameters=parameters)
    solution = loaded.solve(progress=False)
    assert solution.success, solution.status
    return loaded, solution


def multipliers(loaded, solution, module, tolerance=1e-7):
    """KKT multipliers of one module's rows: (at active upper bounds, at active lower bounds),
    and the relative stationarity residual."""
    nlp, _ = loaded.problem.build(Guess(q=solution.q.T.copy(), dt=solution.dt))
    gradient = np.array(casadi.Function("f", [nlp.x], [casadi.gradient(nlp.f, nlp.x)])(solution.x)).ravel()
    g, jacobian = (np.array(v) for v in casadi.Function("g", [nlp.x], [nlp.g, casadi.jacobian(nlp.g, nlp.x)])(solution.x))
    g = g.ravel()
    lower, upper = np.abs(g - nlp.lbg) < tolerance, np.abs(g - nlp.ubg) < tolerance
    active = lower | upper
    assert not np.any((nlp.lbx > -np.inf) & (np.abs(solution.x - nlp.lbx) < tolerance))  # no bound of x active
    lam = np.zeros(g.size)
    lam[active] = np.linalg.lstsq(jacobian[active].T, -gradient, rcond=None)[0]
    residual = np.abs(jacobian[active].T @ lam[active] + gradient).max() / np.abs(gradient).max()
    rows = np.concatenate([np.arange(b.start, b.start + b.rows * len(b.nodes)) for b in nlp.blocks if b.module == module])
    only_upper, only_lower = upper & ~lower, lower & ~upper
    return lam[rows][only_upper[rows]], lam[rows][only_lower[rows]], residual


def resolved(name, solution, **parameters):
    """The same problem with parameters moved, warm-started from `solution`."""
    loaded = load_problem(name, nodes=NODES, parameters=parameters)
    moved = solve(loaded.problem, loaded.guess, loaded.ipopt, progress=False, x0=solution.x)
    assert moved.success, moved.status
    return moved


@pytest.mark.slow
def test_a_reduced_hip_range_shortens_the_step_and_costs_torque():
    loaded, solution = solved("restricted-hip")
    limit = math.radians(25)
    assert np.abs(solution.q[:, 1]).max() == pytest.approx(limit, abs=ACTIVE)  # active
    # Both feet on the slope: the legs make equal angles with its normal, so the step length is
    # 2 sin(hip / 2) for legs of 1 m; with the limit active at heel strike, 2 sin(12.5 deg).
    step = float(np.array(loaded.problem.walker.swing_foot_position(solution.q[-1])).ravel()[0])
    assert abs(solution.q[-1, 1]) == pytest.approx(limit, abs=ACTIVE)
    assert step == pytest.approx(2 * math.sin(limit / 2), abs=1e-7)
    assert solution.objective > 1.0  # the passive gait, which this range forbids, costs ~1e-20
    upper, lower, residual = multipliers(loaded, solution, "joint_range(hip_joint)")
    assert residual < 1e-9
    # +25 deg just after heel strike, -25 deg at it: both bind, and both cost
    assert len(upper) == 1 and len(lower) == 1 and upper[0] > 0 and lower[0] < 0


@pytest.mark.slow
def test_a_spastic_hamstring_threshold_slows_the_swing():
    loaded, solution = solved("spastic-hip")
    threshold = math.radians(100)
    assert solution.v[:, 1].min() == pytest.approx(-threshold, abs=ACTIVE)  # active, lengthening side
    assert solution.objective > 1.0
    upper, lower, residual = multipliers(loaded, solution, "lengthening_velocity_limit(hip_joint)")
    assert residual < 1e-9 and len(upper) == 0  # one-sided: only the lengthening side exists
    assert len(lower) >= 1 and np.all(lower < 0)  # mid-swing nodes held at -100 deg/s, each costing


@pytest.mark.slow
def test_the_wrong_lengthening_side_leaves_the_passive_gait_free(tmp_path):
    """The passive gait turns the hip at up to 140 deg/s while the swing leg swings forward
    (negative hip velocity) and below 20 deg/s the other way: with the threshold on the positive
    side it is feasible, and the optimum is the passive gait again."""
    text = load_problem("spastic-hip", check=False).metadata["text"].replace(
        'lengthening = "negative"', 'lengthening = "positive"')
    path = tmp_path / "spastic-other-side.toml"
    path.write_text(text)
    solution = load_problem(path, nodes=NODES).solve(progress=False)
    assert solution.success and solution.max_abs_torque < 1e-8  # passive again
    assert solution.v[:, 1].max() < math.radians(100) and solution.v[:, 1].min() < -math.radians(100)


@pytest.mark.slow
def test_weak_push_off_and_hip_flexors_cost_more_than_the_unimpaired_level_walk():
    loaded, weak = solved("weak-walk")
    assert weak.tau[:, 0].max() == pytest.approx(6.0, abs=ACTIVE)  # plantarflexors at their bound
    assert weak.tau[:, 1].min() == pytest.approx(-2.5, abs=ACTIVE)  # swing-hip flexors at theirs
    ankle_upper, ankle_lower, residual = multipliers(loaded, weak, "torque_range(root_joint)")
    assert residual < 1e-9 and len(ankle_lower) == 0 and len(ankle_upper) >= 1 and np.all(ankle_upper >= 0)
    hip_upper, hip_lower, _ = multipliers(loaded, weak, "torque_range(hip_joint)")
    assert len(hip_upper) == 0 and len(hip_lower) >= 1 and np.all(hip_lower <= 0)
    unimpaired = resolved("weak-walk", weak, **{"torque_range[root_joint].upper": 100.0,
                                                "torque_range[hip_joint].lower": -100.0})
    assert unimpaired.tau[:, 0].max() > 6.0 and unimpaired.tau[:, 1].min() < -2.5  # why they bind
    assert unimpaired.objective < weak.objective
    # Only the plantarflexor bound moved back: the cost lies between the two.
    ankle_only = resolved("weak-walk", weak, **{"torque_range[root_joint].upper": 100.0})
    assert unimpaired.objective < ankle_only.objective < weak.objective


@pytest.mark.parametrize("spec, message", [
    ({"joint": "hip_joint", "threshold": 1.0, "lengthening": "sideways"},
     r"lengthening must be 'negative' or 'positive' \(the sign of the joint velocity that stretches the muscle\), "
     r"got 'sideways'"),
    ({"joint": "hip_joint", "threshold_deg_per_s": -10}, r"threshold must be a non-negative speed"),
    ({"threshold": 1.0}, r"lengthening_velocity_limit: give the joint"),
])
def test_bad_lengthening_limits_are_refused(spec, message):
    with pytest.raises(ProblemError, match=message):
        create({"module": "lengthening_velocity_limit", **spec}, "constraint")
