"""The stage-wise layout of an NLP: the same problem with its decisions and constraints ordered
node by node, as structure-exploiting solvers (FATROP; HPIPM inside sqpmethod) need it.

Such a solver sees, per stage k, a state x_k and a control u_k, the dynamics
x_{k+1} - F(x_k, u_k) = 0 as the first rows of the stage, then path constraints of (x_k, u_k)
only, and an objective whose Hessian is block diagonal, one block per stage. spacetime's NLPs
have other couplings: the time step (or duration) is one decision used at every node, a
periodicity joins the last node to the first, finite differences join three or four nodes.

`stagewise(nlp, nodes_of, n)` makes the layout from any NLP built with casadi.SX symbols, by
lifetimes: each original decision belongs to a node (its column's node) or is global (node 0),
enters the stages as a control of its node's stage (the last node's one stage early, so that the
last stage has no controls) and is carried from there as a constant state (copy_{k+1} = copy_k,
a gap-closing row) up to the last stage whose rows read it. Each constraint row, and each addend
of the objective (split into a sum of terms first: an integral becomes one term per node),
belongs to the stage of the latest node it reads, and reads there the stage's own copies. So the
duration is a state carried through every stage, the first node's state is carried to the last
stage where a periodicity reads it, and a three-node difference carries two nodes back. A row
that reads more than `MAX_NODES_PER_ROW` nodes (an integral or an average written as one
constraint) would carry whole trajectories: it is refused with the module that added it.

Each stage's rows and terms become one SX function of its (x_k, u_k); stages whose functions
have the same operations and constants (to SAME_CONSTANTS) share one, mapped over them, and the
layout is a casadi.MX expression of those calls: derivatives are generated once per distinct
stage, and compiled code does not grow with the node count.

The layout is a permutation with copies: `to_stagewise` maps an original decision vector onto
the stage-wise one (every copy takes its original's value), `to_original` reads the original
back from the copies that carry the bounds. At such points the stage-wise NLP has the same
objective and, row for row (`rows`), the same constraint values.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi
import numpy as np

from spacetime.errors import ProblemError
from spacetime.nlp.nlp import NLP

# A constraint row or objective term reading more nodes than this is refused: each extra node is
# one more copy of a node's decisions carried as states through the stages between.
MAX_NODES_PER_ROW = 8
# Splitting the objective into addends stops at this many (then the remainder stays whole).
MAX_ADDENDS = 2_000_000
_SUMS = (casadi.OP_ADD, casadi.OP_SUB)


@dataclass(frozen=True)
class StageLayout:
    """An NLP laid out stage by stage (see the module docstring): decisions `x` ordered
    [x_0, u_0, x_1, u_1, ..., x_N, u_N], constraints `g` ordered per stage as gap-closing rows
    (nx[k+1] of them, k < N) then path rows (ng[k]); `f` a sum of per-stage terms."""

    x: casadi.MX
    f: casadi.MX
    g: casadi.MX
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    nx: tuple[int, ...]  # states per stage, N + 1 entries
    nu: tuple[int, ...]  # controls per stage
    ng: tuple[int, ...]  # path constraint rows per stage
    original: np.ndarray  # per stage-wise decision: the index of the original decision it copies
    canonical: np.ndarray  # per original decision: the index of its bounded copy (its control)
    rows: np.ndarray  # per stage-wise row: the original row it is, or -1 for a gap-closing row
    # The stage functions z_k = (x_k, u_k) -> (path rows, objective term), each with its stages
    stage_functions: tuple[tuple[casadi.Function, tuple[int, ...]], ...] = ()

    @property
    def stages(self) -> int:
        """N + 1: the number of stages (one per node)."""
        return len(self.nx)

    def to_stagewise(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=float).ravel()[self.original]

    def to_original(self, y: np.ndarray) -> np.ndarray:
        return np.asarray(y, dtype=float).ravel()[self.canonical]

    def structure(self) -> dict:
        """FATROP's manual structure options: N, nx, nu, ng."""
        return {"N": self.stages - 1, "nx": list(self.nx), "nu": list(self.nu), "ng": list(self.ng)}

    def hessian_blocks(self) -> casadi.Sparsity:
        """The sparsity FATROP reads the Lagrangian's Hessian in: one dense block per stage."""
        blocks = [casadi.Sparsity.dense(nx + nu, nx + nu) for nx, nu in zip(self.nx, self.nu)]
        return casadi.diagcat(*blocks)


def addends(expression: casadi.SX) -> list[casadi.SX]:
    """`expression` (a scalar SX) as a list of terms whose sum it is: sums are split, and a
    product or quotient of a sum by an expression that is not a sum is distributed over it (an
    integral, duration times a weighted sum, becomes one term per node)."""
    found, stack = [], [(expression, None)]
    while stack:
        e, factor = stack.pop()
        if len(found) + len(stack) > MAX_ADDENDS:
            found.append(e if factor is None else factor * e)
            continue
        op = e.op() if not e.is_leaf() else None
        if op in _SUMS:
            stack.append((e.dep(0), factor))
            stack.append((e.dep(1), _negated(factor) if op == casadi.OP_SUB else factor))
        elif op == casadi.OP_NEG:
            stack.append((e.dep(0), _negated(factor)))
        elif op == casadi.OP_MUL and (e.dep(0).op() in _SUMS) != (e.dep(1).op() in _SUMS) and not (
                e.dep(0).is_leaf() and e.dep(1).is_leaf()):
            total, other = (e.dep(0), e.dep(1)) if e.dep(0).op() in _SUMS else (e.dep(1), e.dep(0))
            stack.append((total, other if factor is None else factor * other))
        elif op == casadi.OP_DIV and not e.dep(0).is_leaf() and e.dep(0).op() in _SUMS:
            inverse = 1 / e.dep(1)
            stack.append((e.dep(0), inverse if factor is None else factor * inverse))
        else:
            found.append(e if factor is None else factor * e)
    return found


def _negated(factor):
    return casadi.SX(-1) if factor is None else -factor


def _row_nodes(sparsity: casadi.Sparsity, node: np.ndarray) -> list[np.ndarray]:
    """Per row of a Jacobian sparsity: the decisions it reads."""
    transposed = sparsity.T
    colind, row = transposed.colind(), np.asarray(transposed.row(), dtype=int)
    return [row[colind[i]:colind[i + 1]] for i in range(sparsity.size1())]


def stagewise(nlp: NLP, nodes_of: Mapping[str, Sequence[int] | None], n: int, where: str = "stage-wise layout"
              ) -> StageLayout:
    """`nlp` (casadi.SX symbols) laid out stage by stage, one stage per node 0 .. n - 1.

    `nodes_of` maps each variable block's name to the node of each of its columns, or None for
    a global block (the duration): every block must be named. A ProblemError naming `where` and
    the module when a constraint row or an objective term reads more than MAX_NODES_PER_ROW nodes.
    """
    if nlp.symbols is not casadi.SX:
        raise ProblemError(f"{where}: the stage-wise layout needs an NLP of casadi.SX symbols")
    node = []
    for name, block, *_ in nlp.variables:
        if name not in nodes_of:
            raise ProblemError(f"{where}: no node given for the decisions '{name}'")
        columns = nodes_of[name]
        rows = block.shape[0]
        if columns is None:
            node += [-1] * block.numel()
        else:
            if len(columns) != block.shape[1]:
                raise ProblemError(f"{where}: '{name}' has {block.shape[1]} columns, {len(columns)} nodes given")
            node += [int(columns[i // rows]) for i in range(block.numel())]
    node = np.asarray(node, dtype=int)
    # A decision enters as a control of its node's stage (a global one at the first stage), the
    # last node's at the stage before, carried into the last as states: the last stage has no
    # controls, as HPIPM's structure requires (FATROP takes either).
    intro = np.clip(node, 0, max(n - 2, 0))
    x, g = nlp.x, nlp.g
    size, rows = x.numel(), g.numel()

    # The objective as addends, each labelled by its module.
    terms, term_module = [], []
    for module, term in nlp.objective_terms:
        split = addends(term) if term.numel() == 1 else [term[i] for i in range(term.numel())]
        terms += split
        term_module += [module] * len(split)
    term_sp = casadi.jacobian_sparsity(casadi.vertcat(*terms), x) if terms else casadi.Sparsity(0, size)
    row_sp = casadi.jacobian_sparsity(g, x) if rows else casadi.Sparsity(0, size)

    module_of_row = np.empty(rows, dtype=object)
    for block in nlp.blocks:
        module_of_row[block.start:block.start + block.rows * len(block.nodes)] = block.module

    def stages_of(sparsity, label):
        stage = np.zeros(sparsity.size1(), dtype=int)
        for i, read in enumerate(_row_nodes(sparsity, node)):
            nodes = set(np.maximum(node[read], 0).tolist())
            local = {k for k in node[read].tolist() if k >= 0}
            if len(local) > MAX_NODES_PER_ROW:
                raise ProblemError(f"{where}: {label(i)} couples {len(local)} nodes in one expression; the stage-wise "
                                   f"layout (fatrop) takes expressions of at most {MAX_NODES_PER_ROW} nodes (no "
                                   "integral or average over the motion as one constraint); solve it with ipopt")
            stage[i] = max(nodes) if nodes else 0
        return stage, [read for read in _row_nodes(sparsity, node)]

    row_stage, row_reads = stages_of(row_sp, lambda i: f"the constraint of module '{module_of_row[i]}'")
    term_stage, term_reads = stages_of(term_sp, lambda i: f"the objective '{term_module[i]}'")

    last = intro.copy()
    for stage, reads in ((row_stage, row_reads), (term_stage, term_reads)):
        for k, read in zip(stage, reads):
            np.maximum.at(last, read, k)

    # Stage k: states = decisions introduced before k and read at k or later; controls = introduced at k.
    order = np.arange(size)
    states = [order[(intro < k) & (last >= k)] for k in range(n)]
    controls = [order[intro == k] for k in range(n)]
    # The first stage's carried decisions are its states, not controls: an initial state is free
    # in FATROP, and CasADi's structure detection takes a gap-closing row only if it reads a state.
    states[0], controls[0] = order[(intro == 0) & (last >= 1)], order[(intro == 0) & (last < 1)]
    copy = {}  # (decision, stage) -> index in the stage-wise vector
    original, position = [], 0
    for k in range(n):
        for i in np.concatenate([states[k], controls[k]]):
            copy[(int(i), k)] = position
            original.append(int(i))
            position += 1
    original = np.asarray(original, dtype=int)
    canonical = np.asarray([copy[(i, int(intro[i]))] for i in range(size)], dtype=int)
    lbx = np.full(position, -np.inf)
    ubx = np.full(position, np.inf)
    lbx[canonical], ubx[canonical] = nlp.lbx, nlp.ubx

    # Each stage's rows and objective terms as a function of its own (x_k, u_k); stages whose
    # functions are the same (the interior nodes, as a rule) share one, mapped over them.
    rows_by_stage = [np.flatnonzero(row_stage == k) for k in range(n)]
    terms_by_stage = [np.flatnonzero(term_stage == k) for k in range(n)]
    groups: dict[str, list[_Group]] = {}
    offsets = np.cumsum([0] + [len(states[k]) + len(controls[k]) for k in range(n)])
    for k in range(n):
        alive = np.concatenate([states[k], controls[k]]).astype(int).tolist()
        z = casadi.SX.sym("z", len(alive))
        theirs = casadi.vertcat(*[x[i] for i in alive]) if alive else casadi.SX(0, 1)
        path = rows_by_stage[k].tolist()
        rows_k = casadi.substitute(g[path], theirs, z) if path else casadi.SX(0, 1)
        local = terms_by_stage[k].tolist()
        cost = casadi.substitute(casadi.sum1(casadi.vertcat(*[terms[i] for i in local])), theirs, z) if local else (
            casadi.SX(0))
        function = casadi.Function("stage", [z], [rows_k, cost])
        _group(groups, function, k)

    y = casadi.MX.sym("y", position)
    pieces, order_of = [], []  # the rows as computed, and the stage-wise position of each
    stage_start = np.zeros(n, dtype=int)  # first row of each stage in the stage-wise order
    gap_count = [len(states[k + 1]) if k + 1 < n else 0 for k in range(n)]
    ng = [int(rows_by_stage[k].size) for k in range(n)]
    stage_start[1:] = np.cumsum([gap_count[k] + ng[k] for k in range(n)])[:-1]
    nexts, currents, gap_positions = [], [], []
    for k in range(n - 1):
        for j, i in enumerate(states[k + 1]):
            nexts.append(copy[(int(i), k + 1)])
            currents.append(copy[(int(i), k)])
            gap_positions.append(stage_start[k] + j)
    if nexts:  # gap-closing rows: each state of the next stage copies its value at this stage
        pieces.append(y[nexts] - y[currents])
        order_of += gap_positions
    f = casadi.MX(0)
    for function, stages_here in ((group.function, group.stages) for found in groups.values() for group in found):
        size_z = function.size1_in(0)
        columns = [list(range(offsets[k], offsets[k] + size_z)) for k in stages_here]
        z = casadi.reshape(y[sum(columns, [])], size_z, len(stages_here)) if size_z else casadi.MX(0, len(stages_here))
        mapped = function.map(len(stages_here)) if len(stages_here) > 1 else function
        rows_out, cost_out = mapped(z)
        f += casadi.sum2(cost_out)
        rows_here = function.size1_out(0)
        if rows_here:
            pieces.append(casadi.vec(rows_out))
            order_of += [stage_start[k] + gap_count[k] + r for k in stages_here for r in range(rows_here)]
    total = int(sum(gap_count) + sum(ng))
    if pieces:
        computed = casadi.vertcat(*pieces)
        position_of = np.empty(total, dtype=int)
        position_of[np.asarray(order_of, dtype=int)] = np.arange(total)
        g_new = computed[position_of.tolist()]
    else:
        g_new = casadi.MX(0, 1)
    lbg, ubg = np.zeros(total), np.zeros(total)
    row_index = np.full(total, -1, dtype=int)
    for k in range(n):
        where_rows = stage_start[k] + gap_count[k] + np.arange(ng[k])
        lbg[where_rows], ubg[where_rows] = nlp.lbg[rows_by_stage[k]], nlp.ubg[rows_by_stage[k]]
        row_index[where_rows] = rows_by_stage[k]
    return StageLayout(x=y, f=f, g=g_new, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg,
                       nx=tuple(len(s) for s in states), nu=tuple(len(c) for c in controls), ng=tuple(ng),
                       original=original, canonical=canonical, rows=row_index,
                       stage_functions=tuple((group.function, tuple(group.stages)) for found in groups.values()
                                             for group in found))


@dataclass
class _Group:
    """Stages that share one stage function: same operations, constants equal to SAME_CONSTANTS."""

    function: casadi.Function
    constants: np.ndarray
    positions: list[int]  # the instructions that load the constants
    stages: list[int]


# Two stage functions with the same operations share one when their constants agree to this
# relative tolerance: the nodes' weights and steps differ in their last bits (a linspace's
# rounding), and sharing turns n copies of a stage's code into one mapped function.
SAME_CONSTANTS = 1e-13


def _group(groups: dict[str, list[_Group]], function: casadi.Function, stage: int) -> None:
    """Put `stage`, whose function is `function`, into the group of an equal function, or a new one."""
    found = groups.setdefault(function.str(True), [])
    positions = found[0].positions if found else [i for i in range(function.n_instructions())
                                                  if function.instruction_id(i) == casadi.OP_CONST]
    constants = np.array([function.instruction_constant(i) for i in positions])
    for group in found:
        if np.all(np.abs(constants - group.constants) <= SAME_CONSTANTS * np.abs(group.constants)):
            group.stages.append(stage)
            return
    found.append(_Group(function, constants, positions, [stage]))


def check_structure(layout: StageLayout, hessian: casadi.Sparsity, where: str) -> None:
    """A ProblemError when the sparsity of a Lagrangian's Hessian of the layout reaches outside
    the per-stage blocks (FATROP reads only the blocks and would drop the rest silently). The
    layout is block diagonal by construction: this guards the construction."""
    blocks = layout.hessian_blocks()
    if (hessian + blocks).nnz() != blocks.nnz():
        raise ProblemError(f"{where}: the stage-wise layout's Hessian couples two stages; solve it with ipopt")
