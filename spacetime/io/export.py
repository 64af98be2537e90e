"""OpenSim motion files (.mot): a trajectory's coordinates in the format OpenSim's tools read; and
OpenSim states tables (.sto): coordinates and speeds labelled by state path (`opensim_states`).

The file (OpenSim's Storage format, read by OpenSim 3 and 4: File > Load Motion, the Coordinates
panel, Analyze and Inverse Dynamics tools) is plain text:

    trajectory                 <- the name of the motion
    version=1
    nRows=100                  <- instants
    nColumns=3                 <- time and the coordinates
    inDegrees=yes
    endheader
    time	root_joint	hip_joint
    0.000000000000	-12.3456...	24.6912...

then one tab-separated row per instant: `time` in s, then one column per coordinate, named
after the joint: rotational coordinates in degrees (inDegrees=yes), translational ones in metres.
A joint with several coordinates gets suffixes: `planar-xz` roots `_tx`, `_tz`, `_ry`; free-flyer
roots `_rx`, `_ry`, `_rz` (body-fixed X-Y-Z Euler angles, as OpenSim's FreeJoint) then `_tx`,
`_ty`, `_tz`; spherical joints `_rx`, `_ry`, `_rz`. To play the motion on an OpenSim model, its
coordinates must carry these names (rename the columns otherwise). A trajectory with force
elements (`Problem.forces`) has, after the coordinates, one column per element state and then
per control, unconverted: a muscle's activation and excitation of an OpenSim model under OpenSim's
names, "/forceset/soleus_r/activation" and "/forceset/soleus_r" (Moco's states and controls
columns), any other element's as spacetime names them ("motor/activation").
"""

from __future__ import annotations

import pathlib

import numpy as np

from spacetime._files import write_file
from spacetime.errors import ModelError, ResultsError
from spacetime.tables import Table, write_table

MOTION_FILE = "trajectory.mot"
_AXES = "xyz"


def _coordinates(joint, name: str) -> list[tuple[str, str, object]]:
    """(column, kind, reader) per coordinate of one Pinocchio joint: kind "rotation" or "translation",
    reader(q_joint) -> the column's values in SI (rad or m), q_joint the joint's (n, nq) block."""
    kind = joint.shortname()
    if kind in ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"):
        return [(name, "rotation", lambda q: q[:, 0])]
    if kind in ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"):
        return [(name, "rotation", lambda q: np.unwrap(np.arctan2(q[:, 1], q[:, 0])))]
    if kind in ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"):
        return [(name, "translation", lambda q: q[:, 0])]
    if kind == "JointModelComposite":
        columns, start = [], 0
        for part in joint.extract().joints:
            suffix = part.shortname()[-1].lower()
            if part.nq != 1 or suffix not in _AXES:
                break
            moves = "rotation" if part.shortname().startswith("JointModelR") else "translation"
            label = f"{name}_{'r' if moves == 'rotation' else 't'}{suffix}"
            columns.append((label, moves, lambda q, i=start: q[:, i]))
            start += 1
        else:
            return columns
    if kind in ("JointModelFreeFlyer", "JointModelSpherical"):
        offset = 3 if kind == "JointModelFreeFlyer" else 0
        rotations = [(f"{name}_r{axis}", "rotation", lambda q, i=i: _euler_xyz(q[:, offset:offset + 4])[:, i])
                     for i, axis in enumerate(_AXES)]
        translations = [(f"{name}_t{axis}", "translation", lambda q, i=i: q[:, i]) for i, axis in enumerate(_AXES)]
        return rotations + (translations if offset else [])
    raise ResultsError(f"joint '{name}': no OpenSim coordinates for a {kind}; exported are revolute, "
                       "prismatic, planar (composite), spherical and free-flyer joints")


def _euler_xyz(quaternions: np.ndarray) -> np.ndarray:
    """Body-fixed X-Y-Z Euler angles (rad), unwrapped in time, of (x, y, z, w) quaternions."""
    from scipy.spatial.transform import Rotation

    return np.unwrap(Rotation.from_quat(quaternions).as_euler("XYZ"), axis=0)


def opensim_motion(trajectory, model, name: str = "trajectory") -> str:
    """The text of an OpenSim .mot file of a trajectory's coordinates (see the module docstring)."""
    pin_model = model.pinocchio
    q = np.asarray(trajectory.q, dtype=float)
    if q.ndim != 2 or q.shape[1] != pin_model.nq:
        raise ResultsError(f"OpenSim export: q has shape {q.shape}, the model {model.source} has nq = "
                           f"{pin_model.nq}")
    labels, columns = ["time"], [np.asarray(trajectory.t, dtype=float)]
    for joint, joint_name in zip(list(pin_model.joints)[1:], list(pin_model.names)[1:]):
        block = q[:, joint.idx_q:joint.idx_q + joint.nq]
        for label, kind, reader in _coordinates(joint, joint_name):
            values = reader(block)
            labels.append(label)
            columns.append(np.degrees(values) if kind == "rotation" else values)
    for label, values in element_columns(trajectory, model):
        labels.append(label)
        columns.append(values)
    table = np.column_stack(columns) if len(trajectory.t) else np.zeros((0, len(labels)))
    if not np.all(np.isfinite(table)):
        raise ResultsError("OpenSim export: the trajectory has non-finite values")
    header = [name, "version=1", f"nRows={table.shape[0]}", f"nColumns={table.shape[1]}", "inDegrees=yes",
              "endheader", "\t".join(labels)]
    rows = ["\t".join(f"{x:.12g}" for x in row) for row in table]
    return "\n".join(header + rows) + "\n"


def opensim_label(name: str, muscles=(), control: bool = False) -> str:
    """A force element's state or control as OpenSim names it: a muscle's activation
    "/forceset/<muscle>/activation", its excitation (its control) "/forceset/<muscle>", as Moco's
    states and controls tables do; any other element's name unchanged."""
    owner, _, quantity = name.rpartition("/")
    if owner in muscles and quantity == ("excitation" if control else "activation"):
        return f"/forceset/{owner}" + ("" if control else "/activation")
    return name


def element_columns(trajectory, model, controls: bool = True) -> list[tuple[str, np.ndarray]]:
    """(label, values) of the force elements' states, then (with `controls`) their controls, in
    OpenSim's names (`opensim_label`)."""
    muscles = getattr(model, "muscles", None)
    names = set(muscles.names) if muscles is not None else set()
    out = []
    for control, elements in ((False, getattr(trajectory, "states", None) or {}),
                              (True, (getattr(trajectory, "controls", None) or {}) if controls else {})):
        for label, values in elements.items():
            out.append((opensim_label(label, names, control), np.asarray(values, dtype=float)))
    return out


def write_opensim_motion(path: str | pathlib.Path, trajectory, model, name: str = "trajectory") -> pathlib.Path:
    """Write `opensim_motion` to `path` (written atomically); returns the path."""
    return write_file(path, opensim_motion(trajectory, model, name))


def opensim_states(trajectory, model, name: str = "states") -> Table:
    """A trajectory's coordinates and speeds as an OpenSim states table (`spacetime.tables.Table`, in
    radians and metres, inDegrees=no), for OpenSim and Moco (a guess, the visualizer, analyses).

    For a model read from an .osim file the labels are its state paths,
    `/jointset/<joint>/<coordinate>/value` and `.../speed`, with the joints named as in the file;
    for other models the coordinate names and `<name>_u` (OpenSim 3's state names, which Moco's
    TabOpUseAbsoluteStateNames turns into paths). Every joint must have one coordinate. Force
    elements' states and controls follow (`element_columns`): a muscle's as
    `/forceset/<muscle>/activation` and `/forceset/<muscle>` (its excitation), as in Moco's tables."""
    pin_model = model.pinocchio
    q, v = np.asarray(trajectory.q, dtype=float), np.asarray(trajectory.v, dtype=float)
    if q.ndim != 2 or q.shape[1] != pin_model.nq or v.shape != (q.shape[0], pin_model.nv):
        raise ResultsError(f"OpenSim states: q and v have shapes {q.shape} and {v.shape}, the model {model.source} "
                           f"has nq = {pin_model.nq}, nv = {pin_model.nv}")
    several = [n for j, n in zip(list(pin_model.joints)[1:], list(pin_model.names)[1:]) if j.nq != 1 or j.nv != 1]
    if several:
        raise ResultsError(f"OpenSim states: joints {', '.join(several)} of {model.source} have more than one "
                           "coordinate; a states table needs one per joint (export a .mot motion instead)")
    joints = {}
    osim = getattr(model, "osim", None)  # the file's text: a model rebuilt from a results folder has no file
    if osim is not None or str(model.source).lower().endswith(".osim"):
        from spacetime.model.osim import read_osim

        try:
            joints = {c.name: c.joint for c in read_osim(osim if osim is not None else model.source).coordinates}
        except (ModelError, OSError):
            joints = {}
    labels, columns = [], []
    for kind, values in (("value", q), ("speed", v)):
        for joint, coordinate in zip(list(pin_model.joints)[1:], list(pin_model.names)[1:]):
            index = joint.idx_q if kind == "value" else joint.idx_v
            if coordinate in joints:
                labels.append(f"/jointset/{joints[coordinate]}/{coordinate}/{kind}")
            else:
                labels.append(coordinate if kind == "value" else f"{coordinate}_u")
            columns.append(values[:, index])
    for label, values in element_columns(trajectory, model, controls=False):  # muscles' activations
        labels.append(label)
        columns.append(values)
    t = np.asarray(trajectory.t, dtype=float)
    return Table(t, labels, np.column_stack(columns) if t.size else np.zeros((0, len(labels))),
                 {"name": name, "inDegrees": "no"}, source=f"{name} of {model.source}")


def write_opensim_states(path: str | pathlib.Path, trajectory, model, name: str = "states") -> pathlib.Path:
    """Write `opensim_states` to `path` as an OpenSim .sto file (atomically); returns the path."""
    return write_table(path, opensim_states(trajectory, model, name))
