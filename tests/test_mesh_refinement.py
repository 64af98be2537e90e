"""Mesh refinement: nodes added where the re-integrated error is large, until a tolerance is met;
the refined gait checked against the simulator, and the error recorded in the results folder."""

import json

import numpy as np
import pytest

import spacetime as st
from spacetime.solvers.mesh_refinement import refined_transcription, refined_mesh
from spacetime.walking.simulate import simulate


def test_splitting_follows_the_error():
    """An interval within tolerance is kept; one 20 times over is split in ceil(20^(1/4)) = 3
    (fourth order: 3^4 = 81 > 20); one 2000 times over in the most allowed, 4."""
    knots = np.array([0.0, 0.2, 0.5, 1.0])
    refined = refined_mesh(knots, np.array([0.5, 20.0, 2000.0]), 1.0, order=4, max_split=4)
    np.testing.assert_allclose(refined, [0, 0.2, 0.3, 0.4, 0.5, 0.625, 0.75, 0.875, 1.0])
    # Hermite-Simpson refines its mesh points; finite differences have no mesh: their intervals double
    assert refined_transcription(st.transcriptions.HermiteSimpson(4, mesh=tuple(knots)), np.array([0.5, 20, 2000]), 1.0,
                                  4).mesh == tuple(refined)
    assert refined_transcription(st.transcriptions.FiniteDifferences(11), np.ones(10), 0.1, 4) == st.transcriptions.FiniteDifferences(21)


@pytest.mark.parametrize("transcription", [st.transcriptions.HermiteSimpson(6), st.transcriptions.Trapezoidal(11)],
                         ids=["hermite-simpson", "trapezoidal"])
def test_refinement_meets_the_tolerance(walker, passive, transcription, small_walk):
    """From a coarse mesh (5 and 10 intervals: errors 3e-4 and 2e-3 rad) to every interval within
    1e-6 rad of the re-integrated dynamics. The gait then matches the simulator as that error
    predicts: Hermite-Simpson's period to 2e-6 s (measured 5e-7), trapezoidal's to 1e-4 s (its
    global error is the local one times about 1/h: measured 4e-5 s at 146 nodes)."""
    problem = small_walk(transcription)
    first = st.solve(problem, st.walking.guess_from_simulation(simulate(walker, passive.q, passive.v, 1), problem),
                     progress=False)
    refinement = st.solvers.refine_mesh(problem, first, tolerance=1e-6)
    solution = refinement.solution
    assert refinement.converged and solution.success
    assert solution.discretisation_error.max_q <= 1e-6
    errors = [r["max_q_rad"] for r in refinement.rounds]
    assert errors[0] > 1e-4 and all(later < earlier for earlier, later in zip(errors, errors[1:]))
    assert len(refinement.rounds) <= 4
    assert refinement.problem.transcription.nodes == len(refinement.problem.transcription.mesh)
    bound = 2e-6 if transcription.name == "hermite-simpson" else 1e-4
    assert abs(solution.period - passive.period) < bound
    assert solution.max_abs_torque < 1e-9


def test_refinement_stops_at_the_node_limit(walker, passive, small_walk):
    problem = small_walk(st.transcriptions.HermiteSimpson(4))
    first = st.solve(problem, st.walking.guess_from_simulation(simulate(walker, passive.q, passive.v, 1), problem),
                     progress=False)
    refinement = st.solvers.refine_mesh(problem, first, tolerance=1e-12, max_nodes=10)
    assert not refinement.converged and refinement.problem.transcription.nodes <= 10
    assert refinement.solution.discretisation_error.max_q > 1e-12


@pytest.mark.parametrize("settings, message", [
    ({"tolerance": 0.0}, r"mesh refinement: tolerance must be a positive number \(rad\), got 0.0"),
    ({"tolerance": 1e-6, "max_split": 1}, r"max_split must be an integer >= 2, got 1"),
])
def test_bad_refinement_settings_are_refused(settings, message, small_walk):
    problem = small_walk(st.transcriptions.HermiteSimpson(4))
    with pytest.raises(st.ProblemError, match=message):
        st.solvers.refine_mesh(problem, None, **settings)


def test_the_results_folder_records_the_discretisation_error(tmp_path, walker, passive, small_walk):
    problem = small_walk(st.transcriptions.HermiteSimpson(6))
    solution = st.solve(problem, st.walking.guess_from_simulation(simulate(walker, passive.q, passive.v, 1), problem),
                        progress=False)
    folder = st.write_results(tmp_path / "walk", *st.io.solution_results(solution, walker, stability=False))
    recorded = json.loads((folder / "result.json").read_text())["discretisation_error"]
    error = solution.discretisation_error
    assert recorded["max_q_rad"] == error.max_q and recorded["q_rad"] == error.q.tolist()
    assert recorded["max_v_rad_s"] == error.max_v
    assert recorded["intervals"] == [[0, 2], [2, 4], [4, 6], [6, 8], [8, 10]]  # mesh point to mesh point
    assert st.load_results(folder)["nodes"] == 11
