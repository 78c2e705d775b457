"""The one format-by-extension dispatcher: which format a file's extension names.

Every writer (nets, reachability graphs, trees, pictures) asks :func:`by_extension` with
its own table, so a wrong extension is refused the same way everywhere, before any work:
``petrictl: error: FILE: cannot draw pictures as .jpg (use .svg or .png)``.

>>> by_extension("out.SVG", PICTURES, what="draw pictures")
'svg'
>>> format_of("net.yml", {".yml": "yaml"}), format_of("net", {".yml": "yaml"})
('yaml', None)
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from petrictl.errors import InputError

__all__ = ["PICTURES", "by_extension", "format_of", "picture_format"]

#: The picture formats, by extension.
PICTURES = {".svg": "svg", ".png": "png"}


def format_of(path: str | os.PathLike[str], table: Mapping[str, str]) -> str | None:
    """The format ``table`` gives the (lower-cased) extension of ``path``, or None."""
    return table.get(Path(path).suffix.lower())


def by_extension(path: str | os.PathLike[str], table: Mapping[str, str], *, what: str,
                 use: str | None = None) -> str:
    """The format of ``path`` by ``table``; InputError naming the file when its extension
    is not in it: ``cannot WHAT as .ext (use USE)``, USE defaulting to the table's
    extensions."""
    fmt = format_of(path, table)
    if fmt is None:
        ext = Path(path).suffix or "a file without an extension"
        raise InputError(f"cannot {what} as {ext} (use {use or ', '.join(table)})",
                         source=str(path))
    return fmt


def picture_format(path: str | os.PathLike[str]) -> str:
    """``svg`` or ``png`` from the extension of ``path``; InputError for another."""
    return by_extension(path, PICTURES, what="draw pictures", use=".svg or .png")
