"""A solve's progress in a file, so that a long solve or multistart killed mid-way can resume.

While IPOPT (or CasADi's sqpmethod) iterates, the latest iterate x and its multipliers are written
to the checkpoint file (atomically: a temporary file beside it, then `os.replace`; at most once per
SAVE_EVERY_S, and at the end). The file records the problem's name and its NLP fingerprint, so a
checkpoint is never applied to another problem. A multistart's checkpoint also records the starts
that finished (their summaries, as `Solution.starts`) and the best one's x.

Resuming warm-starts IPOPT from x with its multipliers (`warm_start_init_point`): the barrier
iteration goes on near where it stopped instead of leaving the interior point from scratch, which
from a half-converged x can end in another local minimum.

The file is an .npz archive (numpy arrays and one JSON string, read with allow_pickle=False:
loading never runs code from it).
"""

from __future__ import annotations

import json
import os
import pathlib
import time
import zipfile
from dataclasses import dataclass, field
from typing import Any

import casadi
import numpy as np

from spacetime import _interrupts as interrupts
from spacetime._files import check_destination, write_file
from spacetime.errors import ResultsError

CHECKPOINT_FORMAT = "spacetime-checkpoint"
SAVE_EVERY_S = 1.0  # an iterate is a few kB to a few MB: once a second costs nothing next to a solve
ARRAYS = ("x", "lam_x", "lam_g", "best_x")


@dataclass(frozen=True)
class Checkpoint:
    """What a checkpoint file holds. `x` (with `lam_x`, `lam_g`) is the latest iterate of the solve
    in progress, None when a multistart stopped between two starts."""

    path: pathlib.Path
    problem: str
    fingerprint: str
    iteration: int
    x: np.ndarray | None = field(repr=False)
    lam_x: np.ndarray | None = field(repr=False)
    lam_g: np.ndarray | None = field(repr=False)
    kind: str = "solve"  # or "multistart"
    multistart: dict[str, Any] = field(default_factory=dict)  # plan, starts, start, best, totals
    best_x: np.ndarray | None = field(default=None, repr=False)

    def check(self, problem: str, fingerprint: str, kind: str) -> Checkpoint:
        """This checkpoint, if it was saved by a `kind` solve of this very NLP; else a ResultsError."""
        if fingerprint != self.fingerprint:
            raise ResultsError(f"{self.path}: checkpoint of problem '{self.problem}' (NLP fingerprint "
                               f"{self.fingerprint[:12]}), not of '{problem}' as built now ({fingerprint[:12]}); "
                               "resume with the same problem and settings, or delete the checkpoint")
        if kind != self.kind:
            raise ResultsError(f"{self.path}: a {self.kind} checkpoint; resume it with "
                               f"{'solve_multistart' if self.kind == 'multistart' else 'solve'}")
        return self


class CheckpointWriter:
    """Writes a solve's iterates to one checkpoint file, at most once per SAVE_EVERY_S unless forced.

    `multistart` and `best_x` are the multistart's state, saved with every iterate."""

    def __init__(self, path: str | os.PathLike, problem: str, fingerprint: str, kind: str = "solve"):
        self.path = pathlib.Path(path)
        check_replaceable(self.path)
        self.header = {"format": CHECKPOINT_FORMAT, "problem": problem, "fingerprint": fingerprint, "kind": kind}
        self.multistart: dict[str, Any] = {}
        self.best_x: np.ndarray | None = None
        self.last_save = -np.inf

    def record(self, x, lam_x, lam_g, iteration: int, force: bool = False) -> None:
        if not force and time.monotonic() - self.last_save < SAVE_EVERY_S:
            return
        arrays = {"x": x, "lam_x": lam_x, "lam_g": lam_g, "best_x": self.best_x}
        meta = {**self.header, "iteration": int(iteration), "multistart": self.multistart}
        save_arrays(self.path, meta, {k: np.asarray(v, dtype=float).ravel() for k, v in arrays.items() if v is not None})
        self.last_save = time.monotonic()


def check_replaceable(path: pathlib.Path) -> None:
    """ResultsError unless a checkpoint may be written at `path`: nothing is there, or a spacetime
    checkpoint (which a new solve replaces), never another file; and, when new, it can be created."""
    if not os.path.lexists(path):
        check_destination(path, reserve=len(".XXXXXXXX.partial") + 1)
        return
    if path.is_symlink() or not path.is_file():
        raise ResultsError(f"{path}: exists and is not a file; a checkpoint cannot be written there")
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"])) if "meta" in data.files else None
    except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError):
        meta = None
    if not isinstance(meta, dict) or meta.get("format") != CHECKPOINT_FORMAT:
        raise ResultsError(f"{path}: exists and is not a spacetime checkpoint; refusing to replace it (move it, "
                           "or choose another name)")


def save_arrays(path: pathlib.Path, meta: dict, arrays: dict[str, np.ndarray]) -> None:
    """`meta` (as JSON) and `arrays` in the .npz at `path`, which holds the old or the new content
    at every instant (`spacetime._files.write_file`)."""
    def write(target: pathlib.Path) -> None:
        with target.open("wb") as stream:  # a file object: np.savez would append .npz to the name
            np.savez(stream, meta=np.array(json.dumps(meta)), **arrays)

    write_file(path, write, what="writing the checkpoint")


def load_checkpoint(path: str | os.PathLike) -> Checkpoint:
    """The checkpoint in `path`; a ResultsError naming the file if it is missing or not one."""
    path = pathlib.Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {name: np.array(data[name], dtype=float) for name in ARRAYS if name in data.files}
        if not isinstance(meta, dict) or meta.get("format") != CHECKPOINT_FORMAT:
            raise ValueError("no spacetime-checkpoint header")
        checkpoint = Checkpoint(path=path, problem=str(meta["problem"]), fingerprint=str(meta["fingerprint"]),
                                iteration=int(meta["iteration"]), x=arrays.get("x"), lam_x=arrays.get("lam_x"),
                                lam_g=arrays.get("lam_g"), kind=str(meta["kind"]),
                                multistart=dict(meta["multistart"]), best_x=arrays.get("best_x"))
        if (checkpoint.x is None) != (checkpoint.lam_x is None) or (checkpoint.x is None) != (checkpoint.lam_g is None):
            raise ValueError("an iterate without its multipliers")
        return checkpoint
    except FileNotFoundError:
        raise ResultsError(f"{path}: no checkpoint to resume from") from None
    except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ResultsError(f"{path}: not a readable spacetime checkpoint ({reason}); delete it to "
                           "start afresh") from None


class IterateRecorder(casadi.Callback):
    """The `iteration_callback` of CasADi's nlpsol: passes each iterate to `target`, if set.

    One recorder serves every solver of an NLP size (its inputs are sized by x and g only), and
    its target is set for the duration of one call, so checkpointed solves share solvers."""

    def __init__(self, nx: int, ng: int):
        casadi.Callback.__init__(self)
        self.nx, self.ng = nx, ng
        self.target = None  # (x, lam_x, lam_g, iteration) -> None
        self.iteration = 0
        self.error: BaseException | None = None
        self.construct(f"iterate_recorder_{nx}_{ng}", {})

    def get_n_in(self):
        return casadi.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return casadi.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        size = {"f": 1, "x": self.nx, "lam_x": self.nx, "g": self.ng, "lam_g": self.ng}.get(casadi.nlpsol_out(i))
        return casadi.Sparsity(0, 0) if size is None else casadi.Sparsity.dense(size)

    def start(self, target) -> None:
        self.target, self.iteration, self.error = target, 0, None

    def stop(self) -> None:
        """Forget the target; re-raise what it raised (a failed write, Ctrl-C) in the solver's caller."""
        error, self.target, self.error = self.error, None, None
        if error is not None:
            raise error

    def eval(self, arg):
        # An exception raised through CasADi would be printed with every input: keep it, stop the
        # solver (a nonzero return), and let `stop` raise it.
        try:
            if interrupts.pending():  # Ctrl-C while the solver ran (spacetime._interrupts.solver_call)
                raise KeyboardInterrupt
            if self.target is not None:
                self.target(np.array(arg[0]).ravel(), np.array(arg[3]).ravel(), np.array(arg[4]).ravel(),
                            self.iteration)
        except BaseException as exc:  # noqa: B036 - KeyboardInterrupt included, raised again by stop()
            self.error = exc
            return [1]
        self.iteration += 1
        return [0]
