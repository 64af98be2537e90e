"""Force elements with their own states and controls (spacetime.problem.forces) in every transcription.

The independent references: the closed-form solution of the activation ODE da/dt = (e - a) / T
at a fixed excitation, a(t) = e (1 - exp(-t / T)), and each scheme's own discrete solution of that
linear ODE in closed form (its stability function r(h / T): a_k = e (1 - r^k)); scipy's solve_ivp
(DOP853 at 1e-12) of the pendulum driven by peak * a(t); the harmonic oscillator's closed form
for a pendulum on a spring without gravity; and the same NLP written by hand without the element.
"""

import dataclasses
import math

import casadi
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import spacetime as st
from spacetime.problem.forces import FirstOrderTorque, ForceElement, JointSpring
from spacetime.problem.modules import Objective
from spacetime.transcriptions import BSpline, FiniteDifferences, HermiteSimpson, MultipleShooting, Trapezoidal
from spacetime.transcriptions.base import Guess

LENGTH, MASS, INERTIA, G = 1.0, 1.0, 1e-3, 9.81  # m, kg, kg m^2 about the bob's centre, m/s^2
PENDULUM = f"""<?xml version="1.0"?>
<robot name="pendulum"><link name="base"/>
  <link name="bob"><inertial><origin xyz="0 0 {-LENGTH}"/><mass value="{MASS}"/>
    <inertia ixx="{INERTIA}" ixy="0" ixz="0" iyy="{INERTIA}" iyz="0" izz="{INERTIA}"/>
  </inertial></link>
  <joint name="pivot" type="revolute"><parent link="base"/><child link="bob"/><axis xyz="0 1 0"/>
    <limit lower="-4" upper="4" effort="100" velocity="100"/></joint>
</robot>"""
PIVOT_INERTIA = MASS * LENGTH**2 + INERTIA
PEAK, TIME_CONSTANT, EXCITATION = 5.0, 0.1, 0.5  # N m, s, 1


@pytest.fixture(scope="module")
def pendulum():
    return st.Model.from_urdf(PENDULUM, root="fixed")


def motor(**changes):
    return FirstOrderTorque("motor", joint="pivot", **{"peak": PEAK, "time_constant": TIME_CONSTANT, "lower": 0.0,
                                                       "upper": 1.0, **changes})


def driven_release(model, transcription):
    """The pendulum from rest at the bottom, driven by the motor at a fixed excitation for 1 s:
    every decision is fixed by the dynamics (a forward simulation stated as an NLP)."""
    problem = st.Problem(model=model, transcription=transcription, actuated=[], forces=[motor()],
                         constraints=[st.constraints.Duration(1.0, 1.0),
                                      st.constraints.ControlBounds(".*/excitation", EXCITATION, EXCITATION),
                                      st.constraints.StateBounds("motor/activation", 0.0, 0.0, node="initial"),
                                      st.constraints.FixedState("initial", q=[0.0], v=[0.0])],
                         objectives=[st.objectives.ControlSquared()], name="driven release")
    guess = st.problem.linear_configuration_guess(problem, [0.0], [0.3], 1.0)
    return st.solvers.solve(problem, guess, progress=False, check_discretisation=False)


def pendulum_reference():
    """scipy's solve_ivp of I theta'' = peak e (1 - exp(-t / T)) - m g L sin(theta) from rest."""
    def rate(t, y):
        return [y[1], (PEAK * EXCITATION * (1 - math.exp(-t / TIME_CONSTANT)) - MASS * G * LENGTH * math.sin(y[0]))
                / PIVOT_INERTIA]
    return solve_ivp(rate, (0.0, 1.0), [0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)


def rk4(w):
    return 1 + w + w**2 / 2 + w**3 / 6 + w**4 / 24


# Each scheme's one-step factor for a' = -a / T over h (z = h / T): the trapezoidal rule's (also
# the finite differences' rule for element states), Hermite-Simpson's (2, 2) Pade approximant of
# exp(-z), and multiple shooting's two RK4 substeps.
STEP_FACTORS = {
    "finite-differences": lambda z: (1 - z / 2) / (1 + z / 2),
    "trapezoidal": lambda z: (1 - z / 2) / (1 + z / 2),
    "hermite-simpson": lambda z: (1 - z / 2 + z**2 / 12) / (1 + z / 2 + z**2 / 12),
    "multiple-shooting": lambda z: rk4(-z / 2) ** 2,
}
SCHEMES = [(FiniteDifferences, 2), (Trapezoidal, 2), (HermiteSimpson, 4), (MultipleShooting, 4)]


@pytest.mark.parametrize("scheme, order", SCHEMES, ids=[s.name for s, _ in SCHEMES])
def test_activation_and_motion_match_closed_form_and_solve_ivp(pendulum, scheme, order):
    """(a) With the excitation fixed, the transcribed activation is the scheme's own discrete
    solution of a' = (e - a) / T in closed form (e (1 - r^k), to IPOPT's tolerance: 1e-7) and the
    exponential e (1 - exp(-t / T)) to O(h^order); the pendulum's angle is solve_ivp's to
    O(h^order): doubling the intervals divides both errors by at least 2^order / 1.5 (measured:
    3.9-4.1 for the second-order schemes, 13-17 for the fourth-order ones), and at 40 intervals
    they are below 1e-2 rad (measured 1e-3 to 2e-7)."""
    reference = pendulum_reference()
    errors = []
    for intervals in (20, 40):
        mesh_points = intervals + 1
        solution = driven_release(pendulum, scheme(mesh_points))
        assert solution.success, solution.status
        t, a = solution.t, solution.state("motor/activation")
        mesh = t if scheme is not HermiteSimpson else t[0::2]
        h = 1.0 / intervals
        discrete = EXCITATION * (1 - STEP_FACTORS[scheme.name](h / TIME_CONSTANT) ** np.arange(mesh.size))
        on_mesh = a if scheme is not HermiteSimpson else a[0::2]
        assert np.abs(on_mesh - discrete).max() < 1e-7
        assert np.all(solution.control("motor/excitation") == pytest.approx(EXCITATION, abs=1e-9))
        errors.append((np.abs(a - EXCITATION * (1 - np.exp(-t / TIME_CONSTANT))).max(),
                       np.abs(solution.q[:, 0] - reference.sol(t)[0]).max()))
    (activation_coarse, angle_coarse), (activation_fine, angle_fine) = errors
    assert activation_coarse / activation_fine > 2**order / 1.5
    assert angle_coarse / angle_fine > 2**order / 1.5
    assert angle_fine < 1e-2


def swing_up(model, transcription):
    """The pendulum from rest at the bottom to rest at the top in 2 s, driven only through the
    first-order motor (peak 10 N m, T = 50 ms), minimising the integral of squared excitation."""
    problem = st.Problem(model=model, transcription=transcription, actuated=[],
                         forces=[FirstOrderTorque("motor", joint="pivot", peak=10.0, time_constant=0.05)],
                         constraints=[st.constraints.Duration(2.0, 2.0),
                                      st.constraints.FixedState("initial", q=[0.0], v=[0.0]),
                                      st.constraints.FixedState("final", q=[math.pi], v=[0.0]),
                                      st.constraints.StateBounds(".*", 0.0, 0.0, node="initial")],
                         objectives=[st.objectives.ControlSquared()], name="swing-up")
    guess = st.problem.linear_configuration_guess(problem, [0.0], [math.pi], 2.0)
    return problem, st.solvers.solve(problem, guess, progress=False)


def test_every_transcription_solves_the_swing_up_alike(pendulum):
    """(b) Every transcription solves the motor-driven swing-up from the same guess, and they agree
    to their discretisation error: at 80 intervals each objective is within 0.5% of
    Hermite-Simpson's (fourth order: its own error is ~1e-5 of it; measured differences 0.02-0.2%,
    largest for the finite differences) and the angle at mid-motion within 0.03 rad (measured
    0.001-0.02, the B-spline's control points making it the farthest); each solution's
    re-integration with the element's dynamics (the discretisation error, which includes the
    activation state) stays below 1e-3 rad."""
    found = {}
    for transcription in (FiniteDifferences(81), Trapezoidal(81), HermiteSimpson(41), MultipleShooting(81),
                          BSpline(81, control_points=40)):
        problem, solution = swing_up(pendulum, transcription)
        assert solution.success, (transcription.name, solution.status)
        assert solution.discretisation_error is not None and solution.discretisation_error.max_q < 1e-3
        assert solution.discretisation_error.max_x is not None
        found[transcription.name] = (solution.objective, float(np.interp(1.0, solution.t, solution.q[:, 0])))
    reference_objective, reference_angle = found["hermite-simpson"]
    for name, (objective, angle) in found.items():
        assert objective == pytest.approx(reference_objective, rel=5e-3), name
        assert angle == pytest.approx(reference_angle, abs=0.03), name


def test_spring_without_gravity_is_a_harmonic_oscillator(pendulum):
    """(d) A spring element (no states: tau = -k (q - q0)) on the pendulum without gravity and
    without motors: released at rest from q0 + 0.2 rad, the angle is q0 + 0.2 cos(omega t),
    omega = sqrt(k / I_pivot) (closed form), to Hermite-Simpson's O(h^4): 1e-5 rad at 40
    intervals over one period (measured 9e-7)."""
    model = st.Model.from_urdf(PENDULUM, root="fixed")
    model.gravity = np.zeros(3)
    stiffness, rest = 4.0, 0.3
    omega = math.sqrt(stiffness / PIVOT_INERTIA)
    duration = 2 * math.pi / omega
    problem = st.Problem(model=model, transcription=HermiteSimpson(41), actuated=[],
                         forces=[JointSpring("spring", joint="pivot", stiffness=stiffness, rest=rest)],
                         constraints=[st.constraints.Duration(duration, duration),
                                      st.constraints.FixedState("initial", q=[rest + 0.2], v=[0.0])],
                         objectives=[st.objectives.TorqueSquared()])
    guess = st.problem.linear_configuration_guess(problem, [rest + 0.2], [rest + 0.2], duration)
    solution = st.solvers.solve(problem, guess, progress=False)
    assert solution.success
    assert np.abs(solution.q[:, 0] - (rest + 0.2 * np.cos(omega * solution.t))).max() < 1e-5
    assert solution.states == {} and solution.controls == {}
    assert np.abs(solution.element_tau[:, 0] + stiffness * (solution.q[:, 0] - rest)).max() < 1e-9


@dataclasses.dataclass(frozen=True)
class SpringMotorSquared(Objective):
    """The motor effort of a pendulum on a spring, written by hand without a force element: the
    motor supplies tau_ID - (-k (q - q0)), so the objective is sum (tau_ID + k (q - q0))^2."""

    stiffness: float = 0.0
    rest: float = 0.0
    name = "spring_motor_squared"

    def add(self, problem, nodes, nlp):
        q = nodes.q[0, list(nodes.dynamics_nodes)]
        nlp.minimize(self.name, casadi.sum2((nodes.tau[0, :] + self.stiffness * (q - self.rest)) ** 2))


@pytest.mark.parametrize("scheme", [Trapezoidal, FiniteDifferences], ids=["trapezoidal", "finite-differences"])
def test_spring_element_gives_the_hand_written_optimum(pendulum, scheme):
    """(d) The motor-driven swing-up of a pendulum on a spring with the spring as a force element
    (TorqueSquared then reads the motor torque) and with the spring written by hand into the
    objective (tau_ID + k (q - q0))^2 over a problem without elements: the same NLP, so the same
    optimum and motion to the solver's tolerance (1e-6 in the objective and the angles)."""
    stiffness, rest = 8.0, 1.0
    common = dict(model=pendulum, transcription=scheme(30),
                  constraints=[st.constraints.Duration(1.5, 1.5), st.constraints.FixedState("initial", q=[0.0], v=[0.0]),
                               st.constraints.FixedState("final", q=[math.pi], v=[0.0])])
    with_element = st.Problem(**common, forces=[JointSpring("spring", joint="pivot", stiffness=stiffness, rest=rest)],
                              objectives=[st.objectives.TorqueSquared()])
    by_hand = st.Problem(**common, objectives=[SpringMotorSquared(stiffness=stiffness, rest=rest)])
    guess = st.problem.linear_configuration_guess(with_element, [0.0], [math.pi], 1.5)
    a, b = (st.solvers.solve(p, guess, progress=False, check_discretisation=False) for p in (with_element, by_hand))
    assert a.success and b.success
    assert a.objective == pytest.approx(b.objective, rel=1e-6)
    assert np.abs(a.q - b.q).max() < 1e-6
    # the element's problem reports the motor torque: inverse dynamics minus the spring's torque
    spring = -stiffness * (a.q[:, 0] - rest)
    inverse = np.array([float(pendulum.inverse_dynamics(q, v, acc)) for q, v, acc in zip(a.q, a.v, a.a)])
    nodes = list(a.dynamics_nodes)
    assert np.abs(a.tau[nodes, 0] - (inverse[nodes] - spring[nodes])).max() < 1e-6


def test_quantities_and_names_on_the_nodes(pendulum):
    """Modules read element states, controls and quantities by name: the motor's torque quantity
    is peak times its activation, symbolically at every node (checked by evaluating both at a
    random decision vector)."""
    problem = st.Problem(model=pendulum, transcription=Trapezoidal(10), actuated=[], forces=[motor()],
                         objectives=[st.objectives.ControlSquared()])
    nlp, nodes = problem.build(st.problem.linear_configuration_guess(problem, [0.0], [1.0], 1.0))
    assert nodes.state_names == ("motor/activation",) and nodes.control_names == ("motor/excitation",)
    x = np.random.default_rng(1).uniform(-1, 1, nlp.x.shape[0])
    torque, activation = casadi.Function("f", [nlp.x], [nodes.quantity("motor/torque"), nodes.state("motor/activation")])(x)
    assert np.allclose(np.array(torque), PEAK * np.array(activation), rtol=1e-14, atol=0)
    assert nodes.u.shape == (1, 10) and nodes.element_tau.shape == (1, 10)


def test_guess_of_states_and_controls(pendulum):
    """A Guess's x and u start the element decisions (clipped to the element's bounds); the default
    is the element's state guess and the middle of its control bounds."""
    problem = st.Problem(model=pendulum, transcription=Trapezoidal(5), actuated=[], forces=[motor(lower=-1.0)],
                         objectives=[st.objectives.ControlSquared()])
    guess = st.problem.linear_configuration_guess(problem, [0.0], [1.0], 1.0)
    nlp, _ = problem.build(guess)
    starts = {name: start for name, _, _, _, start in nlp.variables}
    assert np.all(starts["x"] == 0.0) and np.all(starts["u"] == 0.0)
    nlp, _ = problem.build(dataclasses.replace(guess, x=np.full((1, 5), 2.0), u=np.full((1, 5), 0.25)))
    starts = {name: start for name, _, _, _, start in nlp.variables}
    assert np.all(starts["x"] == 1.0) and np.all(starts["u"] == 0.25)
    with pytest.raises(st.ProblemError, match=r"^initial guess u has shape \(1, 4\), expected \(1, 5\)"):
        problem.build(dataclasses.replace(guess, u=np.zeros((1, 4))))


def test_control_squared_exponent_and_displacement(pendulum):
    """ControlSquared integrates |u|^p by the quadrature over every node: a constant control c
    over duration T gives T c^p (trapezoidal rule, exact for a constant), divided by the
    coordinate's displacement when asked; declared lower bound 0 (None when divided)."""
    problem = st.Problem(model=pendulum, transcription=Trapezoidal(6), actuated=[], forces=[motor(lower=-1.0)],
                         objectives=[st.objectives.ControlSquared(exponent=3),
                                     st.objectives.ControlSquared(divide_by_displacement="pivot", weight=2.0)])
    nlp, nodes = problem.build(st.problem.linear_configuration_guess(problem, [0.0], [1.0], 1.0))
    values = {"duration": 2.0, "q": np.linspace(0.5, 1.25, 6)[None, :], "u": np.full((1, 6), -0.6)}
    x = np.concatenate([np.broadcast_to(values.get(name, 0.1), symbol.shape).ravel(order="F")
                        for name, symbol, *_ in nlp.variables])
    f = float(casadi.Function("f", [nlp.x], [nlp.f])(x))
    assert f == pytest.approx(2.0 * 0.6**3 + 2.0 * 2.0 * 0.36 / 0.75, rel=1e-12)
    assert st.objectives.ControlSquared().lower_bound(problem) == 0.0
    assert st.objectives.ControlSquared(divide_by_displacement="pivot").lower_bound(problem) is None
    with pytest.raises(st.ProblemError, match="^control_squared: exponent must be an integer >= 2, got 1.5$"):
        st.objectives.ControlSquared(exponent=1.5)


class WrongSizes(ForceElement):
    pass


@dataclasses.dataclass(frozen=True)
class BadElement(ForceElement):
    """An element whose declarations can be made wrong one at a time."""

    xdot_size: int = 1
    bounds_size: int = 1

    def states(self, model):
        return [f"{self.name}/s"]

    def state_bounds(self, model):
        return np.zeros(self.bounds_size), np.ones(self.bounds_size)

    def dynamics(self, model):
        q, v, x, u = (casadi.SX.sym(k, n) for k, n in (("q", model.nq), ("v", model.nv), ("x", 1), ("u", 0)))
        return casadi.Function("bad", [q, v, x, u], [casadi.SX.zeros(self.xdot_size), casadi.SX.zeros(model.nv)])


def test_bad_input_is_refused_in_one_line(pendulum):
    """Each error a user can reach names the element, the name or the sizes."""
    def build(*forces, transcription=None, constraints=()):
        problem = st.Problem(model=pendulum, transcription=transcription or Trapezoidal(5), actuated=[],
                             forces=list(forces), constraints=list(constraints), objectives=[st.objectives.TorqueSquared()],
                             name="p")
        return problem.build(st.problem.linear_configuration_guess(problem, [0.0], [1.0], 1.0))

    with pytest.raises(st.ProblemError, match="^p: two force elements are named 'motor'; names must be unique$"):
        build(motor(), motor())
    with pytest.raises(st.ProblemError, match=r"^force element 'b': dynamics gives outputs of sizes \[2, 1\]; "
                                              r"expected \(xdot, tau\) of sizes \[1, 1\] \(1 states, nv = 1\)$"):
        build(BadElement("b", xdot_size=2))
    with pytest.raises(st.ProblemError, match="^force element 'b': state lower bounds has 3 values for 1 states$"):
        build(BadElement("b", bounds_size=3))
    with pytest.raises(st.ProblemError, match="^p: 'spring' in forces is not a force element"):
        build("spring")
    with pytest.raises(st.ProblemError, match="^force element 'm': joint 'knee' is not a one-DoF joint of the model; "
                                              "joints: pivot$"):
        build(FirstOrderTorque("m", joint="knee"))
    with pytest.raises(st.ProblemError, match="^force element 'm': time_constant must be positive"):
        FirstOrderTorque("m", joint="pivot", time_constant=0.0)
    with pytest.raises(st.ProblemError, match="^state_bounds: pattern 'soleus.*' matches no force-element state; "
                                              "states: motor/activation$"):
        build(motor(), constraints=[st.constraints.StateBounds("soleus.*", 0.0, 1.0)])
    _, nodes = build(motor())
    with pytest.raises(st.ProblemError, match="^no force-element state 'soleus/activation'; states: motor/activation$"):
        nodes.state("soleus/activation")
    with pytest.raises(st.ProblemError, match="^no force-element control 'x'; controls: motor/excitation$"):
        nodes.control("x")
    with pytest.raises(st.ProblemError, match="^no force-element quantity 'x'; quantities: motor/torque$"):
        nodes.quantity("x")


def test_a_transcription_without_force_support_is_refused(pendulum):
    """A scheme written before force elements (no `supports_forces`) is refused at construction,
    naming it and the schemes that integrate element states."""
    @dataclasses.dataclass(frozen=True)
    class Plain(FiniteDifferences):
        name = "plain"
        supports_forces = False

    with pytest.raises(st.ProblemError, match="^p: transcription 'plain' does not integrate force elements' states; "
                                              "the built-in transcriptions do"):
        st.Problem(model=pendulum, transcription=Plain(10), actuated=[], forces=[motor()],
                   objectives=[st.objectives.TorqueSquared()], name="p")


def test_no_elements_leaves_the_nodes_as_they_were(pendulum):
    """(c) Without force elements the transcription is called as before (no `forces` argument)
    and the nodes carry no element fields: the existing suite pins the optima themselves."""
    calls = []

    @dataclasses.dataclass(frozen=True)
    class Recording(Trapezoidal):
        def transcribe(self, model, nlp, guess, dt_bounds):  # the pre-forces signature
            calls.append(True)
            return super().transcribe(model, nlp, guess, dt_bounds)

    problem = st.Problem(model=pendulum, transcription=Recording(5), objectives=[st.objectives.TorqueSquared()])
    _, nodes = problem.build(st.problem.linear_configuration_guess(problem, [0.0], [1.0], 1.0))
    assert calls and nodes.x is None and nodes.element_tau is None and nodes.state_names == ()
    assert isinstance(Guess(q=np.zeros((1, 2)), dt=1.0).x, type(None))


def test_results_folders_and_exports_carry_states_and_controls(pendulum, tmp_path):
    """A solve's results folder holds the element states and controls by name (trajectory.npz x and
    u, result.json's arrays naming the columns, trajectory.csv's x[...] and u[...] columns), read
    back equal to the solution's, and the .mot export has a column for each after the
    coordinates; the discretisation error's record gains the states' error."""
    from spacetime.io.export import opensim_motion
    from spacetime.io.metadata import solution_results

    solution = driven_release(pendulum, Trapezoidal(11))
    solution = st.solvers.solution.with_discretisation_error(
        st.Problem(model=pendulum, transcription=Trapezoidal(11), actuated=[], forces=[motor()],
                   objectives=[st.objectives.ControlSquared()]), solution)
    metadata, trajectory = solution_results(solution, model=pendulum)
    assert "max_x" in metadata["discretisation_error"]
    folder = st.write_results(tmp_path / "run", metadata, trajectory)
    results = st.load_results(folder)
    assert list(results.states) == ["motor/activation"] and list(results.controls) == ["motor/excitation"]
    assert np.array_equal(results.states["motor/activation"], solution.state("motor/activation"))
    assert np.array_equal(results.controls["motor/excitation"], solution.control("motor/excitation"))
    assert results["arrays"]["x"]["columns"] == ["motor/activation"]
    header = (folder / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[-2:] == ["x[motor/activation] (1)", "u[motor/excitation] (1)"]
    motion = opensim_motion(results.trajectory, pendulum).splitlines()
    labels = motion[motion.index("endheader") + 1].split("\t")
    assert labels == ["time", "pivot", "motor/activation", "motor/excitation"]
    last = [float(value) for value in motion[-1].split("\t")]
    assert last[2] == pytest.approx(solution.state("motor/activation")[-1], rel=1e-11)
    assert math.radians(last[1]) == pytest.approx(solution.q[-1, 0], rel=1e-10)


def test_results_without_elements_have_no_element_arrays(pendulum, tmp_path):
    """A folder of a problem without force elements is as before: no x or u in trajectory.npz or
    result.json's arrays, and reading it gives no states."""
    from spacetime.io.metadata import solution_results

    problem = st.Problem(model=pendulum, transcription=Trapezoidal(8),
                         constraints=[st.constraints.Duration(1.0, 1.0)], objectives=[st.objectives.TorqueSquared()])
    solution = st.solvers.solve(problem, st.problem.linear_configuration_guess(problem, [0.0], [1.0], 1.0),
                                progress=False)
    folder = st.write_results(tmp_path / "run", *solution_results(solution, model=pendulum))
    with np.load(folder / "trajectory.npz") as stored:
        assert sorted(stored.files) == ["a", "q", "t", "tau", "v"]
    results = st.load_results(folder)
    assert "x" not in results["arrays"] and results.states == {} and results.trajectory.x is None


def test_a_guess_from_a_solution_carries_states_and_controls(pendulum):
    """guess_from_solution resamples the element states and controls onto another transcription's
    nodes (linear interpolation of the solved values: exact at coinciding instants), so that a
    re-solve (mesh refinement, another scheme) starts from the solved activation."""
    solution = driven_release(pendulum, Trapezoidal(11))
    problem = st.Problem(model=pendulum, transcription=HermiteSimpson(11), actuated=[], forces=[motor()],
                         objectives=[st.objectives.ControlSquared()])
    guess = st.problem.guess_from_solution(solution, problem)
    assert guess.x.shape == (1, 21) and guess.u.shape == (1, 21)
    assert np.allclose(guess.x[0, 0::2], solution.state("motor/activation"), rtol=0, atol=1e-15)
    assert np.allclose(guess.u, EXCITATION, atol=1e-9)


def test_state_periodicity_plain_and_mirrored(pendulum):
    """StatePeriodicity makes each matching state end where it starts, or with `mirror` where its
    left/right partner starts (found by the mirror map's name rules): the block's rows are
    x_r(last) - x_l(first) and x_l(last) - x_r(first), checked at a random decision vector; a
    state without a partner is its own."""
    elements = [FirstOrderTorque(name, joint="pivot") for name in ("hip_r", "hip_l", "trunk")]
    for mirror, partners in ((False, [0, 1, 2]), (True, [1, 0, 2])):
        problem = st.Problem(model=pendulum, transcription=Trapezoidal(6), actuated=[], forces=elements,
                             constraints=[st.constraints.StatePeriodicity(mirror=mirror)],
                             objectives=[st.objectives.ControlSquared()])
        nlp, nodes = problem.build(st.problem.linear_configuration_guess(problem, [0.0], [1.0], 1.0))
        (block,) = [b for b in nlp.blocks if b.module == "state_periodicity"]
        decision = np.random.default_rng(2).uniform(-1, 1, nlp.x.shape[0])
        g, x = (np.array(value) for value in casadi.Function("g", [nlp.x], [nlp.g, nodes.x])(decision))
        assert np.allclose(g[block.start:block.start + block.rows, 0], x[:, -1] - x[partners, 0], rtol=0, atol=1e-15)


def test_multiphase_results_concatenate_the_phases_states():
    """A multiphase results folder stacks the phases' element states and controls like q (phases
    with the same names), and leaves them out when the phases' names differ."""
    from spacetime.io.metadata import element_columns, phase_element_columns

    class Phase:
        def __init__(self, n, names):
            self.t = np.arange(n, dtype=float)
            self.states = {name: np.full(n, i + 1.0) for i, name in enumerate(names)}
            self.controls = {"c": np.zeros(n)}
            self.element_tau = np.zeros((n, 1))

    stacked = phase_element_columns([Phase(3, ["a", "b"]), Phase(2, ["a", "b"])])
    assert stacked["x"].shape == (5, 2) and stacked["state_names"] == ["a", "b"]
    assert np.array_equal(stacked["x"][:, 1], np.full(5, 2.0))
    assert phase_element_columns([Phase(3, ["a"]), Phase(2, ["b"])]) == {}
    assert element_columns(Phase(2, ["a"]))["u"].shape == (2, 1)


@pytest.mark.parametrize("scheme", [Trapezoidal, HermiteSimpson, MultipleShooting],
                         ids=["trapezoidal", "hermite-simpson", "multiple-shooting"])
def test_activation_on_an_uneven_mesh_follows_each_interval_s_own_step(pendulum, scheme):
    """On an uneven mesh each interval of length h_k advances the activation by its own factor:
    a_k+1 - e = (a_k - e) r(h_k / T), the product over the intervals in closed form (to IPOPT's
    tolerance, 1e-7), so the element states use the mesh's interval lengths, not the mean dt."""
    mesh = tuple(float(x) for x in np.linspace(0.0, 1.0, 13) ** 1.5)
    solution = driven_release(pendulum, scheme(13, mesh=mesh))
    assert solution.success
    activation = solution.state("motor/activation")
    on_mesh = activation[0::2] if scheme is HermiteSimpson else activation
    factors = STEP_FACTORS[scheme.name](np.diff(mesh) / TIME_CONSTANT)
    expected = EXCITATION * (1 - np.concatenate([[1.0], np.cumprod(factors)]))
    assert np.abs(on_mesh - expected).max() < 1e-7


ROD = """<robot name="rod"><link name="rod"><inertial><origin xyz="0 0 0.5"/><mass value="1"/>
<inertia ixx="0.08" iyy="0.08" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
<link name="foot"/><joint name="foot_mount" type="fixed"><parent link="rod"/><child link="foot"/>
<origin xyz="0 0 0"/></joint></robot>"""


@dataclasses.dataclass(frozen=True)
class TiltSpring(ForceElement):
    """A torsional spring on a planar base's rotation (tau = -k q_ry), written outside the package:
    an element need not act on a one-DoF joint."""

    stiffness: float = 0.0

    def dynamics(self, model):
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        tau = casadi.vertcat(0, 0, -self.stiffness * q[2])
        return casadi.Function("tilt_spring", [q, v, casadi.SX.sym("x", 0), casadi.SX.sym("u", 0)],
                               [casadi.SX(0, 1), tau])


def test_an_element_beside_a_contact_holds_a_tilted_rod_in_equilibrium():
    """Newton's laws with both: a 1 m rod (1 kg, centre of mass 0.5 m up) standing on its foot
    (a contact), tilted by 0.3 rad, no motors, held by a torsional spring element whose stiffness
    balances gravity's moment about the foot, k theta = m g l_c sin(theta) (closed form). Left at
    rest it stays there (to IPOPT's tolerance, 1e-8 rad) and the ground carries its weight, f_z =
    m g, with no friction force; with half that stiffness it falls."""
    model = st.Model.from_urdf(ROD, root="planar-xz")
    tilt, g = 0.3, 9.81
    stiffness = 1.0 * g * 0.5 * math.sin(tilt) / tilt

    def solve(k):
        problem = st.Problem(model=model, transcription=Trapezoidal(8), contacts=[st.Contact("foot", mu=1.0)],
                             forces=[TiltSpring("spring", stiffness=k)], objectives=[st.objectives.TorqueSquared()],
                             constraints=[st.constraints.FixedState("initial", q=[0.0, 0.0, tilt], v=[0.0, 0.0, 0.0]),
                                          st.constraints.Duration(0.5, 0.5)])
        guess = st.Guess(q=np.repeat(np.array([[0.0], [0.0], [tilt]]), 8, axis=1), dt=0.5 / 7)
        return st.solve(problem, guess, progress=False, check_discretisation=False)

    held = solve(stiffness)
    assert held.success
    assert np.abs(held.q[:, 2] - tilt).max() < 1e-8
    np.testing.assert_allclose(held.forces["foot"], np.tile([0.0, g], (8, 1)), atol=1e-7)
    np.testing.assert_allclose(held.element_tau[:, 2], -stiffness * tilt, atol=1e-8)
    falling = solve(stiffness / 2)
    assert falling.success and falling.q[-1, 2] > tilt + 0.01


def test_element_states_carry_over_multiphase_transitions(pendulum):
    """The driven release cut into two phases of 0.5 s joined by the identity: the activation
    carries over the transition by name, so over both phases it is the trapezoidal rule's one
    discrete solution e (1 - r^k) (to IPOPT's tolerance); without the carry-over the second
    phase's initial activation would be free."""
    def half(name):
        problem = st.Problem(model=pendulum, transcription=Trapezoidal(11), actuated=[], forces=[motor()], name=name,
                             constraints=[st.constraints.Duration(0.5, 0.5),
                                          st.constraints.ControlBounds(".*", EXCITATION, EXCITATION)]
                             + ([st.constraints.StateBounds(".*", 0.0, 0.0, node="initial"),
                                 st.constraints.FixedState("initial", q=[0.0], v=[0.0])] if name == "first" else []),
                             objectives=[st.objectives.ControlSquared()])
        return problem, st.problem.linear_configuration_guess(problem, [0.0], [0.3], 0.5)

    (first, g1), (second, g2) = half("first"), half("second")
    motion = st.MultiphaseProblem([st.Phase(first, transition="identity"), st.Phase(second, transition="identity")])
    nlp, _, _ = motion.build([g1, g2])
    assert [b.module for b in nlp.blocks if b.module.startswith("transition states")] == ["transition states(first -> second)"]
    solution = st.solvers.solve_multiphase(motion, [g1, g2], progress=False)
    assert solution.success
    activation = np.concatenate([solution.phases[0].state("motor/activation"), solution.phases[1].state("motor/activation")[1:]])
    r = STEP_FACTORS["trapezoidal"](0.05 / TIME_CONSTANT)
    assert np.abs(activation - EXCITATION * (1 - r ** np.arange(21))).max() < 1e-7


def test_the_report_plots_the_element_states(pendulum, tmp_path):
    """A results folder with force elements gets the element_states plot (states solid, controls
    dashed), one curve per state and control holding the folder's values; one without elements
    does not."""
    from spacetime.io.metadata import solution_results
    from spacetime.views import plots

    solution = driven_release(pendulum, Trapezoidal(11))
    results = st.load_results(st.write_results(tmp_path / "run", *solution_results(solution, model=pendulum)))
    assert "element_states" in plots.plots_for(results)
    (axes,) = plots.element_states(results).axes
    lines = {line.get_label(): line for line in axes.get_lines()}
    assert set(lines) == {"motor/activation", "motor/excitation"}
    assert np.array_equal(lines["motor/activation"].get_ydata(), solution.state("motor/activation"))
    assert lines["motor/excitation"].get_linestyle() == "--"
