"""Compliant tendons in problems: `Muscles` with each tendon's normalised force F~T as a state, its
time derivative as a control and the fibre-tendon equilibrium as a residual (Moco's implicit form),
and the residual hook of force elements that carries it (`ForceElement.residuals`).

The independent references are written here, from De Groote et al. (2016) with OpenSim's constants
and from the geometry of the test models, in NumPy, without spacetime's muscle code: the forearm
of tests/data/osim/muscle_arm.osim (a pin, two straight muscles) simulated by scipy's solve_ivp with
the equilibrium solved for dF~T/dt by a root finder at every step (as OpenSim's implicit form
states it); a mass hanging from one muscle, whose static equilibrium has tendon force m g; and
the rigid-tendon optimum, which a stiff tendon approaches.
"""

import dataclasses
import math

import casadi
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import spacetime as st
from spacetime.problem.forces import Muscles
from spacetime.transcriptions import FiniteDifferences, HermiteSimpson, MultipleShooting, Trapezoidal

DATA = __import__("pathlib").Path(__file__).parent / "data" / "osim"
ARM = DATA / "muscle_arm.osim"

# --- the DeGroote-Fregly 2016 curves with OpenSim's constants, typed here ------------------------
B = ((0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
     (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
     (0.1, 1.0, 0.353553390593274, 0.0))
D = (-0.3211346127989808, -8.149, -0.374, 0.8825327733249912)
C1, C2, C3 = 0.2, 1.0, 0.2


@dataclasses.dataclass(frozen=True)
class Muscle:
    """One muscle's parameters (those of muscle_arm.osim unless changed) and its curves in NumPy."""

    max_isometric_force: float = 300.0
    optimal_fiber_length: float = 0.1
    tendon_slack_length: float = 0.11
    pennation_angle_at_optimal: float = 0.1
    fiber_damping: float = 0.01
    max_contraction_velocity: float = 10.0
    tendon_strain: float = 0.049
    activation_time_constant: float = 0.015
    deactivation_time_constant: float = 0.060
    smoothing: float = 10.0

    @property
    def k_tendon(self):
        return math.log((1 + C3) / C1) / (1 + self.tendon_strain - C2)

    def active_force_length(self, length):
        return sum(b1 * math.exp(-0.5 * (length - b2) ** 2 / (b3 + b4 * length) ** 2) for b1, b2, b3, b4 in B)

    @staticmethod
    def passive_force_length(length):
        offset = math.exp(4 * (0.2 - 1) / 0.6)
        return (math.exp(4 * (length - 1) / 0.6) - offset) / (math.exp(4) - offset)

    @staticmethod
    def force_velocity(velocity):
        t = D[1] * velocity + D[2]
        return D[0] * math.log(t + math.sqrt(t * t + 1)) + D[3]

    def tendon_length(self, force):
        """Normalised tendon length at normalised tendon force (the tendon curve's inverse)."""
        return math.log((force + C3) / C1) / self.k_tendon + C2

    def fibre(self, muscle_tendon_length, force):
        """Normalised fibre length and cos(pennation) with the tendon at normalised force `force`."""
        along = muscle_tendon_length - self.tendon_slack_length * self.tendon_length(force)
        width = self.optimal_fiber_length * math.sin(self.pennation_angle_at_optimal)
        length = math.hypot(along, width)
        return length / self.optimal_fiber_length, along / length

    def residual(self, muscle_tendon_length, lengthening_velocity, activation, force, derivative):
        """F~T minus the fibre force along the tendon (normalised), the tendon's velocity from dF~T/dt."""
        length, cos = self.fibre(muscle_tendon_length, force)
        slope = C1 * self.k_tendon * math.exp(self.k_tendon * (self.tendon_length(force) - C2))
        tendon_velocity = self.tendon_slack_length * derivative / slope
        velocity = (lengthening_velocity - tendon_velocity) * cos / (self.max_contraction_velocity
                                                                     * self.optimal_fiber_length)
        fibre = (activation * self.active_force_length(length) * self.force_velocity(velocity)
                 + self.passive_force_length(length) + self.fiber_damping * velocity)
        return force - fibre * cos

    def derivative(self, muscle_tendon_length, lengthening_velocity, activation, force):
        """dF~T/dt that balances fibre and tendon: the residual's root (it rises with dF~T/dt). Beyond
        +-1e5 /s (only at the integrator's trial states) the nearer end."""
        def residual(d):
            return self.residual(muscle_tendon_length, lengthening_velocity, activation, force, d)
        low, high = residual(-1e5), residual(1e5)
        if low * high > 0:
            return -1e5 if abs(low) < abs(high) else 1e5
        return brentq(residual, -1e5, 1e5, xtol=1e-13, rtol=1e-15)

    def static_force(self, muscle_tendon_length, activation):
        """F~T at rest (dF~T/dt = 0, no motion), by bisection over [0, 5] as OpenSim's
        computeInitialFiberEquilibrium."""
        return brentq(lambda f: self.residual(muscle_tendon_length, 0.0, activation, f, 0.0), 0.0, 5.0,
                      xtol=1e-15, rtol=1e-15)

    def activation_rate(self, excitation, activation):
        f = 0.5 * math.tanh(self.smoothing * (excitation - activation))
        z = 0.5 + 1.5 * activation
        return ((f + 0.5) / (self.activation_time_constant * z)
                + (0.5 - f) * z / self.deactivation_time_constant) * (excitation - activation)


# --- the forearm: a pin about z, a flexor and an extensor ----------------------------------------
ORIGINS = {"flexor": (0.04, 0.15), "extensor": (-0.04, 0.15)}  # on the ground (m)
INSERTIONS = {"flexor": (0.02, -0.06), "extensor": (-0.02, -0.06)}  # on the forearm (m)
FOREARM_MASS, FOREARM_COM, FOREARM_IZZ, GRAVITY = 1.5, 0.15, 0.012, 9.81
EXCITATIONS = {"flexor": 0.3, "extensor": 0.2}
START_ACTIVATION, RELEASE = 0.05, 0.3  # both muscles' activation at the start; the release's duration (s)


def path(name, angle, speed):
    """A straight muscle's length, lengthening velocity and moment arm (-dl/dq) at the elbow angle."""
    (ox, oy), (rx, ry) = ORIGINS[name], INSERTIONS[name]
    c, s = math.cos(angle), math.sin(angle)
    dx, dy = c * rx - s * ry - ox, s * rx + c * ry - oy
    length = math.hypot(dx, dy)
    dl_dq = (dx * (-s * rx - c * ry) + dy * (c * rx - s * ry)) / length
    return length, dl_dq * speed, -dl_dq


def compliant_arm(tmp_path, strain=None, rigid=()):
    """muscle_arm.osim with compliant tendons (but those named in `rigid`), optionally of another
    tendon_strain_at_one_norm_force."""
    text = ARM.read_text()
    for name in ("flexor", "extensor"):
        start = text.index(f'<DeGrooteFregly2016Muscle name="{name}">')
        end = text.index("</DeGrooteFregly2016Muscle>", start)
        block = text[start:end]
        if name not in rigid:
            block = block.replace("<ignore_tendon_compliance>true", "<ignore_tendon_compliance>false")
        if strain is not None:
            block += f"\t<tendon_strain_at_one_norm_force>{strain!r}</tendon_strain_at_one_norm_force>\n\t\t\t"
        text = text[:start] + block + text[end:]
    path = tmp_path / f"arm_{strain}_{'_'.join(rigid)}.osim"
    path.write_text(text)
    return st.Model.from_osim(path)


def release_reference(muscles=("flexor", "extensor")):
    """solve_ivp (Radau, 1e-10: the fibre-tendon dynamics are stiff at low activation) of the forearm from rest at 0 rad with both activations at 0.05 and
    each tendon at its static equilibrium, the excitations held at EXCITATIONS: y = (q, v, a, F~T),
    with dF~T/dt from the equilibrium's root at every evaluation."""
    muscle = Muscle()
    inertia = FOREARM_IZZ + FOREARM_MASS * FOREARM_COM**2

    def rate(t, y):
        q, v = y[0], y[1]
        torque, rates = -FOREARM_MASS * GRAVITY * FOREARM_COM * math.sin(q), []
        for i, name in enumerate(muscles):
            a, force = y[2 + i], y[2 + len(muscles) + i]
            length, velocity, arm = path(name, q, v)
            torque += arm * force * muscle.max_isometric_force
            rates.append(muscle.derivative(length, velocity, a, force))
        activation = [muscle.activation_rate(EXCITATIONS[name], y[2 + i]) for i, name in enumerate(muscles)]
        return [v, torque / inertia, *activation, *rates]

    forces = [muscle.static_force(path(name, 0.0, 0.0)[0], START_ACTIVATION) for name in muscles]
    start = [0.0, 0.0] + [START_ACTIVATION] * len(muscles) + forces
    return solve_ivp(rate, (0.0, RELEASE), start, method="Radau", rtol=1e-10, atol=1e-12, dense_output=True), forces


def arm_release(model, transcription, forces):
    """The release of release_reference as an NLP: every decision fixed by the dynamics, the
    residuals and the initial states (a forward simulation stated as an NLP)."""
    names = model.muscles.names
    constraints = [st.constraints.Duration(RELEASE, RELEASE), st.constraints.FixedState("initial", q=[0.0], v=[0.0]),
                   st.constraints.StateBounds(".*/activation", START_ACTIVATION, START_ACTIVATION, node="initial")]
    constraints += [st.constraints.StateBounds(f"{name}/normalized_tendon_force", f, f, node="initial")
                    for name, f in zip(names, forces)]
    constraints += [st.constraints.ControlBounds(f"{name}/excitation", e, e) for name, e in EXCITATIONS.items()]
    problem = st.Problem(model=model, transcription=transcription, actuated=[], forces=[Muscles("muscles")],
                         constraints=constraints, objectives=[st.objectives.ControlSquared()], name="arm release")
    guess = st.problem.linear_configuration_guess(problem, [0.0], [0.3], RELEASE)
    # the states at their start, the controls at the excitations and dF~T/dt = 0: Moco's default
    # (F~T at 2.5, a tendon force of 750 N) takes IPOPT hundreds of iterations from here
    n = guess.q.shape[1]
    x = np.array([[START_ACTIVATION] * n if k % 2 == 0 else [forces[k // 2]] * n for k in range(2 * len(names))])
    u = np.array([[EXCITATIONS[name]] * n for name in names] + [[0.0] * n for _ in names])
    guess = dataclasses.replace(guess, x=x, u=u)
    return st.solvers.solve(problem, guess, progress=False, check_discretisation=False)


def release_errors(solution, reference, names, mesh=slice(None)):
    """The largest differences from the reference on the nodes `mesh`: angle (rad), activations and
    normalised tendon forces."""
    expected = reference.sol(solution.t[mesh])
    errors = [np.abs(solution.q[mesh, 0] - expected[0]).max()]
    errors += [np.abs(solution.state(f"{n}/activation")[mesh] - expected[2 + i]).max() for i, n in enumerate(names)]
    errors += [np.abs(solution.state(f"{n}/normalized_tendon_force")[mesh] - expected[2 + len(names) + i]).max()
               for i, n in enumerate(names)]
    return np.array(errors)


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    model = compliant_arm(tmp_path_factory.mktemp("tendons"))
    reference, forces = release_reference(model.muscles.names)
    return model, reference, forces


def test_compliant_release_matches_a_forward_simulation(release):
    """Hermite-Simpson's compliant-tendon release against release_reference (solve_ivp with the
    equilibrium's root for dF~T/dt, written here): on the mesh the angle, activations and tendon
    forces approach the simulation as the mesh is refined, each error falling by more than 3 from 40
    to 80 intervals (measured 4.4-15: not yet the asymptotic 16, because the fibre-tendon time
    constant, about 1.5 ms at the start's activation, is below the 3.75 ms step) and at 80 the angle
    is within 1e-4 rad (measured 4.7e-5) and the tendon forces within 1e-3 of F_max (measured
    3.6e-4). The tendons stay taut (F~T > 0.06): the reference integrates the same DAE."""
    model, reference, forces = release
    names = model.muscles.names
    assert reference.success and reference.y[2 + len(names):].min() > 0.06
    errors = []
    for intervals in (40, 80):
        solution = arm_release(model, HermiteSimpson(intervals + 1), forces)
        assert solution.success, solution.status
        errors.append(release_errors(solution, reference, names, slice(0, None, 2)))
    assert np.all(errors[0] / errors[1] > 3), errors
    assert errors[1][0] < 1e-4 and errors[1][3:].max() < 1e-3, errors


@pytest.mark.parametrize("scheme, coarse, ratio", [(FiniteDifferences, 40, 1.8), (Trapezoidal, 40, 1.8),
                                                   (MultipleShooting, 20, 1.5)], ids=["fd", "trapezoidal", "ms"])
def test_every_transcription_imposes_the_equilibrium(release, scheme, coarse, ratio):
    """Every transcription imposes the residual hook: at the solution's nodes the equilibrium
    residual computed here (Muscle.residual, from the nodes' angle, speed, states and dF~T/dt
    controls) is zero to 1e-8 (IPOPT's tolerance), and the release's errors against the
    simulation fall when the intervals double (by more than `ratio`: the second-order schemes'
    tendon-force error falls as h (measured 2.0-2.1), the trapezoidal rule's oscillation on the
    stiff fibre-tendon mode; multiple shooting, measured 1.65-6.8 from 20 to 40)."""
    model, reference, forces = release
    names = model.muscles.names
    errors = []
    for intervals in (coarse, 2 * coarse):
        solution = arm_release(model, scheme(intervals + 1), forces)
        assert solution.success, solution.status
        errors.append(release_errors(solution, reference, names))
        muscle = Muscle()
        for k in range(solution.t.size):
            for name in names:
                length, velocity, _ = path(name, solution.q[k, 0], solution.v[k, 0])
                r = muscle.residual(length, velocity, solution.state(f"{name}/activation")[k],
                                    solution.state(f"{name}/normalized_tendon_force")[k],
                                    solution.control(f"{name}/normalized_tendon_force_derivative")[k])
                assert abs(r) < 1e-8, (name, k, r)
    assert np.all(errors[0] / errors[1] > ratio), errors


def reach(model, guess_from=None):
    """From rest at 0 to rest at 0.5 rad in 0.5 s with the least squared excitation (the reach of
    tests/test_muscles.py), on Hermite-Simpson with 30 intervals."""
    problem = st.Problem(model=model, transcription=HermiteSimpson(31), actuated=[], forces=[Muscles("muscles")],
                         constraints=[st.constraints.Duration(0.5, 0.5),
                                      st.constraints.FixedState("initial", q=[0.0], v=[0.0]),
                                      st.constraints.FixedState("final", q=[0.5], v=[0.0])],
                         objectives=[st.objectives.ControlSquared()], name="arm reach")
    guess = st.problem.linear_configuration_guess(problem, [0.0], [0.5], 0.5)
    if guess_from is not None:  # the rigid optimum, its tendon forces as the F~T states
        from spacetime.problem.guesses import guess_from_solution

        guess = guess_from_solution(guess_from, problem)
        rigid = guess_from_solution(guess_from, dataclasses.replace(problem, forces=[Muscles("muscles", True)]))
        muscles = model.muscles.with_rigid_tendons()
        tendon = np.column_stack([np.array(muscles.forces(guess.q[:, k], guess.v[:, k], rigid.x[:, k])).ravel()
                                  for k in range(guess.q.shape[1])]) / 300.0
        x = np.array(guess.x)
        x[1::2], x[0::2] = tendon, rigid.x
        guess = dataclasses.replace(guess, x=x)
    return st.solvers.solve(problem, guess, progress=False, check_discretisation=False)


def test_a_stiff_tendon_approaches_the_rigid_optimum(tmp_path):
    """The reach with compliant tendons of strain at one normalised force 0.049 (OpenSim's default),
    0.0049 and 0.00049, each started from the rigid-tendon optimum: the objective's gap to the
    rigid one shrinks at every tenfold stiffening (measured 5.2%, 3.6%, 0.76% of it) and is below
    1.5% for the stiffest (a tendon that stretches 0.05 mm at F_max: the fibres' kinematics are
    the rigid ones but for that). The gap is not yet proportional to the strain: the compliant
    tendons go slack (F~T at its bound 0) in part of the softer reaches, where a rigid one may push."""
    rigid = reach(st.Model.from_osim(ARM))
    assert rigid.success, rigid.status
    gaps = []
    for strain in (0.049, 0.0049, 0.00049):
        solution = reach(compliant_arm(tmp_path, strain=strain), guess_from=rigid)
        assert solution.success, solution.status
        gaps.append(abs(solution.objective - rigid.objective) / rigid.objective)
    assert gaps[0] > gaps[1] > gaps[2], gaps
    assert gaps[2] < 0.015, gaps


def test_a_file_may_mark_some_tendons_rigid(tmp_path):
    """Per muscle as the file says: with the extensor's tendon rigid only the flexor has F~T and
    its derivative control and residual; the element's generalized force is the flexor's F~T F_max
    times its moment arm plus the extensor's rigid-tendon force times its own (MuscleSet's rigid
    forces and moment arms, to 1e-12 relative)."""
    model = compliant_arm(tmp_path, rigid=("extensor",))
    element = Muscles("muscles")
    assert element.states(model) == ["flexor/activation", "flexor/normalized_tendon_force", "extensor/activation"]
    assert element.derivative_controls(model) == ["flexor/normalized_tendon_force_derivative"]
    assert list(element.residuals(model)) == ["flexor/equilibrium"]
    q, v, x, u = [0.2], [0.5], [0.3, 0.4, 0.2], [0.5, 0.1, 2.0]
    tau = float(element.dynamics(model)(q, v, x, u)[1])
    arms = np.array(model.muscles.moment_arms(q)).ravel()
    rigid = model.muscles.with_rigid_tendons()
    extensor = np.array(rigid.forces(q, v, [0.3, 0.2])).ravel()[1]
    assert tau == pytest.approx(arms[0] * 0.4 * 300 + arms[1] * extensor, rel=1e-12)


def test_residual_hook_errors_name_the_element(tmp_path):
    """A residual of the wrong input sizes, or a derivative control that is not one of the element's
    controls, is refused in one line naming the element."""
    from spacetime.problem.forces import FirstOrderTorque
    from spacetime.problem.forces.base import force_dynamics

    model = st.Model.from_osim(ARM)

    @dataclasses.dataclass(frozen=True)
    class Broken(FirstOrderTorque):
        bad: str = "residual"

        def residuals(self, model):
            if self.bad != "residual":
                return {}
            z = casadi.SX.sym("z")
            return {"broken/r": casadi.Function("r", [z], [z])}

        def derivative_controls(self, model):
            return ["nothing"] if self.bad == "derivative" else []

    for bad, words in (("residual", "residual 'broken/r' takes inputs"), ("derivative", "derivative control 'nothing'")):
        problem = st.Problem(model=model, transcription=Trapezoidal(11), actuated=[], forces=[Broken("motor", joint="elbow_flexion", bad=bad)],
                             objectives=[st.objectives.ControlSquared()])
        with pytest.raises(st.errors.ProblemError) as excinfo:
            force_dynamics(problem)
        assert "\n" not in str(excinfo.value) and "force element 'motor'" in str(excinfo.value)
        assert words in str(excinfo.value)


HANGING = """<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000"><Model name="hanging_mass"><gravity>0 -9.81 0</gravity>
<ForceSet name="forceset"><objects><DeGrooteFregly2016Muscle name="holder">
  <GeometryPath><PathPointSet><objects>
    <PathPoint name="origin"><location>0 0 0</location><socket_parent_frame>/ground</socket_parent_frame></PathPoint>
    <PathPoint name="insertion"><location>0 0 0</location><socket_parent_frame>/bodyset/mass</socket_parent_frame></PathPoint>
  </objects></PathPointSet></GeometryPath>
  <max_isometric_force>500</max_isometric_force><optimal_fiber_length>0.1</optimal_fiber_length>
  <tendon_slack_length>0.2</tendon_slack_length><pennation_angle_at_optimal>0</pennation_angle_at_optimal>
  <ignore_tendon_compliance>false</ignore_tendon_compliance><fiber_damping>0.01</fiber_damping>
  <min_control>0</min_control><max_control>1</max_control>
</DeGrooteFregly2016Muscle></objects></ForceSet>
<BodySet name="bodyset"><objects><Body name="mass"><mass>10</mass><mass_center>0 0 0</mass_center>
  <inertia>0.01 0.01 0.01 0 0 0</inertia></Body></objects></BodySet>
<JointSet name="jointset"><objects><SliderJoint name="drop">
  <socket_parent_frame>ground_offset</socket_parent_frame><socket_child_frame>mass_offset</socket_child_frame>
  <coordinates><Coordinate name="depth"><default_value>0.3</default_value><range>0.1 0.6</range></Coordinate></coordinates>
  <frames>
    <PhysicalOffsetFrame name="ground_offset"><socket_parent>/ground</socket_parent><translation>0 0 0</translation>
      <orientation>0 0 -1.5707963267948966</orientation></PhysicalOffsetFrame>
    <PhysicalOffsetFrame name="mass_offset"><socket_parent>/bodyset/mass</socket_parent><translation>0 0 0</translation>
      <orientation>0 0 0</orientation></PhysicalOffsetFrame>
  </frames></SliderJoint></objects></JointSet></Model></OpenSimDocument>
"""


def test_a_hanging_mass_holds_still_where_the_tendon_bears_its_weight(tmp_path):
    """A 10 kg mass on a vertical slider (its coordinate the depth below the muscle's origin, so the
    muscle-tendon length is the depth), fully activated, started at rest with zero acceleration and
    dF~T/dt = 0 at the first node: it stays at rest, with tendon force m g at every node (closed form;
    to 1e-9 relative, IPOPT's tolerance on the force balance), and at the depth where the tendon's
    length at F~T = m g / F_max (its curve's inverse) plus the fibre's, whose active and passive
    forces bear m g (a root found here on the ascending limb of f_L, the only one: the passive
    force exceeds m g beyond it), make the muscle-tendon length (1e-8 m)."""
    from spacetime.problem.modules import Constraint

    path = tmp_path / "hanging_mass.osim"
    path.write_text(HANGING)
    model = st.Model.from_osim(path)

    @dataclasses.dataclass(frozen=True)
    class AtRest(Constraint):
        name = "at_rest"

        def add(self, problem, nodes, nlp):
            nlp.constrain(self.name, casadi.vertcat(nodes.v[:, 0], nodes.a[:, 0]), nodes=[0])

    problem = st.Problem(model=model, transcription=Trapezoidal(21), actuated=[], forces=[Muscles("muscles")],
                         constraints=[st.constraints.Duration(0.2, 0.2), AtRest(),
                                      st.constraints.ControlBounds("holder/excitation", 1.0, 1.0),
                                      st.constraints.StateBounds("holder/activation", 1.0, 1.0, node="initial"),
                                      st.constraints.ControlBounds("holder/normalized_tendon_force_derivative", 0.0,
                                                                   0.0, node="initial")],
                         objectives=[st.objectives.ControlSquared()], name="hanging mass")
    guess = st.problem.linear_configuration_guess(problem, [0.3], [0.3], 0.2)
    solution = st.solvers.solve(problem, guess, progress=False, check_discretisation=False)
    assert solution.success, solution.status
    weight = 10 * 9.81
    tendon_force = solution.state("holder/normalized_tendon_force") * 500
    np.testing.assert_allclose(tendon_force, weight, rtol=1e-9)
    muscle = Muscle(max_isometric_force=500, tendon_slack_length=0.2, pennation_angle_at_optimal=0.0)
    force = weight / 500
    fibre = brentq(lambda l: muscle.active_force_length(l) + muscle.passive_force_length(l) - force, 0.3, 1.0,
                   xtol=1e-15)
    depth = 0.2 * muscle.tendon_length(force) + 0.1 * fibre
    np.testing.assert_allclose(solution.q[:, 0], depth, atol=1e-8)
    assert np.abs(solution.v[:, 0]).max() < 1e-8
