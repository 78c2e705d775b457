"""The campaign directory: its settings, its append-only episode lines, its nets.

(docs/formats.md, "Campaign directories")::

    DIR/campaign.json            the settings (``--resume`` must give the same)
    DIR/episodes.jsonl           one whole fsynced line per finished episode (append-only)
    DIR/episodes/NNNN/           perturb.yaml (replayable), run.jsonl, lessons/, net.yaml,
                                 video.mp4 (with ``record``), run.mcap (``log_format``)
    DIR/rounds/rN.yaml           the net round N ran
    DIR/net.yaml                 the final net, its merges in net.yaml.history.jsonl
    DIR/summary.json             the campaign's facts, per-round curve, per-fault outcomes
    DIR/curve.png|svg, faults.png|svg, modes.png|svg, lessons.png|svg

A finished episode's line is appended with :func:`petrictl.fsutil.append_durably` (the
helper the learned net's history appends with), so it is never lost; a torn last line (a
crash mid-append) is cut off when the directory is reopened.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from petrictl.errors import InputError
from petrictl.fsutil import append_durably, atomic_write, fsync_dir
from petrictl.io import write_net
from petrictl.learn.history import commit, history_paths, net_bytes
from petrictl.net import Net

__all__ = ["CampaignDir"]


class CampaignDir:
    """A campaign directory at ``path`` (nothing is created until :meth:`open`)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.episodes_file = self.path / "episodes.jsonl"
        self.settings_file = self.path / "campaign.json"

    def open(self, settings: Mapping[str, Any], *, resume: bool) -> list[dict[str, Any]]:
        """Make (or, with ``resume``, reopen) the directory; the lines already finished.

        InputError: a campaign is there already and ``resume`` is not given, the
        directory cannot be made, or ``resume`` with other ``settings`` than the
        campaign's."""
        if self.settings_file.is_file() and not resume:
            raise InputError("the directory holds a campaign already: --resume continues "
                             "it, or give another -o", source=str(self.path))
        try:
            (self.path / "rounds").mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"cannot create the directory: {exc.strerror or exc}",
                             source=str(self.path)) from None
        if self.settings_file.is_file():
            old = json.loads(self.settings_file.read_text(encoding="utf-8"))
            changed = sorted(k for k, v in settings.items() if old.get(k) != v)
            if changed:
                raise InputError(f"--resume with other settings than the campaign's "
                                 f"({', '.join(changed)})", source=str(self.settings_file))
        else:
            atomic_write(self.settings_file, json.dumps(dict(settings), indent=2) + "\n")
        return self.lines()

    def lines(self) -> list[dict[str, Any]]:
        """The whole lines of ``episodes.jsonl``; a torn last line (a crash mid-write) is
        cut off the file, so appending goes on after the last whole line."""
        path = self.episodes_file
        if not path.is_file():
            return []
        data = path.read_bytes()
        keep = data[:data.rfind(b"\n") + 1]
        if len(keep) != len(data):
            with open(path, "r+b") as f:
                f.truncate(len(keep))
                os.fsync(f.fileno())
        out = []
        for line in keep.decode("utf-8").splitlines():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue  # a line cut by a crash and then overwritten cannot be trusted
        return out

    def append(self, line: Mapping[str, Any]) -> None:
        """Append one episode's whole line, fsynced: a finished episode is never lost."""
        append_durably(self.episodes_file,
                       (json.dumps(dict(line), sort_keys=True) + "\n").encode("utf-8"))

    def episode_dir(self, index: int) -> tuple[str, Path]:
        """``(relative path, directory)`` of the ``index``-th episode, made."""
        rel = f"episodes/{index:04d}"
        (self.path / rel).mkdir(parents=True, exist_ok=True)
        return rel, self.path / rel

    def write_round_net(self, rnd: int, net: Net) -> None:
        """``rounds/rN.yaml``: the net round ``rnd`` runs."""
        write_net(net, self.path / "rounds" / f"r{rnd}.yaml")

    def write_final(self, base_file: str, base: Net,
                    nets: Sequence[tuple[Net, Mapping[str, Any]]]) -> None:
        """``net.yaml``: the base net, then each merge committed with its history record."""
        fsync_dir(self.path)
        path = self.path / "net.yaml"
        jsonl, store = history_paths(path)
        for p in (path, jsonl):
            p.unlink(missing_ok=True)
        shutil.rmtree(store, ignore_errors=True)
        write_net(base, path)
        for net, record in nets:
            commit(path, net_bytes(net, ".yaml"), {
                "source": f"campaign round {record['round']}, episode {record['episode']}",
                "detail": record["detail"], "base": base_file})

    def write_summary(self, summary: Mapping[str, Any]) -> None:
        """``summary.json``, atomically."""
        atomic_write(self.path / "summary.json",
                     json.dumps(summary, indent=2, sort_keys=True) + "\n")
