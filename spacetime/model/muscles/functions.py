"""OpenSim's functions of one variable (the locations of MovingPathPoints) as CasADi expressions.

Each class holds what the .osim file gives and evaluates as OpenSim does: `SimmSpline` (which is
also what OpenSim reads a `NaturalCubicSpline` as) fits the coefficients by SIMM's algorithm (a
cubic spline whose end third derivatives come from divided differences of the first and last four
knots) and extrapolates linearly with the end slopes; `PiecewiseLinearFunction` likewise;
`Constant`, `LinearFunction` (slope, intercept) and `MultiplierFunction` (scale times a function).

One departure: OpenSim returns the end value exactly when the argument is within 2e-13 of an end
knot; here the end polynomial is evaluated there, which differs by at most 2e-13 times the slope.
"""

from __future__ import annotations

import dataclasses

import casadi
import numpy as np

# SIMM's floor on a knot spacing (TINY_NUMBER in OpenSim's SimmMacros.h): it keeps a repeated knot
# from dividing by zero, and is part of the coefficients OpenSim computes.
_TINY = 1e-7


@dataclasses.dataclass(frozen=True)
class Constant:
    """f(x) = value."""

    value: float

    def __call__(self, x):
        return self.value + 0 * x


@dataclasses.dataclass(frozen=True)
class LinearFunction:
    """f(x) = slope x + intercept (OpenSim's coefficients are slope, then intercept)."""

    slope: float
    intercept: float

    def __call__(self, x):
        return self.slope * x + self.intercept


@dataclasses.dataclass(frozen=True)
class MultiplierFunction:
    """f(x) = scale g(x)."""

    function: object
    scale: float

    def __call__(self, x):
        return self.function(x) * self.scale


def _piecewise(x, knots: np.ndarray, pieces, below, above):
    """pieces[k](x - knots[k]) on [knots[k], knots[k+1]], below(x) left of the first knot and
    above(x) right of the last, as nested casadi.if_else (every branch is a polynomial, so the
    unselected ones are finite and their derivatives vanish from the selected expression)."""
    n = len(knots)
    value = pieces[n - 2](x - knots[n - 2])
    for k in range(n - 3, -1, -1):
        value = casadi.if_else(x <= knots[k + 1], pieces[k](x - knots[k]), value)
    return casadi.if_else(x < knots[0], below(x), casadi.if_else(x > knots[-1], above(x), value))


def _check_knots(function) -> None:
    """ValueError unless a spline's knots are as many x as y, at least two, finite, x increasing."""
    kind, x, y = type(function).__name__, function.x, function.y
    if len(x) != len(y) or len(x) < 2:
        raise ValueError(f"{kind} needs as many x as y values, at least two (got {len(x)} x, {len(y)} y)")
    if not all(np.isfinite(x)) or not all(np.isfinite(y)):
        raise ValueError(f"{kind} x and y must be finite numbers")
    if any(b <= a for a, b in zip(x, x[1:])):
        raise ValueError(f"{kind} x must increase strictly (got {' '.join(f'{v:g}' for v in x)})")


@dataclasses.dataclass(frozen=True)
class SimmSpline:
    """OpenSim's SimmSpline through the knots (x, y): cubic on each interval, linear outside."""

    x: tuple[float, ...]
    y: tuple[float, ...]

    def __post_init__(self):
        _check_knots(self)

    def coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """b, c, d with f(x) = y[k] + t (b[k] + t (c[k] + t d[k])), t = x - x[k], by SIMM's
        algorithm in its order of operations (so that the numbers agree with OpenSim's to the bit)."""
        x, y = list(self.x), list(self.y)
        n = len(x)
        b, c, d = [0.0] * n, [0.0] * n, [0.0] * n
        if n == 2:
            t = max(_TINY, x[1] - x[0])
            b[0] = b[1] = (y[1] - y[0]) / t
            return np.array(b), np.array(c), np.array(d)
        nm1, nm2 = n - 1, n - 2
        # tridiagonal system: b the diagonal, d the off-diagonal, c the right-hand side
        d[0] = max(_TINY, x[1] - x[0])
        c[1] = (y[1] - y[0]) / d[0]
        for i in range(1, nm1):
            d[i] = max(_TINY, x[i + 1] - x[i])
            b[i] = 2.0 * (d[i - 1] + d[i])
            c[i + 1] = (y[i + 1] - y[i]) / d[i]
            c[i] = c[i + 1] - c[i]
        # end conditions: third derivatives at both ends from divided differences
        b[0], b[nm1] = -d[0], -d[nm2]
        c[0] = c[nm1] = 0.0
        if n > 3:
            d31 = max(_TINY, x[3] - x[1])
            d20 = max(_TINY, x[2] - x[0])
            d1 = max(_TINY, x[nm1] - x[n - 3])
            d2 = max(_TINY, x[nm2] - x[n - 4])
            d30 = max(_TINY, x[3] - x[0])
            d3 = max(_TINY, x[nm1] - x[n - 4])
            c[0] = c[2] / d31 - c[1] / d20
            c[nm1] = c[nm2] / d1 - c[n - 3] / d2
            c[0] = c[0] * d[0] * d[0] / d30
            c[nm1] = -c[nm1] * d[nm2] * d[nm2] / d3
        for i in range(1, n):  # forward elimination
            t = d[i - 1] / b[i - 1]
            b[i] -= t * d[i - 1]
            c[i] -= t * c[i - 1]
        c[nm1] /= b[nm1]  # back substitution
        for j in range(nm1):
            i = nm2 - j
            c[i] = (c[i] - d[i] * c[i + 1]) / b[i]
        b[nm1] = (y[nm1] - y[nm2]) / d[nm2] + d[nm2] * (c[nm2] + 2.0 * c[nm1])
        for i in range(nm1):
            b[i] = (y[i + 1] - y[i]) / d[i] - d[i] * (c[i + 1] + 2.0 * c[i])
            d[i] = (c[i + 1] - c[i]) / d[i]
            c[i] *= 3.0
        c[nm1] *= 3.0
        d[nm1] = d[nm2]
        return np.array(b), np.array(c), np.array(d)

    def __call__(self, x):
        b, c, d = self.coefficients()
        y, knots = self.y, np.array(self.x)
        pieces = [lambda t, k=k: y[k] + t * (b[k] + t * (c[k] + t * d[k])) for k in range(len(knots))]
        return _piecewise(x, knots, pieces, lambda s: y[0] + (s - knots[0]) * b[0],
                          lambda s: y[-1] + (s - knots[-1]) * b[-1])


@dataclasses.dataclass(frozen=True)
class PiecewiseLinearFunction:
    """OpenSim's PiecewiseLinearFunction through (x, y), extended with the end slopes."""

    x: tuple[float, ...]
    y: tuple[float, ...]

    def __post_init__(self):
        _check_knots(self)

    def __call__(self, x):
        knots, y = np.array(self.x), self.y
        slopes = [(y[i + 1] - y[i]) / max(_TINY, knots[i + 1] - knots[i]) for i in range(len(knots) - 1)]
        slopes.append(slopes[-1])
        pieces = [lambda t, k=k: y[k] + t * slopes[k] for k in range(len(knots))]
        return _piecewise(x, knots, pieces, lambda s: y[0] + (s - knots[0]) * slopes[0],
                          lambda s: y[-1] + (s - knots[-1]) * slopes[-1])


FUNCTION_TYPES = ("Constant", "LinearFunction", "SimmSpline", "NaturalCubicSpline", "PiecewiseLinearFunction",
                  "MultiplierFunction")
