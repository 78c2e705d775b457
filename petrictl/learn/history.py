"""The history of a learned net: every extension and undo, crash-safe, so nothing is lost.

Beside a net file ``NET`` live

* ``NET.history.jsonl`` — one JSON record per line: what was done (``extend``, ``learn``
  — a net learned anew over the file — or ``undo``),
  the content hashes (SHA-256) of the net file ``before`` and ``after``, what was added,
  from which recording, the check's result, the time. Each record carries ``sum``, the
  SHA-256 of its own canonical JSON, so a torn or corrupted line (a crash during the
  append) is detected and ignored;
* ``NET.history/`` — a copy of every net version the records name, stored by hash
  (``<sha256>.yaml``), so any version can be restored byte for byte.

The write order makes a SIGKILL at any moment harmless::

    1. copy the old and the new net text into NET.history/   (atomic files, by hash)
    2. append the record (one write, fsync)                   ("pending" until step 3)
    3. replace NET atomically (temporary file, fsync, rename)

A writer killed inside step 1 or 3 can leave its temporary file (``.NET.XXXXXXXX.tmp``);
the next change of the net removes such files while it holds the lock.

Reading reconciles: the records that are in effect are found by walking back from the
hash of the net file as it is (a record is in effect when its ``after`` is the current
hash, then the one whose ``after`` is that record's ``before``, and so on). A record
appended just before a crash, whose net replacement never happened, is thereby not in
effect (it is reported as *interrupted*), and the history always agrees with the net file.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import fcntl
import hashlib
import json
import os
import re
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from petrictl.errors import InputError
from petrictl.fsutil import append_durably, atomic_write, read_bytes_capped
from petrictl.io import write_net
from petrictl.io.yamlio import dump_yaml

__all__ = [
    "History",
    "commit",
    "content_hash",
    "history_paths",
    "net_bytes",
    "read_history",
    "undo",
]

RECORD_VERSION = 1
#: What a record can say: an extension, a relearned net written over the file, an undo.
OPS = ("extend", "learn", "undo")
#: Seconds to wait for another petrictl process that holds the history lock.
LOCK_WAIT_S = 10.0
#: Test hook: seconds to pause between the write steps, so crash tests can aim at them.
_PAUSE_ENV = "PETRICTL_HISTORY_PAUSE"


def history_paths(net_path: str | os.PathLike[str]) -> tuple[Path, Path]:
    """``(NET.history.jsonl, NET.history/)`` for a net file."""
    p = Path(net_path)
    return p.with_name(p.name + ".history.jsonl"), p.with_name(p.name + ".history")


def content_hash(data: bytes) -> str:
    """The SHA-256 hex digest that names a net version."""
    return hashlib.sha256(data).hexdigest()


def net_bytes(net: Any, suffix: str) -> bytes:
    """The file content of ``net`` in the format of ``suffix`` (``.yaml`` or ``.pnml``)."""
    if suffix.lower() in (".yaml", ".yml"):
        return dump_yaml(net).encode("utf-8")
    with tempfile.TemporaryDirectory(prefix="petrictl-") as tmp:
        path = Path(tmp) / f"net{suffix}"
        write_net(net, path)
        return path.read_bytes()


def _pause() -> None:
    raw = os.environ.get(_PAUSE_ENV)
    if raw:
        with contextlib.suppress(ValueError):
            time.sleep(min(float(raw), 5.0))


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _canonical(record: Mapping[str, Any]) -> bytes:
    body = {k: v for k, v in record.items() if k != "sum"}
    return json.dumps(body, sort_keys=True, separators=(",", ":"),
                      ensure_ascii=False).encode("utf-8")


def _seal(record: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(record)
    out["sum"] = hashlib.sha256(_canonical(out)).hexdigest()
    return out


def _valid(record: Any) -> bool:
    return (isinstance(record, dict) and isinstance(record.get("sum"), str)
            and hashlib.sha256(_canonical(record)).hexdigest() == record["sum"]
            and record.get("op") in OPS
            and isinstance(record.get("after"), str) and isinstance(record.get("before"), str))


def _read_records(path: Path) -> tuple[list[dict[str, Any]], int, bool]:
    """Valid records, the number of torn/corrupt lines skipped, and whether the file ends
    without a newline (the next append must start a new line)."""
    if not path.exists():
        return [], 0, False
    raw = read_bytes_capped(path)
    records: list[dict[str, Any]] = []
    bad = 0
    for line in raw.split(b"\n"):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError):
            bad += 1
            continue
        if _valid(rec):
            records.append(rec)
        else:
            bad += 1
    return records, bad, bool(raw) and not raw.endswith(b"\n")


def _append(path: Path, record: Mapping[str, Any], needs_newline: bool) -> None:
    """Append one sealed record with a single write, then fsync (and the directory when new)."""
    line = json.dumps(record, ensure_ascii=False, separators=(",", ":")) + "\n"
    append_durably(path, (("\n" if needs_newline else "") + line).encode("utf-8"))


def _store(store: Path, data: bytes, suffix: str) -> Path:
    """Keep a copy of ``data`` under ``store`` by its hash (atomic; kept if already there)."""
    store.mkdir(parents=True, exist_ok=True)
    target = store / f"{content_hash(data)}{suffix}"
    if target.exists():
        with contextlib.suppress(OSError):
            if content_hash(target.read_bytes()) == content_hash(data):
                return target
    atomic_write(target, data)
    return target


#: The temporary files of :func:`petrictl.fsutil.atomic_writer`: ``.NAME.XXXXXXXX.tmp``
#: (``tempfile.mkstemp``'s eight random characters between the name and ``.tmp``).
_TMP_PATTERN = r"\.{name}\.[A-Za-z0-9_]{{8}}\.tmp"


def _sweep_temporaries(path: Path, store: Path) -> list[Path]:
    """Remove the temporary files a killed writer left beside the net and in its store.

    A SIGKILL between ``mkstemp`` and the rename of an atomic write leaves
    ``.NET.XXXXXXXX.tmp`` beside the net (or ``.<hash>.yaml.XXXXXXXX.tmp`` in
    ``NET.history/``). Only files of exactly that naming are removed, and only while the
    history lock is held, so no live writer of ours owns them. Returns what was removed.
    """
    removed: list[Path] = []
    beside = re.compile(_TMP_PATTERN.format(name=re.escape(path.name)))
    inside = re.compile(_TMP_PATTERN.format(name=r"[0-9a-f]{64}" + re.escape(path.suffix)))
    for directory, pattern in ((path.parent, beside), (store, inside)):
        with contextlib.suppress(OSError):
            for entry in directory.iterdir():
                if pattern.fullmatch(entry.name) and entry.is_file():
                    with contextlib.suppress(OSError):
                        entry.unlink()
                        removed.append(entry)
    return removed


@contextlib.contextmanager
def _locked(store: Path):
    """An exclusive lock on the history (``NET.history/.lock``), waited for at most
    :data:`LOCK_WAIT_S`, so two petrictl processes never interleave their writes."""
    store.mkdir(parents=True, exist_ok=True)
    lock_path = store / ".lock"
    fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        deadline = time.monotonic() + LOCK_WAIT_S
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise InputError("another petrictl process is changing this net's history",
                                     source=str(store)) from None
                time.sleep(0.05)
        yield
    finally:
        os.close(fd)


# ----- reading -------------------------------------------------------------------------
@dataclass
class History:
    """The history of one net file, reconciled with the file's current content.

    ``entries`` are the records in effect, oldest first; ``interrupted`` the records whose
    change never reached the net file (a crash between the append and the rename);
    ``torn`` counts unreadable lines; ``drift`` is True when the net file matches no
    record (it was edited outside petrictl after the last recorded change).
    """

    net_path: Path
    current: str | None
    entries: list[dict[str, Any]] = field(default_factory=list)
    interrupted: list[dict[str, Any]] = field(default_factory=list)
    records: list[dict[str, Any]] = field(default_factory=list)
    torn: int = 0
    drift: bool = False

    def stack(self) -> list[dict[str, Any]]:
        """The changes in effect (extensions, relearned nets) that undo would take back,
        oldest first."""
        out: list[dict[str, Any]] = []
        for rec in self.entries:
            if rec["op"] in ("extend", "learn"):
                out.append(rec)
            elif out and rec.get("undoes") == out[-1]["seq"]:
                out.pop()
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "net": str(self.net_path),
            "current": self.current,
            "entries": [_public(r) for r in self.entries],
            "interrupted": [_public(r) for r in self.interrupted],
            "undoable": [r["seq"] for r in self.stack()],
            "torn_lines": self.torn,
            "drift": self.drift,
        }


def _public(rec: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in rec.items() if k != "sum"}


def _current_hash(net_path: Path) -> str | None:
    if not net_path.exists():
        return None
    return content_hash(read_bytes_capped(net_path))


def read_history(net_path: str | os.PathLike[str]) -> History:
    """The net's history, reconciled with the net file (see the module docstring)."""
    path = Path(net_path)
    jsonl, _ = history_paths(path)
    records, torn, _ = _read_records(jsonl)
    cur = _current_hash(path)
    effective: list[dict[str, Any]] = []
    skipped: list[dict[str, Any]] = []
    h = cur
    for rec in reversed(records):
        if h is not None and rec["after"] == h:
            effective.append(rec)
            h = rec["before"]
        else:
            skipped.append(rec)
    effective.reverse()
    skipped.reverse()
    drift = bool(records) and not effective and cur != records[0]["before"]
    hist = History(net_path=path, current=cur, entries=effective, records=records, torn=torn,
                   drift=drift)
    hist.interrupted = [] if drift else skipped
    return hist


# ----- writing -------------------------------------------------------------------------
def commit(net_path: str | os.PathLike[str], new_data: bytes, record: Mapping[str, Any], *,
           before_data: bytes | None = None) -> dict[str, Any]:
    """Replace the net file with ``new_data`` and record it, in the crash-safe order.

    ``record`` holds what to remember (op ``extend`` by default, what was added, the
    recording, the check). ``before_data`` is the content the change started from when
    the file does not exist yet (``-o OUT`` of a new file: the base net's text).
    Returns the record as written.
    """
    path = Path(net_path)
    jsonl, store = history_paths(path)
    suffix = path.suffix or ".yaml"
    with _locked(store):
        _sweep_temporaries(path, store)
        old = read_bytes_capped(path) if path.exists() else before_data
        records, _, torn_end = _read_records(jsonl)
        if old is not None:
            _store(store, old, suffix)
        _store(store, new_data, suffix)
        _pause()
        rec = {"v": RECORD_VERSION, "op": "extend", **record,
               "seq": 1 + max((r.get("seq", 0) for r in records), default=0),
               "time": _now(), "net": path.name,
               "before": content_hash(old) if old is not None else content_hash(b""),
               "after": content_hash(new_data)}
        sealed = _seal(rec)
        _append(jsonl, sealed, torn_end)
        _pause()
        atomic_write(path, new_data)
    return sealed


def undo(net_path: str | os.PathLike[str]) -> dict[str, Any]:
    """Restore the net before its last change in effect (an extension, or a net learned
    over it), atomically, and record the undo.

    InputError when there is nothing to undo, when the net was changed outside petrictl
    since its last recorded change, or when the stored copy is missing or damaged.
    """
    path = Path(net_path)
    if not path.is_file():
        raise InputError("no such net file", source=str(path))
    jsonl, store = history_paths(path)
    if not jsonl.exists():
        raise InputError("nothing to undo: the net has no history", source=str(path))
    with _locked(store):
        _sweep_temporaries(path, store)
        hist = read_history(path)
        if hist.drift:
            raise InputError("the net was changed since its last recorded extension (its "
                             "content matches no history record); undo would lose those "
                             "changes", source=str(path))
        stack = hist.stack()
        if not stack:
            raise InputError("nothing to undo: no extension of this net is in effect",
                             source=str(path))
        target = stack[-1]
        suffix = path.suffix or ".yaml"
        copy = store / f"{target['before']}{suffix}"
        try:
            data = copy.read_bytes()
        except OSError:
            raise InputError(f"cannot undo extension #{target['seq']}: its copy of the "
                             f"previous net is missing", source=str(copy)) from None
        if content_hash(data) != target["before"]:
            raise InputError(f"cannot undo extension #{target['seq']}: its copy of the "
                             f"previous net is damaged", source=str(copy))
        current = path.read_bytes()
        _store(store, current, suffix)
        records, _, torn_end = _read_records(jsonl)
        _pause()
        rec = _seal({"v": RECORD_VERSION, "op": "undo", "undoes": target["seq"],
                     "seq": 1 + max((r.get("seq", 0) for r in records), default=0),
                     "time": _now(), "net": path.name, "before": content_hash(current),
                     "after": target["before"],
                     "added_places": target.get("added_places", []),
                     "added_transitions": target.get("added_transitions", [])})
        _append(jsonl, rec, torn_end)
        _pause()
        atomic_write(path, data)
    return rec
