"""The run viewer as a person first sees it (issue 32), in headless Chromium at 1280x800
(Debian's ``chromium``, driven by Playwright): it opens on the most telling event (the first
error, else the verdict), shows the event as readable rows (the raw JSON behind a toggle),
fits the window without a sideways scroll, and names a generalised lesson's twin."""

from __future__ import annotations

import json

import pytest
from report_runs import vib_log

from petrictl.report import write_run_report
from petrictl.run.log import read_runlog

CHROMIUM = "/usr/bin/chromium"


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                              args=["--no-sandbox", "--disable-gpu"])
        yield b
        b.close()


#: The options a `petrictl run` of VI-B logs in its start event (``run --log``).
RUN_OPTIONS = {"sense": "camera", "learn_from": "video", "on_unknown": "teach",
               "teach": "nets/blocks3/demos/fix-green.yaml",
               "perturb": "nets/blocks3/perturb/vi-b.yaml", "scene": "nets/blocks3/scene.yaml",
               "net_file": "nets/blocks3/net.yaml", "max_actions": 30, "attempts": 3,
               "timeout": 600.0, "record": "/tmp/vi-b/run.mp4", "gui": False, "noise": None}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """The VI-B run, its lesson generalised (p11 the twin of p10), logged with the options
    of a real `petrictl run`, and its report."""
    out = tmp_path_factory.mktemp("viewer")
    log = vib_log(out / "vib.jsonl", generalise=True)
    events = read_runlog(log)
    events[0]["options"] = RUN_OPTIONS
    log.write_text("".join(json.dumps(e) + "\n" for e in events))
    write_run_report(log, out / "vib.html")
    return out / "vib.html", read_runlog(log)


def open_page(browser, page_path):
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.goto(page_path.as_uri())
    page.wait_for_function("window.petrictl !== undefined")
    return page, errors


def test_the_viewer_opens_on_the_first_error(browser, report):
    path, events = report
    page, errors = open_page(browser, path)
    first = next(i for i, e in enumerate(events) if e["event"] == "error")
    assert page.evaluate("window.petrictl.selected()") == first
    assert page.get_attribute("#events li.selected", "data-seq") == str(events[first]["seq"])
    assert errors == []


def test_without_an_error_it_opens_on_the_verdict(browser, tmp_path):
    log = tmp_path / "plain.jsonl"
    events = [json.loads(x) for x in vib_log(tmp_path / "vib.jsonl").read_text().splitlines()]
    end = events.index(next(e for e in events if e["event"] == "verdict"))
    keep = [e for e in events if e["event"] != "error"]
    log.write_text("".join(json.dumps({**e, "seq": k}) + "\n" for k, e in enumerate(keep)))
    write_run_report(log, tmp_path / "plain.html")
    page, errors = open_page(browser, tmp_path / "plain.html")
    assert page.evaluate("window.petrictl.selected()") == len(keep) - 1
    assert keep[-1]["event"] == events[end]["event"] == "verdict"
    assert errors == []


def test_every_event_fits_1280_px_without_a_sideways_scroll(browser, report):
    path, events = report
    page, errors = open_page(browser, path)
    for i in range(len(events)):
        page.evaluate(f"window.petrictl.select({i})")
        wide = page.evaluate("""() => {
            const out = [];
            const doc = document.scrollingElement;
            if (doc.scrollWidth > innerWidth) out.push('page ' + doc.scrollWidth);
            for (const s of document.querySelectorAll('section'))
                if (s.scrollWidth > s.clientWidth + 1) out.push(s.id + ' ' + s.scrollWidth);
            return out; }""")
        assert wide == [], (i, events[i]["event"], wide)
    assert errors == []


def test_the_event_is_shown_as_readable_rows_with_the_raw_json_behind_a_toggle(browser, report):
    path, events = report
    page, _ = open_page(browser, path)
    start = 0
    page.evaluate(f"window.petrictl.select({start})")
    rows = page.locator("#detail table.rows tr")
    assert rows.count() >= 4
    shown = page.inner_text("#detail table.rows")
    assert '{"' not in shown and '":' not in shown  # no JSON in the rows
    goal = page.inner_text('#detail tr[data-key="goal"] td')
    assert goal == "p7, p8, p9" or goal.replace(" ", "") == "p7,p8,p9"
    obs = next(i for i, e in enumerate(events) if e["event"] == "observation")
    page.evaluate(f"window.petrictl.select({obs})")
    states = page.inner_text('#detail tr[data-key="states"] td')
    assert "red at R on green" in states
    raw = page.locator("#detail details.raw")
    assert raw.count() == 1 and raw.get_attribute("open") is None
    assert json.loads(page.locator("#detail details.raw pre").text_content())["seq"] == \
        events[obs]["seq"]


def test_the_lesson_panel_names_the_generalised_twin(browser, report):
    path, events = report
    page, _ = open_page(browser, path)
    learned = next(i for i, e in enumerate(events) if e["event"] == "learned")
    page.evaluate(f"window.petrictl.select({learned})")
    twin = page.inner_text("#lesson-twin")
    assert "p11" in twin and "pose twin of p10" in twin and "t6, t7" in twin
    for node in ("place-p11", "transition-t6", "transition-t7"):
        assert "twin" in page.get_attribute(f"#{node}", "class")
    assert "twin" not in page.get_attribute("#place-p10", "class")


def test_the_nets_labels_are_drawn_large_enough_to_read(browser, report):
    path, _ = report
    page, _ = open_page(browser, path)
    smallest = page.evaluate("""() => Math.min(...Array.from(
        document.querySelectorAll('#net svg text')).map(t => t.getBoundingClientRect().height)
        .filter(h => h > 0))""")
    assert smallest >= 7  # px on screen, the states' words under the places


def test_each_look_shows_its_belief(browser, report):
    path, events = report
    page, errors = open_page(browser, path)
    obs = next(i for i, e in enumerate(events) if e["event"] == "observation")
    assert events[obs]["belief"]["markings"][0]["p"] == 1.0  # the fake world's certain look
    page.evaluate(f"window.petrictl.select({obs})")
    belief = page.inner_text('#detail tr[data-key="belief"] td')
    assert "p1,p2,p3: 1.000" in belief.replace(" ", "").replace(":", ": ")
    assert "red: p1 1.000 (other 0.000, unseen 0.000)" in belief
    assert "belief 1.00" in page.inner_text(f'#events li[data-i="{obs}"]')
    assert not errors
