"""Reading and writing nets, one module per format with the same verbs everywhere.

:func:`read_net` and :func:`write_net` choose the format by the file's extension:
``.yaml``/``.yml`` (native), ``.pnml`` (ISO/IEC 15909-2 P/T nets), ``.dot`` (Graphviz),
``.svg``/``.png`` (pictures; write only). A hierarchical YAML net (a transition refined
by a sub-net, :mod:`petrictl.io.hier`) reads as its flattened net; :func:`read_hier_net`
keeps the hierarchy.
"""

from __future__ import annotations

import os
from pathlib import Path

from petrictl.errors import InputError
from petrictl.io.dot import write_dot
from petrictl.io.hier import HierNet, read_hier
from petrictl.io.pnml import write_pnml
from petrictl.io.pnmlhier import read_pnml_hier
from petrictl.io.yamlio import write_yaml
from petrictl.net import Net
from petrictl.render import formats
from petrictl.render.net import draw_net

__all__ = ["READ_FORMATS", "WRITE_FORMATS", "format_of", "read_hier_net", "read_net",
           "write_net"]

READ_FORMATS = ("yaml", "pnml")
WRITE_FORMATS = ("yaml", "pnml", "dot", "svg", "png")

_EXT = {".yaml": "yaml", ".yml": "yaml", ".pnml": "pnml", ".xml": "pnml", ".dot": "dot",
        ".gv": "dot", ".svg": "svg", ".png": "png"}


def format_of(path: str | os.PathLike[str]) -> str | None:
    """The format named by the file's extension, or None."""
    return formats.format_of(path, _EXT)


def read_net(path: str | os.PathLike[str], *, deadline: float | None = None) -> Net:
    """Read a net (a hierarchical one flattened); see :func:`read_hier_net`."""
    return read_hier_net(path, deadline=deadline).flat()


def read_hier_net(path: str | os.PathLike[str], *, deadline: float | None = None) -> HierNet:
    """Read a net and its hierarchy from a ``.yaml`` or ``.pnml`` file (InputError for
    anything else); a flat net is a hierarchy of one level.

    A directory or a missing file is said to be one before its extension is judged.
    ``deadline`` (a :func:`time.monotonic` value, :mod:`petrictl.deadline`) bounds the
    reading of PNML files: past it, BudgetExceeded (exit 3).
    """
    if Path(path).is_dir():
        raise InputError("is a directory, not a net file", source=str(path))
    if not Path(path).exists():
        raise InputError("no such file", source=str(path))
    fmt = format_of(path)
    if fmt == "yaml":
        return read_hier(path)
    if fmt == "pnml":
        return read_pnml_hier(path, deadline=deadline)
    raise InputError(f"cannot read nets from {Path(path).suffix or 'files without extension'} "
                     f"(use .yaml or .pnml)", source=str(path))


def write_net(net: Net, path: str | os.PathLike[str]) -> None:
    """Write ``net`` to ``path`` in the format of its extension, atomically."""
    if Path(path).is_dir():
        raise InputError("cannot write: it is a directory", source=str(path))
    fmt = format_of(path)
    if fmt == "yaml":
        write_yaml(net, path)
    elif fmt == "pnml":
        write_pnml(net, path)
    elif fmt == "dot":
        write_dot(net, path)
    elif fmt in ("svg", "png"):
        draw_net(net, path)
    else:
        raise InputError(f"cannot write nets as {Path(path).suffix or 'files without extension'} "
                         f"(use one of .{', .'.join(WRITE_FORMATS)})", source=str(path))
