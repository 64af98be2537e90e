"""The nonlinear program a problem becomes: variables, labelled constraint blocks, objective terms.

Every constraint block remembers which module added it and at which nodes, so a failed solve can
say which constraints are violated (module, node, value) instead of returning an anonymous vector.

The symbols are casadi.SX (every operation one scalar node, the default) or casadi.MX (matrix
operations, and a per-node function mapped over the nodes stays one call node however many nodes
there are: its derivatives are built once, not once per node). Modules write the same code for
both as long as they use symbol-agnostic casadi calls (see `spacetime.problem.problem.Problem.build`).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import casadi
import numpy as np

from spacetime.errors import ProblemError


# CasADi serializes a function that calls a Callback (it cannot deserialize it) with the class
# name of the call's target in its stream, each byte as two letters 'a'-'p', low half first.
_CALLBACK_IN_SERIALIZED = "".join(chr(97 + (byte & 15)) + chr(97 + (byte >> 4)) for byte in b"CallbackInternal")


@dataclass(frozen=True)
class ConstraintBlock:
    """Rows of g added by one module: `expression` is (rows, len(nodes)), one column per node."""

    module: str
    start: int
    rows: int
    nodes: tuple[int, ...]


@dataclass
class NLP:
    """x, f(x), g(x) with bounds and an initial guess; built by modules, solved by a solver."""

    variables: list[tuple[str, casadi.SX, np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)
    constraints: list[tuple[casadi.SX, np.ndarray, np.ndarray]] = field(default_factory=list)
    blocks: list[ConstraintBlock] = field(default_factory=list)
    objective_terms: list[tuple[str, casadi.SX]] = field(default_factory=list)
    _rows: int = 0
    symbols: type = casadi.SX  # casadi.SX or casadi.MX: the type of every variable and expression

    def __post_init__(self):
        if self.symbols not in (casadi.SX, casadi.MX):
            raise ProblemError(f"NLP symbols must be casadi.SX or casadi.MX, got {self.symbols!r}")

    def _expression(self, where: str, expression):
        """`expression` as this NLP's symbol type; numbers and arrays become constants."""
        other = casadi.MX if self.symbols is casadi.SX else casadi.SX
        if isinstance(expression, other):
            raise TypeError(f"{where}: a casadi.{other.__name__} expression in an NLP of casadi."
                            f"{self.symbols.__name__} symbols")
        return self.symbols(expression)

    def variable(self, name: str, shape: tuple[int, int], lower, upper, guess) -> casadi.SX:
        """A block of decision variables with elementwise bounds and initial guess."""
        x = self.symbols.sym(name, *shape)
        lower, upper, guess = (np.broadcast_to(np.asarray(b, dtype=float), shape).copy()
                               for b in (lower, upper, guess))
        if np.any(lower > upper):
            raise ProblemError(f"variable '{name}': a lower bound is above its upper bound")
        self.variables.append((name, x, lower, upper, guess))
        return x

    def constrain(self, module: str, expression, lower=0.0, upper=0.0, nodes=None) -> None:
        """lower <= expression <= upper; columns of `expression` are the nodes listed in `nodes`."""
        expression = self._expression(module, expression)
        if expression.is_empty():
            return
        columns = expression.shape[1]
        nodes = tuple(range(columns)) if nodes is None else tuple(nodes)
        if len(nodes) != columns:
            raise ProblemError(f"{module}: {columns} constraint columns for {len(nodes)} nodes")
        flat = casadi.vec(expression)  # column-major: node by node
        lower = np.broadcast_to(np.asarray(lower, dtype=float), expression.shape).flatten(order="F")
        upper = np.broadcast_to(np.asarray(upper, dtype=float), expression.shape).flatten(order="F")
        if np.any(lower > upper):
            raise ProblemError(f"{module}: a lower bound is above its upper bound")
        self.constraints.append((flat, lower, upper))
        self.blocks.append(ConstraintBlock(module, self._rows, expression.shape[0], nodes))
        self._rows += flat.numel()

    def minimize(self, module: str, expression) -> None:
        self.objective_terms.append((module, self._expression(module, expression)))

    def include(self, other: NLP, prefix: str) -> None:
        """Add another NLP's variables, constraint blocks and objective terms, each name prefixed
        with `prefix` ("prefix/q", "prefix: heel_strike(...)"): one phase of a multiphase problem."""
        if other.symbols is not self.symbols:
            raise ProblemError(f"{prefix}: an NLP of casadi.{other.symbols.__name__} symbols included in one "
                               f"of casadi.{self.symbols.__name__}")
        self.variables += [(f"{prefix}/{name}", *rest) for name, *rest in other.variables]
        self.constraints += other.constraints
        self.blocks += [ConstraintBlock(f"{prefix}: {b.module}", self._rows + b.start, b.rows, b.nodes)
                        for b in other.blocks]
        self._rows += other._rows
        self.objective_terms += [(f"{prefix}: {module}", term) for module, term in other.objective_terms]

    # --- assembled views ----------------------------------------------------------------------
    @property
    def x(self) -> casadi.SX:
        return casadi.vertcat(*[casadi.vec(v[1]) for v in self.variables])

    def _stack(self, index: int) -> np.ndarray:
        return np.concatenate([v[index].flatten(order="F") for v in self.variables])

    @property
    def lbx(self) -> np.ndarray:
        return self._stack(2)

    @property
    def ubx(self) -> np.ndarray:
        return self._stack(3)

    @property
    def x0(self) -> np.ndarray:
        return self._stack(4)

    @property
    def f(self) -> casadi.SX:
        return sum((term for _, term in self.objective_terms), self.symbols(0))

    @property
    def g(self) -> casadi.SX:
        return casadi.vertcat(*[c[0] for c in self.constraints]) if self.constraints else self.symbols(0, 1)

    @property
    def lbg(self) -> np.ndarray:
        return np.concatenate([c[1] for c in self.constraints]) if self.constraints else np.zeros(0)

    @property
    def ubg(self) -> np.ndarray:
        return np.concatenate([c[2] for c in self.constraints]) if self.constraints else np.zeros(0)

    def function(self) -> casadi.Function:
        """x -> (f, g): what the solver sees; bounds and the guess are its call arguments."""
        return casadi.Function("nlp", [self.x], [self.f, self.g], ["x"], ["f", "g"])

    def holds_callbacks(self) -> bool:
        """Whether the NLP calls a casadi.Callback (the analytical derivatives of a large model,
        `spacetime.model.analytical`): it then has first derivatives only, and no C code."""
        if self.symbols is casadi.SX:  # SX graphs cannot call callbacks
            return False
        return _CALLBACK_IN_SERIALIZED in self.function().serialize()

    def fingerprint(self) -> str:
        """A hash of the problem's structure and constants (not its bounds or guess): two NLPs
        with the same fingerprint can share one solver and its compiled derivatives."""
        # A callback serializes as its name, which for spacetime's analytical ones holds a hash of
        # their model and recipe (spacetime.model.analytical.Recipe.digest)
        return hashlib.sha256(self.function().serialize().encode()).hexdigest()

    def violations(self, g: np.ndarray, x: np.ndarray, tolerance: float) -> list[dict]:
        """Constraints violated by more than `tolerance`, as {module, node, row, value, bound}."""
        found = []
        lbg, ubg = self.lbg, self.ubg
        for block in self.blocks:
            for k, node in enumerate(block.nodes):
                for r in range(block.rows):
                    i = block.start + k * block.rows + r
                    excess = max(lbg[i] - g[i], g[i] - ubg[i])
                    if excess > tolerance:
                        found.append({"module": block.module, "node": node, "row": r,
                                      "value": float(g[i]), "lower": float(lbg[i]), "upper": float(ubg[i])})
        offset, lbx, ubx = 0, self.lbx, self.ubx
        for name, block, _, _, _ in self.variables:
            for i in range(block.numel()):
                j = offset + i
                if max(lbx[j] - x[j], x[j] - ubx[j]) > tolerance:
                    found.append({"module": f"bounds of {name}", "node": i // block.shape[0],
                                  "row": i % block.shape[0], "value": float(x[j]),
                                  "lower": float(lbx[j]), "upper": float(ubx[j])})
            offset += block.numel()
        return found
