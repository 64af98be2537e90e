"""Bounded worker processes for the fuzzers of problem files and of the command line.

A fuzz case (a mutated problem file to load, or a mutated argument vector for `spacetime.cli.commands.main`)
runs in a worker: a long-lived Python process that imports spacetime once, runs one case at a time
with its standard streams sent to files, under an address-space limit (RLIMIT_AS) and a time limit
(SIGALRM inside the worker, and a watchdog here that kills the worker's process group when even
the alarm cannot get through, in compiled code). Cases that run a solver run in a child forked from the worker
(`fresh`), so that a crash when the process exits is seen too. A case ends in one of:

- accepted: loaded (or the command exited 0 or 1) without complaint;
- refused: one `SpacetimeError` line (the CLI: exit code 2 and the single line `spacetime: error: ...`);
- bad-message: refused, but the message is empty or spans several lines, or the exit code is odd;
- traceback: any other exception, or a traceback printed on stderr;
- hang: the time limit passed;
- crash: the worker died (a signal: segfault, abort from an out-of-memory in C++), after which a
  new worker is started;
- files: something outside what the case may write changed (a sentinel folder of user files, the
  shipped problems/ and models/, the case's working folder outside the asked output); a refused
  case may change nothing at all;
- leftover: a process the case started (a meshcat server, a Dask worker) still ran after it.

The parent (pytest) snapshots the watched folders before and after each case, so that a worker that
crashes half-way is still checked. Run as a script, this file is the worker.
"""

from __future__ import annotations

import collections
import dataclasses
import difflib
import faulthandler
import hashlib
import json
import os
import pathlib
import queue
import re
import select
import shutil
import signal
import subprocess
import sys
import threading
import time
import traceback
from typing import Any

# --- the bounds of one case (explicit, so that CI time is predictable) -----------------------------
MEMORY_BYTES = 6 * 2**30  # RLIMIT_AS of a worker: importing spacetime maps about 1 GB, one solve 1-2 GB
WATCHDOG_GRACE = 10.0  # s after the in-worker alarm before the worker's process group is killed
STARTUP_SECONDS = 180.0  # importing spacetime on a loaded machine; a worker slower than this is broken
WORKERS = int(os.environ.get("SPACETIME_FUZZ_WORKERS", "2"))


def scaled_count(default: int) -> int:
    """A case count: `default`, or SPACETIME_FUZZ_CASES times more (a float) for long local runs."""
    factor = float(os.environ.get("SPACETIME_FUZZ_CASES", "1"))
    return max(1, round(default * factor))


ROOT = pathlib.Path(__file__).resolve().parent.parent
STATUSES = ("accepted", "refused", "bad-message", "traceback", "hang", "crash", "files", "leftover")
FAILURES = ("bad-message", "traceback", "hang", "crash", "files", "leftover")


# ==================================================================================================
# The worker (this file run as a script)
# ==================================================================================================
class _CaseTimeout(BaseException):
    """Raised by the alarm inside the worker; a BaseException, so that `except Exception` lets it pass."""


_ALARM = {"fired": False, "where": "?"}


def _innermost(frames) -> str:
    """file:line function of the innermost frame inside spacetime (else the innermost frame)."""
    inside = [f for f in frames if "/spacetime/" in f.filename]
    frame = (inside or frames or [None])[-1]
    return "?" if frame is None else f"{pathlib.Path(frame.filename).name}:{frame.lineno} {frame.name}"


def _on_alarm(signum, frame):
    _ALARM["fired"] = True  # compiled code (CasADi) may turn the exception into a KeyboardInterrupt
    _ALARM["where"] = _innermost(traceback.extract_stack(frame))
    raise _CaseTimeout()


def _signature(exc: BaseException) -> str:
    """The exception type and the innermost frame inside spacetime (else the innermost frame)."""
    return f"{type(exc).__name__} at {_innermost(traceback.extract_tb(exc.__traceback__))}"


def _kill_children() -> list[str]:
    """End the processes this case left behind (a meshcat server, a Dask worker); their names."""
    import psutil

    left = psutil.Process().children(recursive=True)
    names = []
    for child in left:
        try:
            names.append(" ".join(child.cmdline()[:4]))
            child.kill()
        except psutil.Error:
            pass
    psutil.wait_procs(left, timeout=5)
    return names


def _watch_for_serving(stdout_path: str, stop: threading.Event, serve_seconds: float) -> None:
    """`view` serves until Ctrl+C: once it says so, wait `serve_seconds` and press Ctrl+C (SIGINT)."""
    while not stop.wait(0.1):
        try:
            text = pathlib.Path(stdout_path).read_text(errors="replace")
        except OSError:
            continue
        if "serving until Ctrl+C" in text:
            if not stop.wait(serve_seconds):
                os.kill(os.getpid(), signal.SIGINT)
            return


def _run_load(case: dict) -> tuple[str, str, str]:
    from spacetime.errors import SpacetimeError
    from spacetime.problem_files.loader import load_problem

    try:
        load_problem(case["path"])
    except SpacetimeError as exc:
        message = str(exc)
        if not message.strip() or "\n" in message or "\r" in message:
            return "bad-message", f"{type(exc).__name__}: {message!r}", "multi-line or empty SpacetimeError"
        return "refused", message, ""
    return "accepted", "", ""


def _run_cli(case: dict, stdout_path: str, stderr_path: str) -> tuple[str, str, str]:
    from spacetime.cli import main

    stop = threading.Event()
    if case.get("interrupt_serving") is not None:
        threading.Thread(target=_watch_for_serving, args=(stdout_path, stop, case["interrupt_serving"]),
                         daemon=True).start()
    try:
        try:
            code = main(list(case["argv"]))
        except SystemExit as exc:  # argparse's --help
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    finally:
        stop.set()
        sys.stdout.flush()
        sys.stderr.flush()
    err = pathlib.Path(stderr_path).read_text(errors="replace")
    if "Traceback (most recent call last)" in err:
        tail = err[err.index("Traceback (most recent call last)"):]
        last = [line for line in tail.splitlines() if line.strip()]
        return "traceback", tail[-3000:], f"traceback on stderr: {last[-1][:200] if last else '?'}"
    lines = [line for line in err.splitlines() if line.strip()]
    if code == 2:
        errors = [line for line in lines if line.startswith("spacetime: error: ")]
        if len(lines) == 1 and len(errors) == 1 and len(errors[0]) > len("spacetime: error: "):
            return "refused", errors[0], ""
        return "bad-message", err[-2000:], (f"exit code 2 with {len(lines)} stderr lines, "
                                            f"{len(errors)} of them 'spacetime: error:'")
    if code in (0, 1):
        return "accepted", f"exit code {code}", ""
    return "bad-message", f"exit code {code!r}; stderr: {err[-1500:]}", f"exit code {code!r}"


def _run_case(case: dict) -> dict:
    stdout_path, stderr_path = case["stdout"], case["stderr"]
    started = time.monotonic()
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with open(stdout_path, "wb") as out, open(stderr_path, "wb") as err:
        os.dup2(out.fileno(), 1)
        os.dup2(err.fileno(), 2)
    os.chdir(case["cwd"])
    signal.signal(signal.SIGALRM, _on_alarm)
    _ALARM["fired"] = False
    signal.setitimer(signal.ITIMER_REAL, case["seconds"])
    faulthandler.dump_traceback_later(case["seconds"] + WATCHDOG_GRACE / 2)  # where it is stuck, if the alarm is not heard
    status, detail, signature = "accepted", "", ""
    try:
        if case["kind"] == "load":
            status, detail, signature = _run_load(case)
        else:
            status, detail, signature = _run_cli(case, stdout_path, stderr_path)
    except _CaseTimeout:
        status, detail, signature = "hang", f"no end within {case['seconds']:g} s", f"time limit at {_ALARM['where']}"
    except KeyboardInterrupt as exc:  # a case's own Ctrl+C (view) that the command did not handle
        status, detail, signature = "traceback", traceback.format_exc()[-3000:], _signature(exc)
    except BaseException as exc:  # noqa: BLE001 - every other exception is what the fuzzer looks for
        status, detail, signature = "traceback", traceback.format_exc()[-3000:], _signature(exc)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        faulthandler.cancel_dump_traceback_later()
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])
        os.chdir(case["home"])
    if _ALARM["fired"] and status != "hang":  # the alarm came through as another exception or exit code
        status, detail, signature = ("hang", f"no end within {case['seconds']:g} s ({status}: {detail[-300:]})",
                                     f"time limit at {_ALARM['where']}")
    left = _kill_children()
    if left and status in ("accepted", "refused"):
        status, detail, signature = "leftover", f"processes left running: {left}", "processes left running"
    return {"status": status, "detail": detail, "signature": signature,
            "seconds": round(time.monotonic() - started, 3)}


def _keep_guess_solutions() -> None:
    """Keep the guess solutions (`[guess] name = "solution"`) between cases: the shipped
    passive-step.toml that leg-length-discrepancy.toml starts from is solved once per worker, not
    once per case (its solve takes seconds; the file cannot change during a run)."""
    from spacetime.problem_files import guesses as problem_guesses

    class Kept(dict):
        def clear(self):
            pass

    problem_guesses.SOLUTIONS.solved = Kept(problem_guesses.SOLUTIONS.solved)


def serve() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_BYTES, MEMORY_BYTES))
    protocol = os.fdopen(os.dup(1), "w", buffering=1)
    requests = os.fdopen(os.dup(0), "r")
    null = os.open(os.devnull, os.O_RDWR)
    os.dup2(null, 0)
    faulthandler.enable(file=sys.stderr)  # fd 2: the case's stderr file while a case runs
    import matplotlib

    matplotlib.use("Agg")
    import spacetime.cli.commands  # noqa: F401 - imported once, before the first case's clock starts

    _keep_guess_solutions()
    for name in filter(None, os.environ.get("SPACETIME_FUZZ_WARM", "").split(",")):
        from spacetime.problem_files.loader import load_problem

        load_problem(name, check=False)  # its guess solutions, solved now rather than in a case's time
    protocol.write(json.dumps({"ready": os.getpid()}) + "\n")
    for line in requests:
        case = json.loads(line)
        if not case.get("fresh"):
            protocol.write(json.dumps(_run_case(case)) + "\n")
            continue
        child = os.fork()
        if child == 0:  # the case, then the interpreter's normal exit, which a crash may wait for
            protocol.close()
            requests.close()
            pathlib.Path(case["stdout"] + ".result").write_text(json.dumps(_run_case(case)))
            raise SystemExit(0)
        protocol.write(json.dumps(_wait_for_fork(child, case)) + "\n")


def _wait_for_fork(child: int, case: dict) -> dict:
    """The outcome of a case run in a forked child: its reply, or the signal that ended it (during the
    case or at its exit: IPOPT's HSL solvers crash at exit), or a hang if it outlives its time."""
    deadline = time.monotonic() + case["seconds"] + 0.75 * WATCHDOG_GRACE
    while True:
        pid, status = os.waitpid(child, os.WNOHANG)
        if pid:
            break
        if time.monotonic() > deadline:
            os.kill(child, signal.SIGKILL)
            os.waitpid(child, 0)
            return {"status": "hang", "detail": f"killed after {case['seconds'] + 0.75 * WATCHDOG_GRACE:g} s",
                    "signature": f"time limit (in compiled code) at {_stuck_at(case)}", "seconds": case["seconds"]}
        time.sleep(0.02)
    result = pathlib.Path(case["stdout"] + ".result")
    reply = json.loads(result.read_text()) if result.exists() else None
    if os.WIFSIGNALED(status):
        name = signal.Signals(os.WTERMSIG(status)).name
        when = "at exit, after the case ended " + reply["status"] if reply else "during the case"
        return {"status": "crash", "detail": f"{name} {when}; stderr tail: {_stderr(case)[-2000:]}",
                "signature": f"{name} {when.split(',')[0]}" + (f" at {_stuck_at(case)}" if reply is None else ""),
                "seconds": (reply or {}).get("seconds", 0.0)}
    if reply is None or os.WEXITSTATUS(status) != 0:
        return {"status": "crash", "detail": f"exit code {os.WEXITSTATUS(status)} without an outcome; stderr tail: "
                f"{_stderr(case)[-2000:]}", "signature": f"exit {os.WEXITSTATUS(status)} at {_stuck_at(case)}",
                "seconds": (reply or {}).get("seconds", 0.0)}
    return reply


# ==================================================================================================
# The parent side: workers, snapshots, outcomes
# ==================================================================================================
def installed_package() -> pathlib.Path:
    """The folder of the spacetime under test: in CI the installed wheel's, not the checkout's
    (which has no compiled bridge)."""
    import spacetime

    return pathlib.Path(spacetime.__file__).resolve().parent


def worker_environment(home: pathlib.Path) -> dict[str, str]:
    package_parent = str(installed_package().parent)
    path = os.pathsep.join(p for p in (package_parent, os.environ.get("PYTHONPATH")) if p)
    environment = {key: value for key, value in os.environ.items()
                   if key not in ("DISPLAY", "WAYLAND_DISPLAY", "PYTEST_CURRENT_TEST")}
    environment.update({
        "PYTHONPATH": path, "PYTHONSAFEPATH": "1", "HOME": str(home), "TMPDIR": str(home / "tmp"),
        "SPACETIME_CACHE": str(home / "cache"), "MPLCONFIGDIR": str(home / "mpl"), "MPLBACKEND": "Agg",
        "BROWSER": "true",  # webbrowser runs `true URL`: a page "opened" with no browser
        "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
        "PYTHONFAULTHANDLER": "1", "PYTHONUNBUFFERED": "1",
    })
    return environment


class Worker:
    """One worker process, restarted after a crash or a hang."""

    def __init__(self, area: pathlib.Path, warm: tuple[str, ...] = ()):
        self.area, self.warm = area, warm
        self.home = area / "home"
        for sub in ("tmp", "cache", "mpl"):
            (self.home / sub).mkdir(parents=True, exist_ok=True)
        self.process: subprocess.Popen | None = None
        self.starts = 0

    def start(self) -> None:
        self.starts += 1
        log = open(self.area / f"worker-{self.starts}.log", "wb")
        self.process = subprocess.Popen([sys.executable, "-P", __file__], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        stderr=log, cwd=self.home,
                                        env={**worker_environment(self.home), "SPACETIME_FUZZ_WARM": ",".join(self.warm)},
                                        start_new_session=True)
        log.close()
        reply = self._read(STARTUP_SECONDS)
        if reply is None or "ready" not in reply:
            self.stop()
            raise RuntimeError(f"fuzz worker did not start; see {self.area}/worker-{self.starts}.log")

    def _read(self, seconds: float) -> dict | None:
        deadline = time.monotonic() + seconds
        line = b""
        while not line.endswith(b"\n"):
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.process.stdout], [], [], left)[0]:
                return None
            chunk = os.read(self.process.stdout.fileno(), 1 << 16)
            if not chunk:
                return {"eof": True}
            line += chunk
        return json.loads(line)

    def stop(self) -> None:
        if self.process is None:
            return
        try:
            import psutil

            for child in psutil.Process(self.process.pid).children(recursive=True):
                child.kill()
        except Exception:  # noqa: BLE001 - the worker may be gone already
            pass
        try:
            os.killpg(self.process.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self.process.wait()
        self.process = None

    def run(self, case: dict) -> dict:
        if self.process is None:
            self.start()
        self.process.stdin.write((json.dumps(case) + "\n").encode())
        self.process.stdin.flush()
        reply = self._read(case["seconds"] + WATCHDOG_GRACE)
        if reply is None:
            self.stop()
            return {"status": "hang", "detail": f"killed after {case['seconds'] + WATCHDOG_GRACE:g} s (the alarm did "
                    "not get through)", "signature": f"time limit (in compiled code) at {_stuck_at(case)}",
                    "seconds": case["seconds"]}
        if reply.get("eof"):
            code = self.process.wait()
            self.process = None
            err = _stderr(case)
            name = signal.Signals(-code).name if code < 0 and -code in signal.Signals._value2member_map_ else f"exit {code}"
            return {"status": "crash", "detail": f"worker died ({name}); stderr tail: {err[-2500:]}",
                    "signature": f"{name} at {_stuck_at(case)}", "seconds": 0.0}
        if reply["status"] == "hang":  # interrupted in Python: whatever it was doing may be half-done
            self.stop()
        return reply


def _stderr(case: dict) -> str:
    path = pathlib.Path(case["stderr"])
    return path.read_text(errors="replace") if path.exists() else ""


def _stuck_at(case: dict) -> str:
    """The innermost spacetime frame of the main thread in faulthandler's dump (a crash, a watchdog)."""
    dump = _stderr(case)
    threads = [re.findall(r'File "([^"]+)", line (\d+) in (\S+)', thread)  # innermost frame first
               for thread in re.split(r"(?=(?:Current thread|Thread) 0x)", dump)]
    main = max(threads, key=lambda frames: (any("/spacetime/cli.py" in f[0] for f in frames), len(frames)),
               default=[])  # the thread running the case (a view's threads are shorter)
    inside = [f for f in main if "/spacetime/" in f[0]]
    if not (inside or main):
        return "an unknown place (no Python frame)"
    top = (inside or main)[0]
    return f"{pathlib.Path(top[0]).name}:{top[1]} {top[2]}"


def snapshot(roots: list[pathlib.Path], skip: tuple[pathlib.Path, ...] = ()) -> dict[str, tuple]:
    """path -> (kind, size, mtime, content hash) of every entry under `roots`."""
    found = {}
    for root in roots:
        if not (root.exists() or root.is_symlink()):
            continue
        stack = [root]
        while stack:
            path = stack.pop()
            if any(path == s or s in path.parents for s in skip):
                continue
            try:
                info = path.lstat()
            except OSError:
                continue
            if path.is_symlink():
                found[str(path)] = ("link", os.readlink(path))
            elif path.is_dir():
                found[str(path)] = ("dir", info.st_mode)
                try:
                    stack.extend(path.iterdir())
                except OSError:
                    pass
            else:
                digest = ""
                if info.st_size <= 1 << 20:
                    try:
                        digest = hashlib.sha1(path.read_bytes()).hexdigest()
                    except OSError:
                        digest = "unreadable"
                found[str(path)] = ("file", info.st_size, info.st_mode, digest)
    return found


def changes(before: dict, after: dict, allowed: list[pathlib.Path]) -> list[str]:
    """What was created, changed or deleted outside `allowed` (folders or files, and what lies under
    them; and the new folders above them, as `mkdir -p` makes)."""
    def permitted(name: str, what: str) -> bool:
        path = pathlib.Path(name)
        return any(path == a or a in path.parents or (what == "created" and path in a.parents) for a in allowed)

    found = []
    for name in sorted(set(before) | set(after)):
        what = "created" if name not in before else "deleted" if name not in after else "changed"
        if before.get(name) == after.get(name) or permitted(name, what):
            continue
        found.append(f"{what} {name}")
    return found


@dataclasses.dataclass
class Outcome:
    case: Any  # the generator's own description of the case (for the report)
    status: str
    detail: str
    signature: str
    seconds: float


class Pool:
    """Workers, each with its own area: a home, a sentinel folder of user files, the cases' folders."""

    def __init__(self, base: pathlib.Path, workers: int = WORKERS, warm: tuple[str, ...] = ()):
        """`warm`: problem files each worker loads when it starts (their guess solutions are kept)."""
        self.base = base
        self.areas = []
        for index in range(max(1, workers)):
            area = base / f"worker{index}"
            area.mkdir(parents=True)
            places = {"area": area, "home": area / "home", "sentinel": area / "sentinel"}
            make_sentinel(places["sentinel"])
            self.areas.append((Worker(area, warm), places))
        from spacetime.problem_files.loader import data_folder

        # the checkout's data and the copy the package reads (the same folders in an editable install)
        self.data_roots = sorted({ROOT / "problems", ROOT / "models", data_folder() / "problems",
                                  data_folder() / "models"})
        self.data_before = snapshot(self.data_roots)

    def run(self, cases: list[Any], prepare) -> list[Outcome]:
        """Run every case; `prepare(case, work, places)` writes its files into `work` and returns
        the worker request ({"kind", "seconds", ...}) and the paths the case may change."""
        jobs: queue.Queue = queue.Queue()
        for index, case in enumerate(cases):
            jobs.put((index, case))
        outcomes: list[Outcome | None] = [None] * len(cases)

        def drain(worker: Worker, places: dict) -> None:
            while True:
                try:
                    index, case = jobs.get_nowait()
                except queue.Empty:
                    return
                outcomes[index] = self._one(worker, places, index, case, prepare)

        threads = [threading.Thread(target=drain, args=area) for area in self.areas]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        for worker, _ in self.areas:
            worker.stop()
        return outcomes

    def _one(self, worker: Worker, places: dict, index: int, case: Any, prepare) -> Outcome:
        folder = places["area"] / "cases" / f"case{index:05d}"
        work, capture = folder / "work", folder / "capture"
        work.mkdir(parents=True)
        capture.mkdir()
        request, allowed = prepare(case, work, places)  # allowed: what an accepted case may change
        request.update({"cwd": str(work), "home": str(places["home"]), "stdout": str(capture / "stdout"),
                        "stderr": str(capture / "stderr")})
        roots = [places["sentinel"], folder, *self.data_roots]
        before = snapshot(roots, skip=(capture,))
        reply = worker.run(request)
        after = snapshot(roots, skip=(capture,))
        permitted = [pathlib.Path(p) for p in allowed] if reply["status"] == "accepted" else []
        changed = changes(before, after, permitted)
        status, detail, signature = reply["status"], reply["detail"], reply["signature"]
        if changed and status not in ("hang", "crash"):
            detail = f"{status}; files outside the asked output: {changed[:8]}; {detail[:1000]}"
            status = "files"
            signature = "files changed outside the asked output: " + ", ".join(
                sorted({c.split(" ", 1)[0] + " " + _shape_of_path(c.split(" ", 1)[1], places, folder) for c in changed}))[:300]
        if changed or status in FAILURES:
            (capture / "case.json").write_text(json.dumps({"request": request, "reply": reply}, indent=1, default=str))
        else:
            shutil.rmtree(folder, ignore_errors=True)  # keep the tmp folder small on long runs
        if status in ("hang", "crash"):  # the sentinel may be damaged by a half-done case: rebuild it
            shutil.rmtree(places["sentinel"], ignore_errors=True)
            make_sentinel(places["sentinel"])
        return Outcome(case, status, detail, signature, reply.get("seconds", 0.0))

    def data_changes(self) -> list[str]:
        return changes(self.data_before, snapshot(self.data_roots), [])


def _shape_of_path(path: str, places: dict, folder: pathlib.Path) -> str:
    """A changed path with the run's folders replaced by names, so that one class reads as one."""
    path = path.replace(str(folder), "{case}").replace(str(places["sentinel"]), "{sentinel}")
    return path.replace(str(ROOT), "{project}")


SENTINEL_FILES = {"precious.txt": "a user's notes; no tool may touch this file\n",
                  "photos/holiday.jpg": "not really a JPEG\n",
                  "problem.toml": 'name = "user"\n',
                  "old-results/result.json": "{}\n"}


def make_sentinel(folder: pathlib.Path) -> None:
    """A folder of a user's files: none of them may change unless a case names it as its output."""
    for name, text in SENTINEL_FILES.items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


# ==================================================================================================
# Counting and reporting
# ==================================================================================================
def tally(outcomes: list[Outcome]) -> dict[str, int]:
    counts = collections.Counter(o.status for o in outcomes)
    return {"tried": len(outcomes), **{status: counts.get(status, 0) for status in STATUSES}}


def distinct_failures(outcomes: list[Outcome], describe, size) -> list[str]:
    """One paragraph per failure class (status and signature): how many cases, and the smallest one."""
    classes: dict[tuple[str, str], list[Outcome]] = collections.defaultdict(list)
    for outcome in outcomes:
        if outcome.status in FAILURES:
            classes[(outcome.status, outcome.signature)].append(outcome)
    paragraphs = []
    for (status, signature), members in sorted(classes.items()):
        smallest = min(members, key=lambda o: size(o.case))
        detail = [line if len(line) < 240 else line[:200] + "..." + line[-30:]
                  for line in smallest.detail.strip().splitlines()]
        paragraphs.append(f"[{status}] {signature} ({len(members)} cases); smallest:\n{describe(smallest.case)}\n"
                          f"  -> {' | '.join(detail[-3:])[:700]}")
    return paragraphs


def text_diff(original: str, mutant: str, limit: int = 25) -> str:
    lines = list(difflib.unified_diff(original.splitlines(), mutant.splitlines(), lineterm="", n=0))[2:]
    lines = [line for line in lines if not line.startswith("@@")]
    if len(lines) > limit:
        lines = lines[:limit] + [f"... ({len(lines) - limit} more lines)"]
    return "\n".join("    " + line[:300] for line in lines)


if __name__ == "__main__":
    serve()
