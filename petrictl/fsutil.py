"""Files that must not be lost: atomic replacement and size-capped reading."""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from petrictl.errors import InputError

__all__ = [
    "MAX_INPUT_BYTES",
    "append_durably",
    "atomic_write",
    "atomic_writer",
    "current_umask",
    "fsync_dir",
    "read_bytes_capped",
]

#: Net and scene files larger than this are refused before parsing (64 MiB).
MAX_INPUT_BYTES = 64 * 1024 * 1024


@contextlib.contextmanager
def atomic_writer(path: str | os.PathLike[str], mode: str = "w") -> Iterator:
    """Open a temporary file beside ``path``; on success fsync it and rename it over ``path``.

    A crash at any moment leaves either the old file or the new one, complete, never a
    half-written file. The directory is fsynced too, so the rename survives power loss.
    The new file gets the mode a plain ``open`` would give it: a file it replaces keeps its
    mode, a new file gets ``0o666`` less the umask (``mkstemp`` alone would make it private,
    and a learned net must be readable by colleagues and by CI under another user).
    The directory must exist: a mistyped output path is an error (InputError, exit 2),
    not a reason to create directories.
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        problem = "is not a directory" if directory.exists() else "does not exist"
        raise InputError(f"cannot write: {str(directory)!r} {problem}", source=str(path))
    if target.is_dir():
        raise InputError("cannot write: it is a directory", source=str(path))
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror}", source=str(path)) from None
    try:
        os.chmod(fd, _mode_for(target))
        kwargs = {} if "b" in mode else {"encoding": "utf-8", "newline": ""}
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
        fsync_dir(directory)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _mode_for(target: Path) -> int:
    """The permission bits ``target`` should end with: its own if it exists, else the umask's."""
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except OSError:
        return 0o666 & ~current_umask()


def current_umask() -> int:
    """The process's umask (read by setting it and restoring it at once)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def fsync_dir(directory: str | os.PathLike[str]) -> None:
    """fsync a directory, so a rename or a new file in it survives a crash (best effort)."""
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def atomic_write(path: str | os.PathLike[str], data: str | bytes) -> None:
    """Replace ``path`` with ``data`` atomically (see :func:`atomic_writer`)."""
    with atomic_writer(path, "wb" if isinstance(data, bytes) else "w") as fh:
        fh.write(data)


def append_durably(path: str | os.PathLike[str], data: bytes) -> None:
    """Append ``data`` to ``path`` (created when missing) and fsync it before returning.

    For append-only records (a campaign's ``episodes.jsonl``, a net's history): the bytes
    go out in ``O_APPEND`` writes (repeated until all are written), the file is fsynced, and
    the directory too when the file is new, so a record that was appended survives a
    crash. A crash mid-append can leave a torn last line: the readers detect it.
    """
    target = Path(path)
    created = not target.exists()
    fd = os.open(target, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)  # less the umask
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
    finally:
        os.close(fd)
    if created:
        fsync_dir(target.parent if str(target.parent) else ".")


def read_bytes_capped(path: str | os.PathLike[str], cap: int = MAX_INPUT_BYTES) -> bytes:
    """Read a whole input file, refusing a missing, unreadable or oversized one."""
    p = Path(path)
    try:
        size = p.stat().st_size
    except FileNotFoundError:
        raise InputError("no such file", source=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", source=str(path)) from None
    if p.is_dir():
        raise InputError("is a directory, not a file", source=str(path))
    if size > cap:
        raise InputError(f"file is {size} bytes, over the {cap}-byte limit", source=str(path))
    try:
        with p.open("rb") as fh:
            data = fh.read(cap + 1)
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", source=str(path)) from None
    if len(data) > cap:
        raise InputError(f"file is over the {cap}-byte limit", source=str(path))
    return data
