"""Figures of a results folder (matplotlib, no display needed): curves against time, the phase
portrait, the Floquet multipliers and, where the motion has them, the floating base's motion,
the contact forces and the force elements' states and controls; for a problem with muscles their
activations, excitations and forces (left and right overlaid), and for smooth foot contacts each
foot's ground reaction force against a reference (`reference_grf`). Angles in degrees here, at the
edge; SI inside.

Each function returns a `matplotlib.figure.Figure` built without pyplot (no global state, no GUI
backend); `write_plots` saves them as PNG files (`PLOTS`: name -> what it shows; `plots_for`: the
ones a results folder has data for). A multiphase motion's phase boundaries are dotted lines.
"""

from __future__ import annotations

import math
import pathlib
import weakref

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
    "muscle_activations": "muscle activations (solid) and excitations (dashed) against time, left and right "
                          "overlaid",
    "muscle_forces": "muscle forces (the tendon's, N) against time, left and right overlaid",
    "ground_reaction_forces": "ground reaction force on each foot from its smooth contacts (N, world axes), "
                              "against the reference (dashed) where there is one",
}
# A note the muscle pages carry for a model with a known flaw: its name in the .osim file -> the note.
MODEL_NOTES = {"2D_gait": "2D_gait (Moco's example2DWalking model): its gastrocnemius path does not cross the "
                          "knee, so gastroc forces act at the ankle only (models/opensim/README.md)."}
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


def _muscle_columns(results) -> set[str]:
    """The states and controls of the results' Muscles elements (result.json's `forces`): shown on the
    muscle pages, left out of `element_states`."""
    names = set()
    for record in results.metadata.get("forces") or []:
        if isinstance(record, dict) and record.get("type") == "muscles":
            names.update(record.get("states") or [], record.get("controls") or [])
    return names


def element_states(results):
    """The force elements' states (solid) and controls (dashed), each in its element's units (but
    muscles', which have pages of their own)."""
    figure, axes = _figure()
    skip = _muscle_columns(results)
    states = {k: v for k, v in results.trajectory.states.items() if k not in skip}
    controls = {k: v for k, v in results.trajectory.controls.items() if k not in skip}
    for color, (name, values) in enumerate(states.items()):
        axes.plot(results.t, values, "-", color=f"C{color % 10}", label=name)
    for color, (name, values) in enumerate(controls.items()):
        axes.plot(results.t, values, "--", color=f"C{color % 10}", label=name)
    axes.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="x-small")
    _phase_lines(results, axes)
    axes.set(xlabel="time (s)", ylabel="value", title="Force elements (solid: states; dashed: controls)")
    axes.grid(True, alpha=0.3)
    return figure


# --- muscles and foot forces: quantities of the rebuilt force elements (spacetime.io.forces) ---------------
_ELEMENTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _element_data(results) -> dict:
    """The rebuilt model and force elements of a results folder and the quantities the plots show:
    muscles' tendon forces, bodies' ground reaction forces (computed once per Results)."""
    if results in _ELEMENTS:
        return _ELEMENTS[results]
    from spacetime.io.forces import element_quantities, results_forces
    from spacetime.io.models import results_model

    elements = results_forces(results)
    model = None
    muscles, bodies, quantities = [], [], {}
    if elements:
        model = results_model(results)
        model = getattr(model, "model", model)
        wanted = []
        for element in elements:
            kind = type(element).__name__
            if kind == "Muscles":
                muscles += [name.rpartition("/")[0] for name in element.controls(model)]
                wanted += [f"{name.rpartition('/')[0]}/tendon_force" for name in element.controls(model)]
            elif kind == "SmoothContacts":
                found = element.contact_set(model).bodies
                bodies += found
                wanted += [f"{body}/ground_reaction_force" for body in found]
        quantities = element_quantities(results, model, wanted, elements)
    data = {"model": model, "elements": elements, "muscles": muscles, "bodies": bodies, "quantities": quantities}
    _ELEMENTS[results] = data
    return data


def _side(name: str) -> tuple[str, str]:
    """(the muscle without its side, "r" / "l" / ""): soleus_r -> (soleus, r)."""
    for side in ("r", "l"):
        if name.endswith(f"_{side}"):
            return name[:-2], side
    return name, ""


SIDE_STYLE = {"r": ("C3", "right"), "l": ("C0", "left"), "": ("C2", "")}


def _muscle_grid(results, names: list[str], title: str, ylabel: str):
    """A figure with one panel per muscle (left and right of a pair in one panel) and the panels' axes."""
    from matplotlib.figure import Figure

    groups: dict[str, list[tuple[str, str]]] = {}
    for name in names:
        base, side = _side(name)
        groups.setdefault(base, []).append((name, side))
    columns = min(3, max(1, len(groups)))
    rows = max(1, math.ceil(len(groups) / columns))
    figure = Figure(figsize=(SIZE[0] * 1.5, 0.3 + 1.9 * rows), dpi=DPI, layout="constrained")
    axes = np.atleast_1d(figure.subplots(rows, columns, sharex=True, squeeze=False)).ravel()
    for panel in axes[len(groups):]:
        panel.set_visible(False)
    note = model_note(results)
    figure.suptitle(title + (f"\n{note}" if note else ""), fontsize="small")
    for panel, (base, members) in zip(axes, groups.items()):
        panel.set_title(base, fontsize="small")
        panel.grid(True, alpha=0.3)
        panel.tick_params(labelsize="x-small")
        _phase_lines(results, panel)
    for panel in axes[(rows - 1) * columns:]:
        panel.set_xlabel("time (s)", fontsize="x-small")
    for panel in axes[::columns]:
        panel.set_ylabel(ylabel, fontsize="x-small")
    return figure, dict(zip(groups, axes)), groups


def model_note(results) -> str:
    """MODEL_NOTES of the results' OpenSim model, by the name its .osim text gives it."""
    import re

    text = (results.metadata.get("model") or {}).get("osim") or ""
    found = re.search(r"<Model\s+name\s*=\s*\"([^\"]*)\"", text[:4000])
    return MODEL_NOTES.get(found.group(1), "") if found else ""


def muscle_activations(results):
    """Each muscle's activation (solid, a state) and excitation (dashed, its control), both unitless in
    [0, 1]; a muscle's right (red) and left (blue) sides in one panel."""
    states, controls = results.trajectory.states, results.trajectory.controls
    names = [name.rpartition("/")[0] for record in results.metadata.get("forces") or []
             if isinstance(record, dict) and record.get("type") == "muscles" for name in record.get("controls") or []]
    names = names or _element_data(results)["muscles"]  # a record without the names: rebuild the element
    figure, panels, groups = _muscle_grid(results, names, "Muscle activations (solid) and excitations (dashed)",
                                          "activation (1)")
    for base, members in groups.items():
        panel = panels[base]
        for name, side in members:
            color, label = SIDE_STYLE[side]
            if f"{name}/activation" in states:
                panel.plot(results.t, states[f"{name}/activation"], "-", color=color, label=label or name)
            if f"{name}/excitation" in controls:
                panel.plot(results.t, controls[f"{name}/excitation"], "--", color=color, linewidth=0.9)
        panel.set_ylim(-0.02, 1.02)
        if len(members) > 1:
            panel.legend(fontsize="xx-small", loc="upper right")
    return figure


def muscle_forces(results):
    """Each muscle's force along its tendon (N, the force it pulls its path with), from the rebuilt
    Muscles element at the nodes' q, v and activations; right (red) and left (blue) in one panel."""
    data = _element_data(results)
    figure, panels, groups = _muscle_grid(results, data["muscles"], "Muscle forces (tendon force)", "force (N)")
    for base, members in groups.items():
        panel = panels[base]
        for name, side in members:
            color, label = SIDE_STYLE[side]
            panel.plot(results.t, data["quantities"][f"{name}/tendon_force"][:, 0], color=color, label=label or name)
        if len(members) > 1:
            panel.legend(fontsize="xx-small", loc="upper right")
    return figure


def reference_grf(path, bodies: list[str]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """body -> (times (s), force (m, 3) N, world axes) of a ground-reaction-force file: an OpenSim
    ExternalLoads .xml (its forces by the bodies they are applied to, `read_external_loads`), or a
    .mot/.sto table whose `<prefix>x, y, z` force columns (`ground_force_r_vx`, ...) are matched to the
    contact bodies by side (`_r`, `_l` in both names). Forces on one body are summed."""
    import pathlib

    from spacetime.errors import ResultsError
    from spacetime.external_loads import loads_by_body, read_external_loads
    from spacetime.tables import read_table

    path = pathlib.Path(path)
    if not path.is_file() or path.suffix.lower() not in (".xml", ".mot", ".sto"):
        raise ResultsError(f"{path}: {'no such file' if not path.is_file() else 'not a ground-reaction-force file'}; "
                           "a reference GRF is an OpenSim ExternalLoads .xml or a .mot/.sto table")
    if path.suffix.lower() == ".xml":
        out = {}
        for body, loads in loads_by_body(read_external_loads(path)).items():
            times = loads[0].times
            out[body] = (times, sum(np.asarray(load.force, dtype=float) for load in loads))
        return out
    table = read_table(path)
    labels = list(table.labels)
    prefixes = [label[:-1] for label in labels if label.endswith("vx") and label[:-1] + "y" in labels
                and label[:-1] + "z" in labels]
    out = {}
    for body in bodies:
        _, side = _side(body)
        matching = [p for p in prefixes if side and (f"_{side}_" in p or p.endswith(f"_{side}"))]
        if len(matching) == 1:
            columns = [labels.index(matching[0] + axis) for axis in "xyz"]
            out[body] = (np.asarray(table.times, dtype=float), np.asarray(table.values, dtype=float)[:, columns])
    if not out:
        raise ResultsError(f"{path}: no force columns (<prefix>vx, vy, vz) matched to the feet {', '.join(bodies)} "
                           "by side (_r, _l); give the ExternalLoads .xml that maps them")
    return out


def grf_reference_file(results):
    """The ground-reaction-force file a results folder's problem tracked: the `file` of its
    contact_force_tracking objective (result.json's `modules`, else its problem file's tables,
    relative to the problem file), or None."""
    import pathlib

    from spacetime._paths import data_folder

    metadata = results.metadata
    problem_file = metadata.get("problem_file") or {}
    tables = list(((metadata.get("modules") or {}).get("objectives")) or []) + list(problem_file.get("objectives") or [])
    for table in tables:
        if not isinstance(table, dict) or str(table.get("module", "")).replace("-", "_") != "contact_force_tracking":
            continue
        parameters = table.get("parameters", table)
        given = next((parameters.get(key) for key in ("file", "external_loads", "grf", "reference")
                      if isinstance(parameters.get(key), str)), None)
        if given is None:
            continue
        path = pathlib.Path(given).expanduser()
        beside = pathlib.Path(problem_file.get("path") or ".").parent
        for candidate in ([path] if path.is_absolute() else [beside / path, data_folder() / path, path]):
            if candidate.is_file():
                return candidate
    return None


def ground_reaction_forces(results, grf=None):
    """Per foot (a body carrying smooth contact spheres), its ground reaction force's world components
    (N) against time, from the rebuilt SmoothContacts element; dashed, the reference: `grf` (a file,
    see `reference_grf`) or the file the problem's contact-force tracking read (`grf_reference_file`)."""
    from matplotlib.figure import Figure

    data = _element_data(results)
    bodies = data["bodies"]
    path = grf if grf is not None else grf_reference_file(results)
    reference = reference_grf(path, bodies) if path is not None else {}
    up = getattr(data["model"], "up_axis", 2)
    shown = [0, up]  # fore-aft and vertical; the lateral component too where it is not zero
    lateral = [i for i in range(3) if i not in shown]
    figure = Figure(figsize=(SIZE[0], 0.4 + 2.2 * len(bodies)), dpi=DPI, layout="constrained")
    axes = np.atleast_1d(figure.subplots(len(bodies), 1, sharex=True, squeeze=False)).ravel()
    for panel, body in zip(axes, bodies):
        force = data["quantities"][f"{body}/ground_reaction_force"]
        components = shown + [i for i in lateral if np.abs(force[:, i]).max() > 1e-6 or
                              (body in reference and np.abs(reference[body][1][:, i]).max() > 1e-6)]
        for k, i in enumerate(components):
            name = "xyz"[i] + (" (vertical)" if i == up else "")
            panel.plot(results.t, force[:, i], "-", color=f"C{k}", label=f"{name}")
            if body in reference:
                times, values = reference[body]
                inside = (times >= results.t[0] - 1e-9) & (times <= results.t[-1] + 1e-9)
                panel.plot(times[inside], values[inside, i], "--", color=f"C{k}", linewidth=1.0,
                           label=f"{'xyz'[i]} reference")
        panel.set_title(body, fontsize="small")
        panel.set_ylabel("force (N)")
        panel.grid(True, alpha=0.3)
        panel.legend(fontsize="x-small", loc="upper right", ncol=2)
        _phase_lines(results, panel)
    axes[-1].set_xlabel("time (s)")
    source = f"; dashed: {pathlib_name(path)}" if path is not None else ""
    figure.suptitle(f"Ground reaction forces from the smooth contacts{source}", fontsize="small")
    return figure


def pathlib_name(path) -> str:
    import pathlib

    return pathlib.Path(path).name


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
    muscles = _muscle_columns(results)
    if not (set(results.trajectory.states) | set(results.trajectory.controls)) - muscles:
        skip.add("element_states")
    kinds = {record.get("type") for record in results.metadata.get("forces") or [] if isinstance(record, dict)}
    if "muscles" not in kinds:
        skip.update(("muscle_activations", "muscle_forces"))
    if "smooth_contacts" not in kinds:
        skip.add("ground_reaction_forces")
    return [name for name in PLOTS if name not in skip]


def figures(results, grf=None) -> dict:
    """The figures of `plots_for(results)`, by name; `grf`: a reference ground-reaction-force file
    for `ground_reaction_forces` (default the one the problem tracked, if any)."""
    return {name: (ground_reaction_forces(results, grf) if name == "ground_reaction_forces" else globals()[name](results))
            for name in plots_for(results)}


def png_bytes(figure) -> bytes:
    import io

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=DPI)
    return buffer.getvalue()


def write_plots(results, folder: str | pathlib.Path | None = None, grf=None) -> dict[str, pathlib.Path]:
    """Save every figure as FOLDER/NAME.png (default: the results folder's plots/), each atomically."""
    from spacetime._files import write_file

    folder = pathlib.Path(folder) if folder is not None else results.folder / "plots"
    folder.mkdir(parents=True, exist_ok=True)
    written = {}
    for name, figure in figures(results, grf).items():
        written[name] = write_file(folder / f"{name}.png", png_bytes(figure))
    return written
