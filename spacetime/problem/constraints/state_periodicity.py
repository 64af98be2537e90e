"""Periodicity of force elements' states: a muscle's activation ends as it starts, or as its partner's on the other side."""

from __future__ import annotations

from dataclasses import dataclass

from spacetime.errors import ProblemError
from spacetime.model.mirror import mirrored_names
from spacetime.problem.constraints.state_bounds import matching
from spacetime.problem.modules import Constraint, register


@register
@dataclass(frozen=True)
class StatePeriodicity(Constraint):
    """x(last node) = x(first node) for every force-element state whose name matches `pattern`
    (a regular expression over the whole name; None: every state). With `mirror`, each state
    ends where its left/right partner starts ("soleus_r/activation" -> "soleus_l/activation",
    partners found by the mirror map's name rules, `spacetime.model.mirror.mirrored_names`): the
    half-stride periodicity of a gait, with `Periodicity(transition="mirror")` for q and v. A
    state without a partner among the states is its own (a trunk actuator's)."""

    pattern: str | None = None
    mirror: bool = False
    name = "state_periodicity"
    mx_ready = True
    needs = ("forces",)
    of = "state"  # or "control": ControlPeriodicity

    def add(self, problem, nodes, nlp):
        names = nodes.state_names if self.of == "state" else nodes.control_names
        values = nodes.x if self.of == "state" else nodes.u
        rows = matching(self.name, self.of, ".*" if self.pattern is None else self.pattern, names)
        partners = []
        for row in rows:
            if not self.mirror:
                partners.append(row)
                continue
            found = [names.index(other) for other in mirrored_names(names[row]) if other in names]
            if len(found) > 1:
                raise ProblemError(f"{self.name}: {self.of} '{names[row]}' has several mirror partners: "
                                   f"{', '.join(names[i] for i in found)}")
            partners.append(found[0] if found else row)
        last, first = nodes.n - 1, 0
        label = self.name if self.pattern is None else f"{self.name}({self.pattern})"
        nlp.constrain(label, values[rows, last] - values[partners, first], nodes=[last])
