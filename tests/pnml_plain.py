"""A plain PNML reader for the tests (P/T nets only), independent of petrictl.io.pnml.

It lets the analysis tests run on the Model Checking Contest nets whether or not the
project's own PNML reader is there, and gives an independent cross-check when it is.
"""

from __future__ import annotations

import re
from pathlib import Path

import defusedxml.ElementTree as ET

from petrictl.net import Net, NetBuilder

MODELS = Path(__file__).resolve().parent / "data"


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def read_plain_pnml(path: str | Path, *, set_tokens: dict[int, int] | None = None) -> Net:
    """Read places, transitions, arcs and the initial marking of a PNML P/T net.

    ``set_tokens`` maps an initial token count to a replacement (Kanban-PT-02000 with
    ``{2000: N}`` is Kanban-PT-0000N).
    """
    root = ET.parse(str(path)).getroot()
    b = NetBuilder(Path(path).stem)
    arcs = []
    for el in root.iter():
        tag = _local(el.tag)
        if tag == "place":
            tokens = 0
            for sub in el:
                if _local(sub.tag) == "initialMarking":
                    text = "".join(t.text or "" for t in sub.iter() if _local(t.tag) == "text")
                    tokens = int(re.sub(r"\s", "", text) or 0)
            if set_tokens and tokens in set_tokens:
                tokens = set_tokens[tokens]
            b.add_place(el.get("id"), tokens=tokens)
        elif tag == "transition":
            b.add_transition(el.get("id"))
        elif tag == "arc":
            weight = 1
            for sub in el:
                if _local(sub.tag) == "inscription":
                    text = "".join(t.text or "" for t in sub.iter() if _local(t.tag) == "text")
                    weight = int(text.strip() or 1)
            arcs.append((el.get("source"), el.get("target"), weight))
    for s, t, w in arcs:
        b.add_arc(s, t, w)
    return b.build(source=str(path))


def kanban(n: int) -> Net:
    """Kanban-PT-0000N from the contest's Kanban-PT-02000 file."""
    return read_plain_pnml(MODELS / "Kanban-PT-02000.pnml", set_tokens={2000: n})


def fms2() -> Net:
    """FMS with N=2."""
    return read_plain_pnml(MODELS / "fms-2.pnml")
