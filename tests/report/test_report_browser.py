"""The run viewer in a real headless Chromium (Debian's ``chromium``, driven by Playwright).

The paper's VI-B run (blocks3, green put down misaligned, the correction taught) is run
once in the simulator with ``--live --record --report``: the live page is opened while the
run goes on and must receive every event in order and show the verdict; then the report is
stepped through event by event (the marking the log says, the fired transition, the tree at
each replanning, the lesson) and its video must seek with the timeline. A 30-action run's
report (FakeWorld) is opened and stepped through too. No page may log a console error.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import NETS
from report_runs import hier_log, thirty_action_log, vib_log

from petrictl.report import write_run_report
from petrictl.run.log import read_runlog

# one worker under pytest-xdist (.ci/run, --dist loadgroup): the VI-B run in the simulator
# (``sim_vib``, module-scoped) is made once, not once on each worker its tests land on
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("report-browser")]

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """A headless Chromium with a fresh profile; pages log their console errors."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("profile")), executable_path=CHROMIUM, headless=True,
            args=ARGS, viewport={"width": 1400, "height": 900})
        yield ctx
        ctx.close()


def open_page(ctx, url: str):
    """A page at ``url`` and the list its console errors and page errors go into."""
    page = ctx.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    page.wait_for_function("window.petrictl !== undefined")
    return page, errors


@pytest.fixture(scope="module")
def sim_vib(browser, tmp_path_factory):
    """The VI-B run in the simulator, watched live; returns the log, report, and what the
    live page showed at the end."""
    out = tmp_path_factory.mktemp("sim-vib")
    log, report, video = out / "vib.jsonl", out / "vib.html", out / "vib.mp4"
    blocks = NETS / "blocks3"
    cmd = [sys.executable, "-m", "petrictl", "run", str(blocks / "net.yaml"),
           "--scene", str(blocks / "scene.yaml"), "--perturb", str(blocks / "perturb/vi-b.yaml"),
           "--teach", str(blocks / "demos/fix-green.yaml"), "--on-unknown", "teach",
           "--log", str(log), "--record", str(video), "--report", str(report), "--live"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        for line in proc.stderr:  # the address comes first, before the robot moves
            m = re.search(r"live viewer: (http://127\.0\.0\.1:\d+/)", line)
            if m:
                url = m.group(1)
                break
        assert url, "run --live prints its address"
        page, errors = open_page(browser, url)
        page.wait_for_selector('body[data-live="ended"]', state="attached", timeout=900_000)
        live = {"seqs": page.evaluate("window.petrictl.data.events.map(e => e.seq)"),
                "kinds": page.evaluate("window.petrictl.data.events.map(e => e.event)"),
                "verdict": page.inner_text("#verdict"), "errors": list(errors),
                "trees": page.evaluate("window.petrictl.data.trees.length")}
        page.close()
        rest = proc.stderr.read()
        assert proc.wait(timeout=600) == 0, rest
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return {"log": log, "report": report, "live": live, "stderr": rest}


def test_live_page_receives_every_event_in_order_and_the_verdict(sim_vib):
    events = read_runlog(sim_vib["log"])
    live = sim_vib["live"]
    assert live["seqs"] == [e["seq"] for e in events]
    assert live["kinds"] == [e["event"] for e in events]
    assert "teach" in live["kinds"] and "learned" in live["kinds"]
    assert live["verdict"].startswith("goal reached")
    assert live["trees"] == sum(e["event"] == "plan" for e in events)
    assert live["errors"] == []


def expected_markings(events: list[dict], initial: dict[str, int]) -> list[dict | None]:
    """Plainly: at each event, the marking the robot last observed (the net's initial one
    before its first look; None after it saw an unknown state)."""
    out, current = [], dict(initial)
    for e in events:
        if e["event"] == "observation":
            current = e["marking"]
        out.append(current)
    return out


def shown_tokens(page) -> dict[str, int]:
    """The tokens the page draws, per place (from the token layer, not the data)."""
    counts = page.evaluate("""() => {
        const out = {};
        for (const g of document.querySelectorAll('#net g.place')) out[g.id.slice(6)] = 0;
        for (const c of document.querySelectorAll('#tokens circle.token'))
            out[c.dataset.place] += 1;
        return out; }""")
    return counts


def step_through(page, events: list[dict], initial: dict[str, int]) -> None:
    """Press → through every event, checking marking, fired transition, tree and lesson."""
    markings = expected_markings(events, initial)
    plans = 0
    page.keyboard.press("Home")
    for i, e in enumerate(events):
        if i:
            page.keyboard.press("ArrowRight")
        assert page.evaluate("window.petrictl.selected()") == i
        want = markings[i]
        tokens = shown_tokens(page)
        if want is None:
            assert page.get_attribute("#marking", "data-marking") == "unknown"
            assert sum(tokens.values()) == 0
        else:
            assert {p: n for p, n in tokens.items() if n} == {p: n for p, n in want.items() if n}
        fired = page.evaluate("Array.from(document.querySelectorAll('#net g.transition.fired'))"
                              ".map(g => g.id)")
        assert fired == ([f"transition-{e['transition']}"] if e["event"] == "action" else [])
        if e["event"] == "plan":
            assert page.get_attribute("#tree", "data-tree") == str(plans)
            assert page.locator("#tree svg").count() == 1
            assert page.get_attribute("#plan", "data-plan") == " ".join(e["path"])
            plans += 1
        if e["event"] == "learned":
            assert page.get_attribute("#lesson", "data-lesson") == str(e["seq"])
            lesson = page.inner_text("#lesson")
            assert ("passes" if e["sound"] else "refused") in lesson
            for node in e["added_places"]:
                assert "added" in page.get_attribute(f"#place-{node}", "class")
            for node in e["added_transitions"]:
                assert "added" in page.get_attribute(f"#transition-{node}", "class")


def test_stepping_the_vib_report_shows_what_the_log_says(browser, sim_vib):
    events = read_runlog(sim_vib["log"])
    page, errors = open_page(browser, sim_vib["report"].as_uri())
    initial = {"p1": 1, "p2": 1, "p3": 1}
    step_through(page, events, initial)
    assert page.locator("#verdict").inner_text().startswith("goal reached")
    recovery = next(e for e in events if e["event"] == "learned")["recovery"]
    assert "kind-recovery" in page.get_attribute(f"#transition-{recovery}", "class")
    assert errors == []


def test_the_video_seeks_with_the_timeline(browser, sim_vib):
    events = read_runlog(sim_vib["log"])
    page, errors = open_page(browser, sim_vib["report"].as_uri())
    page.wait_for_function("document.getElementById('video').readyState >= 1", timeout=30_000)
    assert page.evaluate("document.getElementById('video').duration") > 5
    timed = [e for e in events if "video_t" in e]
    assert len(timed) == len(events)  # the world (and its camera) exists before 'start'
    # a click on an event seeks the video to it
    target = next(e for e in timed if e["event"] == "action" and e["index"] == 2)
    page.click(f'#events li[data-seq="{target["seq"]}"]')
    page.wait_for_function(f"Math.abs(document.getElementById('video').currentTime - "
                           f"{target['video_t']}) < 0.05")
    # the timeline follows the video: seek it to just after the third observation
    third = next(e for e in timed if e["event"] == "observation" and e["step"] == 3)
    page.evaluate(f"document.getElementById('video').currentTime = {third['video_t'] + 0.01}")
    follow = max(i for i, e in enumerate(events)
                 if "video_t" in e and e["video_t"] <= third["video_t"] + 0.01)
    want = min(i for i, e in enumerate(events) if e.get("video_t") == events[follow]["video_t"])
    page.wait_for_function(f"window.petrictl.selected() >= {want} && "
                           f"window.petrictl.selected() <= {follow}", timeout=10_000)
    assert events[page.evaluate("window.petrictl.selected()")]["video_t"] == \
        events[follow]["video_t"]
    assert errors == []


def test_thirty_action_report_opens_and_steps(browser, tmp_path):
    log = thirty_action_log(tmp_path / "thirty.jsonl")
    report = write_run_report(log, tmp_path / "thirty.html")
    assert report.size < 2 * 1024 * 1024
    page, errors = open_page(browser, (tmp_path / "thirty.html").as_uri())
    events = read_runlog(log)
    step_through(page, events, {"p1": 1, "p2": 1, "p3": 1})  # speed: benchmarks/report.py
    assert page.locator("#events li").count() == len(events)
    assert errors == []


def test_fake_vib_report_clicks(browser, tmp_path):
    log = vib_log(tmp_path / "vib.jsonl")
    write_run_report(log, tmp_path / "vib.html")
    page, errors = open_page(browser, (tmp_path / "vib.html").as_uri())
    events = read_runlog(log)
    learned = next(e for e in events if e["event"] == "learned")
    page.click(f'#events li[data-seq="{learned["seq"]}"]')
    assert page.evaluate("window.petrictl.selected()") == learned["seq"]
    assert page.get_attribute("#net", "data-net") == "1"
    assert page.locator("#place-p10").count() == 1
    page.keyboard.press("End")
    assert page.evaluate("window.petrictl.selected()") == len(events) - 1
    assert errors == []


def test_a_hierarchical_runs_report_opens_a_sub_task(browser, tmp_path):
    """The timeline names each step's level; the sub-task bar opens a sub-task's own net
    (its transitions and places only, the run's tokens on it) and goes back to the whole."""
    log = hier_log(tmp_path / "hier.jsonl")
    write_run_report(log, tmp_path / "hier.html")
    page, errors = open_page(browser, (tmp_path / "hier.html").as_uri())
    events = read_runlog(log)
    act = next(e for e in events if e["event"] == "action" and e["transition"] ==
               "line.move_blue")
    assert page.locator(f'#events li[data-seq="{act["seq"]}"]').inner_text().endswith(
        "[line] 4: line.move_blue ok")
    plan = next(e for e in events if e["event"] == "plan" and e["reason"] == "known error")
    page.click(f'#events li[data-seq="{plan["seq"]}"]')
    assert "in line: line.move_yellow, then at the top: tower.stack_red" in \
        page.inner_text("#plan")
    assert page.locator('#levels button[data-level="line"]').get_attribute("class") == "here"
    page.click('#levels button[data-level="tower"]')
    assert page.get_attribute("#net", "data-level") == "tower"
    assert page.evaluate("window.petrictl.level()") == "tower"
    assert page.locator('#net [id="transition-tower.stack_red"]').count() == 1
    assert page.locator('#net [id="transition-line.move_blue"]').count() == 0
    # the tokens of the selected step on the sub-task's places: red back at L
    assert page.get_attribute('#net [id="place-red_L"]', "data-tokens") == "1"
    assert page.inner_text("#net-title").startswith("Net: sub-task tower")
    page.click('#levels button[data-level=""]')
    assert page.get_attribute("#net", "data-level") == ""
    assert page.locator('#net [id="transition-line.move_blue"]').count() == 1
    assert errors == []
