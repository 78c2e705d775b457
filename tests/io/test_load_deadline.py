"""Loading a net honours a deadline: ``--timeout`` holds while a big file is read."""

from __future__ import annotations

import subprocess
import sys
import tarfile
import time
from pathlib import Path

import pytest

import petrictl.deadline as deadline_mod
from petrictl.analysis.mcc import open_instance
from petrictl.errors import BudgetExceeded, FormatError
from petrictl.io.pnml import parse_pnml

DATA = Path(__file__).resolve().parents[1] / "data"
MID = DATA / "mcc" / "MultiCrashLeafsetExtension-PT-S32C02.tgz"  # 10 MB of PNML


class _Clock:
    """A fake monotonic clock that advances one second per reading."""

    def __init__(self) -> None:
        self.now = 0.0

    def monotonic(self) -> float:
        self.now += 1.0
        return self.now


def test_a_deadline_already_past_stops_the_load_with_exit_3_meaning() -> None:
    with pytest.raises(BudgetExceeded, match="the budget ran out while loading") as info:
        open_instance(MID, deadline=time.monotonic())
    assert str(MID) in str(info.value)
    assert info.value.exit_code == 3


def test_every_deadline_check_of_a_load_ends_it_cleanly(monkeypatch) -> None:
    """With a clock that ticks per check, a deadline after k checks stops the load at the
    k-th check, for every phase (archive, XML chunks, nodes, arcs, build); a deadline after
    all of them lets the load finish with the same net as without one."""
    plain = parse_pnml((DATA / "Kanban-PT-02000.pnml").read_bytes(), "k.pnml")
    data = (DATA / "Kanban-PT-02000.pnml").read_bytes() * 1  # small: few checks
    clock = _Clock()
    monkeypatch.setattr(deadline_mod, "time", clock)
    parse_pnml(data, "k.pnml", deadline=1e9)
    checks = int(clock.now)
    assert checks >= 4  # prescan, parse, reader, build
    for k in range(1, checks + 1):
        clock.now = 0.0
        with pytest.raises(BudgetExceeded, match=r"while loading k\.pnml"):
            parse_pnml(data, "k.pnml", deadline=float(k))
    clock.now = 0.0
    assert parse_pnml(data, "k.pnml", deadline=checks + 1.0).same_as(plain)


@pytest.mark.slow  # reads a mid-size contest archive many times: the full suite runs it
def test_the_deadline_is_checked_inside_a_mid_size_archive(monkeypatch) -> None:
    clock = _Clock()
    monkeypatch.setattr(deadline_mod, "time", clock)
    open_instance(MID, deadline=1e9)
    checks = int(clock.now)
    assert checks > 20  # 1 MiB reads, XML chunks, every 2,048 nodes and arcs
    for k in (1, 3, checks // 3, checks // 2, checks - 1):
        clock.now = 0.0
        with pytest.raises(BudgetExceeded, match="while loading"):
            open_instance(MID, deadline=float(k))


@pytest.fixture(scope="module")
def mid_pnml(tmp_path_factory) -> Path:
    """The mid-size model as a plain .pnml file (about 1 s or more to load)."""
    with tarfile.open(MID) as tar:
        member = next(m for m in tar.getmembers() if m.name.endswith("model.pnml"))
        data = tar.extractfile(member).read()
    path = tmp_path_factory.mktemp("mid") / "model.pnml"
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("command", ["mcc", "query", "reach", "bound", "live", "check"])
def test_commands_with_timeout_stop_while_loading_with_one_line(command, mid_pnml) -> None:
    """A --timeout far shorter than the load (0.05 s against a second or more) ends in
    the load: exit 3 and one line naming the file."""
    target = str(MID) if command == "mcc" else str(mid_pnml)
    extra = {"mcc": ["--examination", "StateSpace"], "query": ["EF deadlock"]}.get(command, [])
    p = subprocess.run([sys.executable, "-m", "petrictl", command, target, *extra,
                        "--timeout", "0.05"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 3, p.stderr
    (line,) = p.stderr.strip().splitlines()
    assert line.startswith(f"petrictl: error: the budget ran out while loading {target}")


def test_a_coloured_element_outside_toolspecific_is_refused_beside_one_inside() -> None:
    ns = "http://www.pnml.org/version-2009/grammar/pnml"
    pt = "http://www.pnml.org/version-2009/grammar/ptnet"

    def doc(body: str) -> bytes:
        return (f'<pnml xmlns="{ns}"><net id="n" type="{pt}"><page id="g">{body}'
                f'</page></net></pnml>').encode()

    inside = '<place id="a"><toolspecific tool="x" version="1"><structure/></toolspecific></place>'
    assert parse_pnml(doc(inside)).n_places == 1
    with pytest.raises(FormatError, match="structured"):
        parse_pnml(doc(inside + '<place id="b"><structure/></place>'))
