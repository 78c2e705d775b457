"""docs/tutorial.md can be followed as written: its files are shipped, its commands run.

The fast test holds every YAML file the page shows equal to its copy in docs/tutorial/; the
slow one runs every ``$`` command of the page in order (in a temporary directory standing
for ``/tmp/tower``) and compares what each prints with the page, timings aside. The exit
code follows from the verdict shown: 0 for "goal reached", 1 for "needs help".
"""

from __future__ import annotations

import re
import shlex
import subprocess
from pathlib import Path

import pytest
from click.testing import CliRunner

from petrictl.cli.main import cli

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "tutorial.md"
FILES = ROOT / "docs" / "tutorial"
TOWER = "/tmp/tower"


def shown_files() -> dict[str, str]:
    """``{path under /tmp/tower: text}`` of every YAML block headed by its path."""
    doc = DOC.read_text(encoding="utf-8")
    return {m.group(1): m.group(2) for m in
            re.finditer(r"```yaml\n# /tmp/tower/(\S+)\n(.*?)```", doc, flags=re.S)}


#: Where the tower task ends: section 7 (blocks4, disturbances) is run by test_blocks4.py.
TOWER_END = "## 7."


def commands(doc: str | None = None) -> list[tuple[str, list[str]]]:
    """Every ``$ command`` of the tower task's console blocks, in order, with what it shows
    (a command continued with a trailing backslash is joined into one line)."""
    doc = DOC.read_text(encoding="utf-8") if doc is None else doc
    doc = doc.split(TOWER_END, 1)[0]
    out = []
    for block in re.findall(r"```console\n(.*?)```", doc, flags=re.S):
        for chunk in re.split(r"^\$ ", block, flags=re.M)[1:]:
            chunk = re.sub(r"[ \t]*\\\n\s*", " ", chunk)
            command, _, shown = chunk.partition("\n")
            out.append((command, shown.splitlines()))
    return out


def test_continued_commands_are_joined() -> None:
    doc = "```console\n$ petrictl run a \\\n    --scene b\nshown\n```\n"
    assert commands(doc) == [("petrictl run a --scene b", ["shown"])]


def _normal(lines: list[str], tmp: Path) -> list[str]:
    """Without the seconds (they vary), the test's directory written as /tmp/tower."""
    lines = [x.replace(str(tmp), TOWER) for x in lines]
    return [re.sub(r"\d+\.\d s(\)?)$", r"N s\1", x) for x in lines]


def test_every_file_shown_is_shipped() -> None:
    files = shown_files()
    assert {"scene.yaml", "demos/build.yaml", "knock.yaml", "turned.yaml",
            "demos/fix-yellow.yaml"} <= set(files)
    for name, text in files.items():
        assert (FILES / name).read_text(encoding="utf-8") == text, name
    shipped = {str(p.relative_to(FILES)) for p in FILES.rglob("*") if p.is_file()}
    assert shipped == set(files)


def test_the_page_starts_by_making_the_directory() -> None:
    first = [c for c, _ in commands()][:2]
    assert first == [f"mkdir -p {TOWER}", f"cp -r docs/tutorial/. {TOWER}/"]


@pytest.mark.slow  # the simulator: records, learns and runs the robot seven times
def test_the_tutorial_runs_as_written(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    tower = tmp_path / "tower"
    for command, shown in commands():
        args = [a.replace(TOWER, str(tower)) for a in shlex.split(command)]
        if args[0] != "petrictl":  # the shell steps: mkdir, cp
            subprocess.run(args, check=True, timeout=60, cwd=ROOT)
            continue
        result = CliRunner().invoke(cli, args[1:])
        verdicts = [x for x in shown if x.startswith("verdict: ")]
        code = 1 if verdicts and not verdicts[-1].startswith("verdict: goal reached") else 0
        assert result.exit_code == code, (command, result.output)
        assert "Traceback" not in result.output
        if shown:
            assert _normal(result.output.splitlines(), tower) == _normal(shown, tower), command
    assert (tower / "net2.yaml.lessons" / "lesson-1" / "meta.json").is_file()
