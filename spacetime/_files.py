"""Files written whole or not at all, for every layer: the one atomic writer of the package, the
folder replacement that results folders use, and the check that a new file or folder can be
created before seconds or hours are spent computing what goes into it.

A file is written under a hidden temporary name beside its place (`.NAME.XXXXXXXX.partial`),
flushed to disk, then renamed over the place: a reader, a crash of the process or of the machine
sees the old content or the new, never half of it.
"""

from __future__ import annotations

import ctypes
import errno
import os
import pathlib
import shutil
import tempfile
from collections.abc import Callable

from spacetime.errors import ResultsError

# The longest names spacetime makes beside a file or folder NAME: a results folder's checkpoint's
# temporary file `.NAME.checkpoint.npz.XXXXXXXX.partial` (33 bytes more) and its own
# `.NAME.XXXXXXXX.partial` (18).
NAME_RESERVE = 33
PARTIAL_SUFFIX = ".partial"


def is_partial(name: str) -> bool:
    """Whether a file name is one of `write_file`'s temporary names, left by a write cut short."""
    return name.startswith(".") and name.endswith(PARTIAL_SUFFIX)


def flush_to_disk(path: pathlib.Path) -> None:
    """fsync a file or folder, so that a crash of the machine (not only of the process) after the
    rename cannot leave a complete-looking file or folder with empty files."""
    descriptor = os.open(path, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def ordinary_permissions(path: pathlib.Path, folder: bool = False) -> None:
    """The permissions a file or folder created by open()/mkdir() would have (mkstemp and mkdtemp
    make them private): what spacetime writes are ordinary files."""
    umask = os.umask(0)
    os.umask(umask)
    path.chmod((0o777 if folder else 0o666) & ~umask)


def write_file(path: str | os.PathLike, content: bytes | str | Callable[[pathlib.Path], None], *,
               what: str = "writing") -> pathlib.Path:
    """Write one file atomically and return its path. `content` is bytes, text (UTF-8) or a function
    that writes the file at the path it is given (np.savez on a file object, pyarrow, ...). The
    parent folder is created. A failure is a ResultsError "PATH: WHAT failed (reason); nothing was
    written", and the old file, if any, is left as it was."""
    path = pathlib.Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        descriptor, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=PARTIAL_SUFFIX, dir=path.parent)
    except OSError as exc:
        raise ResultsError(f"{path}: {what} failed ({exc.strerror or exc}); nothing was written") from None
    temporary = pathlib.Path(name)
    try:
        if callable(content):
            os.close(descriptor)
            content(temporary)
        else:
            with os.fdopen(descriptor, "wb") as stream:
                stream.write(content.encode("utf-8") if isinstance(content, str) else content)
        flush_to_disk(temporary)  # whole on disk before the rename
        ordinary_permissions(temporary)
        os.replace(temporary, path)
    except OSError as exc:
        raise ResultsError(f"{path}: {what} failed ({exc.strerror or exc}); nothing was written") from None
    finally:
        temporary.unlink(missing_ok=True)
    return path


def exchange(a: pathlib.Path, b: pathlib.Path) -> bool:
    """Swap two paths in one atomic step (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_cwd, rename_exchange = -100, 2
    if renameat2(at_cwd, os.fsencode(a), at_cwd, os.fsencode(b), rename_exchange) == 0:
        return True
    if ctypes.get_errno() in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False  # this file system cannot exchange
    raise OSError(ctypes.get_errno(), os.strerror(ctypes.get_errno()), str(a))


def replace_folder(folder: pathlib.Path, replacement: pathlib.Path) -> None:
    """Put `replacement` in the place of the existing `folder`, removing the old one.

    With an atomic exchange, a process killed at any instant leaves the old complete folder or the
    new complete one under the name. Without it, there is an instant between two renames when the
    name is free and the old folder waits under a hidden `.NAME.*.old` name.
    """
    if exchange(replacement, folder):
        shutil.rmtree(replacement, ignore_errors=True)
        return
    retired = folder.with_name(f".{folder.name}.{replacement.name}.old")
    folder.rename(retired)
    try:
        replacement.rename(folder)
    except OSError:
        retired.rename(folder)  # put the earlier folder back
        raise
    shutil.rmtree(retired, ignore_errors=True)


def check_destination(path: str | os.PathLike, reserve: int = NAME_RESERVE) -> None:
    """ResultsError unless a new file or folder `path` (and `reserve` bytes more in its name, for
    the temporary names beside it) can be created: the nearest existing ancestor is a writable
    folder, and every name to create fits the file system. Nothing is left behind."""
    path = pathlib.Path(path)
    absolute = pathlib.Path(os.path.abspath(path))
    ancestor, to_create = absolute.parent, [absolute.name]
    while not os.path.lexists(ancestor):
        ancestor, to_create = ancestor.parent, [ancestor.name, *to_create]
    if not ancestor.is_dir():
        raise ResultsError(f"{path}: cannot be created: {ancestor} is {'a file' if ancestor.is_file() else 'not a folder'}")
    try:
        name_max = os.pathconf(ancestor, "PC_NAME_MAX")
        path_max = os.pathconf(ancestor, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    for i, name in enumerate(to_create):
        limit = name_max - (reserve if i == len(to_create) - 1 else 0)
        if len(os.fsencode(name)) > limit:
            raise ResultsError(f"{path}: the name {name[:20]}... is {len(os.fsencode(name))} bytes long; this file "
                               f"system takes at most {limit} here ({name_max} per name, less {reserve} kept for "
                               "the temporary names beside it)" if i == len(to_create) - 1 else
                               f"{path}: the name {name[:20]}... is {len(os.fsencode(name))} bytes long; this "
                               f"file system takes at most {name_max}")
    if len(os.fsencode(str(absolute))) + reserve >= path_max:
        raise ResultsError(f"{path}: the path is {len(os.fsencode(str(absolute)))} bytes long; this file system "
                           f"takes at most {path_max - 1 - reserve} here")
    try:  # the one reliable test of writability (read-only mounts, /proc, permissions, quotas)
        probe = tempfile.mkdtemp(prefix=f".{absolute.name[:40]}.", suffix=".probe", dir=ancestor)
        os.rmdir(probe)
    except OSError as exc:
        raise ResultsError(f"{path}: cannot be created in {ancestor} ({exc.strerror or exc})") from None


def named(names: list[str], most: int = 5) -> str:
    """The first `most` names, comma separated, and how many more: for messages about files."""
    shown = ", ".join(names[:most])
    return shown + (f" and {len(names) - most} more" if len(names) > most else "")
