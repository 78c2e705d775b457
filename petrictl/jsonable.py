"""JSON for petrictl's data: NumPy scalars and arrays, tuples, sets and paths as plain JSON.

One fallback for :func:`json.dumps`, used by the commands' ``--json`` output and by the
run logs, so both write the same values the same way.
"""

from __future__ import annotations

from pathlib import PurePath
from typing import Any

import numpy as np

__all__ = ["json_default"]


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
