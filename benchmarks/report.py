"""Benchmark of the run viewer (issue 15) in headless Chromium: prints figures.

1. A 30-action run's report (FakeWorld, the person undoing t1 after every action; 154
   events, 31 plans): seconds to write it, its size, the browser's time to open it (load to
   the first event drawn) and to step through every event with the → key (through the
   driver), and the page's own time to draw each step. Target: opens in under 1 s, a step
   in under 100 ms; under 2 MB.
2. The live viewer: the VI-B run's events pushed through :class:`LiveViewer` 50 ms apart
   to an open page; the delay from publishing an event to the page having drawn it
   (median, max). Target: under 100 ms.

Run: ``python benchmarks/report.py``. Needs /usr/bin/chromium and Playwright (the test
extra). Exit status 1 when a target is missed.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

from report_runs import thirty_action_log, vib_log  # noqa: E402

from petrictl.report import write_run_report  # noqa: E402
from petrictl.report.live import LiveViewer  # noqa: E402
from petrictl.run.log import read_runlog  # noqa: E402

ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


def thirty(ctx, tmp: Path) -> bool:
    """Part 1; True when on target."""
    log = thirty_action_log(tmp / "thirty.jsonl")
    t = time.monotonic()
    done = write_run_report(log, tmp / "thirty.html")
    written = time.monotonic() - t
    n = len(read_runlog(log))
    page = ctx.new_page()
    t = time.monotonic()
    page.goto((tmp / "thirty.html").as_uri())
    page.wait_for_function("window.petrictl && window.petrictl.selected() === 0")
    opened = time.monotonic() - t
    t = time.monotonic()
    for _ in range(n - 1):
        page.keyboard.press("ArrowRight")
    page.wait_for_function(f"window.petrictl.selected() === {n - 1}")
    keyed = time.monotonic() - t
    # the page's own time to draw every step (without the driver's round trips)
    drawn = page.evaluate("""() => { const t = performance.now();
        for (let i = 0; i < window.petrictl.count(); i++) window.petrictl.select(i);
        return performance.now() - t; }""")
    page.close()
    print(f"30-action report: {n} events, {done.size / 1024:.0f} KiB, written in "
          f"{written:.2f} s; opened in {opened * 1000:.0f} ms; {n - 1} → presses in "
          f"{keyed * 1000:.0f} ms ({keyed / (n - 1) * 1000:.1f} ms each, with the driver's "
          f"round trip); all {n} steps drawn in {drawn:.0f} ms "
          f"({drawn / n:.2f} ms a step)")
    return done.size < 2 * 1024 * 1024 and opened < 1.0 and drawn / n < 100


def live(ctx, tmp: Path) -> bool:
    """Part 2; True when on target."""
    events = read_runlog(vib_log(tmp / "vib.jsonl"))
    viewer = LiveViewer(0)
    page = ctx.new_page()
    page.goto(viewer.url)
    page.wait_for_function("document.getElementById('live-status').textContent"
                           ".includes('connected')")
    sent = []
    for e in events:
        time.sleep(0.05)
        sent.append(time.time() * 1000)
        viewer(e)
    page.wait_for_function(f"window.petrictl.count() === {len(events)}")
    got = page.evaluate("window.petrictl.received()")
    viewer.finish(linger=5)
    page.close()
    delays = [at - sent[seq] for seq, at in got]
    print(f"live: {len(got)}/{len(events)} events in order: "
          f"{[s for s, _ in got] == list(range(len(events)))}; publish to drawn: median "
          f"{statistics.median(delays):.0f} ms, max {max(delays):.0f} ms")
    return len(got) == len(events) and max(delays) < 100


def main() -> int:
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as d, sync_playwright() as p:
        tmp = Path(d)
        ctx = p.chromium.launch_persistent_context(
            str(tmp / "profile"), executable_path="/usr/bin/chromium", headless=True,
            args=ARGS, viewport={"width": 1400, "height": 900})
        ok = thirty(ctx, tmp)
        ok = live(ctx, tmp) and ok
        ctx.close()
    print("targets met" if ok else "TARGET MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
