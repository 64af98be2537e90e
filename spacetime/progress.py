"""Progress for people: a live bar per running solve on a terminal, plain lines otherwise, nothing
when asked to be quiet.

On a terminal (the stream is a TTY and TERM is not "dumb") each running solve has a rich progress
bar (its iteration against max_iter, objective, constraint violation, barrier parameter, elapsed
time), and finished lines are printed above the bars. Elsewhere (a pipe, a log file, CI) the same
finished lines are printed, and a running solve prints one plain line every PLAIN_EVERY_S, so a
long solve still shows it is alive without filling a log. rich is imported only for a live
display.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any, TextIO

PLAIN_EVERY_S = 5.0  # s between two plain lines of one running solve
LIVE, PLAIN, QUIET = "live", "plain", "quiet"


def display_mode(enabled: bool, stream: TextIO | None = None) -> str:
    """LIVE on a terminal, PLAIN when the output is not one, QUIET when not `enabled`."""
    if not enabled:
        return QUIET
    stream = sys.stdout if stream is None else stream
    try:
        tty = stream.isatty()
    except (AttributeError, ValueError):  # a closed or foreign stream
        tty = False
    return LIVE if tty and os.environ.get("TERM", "") != "dumb" else PLAIN


def iteration_text(info: dict[str, Any]) -> str:
    """'iteration 12, objective 3.2, constraint violation 1e-05, barrier 0.01, 1.4 s' from an
    iteration record (spacetime.solvers.solve's `on_iteration`); absent values are left out."""
    parts = [f"iteration {info['iteration']}"]
    for key, label, form in (("objective", "objective", ".4g"), ("constraint_violation", "constraint violation", ".1e"),
                             ("barrier", "barrier", ".1e")):
        if info.get(key) is not None:
            parts.append(f"{label} {info[key]:{form}}")
    parts.append(f"{info.get('elapsed_s', 0.0):.1f} s")
    return ", ".join(parts)


class Progress:
    """Bars (or plain lines) for solves identified by a key; `line` prints a finished line.

    `total` is the iteration count a bar fills to (IPOPT's max_iter); a sweep's or search's items
    use `advance` on one bar of `total` items instead."""

    def __init__(self, enabled: bool = True, total: int | None = None, stream: TextIO | None = None):
        self.mode = display_mode(enabled, stream)
        self.stream = sys.stdout if stream is None else stream
        self.total = total
        self.labels: dict[Any, str] = {}
        self.last_plain: dict[Any, float] = {}
        self._live = None
        self._tasks: dict[Any, Any] = {}
        if self.mode == LIVE:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn
            from rich.progress import Progress as RichProgress

            self._live = RichProgress(TextColumn("{task.description}"), BarColumn(bar_width=10),
                                      MofNCompleteColumn(), TextColumn("{task.fields[status]}"), TimeElapsedColumn(),
                                      console=Console(file=self.stream), transient=True)
            self._live.start()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def begin(self, key, label: str, total: int | None = None, short: str | None = None) -> None:
        """A bar for `key` (a start, an item), named `short` (default `label`) on a terminal."""
        self.labels[key] = label
        self.last_plain[key] = time.monotonic()
        if self._live is not None:
            self._tasks[key] = self._live.add_task(short or label, total=total or self.total, status="")

    def update(self, key, info: dict[str, Any]) -> None:
        """One iteration record of the solve `key` (see iteration_text)."""
        if self.mode == QUIET:
            return
        if key not in self.labels:
            self.begin(key, str(key))
        if self._live is not None:
            task = self._tasks[key]
            total = self._live.tasks[[t.id for t in self._live.tasks].index(task)].total
            status = "  ".join(f"{name} {info[key]:{form}}" for key, name, form in (
                ("objective", "f", ".4g"), ("constraint_violation", "viol", ".1e"), ("barrier", "mu", ".1e"))
                if info.get(key) is not None)
            self._live.update(task, completed=min(info["iteration"], total or info["iteration"]), status=status)
            return
        now = time.monotonic()
        if now - self.last_plain[key] >= PLAIN_EVERY_S:
            self.last_plain[key] = now
            print(f"  {self.labels[key]}: {iteration_text(info)}", file=self.stream, flush=True)

    def advance(self, key, completed: int, status: str = "") -> None:
        """A counting bar (items done of its total)."""
        if self._live is not None and key in self._tasks:
            self._live.update(self._tasks[key], completed=completed, status=status)

    def end(self, key) -> None:
        """The solve `key` is over: its bar goes."""
        self.labels.pop(key, None)
        self.last_plain.pop(key, None)
        task = self._tasks.pop(key, None)
        if task is not None:
            self._live.remove_task(task)

    def line(self, text: str) -> None:
        """A line for people (above the bars on a terminal); nothing when quiet."""
        if self.mode == QUIET:
            return
        if self._live is not None:
            self._live.console.print(text, markup=False, highlight=False, soft_wrap=True)
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self._live is not None:
            self._live.stop()
            self._live = None
