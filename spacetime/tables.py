"""OpenSim data tables (.sto and .mot): read, write, low-pass filter, interpolate, map onto a model.

Gait data come as OpenSim tables: measured or simulated coordinates (`referenceCoordinates.sto`),
ground reaction forces (`referenceGRF.sto`, see `spacetime.external_loads`), states and controls
of Moco solutions. A file is a header of `key=value` lines (version, nRows, nColumns, inDegrees,
DataType, ...; the first line may be the table's name instead), a line `endheader`, a line of
column labels (the first is `time`) and one row of numbers per instant, separated by tabs or
other whitespace. Labels are state paths (`/jointset/hip_r/hip_flexion_r/value`, `.../speed`,
`/forceset/soleus_r/activation`) or, in older files, plain coordinate names (`hip_flexion_r`,
`hip_flexion_r_u` for a speed).

`inDegrees=yes` means the rotational coordinates (and their speeds) are in degrees; translations
are in metres either way, so converting needs the model, which says which coordinates rotate
(`Table.in_radians`). Everything a reader refuses is one line naming the file and the line.

Filtering is OpenSim's `TableUtilities::filterLowpass` as Moco's `TabOpLowPassFilter` applies it
(`Table.filtered`): a table not sampled uniformly is first resampled at its smallest time step
(an interpolating quintic spline, OpenSim's 5th-order GCVSpline with zero error variance), then
padded at both ends by half its rows (reflected and negated about the end values, so value and
slope carry on), filtered forward and backward by a third-order Butterworth IIR low-pass
(OpenSim's `Signal::LowpassIIR`, with its first samples copied through), and trimmed back to
the original time range.

Interpolation: `natural_spline` is the same quintic spline (Moco's `GCVSplineSet` of a reference
with degree 5 and no smoothing), as numbers or as a CasADi expression of symbolic times.
"""

from __future__ import annotations

import math
import pathlib
import re
from dataclasses import dataclass, field

import numpy as np

from spacetime._files import write_file
from spacetime._lazy import lazy_module
from spacetime.errors import ResultsError

interpolate = lazy_module("scipy.interpolate")
casadi = lazy_module("casadi")

# The parts of a column label: /jointset/<joint>/<coordinate>/<value|speed>, or a plain name.
_STATE_PATH = re.compile(r"^/jointset/(?P<joint>[^/]+)/(?P<coordinate>[^/]+)/(?P<kind>value|speed)$")
_TRUE = ("yes", "true", "1")
_FALSE = ("no", "false", "0")


@dataclass(frozen=True)
class Table:
    """A time series table: `times` (n,) in s, `labels` (one per column, `time` not among them),
    `values` (n, columns) as in the file, `metadata` the header's key=value entries (and `name`
    when the file's first line is one). `in_degrees`: rotational columns are in degrees."""

    times: np.ndarray
    labels: tuple[str, ...]
    values: np.ndarray
    metadata: dict[str, str] = field(default_factory=dict)
    source: str = "table"  # the file it was read from, for messages

    def __post_init__(self):
        times, values = np.asarray(self.times, dtype=float), np.asarray(self.values, dtype=float)
        if values.ndim == 1 and len(self.labels) == 1:
            values = values[:, None]
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values.reshape(times.size, len(self.labels)))
        object.__setattr__(self, "labels", tuple(self.labels))
        if len(set(self.labels)) != len(self.labels):
            repeated = sorted({label for label in self.labels if self.labels.count(label) > 1})
            raise ResultsError(f"{self.source}: column labels repeat: {', '.join(repeated)}")

    @property
    def in_degrees(self) -> bool:
        flag = self.metadata.get("inDegrees", "no").strip().lower()
        return flag in _TRUE

    def column(self, label: str) -> np.ndarray:
        """One column's values; ResultsError naming the columns when there is none of that label."""
        if label not in self.labels:
            raise ResultsError(f"{self.source}: no column '{label}'; columns: {', '.join(self.labels)}")
        return self.values[:, self.labels.index(label)]

    def replace(self, times=None, values=None, labels=None, **metadata) -> Table:
        """A copy with other times, values or labels, and metadata entries changed."""
        return Table(self.times if times is None else times, self.labels if labels is None else labels,
                     self.values if values is None else values, {**self.metadata, **metadata}, self.source)

    def in_radians(self, rotational) -> Table:
        """The table with its rotational columns (values and speeds of the coordinates named in
        `rotational`, by path or name, see `coordinate_of`) in radians; unchanged when it is not
        in degrees. Translations are never converted."""
        if not self.in_degrees:
            return self
        rotational = set(rotational)
        values = self.values.copy()
        for j, label in enumerate(self.labels):
            found = coordinate_of(label)
            if found is not None and found[0] in rotational:
                values[:, j] = np.radians(values[:, j])
        return self.replace(values=values, inDegrees="no")

    def filtered(self, cutoff: float, trim: bool = True) -> Table:
        """Low-pass filtered as Moco's TabOpLowPassFilter(cutoff) (see the module docstring)."""
        return lowpass_filter(self, cutoff, trim)

    def text(self) -> str:
        """The table as an OpenSim .sto/.mot file (see `write_table`)."""
        return table_text(self)


def coordinate_of(label: str) -> tuple[str, str] | None:
    """(coordinate, "value" or "speed") a column label names, or None for other columns
    (muscle states, forces): `/jointset/<joint>/<coordinate>/value|speed` or, as OpenSim 3 wrote
    them, `<coordinate>` and `<coordinate>_u`. A plain name is taken for a coordinate; whether it
    is one the model's coordinates decide (`model_columns`)."""
    match = _STATE_PATH.match(label)
    if match:
        return match["coordinate"], match["kind"]
    if "/" in label or label == "time":
        return None
    if label.endswith("_u"):
        return label[:-2], "speed"
    return label, "value"


# --- reading and writing ---------------------------------------------------------------------------
def read_table(path: str | pathlib.Path) -> Table:
    """An OpenSim .sto or .mot file as a `Table`; ResultsError naming the file and line otherwise."""
    path = pathlib.Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ResultsError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ResultsError(f"{path}: cannot be read as text ({exc})") from None
    return parse_table(text, str(path))


def parse_table(text: str, source: str = "table") -> Table:
    """A `Table` from the text of an OpenSim .sto/.mot file (`source` names it in messages)."""
    lines = text.splitlines()
    end = next((i for i, line in enumerate(lines) if line.strip() == "endheader"), None)
    if end is None:
        raise ResultsError(f"{source}: not an OpenSim table (no 'endheader' line)")
    metadata: dict[str, str] = {}
    for number, line in enumerate(lines[:end], start=1):
        line = line.strip()
        if not line:
            continue
        if "=" in line:
            key, value = line.split("=", 1)
            metadata[key.strip()] = value.strip()
        elif number == 1:
            metadata["name"] = line
        else:
            raise ResultsError(f"{source}:{number}: a header line must be key=value, got {line[:60]!r}")
    flag = metadata.get("inDegrees", "no").strip().lower()
    if flag not in _TRUE + _FALSE:
        raise ResultsError(f"{source}: inDegrees must be yes or no, got {metadata['inDegrees']!r}")
    label_line = end + 1
    while label_line < len(lines) and not lines[label_line].strip():
        label_line += 1
    if label_line >= len(lines):
        raise ResultsError(f"{source}: no column labels after 'endheader'")
    raw = lines[label_line]
    labels = [label.strip() for label in (raw.rstrip("\t\r\n ").split("\t") if "\t" in raw.strip() else raw.split())]
    if not labels or labels[0].lower() != "time":
        raise ResultsError(f"{source}:{label_line + 1}: the first column must be 'time', got {labels[:1]}")
    rows = []
    for number, line in enumerate(lines[label_line + 1:], start=label_line + 2):
        if not line.strip():
            continue
        entries = line.split()
        if len(entries) != len(labels):
            raise ResultsError(f"{source}:{number}: {len(entries)} values, the labels name {len(labels)} columns")
        try:
            rows.append([float(x) for x in entries])
        except ValueError:
            bad = next(x for x in entries if not _is_number(x))
            raise ResultsError(f"{source}:{number}: {bad!r} is not a number") from None
    table = np.array(rows, dtype=float).reshape(len(rows), len(labels))
    if "nRows" in metadata and metadata["nRows"].strip().isdigit() and int(metadata["nRows"]) != len(rows):
        raise ResultsError(f"{source}: the header says nRows={metadata['nRows']}, the file has {len(rows)} rows")
    if table.size and not np.all(np.isfinite(table[:, 0])):
        raise ResultsError(f"{source}: the time column has values that are not finite")
    if np.any(np.diff(table[:, 0]) < 0):
        row = int(np.flatnonzero(np.diff(table[:, 0]) < 0)[0])
        raise ResultsError(f"{source}: time goes back at row {row + 2} ({table[row + 1, 0]} after {table[row, 0]})")
    return Table(table[:, 0], tuple(labels[1:]), table[:, 1:], metadata, source)


def _is_number(x: str) -> bool:
    try:
        float(x)
    except ValueError:
        return False
    return True


def table_text(table: Table, name: str | None = None) -> str:
    """The text of an OpenSim table file (what OpenSim's STOFileAdapter and Storage read): the
    name line, version=1, nRows, nColumns (time included), inDegrees, DataType=double, the other
    metadata, endheader, the labels and the rows, tab-separated, numbers to 17 significant digits
    (so that a file read back gives the same doubles)."""
    if not np.all(np.isfinite(table.times)) or not np.all(np.isfinite(table.values)):
        raise ResultsError(f"{table.source}: the table has values that are not finite")
    own = ("name", "version", "nRows", "nColumns", "inDegrees", "DataType")
    header = [name or table.metadata.get("name", "table"), "version=1", f"nRows={table.times.size}",
              f"nColumns={len(table.labels) + 1}", f"inDegrees={'yes' if table.in_degrees else 'no'}",
              "DataType=double"]
    header += [f"{key}={value}" for key, value in table.metadata.items() if key not in own]
    header += ["endheader", "\t".join(("time",) + table.labels)]
    rows = ["\t".join(f"{x:.17g}" for x in row) for row in np.column_stack([table.times, table.values])]
    return "\n".join(header + rows) + "\n"


def write_table(path: str | pathlib.Path, table: Table, name: str | None = None) -> pathlib.Path:
    """Write `table` as an OpenSim .sto/.mot file (`table_text`), atomically; returns the path."""
    return write_file(path, table_text(table, name))


# --- a model's coordinates ---------------------------------------------------------------------------
def model_coordinates(model) -> dict[str, str]:
    """coordinate name -> "rotational" or "translational" for a spacetime Model whose one-degree-of-
    freedom joints are its coordinates (a model from an .osim file: each coordinate is a joint of its
    name); joints with several coordinates are left out."""
    kinds = {}
    for joint, name in zip(list(model.pinocchio.joints)[1:], list(model.pinocchio.names)[1:]):
        kind = joint.shortname()
        if joint.nv == 1 and (kind.startswith("JointModelR") or kind.startswith("JointModelP")):
            kinds[name] = "rotational" if kind.startswith("JointModelR") else "translational"
    return kinds


@dataclass(frozen=True)
class CoordinateData:
    """A table's coordinate columns in SI units (rad, m; rad/s, m/s): `q` and `v` map coordinate
    names to (n,) columns; `unused` lists the labels that name no coordinate of the model."""

    times: np.ndarray
    q: dict[str, np.ndarray]
    v: dict[str, np.ndarray]
    unused: tuple[str, ...]
    source: str = "table"


def model_columns(table: Table, model, allow_unused: bool = False) -> CoordinateData:
    """The coordinate columns of `table` for `model` (`model_coordinates`: names and kinds), by
    path or plain name, rotational ones converted to radians when the table is in degrees.
    Columns that name no coordinate of the model are an error unless `allow_unused` (as Moco's
    allow_unused_references); they are listed in `unused` either way."""
    kinds = model_coordinates(model)
    table = table.in_radians([name for name, kind in kinds.items() if kind == "rotational"])
    q, v, unused = {}, {}, []
    for label in table.labels:
        found = coordinate_of(label)
        if found is None or found[0] not in kinds:
            unused.append(label)
            continue
        target = q if found[1] == "value" else v
        if found[0] in target:
            raise ResultsError(f"{table.source}: two columns give the {found[1]} of coordinate '{found[0]}'")
        target[found[0]] = table.column(label)
    if unused and not allow_unused:
        raise ResultsError(f"{table.source}: columns {', '.join(unused)} name no coordinate of {model.source} "
                           f"(coordinates: {', '.join(kinds)}); allow_unused to leave them out")
    return CoordinateData(table.times, q, v, tuple(unused), table.source)


# --- filtering ---------------------------------------------------------------------------------------
def uniform_step(times: np.ndarray) -> tuple[bool, float]:
    """(uniformly sampled, step) as OpenSim's isUniform: steps equal to 4 eps of the largest end time
    (then the step is the mean one), else the smallest positive step."""
    times = np.asarray(times, dtype=float)
    largest = max(abs(times[0]), abs(times[-1]))
    tolerance = 4 * np.finfo(float).eps * largest
    mean = (times[-1] - times[0]) / (times.size - 1)
    if abs(mean) < tolerance:
        eps = np.finfo(float).eps * largest
        tolerance = eps if abs(mean) < eps else abs(mean)
    steps = np.diff(times)
    if times.size == 2 or np.all(np.abs(steps - mean) <= tolerance):
        return True, mean
    positive = steps[steps > 0]
    return False, float(positive.min()) if positive.size else math.nan


def butterworth_lowpass(step: float, cutoff: float, signal: np.ndarray) -> np.ndarray:
    """OpenSim's Signal::LowpassIIR: a third-order Butterworth low-pass (bilinear transform with
    frequency warping) run forward then backward, the first four samples of each pass copied
    through; a cutoff at or above half the sampling rate becomes 0.49 of it, as OpenSim does."""
    rate = 1.0 / step
    if cutoff >= 0.5 * rate:
        cutoff = 0.49 * rate
    wa = math.tan(2 * math.pi * cutoff * step / 2.0)
    wa2, wa3 = wa * wa, wa * wa * wa
    denominator = (wa + 1) * (wa * wa + wa + 1.0)
    a = (wa3 / denominator, 3 * wa3 / denominator, 3 * wa3 / denominator, wa3 / denominator)
    b = (1.0, (3 * wa3 + 2 * wa2 - 2 * wa - 3) / denominator, (3 * wa3 - 2 * wa2 - 2 * wa + 3) / denominator,
         (wa - 1) * (wa2 - wa + 1) / denominator)

    def one_pass(x: np.ndarray) -> np.ndarray:
        y = x.copy()  # OpenSim copies samples 0..3, then recomputes 3 from them
        for i in range(3, x.size):
            y[i] = (a[0] * x[i] + a[1] * x[i - 1] + a[2] * x[i - 2] + a[3] * x[i - 3]
                    - b[1] * y[i - 1] - b[2] * y[i - 2] - b[3] * y[i - 3])
        return y

    return one_pass(one_pass(np.asarray(signal, dtype=float))[::-1])[::-1]


def pad(signal: np.ndarray, count: int) -> np.ndarray:
    """OpenSim's Signal::Pad: `count` points before and after, the signal reflected about its end
    points and negated (2 x_0 - x_j), which keeps value and slope continuous."""
    x = np.asarray(signal, dtype=float)
    if count == 0:
        return x.copy()
    if count > x.size:
        raise ResultsError(f"padding of {count} points asked for a signal of {x.size}")
    before = 2.0 * x[0] - x[count:0:-1]
    after = 2.0 * x[-1] - x[-2:-count - 2:-1]
    return np.concatenate([before, x, after])


def lowpass_filter(table: Table, cutoff: float, trim: bool = True) -> Table:
    """`table` filtered as Moco's TabOpLowPassFilter(cutoff): resampled at its smallest step when
    not uniform, padded by half its rows, Butterworth forward-backward, trimmed to its time range
    (unless not `trim`). ResultsError for a cutoff that is not positive or a table of < 4 rows."""
    if isinstance(cutoff, bool) or not isinstance(cutoff, (int, float)) or not cutoff > 0 or not math.isfinite(cutoff):
        raise ResultsError(f"{table.source}: the low-pass cutoff frequency must be a positive number (Hz), "
                           f"got {cutoff!r}")
    if table.times.size < 4:
        raise ResultsError(f"{table.source}: filtering needs at least 4 rows, the table has {table.times.size}")
    start, end = table.times[0], table.times[-1]
    uniform, step = uniform_step(table.times)
    if not step > np.finfo(float).eps:
        raise ResultsError(f"{table.source}: the table's times do not advance; it cannot be resampled")
    if not uniform:
        times = [start]  # as OpenSim: t += step while t <= the final time
        while times[-1] + step <= end:
            times.append(times[-1] + step)
        table = table.replace(times=np.array(times), values=natural_spline(table.times, table.values, np.array(times)))
    count = table.times.size // 2
    times = pad(table.times, count)
    values = np.column_stack([butterworth_lowpass(step, cutoff, pad(column, count)) for column in table.values.T]) \
        if table.labels else np.zeros((times.size, 0))
    if trim:  # OpenSim's TimeSeriesTable::trim(start, end): the rows within [start, end]
        keep = (times >= start) & (times <= end)
        times, values = times[keep], values[keep]
    return table.replace(times=times, values=values)


# --- interpolation -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class NaturalSpline:
    """The interpolating natural quintic spline of samples (Moco's 5th-order GCVSpline with zero
    error variance: its third and fourth derivatives vanish at the ends), fewer samples giving the
    lower odd degree OpenSim uses (min(rows - 1, 5) rounded down to odd). `coefficients[k, i]`
    is the k-th Taylor coefficient of the piece starting at `times[i]`."""

    times: np.ndarray
    coefficients: np.ndarray  # (degree + 1, pieces, columns)

    def __call__(self, t, derivative: int = 0):
        """Values at t: numbers (array (m,) -> (m, columns)) or a CasADi expression of shape (1, n)
        -> (columns, n) (symbolic times: the piece chosen by comparisons, exact, no cancellation)."""
        degree = self.coefficients.shape[0] - 1
        powers = range(derivative, degree + 1)
        factor = [math.perm(k, derivative) for k in powers]
        if isinstance(t, np.ndarray) or isinstance(t, (int, float, list)):
            t = np.atleast_1d(np.asarray(t, dtype=float))
            piece = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2)
            h = (t - self.times[piece])[:, None]
            return sum(f * self.coefficients[k, piece] * h ** (k - derivative) for f, k in zip(factor, powers))
        # which piece each instant is in, as a (pieces, n) 0/1 matrix (the first piece extends
        # before the samples, the last after them): the pieces' coefficients by matrix products
        n, pieces = t.shape[1], self.times.size - 1
        after = [casadi.DM.ones(1, n)] + [t >= x for x in self.times[1:-1]] + [casadi.DM.zeros(1, n)]
        within = casadi.vertcat(*[after[i] - after[i + 1] for i in range(pieces)])
        h = t - casadi.mtimes(casadi.DM(self.times[:-1]).T, within)
        total = 0
        for f, k in zip(factor, powers):
            total = total + f * casadi.mtimes(casadi.DM(self.coefficients[k].T), within) \
                * casadi.repmat(h, self.coefficients.shape[2], 1) ** (k - derivative)
        return total


def natural_spline_of(times: np.ndarray, values: np.ndarray) -> NaturalSpline:
    """The `NaturalSpline` through (times (m,), values (m, columns))."""
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float).reshape(times.size, -1)
    if times.size < 2 or np.any(np.diff(times) <= 0):
        raise ResultsError("a spline needs at least two samples at increasing times")
    degree = min(times.size - 1, 5)
    degree -= 1 - degree % 2  # odd: 1, 3 or 5
    half = (degree - 1) // 2  # natural end conditions: derivatives half+1 .. degree-1 vanish
    ends = [(k, np.zeros(values.shape[1])) for k in range(half + 1, degree)]
    spline = interpolate.make_interp_spline(times, values, k=degree, bc_type=(ends, ends) if ends else None)
    left = times[:-1]
    coefficients = np.stack([spline(left, nu=k) / math.factorial(k) for k in range(degree + 1)])
    return NaturalSpline(times, coefficients)


def natural_spline(times: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    """`natural_spline_of(times, values)` evaluated at the times `at`: (len(at), columns)."""
    return natural_spline_of(times, values)(np.asarray(at, dtype=float))
