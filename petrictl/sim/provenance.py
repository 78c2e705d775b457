"""The scene a net was learned in, remembered in the net: ``scene: {file, sha256}``.

A net learned from recordings only makes sense in the scene it was learned in (its places
are states of that scene's objects in its regions). ``petrictl learn`` stores the scene's
absolute path and the sha256 of its bytes in the net, so ``petrictl run NET`` needs no
``--scene``; a scene file changed since is said clearly instead of being used silently.
When the stored path is gone (the repository was cloned elsewhere), the file of the same
name beside the net is used if its checksum is the stored one.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from petrictl.errors import InputError
from petrictl.fsutil import read_bytes_capped
from petrictl.net import Net

__all__ = ["resolve_scene", "scene_stamp", "with_scene"]


def scene_stamp(path: str | os.PathLike[str]) -> tuple[str, str]:
    """``(absolute path, sha256 of the bytes)`` of a scene file (InputError if unreadable)."""
    data = read_bytes_capped(path)
    return (str(Path(path).resolve()), hashlib.sha256(data).hexdigest())


def with_scene(net: Net, path: str | os.PathLike[str]) -> Net:
    """``net`` remembering the scene file ``path`` (its path and checksum)."""
    b = net.to_builder()
    b.scene = scene_stamp(path)
    return b.build()


def resolve_scene(net: Net, net_path: str, given: str | None) -> tuple[str, str | None]:
    """The scene file a run of ``net`` uses, and a note to show (or None).

    ``given`` (``--scene``) wins; the note then says when it is not the file the net was
    learned in, byte for byte. Without it the remembered scene is used, and refused
    (InputError, exit 2, naming the net) when the net remembers none, when the file is
    gone, or when its bytes changed since learning.
    """
    remembered = net.scene
    if given is not None:
        if remembered is not None and _sha256(given) != remembered[1]:
            return given, (f"note: {net_path} was learned in {remembered[0]} (sha256 "
                           f"{remembered[1][:12]}…); --scene {given} differs from it")
        return given, None
    if remembered is None:
        raise InputError("the net does not say which scene it was learned in: give "
                         "--scene SCENE", source=net_path)
    file, sha = _where_now(remembered[0], net_path), remembered[1]
    if not Path(file).is_file():
        raise InputError(f"the net was learned in the scene {file}, which is not there "
                         f"any more: give --scene SCENE", source=net_path)
    now = _sha256(file)
    if now != sha:
        raise InputError(f"the scene {file} changed since the net was learned in it "
                         f"(sha256 {sha[:12]}… then, {now[:12]}… now): give --scene {file} "
                         f"to run in it as it is", source=net_path)
    return file, None


def _where_now(file: str, net_path: str) -> str:
    """The remembered scene ``file``, or the file of that name beside the net when the
    remembered path is gone (a clone or a copy of a directory holding both: the checksum
    still decides whether it is the same scene)."""
    beside = Path(net_path).parent / Path(file).name
    if not Path(file).is_file() and beside.is_file():
        return str(beside)
    return file


def _sha256(path: str) -> str | None:
    """The file's sha256, or None when it cannot be read (the reader says why later)."""
    try:
        return hashlib.sha256(read_bytes_capped(path)).hexdigest()
    except InputError:
        return None
