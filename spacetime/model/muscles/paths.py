"""Muscle paths through path points (OpenSim's GeometryPath without wrapping) as CasADi expressions of q.

A path is a list of points, each fixed to a body (a frame of the Pinocchio model named after the
OpenSim body; the ground is the world). A `PathPoint` sits at a fixed location in its body; a
`ConditionalPathPoint` is part of the path only while its coordinate is within its range (OpenSim
widens the range by 1e-5 on both sides); a `MovingPathPoint`'s location in its body is three
functions of one coordinate, evaluated at the coordinate clamped to its range, as OpenSim does.

The path's length is the sum of the straight segments between consecutive active points. OpenSim
switches a conditional point on and off discretely, and so does this (casadi.if_else): the length
is continuous only where the point lies on the line between its neighbours when it switches, and
its derivatives jump there. A gradient-based solver sees one side of the switch at a time, as Moco's
does (Moco evaluates the same discrete OpenSim path).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import casadi
import numpy as np

# OpenSim's ConditionalPathPoint::isActive widens the range by this on both sides.
CONDITIONAL_RANGE_MARGIN = 1e-5


@dataclasses.dataclass(frozen=True)
class PathPoint:
    """A point fixed in a body: `location` (m) in the body's frame."""

    name: str
    body: str
    location: tuple[float, float, float]


@dataclasses.dataclass(frozen=True)
class ConditionalPathPoint:
    """A point fixed in a body that is on the path while `coordinate` is in `range` (+- 1e-5)."""

    name: str
    body: str
    location: tuple[float, float, float]
    coordinate: str
    range: tuple[float, float]


@dataclasses.dataclass(frozen=True)
class MovingPathPoint:
    """A point whose location in its body is (x(c), y(c), z(c)) of one coordinate c, clamped to
    `coordinate_range`; an axis without a coordinate is its function at 0 (OpenSim's convention)."""

    name: str
    body: str
    functions: tuple[Callable, Callable, Callable]
    coordinates: tuple[str | None, str | None, str | None]
    coordinate_ranges: tuple[tuple[float, float] | None, ...]


@dataclasses.dataclass(frozen=True)
class MusclePath:
    """The points of one muscle's path, in order."""

    points: tuple[PathPoint | ConditionalPathPoint | MovingPathPoint, ...]

    @property
    def bodies(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(point.body for point in self.points))

    @property
    def coordinates(self) -> tuple[str, ...]:
        """The coordinates the path's shape depends on besides the bodies' motion."""
        names = []
        for point in self.points:
            if isinstance(point, ConditionalPathPoint):
                names.append(point.coordinate)
            elif isinstance(point, MovingPathPoint):
                names += [c for c in point.coordinates if c is not None]
        return tuple(dict.fromkeys(names))


def local_location(point, coordinate_value: Callable[[str], casadi.SX]):
    """The point's location in its body's frame (3-vector expression)."""
    if isinstance(point, MovingPathPoint):
        entries = []
        for function, name, bounds in zip(point.functions, point.coordinates, point.coordinate_ranges):
            if name is None:
                entries.append(function(casadi.SX(0.0)))
                continue
            value = coordinate_value(name)
            if bounds is not None:  # OpenSim's clamp(min, value, max)
                value = casadi.fmin(casadi.fmax(value, bounds[0]), bounds[1])
            entries.append(function(value))
        return casadi.vertcat(*entries)
    return casadi.SX(np.array(point.location, dtype=float).reshape(3, 1))


def is_active(point, coordinate_value: Callable[[str], casadi.SX]):
    """1 where the point is on the path, 0 where not (an expression; True for a non-conditional point)."""
    if isinstance(point, ConditionalPathPoint):
        value = coordinate_value(point.coordinate)
        low, high = point.range
        return casadi.logic_and(value >= low - CONDITIONAL_RANGE_MARGIN, value <= high + CONDITIONAL_RANGE_MARGIN)
    return None


def path_length(path: MusclePath, position: Callable[[object], casadi.SX],
                coordinate_value: Callable[[str], casadi.SX]):
    """The length of the path: for each pair of points i < j with every point between them
    conditional, |p_i - p_j| counts when i and j are active and those between are not."""
    points = path.points
    positions = [position(point) for point in points]
    active = [is_active(point, coordinate_value) for point in points]
    length = casadi.SX(0.0)
    for i in range(len(points)):
        between = []  # the conditions that the points strictly between i and j are inactive
        for j in range(i + 1, len(points)):
            condition = [c for c in (active[i], active[j]) if c is not None] + between
            segment = casadi.norm_2(positions[j] - positions[i])
            if condition:
                test = condition[0]
                for other in condition[1:]:
                    test = casadi.logic_and(test, other)
                segment = casadi.if_else(test, segment, 0.0)
            length += segment
            if active[j] is None:
                break  # a point that is always on the path ends every segment that reaches it
            between.append(casadi.logic_not(active[j]))
    return length
