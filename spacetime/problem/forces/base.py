"""Force elements: forces on the generalized coordinates computed from the state, with states and
controls of their own (a muscle's activation driven by its excitation, an actuator's delay, a
smooth foot contact's force from the foot's position and speed).

A `ForceElement` says, for a model, the names of its states and controls, their bounds and guesses,
and its `dynamics`: a casadi.Function (q, v, x, u) -> (xdot, tau), the first-order rates of its
states and the generalized forces it applies (nv). `Problem(forces=[...])` sums them into
Newton's laws, tau_ID(q, v, a) = motor torques + sum of the elements' tau (+ contact forces), and
every transcription integrates the states (`spacetime.transcriptions.base.ForceDynamics`).
`force_dynamics` checks a problem's elements and joins them into the one function a
transcription reads.

An element whose states obey a differential-algebraic system also declares `residuals`:
algebraic equations r(q, v, x, u) = 0 that `Problem.build` imposes at every node of every
transcription (`impose_residuals`), beside the rates it integrates. Moco's implicit tendon is
the pattern: the normalised tendon force is a state, its time derivative a control (a
"derivative control", `derivative_controls`, whose rate equation is xdot = u), and the
fibre-tendon force equilibrium the residual. Elements without residuals add nothing.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import casadi
import numpy as np

from spacetime.errors import ProblemError
from spacetime.transcriptions.base import ForceDynamics


@dataclass(frozen=True)
class ForceElement:
    """Base of force elements: a frozen dataclass with a `name` unique in its problem.

    Override what the element has; the defaults are an element without states or controls:
    - `states(model)`, `controls(model)`: the names of its states and controls, each unique in the
      problem; by convention "<element>/<quantity>" ("soleus_r/activation", "soleus_r/excitation").
    - `state_bounds(model)`, `control_bounds(model)`: (lower, upper), arrays of len(states) and
      len(controls) (default unbounded); `state_guess(model)`: a constant guess of the states
      (default the middle of finite bounds, else 0); `control_guess(model)` likewise.
    - `dynamics(model)`: a casadi.Function (q (nq), v (nv), x (states), u (controls)) -> (xdot
      (states), tau (nv)), callable on casadi.SX; xdot is the states' time derivative and tau
      the generalized forces the element applies (positive: along the coordinate, as a motor's).
    - `quantities(model)`: named outputs, name -> casadi.Function (q, v, x, u) -> values (a column),
      read by modules through `nodes.quantity(name)` ("soleus_r/fiber_velocity", "heel_r/force").
    - `residuals(model)`: algebraic equations, name -> casadi.Function (q, v, x, u) -> values (a
      column) to be zero at every node (default none): the algebraic half of a
      differential-algebraic element ("soleus_r/equilibrium", Moco's implicit tendon), each name
      unique in the problem.
    - `derivative_controls(model)`: the names of those of its controls that are time derivatives of
      its states rather than inputs (Moco's "auxiliary derivatives": dF~T/dt of an implicit tendon),
      default none. Effort objectives leave them out (`ControlSquared` without a pattern), as
      Moco's MocoControlGoal does.
    """

    name: str

    def states(self, model) -> list[str]:
        return []

    def controls(self, model) -> list[str]:
        return []

    def state_bounds(self, model) -> tuple[np.ndarray, np.ndarray]:
        size = len(self.states(model))
        return np.full(size, -np.inf), np.full(size, np.inf)

    def control_bounds(self, model) -> tuple[np.ndarray, np.ndarray]:
        size = len(self.controls(model))
        return np.full(size, -np.inf), np.full(size, np.inf)

    def state_guess(self, model) -> np.ndarray:
        return middle(*self.state_bounds(model))

    def control_guess(self, model) -> np.ndarray:
        return middle(*self.control_bounds(model))

    def dynamics(self, model) -> casadi.Function:  # pragma: no cover - interface
        raise NotImplementedError(f"force element {self.name}: give `dynamics`")

    def quantities(self, model) -> dict[str, casadi.Function]:
        return {}

    def residuals(self, model) -> dict[str, casadi.Function]:
        return {}

    def derivative_controls(self, model) -> list[str]:
        return []


def middle(lower, upper) -> np.ndarray:
    """The middle of each finite range, the finite bound of a half-open one, else 0."""
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    both = np.isfinite(lower) & np.isfinite(upper)
    return np.where(both, (lower + upper) / 2, np.where(np.isfinite(lower), lower,
                                                        np.where(np.isfinite(upper), upper, 0.0)))


def check_elements(problem) -> None:
    """ProblemError unless every entry of `problem.forces` is a ForceElement and their names are unique."""
    names = []
    for element in problem.forces:
        if not isinstance(element, ForceElement):
            raise ProblemError(f"{problem.name}: {element!r} in forces is not a force element "
                               "(a spacetime.problem.forces.ForceElement)")
        if not isinstance(element.name, str) or not element.name:
            raise ProblemError(f"{problem.name}: force element {element!r} needs a name (a non-empty string)")
        if element.name in names:
            raise ProblemError(f"{problem.name}: two force elements are named '{element.name}'; names must be unique")
        names.append(element.name)


def _vector(element, what: str, values, size: int) -> np.ndarray:
    array = np.asarray(values, dtype=float).ravel()
    if array.size != size:
        raise ProblemError(f"force element '{element.name}': {what} has {array.size} values for {size} "
                           f"{'states' if 'state' in what else 'controls'}")
    return array


def _names(problem, element, what: str, names, taken: dict[str, str]) -> list[str]:
    names = list(names)
    for name in names:
        if not isinstance(name, str) or not name:
            raise ProblemError(f"force element '{element.name}': {what} names must be non-empty strings, got {name!r}")
        if name in taken:
            raise ProblemError(f"{problem.name}: {what} '{name}' of force element '{element.name}' is also one of "
                               f"'{taken[name]}'; names must be unique in a problem")
        taken[name] = element.name
    return names


def _check_function(element, label: str, function, model, k: int, m: int, outputs: list[int] | None) -> None:
    """The element's function has inputs (q, v, x, u) of sizes (nq, nv, k, m) and the given output sizes."""
    if not isinstance(function, casadi.Function):
        raise ProblemError(f"force element '{element.name}': {label} must be a casadi.Function, got "
                           f"{type(function).__name__}")
    want_in = [model.nq, model.nv, k, m]
    have_in = [function.numel_in(i) for i in range(function.n_in())]
    if have_in != want_in:
        raise ProblemError(f"force element '{element.name}': {label} takes inputs of sizes {have_in}; "
                           f"expected (q, v, x, u) of sizes {want_in}")
    have_out = [function.numel_out(i) for i in range(function.n_out())]
    if outputs is not None and have_out != outputs:
        raise ProblemError(f"force element '{element.name}': {label} gives outputs of sizes {have_out}; "
                           f"expected (xdot, tau) of sizes {outputs} ({k} states, nv = {model.nv})")
    if outputs is None and len(have_out) != 1:
        raise ProblemError(f"force element '{element.name}': {label} gives {len(have_out)} outputs; expected one")


def force_dynamics(problem) -> ForceDynamics | None:
    """The problem's force elements joined into one `ForceDynamics` (None without elements), after
    checking each element's names, bounds, guesses and function sizes (naming the element)."""
    if not problem.forces:
        return None
    check_elements(problem)
    model = problem.model
    taken_states, taken_controls, taken_quantities, taken_residuals = {}, {}, {}, {}
    states, controls, parts, quantities, derivative_controls = [], [], [], {}, []
    bounds = {"state_lower": [], "state_upper": [], "control_lower": [], "control_upper": [],
              "state_guess": [], "control_guess": []}
    for element in problem.forces:
        x_names = _names(problem, element, "state", element.states(model), taken_states)
        u_names = _names(problem, element, "control", element.controls(model), taken_controls)
        k, m = len(x_names), len(u_names)
        for key, (lower, upper), size in (("state", element.state_bounds(model), k),
                                          ("control", element.control_bounds(model), m)):
            lower, upper = _vector(element, f"{key} lower bounds", lower, size), \
                _vector(element, f"{key} upper bounds", upper, size)
            if np.any(np.isnan(lower)) or np.any(np.isnan(upper)) or np.any(lower > upper):
                raise ProblemError(f"force element '{element.name}': a {key} lower bound is above its upper bound "
                                   f"(or NaN): lower {lower.tolist()}, upper {upper.tolist()}")
            bounds[f"{key}_lower"].append(lower)
            bounds[f"{key}_upper"].append(upper)
        bounds["state_guess"].append(_vector(element, "state guess", element.state_guess(model), k))
        bounds["control_guess"].append(_vector(element, "control guess", element.control_guess(model), m))
        function = element.dynamics(model)
        _check_function(element, "dynamics", function, model, k, m, [k, model.nv])
        found = element.quantities(model)
        if not isinstance(found, dict):
            raise ProblemError(f"force element '{element.name}': quantities must be a dict of name -> "
                               f"casadi.Function, got {type(found).__name__}")
        for name, quantity in found.items():
            _names(problem, element, "quantity", [name], taken_quantities)
            _check_function(element, f"quantity '{name}'", quantity, model, k, m, None)
        equations = element.residuals(model)
        if not isinstance(equations, dict):
            raise ProblemError(f"force element '{element.name}': residuals must be a dict of name -> "
                               f"casadi.Function, got {type(equations).__name__}")
        for name, residual in equations.items():
            _names(problem, element, "residual", [name], taken_residuals)
            _check_function(element, f"residual '{name}'", residual, model, k, m, None)
        derivatives = list(element.derivative_controls(model))
        unknown = [name for name in derivatives if name not in u_names]
        if unknown:
            raise ProblemError(f"force element '{element.name}': derivative control '{unknown[0]}' is not one of its "
                               f"controls ({', '.join(u_names) or 'none'})")
        states += x_names
        controls += u_names
        derivative_controls += derivatives
        parts.append((element, function, k, m, found, equations))
    q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
    x, u = casadi.SX.sym("x", len(states)), casadi.SX.sym("u", len(controls))
    rates, tau, i, j, residuals, residual_names = [], casadi.SX.zeros(model.nv), 0, 0, {}, {}
    for element, function, k, m, found, equations in parts:
        xi, ui = x[i:i + k], u[j:j + m]
        xdot, element_tau = function(q, v, xi, ui)
        rates.append(casadi.reshape(xdot, k, 1))
        tau = tau + casadi.reshape(element_tau, model.nv, 1)
        for name, quantity in found.items():
            value = quantity(q, v, xi, ui)
            quantities[name] = casadi.Function(name.replace("/", "_"), [q, v, x, u],
                                               [casadi.reshape(value, value.numel(), 1)], ["q", "v", "x", "u"],
                                               ["value"])
        rows = []
        for name, residual in equations.items():
            value = residual(q, v, xi, ui)
            rows.append(casadi.reshape(value, value.numel(), 1))
            names = [name] if value.numel() == 1 else [f"{name}[{r}]" for r in range(value.numel())]
            residual_names.setdefault(element.name, []).extend(names)
        if rows:
            residuals[element.name] = casadi.Function("force_element_residuals", [q, v, x, u],
                                                      [casadi.vertcat(*rows)], ["q", "v", "x", "u"], ["residual"])
        i, j = i + k, j + m
    dynamics = casadi.Function("force_elements", [q, v, x, u], [casadi.vertcat(casadi.SX(0, 1), *rates), tau],
                               ["q", "v", "x", "u"], ["xdot", "tau"])
    return ForceDynamics(states=tuple(states), controls=tuple(controls),
                         **{key: np.concatenate(values) if values else np.zeros(0) for key, values in bounds.items()},
                         dynamics=dynamics, quantities=quantities, residuals=residuals,
                         residual_names={name: tuple(rows) for name, rows in residual_names.items()},
                         derivative_controls=tuple(derivative_controls))


def impose_residuals(nlp, nodes, forces: ForceDynamics | None):
    """The force elements' residuals r(q, v, x, u) = 0 at every node of `nodes` (all the instants where
    the transcription holds their states and evaluates their rates; on finite differences the two
    end nodes too, whose rates enter the trapezoidal defects of x), and `nodes` with the derivative
    controls' names. Without residuals nothing is added to `nlp`: an element without them leaves
    the NLP as it was."""
    if forces is None:
        return nodes
    for name, residual in forces.residuals.items():  # one block per element, named after it
        nlp.constrain(f"{name}(residuals)", residual.map(nodes.n)(nodes.q, nodes.v, nodes.x, nodes.u),
                      nodes=range(nodes.n))
    return dataclasses.replace(nodes, derivative_controls=tuple(forces.derivative_controls))
