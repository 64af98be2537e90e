"""One muscle as read from a model file: its name, its DeGroote-Fregly 2016 parameters and its path."""

from __future__ import annotations

import dataclasses

from spacetime.model.muscles.degroote import DeGrooteFregly2016Muscle
from spacetime.model.muscles.paths import MusclePath


@dataclasses.dataclass(frozen=True)
class MuscleDefinition:
    """A muscle: `parameters` (the curves' constants and flags) and `path` (its points)."""

    name: str
    parameters: DeGrooteFregly2016Muscle
    path: MusclePath
