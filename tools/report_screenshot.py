"""A PNG of a report page in headless Chromium, at a chosen event (the docs' screenshots).

Run: ``python tools/report_screenshot.py REPORT.html OUT.png [--event N]``, e.g. after
``petrictl run ... --perturb nets/blocks3/perturb/vi-b.yaml --teach ... --log vi-b.jsonl
--record vi-b.mp4`` and ``petrictl report vi-b.jsonl``: ``--event 13`` is its lesson.
Needs /usr/bin/chromium and Playwright (the test extra).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report")
    parser.add_argument("out")
    parser.add_argument("--event", type=int, default=0, help="the event to select")
    parser.add_argument("--width", type=int, default=1400)
    parser.add_argument("--height", type=int, default=820)
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as profile, sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            profile, executable_path="/usr/bin/chromium", headless=True, args=ARGS,
            viewport={"width": args.width, "height": args.height})
        page = ctx.new_page()
        page.goto(Path(args.report).resolve().as_uri())
        page.wait_for_function("window.petrictl !== undefined")
        page.evaluate(f"window.petrictl.select({args.event})")
        page.screenshot(path=args.out)
        ctx.close()


if __name__ == "__main__":
    main()
