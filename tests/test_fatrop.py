"""FATROP (and sqpmethod with HPIPM) on the stage-wise layout of spacetime's NLPs.

The layout (spacetime.nlp.stagewise) is checked against the NLP it comes from: evaluated at the
image of a point it gives the same objective and, row for row, the same constraint values, and
its Jacobian and Hessian lie inside the stage blocks FATROP reads. The solvers are checked
against IPOPT, an independent interior-point method on the original NLP: from the same start
each solver started at the other's optimum must stay there (objective to 1e-6 relative; states
to the tolerance said in each test): walkers have several local minima, and two interior-point
methods from one guess may well end in two of them.
"""

import pathlib
from dataclasses import dataclass

import casadi
import numpy as np
import pytest

import spacetime as st
from spacetime.nlp.stagewise import MAX_NODES_PER_ROW, check_structure, stagewise
from spacetime.problem.modules import Constraint
from spacetime.problem_files.loader import load_problem
from spacetime.problem_files.paths import problems_folder
from spacetime.solvers import solve
from spacetime.solvers.fatrop import WARM_FATROP, stage_nodes

DEGREE = np.pi / 180


def loaded(name, nodes, transcription=None, **overrides):
    problem, guess, ipopt, _ = load_problem(name, nodes=nodes, transcription=transcription, **overrides)
    return problem, guess, ipopt


def perturbed(x, size, seed=0):
    """x moved by a fixed relative perturbation of `size` (a start near, not at, a minimum)."""
    noise = np.random.default_rng(seed).standard_normal(x.size)
    return x * (1 + size * noise) + size * noise


def layout_of(problem, guess):
    nlp, nodes = problem.build(guess, symbols=casadi.SX)
    return nlp, stagewise(nlp, *stage_nodes(nlp, nodes))


@pytest.mark.parametrize("name, transcription, nodes", [
    ("downhill-walk", "finite_differences", 25), ("downhill-walk", "trapezoidal", 25),
    ("five-link-walk", None, 13), ("solo-squat", None, 5)])
def test_the_stagewise_layout_is_the_same_nlp_laid_out_in_blocks(name, transcription, nodes):
    """At the image of a random point, the layout's objective equals the NLP's (to rounding:
    the objective is summed in another order, so 1e-12 relative) and each of its rows is the
    NLP's row it names (same expression, so the same to 1e-12 relative); the gap-closing rows
    vanish (copies of equal values); reading back the bounded copies gives the point again, every
    original row appears once, and the bounds go with the rows and decisions. Then the structure
    FATROP reads: each row's decisions lie in its stage's block (Jacobian), and the Hessian of
    the Lagrangian is block diagonal by stage."""
    problem, guess, _ = loaded(name, nodes, transcription)
    nlp, layout = layout_of(problem, guess)
    x = perturbed(nlp.x0, 0.01)
    f, g = (np.array(v).ravel() for v in casadi.Function("o", [nlp.x], [nlp.f, nlp.g])(x))
    y = layout.to_stagewise(x)
    f_s, g_s = (np.array(v).ravel() for v in casadi.Function("s", [layout.x], [layout.f, layout.g])(y))
    assert f_s[0] == pytest.approx(f[0], rel=1e-12)
    path = layout.rows >= 0
    np.testing.assert_allclose(g_s[path], g[layout.rows[path]], rtol=1e-12, atol=1e-12 * np.abs(g).max())
    assert np.all(g_s[~path] == 0)
    np.testing.assert_array_equal(layout.to_original(y), x)
    assert sorted(layout.rows[path].tolist()) == list(range(g.size))
    np.testing.assert_array_equal(layout.lbg[path], nlp.lbg[layout.rows[path]])
    np.testing.assert_array_equal(layout.ubg[path], nlp.ubg[layout.rows[path]])
    np.testing.assert_array_equal(layout.lbx[layout.canonical], nlp.lbx)
    assert np.all(np.isinf(np.delete(layout.lbx, layout.canonical)))
    assert layout.stages == (2 * nodes - 1 if name == "five-link-walk" else nodes)
    # The Jacobian inside FATROP's blocks: stage k's rows read (x_k, u_k), its gap rows x_{k+1} too.
    jacobian = casadi.jacobian_sparsity(layout.g, layout.x)
    allowed = np.zeros((layout.g.numel(), layout.x.numel()), dtype=bool)
    row = column = 0
    for k in range(layout.stages):
        width = layout.nx[k] + layout.nu[k]
        gap = layout.nx[k + 1] if k + 1 < layout.stages else 0
        allowed[row:row + gap + layout.ng[k], column:column + width] = True
        allowed[row:row + gap, column + width:column + width + gap] = True
        row, column = row + gap + layout.ng[k], column + width
    rows, columns = jacobian.get_triplet()
    assert allowed[rows, columns].all()
    lam = casadi.MX.sym("lam", layout.g.numel())
    hessian = casadi.hessian(layout.f + casadi.dot(lam, layout.g), layout.x)[0].sparsity()
    check_structure(layout, hessian, "test")


# Warm starts from a solution: a small barrier parameter and no push off the bounds, so that an
# interior-point method started at a minimum stays at it (instead of moving into the interior and
# perhaps into another basin).
WARM_IPOPT = {"mu_strategy": "monotone", "mu_init": 1e-9, "bound_push": 1e-12, "bound_frac": 1e-12,
              "slack_bound_push": 1e-12, "slack_bound_frac": 1e-12}


def assert_same_optimum(a, b, angle_tolerance, objective_scale):
    """Objectives to 1e-6 relative (on `objective_scale` when the optimum is 0: the passive gait),
    configurations to `angle_tolerance` rad, time steps to 1e-7 s."""
    assert abs(a.objective - b.objective) <= 1e-6 * max(abs(a.objective), objective_scale)
    np.testing.assert_allclose(a.q, b.q, atol=angle_tolerance)
    assert a.dt == pytest.approx(b.dt, abs=1e-7)


@pytest.mark.parametrize("transcription, amplitude, compiled, statuses", [
    ("finite_differences", None, None, ("Success", "StopAtTinyStep")), ("trapezoidal", 1.0, False, ("Success",))])
def test_fatrop_returns_to_the_passive_gait_ipopt_finds(transcription, amplitude, compiled, statuses):
    """The compass walker's passive gait (objective 0, its lower bound: the global optimum) found
    by IPOPT (from the file's guess for the seed's finite differences, from the seed's +-1 deg
    guess for trapezoidal collocation: guesses from which IPOPT reaches it), then FATROP from it
    perturbed by 3%: FATROP returns to the same gait, objective below 1e-12 and configuration to
    1e-6 rad, time step to 1e-8 s (the gait is an isolated periodic orbit; IPOPT's reference
    itself has an objective of about 1e-11 on the finite differences, whose torques of 3e-6 N m
    account for the difference). On the finite differences FATROP ends the passive gait with
    StopAtTinyStep (its steps vanish while the dual infeasibility, scaled by a zero objective,
    stays above 1e-8), which is not reported as a success; the gait is what is checked."""
    overrides = {} if amplitude is None else {"guess_amplitude": amplitude * DEGREE,
                                              "guess_rate": 3 * amplitude * DEGREE}
    problem, guess, ipopt = loaded("downhill-walk", 25, transcription, **overrides)
    reference = solve(problem, guess, ipopt, progress=False, check_discretisation=False)
    assert reference.success and reference.objective < 1e-10, (reference.status, reference.objective)
    by_fatrop = solve(problem, guess, progress=False, x0=perturbed(reference.x, 0.03), solver="fatrop",
                      compiled=compiled, check_discretisation=False)
    assert by_fatrop.status in statuses and by_fatrop.solver == "fatrop" and by_fatrop.iterations > 0
    assert by_fatrop.success == (by_fatrop.status == "Success")
    assert by_fatrop.objective < 1e-12 and by_fatrop.max_constraint_violation < 1e-8
    np.testing.assert_allclose(by_fatrop.q, reference.q, atol=1e-6)
    assert by_fatrop.dt == pytest.approx(reference.dt, abs=1e-8)


@pytest.mark.slow
@pytest.mark.parametrize("nodes", [200, 800])
def test_fatrop_stays_at_ipopts_passive_gait_on_fine_grids(nodes):
    """At 200 and 800 nodes (trapezoidal, compiled functions: the default): IPOPT finds the
    passive gait from the 25-node gait interpolated onto the grid (from the seed's guesses it
    ends in other minima at these sizes), and FATROP warm-started there (small barrier
    parameter, WARM_FATROP) ends with Success at the same gait: objective below 1e-12, angles to
    1e-6 rad, time step to 1e-8 s, as at 25 nodes."""
    coarse_problem, coarse_guess, ipopt = loaded("downhill-walk", 25, "trapezoidal", guess_amplitude=1 * DEGREE,
                                                 guess_rate=3 * DEGREE)
    coarse = solve(coarse_problem, coarse_guess, ipopt, progress=False, check_discretisation=False)
    problem, _, _ = loaded("downhill-walk", nodes, "trapezoidal")
    fine = np.linspace(0.0, 1.0, nodes)
    q = np.array([np.interp(fine, np.linspace(0.0, 1.0, 25), row) for row in coarse.q.T])
    guess = st.transcriptions.Guess(q=q, dt=coarse.period / (nodes - 1))
    reference = solve(problem, guess, ipopt, progress=False, check_discretisation=False)
    assert reference.success and reference.objective < 1e-10, (reference.status, reference.objective)
    by_fatrop = solve(problem, guess, progress=False, x0=reference.x, solver="fatrop", options=WARM_FATROP,
                      check_discretisation=False)
    assert by_fatrop.success, by_fatrop.status
    assert by_fatrop.objective < 1e-12 and by_fatrop.max_constraint_violation < 1e-8
    np.testing.assert_allclose(by_fatrop.q, reference.q, atol=1e-6)
    assert by_fatrop.dt == pytest.approx(reference.dt, abs=1e-8)


def test_fatrop_and_ipopt_end_at_the_same_optimum_of_the_five_link_step():
    """The five-link step (Hermite-Simpson, 13 mesh points, 25 nodes; fixed duration, an optimum
    with torques) from the file's guess: FATROP and IPOPT end at the same optimum, objective to
    1e-6 relative, angles to 1e-5 rad (FATROP stops at 1e-8 on its residuals, IPOPT at 1e-10);
    and each started at the other's optimum stays there, to the same tolerances."""
    problem, guess, ipopt = loaded("five-link-walk", 13)
    by_ipopt = solve(problem, guess, ipopt, progress=False, check_discretisation=False)
    by_fatrop = solve(problem, guess, progress=False, solver="fatrop", compiled=False, check_discretisation=False)
    assert by_ipopt.success and by_fatrop.success, (by_ipopt.status, by_fatrop.status)
    assert by_fatrop.max_constraint_violation < 1e-7
    assert_same_optimum(by_fatrop, by_ipopt, 1e-5, 1.0)
    confirmed = solve(problem, guess, {**ipopt, **WARM_IPOPT}, progress=False, x0=by_fatrop.x,
                      check_discretisation=False)
    stays = solve(problem, guess, progress=False, x0=by_ipopt.x, solver="fatrop", options=WARM_FATROP,
                  compiled=False, check_discretisation=False)
    assert confirmed.success and stays.success, (confirmed.status, stays.status)
    assert_same_optimum(confirmed, by_fatrop, 1e-5, 1.0)
    assert_same_optimum(stays, by_ipopt, 1e-5, 1.0)


def test_sqpmethod_with_hpipm_stays_at_ipopts_optimum():
    """sqpmethod with HPIPM's structure-exploiting QP (the exact Hessian regularised, since HPIPM
    takes convex QPs), on the same layout, started at IPOPT's optimum of the five-link step: it
    stays there (objective to 1e-6 relative, angles to 1e-5 rad). Its steps shrink below
    sqpmethod's threshold before its 1e-10 tests are met (the regularised Hessian is not the
    Lagrangian's), so its status says so and the optimum is what is checked."""
    problem, guess, ipopt = loaded("five-link-walk", 7)
    by_ipopt = solve(problem, guess, ipopt, progress=False, check_discretisation=False)
    by_sqp = solve(problem, guess, progress=False, x0=by_ipopt.x, solver="sqpmethod", options={"qpsol": "hpipm"},
                   check_discretisation=False)
    assert by_sqp.status in ("Solve_Succeeded", "Search_Direction_Becomes_Too_Small"), by_sqp.status
    assert by_sqp.max_constraint_violation < 1e-8
    assert_same_optimum(by_sqp, by_ipopt, 1e-5, 1.0)


@dataclass(frozen=True)
class MeanHipAngle(Constraint):
    """A user constraint on the hip angle averaged over every node: one row reading all nodes."""

    name = "mean_hip_angle"
    mx_ready = True

    def add(self, problem, nodes, nlp):
        nlp.constrain(self.name, casadi.sum2(nodes.q[1, :]) / nodes.n, -1.0, 1.0, nodes=[0])


def test_a_constraint_reading_every_node_is_refused_for_fatrop_naming_its_module():
    """An average over the motion as one row would carry every node through the stages."""
    problem, guess, _ = loaded("downhill-walk", 12, "trapezoidal")
    problem.constraints.append(MeanHipAngle())
    with pytest.raises(st.ProblemError, match=rf"fatrop: the constraint of module 'mean_hip_angle' couples 12 nodes "
                                              rf"in one expression; .* at most {MAX_NODES_PER_ROW} nodes .*ipopt"):
        solve(problem, guess, progress=False, solver="fatrop")


def test_fatrop_refuses_b_splines_checkpoints_and_an_unknown_structure(tmp_path):
    """Control points are not nodes; checkpoints are IPOPT's and sqpmethod's; a structure is
    'manual' or 'auto'. Each refusal is one line naming what is wrong."""
    problem, guess, _ = loaded("downhill-walk", 12, "b_spline")
    with pytest.raises(st.ProblemError, match="'control_points' .* not per node .* solve with ipopt"):
        solve(problem, guess, progress=False, solver="fatrop")
    problem, guess, _ = loaded("downhill-walk", 12, "trapezoidal")
    with pytest.raises(st.SolverError, match="checkpoints are for ipopt and sqpmethod, not fatrop"):
        solve(problem, guess, progress=False, solver="fatrop", checkpoint=tmp_path / "c.json")
    with pytest.raises(st.SolverError,
                       match="fatrop: option 'structure': must be one of manual, auto, got str 'diagonal'"):
        solve(problem, guess, progress=False, solver="fatrop", options={"structure": "diagonal"})
    with pytest.raises(st.SolverError, match="fatrop: option 'mu_strategy': not an option of fatrop.*accepted: tol, "):
        solve(problem, guess, progress=False, solver="fatrop", options={"mu_strategy": "monotone"})


def test_a_problem_files_fatrop_options_are_checked_naming_the_file(tmp_path):
    """[solver.options] of fatrop: FATROP's options only, each of its kind, the file named."""
    text = (problems_folder() / "downhill-walk.toml").read_text().replace(
        "multistart = true", 'name = "fatrop"\noptions = {tol = "small"}')
    (tmp_path / "walk.toml").write_text(text.replace('urdf = "models/', f'urdf = "{problems_folder().parent}/models/'))
    with pytest.raises(st.ProblemError,
                       match=r"walk.toml: line \d+: solver.options.tol: must be a number, got str 'small'"):
        load_problem(tmp_path / "walk.toml")


def test_a_problem_file_chooses_fatrop():
    """[solver] name = "fatrop" (here its override) solves with FATROP and records it."""
    loaded_file = load_problem("downhill-walk", nodes=12, transcription="trapezoidal", solver="fatrop",
                               guess_amplitude=1 * DEGREE, guess_rate=3 * DEGREE)
    assert loaded_file.metadata["solver"]["name"] == "fatrop"
    solution = loaded_file.solve(progress=False, compiled=False)
    assert solution.solver == "fatrop" and solution.iterations > 0


def test_fatrop_refuses_a_multiphase_motion_in_one_line():
    """The stage-wise layout is of one phase's nodes: a multiphase motion is refused, naming it."""
    from spacetime.problem.multiphase import MultiphaseProblem, Phase
    from spacetime.solvers.multiphase import solve_multiphase

    problem, guess, _ = loaded("downhill-walk", 8, "trapezoidal")
    motion = MultiphaseProblem([Phase(problem, name="one")], name="motion")
    with pytest.raises(st.SolverError,
                       match="motion: fatrop solves single-phase problems .* solve this one with ipopt"):
        solve_multiphase(motion, [guess], progress=False, solver="fatrop")


def test_the_command_line_solves_with_fatrop_and_records_it(tmp_path, capsys):
    """`spacetime solve downhill-walk --solver fatrop`: the multistart's first start reaches the
    objective's lower bound 0 (the passive gait, certified as with IPOPT), and result.json says
    which solver and options produced it."""
    import json

    from spacetime.cli.commands import main

    out = tmp_path / "walk"
    code = main(["solve", "downhill-walk", "--solver", "fatrop", "--nodes", "25", "--quiet", "--no-report",
                 "--out", str(out)])
    stdout, stderr = capsys.readouterr()
    assert code == 0 and stdout == f"{out}\n", stderr
    metadata = json.loads((out / "result.json").read_text())
    assert metadata["solver"] == "fatrop" and metadata["success"] and metadata["certified_global_optimum"]
    assert metadata["problem_file"]["solver"]["name"] == "fatrop"
    assert metadata["objective"] < 1e-9


def test_casadis_structure_detection_finds_the_layouts_own_structure():
    """structure = "auto" (CasADi's detection from the Jacobian's sparsity) finds the stages the
    layout declares with "manual" (N, nx and nu equal), so FATROP makes the same run: the same
    iterations and, the arithmetic being the same, the same objective to rounding."""
    from spacetime.solvers.fatrop import fatrop_solver

    problem, guess, _ = loaded("downhill-walk", 12, "finite_differences")
    nlp, nodes = problem.build(guess, symbols=casadi.SX)
    runs = []
    for structure in ("manual", "auto"):
        nlpsol, layout, _ = fatrop_solver("walk", nlp, stage_nodes(nlp, nodes), {"structure": structure}, False, False)
        result = nlpsol(x0=layout.to_stagewise(nlp.x0), lbx=layout.lbx, ubx=layout.ubx, lbg=layout.lbg, ubg=layout.ubg)
        stats = nlpsol.stats()
        assert (stats["N"], stats["nx"], stats["nu"]) == (layout.stages - 1, list(layout.nx), list(layout.nu))
        runs.append((stats["iter_count"], float(result["f"])))
    assert runs[0][0] == runs[1][0] and runs[0][1] == pytest.approx(runs[1][1], rel=1e-12)


@pytest.mark.slow
def test_fatrop_stays_at_ipopts_optimum_of_solos_squat():
    """Solo-12's squat (free-flyer, four contacts, 11 nodes as in its file): IPOPT's optimum, then
    FATROP warm-started there (WARM_FATROP) stays at it: objective to 1e-6 relative, angles to
    1e-6 rad, constraints within 1e-8 (its iterates keep IPOPT's point to about 1e-8). FATROP
    does not certify it: it ends with LocalInfeasibility (from the file's guess too), which this
    test records as an expected failure rather than hiding it: it passes once FATROP succeeds.
    What was found (docs/performance.md, "FATROP and Solo's squat"): every iteration needs a
    large inertia correction; the rank-deficient equality rows are not the cause (made inactive,
    the run is the same); without rest at the last node (a stage without controls) it converges."""
    problem, guess, ipopt = loaded("solo-squat", 11)
    by_ipopt = solve(problem, guess, ipopt, progress=False, compiled=False, check_discretisation=False)
    assert by_ipopt.success, by_ipopt.status
    by_fatrop = solve(problem, guess, progress=False, x0=by_ipopt.x, solver="fatrop",
                      options={**WARM_FATROP, "max_iter": 60}, compiled=False, check_discretisation=False)
    assert by_fatrop.objective == pytest.approx(by_ipopt.objective, rel=1e-6)
    np.testing.assert_allclose(by_fatrop.q, by_ipopt.q, atol=1e-6)
    assert by_fatrop.max_constraint_violation < 1e-8
    if not by_fatrop.success:
        pytest.xfail(f"FATROP stays at IPOPT's optimum of Solo's squat but ends with {by_fatrop.status}")


def test_fatrop_refuses_hermite_simpson_with_interpolated_controls_naming_them():
    """With interpolate_controls, Hermite-Simpson's force-element controls are decisions at the
    mesh points only, not per node: the stage-wise layout refuses them in one line that says so
    (it used to name B-spline control points only)."""
    from spacetime.problem.forces import Muscles

    model = st.Model.from_osim(pathlib.Path(__file__).parent / "data" / "osim" / "muscle_arm.osim")
    problem = st.Problem(model=model, transcription=st.transcriptions.HermiteSimpson(5, interpolate_controls=True),
                         actuated=[], forces=[Muscles("muscles", ignore_tendon_compliance=True)],
                         constraints=[st.constraints.Duration(0.5, 0.5)],
                         objectives=[st.objectives.ControlSquared()])
    guess = st.Guess(q=np.zeros((1, 9)), dt=0.5 / 8)  # 5 mesh points and 4 midpoints
    with pytest.raises(st.ProblemError) as caught:
        solve(problem, guess, progress=False, solver="fatrop", compiled=False)
    message = str(caught.value)
    assert "\n" not in message and "not per node" in message and "interpolate_controls" in message, message
