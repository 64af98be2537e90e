"""Ground reaction forces and other external loads: an OpenSim ExternalLoads file (.xml) with its
data table (.sto), read into one force series per body.

The .xml lists ExternalForce elements: the body a force is applied to (`applied_to_body`), the
frames its force and its point are expressed in (`force_expressed_in_body`,
`point_expressed_in_body`, "ground" by default), and identifiers: the columns of the data file
whose labels start with `force_identifier` are the force's x, y, z (N), those of
`point_identifier` its point of application (m), those of `torque_identifier` a torque (N m), in
the order of the file (OpenSim's Storage::getColumnIndicesForIdentifier). An identifier left out
gives zeros. The data file is the ExternalLoads' `datafile`, relative to the .xml, or given.

OpenSim interpolates the samples in time with cubic splines when it applies the loads; here the
samples are given as they are (`ExternalLoad.times`).
"""

from __future__ import annotations

import pathlib
from dataclasses import dataclass
from xml.etree import ElementTree

import numpy as np

from spacetime.errors import ResultsError
from spacetime.tables import Table, read_table


@dataclass(frozen=True)
class ExternalLoad:
    """One ExternalForce's samples: `force`, `point` and `torque` are (n, 3) at `times` (n,),
    expressed in the frames named by `force_frame` and `point_frame` (bodies, or "ground")."""

    name: str
    body: str
    force_frame: str
    point_frame: str
    times: np.ndarray
    force: np.ndarray
    point: np.ndarray
    torque: np.ndarray
    columns: tuple[str, ...]  # the data columns used, force then point then torque


def identifier_columns(table: Table, identifier: str, where: str) -> tuple[list[str], np.ndarray]:
    """(labels, (n, 3) values) of the three columns whose labels start with `identifier`."""
    labels = [label for label in table.labels if label.startswith(identifier)]
    if len(labels) != 3:
        raise ResultsError(f"{where}: identifier '{identifier}' matches {len(labels)} columns of {table.source} "
                           f"({', '.join(labels) or 'none'}); it must match three (x, y, z)")
    return labels, np.column_stack([table.column(label) for label in labels])


def read_external_loads(path: str | pathlib.Path, data_file: str | pathlib.Path | None = None) -> dict[str, ExternalLoad]:
    """The ExternalForces of an OpenSim ExternalLoads file, by their names, read from `data_file`
    (default: the file's own `datafile`, relative to it); ResultsError naming the file and element."""
    path = pathlib.Path(path)
    try:
        root = ElementTree.parse(path).getroot()
    except FileNotFoundError:
        raise ResultsError(f"{path}: no such file") from None
    except ElementTree.ParseError as exc:
        raise ResultsError(f"{path}: not an XML file ({exc})") from None
    loads = root if root.tag == "ExternalLoads" else root.find("ExternalLoads")
    if loads is None:
        raise ResultsError(f"{path}: no ExternalLoads element (root <{root.tag}>)")
    if data_file is None:
        named = (loads.findtext("datafile") or "").strip()
        if not named:
            raise ResultsError(f"{path}: ExternalLoads has no <datafile>; give the data file")
        data_file = path.parent / named
    table = read_table(data_file)
    forces = loads.findall("objects/ExternalForce")
    if not forces:
        raise ResultsError(f"{path}: ExternalLoads has no ExternalForce under <objects>")
    result: dict[str, ExternalLoad] = {}
    n = table.times.size
    for element in forces:
        name = element.get("name", "")
        where = f"{path}: ExternalForce '{name}'"
        body = (element.findtext("applied_to_body") or "").strip()
        if not body:
            raise ResultsError(f"{where} has no applied_to_body")
        if name in result:
            raise ResultsError(f"{where} is named twice")
        used: list[str] = []
        parts = {}
        for part in ("force", "point", "torque"):
            identifier = (element.findtext(f"{part}_identifier") or "").strip()
            if identifier:
                labels, values = identifier_columns(table, identifier, where)
                used += labels
            else:
                values = np.zeros((n, 3))
            parts[part] = values
        if not any(element.findtext(f"{part}_identifier", "").strip() for part in ("force", "torque")):
            raise ResultsError(f"{where} names neither a force_identifier nor a torque_identifier")
        result[name] = ExternalLoad(
            name=name, body=body,
            force_frame=(element.findtext("force_expressed_in_body") or "ground").strip(),
            point_frame=(element.findtext("point_expressed_in_body") or "ground").strip(),
            times=table.times.copy(), force=parts["force"], point=parts["point"], torque=parts["torque"],
            columns=tuple(used))
    return result


def loads_by_body(loads: dict[str, ExternalLoad]) -> dict[str, list[ExternalLoad]]:
    """The loads grouped by the body they act on (`ExternalLoad.body`), in the file's order."""
    grouped: dict[str, list[ExternalLoad]] = {}
    for load in loads.values():
        grouped.setdefault(load.body, []).append(load)
    return grouped
