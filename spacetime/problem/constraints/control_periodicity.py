"""Periodicity of force elements' controls: an excitation or an actuator's control ends as it starts (Moco's control pairs)."""

from __future__ import annotations

from dataclasses import dataclass

from spacetime.problem.constraints.state_periodicity import StatePeriodicity
from spacetime.problem.modules import register


@register
@dataclass(frozen=True)
class ControlPeriodicity(StatePeriodicity):
    """u(last node) = u(first node) for every force-element control whose name matches `pattern`
    (None: every control), or, with `mirror`, = its left/right partner's first value; as
    `StatePeriodicity` for controls (MocoPeriodicityGoal's control pairs: 2D_gait's lumbar
    actuator, "lumbarAct/control")."""

    name = "control_periodicity"
    of = "control"
