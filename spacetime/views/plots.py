"""Figures of a results folder (matplotlib, no display needed): curves against time, the phase
portrait, the Floquet multipliers and, where the motion has them, the floating base's motion,
the contact forces and the force elements' states and controls. Angles in degrees here, at the edge; SI inside.

Each function returns a `matplotlib.figure.Figure` built without pyplot (no global state, no GUI
backend); `write_plots` saves them as PNG files (`PLOTS`: name -> what it shows; `plots_for`: the
ones a results folder has data for). A multiphase motion's phase boundaries are dotted lines.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

PLOTS = {
    "joint_angles": "joint angles against time",
    "angular_velocities": "joint angular velocities against time",
    "torques": "joint torques (forces at prismatic joints) against time",
    "phase_portrait": "phase portrait: each joint's angle against its angular velocity",
    "floquet_multipliers": "Floquet multipliers of the passive limit cycle on the unit circle (walkers)",
    "base_motion": "the floating base's position and orientation against time",
    "contact_forces": "contact forces at each contact frame against time (world axes)",
    "element_states": "force elements' states (solid) and controls (dashed) against time: activations, excitations",
}
MIN_SPAN = {"angle (deg)": 1.0, "angular velocity (deg/s)": 1.0, "position (m)": 0.01, "force (N)": 0.1}
BASE = "root_joint"  # the floating base's joint; its several entries are columns root_joint[i]
DPI = 150
SIZE = (6.4, 3.6)  # inches: 960 x 540 pixels at DPI


def _figure(size=SIZE):
    from matplotlib.figure import Figure

    figure = Figure(figsize=size, dpi=DPI, layout="constrained")
    return figure, figure.add_subplot()


def _joints(results) -> list[tuple[str, int, int]]:
    """(name, column of q, column of v) of each one-coordinate joint: a floating base's several
    entries are left to `base_motion`."""
    columns = results.trajectory.columns
    return [(name, i, columns["v"].index(name)) for i, name in enumerate(columns["q"])
            if "[" not in name and name in columns["v"]]


def _base(results) -> str | None:
    """'free-flyer' (7 entries in q: x, y, z, quaternion), 'planar-xz' (3: x, z, pitch) or None."""
    entries = sum(name.startswith(f"{BASE}[") for name in results.trajectory.columns["q"])
    return {7: "free-flyer", 3: "planar-xz"}.get(entries)


def _phase_lines(results, axes) -> None:
    for phase in (results.metadata.get("phases") or [])[1:]:
        axes.axvline(phase["start_s"], color="0.5", linestyle=":", linewidth=1)


def _against_time(results, values: np.ndarray, labels: list[str], unit: str, title: str, empty: str, axes=None):
    figure, axes = _figure() if axes is None else (None, axes)
    for column, label in zip(values.T, labels):
        axes.plot(results.t, column, label=label)
    if values.shape[1]:
        axes.legend(loc="best", fontsize="x-small" if values.shape[1] > 6 else "small",
                    ncol=1 + values.shape[1] // 7)
    else:
        axes.text(0.5, 0.5, empty, transform=axes.transAxes, ha="center", va="center")
    _phase_lines(results, axes)
    _at_least(axes, values, MIN_SPAN.get(unit, 0.0))
    axes.set(xlabel="time (s)", ylabel=unit, title=title)
    axes.grid(True, alpha=0.3)
    return figure


def _at_least(axes, values: np.ndarray, span: float) -> None:
    """Widen the y axis to `span` around the data, so that rounding noise (a base turning by 1e-16
    deg) is drawn as the flat line it is rather than magnified to fill the plot."""
    finite = values[np.isfinite(values)]
    if finite.size and np.ptp(finite) < span:
        middle = (finite.max() + finite.min()) / 2
        axes.set_ylim(middle - span / 2, middle + span / 2)


def _shown(values: np.ndarray, names: list[str], units: list[str], kinds: dict[str, str]):
    """Columns in the units plotted (angles in degrees), their legend labels and the axis label:
    `kinds` maps each SI unit to its axis name, for example {"rad": "angle (deg)", "m": "position (m)"};
    a mix of units (prismatic and revolute joints) names each column's unit in its label."""
    values = np.array(values, dtype=float)
    shown = [kinds[unit].split("(")[1].rstrip(")") for unit in units]
    for i, unit in enumerate(units):
        if unit.startswith("rad"):
            values[:, i] = np.degrees(values[:, i])
    distinct = list(dict.fromkeys(kinds[unit] for unit in units)) or [next(iter(kinds.values()))]
    if len(distinct) == 1:
        return values, names, distinct[0]
    return values, [f"{name} ({unit})" for name, unit in zip(names, shown)], " / ".join(distinct)


def joint_angles(results):
    joints = _joints(results)
    units = results.trajectory.column_units["q"]
    values, labels, axis = _shown(results.q[:, [q for _, q, _ in joints]], [n for n, _, _ in joints],
                                  [units[q] for _, q, _ in joints], {"rad": "angle (deg)", "m": "position (m)"})
    title = "Joint angles" if axis == "angle (deg)" else "Joint coordinates"
    return _against_time(results, values, labels, axis, title, "no joints besides the floating base")


def angular_velocities(results):
    joints = _joints(results)
    units = results.trajectory.column_units["v"]
    values, labels, axis = _shown(results.v[:, [v for _, _, v in joints]], [n for n, _, _ in joints],
                                  [units[v] for _, _, v in joints],
                                  {"rad/s": "angular velocity (deg/s)", "m/s": "velocity (m/s)"})
    title = "Joint angular velocities" if axis == "angular velocity (deg/s)" else "Joint velocities"
    return _against_time(results, values, labels, axis, title, "no joints besides the floating base")


def torques(results):
    """The actuation: torques (N m) at revolute joints, forces (N) at prismatic ones."""
    values, labels, axis = _shown(results.tau, list(results.trajectory.actuated),
                                  results.trajectory.column_units["tau"], {"N m": "torque (N m)", "N": "force (N)"})
    title = {"torque (N m)": "Joint torques", "force (N)": "Joint forces"}.get(axis, "Joint torques and forces")
    return _against_time(results, values, labels, axis, title, "no actuated joints: a passive motion")


def phase_portrait(results):
    """Angle against angular velocity per joint; dashed: the jump from the last instant to the first
    (the heel strike, for a periodic gait, which closes the limit cycle)."""
    figure, axes = _figure()
    joints = _joints(results)
    units = results.trajectory.column_units
    names = [n for n, _, _ in joints]
    qs, labels, x_label = _shown(results.q[:, [i for _, i, _ in joints]], names, [units["q"][i] for _, i, _ in joints],
                                 {"rad": "angle (deg)", "m": "position (m)"})
    vs, _, y_label = _shown(results.v[:, [j for _, _, j in joints]], names, [units["v"][j] for _, _, j in joints],
                            {"rad/s": "angular velocity (deg/s)", "m/s": "velocity (m/s)"})
    for label, q, v in zip(labels, qs.T, vs.T):
        (line,) = axes.plot(q, v, label=label)
        axes.plot([q[-1], q[0]], [v[-1], v[0]], "--", color=line.get_color(), alpha=0.7)
        axes.plot(q[0], v[0], "o", color=line.get_color(), markersize=4)
    axes.set(xlabel=x_label, ylabel=y_label, title="Phase portrait (dot: after heel strike; dashed: the strike)")
    axes.legend(loc="best", fontsize="small")
    axes.grid(True, alpha=0.3)
    return figure


def floquet_multipliers(results):
    figure, axes = _figure((4.8, 4.2))
    angle = np.linspace(0, 2 * math.pi, 361)
    axes.plot(np.cos(angle), np.sin(angle), color="0.5", linewidth=1)
    axes.axhline(0, color="0.8", linewidth=0.8)
    axes.axvline(0, color="0.8", linewidth=0.8)
    multipliers = results.floquet_multipliers
    if multipliers is None:
        reason = (results.metadata.get("limit_cycle") or {}).get("reason") or "no limit cycle"
        axes.text(0, 0.3, "no limit cycle", ha="center")
        axes.text(0, -0.3, _wrap(reason, 40), ha="center", va="top", fontsize="x-small")
        title = "Floquet multipliers: none"
    else:
        axes.plot(multipliers.real, multipliers.imag, "x", color="C3", markersize=9, markeredgewidth=2)
        largest = float(np.abs(multipliers).max())
        verdict = "stable" if largest < 1 else "unstable"
        title = f"Floquet multipliers: max |λ| = {largest:.3f} ({verdict})"
    limit = max(1.2, 1.1 * float(np.abs(multipliers).max()) if multipliers is not None else 0.0)
    axes.set(xlim=(-limit, limit), ylim=(-limit, limit), aspect="equal", xlabel="real part",
             ylabel="imaginary part", title=title)
    return figure


def base_motion(results):
    """The floating base: position (m) above, orientation (deg) below; a free-flyer's orientation
    as roll, pitch, yaw (rotations about x, y, z, applied z first: scipy's 'ZYX' angles)."""
    from scipy.spatial.transform import Rotation

    from matplotlib.figure import Figure

    base, q = _base(results), results.q
    figure = Figure(figsize=(SIZE[0], 1.5 * SIZE[1]), dpi=DPI, layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    if base == "free-flyer":
        position, labels = q[:, :3], ["x", "y", "z"]
        yaw_pitch_roll = Rotation.from_quat(q[:, 3:7]).as_euler("ZYX", degrees=True)  # Pinocchio: (x, y, z, w)
        angles, names = yaw_pitch_roll[:, ::-1], ["roll", "pitch", "yaw"]
    else:
        position, labels = q[:, :2], ["x", "z"]
        angles, names = np.degrees(q[:, 2:3]), ["pitch"]
    _against_time(results, position, labels, "position (m)", f"Floating base ({base})", "", axes=top)
    _against_time(results, angles, names, "angle (deg)", "", "", axes=bottom)
    top.set(xlabel="")
    return figure


def contact_forces(results):
    """Each contact's force (N) per world axis against time; gaps where the frame is not in contact."""
    figure, axes = _figure()
    styles = {"z": "-", "x": "--", "y": ":"}
    for color, (frame, record) in enumerate(results.metadata["contact_forces"].items()):
        force = np.asarray(record["N"], dtype=float)
        for column, axis in zip(force.T, record["axes"]):
            axes.plot(results.t, column, styles[axis], color=f"C{color % 10}", label=f"{frame} {axis}")
    axes.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="x-small")
    _phase_lines(results, axes)
    axes.set(xlabel="time (s)", ylabel="force (N)", title="Contact forces (solid: normal z; dashed x; dotted y)")
    axes.grid(True, alpha=0.3)
    return figure


def element_states(results):
    """The force elements' states (solid) and controls (dashed), each in its element's units."""
    figure, axes = _figure()
    for color, (name, values) in enumerate(results.trajectory.states.items()):
        axes.plot(results.t, values, "-", color=f"C{color % 10}", label=name)
    for color, (name, values) in enumerate(results.trajectory.controls.items()):
        axes.plot(results.t, values, "--", color=f"C{color % 10}", label=name)
    axes.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="x-small")
    _phase_lines(results, axes)
    axes.set(xlabel="time (s)", ylabel="value", title="Force elements (solid: states; dashed: controls)")
    axes.grid(True, alpha=0.3)
    return figure


def _wrap(text: str, width: int) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, width)[:4])


def plots_for(results) -> list[str]:
    """The names of `PLOTS` a results folder has data for: the base's motion only with a floating
    base, the contact forces only when the motion has contacts, the Floquet multipliers only for
    a walker's motion (other folders have no limit cycle to analyse), the force elements' states
    only when the motion has some."""
    skip = set()
    if "floquet_multipliers" not in results.metadata:
        skip.add("floquet_multipliers")
    if _base(results) is None:
        skip.add("base_motion")
    if not results.metadata.get("contact_forces"):
        skip.add("contact_forces")
    if not (results.trajectory.states or results.trajectory.controls):
        skip.add("element_states")
    return [name for name in PLOTS if name not in skip]


def figures(results) -> dict:
    """The figures of `plots_for(results)`, by name."""
    return {name: globals()[name](results) for name in plots_for(results)}


def png_bytes(figure) -> bytes:
    import io

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=DPI)
    return buffer.getvalue()


def write_plots(results, folder: str | pathlib.Path | None = None) -> dict[str, pathlib.Path]:
    """Save every figure as FOLDER/NAME.png (default: the results folder's plots/), each atomically."""
    from spacetime._files import write_file

    folder = pathlib.Path(folder) if folder is not None else results.folder / "plots"
    folder.mkdir(parents=True, exist_ok=True)
    written = {}
    for name, figure in figures(results).items():
        written[name] = write_file(folder / f"{name}.png", png_bytes(figure))
    return written
