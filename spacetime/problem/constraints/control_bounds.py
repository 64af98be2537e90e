"""Bounds on force elements' controls chosen by a pattern over their names (Moco's setControlInfoPattern)."""

from __future__ import annotations

from dataclasses import dataclass

from spacetime.problem.constraints.state_bounds import StateBounds
from spacetime.problem.modules import register


@register
@dataclass(frozen=True)
class ControlBounds(StateBounds):
    """lower <= u <= upper for every force-element control whose name matches `pattern` (a regular
    expression matched against the whole name: ".*/excitation"), at every node or, with `node`,
    the first or last one only; as `StateBounds` for controls."""

    name = "control_bounds"
    of = "control"
