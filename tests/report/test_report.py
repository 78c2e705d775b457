"""``petrictl report`` and the viewer's data, without a browser (test_report_browser.py opens
the pages in Chromium): what each step shows, determinism, size, bad logs, campaigns, and
the live viewer's event stream read with plain HTTP."""

from __future__ import annotations

import json
import re
import threading
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import BLOCKS3_YAML, blocks3
from fakeworld import FakeLearner, FakeWorld
from report_runs import thirty_action_log, vib_log

from petrictl.cli.main import cli
from petrictl.demo import CASES, CaseResult, DemoReport
from petrictl.report import write_run_report
from petrictl.report.campaign import curve, read_campaign, write_demo_reports
from petrictl.report.live import LiveViewer
from petrictl.report.model import load_run
from petrictl.run import session
from petrictl.run.log import read_runlog
from petrictl.scenario.video import VideoWriter


def invoke(*args: str):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def payload_of(page: Path) -> dict:
    """The JSON the page's script reads."""
    text = page.read_text(encoding="utf-8")
    m = re.search(r'<script type="application/json" id="petrictl-run">(.*?)</script>', text, re.S)
    assert m, "the page carries its data"
    return json.loads(m.group(1).replace("<\\/", "</"))


@pytest.fixture(scope="module")
def vib(tmp_path_factory) -> Path:
    return vib_log(tmp_path_factory.mktemp("vib") / "vib.jsonl")


def test_steps_show_what_the_log_says(vib):
    view = load_run(vib)
    events, steps = view.events, view.steps
    assert len(steps) == len(events) and view.complete
    last_marking = None
    for e, s in zip(events, steps, strict=True):
        if e["event"] == "observation":
            last_marking = e["marking"]
        if last_marking is not None or e["event"] == "observation":
            assert s["marking"] == last_marking, e["seq"]
        assert s["fired"] == (e["transition"] if e["event"] == "action" else None)
    plans = [s["tree"] for e, s in zip(events, steps, strict=True) if e["event"] == "plan"]
    assert plans == [0]  # VI-B: planned once; after the lesson the world is at the goal
    lesson = next(s for e, s in zip(events, steps, strict=True) if e["event"] == "learned")
    learned = next(e for e in events if e["event"] == "learned")
    assert lesson["lesson"]["places"] == learned["added_places"] == ["p10"]
    assert lesson["net"] == 1 and len(view.nets) == 2
    assert view.nets[1].n_places == view.nets[0].n_places + 1
    unknown = next(s for e, s in zip(events, steps, strict=True)
                   if e["event"] == "observation" and e["marking"] is None)
    assert unknown["marking"] is None and unknown["unknown"] == ["green"]


def test_report_is_self_contained_deterministic_and_small(vib, tmp_path):
    a, b = tmp_path / "a.html", tmp_path / "b.html"
    result = invoke("report", str(vib), "-o", str(a))
    assert result.exit_code == 0, result.output
    assert invoke("report", str(vib), "-o", str(b)).exit_code == 0
    assert a.read_bytes() == b.read_bytes()
    text = a.read_text(encoding="utf-8")
    assert a.stat().st_size < 2 * 1024 * 1024
    assert not re.search(r'(src|href)="(https?:)?//', text), "nothing loaded from a network"
    data = payload_of(a)
    assert len(data["events"]) == len(read_runlog(vib))
    assert 'id="place-p10"' in data["nets"][1] and 'id="place-p10"' not in data["nets"][0]
    assert 'class="transition kind-recovery"' in data["nets"][1]
    assert all("net_data" not in e for e in data["events"])
    assert len(data["tree_of"]) == 1 and data["trees"][data["tree_of"][0]].startswith("<svg")


def test_thirty_action_run_report_is_under_2_mb(tmp_path):
    log = thirty_action_log(tmp_path / "thirty.jsonl")
    done = write_run_report(log, tmp_path / "thirty.html")
    events = read_runlog(log)
    assert len(events[-1]["actions"]) == 30 and done.events == len(events)
    assert done.size < 2 * 1024 * 1024
    data = payload_of(tmp_path / "thirty.html")
    assert len(data["tree_of"]) == 31 and len(data["trees"]) < 31  # equal trees kept once


def test_default_output_is_beside_the_log(vib, tmp_path):
    log = tmp_path / "run.jsonl"
    log.write_bytes(vib.read_bytes())
    assert invoke("report", str(log)).exit_code == 0
    assert (tmp_path / "run.html").is_file()


@pytest.mark.parametrize("damage, message", [
    (lambda lines: lines[:-1], "truncated"),
    (lambda lines: lines[1:], "not a run log"),
    (lambda lines: [], "empty file"),
    (lambda lines: [*lines[:3], lines[3][:20]], "not JSON"),
    (lambda lines: ['{"petrictl": 1, "places": {}}'], "missing"),
])
def test_bad_logs_one_line_exit_2(vib, tmp_path, damage, message):
    bad = tmp_path / "bad.jsonl"
    bad.write_text("".join(line + "\n" for line in damage(vib.read_text().splitlines())))
    result = invoke("report", str(bad), "-o", str(tmp_path / "out.html"))
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("petrictl: error: ") and str(bad) in lines[0]
    assert message in lines[0]
    assert not (tmp_path / "out.html").exists()


def test_a_net_file_is_not_a_run_log(tmp_path):
    result = invoke("report", str(BLOCKS3_YAML), "-o", str(tmp_path / "o.html"))
    assert result.exit_code == 2 and "petrictl: error:" in result.stderr
    assert "Traceback" not in result.output


#: A summary.json as petrictl.campaign.summarize writes it (its nested facts included).
CAMPAIGN_SUMMARY = {
    "name": "test campaign", "rounds": 2, "verdicts": {"goal reached": 3, "gave up": 1},
    "per_round": [{"round": 1, "episodes": 2, "alone": 0, "after teaching": 1, "failed": 1,
                   "alone_rate": 0.0, "merged": 1},
                  {"round": 2, "episodes": 2, "alone": 2, "after teaching": 0, "failed": 0,
                   "alone_rate": 1.0, "merged": 0}],
    "by_fault": {"misplace": {"alone": 2, "after teaching": 1}, "none": {"failed": 1}},
    "merges": [{"round": 1, "episode": 1, "status": "merged", "detail": "added p10, t4, t5"}],
    "run": {"engine": "local", "workers": 2, "seconds": 12.5}}


def make_campaign(base: Path) -> Path:
    """A campaign directory as issue 14's campaigns will write it, from real run logs."""
    (base / "episodes").mkdir(parents=True)
    rows = []
    for rnd in (1, 2):
        for ep in (1, 2):
            log = base / "episodes" / f"r{rnd}-e{ep}.jsonl"
            if rnd == 1 and ep == 1:
                vib_log(log)
            else:
                thirty_action_log(log) if (rnd, ep) == (1, 2) else vib_log(log)
            events = read_runlog(log)
            end = events[-1]
            rows.append({"round": rnd, "episode": ep, "seed": 10 * rnd + ep,
                         "faults": ["misalign t3"], "verdict": end["verdict"],
                         "reached_goal": end["reached_goal"], "helped": rnd == 1 and ep == 1,
                         "actions": len(end["actions"]), "lessons": end["learned"],
                         "seconds": end["seconds"]})
    (base / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (base / "summary.json").write_text(json.dumps(CAMPAIGN_SUMMARY))
    return base


def test_campaign_page_links_every_episode(tmp_path):
    base = make_campaign(tmp_path / "camp")
    result = invoke("report", str(base))
    assert result.exit_code == 0, result.output
    page = (base / "index.html").read_text(encoding="utf-8")
    links = re.findall(r'<a class="episode" href="([^"]+)"', page)
    assert links == [f"episodes/r{r}-e{e}.html" for r in (1, 2) for e in (1, 2)]
    assert all((base / link).is_file() for link in links)
    _, episodes = read_campaign(base)
    points = curve(episodes)
    assert [p["goal"] for p in points] == [0.5, 1.0]
    assert [p["helped"] for p in points] == [0.5, 0.0]
    assert [p["lessons"] for p in points] == [1, 3]
    assert 'id="learning-curve"' in page and 'data-goal="0.500"' in page


def test_campaign_page_shows_nested_facts_as_tables_and_a_named_curve(tmp_path):
    base = make_campaign(tmp_path / "camp")
    assert invoke("report", str(base)).exit_code == 0
    page = (base / "index.html").read_text(encoding="utf-8")
    assert "{&quot;" not in page and "[{" not in page, "no fact is shown as raw JSON"
    by_fault = re.search(r'<table class="campaign" id="fact-by_fault">(.*?)</table>', page)
    assert by_fault, "by_fault is a table of its own"
    head = re.findall(r"<th>(.*?)</th>", by_fault.group(1))
    assert head == ["fault", "alone", "after teaching", "failed"]
    assert "<tr><td>misplace</td><td>2</td><td>1</td><td>-</td></tr>" in by_fault.group(1)
    per_round = re.search(r'id="fact-per_round">(.*?)</table>', page).group(1)
    assert per_round.count("<tr>") == 3  # the head and one row per round
    assert "<td>added p10, t4, t5</td>" in re.search(r'id="fact-merges">(.*?)</table>',
                                                      page).group(1)
    assert "<td>verdicts</td><td>goal reached 3, gave up 1</td>" in page
    svg = re.search(r'<svg id="learning-curve"[^>]*width="(\d+)" height="(\d+)"', page)
    assert int(svg.group(1)) >= 640 and int(svg.group(2)) >= 280
    assert ">round</text>" in page and ">share of episodes</text>" in page
    assert ">goal reached</text>" in page and ">a person helped</text>" in page


def test_campaign_with_a_bad_episode_names_file_and_line(tmp_path):
    base = make_campaign(tmp_path / "camp")
    lines = (base / "episodes.jsonl").read_text().splitlines()
    row = json.loads(lines[2])
    del row["verdict"]
    lines[2] = json.dumps(row)
    (base / "episodes.jsonl").write_text("\n".join(lines) + "\n")
    result = invoke("report", str(base))
    assert result.exit_code == 2
    assert f"{base / 'episodes.jsonl'}:3: episode lacks verdict" in result.stderr


def read_stream(url: str, out: list[dict]) -> None:
    """Read an event stream to its end message (as a page's EventSource would)."""
    with urllib.request.urlopen(url, timeout=30) as stream:
        for raw in stream:
            line = raw.decode().rstrip("\n")
            if line.startswith("data: "):
                out.append(json.loads(line[6:]))
                if out[-1]["type"] == "end":
                    return


def test_live_stream_sends_every_event_in_order(vib):
    viewer = LiveViewer(0)
    assert viewer.url.startswith("http://127.0.0.1:")
    assert viewer.server.server_address[0] == "127.0.0.1"  # loopback only
    page = urllib.request.urlopen(viewer.url, timeout=10).read().decode()
    assert '"live":true' in page
    got: list[dict] = []
    reader = threading.Thread(target=read_stream, args=(viewer.url + "events", got))
    reader.start()
    events = read_runlog(vib)
    for e in events:
        viewer(e)
    viewer.finish(linger=10)
    reader.join(timeout=30)
    seqs = [m["seq"] for m in got if m["type"] == "event"]
    assert seqs == list(range(len(events)))
    assert [m["event"]["event"] for m in got if m["type"] == "event"] == \
        [e["event"] for e in events]
    assert {m["index"] for m in got if m["type"] == "tree"} == {0}
    assert {m["index"] for m in got if m["type"] == "net"} == {0, 1}
    assert got[-1] == {"type": "end"}


@pytest.fixture
def fake(monkeypatch):
    """``petrictl run`` acts in a FakeWorld with the reference learner (as test_cli_run)."""
    made: list = []

    def make_world(scene, **kwargs):
        made.append(FakeWorld(blocks3()))
        return made[-1]

    def extender(scene, **kwargs):
        return lambda *args: FakeLearner(made[-1])(*args)

    monkeypatch.setattr(session, "make_world", make_world)
    monkeypatch.setattr(session, "learning_extender", extender)
    return made


RUN = [str(BLOCKS3_YAML), "--scene", str(BLOCKS3_YAML.parent / "scene.yaml"),
       "--perturb", str(BLOCKS3_YAML.parent / "perturb" / "vi-b.yaml"),
       "--teach", str(BLOCKS3_YAML.parent / "demos" / "fix-green.yaml")]


def test_run_report_writes_the_runs_viewer(fake, tmp_path):
    page = tmp_path / "run.html"
    result = invoke("run", *RUN, "--report", str(page), "--log", str(tmp_path / "run.jsonl"))
    assert result.exit_code == 0, result.output
    data = payload_of(page)
    assert [e["event"] for e in data["events"]] == \
        [e["event"] for e in read_runlog(tmp_path / "run.jsonl")]
    assert data["video"] is None and len(data["nets"]) == 2


def test_run_report_without_a_log(fake, tmp_path):
    page = tmp_path / "run.html"
    assert invoke("run", *RUN, "--report", str(page)).exit_code == 0
    assert payload_of(page)["events"][-1]["event"] == "verdict"


def test_run_report_in_a_missing_directory_is_refused_first(fake, tmp_path):
    result = invoke("run", *RUN, "--report", str(tmp_path / "no" / "run.html"))
    assert result.exit_code == 2 and "cannot write the report" in result.stderr
    assert fake == []  # refused before the world was made


def test_run_live_serves_on_loopback_and_says_where(fake):
    result = invoke("run", *RUN, "--live")
    assert result.exit_code == 0, result.output
    m = re.search(r"live viewer: http://127\.0\.0\.1:(\d+)/ \(port (\d+), 127\.0\.0\.1 only\)",
                  result.stderr)
    assert m and m.group(1) == m.group(2)


def test_demo_report_index_links_each_case(vib, tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    cases = []
    for case in CASES[:2]:
        log = runs / f"{case.name}.jsonl"
        log.write_bytes(vib.read_bytes())
        cases.append(CaseResult(case=case, observed=[], plans=[["t1", "t2", "t3"]],
                                actions=["t1", "t2", "t3"], taught=False, reached_goal=True,
                                verdict="goal reached", reason="", seconds=1.0,
                                expected_plans=[["t1", "t2", "t3"]],
                                expected_actions=["t1", "t2", "t3"], files={"log": str(log)}))
    demo = DemoReport(str(tmp_path), cases, 2.0, {"file": "net.yaml"}, {})
    done = write_demo_reports(demo, tmp_path / "index.html")
    page = Path(done.path).read_text(encoding="utf-8")
    links = re.findall(r'<a class="case" href="([^"]+)"', page)
    assert links == [f"runs/{c.name}.html" for c in CASES[:2]]
    assert all((tmp_path / link).is_file() for link in links)


def filmed_log(vib: Path, tmp_path: Path) -> Path:
    """The VI-B log as a filmed run: a small real mp4v video, events stamped with video_t."""

    video = tmp_path / "run.mp4"
    with VideoWriter(video, 64, 48, 10.0) as writer:
        for k in range(20):
            writer.write(np.full((48, 64, 3), 10 * k, dtype=np.uint8))
    events = read_runlog(vib)
    events[0]["options"] = {**events[0]["options"], "record": str(video)}
    log = tmp_path / "filmed.jsonl"
    log.write_text("".join(json.dumps({**e, "video_t": round(0.1 * i, 3)}) + "\n"
                           for i, e in enumerate(events)))
    return log


def test_video_is_reencoded_and_the_report_stays_reproducible(vib, tmp_path):
    log = filmed_log(vib, tmp_path)
    a, b = tmp_path / "a.html", tmp_path / "b.html"
    write_run_report(log, a)
    write_run_report(log, b)
    assert a.read_bytes() == b.read_bytes()
    assert payload_of(a)["video"].startswith("data:video/webm;base64,")
    assert not (tmp_path / "a.html.webm").exists()
    done = write_run_report(log, tmp_path / "c.html", video="link")
    assert payload_of(tmp_path / "c.html")["video"] == "c.html.webm"
    assert (tmp_path / "c.html.webm").read_bytes()[:4] == b"\x1a\x45\xdf\xa3"  # EBML: WebM
    assert done.video == str(tmp_path / "run.mp4")
    write_run_report(log, tmp_path / "d.html", video="none")
    assert payload_of(tmp_path / "d.html")["video"] is None


def _with_faults(base: Path) -> Path:
    """make_campaign's lines given fault kinds and the referee's judgements."""
    lines = [json.loads(x) for x in (base / "episodes.jsonl").read_text().splitlines()]
    kinds = [["slip"], ["misplace"], ["slip", "misplace"], []]
    judged = ["goal", "wrong-goal", "goal", "goal"]
    for line, k, j in zip(lines, kinds, judged, strict=True):
        line.update(fault_kinds=k, judged=j, reached_goal=True, verdict="goal reached")
    (base / "episodes.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    return base


def test_campaign_page_shows_the_outcomes_per_failure_mode(tmp_path):
    from petrictl.scenario.faults import failure_mode
    base = _with_faults(make_campaign(tmp_path / "camp"))
    assert invoke("report", str(base)).exit_code == 0
    page = (base / "index.html").read_text(encoding="utf-8")
    table = re.search(r'id="per-mode">(.*?)</table>', page).group(1)
    head = re.findall(r"<th>(.*?)</th>", table)
    assert head == ["mode", "episodes", "alone", "after teaching", "stopped rightly",
                    "stopped wrongly", "false goal", "other"]
    rows = {r[0]: r[1:] for r in (re.findall(r"<td>(.*?)</td>", row) for row in
                                  re.findall(r"<tr>(.*?)</tr>", table.split("<tbody>")[1]))}
    # episode 1 (slip) helped: after teaching; 2 (misplace) a false goal; 3 (both) alone
    assert rows["slip"] == ["2", "50%", "50%", "0%", "0%", "0%", "0%"]
    assert rows[failure_mode("misplace")][:1] == ["2"]
    assert rows["none"] == ["1", "100%", "0%", "0%", "0%", "0%", "0%"]
    assert 'data-alone="0.000"' in page and ">goal alone</text>" in page


def test_a_directory_of_campaigns_is_a_suite_page(tmp_path):
    suite = tmp_path / "suite"
    for task in ("alpha", "beta"):
        _with_faults(make_campaign(suite / task))
    result = invoke("report", str(suite))
    assert result.exit_code == 0, result.output
    page = (suite / "index.html").read_text(encoding="utf-8")
    table = re.search(r'id="per-task-mode">(.*?)</table>', page).group(1)
    assert table.count("<td>alpha</td>") == table.count("<td>beta</td>") == 3
    curves = re.search(r'<svg id="task-curves".*?</svg>', page, re.S).group(0)
    assert curves.count("<polyline") == 2 and ">alpha</text>" in curves
    links = re.findall(r'<a class="task" href="([^"]+)"', page)
    assert links == ["alpha/index.html", "beta/index.html"]
    assert all((suite / link).is_file() for link in links)


def test_the_live_stream_sends_each_sub_task_s_picture_once(tmp_path):
    """A hierarchical run's live page gets each sub-task's net when the run first names
    it, so its sub-task bar can open it as the report's does."""
    from report_runs import hier_log
    viewer = LiveViewer(0)
    got: list[dict] = []
    reader = threading.Thread(target=read_stream, args=(viewer.url + "events", got))
    reader.start()
    for e in read_runlog(hier_log(tmp_path / "hier.jsonl")):
        viewer(e)
    viewer.finish(linger=10)
    reader.join(timeout=30)
    levels = [m for m in got if m["type"] == "level"]
    assert [m["index"] for m in levels] == ["tower", "tower.move_green", "line"]
    assert 'id="transition-tower.stack_red"' in levels[0]["svg"]
    assert "line.move_blue" not in levels[0]["svg"]
