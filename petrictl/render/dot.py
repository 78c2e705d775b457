"""Graphviz DOT text helpers shared by every DOT writer (nets, reachability graphs, trees).

>>> print(quote('say "hi"' + chr(10) + 'there'))
"say \\"hi\\"\\nthere"
"""

from __future__ import annotations

__all__ = ["quote"]


def quote(text: str) -> str:
    """``text`` as a DOT double-quoted string: backslashes, quotes and newlines escaped
    (a newline becomes DOT's ``\\n`` line break)."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
