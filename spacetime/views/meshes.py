"""Mesh files for the views: where a URDF's `<mesh filename>` is, and its triangles.

`resolve(filename, folders)` finds the file of a `package://PACKAGE/PATH`, `file://PATH`, absolute
or relative name: a `package://` name is looked up in each folder `F` as `F/PACKAGE/PATH`, or as
`F/PATH` when `F` is the package itself (its name, or its `package.xml`'s `<name>`, is PACKAGE); the
folders are the model's (`Model.package_dirs`: the URDF's own folder, example-robot-data's for its
robots), then those of `ROS_PACKAGE_PATH`, then example-robot-data's install. A relative name is
taken from the folders in the same order.

`load(path)` reads STL (binary and ASCII, read here), OBJ (read here: `v` and `f` lines, polygons
fanned into triangles) and DAE (Collada, through trimesh, imported when a DAE is first read). The
triangles come back indexed, each distinct vertex once (the file's own duplicates merged, which
STL always has: it stores each triangle's corners), and at most `MAX_TRIANGLES` of them: a
larger mesh is simplified by vertex clustering (vertices snapped to a grid and merged, triangles
that collapse dropped), with the coarsest grid cell found by bisection. A view draws a robot, not
a CAD part, and the page that embeds the meshes stays small. Each file is read once per process.
"""

from __future__ import annotations

import functools
import os
import pathlib
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from spacetime.errors import ModelError

MAX_TRIANGLES = 8000  # per mesh file, after simplification
FORMATS = (".stl", ".obj", ".dae")


@dataclass(frozen=True, eq=False)
class Mesh:
    """Indexed triangles of one mesh file, in the file's units (a URDF's scale applies on top)."""

    vertices: np.ndarray  # (n, 3) float32
    faces: np.ndarray  # (m, 3) uint32, counter-clockwise seen from outside as in the file
    path: pathlib.Path
    file_triangles: int  # before simplification

    @property
    def triangles(self) -> int:
        return len(self.faces)


def search_folders(package_dirs: Sequence[str | os.PathLike] = ()) -> list[pathlib.Path]:
    """Where package:// and relative names are looked up, in order (see the module's docstring)."""
    folders = [pathlib.Path(d) for d in package_dirs]
    folders += [pathlib.Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    try:
        from spacetime.model.robots import package_dirs as robot_folders

        folders += [pathlib.Path(d) for d in robot_folders()]
    except ModelError:  # example-robot-data is not installed: nothing more to search
        pass
    seen, unique = set(), []
    for folder in folders:
        if folder not in seen:
            seen.add(folder)
            unique.append(folder)
    return unique


def resolve(filename: str, folders: Sequence[pathlib.Path]) -> pathlib.Path | None:
    """The file a URDF's mesh filename names, or None when no folder holds it."""
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://"):].partition("/")
        for folder in folders:
            for candidate in (folder / package / rest, folder / rest if _is_package(folder, package) else None):
                if candidate is not None and candidate.is_file():
                    return candidate
        return None
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    path = pathlib.Path(filename)
    if path.is_absolute():
        return path if path.is_file() else None
    return next((folder / path for folder in folders if (folder / path).is_file()), None)


def _is_package(folder: pathlib.Path, package: str) -> bool:
    if folder.name == package:
        return True
    manifest = folder / "package.xml"
    if not manifest.is_file():
        return False
    match = re.search(r"<name>\s*([^<\s]+)\s*</name>", manifest.read_text(encoding="utf-8", errors="replace"))
    return bool(match) and match.group(1) == package


def load(path: pathlib.Path, max_triangles: int = MAX_TRIANGLES) -> Mesh:
    """The indexed (and, above `max_triangles`, simplified) triangles of a mesh file; ModelError
    naming the file when it cannot be read."""
    path = pathlib.Path(path)
    stat = path.stat()
    return _load(path.resolve(), stat.st_mtime_ns, stat.st_size, max_triangles)


@functools.lru_cache(maxsize=256)
def _load(path: pathlib.Path, mtime: int, size: int, max_triangles: int) -> Mesh:
    suffix = path.suffix.lower()
    try:
        if suffix == ".stl":
            vertices, faces = _indexed(read_stl(path.read_bytes()))
        elif suffix == ".obj":
            vertices, faces = read_obj(path.read_text(encoding="utf-8", errors="replace"))
        elif suffix == ".dae":
            vertices, faces = _read_with_trimesh(path)
        else:
            raise ModelError(f"{path}: cannot read {suffix or 'this'} meshes; read are {', '.join(FORMATS)}")
    except (ValueError, IndexError, OSError) as exc:
        raise ModelError(f"{path}: not a readable {suffix[1:].upper()} mesh ({exc})") from None
    if len(faces) == 0:
        raise ModelError(f"{path}: the mesh has no triangles")
    file_triangles = len(faces)
    vertices, faces = _merge(vertices, faces)
    if len(faces) > max_triangles:
        vertices, faces = simplify(vertices, faces, max_triangles)
    return Mesh(vertices.astype(np.float32), faces.astype(np.uint32), path, file_triangles)


def read_stl(data: bytes) -> np.ndarray:
    """The triangles (m, 3, 3) of an STL file, binary or ASCII (an ASCII file starts with "solid"
    and is not exactly the length its binary header would announce: some binary files also start
    with "solid")."""
    if len(data) >= 84:
        count = int(np.frombuffer(data, dtype="<u4", count=1, offset=80)[0])
        if len(data) == 84 + 50 * count:
            record = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
            return np.frombuffer(data, dtype=record, count=count, offset=84)["corners"].astype(float)
    text = data.decode("ascii", errors="replace")
    if not text.lstrip().startswith("solid"):
        raise ValueError("neither a binary STL (its length does not match its triangle count) nor an ASCII one")
    numbers = re.findall(r"^\s*vertex\s+(\S+)\s+(\S+)\s+(\S+)", text, flags=re.MULTILINE)
    if len(numbers) % 3:
        raise ValueError(f"{len(numbers)} vertex lines, not a whole number of triangles")
    return np.array(numbers, dtype=float).reshape(-1, 3, 3)


def read_obj(text: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a Wavefront OBJ file: `v` lines, and `f` lines (1-based or negative
    vertex indices, `v/vt/vn` forms) fanned into triangles; everything else is ignored."""
    vertices, faces = [], []
    for line in text.splitlines():
        fields = line.split()
        if not fields:
            continue
        if fields[0] == "v":
            vertices.append([float(x) for x in fields[1:4]])
        elif fields[0] == "f":
            corners = [int(field.split("/")[0]) for field in fields[1:]]
            corners = [c - 1 if c > 0 else len(vertices) + c for c in corners]
            faces += [[corners[0], corners[k], corners[k + 1]] for k in range(1, len(corners) - 1)]
    vertices, faces = np.array(vertices, dtype=float).reshape(-1, 3), np.array(faces, dtype=np.int64).reshape(-1, 3)
    if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise ValueError("a face names a vertex the file does not have")
    return vertices, faces


def _read_with_trimesh(path: pathlib.Path) -> tuple[np.ndarray, np.ndarray]:
    """A DAE file's triangles in its scene's frame (every node's transform applied, units as read)."""
    import trimesh

    try:
        loaded = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh and pycollada raise many kinds; any of them means unreadable
        raise ValueError(f"{type(exc).__name__}: {str(exc).strip().splitlines()[0] if str(exc).strip() else ''}")
    return np.asarray(loaded.vertices, dtype=float), np.asarray(loaded.faces, dtype=np.int64)


def _indexed(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return triangles.reshape(-1, 3), np.arange(3 * len(triangles), dtype=np.int64).reshape(-1, 3)


def _merge(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each distinct vertex once (equal float32 coordinates); triangles that have become
    degenerate (two equal corners) dropped."""
    single = np.ascontiguousarray(vertices, dtype=np.float32)
    first, inverse = _unique_rows(single.view(np.uint32).reshape(-1, 3))
    return single[first].astype(float), _proper(inverse[faces])


def _unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(index of each distinct row's first occurrence, each row's number among the distinct ones),
    by one stable lexicographic sort of integer columns (numpy's unique over rows is far slower)."""
    order = np.lexsort(rows.T[::-1])
    ordered = rows[order]
    new = np.ones(len(rows), dtype=bool)
    new[1:] = (ordered[1:] != ordered[:-1]).any(axis=1)
    inverse = np.empty(len(rows), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    return order[new], inverse


def _proper(faces: np.ndarray) -> np.ndarray:
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    faces = faces[keep]
    if not len(faces):
        return faces
    # The same triangle twice (clustering folds a thin part onto itself): once.
    first, _ = _unique_rows(np.sort(faces, axis=1))
    return faces[np.sort(first)]


def cluster(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering on a grid of `cell`: each occupied cell's vertices merged at their mean."""
    keys = np.floor((vertices - vertices.min(axis=0)) / cell).astype(np.int64)
    _, inverse = _unique_rows(keys)
    counts = np.bincount(inverse)
    merged = np.column_stack([np.bincount(inverse, weights=vertices[:, k]) for k in range(3)]) / counts[:, None]
    return merged, _proper(inverse[faces])


def simplify(vertices: np.ndarray, faces: np.ndarray, max_triangles: int) -> tuple[np.ndarray, np.ndarray]:
    """At most `max_triangles` triangles, by vertex clustering on the finest grid that gets there
    (bisection on the cell size, between nothing merged and the whole bounding box in one cell)."""
    size = float(np.ptp(vertices, axis=0).max()) or 1.0
    fine, coarse = size * 1e-6, size / 2  # fine: too many triangles (assumed); coarse: few enough
    best = cluster(vertices, faces, coarse)
    for _ in range(30):
        cell = np.sqrt(fine * coarse)
        candidate = cluster(vertices, faces, cell)
        if len(candidate[1]) <= max_triangles:
            coarse, best = cell, candidate
        else:
            fine = cell
        if coarse / fine < 1.05:
            break
    merged, kept = best
    used, index = np.unique(kept, return_inverse=True)
    return merged[used], index.reshape(kept.shape)
