"""A solve that cannot succeed says what happened and which constraints are violated; it does not
raise deep inside IPOPT and does not hang.

Each case is built so that the outcome is certain in advance: an iteration limit far below what
the problem needs, and an objective that is NaN at the starting point.
"""

import math
from dataclasses import dataclass

import casadi
import numpy as np
import pytest

import spacetime as st


@pytest.fixture(scope="module")
def walker():
    return st.walking.Walker.compass(slope=0.0525)


def small_walk(walker, objectives=None):
    return st.Problem(system=walker, transcription=st.transcriptions.Trapezoidal(20), name="small-walk",
                      constraints=[st.constraints.Duration(0.1, 1.0), st.constraints.Periodicity("heel_strike"), st.walking.HeelStrike(0.05),
                                   st.walking.SwingFootClearance()],
                      objectives=objectives or [st.objectives.TorqueSquared()])


def test_the_iteration_limit_is_reported_with_the_violated_constraints(walker):
    """Three iterations from the seed's +-30 deg guess cannot close the periodicity gap (the guess's
    velocities after the impact map differ from its first ones by about 1 rad/s)."""
    problem = small_walk(walker)
    guess = st.walking.linear_walker_guess(problem, math.radians(30), math.radians(90))
    solution = st.solve(problem, guess, {"max_iter": 3}, progress=False)
    assert solution.status == "Maximum_Iterations_Exceeded" and not solution.success
    assert solution.iterations == 3
    assert solution.max_constraint_violation > 1e-6
    assert solution.violations and all({"module", "node", "row", "value", "lower", "upper"} <= set(v)
                                       for v in solution.violations)
    # Listed largest first, and the largest is the reported violation (both from the same g and x).
    excess = [max(v["lower"] - v["value"], v["value"] - v["upper"]) for v in solution.violations]
    assert excess == sorted(excess, reverse=True)
    assert excess[0] == pytest.approx(solution.max_constraint_violation, rel=1e-12)


@dataclass(frozen=True)
class SquareRootOfNegative(st.Objective):
    """An objective that is NaN wherever the stance angle is below 10 rad: everywhere sensible."""

    name = "square_root_of_negative"

    def add(self, problem, nodes, nlp):
        nlp.minimize(self.name, casadi.sqrt(nodes.q[0, 0] - 10.0))


def test_a_nan_objective_is_reported_not_raised(walker):
    problem = small_walk(walker, [SquareRootOfNegative()])
    guess = st.walking.linear_walker_guess(problem, math.radians(30), math.radians(90))
    solution = st.solve(problem, guess, progress=False)
    assert not solution.success
    assert solution.status == "Invalid_Number_Detected"
    assert not np.isfinite(solution.objective)
