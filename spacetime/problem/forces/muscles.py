"""A model's DeGroote-Fregly 2016 muscles as one force element: activations as states, excitations as controls.

`Muscles("muscles")` in `Problem(forces=[...])` adds, for each muscle of `model.muscles` (a model
read from an .osim file), the state "<muscle>/activation" and the control "<muscle>/excitation",
both bounded by the muscle's min_control and max_control (as Moco bounds them), OpenSim's
activation dynamics as the states' rates, and the muscles' moments R(q)^T F(q, v, a) as generalized
forces in Newton's laws (with any coordinate actuators of the problem added). A muscle with
ignore_activation_dynamics has no state: its activation is its excitation.

Quantities for modules, per muscle, "<muscle>/<quantity>" for each name of
`spacetime.model.muscles.QUANTITIES` (fibre length and velocity, normalised, pennation angle, force
multipliers, active and passive fibre forces, tendon force, ...): a spasticity limit bounds
"<muscle>/normalized_fiber_velocity", a co-contraction measure reads "<muscle>/active_fiber_force".

Tendons are rigid; `ignore_tendon_compliance=True` makes every tendon rigid for a file that asks
for compliant ones (Moco's ModOpIgnoreTendonCompliance, as Moco's 2-D walking example does);
otherwise such a file is refused. The MuscleSet has compliant tendons in both forms
(`explicit_tendon`, `implicit_tendon`), but this element does not use them yet: the explicit form
is ill-conditioned where the tendon goes slack (its fibre velocity comes from inverting the
force-velocity curve at a f_L), and the implicit form, the one Moco recommends, needs the
equilibrium residual as a path constraint, which a force element cannot add yet.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np

from spacetime.errors import ModelError, ProblemError
from spacetime.model.muscles import QUANTITIES
from spacetime.problem.forces.base import ForceElement


@dataclass(frozen=True)
class Muscles(ForceElement):
    """Every muscle of the problem's model (model.muscles), driven by excitations through activation dynamics."""

    ignore_tendon_compliance: bool = False

    def _set(self, model):
        muscles = getattr(model, "muscles", None)
        if muscles is None or len(muscles) == 0:
            raise ProblemError(f"force element '{self.name}': model {getattr(model, 'source', model)!r} has no "
                               "muscles (they come from an .osim file's DeGrooteFregly2016Muscles: Model.from_osim)")
        return muscles.with_rigid_tendons() if self.ignore_tendon_compliance else muscles

    def _with_dynamics(self, model) -> list[bool]:
        return [not p.ignore_activation_dynamics for p in self._set(model).parameters]

    def states(self, model):
        muscles = self._set(model)
        return [f"{name}/activation" for name, has in zip(muscles.names, self._with_dynamics(model)) if has]

    def controls(self, model):
        return [f"{name}/excitation" for name in self._set(model).names]

    def control_bounds(self, model):
        muscles = self._set(model)
        return muscles.parameter("min_control"), muscles.parameter("max_control")

    def state_bounds(self, model):
        lower, upper = self.control_bounds(model)
        has = np.array(self._with_dynamics(model), dtype=bool)
        return lower[has], upper[has]

    def _symbols(self, model):
        """q, v, x, u and each muscle's activation as an expression of them."""
        muscles = self._set(model)
        has = self._with_dynamics(model)
        q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
        x, u = casadi.SX.sym("x", sum(has)), casadi.SX.sym("u", len(muscles))
        activation, k = [], 0
        for i, with_state in enumerate(has):
            activation.append(x[k] if with_state else u[i])
            k += with_state
        return muscles, q, v, x, u, casadi.vertcat(*activation)

    def dynamics(self, model):
        muscles, q, v, x, u, a = self._symbols(model)
        has = self._with_dynamics(model)
        try:
            tau = muscles.generalized_forces(q, v, a)
        except ModelError as exc:
            raise ProblemError(f"force element '{self.name}': {exc}; or Muscles(..., ignore_tendon_compliance=True)") \
                from None
        rates = muscles.activation_rate(u, a)
        xdot = casadi.vertcat(casadi.SX(0, 1), *[rates[i] for i, with_state in enumerate(has) if with_state])
        return casadi.Function(f"{self.name}_dynamics", [q, v, x, u], [xdot, tau], ["q", "v", "x", "u"],
                               ["xdot", "tau"])

    def quantities(self, model):
        muscles, q, v, x, u, a = self._symbols(model)
        values = dict(zip(QUANTITIES, muscles.quantities(q, v, a)))
        found = {}
        for i, name in enumerate(muscles.names):
            for key in QUANTITIES:
                found[f"{name}/{key}"] = casadi.Function(f"{name}_{key}", [q, v, x, u], [values[key][i]],
                                                         ["q", "v", "x", "u"], ["value"])
        return found
