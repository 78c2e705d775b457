"""The net history: crash-safe records, reconciliation with the net file, undo."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from learn_fakes import BLOCKS_NET

import petrictl.learn.history as H
from petrictl.errors import InputError
from petrictl.learn.history import commit, content_hash, history_paths, read_history, undo


class Crash(Exception):
    """Stands for a SIGKILL at one of the write steps."""


def fresh(tmp_path: Path) -> Path:
    path = tmp_path / "net.yaml"
    shutil.copy(BLOCKS_NET, path)
    return path


def version(k: int) -> bytes:
    return BLOCKS_NET.read_bytes() + f"# version {k}\n".encode()


def test_commit_then_undo_restores_the_bytes(tmp_path):
    path = fresh(tmp_path)
    old = path.read_bytes()
    rec = commit(path, version(1), {"failed": "t3", "added_places": ["p10"],
                                    "added_transitions": ["t4", "t5"]})
    assert path.read_bytes() == version(1)
    assert rec["before"] == content_hash(old) and rec["after"] == content_hash(version(1))
    _, store = history_paths(path)
    assert (store / f"{content_hash(old)}.yaml").read_bytes() == old
    assert (store / f"{content_hash(version(1))}.yaml").read_bytes() == version(1)
    hist = read_history(path)
    assert [r["seq"] for r in hist.entries] == [1] and not hist.interrupted
    assert [r["seq"] for r in hist.stack()] == [1]
    u = undo(path)
    assert u["op"] == "undo" and u["undoes"] == 1 and path.read_bytes() == old
    hist = read_history(path)
    assert [r["op"] for r in hist.entries] == ["extend", "undo"] and hist.stack() == []
    with pytest.raises(InputError, match="nothing to undo"):
        undo(path)


def test_temporaries_of_a_killed_writer_are_removed_by_the_next_change(tmp_path):
    """A SIGKILL inside an atomic write leaves ``.net.yaml.XXXXXXXX.tmp``: the next commit or
    undo removes ours (that exact naming, beside the net and in its store), nothing else."""
    path = fresh(tmp_path)
    _, store = history_paths(path)
    store.mkdir()
    stale = [tmp_path / ".net.yaml.k3x_9qz1.tmp", store / f".{'a' * 64}.yaml.b7c2d9e0.tmp"]
    kept = [tmp_path / ".net.yaml.mine.tmp", tmp_path / ".other.yaml.k3x_9qz1.tmp",
            tmp_path / "net.yaml.k3x_9qz1.tmp", store / "notes.tmp"]
    for f in stale + kept:
        f.write_bytes(b"half a net")
    commit(path, version(1), {})
    assert [f for f in stale if f.exists()] == []
    assert all(f.exists() for f in kept)
    stale[0].write_bytes(b"half a net")
    undo(path)
    assert not stale[0].exists() and all(f.exists() for f in kept)


def test_two_extensions_undo_in_reverse_order(tmp_path):
    path = fresh(tmp_path)
    old = path.read_bytes()
    commit(path, version(1), {})
    commit(path, version(2), {})
    undo(path)
    assert path.read_bytes() == version(1)
    undo(path)
    assert path.read_bytes() == old
    commit(path, version(3), {})
    assert [r["seq"] for r in read_history(path).stack()] == [5]


def test_torn_last_line_is_ignored_and_the_next_append_is_clean(tmp_path):
    path = fresh(tmp_path)
    commit(path, version(1), {})
    jsonl, _ = history_paths(path)
    with jsonl.open("ab") as fh:
        fh.write(b'{"v": 1, "op": "extend", "bef')  # a crash in the middle of an append
    hist = read_history(path)
    assert hist.torn == 1 and [r["seq"] for r in hist.entries] == [1]
    commit(path, version(2), {})
    hist = read_history(path)
    assert hist.torn == 1 and [r["seq"] for r in hist.entries] == [1, 2]
    for line in jsonl.read_bytes().split(b"\n")[2:]:
        assert not line or json.loads(line)["seq"] == 2


def test_a_record_with_a_wrong_checksum_is_skipped(tmp_path):
    path = fresh(tmp_path)
    commit(path, version(1), {"failed": "t3"})
    jsonl, _ = history_paths(path)
    rec = json.loads(jsonl.read_text())
    rec["failed"] = "t1"  # changed without updating its sum
    jsonl.write_text(json.dumps(rec) + "\n")
    hist = read_history(path)
    assert hist.torn == 1 and hist.entries == []


def test_crash_after_the_append_leaves_an_interrupted_record(tmp_path, monkeypatch):
    path = fresh(tmp_path)
    old = path.read_bytes()

    real = H.atomic_write

    def boom(target, data):
        if Path(target) == path:  # the copies are stored, the record appended, then: kill
            raise Crash
        real(target, data)

    monkeypatch.setattr(H, "atomic_write", boom)
    with pytest.raises(Crash):
        commit(path, version(1), {})
    monkeypatch.undo()
    assert path.read_bytes() == old
    hist = read_history(path)
    assert hist.entries == [] and [r["seq"] for r in hist.interrupted] == [1]
    assert not hist.drift
    with pytest.raises(InputError, match="nothing to undo"):
        undo(path)
    commit(path, version(1), {})
    hist = read_history(path)
    assert [r["seq"] for r in hist.entries] == [2] and [r["seq"] for r in hist.interrupted] == [1]
    undo(path)
    assert path.read_bytes() == old


def test_net_edited_outside_petrictl_is_drift_and_undo_refuses(tmp_path):
    path = fresh(tmp_path)
    commit(path, version(1), {})
    path.write_bytes(version(9))
    hist = read_history(path)
    assert hist.drift and hist.entries == []
    with pytest.raises(InputError, match="changed since its last recorded extension"):
        undo(path)


def test_missing_or_damaged_copy_refuses_undo(tmp_path):
    path = fresh(tmp_path)
    old = path.read_bytes()
    commit(path, version(1), {})
    _, store = history_paths(path)
    copy = store / f"{content_hash(old)}.yaml"
    copy.write_bytes(b"garbage")
    with pytest.raises(InputError, match="damaged"):
        undo(path)
    copy.unlink()
    with pytest.raises(InputError, match="missing"):
        undo(path)
    assert path.read_bytes() == version(1)


def test_new_output_file_records_the_base_as_before(tmp_path):
    out = tmp_path / "new.yaml"
    base = BLOCKS_NET.read_bytes()
    commit(out, version(1), {}, before_data=base)
    undo(out)
    assert out.read_bytes() == base


# ----- property: random operations with crashes at random steps, against a model -----------
STEPS = ("store", "append", "replace")


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["extend", "undo"]),
                          st.sampled_from([None, *STEPS])), min_size=1, max_size=12))
def test_history_always_agrees_with_the_net(tmp_path_factory, ops):
    path = fresh(tmp_path_factory.mktemp("h"))
    model = [path.read_bytes()]  # the stack of versions: model[-1] is the net's content
    counter = [0]
    real_store, real_append, real_write = H._store, H._append, H.atomic_write
    for op, crash_at in ops:
        def guard(step, real, crash_at=crash_at):
            def f(*a, **k):
                if step == crash_at and (step != "replace" or Path(a[0]) == path):
                    raise Crash
                return real(*a, **k)
            return f
        H._store = guard("store", real_store)
        H._append = guard("append", real_append)
        H.atomic_write = guard("replace", real_write)
        try:
            if op == "extend":
                counter[0] += 1
                data = version(counter[0])
                try:
                    commit(path, data, {})
                    model.append(data)
                except Crash:
                    pass
            else:
                try:
                    undo(path)
                    model.pop()
                except Crash:
                    pass
                except InputError:
                    assert len(model) == 1  # nothing to undo exactly when the model says so
        finally:
            H._store, H._append, H.atomic_write = real_store, real_append, real_write
        assert path.read_bytes() == model[-1]
        hist = read_history(path)
        assert not hist.drift
        assert len(hist.stack()) == len(model) - 1
        if hist.entries:
            assert hist.entries[-1]["after"] == content_hash(model[-1])
