"""JSON for petrictl's data: NumPy scalars and arrays, tuples, sets and paths as plain JSON.

One fallback for :func:`json.dumps`, used by the commands' ``--json`` output and by the
run logs, so both write the same values the same way; and one reader of JSON-lines files
(run logs, a campaign's episodes), so a bad line is reported the same way everywhere.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import PurePath
from typing import Any

import numpy as np

from petrictl.errors import FormatError
from petrictl.fsutil import read_bytes_capped

__all__ = ["json_default", "json_lines"]


def json_lines(path: str | os.PathLike[str], what: str) -> Iterator[tuple[int, dict[str, Any]]]:
    """``(line number, object)`` for each non-blank line of a JSON-lines file.

    A line that is not JSON, or not a JSON object, is a FormatError naming the file and
    the line (``what`` names the object: "an event", "an episode").
    """
    text = read_bytes_capped(path).decode("utf-8", errors="replace")
    for n, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as exc:
            raise FormatError(f"not JSON: {exc.msg}", source=str(path), line=n) from None
        if not isinstance(obj, dict):
            raise FormatError(f"{what} must be a JSON object", source=str(path), line=n)
        yield n, obj


def json_default(obj: Any) -> Any:
    """The ``default=`` of :func:`json.dumps`: plain values for what JSON lacks.

    >>> import json
    >>> json.dumps({"n": np.int64(3), "m": np.array([1, 2]), "t": (1, 2)}, default=json_default)
    '{"n": 3, "m": [1, 2], "t": [1, 2]}'
    """
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, set | frozenset):
        return sorted(obj, key=str)
    if isinstance(obj, tuple):
        return list(obj)
    if isinstance(obj, PurePath):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
