"""The run-log schema as docs/formats.md documents it, read from the doc's table.

Tests compare real logs with this, so the documented schema cannot drift from what
``petrictl run --log`` writes.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

FORMATS = Path(__file__).resolve().parent.parent / "docs" / "formats.md"
#: The keys every line has, whatever its event.
BASE_KEYS = ("v", "seq", "t", "event")
#: The keys any line may have (the video time of a filmed run).
OPTIONAL_BASE_KEYS = ("video_t",)


def documented_log_keys() -> dict[str, tuple[set[str], set[str]]]:
    """``{event: (required keys, optional keys)}`` from the "Run logs" table.

    A row's "further keys" cell lists the keys in backticks; text in parentheses explains
    them (and its backticked values are not keys); after a ``;`` come the keys that only
    some events of that kind carry.
    """
    doc = FORMATS.read_text(encoding="utf-8")
    section = doc[doc.index("## Run logs"):]
    section = section[:section.index("\n## ")] if "\n## " in section else section
    out: dict[str, tuple[set[str], set[str]]] = {}
    for line in section.splitlines():
        m = re.match(r"^\| `(\w+)` \| (.*?) \| [^|]* \|$", line)
        if not m or m.group(1) in BASE_KEYS:
            continue
        cell = re.sub(r"\([^()]*\)", "", m.group(2))
        required, _, optional = cell.partition(";")
        out[m.group(1)] = (set(re.findall(r"`(\w+)`", required)),
                           set(re.findall(r"`(\w+)`", optional)))
    return out


def undocumented(events: Iterable[Mapping[str, Any]]) -> list[str]:
    """Each way the events differ from the documented schema (empty when they follow it)."""
    schema = documented_log_keys()
    problems = []
    for e in events:
        kind = e.get("event")
        if kind not in schema:
            problems.append(f"#{e.get('seq')}: event {kind!r} is not documented")
            continue
        required, optional = schema[kind]
        keys = set(e) - set(BASE_KEYS) - set(OPTIONAL_BASE_KEYS)
        if required - keys:
            problems.append(f"#{e.get('seq')} {kind}: lacks {sorted(required - keys)}")
        extra = keys - required - optional
        if extra:
            problems.append(f"#{e.get('seq')} {kind}: undocumented {sorted(extra)}")
    return problems
