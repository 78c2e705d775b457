"""docs/architecture.md states the layer contract that lint-imports holds (pyproject.toml)."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _contract_layers() -> list[str]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    (contract,) = [c for c in config["tool"]["importlinter"]["contracts"]
                   if c["type"] == "layers"]
    return contract["layers"]


def _doc_layers() -> list[str]:
    """The package cell of each row of the layer table, as the contract spells a layer."""
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| \d+ \| (.+?) \|", text, flags=re.MULTILINE)
    return [row.replace("`", "").replace("\\|", "|") for row in rows]


def test_the_page_lists_the_contracts_layers_in_order() -> None:
    assert _doc_layers() == _contract_layers()


def test_ci_runs_the_layer_check_after_ruff() -> None:
    lines = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    ruff = next(i for i, ln in enumerate(lines) if "ruff check" in ln)
    lint = next(i for i, ln in enumerate(lines) if ln.startswith("lint-imports"))
    tests = next(i for i, ln in enumerate(lines) if "pytest" in ln and not ln.startswith("#"))
    assert ruff < lint < tests
