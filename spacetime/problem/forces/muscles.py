"""A model's DeGroote-Fregly 2016 muscles as one force element: activations (and compliant tendons'
forces) as states, excitations (and those forces' time derivatives) as controls.

`Muscles("muscles")` in `Problem(forces=[...])` adds, for each muscle of `model.muscles` (a model
read from an .osim file), the state "<muscle>/activation" and the control "<muscle>/excitation",
both bounded by the muscle's min_control and max_control (as Moco bounds them), OpenSim's
activation dynamics as the states' rates, and the muscles' moments R(q)^T F as generalized
forces in Newton's laws (with any coordinate actuators of the problem added). A muscle with
ignore_activation_dynamics has no activation state: its activation is its excitation.

Tendons. A muscle whose file says ignore_tendon_compliance true has a rigid tendon. One whose file
says false has a compliant tendon in Moco's implicit form (De Groote et al. 2016's formulation 3,
OpenSim's tendon_compliance_dynamics_mode "implicit", the one Moco recommends for optimal control):
- the state "<muscle>/normalized_tendon_force" F~T, in [0, 5] (Moco's bounds; 0 is a slack tendon),
  whose tendon force F~T F_max is what the muscle applies;
- the control "<muscle>/normalized_tendon_force_derivative", dF~T/dt, in [-1000, 1000] /s (Moco's
  implicit_auxiliary_derivative_bounds), the state's rate: a derivative control
  (`ForceElement.derivative_controls`), so that effort goals leave it out, as Moco's do;
- the residual "<muscle>/equilibrium", F~T - (a f_L f_V + f_PE + damping v~) cos(alpha), zero at
  every node: the fibre, whose velocity follows from the tendon's, balances the tendon.
The guesses are Moco's default ("bounds": the middle of each range), so F~T starts at 2.5 and
dF~T/dt at 0; a guess from a previous solution or `Guess(x=...)` does better.
The file's tendon_compliance_dynamics_mode (explicit, OpenSim's default for simulation) is not
followed: the explicit form's fibre velocity comes from inverting the force-velocity curve at
a f_L, ill-conditioned where activation or f_L is small or the tendon goes slack. The two forms
describe the same motion when fibre damping is zero (with damping OpenSim's explicit form leaves it
out of the balance). `ignore_tendon_compliance=True` makes every tendon rigid (Moco's
ModOpIgnoreTendonCompliance, as Moco's 2-D walking example does).

Quantities for modules, per muscle, "<muscle>/<quantity>" for each name of
`spacetime.model.muscles.QUANTITIES` (fibre length and velocity, normalised, pennation angle, force
multipliers, active and passive fibre forces, tendon force, ...), and with a compliant tendon also
"<muscle>/tendon_velocity" and "<muscle>/equilibrium_residual": a spasticity limit bounds
"<muscle>/normalized_fiber_velocity", a co-contraction measure reads "<muscle>/active_fiber_force".
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np

from spacetime.errors import ModelError, ProblemError
from spacetime.model.muscles import QUANTITIES
from spacetime.model.muscles.degroote import MAX_NORMALIZED_TENDON_FORCE, MIN_NORMALIZED_TENDON_FORCE
from spacetime.problem.forces.base import ForceElement

# Moco's bounds on an implicit tendon's dF~T/dt (MocoCasADiSolver's implicit_auxiliary_derivative_bounds)
TENDON_FORCE_DERIVATIVE_BOUND = 1000.0
COMPLIANT_EXTRAS = ("tendon_velocity", "equilibrium_residual")


@dataclass(frozen=True)
class Muscles(ForceElement):
    """Every muscle of the problem's model (model.muscles), driven by excitations through activation
    dynamics, with each tendon rigid or compliant as its file says (all rigid with
    `ignore_tendon_compliance`)."""

    ignore_tendon_compliance: bool = False

    def _set(self, model):
        muscles = getattr(model, "muscles", None)
        if muscles is None or len(muscles) == 0:
            raise ProblemError(f"force element '{self.name}': model {getattr(model, 'source', model)!r} has no "
                               "muscles (they come from an .osim file's DeGrooteFregly2016Muscles: Model.from_osim)")
        return muscles.with_rigid_tendons() if self.ignore_tendon_compliance else muscles

    def _with_dynamics(self, model) -> list[bool]:
        return [not p.ignore_activation_dynamics for p in self._set(model).parameters]

    def _compliant(self, model) -> list[bool]:
        return [not p.ignore_tendon_compliance for p in self._set(model).parameters]

    def states(self, model):
        muscles = self._set(model)
        names = []
        for name, has, compliant in zip(muscles.names, self._with_dynamics(model), self._compliant(model)):
            names += [f"{name}/activation"] * has + [f"{name}/normalized_tendon_force"] * compliant
        return names

    def controls(self, model):
        muscles = self._set(model)
        return [f"{name}/excitation" for name in muscles.names] + self.derivative_controls(model)

    def derivative_controls(self, model):
        muscles = self._set(model)
        return [f"{name}/normalized_tendon_force_derivative"
                for name, compliant in zip(muscles.names, self._compliant(model)) if compliant]

    def control_bounds(self, model):
        muscles = self._set(model)
        derivatives = len(self.derivative_controls(model))
        bound = np.full(derivatives, TENDON_FORCE_DERIVATIVE_BOUND)
        return (np.concatenate([muscles.parameter("min_control"), -bound]),
                np.concatenate([muscles.parameter("max_control"), bound]))

    def state_bounds(self, model):
        muscles = self._set(model)
        lower, upper = [], []
        for p, has, compliant in zip(muscles.parameters, self._with_dynamics(model), self._compliant(model)):
            lower += [p.min_control] * has + [MIN_NORMALIZED_TENDON_FORCE] * compliant
            upper += [p.max_control] * has + [MAX_NORMALIZED_TENDON_FORCE] * compliant
        return np.array(lower, dtype=float), np.array(upper, dtype=float)

    def _symbols(self, model):
        """q, v, x, u and each muscle's activation, F~T and dF~T/dt (None with a rigid tendon) as
        expressions of them."""
        muscles = self._set(model)
        has, compliant = self._with_dynamics(model), self._compliant(model)
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        x = casadi.SX.sym("x", sum(has) + sum(compliant))
        u = casadi.SX.sym("u", len(muscles) + sum(compliant))
        activation, force, derivative, k, j = [], [], [], 0, len(muscles)
        for i in range(len(muscles)):
            activation.append(x[k] if has[i] else u[i])
            k += has[i]
            force.append(x[k] if compliant[i] else None)
            derivative.append(u[j] if compliant[i] else None)
            k, j = k + compliant[i], j + compliant[i]
        return muscles, q, v, x, u, activation, force, derivative

    def _values(self, model):
        """The symbols and, per muscle, every fibre and tendon quantity by name (`rigid_tendon` or
        `compliant_tendon` of its parameters, the implicit form), on the set's path functions."""
        muscles, q, v, x, u, activation, force, derivative = self._symbols(model)
        lengths, velocities = muscles.lengths(q), muscles.velocities(q, v)
        values = []
        for i, p in enumerate(muscles.parameters):
            if force[i] is None:
                values.append(p.rigid_tendon(lengths[i], velocities[i], activation[i]))
            else:
                values.append(p.compliant_tendon(lengths[i], velocities[i], activation[i], force[i], derivative[i]))
        return muscles, q, v, x, u, activation, values

    def dynamics(self, model):
        muscles, q, v, x, u, activation, values = self._values(model)
        has = self._with_dynamics(model)
        a = casadi.vertcat(*activation)
        if any(self._compliant(model)):
            tendon = casadi.vertcat(*[value["tendon_force"] for value in values])
            tau = casadi.mtimes(muscles.moment_arms(q).T, tendon)
        else:  # every tendon rigid: the set's own function, as before compliant tendons existed
            try:
                tau = muscles.generalized_forces(q, v, a)
            except ModelError as exc:
                raise ProblemError(f"force element '{self.name}': {exc}") from None
        rates = muscles.activation_rate(u[:len(muscles)], a)
        xdot = []
        for i, value in enumerate(values):
            xdot += [rates[i]] * has[i]
            if "normalized_tendon_force_rate" in value:
                xdot.append(value["normalized_tendon_force_rate"])  # the derivative control itself
        return casadi.Function(f"{self.name}_dynamics", [q, v, x, u], [casadi.vertcat(casadi.SX(0, 1), *xdot), tau],
                               ["q", "v", "x", "u"], ["xdot", "tau"])

    def residuals(self, model):
        muscles, q, v, x, u, _, values = self._values(model)
        return {f"{name}/equilibrium": casadi.Function(f"{name}_equilibrium", [q, v, x, u],
                                                       [value["equilibrium_residual"]], ["q", "v", "x", "u"],
                                                       ["residual"])
                for name, value in zip(muscles.names, values) if "equilibrium_residual" in value}

    def quantities(self, model):
        if not any(self._compliant(model)):
            return self._rigid_quantities(model)
        muscles, q, v, x, u, _, values = self._values(model)
        found = {}
        for name, value in zip(muscles.names, values):
            for key in QUANTITIES + (COMPLIANT_EXTRAS if "equilibrium_residual" in value else ()):
                found[f"{name}/{key}"] = casadi.Function(f"{name}_{key}", [q, v, x, u], [value[key]],
                                                         ["q", "v", "x", "u"], ["value"])
        return found

    def _rigid_quantities(self, model):
        muscles, q, v, x, u, activation, _, _ = self._symbols(model)
        values = dict(zip(QUANTITIES, muscles.quantities(q, v, casadi.vertcat(*activation))))
        found = {}
        for i, name in enumerate(muscles.names):
            for key in QUANTITIES:
                found[f"{name}/{key}"] = casadi.Function(f"{name}_{key}", [q, v, x, u], [values[key][i]],
                                                         ["q", "v", "x", "u"], ["value"])
        return found
