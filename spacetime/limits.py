"""Size bounds and memory estimates: a request that would run for hours or exhaust memory is
refused in one line before anything large is allocated.

Every bound is generous for real use and can be lifted deliberately by setting the environment
variable `SPACETIME_NO_LIMITS=1`, which also lifts the memory checks (the estimates are rough;
past them the operating system may kill the process). Memory estimates are compared with the
memory the machine has available now (`MemAvailable` of /proc/meminfo, else the physical pages
that are free).
"""

from __future__ import annotations

import math
import os

import numpy as np

from spacetime.errors import ModelError, ProblemError

NO_LIMITS = "SPACETIME_NO_LIMITS"
HOW_TO_LIFT = f"set {NO_LIMITS}=1 to go past it deliberately"

# Nodes of one phase: thousands are real (a long motion finely resolved); a million is not.
MAX_NODES = 100_000
# RK4 steps per multiple-shooting interval: each adds four forward dynamics per interval to the NLP.
MAX_SUBSTEPS = 100
# Heel strikes of one forward simulation (the bifurcation diagram walks a few hundred per slope);
# a compass-gait step takes tens of milliseconds to simulate.
MAX_SIMULATION_STEPS = 10_000
# Walker steps animated by a report or a viewer.
MAX_ANIMATED_STEPS = 1_000
# Items of one sweep grid: each is a solve of seconds or minutes.
MAX_SWEEP_ITEMS = 100_000
# Angles (rad) and rates (rad/s) of guesses and initial states: a guess several turns away or
# spinning faster than any joint of a body is a typo, and it sends the solver or the simulator
# into minutes of nothing (the simulator does not return from 1e300 rad/s).
MAX_ANGLE = 4 * math.pi  # two turns
MAX_RATE = 1_000.0  # rad/s, about 160 turns per second
MAX_DURATION = 3_600.0  # s, of a guessed motion
MAX_DISTANCE = 10_000.0  # m, of a guessed position (a free-flyer's, a slider's)

# Rough costs, measured (see the commit that introduced them): bytes per NLP nonzero of the
# Jacobian and Hessian of the Lagrangian, including CasADi's expression graph and IPOPT's
# factorisation; bytes per nv^3 of a model's numeric Pinocchio data (its second-order derivative
# tensors are nv x nv x nv) and of building one symbolic function in the bridge.
BYTES_PER_NONZERO = 1_000
BYTES_PER_NV3_DATA = 64
BYTES_PER_NV3_FUNCTION = 400


def lifted() -> bool:
    """Whether the user lifted the bounds (SPACETIME_NO_LIMITS set to anything but "", "0")."""
    return os.environ.get(NO_LIMITS, "") not in ("", "0")


def check_bound(where: str, key: str, value, bound: float, unit: str = "", error: type = ProblemError) -> None:
    """Refuse `value` (a number or an array) beyond `bound` in absolute value, in one line naming
    where, the key, the value, the bound and how to lift it. NaN is refused too."""
    if lifted():
        return
    values = np.abs(np.asarray(value, dtype=float))
    if values.size and not np.all(values <= bound):
        unit = f" {unit}" if unit else ""
        if np.ndim(value) == 0:
            shown = f"{key} = {value}" if isinstance(value, (int, np.integer)) else f"{key} = {float(value):g}"
        else:
            shown = f"|{key}| reaches {float(np.max(values)):g}"  # NaN shows as nan
        raise error(f"{where}: {shown}{unit}, beyond the bound of {bound:g}{unit}; {HOW_TO_LIFT}")


def available_memory() -> int | None:
    """Bytes of memory the machine can give now without swapping, or None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _gigabytes(size: float) -> str:
    return f"{size / 1e9:.1f} GB"


def check_memory(where: str, what: str, estimate: float, error: type = ProblemError) -> None:
    """Refuse when `estimate` bytes (for `what`) exceed the memory available, naming both."""
    if lifted():
        return
    available = available_memory()
    if available is not None and estimate > available:
        raise error(f"{where}: {what} needs about {_gigabytes(estimate)} of memory and the machine has "
                    f"{_gigabytes(available)} available; make it smaller, or {HOW_TO_LIFT}")


def check_nlp_memory(where: str, nodes: int, nq: int, nv: int, per_node_nonzeros: float) -> None:
    """Estimate an NLP's memory from its nodes and model before building it.

    Each node holds about nq + 2 nv decisions and as many constraints; the dynamics couple them
    with roughly `per_node_nonzeros` Jacobian and Hessian nonzeros per node (for inverse
    dynamics, about the square of the state's size).
    """
    estimate = BYTES_PER_NONZERO * float(nodes) * per_node_nonzeros
    check_memory(where, f"an NLP of {nodes} nodes for a model with nq = {nq}, nv = {nv}", estimate)


def model_memory_check(source: str, nv: int) -> None:
    """Refuse a model whose Pinocchio data and one symbolic function would not fit in memory."""
    estimate = (BYTES_PER_NV3_DATA + BYTES_PER_NV3_FUNCTION) * float(nv) ** 3
    check_memory(source, f"a model with nv = {nv} (Pinocchio's data and its symbolic functions)", estimate,
                 error=ModelError)
