"""A model's muscles as casadi Functions of its state: path lengths, velocities, moment arms, forces.

`MuscleSet` belongs to a `Model` read from an .osim file (`model.muscles`, None for other models;
`MuscleSet.from_osim(path, model)` reads one for a model built otherwise). Its functions take the
model's q (nq), v (nv) and one activation or excitation per muscle, in the order of `names`:

- `lengths(q)`: muscle-tendon lengths (m), summing the straight segments between consecutive active
  path points, each point placed in the world by `Model.frame_placement` of its body's frame;
- `velocities(q, v)`: lengthening velocities (m/s), dl/dq v (q' = v on every .osim model here);
- `moment_arms(q)`: muscles x nv, -dl/dq (m or dimensionless), OpenSim's sign: a muscle that
  shortens when a coordinate increases has a positive moment arm about it;
- `forces(q, v, activation)`: tendon forces (N), DeGroote-Fregly 2016 with a rigid tendon;
- `generalized_forces(q, v, activation)`: nv, moment_arms^T forces (N m or N);
- `activation_rate(excitation, activation)`: da/dt (1/s);
- `quantities(q, v, activation)`: every fibre and tendon quantity by name (`QUANTITIES`), each a
  vector over the muscles, for goals and constraints (a spasticity limit on normalised fibre
  velocity, co-contraction from active fibre forces, ...).

The functions above take every tendon as rigid: a muscle whose file asks for a compliant tendon
(ignore_tendon_compliance false) makes `forces`, `generalized_forces` and `quantities` refuse with
ModelError, until `with_rigid_tendons()` gives the set with every tendon rigid (what Moco's
ModOpIgnoreTendonCompliance does to a model). Compliant tendons, with the normalised tendon force
F~T of each muscle as a state (whatever the file's flag), are two more functions, each giving
`COMPLIANT_QUANTITIES` by name:

- `explicit_tendon(q, v, activation, normalized_tendon_force)`: OpenSim's explicit form, whose
  "normalized_tendon_force_rate" is dF~T/dt;
- `implicit_tendon(q, v, activation, normalized_tendon_force, normalized_tendon_force_derivative)`:
  Moco's implicit form, whose "equilibrium_residual" is to be constrained to zero.
"""

from __future__ import annotations

import dataclasses
import pathlib
from typing import TYPE_CHECKING

import casadi
import numpy as np

from spacetime.errors import ModelError
from spacetime.model.muscles.definition import MuscleDefinition
from spacetime.model.muscles.paths import local_location, path_length

if TYPE_CHECKING:
    from spacetime.model.model import Model

QUANTITIES = ("muscle_tendon_length", "lengthening_velocity", "tendon_length", "fiber_length",
              "normalized_fiber_length", "fiber_velocity", "normalized_fiber_velocity", "pennation_angle",
              "cos_pennation_angle", "active_force_length_multiplier", "passive_force_multiplier",
              "force_velocity_multiplier", "active_fiber_force", "passive_fiber_elastic_force",
              "passive_fiber_damping_force", "fiber_force", "tendon_force", "normalized_tendon_force")
# with a compliant tendon, also the tendon's velocity, dF~T/dt and the implicit form's equilibrium residual
COMPLIANT_QUANTITIES = QUANTITIES + ("tendon_velocity", "normalized_tendon_force_rate", "equilibrium_residual")


class MuscleSet:
    """The muscles of one model, in the file's order, and their casadi Functions (built once, on demand)."""

    def __init__(self, model: Model, muscles: tuple[MuscleDefinition, ...], coordinates: dict[str, int],
                 source: str = "<muscles>"):
        self.model = model
        self.definitions = tuple(muscles)
        self.coordinates = dict(coordinates)  # coordinate name -> index in q
        self.source = source
        self._functions: dict[str, casadi.Function] = {}
        frames = set(model.frame_names)
        for muscle in self.definitions:
            for point in muscle.path.points:
                if point.body != "ground" and point.body not in frames:
                    raise ModelError(f"{source}: muscle '{muscle.name}' path point '{point.name}' is on body "
                                     f"'{point.body}', which is no frame of the model")
            for name in muscle.path.coordinates:
                if name not in self.coordinates:
                    raise ModelError(f"{source}: muscle '{muscle.name}' path depends on coordinate '{name}', "
                                     f"which is not one of the model's ({', '.join(self.coordinates)})")

    @classmethod
    def from_osim(cls, path: str | pathlib.Path, model: Model) -> MuscleSet:
        """The DeGrooteFregly2016Muscles of an .osim file, on `model` (whose frames carry the file's
        body names and whose q holds its coordinates under their names, as `Model.from_osim` builds)."""
        from spacetime.model.osim import read_osim

        osim = read_osim(path)
        indices = {c.name: model.configuration_index(c.name) for c in osim.coordinates}
        return cls(model, osim.muscles, indices, source=str(path))

    # --- what there is ------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.definitions)

    @property
    def parameters(self):
        """Each muscle's DeGrooteFregly2016Muscle (its parameters and curves), in order."""
        return tuple(m.parameters for m in self.definitions)

    def __len__(self) -> int:
        return len(self.definitions)

    def index(self, name: str) -> int:
        """A muscle's position in `names`, or ModelError listing them."""
        if name not in self.names:
            raise ModelError(f"{self.source}: no muscle '{name}'; muscles: {', '.join(self.names)}")
        return self.names.index(name)

    def parameter(self, name: str) -> np.ndarray:
        """One parameter of every muscle (`min_control`, `default_activation`, ...), as a vector."""
        fields = {f.name for f in dataclasses.fields(self.parameters[0])} if self.definitions else set()
        if name not in fields - {"name"}:
            raise ModelError(f"{self.source}: no muscle parameter '{name}'; parameters: "
                             f"{', '.join(sorted(fields - {'name'}))}")
        return np.array([getattr(p, name) for p in self.parameters], dtype=float)

    def with_rigid_tendons(self) -> MuscleSet:
        """The same muscles with ignore_tendon_compliance true (every tendon rigid)."""
        muscles = tuple(dataclasses.replace(m, parameters=dataclasses.replace(m.parameters, ignore_tendon_compliance=True))
                        for m in self.definitions)
        return MuscleSet(self.model, muscles, self.coordinates, self.source)

    def __repr__(self) -> str:
        return f"MuscleSet({len(self)} muscles of {self.source!r})"

    # --- symbolic -----------------------------------------------------------------------------
    def length_expressions(self, q: casadi.SX) -> casadi.SX:
        """The muscle-tendon lengths as expressions of a symbolic q."""
        placements = {}

        def placement(body: str):
            if body not in placements:
                placements[body] = (casadi.SX.zeros(3), casadi.SX.eye(3)) if body == "ground" else \
                    self.model.frame_placement(body)(q)
            return placements[body]

        def coordinate(name: str):
            return q[self.coordinates[name]]

        def position(point):
            p, R = placement(point.body)
            return p + casadi.mtimes(R, local_location(point, coordinate))

        return casadi.vertcat(*[path_length(m.path, position, coordinate) for m in self.definitions])

    def _built(self, name: str) -> casadi.Function:
        if name not in self._functions:
            self._build()
        return self._functions[name]

    def _build(self) -> None:
        nq, nv, n = self.model.nq, self.model.nv, len(self)
        if nq != nv:
            raise ModelError(f"{self.source}: muscles need q' = v (nq = nv), the model has nq = {nq}, nv = {nv}")
        q, v = casadi.SX.sym("q", nq), casadi.SX.sym("v", nv)
        a, e = casadi.SX.sym("activation", n), casadi.SX.sym("excitation", n)
        lengths = self.length_expressions(q)
        dl_dq = casadi.jacobian(lengths, q)
        velocities = casadi.mtimes(dl_dq, v)
        arms = -dl_dq
        f = self._functions
        f["lengths"] = casadi.Function("muscle_lengths", [q], [lengths], ["q"], ["length"])
        f["velocities"] = casadi.Function("muscle_velocities", [q, v], [velocities], ["q", "v"], ["velocity"])
        f["moment_arms"] = casadi.Function("moment_arms", [q], [arms], ["q"], ["moment_arms"])
        rates = [m.parameters.activation_rate(e[i], a[i]) for i, m in enumerate(self.definitions)]
        f["activation_rate"] = casadi.Function("activation_rate", [e, a], [casadi.vertcat(*rates)],
                                               ["excitation", "activation"], ["activation_rate"])
        force, force_rate = casadi.SX.sym("normalized_tendon_force", n), casadi.SX.sym("normalized_tendon_force_derivative", n)
        for name, rate in (("explicit_tendon", None), ("implicit_tendon", force_rate)):
            values = [m.parameters.compliant_tendon(lengths[i], velocities[i], a[i], force[i],
                                                    None if rate is None else rate[i])
                      for i, m in enumerate(self.definitions)]
            inputs = [q, v, a, force] + ([] if rate is None else [force_rate])
            f[name] = casadi.Function(name, inputs, [casadi.vertcat(*[value[key] for value in values])
                                                     for key in COMPLIANT_QUANTITIES],
                                      ["q", "v", "activation", "normalized_tendon_force"]
                                      + ([] if rate is None else ["normalized_tendon_force_derivative"]),
                                      list(COMPLIANT_QUANTITIES), {"allow_duplicate_io_names": True})
        compliant = [m.name for m in self.definitions if not m.parameters.ignore_tendon_compliance]
        if compliant:
            self._compliant = compliant
            return
        values = [m.parameters.rigid_tendon(lengths[i], velocities[i], a[i]) for i, m in enumerate(self.definitions)]
        table = {key: casadi.vertcat(*[value[key] for value in values]) for key in QUANTITIES}
        forces = table["tendon_force"]
        f["forces"] = casadi.Function("muscle_forces", [q, v, a], [forces], ["q", "v", "activation"], ["force"])
        f["generalized_forces"] = casadi.Function("muscle_generalized_forces", [q, v, a], [casadi.mtimes(arms.T, forces)],
                                                  ["q", "v", "activation"], ["tau"])
        f["quantities"] = casadi.Function("muscle_quantities", [q, v, a], [table[key] for key in QUANTITIES],
                                          ["q", "v", "activation"], list(QUANTITIES))

    def _force_function(self, name: str) -> casadi.Function:
        self._built("lengths")
        function = self._functions.get(name)
        if function is None:
            raise ModelError(f"{self.source}: muscles {', '.join(self._compliant)} have compliant tendons "
                             "(ignore_tendon_compliance false), whose force needs the normalised tendon force "
                             "as a state: in a problem use spacetime.forces.Muscles (implicit tendon "
                             "equilibrium), or muscles.with_rigid_tendons() (Moco's ModOpIgnoreTendonCompliance)")
        return function

    @property
    def lengths(self) -> casadi.Function:
        """q -> muscle-tendon lengths (m)."""
        return self._built("lengths")

    @property
    def velocities(self) -> casadi.Function:
        """(q, v) -> lengthening velocities (m/s)."""
        return self._built("velocities")

    @property
    def moment_arms(self) -> casadi.Function:
        """q -> moment arms (muscles x nv), -dl/dq."""
        return self._built("moment_arms")

    @property
    def activation_rate(self) -> casadi.Function:
        """(excitation, activation) -> da/dt (1/s)."""
        return self._built("activation_rate")

    @property
    def forces(self) -> casadi.Function:
        """(q, v, activation) -> tendon forces (N)."""
        return self._force_function("forces")

    @property
    def generalized_forces(self) -> casadi.Function:
        """(q, v, activation) -> the muscles' generalized forces (nv): moment_arms^T forces."""
        return self._force_function("generalized_forces")

    @property
    def explicit_tendon(self) -> casadi.Function:
        """(q, v, activation, normalized_tendon_force) -> COMPLIANT_QUANTITIES, every tendon compliant,
        OpenSim's explicit form ("normalized_tendon_force_rate" is dF~T/dt)."""
        return self._built("explicit_tendon")

    @property
    def implicit_tendon(self) -> casadi.Function:
        """(q, v, activation, normalized_tendon_force, normalized_tendon_force_derivative) ->
        COMPLIANT_QUANTITIES, every tendon compliant, Moco's implicit form ("equilibrium_residual")."""
        return self._built("implicit_tendon")

    @property
    def quantities(self) -> casadi.Function:
        """(q, v, activation) -> every quantity of `QUANTITIES`, each a vector over the muscles."""
        return self._force_function("quantities")
